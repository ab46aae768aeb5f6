//! Every choice the model leaves open (docs/model.md §9), in one place, with its documented default.

use super::friction::{AnchorRule, FrictionLaw};
use crate::api_names::api_names;
use crate::error::{FieldError, in_range, num};
use serde::{Deserialize, Serialize};

/// Bumped whenever a default or a rule changes what the model predicts; stored beside results.
/// 1.2.0: the specification's options are the defaults again (cross-validation), contact changes
/// split modes (the specification's §7 as it then read), solver fixes turn the paper grid's
/// numerical failures into answers, and cannot-stand records its cause.
/// 1.3.0: anchors and contact changes as the paper counts them: a resting edge is one contact,
/// the contact with the largest static friction sticks, N_change is counted on the unfold, a
/// sheet may rest on its vertex, and κ_T keeps the tangent's change across a contact change.
/// 1.4.0: steps that converge: a slow step's friction is the mean of its two ends', and a facet
/// change inside a step is located and the step taken in parts ([`StepRule::Midpoint`]).
/// `examples/options/model-1.2.json` restores 1.2.0's defaults, `model-1.3.json` 1.3.0's. The
/// history: docs/model.md §11.
pub const MODEL_VERSION: &str = "1.4.0";

/// Standard gravity, mN per gram.
pub const G_MN_PER_G: f64 = 9.806_65;

/// How the heading and position change during the fast fold (inflation, docs/model.md §5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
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
    /// COM ground position fixed (the paper neglects its displacement), heading the one that
    /// dissipates least while every contact slips: friction alone sets the turn, as when the
    /// fold is fast against the sheet's inertia but inertia does not hold the heading.
    /// Frame-independent.
    LeastFriction,
}

api_names!(InflationRule(self) { Inertial => "inertial", FixedHeading => "fixed_heading", QuasiStatic => "quasi_static", LeastFriction => "least_friction" });

/// How a finite β step stands for the continuous motion (docs/model.md §6). Both rules tend to
/// the same motion as the step shrinks; they differ in how fast.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum StepRule {
    /// A slow step's friction μN at each contact is the mean of the step's two ends' (the
    /// midpoint rule), and a change of the resting facet inside a step is located by bisection
    /// on β to [`crate::model::crawl::EVENT_TOL`], the step taken in parts (model 1.4): 0.023 mm
    /// from the finest step's path at 0.5° over a 400 mm path.
    #[default]
    Midpoint,
    /// Friction at the step's end, and a step holding a facet change moves as the change does
    /// (model 1.3): an error of the order of the step, 1.9 mm at 0.5° on the same path.
    End,
}

api_names!(StepRule(self) { Midpoint => "midpoint", End => "end" });

/// When a resting edge that sticks holds as a line ([`ModelOptions::edge_contacts`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum EdgeHold {
    /// When the slipping contacts' friction force is at most the edge's Σ μN; the edge carries
    /// whatever moment keeps its heading (models 1.3 and 1.4).
    #[default]
    Force,
    /// When Coulomb's law holds at each end: each end's tangential force at most its own μN, the
    /// two together balancing the force and the moment of the contacts that slip. An edge that
    /// cannot hold so (an end carrying too little weight to keep the heading) is two point
    /// contacts for the rest of the step, as with `edge_contacts` off.
    Ends,
}

api_names!(EdgeHold(self) { Force => "force", Ends => "ends" });

/// Whether an option holds its default, so that serialising leaves it out and options written
/// before it keep their spelling.
fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

/// What N_change counts, the number whose excess (over [`crate::model::analysis::MAX_CLASSIFIED_CHANGES`])
/// leaves a crawler unclassified. The paper's sentence on it is not public; each value is one
/// reading of "a shift in contact points" that its text allows (docs/model.md §13 gives the
/// sentence each rests on, and the paper grid's classes under each).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum NChangeRule {
    /// Steps of the slow unfold whose resting contact set differs from the step before's
    /// (model 1.3): the path the paper classifies.
    #[default]
    SetOnUnfold,
    /// The same over the whole cycle, the fast fold included (model 1.2), so that a change made
    /// on the fold and undone on the unfold counts twice. `n_change_on_deflation: false` says
    /// the same.
    SetOverCycle,
    /// On the unfold, every contact point that joins or leaves the set counts one: a swap of one
    /// point for another is two.
    EachContactOnUnfold,
    /// Contact-set changes on the unfold plus changes of the anchor (the contact that sticks).
    SetAndAnchorOnUnfold,
    /// Contact-set changes on the unfold plus the resting sets the sheet passes through inside
    /// a step (tipping over an edge, or a second change located in the same step).
    TippingOnUnfold,
}

