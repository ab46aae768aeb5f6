//! Every public entry point, fed random, extreme and non-finite values: each answers with an
//! error or a finite answer, never a panic, within a work bound. Numbers in answers are
//! checked through the JSON the interfaces print (serde_json writes NaN and ±∞ as null).

mod common;

use nalgebra::Vector2;
use origami_crawl::calibrate::{
    self, ContactChanges, Measured, Observation, Observations, Parameter, Reading, Sense, TurnSense,
};
use origami_crawl::io::documents::{AnalysisOut, SimulationOut};
use origami_crawl::model::contact::{self, ForceError};
use origami_crawl::model::friction::{self, AnchorRule, FrictionLaw};
use origami_crawl::model::options::{AnalysisOptions, EdgeHold, NChangeRule};
use origami_crawl::sweep::{self, Grid};
use origami_crawl::{
    Design, FlatSheet, InflationRule, ModelOptions, PointId, Schedule, Segment, Start, StepRule, analyze,
    analyze_sheet, run_schedule,
};
use proptest::prelude::*;
use serde_json::Value;
use std::time::Instant;

/// Longest any one case may take: no input makes an entry point hang. The slowest accepted
/// inputs here take about a second (0.01° steps under the `least_friction` inflation rule),
/// several on a loaded machine, so the bound is ten ([`common::wall`]). The caps the library
/// enforces on larger inputs are tested where they are defined.
fn timed<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let out = f();
    let took = start.elapsed();
    assert!(took < common::wall(10), "{what} took {took:?}");
    out
}

/// Keys whose value may be null in a document: the optional fields. Anywhere else a null is
/// a number that was not finite.
const MAY_BE_NULL: [&str; 10] =
    ["failure", "failure_cause", "failure_beta", "class", "anchor", "segment", "cycle", "sigma", "model", "note"];

fn assert_no_stray_null(v: &Value, path: &str, may_be_null: &[&str]) {
    match v {
        Value::Null => {
            let key = path.rsplit('.').next().unwrap_or("");
            assert!(may_be_null.contains(&key), "null (a non-finite number?) at {path}");
        }
        Value::Number(n) => assert!(n.as_f64().is_some_and(f64::is_finite), "{path} = {n}"),
        Value::Array(a) => {
            a.iter().enumerate().for_each(|(i, x)| assert_no_stray_null(x, &format!("{path}[{i}]"), may_be_null))
        }
        Value::Object(o) => o.iter().for_each(|(k, x)| assert_no_stray_null(x, &format!("{path}.{k}"), may_be_null)),
        _ => {}
    }
}

/// A sweep record's optional fields: absent for designs that failed or were not analysed
/// (that a valid record has every figure is checked apart).
const RECORD_MAY_BE_NULL: [&str; 12] = [
    "failure",
    "failure_cause",
    "failure_beta",
    "error",
    "class",
    "n_change",
    "n_anchor_change",
    "L_mm",
    "kappa_T_deg",
    "L_min_mm",
    "L_T_mm",
    "alpha_deg",
];

fn json_has_only_finite_numbers(doc: &impl serde::Serialize) {
    assert_no_stray_null(&serde_json::to_value(doc).expect("serialises"), "", &MAY_BE_NULL);
}

// ---- strategies ----

/// Any f64, weighted towards the values that break arithmetic.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308, 1e307, 1e-300, -1e-300, 0.0, -0.0, 5e-324, f64::MAX, f64::MIN, 1.0, -1.0]),
        2 => any::<f64>(),
        3 => -1e3f64..1e3,
    ]
}

/// A value near `typical`, or wild.
fn around(typical: f64) -> impl Strategy<Value = f64> {
    prop_oneof![3 => (0.0f64..2.0).prop_map(move |f| typical * f), 1 => wild(), 1 => Just(typical)]
}

