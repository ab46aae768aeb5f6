//! Closed-loop re-planning: a repeating cycle composed is the cycle stepped, the fit recovers a
//! known table and pouch, a re-plan at nominal keeps the plan in hand, bad runs name their
//! field, and the simulated experiment is deterministic and closes the loop.

mod common;

use common::{design_ii, sample, seeded, valid_design};
use nalgebra::Vector2;
use origami_crawl::inverse::Job;
use origami_crawl::inverse::budget::Meter;
use origami_crawl::inverse::refine::{CONVERGENCE_SHARE, path_of};
use origami_crawl::inverse::replan::{FitParameter, Following, Observation, RunLog, after_cycles, fit, replan};
use origami_crawl::inverse::robust::scaled_friction;
use origami_crawl::inverse::target::{HAUSDORFF_STEP_MM, Polyline, hausdorff_of};
use origami_crawl::inverse::track::{TrackSpec, track};
use origami_crawl::model::schedule::{Run, Runner, Segment, Start};
use origami_crawl::{Design, FlatSheet, ModelOptions, Schedule};
use proptest::prelude::*;
use std::sync::atomic::AtomicBool;

fn run_with(design: &Design, options: &ModelOptions, schedule: &Schedule, repeat: bool) -> Run {
    let sheet = FlatSheet::new(design).unwrap();
    let runner = Runner::starting(&sheet, options, schedule, false).tracing_com();
    let runner = if repeat { runner.repeating_cycles() } else { runner };
    runner.run_segments(&schedule.segments)
}

fn run(design: &Design, options: &ModelOptions, schedule: &Schedule) -> Run {
    run_with(design, options, schedule, false)
}

/// The poses of a run at the ends of these cycles.
fn observe(run: &Run, at: &[u32]) -> Vec<Observation> {
    at.iter()
        .map(|&k| {
            let c = &run.cycles[k as usize - 1];
            Observation { cycles_done: k, com: [c.com.x, c.com.y], heading_deg: c.heading.to_degrees() }
        })
        .collect()
}

fn truth(f: f64, offset: f64) -> ModelOptions {
    let base = ModelOptions::default();
    ModelOptions { friction: scaled_friction(&base.friction, f), beta_offset_deg: offset, ..base }
}

/// A job and its stored open-loop answer (the design and schedule of a result document).
fn answered(job: &str, answer: &str) -> (Job, Design, Schedule) {
    let answer: serde_json::Value = serde_json::from_str(answer).unwrap();
    (
        serde_json::from_str(job).unwrap(),
        serde_json::from_value(answer["design"].clone()).unwrap(),
        serde_json::from_value(answer["schedule"].clone()).unwrap(),
    )
}

/// The open-loop answer of examples/jobs/arc.json, as optimise found it.
fn arc() -> (Job, Design, Schedule) {
    answered(include_str!("../examples/jobs/arc.json"), include_str!("fixtures/arc-answer.json"))
}

/// The open-loop answer of examples/jobs/spiral.json, as optimise found it (seed 0).
fn spiral() -> (Job, Design, Schedule) {
    answered(include_str!("../examples/jobs/spiral.json"), include_str!("fixtures/spiral-answer.json"))
}

proptest! {
    #![proptest_config(seeded(24, 16))]

    /// Once a segment's cycle repeats, composing it is stepping it: every cycle end, heading,
    /// failure and swept COM the same to rounding.
    #[test]
    fn repeating_cycles_run_as_stepping_does(d in valid_design(), f in 0.8f64..1.25, b in -1.0f64..1.0) {
        let schedule = Schedule { start: None, segments: vec![
            Segment { beta_min: 140.0, beta_max: 175.0, cycles: 9 },
            Segment { beta_min: 150.0, beta_max: 179.0, cycles: 7 },
            Segment { beta_min: 140.0, beta_max: 175.0, cycles: 6 },
        ] };
        let options = truth(f, b);
        let (exact, fast) = (run(&d, &options, &schedule), run_with(&d, &options, &schedule, true));
        prop_assert_eq!(exact.cycles.len(), fast.cycles.len());
        prop_assert_eq!(exact.failure.map(|f| (f.failure, f.segment, f.cycle)), fast.failure.map(|f| (f.failure, f.segment, f.cycle)));
        for (a, z) in exact.cycles.iter().zip(&fast.cycles) {
            prop_assert!((a.com - z.com).norm() < 1e-6 && (a.heading - z.heading).abs() < 1e-9, "cycle {}: {:?} against {:?}", a.cycle, a.com, z.com);
        }
        prop_assert_eq!(exact.swept.len(), fast.swept.len());
        let worst = exact.swept.iter().zip(&fast.swept).map(|(a, z)| (a - z).norm()).fold(0.0, f64::max);
        prop_assert!(worst < 1e-6, "swept COM off by {worst} mm");
    }
}

