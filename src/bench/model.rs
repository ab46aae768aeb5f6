//! The forward model's benchmark (`origami-crawl bench`): medians over designs drawn from the
//! paper's grid, with in-process baselines so that ratios survive a noisy machine.

use crate::error::FieldError;
use crate::model::analysis::analyze_validated;
use crate::model::crawl::{Crawler, Phase, ramp};
use crate::model::design::Design;
use crate::model::friction;
use crate::model::kinematics::{FoldedShape, MassModel};
use crate::model::options::{ModelOptions, StepRule};
use crate::model::sheet::FlatSheet;
use crate::reference;
use crate::sweep::Grid;
use nalgebra::Vector2;
use rand::{Rng, SeedableRng, rngs::StdRng};
use serde::Serialize;
use std::f64::consts::PI;
use std::time::Instant;

fn random_grid_design(rng: &mut StdRng) -> Design {
    let grid = Grid::paper();
    let ax = grid.axes();
    let mut pick = |i: usize| ax[i].1[rng.random_range(0..ax[i].1.len())];
    Design {
        b: pick(0),
        h: pick(1),
        theta1: pick(2),
        theta2: pick(3),
        theta3: pick(4),
        theta_v: pick(5),
        x_v: pick(6),
        y_v: pick(7),
    }
}

/// What `bench` prints. A median is null when no sampled design gave a sample for it.
#[derive(Serialize, Debug)]
pub struct BenchReport {
    pub designs_sampled: usize,
    pub designs_valid_shape: usize,
    pub designs_without_failure: usize,
    /// Median wall time of one full §7 analysis (flat sheet to report), designs without failure.
    pub median_analysis_us: Option<f64>,
    /// Baseline in the same process: the same designs' analyses under model 1.3's first-order
    /// step rule (`step_rule: end`), and the default rule's time over it, design by design.
    pub median_analysis_end_rule_us: Option<f64>,
    pub median_midpoint_over_end_ratio: Option<f64>,
    /// What the sweep pays for the default rule over `end`: total analysis time over every
    /// sampled design of a valid shape, failures included, one rule's over the other's.
    pub grid_midpoint_over_end_ratio: Option<f64>,
    /// Mean analysis time over every sampled grid design, failures and invalid ones included:
    /// what the sweep pays per design.
    pub mean_grid_design_us: f64,
    /// Median time of one 0.5° slow (quasi-static) step.
    pub median_quasi_static_step_us: Option<f64>,
    /// Median time of one 0.5° fast (inflation) step.
    pub median_inflation_step_us: Option<f64>,
    /// Baseline in the same process: the closed-form fold alone (angles, rotations, 9 points, COM).
    pub median_fold_only_step_us: Option<f64>,
    pub step_over_fold_ratio: Option<f64>,
    /// The step solver alone on recorded contact problems: fast exact vs Clarabel SOCP.
    pub median_fast_solver_ns: Option<f64>,
    pub median_clarabel_solver_us: Option<f64>,
    pub clarabel_over_fast_ratio: Option<f64>,
    /// Sweep estimate for the 2,211,840-design grid on this machine's cores, from the mean.
    pub projected_paper_sweep_s_per_core: f64,
}

fn median(v: &mut [f64]) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

fn ratio(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    a.zip(b).map(|(a, b)| a / b).filter(|r| r.is_finite())
}

/// Most designs one benchmark run samples.
pub const MAX_DESIGNS: usize = 1_000_000;

