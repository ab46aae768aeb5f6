//! The job's checks: every field against its range and against the fields it depends on, the
//! error naming the first that is wrong.

use super::{
    Job, MAX_EVALUATIONS, MAX_MIN_SECTOR_DEG, MAX_SECONDS, MAX_SEGMENTS, MAX_TARGET_MM, MAX_TARGET_POINTS,
    MIN_TARGET_LENGTH_MM, default_min_window_deg,
};
use crate::error::{FieldError, in_range, num};
use crate::model::design::LENGTH_RANGE_MM;
use crate::model::options::POUCH_BETA_RANGE_DEG;
use crate::model::schedule::MAX_CYCLES;

impl Job {
    /// Checks every field; the path names the first that is wrong.
    ///
    /// ```
    /// use origami_crawl::inverse::Job;
    /// let job = Job::new(vec![[0.0, 0.0], [300.0, 0.0]], 6.0);
    /// assert!(job.validate().is_ok());
    /// let one_point = Job::new(vec![[0.0, 0.0]], 6.0);
    /// assert_eq!(one_point.validate().unwrap_err().path, "target.points");
    /// ```
    pub fn validate(&self) -> Result<(), FieldError> {
        let points = &self.target.points;
        if points.len() < 2 || points.len() > MAX_TARGET_POINTS {
            return Err(FieldError::new(
                "target.points",
                format!("needs 2 to {MAX_TARGET_POINTS} points (got {})", points.len()),
            ));
        }
        for (i, p) in points.iter().enumerate() {
            for (k, v) in p.iter().enumerate() {
                in_range(&format!("target.points[{i}][{k}]"), *v, -MAX_TARGET_MM, MAX_TARGET_MM, " mm")?;
            }
        }
        let length: f64 = points.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum();
        if !(MIN_TARGET_LENGTH_MM..=MAX_TARGET_MM).contains(&length) {
            return Err(FieldError::new(
                "target.points",
                format!(
                    "the path must be {} to {} mm long (got {})",
                    num(MIN_TARGET_LENGTH_MM),
                    num(MAX_TARGET_MM),
                    num(length)
                ),
            ));
        }
        if let Some(s) = &self.start {
            in_range("start.heading_deg", s.heading_deg, -3600.0, 3600.0, "°")?;
        }
        if !(self.tolerance_mm.is_finite() && self.tolerance_mm > 0.0 && self.tolerance_mm <= MAX_TARGET_MM) {
            return Err(FieldError::new(
                "tolerance_mm",
                format!("must be a finite number in (0, {}] mm (got {})", num(MAX_TARGET_MM), num(self.tolerance_mm)),
            ));
        }
        if let Some(seconds) = self.budget.seconds
            && !(seconds.is_finite() && seconds > 0.0 && seconds <= MAX_SECONDS)
        {
            return Err(FieldError::new(
                "budget.seconds",
                format!("must lie in (0, {}] s (got {})", num(MAX_SECONDS), num(seconds)),
            ));
        }
        if self.budget.evaluations == 0 || self.budget.evaluations > MAX_EVALUATIONS {
            return Err(FieldError::new(
                "budget.evaluations",
                format!("must lie in 1..={MAX_EVALUATIONS} (got {})", self.budget.evaluations),
            ));
        }
        self.bounds.validate().map_err(|e| e.within("bounds"))?;
        let [lo, hi] = self.beta_range;
        let (pouch_lo, pouch_hi) = POUCH_BETA_RANGE_DEG;
        for (k, v) in [lo, hi].into_iter().enumerate() {
            if !(v.is_finite() && (pouch_lo..=pouch_hi).contains(&v)) {
                let why = format!(
                    "must lie in [{}, {}]°, the paper's pouch range, which the model is validated on (got {})",
                    num(pouch_lo),
                    num(pouch_hi),
                    num(v)
                );
                return Err(FieldError::new(format!("beta_range[{k}]"), why));
            }
        }
        if hi - lo < 1.0 {
            return Err(FieldError::new(
                "beta_range",
                format!("must span at least 1° (got [{}, {}])", num(lo), num(hi)),
            ));
        }
        if self.max_segments == 0 || self.max_segments > MAX_SEGMENTS {
            return Err(FieldError::new(
                "max_segments",
                format!("must lie in 1..={MAX_SEGMENTS} (got {})", self.max_segments),
            ));
        }
        if let Some(m) = self.max_cycles
            && (m == 0 || m > MAX_CYCLES)
        {
            return Err(FieldError::new("max_cycles", format!("must lie in 1..={MAX_CYCLES} (got {m})")));
        }
        in_range("min_window_deg", self.min_window_deg, 0.0, 180.0, "°")?;
        if self.min_window_deg > hi - lo {
            // The rule is between the two: blame the one the job wrote (a default is unwritten).
            let (w, range) = (num(self.min_window_deg), format!("[{}, {}]", num(lo), num(hi)));
            return Err(if self.min_window_deg == default_min_window_deg() {
                FieldError::new(
                    "beta_range",
                    format!(
                        "must be at least min_window_deg ({w}°, the narrowest window a schedule may use) wide (got {range}, {}°)",
                        num(hi - lo)
                    ),
                )
            } else {
                FieldError::new(
                    "min_window_deg",
                    format!("must be no more than the width of beta_range {range} ({}°) (got {w})", num(hi - lo)),
                )
            });
        }
        self.options.validate().map_err(|e| e.within("options"))?;
        if self.options.step_deg > hi - lo {
            return Err(FieldError::new("options.step_deg", "must be no more than the width of beta_range"));
        }
        if let Some(u) = &self.uncertainty {
            u.check(self.min_window_deg, self.options.step_deg).map_err(|e| e.within("uncertainty"))?;
        }
        let f = &self.fabrication;
        in_range("fabrication.min_crease_mm", f.min_crease_mm, 0.0, LENGTH_RANGE_MM.1, " mm")?;
        in_range("fabrication.min_vertex_margin_mm", f.min_vertex_margin_mm, 0.0, LENGTH_RANGE_MM.1, " mm")?;
        in_range("fabrication.min_sector_deg", f.min_sector_deg, 0.0, MAX_MIN_SECTOR_DEG, "°")?;
        self.search_bounds().map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::job::{Bounds, Budget, Fabrication, Uncertainty};

    fn job() -> Job {
        Job::new(vec![[0.0, 0.0], [300.0, 0.0]], 6.0)
    }

    #[test]
    fn bad_jobs_name_the_field() {
        let cases: Vec<(Job, &str)> = vec![
            (Job::new(vec![], 6.0), "target.points"),
            (Job::new(vec![[0.0, 0.0]], 6.0), "target.points"),
            (Job::new(vec![[1.0, 1.0], [1.0, 1.0]], 6.0), "target.points"),
            (Job::new(vec![[0.0, 0.0], [f64::NAN, 0.0]], 6.0), "target.points[1][0]"),
            (Job::new(vec![[0.0, 0.0], [f64::INFINITY, 0.0]], 6.0), "target.points[1][0]"),
            (Job { tolerance_mm: 0.0, ..job() }, "tolerance_mm"),
            (Job { tolerance_mm: -1.0, ..job() }, "tolerance_mm"),
            (Job { budget: Budget { seconds: Some(0.0), evaluations: 10 }, ..job() }, "budget.seconds"),
            (Job { budget: Budget { seconds: Some(1e9), evaluations: 10 }, ..job() }, "budget.seconds"),
            (Job { budget: Budget { seconds: Some(f64::NAN), evaluations: 10 }, ..job() }, "budget.seconds"),
            (Job { budget: Budget { seconds: None, evaluations: 0 }, ..job() }, "budget.evaluations"),
            (Job { budget: Budget { seconds: Some(10.0), evaluations: u64::MAX }, ..job() }, "budget.evaluations"),
            (Job { bounds: Bounds { theta1: Some([100.0, 50.0]), ..Bounds::default() }, ..job() }, "bounds.theta1"),
            (Job { bounds: Bounds { theta2: Some([0.0, 50.0]), ..Bounds::default() }, ..job() }, "bounds.theta2[0]"),
            (Job { bounds: Bounds { h: Some([90.0, 1e6]), ..Bounds::default() }, ..job() }, "bounds.h[1]"),
            (Job { beta_range: [-1.0, 180.0], ..job() }, "beta_range[0]"),
            // Below the pouch's range the model was never checked: refused, not answered.
            (Job { beta_range: [10.0, 60.0], ..job() }, "beta_range[0]"),
            (Job { beta_range: [90.0, 170.0], ..job() }, "beta_range[0]"),
            (Job { beta_range: [120.0, 181.0], ..job() }, "beta_range[1]"),
            (Job { beta_range: [150.0, 150.0], ..job() }, "beta_range"),
            (Job { max_segments: 0, ..job() }, "max_segments"),
            (Job { max_cycles: Some(0), ..job() }, "max_cycles"),
            (Job { min_window_deg: 70.0, ..job() }, "min_window_deg"),
            // A range narrower than the default window blames the range the job wrote.
            (Job { beta_range: [150.0, 152.0], ..job() }, "beta_range"),
            (
                Job { uncertainty: Some(Uncertainty { friction_ratio: [1.1, 1.2], beta_error_deg: 0.5 }), ..job() },
                "uncertainty.friction_ratio[0]",
            ),
            (
                Job { uncertainty: Some(Uncertainty { friction_ratio: [0.9, 1.1], beta_error_deg: 2.0 }), ..job() },
                "uncertainty.beta_error_deg",
            ),
            (
                Job { fabrication: Fabrication { min_sector_deg: f64::NAN, ..Fabrication::default() }, ..job() },
                "fabrication.min_sector_deg",
            ),
            (Job { bounds: Bounds { x_v: Some([2.0, 5.0]), ..Bounds::default() }, ..job() }, "bounds.x_v"),
        ];
        for (j, path) in cases {
            let e = j.validate().unwrap_err();
            assert_eq!(e.path, path, "{e}");
        }
        let e = crate::io::parse::<Job>(r#"{"target":{"points":[[0,0],[1,1]]},"tolerance_mm":1,"colour":"red"}"#)
            .unwrap_err();
        assert_eq!(e.path, "colour");
    }
}
