//! Every choice MODEL.md leaves open, in one place, with its documented default.

use crate::friction::{AnchorRule, FrictionLaw};
use serde::{Deserialize, Serialize};

/// Bumped whenever a default or a rule changes what the model predicts; stored beside results.
pub const MODEL_VERSION: &str = "1.1.0";

/// Standard gravity, mN per gram.
pub const G_MN_PER_G: f64 = 9.806_65;

/// How the heading and position change during the fast fold (inflation, MODEL.md §5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InflationRule {
    /// COM ground position fixed; heading such that the angular momentum about the vertical
    /// through the COM stays zero. Frame-independent.
    #[default]
    Inertial,
    /// COM ground position fixed, heading of the ground frame fixed (the paper's neglect of
    /// the inflation motion, read literally). Depends on the ground-frame convention.
    FixedHeading,
    /// Inflation treated like a slow step (minimum dissipation).
    QuasiStatic,
}

/// The §7 analysis's choices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnalysisOptions {
    /// The cycle analysed: 180° → beta_min_deg (inflation) → 180° (deflation).
    pub beta_min_deg: f64,
    /// κ below this (1/mm) is straight (the paper's 5·10⁻³).
    pub straight_kappa_per_mm: f64,
    /// Two straight runs whose chord directions differ by more than this are two modes.
    pub straight_direction_tol_deg: f64,
    /// The "no anchor" failure: more than this fraction of the slow unfold's steps have no
    /// sticking contact. (Near flat the COM sits on the sheet's diagonal and two contacts carry
    /// nearly all the weight, so short anchor-less stretches are common; "persists" is read
    /// as "for most of the unfold".)
    pub no_anchor_max_fraction: f64,
    /// A design crawls if its deflation path is at least this long (mm).
    pub crawl_min_length_mm: f64,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions {
            beta_min_deg: 120.0,
            straight_kappa_per_mm: 5e-3,
            straight_direction_tol_deg: 5.0,
            no_anchor_max_fraction: 0.5,
            crawl_min_length_mm: 1.0,
        }
    }
}

/// All model choices. Unknown fields are rejected; missing ones take the defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelOptions {
    pub friction: FrictionLaw,
    pub anchor_rule: AnchorRule,
    pub inflation: InflationRule,
    /// β step of every slow or fast move, degrees.
    pub step_deg: f64,
    /// Sheet areal density, g/mm² (only scales forces unless a pouch mass is set).
    pub areal_density_g_per_mm2: f64,
    /// Point mass of the pouch on crease C, grams.
    pub pouch_mass_g: f64,
    /// Where on crease C the pouch sits: fraction of the way from V to E_C.
    pub pouch_position: f64,
    pub analysis: AnalysisOptions,
}

/// The defaults are calibrated (model version 1.1.0) against the paper's public figures:
/// `origami-crawl calibrate --data examples/calibration/paper.json --fit
/// friction,pouch_mass,pouch_position --seed 1 --options examples/calibration/specification.json`
/// (README, "Calibration"). The pouch mass
/// sits at its 5 g bound, relative to the assumed areal density.
impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions {
            friction: FrictionLaw::Sine { mu0: 0.4, mu90: 0.2564 },
            pouch_mass_g: 5.0,
            pouch_position: 0.65,
            ..ModelOptions::specification()
        }
    }
}

impl ModelOptions {
    /// MODEL.md's own defaults (model version 1.0.0): constant μ = 0.4, no pouch mass.
    pub fn specification() -> Self {
        ModelOptions {
            friction: FrictionLaw::default(),
            anchor_rule: AnchorRule::default(),
            inflation: InflationRule::default(),
            step_deg: 0.5,
            areal_density_g_per_mm2: 3e-4,
            pouch_mass_g: 0.0,
            pouch_position: 0.5,
            analysis: AnalysisOptions::default(),
        }
    }
}

/// A bad option: the field (dotted path) and the rule it breaks.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {rule}")]
pub struct OptionsError {
    pub field: String,
    pub rule: String,
}

impl ModelOptions {
    pub fn validate(&self) -> Result<(), OptionsError> {
        let err = |field: &str, rule: String| Err(OptionsError { field: field.into(), rule });
        if let Err(msg) = self.friction.validate() {
            let (field, rule) = msg.split_once(": ").unwrap_or(("friction", &msg));
            return err(field, rule.to_string());
        }
        if !(self.step_deg.is_finite() && self.step_deg > 0.0 && self.step_deg <= 10.0) {
            return err("step_deg", format!("must lie in (0, 10] degrees (got {})", self.step_deg));
        }
        if !(self.areal_density_g_per_mm2.is_finite() && self.areal_density_g_per_mm2 > 0.0) {
            return err("areal_density_g_per_mm2", format!("must be a finite number > 0 (got {})", self.areal_density_g_per_mm2));
        }
        if !(self.pouch_mass_g.is_finite() && self.pouch_mass_g >= 0.0) {
            return err("pouch_mass_g", format!("must be a finite number ≥ 0 (got {})", self.pouch_mass_g));
        }
        if !(self.pouch_position.is_finite() && (0.0..=1.0).contains(&self.pouch_position)) {
            return err("pouch_position", format!("must lie in [0, 1] (got {})", self.pouch_position));
        }
        let a = &self.analysis;
        if !(a.beta_min_deg.is_finite() && a.beta_min_deg > 0.0 && a.beta_min_deg < 180.0) {
            return err("analysis.beta_min_deg", format!("must lie in (0, 180) degrees (got {})", a.beta_min_deg));
        }
        for (field, v) in [
            ("analysis.straight_kappa_per_mm", a.straight_kappa_per_mm),
            ("analysis.straight_direction_tol_deg", a.straight_direction_tol_deg),
            ("analysis.crawl_min_length_mm", a.crawl_min_length_mm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(field, format!("must be a finite number ≥ 0 (got {v})"));
            }
        }
        if !(a.no_anchor_max_fraction.is_finite() && (0.0..=1.0).contains(&a.no_anchor_max_fraction)) {
            return err("analysis.no_anchor_max_fraction", format!("must lie in [0, 1] (got {})", a.no_anchor_max_fraction));
        }
        Ok(())
    }
}
