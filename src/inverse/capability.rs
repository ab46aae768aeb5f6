//! What an answer would take: the tightest radius the target asks for, the tightest robust turns
//! of the answer's sheet and of every sheet the search saw, the tolerance at which the answer is
//! robust, the largest uncertainty box it holds in, and sentences a user can act on.
//!
//! The box is found on the answer itself, by bisection over exact runs: no new search.

use super::atlas::AtlasReach;
use super::budget::{Meter, Stop};
use super::job::{Bounds, Job, PARAMETER_RANGES, PARAMETERS, Uncertainty, parameter_values};
use super::refine::{Verified, judged_in};
use super::robust::{Scenario, scenarios};
use super::search::Context;
use super::target::Polyline;
use crate::error::num;
use crate::model::design::Design;
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A bend of the target: the largest radius a path of constant curvature can turn it with and
/// stay within the tolerance, where it is, and how far it turns (degrees, CCW positive).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Bend {
    pub needed_radius_mm: f64,
    pub at: [f64; 2],
    pub turn_deg: f64,
    /// The target's length after the bend, mm.
    pub rest_mm: f64,
}

impl Bend {
    /// The largest relative error of a turn per cycle that this bend allows: a turn off by a
    /// share ε leaves the heading off by ε·Θ, which the rest of the target turns into a drift
    /// of ε·Θ·rest, at most the tolerance.
    pub fn allowed_spread(&self, tol: f64) -> f64 {
        let drift = self.turn_deg.abs().to_radians() * self.rest_mm;
        if drift > 0.0 { tol / drift } else { f64::INFINITY }
    }
}

/// The sharpest bend of a target each way, left then right (None where it never turns that way).
///
/// A stretch of the target that turns by Θ (< 180°) about a radius R0 (its arc length over the
/// turn between its first and last vertex, half of each end vertex's turn left out), is followed within `tol` by an arc of radius R tangent to its legs moved outward by
/// δ: the arc's middle lies (R − R0)(sec(Θ/2) − 1) − δ·sec(Θ/2) inside the target's, and
/// the best δ makes both δ, so the error is (R − R0)·tan²(Θ/4). The largest radius within the
/// tolerance is R0 + tol / tan²(Θ/4); from Θ = 180° on (a U-turn, a loop) the legs are
/// parallel and it is R0 + tol. Every run of vertices that turn the same way is such a
/// stretch; a bend's radius is the least over the runs.
///
/// ```
/// use origami_crawl::inverse::capability::bends;
/// // A right angle to the right, tolerance 8 mm: tan²(22.5°) = 0.172, so 8 / 0.172 = 46.6 mm.
/// let [left, right] = bends(&[[0.0, 0.0], [200.0, 0.0], [200.0, -200.0]], 8.0);
/// assert!(left.is_none());
/// let right = right.unwrap();
/// assert!((right.needed_radius_mm - 46.63).abs() < 0.01 && right.at == [200.0, 0.0] && right.turn_deg == -90.0);
/// // 200 mm after a quarter turn: a turn per cycle 2.5% off drifts 8 mm.
/// assert!((right.allowed_spread(8.0) - 8.0 / (std::f64::consts::FRAC_PI_2 * 200.0)).abs() < 1e-12);
/// ```
pub fn bends(points: &[[f64; 2]], tol: f64) -> [Option<Bend>; 2] {
    let mut pts: Vec<Vector2<f64>> = Vec::with_capacity(points.len());
    for p in points {
        let p = Vector2::new(p[0], p[1]);
        if pts.last().is_none_or(|q: &Vector2<f64>| (p - q).norm() > 1e-9) {
            pts.push(p);
        }
    }
    let line = Polyline::new(pts.clone());
    let length = line.length();
    // Each interior vertex's turn (radians, CCW positive) and arc length.
    let mut s = 0.0;
    let mut turns: Vec<(f64, f64)> = Vec::new();
    for w in pts.windows(3) {
        let (a, b) = (w[1] - w[0], w[2] - w[1]);
        s += a.norm();
        turns.push((a.perp(&b).atan2(a.dot(&b)), s));
    }
    let mut best: [Option<Bend>; 2] = [None, None];
    for i in 0..turns.len() {
        let (phi, s_i) = turns[i];
        if phi.abs() < 1e-9 {
            continue;
        }
        let mut theta = 0.0;
        for &(phi_j, s_j) in &turns[i..] {
            if phi_j * phi < 0.0 {
                break;
            }
            theta += phi_j;
            let t = theta.abs();
            // The turn between the first and the last vertex: half of each end's is theirs (a
            // polygon inscribed in a circle of radius R turns by its vertices' angles over
            // sides of R times them).
            let between = t - 0.5 * (phi.abs() + phi_j.abs());
            let r0 = if s_j > s_i && between > 0.0 { (s_j - s_i) / between } else { 0.0 };
            let radius = r0 + tol / (0.25 * t.min(std::f64::consts::PI)).tan().powi(2);
            let side = &mut best[usize::from(phi < 0.0)];
            if side.is_none_or(|b| radius < b.needed_radius_mm) {
                let at = line.at(0.5 * (s_i + s_j));
                *side = Some(Bend {
                    needed_radius_mm: radius,
                    at: [at.x, at.y],
                    turn_deg: theta.to_degrees(),
                    rest_mm: length - s_j,
                });
            }
        }
    }
    best
}

