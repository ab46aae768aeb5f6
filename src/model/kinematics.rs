//! Closed-form rigid folding of the degree-four vertex (docs/model.md §2) and the folded shape.
//!
//! Fold angles ρ are signed, valley positive, seen from the top side; flat is 0. The actuated
//! crease C has ρ_C = π − β. Panel P2 is fixed: the *body frame* is the sheet frame of P2.

use super::design::{Crease, Panel, PointId};
use super::sheet::FlatSheet;
use crate::math::{rodrigues, rotation};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// Signed fold angles of creases A..D, radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FoldAngles {
    pub rho: [f64; 4],
}

/// Each fold angle's sine and cosine, creases A..D: what the panels' rotations are made of.
type SinCos = [(f64, f64); 4];

impl FoldAngles {
    pub fn of(&self, c: Crease) -> f64 {
        self.rho[c as usize]
    }
    /// Every angle is a number (the closed forms give NaN only where the vertex is degenerate).
    pub fn is_finite(&self) -> bool {
        self.rho.iter().all(|r| r.is_finite())
    }
}

/// The sine and cosine of arccos x, for a cosine that rounding may push just past ±1 (clamped):
/// the angle is in [0, π], so its sine is the non-negative root, from a product that keeps the
/// digits 1 − x² loses near ±1. NaN stays NaN (clamp keeps it), so a degenerate vertex shows
/// as a non-finite angle, never as a plausible one.
fn acos_sin_cos(x: f64) -> (f64, f64) {
    let x = x.clamp(-1.0, 1.0);
    (((1.0 - x) * (1.0 + x)).sqrt(), x)
}

/// The fold angles at β (radians) on the branch where A, B, D are mountains (docs/model.md §2).
pub fn fold_angles(sheet: &FlatSheet, beta: f64) -> FoldAngles {
    closed_form(sheet, beta).0
}

/// [`fold_angles`] with each angle's sine and cosine, which the closed forms give without
/// trigonometry (ρ_B and ρ_D are then one arctangent each).
#[inline(always)]
fn closed_form(sheet: &FlatSheet, beta: f64) -> (FoldAngles, SinCos) {
    if beta >= PI {
        // The roots are double at flat; rounding under the square root would give ~1e-8.
        return (FoldAngles { rho: [0.0; 4] }, [(0.0, 1.0); 4]);
    }
    let [(s1, c1), (s2, c2), (s3, c3), (s4, c4)] = sheet.theta_sin_cos;
    let (sb, cb) = beta.sin_cos();
    let (sin_a, cos_a) = acos_sin_cos(cos_rho_a(sheet, cb));
    let rho_a = -cos_a.acos();
    // ρ_D is ρ_B under the mirror substitution θ1↔θ4, θ2↔θ3.
    let a_b = -s1 * (s2 * c3 - c2 * s3 * cb);
    let b_b = s1 * s3 * sb;
    let c_b = c4 - c1 * (c2 * c3 + s2 * s3 * cb);
    let (rho_b, sin_cos_b) = phase_plus_acos(a_b, b_b, c_b);
    let a_d = -s4 * (s3 * c2 - c3 * s2 * cb);
    let b_d = s4 * s2 * sb;
    let c_d = c1 - c4 * (c3 * c2 + s3 * s2 * cb);
    let (rho_d, sin_cos_d) = phase_plus_acos(a_d, b_d, c_d);
    (FoldAngles { rho: [rho_a, rho_b, PI - beta, rho_d] }, [(-sin_a, cos_a), sin_cos_b, (sb, -cb), sin_cos_d])
}

/// The root ρ = atan2(b, a) + acos(c / hypot(a, b)) of a cos ρ + b sin ρ = c, in [−π, π], with
/// its sine and cosine: by the angle-sum formulas (the phase's are b/h and a/h), and ρ from
/// them by one arctangent.
fn phase_plus_acos(a: f64, b: f64, c: f64) -> (f64, (f64, f64)) {
    // h = 0 only at β = 0 with θ2 = θ3: c/0 is ±∞ or NaN, never a clamped ±1.
    let h = a.hypot(b);
    if h <= 0.0 {
        return (f64::NAN, (f64::NAN, f64::NAN));
    }
    let (sin_acos, cos_acos) = acos_sin_cos(c / h);
    let (sin_phase, cos_phase) = (b / h, a / h);
    let (sin, cos) = (sin_phase * cos_acos + cos_phase * sin_acos, cos_phase * cos_acos - sin_phase * sin_acos);
    (sin.atan2(cos), (sin, cos))
}

