//! The sweep's pipeline: rayon computes chunks off the async runtime while the store inserts
//! the ones before, so a killed run loses at most the chunks in flight.

use crate::model::options::ModelOptions;
use crate::store::{Store, StoreError};
use crate::sweep::{self, Plan, Summary};
use std::sync::Arc;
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
    let t0 = Instant::now();
    plan.grid.validate().map_err(|e| e.within("grid"))?;
    options.validate().map_err(|e| e.within("options"))?;
    let info = store.begin_sweep(plan, options).await?;
    let done = store.done_chunks(info.id, plan.n_chunks()).await?;
    let size = |c: u64| {
        let r = plan.chunk_range(c);
        r.end - r.start
    };
    let total = plan.designs();
    let mut stored: u64 = plan.chunks().filter(|&c| done.contains(c)).map(size).sum();
    progress(stored, total);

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
        next = todo.next().map(|c| (c, spawn(c)));
        store.insert_chunk(info.id, c, &records).await?;
        computed += records.len() as u64;
        stored += records.len() as u64;
        progress(stored, total);
    }
    let finished = store.finish_sweep(info.id).await?;
    let complete = finished.is_some();
    let counts = match finished {
        Some(c) => c,
        None => store.counts(info.id).await?,
    };
    let summary = Summary { sweep_id: info.id, counts, computed, seconds: t0.elapsed().as_secs_f64() };
    Ok(RunOutcome { summary, complete })
}


/// A chunk's analysis that did not finish: a panic in the model (a bug), or a cancelled task.
fn chunk_failed(designs: std::ops::Range<u64>, e: tokio::task::JoinError) -> StoreError {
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