/// Valid designs (random, and at the edges of the ranges), and wild ones.
fn design() -> impl Strategy<Value = Design> {
    let edge = (
        prop::sample::select(vec![1.0, 90.0, 10_000.0]),
        prop::sample::select(vec![1.0, 135.0, 10_000.0]),
        prop::sample::select(vec![
            (1.0, 1.0, 1.0),
            (179.0, 1.0, 1.0),
            (1.0, 178.0, 1.0),
            (100.0, 89.0, 90.0),
            (60.0, 60.0, 60.0),
            (1.0, 89.5, 89.5),
        ]),
        prop::sample::select(vec![-360.0, 0.0, 45.0, 359.999, 360.0]),
        prop::sample::select(vec![1e-300, 1e-12, 0.5, 1.0 - 1e-12, 1.0 - 1e-16]),
        prop::sample::select(vec![1e-300, 1e-9, 0.3, 1.0 - 1e-9]),
    )
        .prop_map(|(b, h, (t1, t2, t3), tv, fx, fy)| Design {
            b,
            h,
            theta1: t1,
            theta2: t2,
            theta3: t3,
            theta_v: tv,
            x_v: fx * b,
            y_v: fy * h,
        });
    let wild_design = (
        around(90.0),
        around(135.0),
        around(100.0),
        around(70.0),
        around(70.0),
        around(90.0),
        around(45.0),
        around(50.0),
    )
        .prop_map(|(b, h, theta1, theta2, theta3, theta_v, x_v, y_v)| Design {
            b,
            h,
            theta1,
            theta2,
            theta3,
            theta_v,
            x_v,
            y_v,
        });
    prop_oneof![3 => common::valid_design(), 1 => edge, 2 => wild_design]
}

fn friction() -> impl Strategy<Value = FrictionLaw> {
    prop_oneof![
        around(0.4).prop_map(|mu| FrictionLaw::Constant { mu }),
        (around(0.4), around(0.25)).prop_map(|(mu0, mu90)| FrictionLaw::Sine { mu0, mu90 }),
        // Tables: sorted and valid, or anything at all (empty, unsorted, NaN, long).
        prop::collection::vec((0.0f64..90.0, 0.05f64..2.0), 1..6).prop_map(|mut rows| {
            rows.sort_by(|a, b| a.0.total_cmp(&b.0));
            rows.dedup_by(|a, b| a.0 == b.0);
            FrictionLaw::Table { points: rows.into_iter().map(|(p, m)| [p, m]).collect() }
        }),
        prop::collection::vec([wild(), wild()], 0..8).prop_map(|points| FrictionLaw::Table { points }),
        Just(FrictionLaw::Table { points: vec![[0.0, 0.4]; 1001] }),
    ]
}

/// Options that validate, far from the defaults: every law and rule, the ends of the ranges.
fn valid_options() -> impl Strategy<Value = ModelOptions> {
    let friction = prop_oneof![
        (0.01f64..10.0).prop_map(|mu| FrictionLaw::Constant { mu }),
        (0.01f64..10.0, 0.01f64..10.0).prop_map(|(mu0, mu90)| FrictionLaw::Sine { mu0, mu90 }),
        Just(FrictionLaw::Table { points: vec![[0.0, 10.0], [1e-9, 1e-3], [90.0, 0.4]] }),
        Just(FrictionLaw::Table { points: vec![[45.0, 0.3]] }),
    ];
    let analysis = (
        prop::sample::select(vec![120.0, 60.0, 179.5, 1e-300]),
        prop::sample::select(vec![5e-3, 0.0, 1e3]),
        prop::sample::select(vec![0.0, 1.0]),
        prop::sample::select(NChangeRule::ALL.to_vec()),
    )
        .prop_map(|(beta_min_deg, straight_kappa_per_mm, no_anchor_max_fraction, n_change_rule)| AnalysisOptions {
            beta_min_deg,
            straight_kappa_per_mm,
            no_anchor_max_fraction,
            n_change_rule,
            ..AnalysisOptions::default()
        });
    (
        friction,
        prop::sample::select(vec![AnchorRule::MinDissipation, AnchorRule::MaxFriction]),
        prop::sample::select(vec![
            InflationRule::Inertial,
            InflationRule::FixedHeading,
            InflationRule::LeastFriction,
            InflationRule::QuasiStatic,
        ]),
        prop::sample::select(vec![0.01, 0.1, 0.5, 0.5, 0.7, 2.0, 10.0]),
        prop::sample::select(vec![3e-4, 1.0, 1e-300]),
        prop::sample::select(vec![0.0, 5.0, 10_000.0, 1e-300]),
        prop::sample::select(vec![0.0, 0.65, 1.0]),
        analysis,
        (any::<bool>(), any::<bool>(), prop::sample::select(EdgeHold::ALL.to_vec())),
        prop::sample::select(vec![0.0, 0.75, -2.0, 10.0]),
        prop::sample::select(vec![StepRule::Midpoint, StepRule::End]),
    )
        .prop_map(
            |(
                friction,
                anchor_rule,
                inflation,
                step_deg,
                areal_density_g_per_mm2,
                pouch_mass_g,
                pouch_position,
                analysis,
                (edge_contacts, vertex_down_fails, edge_hold),
                beta_offset_deg,
                step_rule,
            )| {
                ModelOptions {
                    friction,
                    anchor_rule,
                    inflation,
                    step_deg,
                    areal_density_g_per_mm2,
                    pouch_mass_g,
                    pouch_position,
                    beta_offset_deg,
                    edge_contacts,
                    edge_hold,
                    vertex_down_fails,
                    step_rule,
                    analysis,
                }
            },
        )
}