pub fn run(designs: usize, seed: u64) -> Result<BenchReport, FieldError> {
    if designs == 0 || designs > MAX_DESIGNS {
        return Err(FieldError::new("designs", format!("must lie in 1..={MAX_DESIGNS} (got {designs})")));
    }
    let options = ModelOptions::default();
    let end_rule = ModelOptions { step_rule: StepRule::End, ..options.clone() };
    let (mut end_rule_us, mut rule_ratio, mut end_rule_total_us, mut rule_total_us) = (vec![], vec![], 0.0, 0.0);
    let mut rng = StdRng::seed_from_u64(seed);
    let (mut analysis_us, mut all_us, mut qs_us, mut fold_us, mut inflation_us) =
        (vec![], vec![], vec![], vec![], vec![]);
    let mut problems: Vec<ContactProblem> = vec![];
    let mut valid_shape = 0;
    for _ in 0..designs {
        let d = random_grid_design(&mut rng);
        let t0 = Instant::now();
        let sheet = FlatSheet::new(&d);
        let Ok(sheet) = sheet else {
            all_us.push(t0.elapsed().as_secs_f64() * 1e6);
            continue;
        };
        valid_shape += 1;
        let a = analyze_validated(&sheet, &options);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        all_us.push(us);
        let t1 = Instant::now();
        std::hint::black_box(analyze_validated(&sheet, &end_rule));
        let end_us = t1.elapsed().as_secs_f64() * 1e6;
        (end_rule_total_us, rule_total_us) = (end_rule_total_us + end_us, rule_total_us + us);
        if a.report.failure.is_some() {
            continue;
        }
        analysis_us.push(us);
        end_rule_us.push(end_us);
        rule_ratio.push(us / end_us);
        // Fast steps alone (the fold to 120°), then slow steps alone (the unfold).
        let mut c = Crawler::new(&sheet, &options);
        let step = options.step_deg.to_radians();
        let fast: Vec<f64> = ramp(PI, 120f64.to_radians(), step).collect();
        let t1 = Instant::now();
        for &b in &fast {
            let _ = std::hint::black_box(c.step_rad(b, Phase::Inflate));
        }
        inflation_us.push(t1.elapsed().as_secs_f64() * 1e6 / fast.len() as f64);
        let betas: Vec<f64> = ramp(c.beta(), PI - step, step).collect();
        let t1 = Instant::now();
        for &b in &betas {
            let _ = std::hint::black_box(c.step_rad(b, Phase::Deflate));
        }
        qs_us.push(t1.elapsed().as_secs_f64() * 1e6 / betas.len() as f64);
        let mass = MassModel::new(&sheet, options.areal_density_g_per_mm2, 0.0, 0.5);
        let t2 = Instant::now();
        for &b in &betas {
            std::hint::black_box(FoldedShape::new(&sheet, &mass, std::hint::black_box(b)));
        }
        fold_us.push(t2.elapsed().as_secs_f64() * 1e6 / betas.len() as f64);
        if problems.len() < 300 {
            problems.push(contact_problem(&sheet, &options));
        }
    }
    let (mut fast_ns, mut clarabel_us) = (vec![], vec![]);
    for (r, d, w) in &problems {
        let t = Instant::now();
        for _ in 0..100 {
            std::hint::black_box(friction::min_dissipation(r, d, w));
        }
        fast_ns.push(t.elapsed().as_secs_f64() * 1e9 / 100.0);
        let t = Instant::now();
        std::hint::black_box(reference::min_dissipation_clarabel(r, d, w, 1e-7));
        clarabel_us.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let mean_all = all_us.iter().sum::<f64>() / all_us.len().max(1) as f64;
    let qs = median(&mut qs_us);
    let fold = median(&mut fold_us);
    let fast = median(&mut fast_ns);
    let clar = median(&mut clarabel_us);
    Ok(BenchReport {
        designs_sampled: designs,
        designs_valid_shape: valid_shape,
        designs_without_failure: analysis_us.len(),
        median_analysis_us: median(&mut analysis_us),
        median_analysis_end_rule_us: median(&mut end_rule_us),
        median_midpoint_over_end_ratio: median(&mut rule_ratio),
        grid_midpoint_over_end_ratio: ratio(Some(rule_total_us), Some(end_rule_total_us)),
        mean_grid_design_us: mean_all,
        median_quasi_static_step_us: qs,
        median_inflation_step_us: median(&mut inflation_us),
        median_fold_only_step_us: fold,
        step_over_fold_ratio: ratio(qs, fold),
        median_fast_solver_ns: fast,
        median_clarabel_solver_us: clar,
        clarabel_over_fast_ratio: ratio(clar.map(|c| c * 1e3), fast),
        projected_paper_sweep_s_per_core: mean_all * 1e-6 * 2_211_840.0,
    })
}

/// A slip problem's contacts: their positions, their motions and their weights.
type ContactProblem = (Vec<Vector2<f64>>, Vec<Vector2<f64>>, Vec<f64>);

/// A realistic step problem: the contacts of the design at 150° and their motion to 150.5°.
fn contact_problem(sheet: &FlatSheet, options: &ModelOptions) -> ContactProblem {
    let mut c = Crawler::new(sheet, options);
    let step = options.step_deg.to_radians();
    for b in ramp(PI, 150f64.to_radians(), step) {
        c.step_rad(b, Phase::Fold).ok();
    }
    match c.preview(c.beta() + step, Phase::Fold) {
        Ok((_, support, s)) if support.facet().points == c.support().facet().points => {
            let p = c.slip_problem(&support, &s, c.pose());
            (p.r[..p.n].to_vec(), p.d[..p.n].to_vec(), p.w[..p.n].to_vec())
        }
        _ => (
            vec![Vector2::new(0.0, 0.0), Vector2::new(50.0, 0.0), Vector2::new(0.0, 60.0)],
            vec![Vector2::new(0.1, 0.0), Vector2::new(0.0, 0.2), Vector2::new(-0.1, 0.05)],
            vec![1.0, 1.2, 0.8],
        ),
    }
}