/// How an answer stands against what the target asks, and what would make it hold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Capability {
    /// The largest radius with which a path can turn the target's sharpest bend and stay within
    /// the tolerance, mm ([`bends`]); null for a target that does not turn. The bend is the one
    /// the answer's sheet is furthest from turning (the sharper, if it turns neither way).
    pub needed_radius_mm: Option<f64>,
    /// That bend: where it is and how far it turns.
    pub bend: Option<Bend>,
    /// The tightest turn in that bend's sense that the answer's sheet makes robustly, mm: of its
    /// windows whose turn keeps its sense in every scenario of the job's box, and whose turn per
    /// cycle moves between the scenarios by no more than the bend allows
    /// ([`Bend::allowed_spread`]), the least of each window's loosest radius. Null if it makes
    /// none.
    pub tightest_robust_radius_mm: Option<f64>,
    /// The same, over every sheet the search scored inside the bounds.
    pub tightest_robust_radius_seen_mm: Option<f64>,
    /// The tolerance at which this answer is robust, mm: its worst case over the job's
    /// scenarios, each factor of the box alone and the fine step, rounded up to 0.01 mm (and a
    /// thousandth more, for another implementation's rounding).
    pub robust_at_tolerance_mm: Option<f64>,
    /// The largest box, the job's scaled by a factor in steps of a tenth up to twice it, in
    /// which the answer stays within the job's tolerance: checked at its corners and at each
    /// factor alone by exact runs. Null where it misses at nominal or at the fine step.
    pub holds_within: Option<Uncertainty>,
    /// What would make the answer hold, in sentences.
    pub suggestions: Vec<String>,
}

impl Capability {
    /// The figures in one sentence, for a person: what the target asks, what the sheets turn,
    /// the tolerance and the box the answer holds in.
    ///
    /// ```
    /// use origami_crawl::inverse::{Capability, Uncertainty};
    /// let c = Capability { needed_radius_mm: None, bend: None, tightest_robust_radius_mm: None, tightest_robust_radius_seen_mm: None,
    ///     robust_at_tolerance_mm: Some(4.5), holds_within: Some(Uncertainty { friction_ratio: [0.8, 1.2], beta_error_deg: 1.0 }), suggestions: vec![] };
    /// assert_eq!(c.summary(), "Robust at a tolerance of 4.5 mm; holds within μ90/μ0 ×0.8–×1.2 and β ±1°");
    /// ```
    pub fn summary(&self) -> String {
        let mm = |r: Option<f64>| r.map_or("none".to_string(), |r| format!("{r:.0} mm"));
        let mut parts = Vec::new();
        if let (Some(b), Some(r)) = (&self.bend, self.needed_radius_mm) {
            parts.push(format!(
                "The bend at ({:.0}, {:.0}) asks for a turn {} of {:.0} mm or less; the sheet turns {} robustly at {} (any sheet seen: {})",
                b.at[0],
                b.at[1],
                sense(b.turn_deg),
                r,
                sense(b.turn_deg),
                mm(self.tightest_robust_radius_mm),
                mm(self.tightest_robust_radius_seen_mm)
            ));
        }
        if let Some(t) = self.robust_at_tolerance_mm {
            parts.push(format!("Robust at a tolerance of {} mm", num(t)));
        }
        parts.push(match &self.holds_within {
            Some(u) => format!(
                "holds within μ90/μ0 ×{}–×{} and β ±{}°",
                num(u.friction_ratio[0]),
                num(u.friction_ratio[1]),
                num(u.beta_error_deg)
            ),
            None => "holds in no box (it misses at nominal or at the fine step)".into(),
        });
        parts.join("; ")
    }