/// Designs that crawl at least 10 mm in 10 cycles of 140°–175° at nominal.
fn crawling_design() -> impl Strategy<Value = Design> {
    valid_design().prop_filter("crawls", |d| {
        let r = run(d, &ModelOptions::default(), &Schedule::single(140.0, 175.0, 10));
        r.failure.is_none() && (r.cycles[9].com - r.start_com).norm() > 10.0
    })
}

/// Fits a 10-cycle run of `d` under a known table and pouch, observed at cycles 5 and 10:
/// the fit, and the residual of the job's own options.
fn fit_known(d: &Design, f: f64, b: f64) -> Option<(origami_crawl::inverse::replan::Fit, f64)> {
    let schedule = Schedule::single(140.0, 175.0, 10);
    let world = run(d, &truth(f, b), &schedule);
    if world.failure.is_some() {
        return None;
    }
    let observed = observe(&world, &[5, 10]);
    let nominal = run(d, &ModelOptions::default(), &schedule);
    let unfitted = if nominal.failure.is_some() {
        f64::INFINITY
    } else {
        (observe(&nominal, &[5, 10])
            .iter()
            .zip(&observed)
            .map(|(a, o)| {
                (Vector2::new(a.com[0], a.com[1]) - Vector2::new(o.com[0], o.com[1])).norm_squared()
                    + ((a.heading_deg - o.heading_deg).to_radians() * 0.5 * d.b.hypot(d.h)).powi(2)
            })
            .sum::<f64>()
            / 2.0)
            .sqrt()
    };
    let log = RunLog { executed: schedule, observed, following: None };
    let cancel = AtomicBool::new(false);
    let meter = Meter::new(10_000_000, 60.0, &cancel);
    Some((fit(&FlatSheet::new(d).unwrap(), &ModelOptions::default(), &log, &meter).unwrap(), unfitted))
}

proptest! {
    #![proptest_config(seeded(16, 17))]

    /// Two observations fit both parameters, or one alone where that explains them better; a
    /// fit never explains the poses worse than the job's own options, and once it has found
    /// the truth's basin (the poses to 0.05 mm) every parameter it fitted and the observations
    /// pin down is the truth's to its resolution.
    #[test]
    fn the_fit_recovers_a_known_table_and_pouch(d in crawling_design(), f in 0.8f64..1.25, b in -1.0f64..1.0) {
        let Some((fitted, unfitted)) = fit_known(&d, f, b) else { return Ok(()) };
        let both = vec![FitParameter::FrictionRatio, FitParameter::BetaOffsetDeg];
        prop_assert!(fitted.fitted == both || fitted.fitted.len() == 1, "{:?}", fitted.fitted);
        prop_assert!(fitted.residual_mm <= unfitted + 1e-9, "fitted {} mm, unfitted {unfitted} mm", fitted.residual_mm);
        let pinned = |p: FitParameter| fitted.fitted.contains(&p) && !fitted.undetermined.contains(&p);
        if fitted.residual_mm <= 0.05 {
            if pinned(FitParameter::FrictionRatio) {
                prop_assert!((fitted.friction_ratio - f).abs() <= 0.05, "ratio ×{} against ×{f}", fitted.friction_ratio);
            }
            if pinned(FitParameter::BetaOffsetDeg) {
                prop_assert!((fitted.beta_offset_deg - b).abs() <= 0.25, "offset {}° against {b}°", fitted.beta_offset_deg);
            }
        }
    }
}

