//! The target path: a polyline resampled finely, with the distances inverse design is judged
//! by (the symmetric Hausdorff distance, the mean distance, the end-point distance) and the
//! nearest-point queries the planner makes along it. mm throughout.

use nalgebra::Vector2;

/// Resampling step of both polylines when the Hausdorff distance is measured, mm (the issue
/// asks for 0.5 mm or finer).
pub const HAUSDORFF_STEP_MM: f64 = 0.5;

/// A polyline with its arc length and a grid index of its segments for nearest-point queries.
#[derive(Clone, Debug)]
pub struct Polyline {
    points: Vec<Vector2<f64>>,
    /// Arc length at each point.
    s: Vec<f64>,
    grid: Grid,
    /// The bounding boxes of runs of [`CHUNK`] segments: far from the polyline, where the
    /// grid's rings would hold more cells than it has segments, they prune the search.
    chunks: Vec<(Vector2<f64>, Vector2<f64>)>,
}

/// Segments per chunk of [`Polyline::chunks`].
const CHUNK: usize = 32;

/// A uniform grid over the polyline's bounding box; each cell lists the segments whose
/// bounding box meets it.
#[derive(Clone, Debug)]
struct Grid {
    origin: Vector2<f64>,
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

/// Nearest point on a polyline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    pub distance: f64,
    /// Arc length of the nearest point.
    pub s: f64,
    pub point: Vector2<f64>,
}

