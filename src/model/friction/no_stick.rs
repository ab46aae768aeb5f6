//! The no-stick problem (docs/model.md §4): every contact slips, so the friction forces alone
//! must balance; a closed form for three contacts, else a smoothed Newton certified by duality.

use super::status::SolveStatus;
use super::step::{Slip, dissipation, motion, perp};
use nalgebra::{Matrix3, Vector2, Vector3};

/// Every contact slips. At the optimum the friction forces balance, Σ wᵢ ûᵢ = 0, and so do
/// their moments. With three contacts the first fixes the ûᵢ up to one rotation θ (the force
/// triangle, either way round), the second fixes θ (A cos θ + B sin θ = 0), and then
/// Δt + Δφ J rᵢ − λᵢ ûᵢ = −δᵢ is a 6×6 linear system; a root with every λᵢ > 0 satisfies the
/// optimality conditions, so it is the minimum. (Projecting each equation across ûᵢ removes
/// the λᵢ and leaves 3×3.) Otherwise (more contacts, or no such root)
/// the smoothed problem Σ wᵢ √(|uᵢ|² + ε²) is solved by Newton's method as ε shrinks.
pub(super) fn no_stick(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64], best_anchor: Slip) -> Slip {
    let mut slip = if r.len() == 3 { force_triangle(r, d, w) } else { None }.unwrap_or_else(|| smoothed(r, d, w));
    if !slip.status.converged() && slip.dissipation.is_finite() {
        let gap = duality_gap(r, d, w, slip.dt, slip.dphi);
        if gap <= 1e-9 {
            slip.status = SolveStatus::Solved { iterations: slip.status.iterations(), residual: gap };
        }
    }
    if slip.dissipation <= best_anchor.dissipation {
        return slip;
    }
    // No anchor can hold, so the minimum slips everywhere and lies at or below every anchored
    // motion. Above the best of them beyond rounding, the no-stick solve fell short.
    let gap = (slip.dissipation - best_anchor.dissipation) / best_anchor.dissipation.max(1e-300);
    let (iterations, residual) = (slip.status.iterations(), gap.max(slip.status.residual()));
    let status = match slip.status {
        SolveStatus::Solved { .. } if gap <= 1e-9 => SolveStatus::Solved { iterations, residual },
        SolveStatus::Solved { .. } | SolveStatus::InsufficientProgress { .. } => {
            SolveStatus::InsufficientProgress { iterations, residual }
        }
        SolveStatus::MaxIterations { .. } => SolveStatus::MaxIterations { iterations, residual },
        SolveStatus::NumericalError => SolveStatus::NumericalError,
    };
    Slip { status, ..best_anchor }
}

/// The relative duality gap of the motion (`dt`, `dphi`), an upper bound on how far its
/// dissipation P lies above the minimum. Every friction force fᵢ = −wᵢ ûᵢ is within its cone;
/// what they leave unbalanced (g = Σ Aᵢᵀ fᵢ, Aᵢ x = Δt + Δφ J rᵢ) is removed by the
/// correction cᵢ = wᵢ Aᵢ (Σ wⱼ AⱼᵀAⱼ)⁻¹ g (least Σ |cᵢ|²/wᵢ, so a contact without
/// friction gets none), and the forces are shrunk until every one
/// fits its cone again. Those forces are dual feasible, so D = −Σ fᵢ·δᵢ ≤ min P (weak
/// duality). Where the minimiser is not unique (a tie between motions) a solver's step can
/// wander without end while this gap is at rounding level.
pub(super) fn duality_gap(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64], dt: Vector2<f64>, dphi: f64) -> f64 {
    let n = r.len();
    let a = |i: usize, x: &Vector3<f64>| Vector2::new(x.x, x.y) + perp(r[i]) * x.z;
    let at = |i: usize, f: Vector2<f64>| Vector3::new(f.x, f.y, perp(r[i]).dot(&f));
    let mut f = vec![Vector2::zeros(); n];
    let (mut g, mut m) = (Vector3::zeros(), Matrix3::zeros());
    for i in 0..n {
        let u = motion(r[i], d[i], dt, dphi);
        let un = u.norm();
        f[i] = if un > 0.0 { u * (-w[i] / un) } else { Vector2::zeros() };
        g += at(i, f[i]);
        let c = [at(i, Vector2::new(1.0, 0.0)), at(i, Vector2::new(0.0, 1.0))];
        m += (c[0] * c[0].transpose() + c[1] * c[1].transpose()) * w[i];
    }
    let Some(mu) = m.try_inverse().map(|inv| inv * g) else { return f64::INFINITY };
    let mut shrink: f64 = 1.0;
    for i in 0..n {
        if w[i] > 0.0 {
            f[i] -= a(i, &mu) * w[i];
            shrink = shrink.max(f[i].norm() / w[i]);
        }
    }
    let primal = dissipation(r, d, w, dt, dphi);
    let dual = -(0..n).map(|i| f[i].dot(&d[i])).sum::<f64>() / shrink;
    ((primal - dual) / primal.max(1e-300)).max(0.0)
}

