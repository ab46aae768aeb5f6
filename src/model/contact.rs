//! Resting on the substrate (MODEL.md §3): the convex hull's facets, quasi-static facet
//! tracking with tipping, and the normal forces.
//!
//! Frames: facets live in the body frame. The *ground frame* of a facet turns the body so that
//! the facet's outward normal points along −z (the minimal rotation that does so); the world
//! frame is the ground frame turned about z and shifted (see [`crate::model::crawl::Pose`]).

use super::design::{PointId, PointSet};
use super::friction::SolveStatus;
use super::kinematics::FoldedShape;
use super::sheet::FlatSheet;
use crate::math::{fit_rotation_2d, kabsch, rodrigues};
use nalgebra::{Matrix3, Vector2, Vector3};

/// A face of the folded sheet's convex hull: the points on it and its outward normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facet {
    pub points: PointSet,
    /// Outward unit normal, body frame. When the sheet rests on this facet it is "down".
    pub normal: Vector3<f64>,
    /// Three points of the facet spanning the largest triangle; they define its plane.
    pub triple: [PointId; 3],
}

/// Why the sheet cannot rest (MODEL.md §3's three causes of "cannot stand").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StandError {
    /// No stable facet: tipping did not settle, or no forces balance the weight.
    NoStableFacet,
    /// The resting facet contains the vertex.
    VertexDown,
    /// The resting facet puts the pouch side down.
    PouchSideDown,
}

impl StandError {
    pub const ALL: [StandError; 3] = [StandError::NoStableFacet, StandError::VertexDown, StandError::PouchSideDown];

    /// The API name: no_stable_facet, vertex_down, pouch_side_down.
    pub fn name(&self) -> &'static str {
        match self {
            StandError::NoStableFacet => "no_stable_facet",
            StandError::VertexDown => "vertex_down",
            StandError::PouchSideDown => "pouch_side_down",
        }
    }

    pub fn from_name(name: &str) -> Option<StandError> {
        StandError::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// Absolute tolerance for coplanarity, as a fraction of the sheet's size.
pub const COPLANAR_TOL: f64 = 1e-9;

fn plane_of(points: &[Vector3<f64>; 9], t: [PointId; 3]) -> Option<Vector3<f64>> {
    let [a, b, c] = t.map(|p| points[p.index()]);
    let n = (b - a).cross(&(c - a));
    let len = n.norm();
    (len > 0.0).then(|| n / len)
}

/// Signed distances of all points from the plane through `origin` with normal `n`, and the set
/// of points within `tol` of it. Returns None if some point lies above the plane by more
/// than `tol` (so the plane does not support the hull on that side).
fn support(points: &[Vector3<f64>; 9], origin: Vector3<f64>, n: Vector3<f64>, tol: f64) -> Option<PointSet> {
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
fn best_triple(points: &[Vector3<f64>; 9], set: PointSet) -> [PointId; 3] {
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

/// The minimal rotation taking the body frame's unit `normal` to −z (Rodrigues, no trig).
fn tilt(normal: &Vector3<f64>) -> Matrix3<f64> {
    let down = -Vector3::z();
    let axis = normal.cross(&down);
    let (sin, cos) = (axis.norm(), normal.dot(&down));
    if sin < 1e-12 {
        return if cos > 0.0 { Matrix3::identity() } else { Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)) };
    }
    rodrigues(axis / sin, sin, cos)
}

/// The rotation taking the body frame to the ground frame of a facet with outward `normal`:
/// tilt the normal to −z, then turn about z so that the four corners' ground projection best
/// fits the flat sheet's (least squares). The heading of a pose is then the heading of the
/// sheet as a whole, not of the fixed panel P2, which tilts and twists as the sheet folds.
pub fn ground_rotation(sheet: &FlatSheet, shape: &FoldedShape, normal: &Vector3<f64>) -> Matrix3<f64> {
    let t = tilt(normal);
    let corners = PointId::CORNERS.map(|k| ((t * shape.point(k)).xy(), sheet.point(k)));
    let ((s, c), _, _) = fit_rotation_2d(corners.iter().copied());
    let turn = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
    turn * t
}

/// A facet in its ground frame: its contacts' planar coordinates and the COM's.
#[derive(Clone, Copy, Debug)]
pub struct Support {
    pub(crate) facet: Facet,
    pub(crate) rotation: Matrix3<f64>,
    /// Ground-frame (x, y) of each of the nine points.
    pub(crate) q: [Vector2<f64>; 9],
    pub(crate) com: Vector2<f64>,
}

impl Support {
    pub fn new(sheet: &FlatSheet, shape: &FoldedShape, facet: Facet) -> Support {
        let rotation = ground_rotation(sheet, shape, &facet.normal);
        let q = shape.points.map(|p| (rotation * p).xy());
        let com = (rotation * shape.com).xy();
        Support { facet, rotation, q, com }
    }

    pub fn facet(&self) -> &Facet {
        &self.facet
    }
    /// The body-to-ground rotation.
    pub fn rotation(&self) -> &Matrix3<f64> {
        &self.rotation
    }
    /// Ground-frame (x, y) of a point, mm.
    pub fn ground(&self, p: PointId) -> Vector2<f64> {
        self.q[p.index()]
    }
    /// Ground-frame (x, y) of the COM, mm.
    pub fn com(&self) -> Vector2<f64> {
        self.com
    }

    /// The contact points and their ground coordinates, at most nine.
    pub fn contacts(&self) -> impl Iterator<Item = (PointId, Vector2<f64>)> + '_ {
        self.facet.points.iter().map(|p| (p, self.q[p.index()]))
    }
}

