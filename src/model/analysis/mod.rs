//! The paper's analysis of one design (docs/model.md §7): one cycle 180° → β_min (inflation rule) →
//! 180° (slow), its failures, contact changes, and the crawling modes of the deflation path;
//! and the shape of a COM path ([`PathGeometry`]), which schedules use too.

mod geometry;
mod modes;
mod window;

pub use geometry::PathGeometry;
pub use modes::{Class, MAX_CLASSIFIED_CHANGES, Mode, ModeKind};
use modes::{PathPoint, describe_path};
pub use window::WindowCycle;

use super::contact::StandError;
use super::crawl::{Anchor, Crawler, Failure, Phase, Step, beta_deg, ramp, ramp_len};
use super::design::Design;
use super::options::{ModelOptions, NChangeRule};
use super::sheet::FlatSheet;
use crate::error::FieldError;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The §7 figures of one design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Report {
    pub valid: bool,
    pub failure: Option<Failure>,
    /// Why the sheet could not stand, when that is the failure.
    pub failure_cause: Option<StandError>,
    /// β (degrees) where the failure showed.
    pub failure_beta: Option<f64>,
    /// N_change, as `analysis.n_change_rule` counts it: by default the contact-set changes of
    /// the slow unfold (the path classified), the entries of `contact_changes`.
    pub n_change: usize,
    /// Changes of the anchor (the contact that sticks) on the slow unfold, steps without one
    /// skipped: 0 is the paper's "without altering their anchor point".
    pub n_anchor_change: usize,
    pub modes: Vec<Mode>,
    /// Present when the design crawls.
    pub class: Option<Class>,
    #[serde(rename = "L_mm")]
    pub l_mm: f64,
    /// Total tangent change Σ|Δθ| along the deflation path, degrees: the turns between
    /// consecutive steps and, across a contact change, the change from the direction before
    /// the jump to the one after (the jump's own chord is no tangent).
    #[serde(rename = "kappa_T_deg")]
    pub kappa_t_deg: f64,
    /// Net (signed) tangent change, degrees.
    pub net_tangent_change_deg: f64,
    /// Shortest mode, mm.
    #[serde(rename = "L_min_mm")]
    pub l_min_mm: f64,
    /// Length of the turning modes together, mm.
    #[serde(rename = "L_T_mm")]
    pub l_t_mm: f64,
    /// Largest difference between straight modes' directions, degrees.
    pub alpha_deg: f64,
    pub crawls: bool,
    /// β (degrees) of each step whose contact set differs from the step before's, on the span
    /// `n_change_rule` counts (the unfold, or the whole cycle).
    pub contact_changes: Vec<f64>,
}

impl Report {
    /// The failure (with the β where it struck, radians) and the contact changes; no modes yet.
    fn before_modes(
        failure: Option<(Failure, f64)>,
        contact_changes: Vec<f64>,
        n_change: usize,
        n_anchor_change: usize,
    ) -> Report {
        Report {
            valid: failure.is_none(),
            failure: failure.map(|f| f.0),
            failure_cause: failure.and_then(|f| f.0.cause()),
            failure_beta: failure.map(|f| beta_deg(f.1)),
            n_change,
            n_anchor_change,
            modes: Vec::new(),
            class: None,
            l_mm: 0.0,
            kappa_t_deg: 0.0,
            net_tangent_change_deg: 0.0,
            l_min_mm: 0.0,
            l_t_mm: 0.0,
            alpha_deg: 0.0,
            crawls: false,
            contact_changes,
        }
    }
}

/// A report with the steps it was made from: the per-step rigid motions and resting facets,
/// from which any β window's cycle can be composed without simulating again.
#[derive(Clone, Debug)]
pub struct Analysis {
    pub report: Report,
    /// The fast fold 180° → β_min, then the slow unfold back to 180°, step by step.
    pub steps: Vec<Step>,
    /// How many of `steps` are the fast fold.
    pub inflation_steps: usize,
}

/// Validates a design and the options, then analyses the design (docs/model.md §7).
///
/// ```
/// use origami_crawl::{Design, ModelOptions, analyze};
/// let d = Design { b: 90.0, h: 130.0, theta1: 110.0, theta2: 70.0, theta3: 70.0, theta_v: 90.0, x_v: 45.0, y_v: 50.0 };
/// let report = analyze(&d, &ModelOptions::default()).unwrap().report;
/// assert!(report.valid && report.crawls);
/// assert_eq!(report.class.unwrap().name(), "straight_only"); // Design II
/// ```
pub fn analyze(design: &Design, options: &ModelOptions) -> Result<Analysis, FieldError> {
    let sheet = FlatSheet::new(design).map_err(|e| FieldError::from(e).within("design"))?;
    analyze_sheet(&sheet, options)
}

