//! The normal forces (docs/model.md §3): how the contacts share the weight, a barycentric
//! closed form on a proper triangle and otherwise the minimum-norm QP.

use super::hull::monotone_chain;
use crate::model::friction::SolveStatus;
use nalgebra::{Matrix3, Vector2, Vector3};
use std::cmp::Ordering;

/// Why no normal forces balance the weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ForceError {
    /// The COM lies outside the contacts' hull: the sheet cannot stand on them.
    Outside,
    /// The minimum-norm solve did not converge (numerics, not physics).
    NotConverged(SolveStatus),
    /// A position or the weight is not a finite number, or a position too large (beyond
    /// 1e150 mm) to compute with.
    NotFinite,
}

/// Normal forces on the contacts for weight `weight` acting at `com` (ground coordinates).
/// Three contacts spanning a proper triangle: barycentric. More, or three nearly collinear: the
/// minimum-norm non-negative solution. `out[k]` is the force on `contacts[k]`.
///
/// ```
/// use nalgebra::Vector2;
/// use origami_crawl::model::contact::normal_forces;
/// let q = [Vector2::new(0.0, 0.0), Vector2::new(10.0, 0.0), Vector2::new(0.0, 10.0)];
/// let mut n = [0.0; 3];
/// normal_forces(&q, Vector2::new(2.0, 3.0), 1.0, &mut n).unwrap();
/// assert!((n[0] - 0.5).abs() < 1e-12 && (n[1] - 0.2).abs() < 1e-12 && (n[2] - 0.3).abs() < 1e-12);
/// ```
pub fn normal_forces(
    contacts: &[Vector2<f64>],
    com: Vector2<f64>,
    weight: f64,
    out: &mut [f64],
) -> Result<SolveStatus, ForceError> {
    let n = contacts.len().min(out.len());
    let (contacts, out) = (&contacts[..n], &mut out[..n]);
    // Products of two coordinate differences must stay finite.
    if !(weight.is_finite() && com.iter().chain(contacts.iter().flat_map(|q| q.iter())).all(|x| x.abs() <= 1e150)) {
        return Err(ForceError::NotFinite);
    }
    if n == 3 {
        let (a, b, c) = (contacts[0], contacts[1], contacts[2]);
        let area = (b - a).perp(&(c - a));
        let size = (b - a).norm_squared().max((c - a).norm_squared()).max((c - b).norm_squared());
        // A sliver triangle makes the barycentric weights cancel: it is nearly a line contact,
        // which the minimum-norm solve handles.
        if area.abs() > 1e-9 * size {
            let bary = [
                (b - com).perp(&(c - com)) / area,
                (c - com).perp(&(a - com)) / area,
                (a - com).perp(&(b - com)) / area,
            ];
            if bary.iter().all(|&x| x >= 0.0) {
                out.iter_mut().zip(bary).for_each(|(o, x)| *o = weight * x);
                return Ok(SolveStatus::EXACT);
            }
            // A negative weight is the COM's distance beyond the opposite edge over the
            // opposite contact's height. Within 1e-9 of the triangle's size the COM counts as
            // on that edge (as `balance` counts it inside), and the edge carries it: weighted
            // as such, a thin triangle would fail on a COM rounding put 1e-14 mm outside.
            let edge = [(c - b).norm(), (a - c).norm(), (b - a).norm()];
            let slack = |i: usize| 1e-9 * size.sqrt() * edge[i] / area.abs();
            if (0..3).any(|i| bary[i] < -slack(i)) {
                return Err(ForceError::Outside);
            }
            return Ok(on_a_triangle_edge(contacts, com, weight, bary, out));
        }
    }
    min_norm_forces(contacts, com, weight, out)
}