/// Convex hull (CCW, collinear points dropped) of at most nine planar points (the rest are
/// ignored), by the monotone chain; sorts `pts` in place. Returns the hull's vertices and their
/// count (fewer than three points come back as they are).
pub fn convex_hull_2d(pts: &mut [(PointId, Vector2<f64>)]) -> ([(PointId, Vector2<f64>); 18], usize) {
    let n = pts.len().min(9);
    let pts = &mut pts[..n];
    pts.sort_unstable_by(|a, b| a.1.x.total_cmp(&b.1.x).then(a.1.y.total_cmp(&b.1.y)));
    let mut hull = [(PointId::V, Vector2::zeros()); 18];
    if n < 3 {
        hull[..n].copy_from_slice(pts);
        return (hull, n);
    }
    let cross = |o: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>| (a - o).perp(&(b - o));
    let mut len = 0;
    for pass in 0..2 {
        let start = len;
        for k in 0..n {
            let p = if pass == 0 { pts[k] } else { pts[n - 1 - k] };
            while len >= start + 2 && cross(hull[len - 2].1, hull[len - 1].1, p.1) <= 0.0 {
                len -= 1;
            }
            hull[len] = p;
            len += 1;
        }
        len -= 1;
    }
    (hull, len)
}

/// Where the COM stands relative to the contact polygon.
pub enum Balance {
    Stable,
    /// The COM's projection has left the polygon over the edge between these two points.
    TipsOver(PointId, PointId),
}

/// Checks the COM against the contact polygon; `margin` (mm) counts the boundary as inside.
/// Over which edge it tips: the one the ray from the polygon's centre to the COM leaves by.
pub fn balance(support: &Support, margin: f64) -> Balance {
    let mut pts = [(PointId::V, Vector2::zeros()); 9];
    let mut n = 0;
    for c in support.contacts() {
        pts[n] = c;
        n += 1;
    }
    let (hull, len) = convex_hull_2d(&mut pts[..n]);
    if len == 0 {
        return Balance::Stable;
    }
    let hull = &hull[..len];
    let c = support.com;
    let m = hull.iter().map(|p| p.1).sum::<Vector2<f64>>() / len as f64;
    let dir = c - m;
    let mut exit: Option<(f64, PointId, PointId)> = None;
    let mut outside = false;
    for k in 0..len {
        let (a, b) = (hull[k], hull[(k + 1) % len]);
        let e = b.1 - a.1;
        let outward = Vector2::new(e.y, -e.x).normalize();
        if outward.dot(&(c - a.1)) > margin {
            outside = true;
        }
        let rate = outward.dot(&dir);
        if rate > 0.0 {
            let t = outward.dot(&(a.1 - m)) / rate;
            if exit.is_none_or(|x| t < x.0) {
                exit = Some((t, a.0, b.0));
            }
        }
    }
    match (outside, exit) {
        (true, Some((_, a, b))) => Balance::TipsOver(a, b),
        _ => Balance::Stable,
    }
}

