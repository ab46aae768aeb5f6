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
    /// ```
    /// use nalgebra::Vector2;
    /// use origami_crawl::model::analysis::PathGeometry;
    /// // East, a pause, then north-east: one turn of 45°, none at the pause.
    /// let p = [Vector2::new(0.0, 0.0), Vector2::new(1.0, 0.0), Vector2::new(1.0, 0.0), Vector2::new(2.0, 1.0)];
    /// let g = PathGeometry::of(p.into_iter());
    /// assert_eq!(g.len.len(), 3);
    /// assert_eq!(g.turn[1], 0.0);
    /// assert!((g.net_turn() - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    /// assert!((g.length() - (1.0 + 2f64.sqrt())).abs() < 1e-15);
    /// ```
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A COM path of `points`, β rising from 120° by 0.5° a point, as the slow unfold has it.
    fn report_of(points: &[Vector2<f64>]) -> Report {
        let path: Vec<(f64, Vector2<f64>)> = points.iter().enumerate().map(|(i, p)| ((120.0 + 0.5 * i as f64).to_radians(), *p)).collect();
        let mut report = Report {
            valid: true,
            failure: None,
            failure_beta: None,
            n_change: 0,
            modes: Vec::new(),
            class: None,
            l_mm: 0.0,
            kappa_t_deg: 0.0,
            net_tangent_change_deg: 0.0,
            l_min_mm: 0.0,
            l_t_mm: 0.0,
            alpha_deg: 0.0,
            crawls: false,
            contact_changes: Vec::new(),
        };
        describe_path(&path, &ModelOptions::default(), &mut report);
        report
    }

    fn line(from: Vector2<f64>, heading_deg: f64, step: f64, n: usize) -> Vec<Vector2<f64>> {
        let (s, c) = heading_deg.to_radians().sin_cos();
        (0..n).map(|k| from + Vector2::new(c, s) * (step * k as f64)).collect()
    }

    /// `n` points on a circle of `radius` through `from` heading `heading_deg`, turning left
    /// (CCW) for `sweep_deg` > 0 and right for < 0.
    fn arc(from: Vector2<f64>, heading_deg: f64, radius: f64, sweep_deg: f64, n: usize) -> Vec<Vector2<f64>> {
        let h = heading_deg.to_radians();
        let side = sweep_deg.signum();
        let centre = from + Vector2::new(-h.sin(), h.cos()) * (side * radius);
        (0..n)
            .map(|k| {
                let a = h - side * PI / 2.0 + sweep_deg.to_radians() * k as f64 / (n - 1) as f64;
                centre + Vector2::new(a.cos(), a.sin()) * radius
            })
            .collect()
    }

    #[test]
    fn a_straight_line_is_one_straight_mode() {
        let r = report_of(&line(Vector2::new(5.0, -3.0), 30.0, 0.4, 61));
        assert_eq!(r.modes.len(), 1, "{:?}", r.modes);
        let m = &r.modes[0];
        assert_eq!(m.kind, ModeKind::Straight);
        assert!((m.length_mm - 24.0).abs() < 1e-9 && (r.l_mm - 24.0).abs() < 1e-9);
        assert!((m.direction_deg - 30.0).abs() < 1e-9, "{}", m.direction_deg);
        assert!((m.beta_min - 120.0).abs() < 1e-9 && (m.beta_max - 150.0).abs() < 1e-9);
        assert!(r.kappa_t_deg.abs() < 1e-9 && r.alpha_deg.abs() < 1e-9);
        assert_eq!(r.class, Some(Class::StraightOnly));
        assert!(r.crawls);
    }

    #[test]
    fn a_circular_arc_is_one_left_mode() {
        // Radius 20 mm: κ = 0.05 per mm, ten times the straight threshold. 90° in 41 points.
        let points = arc(Vector2::zeros(), 0.0, 20.0, 90.0, 41);
        let r = report_of(&points);
        assert_eq!(r.modes.len(), 1, "{:?}", r.modes);
        let m = &r.modes[0];
        assert_eq!(m.kind, ModeKind::Left);
        // The chords' length, a hair under the arc's 10π; their tangent turns 90° less one
        // chord's 2.25°, and the chord of the whole arc points at 45°.
        let chords = 40.0 * 2.0 * 20.0 * (90f64.to_radians() / 80.0).sin();
        assert!((m.length_mm - chords).abs() < 1e-9, "{} vs {chords}", m.length_mm);
        assert!((m.tangent_change_deg - 87.75).abs() < 1e-9, "{}", m.tangent_change_deg);
        assert!((m.direction_deg - 45.0).abs() < 1e-9, "{}", m.direction_deg);
        assert!((r.net_tangent_change_deg - 87.75).abs() < 1e-9 && (r.kappa_t_deg - 87.75).abs() < 1e-9);
        assert!((r.l_t_mm - chords).abs() < 1e-9);
        assert_eq!(r.class, Some(Class::TurnOnly));
    }

    #[test]
    fn a_line_then_a_right_arc_is_a_straight_then_a_right_mode() {
        // 20 mm north-east, then 60° to the right on a 15 mm radius (κ = 0.067 per mm).
        let mut points = line(Vector2::new(1.0, 2.0), 45.0, 0.5, 41);
        let end = *points.last().unwrap();
        points.extend(arc(end, 45.0, 15.0, -60.0, 31).into_iter().skip(1));
        let r = report_of(&points);
        let kinds: Vec<ModeKind> = r.modes.iter().map(|m| m.kind).collect();
        assert_eq!(kinds, vec![ModeKind::Straight, ModeKind::Right], "{:?}", r.modes);
        let (s, t) = (&r.modes[0], &r.modes[1]);
        // The boundary falls within one step of the junction (β 140°, 20 mm along).
        let arc_chords = 30.0 * 2.0 * 15.0 * (60f64.to_radians() / 60.0).sin();
        assert!((s.length_mm - 20.0).abs() <= 0.5 + 1e-9, "{}", s.length_mm);
        assert!((t.length_mm - arc_chords).abs() <= 0.6, "{} vs {arc_chords}", t.length_mm);
        assert!((s.length_mm + t.length_mm - 20.0 - arc_chords).abs() < 1e-9);
        assert!((s.beta_max - 140.0).abs() <= 0.5 + 1e-9 && s.beta_max == t.beta_min);
        assert!((s.direction_deg - 45.0).abs() < 1e-9, "{}", s.direction_deg);
        // The arc's chord heads 30° right of the line: 15°.
        assert!((t.direction_deg - 15.0).abs() < 2.0, "{}", t.direction_deg);
        assert!(t.tangent_change_deg < -55.0 && t.tangent_change_deg > -60.0, "{}", t.tangent_change_deg);
        assert!((r.l_t_mm - t.length_mm).abs() < 1e-12 && (r.l_min_mm - t.length_mm.min(s.length_mm)).abs() < 1e-12);
        assert_eq!(r.class, Some(Class::StraightAndTurn));
    }

    #[test]
    fn straight_runs_either_side_of_a_bend_are_alpha_apart() {
        // East, then a single sharp bend, then north-east: the bend is one right-or-left
        // step, so the path has a turning mode; with its two straight runs 45° apart, α = 45°.
        let mut points = line(Vector2::zeros(), 0.0, 0.5, 21);
        let end = *points.last().unwrap();
        points.extend(line(end, 45.0, 0.5, 21).into_iter().skip(1));
        let r = report_of(&points);
        assert!((r.alpha_deg - 45.0).abs() < 1e-9, "{:?}", r.modes);
        assert!(r.modes.iter().filter(|m| m.kind == ModeKind::Straight).count() == 2);
        assert_eq!(r.class, Some(Class::StraightAndTurn));
    }

    #[test]
    fn path_geometry_gives_repeated_points_the_direction_around_them() {
        let (a, b, c) = (Vector2::new(0.0, 0.0), Vector2::new(3.0, 4.0), Vector2::new(3.0, 10.0));
        let g = PathGeometry::of([a, a, a, b, b, c, c].into_iter());
        assert_eq!(g.len, vec![0.0, 0.0, 5.0, 0.0, 6.0, 0.0]);
        // The pauses before the first move take its direction; later ones the last move's.
        let first = 4f64.atan2(3.0);
        assert_eq!(&g.tangent[..4], &[first; 4]);
        assert_eq!(g.tangent[4], PI / 2.0);
        assert_eq!(g.tangent[5], PI / 2.0);
        // One turn, where the direction changes, and none at a pause.
        let turns: Vec<usize> = (0..g.turn.len()).filter(|&i| g.turn[i] != 0.0).collect();
        assert_eq!(turns, vec![4]);
        assert!((g.net_turn() - (PI / 2.0 - first)).abs() < 1e-15);
        assert_eq!(g.length(), 11.0);
        // A path that never moves, one point, none: no direction to invent, nothing NaN.
        let still = PathGeometry::of([b; 5].into_iter());
        assert!(still.tangent.iter().chain(&still.turn).all(|x| *x == 0.0) && still.length() == 0.0);
        assert_eq!(PathGeometry::of(std::iter::once(a)), PathGeometry::default());
        assert_eq!(PathGeometry::of(std::iter::empty()).net_turn(), 0.0);
        // And a path that does not move has no modes to speak of: not crawling, no class.
        let r = report_of(&[b; 10]);
        assert!(!r.crawls && r.class.is_none() && r.l_mm == 0.0, "{r:?}");
    }
}
