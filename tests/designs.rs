//! The public reference designs (docs/model.md §8) and the mirror symmetry of the model.

mod common;

use origami_crawl::{Anchor, AnchorRule, Class, ModeKind, Phase, PointId, PointSet, analyze};
use origami_crawl::{Design, FlatSheet};
use origami_crawl::{EdgeHold, ModelOptions, NChangeRule};
use origami_crawl::{Run, Schedule, run_schedule};
use proptest::prelude::*;

fn run(design: &Design, beta_min: f64, beta_max: f64, cycles: u32) -> Run {
    run_under(design, beta_min, beta_max, cycles, &ModelOptions::default())
}

fn run_under(design: &Design, beta_min: f64, beta_max: f64, cycles: u32, options: &ModelOptions) -> Run {
    let sheet = FlatSheet::new(design).unwrap();
    run_schedule(&sheet, options, &Schedule::single(beta_min, beta_max, cycles), false).unwrap()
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
    // 130°–135° steps 2.14 mm, tangent 1.5°, turning left. Model 1.3.0 (its resting edge the
    // anchor above 155°) steps 10.9 mm in the high window with the tangent changing 1.1°
    // within a cycle (model 1.2.0: 10.0 mm and 6.9°); the low window steps 3.7 mm and turns
    // the sheet left. Model 1.1.0's calibrated options made the high window straight (0.29°)
    // but generalised worse and are no longer the defaults (README, "Calibration").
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
    // and the corner K_TL, and changes once, at 154.5°, to the three corners K_BL, K_BR, K_TL;
    // under either anchor rule, and back at 155° on the unfold.
    let design = common::design_iii();
    let sheet = FlatSheet::new(&design).unwrap();
    for anchor_rule in [AnchorRule::MaxFriction, AnchorRule::MinDissipation] {
        let options = ModelOptions { anchor_rule, ..ModelOptions::default() };
        let a = analyze(&design, &options).unwrap();
        let fold = &a.steps[..a.inflation_steps];
        let at =
            |beta: f64| fold.iter().find(|s| (s.beta.to_degrees() - beta).abs() < 1e-6).expect("a step at β").facet;
        let edge_and_corner: PointSet = [PointId::EC, PointId::KBR, PointId::KTL].into_iter().collect();
        let three_corners: PointSet = [PointId::KBL, PointId::KBR, PointId::KTL].into_iter().collect();
        assert_eq!(at(160.0), edge_and_corner);
        assert_eq!(at(150.0), three_corners);
        assert!((sheet.point(PointId::EC).y - sheet.point(PointId::KBR).y).abs() < 1e-9, "E_C and K_BR on one edge");
        let changes: Vec<f64> = fold
            .windows(2)
            .filter(|w| w[0].beta < std::f64::consts::PI && w[0].facet != w[1].facet)
            .map(|w| w[1].beta.to_degrees())
            .collect();
        assert_eq!(changes.len(), 1, "{anchor_rule:?}: changes while folding at {changes:?}");
        assert!((154.5..=155.0).contains(&changes[0]), "{anchor_rule:?}: changes at {}°", changes[0]);
        // N_change counts the unfold's change alone.
        assert_eq!(a.report.contact_changes.len(), 1, "{anchor_rule:?}: {:?}", a.report.contact_changes);
        assert!(
            (154.5..=155.0).contains(&a.report.contact_changes[0]),
            "{anchor_rule:?}: {:?}",
            a.report.contact_changes
        );
        assert!(a.report.valid && a.report.crawls, "{anchor_rule:?}: {:?}", a.report);
    }
}

#[test]
fn a_change_undone_on_the_unfold_counts_once() {
    // Design III's only change, made on the fast fold at 154.5° and undone on the unfold at
    // 155°: N_change 1 (the unfold's), where model 1.2 counted both.
    let a = analyze(&common::design_iii(), &ModelOptions::default()).unwrap().report;
    assert_eq!((a.n_change, a.contact_changes.clone()), (1, vec![155.0]));
    let old = analyze(&common::design_iii(), &ModelOptions::model_1_2()).unwrap().report;
    assert_eq!((old.n_change, old.contact_changes), (2, vec![154.5, 155.0]));
}

/// N_change under `rule`, beside the default's report.
fn counted(design: &Design, rule: NChangeRule) -> origami_crawl::Report {
    let mut options = ModelOptions::default();
    options.analysis.n_change_rule = rule;
    analyze(design, &options).unwrap().report
}

