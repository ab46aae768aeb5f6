//! A β window's cycle read off one analysis's steps: what inverse design needs of many windows
//! of one design, without simulating each again.

use super::Analysis;
use crate::math::Pose;
use crate::model::crawl::{Step, beta_deg};
use std::cmp::Ordering;

/// One cycle of a β window composed from an analysis's steps (no new simulation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowCycle {
    /// The cycle's rigid motion in the ground frame at β_max: pose_after = pose_before ∘ motion.
    pub motion: Pose,
    /// COM displacement over the cycle, mm.
    pub step_mm: f64,
    /// Heading change over the cycle, radians (CCW positive).
    pub turn: f64,
    /// The facets at the window's ends agree between the fast fold and the slow unfold, so
    /// the composed cycle is the one a schedule on this window repeats. If false, hysteresis
    /// makes the window's own cycle differ (simulate it).
    pub consistent: bool,
}

impl Analysis {
    /// Composes the cycle of the window [β_min, β_max] (degrees, on the analysis's β grid,
    /// β_max < 180°) from the fast steps inside it and the slow steps inside it.
    pub fn window_cycle(&self, beta_min_deg: f64, beta_max_deg: f64) -> Option<WindowCycle> {
        let (lo, hi) = (beta_min_deg, beta_max_deg);
        if self.report.failure.is_some() || !matches!(lo.partial_cmp(&hi), Some(Ordering::Less)) || hi >= 180.0 {
            return None;
        }
        let (fast, slow) = self.steps.split_at(self.inflation_steps);
        let at = |s: &Step| beta_deg(s.beta);
        let on_grid = |b: f64| fast.iter().any(|s| (at(s) - b).abs() < 1e-9);
        if !on_grid(lo) || !on_grid(hi) {
            return None;
        }
        // Fast steps ending in [lo, hi) start inside the window; slow steps ending in (lo, hi].
        let fast_in: Vec<&Step> = fast.iter().filter(|s| at(s) >= lo - 1e-9 && at(s) < hi - 1e-9).collect();
        let slow_in: Vec<&Step> = slow.iter().filter(|s| at(s) > lo + 1e-9 && at(s) <= hi + 1e-9).collect();
        let start = fast.iter().find(|s| (at(s) - hi).abs() < 1e-9)?;
        let (top, bottom) = (slow_in.last()?, fast_in.last()?);
        let slow_start = slow.iter().rev().find(|s| (at(s) - lo).abs() < 1e-9).map(|s| s.facet);
        let consistent = top.facet == start.facet && slow_start == Some(bottom.facet);
        let motion = fast_in.iter().chain(slow_in.iter()).fold(Pose::default(), |m, s| m.compose(&s.motion));
        // The COM in the ground frame at β_max, before and after.
        let q = start.pose.inverse().apply(start.com);
        let q_after = top.pose.inverse().apply(top.com);
        let step_mm = (motion.apply(q_after) - q).norm();
        Some(WindowCycle { motion, step_mm, turn: motion.phi, consistent })
    }
}