/// Over a fixed sample of designs and truths, the fit finds the truth's basin (the poses to
/// 0.05 mm) in most runs (32 of 40 when written; three in four asserted): where a contact starts or stops sticking the basin can be narrower
/// than any grid, and the fit then settles on the best it found (the property above).
#[test]
fn the_fit_finds_the_truth_in_most_runs() {
    let cases = sample((crawling_design(), 0.8f64..1.25, -1.0f64..1.0), 40, 23);
    let found: Vec<bool> =
        cases.iter().filter_map(|(d, f, b)| fit_known(d, *f, *b)).map(|(fit, _)| fit.residual_mm <= 0.05).collect();
    let share = found.iter().filter(|&&x| x).count() as f64 / found.len() as f64;
    assert!(
        found.len() >= 30 && share >= 0.75,
        "{} of {} runs fitted to 0.05 mm",
        found.iter().filter(|&&x| x).count(),
        found.len()
    );
}

/// One observation fits one parameter, the one that explains it: a pouch that is off is not
/// taken for a slicker table. An observation at the start alone fits nothing.
#[test]
fn fewer_observations_fit_fewer_parameters() {
    let schedule = Schedule::single(150.0, 180.0, 10);
    let cancel = AtomicBool::new(false);
    let sheet = FlatSheet::new(&design_ii()).unwrap();
    let meter = Meter::new(10_000_000, 60.0, &cancel);
    let seen_once = |world: &ModelOptions| RunLog {
        executed: schedule.clone(),
        observed: observe(&run(&design_ii(), world, &schedule), &[5]),
        following: None,
    };
    let off = fit(&sheet, &ModelOptions::default(), &seen_once(&truth(1.0, 0.75)), &meter).unwrap();
    assert_eq!(off.fitted, vec![FitParameter::BetaOffsetDeg], "{off:?}");
    assert!(
        (off.beta_offset_deg - 0.75).abs() <= 0.05 && off.friction_ratio == 1.0 && off.residual_mm < 0.05,
        "{off:?}"
    );
    let slick = fit(&sheet, &ModelOptions::default(), &seen_once(&truth(0.8, 0.0)), &meter).unwrap();
    assert_eq!(slick.fitted, vec![FitParameter::FrictionRatio], "{slick:?}");
    assert!(slick.beta_offset_deg == 0.0 && slick.residual_mm < 0.05, "{slick:?}");
    let world = run(&design_ii(), &truth(0.9, 0.5), &schedule);
    let start = Observation { cycles_done: 0, com: [world.start_com.x, world.start_com.y], heading_deg: 0.0 };
    let none = RunLog { executed: schedule, observed: vec![start], following: None };
    let f = fit(&sheet, &ModelOptions::default(), &none, &meter).unwrap();
    assert!(f.fitted.is_empty() && f.friction_ratio == 1.0 && f.beta_offset_deg == 0.0, "{f:?}");
}

