//! Inverse design: known answers recovered, the prediction a fresh simulation, the same answer
//! for the same job and seed on any number of threads, the heading turn exact, the cache.

mod common;

use nalgebra::Vector2;
use origami_crawl::inverse::refine::path_of;
use origami_crawl::inverse::{Bounds, Budget, Ending, Job, Scenario, Uncertainty, optimise};
use origami_crawl::io::documents::InverseOut;
use origami_crawl::{Design, FlatSheet, ModelOptions, Schedule, Segment, Start, run_schedule};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A design that crawls straight and turns both ways under the default options.
fn crawler() -> Design {
    Design { b: 90.0, h: 135.0, theta1: 50.0, theta2: 40.0, theta3: 120.0, theta_v: 110.0, x_v: 27.0, y_v: 108.0 }
}

/// Tops that only rise from segment to segment: the moves between them are slow unfolds, which
/// the planner composes exactly (a move down to a lower top it takes as an unfold reversed, an
/// approximation that model 1.3's edge anchors make visible: with the tops 180°, 160°, 170°
/// the recovered path ends 13 mm off).
fn known_schedule() -> Schedule {
    Schedule {
        start: Some(Start::flat([0.0, 0.0], 0.0)),
        segments: vec![
            Segment { beta_min: 130.0, beta_max: 160.0, cycles: 8 },
            Segment { beta_min: 140.0, beta_max: 170.0, cycles: 6 },
            Segment { beta_min: 150.0, beta_max: 180.0, cycles: 6 },
        ],
    }
}

/// The COM path of a known design and schedule, as a target with a 2% tolerance.
fn known_job(design: &Design, schedule: &Schedule) -> Job {
    // A step of 0.1°: at 0.5° this design's path still depends on the step (15 mm at 0.05°),
    // and the fine-step check rightly refuses it.
    let options = ModelOptions { step_deg: 0.1, ..ModelOptions::default() };
    let run = run_schedule(&FlatSheet::new(design).unwrap(), &options, schedule, false).unwrap();
    assert!(run.failure.is_none());
    let points: Vec<[f64; 2]> = path_of(&run).iter().map(|p| [p.x, p.y]).collect();
    let length: f64 = points.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum();
    assert!(length > 100.0, "the known path is {length} mm");
    // The nominal search: this recovers the path the model predicts, not a robust one.
    Job {
        budget: Budget { seconds: Some(120.0), evaluations: 4000 },
        uncertainty: None,
        options,
        ..Job::new(points, 0.02 * length)
    }
}

fn fixed(d: &Design) -> Bounds {
    let f = |v: f64| Some([v, v]);
    Bounds {
        b: f(d.b),
        h: f(d.h),
        theta1: f(d.theta1),
        theta2: f(d.theta2),
        theta3: f(d.theta3),
        theta_v: f(d.theta_v),
        x_v: f(d.x_v),
        y_v: f(d.y_v),
    }
}

fn quiet() -> impl Fn(&origami_crawl::inverse::Progress) + Sync {
    |_| {}
}

#[test]
fn a_known_design_and_schedule_are_recovered_within_the_tolerance() {
    let design = crawler();
    let job = known_job(&design, &known_schedule());
    // The design given: the planner and the exact check alone must follow the path.
    let given = Job { bounds: fixed(&design), ..job.clone() };
    let out = optimise(&given, &[], &quiet(), &AtomicBool::new(false)).unwrap();
    assert!(out.met, "{}: {:?} against tolerance {}", out.verdict(&given), out.verified.error, job.tolerance_mm);
    assert_eq!(out.verified.design, design);
    // Searched for, near the design: some design within the bounds follows it too.
    let near = |v: f64, r: f64| Some([v - r, v + r]);
    let bounds = Bounds {
        theta1: near(design.theta1, 5.0),
        theta2: near(design.theta2, 5.0),
        theta_v: near(design.theta_v, 5.0),
        x_v: near(design.x_v, 3.0),
        ..fixed(&design)
    };
    let searched = optimise(&Job { bounds, ..job.clone() }, &[], &quiet(), &AtomicBool::new(false)).unwrap();
    assert!(
        searched.met,
        "{}: {:?} against tolerance {}",
        searched.verdict(&job),
        searched.verified.error,
        job.tolerance_mm
    );
    assert_eq!(searched.ending, Ending::Met);
}

