//! One β step at a time (docs/model.md §3–§5): the crawler's state carried from β to β, the slow
//! step's minimum-dissipation motion, the fast step's inflation rule, facet changes.
//!
//! World frame: z up, the table at z = 0. A [`Pose`] places the ground frame of the resting
//! facet in the world: world (x, y) = Rz(φ)·q + t, for ground coordinates q.

use super::contact::{self, COPLANAR_TOL, ForceError, StandError, Support};
use super::design::{Panel, PointId, PointSet};
use super::kinematics::{FoldedShape, MassModel};
use super::options::{G_MN_PER_G, InflationRule, ModelOptions, StepRule};
use super::sheet::FlatSheet;
pub use crate::math::Pose;
use nalgebra::{Matrix2, Vector2, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

mod failure;
mod fast_step;
mod slow_step;
mod transition;

pub use failure::{Failure, FailureKind};
pub use slow_step::SlipProblem;
use transition::EVENT_DEPTH;
pub use transition::EVENT_TOL;

/// What drives a β step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// A slow move outside the cycles (the first fold, and between segments).
    Fold,
    /// The fast fold of a cycle (§5).
    Inflate,
    /// The slow unfold of a cycle (§4).
    Deflate,
}

/// What held the sheet during a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anchor {
    /// This contact stuck.
    Point(PointId),
    /// This resting edge (or run of edges) stuck as one contact, held in place and heading.
    Body(PointSet),
    /// No contact anchored: every contact slipped or, under `max_friction`, the contact with
    /// the largest static friction could not hold the others' (the sheet moved about it).
    Slipping,
    /// The facet changed: the points it shares with the old one kept their places.
    Transition,
    /// The step was a fast one, governed by the inflation rule.
    Inertial,
}

impl Anchor {
    pub fn point(&self) -> Option<PointId> {
        match self {
            Anchor::Point(p) => Some(*p),
            _ => None,
        }
    }

    /// The points that stuck: one, an edge's, or none.
    pub fn points(&self) -> PointSet {
        match self {
            Anchor::Point(p) => PointSet::EMPTY.with(*p),
            Anchor::Body(set) => *set,
            _ => PointSet::EMPTY,
        }
    }

    /// Whether a contact stuck.
    pub fn anchored(&self) -> bool {
        matches!(self, Anchor::Point(_) | Anchor::Body(_))
    }
}

/// One β step's outcome. Copy and allocation-free: the hot path of the sweep.
#[derive(Clone, Copy, Debug)]
pub struct Step {
    pub phase: Phase,
    /// β at the end of the step, radians.
    pub beta: f64,
    /// The ground frame's placement after the step.
    pub pose: Pose,
    /// The rigid motion of the step in the ground frame before it: pose_after = pose_before ∘ motion.
    pub motion: Pose,
    /// COM ground position, world frame.
    pub com: Vector2<f64>,
    pub facet: PointSet,
    pub anchor: Anchor,
    /// Normal force (mN) and friction coefficient per point, zero off contact, and the cosine
    /// of the face angle ψ (ψ itself by [`Step::psi`]; 1 off contact).
    pub normal: [f64; 9],
    pub mu: [f64; 9],
    pub cos_psi: [f64; 9],
    /// Per point on the facet, the index of the first point of the contact it belongs to: its
    /// own for a point contact, shared by the points of a resting edge.
    pub body: [u8; 9],
    /// Resting facets the sheet passed through inside the step, other than the one it ends on:
    /// those it tipped off, and those of an earlier change located in the same step.
    pub transient: u8,
}

impl Step {
    /// The face angle ψ at point `p`, radians: the angle between the table and the flattest
    /// panel holding it (0 off contact).
    pub fn psi(&self, p: PointId) -> f64 {
        self.cos_psi[p.index()].acos()
    }
}

/// The crawler between steps: its shape, resting facet and placement. Its options must pass
/// [`ModelOptions::validate`]; the public runs ([`crate::model::schedule::run_schedule`],
/// [`crate::model::analysis::analyze`]) check them.
#[derive(Clone, Debug)]
pub struct Crawler<'a> {
    sheet: &'a FlatSheet,
    options: &'a ModelOptions,
    mass: MassModel,
    shape: FoldedShape,
    support: Support,
    pose: Pose,
    /// `pose`'s rotation, kept with it: the step asks for it many times.
    pose_rotation: Matrix2<f64>,
    weight: f64,
    tol: f64,
    /// What held the sheet in the last step, and how far it turned (hints for the next).
    last_hold: Anchor,
    last_turn: f64,
    /// μN per point at the last step's end: a slow step's friction is the mean of its two ends'.
    last_w: [f64; 9],
}