fn cos_rho_a(sheet: &FlatSheet, cos_beta: f64) -> f64 {
    let [(s1, c1), (s2, c2), (s3, c3), (s4, c4)] = sheet.theta_sin_cos;
    (c4 * c1 - c2 * c3 - s2 * s3 * cos_beta) / (s4 * s1)
}

/// Whether the vertex can fold to β at all: past the limit the diagonal B–D is shorter than
/// |θ1 − θ4| and P1 and P4 would have to pass through each other (ρ_A beyond −180°).
pub fn reachable(sheet: &FlatSheet, beta: f64) -> bool {
    cos_rho_a(sheet, beta.cos()) >= -1.0
}

/// The panel rotations of docs/model.md §2: R_P2 = I, R_P3 = Rot(C, ρ_C), R_P4 = R_P3·Rot(D, ρ_D),
/// R_P1 = Rot(B, −ρ_B).
pub fn panel_rotations(sheet: &FlatSheet, rho: &FoldAngles) -> [Matrix3<f64>; 4] {
    rotations_of(sheet, &rho.rho.map(f64::sin_cos))
}

/// [`panel_rotations`] from the angles' sines and cosines.
#[inline(always)]
fn rotations_of(sheet: &FlatSheet, sin_cos: &SinCos) -> [Matrix3<f64>; 4] {
    let axis = |c: Crease| sheet.crease_dir[c as usize].push(0.0);
    let turn = |c: Crease, sign: f64| {
        let (s, cos) = sin_cos[c as usize];
        rodrigues(axis(c), sign * s, cos)
    };
    let r2 = Matrix3::identity();
    let r3 = turn(Crease::C, 1.0);
    let r4 = r3 * turn(Crease::D, 1.0);
    let r1 = turn(Crease::B, -1.0);
    [r1, r2, r3, r4]
}

/// How mass is spread over the sheet: uniform areal density plus an optional pouch point mass.
#[derive(Clone, Debug)]
pub struct MassModel {
    pub(crate) panel_mass: [f64; 4],
    /// Inertia tensor of each panel about its own centroid, in the flat sheet frame (g·mm²).
    pub(crate) panel_inertia: [Matrix3<f64>; 4],
    pub(crate) pouch_mass: f64,
    /// The pouch's place on crease C (body frame; crease C lies in P2, so it never moves).
    pub(crate) pouch_point: Vector3<f64>,
    pub(crate) total: f64,
}

impl MassModel {
    /// `pouch_position` is the fraction of the way from V to E_C.
    pub fn new(sheet: &FlatSheet, areal_density: f64, pouch_mass: f64, pouch_position: f64) -> MassModel {
        let panel_mass = std::array::from_fn(|i| sheet.panels[i].area * areal_density);
        let panel_inertia = std::array::from_fn(|i| {
            let c = sheet.panels[i].covariance;
            let c3 = Matrix3::new(c[(0, 0)], c[(0, 1)], 0.0, c[(1, 0)], c[(1, 1)], 0.0, 0.0, 0.0, 0.0);
            (Matrix3::identity() * c3.trace() - c3) * panel_mass[i]
        });
        let pouch_point = (sheet.point(PointId::EC) * pouch_position).push(0.0);
        let total = panel_mass.iter().sum::<f64>() + pouch_mass;
        MassModel { panel_mass, panel_inertia, pouch_mass, pouch_point, total }
    }

    /// Total mass, grams.
    pub fn total(&self) -> f64 {
        self.total
    }
}

/// The sheet folded at one β, in the body frame (P2 fixed, V at the origin).
#[derive(Clone, Debug)]
pub struct FoldedShape {
    pub(crate) beta: f64,
    pub(crate) rho: FoldAngles,
    pub(crate) panel_rot: [Matrix3<f64>; 4],
    /// The nine points, indexed by [`PointId::index`].
    pub(crate) points: [Vector3<f64>; 9],
    /// Each panel's centroid.
    pub(crate) panel_centroid: [Vector3<f64>; 4],
    pub(crate) com: Vector3<f64>,
    /// Area-weighted mean of the panels' top (pouch-side) normals.
    pub(crate) top_normal: Vector3<f64>,
}