/// Forces for a COM that lies on the boundary of the contact triangle to within rounding
/// (some barycentric weight slightly negative): the contacts with negative weight carry
/// nothing, the rest hold the COM's nearest point on their edge (or their one corner). The
/// forces sum to the weight; the residual is the moment the shift leaves, relative to the
/// weight and the triangle's size.
fn on_a_triangle_edge(
    contacts: &[Vector2<f64>],
    com: Vector2<f64>,
    weight: f64,
    bary: [f64; 3],
    out: &mut [f64],
) -> SolveStatus {
    let keep: Vec<usize> = (0..3).filter(|&i| bary[i] >= 0.0).collect();
    out.iter_mut().for_each(|o| *o = 0.0);
    let held = match keep[..] {
        [i, j] => {
            let (p, q) = (contacts[i], contacts[j]);
            let e = q - p;
            let t = if e.norm_squared() > 0.0 { (e.dot(&(com - p)) / e.norm_squared()).clamp(0.0, 1.0) } else { 0.5 };
            out[i] = weight * (1.0 - t);
            out[j] = weight * t;
            p + e * t
        }
        [i] => {
            out[i] = weight;
            contacts[i]
        }
        // Three non-negative weights never get here, and they sum to one, so at least one is.
        _ => {
            let i = (0..3).max_by(|&x, &y| bary[x].total_cmp(&bary[y])).unwrap_or(0);
            out[i] = weight;
            contacts[i]
        }
    };
    let size = (0..3).map(|i| (contacts[i] - contacts[(i + 1) % 3]).norm()).fold(0.0, f64::max).max(1e-300);
    SolveStatus::Solved { iterations: 1, residual: (held - com).norm() / size }
}

/// min ½|N|² s.t. ΣN = W, Σ N (q − c) = 0, N ≥ 0, through its dual: N = max(0, Gᵀλ), solved
/// for λ ∈ R³ by semismooth Newton with backtracking on the (convex, C¹) dual objective. Its
/// gradient is the primal residual, so the solve has converged when that vanishes.
fn min_norm_forces(
    contacts: &[Vector2<f64>],
    com: Vector2<f64>,
    weight: f64,
    out: &mut [f64],
) -> Result<SolveStatus, ForceError> {
    let n = contacts.len();
    if n == 0 {
        return Err(ForceError::Outside);
    }
    let scale = contacts.iter().map(|q| (q - com).norm()).fold(0.0, f64::max).max(1e-300);
    // The moment rows are written in the contacts' principal axes, each scaled by the
    // contacts' spread along it: the same constraints, so the same forces, but a dual of
    // moderate size. In one fixed scale, contacts nearly on a line with the COM on it (a
    // sliver, an edge contact with a point beside it) need a dual that grows as the inverse
    // of their width, and its rounding then swamps the residual. Exactly collinear contacts
    // drop the row across them (their moments across it vanish).
    let axes = principal_axes(contacts.iter().map(|q| q - com));
    let spread = |axis: &Vector2<f64>| contacts.iter().map(|q| axis.dot(&(q - com)).abs()).fold(0.0, f64::max);
    let (su, sv) = (spread(&axes.0), spread(&axes.1));
    let (iu, iv) = (if su > 0.0 { 1.0 / su } else { 0.0 }, if sv > 0.0 { 1.0 / sv } else { 0.0 });
    let problem = MinNorm {
        n,
        col: |i: usize| {
            let d = contacts[i] - com;
            Vector3::new(1.0, axes.0.dot(&d) * iu, axes.1.dot(&d) * iv)
        },
    };
    let mut status = problem.solve(out);
    // Outside the contacts' hull the primal is infeasible and the dual unbounded: that is
    // physics. Outside it by rounding (a COM on the edge of a sliver, 1e-14 mm beyond it),
    // the dual runs off just the same: there the contacts on that edge carry the COM.
    if !status.converged()
        && let Some(edge) = on_the_hull_boundary(contacts, com, 1e-9 * scale, out)
    {
        status = edge;
    }
    if status.converged() {
        out.iter_mut().for_each(|x| *x *= weight);
        return Ok(status);
    }
    if in_hull(contacts, com, 1e-9 * scale) { Err(ForceError::NotConverged(status)) } else { Err(ForceError::Outside) }
}

