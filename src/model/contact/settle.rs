//! Settling (docs/model.md §3): which facet the sheet rests on as it changes shape, tracked
//! from step to step and tipped until the COM stands over its contacts.

use super::hull::{Facet, best_triple, convex_hull_into, hull_facets, plane_of, support};
use crate::api_names::api_names;
use crate::math::{fit_rotation_2d, kabsch, rodrigues};
use crate::model::design::{PointId, PointSet};
use crate::model::kinematics::FoldedShape;
use crate::model::sheet::FlatSheet;
use nalgebra::{Matrix3, Vector2, Vector3};

/// Why the sheet cannot rest (docs/model.md §3's three causes of "cannot stand").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum StandError {
    /// No stable facet: tipping did not settle, or no forces balance the weight.
    NoStableFacet,
    /// The resting facet contains the vertex.
    VertexDown,
    /// The resting facet puts the pouch side down.
    PouchSideDown,
}

api_names!(StandError(&self) { NoStableFacet => "no_stable_facet", VertexDown => "vertex_down", PouchSideDown => "pouch_side_down" });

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
    /// Facets the sheet tipped off before it came to rest on this one.
    pub(crate) tips: u8,
}

impl Support {
    pub fn new(sheet: &FlatSheet, shape: &FoldedShape, facet: Facet) -> Support {
        let rotation = ground_rotation(sheet, shape, &facet.normal);
        let q = shape.points.map(|p| (rotation * p).xy());
        let com = (rotation * shape.com).xy();
        Support { facet, rotation, q, com, tips: 0 }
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
    let mut hull = [(PointId::V, Vector2::zeros()); 18];
    let len = convex_hull_into(&mut pts[..n], &mut hull);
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
/// A facet containing the vertex fails only if `vertex_down_fails` (docs/model.md §3: model 1.2's
/// rule, not the paper's).
pub fn settle(
    sheet: &FlatSheet,
    old: &FoldedShape,
    shape: &FoldedShape,
    previous: &Facet,
    tol: f64,
    vertex_down_fails: bool,
) -> Result<Support, StandError> {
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
            Balance::Stable => break Support { tips, ..support },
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
    if vertex_down_fails && facet.points.contains(PointId::V) {
        return Err(StandError::VertexDown);
    }
    if shape.top_normal.dot(&facet.normal) > 0.0 {
        return Err(StandError::PouchSideDown);
    }
    Ok(support)
}

/// Whether the sheet at `shape` still rests on `previous`'s points: what [`settle`] would keep,
/// found without the hull, which only a change needs (the bisection that locates a change asks
/// this at every halving).
pub fn still_rests(sheet: &FlatSheet, shape: &FoldedShape, previous: &Facet, tol: f64) -> bool {
    track(&shape.points, previous, tol)
        .is_some_and(|facet| matches!(balance(&Support::new(sheet, shape, facet), tol), Balance::Stable))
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

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    fn support_on(points: &[(PointId, Vector2<f64>)], com: Vector2<f64>) -> Support {
        let mut q = [Vector2::zeros(); 9];
        let mut set = PointSet::EMPTY;
        for &(p, x) in points {
            q[p.index()] = x;
            set = set.with(p);
        }
        let facet = Facet { points: set, normal: -Vector3::z(), triple: [points[0].0, points[1].0, points[2].0] };
        Support { facet, rotation: Matrix3::identity(), q, com, tips: 0 }
    }

    #[test]
    fn balance_tips_over_the_edge_the_com_crosses() {
        use PointId::*;
        let square = [(KBL, v(0.0, 0.0)), (KBR, v(10.0, 0.0)), (KTR, v(10.0, 10.0)), (KTL, v(0.0, 10.0))];
        assert!(matches!(balance(&support_on(&square, v(5.0, 5.0)), 1e-9), Balance::Stable));
        // On the edge, within the margin, it stands.
        assert!(matches!(balance(&support_on(&square, v(10.0, 5.0)), 1e-9), Balance::Stable));
        let edge = |com| match balance(&support_on(&square, com), 1e-9) {
            Balance::TipsOver(a, b) => {
                let mut e = [a, b];
                e.sort();
                e
            }
            Balance::Stable => panic!("{com} stands"),
        };
        assert_eq!(edge(v(10.5, 5.0)), [KBR, KTR]);
        assert_eq!(edge(v(5.0, -1.0)), [KBL, KBR]);
        assert_eq!(edge(v(-3.0, 6.0)), [KBL, KTL]);
        // Beyond a corner, over the edge the ray from the centre leaves by.
        assert_eq!(edge(v(12.0, 20.0)), [KTR, KTL]);
    }
}
