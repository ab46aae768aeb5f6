//! One fit under one discrete alternative: Nelder–Mead over the bounded parameters from seeded
//! restarts, and the parameters' uncertainties from the residuals' Jacobian.

use super::residual::all_residuals;
use super::{Observations, Parameter, Reading, Residual, cost};
use crate::error::FieldError;
use crate::model::friction::AnchorRule;
use crate::model::options::{InflationRule, ModelOptions};
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng, rngs::StdRng};
use serde::{Deserialize, Serialize};

struct Problem<'a> {
    obs: &'a Observations,
    base: &'a ModelOptions,
    params: &'a [Parameter],
    reading: Reading,
}

impl Problem<'_> {
    fn options(&self, x: &[f64]) -> ModelOptions {
        let mut o = self.base.clone();
        for (p, v) in self.params.iter().zip(x) {
            let (lo, hi) = p.bounds();
            p.set(&mut o, v.clamp(lo, hi));
        }
        o
    }
    fn residual_vector(&self, x: &[f64]) -> Vec<f64> {
        all_residuals(self.obs, &self.options(x), self.reading).iter().map(|r| r.residual).collect()
    }
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        // Outside the bounds: the clamped cost plus a wall, so the simplex comes back.
        let wall: f64 = self
            .params
            .iter()
            .zip(x)
            .map(|(p, v)| {
                let (lo, hi) = p.bounds();
                let out = (lo - v).max(v - hi).max(0.0) / (hi - lo);
                1e3 * out * out
            })
            .sum();
        Ok(cost(&all_residuals(self.obs, &self.options(x), self.reading)) + wall)
    }
}

/// A fitted parameter: value and standard uncertainty (None where the data do not fix it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fitted {
    pub name: String,
    pub value: f64,
    pub sigma: Option<f64>,
}

/// The best fit under one discrete alternative.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    pub anchor_rule: AnchorRule,
    pub inflation: InflationRule,
    pub reading: Reading,
    pub cost: f64,
    pub parameters: Vec<Fitted>,
    pub options: ModelOptions,
    pub residuals: Vec<Residual>,
}

/// Nelder–Mead with seeded restarts over the bounded parameters; uncertainties from the
/// residuals' Jacobian at the optimum, cov = σ̂²(JᵀJ)⁻¹ with σ̂² = cost/(m − n) when m > n.
pub fn fit(
    obs: &Observations,
    base: &ModelOptions,
    params: &[Parameter],
    reading: Reading,
    restarts: usize,
    seed: u64,
) -> Result<Fit, FieldError> {
    check(obs, base, params, restarts)?;
    Ok(fit_checked(obs, base, params, reading, restarts, seed))
}

/// Most Nelder–Mead runs per alternative.
pub const MAX_RESTARTS: usize = 100;

/// What [`fit`] and [`calibrate`](fn@super::calibrate) take: valid observations and options,
/// each parameter once, 1 to [`MAX_RESTARTS`] restarts.
pub(super) fn check(
    obs: &Observations,
    base: &ModelOptions,
    params: &[Parameter],
    restarts: usize,
) -> Result<(), FieldError> {
    obs.validate()?;
    base.validate().map_err(|e| e.within("options"))?;
    for (i, p) in params.iter().enumerate() {
        if params[..i].contains(p) {
            return Err(FieldError::new("fit", format!("names {} twice", p.name())));
        }
    }
    if restarts == 0 || restarts > MAX_RESTARTS {
        return Err(FieldError::new("restarts", format!("must lie in 1..={MAX_RESTARTS} (got {restarts})")));
    }
    Ok(())
}

pub(super) fn fit_checked(
    obs: &Observations,
    base: &ModelOptions,
    params: &[Parameter],
    reading: Reading,
    restarts: usize,
    seed: u64,
) -> Fit {
    let problem = Problem { obs, base, params, reading };
    let mut best_x: Vec<f64> = params.iter().map(|p| p.get(base)).collect();
    let mut best_cost = problem.cost(&best_x).unwrap_or(f64::INFINITY);
    if !params.is_empty() {
        let mut rng = StdRng::seed_from_u64(seed);
        for k in 0..restarts.max(1) {
            let start: Vec<f64> = if k == 0 {
                best_x.clone()
            } else {
                params.iter().map(|p| rng.random_range(p.bounds().0..p.bounds().1)).collect()
            };
            let mut simplex = vec![start.clone()];
            for (i, p) in params.iter().enumerate() {
                let (lo, hi) = p.bounds();
                let mut v = start.clone();
                v[i] = if v[i] + 0.1 * (hi - lo) <= hi { v[i] + 0.1 * (hi - lo) } else { v[i] - 0.1 * (hi - lo) };
                simplex.push(v);
            }
            let Ok(solver) = NelderMead::new(simplex).with_sd_tolerance(1e-8) else { continue };
            let problem = Problem { obs, base, params, reading };
            let Ok(result) = Executor::new(problem, solver).configure(|s| s.max_iters(150)).run() else { continue };
            let state = result.state();
            if let Some(x) = state.get_best_param()
                && state.get_best_cost() < best_cost
            {
                best_cost = state.get_best_cost();
                best_x = x.clone();
            }
        }
    }
    let options = problem.options(&best_x);
    let residuals = all_residuals(obs, &options, reading);
    let best_x: Vec<f64> = params.iter().map(|p| p.get(&options)).collect();
    let sigmas = uncertainties(&problem, &best_x, residuals.len());
    let parameters = params
        .iter()
        .zip(&best_x)
        .zip(sigmas)
        .map(|((p, v), s)| Fitted { name: p.name().to_string(), value: *v, sigma: s })
        .collect();
    Fit {
        anchor_rule: options.anchor_rule,
        inflation: options.inflation,
        reading,
        cost: cost(&residuals),
        parameters,
        options,
        residuals,
    }
}

fn uncertainties(problem: &Problem, x: &[f64], m: usize) -> Vec<Option<f64>> {
    let n = x.len();
    if n == 0 {
        return vec![];
    }
    let r0 = problem.residual_vector(x);
    let mut jac = DMatrix::zeros(m, n);
    for (j, p) in problem.params.iter().enumerate() {
        let (lo, hi) = p.bounds();
        let h = 1e-3 * (hi - lo);
        let (mut up, mut down) = (x.to_vec(), x.to_vec());
        up[j] = (x[j] + h).min(hi);
        down[j] = (x[j] - h).max(lo);
        let (ru, rd) = (problem.residual_vector(&up), problem.residual_vector(&down));
        for i in 0..m {
            jac[(i, j)] = (ru[i] - rd[i]) / (up[j] - down[j]);
        }
    }
    let s2 = if m > n { r0.iter().map(|r| r * r).sum::<f64>() / (m - n) as f64 } else { 1.0 };
    let jtj = jac.transpose() * &jac;
    let cov = jtj.clone().try_inverse();
    (0..n)
        .map(|j| {
            let c = cov.as_ref()?[(j, j)] * s2.max(1.0);
            // A direction the data barely see is reported as not fixed.
            (c.is_finite() && c > 0.0 && jtj[(j, j)] > 1e-12).then(|| c.sqrt())
        })
        .collect()
}