pub(super) fn force_triangle(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64]) -> Option<Slip> {
    let cos12 = (w[2] * w[2] - w[0] * w[0] - w[1] * w[1]) / (2.0 * w[0] * w[1]);
    if !(cos12 > -1.0 && cos12 < 1.0) {
        return None;
    }
    let sin12 = (1.0 - cos12 * cos12).sqrt();
    let mut best: Option<Slip> = None;
    for side in [1.0, -1.0] {
        let e0 = Vector2::new(1.0, 0.0);
        let e1 = Vector2::new(cos12, side * sin12);
        let e2 = -(e0 * w[0] + e1 * w[1]) / w[2];
        let e = [e0, e1, e2];
        let (mut a, mut b) = (0.0, 0.0);
        for i in 0..3 {
            a += w[i] * r[i].perp(&e[i]);
            b += w[i] * r[i].dot(&e[i]);
        }
        let theta0 = (-a).atan2(b);
        for theta in [theta0, theta0 + std::f64::consts::PI] {
            let (st, ct) = theta.sin_cos();
            // Across each ûᵢ the motion has no component: nᵢ·(Δt + Δφ J rᵢ) = −nᵢ·δᵢ with
            // nᵢ = J ûᵢ, three equations for (Δt, Δφ); then λᵢ = ûᵢ·uᵢ must be positive.
            let u: [Vector2<f64>; 3] =
                std::array::from_fn(|i| Vector2::new(ct * e[i].x - st * e[i].y, st * e[i].x + ct * e[i].y));
            let m = Matrix3::from_fn(|i, k| {
                let nrm = perp(u[i]);
                [nrm.x, nrm.y, nrm.dot(&perp(r[i]))][k]
            });
            let rhs = Vector3::new(-perp(u[0]).dot(&d[0]), -perp(u[1]).dot(&d[1]), -perp(u[2]).dot(&d[2]));
            let Some(x) = m.try_inverse().map(|inv| inv * rhs) else { continue };
            let (dt, dphi) = (x.xy(), x.z);
            if (0..3).all(|i| u[i].dot(&motion(r[i], d[i], dt, dphi)) > 0.0) {
                let slip = Slip {
                    dt,
                    dphi,
                    anchor: None,
                    dissipation: dissipation(r, d, w, dt, dphi),
                    status: SolveStatus::EXACT,
                };
                if best.as_ref().is_none_or(|s| slip.dissipation < s.dissipation) {
                    best = Some(slip);
                }
            }
        }
    }
    best
}

/// Σ wᵢ √(|uᵢ|² + ε²) by Newton with backtracking, ε from the motions' size down to rounding.
pub(super) fn smoothed(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64]) -> Slip {
    let n = r.len();
    let scale = d.iter().map(|v| v.norm()).fold(0.0, f64::max).max(1e-300);
    let smooth = |x: &Vector3<f64>, eps: f64| {
        (0..n).map(|i| w[i] * (motion(r[i], d[i], x.xy(), x.z).norm_squared() + eps * eps).sqrt()).sum::<f64>()
    };
    let lever = r.iter().map(|v| v.norm()).fold(1.0, f64::max);
    let mut x = Vector3::zeros();
    let mut eps = scale;
    let (mut iterations, mut residual) = (0, f64::INFINITY);
    // No round at all (a scale that is not finite): no answer.
    let mut status = SolveStatus::NumericalError;
    while eps > 1e-13 * scale {
        status = 'round: {
            for _ in 0..50 {
                iterations += 1;
                let mut grad = Vector3::zeros();
                let mut hess = Matrix3::zeros();
                for i in 0..n {
                    let u = motion(r[i], d[i], x.xy(), x.z);
                    let s = (u.norm_squared() + eps * eps).sqrt();
                    let c = [Vector2::new(1.0, 0.0), Vector2::new(0.0, 1.0), perp(r[i])];
                    let au = Vector3::new(c[0].dot(&u), c[1].dot(&u), c[2].dot(&u));
                    let ata = Matrix3::from_fn(|a, b| c[a].dot(&c[b]));
                    grad += au * (w[i] / s);
                    hess += (ata / s - au * au.transpose() / (s * s * s)) * w[i];
                }
                let Some(step) = hess.try_inverse().map(|h| -(h * grad)) else {
                    break 'round SolveStatus::InsufficientProgress { iterations, residual };
                };
                let f0 = smooth(&x, eps);
                let mut t = 1.0;
                let descends = loop {
                    if smooth(&(x + step * t), eps) <= f0 + 1e-4 * t * grad.dot(&step) {
                        break true;
                    }
                    if t <= 1e-12 {
                        break false;
                    }
                    t *= 0.5;
                };
                let size = |s: Vector3<f64>| (s.xy().norm() + s.z.abs() * lever) / scale;
                // Backtracking that found no descent leaves x where it is: x is the minimum to
                // rounding if the full step is negligible; if not, the objective is flat along it (a
                // tie between motions), where a step can be astronomically long.
                if !descends {
                    residual = size(step);
                    break 'round if residual <= 1e-12 {
                        SolveStatus::Solved { iterations, residual }
                    } else {
                        SolveStatus::InsufficientProgress { iterations, residual }
                    };
                }
                x += step * t;
                residual = size(step * t);
                if residual <= 1e-12 {
                    break 'round SolveStatus::Solved { iterations, residual };
                }
            }
            SolveStatus::MaxIterations { iterations, residual }
        };
        eps *= 0.1;
    }
    Slip { dt: x.xy(), dphi: x.z, anchor: None, dissipation: dissipation(r, d, w, x.xy(), x.z), status }
}
