//! The paper's analysis of one design (MODEL.md §7): one cycle 180° → β_min (inflation rule) →
//! 180° (slow), its failures, contact changes, and the crawling modes of the deflation path;
//! and the shape of a COM path ([`PathGeometry`]), which schedules use too.

use super::crawl::{Anchor, Crawler, Failure, Phase, Pose, Step, beta_deg, ramp, ramp_len};
use super::design::Design;
use super::options::ModelOptions;
use super::sheet::FlatSheet;
use crate::error::FieldError;
use crate::math::wrap;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The shape of a COM path: per segment between consecutive points its length, tangent
/// angle, and the turn from the previous segment's tangent (0 for the first). A segment too
/// short to have a direction (1e-9 mm) takes its predecessor's (a leading run, the first
/// real one's).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PathGeometry {
    pub len: Vec<f64>,
    pub tangent: Vec<f64>,
    pub turn: Vec<f64>,
}

impl PathGeometry {
    pub fn of(points: impl Iterator<Item = Vector2<f64>>) -> PathGeometry {
        let points: Vec<Vector2<f64>> = points.collect();
        let n = points.len().saturating_sub(1);
        let (mut len, mut tangent) = (vec![0.0; n], vec![f64::NAN; n]);
        for i in 0..n {
            let d = points[i + 1] - points[i];
            len[i] = d.norm();
            tangent[i] = if len[i] > 1e-9 { d.y.atan2(d.x) } else if i > 0 { tangent[i - 1] } else { f64::NAN };
        }
        let first = tangent.iter().copied().find(|t| t.is_finite()).unwrap_or(0.0);
        for t in tangent.iter_mut().take_while(|t| t.is_nan()) {
            *t = first;
        }
        let turn = (0..n).map(|i| if i == 0 { 0.0 } else { wrap(tangent[i] - tangent[i - 1]) }).collect();
        PathGeometry { len, tangent, turn }
    }

    /// Net change of the tangent direction along the path, radians (CCW positive).
    pub fn net_turn(&self) -> f64 {
        self.turn.iter().fold(0.0, |acc, t| acc + t)
    }

    pub fn length(&self) -> f64 {
        self.len.iter().fold(0.0, |acc, l| acc + l)
    }
}


/// A piece of the deflation path: straight, or turning left (CCW) or right.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ModeKind {
    Straight,
    Left,
    Right,
}

impl ModeKind {
    pub const ALL: [ModeKind; 3] = [ModeKind::Straight, ModeKind::Left, ModeKind::Right];
    pub fn name(&self) -> &'static str {
        match self {
            ModeKind::Straight => "straight",
            ModeKind::Left => "left",
            ModeKind::Right => "right",
        }
    }
    /// The kind by its API name (`straight`, `left`, `right`).
    pub fn from_name(name: &str) -> Option<ModeKind> {
        ModeKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// A maximal β-run of one label on the deflation path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Mode {
    pub kind: ModeKind,
    pub beta_min: f64,
    pub beta_max: f64,
    /// Arc length of the run, mm (L^m).
    pub length_mm: f64,
    /// Direction of the run's chord, degrees CCW from the sheet's initial x axis (α^m).
    pub direction_deg: f64,
    /// Net tangent change over the run, degrees.
    pub tangent_change_deg: f64,
}

/// The class of a crawling design, by the modes it has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    StraightOnly,
    TurnOnly,
    StraightAndTurn,
    LeftAndRight,
    TwoStraightDirections,
    ThreeModes,
}

