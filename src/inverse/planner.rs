//! The planner: which windows to run, in which order, for how many cycles, so that the COM
//! follows the target. A beam search over the design's primitives along the target's arc
//! length: every node has reached the same station of the target, each expansion continues the
//! current window or switches to another (one more segment) until the next station, and the
//! beam keeps the nodes whose points stay closest to the target. Pure and deterministic.

use super::primitives::{Library, Turtle};
use super::target::{Polyline, segment_nearest};
use nalgebra::Vector2;

/// What the planner may do and how hard it looks.
#[derive(Clone, Debug)]
pub struct PlanSpec {
    pub max_segments: usize,
    pub max_cycles: u32,
    /// The start heading (radians); None lets the planner choose it.
    pub heading: Option<f64>,
    /// Nodes kept at each station.
    pub beam: usize,
    /// Stations along the target.
    pub stations: usize,
    /// Windows the planner chooses among (indexes into the library).
    pub windows: Vec<usize>,
    /// The tolerance the result is judged by, mm: it scales the penalties.
    pub tolerance_mm: f64,
    /// When the nodes that stay near the target all die before its end, plan again keeping
    /// more (slower; a partial plan's error already ranks designs for the search).
    pub relax: bool,
    /// Most cycles the planner simulates in one pass; past it the plan stops where it is.
    pub work: u64,
    /// Finished plans [`plans`] offers, the best first: the nominal error ranks them, and a
    /// caller that judges by another measure (the worst scenario) chooses among them.
    pub keep: usize,
}

/// One planned segment: a window and its cycles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlannedSegment {
    pub window: usize,
    pub cycles: u32,
}

/// A plan and how well the primitives say it follows the target.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub heading: f64,
    pub segments: Vec<PlannedSegment>,
    /// The predicted COM path: the start, then every cycle's end.
    pub path: Vec<Vector2<f64>>,
    /// The planner's estimate of the Hausdorff distance, mm.
    pub error_mm: f64,
    /// How far along the target the plan got, mm (its length when it reached the end).
    pub reached: f64,
}

#[derive(Clone, Debug)]
struct Node {
    turtle: Turtle,
    heading: f64,
    segments: Vec<PlannedSegment>,
    cycles: u32,
    /// Arc length of the last point's projection on the target.
    s: f64,
    last: Vector2<f64>,
    /// Largest distance of the predicted path from the target so far, and of the target
    /// (up to `s`) from the predicted path.
    off: f64,
    uncovered: f64,
    /// How far two more cycles of the current window would go from the target: a node that is
    /// close now but heading away is worse than one that is close and heading along.
    ahead: f64,
    path: Vec<Vector2<f64>>,
}

impl Node {
    fn error(&self) -> f64 {
        self.off.max(self.uncovered)
    }
    fn score(&self, tol: f64) -> f64 {
        self.error().max(0.7 * self.ahead) + 0.05 * tol * self.segments.len() as f64 + 1e-4 * tol * self.cycles as f64
    }
}

/// Places between two stations where a node may switch windows, besides the station itself.
const SWITCH_POINTS: usize = 4;

/// Spacing of the points at which a chord between cycle ends is checked against the target,
/// and of the target points checked against a chord, mm: the planner's resolution (the result
/// is measured again at 0.5 mm).
const CHORD_STEP_MM: f64 = 4.0;

struct Context<'a> {
    library: &'a Library,
    target: &'a Polyline,
    spec: &'a PlanSpec,
    /// Nodes whose error passes this are dropped.
    prune: f64,
    /// Cycles simulated so far: a plan stops growing past [`PlanSpec::work`].
    work: std::cell::Cell<u64>,
    stop: &'a dyn Fn() -> bool,
}