#[test]
fn the_reported_prediction_is_a_fresh_simulation_of_the_reported_schedule() {
    let job = Job {
        budget: Budget { seconds: Some(120.0), evaluations: 3000 },
        ..Job::new(vec![[0.0, 0.0], [150.0, 0.0], [250.0, 60.0]], 5.0)
    };
    let out = optimise(&job, &[crawler()], &quiet(), &AtomicBool::new(false)).unwrap();
    let v = &out.verified;
    let fresh = run_schedule(&FlatSheet::new(&v.design).unwrap(), &job.options, &v.schedule, false).unwrap();
    // Equal to rounding: the search composes a segment's repeating cycle, simulate steps it.
    let (a, b) = (path_of(&fresh), path_of(&v.run));
    assert_eq!(a.len(), b.len());
    let apart = a.iter().zip(&b).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max);
    assert!(apart < 1e-6, "the reported path lies {apart} mm from a fresh simulation");
    // It starts at the target's first point, and the document says the same.
    assert!((fresh.start_com - Vector2::new(0.0, 0.0)).norm() < 1e-9);
    let doc = serde_json::to_value(InverseOut::new(&job, &out)).unwrap();
    assert_eq!(doc["predicted"]["path"].as_array().unwrap().len(), fresh.cycles.len() + 1);
    assert_eq!(doc["schedule"]["start"]["com"], serde_json::json!([0.0, 0.0]));
    for key in [
        "design",
        "schedule",
        "predicted",
        "error",
        "swept_hausdorff_mm",
        "met",
        "verdict",
        "robust",
        "convergence",
        "fabrication",
        "evaluations",
        "seconds",
        "seed",
        "model_version",
        "cached",
    ] {
        assert!(doc.get(key).is_some(), "{key}");
    }
    // Nominal and the eight corners of the default box, nominal first; the worst named.
    let scenarios = doc["robust"]["scenarios"].as_array().unwrap();
    assert_eq!(scenarios.len(), 9);
    assert_eq!(scenarios[0]["label"], "nominal");
    let worst = doc["robust"]["worst_mm"].as_f64().unwrap();
    // Each scenario's error is its Hausdorff distance, or its end's distance from the target's
    // end where that is larger.
    let judged = |s: &serde_json::Value| {
        s["error"]["hausdorff_mm"]
            .as_f64()
            .unwrap_or(f64::INFINITY)
            .max(s["error"]["final_mm"].as_f64().unwrap_or(f64::INFINITY))
    };
    let most = scenarios.iter().map(judged).fold(0.0, f64::max);
    assert!((worst - most).abs() < 1e-9, "{worst} vs {most}");
    // The swept error is the nominal scenario's, over every step.
    assert_eq!(doc["swept_hausdorff_mm"], scenarios[0]["swept_hausdorff_mm"]);
    assert!(doc["swept_hausdorff_mm"].as_f64().unwrap().is_finite());
    assert_eq!(doc["met"], doc["verdict"].as_str().unwrap().starts_with("Robust"));
}

/// An independent Hausdorff distance: both polylines at 0.25 mm, brute force.
fn hausdorff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let dense = |p: &[[f64; 2]]| -> Vec<[f64; 2]> {
        let mut out = vec![p[0]];
        for w in p.windows(2) {
            let n = ((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) / 0.25).ceil().max(1.0) as usize;
            out.extend((1..=n).map(|k| {
                let t = k as f64 / n as f64;
                [w[0][0] + (w[1][0] - w[0][0]) * t, w[0][1] + (w[1][1] - w[0][1]) * t]
            }));
        }
        out
    };
    let (a, b) = (dense(a), dense(b));
    let one = |x: &[[f64; 2]], y: &[[f64; 2]]| {
        x.iter()
            .map(|p| y.iter().map(|q| (p[0] - q[0]).hypot(p[1] - q[1])).fold(f64::INFINITY, f64::min))
            .fold(0.0, f64::max)
    };
    one(&a, &b).max(one(&b, &a))
}

