//! The design atlas: what one design can do robustly, stored beside a sweep so that a search
//! starts from the sheets whose windows cover what its target asks for, and so that a user can
//! ask a sweep for "sheets that go straight and also turn left at R ≤ 80 mm".
//!
//! A design's entry comes from the search's own primitives ([`Context::tables`]: one
//! analysis per friction ratio of the box) under the atlas's [`AtlasSpec`], and keeps, for
//! each turn-rate bin of 1° per cycle, the robust window with the longest worst-case step and
//! the one whose turn moves least between the box's scenarios. A window is robust when in every
//! scenario it keeps its sense of turn, or stays straight by the paper's curvature rule
//! (`analysis.straight_kappa_per_mm`). Two windows per bin keep the entry to a few hundred
//! bytes while the search still sees both what goes furthest and what is steadiest.

use super::job::{Job, Uncertainty};
use super::search::{Context, Libraries};
use super::turns::{MIN_TURN_RAD, radius_of};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use serde::{Deserialize, Serialize};

/// What an atlas is computed under besides the sweep's model options: the uncertainty box and
/// the β range and narrowest window of the search's grid. The default is a default job's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AtlasSpec {
    pub uncertainty: Uncertainty,
    pub beta_range: [f64; 2],
    pub min_window_deg: f64,
}

impl Default for AtlasSpec {
    fn default() -> AtlasSpec {
        let job = Job::new(vec![[0.0, 0.0], [100.0, 0.0]], 8.0);
        AtlasSpec::of(&job).expect("a default job has an uncertainty box")
    }
}

impl AtlasSpec {
    /// The spec a job's search would see its designs under (None: a nominal job, no box).
    pub fn of(job: &Job) -> Option<AtlasSpec> {
        Some(AtlasSpec {
            uncertainty: job.uncertainty?,
            beta_range: job.beta_range,
            min_window_deg: job.min_window_deg,
        })
    }

    /// The key an atlas is stored under with its sweep's options and model version.
    pub fn key(&self) -> String {
        serde_json::to_string(self).expect("a spec serialises")
    }

    /// The job whose search context computes entries: its target is never used.
    fn job(&self, options: &ModelOptions) -> Job {
        let mut job = Job::new(vec![[0.0, 0.0], [100.0, 0.0]], 8.0);
        job.uncertainty = Some(self.uncertainty);
        job.beta_range = self.beta_range;
        job.min_window_deg = self.min_window_deg;
        job.options = options.clone();
        job
    }
}

/// One robust window of a design, degrees and mm per cycle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct AtlasWindow {
    pub beta_min: f64,
    pub beta_max: f64,
    /// The COM's step per cycle at nominal, mm.
    pub step_mm: f64,
    /// The heading's change per cycle at nominal, degrees (CCW positive).
    pub turn_deg: f64,
    /// The loosest radius of its turn over the box's scenarios, mm; None: straight in every one.
    pub radius_mm: Option<f64>,
    /// Its shortest step over the scenarios, mm.
    pub step_min_mm: f64,
    /// How far its turn per cycle moves from nominal in the worst scenario, degrees.
    pub turn_spread_deg: f64,
}

/// What a design can do robustly in the atlas's box.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct AtlasEntry {
    /// The tightest radius it turns left at in every scenario, mm (None: no robust left turn).
    pub left_radius_mm: Option<f64>,
    pub right_radius_mm: Option<f64>,
    /// The longest step, mm per cycle, of a window that goes straight in every scenario.
    pub straight_step_mm: Option<f64>,
    /// Per bin of turn rate, the window of longest worst-case step and the steadiest one,
    /// ordered by turn.
    pub windows: Vec<AtlasWindow>,
}

/// Width of a turn-rate bin, degrees per cycle: a storage resolution, finer than the spread a
/// box of ±10% friction gives a turning window.
const BIN_DEG: f64 = 1.0;

impl AtlasEntry {
    /// The tightest radius, mm, of its robust windows in the sense of `turn` whose turn per
    /// cycle moves from nominal by at most the share `spread` (the rule of
    /// [`super::turns::Turns::tightest`]).
    pub fn tightest(&self, turn: f64, spread: f64) -> Option<f64> {
        self.windows
            .iter()
            .filter(|w| w.turn_deg * turn > 0.0 && w.turn_spread_deg <= spread * w.turn_deg.abs())
            .filter_map(|w| w.radius_mm)
            .min_by(f64::total_cmp)
    }