api_names!(NChangeRule(self) {
    SetOnUnfold => "set_on_unfold",
    SetOverCycle => "set_over_cycle",
    EachContactOnUnfold => "each_contact_on_unfold",
    SetAndAnchorOnUnfold => "set_and_anchor_on_unfold",
    TippingOnUnfold => "tipping_on_unfold",
});

/// The default shortest mode, mm. Why 1 mm: the public designs' classes are the same for any
/// value from 0 to 5 mm (I left and right, II straight only, III three modes), and their
/// shortest real mode is Design III's straight run, 7.9 mm; a run under 1 mm spans a few
/// 0.5° steps (Design II moves 0.39 mm a step), the wobble a contact change leaves rather
/// than a way of crawling. The paper grid's class split with it and with 0 is in the README ("Sweep").
pub const MIN_MODE_MM: f64 = 1.0;

/// The §7 analysis's choices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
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
    /// Runs of one label shorter than this (mm) are absorbed into their neighbours.
    pub min_mode_mm: f64,
    /// The older spelling of [`NChangeRule::SetOverCycle`]: false counts contact-set changes
    /// over the whole cycle (model 1.2). Kept so that stored options read, and key their sweeps,
    /// as before; false with any other `n_change_rule` than the default is refused.
    pub n_change_on_deflation: bool,
    /// What N_change counts ([`NChangeRule`]). Left out of the JSON at its default, so that
    /// options written before it keep their spelling.
    #[serde(skip_serializing_if = "is_default")]
    pub n_change_rule: NChangeRule,
    /// κ_T keeps the tangent's change across a contact change: the direction after the jump
    /// against the direction before it, the jump's own chord left out (model 1.3). False: both
    /// turns beside a jump are dropped, and the change across it with them (1.2).
    pub kappa_t_across_changes: bool,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions {
            beta_min_deg: 120.0,
            straight_kappa_per_mm: 5e-3,
            straight_direction_tol_deg: 5.0,
            no_anchor_max_fraction: 0.5,
            crawl_min_length_mm: 1.0,
            min_mode_mm: MIN_MODE_MM,
            n_change_on_deflation: true,
            n_change_rule: NChangeRule::SetOnUnfold,
            kappa_t_across_changes: true,
        }
    }
}

impl AnalysisOptions {
    /// The rule N_change is counted by, either spelling read.
    pub fn n_change_rule(&self) -> NChangeRule {
        if self.n_change_on_deflation { self.n_change_rule } else { NChangeRule::SetOverCycle }
    }
}

/// All model choices. Unknown fields are rejected; missing ones take the defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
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
    /// The pouch's calibration error, degrees: a schedule asking for β reaches β + this
    /// (never past flat, 180°). It moves every window a schedule runs (simulate, inverse
    /// design, re-planning), not the §7 analysis's cycle. `replan` fits it from observed poses.
    pub beta_offset_deg: f64,
    /// A panel edge resting on the table is one contact: μ(ψ)(N_a + N_b) of static friction,
    /// and when it sticks it holds position and heading (the paper's "one edge and one corner
    /// in contact", the edge the anchor). False: its two end points are separate contacts, and
    /// one of them can stick alone while the sheet pivots about it (model 1.2).
    pub edge_contacts: bool,
    /// When a resting edge that sticks holds as a line ([`EdgeHold`]). Left out of the JSON at
    /// its default, so that options written before it keep their spelling.
    #[serde(skip_serializing_if = "is_default")]
    pub edge_hold: EdgeHold,
    /// "Cannot stand" when the resting facet contains the vertex V (model 1.2 added this, docs/model.md §3; no
    /// sentence of the paper does). Off by default (model 1.3): a sheet that rests on V rests
    /// there.
    pub vertex_down_fails: bool,
    /// How a finite β step stands for the continuous motion (docs/model.md §6).
    pub step_rule: StepRule,
    pub analysis: AnalysisOptions,
}