#[test]
fn a_met_answer_holds_in_every_scenario_and_at_the_fine_step_when_simulated_again() {
    let mut met = 0;
    // A circle of radius 90 too: a closed target, where only the end's distance sees a path
    // that runs on round it.
    let circle: Vec<[f64; 2]> = (0..=48)
        .map(|k| f64::from(k) * std::f64::consts::TAU / 48.0)
        .map(|t| [90.0 * t.sin(), 90.0 * (1.0 - t.cos())])
        .collect();
    for (points, tol) in
        [(vec![[0.0, 0.0], [200.0, 0.0]], 8.0), (vec![[0.0, 0.0], [150.0, 0.0], [220.0, 50.0]], 10.0), (circle, 12.0)]
    {
        let job = Job { budget: Budget { seconds: Some(300.0), evaluations: 6000 }, ..Job::new(points.clone(), tol) };
        let out = optimise(&job, &[], &quiet(), &AtomicBool::new(false)).unwrap();
        if !out.met {
            continue;
        }
        met += 1;
        let v = &out.verified;
        let sheet = FlatSheet::new(&v.design).unwrap();
        let scenarios = origami_crawl::inverse::robust::scenarios(job.uncertainty.as_ref());
        assert_eq!(v.scenarios.len(), scenarios.len());
        let fine = ModelOptions { step_deg: 0.05, ..job.options.clone() };
        let runs = scenarios
            .iter()
            .map(|s| (s.options(&job.options), s.schedule(&v.schedule)))
            .chain([(fine, v.schedule.clone())]);
        for (options, schedule) in runs {
            let run = run_schedule(&sheet, &options, &schedule, false).unwrap();
            assert!(run.failure.is_none(), "{:?}", run.failure);
            let path: Vec<[f64; 2]> = path_of(&run).iter().map(|p| [p.x, p.y]).collect();
            let e = hausdorff(&path, &points);
            // The crate measures at 0.5 mm, this test at 0.25 mm: they agree to a few hundredths.
            assert!(e <= tol + 0.05, "{e} mm > {tol} mm under {:?} {:?}", options.friction, schedule.segments);
            let (end, last) = (path[path.len() - 1], points[points.len() - 1]);
            let off = (end[0] - last[0]).hypot(end[1] - last[1]);
            assert!(
                off <= tol + 1e-9,
                "ends {off} mm from the target's end under {:?} {:?}",
                options.friction,
                schedule.segments
            );
        }
    }
    assert!(met > 0, "no job was met robustly: nothing was checked");
}

#[test]
fn every_returned_design_can_be_made() {
    use proptest::prelude::*;
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig { cases: 6, ..ProptestConfig::default() });
    let job = (20.0..300.0f64, -60.0..60.0f64, 1.0..20.0f64, 0u64..1000).prop_map(|(x, y, tol, seed)| Job {
        budget: Budget { seconds: Some(300.0), evaluations: 3000 },
        seed,
        ..Job::new(vec![[0.0, 0.0], [x, 0.0], [x, y]], tol)
    });
    runner
        .run(&job, |job| {
            let out = optimise(&job, &[], &quiet(), &AtomicBool::new(false)).unwrap();
            let d = out.verified.design;
            let sheet = FlatSheet::new(&d).unwrap();
            let v = sheet.point(origami_crawl::PointId::V);
            for e in [
                origami_crawl::PointId::EA,
                origami_crawl::PointId::EB,
                origami_crawl::PointId::EC,
                origami_crawl::PointId::ED,
            ] {
                prop_assert!((sheet.point(e) - v).norm() >= 10.0 - 1e-9, "crease to {e:?} in {d:?}");
            }
            prop_assert!(d.x_v.min(d.b - d.x_v).min(d.y_v).min(d.h - d.y_v) >= 10.0 - 1e-9, "vertex margin of {d:?}");
            prop_assert!(
                [d.theta1, d.theta2, d.theta3, d.theta4()].iter().all(|t| *t >= 20.0 - 1e-9),
                "sectors of {d:?}"
            );
            Ok(())
        })
        .unwrap();
}

#[test]
fn a_straight_line_is_one_or_two_segments() {
    // Robust by default: the merge keeps a segment only where the answer needs it to stay met.
    let job = Job {
        budget: Budget { seconds: Some(300.0), evaluations: 3000 },
        ..Job::new(vec![[0.0, 0.0], [400.0, 0.0]], 8.0)
    };
    let out = optimise(&job, &[], &quiet(), &AtomicBool::new(false)).unwrap();
    assert!(out.met, "{}", out.verdict(&job));
    assert!(out.verified.schedule.segments.len() <= 2, "{:?}", out.verified.schedule.segments);
}

