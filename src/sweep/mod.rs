//! The design-space sweep as pure computation: the grid and its deterministic numbering, the
//! per-design record, chunks and shards, and the counts a sweep reports. No I/O here: the
//! SQLite adapter is [`crate::store`], the pipeline that feeds it [`crate::jobs::sweep`].

use crate::api_names::api_names;
use crate::error::{FieldError, num};
use crate::math::finite;
use crate::model::analysis::{self, Class, Mode, ModeKind};
use crate::model::contact::StandError;
use crate::model::crawl::{Failure, FailureKind};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::sheet::FlatSheet;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};

/// Designs per chunk: the unit of parallel work, of one store transaction and of resumption.
/// About a second of work on two cores, a few MB of records.
pub const DEFAULT_CHUNK_SIZE: u64 = 16_384;

/// Largest grid accepted: keeps design indexes inside SQLite's signed 64-bit integers and the
/// resume bookkeeping (one bit per chunk) small.
pub const MAX_GRID_DESIGNS: u64 = 1 << 40;

/// A grid of designs: one list of values per parameter, every combination is a design.
/// Values are in the units of [`Design`] (mm, degrees).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    pub b: Vec<f64>,
    pub h: Vec<f64>,
    pub theta1: Vec<f64>,
    pub theta2: Vec<f64>,
    pub theta3: Vec<f64>,
    pub theta_v: Vec<f64>,
    pub x_v: Vec<f64>,
    pub y_v: Vec<f64>,
}

/// Most values one axis of a grid may list.
pub const MAX_AXIS_VALUES: usize = 100_000;

impl Grid {
    /// The paper's grid (docs/model.md §1): 2,211,840 designs.
    pub fn paper() -> Grid {
        let thetas: Vec<f64> = (2..=17).map(|k| 10.0 * k as f64).collect();
        Grid {
            b: vec![90.0],
            h: vec![90.0, 135.0],
            theta1: thetas.clone(),
            theta2: thetas.clone(),
            theta3: thetas,
            theta_v: (0..18).map(|k| 10.0 + 20.0 * k as f64).collect(),
            x_v: vec![27.0, 45.0, 63.0],
            y_v: vec![36.0, 54.0, 72.0, 90.0, 108.0],
        }
    }