    /// The entry of one design under `options` and `spec`; None where the design cannot be
    /// made (the default fabrication limits), is invalid or has no window that holds.
    pub fn of(design: &Design, options: &ModelOptions, spec: &AtlasSpec) -> Option<AtlasEntry> {
        let job = spec.job(options);
        if design.validate().is_err() || !job.fabrication.allows(design) {
            return None;
        }
        let cx = Context::new(&job);
        let (libraries, _) = cx.tables(design);
        let entry = AtlasEntry::from_libraries(&cx, &libraries?, options.analysis.straight_kappa_per_mm);
        (!entry.windows.is_empty()).then_some(entry)
    }

    fn from_libraries(cx: &Context, libraries: &Libraries, straight_kappa: f64) -> AtlasEntry {
        let mut robust: Vec<AtlasWindow> = Vec::new();
        for (w, window) in libraries.nominal.windows().iter().enumerate() {
            let mut all = vec![(window.step, window.turn)];
            let moved: Option<Vec<_>> = cx.moved(libraries, w).collect();
            let Some(moved) = moved else { continue };
            all.extend(moved);
            let straight = all.iter().all(|(step, turn)| 1.0 / radius_of(*step, *turn) < straight_kappa);
            let kept_sense = window.turn.abs() >= MIN_TURN_RAD && all.iter().all(|(_, t)| t * window.turn > 0.0);
            if !(kept_sense || straight) {
                continue;
            }
            // Straight in every scenario, else a turn that keeps its sense: its loosest radius.
            let radius = (!straight).then(|| all.iter().map(|(s, t)| radius_of(*s, *t)).fold(0.0, f64::max));
            robust.push(AtlasWindow {
                beta_min: window.beta_min,
                beta_max: libraries.nominal.beta_max(w),
                step_mm: window.step.norm(),
                turn_deg: window.turn.to_degrees(),
                radius_mm: radius,
                step_min_mm: all.iter().map(|(s, _)| s.norm()).fold(f64::INFINITY, f64::min),
                turn_spread_deg: all.iter().map(|(_, t)| (t - window.turn).abs()).fold(0.0, f64::max).to_degrees(),
            });
        }
        let tightest = |left: bool| {
            robust.iter().filter(|w| (w.turn_deg > 0.0) == left).filter_map(|w| w.radius_mm).min_by(f64::total_cmp)
        };
        let straight_step_mm =
            robust.iter().filter(|w| w.radius_mm.is_none()).map(|w| w.step_min_mm).max_by(f64::total_cmp);
        AtlasEntry {
            left_radius_mm: tightest(true),
            right_radius_mm: tightest(false),
            straight_step_mm,
            windows: keep_per_bin(robust),
        }
    }

    /// The tightest robust radius either way, mm: what a listing orders by.
    pub fn robust_radius_mm(&self) -> Option<f64> {
        [self.left_radius_mm, self.right_radius_mm].into_iter().flatten().min_by(f64::total_cmp)
    }

    /// How many of `needs` (signed curvatures, 1/mm, CCW positive) the entry's robust windows
    /// cover: a curvature is covered when a window of its sense turns as tightly and one as
    /// loosely, or, under the straight rule's curvature, when a window goes straight.
    pub fn covers(&self, needs: &[f64], straight_kappa: f64) -> usize {
        let kappa = |w: &AtlasWindow| w.radius_mm.map_or(0.0, |r| w.turn_deg.signum() / r);
        let range = |left: bool| {
            let side = self.windows.iter().filter(|w| w.radius_mm.is_some() && (w.turn_deg > 0.0) == left).map(kappa);
            side.fold(None, |acc: Option<(f64, f64)>, k| {
                Some(acc.map_or((k.abs(), k.abs()), |(lo, hi)| (lo.min(k.abs()), hi.max(k.abs()))))
            })
        };
        let (left, right) = (range(true), range(false));
        needs
            .iter()
            .filter(|&&k| {
                if k.abs() < straight_kappa {
                    self.straight_step_mm.is_some()
                } else {
                    (if k > 0.0 { left } else { right }).is_some_and(|(lo, hi)| (lo..=hi).contains(&k.abs()))
                }
            })
            .count()
    }
}

