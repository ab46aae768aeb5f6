//! The atlas's pipeline, as the sweep's: rayon computes the entries of chunk k+1 off the async
//! runtime while chunk k is stored, so a killed build loses at most the chunks in flight and
//! resumes from its marks.

use super::sweep::chunk_failed;
use crate::inverse::atlas::{AtlasEntry, AtlasSpec};
use crate::model::options::ModelOptions;
use crate::store::{Store, StoreError, SweepInfo};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// How an atlas build ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AtlasSummary {
    pub atlas_id: i64,
    pub sweep_id: i64,
    /// Designs given an entry by this run.
    pub entries: u64,
    /// Designs of the sweep this run looked at.
    pub computed: u64,
    pub seconds: f64,
    /// Every chunk is stored and the atlas is marked done.
    pub complete: bool,
}

/// Builds (or resumes) the atlas of a finished or running sweep's stored chunks under `spec`:
/// each chunk's valid designs that stand, entered by [`AtlasEntry::of`] under the sweep's
/// options. Setting `stop` ends the run after the chunk in flight. `progress(done, total)`
/// counts the sweep's designs.
pub async fn run_atlas(
    store: &Store,
    sweep: &SweepInfo,
    spec: &AtlasSpec,
    pool: Arc<rayon::ThreadPool>,
    stop: &AtomicBool,
    mut progress: impl FnMut(u64, u64),
) -> Result<AtlasSummary, StoreError> {
    let t0 = Instant::now();
    spec.uncertainty.check(spec.min_window_deg, 0.0).map_err(|e| StoreError::BadInput(e.within("uncertainty").to_string()))?;
    let options: ModelOptions = serde_json::from_str(&sweep.options).map_err(|e| StoreError::Corrupt(format!("sweep {} options: {e}", sweep.id)))?;
    let plan = sweep.plan()?;
    let atlas_id = store.begin_atlas(sweep.id, spec).await?;
    let done = store.done_atlas_chunks(atlas_id, plan.n_chunks()).await?;
    // Only the sweep's stored chunks: the atlas of a sweep still running catches up later.
    let stored = store.done_chunks(sweep.id, plan.n_chunks()).await?;
    let size = |c: u64| plan.chunk_range(c).end - plan.chunk_range(c).start;
    let total = plan.designs();
    let mut seen: u64 = plan.chunks().filter(|&c| done.contains(c)).map(size).sum();
    progress(seen, total);

    let (options, spec_arc) = (Arc::new(options), Arc::new(*spec));
    let spawn = |designs: Vec<(u64, crate::model::design::Design)>| {
        let (options, spec, pool) = (options.clone(), spec_arc.clone(), pool.clone());
        tokio::task::spawn_blocking(move || pool.install(|| designs.into_par_iter().filter_map(|(i, d)| AtlasEntry::of(&d, &options, &spec).map(|e| (i, e))).collect::<Vec<_>>()))
    };
    let mut todo = plan.chunks().filter(|&c| !done.contains(c) && stored.contains(c));
    let (mut entries, mut computed) = (0u64, 0u64);
    let mut next = match todo.next() {
        Some(c) => Some((c, spawn(store.standing_designs(sweep.id, plan.chunk_range(c)).await?))),
        None => None,
    };
    while let Some((c, handle)) = next.take() {
        let found = handle.await.map_err(|e| chunk_failed(plan.chunk_range(c), e))?;
        if !stop.load(Ordering::Relaxed)
            && let Some(n) = todo.next()
        {
            next = Some((n, spawn(store.standing_designs(sweep.id, plan.chunk_range(n)).await?)));
        }
        store.insert_atlas_chunk(atlas_id, c, &found).await?;
        entries += found.len() as u64;
        computed += size(c);
        seen += size(c);
        progress(seen, total);
    }
    let complete = store.finish_atlas(atlas_id, plan.chunks().count() as u64).await?;
    Ok(AtlasSummary { atlas_id, sweep_id: sweep.id, entries, computed, seconds: t0.elapsed().as_secs_f64(), complete })
}
