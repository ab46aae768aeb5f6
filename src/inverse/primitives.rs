//! The motion primitives of one design, from one analysis: the steady cycle of every β window
//! and the slow moves between windows, composed from the analysis's per-step rigid motions by
//! prefix products (no new simulation), and the "turtle" that strings them together.
//!
//! Frames: a [`Pose`] places the resting facet's ground frame in the world, and composing a
//! motion on the right moves the sheet (`pose_after = pose_before ∘ motion`). Every top β (the
//! state a segment's cycles start from) has its own ground-frame COM `q`; the COM's world place
//! is `pose.apply(q)`.

use crate::math::{Pose, rotation_2d};
use crate::model::analysis::Analysis;
use crate::model::crawl::{Phase, beta_deg};
use crate::model::design::PointSet;
use nalgebra::{Matrix2, Vector2};

/// One top state: β (degrees), the slow prefix S(β) (the composed slow unfold from the bottom
/// of the analysis up to β) and the ground-frame COM there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Top {
    pub beta: f64,
    pub slow: Pose,
    pub q: Vector2<f64>,
}

/// A β window: cycles between `beta_min` and the β of top `top`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub beta_min: f64,
    pub top: usize,
    /// The cycle's rigid motion in the ground frame at the top.
    pub motion: Pose,
    /// Per cycle: the COM's displacement in that frame (mm) and the heading change (radians).
    pub step: Vector2<f64>,
    pub turn: f64,
}

/// The primitives of one design: its tops and windows, and which top is the flat sheet.
#[derive(Clone, Debug)]
pub struct Library {
    tops: Vec<Top>,
    windows: Vec<Window>,
    flat: usize,
    /// Every β of the analysis, not only the grid's: any window can be composed from it.
    track: Track,
}

/// The analysis at each of its β (index 0 the bottom, the last flat): the composed fast fold
/// from flat and slow unfold from the bottom, and the ground-frame COM.
#[derive(Clone, Debug, Default)]
struct Track {
    beta: Vec<f64>,
    fast: Vec<Pose>,
    slow: Vec<Pose>,
    q: Vec<Vector2<f64>>,
    /// The inverse rotations of `fast` and `slow`: a cycle's step is composed from them with no
    /// sine or cosine, the dearest part of judging a window in every scenario.
    fast_back: Vec<Matrix2<f64>>,
    slow_back: Vec<Matrix2<f64>>,
}

impl Track {
    /// The index of the β nearest to `beta` (degrees), if within half a step of one.
    fn index(&self, beta: f64) -> Option<usize> {
        let half = if self.beta.len() > 1 { 0.5 * (self.beta[1] - self.beta[0]).abs() + 1e-9 } else { 1e-9 };
        // The β are evenly spaced down from flat: a guess nearer than both its neighbours is
        // the nearest, found without a search.
        let n = self.beta.len();
        if n > 2 {
            let step = self.beta[n - 1] - self.beta[n - 2];
            let k = ((self.beta[n - 1] - beta) / step).round();
            if step > 0.0 && (0.0..n as f64).contains(&k) {
                let i = n - 1 - k as usize;
                let d = (self.beta[i] - beta).abs();
                if (i == 0 || (self.beta[i - 1] - beta).abs() > d)
                    && (i + 1 == n || (self.beta[i + 1] - beta).abs() > d)
                {
                    return (d <= half).then_some(i);
                }
            }
        }
        let k = self.beta.partition_point(|b| *b < beta);
        let near = [k.checked_sub(1), (k < self.beta.len()).then_some(k)]
            .into_iter()
            .flatten()
            .min_by(|&a, &b| (self.beta[a] - beta).abs().total_cmp(&(self.beta[b] - beta).abs()))?;
        ((self.beta[near] - beta).abs() <= half).then_some(near)
    }

    /// One cycle from top `b` down to `a` and back: its rigid motion in the frame at `b`, and
    /// that motion's rotation. Composed from the cached inverse rotations, with no sine or
    /// cosine: the dearest part of judging a window in every scenario.
    fn cycle(&self, a: usize, b: usize) -> (Pose, Matrix2<f64>) {
        let (fa, fb, sa, sb) = (&self.fast[a], &self.fast[b], &self.slow[a], &self.slow[b]);
        let r1 = self.fast_back[b] * self.fast_back[a].transpose();
        let t1 = self.fast_back[b] * (fa.translation() - fb.translation());
        let r2 = self.slow_back[a] * self.slow_back[b].transpose();
        let t2 = self.slow_back[a] * (sb.translation() - sa.translation());
        let t = r1 * t2 + t1;
        (Pose { x: t.x, y: t.y, phi: (fa.phi - fb.phi) + (sb.phi - sa.phi) }, r1 * r2)
    }