    /// Adds what a stored atlas shows past the job's bounds. Where no sheet the search saw turns
    /// the bend robustly as tightly as it asks, and the atlas holds a buildable sheet outside the
    /// bounds that turns that way tighter than any seen, says which bounds to widen to take it in.
    pub fn consider_atlas(&mut self, job: &Job, reach: &AtlasReach) {
        let (Some(bend), Some(needed)) = (&self.bend, self.needed_radius_mm) else { return };
        let seen = self.tightest_robust_radius_seen_mm.unwrap_or(f64::INFINITY);
        let Some((design, radius)) = &reach.sheets[usize::from(bend.turn_deg < 0.0)] else { return };
        if seen <= needed || *radius >= seen || job.bounds.position(design).is_some() {
            return;
        }
        let widen: Vec<String> = PARAMETERS
            .iter()
            .zip(job.bounds.ranges())
            .zip(parameter_values(design))
            .filter(|((_, [lo, hi]), v)| v < lo || v > hi)
            .map(|((name, _), v)| format!("bounds.{name} to {}{}", num(v), unit(name)))
            .collect();
        self.suggestions.push(format!(
            "The stored atlas holds a sheet outside these bounds that turns {} robustly at {:.0} mm{}: widen {}",
            sense(bend.turn_deg),
            radius,
            if *radius <= needed { ", tight enough for the bend" } else { "" },
            widen.join(", ")
        ));
    }
}

/// Most exact runs the capability may take: the box's bisections.
pub const MAX_RUNS: u64 = 200;

/// The evaluations an answer's capability is given out of a budget of `evaluations`.
pub fn reserve(evaluations: u64) -> u64 {
    MAX_RUNS.min(evaluations / 10)
}

/// A box's factor steps: a tenth of the job's box, up to twice it.
const STEPS_PER_BOX: u32 = 10;
const MOST_STEPS: u32 = 2 * STEPS_PER_BOX;