impl Context<'_> {
    /// Adds one cycle of window `w` to `node` (begun), updating its errors and progress.
    fn cycle(&self, node: &mut Node, w: usize) {
        self.work.set(self.work.get() + 1);
        let p = node.turtle.cycle(self.library, w);
        let prev = node.last;
        let chord = p - prev;
        let len = chord.norm();
        // Forward along the target from where the last point was, never back past it by much.
        let reach = node.s + 2.0 * len + 10.0;
        let near = self.target.nearest_between(p, node.s - 5.0, reach);
        let pieces = (len / CHORD_STEP_MM).ceil().max(1.0) as usize;
        for k in 1..pieces {
            let m = prev + chord * (k as f64 / pieces as f64);
            node.off = node.off.max(self.target.nearest_between(m, node.s - 5.0, reach).distance);
        }
        node.off = node.off.max(near.distance);
        // The target between the two projections is covered (at best) by this chord.
        if near.s > node.s {
            let n = ((near.s - node.s) / CHORD_STEP_MM).ceil() as usize;
            for k in 1..=n {
                let q = self.target.at(node.s + (near.s - node.s) * k as f64 / n as f64);
                node.uncovered = node.uncovered.max(segment_nearest(q, prev, p).0);
            }
            node.s = near.s;
        }
        node.last = p;
        node.cycles += 1;
        node.path.push(p);
    }

    /// Sets `ahead`: the distance from the target of two more cycles of the current window.
    fn look_ahead(&self, node: &mut Node) {
        let Some(w) = node.segments.last().map(|s| s.window) else { return };
        let mut turtle = node.turtle;
        let mut worst: f64 = 0.0;
        let mut s = node.s;
        for _ in 0..2 {
            let p = turtle.cycle(self.library, w);
            let near = self.target.nearest_between(p, s - 5.0, s + 60.0);
            worst = worst.max(near.distance);
            s = s.max(near.s);
        }
        node.ahead = worst;
    }

    /// The error of a node if the run ended now: the rest of the target is uncovered.
    fn finish_error(&self, node: &Node) -> f64 {
        let tail = (self.target.length() - node.s).max(0.0);
        let end = (node.last - self.target.end()).norm();
        node.error().max(end).max(tail.min(end))
    }

    /// Runs window `w` from `node` until the path reaches arc length `until` (or cannot),
    /// returning the node there; while near the end of the target, also offers every cycle
    /// count as a finished plan.
    fn run_to(&self, mut node: Node, w: usize, until: f64, finished: &mut Finished) -> Option<Node> {
        let step = self.library.windows()[w].step.norm().max(1e-3);
        let stall = ((until - node.s).max(0.0) / step * 3.0 + 3.0).min(400.0) as u32;
        let mut used = 0;
        let near_end = self.target.length() - 3.0 * self.spec.tolerance_mm.max(step);
        while node.s < until {
            if node.cycles >= self.spec.max_cycles || used >= stall || (used % 64 == 63 && (self.stop)()) {
                return None;
            }
            self.cycle(&mut node, w);
            used += 1;
            if node.error() > self.prune {
                return None;
            }
            if node.s >= near_end {
                finished.offer(self.finish_error(&node), &node);
            }
        }
        Some(node)
    }
}

/// The best finished nodes by error, at most `keep`, one of each shape (the same windows with
/// the same cycles, but for the last segment's). Its first is the best node offered, the
/// earliest of equals.
struct Finished {
    keep: usize,
    nodes: Vec<(f64, Node)>,
}

impl Finished {
    fn offer(&mut self, e: f64, node: &Node) {
        if self.nodes.len() >= self.keep && self.nodes.last().is_some_and(|(worst, _)| e >= *worst) {
            return;
        }
        // Offered at every cycle near the end: compared in place, not collected.
        let same_shape = |n: &Node| {
            let last = node.segments.len().saturating_sub(1);
            n.segments.len() == node.segments.len()
                && n.segments
                    .iter()
                    .zip(&node.segments)
                    .enumerate()
                    .all(|(i, (a, b))| a.window == b.window && (i == last || a.cycles == b.cycles))
        };
        if let Some(i) = self.nodes.iter().position(|(_, n)| same_shape(n)) {
            if e >= self.nodes[i].0 {
                return;
            }
            self.nodes.remove(i);
        }
        let at = self.nodes.partition_point(|(other, _)| *other <= e);
        self.nodes.insert(at, (e, node.clone()));
        self.nodes.truncate(self.keep.max(1));
    }
}

/// Plans a schedule on `library` that takes the COM from the target's start along it (`target`
/// resampled at a few mm is plenty). Nodes that stray far from the target are dropped; when
/// that leaves no node reaching the end, the plan is made again dropping fewer, so that a poor
/// design still gets its (poor) plan and the search can tell it from a worse one. None only
/// when no window makes progress along the target. `stop` is asked between stations: when it
/// says so, the plan ends where it is (a cancelled job stops within a station's work).
pub fn plan(library: &Library, target: &Polyline, spec: &PlanSpec, stop: &dyn Fn() -> bool) -> Option<Plan> {
    plans(library, target, spec, stop).into_iter().next()
}

