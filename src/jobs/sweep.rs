//! Sweeps stored chunk by chunk on the chunk pipeline the atlas shares, and the service's
//! runner of sweeps and their atlases, one at a time.

use super::atlas::run_atlas;
use super::pipeline::{Pipeline, Work};
use crate::inverse::atlas::AtlasSpec;
use crate::model::options::ModelOptions;
use crate::store::{HEARTBEAT_S, Store, StoreError};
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
    let never = Arc::new(AtomicBool::new(false));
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
/// so a large sweep is never counted again while it runs), and setting `stop` ends the run at
/// once, the chunk in flight dropped (the sweep stays "running" and resumes later).
pub async fn run_sweep_observed(
    store: &Store,
    plan: &Plan,
    options: &ModelOptions,
    pool: Arc<rayon::ThreadPool>,
    max_chunks: Option<u64>,
    stop: &Arc<AtomicBool>,
    mut progress: impl FnMut(&SweepProgress),
) -> Result<RunOutcome, StoreError> {
    let t0 = Instant::now();
    plan.grid.validate().map_err(|e| StoreError::BadInput(e.within("grid").to_string()))?;
    options.validate().map_err(|e| StoreError::BadInput(e.within("options").to_string()))?;
    let info = store.begin_sweep(plan, options).await?;
    let done = store.done_chunks(info.id, plan.n_chunks()).await?;
    let total = plan.designs();
    let stored = plan.chunks().filter(|&c| done.contains(c)).map(|c| plan.chunk_len(c)).sum();
    let counts = match info.counts {
        _ if done.is_empty() => Counts::default(),
        Some(c) => c,
        None => store.recount(info.id).await?,
    };
    let mut seen = SweepProgress { stored, total, counts };
    progress(&seen);

    let (grid, options_arc) = (Arc::new(plan.grid.clone()), Arc::new(options.clone()));
    let limit = max_chunks.map_or(usize::MAX, |k| k.min(usize::MAX as u64) as usize);
    let mut todo = plan.chunks().filter(|&c| !done.contains(c)).take(limit);
    let mut computed = 0;
    let work = |c: u64| -> Work<Vec<sweep::DesignRecord>> {
        let (grid, options, range) = (grid.clone(), options_arc.clone(), plan.chunk_range(c));
        Box::new(move |halt| {
            sweep::analyze_checked(&grid, range, &options, &crate::model::analysis::analyze_validated, halt)
        })
    };
    let ranges = plan.clone();
    let mut line = Pipeline::new(&pool, stop, move |c| ranges.chunk_range(c));
    if let Some(c) = todo.next() {
        line.start(c, work(c));
    }
    while let Some((c, records)) = line.finish().await? {
        if let Some(n) = todo.next() {
            line.start(n, work(n));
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
/// counts are kept in memory while a sweep runs, and stopping the service stops the sweep at
/// once (it resumes when started again).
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
    /// The halt of the sweep (or atlas) running now: set, it ends at once.
    halt: Option<(i64, Arc<AtomicBool>)>,
    /// Sweeps deleted (or being deleted) while the runner's list runs: it skips them.
    deleting: std::collections::HashSet<i64>,
    task: Option<tokio::task::JoinHandle<()>>,
}

/// A sweep for the runner to run (or whose atlas to build).
struct Queued {
    id: i64,
    plan: Plan,
    options: ModelOptions,
    /// Started only once its heartbeat has lapsed (see [`SweepRunner::lapsed`]).
    when_lapsed: bool,
}

/// Why a sweep could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("sweep {0} is running, or its atlas is being built; one runs at a time")]
    Busy(i64),
    #[error("the server is stopping")]
    Stopping,
    #[error("no sweep {0}")]
    NoSuch(i64),
    #[error("sweep {0} is being run by another process (it stored a chunk in the last 30 s); stop that process first")]
    Elsewhere(i64),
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
        let inner = RunnerInner {
            store,
            pool: Arc::new(pool),
            state: std::sync::Mutex::new(RunnerState::default()),
            stop: AtomicBool::new(false),
        };
        Ok(SweepRunner { inner: Arc::new(inner) })
    }

    fn state(&self) -> std::sync::MutexGuard<'_, RunnerState> {
        self.inner.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Starts sweeping `plan` in the background, unless a sweep runs already. Returns the sweep
    /// (new, or the stored one of the same plan and options, which then resumes) and whether it
    /// was started: a sweep already done is only returned. Check the grid and options first.
    pub async fn start(
        &self,
        plan: Plan,
        options: ModelOptions,
    ) -> Result<(crate::store::SweepInfo, bool), StartError> {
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
        self.run_in_background(vec![Queued { id: info.id, plan, options, when_lapsed: false }])?;
        Ok((info, true))
    }

    /// Resumes, one after another, the sweeps of this model version that a stopped run left
    /// unfinished, and builds the atlases missing from done ones; returns the sweeps' ids. A
    /// sweep whose heartbeat still beats (a process killed moments ago, or one running it now)
    /// comes last, once its heartbeat has lapsed: a process running it keeps it beating.
    pub async fn resume_unfinished(&self) -> Result<Vec<i64>, StartError> {
        let (mut todo, mut beating, mut atlases) = (Vec::new(), Vec::new(), Vec::new());
        for info in self.inner.store.sweeps().await? {
            if info.model_version != crate::model::options::MODEL_VERSION {
                continue;
            }
            let queued = || -> Result<Queued, StoreError> {
                let options = serde_json::from_str(&info.options)
                    .map_err(|e| StoreError::Corrupt(format!("sweep {} options: {e}", info.id)))?;
                Ok(Queued { id: info.id, plan: info.plan()?, options, when_lapsed: info.beating })
            };
            if info.status != "done" {
                if info.beating { beating.push(queued()?) } else { todo.push(queued()?) }
            } else if self
                .inner
                .store
                .atlas_of(info.id, &AtlasSpec::default())
                .await?
                .is_none_or(|a| a.status != "done")
            {
                // Its chunks are all stored: the run goes straight to the atlas.
                atlases.push(queued()?);
            }
        }
        let ids = todo.iter().chain(&beating).map(|q| q.id).collect();
        todo.extend(beating);
        todo.extend(atlases);
        if !todo.is_empty() {
            self.run_in_background(todo)?;
        }
        Ok(ids)
    }

    /// Waits until sweep `id`'s heartbeat has lapsed (false if it is done, gone, or still beats
    /// a heartbeat's length on: another process runs it).
    async fn lapsed(&self, id: i64) -> Result<bool, StoreError> {
        let since = Instant::now();
        loop {
            match self.inner.store.sweep(id).await? {
                Some(info) if info.status != "done" && !info.beating => return Ok(true),
                Some(info)
                    if info.status != "done"
                        && since.elapsed().as_secs() <= HEARTBEAT_S + 2
                        && !self.inner.stop.load(Ordering::Relaxed) => {}
                _ => return Ok(false),
            }
            tokio::time::sleep(std::time::Duration::from_millis(500)).await;
        }
    }

    fn run_in_background(&self, sweeps: Vec<Queued>) -> Result<(), StartError> {
        if self.inner.stop.load(Ordering::Relaxed) {
            return Err(StartError::Stopping);
        }
        let mut state = self.state();
        if let Some((id, _)) = state.current {
            return Err(StartError::Busy(id));
        }
        let first =
            sweeps.first().map(|s| (s.id, SweepProgress { total: s.plan.designs(), ..SweepProgress::default() }));
        state.current = first;
        // A list made now holds no deleted sweep (an id may be given again).
        state.deleting.clear();
        let runner = self.clone();
        state.task = Some(tokio::spawn(async move {
            for Queued { id, plan, options, when_lapsed } in sweeps {
                if runner.inner.stop.load(Ordering::Relaxed) {
                    break;
                }
                if when_lapsed {
                    runner.state().current =
                        Some((id, SweepProgress { total: plan.designs(), ..SweepProgress::default() }));
                    match runner.lapsed(id).await {
                        Ok(true) => {}
                        Ok(false) => continue,
                        Err(e) => {
                            runner.state().errors.insert(id, e.to_string());
                            continue;
                        }
                    }
                }
                let halt = Arc::new(AtomicBool::new(false));
                {
                    let mut state = runner.state();
                    if state.deleting.contains(&id) {
                        continue;
                    }
                    state.current = Some((id, SweepProgress { total: plan.designs(), ..SweepProgress::default() }));
                    state.halt = Some((id, halt.clone()));
                    // A resumed sweep's earlier stop is over: it says so again if it stops again.
                    state.errors.remove(&id);
                }
                let inner = &runner.inner;
                let outcome = run_sweep_observed(&inner.store, &plan, &options, inner.pool.clone(), None, &halt, |p| {
                    runner.state().current = Some((id, *p));
                })
                .await;
                // A finished sweep's atlas is built next, on the same threads, before the next sweep.
                let outcome = match outcome {
                    Ok(o) if o.complete && !halt.load(Ordering::Relaxed) => runner.build_atlas(id, &halt).await,
                    o => o.map(|_| ()),
                };
                runner.state().halt = None;
                if let Err(e) = outcome {
                    tracing::error!(sweep = id, "sweep: {e}");
                    runner.state().errors.insert(id, e.to_string());
                }
            }
            let mut state = runner.state();
            state.current = None;
            // Kept till now: a deleted sweep still queued must not be made again.
            state.deleting.clear();
        }));
        Ok(())
    }

    /// Builds (or resumes) the default atlas of stored sweep `id`, its progress the sweep's.
    async fn build_atlas(&self, id: i64, halt: &Arc<AtomicBool>) -> Result<(), StoreError> {
        let inner = &self.inner;
        let info = inner.store.sweep(id).await?.ok_or_else(|| StoreError::NotFound(format!("sweep {id}")))?;
        tracing::info!(sweep = id, "building the sweep's atlas");
        let built = run_atlas(&inner.store, &info, &AtlasSpec::default(), inner.pool.clone(), halt, |done, total| {
            self.state().atlas = Some((id, done, total));
        })
        .await;
        self.state().atlas = None;
        built.map(|_| ())
    }

    /// Deletes sweep `id`, its designs and its atlases; a run of it here is halted first (a
    /// queued one never starts). Returns how many designs it held. A sweep another process
    /// runs is refused: its next chunk would bring it back.
    pub async fn delete(&self, id: i64) -> Result<u64, StartError> {
        let store = &self.inner.store;
        let info = store.sweep(id).await?.ok_or(StartError::NoSuch(id))?;
        let ours = self.state().current.is_some_and(|(c, _)| c == id);
        if info.beating && !ours {
            return Err(StartError::Elsewhere(id));
        }
        {
            let mut state = self.state();
            state.deleting.insert(id);
            if let Some((_, halt)) = state.halt.as_ref().filter(|(h, _)| *h == id) {
                halt.store(true, Ordering::Relaxed);
            }
        }
        // A halted run ends within a design's analysis and the chunk being stored.
        while self.state().halt.as_ref().is_some_and(|(h, _)| *h == id) {
            tokio::time::sleep(std::time::Duration::from_millis(20)).await;
        }
        let deleted = store.delete_sweep(id).await;
        self.state().errors.remove(&id);
        deleted?.ok_or(StartError::NoSuch(id))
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

    /// Stops the running sweep at once (the chunk in flight is dropped, computed again on
    /// resume), and waits for it.
    pub async fn shutdown(&self) {
        self.inner.stop.store(true, Ordering::Relaxed);
        let task = {
            let mut state = self.state();
            if let Some((_, halt)) = &state.halt {
                halt.store(true, Ordering::Relaxed);
            }
            state.task.take()
        };
        if let Some(task) = task {
            let _ = task.await;
        }
    }
}