/// The capability of a checked answer. `meter` bounds the exact runs (the box is the largest
/// checked when it runs out); a cancel leaves the box out.
pub fn assess(cx: &Context, fine: &Polyline, v: &Verified, meter: &Meter) -> Capability {
    let job = &cx.job;
    let tol = job.tolerance_mm;
    // The sheet's turns: one more set of analyses.
    let turns = match meter.reserve_final(cx.max_analyses()) {
        Ok(()) => cx.libraries(&v.design).0.map(|l| l.turns),
        Err(_) => None,
    };
    let [left, right] = bends(&job.target.points, tol);
    // Each bend's tightest robust turn, steady enough for what follows it: the sheet's, and the
    // tightest seen with the design that turns it.
    let sheet_turn = |b: &Bend| turns.as_ref().and_then(|t| t.tightest(b.turn_deg, b.allowed_spread(tol)));
    let seen_turn = |b: &Bend| cx.seen.tightest(b.turn_deg, b.allowed_spread(tol));
    // The bend the sheet is furthest from: the largest ratio of its radius to the one needed.
    let shortfall = |b: &Bend| sheet_turn(b).map_or(f64::INFINITY, |r| r / b.needed_radius_mm);
    let bend = [left, right]
        .into_iter()
        .flatten()
        .max_by(|a, b| shortfall(a).total_cmp(&shortfall(b)).then(b.needed_radius_mm.total_cmp(&a.needed_radius_mm)));
    let sheet_mm = bend.as_ref().and_then(sheet_turn);
    let seen = bend.as_ref().and_then(seen_turn);
    let sheet = FlatSheet::new(&v.design).ok();
    let boxes = sheet.as_ref().map(|sheet| Boxes::new(cx, fine, sheet, v, meter));
    let unit = job.uncertainty.unwrap_or_default();
    // The tolerance it is robust at: the job's box, each factor alone included.
    let robust_at = match &boxes {
        Some(b) => b
            .worst(&unit, f64::INFINITY)
            .ok()
            .map(|w| w.max(v.score))
            .filter(|w| w.is_finite())
            .map(|w| ((w + 1e-3) * 100.0).ceil() / 100.0),
        None => None,
    };
    let holds_within = boxes.as_ref().and_then(|b| b.largest(|k| unit_scaled(job, &unit, k, k)));
    let mut suggestions = Vec::new();
    let met = v.score <= tol;
    if let Some(b) = bend
        && let Some((seen_mm, seen_design)) = seen
        && seen_mm > b.needed_radius_mm
    {
        // Rounding the bend to a fillet of radius Rf asks for Rf + tol / tan²(Θ/4).
        let allowance = b.needed_radius_mm - stretch_radius(&b, tol);
        suggestions.push(format!(
            "No sheet the search saw turns {} robustly tighter than {:.0} mm, and the bend at ({:.0}, {:.0}) asks for {:.0} mm or less: round it to a radius of at least {:.0} mm",
            sense(b.turn_deg),
            seen_mm,
            b.at[0],
            b.at[1],
            b.needed_radius_mm,
            (seen_mm - allowance).max(0.0).ceil()
        ));
        suggestions.extend(widen(job, &cx.bounds, &seen_design, b.turn_deg));
    } else if let (Some(b), Some((seen_mm, _))) = (bend, seen)
        && !met
        && sheet_mm.is_none_or(|r| r > b.needed_radius_mm)
    {
        suggestions.push(format!(
            "A sheet the search saw turns {} robustly at {:.0} mm, tight enough for the bend at ({:.0}, {:.0}), but none was found that also follows the rest of the target: a larger budget.evaluations may find one",
            sense(b.turn_deg),
            seen_mm,
            b.at[0],
            b.at[1]
        ));
    }
    if !met {
        if let Some(r) = robust_at {
            suggestions.push(format!("A tolerance of {} mm is met robustly", num(r)));
        }
        if let Some(b) = &boxes {
            if let Some(f) =
                b.largest(|k| unit_scaled(job, &unit, k, STEPS_PER_BOX)).filter(|u| u.friction_ratio != [1.0, 1.0])
            {
                suggestions.push(format!(
                    "Met if the table's μ90/μ0 is known to ×{}–×{} (β to ±{}°)",
                    num(f.friction_ratio[0]),
                    num(f.friction_ratio[1]),
                    num(f.beta_error_deg)
                ));
            }
            if let Some(e) = b.largest(|k| unit_scaled(job, &unit, STEPS_PER_BOX, k)).filter(|u| u.beta_error_deg > 0.0)
            {
                suggestions.push(format!(
                    "Met if the pouch's β is known to ±{}° (μ90/μ0 to ×{}–×{})",
                    num(e.beta_error_deg),
                    num(e.friction_ratio[0]),
                    num(e.friction_ratio[1])
                ));
            }
        }
    }
    Capability {
        needed_radius_mm: bend.map(|b| b.needed_radius_mm),
        bend,
        tightest_robust_radius_mm: sheet_mm,
        tightest_robust_radius_seen_mm: seen.map(|s| s.0),
        robust_at_tolerance_mm: robust_at,
        holds_within,
        suggestions,
    }
}

/// The stretch radius R0 of a bend (its needed radius less the tolerance's allowance).
fn stretch_radius(b: &Bend, tol: f64) -> f64 {
    let t = b.turn_deg.abs().to_radians().min(std::f64::consts::PI);
    b.needed_radius_mm - tol / (0.25 * t).tan().powi(2)
}

/// A design parameter's unit, as a figure is followed by it.
fn unit(parameter: &str) -> &'static str {
    if parameter.starts_with("theta") { "°" } else { " mm" }
}

fn sense(turn_deg: f64) -> &'static str {
    if turn_deg > 0.0 { "left" } else { "right" }
}

