//! Calibration: fit the model's open choices to measured trajectories (weighted least squares)
//! and compare its discrete alternatives. Pure computation; the CLI reads and prints.
//!
//! An observation is an experiment (design, schedule) and what was seen, each figure with its
//! uncertainty σ; the residual of a figure is (model − seen)/σ and the cost is Σ residual².

use crate::api_names::api_names;
use crate::error::FieldError;
use crate::model::analysis;
use crate::model::crawl::beta_deg;
use crate::model::design::{Design, PointId, PointSet};
use crate::model::friction::{AnchorRule, FrictionLaw};
use crate::model::options::{InflationRule, ModelOptions};
use crate::model::schedule::{Run, Schedule, run_schedule};
use crate::model::sheet::FlatSheet;
pub mod cross;

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{DMatrix, Vector2};
use rand::{Rng, SeedableRng, rngs::StdRng};
use serde::{Deserialize, Serialize};

/// A measured figure and its standard uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measured {
    pub value: f64,
    pub sigma: f64,
}

/// Which way the sheet was seen to turn, with the turn per cycle (degrees) that counts as one σ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurnSense {
    pub value: Sense,
    pub sigma_deg: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sense {
    Left,
    Right,
}

/// A COM position seen at the end of a cycle (the cycle's index over the whole schedule).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathPoint {
    pub cycle: usize,
    pub com: [f64; 2],
    pub sigma: f64,
}

/// β values (degrees) where the contact set was seen to change as the sheet folds from flat.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactChanges {
    pub beta: Vec<f64>,
    pub sigma: f64,
}

/// The contact set seen at β (degrees) while folding from flat; σ counts points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contacts {
    pub beta: f64,
    pub points: Vec<PointId>,
    pub sigma: f64,
}

/// One experiment and what was seen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observation {
    pub name: String,
    /// Where the figures come from, and what was assumed.
    #[serde(default)]
    pub note: Option<String>,
    pub design: Design,
    pub schedule: Schedule,
    /// The segment whose cycles the per-cycle figures describe (default 0).
    #[serde(default)]
    pub segment: usize,
    /// Which of its cycles (0-based) were measured; default: all but the first, which carries
    /// the start-up (the model's first cycle can differ from later ones).
    #[serde(default)]
    pub cycles: Option<Vec<u32>>,
    /// COM displacement per cycle, mm.
    #[serde(default)]
    pub step_mm: Option<Measured>,
    /// Heading change per cycle, degrees, CCW positive.
    #[serde(default)]
    pub heading_change_deg: Option<Measured>,
    /// Change of the COM path's tangent within one cycle, degrees (not the heading change).
    #[serde(default)]
    pub tangent_change_deg: Option<Measured>,
    #[serde(default)]
    pub turn_sense: Option<TurnSense>,
    #[serde(default)]
    pub com_path: Option<Vec<PathPoint>>,
    #[serde(default)]
    pub contact_changes: Option<ContactChanges>,
    #[serde(default)]
    pub contacts: Option<Contacts>,
}

/// A measurement file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observations {
    pub observations: Vec<Observation>,
}

/// Most observations a file may hold, and most COM points one may list.
pub const MAX_OBSERVATIONS: usize = 100;
pub const MAX_PATH_POINTS: usize = 1000;
/// Most cycles one observation's schedule may ask for (a fit runs it hundreds of times).
pub const MAX_OBSERVATION_CYCLES: u64 = 1000;

impl Observation {
    /// The number of figures this observation gives (a fit needs at least one).
    pub fn figures(&self) -> usize {
        [
            self.step_mm.is_some(),
            self.heading_change_deg.is_some(),
            self.tangent_change_deg.is_some(),
            self.turn_sense.is_some(),
        ]
        .iter()
        .filter(|&&b| b)
        .count()
            + self.com_path.as_ref().map_or(0, Vec::len)
            + self.contact_changes.as_ref().map_or(0, |c| c.beta.len())
            + usize::from(self.contacts.is_some())
    }
}

