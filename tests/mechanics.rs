//! Invariants of every step: force and moment balance, non-negative normal forces, the slow
//! step's motion minimising dissipation, and the anchor staying put.

mod common;

use nalgebra::Vector2;
use origami_crawl::FlatSheet;
use origami_crawl::PointId;
use origami_crawl::model::crawl::{Crawler, Failure, Phase, ramp};
use origami_crawl::model::friction::min_dissipation;
use origami_crawl::model::options::{G_MN_PER_G, ModelOptions};
use proptest::prelude::*;

/// Runs 180° → 125° (fast) → 180° (slow) and checks every step's statics. Returns the steps
/// checked and the failure that ended the run early, if one did.
fn check_statics(crawler: &mut Crawler, options: &ModelOptions) -> (usize, Option<Failure>) {
    let weight = crawler.mass().total() * G_MN_PER_G;
    let step = options.step_deg;
    let mut checked = 0;
    for (phase, to) in [(Phase::Inflate, 125.0), (Phase::Deflate, 180.0 - step)] {
        for b in ramp(crawler.beta().to_degrees(), to, step) {
            let s = match crawler.step(b, phase) {
                Ok(s) => s,
                Err(f) => return (checked, Some(f)),
            };
            let support = crawler.support();
            let com = support.com();
            let total: f64 = s.normal.iter().sum();
            assert!((total - weight).abs() < 1e-9 * weight, "ΣN = {total}, W = {weight}");
            let moment: Vector2<f64> =
                PointId::ALL.iter().map(|&p| (support.ground(p) - com) * s.normal[p.index()]).sum();
            assert!(moment.norm() < 1e-8 * weight * 100.0, "moment {moment}");
            assert!(s.normal.iter().all(|&n| n >= 0.0));
            // Every contact carries friction; nothing off the facet carries a force.
            for p in PointId::ALL {
                assert_eq!(s.facet.contains(p), s.mu[p.index()] > 0.0, "{p} at β {b}");
                assert!(s.facet.contains(p) || s.normal[p.index()] == 0.0);
            }
            checked += 1;
        }
    }
    (checked, None)
}

#[test]
fn force_and_moment_balance_on_every_step() {
    let options = ModelOptions::default();
    let designs = common::sample(common::valid_design(), 200, 103);
    let (mut complete, mut steps) = (0, 0);
    for design in &designs {
        let sheet = FlatSheet::new(design).unwrap();
        let mut crawler = Crawler::new(&sheet, &options);
        let (checked, failure) = check_statics(&mut crawler, &options);
        assert_ne!(failure, Some(Failure::Numerical), "{design:?}");
        steps += checked;
        complete += usize::from(failure.is_none());
    }
    // Most designs stand through the whole cycle, so the balance was checked on many steps.
    assert!(complete * 2 > designs.len(), "only {complete} of {} designs completed the cycle", designs.len());
    assert!(steps > 100 * designs.len() / 2, "only {steps} steps checked");
}

proptest! {
    #![proptest_config(common::seeded(200, 103))]

    #[test]
    fn slow_step_minimises_dissipation(design in common::valid_design(), trial in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)) {
        // No rigid motion near the solver's does better: the step's motion is the minimum.
        let options = ModelOptions::default();
        let sheet = FlatSheet::new(&design).unwrap();
        let mut crawler = Crawler::new(&sheet, &options);
        for b in ramp(180.0, 150.0, options.step_deg) {
            if crawler.step(b, Phase::Fold).is_err() {
                return Ok(());
            }
        }
        let Ok((_, support, s)) = crawler.preview(crawler.beta() + options.step_deg.to_radians(), Phase::Deflate) else { return Ok(()) };
        prop_assume!(support.facet().points == crawler.support().facet().points);
        let p = crawler.slip_problem(&support, &s, crawler.pose());
        let (r, d, w) = (&p.r[..p.n], &p.d[..p.n], &p.w[..p.n]);
        let best = min_dissipation(r, d, w);
        let cost = |dt: Vector2<f64>, dphi: f64| (0..r.len()).map(|i| w[i] * (dt + Vector2::new(-r[i].y, r[i].x) * dphi + d[i]).norm()).sum::<f64>();
        let scale = d.iter().map(|v| v.norm()).fold(0.0, f64::max);
        for size in [1e-1, 1e-3, 1e-5] {
            let (dx, dy, dp) = (trial.0 * scale * size, trial.1 * scale * size, trial.2 * scale * size / sheet.scale());
            let other = cost(best.dt + Vector2::new(dx, dy), best.dphi + dp);
            prop_assert!(other >= best.dissipation * (1.0 - 1e-12), "{other} < {}", best.dissipation);
        }
        // Dissipation is never negative and never more than holding the sheet still would cost.
        prop_assert!(best.dissipation >= 0.0);
        prop_assert!(best.dissipation <= cost(Vector2::zeros(), 0.0) * (1.0 + 1e-12));
    }
}

