//! The scenarios an answer is judged under: the model's options (nominal), and the corners of
//! the job's uncertainty box, where the table's friction ratio μ90/μ0 and the pouch's β are a
//! little off. A fixed, deterministic list: the same job is always judged the same way.

use super::job::Uncertainty;
use crate::model::friction::FrictionLaw;
use crate::model::options::ModelOptions;
use crate::model::schedule::Schedule;
use serde::{Deserialize, Serialize};

/// One perturbation of the model and the schedule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Scenario {
    /// The factor on the friction law's μ90/μ0 (1: the job's law).
    pub friction_ratio: f64,
    /// Added to every segment's β_min, degrees.
    pub beta_min_deg: f64,
    /// Added to every segment's β_max (never past 180°), degrees.
    pub beta_max_deg: f64,
}

impl Scenario {
    pub const NOMINAL: Scenario = Scenario { friction_ratio: 1.0, beta_min_deg: 0.0, beta_max_deg: 0.0 };

    pub fn is_nominal(&self) -> bool {
        *self == Scenario::NOMINAL
    }

    /// The options of this scenario's table.
    pub fn options(&self, base: &ModelOptions) -> ModelOptions {
        ModelOptions { friction: scaled_friction(&base.friction, self.friction_ratio), ..base.clone() }
    }

    /// The schedule as this scenario's pouch runs it: every window's ends moved.
    pub fn schedule(&self, schedule: &Schedule) -> Schedule {
        let mut s = schedule.clone();
        for seg in &mut s.segments {
            seg.beta_min = (seg.beta_min + self.beta_min_deg).clamp(0.0, 180.0);
            seg.beta_max = (seg.beta_max + self.beta_max_deg).clamp(0.0, 180.0);
        }
        s
    }

    /// A short name, as the page and the JUnit report show it.
    ///
    /// ```
    /// use origami_crawl::inverse::robust::Scenario;
    /// assert_eq!(Scenario::NOMINAL.label(), "nominal");
    /// let s = Scenario { friction_ratio: 0.9, beta_min_deg: -0.5, beta_max_deg: 0.5 };
    /// assert_eq!(s.label(), "μ90/μ0 ×0.9, β_min −0.5°, β_max +0.5°");
    /// ```
    pub fn label(&self) -> String {
        if self.is_nominal() {
            return "nominal".into();
        }
        let signed = |v: f64| {
            if v < 0.0 { format!("−{}", crate::error::num(-v)) } else { format!("+{}", crate::error::num(v)) }
        };
        let mut parts = Vec::new();
        if self.friction_ratio != 1.0 {
            parts.push(format!("μ90/μ0 ×{}", crate::error::num(self.friction_ratio)));
        }
        if self.beta_min_deg != 0.0 {
            parts.push(format!("β_min {}°", signed(self.beta_min_deg)));
        }
        if self.beta_max_deg != 0.0 {
            parts.push(format!("β_max {}°", signed(self.beta_max_deg)));
        }
        parts.join(", ")
    }
}

/// Nominal first, then the box's corners (friction × both window edges), duplicates dropped:
/// with no uncertainty, nominal alone.
///
/// ```
/// use origami_crawl::inverse::{Uncertainty, robust::scenarios};
/// assert_eq!(scenarios(Some(&Uncertainty::default())).len(), 9);
/// assert_eq!(scenarios(Some(&Uncertainty { friction_ratio: [0.9, 1.1], beta_error_deg: 0.0 })).len(), 3);
/// assert_eq!(scenarios(None).len(), 1);
/// ```
pub fn scenarios(uncertainty: Option<&Uncertainty>) -> Vec<Scenario> {
    let mut out = vec![Scenario::NOMINAL];
    let Some(u) = uncertainty else { return out };
    let e = u.beta_error_deg;
    for friction_ratio in u.friction_ratio {
        for beta_min_deg in [-e, e] {
            for beta_max_deg in [-e, e] {
                let s = Scenario { friction_ratio, beta_min_deg: beta_min_deg + 0.0, beta_max_deg: beta_max_deg + 0.0 };
                if !out.contains(&s) {
                    out.push(s);
                }
            }
        }
    }
    out
}

/// The law with μ90/μ0 multiplied by `factor` and μ at 0° kept. A constant law becomes a sine
/// law (its ratio is 1); a table's μ(ψ) is multiplied by 1 + (factor − 1)·sin ψ, which keeps
/// μ(0°) and multiplies μ(90°) by the factor.
///
/// ```
/// use origami_crawl::FrictionLaw;
/// use origami_crawl::inverse::robust::scaled_friction;
/// let law = scaled_friction(&FrictionLaw::Constant { mu: 0.4 }, 0.9);
/// assert_eq!(law, FrictionLaw::Sine { mu0: 0.4, mu90: 0.4 * 0.9 });
/// assert_eq!(scaled_friction(&FrictionLaw::Constant { mu: 0.4 }, 1.0), FrictionLaw::Constant { mu: 0.4 });
/// ```
pub fn scaled_friction(law: &FrictionLaw, factor: f64) -> FrictionLaw {
    if factor == 1.0 {
        return law.clone();
    }
    match law {
        FrictionLaw::Constant { mu } => FrictionLaw::Sine { mu0: *mu, mu90: mu * factor },
        FrictionLaw::Sine { mu0, mu90 } => FrictionLaw::Sine { mu0: *mu0, mu90: mu90 * factor },
        FrictionLaw::Table { points } => FrictionLaw::Table {
            points: points
                .iter()
                .map(|&[psi, mu]| [psi, mu * (1.0 + (factor - 1.0) * psi.to_radians().sin())])
                .collect(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::schedule::Segment;

    #[test]
    fn corners_move_both_edges_and_stay_in_range() {
        let list = scenarios(Some(&Uncertainty::default()));
        assert!(list[0].is_nominal());
        assert!(
            list[1..]
                .iter()
                .all(|s| s.friction_ratio != 1.0 && s.beta_min_deg.abs() == 0.5 && s.beta_max_deg.abs() == 0.5)
        );
        let schedule =
            Schedule { start: None, segments: vec![Segment { beta_min: 150.0, beta_max: 179.8, cycles: 3 }] };
        let moved = Scenario { friction_ratio: 1.1, beta_min_deg: -0.5, beta_max_deg: 0.5 }.schedule(&schedule);
        assert_eq!((moved.segments[0].beta_min, moved.segments[0].beta_max), (149.5, 180.0));
    }

    #[test]
    fn a_table_keeps_mu_at_zero_and_scales_mu_at_ninety() {
        let law = FrictionLaw::Table { points: vec![[0.0, 0.4], [90.0, 0.3]] };
        let scaled = scaled_friction(&law, 1.1);
        assert!((scaled.mu(0.0) - 0.4).abs() < 1e-12);
        assert!((scaled.mu(std::f64::consts::FRAC_PI_2) - 0.33).abs() < 1e-12);
    }
}