/// [`plan`]'s plan first, then up to `spec.keep` − 1 others of its pass that finished nearly as
/// well, by their nominal error.
pub fn plans(library: &Library, target: &Polyline, spec: &PlanSpec, stop: &dyn Fn() -> bool) -> Vec<Plan> {
    let prune = (4.0 * spec.tolerance_mm).max(0.02 * target.length());
    let mut best: Vec<Plan> = Vec::new();
    let prunes: &[f64] = if spec.relax { &[prune, 4.0 * prune, f64::INFINITY] } else { &[prune] };
    for &p in prunes {
        let found = plan_within(library, target, spec, p, stop);
        let Some(plan) = found.first() else { continue };
        let complete = plan.reached >= target.length() - 1e-6;
        if best.first().is_none_or(|b| plan.error_mm < b.error_mm) {
            best = found;
        }
        if complete || stop() {
            break;
        }
    }
    for b in &mut best {
        b.reached = b.reached.min(target.length());
    }
    best
}

fn plan_within(
    library: &Library,
    target: &Polyline,
    spec: &PlanSpec,
    prune: f64,
    stop: &dyn Fn() -> bool,
) -> Vec<Plan> {
    let length = target.length();
    let tol = spec.tolerance_mm;
    let cx = Context { library, target, spec, prune, work: std::cell::Cell::new(0), stop };
    let stations = spec.stations.max(1);
    let station = |j: usize| length * j as f64 / stations as f64;
    let start = target.start();
    let mut finished = Finished { keep: spec.keep, nodes: Vec::new() };

    // Roots: each window from the flat start, its heading aimed down the target's first stretch.
    let mut beam: Vec<Node> = Vec::new();
    for &w in &spec.windows {
        let heading = match spec.heading {
            Some(h) => h,
            None => match aim(library, w, target, station(1).min(20.0)) {
                Some(h) => h,
                None => continue,
            },
        };
        let mut turtle = Turtle::flat(library, start, heading);
        turtle.begin(library, w);
        let root = Node {
            turtle,
            heading,
            segments: vec![PlannedSegment { window: w, cycles: 0 }],
            cycles: 0,
            s: 0.0,
            last: start,
            off: 0.0,
            uncovered: 0.0,
            ahead: 0.0,
            path: vec![start],
        };
        if let Some(node) = cx.run_to(root, w, station(1), &mut finished) {
            beam.push(count_cycles(node));
        }
    }
    beam.iter_mut().for_each(|n| cx.look_ahead(n));
    select(&mut beam, spec.beam, tol);

    for j in 2..=stations {
        if cx.work.get() > spec.work || stop() {
            break;
        }
        let until = station(j);
        let mut next = Vec::new();
        for node in &beam {
            if stop() {
                break;
            }
            let current = node.segments.last().map(|s| s.window);
            // Switch after further cycles of the current window, not only at a station: a few
            // states spread over the way to the next station are places to switch from.
            let mut on_the_way = vec![node.clone()];
            if let Some(w) = current {
                let mut states = Vec::new();
                let mut n = node.clone();
                while states.len() < 256 && n.s < until && n.cycles < spec.max_cycles {
                    cx.cycle(&mut n, w);
                    if n.error() > cx.prune || n.s >= until {
                        break;
                    }
                    states.push(count_cycles(n.clone()));
                }
                let spread = states.len().div_ceil(SWITCH_POINTS).max(1);
                on_the_way
                    .extend(states.into_iter().enumerate().filter(|(i, _)| (i + 1) % spread == 0).map(|(_, s)| s));
                if let Some(n) = cx.run_to(node.clone(), w, until, &mut finished) {
                    next.push(count_cycles(n));
                }
            }
            if node.segments.len() < spec.max_segments {
                for from in &on_the_way {
                    for &w in spec.windows.iter().filter(|&&w| Some(w) != current) {
                        let mut n = from.clone();
                        n.turtle.begin(library, w);
                        n.segments.push(PlannedSegment { window: w, cycles: 0 });
                        if let Some(n) = cx.run_to(n, w, until, &mut finished) {
                            next.push(count_cycles(n));
                        }
                    }
                }
            }
        }
        next.iter_mut().for_each(|n| cx.look_ahead(n));
        select(&mut next, spec.beam, tol);
        if next.is_empty() {
            break;
        }
        beam = next;
    }
    for node in &beam {
        finished.offer(cx.finish_error(node), node);
    }
    let as_plan = |(error_mm, node): (f64, Node)| {
        let node = count_cycles(node);
        // A node that got within a cycle's reach of the end reached it.
        let reached = if node.s >= length - 3.0 * tol.max(0.02 * length) { length } else { node.s };
        let segments: Vec<PlannedSegment> = node.segments.into_iter().filter(|s| s.cycles > 0).collect();
        (!segments.is_empty()).then_some(Plan { heading: node.heading, segments, path: node.path, error_mm, reached })
    };
    // When the best node ran no cycle there is no plan, whatever else finished.
    let mut nodes = finished.nodes.into_iter().map(as_plan);
    match nodes.next().flatten() {
        Some(first) => std::iter::once(first).chain(nodes.flatten()).collect(),
        None => Vec::new(),
    }
}