#[test]
fn each_n_change_rule_counts_design_iiis_change_its_own_way() {
    // One change on the unfold at 155°, from an edge and a corner to three corners: one set
    // change, and more than one contact that joins or leaves.
    let iii = common::design_iii();
    let base = counted(&iii, NChangeRule::SetOnUnfold);
    assert_eq!(base.n_change, 1);
    assert_eq!(counted(&iii, NChangeRule::SetOverCycle).n_change, 2);
    let each = counted(&iii, NChangeRule::EachContactOnUnfold);
    assert!(each.n_change > 1, "a swap of contacts counts each one: {}", each.n_change);
    let anchored = counted(&iii, NChangeRule::SetAndAnchorOnUnfold);
    assert_eq!(anchored.n_change, 1 + base.n_anchor_change);
    // The reading changes the count, never the path or its modes.
    for rule in NChangeRule::ALL {
        let r = counted(&iii, rule);
        assert_eq!((r.modes.clone(), r.l_mm), (base.modes.clone(), base.l_mm), "{rule:?}");
    }
}

#[test]
fn the_older_spelling_of_the_whole_cycle_reads_as_its_rule() {
    let mut options = ModelOptions::default();
    options.analysis.n_change_on_deflation = false;
    assert_eq!(options.analysis.n_change_rule(), NChangeRule::SetOverCycle);
    let iii = common::design_iii();
    assert_eq!(analyze(&iii, &options).unwrap().report, counted(&iii, NChangeRule::SetOverCycle));
    options.analysis.n_change_rule = NChangeRule::TippingOnUnfold;
    let err = options.validate().unwrap_err();
    assert_eq!(err.path, "analysis.n_change_on_deflation", "{err}");
    // The default is not spelled out, so options written before the rule key stored sweeps alike.
    let json = serde_json::to_string(&ModelOptions::default()).unwrap();
    assert!(!json.contains("n_change_rule") && json.contains("\"n_change_on_deflation\":true"), "{json}");
    let back: ModelOptions =
        serde_json::from_str(r#"{"analysis":{"n_change_rule":"each_contact_on_unfold"}}"#).unwrap();
    assert_eq!(back.analysis.n_change_rule(), NChangeRule::EachContactOnUnfold);
}

/// One cycle's turn (radians) and step (mm) of `design` in [lo, hi] under `options`.
fn cycle_under(design: &Design, lo: f64, hi: f64, options: &ModelOptions) -> (f64, f64) {
    let run = run_under(design, lo, hi, 1, options);
    (run.cycles[0].turn, run.cycles[0].step_mm)
}

#[test]
fn an_edge_held_by_coulombs_law_at_its_ends_turns_design_i_left() {
    // Design I rests on its top edge K_TR–K_TL, whose end K_TL carries almost no weight near
    // flat: above about 149° the ends' friction cannot keep the heading, and the sheet moves
    // as on separate end points. Design II's anchor is a corner, which the rule leaves alone.
    let default = ModelOptions::default();
    let ends = ModelOptions { edge_hold: EdgeHold::Ends, ..ModelOptions::default() };
    let points = ModelOptions { edge_contacts: false, ..ModelOptions::default() };
    let i = common::design_i();
    for (lo, hi) in [(120.0, 180.0), (150.0, 170.0)] {
        let (held, by_ends, by_points) =
            (cycle_under(&i, lo, hi, &default), cycle_under(&i, lo, hi, &ends), cycle_under(&i, lo, hi, &points));
        assert!(held.0 < 0.0 && by_ends.0 > 0.0, "[{lo}, {hi}]: {held:?} {by_ends:?}");
        assert!((by_ends.0 - by_points.0).abs() < 1e-9 && (by_ends.1 - by_points.1).abs() < 1e-6);
    }
    // Below it the edge holds: the window is the default's (to rounding).
    let same = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-9;
    assert!(same(cycle_under(&i, 120.0, 145.0, &ends), cycle_under(&i, 120.0, 145.0, &default)));
    let ii = common::design_ii();
    assert!(same(cycle_under(&ii, 120.0, 180.0, &ends), cycle_under(&ii, 120.0, 180.0, &default)));
}

#[test]
fn under_ends_design_i_holds_its_top_edge_up_to_149_degrees_and_no_further() {
    // K_TL's weight falls towards nothing as the sheet unfolds: from 149.5° on, the two ends'
    // friction cannot keep the heading against the corner K_BL, and no contact sticks.
    let ends = ModelOptions { edge_hold: EdgeHold::Ends, ..ModelOptions::default() };
    let sheet = FlatSheet::new(&common::design_i()).unwrap();
    let run = run_schedule(&sheet, &ends, &Schedule::single(120.0, 180.0, 1), true).unwrap();
    let unfold: Vec<_> = run.steps.iter().filter(|s| s.phase == Phase::Deflate).collect();
    let edge = PointSet::EMPTY.with(PointId::KTR).with(PointId::KTL);
    let held: Vec<f64> =
        unfold.iter().filter(|s| s.anchor == Anchor::Body(edge)).map(|s| s.beta.to_degrees()).collect();
    assert_eq!(held.len(), 58, "{held:?}");
    assert!((held[held.len() - 1] - 149.0).abs() < 1e-6, "{held:?}");
    assert!(unfold.iter().filter(|s| s.beta.to_degrees() > 149.25).all(|s| s.anchor.points().is_empty()));
}

#[test]
fn a_resting_edge_that_sticks_holds_place_and_heading() {
    // Above 155° Design III rests on the edge E_C–K_BR and the corner K_TL; the edge carries
    // the larger friction, sticks, and the sheet neither slides nor pivots about either end.
    let design = common::design_iii();
    let sheet = FlatSheet::new(&design).unwrap();
    let options = ModelOptions::default();
    let mut crawler = common::folded_fast(&sheet, &options, 155.5);
    let edge: PointSet = [PointId::EC, PointId::KBR].into_iter().collect();
    let mut held = 0;
    for beta in origami_crawl::model::crawl::ramp(155.5, 170.0, options.step_deg) {
        let before = crawler.clone();
        let s = crawler.step(beta, Phase::Deflate).unwrap();
        assert_eq!(s.anchor, origami_crawl::Anchor::Body(edge), "β {beta}");
        for p in [PointId::EC, PointId::KBR] {
            let moved = (crawler.world(p) - before.world(p)).norm();
            assert!(moved < 1e-9, "β {beta}: {p} moved {moved} mm");
        }
        let w = |c: &origami_crawl::Crawler| c.world(PointId::KBR) - c.world(PointId::EC);
        // atan2, not acos: acos cannot tell a turn under 1.5e-8 rad from none.
        let (a, b) = (w(&before), w(&crawler));
        let turn = a.perp(&b).atan2(a.dot(&b)).abs();
        assert!(turn < 1e-10, "β {beta}: the edge turned {turn} rad");
        assert!((crawler.com() - before.com()).norm() > 1e-3, "the COM moves");
        held += 1;
    }
    assert!(held > 20);
    // A cycle's anchors name the edge as one, as the steps do.
    let run = origami_crawl::run_schedule(&sheet, &options, &origami_crawl::Schedule::single(157.0, 163.0, 2), false)
        .unwrap();
    assert!(
        run.cycles.iter().all(|c| c.anchors == vec![edge]),
        "{:?}",
        run.cycles.iter().map(|c| &c.anchors).collect::<Vec<_>>()
    );
    // With its ends as separate contacts (model 1.2) one end anchors alone at some step.
    let points = ModelOptions::model_1_2();
    let mut crawler = common::folded_fast(&sheet, &points, 155.5);
    let mut pivots = 0;
    for beta in origami_crawl::model::crawl::ramp(155.5, 170.0, points.step_deg) {
        if matches!(
            crawler.step(beta, Phase::Deflate).unwrap().anchor,
            origami_crawl::Anchor::Point(PointId::EC | PointId::KBR)
        ) {
            pivots += 1;
        }
    }
    assert!(pivots > 0, "model 1.2 never anchored one end alone");
}

#[test]
fn the_model_1_2_options_reproduce_model_1_2() {
    // Reports of model 1.2.0 (its binary, its defaults) for the public designs and 40 designs
    // of the paper grid; examples/options/model-1.2.json must give them again.
    let options: ModelOptions = serde_json::from_str(include_str!("../examples/options/model-1.2.json")).unwrap();
    let cases: Vec<serde_json::Value> = serde_json::from_str(include_str!("fixtures/model-1.2-reports.json")).unwrap();
    assert_eq!(cases.len(), 43);
    for case in cases {
        let design: Design = serde_json::from_value(case["design"].clone()).unwrap();
        let report = match analyze(&design, &options) {
            Ok(a) => serde_json::to_value(&a.report).unwrap(),
            Err(_) => serde_json::Value::Null,
        };
        let mut got = report.clone();
        if let Some(o) = got.as_object_mut() {
            o.remove("n_anchor_change");
        }
        let want = &case["report"];
        if want.get("valid").is_none() {
            continue; // an invalid design: 1.2 had no report either
        }
        assert!(close(&got, want), "{}: {got} vs model 1.2's {want}", case["name"]);
    }
}

/// JSON values equal, numbers to 1e-9 relative.
fn close(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    use serde_json::Value::*;
    match (a, b) {
        (Number(x), Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            (x - y).abs() <= 1e-9 * (1.0 + x.abs().max(y.abs()))
        }
        (Array(x), Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(p, q)| close(p, q)),
        (Object(x), Object(y)) => x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| close(v, w))),
        _ => a == b,
    }
}

