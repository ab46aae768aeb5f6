//! The service's inverse-design jobs: a queue kept in the store, so that no job is lost when the
//! server stops, and a bounded pool of workers that run them off the async runtime.
//!
//! A job is submitted once: if its answer is in the result cache it is done at once; if the
//! same job is already queued or running, that job is the answer; else it is queued, unless the
//! queue is full. A worker takes the oldest queued job, runs [`inverse::solve`] on a blocking
//! thread (progress kept in memory and written to the store at most every
//! [`PROGRESS_WRITE_INTERVAL`]) and records the result, keeping it in the cache. Cancelling
//! a queued job ends it at once; a running one ends within a fraction of a second with its
//! best answer so far. When the server stops, running jobs are cancelled and put back in the
//! queue, not recorded as cancelled: they run again when it starts again, and, under an
//! evaluation budget, give the same answer (a time budget may end a rerun elsewhere).

use crate::error::FieldError;
use crate::inverse::{InverseError, Job, Progress};
use crate::io::documents::PlanInHand;
use crate::jobs::inverse;
use crate::jobs::track::TrackRequest;
use crate::store::{JobRow, JobStatus, NewJob, Store, StoreError};
use serde::Serialize;
use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;
use tokio::sync::{Notify, watch};

mod out;
mod worker;

pub use out::{JobOut, JobResult, ReplanSummary, Submitted};

/// Progress reaches the store at most this often per job; readers of a live job see it fresh.
pub const PROGRESS_WRITE_INTERVAL: Duration = Duration::from_millis(500);
/// How long a client told the queue is full should wait before trying again, seconds.
pub const RETRY_AFTER_S: u64 = 5;
/// How long a cancel waits for a running job to stop before answering.
const CANCEL_WAIT: Duration = Duration::from_secs(5);
/// Finished jobs kept in memory for fast lookups (they never change again).
const FINISHED_CACHE: usize = 1024;

/// The pool's size and the queue's bound.
#[derive(Clone, Debug)]
pub struct QueueConfig {
    /// Jobs run at once, each on its own blocking thread.
    pub workers: usize,
    /// Most jobs waiting to run; a submission beyond it is refused ([`QueueError::Full`]).
    pub capacity: usize,
    /// Longest time budget a job may ask for, seconds (at most the library's 600 s).
    pub max_job_seconds: f64,
}

/// A re-plan asked of a job: what its sheet ran and what was seen.
#[derive(Clone, Debug, serde::Deserialize, Serialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplanRequest {
    /// The schedule as run so far, with its start.
    pub executed: crate::model::schedule::Schedule,
    /// Poses seen, in increasing order of `cycles_done`.
    pub observed: Vec<crate::inverse::replan::Observation>,
    /// The plan in hand. Default: the job's latest re-plan (from the cycle it was made at), else
    /// the job's own answer (from cycle 0).
    #[serde(default)]
    pub following: Option<crate::inverse::replan::Following>,
    /// The time cap, seconds (default 2, at most 10): a control loop waits on the answer.
    #[serde(default)]
    pub seconds: Option<f64>,
}

/// A re-plan's default time cap over HTTP, and its largest, seconds: a control loop waits on
/// the answer (the library and the CLI allow [`crate::inverse::replan::MAX_REPLAN_SECONDS`]).
pub const SERVICE_REPLAN_SECONDS: f64 = 2.0;
pub const MAX_SERVICE_REPLAN_SECONDS: f64 = 10.0;