#[test]
fn a_straight_line_is_crawled_by_a_symmetric_sheet() {
    // A sheet that is its own mirror image goes straight in every scenario. At seed 9 the line
    // was three segments (18, 2 and 1 cycles) until a merge that ends the schedule had its count
    // chosen again.
    for seed in [1, 9] {
        let job = Job {
            seed,
            budget: Budget { seconds: Some(300.0), evaluations: 3000 },
            ..Job::new(vec![[0.0, 0.0], [400.0, 0.0]], 8.0)
        };
        let out = optimise(&job, &[], &quiet(), &AtomicBool::new(false)).unwrap();
        assert!(out.met, "seed {seed}: {}", out.verdict(&job));
        assert!(out.verified.design.is_symmetric(), "seed {seed}: {:?}", out.verified.design);
        assert_eq!(out.verified.schedule.segments.len(), 1, "seed {seed}: {:?}", out.verified.schedule.segments);
    }
}

/// The answer without its time.
fn answer(job: &Job) -> serde_json::Value {
    let out = optimise(job, &[], &quiet(), &AtomicBool::new(false)).unwrap();
    let mut doc = serde_json::to_value(InverseOut::new(job, &out)).unwrap();
    doc.as_object_mut().unwrap().remove("seconds");
    doc
}

/// Runs `f` while two other threads keep the CPU busy.
fn under_load<T>(f: impl FnOnce() -> T) -> T {
    let stop = AtomicBool::new(false);
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| {
                let mut x = 0u64;
                while !stop.load(Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            });
        }
        let out = f();
        stop.store(true, Ordering::Relaxed);
        out
    })
}

#[test]
fn the_same_job_and_seed_give_the_same_answer_on_any_number_of_threads() {
    // A tolerance no design meets, so that the evaluation budget ends the search: the default
    // kind of budget, with no time cap.
    let job = Job {
        budget: Budget { seconds: None, evaluations: 900 },
        seed: 5,
        ..Job::new(vec![[0.0, 0.0], [120.0, 30.0]], 1e-3)
    };
    let pool = |n: usize| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let one = pool(1).install(|| answer(&job));
    let two = under_load(|| pool(2).install(|| answer(&job)));
    assert_eq!(one["ending"], "evaluations");
    assert!(one["capability"]["robust_at_tolerance_mm"].is_number(), "{}", one["capability"]);
    assert_eq!(one, two);
    let other_seed = pool(2).install(|| answer(&Job { seed: 6, ..job.clone() }));
    assert_ne!(one["design"], other_seed["design"], "the seed must matter");
    // The nominal search too.
    let nominal = Job { uncertainty: None, ..job.clone() };
    assert_eq!(pool(1).install(|| answer(&nominal)), under_load(|| pool(2).install(|| answer(&nominal))));
}

/// A path's error as an outside check measures it: the Hausdorff distance at 0.25 mm.
fn outside_error(sheet: &FlatSheet, options: &ModelOptions, schedule: &Schedule, target: &[[f64; 2]]) -> f64 {
    let run = run_schedule(sheet, options, schedule, false).unwrap();
    if run.failure.is_some() {
        return f64::INFINITY;
    }
    let path: Vec<[f64; 2]> = path_of(&run).iter().map(|p| [p.x, p.y]).collect();
    hausdorff(&path, target)
}

/// Every run an outside check makes in a box: the corners, each factor alone, the fine step.
fn box_runs(job: &Job, u: &Uncertainty, schedule: &Schedule) -> Vec<(ModelOptions, Schedule)> {
    let e = u.beta_error_deg;
    let mut scenarios = origami_crawl::inverse::robust::scenarios(Some(u));
    for f in u.friction_ratio {
        scenarios.push(Scenario { friction_ratio: f, ..Scenario::NOMINAL });
    }
    for (dmin, dmax) in [(-e, -e), (-e, e), (e, -e), (e, e)] {
        scenarios.push(Scenario { beta_min_deg: dmin, beta_max_deg: dmax, ..Scenario::NOMINAL });
    }
    let fine = ModelOptions { step_deg: 0.05, ..job.options.clone() };
    scenarios
        .iter()
        .map(|s| (s.options(&job.options), s.schedule(schedule)))
        .chain([(fine, schedule.clone())])
        .collect()
}