/// A parameter the poses cannot tell is the job's own value, not wherever the polish stopped
/// on a flat cost: on this sheet (the figure-eight's) the table's friction ratio moves no pose
/// of these windows, and a fit that read ×0.55 off them steered the next plan by a table the
/// run never showed.
#[test]
fn what_the_poses_cannot_tell_is_the_jobs_own_value() {
    let design = Design {
        b: 90.0,
        h: 124.929_450_630_815_58,
        theta1: 94.975_534_874_412_49,
        theta2: 94.987_777_639_022_6,
        theta3: 75.963_626_579_307_4,
        theta_v: 137.461_588_850_961_48,
        x_v: 44.564_804_694_076_72,
        y_v: 74.959_854_255_936_25,
    };
    let segments = vec![
        Segment { beta_min: 149.0, beta_max: 180.0, cycles: 5 },
        Segment { beta_min: 149.25, beta_max: 178.25, cycles: 14 },
        Segment { beta_min: 162.25, beta_max: 179.25, cycles: 1 },
    ];
    let executed = Schedule { start: Some(Start::flat([0.0, 0.0], 58.86)), segments };
    let world = run(&design, &truth(0.8, 0.75), &executed);
    // The ratio moves nothing here: ×1 runs the same poses.
    let same = run(&design, &truth(1.0, 0.75), &executed);
    assert!(
        world.failure.is_none() && world.cycles.iter().zip(&same.cycles).all(|(a, b)| (a.com - b.com).norm() < 1e-9)
    );
    let log = RunLog { executed, observed: observe(&world, &[5, 10, 15, 20]), following: None };
    let cancel = AtomicBool::new(false);
    let f =
        fit(&FlatSheet::new(&design).unwrap(), &ModelOptions::default(), &log, &Meter::new(10_000_000, 60.0, &cancel))
            .unwrap();
    assert!(f.undetermined.contains(&FitParameter::FrictionRatio) && f.friction_ratio == 1.0, "{f:?}");
    assert!(
        !f.undetermined.contains(&FitParameter::BetaOffsetDeg)
            && (f.beta_offset_deg - 0.75).abs() <= 0.05
            && f.residual_mm < 0.05,
        "{f:?}"
    );
}

/// A long run of many short segments (a closed loop's, re-planned every 5 cycles) is fitted by
/// a search with lines, on its latest stretch if need be: the narrow grid's 0.5° and a short
/// polish from it fitted this pouch 0.5° off for tens of cycles, where the truth is 0.75°.
#[test]
fn a_run_of_many_segments_is_fitted_to_the_truth() {
    let design = Design {
        b: 90.0,
        h: 125.244_374_310_327_6,
        theta1: 94.564_192_188_281_1,
        theta2: 95.476_981_713_063_08,
        theta3: 76.041_665_189_325_13,
        theta_v: 137.140_463_030_627_8,
        x_v: 44.601_840_766_692_16,
        y_v: 76.098_543_879_337,
    };
    let windows = [
        (149.0, 179.0, 5),
        (148.25, 179.25, 6),
        (143.25, 179.25, 3),
        (148.25, 179.25, 6),
        (143.25, 179.25, 2),
        (152.25, 179.25, 1),
        (143.25, 159.25, 2),
        (152.25, 179.25, 1),
        (143.25, 159.25, 4),
        (126.25, 153.25, 4),
        (126.25, 146.25, 1),
    ];
    let segments = windows.iter().map(|&(beta_min, beta_max, cycles)| Segment { beta_min, beta_max, cycles }).collect();
    let executed = Schedule { start: Some(Start::flat([0.0, 0.0], 58.98)), segments };
    let world = run(&design, &truth(0.8, 0.75), &executed);
    assert!(world.failure.is_none() && world.cycles.len() == 35);
    let log = RunLog { executed, observed: observe(&world, &[5, 10, 15, 20, 25, 30, 35]), following: None };
    let cancel = AtomicBool::new(false);
    let f =
        fit(&FlatSheet::new(&design).unwrap(), &ModelOptions::default(), &log, &Meter::new(10_000_000, 60.0, &cancel))
            .unwrap();
    assert!((f.beta_offset_deg - 0.75).abs() <= 0.05 && f.residual_mm < 0.05, "{f:?}");
}

