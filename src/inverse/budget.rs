//! A job's budget, counted: the evaluations and the time the search, the checks of its
//! answers and a re-plan may spend, and the cancel flag that ends them all.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Why the search stopped before its own end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    Evaluations,
    Time,
    Cancelled,
}

/// The job's budget, counted: evaluations reserved in order, a deadline, a cancel flag. The
/// search may use only part of it; the rest is kept for checking and mending its answers.
pub struct Meter<'a> {
    used: AtomicU64,
    limit: u64,
    search_limit: u64,
    started: Instant,
    deadline: Instant,
    search_deadline: Instant,
    cancel: &'a AtomicBool,
}

/// The share of the budget the search may spend before its answers are checked.
const SEARCH_SHARE: f64 = 0.85;

impl<'a> Meter<'a> {
    pub fn new(limit: u64, seconds: f64, cancel: &'a AtomicBool) -> Meter<'a> {
        let started = Instant::now();
        Meter {
            used: AtomicU64::new(0),
            limit,
            search_limit: ((limit as f64 * SEARCH_SHARE) as u64).max(1),
            started,
            deadline: started + Duration::from_secs_f64(seconds),
            search_deadline: started + Duration::from_secs_f64(seconds * SEARCH_SHARE),
            cancel,
        }
    }

    /// A meter for the work that must end what this one began: the same cancel, `seconds`
    /// from now and its own count.
    pub fn extended(&self, seconds: f64) -> Meter<'a> {
        Meter::new(self.limit, seconds, self.cancel)
    }

    /// Whether the time is up or the job was cancelled (checked often, so cheap).
    pub fn interrupted(&self) -> Option<Stop> {
        if self.cancel.load(Ordering::Relaxed) {
            Some(Stop::Cancelled)
        } else if Instant::now() >= self.deadline {
            Some(Stop::Time)
        } else {
            None
        }
    }

    fn take(&self, n: u64, limit: u64, deadline: Instant) -> Result<(), Stop> {
        if let Some(stop) = self.interrupted() {
            return Err(stop);
        }
        if Instant::now() >= deadline {
            return Err(Stop::Time);
        }
        let used = self.used.load(Ordering::SeqCst);
        if used + n > limit {
            return Err(Stop::Evaluations);
        }
        self.used.store(used + n, Ordering::SeqCst);
        Ok(())
    }

    /// Reserves `n` evaluations for the search, all or none. Called from one thread at a time,
    /// so the outcome depends only on the order of the calls.
    pub fn reserve(&self, n: u64) -> Result<(), Stop> {
        self.take(n, self.search_limit, self.search_deadline)
    }

    /// Reserves `n` evaluations for checking answers: the whole budget.
    pub fn reserve_final(&self, n: u64) -> Result<(), Stop> {
        self.take(n, self.limit, self.deadline)
    }

    /// Gives back evaluations reserved but not used.
    pub fn refund(&self, n: u64) {
        self.used.fetch_sub(n.min(self.used.load(Ordering::SeqCst)), Ordering::SeqCst);
    }

    pub fn used(&self) -> u64 {
        self.used.load(Ordering::SeqCst)
    }

    /// Counts `n` evaluations made on another meter.
    pub fn add(&self, n: u64) {
        self.used.fetch_add(n, Ordering::SeqCst);
    }

    /// Evaluations left to the search.
    pub fn search_left(&self) -> u64 {
        self.search_limit.saturating_sub(self.used())
    }

    pub fn seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}
