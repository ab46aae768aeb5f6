//! Calibration recovers parameters from observations the model itself made, and the public
//! measurement file parses, validates and improves under fitting.

mod common;

use origami_crawl::ModelOptions;
use origami_crawl::calibrate::{self, Measured, Observation, Observations, Parameter, Reading};
use origami_crawl::{Design, FlatSheet};
use origami_crawl::{Schedule, run_schedule};

/// An observation of `design` under `truth`: the mean step, heading change and tangent change
/// of cycles 1.. of one window, as the model itself predicts them.
fn synthetic(name: &str, design: Design, lo: f64, hi: f64, truth: &ModelOptions) -> Observation {
    let schedule = Schedule::single(lo, hi, 3);
    let run = run_schedule(&FlatSheet::new(&design).unwrap(), truth, &schedule, false).unwrap();
    assert!(run.failure.is_none());
    let later = &run.cycles[1..];
    let mean = |f: &dyn Fn(&origami_crawl::CycleResult) -> f64| later.iter().map(f).sum::<f64>() / later.len() as f64;
    Observation {
        name: name.into(),
        note: None,
        design,
        schedule,
        segment: 0,
        cycles: None,
        step_mm: Some(Measured { value: mean(&|c| c.step_mm), sigma: 0.05 }),
        heading_change_deg: Some(Measured { value: mean(&|c| c.turn.to_degrees()), sigma: 0.05 }),
        tangent_change_deg: Some(Measured { value: mean(&|c| c.tangent_change.to_degrees()), sigma: 0.05 }),
        turn_sense: None,
        com_path: None,
        contact_changes: None,
        contacts: None,
    }
}

#[test]
fn recovers_known_parameters_from_synthetic_observations() {
    // From the specification read literally (model 1.2.0, docs/model.md §11), so the test does
    // not move when the defaults do.
    let mut truth = ModelOptions::model_1_2();
    Parameter::FrictionRatio.set(&mut truth, 1.8);
    Parameter::PouchMass.set(&mut truth, 1.2);
    let obs = Observations {
        observations: vec![
            synthetic("III high", common::design_iii(), 157.0, 163.0, &truth),
            synthetic("III low", common::design_iii(), 130.0, 135.0, &truth),
            synthetic("I", common::design_i(), 140.0, 170.0, &truth),
        ],
    };
    obs.validate().unwrap();
    let base = ModelOptions::model_1_2();
    let start = calibrate::cost(
        &obs.observations.iter().flat_map(|o| calibrate::residuals(o, &base, Reading::LowerLeft)).collect::<Vec<_>>(),
    );
    let fit = calibrate::fit(&obs, &base, &[Parameter::FrictionRatio, Parameter::PouchMass], Reading::LowerLeft, 3, 7)
        .unwrap();
    let got: Vec<f64> = fit.parameters.iter().map(|p| p.value).collect();
    assert!(start > 100.0, "the defaults should not already fit (cost {start})");
    assert!(fit.cost < 1e-2, "cost {} at {got:?}", fit.cost);
    assert!((got[0] - 1.8).abs() < 0.02 && (got[1] - 1.2).abs() < 0.02, "recovered {got:?}");
    // Exact synthetic data: the uncertainties are small and finite.
    for p in &fit.parameters {
        let s = p.sigma.expect("identifiable");
        assert!(s.is_finite() && s < 0.05, "{}: σ = {s}", p.name);
    }
}

#[test]
fn the_same_seed_gives_the_same_fit() {
    // 0.5 g lies where this figure varies smoothly with the pouch mass; from about 0.8 g to
    // 1.7 g the anchor hands over within the cycle and the tangent change jumps.
    let truth = ModelOptions { pouch_mass_g: 0.5, ..ModelOptions::model_1_2() };
    let obs = Observations { observations: vec![synthetic("III low", common::design_iii(), 130.0, 135.0, &truth)] };
    let a =
        calibrate::fit(&obs, &ModelOptions::model_1_2(), &[Parameter::PouchMass], Reading::LowerLeft, 2, 3).unwrap();
    let b =
        calibrate::fit(&obs, &ModelOptions::model_1_2(), &[Parameter::PouchMass], Reading::LowerLeft, 2, 3).unwrap();
    assert_eq!(a.parameters, b.parameters);
    assert!((a.parameters[0].value - 0.5).abs() < 0.01, "{:?} cost {}", a.parameters, a.cost);
}

