//! The sweep's pipeline: rayon computes chunks off the async runtime while the store inserts
//! the ones before, so a killed run loses at most the chunks in flight.

use super::atlas::run_atlas;
use crate::inverse::atlas::AtlasSpec;
use crate::model::options::ModelOptions;
use crate::store::{Store, StoreError};
use crate::sweep::{self, Counts, Plan, Summary};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// How a sweep run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    pub summary: Summary,
    /// Every chunk of the slice is stored and the sweep is marked done.
    pub complete: bool,
}

/// Analyses the plan's chunks not yet stored and stores them: rayon computes chunk k+1 on
/// `pool` while chunk k is inserted, so at most two chunks of records are in memory. Stops
/// after `max_chunks` new chunks if given (the sweep then stays "running", as after a kill).
/// `progress(stored, total)` is called with designs of the slice stored so far.
pub async fn run_sweep(
    store: &Store,
    plan: &Plan,
    options: &ModelOptions,
    pool: Arc<rayon::ThreadPool>,
    max_chunks: Option<u64>,
    mut progress: impl FnMut(u64, u64),
) -> Result<RunOutcome, StoreError> {
    let never = AtomicBool::new(false);
    run_sweep_observed(store, plan, options, pool, max_chunks, &never, |p| progress(p.stored, p.total)).await
}

/// How far a sweep run has got: designs of the slice stored, of how many, and their counts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SweepProgress {
    pub stored: u64,
    pub total: u64,
    pub counts: Counts,
}

/// [`run_sweep`] for a service: progress carries the counts so far (kept up chunk by chunk,
/// so a large sweep is never counted again while it runs), and setting `stop` ends the run
/// after the chunk in flight is stored (the sweep stays "running" and resumes later).
pub async fn run_sweep_observed(
    store: &Store,
    plan: &Plan,
    options: &ModelOptions,
    pool: Arc<rayon::ThreadPool>,
    max_chunks: Option<u64>,
    stop: &AtomicBool,
    mut progress: impl FnMut(&SweepProgress),
) -> Result<RunOutcome, StoreError> {
    let t0 = Instant::now();
    plan.grid.validate().map_err(|e| StoreError::BadInput(e.within("grid").to_string()))?;
    options.validate().map_err(|e| StoreError::BadInput(e.within("options").to_string()))?;
    let info = store.begin_sweep(plan, options).await?;
    let done = store.done_chunks(info.id, plan.n_chunks()).await?;
    let size = |c: u64| {
        let r = plan.chunk_range(c);
        r.end - r.start
    };
    let total = plan.designs();
    let stored = plan.chunks().filter(|&c| done.contains(c)).map(size).sum();
    let counts = match info.counts {
        _ if done.is_empty() => Counts::default(),
        Some(c) => c,
        None => store.recount(info.id).await?,
    };
    let mut seen = SweepProgress { stored, total, counts };
    progress(&seen);

    let grid = Arc::new(plan.grid.clone());
    let options_arc = Arc::new(options.clone());
    let spawn = |c: u64| {
        let (grid, options, pool, range) = (grid.clone(), options_arc.clone(), pool.clone(), plan.chunk_range(c));
        tokio::task::spawn_blocking(move || pool.install(|| sweep::analyze_checked(&grid, range, &options, &crate::model::analysis::analyze_validated)))
    };
    let limit = max_chunks.map_or(usize::MAX, |k| k.min(usize::MAX as u64) as usize);
    let mut todo = plan.chunks().filter(|&c| !done.contains(c)).take(limit);
    let mut computed = 0;
    let mut next = todo.next().map(|c| (c, spawn(c)));
    while let Some((c, handle)) = next.take() {
        let records = handle.await.map_err(|e| chunk_failed(plan.chunk_range(c), e))?;
        if !stop.load(Ordering::Relaxed) {
            next = todo.next().map(|c| (c, spawn(c)));
        }
        store.insert_chunk(info.id, c, &records).await?;
        computed += records.len() as u64;
        seen.stored += records.len() as u64;
        records.iter().for_each(|r| seen.counts.add(r));
        progress(&seen);
    }
    store.end_heartbeat(info.id).await?;
    let finished = store.finish_sweep(info.id).await?;
    let complete = finished.is_some();
    let counts = finished.unwrap_or(seen.counts);
    let summary = Summary { sweep_id: info.id, counts, computed, seconds: t0.elapsed().as_secs_f64() };
    Ok(RunOutcome { summary, complete })
}

