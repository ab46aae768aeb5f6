//! Convex hulls: the folded sheet's facets in 3-D, which it can rest on, and the contact
//! polygon in 2-D, which the COM must stay over.

use crate::model::design::{PointId, PointSet};
use nalgebra::{Vector2, Vector3};
use std::cmp::Ordering;

/// A face of the folded sheet's convex hull: the points on it and its outward normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facet {
    pub points: PointSet,
    /// Outward unit normal, body frame. When the sheet rests on this facet it is "down".
    pub normal: Vector3<f64>,
    /// Three points of the facet spanning the largest triangle; they define its plane.
    pub triple: [PointId; 3],
}

/// Absolute tolerance for coplanarity, as a fraction of the sheet's size.
pub const COPLANAR_TOL: f64 = 1e-9;

pub(super) fn plane_of(points: &[Vector3<f64>; 9], t: [PointId; 3]) -> Option<Vector3<f64>> {
    let [a, b, c] = t.map(|p| points[p.index()]);
    let n = (b - a).cross(&(c - a));
    let len = n.norm();
    (len > 0.0).then(|| n / len)
}

/// Signed distances of all points from the plane through `origin` with normal `n`, and the set
/// of points within `tol` of it. Returns None if some point lies above the plane by more
/// than `tol` (so the plane does not support the hull on that side).
pub(super) fn support(points: &[Vector3<f64>; 9], origin: Vector3<f64>, n: Vector3<f64>, tol: f64) -> Option<PointSet> {
    let mut on = PointSet::EMPTY;
    for (i, p) in points.iter().enumerate() {
        let d = n.dot(&(p - origin));
        if d > tol {
            return None;
        }
        if d >= -tol {
            on = on.with(PointId::from_index(i));
        }
    }
    Some(on)
}

/// The triple of `set` that spans the largest triangle (the best-conditioned plane). A set of
/// fewer than three points (no facet has one) repeats its last point.
pub(super) fn best_triple(points: &[Vector3<f64>; 9], set: PointSet) -> [PointId; 3] {
    let mut ids = [PointId::V; 9];
    let mut n = 0;
    for p in set.iter() {
        ids[n] = p;
        n += 1;
    }
    if n < 3 {
        let last = ids[n.saturating_sub(1)];
        return [ids[0], if n > 1 { ids[1] } else { last }, last];
    }
    let ids = &ids[..n];
    let mut best = ([ids[0], ids[1], ids[2]], -1.0);
    for i in 0..ids.len() {
        for j in i + 1..ids.len() {
            for k in j + 1..ids.len() {
                let [a, b, c] = [ids[i], ids[j], ids[k]].map(|p| points[p.index()]);
                let area = (b - a).cross(&(c - a)).norm_squared();
                if area > best.1 {
                    best = ([ids[i], ids[j], ids[k]], area);
                }
            }
        }
    }
    best.0
}

/// All facets of the convex hull of the nine points, coplanar triangles merged.
pub fn hull_facets(points: &[Vector3<f64>; 9], tol: f64) -> Vec<Facet> {
    let mut facets: Vec<Facet> = Vec::new();
    let area_tol = tol * tol;
    for i in 0..9 {
        for j in i + 1..9 {
            for k in j + 1..9 {
                let (a, b, c) = (points[i], points[j], points[k]);
                let cross = (b - a).cross(&(c - a));
                if cross.norm() <= area_tol.max(1e-300) {
                    continue;
                }
                let n = cross.normalize();
                for n in [n, -n] {
                    if let Some(on) = support(points, a, n, tol)
                        && !facets.iter().any(|f| f.points == on)
                    {
                        let triple = best_triple(points, on);
                        let mut normal = plane_of(points, triple).unwrap_or(n);
                        if normal.dot(&n) < 0.0 {
                            normal = -normal;
                        }
                        facets.push(Facet { points: on, normal, triple });
                    }
                }
            }
        }
    }
    facets
}

/// Convex hull (CCW, collinear points dropped) of at most nine planar points (the rest are
/// ignored), by the monotone chain; sorts `pts` in place. Returns the hull's vertices and their
/// count (fewer than three points come back as they are).
pub fn convex_hull_2d(pts: &mut [(PointId, Vector2<f64>)]) -> ([(PointId, Vector2<f64>); 18], usize) {
    let mut hull = [(PointId::V, Vector2::zeros()); 18];
    let len = convex_hull_into(pts, &mut hull);
    (hull, len)
}