    /// A cycle's motion and its COM step at top `b` (ground frame, mm).
    fn cycle_step(&self, a: usize, b: usize) -> (Pose, Vector2<f64>) {
        let (motion, rotation) = self.cycle(a, b);
        let q = self.q[b];
        (motion, rotation * q + motion.translation() - q)
    }
}

/// How the library is made from an analysis.
#[derive(Clone, Copy, Debug)]
pub struct Grid {
    /// Windows' ends lie on every `stride`-th β of the analysis, counted from flat.
    pub stride: usize,
    /// The β range the windows must lie in, degrees.
    pub beta_range: [f64; 2],
    /// The narrowest window kept, degrees.
    pub min_width: f64,
}

impl Library {
    /// A library from parts, for planners tried on made-up primitives. `flat` is the start
    /// state's top; windows name their tops by index.
    pub fn from_parts(tops: Vec<Top>, windows: Vec<(f64, usize, Pose)>, flat: usize) -> Library {
        let windows = windows
            .into_iter()
            .map(|(beta_min, top, motion)| {
                let q = tops[top].q;
                Window { beta_min, top, motion, step: motion.apply(q) - q, turn: motion.phi }
            })
            .collect();
        Library { tops, windows, flat, track: Track::default() }
    }

    /// The windows of an analysis that ran its whole cycle (the fast fold down to the bottom of
    /// `grid.beta_range` or below, then the slow unfold to flat), on `grid`. Only windows whose
    /// composed cycle is the one a schedule would repeat are kept: the resting facets at both
    /// ends agree between the fast fold and the slow unfold. None if the analysis stopped early.
    /// `flat_com` is the flat sheet's ground-frame COM (before the first step).
    pub fn from_analysis(analysis: &Analysis, flat_com: Vector2<f64>, grid: Grid) -> Option<Library> {
        let steps = &analysis.steps;
        let (fast, slow) = steps.split_at(analysis.inflation_steps.min(steps.len()));
        if fast.is_empty() || slow.len() != fast.len() || slow.iter().any(|s| s.phase != Phase::Deflate) {
            return None;
        }
        let n = fast.len();
        // Index i is β_i ascending: i = 0 the bottom, i = n flat. Fast step k ends at n-1-k,
        // slow step k at k+1.
        let beta = |i: usize| if i == n { 180.0 } else { beta_deg(fast[n - 1 - i].beta) };
        let mut fast_prefix = vec![Pose::default(); n + 1];
        let mut q_fast = vec![flat_com; n + 1];
        let mut facet_fast = vec![PointSet::ALL; n + 1];
        for (k, s) in fast.iter().enumerate() {
            let i = n - 1 - k;
            fast_prefix[i] = fast_prefix[i + 1].compose(&s.motion);
            q_fast[i] = s.pose.inverse().apply(s.com);
            facet_fast[i] = s.facet;
        }
        let mut slow_prefix = vec![Pose::default(); n + 1];
        let mut q_slow = q_fast.clone();
        let mut facet_slow = facet_fast.clone();
        for (k, s) in slow.iter().enumerate() {
            let i = k + 1;
            slow_prefix[i] = slow_prefix[i - 1].compose(&s.motion);
            q_slow[i] = s.pose.inverse().apply(s.com);
            facet_slow[i] = s.facet;
        }
        // The flat end: the slow unfold re-seats on every point; the flat sheet is the start.
        q_slow[n] = flat_com;
        let [lo, hi] = grid.beta_range;
        // The grid counts from flat, so that windows end at 180° and at whole degrees below it
        // wherever the analysis starts.
        let on_grid =
            |i: usize| (n - i).is_multiple_of(grid.stride.max(1)) && (lo - 1e-9..=hi + 1e-9).contains(&beta(i));
        let mut tops = Vec::new();
        let mut top_of = vec![usize::MAX; n + 1];
        for i in (0..=n).filter(|&i| on_grid(i) || i == n) {
            top_of[i] = tops.len();
            tops.push(Top { beta: beta(i), slow: slow_prefix[i], q: q_slow[i] });
        }
        let back = |poses: &[Pose]| poses.iter().map(|p| rotation_2d(-p.phi)).collect();
        let (fast_back, slow_back) = (back(&fast_prefix), back(&slow_prefix));
        let track = Track {
            beta: (0..=n).map(beta).collect(),
            fast: fast_prefix,
            slow: slow_prefix,
            q: q_slow,
            fast_back,
            slow_back,
        };
        let mut windows = Vec::new();
        for b in (1..=n).filter(|&b| on_grid(b)) {
            for a in (0..b).filter(|&a| on_grid(a) && beta(b) - beta(a) >= grid.min_width - 1e-9) {
                if facet_fast[b] != facet_slow[b] || facet_fast[a] != facet_slow[a] {
                    continue;
                }
                let (motion, step) = track.cycle_step(a, b);
                windows.push(Window { beta_min: beta(a), top: top_of[b], motion, step, turn: motion.phi });
            }
        }
        Some(Library { tops, windows, flat: top_of[n], track })
    }