/// Options that mostly validate, and the defaults with fields replaced by wild values.
fn options() -> impl Strategy<Value = ModelOptions> {
    prop_oneof![1 => Just(ModelOptions::default()), 3 => valid_options(), 2 => wild_options()]
}

/// The defaults with a few fields replaced, each by a typical or a wild value.
fn wild_options() -> impl Strategy<Value = ModelOptions> {
    let step = prop::sample::select(vec![
        1e-300,
        0.001,
        0.009_999,
        0.01,
        0.1,
        0.5,
        0.7,
        2.0,
        10.0,
        10.000_1,
        f64::NAN,
        -0.5,
        f64::INFINITY,
    ]);
    let analysis = (
        prop_oneof![Just(120.0), Just(1e-300), Just(179.999), Just(0.0), Just(180.0), wild()],
        prop_oneof![Just(5e-3), Just(0.0), Just(1e3), wild()],
        prop_oneof![Just(5.0), wild()],
        prop_oneof![Just(0.5), Just(0.0), Just(1.0), wild()],
        prop_oneof![Just(1.0), Just(0.0), wild()],
        prop_oneof![Just(1.0), Just(0.0), Just(1e9), wild()],
    )
        .prop_map(
            |(
                beta_min_deg,
                straight_kappa_per_mm,
                straight_direction_tol_deg,
                no_anchor_max_fraction,
                crawl_min_length_mm,
                min_mode_mm,
            )| AnalysisOptions {
                beta_min_deg,
                straight_kappa_per_mm,
                straight_direction_tol_deg,
                no_anchor_max_fraction,
                crawl_min_length_mm,
                min_mode_mm,
                ..AnalysisOptions::default()
            },
        );
    (
        prop::option::weighted(0.5, friction()),
        prop::sample::select(vec![AnchorRule::MinDissipation, AnchorRule::MaxFriction]),
        prop::sample::select(vec![
            InflationRule::Inertial,
            InflationRule::FixedHeading,
            InflationRule::LeastFriction,
            InflationRule::QuasiStatic,
        ]),
        prop::option::weighted(0.5, step),
        prop::option::weighted(0.2, prop_oneof![Just(1.0), Just(1e-300), Just(0.0), wild()]),
        prop::option::weighted(
            0.3,
            prop_oneof![Just(0.0), Just(5.0), Just(10_000.0), Just(10_000.5), Just(1e-300), wild()],
        ),
        prop::option::weighted(0.3, prop_oneof![Just(0.0), Just(1.0), Just(1.1), wild()]),
        prop::option::weighted(0.2, analysis),
        prop::option::weighted(0.2, prop_oneof![Just(10.0), Just(-10.000_1), Just(f64::NAN), wild()]),
    )
        .prop_map(|(f, anchor_rule, inflation, step, density, pouch, position, analysis, offset)| {
            let d = ModelOptions::default();
            ModelOptions {
                friction: f.unwrap_or(d.friction),
                anchor_rule,
                inflation,
                step_deg: step.unwrap_or(d.step_deg),
                areal_density_g_per_mm2: density.unwrap_or(d.areal_density_g_per_mm2),
                pouch_mass_g: pouch.unwrap_or(d.pouch_mass_g),
                pouch_position: position.unwrap_or(d.pouch_position),
                analysis: analysis.unwrap_or(d.analysis),
                beta_offset_deg: offset.unwrap_or(d.beta_offset_deg),
                ..ModelOptions::default()
            }
        })
}