impl Observations {
    pub fn validate(&self) -> Result<(), FieldError> {
        let err = |field: String, rule: String| Err(FieldError::new(field, rule));
        if self.observations.is_empty() || self.observations.len() > MAX_OBSERVATIONS {
            return err(
                "observations".into(),
                format!("needs 1 to {MAX_OBSERVATIONS} observations (got {})", self.observations.len()),
            );
        }
        for (i, o) in self.observations.iter().enumerate() {
            let at = |f: &str| format!("observations[{i}].{f}");
            if self.observations[..i].iter().any(|p| p.name == o.name) {
                return err(at("name"), format!("names must be unique ({} repeats)", crate::error::quote(&o.name)));
            }
            o.design.validate().map_err(|e| FieldError::from(e).within(&at("design")))?;
            o.schedule.validate().map_err(|e| e.within(&at("schedule")))?;
            if o.schedule.cycles() > MAX_OBSERVATION_CYCLES {
                return err(at("schedule"), format!("may have at most {MAX_OBSERVATION_CYCLES} cycles"));
            }
            if o.figures() == 0 {
                return err(
                    format!("observations[{i}]"),
                    "gives no figure to fit (step_mm, heading_change_deg, tangent_change_deg, turn_sense, com_path, contact_changes or contacts)".into(),
                );
            }
            if o.com_path.as_ref().is_some_and(|p| p.len() > MAX_PATH_POINTS) {
                return err(at("com_path"), format!("may list at most {MAX_PATH_POINTS} points"));
            }
            if o.segment >= o.schedule.segments.len() {
                return err(at("segment"), format!("the schedule has {} segments", o.schedule.segments.len()));
            }
            let n = o.schedule.segments[o.segment].cycles;
            if let Some(c) = &o.cycles
                && (c.is_empty() || c.iter().any(|&k| k >= n))
            {
                return err(at("cycles"), format!("must be a non-empty list of cycle indices below {n}"));
            }
            let sigmas = [
                ("step_mm.sigma", o.step_mm.map(|m| (m.value, m.sigma))),
                ("heading_change_deg.sigma", o.heading_change_deg.map(|m| (m.value, m.sigma))),
                ("tangent_change_deg.sigma", o.tangent_change_deg.map(|m| (m.value, m.sigma))),
                ("turn_sense.sigma_deg", o.turn_sense.map(|t| (0.0, t.sigma_deg))),
                ("contact_changes.sigma", o.contact_changes.as_ref().map(|c| (0.0, c.sigma))),
                ("contacts.sigma", o.contacts.as_ref().map(|c| (c.beta, c.sigma))),
            ];
            for (f, v) in sigmas {
                if let Some((value, sigma)) = v
                    && !(value.is_finite() && sigma.is_finite() && sigma > 0.0)
                {
                    return err(at(f), "value and sigma must be finite, sigma > 0".into());
                }
            }
            let total: u32 = o.schedule.segments.iter().map(|s| s.cycles).sum();
            for (k, p) in o.com_path.iter().flatten().enumerate() {
                if p.cycle >= total as usize
                    || !(p.sigma.is_finite() && p.sigma > 0.0)
                    || !p.com.iter().all(|x| x.is_finite())
                {
                    return err(at(&format!("com_path[{k}]")), format!("cycle below {total}, finite com, sigma > 0"));
                }
            }
            if let Some(c) = &o.contact_changes
                && (c.beta.len() > MAX_PATH_POINTS || c.beta.iter().any(|b| !(0.0..=180.0).contains(b)))
            {
                return err(at("contact_changes.beta"), "β must lie in [0, 180]".into());
            }
            if let Some(c) = &o.contacts
                && !(0.0..=180.0).contains(&c.beta)
            {
                return err(at("contacts.beta"), "β must lie in [0, 180]".into());
            }
        }
        Ok(())
    }
}

/// How the paper's printed design coordinates are read (docs/model.md §1 fixes the first).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reading {
    /// x_v, y_v from the lower-left corner; θv counter-clockwise from +x (the default).
    LowerLeft,
    LowerRight,
    UpperLeft,
    UpperRight,
    /// Lower-left, with θv measured clockwise.
    LowerLeftClockwise,
}

api_names!(Reading(self) {
    LowerLeft => "lower_left",
    LowerRight => "lower_right",
    UpperLeft => "upper_left",
    UpperRight => "upper_right",
    LowerLeftClockwise => "lower_left_clockwise",
});

impl Reading {
    /// The design as this reading understands the printed numbers.
    pub fn apply(&self, d: &Design) -> Design {
        match self {
            Reading::LowerLeft => *d,
            Reading::LowerRight => Design { x_v: d.b - d.x_v, ..*d },
            Reading::UpperLeft => Design { y_v: d.h - d.y_v, ..*d },
            Reading::UpperRight => Design { x_v: d.b - d.x_v, y_v: d.h - d.y_v, ..*d },
            Reading::LowerLeftClockwise => Design { theta_v: (360.0 - d.theta_v).rem_euclid(360.0), ..*d },
        }
    }
}