/// Forces (per unit weight) for a COM within `tol` mm of the boundary of the contacts'
/// convex hull: the contacts on the nearest hull edge hold the COM's nearest point on it,
/// shared as the minimum-norm split along the edge. None if the COM is farther inside or
/// outside. The residual is the imbalance, relative to the weight and the contacts' extent.
fn on_the_hull_boundary(
    contacts: &[Vector2<f64>],
    com: Vector2<f64>,
    tol: f64,
    out: &mut [f64],
) -> Option<SolveStatus> {
    let hull = hull_indices(contacts);
    let scale = contacts.iter().map(|q| (q - com).norm()).fold(0.0, f64::max).max(1e-300);
    // The edge the COM lies farthest beyond (inside: the nearest), outward normal to the
    // right of the CCW hull; a hull of two points is its segment.
    let mut best: Option<(f64, usize, usize)> = None;
    for k in 0..hull.len() {
        let (i, j) = (hull[k], hull[(k + 1) % hull.len()]);
        let e = contacts[j] - contacts[i];
        let len = e.norm();
        if len.partial_cmp(&0.0) != Some(Ordering::Greater) {
            continue;
        }
        let beyond = Vector2::new(e.y, -e.x).dot(&(com - contacts[i])) / len;
        let beyond = if hull.len() == 2 { beyond.abs() } else { beyond };
        if best.is_none_or(|b| beyond > b.0) {
            best = Some((beyond, i, j));
        }
    }
    let (a, e, along) = match best {
        Some((beyond, i, j)) if beyond.abs() <= tol => {
            let len = (contacts[j] - contacts[i]).norm();
            let e = (contacts[j] - contacts[i]) / len;
            (contacts[i], e, e.dot(&(com - contacts[i])).clamp(0.0, len))
        }
        // One point (or several at one place): it holds the COM if the COM is there.
        None if !hull.is_empty() && (contacts[hull[0]] - com).norm() <= tol => {
            (contacts[hull[0]], Vector2::new(1.0, 0.0), 0.0)
        }
        _ => return None,
    };
    let held = a + e * along;
    if !matches!((held - com).norm().partial_cmp(&tol), Some(Ordering::Less | Ordering::Equal)) {
        return None;
    }
    // On the edge means on its line to rounding: a contact a resolvable distance off it (the
    // apex of a sliver) would make a moment across it.
    let rounding = 1e3 * f64::EPSILON * scale;
    let on: Vec<usize> = (0..contacts.len()).filter(|&i| e.perp(&(contacts[i] - a)).abs() <= rounding).collect();
    let spread = on.iter().map(|&i| e.dot(&(contacts[i] - held)).abs()).fold(0.0, f64::max);
    let inv = if spread > 0.0 { 1.0 / spread } else { 0.0 };
    let problem =
        MinNorm { n: on.len(), col: |k: usize| Vector3::new(1.0, e.dot(&(contacts[on[k]] - held)) * inv, 0.0) };
    let mut share = vec![0.0; on.len()];
    let SolveStatus::Solved { iterations, residual } = problem.solve(&mut share) else { return None };
    out.iter_mut().for_each(|x| *x = 0.0);
    for (k, &i) in on.iter().enumerate() {
        out[i] = share[k];
    }
    Some(SolveStatus::Solved { iterations, residual: residual.max((held - com).norm() / scale) })
}

/// The convex hull of the points, CCW, collinear points dropped (monotone chain), as indices.
fn hull_indices(points: &[Vector2<f64>]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).filter(|&i| points[i].iter().all(|x| x.is_finite())).collect();
    order.sort_by(|&a, &b| points[a].x.total_cmp(&points[b].x).then(points[a].y.total_cmp(&points[b].y)));
    order.dedup_by(|a, b| points[*a] == points[*b]);
    let mut hull = vec![0; 2 * order.len()];
    let len = monotone_chain(&order, |&i| points[i], &mut hull);
    hull.truncate(len);
    hull
}

/// The minimum-norm force problem in scaled coordinates: column i of G.
struct MinNorm<F: Fn(usize) -> Vector3<f64>> {
    n: usize,
    col: F,
}