/// Finds the facet the sheet rests on at this shape, starting from the previous one: keep
/// the facet whose normal is closest to the previous down direction, then tip until stable.
/// "Previous down" is carried from the old shape to the new by the rotation that best fits
/// the one's points to the other's, so that the choice belongs to the sheet as a whole and not
/// to the frame of P2 (a mirrored design, whose fixed panel is another, chooses the mirror).
/// Returns the resting facet in its ground frame.
pub fn settle(sheet: &FlatSheet, old: &FoldedShape, shape: &FoldedShape, previous: &Facet, tol: f64) -> Result<Support, StandError> {
    let margin = tol;
    let mut facet = match track(&shape.points, previous, tol) {
        Some(f) => f,
        None => {
            let all = hull_facets(&shape.points, tol);
            let down = kabsch(&old.points, &shape.points) * previous.normal;
            closest(&all, &down).ok_or(StandError::NoStableFacet)?
        }
    };
    let mut hull: Option<Vec<Facet>> = None;
    let mut tips = 0;
    let support = loop {
        let support = Support::new(sheet, shape, facet);
        match balance(&support, margin) {
            Balance::Stable => break support,
            Balance::TipsOver(a, b) => {
                tips += 1;
                if tips > 16 {
                    return Err(StandError::NoStableFacet);
                }
                let all = hull.get_or_insert_with(|| hull_facets(&shape.points, tol));
                facet = all
                    .iter()
                    .filter(|f| f.points != facet.points && f.points.contains(a) && f.points.contains(b))
                    .max_by(|x, y| x.normal.dot(&facet.normal).total_cmp(&y.normal.dot(&facet.normal)))
                    .copied()
                    .ok_or(StandError::NoStableFacet)?;
            }
        }
    };
    if facet.points.contains(PointId::V) {
        return Err(StandError::VertexDown);
    }
    if shape.top_normal.dot(&facet.normal) > 0.0 {
        return Err(StandError::PouchSideDown);
    }
    Ok(support)
}

fn closest(all: &[Facet], normal: &Vector3<f64>) -> Option<Facet> {
    all.iter().max_by(|x, y| x.normal.dot(normal).total_cmp(&y.normal.dot(normal))).copied()
}

/// The previous facet at the new shape, if it is still exactly a facet (same point set, no
/// point above it). The fast path of tracking: most steps change no contact.
fn track(points: &[Vector3<f64>; 9], previous: &Facet, tol: f64) -> Option<Facet> {
    let mut n = plane_of(points, previous.triple)?;
    if n.dot(&previous.normal) < 0.0 {
        n = -n;
    }
    let on = support(points, points[previous.triple[0].index()], n, tol)?;
    (on == previous.points).then_some(Facet { normal: n, ..*previous })
}

/// The facet of the flat sheet at β = 180°: every point, normal −z (bottom side down).
pub fn flat_facet(shape: &FoldedShape) -> Facet {
    let all: PointSet = PointId::ALL.into_iter().collect();
    Facet { points: all, normal: -Vector3::z(), triple: best_triple(&shape.points, all) }
}