/// Recounts the cycles of each segment from the node's total (the last segment gets the rest).
fn count_cycles(mut node: Node) -> Node {
    let before: u32 = node.segments.iter().rev().skip(1).map(|s| s.cycles).sum();
    if let Some(last) = node.segments.last_mut() {
        last.cycles = node.cycles - before;
    }
    node
}

/// Keeps the best `width` nodes by score, dropping near-duplicates (the same place within a
/// tenth of the tolerance and heading within 1°). Half the beam goes to the best node of each
/// last window, so that the beam is not filled with one maneuver's variations that all fail
/// together.
fn select(nodes: &mut Vec<Node>, width: usize, tol: f64) {
    nodes.sort_by(|a, b| a.score(tol).total_cmp(&b.score(tol)).then_with(|| a.cycles.cmp(&b.cycles)));
    let mut kept: Vec<Node> = Vec::with_capacity(width);
    let duplicate = |kept: &[Node], n: &Node| {
        kept.iter().any(|k| {
            (k.last - n.last).norm() < 0.1 * tol && (k.turtle.pose.phi - n.turtle.pose.phi).abs() < 1f64.to_radians()
        })
    };
    let last = |n: &Node| n.segments.last().map(|s| s.window);
    let mut taken = vec![false; nodes.len()];
    // Only nodes not much worse than the best earn a place for their window.
    let good_enough = nodes.first().map_or(f64::INFINITY, |n| 2.0 * n.score(tol) + tol);
    for i in 0..nodes.len() {
        if kept.len() >= width.div_ceil(2) || nodes[i].score(tol) > good_enough {
            break;
        }
        if !kept.iter().any(|k| last(k) == last(&nodes[i])) && !duplicate(&kept, &nodes[i]) {
            kept.push(nodes[i].clone());
            taken[i] = true;
        }
    }
    for (i, n) in nodes.drain(..).enumerate() {
        if kept.len() >= width {
            break;
        }
        if !taken[i] && !duplicate(&kept, &n) {
            kept.push(n);
        }
    }
    kept.sort_by(|a, b| a.score(tol).total_cmp(&b.score(tol)).then_with(|| a.cycles.cmp(&b.cycles)));
    *nodes = kept;
}