impl<F: Fn(usize) -> Vector3<f64>> MinNorm<F> {
    /// Semismooth Newton on the dual. Forces (per unit weight) in `out`; converged when the
    /// imbalance ‖G N − g‖ is below 1e-11, the residual being that imbalance.
    fn solve(&self, out: &mut [f64]) -> SolveStatus {
        let (n, col) = (self.n, &self.col);
        let g = Vector3::new(1.0, 0.0, 0.0);
        let forces = |lambda: &Vector3<f64>, out: &mut [f64]| {
            for (i, o) in out.iter_mut().enumerate().take(n) {
                *o = col(i).dot(lambda).max(0.0);
            }
        };
        let dual = |lambda: &Vector3<f64>| {
            (0..n).map(|i| 0.5 * col(i).dot(lambda).max(0.0).powi(2)).sum::<f64>() - g.dot(lambda)
        };
        // The residual: the force and moment imbalance, each moment relative to the contacts'
        // spread along its axis, so that a sliver balances across its width too.
        let imbalance =
            |lambda: &Vector3<f64>| (0..n).fold(-g, |acc, i| acc + col(i) * col(i).dot(lambda).max(0.0)).norm();
        // What rounding leaves in the dual's value: each ½Nᵢ² carries Nᵢ times the error of
        // Nᵢ = colᵢ·λ (about ε|colᵢ||λ|), and the sum adds ε per term.
        let rounding = |lambda: &Vector3<f64>| {
            let size: f64 = (0..n).map(|i| col(i).dot(lambda).max(0.0) * (col(i).norm() * lambda.norm() + 1.0)).sum();
            16.0 * f64::EPSILON * (n as f64 * size + lambda.x.abs())
        };
        // Start from the unconstrained minimum-norm solution, λ = (GGᵀ)⁻¹ g; collinear
        // contacts make GGᵀ singular along a direction the dual is flat in, hence the ridge.
        let mut ggt = Matrix3::identity() * 1e-12;
        for i in 0..n {
            ggt += col(i) * col(i).transpose();
        }
        let Some(inverse) = ggt.try_inverse() else { return SolveStatus::NumericalError };
        let mut lambda = inverse * g;
        let (mut iterations, mut residual) = (0, f64::INFINITY);
        for it in 1..=100 {
            iterations = it;
            forces(&lambda, out);
            let mut grad = -g;
            let mut hess = Matrix3::identity() * 1e-14;
            for (i, &f) in out.iter().enumerate().take(n) {
                grad += col(i) * f;
                if col(i).dot(&lambda) > 0.0 {
                    hess += col(i) * col(i).transpose();
                }
            }
            residual = imbalance(&lambda);
            // Rounding leaves about 1e-13 of the residual.
            if residual < 1e-11 {
                return SolveStatus::Solved { iterations, residual };
            }
            let stalled = SolveStatus::InsufficientProgress { iterations, residual };
            let Some(step) = hess.try_inverse().map(|h| h * -grad) else { return stalled };
            // Near the solution the decrease a step promises (−grad·step, about residual²)
            // falls below the rounding of the dual's value long before the residual reaches
            // its own floor: backtracking on the dual then sees only noise. There the full
            // step is exact on the current active set; it is taken if it shrinks the residual.
            if -grad.dot(&step) <= rounding(&lambda) {
                let trial = lambda + step;
                if imbalance(&trial) >= residual {
                    return stalled;
                }
                lambda = trial;
                continue;
            }
            let f0 = dual(&lambda);
            let mut t = 1.0;
            while dual(&(lambda + step * t)) > f0 + 1e-4 * t * grad.dot(&step) && t > 1e-12 {
                t *= 0.5;
            }
            if t <= 1e-12 {
                return stalled;
            }
            lambda += step * t;
        }
        SolveStatus::MaxIterations { iterations, residual }
    }
}

