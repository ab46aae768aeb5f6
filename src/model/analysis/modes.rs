//! The crawling modes of the deflation path (docs/model.md §7): each step's curvature label,
//! the runs of one label, the path's metrics, and the class a design's modes give it.

use super::{PathGeometry, Report};
use crate::api_names::api_names;
use crate::math::wrap;
use crate::model::crawl::beta_deg;
use crate::model::options::ModelOptions;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// A piece of the deflation path: straight, or turning left (CCW) or right.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ModeKind {
    Straight,
    Left,
    Right,
}

api_names!(ModeKind(&self) { Straight => "straight", Left => "left", Right => "right" });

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

api_names!(Class(&self) {
    StraightOnly => "straight_only",
    TurnOnly => "turn_only",
    StraightAndTurn => "straight_and_turn",
    LeftAndRight => "left_and_right",
    TwoStraightDirections => "two_straight_directions",
    ThreeModes => "three_modes",
});

/// One point of the deflation COM path: its β (radians), place, and whether the step to it
/// changed the contact set (a transition point: the path jumps there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PathPoint {
    pub beta: f64,
    pub com: Vector2<f64>,
    pub transition: bool,
}

/// Curvature labels, modes and path metrics of the COM path of the slow unfold (docs/model.md §7).
/// Segment i runs from point i to point i + 1; it is a transition when point i + 1 is. A
/// transition has no label and belongs to no mode; the runs on either side are separate modes;
/// turns across one are not tangent changes (the path is discontinuous there). The report's
/// `n_change` decides whether the design gets a class.
pub(crate) fn describe_path(path: &[PathPoint], options: &ModelOptions, report: &mut Report) {
    let a = &options.analysis;
    let PathGeometry { len, tangent, turn } = PathGeometry::of(path.iter().map(|p| p.com));
    let n = len.len();
    let transition: Vec<bool> = (0..n).map(|i| path[i + 1].transition).collect();
    // The turn into segment i means something only when neither it nor segment i − 1 jumps.
    let smooth = |i: usize| i >= 1 && !transition[i] && !transition[i - 1];
    let kind = |i: usize| {
        let ds = 0.5 * (len[i] + len[i - 1]);
        let kappa = if ds > 1e-9 { turn[i].abs() / ds } else { 0.0 };
        if kappa < a.straight_kappa_per_mm {
            ModeKind::Straight
        } else if turn[i] > 0.0 {
            ModeKind::Left
        } else {
            ModeKind::Right
        }
    };
    // κ at segment i from the turn between i − 1 and i over their mean length; the first
    // segment after a jump takes the next one's label.
    let mut label: Vec<Option<ModeKind>> =
        (0..n).map(|i| (!transition[i]).then(|| if smooth(i) { kind(i) } else { ModeKind::Straight })).collect();
    for i in (0..n).rev() {
        if label[i].is_some() && !smooth(i) && i + 1 < n && smooth(i + 1) {
            label[i] = label[i + 1];
        }
    }
    report.l_mm = len.iter().fold(0.0, |acc, l| acc + l);
    // The tangent's changes: between smooth neighbours, and (by the option) across each jump,
    // from the last direction before it to the first after.
    let mut changes: Vec<f64> = Vec::with_capacity(n);
    let mut before: Option<f64> = None;
    for i in 0..n {
        if transition[i] {
            continue;
        }
        if smooth(i) {
            changes.push(turn[i]);
        } else if let (true, Some(t)) = (a.kappa_t_across_changes, before) {
            changes.push(wrap(tangent[i] - t));
        }
        before = Some(tangent[i]);
    }
    report.kappa_t_deg = changes.iter().fold(0.0, |acc, t| acc + t.abs()).to_degrees();
    report.net_tangent_change_deg = changes.iter().fold(0.0, |acc, t| acc + t).to_degrees();
    report.crawls = report.l_mm >= a.crawl_min_length_mm;

    let runs = absorb_short_runs(runs_of(&label), &len, a.min_mode_mm);
    let modes: Vec<Mode> = runs
        .iter()
        .map(|r| {
            let chord = path[r.end].com - path[r.start].com;
            let (b0, b1) = (beta_deg(path[r.start].beta), beta_deg(path[r.end].beta));
            Mode {
                kind: r.kind,
                beta_min: b0.min(b1),
                beta_max: b0.max(b1),
                length_mm: len[r.start..r.end].iter().fold(0.0, |acc, l| acc + l),
                direction_deg: chord.y.atan2(chord.x).to_degrees(),
                tangent_change_deg: (r.start + 1..r.end)
                    .filter(|&i| smooth(i))
                    .fold(0.0, |acc, i| acc + turn[i])
                    .to_degrees(),
            }
        })
        .collect();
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
    // Designs that change contact more than twice keep their modes but get no class: the
    // paper leaves them out as inefficient crawlers.
    if report.crawls && report.n_change <= MAX_CLASSIFIED_CHANGES && !modes.is_empty() {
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

/// The most contact changes a classified design may have (docs/model.md §7).
pub const MAX_CLASSIFIED_CHANGES: usize = 2;

/// A run of segments `start..end` of one label, inside one stretch between transitions.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Run {
    kind: ModeKind,
    start: usize,
    end: usize,
    /// Which stretch between transitions it lies in.
    block: usize,
}

/// Maximal runs of one label; a transition (no label) ends a run and a stretch.
fn runs_of(label: &[Option<ModeKind>]) -> Vec<Run> {
    let mut runs: Vec<Run> = Vec::new();
    let mut block = 0;
    for (i, l) in label.iter().enumerate() {
        match l {
            None => block += 1,
            Some(k) => match runs.last_mut() {
                Some(r) if r.end == i && r.kind == *k && r.block == block => r.end = i + 1,
                _ => runs.push(Run { kind: *k, start: i, end: i + 1, block }),
            },
        }
    }
    runs
}

/// Runs shorter than `min_mm` are absorbed into their neighbours in the same stretch (the
/// shortest first, into its longer neighbour); a stretch shorter than that has no mode.
fn absorb_short_runs(mut runs: Vec<Run>, len: &[f64], min_mm: f64) -> Vec<Run> {
    let length = |r: &Run| len[r.start..r.end].iter().sum::<f64>();
    loop {
        let short = runs
            .iter()
            .enumerate()
            .filter(|(_, r)| length(r) < min_mm)
            .min_by(|a, b| length(a.1).total_cmp(&length(b.1)).then(a.0.cmp(&b.0)))
            .map(|(i, _)| i);
        let Some(i) = short else { break };
        let block = runs[i].block;
        let prev = (i > 0 && runs[i - 1].block == block).then(|| i - 1);
        let next = (i + 1 < runs.len() && runs[i + 1].block == block).then_some(i + 1);
        let into = match (prev, next) {
            (Some(p), Some(q)) => {
                if length(&runs[q]) > length(&runs[p]) {
                    q
                } else {
                    p
                }
            }
            (Some(p), None) => p,
            (None, Some(q)) => q,
            (None, None) => {
                runs.remove(i);
                continue;
            }
        };
        let (lo, hi) = (i.min(into), i.max(into));
        let kind = runs[into].kind;
        runs[lo] = Run { kind, start: runs[lo].start, end: runs[hi].end, block };
        runs.remove(hi);
        // Its neighbours may now share the label: one run.
        let mut merged: Vec<Run> = Vec::with_capacity(runs.len());
        for r in runs {
            match merged.last_mut() {
                Some(m) if m.block == r.block && m.kind == r.kind && m.end == r.start => m.end = r.end,
                _ => merged.push(r),
            }
        }
        runs = merged;
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::options::AnalysisOptions;
    use std::f64::consts::PI;

    /// A COM path of `points`, β rising from 120° by 0.5° a point, as the slow unfold has it.
    fn report_of(points: &[Vector2<f64>]) -> Report {
        report_with_changes(points, &[], 0)
    }

    /// The same, with contact changes at the points `changes` (the step to each is a
    /// transition) and `n_change` changes over the whole cycle.
    fn report_with_changes(points: &[Vector2<f64>], changes: &[usize], n_change: usize) -> Report {
        report_with(points, changes, n_change, &ModelOptions::default())
    }

    fn report_with(points: &[Vector2<f64>], changes: &[usize], n_change: usize, options: &ModelOptions) -> Report {
        let path: Vec<PathPoint> = points
            .iter()
            .enumerate()
            .map(|(i, p)| PathPoint {
                beta: (120.0 + 0.5 * i as f64).to_radians(),
                com: *p,
                transition: changes.contains(&i),
            })
            .collect();
        let mut report = Report::before_modes(None, Vec::new(), n_change, 0);
        describe_path(&path, options, &mut report);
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
        // step. With no shortest mode it is a turning mode of its own between two straight
        // runs 45° apart, α = 45°.
        let mut points = line(Vector2::zeros(), 0.0, 0.5, 21);
        let end = *points.last().unwrap();
        points.extend(line(end, 45.0, 0.5, 21).into_iter().skip(1));
        let every_run = ModelOptions {
            analysis: AnalysisOptions { min_mode_mm: 0.0, ..AnalysisOptions::default() },
            ..ModelOptions::default()
        };
        let r = report_with(&points, &[], 0, &every_run);
        assert!((r.alpha_deg - 45.0).abs() < 1e-9, "{:?}", r.modes);
        assert!(r.modes.iter().filter(|m| m.kind == ModeKind::Straight).count() == 2);
        assert_eq!(r.class, Some(Class::StraightAndTurn));
        // With the default shortest mode (1 mm) the one-step bend is absorbed: one straight
        // mode, its 45° tangent change inside it.
        let r = report_of(&points);
        assert_eq!(r.modes.len(), 1, "{:?}", r.modes);
        assert_eq!(r.class, Some(Class::StraightOnly));
        assert!((r.modes[0].tangent_change_deg - 45.0).abs() < 1e-9);
    }

    #[test]
    fn a_contact_change_splits_a_run_into_two_modes_and_is_in_neither() {
        // One straight line east, with a contact change half way: two straight modes of the
        // same direction, one straight mode for the class.
        let points = line(Vector2::zeros(), 0.0, 0.5, 41);
        let r = report_with_changes(&points, &[20], 1);
        assert_eq!(r.modes.len(), 2, "{:?}", r.modes);
        assert!(r.modes.iter().all(|m| m.kind == ModeKind::Straight));
        assert_eq!((r.modes[0].beta_max, r.modes[1].beta_min), (129.5, 130.0), "the change's step belongs to neither");
        assert!((r.modes.iter().map(|m| m.length_mm).sum::<f64>() - (r.l_mm - 0.5)).abs() < 1e-9);
        assert_eq!(r.class, Some(Class::StraightOnly));
        // A left arc with a change inside: two left modes.
        let r = report_with_changes(&arc(Vector2::zeros(), 0.0, 40.0, 90.0, 60), &[30], 1);
        assert_eq!(r.modes.iter().map(|m| m.kind).collect::<Vec<_>>(), vec![ModeKind::Left, ModeKind::Left]);
    }

    #[test]
    fn two_straight_runs_in_other_directions_across_a_contact_change_are_two_straight_directions() {
        // East, then the sheet jumps (the contact change) and goes north-east: no turning
        // mode, two straight ones 45° apart.
        let mut points = line(Vector2::zeros(), 0.0, 0.5, 21);
        let jump = *points.last().unwrap() + Vector2::new(0.3, 1.0);
        points.extend(line(jump, 45.0, 0.5, 21));
        let r = report_with_changes(&points, &[21], 1);
        assert_eq!(r.modes.len(), 2, "{:?}", r.modes);
        assert!(r.modes.iter().all(|m| m.kind == ModeKind::Straight));
        assert!((r.alpha_deg - 45.0).abs() < 1e-9);
        assert_eq!(r.class, Some(Class::TwoStraightDirections));
        // The jump's own chord is no tangent, but the change across it is: κ_T 45°. Model 1.2
        // dropped that change too.
        assert!(
            (r.kappa_t_deg - 45.0).abs() < 1e-9 && (r.net_tangent_change_deg - 45.0).abs() < 1e-9,
            "{}",
            r.kappa_t_deg
        );
        let old = ModelOptions {
            analysis: AnalysisOptions { kappa_t_across_changes: false, ..AnalysisOptions::default() },
            ..ModelOptions::default()
        };
        assert!(report_with(&points, &[21], 1, &old).kappa_t_deg.abs() < 1e-9);
        // Closer than the tolerance (5°): one straight direction.
        let mut points = line(Vector2::zeros(), 0.0, 0.5, 21);
        let jump = *points.last().unwrap() + Vector2::new(0.3, 1.0);
        points.extend(line(jump, 3.0, 0.5, 21));
        assert_eq!(report_with_changes(&points, &[21], 1).class, Some(Class::StraightOnly));
    }

    #[test]
    fn more_than_two_contact_changes_keep_modes_and_metrics_but_no_class() {
        let points = line(Vector2::zeros(), 0.0, 0.5, 61);
        let r = report_with_changes(&points, &[15, 30, 45], 3);
        assert_eq!(r.modes.len(), 4);
        assert!(r.crawls && r.l_mm > 29.0);
        assert_eq!(r.class, None);
        assert_eq!(report_with_changes(&points, &[15, 30], 2).class, Some(Class::StraightOnly));
    }

    #[test]
    fn a_path_that_does_not_move_has_no_modes() {
        // No modes to speak of: not crawling, no class.
        let r = report_of(&[Vector2::new(3.0, 4.0); 10]);
        assert!(!r.crawls && r.class.is_none() && r.l_mm == 0.0, "{r:?}");
    }
}
