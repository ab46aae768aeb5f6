//! Reference solvers that tests and the benchmark hold the model's fast ones against. They are
//! slow and general (an interior-point method, a direct spherical construction) and not part of
//! the model: nothing in [`crate::model`] calls them.

use crate::math::{angle_about, rotation};
use crate::model::design::Crease;
use crate::model::friction::{Slip, SolveStatus, dissipation, motion};
use crate::model::kinematics::FoldAngles;
use crate::model::sheet::FlatSheet;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{Vector2, Vector3};
use std::f64::consts::PI;

/// A direct spherical-closure solve of the fold angles, independent of the closed forms: with
/// P2 fixed and P3 turned by ρ_C, crease A is the unit vector at θ1 from B and θ4 from D (two
/// cone intersections); the root on the mountain-B branch is kept. Reference for tests.
pub fn fold_angles_spherical(sheet: &FlatSheet, beta: f64) -> FoldAngles {
    let [t1, _, _, t4] = sheet.theta();
    let axis = |c: Crease| sheet.crease_dir()[c as usize].push(0.0);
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

/// Reference solver: the same problem as a second-order cone program for Clarabel,
/// min Σ wᵢ sᵢ s.t. |uᵢ(x)| ≤ sᵢ. The anchor is the contact whose |uᵢ| is below `stick_tol`.
pub fn min_dissipation_clarabel(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64], stick_tol: f64) -> Option<Slip> {
    let n = r.len();
    let m = n + 3;
    let p = CscMatrix::zeros((m, m));
    let mut q = vec![0.0; 3];
    q.extend_from_slice(w);
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(3 * n);
    let mut b = Vec::with_capacity(3 * n);
    let lever = r.iter().map(|v| v.norm()).fold(0.0, f64::max).max(1e-300);
    for i in 0..n {
        let mut rs = vec![0.0; m];
        rs[3 + i] = -1.0;
        rows.push(rs);
        b.push(0.0);
        // The rotation variable is Δφ·lever, a length like the others, for conditioning.
        rows.push(vec![-1.0, 0.0, r[i].y / lever].into_iter().chain(std::iter::repeat_n(0.0, n)).collect());
        b.push(d[i].x);
        rows.push(vec![0.0, -1.0, -r[i].x / lever].into_iter().chain(std::iter::repeat_n(0.0, n)).collect());
        b.push(d[i].y);
    }
    let a = CscMatrix::from(rows.iter().map(|r| r.iter()));
    let cones: Vec<SupportedConeT<f64>> = (0..n).map(|_| SupportedConeT::SecondOrderConeT(3)).collect();
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-14,
        tol_gap_rel: 1e-13,
        tol_feas: 1e-13,
        max_iter: 500,
        ..Default::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    if !matches!(solver.solution.status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return None;
    }
    let x = &solver.solution.x;
    let (dt, dphi) = (Vector2::new(x[0], x[1]), x[2] / lever);
    let residual = |i: usize| motion(r[i], d[i], dt, dphi).norm();
    let k = (0..n).min_by(|&a, &b| residual(a).total_cmp(&residual(b)))?;
    let anchor = (residual(k) <= stick_tol).then_some(k);
    let sol = &solver.solution;
    let status = SolveStatus::Solved { iterations: sol.iterations, residual: sol.r_prim.max(sol.r_dual) };
    Some(Slip { dt, dphi, anchor, dissipation: dissipation(r, d, w, dt, dphi), status })
}

/// Reference solver for the normal forces: the same QP handed to Clarabel. For tests.
pub fn normal_forces_clarabel(contacts: &[Vector2<f64>], com: Vector2<f64>, weight: f64) -> Option<Vec<f64>> {
    let n = contacts.len();
    let p = CscMatrix::identity(n);
    let q = vec![0.0; n];
    let mut rows: Vec<Vec<f64>> = vec![vec![1.0; n]];
    // Moment rows in units of the contacts' spread, for conditioning.
    let spread = contacts.iter().map(|c| (c - com).norm()).fold(0.0, f64::max).max(1e-300);
    rows.push(contacts.iter().map(|c| (c.x - com.x) / spread).collect());
    rows.push(contacts.iter().map(|c| (c.y - com.y) / spread).collect());
    for i in 0..n {
        let mut r = vec![0.0; n];
        r[i] = -1.0;
        rows.push(r);
    }
    let a = CscMatrix::from(rows.iter().map(|r| r.iter()));
    let mut b = vec![weight, 0.0, 0.0];
    b.extend(std::iter::repeat_n(0.0, n));
    let cones = [SupportedConeT::ZeroConeT(3), SupportedConeT::NonnegativeConeT(n)];
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        max_iter: 500,
        ..Default::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    matches!(solver.solution.status, SolverStatus::Solved | SolverStatus::AlmostSolved)
        .then(|| solver.solution.x.clone())
}