/// A continuous option that calibration can fit, with its bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// μ90/μ0 of the sine friction law (the scale of μ drops out of every motion).
    FrictionRatio,
    PouchMass,
    PouchPosition,
    StepDeg,
}

impl Parameter {
    pub fn parse(name: &str) -> Option<Parameter> {
        Some(match name {
            "friction" | "friction_ratio" => Parameter::FrictionRatio,
            "pouch_mass" => Parameter::PouchMass,
            "pouch_position" => Parameter::PouchPosition,
            "step" | "step_deg" => Parameter::StepDeg,
            _ => return None,
        })
    }
    pub fn name(&self) -> &'static str {
        match self {
            Parameter::FrictionRatio => "friction_ratio",
            Parameter::PouchMass => "pouch_mass_g",
            Parameter::PouchPosition => "pouch_position",
            Parameter::StepDeg => "step_deg",
        }
    }
    pub fn bounds(&self) -> (f64, f64) {
        match self {
            Parameter::FrictionRatio => (0.25, 4.0),
            Parameter::PouchMass => (0.0, 5.0),
            Parameter::PouchPosition => (0.05, 0.95),
            Parameter::StepDeg => (0.1, 1.0),
        }
    }
    pub fn get(&self, o: &ModelOptions) -> f64 {
        match self {
            Parameter::FrictionRatio => match &o.friction {
                FrictionLaw::Sine { mu0, mu90 } => mu90 / mu0,
                _ => 1.0,
            },
            Parameter::PouchMass => o.pouch_mass_g,
            Parameter::PouchPosition => o.pouch_position,
            Parameter::StepDeg => o.step_deg,
        }
    }
    pub fn set(&self, o: &mut ModelOptions, v: f64) {
        match self {
            Parameter::FrictionRatio => {
                let mu0 = o.friction.mu_flat();
                o.friction = FrictionLaw::Sine { mu0, mu90: mu0 * v };
            }
            Parameter::PouchMass => o.pouch_mass_g = v,
            Parameter::PouchPosition => o.pouch_position = v,
            Parameter::StepDeg => o.step_deg = v,
        }
    }
}

/// One figure's comparison.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Residual {
    pub observation: String,
    pub quantity: String,
    pub model: Option<f64>,
    pub observed: f64,
    pub sigma: f64,
    /// (model − observed)/σ; a run that fails counts as 10σ.
    pub residual: f64,
}