    /// The axes in index order (b varies slowest, y_v fastest), with their field names.
    pub fn axes(&self) -> [(&'static str, &[f64]); 8] {
        [
            ("b", &self.b),
            ("h", &self.h),
            ("theta1", &self.theta1),
            ("theta2", &self.theta2),
            ("theta3", &self.theta3),
            ("theta_v", &self.theta_v),
            ("x_v", &self.x_v),
            ("y_v", &self.y_v),
        ]
    }

    /// Every axis lists 1 to [`MAX_AXIS_VALUES`] finite values without repeats; the grid holds
    /// at most [`MAX_GRID_DESIGNS`]. Designs that break docs/model.md §1 are allowed: the sweep
    /// records them as invalid.
    pub fn validate(&self) -> Result<(), FieldError> {
        let err = |field: String, rule: String| Err(FieldError::new(field, rule));
        let mut len: u64 = 1;
        for (name, axis) in self.axes() {
            if axis.is_empty() || axis.len() > MAX_AXIS_VALUES {
                return err(name.into(), format!("must list 1 to {MAX_AXIS_VALUES} values (got {})", axis.len()));
            }
            if let Some(i) = axis.iter().position(|v| !v.is_finite()) {
                return err(format!("{name}[{i}]"), "must be a finite number".into());
            }
            // A repeated value would analyse the same design under two indexes.
            let mut order: Vec<usize> = (0..axis.len()).collect();
            order.sort_by(|&a, &b| axis[a].total_cmp(&axis[b]).then(a.cmp(&b)));
            if let Some(w) = order.windows(2).find(|w| axis[w[0]] == axis[w[1]]) {
                return err(format!("{name}[{}]", w[1]), format!("repeats the value {}", num(axis[w[1]])));
            }
            len = match len.checked_mul(axis.len() as u64) {
                Some(n) if n <= MAX_GRID_DESIGNS => n,
                _ => return err(name.into(), format!("the grid may hold at most {MAX_GRID_DESIGNS} designs")),
            };
        }
        Ok(())
    }

    /// Number of designs (the product of the axis lengths).
    pub fn len(&self) -> u64 {
        self.axes().iter().map(|(_, a)| a.len() as u64).product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Refuses a grid of more than `max` designs, naming `grid` (checked before the fields:
    /// it is the whole grid's size that breaks it, not the last field's).
    ///
    /// ```
    /// use origami_crawl::sweep::Grid;
    /// assert!(Grid::paper().within(Grid::paper().len()).is_ok());
    /// assert_eq!(Grid::paper().within(1000).unwrap_err().path, "grid");
    /// ```
    pub fn within(&self, max: u64) -> Result<(), FieldError> {
        let designs = self.axes().iter().fold(1u64, |n, (_, a)| n.saturating_mul(a.len() as u64));
        if designs > max {
            let held = if designs == u64::MAX { "more than 2^64".to_string() } else { designs.to_string() };
            return Err(FieldError::new(
                "grid",
                format!("at most {max} designs are swept at a time (the grid holds {held})"),
            ));
        }
        Ok(())
    }

    /// The design with this index, by mixed radix over [`Grid::axes`] (y_v fastest); None past
    /// the end.
    pub fn design(&self, index: u64) -> Option<Design> {
        if index >= self.len() {
            return None;
        }
        let mut v = [0.0; 8];
        let mut rest = index;
        for (slot, (_, axis)) in v.iter_mut().zip(self.axes()).rev() {
            let n = axis.len() as u64;
            *slot = axis[(rest % n) as usize];
            rest /= n;
        }
        Some(Design { b: v[0], h: v[1], theta1: v[2], theta2: v[3], theta3: v[4], theta_v: v[5], x_v: v[6], y_v: v[7] })
    }

    /// The canonical JSON of the grid: what identifies a sweep's grid in the store.
    pub fn spec_json(&self) -> String {
        serde_json::to_string(self).expect("a grid of finite numbers serialises")
    }
}

/// Why a design has no crawl: a failure of the analysis, or a design that breaks docs/model.md §1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FailureCode {
    CannotStand,
    FacetCollision,
    NoAnchor,
    /// A solver did not converge: numerics, not physics.
    Numerical,
    /// The model panicked on this design (a bug): the sweep recorded it and went on.
    ModelError,
    Invalid,
}

// A model failure's code has the failure's name (`Failure::name`; the test below holds them together).
api_names!(FailureCode(self) {
    CannotStand => "cannot_stand",
    FacetCollision => "facet_collision",
    NoAnchor => "no_anchor",
    Numerical => "numerical",
    ModelError => "model_error",
    Invalid => "invalid",
});

impl From<Failure> for FailureCode {
    fn from(f: Failure) -> FailureCode {
        match f.kind() {
            FailureKind::CannotStand => FailureCode::CannotStand,
            FailureKind::FacetCollision => FailureCode::FacetCollision,
            FailureKind::NoAnchor => FailureCode::NoAnchor,
            FailureKind::Numerical => FailureCode::Numerical,
        }
    }
}

/// What the sweep stores of one design. Path metrics are present only for valid designs (a
/// failed analysis has no deflation path to measure); `n_change` is absent only for designs
/// that were not analysed (invalid). Every number is finite.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct DesignRecord {
    /// Position in the grid ([`Grid::design`]).
    pub index: u64,
    pub design: Design,
    /// No failure of any kind.
    pub valid: bool,
    pub failure: Option<FailureCode>,
    /// Why the sheet could not stand, for that failure.
    pub failure_cause: Option<StandError>,
    /// β (degrees) where an analysis failure showed.
    pub failure_beta: Option<f64>,
    /// The broken docs/model.md §1 condition of an invalid design ([`crate::model::design::DesignError::code`]),
    /// or a model error's message.
    pub error: Option<String>,
    /// Valid, and the deflation path is long enough to count as crawling.
    pub crawls: bool,
    pub class: Option<Class>,
    pub n_change: Option<u32>,
    /// How often the anchor (the contact that sticks) changes on the slow unfold; absent where
    /// `n_change` is.
    pub n_anchor_change: Option<u32>,
    #[serde(rename = "L_mm")]
    pub l_mm: Option<f64>,
    #[serde(rename = "kappa_T_deg")]
    pub kappa_t_deg: Option<f64>,
    #[serde(rename = "L_min_mm")]
    pub l_min_mm: Option<f64>,
    #[serde(rename = "L_T_mm")]
    pub l_t_mm: Option<f64>,
    pub alpha_deg: Option<f64>,
    pub modes: Vec<Mode>,
}

impl DesignRecord {
    /// Analyses one design as the sweep does (validation, then the §7 analysis), after checking
    /// the options.
    pub fn of_design(index: u64, design: Design, options: &ModelOptions) -> Result<DesignRecord, FieldError> {
        options.validate().map_err(|e| e.within("options"))?;
        Ok(DesignRecord::of_checked(index, design, options, &analysis::analyze_validated))
    }