/// The start heading that points window `w`'s first cycles down the target's first `span` mm:
/// the direction from the start to where they reach, turned onto the target's chord there.
fn aim(library: &Library, w: usize, target: &Polyline, span: f64) -> Option<f64> {
    let start = target.start();
    let mut turtle = Turtle::flat(library, start, 0.0);
    turtle.begin(library, w);
    let step = library.windows()[w].step.norm();
    if step < 1e-3 {
        return None;
    }
    let cycles = (span / step).ceil().clamp(1.0, 50.0) as usize;
    let mut p = start;
    for _ in 0..cycles {
        p = turtle.cycle(library, w);
    }
    let went = p - start;
    let want = target.at(span) - start;
    if went.norm() < 1e-6 || want.norm() < 1e-9 {
        return None;
    }
    Some(want.y.atan2(want.x) - went.y.atan2(went.x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::primitives::Top;
    use crate::math::Pose;

    /// Made-up primitives: one top, a window that steps 5 mm straight ahead and one that steps
    /// 5 mm while turning 9° left, and one that turns right.
    fn library() -> Library {
        let top = Top { beta: 170.0, slow: Pose::default(), q: Vector2::zeros() };
        let step = |turn: f64| {
            // Moves the COM 5 mm along the chord of the turn (so the path is the arc's polygon).
            let (s, c) = (turn / 2.0).sin_cos();
            Pose { x: 5.0 * c, y: 5.0 * s, phi: turn }
        };
        Library::from_parts(
            vec![top],
            vec![(150.0, 0, step(0.0)), (140.0, 0, step(9f64.to_radians())), (145.0, 0, step(-9f64.to_radians()))],
            0,
        )
    }

    fn spec(windows: Vec<usize>) -> PlanSpec {
        PlanSpec {
            max_segments: 4,
            max_cycles: 500,
            heading: None,
            beam: 16,
            stations: 20,
            windows,
            tolerance_mm: 2.0,
            relax: true,
            work: 1_000_000,
            keep: 1,
        }
    }

    #[test]
    fn a_straight_target_is_one_straight_segment() {
        let lib = library();
        let target = Polyline::new(vec![Vector2::new(0.0, 0.0), Vector2::new(0.0, 100.0)]).resampled(0.5);
        let plan = plan(&lib, &target, &spec(vec![0, 1, 2]), &|| false).unwrap();
        assert_eq!(plan.segments, vec![PlannedSegment { window: 0, cycles: 20 }]);
        assert!(plan.error_mm < 1e-6, "{}", plan.error_mm);
        assert!((plan.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    }

    /// The path of running each `(window, cycles)` in turn from the origin, as a target.
    fn target_of(lib: &Library, moves: &[(usize, usize)]) -> Polyline {
        let mut turtle = Turtle::flat(lib, Vector2::zeros(), 0.0);
        let mut pts = vec![Vector2::zeros()];
        for &(w, n) in moves {
            turtle.begin(lib, w);
            for _ in 0..n {
                pts.push(turtle.cycle(lib, w));
            }
        }
        Polyline::new(pts).resampled(0.5)
    }

    #[test]
    fn straight_then_a_quarter_turn_left_then_straight_is_found() {
        // The known optimum: 10 straight steps, 10 left turns of 9° (a quarter turn), 10 straight.
        let lib = library();
        let target = target_of(&lib, &[(0, 10), (1, 10), (0, 10)]);
        let plan = plan(&lib, &target, &spec(vec![0, 1, 2]), &|| false).unwrap();
        let want = vec![
            PlannedSegment { window: 0, cycles: 10 },
            PlannedSegment { window: 1, cycles: 10 },
            PlannedSegment { window: 0, cycles: 10 },
        ];
        assert_eq!(plan.segments, want, "error {}", plan.error_mm);
        assert!(plan.error_mm < 1e-6 && plan.heading.abs() < 1e-9);
    }

    #[test]
    fn the_plans_offered_are_the_best_plan_then_others_of_other_shapes_by_error() {
        let lib = library();
        let target = target_of(&lib, &[(0, 6), (2, 8), (0, 6)]);
        let one = spec(vec![0, 1, 2]);
        let best = plan(&lib, &target, &one, &|| false).unwrap();
        let offered = plans(&lib, &target, &PlanSpec { keep: 6, ..one }, &|| false);
        assert_eq!(offered[0], best);
        assert!(offered.len() > 1 && offered.len() <= 6, "{} plans", offered.len());
        assert!(offered.windows(2).all(|w| w[0].error_mm <= w[1].error_mm));
        let shape = |p: &Plan| {
            let (last, before) = p.segments.split_last().unwrap();
            (before.to_vec(), last.window)
        };
        for (i, a) in offered.iter().enumerate() {
            assert!(offered[i + 1..].iter().all(|b| shape(a) != shape(b)), "two plans of one shape: {:?}", a.segments);
        }
    }

    #[test]
    fn a_given_heading_is_kept_and_no_progress_is_no_plan() {
        let lib = library();
        let target = Polyline::new(vec![Vector2::new(0.0, 0.0), Vector2::new(50.0, 0.0)]).resampled(0.5);
        let fixed = PlanSpec { heading: Some(0.3), ..spec(vec![0]) };
        assert_eq!(plan(&lib, &target, &fixed, &|| false).map(|p| p.heading), Some(0.3));
        // Heading straight away from the target's direction cannot follow it.
        let away = PlanSpec { heading: Some(std::f64::consts::PI), ..spec(vec![0]) };
        assert!(plan(&lib, &target, &away, &|| false).is_none_or(|p| p.error_mm > 10.0));
    }
}