/// A run too long to simulate for every candidate is fitted on its latest stretch, restarted
/// from the pose seen where it begins; the fit says so, and still finds the pouch's offset.
#[test]
fn a_long_run_is_fitted_on_its_latest_stretch() {
    // The arc's sheet and windows (ones the friction ratio moves), in 120 segments of 3 cycles.
    let (_, design, answer) = arc();
    let segments: Vec<Segment> =
        answer.segments.iter().cycle().take(120).map(|s| Segment { cycles: 3, ..*s }).collect();
    let executed = Schedule { start: answer.start, segments };
    let world = run(&design, &truth(0.85, 0.5), &executed);
    assert!(world.failure.is_none() && world.cycles.len() == 360);
    let at: Vec<u32> = (1..=120).map(|k| 3 * k).collect();
    let log = RunLog { executed, observed: observe(&world, &at), following: None };
    let cancel = AtomicBool::new(false);
    let meter = Meter::new(10_000_000, 60.0, &cancel);
    let f = fit(&FlatSheet::new(&design).unwrap(), &ModelOptions::default(), &log, &meter).unwrap();
    let note = f.note.clone().unwrap_or_default();
    assert!(note.contains("looked at cycles") && f.observations < 120, "{f:?}");
    // A short stretch may not pin the ratio down (then it says so); the offset it does.
    assert!(!f.undetermined.contains(&FitParameter::BetaOffsetDeg) && (f.beta_offset_deg - 0.5).abs() <= 0.25, "{f:?}");
    assert!(f.undetermined.contains(&FitParameter::FrictionRatio) || (f.friction_ratio - 0.85).abs() <= 0.05, "{f:?}");
}

/// With the world at nominal, a re-plan after K cycles keeps the plan in hand: the rest of the
/// same schedule, its path the original's to within the fine-step share of the tolerance.
#[test]
fn at_nominal_a_replan_keeps_the_plan_in_hand() {
    keeps_the_plan_in_hand(180.0, None);
    // Seen at the end of a cycle that unfolds to 178°, the sheet is folded: the plan goes on
    // from there, not from a flat sheet put down where the folded one stood.
    keeps_the_plan_in_hand(178.0, Some(178.0));
}

fn keeps_the_plan_in_hand(beta_max: f64, held: Option<f64>) {
    let design = design_ii();
    let plan = Schedule {
        start: Some(Start::flat([0.0, 0.0], 0.0)),
        segments: vec![Segment { beta_min: 150.0, beta_max, cycles: 20 }],
    };
    let nominal = run(&design, &ModelOptions::default(), &plan);
    let path = path_of(&nominal);
    let (start, end) = (path[0], path[path.len() - 1]);
    let mut job = Job::new(vec![[start.x, start.y], [end.x, end.y]], 10.0);
    job.start = Some(origami_crawl::inverse::StartHeading { heading_deg: 0.0 });
    let k = 5;
    let log = RunLog {
        executed: origami_crawl::inverse::replan::first_cycles(&plan, k),
        observed: observe(&nominal, &[k as u32]),
        following: Some(Following { schedule: plan.clone(), from_cycle: 0 }),
    };
    let r = replan(&job, &design, &log, 30.0, &AtomicBool::new(false)).unwrap();
    assert!(r.kept, "a new plan replaced one that holds: {:?}", r.verified.schedule);
    assert!(r.met && !r.reached_end, "{}", origami_crawl::inverse::verdict(&job, &r.verified));
    let seen = log.observed[0];
    assert_eq!(
        r.verified.schedule,
        after_cycles(&plan, k, Start { com: seen.com, heading_deg: seen.heading_deg, beta_deg: held })
    );
    assert_eq!(r.fit.friction_ratio, 1.0);
    assert_eq!(r.fit.beta_offset_deg, 0.0);
    let original = Polyline::new(path[k as usize..].to_vec()).resampled(HAUSDORFF_STEP_MM);
    let replanned = Polyline::new(path_of(&r.verified.run));
    let apart = hausdorff_of(&original, &replanned, HAUSDORFF_STEP_MM);
    assert!(
        apart <= CONVERGENCE_SHARE * job.tolerance_mm,
        "the re-planned path lies {apart:.3} mm from the original's rest"
    );
}

/// A control loop waits on the answer: with too little time and too few evaluations for any
/// plan, and a plan in hand that cannot be judged in time either, a re-plan still answers
/// (standing still, judged), never "no answer".
#[test]
fn a_replan_answers_however_little_it_may_spend() {
    let (mut job, design, plan) = arc();
    job.budget.evaluations = 3;
    let nominal = run(&design, &ModelOptions::default(), &plan);
    let log = RunLog {
        executed: origami_crawl::inverse::replan::first_cycles(&plan, 5),
        observed: observe(&nominal, &[5]),
        following: Some(Following { schedule: plan.clone(), from_cycle: 0 }),
    };
    for seconds in [1e-6, 0.05] {
        let r = replan(&job, &design, &log, seconds, &AtomicBool::new(false))
            .unwrap_or_else(|e| panic!("{seconds} s: {e}"));
        let start = r.verified.schedule.start.expect("the plan starts where the sheet was seen");
        assert_eq!(start.com, log.observed[0].com);
        assert!(r.verified.score.is_finite(), "{seconds} s: an answer judged: {}", r.verified.score);
    }
}