    /// [`DesignRecord::of_design`] with options already checked, by `analyze`. A panic in it is
    /// recorded as this design's `model_error`, with its message: one design's bug must not stop
    /// a sweep of millions.
    fn of_checked(index: u64, design: Design, options: &ModelOptions, analyze: &Analyzer) -> DesignRecord {
        let mut rec = DesignRecord {
            index,
            design,
            valid: false,
            failure: Some(FailureCode::Invalid),
            failure_cause: None,
            failure_beta: None,
            error: None,
            crawls: false,
            class: None,
            n_change: None,
            n_anchor_change: None,
            l_mm: None,
            kappa_t_deg: None,
            l_min_mm: None,
            l_t_mm: None,
            alpha_deg: None,
            modes: Vec::new(),
        };
        let sheet = match FlatSheet::new(&design) {
            Ok(sheet) => sheet,
            Err(e) => {
                rec.error = Some(e.code().to_string());
                return rec;
            }
        };
        let r = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| analyze(&sheet, options).report)) {
            Ok(r) => r,
            Err(payload) => {
                rec.failure = Some(FailureCode::ModelError);
                rec.error = Some(crate::error::panic_message(&*payload));
                return rec;
            }
        };
        rec.n_change = Some(r.n_change.min(u32::MAX as usize) as u32);
        rec.n_anchor_change = Some(r.n_anchor_change.min(u32::MAX as usize) as u32);
        rec.failure = r.failure.map(FailureCode::from);
        rec.failure_cause = r.failure_cause;
        rec.failure_beta = r.failure_beta.and_then(finite);
        rec.valid = r.failure.is_none();
        if rec.valid {
            rec.crawls = r.crawls;
            rec.class = r.class;
            rec.l_mm = finite(r.l_mm);
            rec.kappa_t_deg = finite(r.kappa_t_deg);
            rec.l_min_mm = finite(r.l_min_mm);
            rec.l_t_mm = finite(r.l_t_mm);
            rec.alpha_deg = finite(r.alpha_deg);
            rec.modes = r.modes;
        }
        rec
    }

    pub fn has_mode(&self, kind: ModeKind) -> bool {
        self.modes.iter().any(|m| m.kind == kind)
    }
}

/// Most designs one call of [`analyze_chunk`] takes (a chunk's records sit in memory).
pub const MAX_CHUNK: u64 = 1 << 20;

/// The one-design analysis a sweep runs: the model's (`analysis::analyze_validated`), or a stand-in that
/// tests use to inject a fault.
pub type Analyzer = dyn Fn(&FlatSheet, &ModelOptions) -> analysis::Analysis + Sync;

/// Analyses the designs `range` of the grid (clipped to it; at most [`MAX_CHUNK`]) in parallel
/// on the current rayon pool, after checking the grid and the options. The records come back
/// in index order.
pub fn analyze_chunk(grid: &Grid, range: Range<u64>, options: &ModelOptions) -> Result<Vec<DesignRecord>, FieldError> {
    analyze_chunk_with(grid, range, options, &analysis::analyze_validated)
}

