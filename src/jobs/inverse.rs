//! Inverse-design jobs over the store: answered from the result cache when the same job ran
//! before under this model version and search version, else searched (starting from the
//! stored sweep's designs that turn both ways, when there is a sweep) and kept.

use crate::inverse::atlas::{AtlasReach, AtlasSpec, AtlasWants, ReachCandidates};
use crate::inverse::{InverseError, Job, Progress, SEARCH_VERSION, optimise};
use crate::io::documents::{InverseOut, PlanInHand};
use crate::model::analysis::ModeKind;
use crate::model::design::Design;
use crate::model::options::MODEL_VERSION;
use crate::store::{AtlasInfo, DesignQuery, Order, Store, StoreError, result_key};
use std::sync::atomic::AtomicBool;

/// Stored designs considered as starting points.
const SEED_QUERY: u32 = 256;

/// The cache key of a job under this model version and this search.
pub fn key(job: &Job) -> String {
    result_key(&format!("{MODEL_VERSION} search {SEARCH_VERSION}"), &job.canonical())
}

/// The cached answer to `job`, marked `"cached": true`.
pub async fn cached(store: &Store, job: &Job) -> Result<Option<serde_json::Value>, StoreError> {
    let Some(text) = store.cached_result(&key(job)).await? else { return Ok(None) };
    let mut doc: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| StoreError::Corrupt(format!("cached result: {e}")))?;
    doc["cached"] = serde_json::Value::Bool(true);
    Ok(Some(doc))
}

/// Starting points for the search: from an atlas of the job's options and box when the store
/// holds one, else designs of the latest stored sweep that turn both ways, longest paths first,
/// inside the job's bounds. None without a sweep.
pub async fn seeds(store: &Store, job: &Job) -> Result<Vec<Design>, StoreError> {
    if let Some(designs) = atlas_seeds(store, job).await? {
        return Ok(designs);
    }
    let query = DesignQuery {
        modes: vec![ModeKind::Left, ModeKind::Right],
        order: Order::L,
        descending: true,
        limit: SEED_QUERY,
        ..DesignQuery::default()
    };
    match store.query(&query).await {
        Ok(page) => {
            Ok(page.rows.into_iter().map(|r| r.record.design).filter(|d| job.bounds.position(d).is_some()).collect())
        }
        Err(StoreError::NotFound(_)) => Ok(Vec::new()),
        Err(e) => Err(e),
    }
}

/// The store's atlas for the job's model options and uncertainty box, if it holds one.
async fn atlas_of(store: &Store, job: &Job) -> Result<Option<AtlasInfo>, StoreError> {
    let Some(spec) = AtlasSpec::of(job) else { return Ok(None) };
    let options = serde_json::to_string(&job.options).map_err(|e| StoreError::BadInput(format!("options: {e}")))?;
    store.atlas_for(&options, &spec).await
}

/// Designs an atlas of the job's options and uncertainty box offers ([`AtlasWants`]); None
/// when the store holds no such atlas.
async fn atlas_seeds(store: &Store, job: &Job) -> Result<Option<Vec<Design>>, StoreError> {
    let Some(atlas) = atlas_of(store, job).await? else { return Ok(None) };
    let wants = AtlasWants::of(job);
    let candidates = store.atlas_candidates(&atlas, &wants, ATLAS_CANDIDATES).await?;
    Ok(Some(wants.draw(candidates, job.options.analysis.straight_kappa_per_mm)))
}

/// Atlas designs ranked by what they cover, of the store's best by its cheaper rank.
const ATLAS_CANDIDATES: u32 = 512;

/// What an atlas of the job's options and box shows a sheet can turn past the job's bounds, for
/// the answer's suggestions ([`AtlasReach`]); None when the store holds no such atlas.
pub async fn reach(store: &Store, job: &Job) -> Result<Option<AtlasReach>, StoreError> {
    let Some(atlas) = atlas_of(store, job).await? else { return Ok(None) };
    let [left, right] = AtlasReach::needed(job);
    let senses =
        [reach_candidates(store, &atlas, true, left).await?, reach_candidates(store, &atlas, false, right).await?];
    Ok(Some(AtlasReach::of(job, senses)))
}

/// One sense's candidates for [`reach`], of a bend that asks for `needed_mm` (None: none).
async fn reach_candidates(
    store: &Store,
    atlas: &AtlasInfo,
    left: bool,
    needed_mm: Option<f64>,
) -> Result<ReachCandidates, StoreError> {
    let Some(r) = needed_mm else { return Ok(ReachCandidates { enough: Vec::new(), tightest: Vec::new() }) };
    Ok(ReachCandidates {
        enough: store.atlas_turning(atlas, left, Some(r), REACH_CANDIDATES).await?,
        tightest: store.atlas_turning(atlas, left, None, TIGHTEST_CANDIDATES).await?,
    })
}

/// Sheets read for [`reach`] that turn as tightly as a bend asks (the loosest of them), of
/// which the one nearest the bounds counts; and the tightest, of which the first buildable one
/// counts when none is tight enough.
const REACH_CANDIDATES: u32 = 256;
const TIGHTEST_CANDIDATES: u32 = 32;

/// Runs the search (CPU-bound: call from a blocking thread) and returns the answer's document,
/// its suggestions told what `reach` shows past the bounds.
pub fn solve(
    job: &Job,
    seeds: &[Design],
    reach: Option<&AtlasReach>,
    progress: &(dyn Fn(&Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<serde_json::Value, InverseError> {
    let mut outcome = optimise(job, seeds, progress, cancel)?;
    if let (Some(c), Some(reach)) = (outcome.capability.as_mut(), reach) {
        c.consider_atlas(job, reach);
    }
    Ok(serde_json::to_value(InverseOut::new(job, &outcome)).expect("the result document serialises"))
}

/// Re-fits and re-plans a run of a job's sheet (CPU-bound: call from a blocking thread) and
/// returns the result document, fit included. `plan_in_hand` says where `log.following` came
/// from, for the document.
pub fn replan(
    job: &Job,
    design: &Design,
    log: &crate::inverse::replan::RunLog,
    plan_in_hand: Option<PlanInHand>,
    seconds: f64,
    cancel: &AtomicBool,
) -> Result<serde_json::Value, InverseError> {
    let r = crate::inverse::replan::replan(job, design, log, seconds, cancel)?;
    let outcome = r.outcome(job.seed);
    Ok(serde_json::to_value(crate::io::documents::ReplanOut::new(job, &r, &outcome, plan_in_hand))
        .expect("the result document serialises"))
}

/// Keeps an answer in the cache. A cancelled search's answer is not kept, nor one that a time
/// cap the job did not ask for ended (the server's): the job did not end on its own terms.
pub async fn keep(store: &Store, job: &Job, doc: &serde_json::Value) -> Result<(), StoreError> {
    if doc["ending"] == "cancelled" || (doc["ending"] == "time" && job.budget.seconds.is_none()) {
        return Ok(());
    }
    store.store_result(&key(job), MODEL_VERSION, &doc.to_string()).await
}