#[test]
fn the_public_measurements_parse_and_their_residuals_are_the_models_figures() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/calibration/paper.json")).unwrap();
    let obs: Observations = origami_crawl::io::parse(&text).unwrap();
    obs.validate().unwrap();
    assert_eq!(obs.observations.len(), 4);
    // Each step residual is (model − seen)/σ, the model's figure the mean step of cycles 1..
    // of a fresh run: recomputed here without the calibration code.
    let options = ModelOptions::model_1_2();
    for o in &obs.observations {
        let Some(seen) = o.step_mm else { continue };
        let run = run_schedule(&FlatSheet::new(&o.design).unwrap(), &options, &o.schedule, false).unwrap();
        let later = &run.cycles[1..];
        let model = later.iter().map(|c| c.step_mm).sum::<f64>() / later.len() as f64;
        let r = calibrate::residuals(o, &options, Reading::LowerLeft);
        let step = r.iter().find(|r| r.quantity == "step_mm").expect("a step residual");
        assert!(
            (step.residual - (model - seen.value) / seen.sigma).abs() < 1e-12,
            "{}: {step:?} vs model {model}",
            o.name
        );
    }
    // The specification's own options (model 1.2.0) misfit the paper; fitting the friction ratio
    // alone improves that by a clear margin, and every residual stays finite.
    let before = calibrate::fit(&obs, &options, &[], Reading::LowerLeft, 1, 1).unwrap();
    let after = calibrate::fit(&obs, &options, &[Parameter::FrictionRatio], Reading::LowerLeft, 2, 1).unwrap();
    assert!(after.cost < 0.8 * before.cost, "{} vs {}", after.cost, before.cost);
    for r in &after.residuals {
        assert!(r.residual.is_finite() && r.model.is_none_or(f64::is_finite), "{r:?}");
    }
}

#[test]
fn readings_transform_the_design_as_named() {
    let d = common::design_iii();
    assert_eq!(Reading::LowerLeft.apply(&d), d);
    assert_eq!(Reading::UpperRight.apply(&d).x_v, 90.0 - 27.0);
    assert_eq!(Reading::UpperRight.apply(&d).y_v, 135.0 - 36.0);
    assert_eq!(Reading::LowerLeftClockwise.apply(&d).theta_v, 300.0);
}

#[test]
fn bad_measurement_files_name_the_field() {
    let o = synthetic("x", common::design_iii(), 130.0, 135.0, &ModelOptions::default());
    let mut bad = o.clone();
    bad.step_mm = Some(Measured { value: 1.0, sigma: 0.0 });
    let e = Observations { observations: vec![bad] }.validate().unwrap_err();
    assert_eq!(e.path, "observations[0].step_mm.sigma");
    let mut bad = o.clone();
    bad.cycles = Some(vec![5]);
    assert_eq!(Observations { observations: vec![bad] }.validate().unwrap_err().path, "observations[0].cycles");
    let e = Observations { observations: vec![o.clone(), o] }.validate().unwrap_err();
    assert_eq!(e.path, "observations[1].name");
}

#[test]
fn cross_validation_recovers_known_parameters_and_prefers_the_true_model() {
    use origami_crawl::calibrate::cross::{Candidate, assess};
    use origami_crawl::{AnchorRule, InflationRule};
    // The truth: the max-friction anchor rule with a friction ratio of 1.5, observed on three
    // designs (Design III in two windows).
    let mut truth = ModelOptions { anchor_rule: AnchorRule::MaxFriction, ..ModelOptions::model_1_2() };
    Parameter::FrictionRatio.set(&mut truth, 1.5);
    let obs = Observations {
        observations: vec![
            synthetic("III high", common::design_iii(), 157.0, 163.0, &truth),
            synthetic("III low", common::design_iii(), 130.0, 135.0, &truth),
            synthetic("I", common::design_i(), 140.0, 170.0, &truth),
            synthetic("II", common::design_ii(), 150.0, 180.0, &truth),
        ],
    };
    assert_eq!(calibrate::cross::folds(&obs).len(), 3, "Design III's two windows are one fold");
    let spec = ModelOptions::model_1_2();
    let candidate = |name: &str, anchor_rule, inflation, fitted: Vec<Parameter>| Candidate {
        name: name.into(),
        options: ModelOptions { anchor_rule, inflation, ..spec.clone() },
        reading: Reading::LowerLeft,
        fitted,
    };
    let friction = vec![Parameter::FrictionRatio];
    let candidates = [
        candidate("true rule, fitted", AnchorRule::MaxFriction, InflationRule::Inertial, friction.clone()),
        candidate("model 1.2.0 defaults", AnchorRule::MinDissipation, InflationRule::Inertial, vec![]),
        candidate("other rule, fitted", AnchorRule::MinDissipation, InflationRule::Inertial, friction.clone()),
        candidate("other inflation, fitted", AnchorRule::MaxFriction, InflationRule::QuasiStatic, friction),
    ];
    let assessed: Vec<_> = candidates.iter().map(|c| assess(&obs, c, 2, 5, &|| {})).collect();
    let truth_fit = &assessed[0];
    // Fitted on all, and fitted on each fold, it finds the ratio; what it predicts for the
    // design it did not see is right.
    assert!((truth_fit.fit.parameters[0].value - 1.5).abs() < 0.02, "{:?}", truth_fit.fit.parameters);
    for fold in &truth_fit.folds {
        assert!((fold.parameters[0].value - 1.5).abs() < 0.05, "{:?}", fold);
    }
    assert!(truth_fit.cross_validated_cost < 1.0, "{}", truth_fit.cross_validated_cost);
    for other in &assessed[1..] {
        assert!(
            other.cross_validated_cost > 10.0 * truth_fit.cross_validated_cost.max(0.1),
            "{}: {}",
            other.candidate.name,
            other.cross_validated_cost
        );
    }
    assert_eq!(calibrate::cross::adopt(&assessed), 0);
}