impl<'a> Crawler<'a> {
    /// Flat at β = 180°, lower-left corner at the world origin, x along world x.
    pub fn new(sheet: &'a FlatSheet, options: &'a ModelOptions) -> Crawler<'a> {
        Self::at(sheet, options, Pose::default())
    }

    /// Flat, with the sheet's lower-left corner placed by `start` (heading `start.phi`).
    pub fn at(sheet: &'a FlatSheet, options: &'a ModelOptions, start: Pose) -> Crawler<'a> {
        let mass = MassModel::new(sheet, options.areal_density_g_per_mm2, options.pouch_mass_g, options.pouch_position);
        let shape = FoldedShape::new(sheet, &mass, PI);
        let support = Support::new(sheet, &shape, contact::flat_facet(&shape));
        let corner = support.q[PointId::KBL.index()];
        let pose = start.compose(&Pose::with_rotation_fixing(0.0, corner, Vector2::zeros()));
        let weight = mass.total * G_MN_PER_G;
        let tol = COPLANAR_TOL * sheet.scale();
        let pose_rotation = pose.rotation();
        Crawler {
            sheet,
            options,
            mass,
            shape,
            support,
            pose,
            pose_rotation,
            weight,
            tol,
            last_hold: Anchor::Transition,
            last_turn: 0.0,
            last_w: [0.0; 9],
        }
    }

    /// Moves the sheet rigidly on the table: its pose becomes `by ∘ pose`, its shape, β and
    /// contacts as they were. The table is the same everywhere and in every direction, so
    /// the sheet moved behaves as it did, moved.
    pub fn moved(&mut self, by: &Pose) {
        self.set_pose(by.compose(&self.pose));
    }

    /// The one way the pose changes after [`Crawler::at`]: with the rotation kept beside it.
    fn set_pose(&mut self, pose: Pose) {
        self.set_placed((pose, pose.rotation()));
    }

    /// [`Crawler::set_pose`] with the pose's rotation already known.
    fn set_placed(&mut self, (pose, rotation): (Pose, Matrix2<f64>)) {
        self.pose = pose;
        self.pose_rotation = rotation;
    }

    /// β now, radians (the model's unit inside; [`Crawler::step`] takes degrees).
    pub fn beta(&self) -> f64 {
        self.shape.beta
    }

    pub fn sheet(&self) -> &'a FlatSheet {
        self.sheet
    }
    pub fn options(&self) -> &'a ModelOptions {
        self.options
    }
    pub fn mass(&self) -> &MassModel {
        &self.mass
    }
    /// The folded shape, body frame.
    pub fn shape(&self) -> &FoldedShape {
        &self.shape
    }
    /// The resting facet in its ground frame.
    pub fn support(&self) -> &Support {
        &self.support
    }
    /// Where the ground frame sits in the world.
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// The lower-left corner's pose for [`Crawler::at`] that puts the flat sheet's COM at `com`
    /// (world, mm) with heading `heading_deg` (degrees CCW from world x).
    pub fn corner_pose_for(
        sheet: &'a FlatSheet,
        options: &'a ModelOptions,
        com: Vector2<f64>,
        heading_deg: f64,
    ) -> Pose {
        let origin = Crawler::new(sheet, options);
        Pose::with_rotation_fixing(heading_deg.to_radians(), origin.support.com, com).compose(&origin.pose.inverse())
    }

    /// COM ground position, world frame.
    pub fn com(&self) -> Vector2<f64> {
        self.place(self.support.com)
    }

    /// The nine points in world coordinates, mm, z the height above the table.
    pub fn world_points(&self) -> [Vector3<f64>; 9] {
        let r = self.support.rotation;
        let floor = (r * self.shape.point(self.support.facet.triple[0])).z;
        std::array::from_fn(|i| {
            let g = r * self.shape.points[i];
            let xy = self.place(g.xy());
            Vector3::new(xy.x, xy.y, g.z - floor)
        })
    }

    /// World (x, y) of a point.
    pub fn world(&self, p: PointId) -> Vector2<f64> {
        self.place(self.support.q[p.index()])
    }

    /// [`Pose::motion_to`] from the pose now, by the kept rotation: its transpose turns back.
    fn motion_to(&self, other: &Pose) -> Pose {
        self.pose.motion_to_turning_back(&self.pose_rotation.transpose(), other)
    }

    /// A ground-frame point in the world: `pose.apply`, by the kept rotation.
    fn place(&self, q: Vector2<f64>) -> Vector2<f64> {
        self.pose_rotation * q + self.pose.translation()
    }

    /// Moves β to `beta_deg` (degrees) in one step. [`run_schedule`](crate::model::schedule::run_schedule)
    /// and [`analyze`](crate::model::analysis::analyze) step whole runs.
    ///
    /// ```
    /// use origami_crawl::{Crawler, Design, FlatSheet, ModelOptions, Phase};
    /// let design = Design::PAPER_III;
    /// let (sheet, options) = (FlatSheet::new(&design).unwrap(), ModelOptions::default());
    /// let mut crawler = Crawler::new(&sheet, &options);
    /// for beta_deg in [179.5, 179.0, 178.5] {
    ///     crawler.step(beta_deg, Phase::Fold).unwrap();
    /// }
    /// assert!((crawler.beta().to_degrees() - 178.5).abs() < 1e-12);
    /// ```
    pub fn step(&mut self, beta_deg: f64, phase: Phase) -> Result<Step, Failure> {
        self.step_rad(beta_deg.to_radians(), phase)
    }

    /// [`Crawler::step`] with β in radians, as the runs' inner loops keep it.
    pub(crate) fn step_rad(&mut self, beta: f64, phase: Phase) -> Result<Step, Failure> {
        let (shape, support, step) = self.preview(beta, phase)?;
        if support.facet.points == self.support.facet.points || self.options.step_rule == StepRule::End {
            return self.commit(shape, support, step, phase);
        }
        self.located(beta, phase, shape, support, step, EVENT_DEPTH)
    }

    /// Moves the sheet to a previewed shape and support: reseated when the facet changed,
    /// else by the phase's rule.
    fn commit(&mut self, shape: FoldedShape, support: Support, mut step: Step, phase: Phase) -> Result<Step, Failure> {
        let placed = if support.facet.points != self.support.facet.points {
            self.reseat(&support)
        } else if phase == Phase::Inflate && self.options.inflation != InflationRule::QuasiStatic {
            step.anchor = Anchor::Inertial;
            self.inflate(&shape, &support, &step)?
        } else {
            let (placed, anchor) = self.slip(&support, &step, self.options.anchor_rule)?;
            step.anchor = anchor;
            placed
        };
        let pose = placed.0;
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.phi.is_finite()) {
            return Err(Failure::Numerical);
        }
        step.motion = self.motion_to(&pose);
        self.last_hold = step.anchor;
        self.last_turn = pose.phi - self.pose.phi;
        self.last_w = std::array::from_fn(|i| step.mu[i] * step.normal[i]);
        step.pose = pose;
        self.shape = shape;
        self.support = support;
        self.set_placed(placed);
        step.com = self.com();
        Ok(step)
    }

    /// The new shape, its resting support and forces at `beta` (radians, as [`Crawler::beta`]),
    /// before the sheet moves.
    #[inline(always)]
    pub fn preview(&self, beta: f64, phase: Phase) -> Result<(FoldedShape, Support, Step), Failure> {
        let shape = FoldedShape::new(self.sheet, &self.mass, beta);
        if !shape.is_finite() {
            // Past lock-up the closed forms have no real root: a collision, not a numerical fault.
            return Err(if crate::model::kinematics::reachable(self.sheet, beta) {
                Failure::Numerical
            } else {
                Failure::FacetCollision
            });
        }
        if beta < PI && collides(self.sheet, &shape) {
            return Err(Failure::FacetCollision);
        }
        let support = if beta >= PI {
            Support::new(self.sheet, &shape, contact::flat_facet(&shape))
        } else {
            contact::settle(
                self.sheet,
                &self.shape,
                &shape,
                &self.support.facet,
                self.tol,
                self.options.vertex_down_fails,
            )?
        };
        let facet = support.facet;
        let mut step = Step {
            phase,
            beta,
            pose: self.pose,
            motion: Pose::default(),
            com: Vector2::zeros(),
            facet: facet.points,
            anchor: Anchor::Transition,
            normal: [0.0; 9],
            mu: [0.0; 9],
            cos_psi: [1.0; 9],
            body: std::array::from_fn(|i| i as u8),
            transient: support.tips,
        };
        self.forces(&shape, &support, &mut step)?;
        Ok((shape, support, step))
    }

    /// Normal forces, ψ and μ at every contact of the new support.
    fn forces(&self, shape: &FoldedShape, support: &Support, step: &mut Step) -> Result<(), Failure> {
        let mut ids = [PointId::V; 9];
        let mut q = [Vector2::zeros(); 9];
        let mut n = 0;
        for (p, qp) in support.contacts() {
            ids[n] = p;
            q[n] = qp;
            n += 1;
        }
        let mut normal = [0.0; 9];
        contact::normal_forces(&q[..n], support.com, self.weight, &mut normal[..n]).map_err(|e| match e {
            ForceError::Outside => Failure::CannotStand(StandError::NoStableFacet),
            ForceError::NotConverged(_) | ForceError::NotFinite => Failure::Numerical,
        })?;
        let down = support.facet.normal;
        let flatness = |p: Panel| shape.panel_rot[p as usize].column(2).dot(&down).abs();
        if self.options.edge_contacts {
            // Points joined by a panel edge lying on the table are one contact; its face is
            // the panel (of those holding the edge) at the smallest angle to the table.
            for a in 0..n {
                for b in 0..a {
                    if self.sheet.is_edge(ids[a], ids[b]) {
                        let (ra, rb) = (step.body[ids[a].index()], step.body[ids[b].index()]);
                        let (lo, hi) = (ra.min(rb), ra.max(rb));
                        for id in &ids[..n] {
                            if step.body[id.index()] == hi {
                                step.body[id.index()] = lo;
                            }
                        }
                    }
                }
            }
        }
        for k in 0..n {
            let i = ids[k].index();
            step.normal[i] = normal[k];
            // ψ: the panel at the smallest angle to the substrate among those holding the point
            // or, for a point of a resting edge, the edges it lies on.
            let mut cos = 0.0f64;
            let mut on_edge = false;
            for j in 0..n {
                if j != k && step.body[ids[j].index()] == step.body[i] && self.sheet.is_edge(ids[k], ids[j]) {
                    on_edge = true;
                    cos = self.sheet.edge_panels(ids[k], ids[j]).map(flatness).fold(cos, f64::max);
                }
            }
            if !on_edge {
                cos = self.sheet.panels_of(ids[k]).map(flatness).fold(0.0f64, f64::max);
            }
            step.cos_psi[i] = cos.min(1.0);
            step.mu[i] = self.options.friction.mu_at_cos(step.cos_psi[i]);
        }
        Ok(())
    }
}

