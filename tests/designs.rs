//! The public reference designs (MODEL.md §8) and the mirror symmetry of the model.

mod common;

use origami_crawl::{Class, ModeKind, Phase, PointId, PointSet, analyze};
use origami_crawl::{Run, Schedule, run_schedule};
use origami_crawl::{Design, FlatSheet};
use origami_crawl::ModelOptions;
use proptest::prelude::*;

fn run(design: &Design, beta_min: f64, beta_max: f64, cycles: u32) -> Run {
    let sheet = FlatSheet::new(design).unwrap();
    let schedule = Schedule::single(beta_min, beta_max, cycles);
    run_schedule(&sheet, &ModelOptions::default(), &schedule, false).unwrap()
}

#[test]
fn design_ii_goes_straight() {
    for (lo, hi) in [(120.0, 180.0), (150.0, 180.0), (157.0, 163.0), (130.0, 135.0)] {
        let r = run(&common::design_ii(), lo, hi, 5);
        assert!(r.failure.is_none());
        for c in &r.cycles {
            assert!(c.turn.to_degrees().abs() < 0.01, "{lo}–{hi}: turned {}° in a cycle", c.turn.to_degrees());
            assert!((c.com.x - 45.0).abs() < 1e-6, "drifted sideways to x = {}", c.com.x);
        }
        assert!(r.cycles.last().unwrap().step_mm > 0.5, "{lo}–{hi}: does not crawl");
    }
    let a = analyze(&common::design_ii(), &ModelOptions::default()).unwrap().report;
    assert_eq!(a.class, Some(Class::StraightOnly));
    assert!(a.modes.iter().all(|m| m.kind == ModeKind::Straight));
}

#[test]
fn design_i_turns_and_keeps_its_sense_across_windows() {
    // The paper: Design I "crawls towards the left". The model turns it by a clear, steady
    // amount per cycle, in one sense for every window that includes the upper β range. (Which
    // sense that is, against the paper's, is reported in the README, not fixed here.)
    let turns: Vec<f64> = [(150.0, 180.0), (140.0, 170.0), (120.0, 180.0)]
        .iter()
        .map(|&(lo, hi)| {
            let r = run(&common::design_i(), lo, hi, 6);
            assert!(r.failure.is_none());
            let (a, b) = (&r.cycles[4], &r.cycles[5]);
            assert!((a.turn - b.turn).abs() < 1e-3 * a.turn.abs(), "the turn per cycle settles");
            b.turn.to_degrees()
        })
        .collect();
    assert!(turns.iter().all(|t| t.abs() > 0.1), "turns per cycle {turns:?}");
    assert!(turns.iter().all(|t| t.signum() == turns[0].signum()), "turns per cycle {turns:?}");
    let a = analyze(&common::design_i(), &ModelOptions::default()).unwrap().report;
    assert!(a.valid && a.crawls);
    assert!(a.modes.iter().any(|m| m.kind != ModeKind::Straight));
}

/// One cycle of a window, from its third run: the COM path of the slow unfold (with the point
/// it starts from; the fast fold keeps the COM still), and the cycle's summary.
fn window(design: &Design, lo: f64, hi: f64) -> (Vec<nalgebra::Vector2<f64>>, origami_crawl::CycleResult) {
    let sheet = FlatSheet::new(design).unwrap();
    let r = run_schedule(&sheet, &ModelOptions::default(), &Schedule::single(lo, hi, 3), true).unwrap();
    assert!(r.failure.is_none());
    let unfold = r.steps.iter().rev().take_while(|s| s.phase == Phase::Deflate).count();
    let start = r.steps.len() - unfold - 1;
    (r.steps[start..].iter().map(|s| s.com).collect(), r.cycles.last().unwrap().clone())
}

#[test]
fn design_iii_steps_far_in_its_high_window_and_turns_left_in_its_low_one() {
    // The paper: 157°–163° steps 11.95 mm with the tangent changing 0.56° (straight);
    // 130°–135° steps 2.14 mm, tangent 1.5°, turning left. Under MODEL.md's options (model
    // 1.2.0's defaults) the high window steps 10.0 mm, nearly the paper's, but its path bends
    // 6.9° within a cycle (above the paper's straight threshold: the model does not reproduce
    // that straightness); the low window steps 3.7 mm and turns the sheet left. Model 1.1.0's
    // calibrated options made the high window straight (0.29°) but generalised worse and are
    // no longer the defaults (README, "Calibration").
    let (_, high) = window(&common::design_iii(), 157.0, 163.0);
    let (_, low) = window(&common::design_iii(), 130.0, 135.0);
    assert!(low.turn > 0.0 && low.turn.to_degrees() > 1.0, "130–135° turns {}° a cycle", low.turn.to_degrees());
    assert!(high.step_mm > 2.0 * low.step_mm, "steps {} vs {} mm", high.step_mm, low.step_mm);
    assert!((high.step_mm - 11.95).abs() < 0.2 * 11.95, "the high window steps {} mm", high.step_mm);
}