/// The defaults (docs/model.md §9) are the original specification's as model 1.3.0 reads the
/// paper (see [`MODEL_VERSION`]; the specification's own 1.2 readings are
/// [`ModelOptions::model_1_2`]). Model 1.1.0 adopted options fitted to the paper's public
/// figures, which put the pouch mass at its bound and predicted designs kept out of the fit worse
/// than the specification's options. Now a candidate is adopted only if it predicts each public
/// design, fitted to the others, better than the defaults do, with no fitted parameter at a bound
/// (`calibrate`'s cross-validation; README, "Calibration").
impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions::specification()
    }
}

impl ModelOptions {
    /// The model's defaults: constant μ = 0.4, no pouch mass, edges as contacts, the
    /// largest static friction sticks.
    pub fn specification() -> Self {
        ModelOptions {
            friction: FrictionLaw::default(),
            anchor_rule: AnchorRule::default(),
            inflation: InflationRule::default(),
            step_deg: 0.5,
            areal_density_g_per_mm2: 3e-4,
            pouch_mass_g: 0.0,
            pouch_position: 0.5,
            beta_offset_deg: 0.0,
            edge_contacts: true,
            edge_hold: EdgeHold::Force,
            vertex_down_fails: false,
            step_rule: StepRule::default(),
            analysis: AnalysisOptions::default(),
        }
    }

    /// Model 1.2.0's defaults, the specification read literally (docs/model.md §11): end points as
    /// contacts, minimum dissipation, N_change over the cycle, the vertex down cannot stand, κ_T
    /// without the change across a jump, friction at a step's end. `examples/options/model-1.2.json`
    /// holds the same.
    pub fn model_1_2() -> Self {
        ModelOptions {
            anchor_rule: AnchorRule::MinDissipation,
            edge_contacts: false,
            vertex_down_fails: true,
            step_rule: StepRule::End,
            analysis: AnalysisOptions {
                n_change_on_deflation: false,
                kappa_t_across_changes: false,
                ..AnalysisOptions::default()
            },
            ..ModelOptions::specification()
        }
    }
}

/// The paper's pouch folds crease C from flat down to 120° and no further ("limited the folding
/// range from 180° to 120°"): the range every contact and friction rule here was checked in. A
/// job's `beta_range` must lie in it.
pub const POUCH_BETA_RANGE_DEG: (f64, f64) = (120.0, 180.0);

/// The largest pouch calibration error [`ModelOptions::beta_offset_deg`] may state, degrees.
pub const MAX_BETA_OFFSET_DEG: f64 = 10.0;

/// The β step's range, degrees. Below a hundredth of a degree a single cycle takes tens of
/// thousands of steps and changes nothing a user could see.
pub const STEP_DEG_RANGE: (f64, f64) = (0.01, 10.0);