impl Class {
    pub const ALL: [Class; 6] = [
        Class::StraightOnly,
        Class::TurnOnly,
        Class::StraightAndTurn,
        Class::LeftAndRight,
        Class::TwoStraightDirections,
        Class::ThreeModes,
    ];
    pub fn name(&self) -> &'static str {
        match self {
            Class::StraightOnly => "straight_only",
            Class::TurnOnly => "turn_only",
            Class::StraightAndTurn => "straight_and_turn",
            Class::LeftAndRight => "left_and_right",
            Class::TwoStraightDirections => "two_straight_directions",
            Class::ThreeModes => "three_modes",
        }
    }
    /// The class by its API name (`straight_only`, …).
    pub fn from_name(name: &str) -> Option<Class> {
        Class::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// The §7 figures of one design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Report {
    pub valid: bool,
    pub failure: Option<Failure>,
    /// β (degrees) where the failure showed.
    pub failure_beta: Option<f64>,
    pub n_change: usize,
    pub modes: Vec<Mode>,
    /// Present when the design crawls.
    pub class: Option<Class>,
    #[serde(rename = "L_mm")]
    pub l_mm: f64,
    /// Total tangent change Σ|Δθ| along the deflation path, degrees.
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
    /// β (degrees) of each step whose contact set differs from the step before's.
    pub contact_changes: Vec<f64>,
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

/// One cycle of a β window composed from an analysis's steps (no new simulation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowCycle {
    /// The cycle's rigid motion in the ground frame at β_max: pose_after = pose_before ∘ motion.
    pub motion: Pose,
    /// COM displacement over the cycle, mm.
    pub step_mm: f64,
    /// Heading change over the cycle, radians (CCW positive).
    pub turn: f64,
    /// The facets at the window's ends agree between the fast fold and the slow unfold, so
    /// the composed cycle is the one a schedule on this window repeats. If false, hysteresis
    /// makes the window's own cycle differ (simulate it).
    pub consistent: bool,
}

impl Analysis {
    /// Composes the cycle of the window [β_min, β_max] (degrees, on the analysis's β grid,
    /// β_max < 180°) from the fast steps inside it and the slow steps inside it.
    pub fn window_cycle(&self, beta_min_deg: f64, beta_max_deg: f64) -> Option<WindowCycle> {
        let (lo, hi) = (beta_min_deg, beta_max_deg);
        if self.report.failure.is_some() || !(lo < hi) || hi >= 180.0 {
            return None;
        }
        let (fast, slow) = self.steps.split_at(self.inflation_steps);
        let at = |s: &Step| beta_deg(s.beta);
        let on_grid = |b: f64| fast.iter().any(|s| (at(s) - b).abs() < 1e-9);
        if !on_grid(lo) || !on_grid(hi) {
            return None;
        }
        // Fast steps ending in [lo, hi) start inside the window; slow steps ending in (lo, hi].
        let fast_in: Vec<&Step> = fast.iter().filter(|s| at(s) >= lo - 1e-9 && at(s) < hi - 1e-9).collect();
        let slow_in: Vec<&Step> = slow.iter().filter(|s| at(s) > lo + 1e-9 && at(s) <= hi + 1e-9).collect();
        let start = fast.iter().find(|s| (at(s) - hi).abs() < 1e-9)?;
        let (top, bottom) = (slow_in.last()?, fast_in.last()?);
        let slow_start = slow.iter().rev().find(|s| (at(s) - lo).abs() < 1e-9).map(|s| s.facet);
        let consistent = top.facet == start.facet && slow_start == Some(bottom.facet);
        let motion = fast_in.iter().chain(slow_in.iter()).fold(Pose::default(), |m, s| m.compose(&s.motion));
        // The COM in the ground frame at β_max, before and after.
        let q = start.pose.inverse().apply(start.com);
        let q_after = top.pose.inverse().apply(top.com);
        let step_mm = (motion.apply(q_after) - q).norm();
        Some(WindowCycle { motion, step_mm, turn: motion.phi, consistent })
    }
}