    /// The COM step (ground frame at the top, mm) and the turn (radians) of one steady cycle
    /// between `lo` and `hi` (degrees), if both are β of the analysis.
    pub fn cycle_between(&self, lo: f64, hi: f64) -> Option<(Vector2<f64>, f64)> {
        let t = &self.track;
        let (a, b) = (t.index(lo)?, t.index(hi)?);
        if a >= b {
            return None;
        }
        let (motion, step) = t.cycle_step(a, b);
        Some((step, motion.phi))
    }

    /// The cycle-end COM path of `segments` (β_min, β_max in degrees, cycles) from the flat
    /// sheet with its COM at `start` and heading `heading` (radians), composed from this
    /// library's analysis as the planner composes its windows. None when a window's ends are
    /// not β of the analysis (outside its range).
    pub fn replay(&self, segments: &[(f64, f64, u32)], start: Vector2<f64>, heading: f64) -> Option<Vec<Vector2<f64>>> {
        let t = &self.track;
        let mut at = t.beta.len().checked_sub(1)?;
        let mut pose = Pose::with_rotation_fixing(heading, t.q[at], start);
        let mut path = vec![start];
        for &(lo, hi, cycles) in segments {
            let (a, b) = (t.index(lo)?, t.index(hi)?);
            if a >= b {
                return None;
            }
            pose = pose.compose(&t.slow[at].motion_to(&t.slow[b]));
            at = b;
            let motion = t.cycle(a, b).0;
            for _ in 0..cycles {
                pose = pose.compose(&motion);
                path.push(pose.apply(t.q[b]));
            }
        }
        Some(path)
    }

    pub fn windows(&self) -> &[Window] {
        &self.windows
    }

    pub fn tops(&self) -> &[Top] {
        &self.tops
    }

    pub fn flat(&self) -> usize {
        self.flat
    }

    /// β_max of window `w`, degrees.
    pub fn beta_max(&self, w: usize) -> f64 {
        self.beta_max_of(&self.windows[w])
    }

    /// β_max of a window of this library, degrees.
    pub fn beta_max_of(&self, w: &Window) -> f64 {
        self.tops[w.top].beta
    }

    /// The slow move from top `from` to top `to`: the composed slow unfold between them, or its
    /// inverse when folding (a quasi-static move reversed, to first order).
    pub fn transition(&self, from: usize, to: usize) -> Pose {
        self.tops[from].slow.motion_to(&self.tops[to].slow)
    }
}

/// The planner's model of a run: a pose and a top, moved cycle by cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turtle {
    pub pose: Pose,
    pub top: usize,
}

impl Turtle {
    /// The flat sheet with its COM at `com` and heading `heading` (radians).
    pub fn flat(library: &Library, com: Vector2<f64>, heading: f64) -> Turtle {
        let top = library.flat;
        Turtle { pose: Pose::with_rotation_fixing(heading, library.tops[top].q, com), top }
    }

    pub fn com(&self, library: &Library) -> Vector2<f64> {
        self.pose.apply(library.tops[self.top].q)
    }

    /// Moves slowly to window `w`'s top, if not there.
    pub fn begin(&mut self, library: &Library, w: usize) {
        let to = library.windows[w].top;
        if to != self.top {
            self.pose = self.pose.compose(&library.transition(self.top, to));
            self.top = to;
        }
    }

    /// One cycle of window `w` (begun); returns the COM at its end.
    pub fn cycle(&mut self, library: &Library, w: usize) -> Vector2<f64> {
        self.pose = self.pose.compose(&library.windows[w].motion);
        self.com(library)
    }
}

