//! The files an inverse-design answer comes with, made from its result document (fresh or
//! cached) so that the CLI's output directory and the API's downloads are the same files:
//! `path.svg`, `pattern.svg` and `design.fold`.

use super::fold::fold_file;
use super::svg::{Placement, StartPose, path_svg, pattern_svg, track_svg};
use crate::inverse::{Job, PathError};
use crate::model::design::Design;
use crate::model::design::PointId;
use crate::model::schedule::{Runner, Schedule};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use serde::Deserialize;

/// The parts of a result document the files are drawn from; made only by [`Answer::of`], which
/// checks that its design makes a sheet.
#[derive(Clone, Debug)]
pub struct Answer {
    pub design: Design,
    pub schedule: Schedule,
    pub predicted: Predicted,
    pub error: PathError,
    pub met: bool,
    pub verdict: String,
    pub robust: Option<Robust>,
    /// The design's sheet, as `of` made it.
    sheet: FlatSheet,
}

/// A result document as it reads, before its design is checked.
#[derive(Deserialize)]
struct Document {
    design: Design,
    schedule: Schedule,
    predicted: Predicted,
    error: PathError,
    met: bool,
    #[serde(default)]
    verdict: String,
    #[serde(default)]
    robust: Option<Robust>,
}

/// The worst scenario of a result document.
#[derive(Clone, Debug, Deserialize)]
pub struct Robust {
    pub worst_mm: f64,
    pub worst_label: String,
    pub worst_path: Vec<[f64; 2]>,
}

#[derive(Clone, Debug, Deserialize)]
pub struct Predicted {
    pub path: Vec<[f64; 2]>,
}

impl Answer {
    /// Reads the parts of a result document (as `optimise` prints it).
    pub fn of(doc: &serde_json::Value) -> Result<Answer, String> {
        let d: Document = serde_json::from_value(doc.clone()).map_err(|e| format!("not a result document: {e}"))?;
        let sheet = FlatSheet::new(&d.design).map_err(|e| format!("result design: {e}"))?;
        Ok(Answer {
            design: d.design,
            schedule: d.schedule,
            predicted: d.predicted,
            error: d.error,
            met: d.met,
            verdict: d.verdict,
            robust: d.robust,
            sheet,
        })
    }

    /// A closed-loop run of this answer: the target, the closed loop (re-plans marked) and the
    /// open loop in the same world, with the sheet at its start.
    pub fn track_svg(&self, job: &Job, t: &crate::inverse::track::Tracked) -> String {
        let xy = |p: &[[f64; 2]]| -> Vec<Vector2<f64>> { p.iter().map(|p| Vector2::new(p[0], p[1])).collect() };
        let replans: Vec<usize> = t.replans.iter().map(|r| r.cycles_done as usize).collect();
        let judged = |e: &Option<PathError>| e.map_or("cannot run".to_string(), |e| format!("{:.2} mm", e.judged_mm()));
        let caption = vec![format!(
            "Closed loop {} against open loop {} (tolerance {} mm), {} re-plans",
            judged(&t.closed_loop_error),
            judged(&t.open_loop_error),
            crate::error::num(job.tolerance_mm),
            t.replans.len()
        )];
        track_svg(
            &xy(&job.target.points),
            &xy(&t.closed_loop),
            &xy(&t.open_loop),
            &replans,
            Some(&self.start_pose(job)),
            &caption,
        )
    }

    /// The target, the predicted path (segment switches marked), the worst scenario's path and
    /// the sheet at its start.
    pub fn path_svg(&self, job: &Job) -> String {
        let xy = |p: &[[f64; 2]]| -> Vec<Vector2<f64>> { p.iter().map(|p| Vector2::new(p[0], p[1])).collect() };
        let target = xy(&job.target.points);
        let predicted = xy(&self.predicted.path);
        let worst = self.robust.as_ref().filter(|r| r.worst_label != "nominal").map(|r| xy(&r.worst_path));
        // Index k of the path is the end of cycle k; a switch is the first cycle of a segment.
        let mut switches = Vec::new();
        let mut at = 0usize;
        for s in self.schedule.segments.iter().rev().skip(1).rev() {
            at += s.cycles as usize;
            switches.push(at);
        }
        let e = &self.error;
        let mut caption = vec![self.verdict.clone()];
        caption.push(format!(
            "Nominal: Hausdorff {:.2} mm (tolerance {} mm), mean {:.2} mm, end {:.2} mm; {} segments, {} cycles",
            e.hausdorff_mm,
            crate::error::num(job.tolerance_mm),
            e.mean_mm,
            e.final_mm,
            self.schedule.segments.len(),
            self.schedule.cycles()
        ));
        if let Some(r) = &self.robust {
            caption.push(format!("Worst scenario: {} ({:.2} mm)", r.worst_label, r.worst_mm));
        }
        let start = self.start_pose(job);
        caption.extend(self.placement(job).words());
        path_svg(&target, &predicted, worst.as_deref(), &switches, Some(&start), &caption)
    }

    /// The sheet at the schedule's start (flat, or folded as a re-plan's starts), in world mm,
    /// and the direction the first cycle of the predicted path moves its COM.
    pub fn start_pose(&self, job: &Job) -> StartPose {
        let runner = Runner::starting(&self.sheet, &job.options, &self.schedule, false);
        let crawler = runner.crawler();
        let corner = |p: PointId| crawler.world(p);
        let com = crawler.com();
        // Under a hundredth of a millimetre the direction is noise.
        let travel = self
            .predicted
            .path
            .get(1)
            .map(|p| Vector2::new(p[0], p[1]) - com)
            .filter(|d| d.norm() > 0.01)
            .map(|d| d.y.atan2(d.x));
        StartPose { outline: PointId::CORNERS.map(corner), com, heading: crawler.pose().phi, travel }
    }

    /// Where the sheet goes on the table and which way it goes, in degrees.
    pub fn placement(&self, job: &Job) -> Placement {
        let start = self.start_pose(job);
        Placement {
            com: [start.com.x, start.com.y],
            heading_deg: start.heading.to_degrees(),
            travel_deg: start.travel.map(f64::to_degrees),
        }
    }

    /// The crease pattern to cut, with its build marks.
    pub fn pattern_svg(&self, job: &Job) -> String {
        pattern_svg(&self.sheet, &job.options, Some(&self.placement(job)))
    }

    /// The FOLD file, its creases folded as at the schedule's lowest β.
    pub fn fold_json(&self) -> String {
        let lowest = self.schedule.segments.iter().map(|s| s.beta_min).fold(180.0, f64::min);
        let fold = fold_file(&self.sheet, lowest);
        serde_json::to_string_pretty(&fold).expect("a FOLD file serialises")
    }
}