fn beta() -> impl Strategy<Value = f64> {
    prop_oneof![4 => 0.0f64..180.0, 1 => prop::sample::select(vec![0.0, 180.0, 1e-300, 179.999_999, -1.0, 181.0, f64::NAN, f64::INFINITY])]
}

fn cycles() -> impl Strategy<Value = u32> {
    prop_oneof![4 => 1u32..=3, 1 => prop::sample::select(vec![0, 100_000, 100_001, u32::MAX])]
}

fn start() -> impl Strategy<Value = Option<Start>> {
    let at = (
        around(100.0),
        around(-50.0),
        prop_oneof![around(90.0), Just(3600.0), Just(3600.1)],
        prop::option::weighted(0.5, beta()),
    );
    prop::option::weighted(0.3, at.prop_map(|(x, y, h, beta_deg)| Start { com: [x, y], heading_deg: h, beta_deg }))
}

/// A few segments of any kind, or up to a thousand and one narrow ones.
fn schedule() -> impl Strategy<Value = Schedule> {
    // β pairs in order three times in four (a window), else as drawn.
    let segment = (beta(), beta(), cycles(), 0u8..4).prop_map(|(a, b, cycles, order)| {
        let (beta_min, beta_max) = if order > 0 && a > b { (b, a) } else { (a, b) };
        Segment { beta_min, beta_max, cycles }
    });
    let few = prop::collection::vec(segment, 0..4);
    let many = (995usize..=1001, 100.0f64..179.0).prop_map(|(n, b)| {
        (0..n).map(|k| Segment { beta_min: b - 0.5 * (k % 3) as f64, beta_max: b + 1.0, cycles: 1 }).collect()
    });
    (prop_oneof![4 => few, 1 => many], start()).prop_map(|(segments, start)| Schedule { start, segments })
}

fn vec2() -> impl Strategy<Value = Vector2<f64>> {
    prop_oneof![4 => (-100.0f64..100.0, -100.0f64..100.0).prop_map(|(x, y)| Vector2::new(x, y)), 1 => (wild(), wild()).prop_map(|(x, y)| Vector2::new(x, y))]
}

// ---- checks ----

/// The design's validation and its sheet agree, and a sheet's numbers are finite.
fn check_design(d: &Design) -> Option<FlatSheet> {
    let valid = d.validate();
    let sheet = FlatSheet::new(d);
    assert_eq!(valid.is_ok(), sheet.is_ok(), "{d:?}");
    let sheet = sheet.ok()?;
    assert!(sheet.area().is_finite() && sheet.area() > 0.0, "{d:?}: area {}", sheet.area());
    assert!(sheet.points().iter().all(|p| p.iter().all(|x| x.is_finite())), "{d:?}");
    assert!(
        sheet.panels().iter().all(|p| p.area.is_finite() && p.area >= 0.0 && p.centroid.iter().all(|x| x.is_finite())),
        "{d:?}"
    );
    Some(sheet)
}

