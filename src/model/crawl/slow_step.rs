//! The slow (quasi-static) step (docs/model.md §4): the motion that friction allows on an
//! unchanged facet, re-posed about itself until the linearised problem's correction vanishes.

use super::{Anchor, Crawler, Failure, Step};
use crate::math::{Pose, rotation_2d};
use crate::model::contact::Support;
use crate::model::design::{PointId, PointSet};
use crate::model::friction::{self, AnchorRule};
use crate::model::options::{EdgeHold, StepRule};
use nalgebra::{Matrix2, Vector2};

/// A slow step's contact problem (see [`friction`]); the first `n` entries are used.
#[derive(Clone, Copy, Debug)]
pub struct SlipProblem {
    pub ids: [PointId; 9],
    /// World places of the contacts before the step.
    pub old: [Vector2<f64>; 9],
    /// Positions relative to `reference` and displacements, with the sheet at the trial pose.
    pub r: [Vector2<f64>; 9],
    pub d: [Vector2<f64>; 9],
    /// μN per contact.
    pub w: [f64; 9],
    /// Which contact each belongs to: the position (in this problem) of its first member.
    pub body: [u8; 9],
    pub n: usize,
    pub reference: Vector2<f64>,
}

impl SlipProblem {
    /// The same problem with the sheet at another trial `pose`: only the positions and
    /// displacements move (a slip's passes re-pose it without rebuilding the rest).
    pub(super) fn repose(&mut self, new: &Support, pose: &Pose, now: &Matrix2<f64>) {
        for k in 0..self.n {
            let x = now * new.q[self.ids[k].index()] + pose.translation();
            self.r[k] = x - self.reference;
            self.d[k] = x - self.old[k];
        }
    }
}

impl<'a> Crawler<'a> {
    /// The slow step's problem if the sheet, reshaped to `new`, were placed at `pose`:
    /// contacts relative to the COM, their displacement from their old places, and μN.
    pub fn slip_problem(&self, new: &Support, step: &Step, pose: &Pose) -> SlipProblem {
        self.slip_problem_placed(new, step, (*pose, pose.rotation()))
    }

    /// [`Crawler::slip_problem`] at a pose whose rotation is known.
    pub(super) fn slip_problem_placed(
        &self,
        new: &Support,
        step: &Step,
        (pose, rotation): (Pose, Matrix2<f64>),
    ) -> SlipProblem {
        let mut p = SlipProblem {
            ids: [PointId::V; 9],
            old: [Vector2::zeros(); 9],
            r: [Vector2::zeros(); 9],
            d: [Vector2::zeros(); 9],
            w: [0.0; 9],
            body: [0; 9],
            n: 0,
            reference: self.com(),
        };
        for id in new.facet.points.iter() {
            let (i, k) = (id.index(), p.n);
            p.ids[k] = id;
            p.old[k] = self.place(self.support.q[i]);
            let w = step.mu[i] * step.normal[i];
            p.w[k] = if self.options.step_rule == StepRule::Midpoint { 0.5 * (w + self.last_w[i]) } else { w };
            // Facet points come in index order, so a body's first member is met first.
            let first = PointId::from_index(step.body[i] as usize);
            p.body[k] = p.ids[..=k].iter().position(|q| *q == first).unwrap_or(k) as u8;
            p.n += 1;
        }
        p.repose(new, &pose, &rotation);
        p
    }