/// Sweeps run in the background for a service, one at a time, on one rayon pool: progress and
/// counts are kept in memory while a sweep runs, and stopping the service stops the sweep
/// after the chunk in flight (it resumes when started again).
#[derive(Clone)]
pub struct SweepRunner {
    inner: Arc<RunnerInner>,
}

struct RunnerInner {
    store: Store,
    pool: Arc<rayon::ThreadPool>,
    state: std::sync::Mutex<RunnerState>,
    stop: AtomicBool,
}

#[derive(Default)]
struct RunnerState {
    /// The sweep running now and how far it has got.
    current: Option<(i64, SweepProgress)>,
    /// The atlas being built, as [`SweepRunner::atlas_progress`] gives it.
    atlas: Option<(i64, u64, u64)>,
    /// Why a sweep of this run of the service ended early, by sweep id.
    errors: std::collections::HashMap<i64, String>,
    task: Option<tokio::task::JoinHandle<()>>,
}

/// Why a sweep could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("sweep {0} is running, or its atlas is being built; one runs at a time")]
    Busy(i64),
    #[error("the server is stopping")]
    Stopping,
    #[error("{0}")]
    Store(#[from] StoreError),
}

impl SweepRunner {
    pub fn new(store: Store, threads: usize) -> Result<SweepRunner, StoreError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(|i| format!("sweep-{i}"))
            .build()
            .map_err(|e| StoreError::Compute(format!("cannot start the sweep's threads: {e}")))?;
        let inner = RunnerInner { store, pool: Arc::new(pool), state: std::sync::Mutex::new(RunnerState::default()), stop: AtomicBool::new(false) };
        Ok(SweepRunner { inner: Arc::new(inner) })
    }

    fn state(&self) -> std::sync::MutexGuard<'_, RunnerState> {
        self.inner.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Starts sweeping `plan` in the background, unless a sweep runs already. Returns the sweep
    /// (new, or the stored one of the same plan and options, which then resumes) and whether it
    /// was started: a sweep already done is only returned. Check the grid and options first.
    pub async fn start(&self, plan: Plan, options: ModelOptions) -> Result<(crate::store::SweepInfo, bool), StartError> {
        let current = self.state().current;
        if let Some((id, _)) = current {
            // A sweep already done is answered even while another runs or an atlas is built.
            return match self.inner.store.find_sweep(&plan, &options).await? {
                Some(info) if info.status == "done" => Ok((info, false)),
                _ => Err(StartError::Busy(id)),
            };
        }
        let info = self.inner.store.begin_sweep(&plan, &options).await?;
        if info.status == "done" {
            return Ok((info, false));
        }
        self.run_in_background(vec![(info.id, plan, options)])?;
        Ok((info, true))
    }

    /// Resumes, one after another, the sweeps of this model version that a stopped run left
    /// unfinished; returns their ids.
    pub async fn resume_unfinished(&self) -> Result<Vec<i64>, StartError> {
        let mut todo = Vec::new();
        for info in self.inner.store.sweeps().await? {
            // A sweep another process is running (its chunks still commit) is left to it.
            if info.status == "done" || info.beating || info.model_version != crate::model::options::MODEL_VERSION {
                continue;
            }
            let options: ModelOptions = serde_json::from_str(&info.options).map_err(|e| StoreError::Corrupt(format!("sweep {} options: {e}", info.id)))?;
            todo.push((info.id, info.plan()?, options));
        }
        let ids = todo.iter().map(|t| t.0).collect();
        // Done sweeps whose atlas is missing or unfinished: their chunks are all stored, so the
        // run below goes straight to the atlas.
        for info in self.inner.store.sweeps().await? {
            let atlas_done = self.inner.store.atlas_of(info.id, &AtlasSpec::default()).await?.is_some_and(|a| a.status == "done");
            if info.status == "done" && !atlas_done && info.model_version == crate::model::options::MODEL_VERSION {
                let options: ModelOptions = serde_json::from_str(&info.options).map_err(|e| StoreError::Corrupt(format!("sweep {} options: {e}", info.id)))?;
                todo.push((info.id, info.plan()?, options));
            }
        }
        if !todo.is_empty() {
            self.run_in_background(todo)?;
        }
        Ok(ids)
    }

    fn run_in_background(&self, sweeps: Vec<(i64, Plan, ModelOptions)>) -> Result<(), StartError> {
        if self.inner.stop.load(Ordering::Relaxed) {
            return Err(StartError::Stopping);
        }
        let mut state = self.state();
        if let Some((id, _)) = state.current {
            return Err(StartError::Busy(id));
        }
        let first = sweeps.first().map(|s| (s.0, SweepProgress { total: s.1.designs(), ..SweepProgress::default() }));
        state.current = first;
        let runner = self.clone();
        state.task = Some(tokio::spawn(async move {
            for (id, plan, options) in sweeps {
                if runner.inner.stop.load(Ordering::Relaxed) {
                    break;
                }
                {
                    let mut state = runner.state();
                    state.current = Some((id, SweepProgress { total: plan.designs(), ..SweepProgress::default() }));
                    // A resumed sweep's earlier stop is over: it says so again if it stops again.
                    state.errors.remove(&id);
                }
                let inner = &runner.inner;
                let outcome = run_sweep_observed(&inner.store, &plan, &options, inner.pool.clone(), None, &inner.stop, |p| {
                    runner.state().current = Some((id, *p));
                })
                .await;
                // A finished sweep's atlas is built next, on the same threads, before the next sweep.
                let outcome = match outcome {
                    Ok(o) if o.complete && !inner.stop.load(Ordering::Relaxed) => runner.build_atlas(id).await,
                    o => o.map(|_| ()),
                };
                if let Err(e) = outcome {
                    tracing::error!(sweep = id, "sweep: {e}");
                    runner.state().errors.insert(id, e.to_string());
                }
            }
            runner.state().current = None;
        }));
        Ok(())
    }

    /// Builds (or resumes) the default atlas of stored sweep `id`, its progress the sweep's.
    async fn build_atlas(&self, id: i64) -> Result<(), StoreError> {
        let inner = &self.inner;
        let info = inner.store.sweep(id).await?.ok_or_else(|| StoreError::NotFound(format!("sweep {id}")))?;
        tracing::info!(sweep = id, "building the sweep's atlas");
        let built = run_atlas(&inner.store, &info, &AtlasSpec::default(), inner.pool.clone(), &inner.stop, |done, total| {
            self.state().atlas = Some((id, done, total));
        })
        .await;
        self.state().atlas = None;
        built.map(|_| ())
    }

    /// The atlas being built now: its sweep, and the sweep's designs looked at of how many.
    pub fn atlas_progress(&self) -> Option<(i64, u64, u64)> {
        self.state().atlas
    }

    /// The sweep running now, with its progress.
    pub fn current(&self) -> Option<(i64, SweepProgress)> {
        self.state().current
    }

    /// Why sweep `id` stopped early in this run of the service, if it did.
    pub fn error(&self, id: i64) -> Option<String> {
        self.state().errors.get(&id).cloned()
    }

    /// Stops the running sweep after the chunk in flight is stored, and waits for it.
    pub async fn shutdown(&self) {
        self.inner.stop.store(true, Ordering::Relaxed);
        let task = self.state().task.take();
        if let Some(task) = task {
            let _ = task.await;
        }
    }
}

/// A chunk's analysis that did not finish: a panic in the model (a bug), or a cancelled task.
pub(super) fn chunk_failed(designs: std::ops::Range<u64>, e: tokio::task::JoinError) -> StoreError {
    let why = match e.try_into_panic() {
        Ok(payload) => format!("internal error: {} (a bug; please report it)", crate::error::panic_message(&*payload)),
        Err(_) => "the analysis was cancelled".to_string(),
    };
    StoreError::Compute(format!("designs {}..{}: {why}", designs.start, designs.end))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicking_chunk_is_one_plain_line() {
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        let e = rt.block_on(async { tokio::task::spawn_blocking(|| panic!("boom at step 3")).await.unwrap_err() });
        let text = chunk_failed(0..16384, e).to_string();
        assert_eq!(text, "designs 0..16384: internal error: boom at step 3 (a bug; please report it)");
        assert!(!text.contains("panicked") && !text.contains("chunk"), "{text}");
    }
}
