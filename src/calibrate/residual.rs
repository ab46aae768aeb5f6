//! The model against what was seen: each figure's residual (model − seen)/σ, and the cost
//! Σ residual² that fits minimise and candidates are judged by.

use super::{Fit, Observation, Observations, Reading, Sense};
use crate::model::analysis;
use crate::model::crawl::beta_deg;
use crate::model::design::PointSet;
use crate::model::options::ModelOptions;
use crate::model::schedule::{Run, run_schedule};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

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

pub(super) fn all_residuals(obs: &Observations, options: &ModelOptions, reading: Reading) -> Vec<Residual> {
    obs.observations.iter().flat_map(|o| residuals(o, options, reading)).collect()
}

/// Cost per observation, in the order of the file.
pub fn cost_per_observation(obs: &Observations, fit: &Fit) -> Vec<f64> {
    obs.observations
        .iter()
        .map(|o| fit.residuals.iter().filter(|r| r.observation == o.name).map(|r| r.residual * r.residual).sum())
        .collect()
}