/// [`convex_hull_2d`] into the caller's `hull`: the step's hot path keeps the hull on its own
/// stack rather than copying it back.
pub(super) fn convex_hull_into(pts: &mut [(PointId, Vector2<f64>)], hull: &mut [(PointId, Vector2<f64>); 18]) -> usize {
    let n = pts.len().min(9);
    let pts = &mut pts[..n];
    pts.sort_unstable_by(|a, b| a.1.x.total_cmp(&b.1.x).then(a.1.y.total_cmp(&b.1.y)));
    monotone_chain(pts, |p| p.1, hull)
}

/// The monotone chain over `sorted` (by x, then y), `at` giving each item's place: the hull's
/// items CCW, collinear ones dropped, written to `hull` (room for twice the items); returns
/// their count. Fewer than three items are the hull as they are.
pub(super) fn monotone_chain<T: Copy>(sorted: &[T], at: impl Fn(&T) -> Vector2<f64>, hull: &mut [T]) -> usize {
    let n = sorted.len();
    if n < 3 {
        hull[..n].copy_from_slice(sorted);
        return n;
    }
    let cross = |o: &T, a: &T, b: &T| (at(a) - at(o)).perp(&(at(b) - at(o)));
    let mut len = 0;
    for pass in 0..2 {
        let start = len;
        for k in 0..n {
            let p = if pass == 0 { sorted[k] } else { sorted[n - 1 - k] };
            // Not a left turn (a NaN is none either): drop the middle point.
            while len >= start + 2
                && cross(&hull[len - 2], &hull[len - 1], &p).partial_cmp(&0.0) != Some(Ordering::Greater)
            {
                len -= 1;
            }
            hull[len] = p;
            len += 1;
        }
        len -= 1;
    }
    len
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    #[test]
    fn a_hull_of_nan_points_is_no_longer_than_its_input() {
        // Found by tests/fuzz.rs: NaN never turned right, so nothing was popped and three
        // points made a hull of four.
        use PointId::*;
        let nan = v(f64::NAN, f64::NAN);
        let mut pts = [(V, nan), (EA, nan), (EB, v(1.0, 2.0))];
        let (_, len) = convex_hull_2d(&mut pts);
        assert!(len <= 3, "{len}");
        let mut all_nan = [(V, nan); 9];
        assert!(convex_hull_2d(&mut all_nan).1 <= 9);
    }

    fn ids(hull: &[(PointId, Vector2<f64>)]) -> Vec<PointId> {
        hull.iter().map(|p| p.0).collect()
    }

    #[test]
    fn the_hull_is_counter_clockwise_without_interior_or_collinear_points() {
        use PointId::*;
        let mut pts = [
            (KTR, v(10.0, 10.0)),
            (V, v(5.0, 5.0)),
            (KBL, v(0.0, 0.0)),
            (EA, v(5.0, 0.0)),
            (KBR, v(10.0, 0.0)),
            (KTL, v(0.0, 10.0)),
            (EB, v(10.0, 10.0)),
        ];
        let (hull, len) = convex_hull_2d(&mut pts);
        let hull = &hull[..len];
        assert_eq!(len, 4, "{hull:?}");
        // Twice the signed area is positive going CCW.
        let area: f64 = (0..len).map(|k| hull[k].1.perp(&hull[(k + 1) % len].1)).sum();
        assert!((area - 200.0).abs() < 1e-12);
        assert!(!ids(hull).contains(&V) && !ids(hull).contains(&EA));
        // Fewer than three points come back as they are (sorted); at most nine are read.
        let mut two = [(EC, v(1.0, 0.0)), (ED, v(0.0, 0.0))];
        let (hull, len) = convex_hull_2d(&mut two);
        assert_eq!(ids(&hull[..len]), vec![ED, EC]);
        let mut many: Vec<_> =
            (0..20).map(|k| (V, v((k as f64).cos() * (k as f64), (k as f64).sin() * (k as f64)))).collect();
        let (_, len) = convex_hull_2d(&mut many);
        assert!(len <= 9);
        // All on one line: the two ends.
        let mut line = [(KBL, v(0.0, 0.0)), (EA, v(1.0, 1.0)), (KTR, v(2.0, 2.0))];
        let (hull, len) = convex_hull_2d(&mut line);
        assert_eq!(ids(&hull[..len]), vec![KBL, KTR]);
    }
}
