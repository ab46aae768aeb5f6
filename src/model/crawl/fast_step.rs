//! The fast step (docs/model.md §5): inflation, during which every contact slips and the
//! inflation rule, not friction, decides how the heading turns.

use super::slow_step::SLIP_PASSES;
use super::{Anchor, Crawler, Failure, Step};
use crate::math::Pose;
use crate::model::contact::Support;
use crate::model::friction;
use crate::model::kinematics::FoldedShape;
use crate::model::options::InflationRule;
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use std::cmp::Ordering;

impl<'a> Crawler<'a> {
    /// A fast step: the COM's ground position stays; the heading follows the inflation rule.
    pub(super) fn inflate(
        &self,
        shape: &FoldedShape,
        new: &Support,
        step: &Step,
    ) -> Result<(Pose, Matrix2<f64>), Failure> {
        let dphi = match self.options.inflation {
            InflationRule::Inertial => self.zero_spin_turn(shape, new)?,
            InflationRule::LeastFriction => return self.least_friction_turn(new, step),
            _ => 0.0,
        };
        Ok(Pose::placing(self.pose.phi + dphi, new.com, self.com()))
    }

    /// The `least_friction` rule: the COM's ground position stays and the heading turns by
    /// what dissipates least, every contact slipping; re-posed about the turn found until its
    /// correction vanishes, as a slow step is.
    fn least_friction_turn(&self, new: &Support, step: &Step) -> Result<(Pose, Matrix2<f64>), Failure> {
        let mut placed = Pose::placing(self.pose.phi + self.last_turn, new.com, self.com());
        let mut p = self.slip_problem_placed(new, step, placed);
        for _ in 0..SLIP_PASSES {
            let slip = friction::least_dissipation_turn(&p.r[..p.n], &p.d[..p.n], &p.w[..p.n]);
            if !slip.status.converged() {
                return Err(Failure::Numerical);
            }
            placed = Pose::placing(placed.0.phi + slip.dphi, new.com, self.com());
            if slip.dphi.abs() < 1e-9 {
                return Ok(placed);
            }
            p.repose(new, &placed.0, &placed.1);
        }
        Err(Failure::Numerical)
    }

    /// The turn Δφ about the vertical that keeps the step's angular momentum about the COM
    /// zero: Σ m (c̄ × Δc)_z + (Ī ω)_z = 0 over the panels (rigid plates) and the pouch, with
    /// the new shape turned by Δφ. For the midpoint rule c̄ × Δc = c₀ × c₁ exactly; Newton's
    /// method on Δφ (the derivative is the moment of inertia about the vertical).
    fn zero_spin_turn(&self, shape: &FoldedShape, new: &Support) -> Result<f64, Failure> {
        let (r0, r1) = (self.support.rotation, new.rotation);
        let (com0, com1) = (self.shape.com, shape.com);
        let rel0: [Vector3<f64>; 5] = std::array::from_fn(|i| r0 * (self.mass_point(&self.shape, i) - com0));
        let rel1: [Vector3<f64>; 5] = std::array::from_fn(|i| r1 * (self.mass_point(shape, i) - com1));
        let masses = [
            self.mass.panel_mass[0],
            self.mass.panel_mass[1],
            self.mass.panel_mass[2],
            self.mass.panel_mass[3],
            self.mass.pouch_mass,
        ];
        // What does not depend on Δφ. Turning the new shape by R(Δφ) turns each panel's
        // rotation over the step, w₁w₀ᵀ, into R(Δφ)·w₁w₀ᵀ, and its inertia tensor T₁ into
        // R T₁ Rᵀ, whose vertical row is T₁'s turned: the spin's z is all that is asked, so
        // only the tensors' vertical rows are needed.
        let w0: [Matrix3<f64>; 4] = std::array::from_fn(|i| r0 * self.shape.panel_rot[i]);
        let w1: [Matrix3<f64>; 4] = std::array::from_fn(|i| r1 * shape.panel_rot[i]);
        let over_step: [Matrix3<f64>; 4] = std::array::from_fn(|i| w1[i] * w0[i].transpose());
        let vertical = |w: &Matrix3<f64>, i: usize| (w.row(2) * self.mass.panel_inertia[i] * w.transpose()).transpose();
        let row0: [Vector3<f64>; 4] = std::array::from_fn(|i| vertical(&w0[i], i));
        let row1: [Vector3<f64>; 4] = std::array::from_fn(|i| vertical(&w1[i], i));
        let spin_of = |dphi: f64| {
            let (sin, cos) = small_turn_sin_cos(dphi);
            // Turning about the vertical mixes x and y only: rows, not a full product.
            let turn_xy = |v: &Vector3<f64>| Vector2::new(v.x * cos - v.y * sin, v.x * sin + v.y * cos);
            let (mut l, mut inertia) = (0.0, 0.0);
            for i in 0..5 {
                let c1 = turn_xy(&rel1[i]);
                l += masses[i] * rel0[i].xy().perp(&c1);
                inertia += masses[i] * (0.5 * (rel0[i].xy() + c1)).norm_squared();
            }
            for i in 0..4 {
                let m = &over_step[i];
                let (row_x, row_y) = (m.row(0), m.row(1));
                let turned_step =
                    Matrix3::from_rows(&[row_x * cos - row_y * sin, row_x * sin + row_y * cos, m.row(2).into_owned()]);
                let spin = rotation_vector(&turned_step);
                let r = row1[i];
                let turned = turn_xy(&r).push(r.z);
                let row = (row0[i] + turned) * 0.5;
                l += row.dot(&spin);
                inertia += row.z;
            }
            (l, inertia)
        };
        // The last fast step's turn is close to this one's: Newton starts there.
        let mut dphi = if self.last_hold == Anchor::Inertial { self.last_turn } else { 0.0 };
        for _ in 0..8 {
            let (l, inertia) = spin_of(dphi);
            if inertia.partial_cmp(&0.0) != Some(Ordering::Greater) {
                break;
            }
            let correction = l / inertia;
            dphi -= correction;

            // The momentum sum cancels large terms: its rounding floor is about 1e-12 rad.
            if correction.abs() < 1e-10 {
                return Ok(dphi);
            }
        }
        Err(Failure::Numerical)
    }

