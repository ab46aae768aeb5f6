//! Closed-loop tracking over example jobs: each job's answer run in truth worlds off the
//! model (μ90/μ0 ×0.8, ×0.9, ×1.1, ×1.2, each with the pouch 0.75° off), and in worlds
//! farther out (×0.8 and ×1.2 with the pouch 1.0° off, and ×0.85 alone), observed every K
//! cycles with and without noise, open loop beside closed loop.

use crate::inverse::Job;
use crate::inverse::robust::scaled_friction;
use crate::inverse::track::{TrackSpec, track};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::Schedule;
use serde::Serialize;
use std::sync::atomic::AtomicBool;

/// The truth worlds' friction factors and β offset.
pub const TRUTH_RATIOS: [f64; 4] = [0.8, 0.9, 1.1, 1.2];
pub const TRUTH_BETA_OFFSET_DEG: f64 = 0.75;
/// Worlds outside the box, reported apart: (friction factor, β offset). The last is where an
/// S-curve's closed loop once ended 144.5 mm off.
pub const OUTSIDE_WORLDS: [(f64, f64); 3] = [(0.8, 1.0), (1.2, 1.0), (0.85, 0.0)];
pub const NOISES_MM: [f64; 2] = [0.0, 0.5];

#[derive(Clone, Debug, Serialize)]
pub struct TrackRow {
    pub job: String,
    pub tolerance_mm: f64,
    pub truth_friction_ratio: f64,
    pub truth_beta_offset_deg: f64,
    pub noise_mm: f64,
    /// One of [`OUTSIDE_WORLDS`].
    pub outside: bool,
    pub open_mm: Option<f64>,
    pub closed_mm: Option<f64>,
    pub open_met: bool,
    pub closed_met: bool,
    /// How far the world strayed before the first observation (see
    /// [`crate::inverse::track::Tracked::before_first_look_mm`]).
    pub before_first_look_mm: Option<f64>,
    pub replans: usize,
    /// The friction ratio fitted at the re-plan after 10 cycles, and whether the observations
    /// pinned it down.
    pub fitted_ratio_at_10: Option<f64>,
    pub ratio_determined_at_10: Option<bool>,
    pub replan_median_s: Option<f64>,
    pub error: Option<String>,
}