/// A run the design cannot run, observations out of order and one beyond `executed` are each
/// refused, naming the field.
#[test]
fn bad_runs_name_their_field() {
    let (job, design, schedule) = arc();
    let cancel = AtomicBool::new(false);
    let world = run(&design, &ModelOptions::default(), &schedule);
    let seen = observe(&world, &[3, 6]);
    let refused = |log: RunLog, d: &Design| {
        replan(&job, d, &log, 5.0, &cancel).err().map(|e| match e {
            origami_crawl::inverse::InverseError::Invalid(f) => f.path,
            other => format!("not a field error: {other}"),
        })
    };
    let reversed = RunLog { executed: schedule.clone(), observed: vec![seen[1], seen[0]], following: None };
    assert_eq!(refused(reversed, &design).as_deref(), Some("observed[1].cycles_done"));
    let beyond = RunLog {
        executed: origami_crawl::inverse::replan::first_cycles(&schedule, 4),
        observed: seen.clone(),
        following: None,
    };
    assert_eq!(refused(beyond, &design).as_deref(), Some("observed[1].cycles_done"));
    // A design and a deep window it cannot fold through (the first of a fixed sample).
    let deep = Schedule::single(5.0, 180.0, 3);
    let broken = sample(valid_design(), 400, 5)
        .into_iter()
        .find(|d| run(d, &ModelOptions::default(), &deep).failure.is_some())
        .expect("a design that fails");
    let cannot = RunLog {
        executed: deep,
        observed: vec![Observation { cycles_done: 3, com: [0.0, 0.0], heading_deg: 0.0 }],
        following: None,
    };
    assert_eq!(refused(cannot, &broken).as_deref(), Some("executed"));
    // A plan in hand longer than the job lets any of its plans run.
    let long = Following { schedule: Schedule::single(100.0, 180.0, job.cycle_cap() + 1), from_cycle: 0 };
    let past_cap = RunLog { executed: schedule.clone(), observed: seen.clone(), following: Some(long) };
    assert_eq!(refused(past_cap, &design).as_deref(), Some("following.schedule"));
    let none = RunLog { executed: schedule, observed: vec![], following: None };
    assert_eq!(refused(none, &design).as_deref(), Some("observed"));
}

/// A plan in hand as long as the job allows, of wide windows, judged at every step in every
/// scenario: the re-plan still answers within its time (it took 5.3 s of a 0.5 s budget, and
/// 105 MB, when the distance over its millions of points saw no clock).
#[test]
fn a_long_plan_in_hand_is_judged_within_the_replans_time() {
    let (job, design, schedule) = arc();
    let world = run(&design, &ModelOptions::default(), &schedule);
    let executed = origami_crawl::inverse::replan::first_cycles(&schedule, 2);
    let long = Following { schedule: Schedule::single(100.0, 180.0, job.cycle_cap()), from_cycle: 0 };
    let log = RunLog { executed, observed: observe(&world, &[2]), following: Some(long) };
    let t0 = std::time::Instant::now();
    let answer = replan(&job, &design, &log, 0.5, &AtomicBool::new(false)).unwrap();
    assert!(t0.elapsed().as_secs_f64() < 5.0, "{:.1} s", t0.elapsed().as_secs_f64());
    assert_eq!(answer.cycles_done, 2);
}