fn check_analysis(d: &Design, o: &ModelOptions) {
    let a = timed("analyze", || analyze(d, o));
    let Ok(a) = a else { return };
    json_has_only_finite_numbers(&AnalysisOut::new(d, o, &a));
    for s in &a.steps {
        let numbers = [s.beta, s.pose.x, s.pose.y, s.pose.phi, s.motion.x, s.motion.y, s.motion.phi, s.com.x, s.com.y];
        assert!(
            numbers.iter().chain(&s.normal).chain(&s.mu).chain(&s.cos_psi).all(|x| x.is_finite()),
            "{d:?} {o:?}: step {s:?}"
        );
    }
    assert!(a.report.modes.iter().all(|m| m.length_mm >= 0.0));
}

fn check_run(sheet: &FlatSheet, o: &ModelOptions, schedule: &Schedule) {
    // A schedule the library accepts runs for as many steps as it asks; only ones that stay
    // cheap are run here (the work caps have their own tests).
    let accepted = o.validate().is_ok() && schedule.validate().is_ok();
    let steps = schedule.steps(o);
    if accepted && steps > 400_000 {
        return;
    }
    let record = steps <= 2_000;
    let run = timed("run_schedule", || run_schedule(sheet, o, schedule, record));
    let Ok(run) = run else { return };
    assert!(accepted, "accepted a schedule or options that do not validate: {schedule:?} {o:?}");
    json_has_only_finite_numbers(&SimulationOut::new(sheet.design(), o, &run, record, record));
    assert!(run.cycles.len() as u64 <= schedule.cycles(), "{} cycles of {}", run.cycles.len(), schedule.cycles());
    if run.failure.is_none() {
        assert_eq!(run.cycles.len() as u64, schedule.cycles());
        if record {
            // The fold to a folded start is taken but not recorded.
            let unrecorded = Schedule { segments: Vec::new(), ..schedule.clone() }.steps(o);
            assert_eq!(run.steps.len() as u64, steps - unrecorded);
        }
    }
}

proptest! {
    #![proptest_config(common::seeded(1500, 201))]

    #[test]
    fn designs_validate_and_cut_finite_sheets(d in design()) {
        timed("FlatSheet::new", || check_design(&d));
    }
}

proptest! {
    #![proptest_config(common::seeded(600, 202))]

    #[test]
    fn analyses_are_errors_or_finite(d in design(), o in options()) {
        check_design(&d);
        check_analysis(&d, &o);
        if let Ok(sheet) = FlatSheet::new(&d) {
            let a = timed("analyze_sheet", || analyze_sheet(&sheet, &o));
            prop_assert_eq!(a.is_ok(), o.validate().is_ok());
        }
    }
}

proptest! {
    #![proptest_config(common::seeded(1000, 208))]

    #[test]
    fn runs_are_errors_or_finite(d in design(), o in options(), schedule in schedule()) {
        if let Some(sheet) = check_design(&d) {
            check_run(&sheet, &o, &schedule);
        }
    }
}

/// A tiny observation of one design: its schedule and a few figures, each plausible or wild.
fn observation() -> impl Strategy<Value = Observation> {
    (
        prop::sample::select(common::public_designs().to_vec()),
        (
            prop_oneof![2 => Just(150.0), 2 => Just(157.0), 1 => beta()],
            prop_oneof![2 => Just(170.0), 2 => Just(163.0), 1 => beta()],
            prop_oneof![3 => Just(2u32), 2 => Just(1), 1 => cycles()],
        ),
        prop::option::weighted(
            0.8,
            (around(5.0), prop_oneof![6 => Just(0.5), 1 => Just(0.0), 1 => wild()])
                .prop_map(|(value, sigma)| Measured { value, sigma }),
        ),
        prop::option::of(
            (around(1.0), prop_oneof![6 => Just(0.5), 1 => wild()])
                .prop_map(|(value, sigma)| Measured { value, sigma }),
        ),
        prop::option::of(
            (prop::sample::select(vec![Sense::Left, Sense::Right]), prop_oneof![6 => Just(0.5), 1 => wild()])
                .prop_map(|(value, sigma_deg)| TurnSense { value, sigma_deg }),
        ),
        prop::option::weighted(
            0.3,
            (
                prop::collection::vec(prop_oneof![4 => 100.0f64..180.0, 1 => beta()], 0..3),
                prop_oneof![6 => Just(1.0), 1 => wild()],
            )
                .prop_map(|(beta, sigma)| ContactChanges { beta, sigma }),
        ),
        prop::option::weighted(0.2, prop::collection::vec(0u32..3, 0..3)),
    )
        .prop_map(|(design, (lo, hi, n), step_mm, heading, turn_sense, contact_changes, cycles)| Observation {
            name: "fuzz".into(),
            note: None,
            design,
            schedule: Schedule::single(lo, hi, n),
            segment: 0,
            cycles,
            step_mm,
            heading_change_deg: heading,
            tangent_change_deg: None,
            turn_sense,
            com_path: None,
            contact_changes,
            contacts: None,
        })
}