#[test]
fn an_answer_says_what_it_would_take_and_its_figures_hold_when_simulated_again() {
    // A right angle: at 8 mm a path may turn its corner at 46.6 mm at most (8 / tan²(22.5°)).
    let points = vec![[0.0, 0.0], [200.0, 0.0], [200.0, -200.0]];
    let job = Job { budget: Budget { seconds: None, evaluations: 3000 }, ..Job::new(points.clone(), 8.0) };
    let out = optimise(&job, &[], &quiet(), &AtomicBool::new(false)).unwrap();
    let c = out.capability.clone().unwrap();
    let bend = c.bend.unwrap();
    assert!(
        (c.needed_radius_mm.unwrap() - 46.63).abs() < 0.01
            && bend.at == [200.0, 0.0]
            && bend.turn_deg == -90.0
            && bend.rest_mm == 200.0,
        "{c:?}"
    );
    assert!(c.tightest_robust_radius_seen_mm.unwrap() <= c.tightest_robust_radius_mm.unwrap_or(f64::INFINITY), "{c:?}");
    let sheet = FlatSheet::new(&out.verified.design).unwrap();
    let v = &out.verified;
    // Robust at its tolerance in the job's box, each factor alone and the fine step included.
    let robust_at = c.robust_at_tolerance_mm.unwrap();
    assert!(robust_at >= v.score, "{robust_at} < {}", v.score);
    for (options, schedule) in box_runs(&job, &job.uncertainty.unwrap(), &v.schedule) {
        let e = outside_error(&sheet, &options, &schedule, &points);
        assert!(e <= robust_at + 0.05, "{e} mm > {robust_at} mm under {:?} {:?}", options.friction, schedule.segments);
    }
    // Within the job's tolerance in its box; a miss says how to meet it.
    if let Some(u) = c.holds_within {
        for (options, schedule) in box_runs(&job, &u, &v.schedule) {
            let e = outside_error(&sheet, &options, &schedule, &points);
            assert!(
                e <= job.tolerance_mm + 0.05,
                "{e} mm under {:?} {:?} in {u:?}",
                options.friction,
                schedule.segments
            );
        }
    }
    assert!(c.holds_within.is_some() || !out.met, "{c:?}");
    if !out.met {
        assert!(c.suggestions.iter().any(|s| s.contains(&format!("A tolerance of {robust_at} mm"))), "{c:?}");
    }
}

#[test]
fn turning_the_start_turns_the_whole_path_about_it() {
    let sheet = FlatSheet::new(&crawler()).unwrap();
    let options = ModelOptions::default();
    let mut schedule = known_schedule();
    let a = path_of(&run_schedule(&sheet, &options, &schedule, false).unwrap());
    schedule.start = Some(Start::flat([0.0, 0.0], 37.0));
    let b = path_of(&run_schedule(&sheet, &options, &schedule, false).unwrap());
    let (s, c) = 37f64.to_radians().sin_cos();
    for (p, q) in a.iter().zip(&b) {
        assert!((Vector2::new(c * p.x - s * p.y, s * p.x + c * p.y) - q).norm() < 1e-8, "{p} turned is not {q}");
    }
}

#[test]
fn a_cancel_ends_the_search_soon_with_the_best_answer_so_far() {
    let job = Job {
        budget: Budget { seconds: Some(300.0), evaluations: 10_000_000 },
        ..Job::new(vec![[0.0, 0.0], [200.0, 0.0], [200.0, 200.0]], 1e-3)
    };
    let cancel = AtomicBool::new(false);
    let answered = AtomicBool::new(false);
    let progress = |p: &origami_crawl::inverse::Progress| {
        if p.best_error_mm.is_some() {
            answered.store(true, Ordering::SeqCst);
        }
    };
    let (out, latency) = std::thread::scope(|scope| {
        let search = scope.spawn(|| optimise(&job, &[crawler()], &progress, &cancel));
        // Cancel a moment after the first answer was checked, in the middle of the search.
        while !answered.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(10));
        }
        std::thread::sleep(Duration::from_millis(300));
        let at = Instant::now();
        cancel.store(true, Ordering::SeqCst);
        let out = search.join().unwrap();
        (out, at.elapsed())
    });
    // The README quotes the measured latency; here only a bound no loaded machine misses.
    assert!(latency < common::wall(5), "took {latency:?} to stop");
    let out = out.expect("an answer was checked before the cancel");
    assert_eq!(out.ending, Ending::Cancelled);
    assert!(!out.met);
}