/// Why no normal forces balance the weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ForceError {
    /// The COM lies outside the contacts' hull: the sheet cannot stand on them.
    Outside,
    /// The minimum-norm solve did not converge (numerics, not physics).
    NotConverged(SolveStatus),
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
pub fn normal_forces(contacts: &[Vector2<f64>], com: Vector2<f64>, weight: f64, out: &mut [f64]) -> Result<SolveStatus, ForceError> {
    let n = contacts.len().min(out.len());
    let (contacts, out) = (&contacts[..n], &mut out[..n]);
    if n == 3 {
        let (a, b, c) = (contacts[0], contacts[1], contacts[2]);
        let area = (b - a).perp(&(c - a));
        let size = (b - a).norm_squared().max((c - a).norm_squared()).max((c - b).norm_squared());
        // A sliver triangle makes the barycentric weights cancel: it is nearly a line contact,
        // which the minimum-norm solve handles.
        if area.abs() > 1e-9 * size {
            out[0] = weight * (b - com).perp(&(c - com)) / area;
            out[1] = weight * (c - com).perp(&(a - com)) / area;
            out[2] = weight * (a - com).perp(&(b - com)) / area;
            if out.iter().any(|&x| x < -1e-9 * weight) {
                return Err(ForceError::Outside);
            }
            out.iter_mut().for_each(|x| *x = x.max(0.0));
            return Ok(SolveStatus::EXACT);
        }
    }
    min_norm_forces(contacts, com, weight, out)
}

/// min ½|N|² s.t. ΣN = W, Σ N (q − c) = 0, N ≥ 0, through its dual: N = max(0, Gᵀλ), solved
/// for λ ∈ R³ by semismooth Newton with backtracking on the (convex, C¹) dual objective. Its
/// gradient is the primal residual, so the solve has converged when that vanishes.
fn min_norm_forces(contacts: &[Vector2<f64>], com: Vector2<f64>, weight: f64, out: &mut [f64]) -> Result<SolveStatus, ForceError> {
    let n = contacts.len();
    if n == 0 {
        return Err(ForceError::Outside);
    }
    let scale = contacts.iter().map(|q| (q - com).norm()).fold(0.0, f64::max).max(1e-300);
    let col = |i: usize| {
        let d = (contacts[i] - com) / scale;
        Vector3::new(1.0, d.x, d.y)
    };
    let g = Vector3::new(1.0, 0.0, 0.0);
    let forces = |lambda: &Vector3<f64>, out: &mut [f64]| {
        for i in 0..n {
            out[i] = col(i).dot(lambda).max(0.0);
        }
    };
    let dual = |lambda: &Vector3<f64>| {
        (0..n).map(|i| 0.5 * col(i).dot(lambda).max(0.0).powi(2)).sum::<f64>() - g.dot(lambda)
    };
    // Start from the unconstrained minimum-norm solution, λ = (GGᵀ)⁻¹ g; collinear contacts
    // make GGᵀ singular along a direction the dual is flat in, hence the ridge.
    let mut ggt = Matrix3::identity() * 1e-12;
    for i in 0..n {
        ggt += col(i) * col(i).transpose();
    }
    let not_converged = |iterations: u32, residual: f64| ForceError::NotConverged(SolveStatus { converged: false, iterations, residual });
    let mut lambda = ggt.try_inverse().ok_or(not_converged(0, f64::INFINITY))? * g;
    let mut residual = f64::INFINITY;
    for it in 1..=100 {
        forces(&lambda, out);
        let mut grad = -g;
        let mut hess = Matrix3::identity() * 1e-14;
        for i in 0..n {
            grad += col(i) * out[i];
            if col(i).dot(&lambda) > 0.0 {
                hess += col(i) * col(i).transpose();
            }
        }
        residual = grad.norm();
        // The residual is relative to the weight; rounding leaves about 1e-13 of it.
        if residual < 1e-11 {
            out.iter_mut().for_each(|x| *x *= weight);
            return Ok(SolveStatus { converged: true, iterations: it, residual });
        }
        let step = hess.try_inverse().ok_or(not_converged(it, residual))? * -grad;
        let f0 = dual(&lambda);
        let mut t = 1.0;
        while dual(&(lambda + step * t)) > f0 + 1e-4 * t * grad.dot(&step) && t > 1e-12 {
            t *= 0.5;
        }
        if t <= 1e-12 {
            break;
        }
        lambda += step * t;
    }
    // Outside the contacts' hull the primal is infeasible and the dual unbounded: that is
    // physics. Inside it, the solve fell short: that is numerics.
    if in_hull(contacts, com, 1e-9 * scale) { Err(not_converged(100, residual)) } else { Err(ForceError::Outside) }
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
