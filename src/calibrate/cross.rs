//! Leave-one-design-out cross-validation: which candidate set of options predicts a design it
//! was not fitted to. Each candidate (the model's defaults, each subset of the parameters to
//! fit, each discrete rule and coordinate reading) is fitted on every design's observations but
//! one, judged on the one left out, and so on round all designs; the sum of those costs is its
//! cross-validated cost. A candidate becomes the default only if that beats the model's own
//! defaults and none of its fitted parameters sits at a bound (a parameter pinned at a bound is
//! standing in for a missing effect, not measuring one).

use super::fit::fit_checked;
use super::{Fit, Fitted, Observations, Parameter, Reading, cost, residuals};
use crate::model::friction::AnchorRule;
use crate::model::options::{InflationRule, ModelOptions};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One set of options to judge: discrete choices, and the continuous parameters fitted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    pub name: String,
    pub options: ModelOptions,
    pub reading: Reading,
    pub fitted: Vec<Parameter>,
}

/// A candidate's fit to one fold: the design left out and what the others predicted for it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fold {
    /// The left-out design's observations, by name.
    pub left_out: Vec<String>,
    pub cost: f64,
    pub parameters: Vec<Fitted>,
}

/// How a candidate does in sample and out of sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Assessment {
    pub candidate: Candidate,
    /// The cost of the fit on every observation.
    pub in_sample_cost: f64,
    /// Σ over folds of the left-out design's cost.
    pub cross_validated_cost: f64,
    /// A parameter of the full fit within a hundredth of its range of a bound.
    pub at_bound: bool,
    pub folds: Vec<Fold>,
    /// The fit on every observation: options, parameters, residuals.
    pub fit: Fit,
    /// docs/model.md allows it as the defaults ([`adoptable`]).
    pub adoptable: bool,
}

/// The name of the model's defaults among the candidates.
pub const SPECIFICATION: &str = "model defaults";

/// The candidates: the model's defaults as they are; every anchor × inflation rule with every
/// subset of `params` fitted (none included); each other reading with all of `params` fitted.
pub fn candidates(base: &ModelOptions, params: &[Parameter]) -> Vec<Candidate> {
    let names = |ps: &[Parameter]| ps.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ");
    let mut out = vec![Candidate {
        name: SPECIFICATION.into(),
        options: ModelOptions::specification(),
        reading: Reading::LowerLeft,
        fitted: vec![],
    }];
    for anchor_rule in [AnchorRule::MinDissipation, AnchorRule::MaxFriction] {
        for inflation in [
            InflationRule::Inertial,
            InflationRule::FixedHeading,
            InflationRule::LeastFriction,
            InflationRule::QuasiStatic,
        ] {
            let base_rules = (anchor_rule, inflation) == (base.anchor_rule, base.inflation);
            let rules = if base_rules {
                String::new()
            } else {
                format!("{} anchor, {} inflation", anchor_rule.name(), inflation.name())
            };
            let options = ModelOptions { anchor_rule, inflation, ..base.clone() };
            for mask in 0..(1u32 << params.len()) {
                let subset: Vec<Parameter> =
                    params.iter().enumerate().filter(|(i, _)| mask & (1 << i) != 0).map(|(_, p)| *p).collect();
                if base_rules && subset.is_empty() && options == ModelOptions::specification() {
                    continue; // the model's defaults, already first
                }
                let fit = if subset.is_empty() { String::new() } else { format!("fit {}", names(&subset)) };
                let name = match (rules.is_empty(), fit.is_empty()) {
                    (true, true) => "base options".to_string(),
                    (true, false) => fit,
                    (false, true) => rules.clone(),
                    (false, false) => format!("{rules}; {fit}"),
                };
                out.push(Candidate { name, options: options.clone(), reading: Reading::LowerLeft, fitted: subset });
            }
        }
    }
    if params.is_empty() {
        return out;
    }
    for reading in &Reading::ALL[1..] {
        out.push(Candidate {
            name: format!("{} reading; fit {}", reading.name(), names(params)),
            options: base.clone(),
            reading: *reading,
            fitted: params.to_vec(),
        });
    }
    out
}