const FAILED: f64 = 10.0;

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// The residuals of one observation under `options`, its design read by `reading`.
pub fn residuals(o: &Observation, options: &ModelOptions, reading: Reading) -> Vec<Residual> {
    let design = reading.apply(&o.design);
    let sheet = FlatSheet::new(&design);
    let run: Option<Run> = sheet.as_ref().ok().and_then(|s| run_schedule(s, options, &o.schedule, false).ok());
    let cycles: Vec<_> = run
        .iter()
        .flat_map(|r| r.cycles.iter())
        .filter(|c| {
            c.segment == o.segment
                && o.cycles
                    .as_ref()
                    .map_or(c.cycle > 0 || o.schedule.segments[o.segment].cycles == 1, |k| k.contains(&c.cycle))
        })
        .collect();
    let complete = run.as_ref().is_some_and(|r| r.failure.is_none());
    let mut out = Vec::new();
    let mut push = |quantity: &str, model: Option<f64>, observed: f64, sigma: f64, residual: Option<f64>| {
        let residual = match (residual, model) {
            (Some(r), _) => r,
            (None, Some(m)) if complete => (m - observed) / sigma,
            _ => FAILED,
        };
        out.push(Residual { observation: o.name.clone(), quantity: quantity.into(), model, observed, sigma, residual });
    };
    if let Some(m) = o.step_mm {
        push("step_mm", mean(cycles.iter().map(|c| c.step_mm)), m.value, m.sigma, None);
    }
    if let Some(m) = o.heading_change_deg {
        push("heading_change_deg", mean(cycles.iter().map(|c| c.turn.to_degrees())), m.value, m.sigma, None);
    }
    if let Some(m) = o.tangent_change_deg {
        push("tangent_change_deg", mean(cycles.iter().map(|c| c.tangent_change.to_degrees())), m.value, m.sigma, None);
    }
    if let Some(t) = o.turn_sense {
        let turn = mean(cycles.iter().map(|c| c.turn.to_degrees()));
        let sign = if t.value == Sense::Left { 1.0 } else { -1.0 };
        // A hinge: no cost when the turn has the seen sense, linear in the wrong one.
        let r = turn.filter(|_| complete).map(|x| (-sign * x).max(0.0) / t.sigma_deg);
        push("turn_sense", turn, sign, t.sigma_deg, Some(r.unwrap_or(FAILED)));
    }
    if let Some(path) = &o.com_path {
        let all: Vec<_> = run.iter().flat_map(|r| r.cycles.iter()).collect();
        for p in path {
            let seen = Vector2::new(p.com[0], p.com[1]);
            let d = all.get(p.cycle).map(|c| (c.com - seen).norm());
            push(&format!("com_path[{}]", p.cycle), d, 0.0, p.sigma, d.map(|d| d / p.sigma));
        }
    }
    if o.contact_changes.is_some() || o.contacts.is_some() {
        let report = sheet.as_ref().ok().and_then(|s| analysis::analyze_sheet(s, options).ok());
        if let Some(c) = &o.contact_changes {
            // Changes while folding from flat (the first half of the §7 cycle).
            let model: Vec<f64> = report
                .iter()
                .flat_map(|a| a.steps[..a.inflation_steps].windows(2))
                .filter(|w| w[0].facet != w[1].facet && w[0].beta < std::f64::consts::PI)
                .map(|w| beta_deg(w[1].beta))
                .collect();
            for b in &c.beta {
                let nearest = model.iter().copied().min_by(|x, y| (x - b).abs().total_cmp(&(y - b).abs()));
                let r = nearest.map_or(FAILED, |m| (m - b) / c.sigma);
                push("contact_change_beta", nearest, *b, c.sigma, Some(r));
            }
        }
        if let Some(c) = &o.contacts {
            let seen: PointSet = c.points.iter().copied().collect();
            let at = report.as_ref().and_then(|a| {
                a.steps[..a.inflation_steps].iter().find(|s| beta_deg(s.beta) <= c.beta + 1e-9).map(|s| s.facet)
            });
            let miss = at.map(|m| m.differences(seen) as f64);
            push("contacts_mismatched", miss, 0.0, c.sigma, Some(miss.map_or(FAILED, |m| m / c.sigma)));
        }
    }
    out
}

pub fn cost(residuals: &[Residual]) -> f64 {
    residuals.iter().map(|r| r.residual * r.residual).sum()
}

fn all_residuals(obs: &Observations, options: &ModelOptions, reading: Reading) -> Vec<Residual> {
    obs.observations.iter().flat_map(|o| residuals(o, options, reading)).collect()
}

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

/// What [`fit`] and [`calibrate`] take: valid observations and options, each parameter once,
/// 1 to [`MAX_RESTARTS`] restarts.
fn check(obs: &Observations, base: &ModelOptions, params: &[Parameter], restarts: usize) -> Result<(), FieldError> {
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

fn fit_checked(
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

/// The whole calibration: every candidate set of options judged in sample and by
/// leave-one-design-out cross-validation ([`cross`]), and the one adopted by its rule.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Calibration {
    /// The adopted candidate's name (the model's defaults unless another predicts the left-out
    /// designs better with no parameter at a bound).
    pub adopted: String,
    /// Its options, fitted on every observation.
    pub recommended: ModelOptions,
    pub candidates: Vec<cross::Assessment>,
    pub seed: u64,
}

/// Cost per observation, in the order of the file.
pub fn cost_per_observation(obs: &Observations, fit: &Fit) -> Vec<f64> {
    obs.observations
        .iter()
        .map(|o| fit.residuals.iter().filter(|r| r.observation == o.name).map(|r| r.residual * r.residual).sum())
        .collect()
}

/// `progress` is called once per fit (from rayon's threads); [`cross::fits`] says how many.
pub fn calibrate(
    obs: &Observations,
    base: &ModelOptions,
    params: &[Parameter],
    restarts: usize,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Result<Calibration, FieldError> {
    check(obs, base, params, restarts)?;
    let candidates = cross::cross_validate(obs, base, params, restarts, seed, progress);
    let adopted = cross::adopt(&candidates);
    Ok(Calibration {
        adopted: candidates[adopted].candidate.name.clone(),
        recommended: candidates[adopted].fit.options.clone(),
        candidates,
        seed,
    })
}