/// What a job's search asks an atlas for: designs inside its bounds that turn each way the
/// target does at the radius its sharpest stretch of that sense asks for (None: it does not turn
/// that way), and go straight; `seed` shuffles designs that do as much.
#[derive(Clone, Debug, PartialEq)]
pub struct AtlasWants {
    /// Each design parameter's range, in [`super::job::PARAMETERS`] order.
    pub ranges: [[f64; 2]; 8],
    pub left_radius_mm: Option<f64>,
    pub right_radius_mm: Option<f64>,
    /// The signed curvatures the target asks for (1/mm, CCW positive), which
    /// [`AtlasEntry::covers`] ranks the candidates by.
    pub needs: Vec<f64>,
    pub seed: u64,
}

/// Stored designs a search starts from, from an atlas.
pub const MAX_ATLAS_SEEDS: usize = super::MAX_SEEDS;

impl AtlasWants {
    pub fn of(job: &Job) -> AtlasWants {
        let needs = Context::new(job).needs;
        let straight = job.options.analysis.straight_kappa_per_mm;
        let radius = |left: bool| {
            needs
                .iter()
                .filter(|k| k.abs() >= straight && (**k > 0.0) == left)
                .map(|k| 1.0 / k.abs())
                .min_by(f64::total_cmp)
        };
        AtlasWants {
            ranges: job.bounds.ranges(),
            left_radius_mm: radius(true),
            right_radius_mm: radius(false),
            needs,
            seed: job.seed,
        }
    }

    /// The designs to start from among an atlas's `candidates` (in the store's order): those
    /// whose windows cover most of the target's curvatures first, ties in the given order.
    pub fn draw(&self, candidates: Vec<(Design, AtlasEntry)>, straight_kappa: f64) -> Vec<Design> {
        let mut ranked: Vec<(usize, Design)> =
            candidates.into_iter().map(|(d, e)| (e.covers(&self.needs, straight_kappa), d)).collect();
        ranked.sort_by_key(|(covered, _)| std::cmp::Reverse(*covered));
        ranked.into_iter().take(MAX_ATLAS_SEEDS).map(|(_, d)| d).collect()
    }
}

/// For each sense the target turns in, the atlas sheet a job's suggestions name
/// ([`super::Capability::consider_atlas`]): one that turns that way robustly, and steadily
/// enough for what follows the bend, as tightly as the bend asks, the nearest to the job's
/// bounds (the least to widen); else the tightest. Only sheets the job's fabrication limits
/// allow count (an atlas holds the default limits'). A radius is of the windows the atlas keeps,
/// so the sheet's own may be tighter.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AtlasReach {
    /// Left, then right: the design and its tightest steady robust radius, mm (None where the
    /// target does not turn that way, or no sheet does).
    pub sheets: [Option<(Design, f64)>; 2],
}

/// What a store gives one sense of [`AtlasReach`]: sheets whose tightest robust turn is as
/// tight as the bend asks ([`AtlasReach::needed`]), loosest first, and the tightest sheets.
pub struct ReachCandidates {
    pub enough: Vec<(Design, AtlasEntry)>,
    pub tightest: Vec<(Design, AtlasEntry)>,
}

impl AtlasReach {
    /// The target's bends, left then right ([`super::capability::bends`]).
    fn bends(job: &Job) -> [Option<super::capability::Bend>; 2] {
        super::capability::bends(&job.target.points, job.tolerance_mm)
    }

    /// The radii the bends ask for, left then right, that a store filters on.
    pub fn needed(job: &Job) -> [Option<f64>; 2] {
        Self::bends(job).map(|b| b.map(|b| b.needed_radius_mm))
    }