/// The runs in the worlds outside the box.
#[derive(Clone, Debug, Serialize)]
pub struct OutsideReport {
    pub runs: usize,
    pub closed_met: usize,
    pub open_met: usize,
    pub closed_worse_than_open: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct TrackReport {
    pub every: u32,
    /// The runs in the worlds of [`TRUTH_RATIOS`] (the figures below are theirs, but for
    /// `outside`, `replans` and the re-plan times, which count every run).
    pub runs: usize,
    pub closed_met: usize,
    pub open_met: usize,
    /// Runs whose closed loop ends farther off than the open loop by more than the tolerance.
    pub closed_worse_than_open: usize,
    pub outside: OutsideReport,
    /// Runs already off the target by more than the tolerance at the first observation: no
    /// re-plan can meet them, so `runs` less these is the most a controller that runs the first
    /// answer's first K cycles can meet.
    pub off_before_first_look: usize,
    /// Runs without noise with a re-plan at 10 cycles; of them, those whose observations pin
    /// the friction ratio down, and of those, the ones fitted within 0.05 of the truth; and
    /// of all, the ones within 0.05.
    pub fit_at_10: usize,
    pub fit_determined_at_10: usize,
    pub fit_determined_within_0_05: usize,
    pub fit_within_0_05: usize,
    /// Median and 90th percentile of every re-plan's time, seconds.
    pub replan_median_s: f64,
    pub replan_p90_s: f64,
    pub replans: usize,
    pub rows: Vec<TrackRow>,
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Tracks every job's answer (its design and schedule) in every truth world, with each noise.
pub fn run(jobs: &[(String, Job, Design, Schedule)], every: u32, progress: &dyn Fn(&TrackRow)) -> TrackReport {
    let mut rows = Vec::new();
    let mut times = Vec::new();
    let worlds = TRUTH_RATIOS
        .map(|r| (r, TRUTH_BETA_OFFSET_DEG, false))
        .into_iter()
        .chain(OUTSIDE_WORLDS.map(|(r, b)| (r, b, true)));
    let worlds: Vec<(f64, f64, bool)> = worlds.collect();
    for (name, job, design, schedule) in jobs {
        for &(ratio, offset, outside) in &worlds {
            for noise in NOISES_MM {
                let truth = ModelOptions {
                    friction: scaled_friction(&job.options.friction, ratio),
                    beta_offset_deg: offset,
                    ..job.options.clone()
                };
                let spec = TrackSpec { every, noise_mm: noise, seed: 1, replan_seconds: 2.0, seconds: None };
                let mut row = TrackRow {
                    job: name.clone(),
                    tolerance_mm: job.tolerance_mm,
                    truth_friction_ratio: ratio,
                    truth_beta_offset_deg: offset,
                    noise_mm: noise,
                    outside,
                    open_mm: None,
                    closed_mm: None,
                    open_met: false,
                    closed_met: false,
                    before_first_look_mm: None,
                    replans: 0,
                    fitted_ratio_at_10: None,
                    ratio_determined_at_10: None,
                    replan_median_s: None,
                    error: None,
                };
                match track(job, design, schedule, &truth, &spec, &|_| {}, &AtomicBool::new(false)) {
                    Ok(t) => {
                        let mut own: Vec<f64> = t.replans.iter().map(|r| r.seconds).collect();
                        times.extend(own.iter().copied());
                        row.open_mm = t.open_loop_error.map(|e| e.judged_mm());
                        row.closed_mm = t.closed_loop_error.map(|e| e.judged_mm());
                        row.open_met = t.open_met;
                        row.closed_met = t.closed_met;
                        row.before_first_look_mm = t.before_first_look_mm;
                        row.replans = t.replans.len();
                        let at10 = t.replans.iter().find(|r| r.cycles_done == 10);
                        row.fitted_ratio_at_10 = at10.map(|r| r.friction_ratio);
                        row.ratio_determined_at_10 = at10.map(|r| !r.ratio_undetermined);
                        row.replan_median_s = (!own.is_empty()).then(|| quantile(&mut own, 0.5));
                    }
                    Err(e) => row.error = Some(e.to_string()),
                }
                progress(&row);
                rows.push(row);
            }
        }
    }
    let worse = |r: &&&TrackRow| match (r.closed_mm, r.open_mm) {
        (Some(c), Some(o)) => c > o + r.tolerance_mm,
        (None, Some(_)) => true,
        _ => false,
    };
    let (inside, out): (Vec<&TrackRow>, Vec<&TrackRow>) = rows.iter().partition(|r| !r.outside);
    let within = |r: &&TrackRow| r.fitted_ratio_at_10.is_some_and(|f| (f - r.truth_friction_ratio).abs() <= 0.05);
    let at10: Vec<&TrackRow> =
        inside.iter().copied().filter(|r| r.noise_mm == 0.0 && r.fitted_ratio_at_10.is_some()).collect();
    TrackReport {
        every,
        runs: inside.len(),
        closed_met: inside.iter().filter(|r| r.closed_met).count(),
        open_met: inside.iter().filter(|r| r.open_met).count(),
        closed_worse_than_open: inside.iter().filter(worse).count(),
        outside: OutsideReport {
            runs: out.len(),
            closed_met: out.iter().filter(|r| r.closed_met).count(),
            open_met: out.iter().filter(|r| r.open_met).count(),
            closed_worse_than_open: out.iter().filter(worse).count(),
        },
        off_before_first_look: inside
            .iter()
            .filter(|r| r.before_first_look_mm.is_some_and(|d| d > r.tolerance_mm))
            .count(),
        fit_within_0_05: at10.iter().filter(|r| within(r)).count(),
        fit_determined_at_10: at10.iter().filter(|r| r.ratio_determined_at_10 == Some(true)).count(),
        fit_determined_within_0_05: at10.iter().filter(|r| r.ratio_determined_at_10 == Some(true) && within(r)).count(),
        fit_at_10: at10.len(),
        replan_median_s: quantile(&mut times.clone(), 0.5),
        replan_p90_s: quantile(&mut times.clone(), 0.9),
        replans: times.len(),
        rows,
    }
}
