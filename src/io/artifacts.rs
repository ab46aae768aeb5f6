//! The files an inverse-design answer comes with, made from its result document (fresh or
//! cached) so that the CLI's output directory and the API's downloads are the same files:
//! `path.svg`, `pattern.svg` and `design.fold`.

use super::fold::fold_file;
use super::svg::{path_svg, pattern_svg};
use crate::inverse::{Job, PathError};
use crate::model::design::Design;
use crate::model::schedule::Schedule;
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use serde::Deserialize;

/// The parts of a result document the files are drawn from.
#[derive(Clone, Debug, Deserialize)]
pub struct Answer {
    pub design: Design,
    pub schedule: Schedule,
    pub predicted: Predicted,
    pub error: PathError,
    pub met: bool,
}

#[derive(Clone, Debug, Deserialize)]
pub struct Predicted {
    pub path: Vec<[f64; 2]>,
}

impl Answer {
    /// Reads the parts of a result document (as `optimise` prints it).
    pub fn of(doc: &serde_json::Value) -> Result<Answer, String> {
        let answer: Answer = serde_json::from_value(doc.clone()).map_err(|e| format!("not a result document: {e}"))?;
        FlatSheet::new(&answer.design).map_err(|e| format!("result design: {e}"))?;
        Ok(answer)
    }

    /// The target and the predicted path, segment switches marked.
    pub fn path_svg(&self, job: &Job) -> String {
        let target: Vec<Vector2<f64>> = job.target.points.iter().map(|p| Vector2::new(p[0], p[1])).collect();
        let predicted: Vec<Vector2<f64>> = self.predicted.path.iter().map(|p| Vector2::new(p[0], p[1])).collect();
        // Index k of the path is the end of cycle k; a switch is the first cycle of a segment.
        let mut switches = Vec::new();
        let mut at = 0usize;
        for s in self.schedule.segments.iter().rev().skip(1).rev() {
            at += s.cycles as usize;
            switches.push(at);
        }
        let e = &self.error;
        let caption = format!(
            "Hausdorff {:.2} mm (tolerance {} mm, {}), mean {:.2} mm, end {:.2} mm; {} segments, {} cycles",
            e.hausdorff_mm,
            job.tolerance_mm,
            if self.met { "met" } else { "not met" },
            e.mean_mm,
            e.final_mm,
            self.schedule.segments.len(),
            self.schedule.cycles()
        );
        path_svg(&target, &predicted, &switches, &caption)
    }

    /// The crease pattern to cut.
    pub fn pattern_svg(&self) -> String {
        pattern_svg(&FlatSheet::new(&self.design).expect("checked in Answer::of"))
    }

    /// The FOLD file, its creases folded as at the schedule's lowest β.
    pub fn fold_json(&self) -> String {
        let lowest = self.schedule.segments.iter().map(|s| s.beta_min).fold(180.0, f64::min);
        let fold = fold_file(&FlatSheet::new(&self.design).expect("checked in Answer::of"), lowest, "origami crawler");
        serde_json::to_string_pretty(&fold).expect("a FOLD file serialises")
    }
}