impl FoldedShape {
    #[inline(always)]
    pub fn new(sheet: &FlatSheet, mass: &MassModel, beta: f64) -> FoldedShape {
        let (rho, sin_cos) = closed_form(sheet, beta);
        Self::turned(sheet, mass, beta, rho, rotations_of(sheet, &sin_cos))
    }

    #[inline(always)]
    pub fn from_angles(sheet: &FlatSheet, mass: &MassModel, beta: f64, rho: FoldAngles) -> FoldedShape {
        Self::turned(sheet, mass, beta, rho, panel_rotations(sheet, &rho))
    }

    #[inline(always)]
    fn turned(
        sheet: &FlatSheet,
        mass: &MassModel,
        beta: f64,
        rho: FoldAngles,
        panel_rot: [Matrix3<f64>; 4],
    ) -> FoldedShape {
        let points = std::array::from_fn(|i| panel_rot[sheet.home_panel[i] as usize] * sheet.points[i].push(0.0));
        let panel_centroid = std::array::from_fn(|i| panel_rot[i] * sheet.panels[i].centroid.push(0.0));
        let mut com = mass.pouch_point * mass.pouch_mass;
        let mut top_normal = Vector3::zeros();
        for p in Panel::ALL {
            let i = p as usize;
            com += panel_centroid[i] * mass.panel_mass[i];
            top_normal += panel_rot[i].column(2) * sheet.panels[i].area;
        }
        com /= mass.total;
        FoldedShape { beta, rho, panel_rot, points, panel_centroid, com, top_normal }
    }

    /// Whether the closed forms gave numbers at this β: past lock-up, or at a degenerate
    /// vertex, they do not.
    pub fn is_finite(&self) -> bool {
        self.rho.is_finite() && self.points.iter().all(|p| p.iter().all(|x| x.is_finite()))
    }

    /// β, radians.
    pub fn beta(&self) -> f64 {
        self.beta
    }
    pub fn fold_angles(&self) -> &FoldAngles {
        &self.rho
    }
    /// Body-frame place of a point, mm.
    pub fn point(&self, p: PointId) -> Vector3<f64> {
        self.points[p.index()]
    }
    /// The nine points, indexed by [`PointId::index`].
    pub fn points(&self) -> &[Vector3<f64>; 9] {
        &self.points
    }
    /// Rotation of a panel from the flat sheet frame to the body frame.
    pub fn panel_rotation(&self, p: Panel) -> &Matrix3<f64> {
        &self.panel_rot[p as usize]
    }
    pub fn panel_centroid(&self, p: Panel) -> Vector3<f64> {
        self.panel_centroid[p as usize]
    }
    /// Centre of mass, body frame.
    pub fn com(&self) -> Vector3<f64> {
        self.com
    }

    /// Largest |ρ|: at π a mountain beside the valley has folded flat onto its neighbour.
    pub fn max_abs_fold(&self) -> f64 {
        self.rho.rho.iter().fold(0.0f64, |m, r| m.max(r.abs()))
    }

    /// True if two non-adjacent panels (P1–P3 or P2–P4) overlap. Both are sectors from V, so
    /// they meet only on the line where their planes cross; they overlap iff a ray of that line
    /// lies inside both sectors.
    pub fn panels_intersect(&self, sheet: &FlatSheet) -> bool {
        [(Panel::P1, Panel::P3), (Panel::P2, Panel::P4)].into_iter().any(|(p, q)| self.sectors_overlap(sheet, p, q))
    }