#[test]
fn anchors_stay_put_and_max_friction_rule_anchors_the_heaviest() {
    for rule in [origami_crawl::AnchorRule::MinDissipation, origami_crawl::AnchorRule::MaxFriction] {
        let options = ModelOptions { anchor_rule: rule, ..ModelOptions::default() };
        for design in common::public_designs() {
            let sheet = FlatSheet::new(&design).unwrap();
            let mut crawler = common::folded_fast(&sheet, &options, 120.0);
            let step = options.step_deg;
            let mut anchored = 0;
            for b in ramp(crawler.beta().to_degrees(), 180.0 - step, step) {
                let before = crawler.clone();
                let s = crawler.step(b, Phase::Deflate).unwrap();
                if s.anchor.anchored() {
                    // A point, or a resting edge's points: none of them moves.
                    for p in s.anchor.points().iter() {
                        let moved = (crawler.world(p) - before.world(p)).norm();
                        assert!(moved < 1e-9, "{rule:?}: anchor {p} moved {moved} mm");
                    }
                    if rule == origami_crawl::AnchorRule::MaxFriction {
                        // The contact (a point, or an edge's points together) with the largest μN.
                        let friction = |first: usize| {
                            s.facet
                                .iter()
                                .filter(|q| s.body[q.index()] as usize == first)
                                .map(|q| s.mu[q.index()] * s.normal[q.index()])
                                .sum::<f64>()
                        };
                        let heaviest = s
                            .facet
                            .iter()
                            .map(|q| s.body[q.index()] as usize)
                            .max_by(|a, b| friction(*a).total_cmp(&friction(*b)))
                            .unwrap();
                        let first = s.anchor.points().iter().next().unwrap().index();
                        assert!(
                            friction(first) >= friction(heaviest) * (1.0 - 1e-9),
                            "{rule:?}: anchor {:?} is not the heaviest",
                            s.anchor
                        );
                    }
                    anchored += 1;
                }
            }
            assert!(anchored > 0);
        }
    }
}

#[test]
fn a_quasi_static_cycle_is_reversible_for_a_symmetric_design() {
    // Treating the fast fold as slow too, Design II (mirror-symmetric) comes back to where it
    // started: dissipation-minimising motion without the inertial rule's asymmetry is
    // reversible for it. Its ordinary cycle, in contrast, moves it forwards.
    let design = common::design_ii();
    let sheet = FlatSheet::new(&design).unwrap();
    let schedule = origami_crawl::Schedule::single(140.0, 170.0, 3);
    let slow = ModelOptions { inflation: origami_crawl::InflationRule::QuasiStatic, ..ModelOptions::default() };
    let run = origami_crawl::run_schedule(&sheet, &slow, &schedule, false).unwrap();
    for c in &run.cycles {
        assert!(c.step_mm < 1e-6, "moved {} mm", c.step_mm);
    }
    let run = origami_crawl::run_schedule(&sheet, &ModelOptions::default(), &schedule, false).unwrap();
    assert!(run.cycles.iter().all(|c| c.step_mm > 1.0));
}

/// The path does not depend on the step (docs/model.md §6): under `midpoint` a 0.5° step's
/// cycle ends lie within a tenth of a millimetre of a 0.01° step's, also where the resting
/// facet changes inside a step; under model 1.3's `end` they do not.
#[test]
fn a_coarse_step_follows_the_fine_one() {
    use origami_crawl::{Schedule, StepRule, run_schedule};
    let gap = |design: &origami_crawl::Design, schedule: &Schedule, step_rule: StepRule| {
        let ends = |step_deg: f64| {
            let options = ModelOptions { step_rule, step_deg, ..ModelOptions::default() };
            let run = run_schedule(&FlatSheet::new(design).unwrap(), &options, schedule, false).unwrap();
            assert!(run.failure.is_none(), "{:?}", run.failure);
            run.cycles.iter().map(|c| c.com).collect::<Vec<_>>()
        };
        let (coarse, fine) = (ends(0.5), ends(0.01));
        coarse.iter().zip(&fine).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max)
    };
    // Design III's window across its change at 155° (212 mm in 10 cycles): measured 0.034 mm
    // against 8.7 mm under `end`. Design I's 130°–170° (159 mm in 5): 0.0004 against 0.048.
    let iii = Schedule::single(150.0, 165.0, 10);
    let (midpoint, end) =
        (gap(&common::design_iii(), &iii, StepRule::Midpoint), gap(&common::design_iii(), &iii, StepRule::End));
    assert!(midpoint < 0.1 && end > 1.0, "Design III: {midpoint} mm (midpoint), {end} mm (end)");
    let i = Schedule::single(130.0, 170.0, 5);
    let (midpoint, end) =
        (gap(&common::design_i(), &i, StepRule::Midpoint), gap(&common::design_i(), &i, StepRule::End));
    assert!(midpoint < 0.005 && end > 10.0 * midpoint, "Design I: {midpoint} mm (midpoint), {end} mm (end)");
}