/// The folds: the observations grouped by design (the same design in one group).
pub fn folds(obs: &Observations) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, o) in obs.observations.iter().enumerate() {
        match groups.iter_mut().find(|g| obs.observations[g[0]].design == o.design) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

fn subset(obs: &Observations, keep: impl Fn(usize) -> bool) -> Observations {
    Observations {
        observations: obs.observations.iter().enumerate().filter(|(i, _)| keep(*i)).map(|(_, o)| o.clone()).collect(),
    }
}

/// Within a hundredth of its range of a bound: the fit pressed against it (Nelder–Mead against
/// the bounds' wall stops just short of them).
fn at_bound(parameters: &[Fitted], fitted: &[Parameter]) -> bool {
    parameters.iter().zip(fitted).any(|(f, p)| {
        let (lo, hi) = p.bounds();
        let margin = 1e-2 * (hi - lo);
        f.value <= lo + margin || f.value >= hi - margin
    })
}

/// Judges one candidate: its fit on everything, and on every fold. `progress` is called once
/// per fit.
pub fn assess(
    obs: &Observations,
    candidate: &Candidate,
    restarts: usize,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Assessment {
    let full = fit_checked(obs, &candidate.options, &candidate.fitted, candidate.reading, restarts, seed);
    progress();
    let groups = folds(obs);
    let folds: Vec<Fold> = if groups.len() < 2 {
        Vec::new()
    } else {
        groups
            .iter()
            .map(|left| {
                let train = subset(obs, |i| !left.contains(&i));
                let fit = fit_checked(&train, &candidate.options, &candidate.fitted, candidate.reading, restarts, seed);
                progress();
                let cost = cost(
                    &left
                        .iter()
                        .flat_map(|&i| residuals(&obs.observations[i], &fit.options, candidate.reading))
                        .collect::<Vec<_>>(),
                );
                Fold {
                    left_out: left.iter().map(|&i| obs.observations[i].name.clone()).collect(),
                    cost,
                    parameters: fit.parameters,
                }
            })
            .collect()
    };
    Assessment {
        at_bound: at_bound(&full.parameters, &candidate.fitted),
        in_sample_cost: full.cost,
        cross_validated_cost: if folds.is_empty() { full.cost } else { folds.iter().map(|f| f.cost).sum() },
        adoptable: adoptable(candidate),
        candidate: candidate.clone(),
        folds,
        fit: full,
    }
}

/// Whether docs/model.md allows a candidate as the model's defaults (see [`adopt`]).
pub fn adoptable(c: &Candidate) -> bool {
    c.reading == Reading::LowerLeft
        && c.options.inflation != InflationRule::QuasiStatic
        && c.options.anchor_rule == AnchorRule::MaxFriction
}

/// Every candidate judged (in parallel, in the candidates' order).
pub fn cross_validate(
    obs: &Observations,
    base: &ModelOptions,
    params: &[Parameter],
    restarts: usize,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Vec<Assessment> {
    candidates(base, params).par_iter().map(|c| assess(obs, c, restarts, seed, progress)).collect()
}

/// The fits [`cross_validate`] makes, for progress reporting.
pub fn fits(obs: &Observations, base: &ModelOptions, params: &[Parameter]) -> usize {
    let per = 1 + if folds(obs).len() < 2 { 0 } else { folds(obs).len() };
    candidates(base, params).len() * per
}

/// The candidate to adopt: the best cross-validated one with no parameter at a bound, if it
/// beats the model's defaults; else the defaults. An index into `assessed`. Three kinds of
/// candidate are judged but never adopted, because the paper's words, as docs/model.md gives
/// them, fix what they change: other readings reinterpret the paper's printed coordinates (every
/// design the program is given is written in the reading of docs/model.md §1); the quasi-static
/// inflation rule lets contacts stick during inflation, where §5 has every contact slip; and
/// minimum dissipation picks the anchor where the paper names it: "contact points with higher
/// static friction forces tend to stick and act as anchor points" (§4, `max_friction`).
pub fn adopt(assessed: &[Assessment]) -> usize {
    let spec = assessed.iter().position(|a| a.candidate.name == SPECIFICATION).unwrap_or(0);
    let best = assessed
        .iter()
        .enumerate()
        .filter(|(_, a)| !a.at_bound && adoptable(&a.candidate))
        .min_by(|a, b| a.1.cross_validated_cost.total_cmp(&b.1.cross_validated_cost).then(a.0.cmp(&b.0)))
        .map(|(i, _)| i);
    match best {
        Some(i) if assessed[i].cross_validated_cost < assessed[spec].cross_validated_cost => i,
        _ => spec,
    }
}
