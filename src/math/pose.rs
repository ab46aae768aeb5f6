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
    pub fn inverse(&self) -> Pose {
        let t = rotation_2d(-self.phi) * -Vector2::new(self.x, self.y);
        Pose { x: t.x, y: t.y, phi: -self.phi }
    }
    /// The pose with heading `phi` that puts the point `q` at `world`.
    pub fn with_rotation_fixing(phi: f64, q: Vector2<f64>, world: Vector2<f64>) -> Pose {
        let t = world - rotation_2d(phi) * q;
        Pose { x: t.x, y: t.y, phi }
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
}