/// The job's box with its friction factors scaled by `f` and its β error by `e` tenths (None
/// past the ranges a box may take, or where the window would close).
fn unit_scaled(job: &Job, unit: &Uncertainty, f: u32, e: u32) -> Option<Uncertainty> {
    let round = |v: f64| (v * 1e6).round() / 1e6;
    let k = |n: u32| f64::from(n) / f64::from(STEPS_PER_BOX);
    let lo = round(1.0 - k(f) * (1.0 - unit.friction_ratio[0]));
    let hi = round(1.0 + k(f) * (unit.friction_ratio[1] - 1.0));
    let scaled = Uncertainty { friction_ratio: [lo, hi], beta_error_deg: round(k(e) * unit.beta_error_deg) };
    scaled.check(job.min_window_deg, job.options.step_deg).is_ok().then_some(scaled)
}

/// Every run a box is checked by: its corners (as the job's scenarios are), then each factor
/// alone (as an outside check moves them), nominal left out.
fn box_scenarios(u: &Uncertainty) -> [Vec<Scenario>; 2] {
    let corners: Vec<Scenario> = scenarios(Some(u)).into_iter().filter(|s| !s.is_nominal()).collect();
    let e = u.beta_error_deg;
    let friction = u.friction_ratio.map(|f| Scenario { friction_ratio: f, ..Scenario::NOMINAL });
    let beta = [(-e, -e), (-e, e), (e, -e), (e, e)].map(|(dmin, dmax)| Scenario {
        beta_min_deg: dmin + 0.0,
        beta_max_deg: dmax + 0.0,
        ..Scenario::NOMINAL
    });
    let mut alone: Vec<Scenario> = Vec::new();
    for s in friction.into_iter().chain(beta) {
        if !s.is_nominal() && !corners.contains(&s) && !alone.contains(&s) {
            alone.push(s);
        }
    }
    [corners, alone]
}

/// An answer's schedule checked in boxes of uncertainty by exact runs, each scenario's error
/// kept once known (the job's own scenarios are known from the answer).
struct Boxes<'a> {
    cx: &'a Context,
    fine: &'a Polyline,
    sheet: &'a FlatSheet,
    v: &'a Verified,
    meter: &'a Meter<'a>,
    known: std::cell::RefCell<Vec<(Scenario, f64)>>,
}

impl<'a> Boxes<'a> {
    fn new(
        cx: &'a Context,
        fine: &'a Polyline,
        sheet: &'a FlatSheet,
        v: &'a Verified,
        meter: &'a Meter<'a>,
    ) -> Boxes<'a> {
        let known = v.scenarios.iter().map(|c| (c.scenario, c.judged(cx.job.judge))).collect();
        Boxes { cx, fine, sheet, v, meter, known: std::cell::RefCell::new(known) }
    }

    /// The worst error over a box's runs, mm: exact, or above `give_up_mm` once one run is
    /// (infinite where one cannot run).
    fn worst(&self, u: &Uncertainty, give_up_mm: f64) -> Result<f64, Stop> {
        let mut worst = 0.0f64;
        for batch in box_scenarios(u) {
            let (known, new): (Vec<(Scenario, Option<f64>)>, _) = batch
                .into_iter()
                .map(|s| (s, self.known.borrow().iter().find(|(k, _)| *k == s).map(|(_, e)| *e)))
                .partition(|(_, e)| e.is_some());
            worst = known.iter().filter_map(|(_, e)| *e).fold(worst, f64::max);
            if worst > give_up_mm {
                return Ok(worst);
            }
            let new: Vec<Scenario> = new.into_iter().map(|(s, _)| s).collect();
            // Reserved here, from one thread, so that what the budget allows does not depend on threads.
            self.meter.reserve_final(new.len() as u64)?;
            let errors = new
                .par_iter()
                .map(|s| judged_in(self.cx, self.fine, self.sheet, s, &self.v.schedule, give_up_mm, self.meter))
                .collect::<Result<Vec<f64>, Stop>>()?;
            // A run given up is known only to be over `give_up_mm`.
            self.known.borrow_mut().extend(
                new.into_iter()
                    .zip(errors.iter().copied())
                    .filter(|(_, e)| *e <= give_up_mm || give_up_mm == f64::INFINITY),
            );
            worst = errors.into_iter().fold(worst, f64::max);
            if worst > give_up_mm {
                return Ok(worst);
            }
        }
        Ok(worst)
    }

    /// The largest box of `boxes(k)`, k = 0, 1, …, [`MOST_STEPS`], in which the answer stays
    /// within the tolerance, by bisection from the job's box (k = 10); None where none does, or
    /// it misses at nominal or at the fine step. The largest box found holding when the budget
    /// runs out first.
    fn largest(&self, boxes: impl Fn(u32) -> Option<Uncertainty>) -> Option<Uncertainty> {
        let tol = self.cx.job.tolerance_mm;
        let nominal = self.v.scenarios.first().map_or(f64::INFINITY, |c| c.judged(self.cx.job.judge));
        if nominal > tol || self.v.convergence.score_mm() > tol {
            return None;
        }
        // lo: the largest k known to hold (−1: none yet); hi: the least known not to.
        let (mut lo, mut hi) = (-1i64, i64::from(MOST_STEPS) + 1);
        let mut found = None;
        let mut probe = i64::from(STEPS_PER_BOX);
        while hi - lo > 1 {
            let Some(u) = boxes(probe as u32) else {
                hi = probe;
                probe = (lo + hi).div_euclid(2).max(0);
                continue;
            };
            match self.worst(&u, tol) {
                Ok(w) if w <= tol => (lo, found) = (probe, Some(u)),
                Ok(_) => hi = probe,
                Err(_) => break,
            }
            probe = (lo + hi).div_euclid(2).max(0);
        }
        found
    }
}