/// A mirrored design crawls as the mirror image: x ↦ b − x, turns change sign.
fn assert_mirrored(design: &Design, lo: f64, hi: f64) -> Result<(), TestCaseError> {
    // The §7 analysis: every count alike, left and right swapped.
    let (p, q) = (
        analyze(design, &ModelOptions::default()).unwrap().report,
        analyze(&design.mirrored(), &ModelOptions::default()).unwrap().report,
    );
    prop_assert_eq!(
        (p.failure, p.n_change, p.n_anchor_change, p.crawls),
        (q.failure, q.n_change, q.n_anchor_change, q.crawls)
    );
    let swap = |k: ModeKind| match k {
        ModeKind::Left => ModeKind::Right,
        ModeKind::Right => ModeKind::Left,
        k => k,
    };
    prop_assert_eq!(
        p.modes.iter().map(|m| swap(m.kind)).collect::<Vec<_>>(),
        q.modes.iter().map(|m| m.kind).collect::<Vec<_>>()
    );
    prop_assert_eq!(p.class, q.class);
    prop_assert!(
        (p.kappa_t_deg - q.kappa_t_deg).abs() < 1e-6 * (1.0 + p.kappa_t_deg),
        "κ_T {} vs {}",
        p.kappa_t_deg,
        q.kappa_t_deg
    );
    let (a, b) = (run(design, lo, hi, 4), run(&design.mirrored(), lo, hi, 4));
    prop_assert_eq!(a.failure.map(|f| f.failure), b.failure.map(|f| f.failure));
    prop_assert_eq!(a.cycles.len(), b.cycles.len());
    for (p, q) in a.cycles.iter().zip(&b.cycles) {
        let tol = 1e-6 * (1.0 + p.step_mm);
        prop_assert!((p.step_mm - q.step_mm).abs() < tol, "steps {} vs {}", p.step_mm, q.step_mm);
        prop_assert!((p.turn + q.turn).abs() < 1e-8, "turns {} vs {}", p.turn, q.turn);
        prop_assert!(
            (design.b - p.com.x - q.com.x).abs() < tol && (p.com.y - q.com.y).abs() < tol,
            "COM {} vs mirrored {}",
            p.com,
            q.com
        );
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

    /// Every reading counts at least the unfold's contact-set changes, and changes only the
    /// count: a class it gives is the default's.
    #[test]
    fn every_n_change_rule_counts_at_least_the_unfolds_set_changes(design in common::valid_design()) {
        let base = counted(&design, NChangeRule::SetOnUnfold);
        for rule in NChangeRule::ALL {
            let r = counted(&design, rule);
            prop_assert!(r.n_change >= base.n_change, "{rule:?}: {} < {}", r.n_change, base.n_change);
            prop_assert_eq!(&r.modes, &base.modes, "{:?}", rule);
            prop_assert!(r.class.is_none() || r.class == base.class, "{:?}: {:?} vs {:?}", rule, r.class, base.class);
        }
        prop_assert_eq!(counted(&design, NChangeRule::SetAndAnchorOnUnfold).n_change, base.n_change + base.n_anchor_change);
    }

    /// Halfway to its mirror image is a design that is its own mirror image.
    #[test]
    fn symmetrized_designs_are_their_own_mirror_images(design in common::valid_design()) {
        let s = design.symmetrized();
        prop_assert!(s.is_symmetric() && s.symmetrized() == s, "{s:?}");
        prop_assert!((s.theta1 + s.theta2 + s.theta3 + s.theta4() - 360.0).abs() < 1e-9);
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
            assert!(
                (w.step_mm - c.step_mm).abs() < 1e-6,
                "{lo}–{hi}: composed {} vs simulated {}",
                w.step_mm,
                c.step_mm
            );
            assert!((w.turn - c.turn).abs() < 1e-8, "{lo}–{hi}: composed {} vs simulated {}", w.turn, c.turn);
            compared += 1;
        }
    }
    assert!(compared >= 2, "only {compared} windows were consistent");
    let a = analyze(&common::design_ii(), &options).unwrap();
    assert!(a.window_cycle(150.2, 170.0).is_none(), "off the β grid");
    assert!(a.window_cycle(170.0, 150.0).is_none());
}
