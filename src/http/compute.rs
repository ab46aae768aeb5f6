//! The bounded pool the requests' CPU work runs on (simulate, analyze): blocking threads behind
//! a semaphore, so that the async runtime only moves bytes and health checks and lookups stay
//! fast however many requests compute.

use super::error::ApiError;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;
use tokio::sync::Semaphore;

/// How long a request waits for a free slot before it is told to come back (429).
const SLOT_WAIT: Duration = Duration::from_secs(10);
/// Requests waiting for a slot, per slot, beyond which new ones are refused at once.
const WAITING_PER_SLOT: usize = 64;

#[derive(Clone)]
pub struct Compute {
    slots: Arc<Semaphore>,
    size: usize,
    waiting: Arc<AtomicUsize>,
    running: Arc<AtomicUsize>,
}

impl Compute {
    pub fn new(slots: usize) -> Compute {
        let size = slots.max(1);
        Compute { slots: Arc::new(Semaphore::new(size)), size, waiting: Arc::default(), running: Arc::default() }
    }

    /// Slots computing now.
    pub fn running(&self) -> usize {
        self.running.load(Ordering::Relaxed)
    }

    pub fn size(&self) -> usize {
        self.size
    }

    /// Runs `work` on a blocking thread once a slot is free; 429 if none frees up soon.
    pub async fn run<T: Send + 'static>(&self, work: impl FnOnce() -> T + Send + 'static) -> Result<T, ApiError> {
        let busy = || ApiError::busy("every compute slot is busy; try again shortly", 1);
        if self.waiting.fetch_add(1, Ordering::Relaxed) >= self.size * WAITING_PER_SLOT {
            self.waiting.fetch_sub(1, Ordering::Relaxed);
            return Err(busy());
        }
        let permit = tokio::time::timeout(SLOT_WAIT, self.slots.clone().acquire_owned()).await;
        self.waiting.fetch_sub(1, Ordering::Relaxed);
        let permit = match permit {
            Ok(Ok(p)) => p,
            _ => return Err(busy()),
        };
        let running = self.running.clone();
        running.fetch_add(1, Ordering::Relaxed);
        let outcome = tokio::task::spawn_blocking(move || {
            let _slot = permit;
            work()
        })
        .await;
        running.fetch_sub(1, Ordering::Relaxed);
        outcome.map_err(|e| match e.try_into_panic() {
            Ok(payload) => ApiError::internal(format!(
                "internal error: {} (a bug; please report it)",
                crate::error::panic_message(&*payload)
            )),
            Err(_) => ApiError::internal("the computation was stopped"),
        })
    }
}
