//! The small pieces of geometry the model uses in more than one place, each written once:
//! planar rigid motions ([`Pose`]), Rodrigues' rotation, the best-fit planar rotation between
//! two point sets, Kabsch's best-fit rotation in 3-D, angle wrapping, and a figure made fit for
//! JSON. Radians throughout.

mod pose;

pub use pose::{Pose, rotation_2d};

use nalgebra::{Matrix3, Vector2, Vector3};
use std::f64::consts::PI;

/// A figure as JSON can carry it: None for an infinite one (a run that failed) or NaN.
///
/// ```
/// assert_eq!(origami_crawl::math::finite(2.5), Some(2.5));
/// assert_eq!(origami_crawl::math::finite(f64::INFINITY), None);
/// ```
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Wraps an angle to (−π, π].
///
/// ```
/// use std::f64::consts::PI;
/// assert_eq!(origami_crawl::math::wrap(3.0 * PI), PI);
/// assert!((origami_crawl::math::wrap(-1.5 * PI) - 0.5 * PI).abs() < 1e-12);
/// ```
pub fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI { w - 2.0 * PI } else { w }
}

/// Rodrigues' rotation about the unit axis `k` by the angle whose sine and cosine are given
/// (callers that know them need no trigonometry).
pub fn rodrigues(k: Vector3<f64>, sin: f64, cos: f64) -> Matrix3<f64> {
    Matrix3::identity() * cos + k.cross_matrix() * sin + k * k.transpose() * (1.0 - cos)
}

/// The rotation about the unit axis `k` by `angle` (right-handed).
///
/// ```
/// use nalgebra::Vector3;
/// let r = origami_crawl::math::rotation(Vector3::z(), std::f64::consts::FRAC_PI_2);
/// assert!((r * Vector3::x() - Vector3::y()).norm() < 1e-15);
/// ```
pub fn rotation(k: Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    rodrigues(k, s, c)
}

/// Signed angle of the rotation about unit `k` that takes `u` to `v` (their components ⊥ k).
pub fn angle_about(k: Vector3<f64>, u: Vector3<f64>, v: Vector3<f64>) -> f64 {
    let up = u - k * k.dot(&u);
    let vp = v - k * k.dot(&v);
    k.dot(&up.cross(&vp)).atan2(up.dot(&vp))
}

/// The planar rotation that best fits `from` onto `to` about their centroids (least squares):
/// returns (sin, cos) of its angle and the two centroids. With no spread it is the identity.
pub fn fit_rotation_2d(
    pairs: impl Iterator<Item = (Vector2<f64>, Vector2<f64>)> + Clone,
) -> ((f64, f64), Vector2<f64>, Vector2<f64>) {
    let (mut cf, mut ct, mut m) = (Vector2::zeros(), Vector2::zeros(), 0.0);
    for (f, t) in pairs.clone() {
        cf += f;
        ct += t;
        m += 1.0;
    }
    if m == 0.0 {
        return ((0.0, 1.0), cf, ct);
    }
    cf /= m;
    ct /= m;
    let (mut s, mut c) = (0.0, 0.0);
    for (f, t) in pairs {
        let (a, b) = (f - cf, t - ct);
        s += a.perp(&b);
        c += a.dot(&b);
    }
    let h = s.hypot(c);
    let sc = if h > 0.0 { (s / h, c / h) } else { (0.0, 1.0) };
    (sc, cf, ct)
}

/// Kabsch: the proper rotation R minimising Σ |R (aᵢ − ā) − (bᵢ − b̄)|².
pub fn kabsch(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> Matrix3<f64> {
    let n = a.len().min(b.len());
    if n == 0 {
        return Matrix3::identity();
    }
    let ca = a[..n].iter().sum::<Vector3<f64>>() / n as f64;
    let cb = b[..n].iter().sum::<Vector3<f64>>() / n as f64;
    let mut h = Matrix3::zeros();
    for (p, q) in a[..n].iter().zip(&b[..n]) {
        h += (q - cb) * (p - ca).transpose();
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else { return Matrix3::identity() };
    let d = (u * v_t).determinant().signum();
    u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planar_fit_recovers_a_rigid_motion() {
        let pts = [Vector2::new(0.0, 0.0), Vector2::new(3.0, 1.0), Vector2::new(-1.0, 2.0)];
        let (s, c) = 0.7f64.sin_cos();
        let moved: Vec<_> =
            pts.iter().map(|p| Vector2::new(c * p.x - s * p.y + 5.0, s * p.x + c * p.y - 2.0)).collect();
        let ((fs, fc), _, _) = fit_rotation_2d(pts.iter().copied().zip(moved.iter().copied()));
        assert!((fs.atan2(fc) - 0.7).abs() < 1e-12);
        // One point has no spread: the identity.
        assert_eq!(fit_rotation_2d(std::iter::once((pts[1], moved[1]))).0, (0.0, 1.0));
    }

    #[test]
    fn kabsch_recovers_a_rotation_and_never_reflects() {
        let r = rotation(Vector3::new(1.0, 2.0, 2.0) / 3.0, 1.1);
        let a = [
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 2.0, 0.0),
            Vector3::new(0.0, 0.0, 3.0),
            Vector3::new(1.0, 1.0, 1.0),
        ];
        let b: Vec<_> = a.iter().map(|p| r * p + Vector3::new(4.0, 5.0, 6.0)).collect();
        assert!((kabsch(&a, &b) - r).norm() < 1e-12);
        // A mirror image gets the best proper rotation, not the reflection.
        let m: Vec<_> = a.iter().map(|p| Vector3::new(-p.x, p.y, p.z)).collect();
        assert!((kabsch(&a, &m).determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rodrigues_is_orthonormal_and_angle_about_inverts_it() {
        let k = Vector3::new(0.6, 0.0, 0.8);
        let r = rotation(k, -2.3);
        assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-14);
        let u = Vector3::new(0.0, 1.0, 0.0);
        assert!((angle_about(k, u, r * u) + 2.3).abs() < 1e-12);
    }
}