#[test]
fn design_iii_changes_from_edge_and_corner_to_three_corners_near_155() {
    // The paper: an edge and a corner touch for β ≥ 155°, three points below. Folding from
    // flat the model rests on E_C, K_BR (both on the sheet's bottom edge: an edge contact)
    // and the corner K_TL, and changes once, at 154.5°, to the three corners K_BL, K_BR, K_TL.
    let design = common::design_iii();
    let sheet = FlatSheet::new(&design).unwrap();
    let a = analyze(&design, &ModelOptions::default()).unwrap();
    let fold = &a.steps[..a.inflation_steps];
    let at = |beta: f64| fold.iter().find(|s| (s.beta.to_degrees() - beta).abs() < 1e-6).expect("a step at β").facet;
    let edge_and_corner: PointSet = [PointId::EC, PointId::KBR, PointId::KTL].into_iter().collect();
    let three_corners: PointSet = [PointId::KBL, PointId::KBR, PointId::KTL].into_iter().collect();
    assert_eq!(at(160.0), edge_and_corner);
    assert_eq!(at(150.0), three_corners);
    assert!((sheet.point(PointId::EC).y - sheet.point(PointId::KBR).y).abs() < 1e-9, "E_C and K_BR on one edge");
    let changes: Vec<f64> = fold.windows(2).filter(|w| w[0].beta < std::f64::consts::PI && w[0].facet != w[1].facet).map(|w| w[1].beta.to_degrees()).collect();
    assert_eq!(changes.len(), 1, "changes while folding at {changes:?}");
    assert!((changes[0] - 155.0).abs() <= 1.0, "changes at {}°", changes[0]);
    // The report's contact changes: that one, and its reverse on the way back up.
    assert_eq!(a.report.contact_changes.len(), 2, "{:?}", a.report.contact_changes);
    assert!(a.report.contact_changes.iter().all(|b| (b - 155.0).abs() <= 1.0), "{:?}", a.report.contact_changes);
    assert!(a.report.valid && a.report.crawls);
}

/// A mirrored design crawls as the mirror image: x ↦ b − x, turns change sign.
fn assert_mirrored(design: &Design, lo: f64, hi: f64) -> Result<(), TestCaseError> {
    let (a, b) = (run(design, lo, hi, 4), run(&design.mirrored(), lo, hi, 4));
    prop_assert_eq!(a.failure.map(|f| f.failure), b.failure.map(|f| f.failure));
    prop_assert_eq!(a.cycles.len(), b.cycles.len());
    for (p, q) in a.cycles.iter().zip(&b.cycles) {
        let tol = 1e-6 * (1.0 + p.step_mm);
        prop_assert!((p.step_mm - q.step_mm).abs() < tol, "steps {} vs {}", p.step_mm, q.step_mm);
        prop_assert!((p.turn + q.turn).abs() < 1e-8, "turns {} vs {}", p.turn, q.turn);
        prop_assert!((design.b - p.com.x - q.com.x).abs() < tol && (p.com.y - q.com.y).abs() < tol, "COM {} vs mirrored {}", p.com, q.com);
    }
    Ok(())
}

#[test]
fn mirrored_public_designs_turn_the_other_way() {
    for d in [common::design_i(), common::design_iii()] {
        assert_mirrored(&d, 150.0, 180.0).unwrap();
        assert_mirrored(&d, 125.0, 140.0).unwrap();
    }
    let turn = |d: &Design| run(d, 150.0, 180.0, 2).cycles[1].turn;
    let d = common::design_i();
    assert!(turn(&d).abs() > 1e-3 && (turn(&d) + turn(&d.mirrored())).abs() < 1e-8);
}

proptest! {
    #![proptest_config(common::seeded(60, 101))]

    #[test]
    fn mirrored_designs_crawl_as_mirror_images(design in common::valid_design()) {
        assert_mirrored(&design, 140.0, 170.0)?;
    }
}

#[test]
fn window_cycles_composed_from_the_analysis_match_simulation() {
    let options = ModelOptions::default();
    let mut compared = 0;
    for (design, lo, hi) in [
        (common::design_iii(), 157.0, 163.0),
        (common::design_iii(), 130.0, 135.0),
        (common::design_ii(), 150.0, 170.0),
        (common::design_i(), 140.0, 170.0),
    ] {
        let a = analyze(&design, &options).unwrap();
        let w = a.window_cycle(lo, hi).expect("window on the grid");
        let r = run(&design, lo, hi, 3);
        let c = &r.cycles[2];
        if w.consistent {
            assert!((w.step_mm - c.step_mm).abs() < 1e-6, "{lo}–{hi}: composed {} vs simulated {}", w.step_mm, c.step_mm);
            assert!((w.turn - c.turn).abs() < 1e-8, "{lo}–{hi}: composed {} vs simulated {}", w.turn, c.turn);
            compared += 1;
        }
    }
    assert!(compared >= 2, "only {compared} windows were consistent");
    let a = analyze(&common::design_ii(), &options).unwrap();
    assert!(a.window_cycle(150.2, 170.0).is_none(), "off the β grid");
    assert!(a.window_cycle(170.0, 150.0).is_none());
}