    fn sectors_overlap(&self, sheet: &FlatSheet, p: Panel, q: Panel) -> bool {
        type Span = (Vector3<f64>, Vector3<f64>, Vector3<f64>, f64, (f64, f64));
        // A sector is spanned by its two bounding creases (folded), CCW about its top normal.
        let span = |panel: Panel| {
            let i = panel as usize;
            let r = self.panel_rot[i];
            let e0 = r * sheet.crease_dir[i].push(0.0);
            let e1 = r * sheet.crease_dir[(i + 1) % 4].push(0.0);
            (e0, e1, r.column(2).into_owned(), sheet.theta[i], sheet.theta_sin_cos[i])
        };
        let inside = |(e0, _e1, n, theta, sin_cos): Span, dir: Vector3<f64>| within_sector(n, e0, dir, theta, sin_cos);
        let (sp, sq) = (span(p), span(q));
        let line = sp.2.cross(&sq.2);
        if line.norm() < 1e-12 {
            // Coplanar: the sectors overlap if either's bisector lies in the other.
            let bis = |s: &Span| rotation(s.2, s.3 / 2.0) * s.0;
            let same_side = sp.2.dot(&sq.2) > 0.0;
            if !same_side {
                return false;
            }
            return inside(sq, bis(&sp)) || inside(sp, bis(&sq));
        }
        let line = line.normalize();
        [line, -line].into_iter().any(|d| inside(sp, d) && inside(sq, d))
    }
}

/// Whether `dir` lies strictly inside the sector of angle θ (< 180°) that starts at `e0` and
/// turns CCW about `n`, by more than 1e-9 rad from either side. `sin_cos` is θ's.
fn within_sector(n: Vector3<f64>, e0: Vector3<f64>, dir: Vector3<f64>, theta: f64, (sin, cos): (f64, f64)) -> bool {
    const MARGIN: f64 = 1e-9;
    // The angle a from e0 to dir about n is atan2(y, x). Signs tell 0 < a < θ (a < θ ⟺
    // sin(θ − a) > 0, as θ < 180°) unless a lies within about 1e-6 of either side, where the
    // arctangent decides as before: the same answer, without an arctangent in most calls.
    let (up, vp) = (e0 - n * n.dot(&e0), dir - n * n.dot(&dir));
    let (y, x) = (n.dot(&up.cross(&vp)), up.dot(&vp));
    if y.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return false; // a ≤ 0, or a = 180° > θ, or NaN
    }
    let band = 1e-6 * (x.abs() + y);
    let below_theta = x * sin - y * cos;
    if y > band && below_theta.abs() > band {
        return below_theta > 0.0;
    }
    let a = y.atan2(x);
    a > MARGIN && a < theta - MARGIN
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        /// The sign test decides as the arctangent does, near the sector's sides too.
        #[test]
        fn within_sector_agrees_with_the_angle(theta_deg in 1.0f64..179.0, a_deg in -180.0f64..180.0, near in 0usize..4, tiny in -1e-5f64..1e-5, tilt in -1.0f64..1.0) {
            let theta = deg(theta_deg);
            // Angles near the sides (0, θ, within 1e-9 and 1e-5 rad) as often as anywhere.
            let a = match near { 0 => deg(a_deg), 1 => tiny, 2 => theta + tiny, _ => theta + tiny * 1e-4 };
            let n = Vector3::new(0.3 * tilt, -0.2, 1.0).normalize();
            let e0 = n.cross(&Vector3::new(1.0, 0.4 * tilt, 0.1)).normalize();
            let dir = (crate::math::rotation(n, a) * e0) * 3.7 + n * tilt;
            let old = { let x = crate::math::angle_about(n, e0, dir); x > 1e-9 && x < theta - 1e-9 };
            proptest::prop_assert_eq!(within_sector(n, e0, dir, theta, theta.sin_cos()), old);
        }
    }
    use crate::model::design::Design;

    fn deg(x: f64) -> f64 {
        x * PI / 180.0
    }

    #[test]
    fn reference_values_at_120() {
        let cases = [
            (Design::PAPER_I, [-60.8, -150.4, -139.7]),
            (Design::PAPER_II, [-60.0, -118.7, -118.7]),
            (Design::PAPER_III, [-76.5, -162.1, -130.3]),
        ];
        for (d, want) in cases {
            let s = FlatSheet::new(&d).unwrap();
            let f = fold_angles(&s, deg(120.0));
            let got = [f.rho[0], f.rho[1], f.rho[3]].map(|r| r.to_degrees());
            for (g, w) in got.iter().zip(want) {
                assert!((g - w).abs() < 0.05, "{d:?}: got {got:?}, want {want:?}");
            }
            assert!((f.rho[2].to_degrees() - 60.0).abs() < 1e-12);
        }
    }
}
