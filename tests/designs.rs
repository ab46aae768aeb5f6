//! The public reference designs (MODEL.md §8) and the mirror symmetry of the model.

mod common;

use origami_crawl::{Class, ModeKind, analyze};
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

#[test]
fn design_iii_has_a_straight_and_a_turning_window() {
    let straight = run(&common::design_iii(), 157.0, 163.0, 3);
    let turning = run(&common::design_iii(), 130.0, 135.0, 3);
    let (s, t) = (straight.cycles.last().unwrap(), turning.cycles.last().unwrap());
    assert!(s.step_mm > t.step_mm, "the high window must step further");
    let a = analyze(&common::design_iii(), &ModelOptions::default()).unwrap().report;
    assert!(a.valid && a.crawls);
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