#[derive(Debug, thiserror::Error)]
pub enum QueueError {
    #[error("{0}")]
    Invalid(#[from] FieldError),
    #[error("the queue is full ({queued} jobs waiting); try again in {retry_after_s} s")]
    Full { queued: usize, retry_after_s: u64 },
    #[error("the server is stopping")]
    Stopping,
    #[error("no job {}", crate::error::quote(.0))]
    NotFound(String),
    #[error("job {} is already {}", crate::error::quote(id), status.name())]
    Finished { id: String, status: JobStatus },
    #[error("{0}")]
    Store(#[from] StoreError),
    /// A re-plan or a closed-loop run of a job that has no answer (yet): its sheet is not known.
    #[error("job {} has no answer to run ({})", crate::error::quote(id), status.name())]
    Unanswered { id: String, status: JobStatus },
    /// As many re-plans are running as the server has workers.
    #[error("{0} re-plans are running, as many as the server has workers; try again in 1 s")]
    Replanning(usize),
    /// A re-plan that found nothing within its time cap.
    #[error("{0}")]
    OutOfTime(String),
}

/// What the queue knows of a job that is queued or running.
struct Live {
    /// Passed to the search: set, it ends within a fraction of a second.
    cancel: AtomicBool,
    /// Cancelled by a user (else by the server stopping: the job runs again later).
    by_user: AtomicBool,
    progress: Mutex<Option<Progress>>,
    /// When its search started.
    started: Mutex<Option<std::time::Instant>>,
    status: watch::Sender<JobStatus>,
    /// Why it failed, while the store cannot be told yet.
    error: Mutex<Option<String>>,
}

impl Live {
    fn new(status: JobStatus) -> Arc<Live> {
        Arc::new(Live {
            cancel: AtomicBool::new(false),
            by_user: AtomicBool::new(false),
            progress: Mutex::new(None),
            started: Mutex::new(None),
            status: watch::Sender::new(status),
            error: Mutex::new(None),
        })
    }

    /// Failed, though the store still says otherwise (its write is pending).
    fn failed(&self) -> bool {
        *self.status.borrow() == JobStatus::Failed
    }
}

#[derive(Default)]
struct State {
    queue: VecDeque<String>,
    live: HashMap<String, Arc<Live>>,
    finished: HashMap<String, Arc<JobOut>>,
    finished_order: VecDeque<String>,
    /// Jobs failed on a store error, whose failure the store has not taken yet.
    unrecorded: usize,
}

struct Inner {
    store: Store,
    config: QueueConfig,
    state: Mutex<State>,
    /// Submissions one at a time, so that one job is never queued twice.
    submitting: tokio::sync::Mutex<()>,
    wake: Notify,
    stopping: watch::Sender<bool>,
    busy: AtomicUsize,
    workers: Mutex<Vec<tokio::task::JoinHandle<()>>>,
    /// Re-plans run at once (each on a blocking thread): as many as there are workers.
    replanning: Arc<tokio::sync::Semaphore>,
}

/// A mutex's contents even if a thread panicked while holding it (the data is plain state).
fn lock<T: Copy>(m: &Mutex<T>) -> T {
    *m.lock().unwrap_or_else(|e| e.into_inner())
}

fn guard<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The queue and its workers. Cheap to clone; every clone is the same queue.
#[derive(Clone)]
pub struct JobQueue {
    inner: Arc<Inner>,
}

impl JobQueue {
    /// Puts back in the queue every job a stopped server left queued or running, and starts
    /// the workers on the current tokio runtime.
    pub async fn start(store: Store, config: QueueConfig) -> Result<JobQueue, StoreError> {
        let config = QueueConfig { workers: config.workers.max(1), capacity: config.capacity.max(1), ..config };
        let queued = store.requeue_jobs().await?;
        let workers = config.workers;
        let mut state = State::default();
        for id in queued {
            state.live.insert(id.clone(), Live::new(JobStatus::Queued));
            state.queue.push_back(id);
        }
        let inner = Arc::new(Inner {
            store,
            config,
            state: Mutex::new(state),
            submitting: tokio::sync::Mutex::new(()),
            wake: Notify::new(),
            stopping: watch::Sender::new(false),
            busy: AtomicUsize::new(0),
            workers: Mutex::new(Vec::new()),
            replanning: Arc::new(tokio::sync::Semaphore::new(workers)),
        });
        let handles = (0..inner.config.workers).map(|_| tokio::spawn(worker::work(inner.clone()))).collect();
        *guard(&inner.workers) = handles;
        Ok(JobQueue { inner })
    }

    pub fn config(&self) -> &QueueConfig {
        &self.inner.config
    }

    /// Jobs waiting to run.
    pub fn depth(&self) -> usize {
        guard(&self.inner.state).queue.len()
    }

    /// Workers running a job now.
    pub fn busy(&self) -> usize {
        self.inner.busy.load(Ordering::Relaxed)
    }

    /// Stored jobs by status.
    pub async fn counts(&self) -> Result<Vec<(JobStatus, u64)>, StoreError> {
        let mut counts = self.inner.store.job_counts().await?;
        // A job failed on a store error is failed, whatever its row still says.
        let unrecorded = guard(&self.inner.state).unrecorded as u64;
        for (status, n) in &mut counts {
            match status {
                JobStatus::Running => *n = n.saturating_sub(unrecorded),
                JobStatus::Failed => *n += unrecorded,
                _ => {}
            }
        }
        Ok(counts)
    }

    /// Takes a job (see the module's documentation for the three outcomes).
    pub async fn submit(&self, job: Job) -> Result<Submitted, QueueError> {
        job.validate()?;
        let max = self.inner.config.max_job_seconds;
        if let Some(seconds) = job.budget.seconds
            && seconds > max
        {
            return Err(FieldError::new(
                "budget.seconds",
                format!(
                    "this server runs jobs of at most {} s (got {})",
                    crate::error::num(max),
                    crate::error::num(seconds)
                ),
            )
            .into());
        }
        if *self.inner.stopping.borrow() {
            return Err(QueueError::Stopping);
        }
        let store = &self.inner.store;
        let key = inverse::key(&job);
        let _one_at_a_time = self.inner.submitting.lock().await;
        if let Some(doc) = inverse::cached(store, &job).await? {
            let row = match store.job_by_key(&key, &[JobStatus::Done]).await? {
                Some(row) => row,
                None => {
                    store
                        .insert_job(&NewJob {
                            id: &new_id(),
                            key: &key,
                            job: &job.canonical(),
                            cached_result: Some(&doc.to_string()),
                        })
                        .await?
                }
            };
            let mut out = JobOut::of(&row, None);
            out.cached = true;
            out.result = Some(doc);
            return Ok(Submitted::Cached(out));
        }
        if let Some(existing) = self.queued_as(&key).await? {
            return Ok(Submitted::Existing(existing));
        }
        let row =
            store.insert_job(&NewJob { id: &new_id(), key: &key, job: &job.canonical(), cached_result: None }).await?;
        self.enqueue(&row.id);
        Ok(Submitted::Queued(JobOut::of(&row, None)))
    }

    /// The job of `key` if one is queued or running (and has not failed); else room for one
    /// more, or [`QueueError::Full`]. Called under `submitting`.
    async fn queued_as(&self, key: &str) -> Result<Option<JobOut>, QueueError> {
        if let Some(row) = self.inner.store.job_by_key(key, &[JobStatus::Queued, JobStatus::Running]).await? {
            let live = guard(&self.inner.state).live.get(&row.id).cloned();
            if !live.as_ref().is_some_and(|l| l.failed()) {
                return Ok(Some(JobOut::of(&row, live.as_deref())));
            }
        }
        let queued = self.depth();
        if queued >= self.inner.config.capacity {
            return Err(QueueError::Full { queued, retry_after_s: RETRY_AFTER_S });
        }
        Ok(None)
    }

    /// Re-plans the sheet of job `id` (or, for a re-plan's id, of its parent) from a run of it:
    /// fits, plans the rest and stores the answer as a done child job, which it returns.
    pub async fn replan(&self, id: &str, request: ReplanRequest) -> Result<Arc<JobOut>, QueueError> {
        let seconds = service_replan_seconds("seconds", request.seconds)?;
        let store = &self.inner.store;
        let (row, job, parsed) = answered(store, id).await?;
        // The plan in hand: the request's, else the job's answer (never an earlier re-plan that
        // the request does not name: its user may not have followed it).
        let (following, in_hand) = match request.following.clone() {
            Some(f) => (Some(f), Some(PlanInHand::Following)),
            None if !parsed.schedule.segments.is_empty() => (
                Some(crate::inverse::replan::Following { schedule: parsed.schedule.clone(), from_cycle: 0 }),
                Some(PlanInHand::Answer),
            ),
            None => (None, None),
        };
        let log = crate::inverse::replan::RunLog {
            executed: request.executed.clone(),
            observed: request.observed.clone(),
            following,
        };
        let permit = self
            .inner
            .replanning
            .clone()
            .try_acquire_owned()
            .map_err(|_| QueueError::Replanning(self.inner.config.workers))?;
        let (design, for_job) = (parsed.design, job.clone());
        // A client gone (the request's future dropped) or a server stopping ends the work.
        let cancel = CancelOnDrop(Arc::new(AtomicBool::new(false)));
        let flag = cancel.0.clone();
        let doc = tokio::task::spawn_blocking(move || {
            let _permit = permit;
            inverse::replan(&for_job, &design, &log, in_hand, seconds, &flag)
        })
        .await
        .map_err(|e| StoreError::Corrupt(format!("the re-plan stopped: {e}")))?
        .map_err(|e| match e {
            InverseError::Invalid(f) => QueueError::Invalid(f),
            InverseError::NoAnswer(ending) => QueueError::OutOfTime(match ending {
                crate::inverse::Unanswered::Evaluations => {
                    format!("the re-plan found no answer within the job's {} evaluations", job.budget.evaluations)
                }
                _ => format!("the re-plan found no answer within its {} s", crate::error::num(seconds)),
            }),
        })?;
        let run = serde_json::to_string(&request).expect("a request of finite numbers serialises");
        let child = store.insert_replan(&new_id(), &row.id, &row.job, &run, &doc.to_string()).await?;
        self.forget(&row.id);
        Ok(Arc::new(JobOut::of(&child, None)))
    }

    /// Queues a closed-loop run of job `id`'s answer (or, for a child's id, its parent's): a job
    /// of its own, which shows its progress and can be cancelled. The same request while one
    /// is queued or running is that one.
    pub async fn track(&self, id: &str, request: TrackRequest) -> Result<Submitted, QueueError> {
        if *self.inner.stopping.borrow() {
            return Err(QueueError::Stopping);
        }
        let store = &self.inner.store;
        let (row, job, _) = answered(store, id).await?;
        request.validate(&job, self.inner.config.max_job_seconds)?;
        let canonical = serde_json::to_string(&request).expect("a request of finite numbers serialises");
        let key = crate::store::track_key(&row.id, &canonical);
        let _one_at_a_time = self.inner.submitting.lock().await;
        if let Some(existing) = self.queued_as(&key).await? {
            return Ok(Submitted::Existing(existing));
        }
        let child = store.insert_track(&new_id(), &row.id, &row.job, &canonical).await?;
        self.enqueue(&child.id);
        Ok(Submitted::Queued(JobOut::of(&child, None)))
    }

    fn enqueue(&self, id: &str) {
        {
            let mut state = guard(&self.inner.state);
            state.live.insert(id.to_string(), Live::new(JobStatus::Queued));
            state.queue.push_back(id.to_string());
        }
        self.inner.wake.notify_one();
    }

    /// Drops a finished job from the memory of finished jobs (a re-plan changed its listing).
    fn forget(&self, id: &str) {
        let mut state = guard(&self.inner.state);
        if state.finished.remove(id).is_some() {
            state.finished_order.retain(|x| x != id);
        }
    }

    /// A job as it is now; None if there is no such job.
    pub async fn get(&self, id: &str) -> Result<Option<Arc<JobOut>>, StoreError> {
        let live = {
            let state = guard(&self.inner.state);
            if let Some(done) = state.finished.get(id) {
                return Ok(Some(done.clone()));
            }
            state.live.get(id).cloned()
        };
        let Some(row) = self.inner.store.job(id).await? else { return Ok(None) };
        let mut out = JobOut::of(&row, live.as_deref());
        if row.parent.is_none() {
            out.replans = self.inner.store.replans(&row.id).await?.iter().map(ReplanSummary::of).collect();
        }
        let out = Arc::new(out);
        if row.status.is_final() {
            self.remember(out.clone());
        }
        Ok(Some(out))
    }

    fn remember(&self, out: Arc<JobOut>) {
        let mut state = guard(&self.inner.state);
        if state.finished.insert(out.id.clone(), out.clone()).is_none() {
            state.finished_order.push_back(out.id.clone());
            while state.finished_order.len() > FINISHED_CACHE {
                if let Some(old) = state.finished_order.pop_front() {
                    state.finished.remove(&old);
                }
            }
        }
    }

    /// Jobs newest first, as summaries.
    pub async fn list(
        &self,
        status: Option<JobStatus>,
        limit: u32,
        cursor: Option<&str>,
    ) -> Result<(Vec<JobOut>, Option<String>), StoreError> {
        let page = self.inner.store.jobs(status, limit, cursor).await?;
        let state = guard(&self.inner.state);
        let jobs = page.rows.iter().map(|r| JobOut::summary_of(r, state.live.get(&r.id).map(|l| &**l))).collect();
        Ok((jobs, page.next_cursor))
    }

    /// Waits until the job has finished, `timeout` has passed or the server stops, then
    /// returns it as it is.
    pub async fn wait(&self, id: &str, timeout: Duration) -> Result<Option<Arc<JobOut>>, StoreError> {
        let live = guard(&self.inner.state).live.get(id).cloned();
        if let Some(live) = live {
            let mut status = live.status.subscribe();
            let mut stopping = self.inner.stopping.subscribe();
            tokio::select! {
                _ = status.wait_for(|s| s.is_final()) => {}
                _ = stopping.wait_for(|s| *s) => {}
                _ = tokio::time::sleep(timeout) => {}
            }
        }
        self.get(id).await
    }

    /// Cancels a job: a queued one at once, a running one as soon as its search stops (waited
    /// for a few seconds). Cancelling a cancelled job again is no error; a done or failed one
    /// cannot be cancelled.
    pub async fn cancel(&self, id: &str) -> Result<Arc<JobOut>, QueueError> {
        let (live, was_queued) = {
            let mut state = guard(&self.inner.state);
            let live = state.live.get(id).cloned();
            let at = state.queue.iter().position(|q| q == id);
            if let Some(at) = at {
                state.queue.remove(at);
                state.live.remove(id);
            }
            (live, at.is_some())
        };
        match live {
            Some(live) if live.failed() => {
                return Err(QueueError::Finished { id: id.to_string(), status: JobStatus::Failed });
            }
            Some(live) if was_queued => {
                self.inner.store.finish_job(id, JobStatus::Cancelled, None, None, None).await?;
                live.status.send_replace(JobStatus::Cancelled);
            }
            Some(live) => {
                live.by_user.store(true, Ordering::Relaxed);
                live.cancel.store(true, Ordering::Relaxed);
                let mut status = live.status.subscribe();
                let _ = tokio::time::timeout(CANCEL_WAIT, status.wait_for(|s| s.is_final())).await;
            }
            None => {
                let row = self.inner.store.job(id).await?.ok_or_else(|| QueueError::NotFound(id.to_string()))?;
                if row.status != JobStatus::Cancelled {
                    return Err(QueueError::Finished { id: id.to_string(), status: row.status });
                }
            }
        }
        self.get(id).await?.ok_or_else(|| QueueError::NotFound(id.to_string()))
    }

    /// Stops taking jobs, cancels the running ones (they go back to the queue, to run again
    /// after a restart) and waits for the workers to stop.
    pub async fn shutdown(&self) {
        self.inner.stopping.send_replace(true);
        for live in guard(&self.inner.state).live.values() {
            live.cancel.store(true, Ordering::Relaxed);
        }
        self.inner.wake.notify_waiters();
        let workers = std::mem::take(&mut *guard(&self.inner.workers));
        for w in workers {
            let _ = w.await;
        }
    }
}

/// A re-plan's time cap over HTTP: `asked`, else the default, within the service's bound.
pub fn service_replan_seconds(path: &str, asked: Option<f64>) -> Result<f64, FieldError> {
    let seconds = asked.unwrap_or(SERVICE_REPLAN_SECONDS);
    if seconds.is_finite() && seconds > 0.0 && seconds <= MAX_SERVICE_REPLAN_SECONDS {
        Ok(seconds)
    } else {
        let got = crate::error::num(seconds);
        Err(FieldError::new(path, format!("must lie in (0, {MAX_SERVICE_REPLAN_SECONDS}] s (got {got})")))
    }
}

/// The job whose answer `id` runs (`id` itself, or a child's parent), its job and its answer;
/// [`QueueError::Unanswered`] while it has none.
async fn answered(store: &Store, id: &str) -> Result<(JobRow, Job, crate::io::artifacts::Answer), QueueError> {
    let mut row = store.job(id).await?.ok_or_else(|| QueueError::NotFound(id.to_string()))?;
    if let Some(parent) = row.parent.clone() {
        row = store.job(&parent).await?.ok_or(QueueError::NotFound(parent))?;
    }
    let answer = row.result.as_deref().and_then(|t| serde_json::from_str::<serde_json::Value>(t).ok());
    let (Some(answer), JobStatus::Done | JobStatus::Cancelled) = (answer, row.status) else {
        return Err(QueueError::Unanswered { id: row.id.clone(), status: row.status });
    };
    let job: Job = serde_json::from_str(&row.job).map_err(|e| StoreError::Corrupt(format!("job {}: {e}", row.id)))?;
    let parsed =
        crate::io::artifacts::Answer::of(&answer).map_err(|e| StoreError::Corrupt(format!("job {}: {e}", row.id)))?;
    Ok((row, job, parsed))
}

/// Sets its flag when dropped: work on a blocking thread stops when the request waiting for it
/// is dropped.
struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// A job id: 16 hex digits, random.
fn new_id() -> String {
    format!("{:016x}", rand::random::<u64>())
}