    /// A slow step on an unchanged facet: the minimum-dissipation (or max-friction) motion.
    /// The step problem is linear in the rotation, so it is solved again about the motion it
    /// found until the correction vanishes: the result is the finite motion's, whatever the
    /// ground frame's own turning. A solve or a re-posing that does not converge is numerical.
    pub(super) fn slip(
        &self,
        new: &Support,
        step: &Step,
        rule: AnchorRule,
    ) -> Result<((Pose, Matrix2<f64>), Anchor), Failure> {
        // The outcome usually carries over from the last step, and from pass to pass; so does
        // the turn, which makes the first pass's correction small.
        let (mut hint, turn) = match self.last_hold {
            Anchor::Point(_) | Anchor::Body(_) => {
                let a = self.last_hold.points().iter().next();
                (new.facet.points.iter().position(|p| Some(p) == a).map(Some), self.last_turn)
            }
            Anchor::Slipping => (Some(None), self.last_turn),
            _ => (None, 0.0),
        };
        let mut placed = Pose::placing(self.pose.phi + turn, new.com, self.com());
        let mut p = self.slip_problem_placed(new, step, placed);
        let solve = |p: &SlipProblem, hint| {
            let n = p.n;
            let slip = friction::solve_step(rule, &p.r[..n], &p.d[..n], &p.w[..n], &p.body[..n], hint);
            if slip.status.converged() { Ok(slip) } else { Err(Failure::Numerical) }
        };
        for _ in 0..SLIP_PASSES {
            let n = p.n;
            let mut slip = solve(&p, hint)?;
            if let Some(ends) = self.edge_that_cannot_hold(&p, &slip) {
                // Its ends are two contacts for the rest of the step, as without edge contacts.
                p.body[ends.1] = ends.1 as u8;
                slip = solve(&p, None)?;
            }
            hint = Some(slip.anchor);
            let pose = placed.0;
            let phi = pose.phi + slip.dphi;
            let anchor;
            (placed, anchor) = match slip.anchor {
                Some(k) => {
                    let members: PointSet = (0..n).filter(|&j| p.body[j] as usize == k).map(|j| p.ids[j]).collect();
                    let anchor = if members.len() > 1 { Anchor::Body(members) } else { Anchor::Point(p.ids[k]) };
                    (Pose::placing(phi, new.q[p.ids[k].index()], p.old[k]), anchor)
                }
                None => {
                    let c = p.reference;
                    let t = c + rotation_2d(slip.dphi) * (Vector2::new(pose.x, pose.y) - c) + slip.dt;
                    let pose = Pose { x: t.x, y: t.y, phi };
                    ((pose, pose.rotation()), Anchor::Slipping)
                }
            };
            // Each pass applies its correction exactly; what it misses is the curvature of the
            // contacts' circular paths, which the linear problem leaves out, so the corrections
            // shrink geometrically (by up to 0.3 a pass on the paper grid) and what is left after
            // one below 1e-9 rad is smaller still: under 1e-7° a cycle.
            if slip.dphi.abs() < 1e-9 {
                return Ok((placed, anchor));
            }
            p.repose(new, &placed.0, &placed.1);
        }
        Err(Failure::Numerical)
    }

    /// Under [`EdgeHold::Ends`], the ends (first member, other) of the resting edge that `slip`
    /// anchors when Coulomb's law at its ends cannot hold the rest's friction.
    fn edge_that_cannot_hold(&self, p: &SlipProblem, slip: &friction::Slip) -> Option<(usize, usize)> {
        if self.options.edge_hold != EdgeHold::Ends {
            return None;
        }
        let k = slip.anchor?;
        let mut members = (0..p.n).filter(|&j| p.body[j] as usize == k);
        let ends = (members.next()?, members.next()?);
        if members.next().is_some() {
            return None;
        }
        let n = p.n;
        (!friction::ends_hold(&p.r[..n], &p.d[..n], &p.w[..n], ends, slip.dt, slip.dphi)).then_some(ends)
    }
}

/// Re-posings of one slow step before it counts as not converging. It usually takes two or
/// three, and up to 12 on the paper grid, where one step turns the sheet by most of a degree
/// and the corrections shrink slowly; 8 made 44 of its designs fail as numerical.
pub(super) const SLIP_PASSES: usize = 32;

#[cfg(test)]
mod tests {
    use crate::model::options::ModelOptions;

    /// A design of the paper grid whose slow step at β = 121.5° turns the sheet by 0.7°: the
    /// re-posing's corrections shrink by 0.12 a pass and need 10 passes, and with 8 allowed
    /// the step counted as numerical (as did 43 other designs).
    #[test]
    fn a_large_turn_in_one_step_converges() {
        let design = crate::model::design::Design {
            b: 90.0,
            h: 90.0,
            theta1: 80.0,
            theta2: 80.0,
            theta3: 30.0,
            theta_v: 50.0,
            x_v: 63.0,
            y_v: 54.0,
        };
        // Found under model 1.1.0's options (a sine friction law, a 5 g pouch).
        let options = ModelOptions {
            friction: crate::model::friction::FrictionLaw::Sine { mu0: 0.4, mu90: 0.2564 },
            pouch_mass_g: 5.0,
            pouch_position: 0.65,
            ..ModelOptions::default()
        };
        let report = crate::model::analysis::analyze(&design, &options).unwrap().report;
        assert_eq!(report.failure, None, "{report:?}");
        assert!(report.crawls);
    }
}
