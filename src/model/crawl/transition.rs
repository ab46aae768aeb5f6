//! Facet changes (docs/model.md §3): a step in which the resting facet changes is located to
//! the change, and the points the two facets share keep their places across it.

use super::{Anchor, Crawler, Failure, Phase, Step};
use crate::math::{Pose, fit_rotation_2d, wrap};
use crate::model::contact::{self, Support};
use crate::model::kinematics::FoldedShape;
use nalgebra::Matrix2;
use std::f64::consts::PI;

/// How closely a facet change inside a step is located, radians: the finest step the options
/// allow (0.01°), so a coarse step places the change where the finest would.
pub const EVENT_TOL: f64 = crate::model::options::STEP_DEG_RANGE.0 * PI / 180.0;
/// Facet changes located inside one step, at most (more are taken as they come).
pub(super) const EVENT_DEPTH: u32 = 4;

impl<'a> Crawler<'a> {
    /// A step in which the resting facet changes, taken in parts: the old facet's motion up to
    /// the change (found by bisection on β to [`EVENT_TOL`]), the change itself over that last
    /// sliver, and the new facet's motion to `beta`. Without it the whole step moves as the
    /// change does, and where in the step the change falls decides the path: an error of the
    /// order of the step. The step is reported as one, a transition, as before.
    pub(super) fn located(
        &mut self,
        beta: f64,
        phase: Phase,
        shape: FoldedShape,
        support: Support,
        step: Step,
        depth: u32,
    ) -> Result<Step, Failure> {
        let from = self.shape.beta;
        let (mut lo, mut hi) = (from, beta);
        while (hi - lo).abs() > EVENT_TOL {
            let mid = 0.5 * (lo + hi);
            let at = FoldedShape::new(self.sheet, &self.mass, mid);
            if !at.is_finite() {
                // Something else happens inside the step: take it whole, as it comes.
                return self.commit(shape, support, step, phase);
            }
            if contact::still_rests(self.sheet, &at, &self.support.facet, self.tol) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let start = self.pose;
        if lo != from {
            let (shape, support, step) = self.preview(lo, phase)?;
            self.commit(shape, support, step, phase)?;
        }
        let (shape, support, step) = self.preview(hi, phase)?;
        let mut last = self.commit(shape, support, step, phase)?;
        if hi != beta {
            let (passed, before) = (last.facet, last.transient);
            let (shape, support, step) = self.preview(beta, phase)?;
            last = if depth > 0 && support.facet.points != self.support.facet.points {
                self.located(beta, phase, shape, support, step, depth - 1)?
            } else {
                self.commit(shape, support, step, phase)?
            };
            last.transient = before.saturating_add(last.transient).saturating_add(u8::from(last.facet != passed));
        }
        last.anchor = Anchor::Transition;
        last.motion = start.motion_to(&last.pose);
        Ok(last)
    }

    /// The facet changed: the points the old and new facets share keep their world places
    /// (a best fit when more than two are shared; with one, the heading is kept; with none,
    /// the COM and heading are kept).
    pub(super) fn reseat(&self, new: &Support) -> (Pose, Matrix2<f64>) {
        let shared = self.support.facet.points.intersection(new.facet.points);
        let pairs = shared.iter().map(|p| (new.q[p.index()], self.world(p)));
        match shared.len() {
            0 => Pose::placing(self.pose.phi, new.com, self.com()),
            1 => {
                let (q, w) = pairs.clone().next().expect("one shared point");
                Pose::placing(self.pose.phi, q, w)
            }
            _ => {
                let ((s, c), qc, wc) = fit_rotation_2d(pairs);
                // Keep the heading continuous: the fit's angle is only known mod 2π.
                let phi = self.pose.phi + wrap(s.atan2(c) - self.pose.phi);
                Pose::placing(phi, qc, wc)
            }
        }
    }
}
