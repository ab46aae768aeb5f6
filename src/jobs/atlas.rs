//! The atlas built chunk by chunk on the sweep's chunk pipeline: a killed build
//! loses at most the chunks in flight and resumes from its marks.

use super::pipeline::{Pipeline, Work};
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
/// options. Setting `stop` ends the run at once, the chunk in flight dropped.
/// `progress(done, total)` counts the sweep's designs.
pub async fn run_atlas(
    store: &Store,
    sweep: &SweepInfo,
    spec: &AtlasSpec,
    pool: Arc<rayon::ThreadPool>,
    stop: &Arc<AtomicBool>,
    mut progress: impl FnMut(u64, u64),
) -> Result<AtlasSummary, StoreError> {
    let t0 = Instant::now();
    spec.uncertainty
        .check(spec.min_window_deg, 0.0)
        .map_err(|e| StoreError::BadInput(e.within("uncertainty").to_string()))?;
    let options: ModelOptions = serde_json::from_str(&sweep.options)
        .map_err(|e| StoreError::Corrupt(format!("sweep {} options: {e}", sweep.id)))?;
    let plan = sweep.plan()?;
    let atlas_id = store.begin_atlas(sweep.id, spec).await?;
    let done = store.done_atlas_chunks(atlas_id, plan.n_chunks()).await?;
    // Only the sweep's stored chunks: the atlas of a sweep still running catches up later.
    let stored = store.done_chunks(sweep.id, plan.n_chunks()).await?;
    let total = plan.designs();
    let mut seen: u64 = plan.chunks().filter(|&c| done.contains(c)).map(|c| plan.chunk_len(c)).sum();
    progress(seen, total);

    let (options, spec) = (Arc::new(options), Arc::new(*spec));
    let mut todo = plan.chunks().filter(|&c| !done.contains(c) && stored.contains(c));
    let (mut entries, mut computed) = (0u64, 0u64);
    let work = |designs: Vec<(u64, crate::model::design::Design)>| -> Work<Vec<(u64, AtlasEntry)>> {
        let (options, spec) = (options.clone(), spec.clone());
        Box::new(move |halt: &AtomicBool| {
            designs
                .into_par_iter()
                .filter_map(|(i, d)| {
                    if halt.load(Ordering::Relaxed) {
                        None
                    } else {
                        AtlasEntry::of(&d, &options, &spec).map(|e| (i, e))
                    }
                })
                .collect()
        })
    };
    let ranges = plan.clone();
    let mut line = Pipeline::new(&pool, stop, move |c| ranges.chunk_range(c));
    if let Some(c) = todo.next() {
        line.start(c, work(store.standing_designs(sweep.id, plan.chunk_range(c)).await?));
    }
    while let Some((c, found)) = line.finish().await? {
        if let Some(n) = todo.next() {
            line.start(n, work(store.standing_designs(sweep.id, plan.chunk_range(n)).await?));
        }
        store.insert_atlas_chunk(atlas_id, c, &found).await?;
        entries += found.len() as u64;
        computed += plan.chunk_len(c);
        seen += plan.chunk_len(c);
        progress(seen, total);
    }
    let complete = store.finish_atlas(atlas_id, plan.chunks().count() as u64).await?;
    Ok(AtlasSummary { atlas_id, sweep_id: sweep.id, entries, computed, seconds: t0.elapsed().as_secs_f64(), complete })
}