    pub fn of(job: &Job, senses: [ReachCandidates; 2]) -> AtlasReach {
        let ranges = job.bounds.ranges();
        // How far outside the bounds: each parameter's overshoot over its valid range's width.
        let outside = |d: &Design| -> f64 {
            ranges
                .iter()
                .zip(super::job::parameter_values(d))
                .zip(super::job::PARAMETER_RANGES)
                .map(|(([lo, hi], v), (valid_lo, valid_hi))| (lo - v).max(v - hi).max(0.0) / (valid_hi - valid_lo))
                .sum()
        };
        let tol = job.tolerance_mm;
        let mut sheets = [None, None];
        for ((sheet, c), (bend, turn)) in
            sheets.iter_mut().zip(senses).zip(Self::bends(job).into_iter().zip([1.0, -1.0]))
        {
            let Some(bend) = bend else { continue };
            let (spread, needed) = (bend.allowed_spread(tol), bend.needed_radius_mm);
            // Of the windows the atlas keeps (two a turn-rate bin): at least the sheet's own.
            let steady = |(d, e): (Design, AtlasEntry)| {
                job.fabrication.allows(&d).then(|| e.tightest(turn, spread)).flatten().map(|r| (d, r))
            };
            let nearest = c
                .enough
                .into_iter()
                .filter_map(steady)
                .filter(|(_, r)| *r <= needed)
                .min_by(|a, b| outside(&a.0).total_cmp(&outside(&b.0)));
            *sheet = nearest.or_else(|| c.tightest.into_iter().filter_map(steady).min_by(|a, b| a.1.total_cmp(&b.1)));
        }
        AtlasReach { sheets }
    }
}

/// Of each bin's windows, the one of longest worst-case step and the one of least spread (one
/// window when they are the same), ties to the lower β.
fn keep_per_bin(mut robust: Vec<AtlasWindow>) -> Vec<AtlasWindow> {
    let bin = |w: &AtlasWindow| (w.turn_deg / BIN_DEG).floor() as i64;
    robust.sort_by(|a, b| {
        bin(a).cmp(&bin(b)).then(a.beta_min.total_cmp(&b.beta_min)).then(a.beta_max.total_cmp(&b.beta_max))
    });
    let mut kept = Vec::new();
    for group in robust.chunk_by(|a, b| bin(a) == bin(b)) {
        let longest = group
            .iter()
            .max_by(|a, b| a.step_min_mm.total_cmp(&b.step_min_mm).then(b.beta_min.total_cmp(&a.beta_min)))
            .expect("a group is not empty");
        let steadiest =
            group.iter().min_by(|a, b| a.turn_spread_deg.total_cmp(&b.turn_spread_deg)).expect("a group is not empty");
        kept.push(*longest);
        if steadiest != longest {
            kept.push(*steadiest);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design_i() -> Design {
        Design::PAPER_I
    }
    fn design_ii() -> Design {
        Design::PAPER_II
    }

    #[test]
    fn design_ii_goes_straight_robustly_and_design_i_turns() {
        let spec = AtlasSpec::default();
        let options = ModelOptions::default();
        let ii = AtlasEntry::of(&design_ii(), &options, &spec).expect("design II has robust windows");
        assert!(ii.straight_step_mm.is_some_and(|s| s > 5.0), "{ii:?}");
        let i = AtlasEntry::of(&design_i(), &options, &spec).expect("design I has robust windows");
        assert!(i.right_radius_mm.is_some(), "{i:?}");
        for entry in [&i, &ii] {
            // Every window is robust one way or the other, and the summary is the windows'.
            assert!(entry.windows.iter().all(|w| w.step_min_mm <= w.step_mm + 1e-12 && w.turn_spread_deg >= 0.0));
            assert_eq!(
                entry.left_radius_mm,
                entry.windows.iter().filter(|w| w.turn_deg > 0.0).filter_map(|w| w.radius_mm).min_by(f64::total_cmp)
            );
        }
    }

    #[test]
    fn a_design_that_cannot_be_made_has_no_entry() {
        let mut d = design_ii();
        d.x_v = 0.2;
        assert_eq!(AtlasEntry::of(&d, &ModelOptions::default(), &AtlasSpec::default()), None);
    }

    #[test]
    fn each_bin_keeps_its_longest_and_its_steadiest_window() {
        let w = |lo: f64, turn: f64, step_min: f64, spread: f64| AtlasWindow {
            beta_min: lo,
            beta_max: 180.0,
            step_mm: step_min,
            turn_deg: turn,
            radius_mm: None,
            step_min_mm: step_min,
            turn_spread_deg: spread,
        };
        let kept = keep_per_bin(vec![
            w(130.0, 0.2, 5.0, 0.1),
            w(140.0, 0.5, 9.0, 0.3),
            w(150.0, 0.7, 7.0, 0.05),
            w(120.0, 2.5, 3.0, 0.2),
        ]);
        assert_eq!(kept.iter().map(|k| k.beta_min).collect::<Vec<_>>(), [140.0, 150.0, 120.0]);
    }
}
