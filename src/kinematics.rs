//! Closed-form rigid folding of the degree-four vertex (MODEL.md §2) and the folded shape.
//!
//! Fold angles ρ are signed, valley positive, seen from the top side; flat is 0. The actuated
//! crease C has ρ_C = π − β. Panel P2 is fixed: the *body frame* is the sheet frame of P2.

use crate::geometry::{Crease, FlatSheet, Panel, PointId};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// Signed fold angles of creases A..D, radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FoldAngles {
    pub rho: [f64; 4],
}

impl FoldAngles {
    pub fn of(&self, c: Crease) -> f64 {
        self.rho[c as usize]
    }
}

/// Wraps an angle to (−π, π].
pub fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI { w - 2.0 * PI } else { w }
}

fn acos_clamped(x: f64) -> f64 {
    x.clamp(-1.0, 1.0).acos()
}

/// The fold angles at β (radians) on the branch where A, B, D are mountains (MODEL.md §2).
pub fn fold_angles(sheet: &FlatSheet, beta: f64) -> FoldAngles {
    if beta >= PI {
        // The roots are double at flat; rounding under the square root would give ~1e-8.
        return FoldAngles { rho: [0.0; 4] };
    }
    let [(s1, c1), (s2, c2), (s3, c3), (s4, c4)] = sheet.theta_sin_cos;
    let (sb, cb) = beta.sin_cos();
    let rho_a = -acos_clamped(cos_rho_a(sheet, cb));
    // ρ_D is ρ_B under the mirror substitution θ1↔θ4, θ2↔θ3.
    let a_b = -s1 * (s2 * c3 - c2 * s3 * cb);
    let b_b = s1 * s3 * sb;
    let c_b = c4 - c1 * (c2 * c3 + s2 * s3 * cb);
    let rho_b = wrap(b_b.atan2(a_b) + acos_clamped(c_b / a_b.hypot(b_b)));
    let a_d = -s4 * (s3 * c2 - c3 * s2 * cb);
    let b_d = s4 * s2 * sb;
    let c_d = c1 - c4 * (c3 * c2 + s3 * s2 * cb);
    let rho_d = wrap(b_d.atan2(a_d) + acos_clamped(c_d / a_d.hypot(b_d)));
    FoldAngles { rho: [rho_a, rho_b, PI - beta, rho_d] }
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

/// Rodrigues rotation about the flat unit axis `k` (z = 0) by `angle`.
pub fn rotation(k: Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let kx = k.cross_matrix();
    Matrix3::identity() * c + kx * s + k * k.transpose() * (1.0 - c)
}

/// The panel rotations of MODEL.md §2: R_P2 = I, R_P3 = Rot(C, ρ_C), R_P4 = R_P3·Rot(D, ρ_D),
/// R_P1 = Rot(B, −ρ_B).
pub fn panel_rotations(sheet: &FlatSheet, rho: &FoldAngles) -> [Matrix3<f64>; 4] {
    let axis = |c: Crease| sheet.crease_dir[c as usize].push(0.0);
    let r2 = Matrix3::identity();
    let r3 = rotation(axis(Crease::C), rho.of(Crease::C));
    let r4 = r3 * rotation(axis(Crease::D), rho.of(Crease::D));
    let r1 = rotation(axis(Crease::B), -rho.of(Crease::B));
    [r1, r2, r3, r4]
}

/// Signed angle of the rotation about unit `k` that takes `u` to `v` (components ⊥ k).
fn angle_about(k: Vector3<f64>, u: Vector3<f64>, v: Vector3<f64>) -> f64 {
    let up = u - k * k.dot(&u);
    let vp = v - k * k.dot(&v);
    k.dot(&up.cross(&vp)).atan2(up.dot(&vp))
}

/// A direct spherical-closure solve of the fold angles, independent of the closed forms: with
/// P2 fixed and P3 turned by ρ_C, crease A is the unit vector at θ1 from B and θ4 from D (two
/// cone intersections); the root on the mountain-B branch is kept. Reference for tests.
pub fn fold_angles_spherical(sheet: &FlatSheet, beta: f64) -> FoldAngles {
    let [t1, _, _, t4] = sheet.theta;
    let axis = |c: Crease| sheet.crease_dir[c as usize].push(0.0);
    let rho_c = PI - beta;
    let r3 = rotation(axis(Crease::C), rho_c);
    let b = axis(Crease::B);
    let d = r3 * axis(Crease::D);
    let g = b.dot(&d);
    let det = 1.0 - g * g;
    let alpha = (t1.cos() - g * t4.cos()) / det;
    let gamma = (t4.cos() - g * t1.cos()) / det;
    let base = alpha * b + gamma * d;
    let n = b.cross(&d).normalize();
    let tau = (1.0 - base.norm_squared()).max(0.0).sqrt();
    let flat_a = axis(Crease::A);
    let solve = |a: Vector3<f64>| {
        let rho_b = -angle_about(b, flat_a, a);
        let rho_d = angle_about(axis(Crease::D), flat_a, r3.transpose() * a);
        let r1 = rotation(b, -rho_b);
        let r4 = r3 * rotation(axis(Crease::D), rho_d);
        let flat_b = axis(Crease::B);
        let rho_a = angle_about(flat_a, flat_b, r4.transpose() * r1 * flat_b);
        FoldAngles { rho: [rho_a, rho_b, rho_c, rho_d] }
    };
    let (p, m) = (solve(base + tau * n), solve(base - tau * n));
    // Both roots can have B negative; the mountain branch has A, B and D all mountains.
    let score = |f: &FoldAngles| [0, 1, 3].iter().filter(|&&i| f.rho[i] <= 0.0).count();
    if score(&p) >= score(&m) { p } else { m }
}

/// How mass is spread over the sheet: uniform areal density plus an optional pouch point mass.
#[derive(Clone, Debug)]
pub struct MassModel {
    pub panel_mass: [f64; 4],
    /// Inertia tensor of each panel about its own centroid, in the flat sheet frame (g·mm²).
    pub panel_inertia: [Matrix3<f64>; 4],
    pub pouch_mass: f64,
    /// The pouch's place on crease C (body frame; crease C lies in P2, so it never moves).
    pub pouch_point: Vector3<f64>,
    pub total: f64,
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
}

/// The sheet folded at one β, in the body frame (P2 fixed, V at the origin).
#[derive(Clone, Debug)]
pub struct FoldedShape {
    pub beta: f64,
    pub rho: FoldAngles,
    pub panel_rot: [Matrix3<f64>; 4],
    /// The nine points, indexed by [`PointId::index`].
    pub points: [Vector3<f64>; 9],
    /// Each panel's centroid.
    pub panel_centroid: [Vector3<f64>; 4],
    pub com: Vector3<f64>,
    /// Area-weighted mean of the panels' top (pouch-side) normals.
    pub top_normal: Vector3<f64>,
}

impl FoldedShape {
    pub fn new(sheet: &FlatSheet, mass: &MassModel, beta: f64) -> FoldedShape {
        let rho = fold_angles(sheet, beta);
        Self::from_angles(sheet, mass, beta, rho)
    }

    pub fn from_angles(sheet: &FlatSheet, mass: &MassModel, beta: f64, rho: FoldAngles) -> FoldedShape {
        let panel_rot = panel_rotations(sheet, &rho);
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

    pub fn point(&self, p: PointId) -> Vector3<f64> {
        self.points[p.index()]
    }

    /// Largest |ρ|: at π a mountain beside the valley has folded flat onto its neighbour.
    pub fn max_abs_fold(&self) -> f64 {
        self.rho.rho.iter().fold(0.0f64, |m, r| m.max(r.abs()))
    }

    /// True if two non-adjacent panels (P1–P3 or P2–P4) overlap. Both are sectors from V, so
    /// they meet only on the line where their planes cross; they overlap iff a ray of that line
    /// lies inside both sectors.
    pub fn panels_intersect(&self, sheet: &FlatSheet) -> bool {
        [(Panel::P1, Panel::P3), (Panel::P2, Panel::P4)]
            .into_iter()
            .any(|(p, q)| self.sectors_overlap(sheet, p, q))
    }

    fn sectors_overlap(&self, sheet: &FlatSheet, p: Panel, q: Panel) -> bool {
        // A sector is spanned by its two bounding creases (folded), CCW about its top normal.
        let span = |panel: Panel| {
            let i = panel as usize;
            let r = self.panel_rot[i];
            let e0 = r * sheet.crease_dir[i].push(0.0);
            let e1 = r * sheet.crease_dir[(i + 1) % 4].push(0.0);
            (e0, e1, r.column(2).into_owned(), sheet.theta[i])
        };
        let inside = |(e0, _e1, n, theta): (Vector3<f64>, Vector3<f64>, Vector3<f64>, f64), dir: Vector3<f64>| {
            let a = angle_about(n, e0, dir);
            let margin = 1e-9;
            a > margin && a < theta - margin
        };
        let (sp, sq) = (span(p), span(q));
        let line = sp.2.cross(&sq.2);
        if line.norm() < 1e-12 {
            // Coplanar: the sectors overlap if either's bisector lies in the other.
            let bis = |s: &(Vector3<f64>, Vector3<f64>, Vector3<f64>, f64)| rotation(s.2, s.3 / 2.0) * s.0;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Design;

    fn deg(x: f64) -> f64 {
        x * PI / 180.0
    }

    #[test]
    fn reference_values_at_120() {
        let cases = [
            (Design { b: 90.0, h: 130.0, theta1: 109.0, theta2: 79.0, theta3: 80.0, theta_v: 45.0, x_v: 45.0, y_v: 80.0 }, [-60.8, -150.4, -139.7]),
            (Design { b: 90.0, h: 130.0, theta1: 110.0, theta2: 70.0, theta3: 70.0, theta_v: 90.0, x_v: 45.0, y_v: 50.0 }, [-60.0, -118.7, -118.7]),
            (Design { b: 90.0, h: 135.0, theta1: 140.0, theta2: 100.0, theta3: 60.0, theta_v: 60.0, x_v: 27.0, y_v: 36.0 }, [-76.5, -162.1, -130.3]),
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