    /// The body-frame places of the point masses: panel centroids 0..4, then the pouch.
    fn mass_point(&self, shape: &FoldedShape, i: usize) -> Vector3<f64> {
        if i < 4 { shape.panel_centroid[i] } else { self.mass.pouch_point }
    }
}

/// The rotation vector (axis × angle) of a rotation matrix, from its skew part and trace:
/// finite for any rotation. (The arccosine of the trace alone is NaN when rounding takes a near
/// identity's trace above 3, as on a panel lying flat on the table.)
fn rotation_vector(m: &Matrix3<f64>) -> Vector3<f64> {
    let v = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) * 0.5;
    let cos = 0.5 * (m.trace() - 1.0);
    let sin2 = v.norm_squared();
    if cos > 0.0 && sin2 < SMALL_TURN_SIN2 {
        // A step's turn is small: angle / sin is asin(s) / s, whose series in s² is exact to
        // rounding here (the first term left out is below 1e-22), and costs no arctangent.
        return v * asin_over_sin(sin2);
    }
    let sin = sin2.sqrt();
    let angle = sin.atan2(cos);
    if sin > 0.0 { v * (angle / sin) } else { Vector3::zeros() }
}

/// sin² of the largest turn (about 1.1°) that [`rotation_vector`] takes by its series.
const SMALL_TURN_SIN2: f64 = 4e-4;

/// asin(s) / s from s², |s| ≤ 0.02: the Maclaurin series to s¹⁰ (the next term, 231/13312·s¹²,
/// is under 1e-22).
fn asin_over_sin(s2: f64) -> f64 {
    1.0 + s2 * (1.0 / 6.0 + s2 * (3.0 / 40.0 + s2 * (5.0 / 112.0 + s2 * (35.0 / 1152.0 + s2 * (63.0 / 2816.0)))))
}

/// sin and cos of a fast step's turn (radians). A turn under 0.02 rad (the usual one) by the
/// Maclaurin series to x⁹ and x⁸, exact to rounding (the first terms left out are under 1e-23),
/// larger ones by the library.
fn small_turn_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() >= 0.02 {
        return x.sin_cos();
    }
    let x2 = x * x;
    let sin = x + x * x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0))));
    let cos = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0))));
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        /// The series for a small turn gives the arctangent form's rotation vector to rounding,
        /// on both sides of its cut-off, about any axis.
        #[test]
        fn a_small_turn_s_rotation_vector_is_the_arctangent_s(angle in 1e-9f64..0.04, z in -1.0f64..1.0, az in 0.0f64..std::f64::consts::TAU) {
            let axis = Vector3::new((1.0 - z * z).sqrt() * az.cos(), (1.0 - z * z).sqrt() * az.sin(), z);
            let m = crate::math::rotation(axis, angle);
            let v = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) * 0.5;
            let by_atan2 = v * (v.norm().atan2(0.5 * (m.trace() - 1.0)) / v.norm());
            let got = rotation_vector(&m);
            proptest::prop_assert!((got - by_atan2).norm() <= 4.0 * f64::EPSILON * angle, "{got} against {by_atan2}");
            proptest::prop_assert!((got - axis * angle).norm() <= 1e-15 + 1e-12 * angle, "{got} against {}", axis * angle);
        }

        /// A turn's sine and cosine by the series agree with the library's to rounding, on both
        /// sides of the cut-off and of zero.
        #[test]
        fn a_small_turn_s_sine_and_cosine_are_the_library_s(x in -0.04f64..0.04) {
            let ((s, c), (ls, lc)) = (small_turn_sin_cos(x), x.sin_cos());
            proptest::prop_assert!((s - ls).abs() <= 2.0 * f64::EPSILON * x.abs() && (c - lc).abs() <= 2.0 * f64::EPSILON, "{x}: {s} {c} against {ls} {lc}");
        }
    }
}