/// Parameters to fit: mostly distinct, sometimes one twice (an error).
fn parameters() -> impl Strategy<Value = Vec<Parameter>> {
    prop::collection::vec(
        prop::sample::select(vec![
            Parameter::FrictionRatio,
            Parameter::PouchMass,
            Parameter::PouchPosition,
            Parameter::StepDeg,
        ]),
        0..3,
    )
    .prop_map(|mut v| {
        if v.len() == 2 && v[0] != v[1] {
            return v;
        }
        v.dedup();
        v
    })
}

proptest! {
    #![proptest_config(common::seeded(20, 203))]

    #[test]
    fn fits_are_errors_or_finite(o in observation(), base in options(), params in parameters(), restarts in prop::sample::select(vec![0usize, 1, 1, 1, 1, 1, 101]), seed in any::<u64>()) {
        let obs = Observations { observations: vec![o] };
        let fit = timed("calibrate::fit", || calibrate::fit(&obs, &base, &params, Reading::LowerLeft, restarts, seed));
        if let Ok(fit) = fit {
            prop_assert!(fit.cost.is_finite());
            json_has_only_finite_numbers(&fit);
        }
    }
}

proptest! {
    #![proptest_config(common::seeded(3, 204))]

    #[test]
    fn calibrations_are_errors_or_finite(mut o in observation(), params in parameters(), seed in any::<u64>()) {
        // Every alternative runs the schedule hundreds of times: no analysis-based figures.
        o.contact_changes = None;
        let obs = Observations { observations: vec![o] };
        let c = timed("calibrate::calibrate", || calibrate::calibrate(&obs, &ModelOptions::default(), &params, 1, seed, &|| {}));
        if let Ok(c) = c {
            json_has_only_finite_numbers(&c);
        }
    }
}

/// One axis of a grid: typical values, extremes (1e307 among them), repeats, or nothing.
fn axis(typical: Vec<f64>) -> impl Strategy<Value = Vec<f64>> {
    prop_oneof![
        8 => prop::sample::subsequence(typical.clone(), 1..=typical.len().min(3)),
        2 => (prop::sample::subsequence(typical.clone(), 1..=2), prop::sample::select(vec![1e307, -1e307, 0.0, 1e-300, 1e5])).prop_map(|(mut v, x)| { v.push(x); v }),
        1 => prop::collection::vec(wild(), 0..3),
    ]
}

proptest! {
    #![proptest_config(common::seeded(40, 205))]

    #[test]
    fn chunks_analyse_every_design_and_finitely(
        b in axis(vec![90.0, 60.0]),
        h in axis(vec![90.0, 135.0]),
        t1 in axis(vec![110.0, 140.0]),
        t2 in axis(vec![70.0, 100.0]),
        t3 in axis(vec![60.0, 70.0]),
        tv in axis(vec![10.0, 90.0, 250.0]),
        xv in axis(vec![27.0, 45.0]),
        yv in axis(vec![36.0, 50.0]),
        range in prop_oneof![Just((0u64, 64u64)), (0u64..40, 0u64..40), Just((0, u64::MAX)), Just((u64::MAX - 1, u64::MAX)), Just((30, 10))],
    ) {
        let grid = Grid { b, h, theta1: t1, theta2: t2, theta3: t3, theta_v: tv, x_v: xv, y_v: yv };
        let (lo, hi) = range;
        let records = timed("analyze_chunk", || sweep::analyze_chunk(&grid, lo..hi, &ModelOptions::default()));
        let Ok(records) = records else { return Ok(()) };
        prop_assert!(grid.validate().is_ok());
        let end = hi.min(grid.len());
        prop_assert_eq!(records.len() as u64, end.saturating_sub(lo));
        for (k, r) in records.iter().enumerate() {
            prop_assert_eq!(r.index, lo + k as u64);
            assert_no_stray_null(&serde_json::to_value(r).unwrap(), "", &RECORD_MAY_BE_NULL);
            // A valid record has every path figure: none was dropped as not finite.
            if r.valid {
                prop_assert!(r.l_mm.is_some() && r.kappa_t_deg.is_some() && r.l_min_mm.is_some() && r.l_t_mm.is_some() && r.alpha_deg.is_some(), "{r:?}");
            }
        }
    }
}