/// Orthonormal principal axes of a planar point cloud (about the origin): the eigenvectors of
/// Σ d dᵀ, the major first. No trigonometry: the eigenvector of a symmetric 2×2 matrix from
/// the row that is better conditioned.
fn principal_axes(ds: impl Iterator<Item = Vector2<f64>>) -> (Vector2<f64>, Vector2<f64>) {
    let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
    for d in ds {
        a += d.x * d.x;
        b += d.x * d.y;
        c += d.y * d.y;
    }
    let major = 0.5 * (a + c) + (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (p, q) = (Vector2::new(b, major - a), Vector2::new(major - c, b));
    let e = if p.norm_squared() >= q.norm_squared() { p } else { q };
    let len = e.norm();
    let u = if len > 0.0 && len.is_finite() { e / len } else { Vector2::new(1.0, 0.0) };
    (u, Vector2::new(-u.y, u.x))
}

/// Whether `com` lies in the convex hull of `contacts` (to `tol` mm): it does unless the
/// directions to the contacts leave a gap wider than a half turn.
fn in_hull(contacts: &[Vector2<f64>], com: Vector2<f64>, tol: f64) -> bool {
    let mut angles = Vec::with_capacity(contacts.len());
    for q in contacts {
        let d = q - com;
        if d.norm() <= tol {
            return true;
        }
        angles.push(d.y.atan2(d.x));
    }
    angles.sort_by(f64::total_cmp);
    let (Some(first), Some(last)) = (angles.first(), angles.last()) else { return false };
    let gap = angles.windows(2).map(|w| w[1] - w[0]).fold(first + std::f64::consts::TAU - last, f64::max);
    gap <= std::f64::consts::PI + 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::normal_forces_clarabel;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    /// Solves and checks what every answer must satisfy: finite, non-negative, and balancing
    /// the weight and its moment about the COM.
    fn balanced(q: &[Vector2<f64>], com: Vector2<f64>, weight: f64) -> Vec<f64> {
        let mut n = vec![0.0; q.len()];
        let status = normal_forces(q, com, weight, &mut n).unwrap_or_else(|e| panic!("{e:?} for {q:?}, COM {com}"));
        assert!(status.converged());
        assert!(n.iter().all(|f| f.is_finite() && *f >= 0.0), "{n:?}");
        let total: f64 = n.iter().sum();
        assert!((total - weight).abs() <= 1e-9 * weight, "ΣN = {total}, W = {weight}");
        let spread = q.iter().map(|p| (p - com).norm()).fold(0.0, f64::max);
        let moment: Vector2<f64> = q.iter().zip(&n).map(|(p, f)| (p - com) * *f).sum();
        assert!(moment.norm() <= 1e-9 * weight * spread.max(1.0), "moment {moment}");
        n
    }

    fn close_to_clarabel(q: &[Vector2<f64>], com: Vector2<f64>, n: &[f64], tol: f64) {
        let reference = normal_forces_clarabel(q, com, 1.0).expect("Clarabel solves");
        for (a, b) in n.iter().zip(&reference) {
            assert!((a - b).abs() < tol, "{n:?} vs Clarabel {reference:?}");
        }
    }

    #[test]
    fn a_proper_triangle_carries_the_barycentric_weights() {
        let q = [v(0.0, 0.0), v(30.0, 0.0), v(0.0, 60.0)];
        let com = v(6.0, 12.0);
        let n = balanced(&q, com, 2.0);
        // Barycentric coordinates of (6, 12): 1 − 0.2 − 0.2, 0.2, 0.2.
        for (got, want) in n.iter().zip([1.2, 0.4, 0.4]) {
            assert!((got - want).abs() < 1e-12, "{n:?}");
        }
        let mut out = [0.0; 3];
        assert_eq!(normal_forces(&q, com, 2.0, &mut out), Ok(SolveStatus::EXACT));
        // The order of the contacts does not matter.
        let n2 = balanced(&[q[2], q[0], q[1]], com, 2.0);
        assert!((n2[0] - 0.4).abs() < 1e-12 && (n2[1] - 1.2).abs() < 1e-12);
    }

    #[test]
    fn a_sliver_triangle_with_the_com_on_its_long_edge_balances() {
        // The third contact lies 1e-5 mm to 1e-12 mm off the 100 mm edge: below 2e-7 mm,
        // |area| ≤ 1e-9·edge², a sliver, where barycentric weights would be ratios of
        // cancelling products. With the COM on the edge the apex carries nothing (it alone
        // would make a moment across the edge); exactly on the line it shares the load.
        for apex in [1e-5, -1e-6, 1e-8, 1e-12, 0.0] {
            let q = [v(0.0, 0.0), v(100.0, 0.0), v(50.0, apex)];
            for x in [0.0, 30.0, 50.0, 99.0] {
                let com = v(x, 0.0);
                let n = balanced(&q, com, 1.0);
                if apex != 0.0 {
                    assert!(n[2] < 1e-9 && (n[0] - (1.0 - x / 100.0)).abs() < 1e-9, "apex {apex}, COM {com}: {n:?}");
                }
                // Clarabel's own scaling cannot see an apex 1e-12 of the edge off the line.
                if apex.abs() >= 1e-8 || apex == 0.0 {
                    close_to_clarabel(&q, com, &n, 1e-6);
                }
            }
        }
        // The COM inside a sliver: its barycentric weights, however thin the triangle.
        for apex in [1e-6, 1e-9] {
            let q = [v(0.0, 0.0), v(100.0, 0.0), v(50.0, apex)];
            let com = v(50.0, 0.5 * apex);
            let n = balanced(&q, com, 1.0);
            assert!((n[2] - 0.5).abs() < 1e-6 && (n[0] - 0.25).abs() < 1e-6, "apex {apex}: {n:?}");
        }
    }

    #[test]
    fn collinear_contacts_share_the_weight_along_their_line() {
        // Three and four contacts on one line through the COM: the minimum-norm split.
        let q = [v(-40.0, -20.0), v(0.0, 0.0), v(60.0, 30.0)];
        let n = balanced(&q, v(10.0, 5.0), 1.0);
        close_to_clarabel(&q, v(10.0, 5.0), &n, 1e-6);
        let q4 = [v(-40.0, -20.0), v(0.0, 0.0), v(20.0, 10.0), v(60.0, 30.0)];
        let n = balanced(&q4, v(10.0, 5.0), 1.0);
        close_to_clarabel(&q4, v(10.0, 5.0), &n, 1e-6);
        // Off the line they cannot hold the sheet.
        let mut out = [0.0; 3];
        assert_eq!(normal_forces(&q, v(10.0, 6.0), 1.0, &mut out), Err(ForceError::Outside));
    }

    #[test]
    fn four_nearly_collinear_contacts_converge_below_the_dual_rounding() {
        // From four designs of the paper grid near flat (β 178.5°–179.5°): the contacts lie
        // within a few mm of a 170 mm line. Newton's residual stalled at 1e-11 (the
        // backtracking could no longer see the dual decrease) and the designs failed as
        // numerical. Scaled to the contacts' own spread across the line they converge at once.
        let cases = [
            (
                [
                    v(-0.006304671098310455, 15.593644273837782),
                    v(-0.3478469200413241, 74.18216521670949),
                    v(-1.7731352012171202, -53.97237972376311),
                    v(-0.4167842720303536, 80.9999263725496),
                ],
                v(-0.41082033311833765, 33.57947478317921),
            ),
            (
                [
                    v(0.8371553975487149, -8.018519060330775),
                    v(1.3633300430664406, -77.94343538694916),
                    v(1.7949331923124117, -89.9934220016163),
                    v(4.749539656976969, 44.77141567755775),
                ],
                v(1.2340636508043408, -38.79054093393952),
            ),
            (
                [
                    v(0.23188331355488334, -4.7683063577553435),
                    v(0.06692410443147989, -74.1827028422405),
                    v(0.25862697227701015, -108.00026916482217),
                    v(1.043069421304517, 26.98216139910169),
                ],
                v(0.24715564226665637, -44.96373162531857),
            ),
            (
                [
                    v(0.5439046221155397, -4.741418344876002),
                    v(1.4223775181805822, 74.16900354446082),
                    v(2.720766252128172, -53.93244685115523),
                    v(1.5837762894253233, 80.9852026299648),
                ],
                v(1.0101274347582436, 33.57389980368389),
            ),
        ];
        for (q, com) in cases {
            let mut out = [0.0; 4];
            let status = normal_forces(&q, com, 1.0, &mut out).unwrap();
            assert!(status.converged() && status.iterations() <= 3, "{status:?}");
            let n = balanced(&q, com, 1.0);
            close_to_clarabel(&q, com, &n, 1e-8);
        }
    }

    #[test]
    fn a_com_outside_the_contacts_cannot_stand() {
        let mut out = [0.0; 4];
        let tri = [v(0.0, 0.0), v(10.0, 0.0), v(0.0, 10.0)];
        assert_eq!(normal_forces(&tri, v(8.0, 8.0), 1.0, &mut out), Err(ForceError::Outside));
        assert_eq!(normal_forces(&tri, v(-0.1, 5.0), 1.0, &mut out), Err(ForceError::Outside));
        let square = [v(0.0, 0.0), v(10.0, 0.0), v(10.0, 10.0), v(0.0, 10.0)];
        assert_eq!(normal_forces(&square, v(10.5, 5.0), 1.0, &mut out), Err(ForceError::Outside));
        // On the boundary is inside: the edge's two contacts carry it all.
        let n = balanced(&square, v(10.0, 5.0), 1.0);
        assert!(n[0] < 1e-9 && n[3] < 1e-9 && (n[1] - 0.5).abs() < 1e-9, "{n:?}");
    }

    #[test]
    fn a_com_just_beyond_an_edge_by_rounding_rests_on_that_edge() {
        // A thin triangle (apex 1e-6 of the edge off it: barycentric) with the COM 1e-14 mm
        // beyond its long edge: the apex's weight is −1e-8, which read as a weight would say
        // "cannot stand"; as a distance it is rounding. The edge carries the COM by the lever
        // rule, and the forces still sum to the weight.
        let q = [v(0.0, 0.0), v(100.0, 0.0), v(40.0, 1e-4)];
        let n = balanced(&q, v(25.0, -1e-14), 1.0);
        assert!(n[2] == 0.0 && (n[0] - 0.75).abs() < 1e-12 && (n[1] - 0.25).abs() < 1e-12, "{n:?}");
        // A resolvable distance beyond it (1e-6 mm) cannot stand.
        let mut out = [0.0; 3];
        assert_eq!(normal_forces(&q, v(25.0, -1e-6), 1.0, &mut out), Err(ForceError::Outside));
        // Beyond a corner by rounding: that corner carries it all.
        let n = balanced(&q, v(-1e-14, -1e-14), 1.0);
        assert!((n[0] - 1.0).abs() < 1e-12, "{n:?}");
    }

    #[test]
    fn non_finite_input_is_an_error() {
        let q = [v(0.0, 0.0), v(10.0, 0.0), v(0.0, 10.0)];
        let mut out = [0.0; 3];
        assert_eq!(normal_forces(&q, v(f64::NAN, 1.0), 1.0, &mut out), Err(ForceError::NotFinite));
        assert_eq!(normal_forces(&q, v(1.0, 1.0), f64::INFINITY, &mut out), Err(ForceError::NotFinite));
        assert_eq!(
            normal_forces(&[q[0], v(f64::NAN, 0.0), q[2]], v(1.0, 1.0), 1.0, &mut out),
            Err(ForceError::NotFinite)
        );
        // Found by tests/fuzz.rs: a COM at 1e308 mm overflowed the barycentric weights into a
        // "converged" answer with an infinite residual.
        assert_eq!(normal_forces(&q, v(-3.9e230, 1e308), 1.0, &mut out), Err(ForceError::NotFinite));
    }

    #[test]
    fn no_one_or_two_contacts() {
        let mut out = [0.0; 2];
        assert_eq!(normal_forces(&[], v(0.0, 0.0), 1.0, &mut out), Err(ForceError::Outside));
        // One contact holds the sheet only under its COM.
        let n = balanced(&[v(3.0, 4.0)], v(3.0, 4.0), 2.0);
        assert!((n[0] - 2.0).abs() < 1e-9);
        assert_eq!(normal_forces(&[v(3.0, 4.0)], v(3.0, 5.0), 1.0, &mut out), Err(ForceError::Outside));
        // Two: the lever rule on their segment, nothing off it.
        let n = balanced(&[v(0.0, 0.0), v(40.0, 0.0)], v(10.0, 0.0), 1.0);
        assert!((n[0] - 0.75).abs() < 1e-9 && (n[1] - 0.25).abs() < 1e-9, "{n:?}");
        assert_eq!(normal_forces(&[v(0.0, 0.0), v(40.0, 0.0)], v(10.0, 1.0), 1.0, &mut out), Err(ForceError::Outside));
        assert_eq!(normal_forces(&[v(0.0, 0.0), v(40.0, 0.0)], v(50.0, 0.0), 1.0, &mut out), Err(ForceError::Outside));
        // The output's length limits the contacts used.
        let mut one = [0.0; 1];
        assert_eq!(
            normal_forces(&[v(0.0, 0.0), v(40.0, 0.0)], v(0.0, 0.0), 1.0, &mut one).map(|s| s.converged()),
            Ok(true)
        );
        assert!((one[0] - 1.0).abs() < 1e-9);
    }
}