/// Validates a design and the options, then analyses the design (MODEL.md §7).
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
            match crawler.step(beta, phase) {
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
    let contact_changes: Vec<f64> = steps
        .windows(2)
        .filter(|w| w[0].beta < PI && w[1].beta < PI && w[0].facet != w[1].facet)
        .map(|w| beta_deg(w[1].beta))
        .collect();
    let mut report = Report {
        valid: failure.is_none(),
        failure: failure.map(|f| f.0),
        failure_beta: failure.map(|f| beta_deg(f.1)),
        n_change: contact_changes.len(),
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
    };
    if failure.is_none() && inflation_steps > 0 {
        // The last step lays the sheet flat on all its points: a degenerate contact whose
        // tiny re-seating motion has no direction worth labelling.
        let mut path = vec![(steps[inflation_steps - 1].beta, steps[inflation_steps - 1].com)];
        path.extend(deflation.iter().filter(|s| s.beta < PI).map(|s| (s.beta, s.com)));
        describe_path(&path, options, &mut report);
    }
    Analysis { report, steps, inflation_steps }
}

/// Curvature labels, modes and path metrics of the COM path (β, position) of the slow unfold.
pub(crate) fn describe_path(path: &[(f64, Vector2<f64>)], options: &ModelOptions, report: &mut Report) {
    let a = &options.analysis;
    let PathGeometry { len, tangent: _, turn } = PathGeometry::of(path.iter().map(|p| p.1));
    let n = len.len();
    let eps = 1e-9;
    // κ at segment i from the turn between i−1 and i over their mean length.
    let mut label = vec![ModeKind::Straight; n];
    for i in 1..n {
        let ds = 0.5 * (len[i] + len[i - 1]);
        let kappa = if ds > eps { turn[i].abs() / ds } else { 0.0 };
        label[i] = if kappa < a.straight_kappa_per_mm {
            ModeKind::Straight
        } else if turn[i] > 0.0 {
            ModeKind::Left
        } else {
            ModeKind::Right
        };
    }
    if n > 1 {
        label[0] = label[1];
    }
    report.l_mm = len.iter().fold(0.0, |acc, l| acc + l);
    report.kappa_t_deg = turn.iter().fold(0.0, |acc, t| acc + t.abs()).to_degrees();
    report.net_tangent_change_deg = turn.iter().fold(0.0, |acc, t| acc + t).to_degrees();
    report.crawls = report.l_mm >= a.crawl_min_length_mm;

    let mut modes = Vec::new();
    let mut start = 0;
    for i in 1..=n {
        if i == n || label[i] != label[start] {
            let chord = path[i].1 - path[start].1;
            let (b0, b1) = (beta_deg(path[start].0), beta_deg(path[i].0));
            modes.push(Mode {
                kind: label[start],
                beta_min: b0.min(b1),
                beta_max: b0.max(b1),
                length_mm: len[start..i].iter().fold(0.0, |acc, l| acc + l),
                direction_deg: chord.y.atan2(chord.x).to_degrees(),
                tangent_change_deg: turn[start + 1..i].iter().fold(0.0, |acc, t| acc + t).to_degrees(),
            });
            start = i;
        }
    }
    report.l_min_mm = modes.iter().map(|m| m.length_mm).fold(f64::INFINITY, f64::min);
    if !report.l_min_mm.is_finite() {
        report.l_min_mm = 0.0;
    }
    report.l_t_mm = modes.iter().filter(|m| m.kind != ModeKind::Straight).fold(0.0, |acc, m| acc + m.length_mm);
    let straight: Vec<f64> = modes.iter().filter(|m| m.kind == ModeKind::Straight).map(|m| m.direction_deg).collect();
    report.alpha_deg = straight
        .iter()
        .flat_map(|x| straight.iter().map(move |y| wrap((x - y).to_radians()).abs().to_degrees()))
        .fold(0.0, f64::max);
    if report.crawls {
        let has = |k: ModeKind| modes.iter().any(|m| m.kind == k);
        let (s, l, r) = (has(ModeKind::Straight), has(ModeKind::Left), has(ModeKind::Right));
        report.class = Some(if s && l && r {
            Class::ThreeModes
        } else if l && r {
            Class::LeftAndRight
        } else if s && (l || r) {
            Class::StraightAndTurn
        } else if s && report.alpha_deg > a.straight_direction_tol_deg {
            Class::TwoStraightDirections
        } else if s {
            Class::StraightOnly
        } else {
            Class::TurnOnly
        });
    }
    report.modes = modes;
}