/// Text that is nearly a document: a valid one with a value, a key or a few bytes replaced.
fn near_json(valid: &'static str) -> impl Strategy<Value = String> {
    let replacement = prop::sample::select(vec![
        "NaN",
        "Infinity",
        "-Infinity",
        "1e309",
        "-1e309",
        "1e-400",
        "null",
        "\"x\"",
        "[]",
        "{}",
        "-0",
        "18446744073709551616",
        "4294967296",
        "-1",
        "1e308",
        "true",
        "0.0000000000000000000000000001",
        "\"\\ud800\"",
        "",
    ]);
    prop_oneof![
        (0usize..valid.len(), 0usize..8, replacement).prop_map(move |(at, len, with)| {
            let at = (0..=at).rev().find(|&i| valid.is_char_boundary(i)).unwrap_or(0);
            let end = (at + len..=valid.len()).find(|&i| valid.is_char_boundary(i)).unwrap_or(valid.len());
            format!("{}{}{}", &valid[..at], with, &valid[end..])
        }),
        Just(valid.to_string()),
        Just(valid.repeat(2)),
        "\\PC{0,200}",
    ]
}

const DESIGN: &str = r#"{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36}"#;
const SCHEDULE: &str =
    r#"{"start":{"com":[1,2],"heading_deg":3},"segments":[{"beta_min":157,"beta_max":163,"cycles":2}]}"#;
const OPTIONS: &str = r#"{"friction":{"kind":"table","points":[[0,0.4],[90,0.2]]},"step_deg":0.5,"pouch_mass_g":1,"analysis":{"beta_min_deg":120}}"#;
const GRID: &str =
    r#"{"b":[90],"h":[135],"theta1":[140],"theta2":[100],"theta3":[60],"theta_v":[60],"x_v":[27],"y_v":[36]}"#;
const OBSERVATIONS: &str = r#"{"observations":[{"name":"a","design":{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36},"schedule":{"segments":[{"beta_min":157,"beta_max":163,"cycles":2}]},"step_mm":{"value":7,"sigma":1}}]}"#;

/// Parses as T; an error is one short line; what parses also validates without a panic.
fn parse_one<T: serde::de::DeserializeOwned>(text: &[u8], validate: impl Fn(&T)) {
    match origami_crawl::io::parse_bytes::<T>(text) {
        Ok(v) => validate(&v),
        Err(e) => {
            let line = e.to_string();
            assert!(line.len() < 600 && !line.contains('\n'), "{} characters: {line:?}", line.len());
        }
    }
}

fn parse_all(text: &[u8]) {
    parse_one::<Design>(text, |d| {
        check_design(d);
    });
    parse_one::<Schedule>(text, |s| {
        let _ = s.validate();
        let _ = s.steps(&ModelOptions::default());
    });
    parse_one::<ModelOptions>(text, |o| {
        let _ = o.validate();
    });
    parse_one::<Grid>(text, |g| {
        let _ = g.validate();
        let _ = g.design(0);
    });
    parse_one::<Observations>(text, |o| {
        let _ = o.validate();
    });
}