/// The experiment repeats exactly for a seed, noise and all; in a world off the model the
/// closed loop meets the tolerance where the open loop misses it.
#[test]
fn tracking_is_deterministic_and_closes_the_loop() {
    let (job, design, schedule) = arc();
    let world = truth(0.8, 0.75);
    let cancel = AtomicBool::new(false);
    let spec = TrackSpec { every: 5, noise_mm: 0.5, seed: 3, replan_seconds: 60.0, seconds: None };
    let strip = |t: &origami_crawl::inverse::track::Tracked| {
        let mut v = serde_json::to_value(t).unwrap();
        for r in v["replans"].as_array_mut().unwrap() {
            r["seconds"] = serde_json::Value::Null;
        }
        v
    };
    let heard = std::sync::Mutex::new(Vec::new());
    let a = track(&job, &design, &schedule, &world, &spec, &|p| heard.lock().unwrap().push(p), &cancel).unwrap();
    let b = track(&job, &design, &schedule, &world, &spec, &|_| {}, &cancel).unwrap();
    assert_eq!(strip(&a), strip(&b));
    assert!(!a.replans.is_empty());
    // Every look is reported, the last at the cycles the world ran.
    let heard = heard.into_inner().unwrap();
    assert!(heard.windows(2).all(|w| w[0].cycles_done < w[1].cycles_done), "{heard:?}");
    assert_eq!(heard.last().map(|p| p.cycles_done), Some(a.executed.cycles()));
    let exact =
        track(&job, &design, &schedule, &world, &TrackSpec { noise_mm: 0.0, ..spec }, &|_| {}, &cancel).unwrap();
    let (open, closed) = (exact.open_loop_error.unwrap().hausdorff_mm, exact.closed_loop_error.unwrap().hausdorff_mm);
    assert!(!exact.open_met && open > job.tolerance_mm, "the open loop already meets it: {open:.2} mm");
    assert!(exact.closed_met && closed <= job.tolerance_mm, "closed loop {closed:.2} mm, open {open:.2} mm");
    let v = |p: &[f64; 2]| Vector2::new(p[0], p[1]);
    assert_eq!(v(&exact.closed_loop[0]), v(&exact.open_loop[0]));
    // Up to the first look both loops ran the first answer, and what they strayed there is a
    // floor under the closed loop's error.
    let first = exact.replans[0].cycles_done as usize;
    for (c, o) in exact.closed_loop[..=first].iter().zip(&exact.open_loop[..=first]) {
        assert!((v(c) - v(o)).norm() < 1e-9);
    }
    let floor = exact.before_first_look_mm.expect("observed");
    assert!(floor > 0.0 && floor <= closed, "{floor} against {closed}");
}

/// Where no plan of the rest holds in every scenario centred on the fit, a re-plan runs one that
/// holds at the fit itself, not merely the plan of least worst case: on the spiral's sheet, in
/// a world of friction ×0.9 with the pouch 0.75° off, the first looks find no robust plan, and
/// the closed loop still meets the tolerance (the least worst case drifted 13 mm off).
#[test]
fn with_no_robust_plan_a_replan_runs_what_holds_at_the_fit() {
    let (job, design, schedule) = spiral();
    let spec = TrackSpec { every: 5, noise_mm: 0.0, seed: 1, replan_seconds: 60.0, seconds: None };
    let t = track(&job, &design, &schedule, &truth(0.9, 0.75), &spec, &|_| {}, &AtomicBool::new(false)).unwrap();
    assert!(t.replans.iter().any(|r| r.score_mm > job.tolerance_mm), "every look found a robust plan");
    let closed = t.closed_loop_error.unwrap().judged_mm();
    assert!(t.closed_met && closed <= job.tolerance_mm, "closed loop {closed:.2} mm of {}", job.tolerance_mm);
}

