//! Closed-loop re-planning: the fit recovers a known table and pouch, a re-plan at nominal keeps
//! the plan in hand, and the simulated experiment is deterministic and closes the loop.

mod common;

use common::{design_ii, sample, seeded, valid_design};
use origami_crawl::inverse::Job;
use origami_crawl::inverse::replan::{Following, Observation, RunLog, fit, replan};
use origami_crawl::inverse::robust::scaled_friction;
use origami_crawl::inverse::search::Meter;
use origami_crawl::inverse::target::{Polyline, hausdorff_of};
use origami_crawl::model::schedule::{Run, Runner};
use origami_crawl::{Design, FlatSheet, ModelOptions, Schedule};
use nalgebra::Vector2;
use proptest::prelude::*;
use std::sync::atomic::AtomicBool;

fn run(design: &Design, options: &ModelOptions, schedule: &Schedule) -> Run {
    let sheet = FlatSheet::new(design).unwrap();
    let mut runner = Runner::new(&sheet, options, schedule.start_pose(&sheet, options), false);
    for s in &schedule.segments {
        runner.segment(s);
    }
    runner.into_run()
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

#[test]
#[ignore]
fn explore_fit() {
    let cancel = AtomicBool::new(false);
    let designs: Vec<Design> = sample(valid_design(), 60, 7);
    let schedule = Schedule::single(140.0, 175.0, 10);
    for d in designs {
        let nominal = run(&d, &ModelOptions::default(), &schedule);
        if nominal.failure.is_some() || nominal.cycles.iter().map(|c| c.step_mm).sum::<f64>() < 10.0 {
            continue;
        }
        for (f, b) in [(0.8, 0.75), (1.2, -0.5), (0.9, 0.0)] {
            let world = run(&d, &truth(f, b), &schedule);
            if world.failure.is_some() {
                continue;
            }
            let log = RunLog { executed: schedule.clone(), observed: observe(&world, &[5, 10]), following: None };
            let meter = Meter::new(1_000_000, 60.0, &cancel);
            let sheet = FlatSheet::new(&d).unwrap();
            let t0 = std::time::Instant::now();
            let fitted = fit(&sheet, &ModelOptions::default(), &log, &meter).unwrap();
            let moved = (world.cycles[9].com - nominal.cycles[9].com).norm();
            println!("f {f} b {b}: fit {:.3} {:+.2} residual {:.3} mm, truth moved {:.2} mm, {:.2} s", fitted.friction_ratio, fitted.beta_offset_deg, fitted.residual_mm, moved, t0.elapsed().as_secs_f64());
        }
    }
}

#[test]
#[ignore]
fn explore_periodic() {
    let designs: Vec<Design> = sample(valid_design(), 200, 7);
    let schedule = Schedule::single(140.0, 175.0, 12);
    let mut worst: f64 = 0.0;
    let mut n = 0;
    let mut bad = 0;
    for d in designs {
        let r = run(&d, &ModelOptions::default(), &schedule);
        if r.failure.is_some() { continue; }
        n += 1;
        // body-frame motion of cycle k: rotate (com_k - com_{k-1}) by -heading_{k-1}
        let rel = |k: usize| {
            let (a, b) = (&r.cycles[k - 1], &r.cycles[k]);
            let d = b.com - a.com;
            let (s, c) = (-a.heading).sin_cos();
            (c * d.x - s * d.y, s * d.x + c * d.y, b.heading - a.heading)
        };
        let m2 = rel(2);
        let mut e: f64 = 0.0;
        for k in 3..12 {
            let m = rel(k);
            e = e.max((m.0 - m2.0).abs()).max((m.1 - m2.1).abs()).max((m.2 - m2.2).abs() * 100.0);
        }
        if e > 1e-6 { bad += 1; println!("{d:?}: {e:.2e}"); }
        worst = worst.max(e);
    }
    println!("{n} designs, {bad} not periodic after cycle 2, worst {worst:.2e}");
}