proptest! {
    #![proptest_config(common::seeded(1500, 206))]

    #[test]
    fn documents_parse_or_are_refused(
        text in prop_oneof![near_json(DESIGN), near_json(SCHEDULE), near_json(OPTIONS), near_json(GRID), near_json(OBSERVATIONS)],
        bytes in prop::collection::vec(any::<u8>(), 0..64),
    ) {
        timed("parse", || {
            parse_all(text.as_bytes());
            parse_all(&bytes);
        });
    }
}

#[test]
fn huge_documents_are_refused_quickly() {
    // A long key, a long string, deep nesting, a long array: errors, each one short line.
    let long = "x".repeat(1 << 20);
    let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    let many = format!(
        r#"{{"b":[{}1],"h":[1],"theta1":[1],"theta2":[1],"theta3":[1],"theta_v":[1],"x_v":[1],"y_v":[1]}}"#,
        "1,".repeat(200_000)
    );
    for text in [format!(r#"{{"{long}":1}}"#), format!(r#"{{"b":"{long}"}}"#), deep, many] {
        timed("parse", || parse_all(text.as_bytes()));
    }
}

proptest! {
    #![proptest_config(common::seeded(3000, 207))]

    #[test]
    fn normal_forces_are_errors_or_finite(q in prop::collection::vec(vec2(), 0..20), com in vec2(), weight in prop_oneof![Just(1.0), 0.0f64..100.0, wild()], n_out in 0usize..20) {
        let mut out = vec![0.0; n_out];
        let r = timed("normal_forces", || contact::normal_forces(&q, com, weight, &mut out));
        let n = q.len().min(n_out);
        match r {
            Ok(status) => {
                prop_assert!(status.converged() && status.residual().is_finite());
                prop_assert!(out[..n].iter().all(|x| x.is_finite()), "{out:?}");
                // Shares of the weight, which sum to one (for a weight that is not subnormal:
                // its forces may round to nothing).
                if weight >= 1e-300 {
                    let total: f64 = out[..n].iter().map(|x| x / weight).sum();
                    prop_assert!(out[..n].iter().all(|x| *x >= 0.0) && (total - 1.0).abs() <= 1e-6, "{out:?} for W {weight}");
                }
            }
            Err(ForceError::NotConverged(s)) => prop_assert!(!s.converged()),
            Err(_) => {}
        }
    }

    #[test]
    fn step_solvers_are_unconverged_or_finite(
        r in prop::collection::vec(vec2(), 0..20),
        d in prop::collection::vec(vec2(), 0..20),
        w in prop::collection::vec(prop_oneof![4 => 0.0f64..20.0, 1 => wild()], 0..20),
        rule in prop::sample::select(vec![AnchorRule::MinDissipation, AnchorRule::MaxFriction]),
        hint in prop_oneof![Just(None), Just(Some(None)), (0usize..25).prop_map(|k| Some(Some(k)))],
        body in prop::collection::vec(0u8..20, 0..20),
    ) {
        for slip in [timed("solve_step", || friction::solve_step(rule, &r, &d, &w, &body, hint)), timed("min_dissipation", || friction::min_dissipation(&r, &d, &w))] {
            let n = r.len().min(d.len()).min(w.len());
            prop_assert!(slip.anchor.is_none_or(|k| k < n), "{slip:?}");
            if slip.status.converged() {
                prop_assert!(slip.dt.iter().all(|x| x.is_finite()) && slip.dphi.is_finite() && slip.dissipation.is_finite(), "{slip:?}");
            }
        }
    }

    #[test]
    fn hulls_are_made_of_their_points(pts in prop::collection::vec((0usize..9, vec2()), 0..20)) {
        let mut pts: Vec<(PointId, Vector2<f64>)> = pts.into_iter().map(|(i, p)| (PointId::from_index(i), p)).collect();
        let before = pts.clone();
        let (hull, len) = timed("convex_hull_2d", || contact::convex_hull_2d(&mut pts));
        prop_assert!(len <= before.len().min(9));
        for h in &hull[..len] {
            prop_assert!(before.iter().any(|p| p.0 == h.0 && (p.1 == h.1 || (p.1.x.is_nan() || p.1.y.is_nan()))));
        }
    }
}