/// Poses the sheet cannot have made (far from anything the fit reaches) are said to be so, in
/// the fit and first in the verdict; poses the fit explains are not.
#[test]
fn poses_the_sheet_cannot_have_made_are_said_to_be_so() {
    let (job, design, schedule) = arc();
    let executed = origami_crawl::inverse::replan::first_cycles(&schedule, 4);
    let world = run(&design, &ModelOptions::default(), &schedule);
    let cancel = AtomicBool::new(false);
    let elsewhere = RunLog {
        executed: executed.clone(),
        observed: vec![Observation { cycles_done: 4, com: [400.0, -300.0], heading_deg: 90.0 }],
        following: None,
    };
    let r = replan(&job, &design, &elsewhere, 2.0, &cancel).unwrap();
    assert!(r.fit.residual_mm > job.tolerance_mm, "{}", r.fit.residual_mm);
    assert!(r.fit.warning.as_deref().is_some_and(|w| w.contains("may not be this sheet's run")), "{:?}", r.fit.warning);
    let outcome = r.outcome(job.seed);
    let doc = origami_crawl::io::documents::ReplanOut::new(&job, &r, &outcome, None);
    assert!(doc.answer.verdict.starts_with("Warning: the poses lie"), "{}", doc.answer.verdict);
    let here = RunLog { executed, observed: observe(&world, &[4]), following: None };
    assert_eq!(replan(&job, &design, &here, 2.0, &cancel).unwrap().fit.warning, None);
}

/// The tracking example ships its poses beside the answer they were recorded against: the
/// poses are `run.json`'s, and the fit on that answer finds the pouch's +0.5° with no warning.
#[test]
fn the_tracking_sample_fits_the_answer_it_was_recorded_against() {
    let read = |name: &str| std::fs::read_to_string(format!("examples/tracking/{name}")).unwrap();
    let answer: serde_json::Value = serde_json::from_str(&read("answer.json")).unwrap();
    let design: Design = serde_json::from_value(answer["design"].clone()).unwrap();
    let log: RunLog = serde_json::from_str(&read("run.json")).unwrap();
    let rows: Vec<Vec<f64>> =
        read("sample.csv").lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let observed: Vec<Vec<f64>> =
        log.observed.iter().map(|o| vec![o.cycles_done as f64, o.com[0], o.com[1], o.heading_deg]).collect();
    assert_eq!(rows, observed, "sample.csv is run.json's poses");
    let cancel = AtomicBool::new(false);
    let fitted =
        fit(&FlatSheet::new(&design).unwrap(), &ModelOptions::default(), &log, &Meter::new(10_000_000, 60.0, &cancel))
            .unwrap();
    assert!(
        (fitted.beta_offset_deg - 0.5).abs() < 0.1 && fitted.residual_mm < 0.1,
        "offset {}°, residual {} mm",
        fitted.beta_offset_deg,
        fitted.residual_mm
    );
    assert_eq!(fitted.warning, None);
}

/// Where the search over both parameters stops in a wrong basin, the search along one finds the
/// truth: an S-curve's sheet in a world at ×0.85 with the pouch on, seen at cycles 5 and 10
/// of what its closed loop ran, was fitted ×1.0 and −2.08°, 5.33 mm off.
#[test]
fn a_fit_of_both_that_misses_a_narrow_basin_falls_back_to_one() {
    let d = Design {
        b: 90.0,
        h: 104.69746312090845,
        theta1: 94.289555699018,
        theta2: 41.604659724832224,
        theta3: 94.97330225388814,
        theta_v: 234.94766361122967,
        x_v: 75.04875503839317,
        y_v: 68.84743337304553,
    };
    let segments = vec![
        Segment { beta_min: 151.0, beta_max: 166.0, cycles: 5 },
        Segment { beta_min: 152.0, beta_max: 159.0, cycles: 5 },
    ];
    let executed = Schedule { start: Some(Start::flat([0.0, 0.0], 137.63957868471977)), segments };
    let observed = observe(&run(&d, &truth(0.85, 0.0), &executed), &[5, 10]);
    let log = RunLog { executed, observed, following: None };
    let cancel = AtomicBool::new(false);
    let fitted =
        fit(&FlatSheet::new(&d).unwrap(), &ModelOptions::default(), &log, &Meter::new(10_000_000, 60.0, &cancel))
            .unwrap();
    assert!(
        fitted.residual_mm <= 0.1 && (fitted.friction_ratio - 0.85).abs() <= 0.02,
        "×{} and {}°, {} mm off",
        fitted.friction_ratio,
        fitted.beta_offset_deg,
        fitted.residual_mm
    );
}