/// The distance from `p` to the segment a–b and where its nearest point lies (0 at a, 1 at b).
pub(super) fn segment_nearest(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> (f64, f64) {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 { ((p - a).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    ((a + ab * t - p).norm(), t)
}

impl Polyline {
    /// A polyline through `points` (at least one). Consecutive repeats are kept: they have no
    /// length and change nothing.
    pub fn new(points: Vec<Vector2<f64>>) -> Polyline {
        let mut s = Vec::with_capacity(points.len());
        let mut acc = 0.0;
        for (i, p) in points.iter().enumerate() {
            if i > 0 {
                acc += (p - points[i - 1]).norm();
            }
            s.push(acc);
        }
        let grid = Grid::new(&points, acc);
        let segments = points.len().saturating_sub(1);
        let chunks = (0..segments.div_ceil(CHUNK))
            .map(|c| {
                let run = &points[c * CHUNK..((c + 1) * CHUNK + 1).min(points.len())];
                run.iter().fold((run[0], run[0]), |(lo, hi), p| (lo.inf(p), hi.sup(p)))
            })
            .collect();
        Polyline { points, s, grid, chunks }
    }

    pub fn points(&self) -> &[Vector2<f64>] {
        &self.points
    }

    pub fn length(&self) -> f64 {
        self.s.last().copied().unwrap_or(0.0)
    }

    pub fn start(&self) -> Vector2<f64> {
        self.points[0]
    }

    pub fn end(&self) -> Vector2<f64> {
        self.points[self.points.len() - 1]
    }

    /// The point at arc length `s` (clamped to the ends).
    pub fn at(&self, s: f64) -> Vector2<f64> {
        let s = s.clamp(0.0, self.length());
        let k = self.s.partition_point(|&x| x < s).clamp(1, self.points.len().max(2) - 1);
        if self.points.len() < 2 {
            return self.points[0];
        }
        let (s0, s1) = (self.s[k - 1], self.s[k]);
        let t = if s1 > s0 { (s - s0) / (s1 - s0) } else { 0.0 };
        self.points[k - 1] + (self.points[k] - self.points[k - 1]) * t
    }

    /// The unit tangent at arc length `s` (of the segment there; +x on a path with no length).
    pub fn tangent(&self, s: f64) -> Vector2<f64> {
        let (a, b) = (self.at(s - 0.5), self.at(s + 0.5));
        let d = b - a;
        if d.norm() > 0.0 { d / d.norm() } else { Vector2::x() }
    }

    /// The same path through points no more than `step` apart (every original point kept).
    pub fn resampled(&self, step: f64) -> Polyline {
        let mut out = vec![self.points[0]];
        for w in self.points.windows(2) {
            let n = ((w[1] - w[0]).norm() / step).ceil().max(1.0) as usize;
            out.extend((1..=n).map(|k| w[0] + (w[1] - w[0]) * (k as f64 / n as f64)));
        }
        Polyline::new(out)
    }

    fn segment(&self, i: usize) -> (Vector2<f64>, Vector2<f64>) {
        (self.points[i], self.points[(i + 1).min(self.points.len() - 1)])
    }

    /// Makes `best` segment i's nearest point to `p` if that is nearer.
    fn offer(&self, i: usize, p: Vector2<f64>, best: &mut Nearest) {
        let (a, b) = self.segment(i);
        let (d, t) = segment_nearest(p, a, b);
        if d < best.distance {
            *best = Nearest { distance: d, s: self.s[i] + t * (self.s[i + 1] - self.s[i]), point: a + (b - a) * t };
        }
    }

    /// The nearest point of the whole polyline to `p`.
    pub fn nearest(&self, p: Vector2<f64>) -> Nearest {
        let n = self.points.len();
        if n == 1 {
            return Nearest { distance: (p - self.points[0]).norm(), s: 0.0, point: self.points[0] };
        }
        let mut best = Nearest { distance: f64::INFINITY, s: 0.0, point: self.points[0] };
        let consider = |i: usize, best: &mut Nearest| self.offer(i, p, best);
        // Rings of cells around p until no unsearched cell can hold anything nearer. A point off
        // the grid starts from its projection q onto the grid's box; for any x in the box
        // |p − x|² ≥ |p − q|² + |q − x|² (q is the nearest point of a convex set), so a ring
        // whose cells lie at least r from q lies at least √(|p − q|² + r²) from p.
        let g = &self.grid;
        let (cx, cy) = g.cell_clamped(p);
        let off = g.off_box(p);
        // Far from the polyline the rings hold more cells than it has segments: then its chunks
        // are searched instead, which bounds a query by the polyline's size over CHUNK.
        if (off / g.cell).powi(2) > (n / 8) as f64 {
            self.by_chunks(p, &mut best);
            return best;
        }
        let mut visited = 0usize;
        for ring in 0..=(g.nx.max(g.ny) as i64 + 1) {
            let reach = (ring as f64 - 1.0).max(0.0) * g.cell;
            if best.distance <= off.hypot(reach) {
                break;
            }
            visited += if ring == 0 { 1 } else { 8 * ring as usize };
            if visited > n / 4 {
                self.by_chunks(p, &mut best);
                return best;
            }
            for (x, y) in ring_cells(cx, cy, ring) {
                if let Some(list) = g.list(x, y) {
                    for &i in list {
                        consider(i as usize, &mut best);
                    }
                }
            }
        }
        if !best.distance.is_finite() {
            self.by_chunks(p, &mut best);
        }
        best
    }

    /// Every segment that can be nearer than `best`: the chunks nearest first, until a chunk's
    /// box lies farther than the best so far.
    fn by_chunks(&self, p: Vector2<f64>, best: &mut Nearest) {
        let mut order: Vec<(f64, usize)> =
            self.chunks.iter().enumerate().map(|(c, (lo, hi))| ((p - p.sup(lo).inf(hi)).norm(), c)).collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        let segments = self.points.len() - 1;
        for (d, c) in order {
            if d >= best.distance {
                break;
            }
            for i in c * CHUNK..((c + 1) * CHUNK).min(segments) {
                self.offer(i, p, best);
            }
        }
    }

    /// The nearest point with arc length in [`s_lo`, `s_hi`]: for following the path forward
    /// without jumping to another of its passes near the same place.
    pub fn nearest_between(&self, p: Vector2<f64>, s_lo: f64, s_hi: f64) -> Nearest {
        let n = self.points.len();
        if n == 1 {
            return self.nearest(p);
        }
        let lo = self.s.partition_point(|&x| x <= s_lo).saturating_sub(1).min(n - 2);
        let hi = self.s.partition_point(|&x| x < s_hi).clamp(lo + 1, n - 1);
        let mut best = Nearest { distance: f64::INFINITY, s: 0.0, point: self.points[0] };
        for i in lo..hi {
            self.offer(i, p, &mut best);
        }
        best
    }
}

/// The cells at Chebyshev distance `ring` from (cx, cy): the ring's top and bottom rows, then
/// its sides between them.
fn ring_cells(cx: i64, cy: i64, ring: i64) -> impl Iterator<Item = (i64, i64)> {
    let rows =
        (-ring..=ring).flat_map(move |dx| [(dx, -ring), (dx, ring)].into_iter().take(if ring == 0 { 1 } else { 2 }));
    let sides = (1 - ring..ring).flat_map(move |dy| [(-ring, dy), (ring, dy)]);
    rows.chain(sides).map(move |(dx, dy)| (cx + dx, cy + dy))
}

impl Grid {
    fn new(points: &[Vector2<f64>], length: f64) -> Grid {
        let (mut lo, mut hi) = (points[0], points[0]);
        for p in points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let span = (hi - lo).max();
        // About as many cells as segments along the path, but never more than 256 a side.
        let cell = (length / points.len().max(1) as f64 * 4.0).max(span / 256.0).max(1e-3);
        let nx = ((hi.x - lo.x) / cell).floor() as usize + 1;
        let ny = ((hi.y - lo.y) / cell).floor() as usize + 1;
        let mut g = Grid { origin: lo, cell, nx, ny, cells: vec![Vec::new(); nx * ny] };
        for i in 0..points.len().saturating_sub(1) {
            let (a, b) = (points[i], points[i + 1]);
            let (Some((x0, y0)), Some((x1, y1))) = (g.cell_of(a.inf(&b)), g.cell_of(a.sup(&b))) else { continue };
            for x in x0..=x1 {
                for y in y0..=y1 {
                    let k = y as usize * g.nx + x as usize;
                    g.cells[k].push(i as u32);
                }
            }
        }
        g
    }

    /// The cell holding `p`'s projection onto the grid.
    fn cell_clamped(&self, p: Vector2<f64>) -> (i64, i64) {
        let x = ((p.x - self.origin.x) / self.cell).floor().clamp(0.0, self.nx as f64 - 1.0);
        let y = ((p.y - self.origin.y) / self.cell).floor().clamp(0.0, self.ny as f64 - 1.0);
        (x as i64, y as i64)
    }

    /// How far `p` lies outside the grid's box (0 inside).
    fn off_box(&self, p: Vector2<f64>) -> f64 {
        let hi = self.origin + Vector2::new(self.nx as f64, self.ny as f64) * self.cell;
        (p - p.sup(&self.origin).inf(&hi)).norm()
    }

    /// The cell holding `p`, or None off the grid.
    fn cell_of(&self, p: Vector2<f64>) -> Option<(i64, i64)> {
        let x = ((p.x - self.origin.x) / self.cell).floor();
        let y = ((p.y - self.origin.y) / self.cell).floor();
        (x >= 0.0 && y >= 0.0 && x < self.nx as f64 && y < self.ny as f64).then_some((x as i64, y as i64))
    }

    fn list(&self, x: i64, y: i64) -> Option<&Vec<u32>> {
        (x >= 0 && y >= 0 && (x as usize) < self.nx && (y as usize) < self.ny)
            .then(|| &self.cells[y as usize * self.nx + x as usize])
    }
}

/// How far a predicted path is from the target.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct PathError {
    /// Symmetric Hausdorff distance, both polylines resampled at 0.5 mm.
    pub hausdorff_mm: f64,
    /// Mean distance from the predicted points (start, then every cycle's end) to the target.
    pub mean_mm: f64,
    /// Distance between the end points.
    pub final_mm: f64,
}

impl PathError {
    /// The error that decides whether the path follows the target, mm: the Hausdorff distance,
    /// or the end's distance from the target's end where that is larger. On a closed target a
    /// path that runs on past the end retraces the start, and the Hausdorff distance cannot see
    /// it; on an open one running on leaves the target, so the two agree.
    pub fn judged_mm(&self) -> f64 {
        self.hausdorff_mm.max(self.final_mm)
    }
}

/// The errors of the polyline `predicted` against `target` (the target already resampled at
/// [`HAUSDORFF_STEP_MM`]).
pub fn path_error(target: &Polyline, predicted: &[Vector2<f64>]) -> PathError {
    path_error_until(target, predicted, &|| false).expect("never stopped")
}

/// [`path_error`], asking `stop` every few thousand points whether to give up (None when it
/// does): a path of millions of steps takes seconds.
pub fn path_error_until(target: &Polyline, predicted: &[Vector2<f64>], stop: &dyn Fn() -> bool) -> Option<PathError> {
    let pred = Polyline::new(predicted.to_vec());
    let mut sum = 0.0;
    let mut seen = 0usize;
    let there = walk_from(target, predicted, |d| {
        sum += d;
        seen += 1;
        !(seen.is_multiple_of(STOP_EVERY) && stop())
    })?;
    let mut back = 0.0f64;
    for chunk in target.points().chunks(STOP_EVERY) {
        if stop() {
            return None;
        }
        back = chunk.iter().map(|q| pred.nearest(*q).distance).fold(back, f64::max);
    }
    Some(PathError {
        hausdorff_mm: there.max(back),
        mean_mm: sum / predicted.len().max(1) as f64,
        final_mm: (pred.end() - target.end()).norm(),
    })
}

/// Points measured between two questions to a `stop`.
const STOP_EVERY: usize = 4096;

/// The farthest the polyline `predicted` strays from `target` (resampled as for
/// [`path_error`]), mm: one side of the Hausdorff distance, so a floor under that of any path
/// that goes on from `predicted`.
pub fn farthest_from(target: &Polyline, predicted: &[Vector2<f64>]) -> f64 {
    walk_from(target, predicted, |_| true).expect("never stopped")
}

/// One pass over `predicted` resampled at [`HAUSDORFF_STEP_MM`] (every original point kept, as
/// `resampled` makes them): each original point's distance from `target` goes to `original`,
/// which says whether to go on, and the largest of all of them is returned (None if it stopped).
fn walk_from(target: &Polyline, predicted: &[Vector2<f64>], mut original: impl FnMut(f64) -> bool) -> Option<f64> {
    let mut there = 0.0f64;
    for (i, p) in predicted.iter().enumerate() {
        let d = target.nearest(*p).distance;
        if !original(d) {
            return None;
        }
        there = there.max(d);
        if let Some(q) = predicted.get(i + 1) {
            let n = ((q - p).norm() / HAUSDORFF_STEP_MM).ceil().max(1.0) as usize;
            for k in 1..n {
                there = there.max(target.nearest(p + (q - p) * (k as f64 / n as f64)).distance);
            }
        }
    }
    Some(there)
}

/// The symmetric Hausdorff distance between `target` (already resampled at `step`) and the
/// polyline `predicted` resampled at `step`, mm: coarser steps for quick estimates.
pub fn hausdorff_of(target: &Polyline, predicted: &Polyline, step: f64) -> f64 {
    let there = predicted.resampled(step).points().iter().map(|p| target.nearest(*p).distance).fold(0.0, f64::max);
    let back = target.points().iter().map(|q| predicted.nearest(*q).distance).fold(0.0, f64::max);
    there.max(back)
}

/// [`PathError::judged_mm`] as [`hausdorff_of`] estimates it.
pub fn judged_of(target: &Polyline, predicted: &Polyline, step: f64) -> f64 {
    hausdorff_of(target, predicted, step).max((predicted.end() - target.end()).norm())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    #[test]
    fn nearest_agrees_with_brute_force() {
        let pts: Vec<_> = (0..200)
            .map(|i| {
                let t = i as f64 * 0.05;
                v(30.0 * t.cos() + t * 4.0, 20.0 * (2.0 * t).sin())
            })
            .collect();
        let line = Polyline::new(pts.clone());
        let mut state = 12345u64;
        let mut rnd = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let p = v(rnd() * 160.0 - 60.0, rnd() * 120.0 - 60.0);
            let brute = pts.windows(2).map(|w| segment_nearest(p, w[0], w[1]).0).fold(f64::INFINITY, f64::min);
            assert!((line.nearest(p).distance - brute).abs() < 1e-9, "{p}");
        }
    }

    #[test]
    fn hausdorff_of_a_shifted_line_is_the_shift_and_sees_a_short_path() {
        let target = Polyline::new(vec![v(0.0, 0.0), v(100.0, 0.0)]).resampled(HAUSDORFF_STEP_MM);
        let e = path_error(&target, &[v(0.0, 2.0), v(50.0, 2.0), v(100.0, 2.0)]);
        assert!(
            (e.hausdorff_mm - 2.0).abs() < 1e-9 && (e.mean_mm - 2.0).abs() < 1e-9 && (e.final_mm - 2.0).abs() < 1e-9
        );
        // Stopping half way is 50 mm off: the target's far end is not covered.
        let e = path_error(&target, &[v(0.0, 0.0), v(50.0, 0.0)]);
        assert!((e.hausdorff_mm - 50.0).abs() < 1e-9 && e.mean_mm == 0.0);
        // Overshooting is off too.
        let e = path_error(&target, &[v(0.0, 0.0), v(130.0, 0.0)]);
        assert!((e.hausdorff_mm - 30.0).abs() < 1e-9);
    }

    #[test]
    fn a_path_that_runs_on_round_a_closed_target_is_judged_by_its_end() {
        // A square, and a path that goes round it and on along the first side for 60 mm.
        let corners = [v(0.0, 0.0), v(100.0, 0.0), v(100.0, 100.0), v(0.0, 100.0), v(0.0, 0.0)];
        let target = Polyline::new(corners.to_vec()).resampled(HAUSDORFF_STEP_MM);
        let mut on = corners.to_vec();
        on.push(v(60.0, 0.0));
        let e = path_error(&target, &on);
        assert!(e.hausdorff_mm < 1e-9 && (e.final_mm - 60.0).abs() < 1e-9 && e.judged_mm() == e.final_mm);
        assert!((judged_of(&target, &Polyline::new(on), 1.0) - 60.0).abs() < 1e-9);
        // On an open target the two agree: running on leaves it.
        let line = Polyline::new(vec![v(0.0, 0.0), v(100.0, 0.0)]).resampled(HAUSDORFF_STEP_MM);
        let e = path_error(&line, &[v(0.0, 0.0), v(130.0, 0.0)]);
        assert_eq!(e.judged_mm(), e.hausdorff_mm);
    }

    #[test]
    fn the_farthest_a_path_strays_is_a_floor_under_its_hausdorff() {
        let target = Polyline::new(vec![v(0.0, 0.0), v(100.0, 0.0)]).resampled(HAUSDORFF_STEP_MM);
        // Half way and on the line: the far end left uncovered counts in the Hausdorff only.
        assert_eq!(farthest_from(&target, &[v(0.0, 0.0), v(50.0, 0.0)]), 0.0);
        // Between two points on the line 3 mm off, the path strays 3 mm, however it goes on.
        let start = [v(0.0, 1.0), v(20.0, 3.0), v(40.0, 1.0)];
        let d = farthest_from(&target, &start);
        assert!((d - 3.0).abs() < 1e-9, "{d}");
        let mut on = start.to_vec();
        on.extend([v(70.0, 0.0), v(100.0, 0.0)]);
        assert!(path_error(&target, &on).hausdorff_mm >= d);
    }

    #[test]
    fn rings_hold_each_cell_once() {
        for ring in 0..5 {
            let mut cells: Vec<_> = ring_cells(3, -2, ring).collect();
            let n = cells.len();
            cells.sort_unstable();
            cells.dedup();
            assert_eq!(cells.len(), n);
            assert_eq!(n as i64, if ring == 0 { 1 } else { 8 * ring });
            assert!(cells.iter().all(|(x, y)| (x - 3).abs().max((y + 2).abs()) == ring));
        }
    }

    #[test]
    fn arc_length_queries() {
        let line = Polyline::new(vec![v(0.0, 0.0), v(10.0, 0.0), v(10.0, 10.0)]);
        assert_eq!(line.length(), 20.0);
        assert_eq!(line.at(15.0), v(10.0, 5.0));
        assert!((line.tangent(15.0) - v(0.0, 1.0)).norm() < 1e-12);
        let n = line.nearest_between(v(12.0, 3.0), 10.0, 20.0);
        assert!((n.s - 13.0).abs() < 1e-12 && (n.distance - 2.0).abs() < 1e-12);
        assert_eq!(line.resampled(0.5).points().len(), 41);
    }
}