/// "Widen bounds.x" where the tightest-turning sheet seen sits at the edge of a free bound that
/// is the job's own (not one that the fabrication limits set) and inside the parameter's valid
/// range: a sheet past it may turn tighter.
fn widen(job: &Job, search: &Bounds, design: &Design, turn_deg: f64) -> Vec<String> {
    let mut out = Vec::new();
    let ranges = PARAMETERS.iter().zip(search.ranges()).zip(job.bounds.ranges()).zip(PARAMETER_RANGES);
    for ((((name, [lo, hi]), [own_lo, own_hi]), (valid_lo, valid_hi)), v) in ranges.zip(parameter_values(design)) {
        if hi <= lo || *name == "theta_v" {
            continue;
        }
        let edge = 0.01 * (hi - lo);
        let (side, bound, past) = if v - lo <= edge && lo == own_lo && lo > valid_lo {
            ("lower", lo, "below")
        } else if hi - v <= edge && hi == own_hi && hi < valid_hi {
            ("upper", hi, "above")
        } else {
            continue;
        };
        out.push(format!(
            "The sheet seen to turn {} tightest has {name} at its {side} bound ({}{}): one {past} it may turn tighter (widen bounds.{name})",
            sense(turn_deg),
            num(bound),
            unit(name)
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_u_turn_and_a_circle_ask_for_their_own_radius_plus_the_tolerance() {
        // A U-turn of radius 50 mm drawn with 64 segments, and a circle of 100 mm.
        let arc = |r: f64, from: f64, to: f64, n: usize| -> Vec<[f64; 2]> {
            (0..=n).map(|k| from + (to - from) * k as f64 / n as f64).map(|a: f64| [r * a.cos(), r * a.sin()]).collect()
        };
        let pi = std::f64::consts::PI;
        let mut u = vec![[-200.0, -50.0]];
        u.extend(arc(50.0, -pi / 2.0, pi / 2.0, 64));
        u.push([-200.0, 50.0]);
        let [left, right] = bends(&u, 5.0);
        assert!(right.is_none());
        let left = left.unwrap();
        assert!((left.needed_radius_mm - 55.0).abs() < 1.5, "{left:?}");
        let circle = arc(100.0, 0.0, 2.0 * pi, 90);
        let [left, _] = bends(&circle, 8.0);
        assert!((left.unwrap().needed_radius_mm - 108.0).abs() < 1.5);
        // A straight target does not turn; a zig-zag turns both ways.
        assert_eq!(bends(&[[0.0, 0.0], [100.0, 0.0], [300.0, 0.0]], 5.0), [None, None]);
        let [l, r] = bends(&[[0.0, 0.0], [100.0, 50.0], [200.0, 0.0], [300.0, 50.0]], 5.0);
        assert!(l.is_some() && r.is_some());
    }

    #[test]
    fn an_atlas_sheet_outside_the_bounds_is_named_with_the_bounds_to_widen() {
        let job = Job::new(vec![[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]], 5.0);
        let bend = Bend { needed_radius_mm: 50.0, at: [100.0, 0.0], turn_deg: 90.0, rest_mm: 100.0 };
        let c = Capability {
            needed_radius_mm: Some(50.0),
            bend: Some(bend),
            tightest_robust_radius_mm: Some(140.0),
            tightest_robust_radius_seen_mm: Some(120.0),
            robust_at_tolerance_mm: None,
            holds_within: None,
            suggestions: vec![],
        };
        let taller = Design { h: 150.0, ..Design::PAPER_III };
        assert!(job.bounds.position(&taller).is_none() && job.bounds.position(&Design::PAPER_III).is_some());
        let said = |left: Option<(Design, f64)>, right: Option<(Design, f64)>| {
            let mut c = c.clone();
            c.consider_atlas(&job, &AtlasReach { sheets: [left, right] });
            c.suggestions
        };
        let s = said(Some((taller, 45.0)), None);
        assert_eq!(s.len(), 1, "{s:?}");
        assert!(
            s[0].contains("turns left robustly at 45 mm, tight enough") && s[0].ends_with("widen bounds.h to 150 mm"),
            "{s:?}"
        );
        assert!(said(Some((taller, 80.0)), None)[0].contains("at 80 mm: widen"));
        // None tighter than seen, none outside the bounds, or only the other sense: nothing.
        assert!(said(Some((taller, 130.0)), None).is_empty());
        assert!(said(Some((Design::PAPER_III, 45.0)), None).is_empty());
        assert!(said(None, Some((taller, 45.0))).is_empty());
    }

    #[test]
    fn only_a_bound_the_job_set_is_worth_widening() {
        let job = Job::new(vec![[0.0, 0.0], [100.0, 0.0]], 5.0);
        let search = job.search_bounds().unwrap();
        // h at the job's upper bound; x_v at the vertex margin fabrication sets; θ1 inside.
        let design = Design { h: 135.0, x_v: 10.0, theta1: 100.0, ..Design::PAPER_III };
        let said = widen(&job, &search, &design, 1.0);
        assert_eq!(said.len(), 1, "{said:?}");
        assert!(said[0].contains("h at its upper bound (135 mm)") && said[0].contains("widen bounds.h"), "{said:?}");
    }

    #[test]
    fn boxes_scale_the_jobs_and_are_checked_at_their_corners_and_each_factor_alone() {
        let job = Job::new(vec![[0.0, 0.0], [100.0, 0.0]], 5.0);
        let unit = Uncertainty::default();
        assert_eq!(unit_scaled(&job, &unit, 10, 10), Some(unit));
        assert_eq!(
            unit_scaled(&job, &unit, 0, 0),
            Some(Uncertainty { friction_ratio: [1.0, 1.0], beta_error_deg: 0.0 })
        );
        assert_eq!(
            unit_scaled(&job, &unit, 15, 20),
            Some(Uncertainty { friction_ratio: [0.85, 1.15], beta_error_deg: 1.0 })
        );
        // A β error of half min_window_deg would close the window.
        assert_eq!(unit_scaled(&job, &unit, 10, 40), None);
        let [corners, alone] = box_scenarios(&unit);
        assert_eq!((corners.len(), alone.len()), (8, 6));
        assert!(corners.iter().all(|s| s.friction_ratio != 1.0 && s.beta_min_deg != 0.0));
        assert!(alone.iter().all(|s| (s.friction_ratio == 1.0) != (s.beta_min_deg == 0.0 && s.beta_max_deg == 0.0)));
        let [c, a] = box_scenarios(&Uncertainty { friction_ratio: [0.9, 1.1], beta_error_deg: 0.0 });
        assert_eq!((c.len(), a.len()), (2, 0));
        let [c, a] = box_scenarios(&Uncertainty { friction_ratio: [1.0, 1.0], beta_error_deg: 0.0 });
        assert!(c.is_empty() && a.is_empty());
    }
}
