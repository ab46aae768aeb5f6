//! A planar rigid motion: the placement of a frame in the plane.

use nalgebra::{Matrix2, Vector2};

/// A planar rigid motion: rotate by `phi` (radians, CCW), then translate by (x, y) mm.
/// `phi` is not wrapped: composing adds the turns, so a heading keeps the turns it made.
///
/// ```
/// use nalgebra::Vector2;
/// use origami_crawl::Pose;
/// let quarter = Pose { x: 1.0, y: 0.0, phi: std::f64::consts::FRAC_PI_2 };
/// assert!((quarter.apply(Vector2::new(1.0, 0.0)) - Vector2::new(1.0, 1.0)).norm() < 1e-15);
/// assert!((quarter.compose(&quarter.inverse()).translation()).norm() < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub phi: f64,
}

/// The rotation of the plane by `phi` (radians, CCW).
pub fn rotation_2d(phi: f64) -> Matrix2<f64> {
    let (s, c) = phi.sin_cos();
    Matrix2::new(c, -s, s, c)
}

impl Pose {
    pub fn apply(&self, q: Vector2<f64>) -> Vector2<f64> {
        rotation_2d(self.phi) * q + self.translation()
    }
    pub fn rotation(&self) -> Matrix2<f64> {
        rotation_2d(self.phi)
    }
    pub fn translation(&self) -> Vector2<f64> {
        Vector2::new(self.x, self.y)
    }
    /// `self ∘ other`: first `other`, then `self`.
    pub fn compose(&self, other: &Pose) -> Pose {
        let t = self.apply(Vector2::new(other.x, other.y));
        Pose { x: t.x, y: t.y, phi: self.phi + other.phi }
    }
    /// `self⁻¹ ∘ other`: the motion that takes this pose to `other` (self ∘ motion = other), with
    /// one sine and cosine where composing the inverse takes two of the same angle.
    pub fn motion_to(&self, other: &Pose) -> Pose {
        self.motion_to_turning_back(&rotation_2d(-self.phi), other)
    }
    /// [`Pose::motion_to`] where the caller knows this pose's inverse rotation `back` (a
    /// crawler keeps its pose's rotation, whose transpose it is).
    pub fn motion_to_turning_back(&self, back: &Matrix2<f64>, other: &Pose) -> Pose {
        let t = back * Vector2::new(other.x, other.y) + back * -Vector2::new(self.x, self.y);
        Pose { x: t.x, y: t.y, phi: -self.phi + other.phi }
    }
    pub fn inverse(&self) -> Pose {
        let t = rotation_2d(-self.phi) * -Vector2::new(self.x, self.y);
        Pose { x: t.x, y: t.y, phi: -self.phi }
    }
    /// The pose with heading `phi` that puts the point `q` at `world`.
    pub fn with_rotation_fixing(phi: f64, q: Vector2<f64>, world: Vector2<f64>) -> Pose {
        Pose::placing(phi, q, world).0
    }
    /// [`Pose::with_rotation_fixing`] and the pose's rotation, which it computes anyway: the
    /// model's step needs both, and a sine and cosine are its dearest parts.
    pub fn placing(phi: f64, q: Vector2<f64>, world: Vector2<f64>) -> (Pose, Matrix2<f64>) {
        let rotation = rotation_2d(phi);
        let t = world - rotation * q;
        (Pose { x: t.x, y: t.y, phi }, rotation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_algebra() {
        let a = Pose { x: 1.0, y: -2.0, phi: 0.7 };
        let b = Pose { x: -0.5, y: 3.0, phi: -1.9 };
        let q = Vector2::new(0.3, 0.8);
        assert!((a.compose(&b).apply(q) - a.apply(b.apply(q))).norm() < 1e-12);
        assert!((a.inverse().apply(a.apply(q)) - q).norm() < 1e-12);
        let w = Vector2::new(4.0, 5.0);
        assert!((Pose::with_rotation_fixing(0.7, q, w).apply(q) - w).norm() < 1e-12);
    }

    proptest::proptest! {
        /// The motion between two poses is the inverse composed, to the bit (a step's motion
        /// and the search's primitives use either).
        #[test]
        fn the_motion_to_a_pose_is_the_inverse_composed(x in -1e3f64..1e3, y in -1e3f64..1e3, phi in -20.0f64..20.0, x2 in -1e3f64..1e3, y2 in -1e3f64..1e3, phi2 in -20.0f64..20.0) {
            let (a, b) = (Pose { x, y, phi }, Pose { x: x2, y: y2, phi: phi2 });
            proptest::prop_assert_eq!(a.motion_to(&b), a.inverse().compose(&b));
            let back = a.compose(&a.motion_to(&b));
            proptest::prop_assert!((back.translation() - b.translation()).norm() < 1e-9 && (back.phi - b.phi).abs() < 1e-12);
        }
    }
}