impl ModelOptions {
    /// Checks every option against its documented range; the path names the field.
    ///
    /// ```
    /// use origami_crawl::ModelOptions;
    /// let o = ModelOptions { step_deg: 1e-9, ..ModelOptions::default() };
    /// assert_eq!(o.validate().unwrap_err().path, "step_deg");
    /// ```
    pub fn validate(&self) -> Result<(), FieldError> {
        self.friction.validate().map_err(|e| e.within("friction"))?;
        in_range("step_deg", self.step_deg, STEP_DEG_RANGE.0, STEP_DEG_RANGE.1, "°")?;
        if !(self.areal_density_g_per_mm2 > 0.0 && self.areal_density_g_per_mm2 <= 1.0) {
            return Err(FieldError::new(
                "areal_density_g_per_mm2",
                format!("must lie in (0, 1] g/mm² (got {})", num(self.areal_density_g_per_mm2)),
            ));
        }
        in_range("pouch_mass_g", self.pouch_mass_g, 0.0, 10_000.0, " g")?;
        in_range("pouch_position", self.pouch_position, 0.0, 1.0, "")?;
        in_range("beta_offset_deg", self.beta_offset_deg, -MAX_BETA_OFFSET_DEG, MAX_BETA_OFFSET_DEG, "°")?;
        let a = &self.analysis;
        if !(a.beta_min_deg > 0.0 && a.beta_min_deg < 180.0) {
            return Err(FieldError::new(
                "analysis.beta_min_deg",
                format!("must lie in (0, 180) degrees (got {})", num(a.beta_min_deg)),
            ));
        }
        in_range("analysis.straight_kappa_per_mm", a.straight_kappa_per_mm, 0.0, 1e3, " 1/mm")?;
        in_range("analysis.straight_direction_tol_deg", a.straight_direction_tol_deg, 0.0, 180.0, "°")?;
        in_range("analysis.crawl_min_length_mm", a.crawl_min_length_mm, 0.0, 1e6, " mm")?;
        in_range("analysis.min_mode_mm", a.min_mode_mm, 0.0, 1e6, " mm")?;
        in_range("analysis.no_anchor_max_fraction", a.no_anchor_max_fraction, 0.0, 1.0, "")?;
        if !a.n_change_on_deflation && !matches!(a.n_change_rule, NChangeRule::SetOnUnfold | NChangeRule::SetOverCycle)
        {
            return Err(FieldError::new(
                "analysis.n_change_on_deflation",
                format!(
                    "false is n_change_rule \"set_over_cycle\", which contradicts \"{}\"; give n_change_rule alone",
                    a.n_change_rule.name()
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_model_mds() {
        ModelOptions::default().validate().unwrap();
        let d = ModelOptions::default();
        assert_eq!(d, ModelOptions::specification());
        assert_eq!((d.friction, d.pouch_mass_g, d.step_deg), (FrictionLaw::Constant { mu: 0.4 }, 0.0, 0.5));
        assert_eq!((d.anchor_rule, d.edge_contacts, d.vertex_down_fails), (AnchorRule::MaxFriction, true, false));
    }

    #[test]
    fn the_model_1_2_options_file_is_model_1_2() {
        let file: ModelOptions = serde_json::from_str(include_str!("../../examples/options/model-1.2.json")).unwrap();
        assert_eq!(file, ModelOptions::model_1_2());
        file.validate().unwrap();
    }

    #[test]
    fn every_bad_option_names_its_path() {
        let ok = ModelOptions::default();
        let cases: Vec<(ModelOptions, &str)> = vec![
            (ModelOptions { friction: FrictionLaw::Constant { mu: f64::NAN }, ..ok.clone() }, "friction.mu"),
            (ModelOptions { friction: FrictionLaw::Sine { mu0: 0.4, mu90: 0.0 }, ..ok.clone() }, "friction.mu90"),
            (ModelOptions { friction: FrictionLaw::Table { points: vec![] }, ..ok.clone() }, "friction.points"),
            (
                ModelOptions { friction: FrictionLaw::Table { points: vec![[0.0, 0.4], [0.0, 0.3]] }, ..ok.clone() },
                "friction.points[1]",
            ),
            (ModelOptions { step_deg: 0.0, ..ok.clone() }, "step_deg"),
            (ModelOptions { step_deg: 11.0, ..ok.clone() }, "step_deg"),
            (ModelOptions { areal_density_g_per_mm2: f64::INFINITY, ..ok.clone() }, "areal_density_g_per_mm2"),
            (ModelOptions { pouch_mass_g: -1.0, ..ok.clone() }, "pouch_mass_g"),
            (ModelOptions { pouch_position: 1.5, ..ok.clone() }, "pouch_position"),
            (
                ModelOptions { analysis: AnalysisOptions { beta_min_deg: 180.0, ..ok.analysis.clone() }, ..ok.clone() },
                "analysis.beta_min_deg",
            ),
            (
                ModelOptions {
                    analysis: AnalysisOptions { no_anchor_max_fraction: 2.0, ..ok.analysis.clone() },
                    ..ok.clone()
                },
                "analysis.no_anchor_max_fraction",
            ),
        ];
        for (o, path) in cases {
            let e = o.validate().unwrap_err();
            assert_eq!(e.path, path, "{e}");
            assert!(!e.rule.starts_with(path), "the rule repeats the path: {e}");
        }
    }
}