/// [`analyze_chunk`] with another analysis (for fault injection).
pub fn analyze_chunk_with(
    grid: &Grid,
    range: Range<u64>,
    options: &ModelOptions,
    analyze: &Analyzer,
) -> Result<Vec<DesignRecord>, FieldError> {
    grid.validate().map_err(|e| e.within("grid"))?;
    options.validate().map_err(|e| e.within("options"))?;
    let end = range.end.min(grid.len());
    if end.saturating_sub(range.start) > MAX_CHUNK {
        return Err(FieldError::new("range", format!("at most {MAX_CHUNK} designs at a time")));
    }
    Ok(analyze_checked(grid, range.start..end, options, analyze, &AtomicBool::new(false)))
}

/// [`analyze_chunk_with`] for a grid and options already checked, a range inside the grid.
/// Once `halt` is set the designs left are skipped: the records are then not the chunk's.
pub(crate) fn analyze_checked(
    grid: &Grid,
    range: Range<u64>,
    options: &ModelOptions,
    analyze: &Analyzer,
    halt: &AtomicBool,
) -> Vec<DesignRecord> {
    (range.start..range.end.max(range.start))
        .into_par_iter()
        .filter_map(|i| {
            if halt.load(Ordering::Relaxed) {
                None
            } else {
                grid.design(i).map(|d| DesignRecord::of_checked(i, d, options, analyze))
            }
        })
        .collect()
}

/// One deterministic slice of a sweep: the chunks whose number c has c mod count = index − 1.
/// `index` is 1-based (1 ≤ index ≤ count), as batch-scheduler array jobs number their tasks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl Shard {
    /// The whole grid.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Most shards a sweep may be cut into.
    pub const MAX_COUNT: u32 = 100_000;

    pub fn new(index: u32, count: u32) -> Result<Shard, String> {
        if count == 0 || index == 0 || index > count || count > Shard::MAX_COUNT {
            return Err(format!("must be I/N with 1 ≤ I ≤ N ≤ {} (got {index}/{count})", Shard::MAX_COUNT));
        }
        Ok(Shard { index, count })
    }

    /// Does this slice own chunk `chunk`?
    pub fn owns(self, chunk: u64) -> bool {
        chunk % self.count as u64 == (self.index - 1) as u64
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    /// "I/N", 1-based.
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("must be I/N with whole numbers 1 ≤ I ≤ N (got {})", crate::error::quote(s));
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let i: u32 = i.trim().parse().map_err(|_| bad())?;
        let n: u32 = n.trim().parse().map_err(|_| bad())?;
        Shard::new(i, n)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// What one sweep computes: a grid cut into chunks, and the slice of chunks this run owns.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub grid: Grid,
    pub shard: Shard,
    pub chunk_size: u64,
}

impl Plan {
    pub fn new(grid: Grid, shard: Shard) -> Plan {
        Plan { grid, shard, chunk_size: DEFAULT_CHUNK_SIZE }
    }

    /// Other chunks (tests; finer resumption), clamped to 1..=[`MAX_CHUNK`].
    pub fn with_chunk_size(mut self, chunk_size: u64) -> Plan {
        self.chunk_size = chunk_size.clamp(1, MAX_CHUNK);
        self
    }

    /// Chunks of the whole grid (every shard's).
    pub fn n_chunks(&self) -> u64 {
        self.grid.len().div_ceil(self.chunk_size)
    }

    /// The design indexes of chunk `chunk`.
    pub fn chunk_range(&self, chunk: u64) -> Range<u64> {
        let start = chunk * self.chunk_size;
        start..(start + self.chunk_size).min(self.grid.len())
    }

    /// How many designs chunk `chunk` holds.
    pub fn chunk_len(&self, chunk: u64) -> u64 {
        let r = self.chunk_range(chunk);
        r.end.saturating_sub(r.start)
    }

    /// This slice's chunks, in increasing order.
    pub fn chunks(&self) -> impl Iterator<Item = u64> + use<> {
        (self.shard.index as u64 - 1..self.n_chunks()).step_by(self.shard.count as usize)
    }