/// The windows the planner chooses among: a few that span what the design can do (binned by
/// signed curvature, turn per mm of step: the longest steps of each bin, so that fast straight
/// crawling, gentle and sharp turns both ways, and turning on the spot are all represented),
/// and for each curvature the target asks for, the windows nearest to it on either side (so
/// that the planner can follow it, and mix two to correct a drift). With `depth` above 1, each
/// of those comes in as many lengths of step (the longest, and shorter ones down to a third of
/// it), for finer control of where the path goes.
///
/// `fragility` (one per window, or empty) is how far a window's cycles would stray over the
/// target in the worst scenario, in tolerances: each window's progress is divided by one plus
/// it, so that a window that holds up wins over a slightly faster one that does not.
pub fn representatives(library: &Library, needs: &[f64], scale_mm: f64, depth: usize, fragility: &[f64]) -> Vec<usize> {
    const BINS: usize = 12;
    // atan maps curvature × scale onto (−π/2, π/2): straight in the middle, spinning at the ends.
    let u = |kappa: f64| (kappa * scale_mm).atan();
    let usable: Vec<(usize, f64, f64)> = library
        .windows
        .iter()
        .enumerate()
        .filter_map(|(i, w)| {
            let len = w.step.norm();
            let ok = len.is_finite() && w.turn.is_finite() && (len >= 0.05 || w.turn.abs() >= 1e-3);
            // Rank by progress per cycle, with turning on the spot ranked by its turn.
            let fragile = fragility.get(i).copied().unwrap_or(0.0);
            ok.then(|| (i, u(w.turn / len.max(1e-9)), (len + w.turn.abs() * scale_mm * 0.1) / (1.0 + fragile)))
        })
        .collect();
    // From a group of windows: the best-ranked, and (depth > 1) those nearest to lower ranks.
    let pick = |group: &mut Vec<(f64, usize)>, out: &mut Vec<usize>| {
        group.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        let Some(&(top, first)) = group.first() else { return };
        out.push(first);
        for k in 1..depth {
            let want = top * (1.0 - (2.0 / 3.0) * k as f64 / (depth - 1).max(1) as f64);
            if let Some(&(_, i)) = group.iter().min_by(|a, b| (a.0 - want).abs().total_cmp(&(b.0 - want).abs())) {
                out.push(i);
            }
        }
    };
    let mut out = Vec::new();
    let mut bins: Vec<Vec<(f64, usize)>> = vec![Vec::new(); BINS];
    for &(i, ui, rank) in &usable {
        let bin = (((ui / std::f64::consts::PI + 0.5) * BINS as f64) as usize).min(BINS - 1);
        bins[bin].push((rank, i));
    }
    for mut b in bins {
        pick(&mut b, &mut out);
    }
    for &kappa in needs {
        let want = u(kappa);
        for side in [-1.0, 1.0] {
            // The windows within a band beside the wanted curvature (a wider one if it is empty).
            let band = |lo: f64, hi: f64| -> Vec<(f64, usize)> {
                usable
                    .iter()
                    .filter(|(_, ui, _)| (*ui - want) * side >= lo && (*ui - want) * side < hi)
                    .map(|&(i, _, rank)| (rank, i))
                    .collect()
            };
            let mut near = band(0.0, 0.03);
            if near.is_empty() {
                near = band(0.03, 0.15);
            }
            pick(&mut near, &mut out);
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// The signed curvatures (1/mm, CCW positive) a target asks for: those of its stretches of
/// about `span` mm, at a few quantiles, and straight.
pub fn curvatures_needed(points: &[Vector2<f64>], span: f64) -> Vec<f64> {
    let line = super::target::Polyline::new(points.to_vec());
    let length = line.length();
    let n = (length / span).floor() as usize;
    let mut kappas: Vec<f64> = (0..n)
        .map(|k| {
            let (a, b) = (line.tangent(k as f64 * span + 0.5), line.tangent((k + 1) as f64 * span - 0.5));
            a.perp(&b).atan2(a.dot(&b)) / span
        })
        .collect();
    kappas.sort_by(f64::total_cmp);
    let mut out = vec![0.0];
    if !kappas.is_empty() {
        for q in [0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0] {
            out.push(kappas[((kappas.len() - 1) as f64 * q).round() as usize]);
        }
    }
    out.sort_by(f64::total_cmp);
    out.dedup_by(|a, b| (*a - *b).abs() < 1e-4);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The nearest β by a plain search, ties to the lower index, as the track's guess must find.
    fn nearest(beta: &[f64], b: f64) -> Option<usize> {
        let half = if beta.len() > 1 { 0.5 * (beta[1] - beta[0]).abs() + 1e-9 } else { 1e-9 };
        let i = (0..beta.len()).min_by(|&x, &y| (beta[x] - b).abs().total_cmp(&(beta[y] - b).abs()))?;
        ((beta[i] - b).abs() <= half).then_some(i)
    }

    proptest! {
        #[test]
        fn the_tracks_guess_finds_the_nearest_beta(step in 0.05..2.0f64, n in 2usize..400, bottom_cut in 0.0..1.0f64, b in 60.0..190.0f64) {
            // Even steps down from flat, the bottom one shorter (an analysis stopped between two).
            let mut beta: Vec<f64> = (0..n).map(|k| 180.0 - k as f64 * step).rev().collect();
            beta[0] += bottom_cut * step * 0.99;
            let track = Track { beta: beta.clone(), ..Track::default() };
            let found = track.index(b);
            // Equal distances are a tie either index may take; else the one nearest.
            match (found, nearest(&beta, b)) {
                (Some(i), Some(j)) if i != j => prop_assert!(((beta[i] - b).abs() - (beta[j] - b).abs()).abs() < 1e-12),
                (f, e) => prop_assert_eq!(f, e),
            }
        }
    }
}