/// Facet collision (docs/model.md §7, §10): a fold angle reaching ±180° (on the mountain branch
/// ρ_A, ρ_B, ρ_D stay negative; past −180° they wrap positive), or non-adjacent panels meeting.
/// Written so that a NaN angle collides: it is not inside the open range.
pub fn collides(sheet: &FlatSheet, shape: &FoldedShape) -> bool {
    let rho = shape.rho.rho;
    !super::kinematics::reachable(sheet, shape.beta)
        || [rho[0], rho[1], rho[3]].iter().any(|&r| !(r <= 0.0 && r > -PI + 1e-9))
        || shape.panels_intersect(sheet)
}

/// β in degrees for output: radians back to degrees, rounded to 1e-9° so that grid values
/// print as written.
pub fn beta_deg(beta: f64) -> f64 {
    (beta.to_degrees() * 1e9).round() / 1e9
}

/// The β values (radians) of a move from `from` to `to` in equal steps of at most `step`,
/// excluding `from`, ending exactly at `to`.
pub fn ramp(from: f64, to: f64, step: f64) -> impl Iterator<Item = f64> {
    let n = ramp_len(from, to, step);
    (1..=n).map(move |k| if k == n { to } else { from + (to - from) * k as f64 / n as f64 })
}

/// How many steps [`ramp`] takes (saturating: a step too small for the distance gives a count
/// no caller accepts, never an overflow).
pub fn ramp_len(from: f64, to: f64, step: f64) -> usize {
    if to == from {
        return 0;
    }
    let n = ((to - from).abs() / step - 1e-9).ceil().max(1.0);
    if n.is_finite() && n < usize::MAX as f64 { n as usize } else { usize::MAX }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn ramp_ends_exactly_and_never_overshoots() {
        let v: Vec<f64> = ramp(180.0, 163.0, 0.5).collect();
        assert_eq!(v.len(), 34);
        assert_eq!(*v.last().unwrap(), 163.0);
        let v: Vec<f64> = ramp(157.0, 163.0, 0.7).collect();
        assert_eq!(v.len(), 9);
        assert!(v.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(ramp(1.0, 1.0, 0.5).count(), 0);
    }
}