    /// Designs in this slice.
    pub fn designs(&self) -> u64 {
        self.chunks().map(|c| self.chunk_len(c)).sum()
    }
}

/// Failures by kind ("invalid" = breaks docs/model.md §1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct FailureCounts {
    pub cannot_stand: u64,
    pub facet_collision: u64,
    pub no_anchor: u64,
    pub numerical: u64,
    pub model_error: u64,
    pub invalid: u64,
}

/// Cannot-stand failures by cause.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CauseCounts {
    pub no_stable_facet: u64,
    pub vertex_down: u64,
    pub pouch_side_down: u64,
}

/// Crawling designs by class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ClassCounts {
    pub straight_only: u64,
    pub turn_only: u64,
    pub straight_and_turn: u64,
    pub left_and_right: u64,
    pub two_straight_directions: u64,
    pub three_modes: u64,
}

/// The counts of a sweep (or of any set of records).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Counts {
    pub designs: u64,
    /// Designs with no failure of any kind.
    pub valid: u64,
    /// Valid designs that crawl.
    pub crawl: u64,
    /// Crawling designs with a class: those that change contact at most twice (docs/model.md §7).
    pub classified: u64,
    pub failures: FailureCounts,
    pub cannot_stand_causes: CauseCounts,
    pub classes: ClassCounts,
}

impl Counts {
    pub fn add(&mut self, r: &DesignRecord) {
        self.designs += 1;
        self.valid += r.valid as u64;
        self.crawl += (r.valid && r.crawls) as u64;
        self.classified += r.class.is_some() as u64;
        if let Some(f) = r.failure {
            *self.failure_mut(f) += 1;
        }
        if let Some(cause) = r.failure_cause {
            *self.cause_mut(cause) += 1;
        }
        if let Some(c) = r.class {
            *self.class_mut(c) += 1;
        }
    }

    pub fn of<'a>(records: impl IntoIterator<Item = &'a DesignRecord>) -> Counts {
        let mut counts = Counts::default();
        records.into_iter().for_each(|r| counts.add(r));
        counts
    }

    pub fn failure_mut(&mut self, f: FailureCode) -> &mut u64 {
        let c = &mut self.failures;
        match f {
            FailureCode::CannotStand => &mut c.cannot_stand,
            FailureCode::FacetCollision => &mut c.facet_collision,
            FailureCode::NoAnchor => &mut c.no_anchor,
            FailureCode::Numerical => &mut c.numerical,
            FailureCode::ModelError => &mut c.model_error,
            FailureCode::Invalid => &mut c.invalid,
        }
    }

    pub fn cause_mut(&mut self, cause: StandError) -> &mut u64 {
        let c = &mut self.cannot_stand_causes;
        match cause {
            StandError::NoStableFacet => &mut c.no_stable_facet,
            StandError::VertexDown => &mut c.vertex_down,
            StandError::PouchSideDown => &mut c.pouch_side_down,
        }
    }

    pub fn class_mut(&mut self, class: Class) -> &mut u64 {
        let c = &mut self.classes;
        match class {
            Class::StraightOnly => &mut c.straight_only,
            Class::TurnOnly => &mut c.turn_only,
            Class::StraightAndTurn => &mut c.straight_and_turn,
            Class::LeftAndRight => &mut c.left_and_right,
            Class::TwoStraightDirections => &mut c.two_straight_directions,
            Class::ThreeModes => &mut c.three_modes,
        }
    }
}

/// What `origami-crawl sweep` prints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub sweep_id: i64,
    #[serde(flatten)]
    pub counts: Counts,
    /// Designs analysed by this run (less than `designs` when it resumed a sweep).
    pub computed: u64,
    /// Wall time of this run, seconds.
    pub seconds: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_failure_keeps_its_name_as_a_code() {
        for f in [
            Failure::CannotStand(StandError::VertexDown),
            Failure::FacetCollision,
            Failure::NoAnchor,
            Failure::Numerical,
        ] {
            assert_eq!(FailureCode::from(f).name(), f.name(), "{f:?}");
        }
    }
}