/// [`analyze`] on a sheet already made (so from a valid design); checks the options.
pub fn analyze_sheet(sheet: &FlatSheet, options: &ModelOptions) -> Result<Analysis, FieldError> {
    options.validate().map_err(|e| e.within("options"))?;
    Ok(analyze_validated(sheet, options))
}

/// [`analyze_sheet`] for callers that validated the options once for many designs (the sweep).
pub(crate) fn analyze_validated(sheet: &FlatSheet, options: &ModelOptions) -> Analysis {
    let a = &options.analysis;
    let step = options.step_deg.to_radians();
    let low = a.beta_min_deg.to_radians();
    let mut crawler = Crawler::new(sheet, options);
    let mut steps = Vec::with_capacity(2 * ramp_len(PI, low, step) + 2);
    let mut failure = None;
    let mut inflation_steps = 0;
    'outer: for (phase, to) in [(Phase::Inflate, low), (Phase::Deflate, PI)] {
        for beta in ramp(crawler.beta(), to, step) {
            match crawler.step_rad(beta, phase) {
                Ok(s) => steps.push(s),
                Err(f) => {
                    failure = Some((f, beta));
                    break 'outer;
                }
            }
        }
        if phase == Phase::Inflate {
            inflation_steps = steps.len();
        }
    }
    let deflation = &steps[inflation_steps.min(steps.len())..];
    let slipping = deflation.iter().filter(|s| s.anchor == Anchor::Slipping).count();
    if failure.is_none() && slipping as f64 > a.no_anchor_max_fraction * deflation.len() as f64 {
        let first = deflation.iter().find(|s| s.anchor == Anchor::Slipping).map_or(PI, |s| s.beta);
        failure = Some((Failure::NoAnchor, first));
    }
    let rule = a.n_change_rule();
    // The unfold starts where the fast fold ended: a change on its first step counts.
    let counted = if rule == NChangeRule::SetOverCycle {
        &steps[..]
    } else {
        &steps[inflation_steps.saturating_sub(1).min(steps.len())..]
    };
    let pairs = counted.windows(2).filter(|w| w[0].beta < PI && w[1].beta < PI);
    let changed = pairs.clone().filter(|w| w[0].facet != w[1].facet);
    let contact_changes: Vec<f64> = changed.clone().map(|w| beta_deg(w[1].beta)).collect();
    let n_anchor_change = anchor_changes(deflation);
    let n_change = match rule {
        NChangeRule::SetOnUnfold | NChangeRule::SetOverCycle => contact_changes.len(),
        NChangeRule::EachContactOnUnfold => changed.map(|w| w[0].facet.differences(w[1].facet)).sum(),
        NChangeRule::SetAndAnchorOnUnfold => contact_changes.len() + n_anchor_change,
        NChangeRule::TippingOnUnfold => {
            contact_changes.len() + pairs.map(|w| usize::from(w[1].transient)).sum::<usize>()
        }
    };
    let mut report = Report::before_modes(failure, contact_changes, n_change, n_anchor_change);
    if failure.is_none() && inflation_steps > 0 {
        // The last step lays the sheet flat on all its points: a degenerate contact whose
        // tiny re-seating motion has no direction worth labelling.
        let bottom = &steps[inflation_steps - 1];
        let mut path = vec![PathPoint { beta: bottom.beta, com: bottom.com, transition: false }];
        let mut facet = bottom.facet;
        for s in deflation.iter().filter(|s| s.beta < PI) {
            path.push(PathPoint { beta: s.beta, com: s.com, transition: s.facet != facet });
            facet = s.facet;
        }
        describe_path(&path, options, &mut report);
    }
    Analysis { report, steps, inflation_steps }
}

/// How often the anchor changes along `steps`, steps without one skipped.
fn anchor_changes(steps: &[Step]) -> usize {
    let mut anchors = steps.iter().map(|s| s.anchor).filter(Anchor::anchored);
    let Some(mut last) = anchors.next() else { return 0 };
    let mut changes = 0;
    for a in anchors {
        if a != last {
            changes += 1;
            last = a;
        }
    }
    changes
}
