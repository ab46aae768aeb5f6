//! One β step at a time (docs/model.md §3–§5): the crawler's state carried from β to β, the slow
//! step's minimum-dissipation motion, the fast step's inflation rule, facet changes.
//!
//! World frame: z up, the table at z = 0. A [`Pose`] places the ground frame of the resting
//! facet in the world: world (x, y) = Rz(φ)·q + t, for ground coordinates q.

use super::contact::{self, COPLANAR_TOL, ForceError, StandError, Support};
use super::design::{Panel, PointId, PointSet};
use super::friction::{self, AnchorRule};
use super::kinematics::{FoldedShape, MassModel};
use super::options::{G_MN_PER_G, InflationRule, ModelOptions, StepRule};
use super::sheet::FlatSheet;
use crate::api_names::api_names;
pub use crate::math::Pose;
use crate::math::{fit_rotation_2d, rotation_2d, wrap};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::f64::consts::PI;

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

/// Why the sheet cannot go on. The first three are physics (docs/model.md §7, §10), "cannot
/// stand" with its cause; `Numerical` is a solver that did not converge, reported apart so that it
/// is never counted as physics. Serialized as its name (`cannot_stand`, …); the cause has its own
/// field where a document carries one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Failure {
    CannotStand(StandError),
    FacetCollision,
    NoAnchor,
    Numerical,
}

/// A failure's kind, without its cause: its name in every document and schema.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[schema(as = Failure)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    CannotStand,
    FacetCollision,
    NoAnchor,
    Numerical,
}

api_names!(FailureKind(self) { CannotStand => "cannot_stand", FacetCollision => "facet_collision", NoAnchor => "no_anchor", Numerical => "numerical" });

impl Failure {
    pub fn kind(&self) -> FailureKind {
        match self {
            Failure::CannotStand(_) => FailureKind::CannotStand,
            Failure::FacetCollision => FailureKind::FacetCollision,
            Failure::NoAnchor => FailureKind::NoAnchor,
            Failure::Numerical => FailureKind::Numerical,
        }
    }

    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// Why the sheet could not stand, for that failure.
    pub fn cause(&self) -> Option<StandError> {
        match self {
            Failure::CannotStand(cause) => Some(*cause),
            _ => None,
        }
    }
}

impl From<StandError> for Failure {
    fn from(cause: StandError) -> Failure {
        Failure::CannotStand(cause)
    }
}

impl Serialize for Failure {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.kind().serialize(s)
    }
}

impl utoipa::PartialSchema for Failure {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        <FailureKind as utoipa::PartialSchema>::schema()
    }
}

impl utoipa::ToSchema for Failure {}

impl<'de> Deserialize<'de> for Failure {
    /// From its name; a cannot-stand failure read back has no cause (it is kept apart).
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Failure, D::Error> {
        Ok(match FailureKind::deserialize(d)? {
            FailureKind::CannotStand => Failure::CannotStand(StandError::NoStableFacet),
            FailureKind::FacetCollision => Failure::FacetCollision,
            FailureKind::NoAnchor => Failure::NoAnchor,
            FailureKind::Numerical => Failure::Numerical,
        })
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
}

impl Step {
    /// The face angle ψ at point `p`, radians: the angle between the table and the flattest
    /// panel holding it (0 off contact).
    pub fn psi(&self, p: PointId) -> f64 {
        self.cos_psi[p.index()].acos()
    }
}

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
    fn repose(&mut self, new: &Support, pose: &Pose, now: &Matrix2<f64>) {
        for k in 0..self.n {
            let x = now * new.q[self.ids[k].index()] + pose.translation();
            self.r[k] = x - self.reference;
            self.d[k] = x - self.old[k];
        }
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

    /// A step in which the resting facet changes, taken in parts: the old facet's motion up to
    /// the change (found by bisection on β to [`EVENT_TOL`]), the change itself over that last
    /// sliver, and the new facet's motion to `beta`. Without it the whole step moves as the
    /// change does, and where in the step the change falls decides the path: an error of the
    /// order of the step. The step is reported as one, a transition, as before.
    fn located(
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
            let (shape, support, step) = self.preview(beta, phase)?;
            last = if depth > 0 && support.facet.points != self.support.facet.points {
                self.located(beta, phase, shape, support, step, depth - 1)?
            } else {
                self.commit(shape, support, step, phase)?
            };
        }
        last.anchor = Anchor::Transition;
        last.motion = start.motion_to(&last.pose);
        Ok(last)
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

    /// The slow step's problem if the sheet, reshaped to `new`, were placed at `pose`:
    /// contacts relative to the COM, their displacement from their old places, and μN.
    pub fn slip_problem(&self, new: &Support, step: &Step, pose: &Pose) -> SlipProblem {
        self.slip_problem_placed(new, step, (*pose, pose.rotation()))
    }

    /// [`Crawler::slip_problem`] at a pose whose rotation is known.
    fn slip_problem_placed(&self, new: &Support, step: &Step, (pose, rotation): (Pose, Matrix2<f64>)) -> SlipProblem {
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
    fn slip(&self, new: &Support, step: &Step, rule: AnchorRule) -> Result<((Pose, Matrix2<f64>), Anchor), Failure> {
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
        for _ in 0..SLIP_PASSES {
            let n = p.n;
            let slip = friction::solve_step(rule, &p.r[..n], &p.d[..n], &p.w[..n], &p.body[..n], hint);
            if !slip.status.converged {
                return Err(Failure::Numerical);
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

    /// The facet changed: the points the old and new facets share keep their world places
    /// (a best fit when more than two are shared; with one, the heading is kept; with none,
    /// the COM and heading are kept).
    fn reseat(&self, new: &Support) -> (Pose, Matrix2<f64>) {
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

    /// A fast step: the COM's ground position stays; the heading follows the inflation rule.
    fn inflate(&self, shape: &FoldedShape, new: &Support, step: &Step) -> Result<(Pose, Matrix2<f64>), Failure> {
        let dphi = match self.options.inflation {
            InflationRule::Inertial => self.zero_spin_turn(shape, new)?,
            InflationRule::LeastFriction => return self.least_friction_turn(new, step),
            _ => 0.0,
        };
        Ok(Pose::placing(self.pose.phi + dphi, new.com, self.com()))
    }

    /// The `least_friction` rule: the COM's ground position stays and the heading turns by
    /// what dissipates least, every contact slipping; re-posed about the turn found until its
    /// correction vanishes, as a slow step is.
    fn least_friction_turn(&self, new: &Support, step: &Step) -> Result<(Pose, Matrix2<f64>), Failure> {
        let mut placed = Pose::placing(self.pose.phi + self.last_turn, new.com, self.com());
        let mut p = self.slip_problem_placed(new, step, placed);
        for _ in 0..SLIP_PASSES {
            let slip = friction::least_dissipation_turn(&p.r[..p.n], &p.d[..p.n], &p.w[..p.n]);
            if !slip.status.converged {
                return Err(Failure::Numerical);
            }
            placed = Pose::placing(placed.0.phi + slip.dphi, new.com, self.com());
            if slip.dphi.abs() < 1e-9 {
                return Ok(placed);
            }
            p.repose(new, &placed.0, &placed.1);
        }
        Err(Failure::Numerical)
    }

    /// The turn Δφ about the vertical that keeps the step's angular momentum about the COM
    /// zero: Σ m (c̄ × Δc)_z + (Ī ω)_z = 0 over the panels (rigid plates) and the pouch, with
    /// the new shape turned by Δφ. For the midpoint rule c̄ × Δc = c₀ × c₁ exactly; Newton's
    /// method on Δφ (the derivative is the moment of inertia about the vertical).
    fn zero_spin_turn(&self, shape: &FoldedShape, new: &Support) -> Result<f64, Failure> {
        let (r0, r1) = (self.support.rotation, new.rotation);
        let (com0, com1) = (self.shape.com, shape.com);
        let rel0: [Vector3<f64>; 5] = std::array::from_fn(|i| r0 * (self.mass_point(&self.shape, i) - com0));
        let rel1: [Vector3<f64>; 5] = std::array::from_fn(|i| r1 * (self.mass_point(shape, i) - com1));
        let masses = [
            self.mass.panel_mass[0],
            self.mass.panel_mass[1],
            self.mass.panel_mass[2],
            self.mass.panel_mass[3],
            self.mass.pouch_mass,
        ];
        // What does not depend on Δφ. Turning the new shape by R(Δφ) turns each panel's
        // rotation over the step, w₁w₀ᵀ, into R(Δφ)·w₁w₀ᵀ, and its inertia tensor T₁ into
        // R T₁ Rᵀ, whose vertical row is T₁'s turned: the spin's z is all that is asked, so
        // only the tensors' vertical rows are needed.
        let w0: [Matrix3<f64>; 4] = std::array::from_fn(|i| r0 * self.shape.panel_rot[i]);
        let w1: [Matrix3<f64>; 4] = std::array::from_fn(|i| r1 * shape.panel_rot[i]);
        let over_step: [Matrix3<f64>; 4] = std::array::from_fn(|i| w1[i] * w0[i].transpose());
        let vertical = |w: &Matrix3<f64>, i: usize| (w.row(2) * self.mass.panel_inertia[i] * w.transpose()).transpose();
        let row0: [Vector3<f64>; 4] = std::array::from_fn(|i| vertical(&w0[i], i));
        let row1: [Vector3<f64>; 4] = std::array::from_fn(|i| vertical(&w1[i], i));
        let spin_of = |dphi: f64| {
            let (sin, cos) = small_turn_sin_cos(dphi);
            // Turning about the vertical mixes x and y only: rows, not a full product.
            let turn_xy = |v: &Vector3<f64>| Vector2::new(v.x * cos - v.y * sin, v.x * sin + v.y * cos);
            let (mut l, mut inertia) = (0.0, 0.0);
            for i in 0..5 {
                let c1 = turn_xy(&rel1[i]);
                l += masses[i] * rel0[i].xy().perp(&c1);
                inertia += masses[i] * (0.5 * (rel0[i].xy() + c1)).norm_squared();
            }
            for i in 0..4 {
                let m = &over_step[i];
                let (row_x, row_y) = (m.row(0), m.row(1));
                let turned_step =
                    Matrix3::from_rows(&[row_x * cos - row_y * sin, row_x * sin + row_y * cos, m.row(2).into_owned()]);
                let spin = rotation_vector(&turned_step);
                let r = row1[i];
                let turned = turn_xy(&r).push(r.z);
                let row = (row0[i] + turned) * 0.5;
                l += row.dot(&spin);
                inertia += row.z;
            }
            (l, inertia)
        };
        // The last fast step's turn is close to this one's: Newton starts there.
        let mut dphi = if self.last_hold == Anchor::Inertial { self.last_turn } else { 0.0 };
        for _ in 0..8 {
            let (l, inertia) = spin_of(dphi);
            if inertia.partial_cmp(&0.0) != Some(Ordering::Greater) {
                break;
            }
            let correction = l / inertia;
            dphi -= correction;

            // The momentum sum cancels large terms: its rounding floor is about 1e-12 rad.
            if correction.abs() < 1e-10 {
                return Ok(dphi);
            }
        }
        Err(Failure::Numerical)
    }

    /// The body-frame places of the point masses: panel centroids 0..4, then the pouch.
    fn mass_point(&self, shape: &FoldedShape, i: usize) -> Vector3<f64> {
        if i < 4 { shape.panel_centroid[i] } else { self.mass.pouch_point }
    }
}

/// The rotation vector (axis × angle) of a rotation matrix, from its skew part and trace:
/// finite for any rotation. (The arccosine of the trace alone is NaN when rounding takes a near
/// identity's trace above 3, as on a panel lying flat on the table.)
fn rotation_vector(m: &Matrix3<f64>) -> Vector3<f64> {
    let v = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) * 0.5;
    let cos = 0.5 * (m.trace() - 1.0);
    let sin2 = v.norm_squared();
    if cos > 0.0 && sin2 < SMALL_TURN_SIN2 {
        // A step's turn is small: angle / sin is asin(s) / s, whose series in s² is exact to
        // rounding here (the first term left out is below 1e-22), and costs no arctangent.
        return v * asin_over_sin(sin2);
    }
    let sin = sin2.sqrt();
    let angle = sin.atan2(cos);
    if sin > 0.0 { v * (angle / sin) } else { Vector3::zeros() }
}

/// sin² of the largest turn (about 1.1°) that [`rotation_vector`] takes by its series.
const SMALL_TURN_SIN2: f64 = 4e-4;

/// asin(s) / s from s², |s| ≤ 0.02: the Maclaurin series to s¹⁰ (the next term, 231/13312·s¹²,
/// is under 1e-22).
fn asin_over_sin(s2: f64) -> f64 {
    1.0 + s2 * (1.0 / 6.0 + s2 * (3.0 / 40.0 + s2 * (5.0 / 112.0 + s2 * (35.0 / 1152.0 + s2 * (63.0 / 2816.0)))))
}

/// sin and cos of a fast step's turn (radians). A turn under 0.02 rad (the usual one) by the
/// Maclaurin series to x⁹ and x⁸, exact to rounding (the first terms left out are under 1e-23),
/// larger ones by the library.
fn small_turn_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() >= 0.02 {
        return x.sin_cos();
    }
    let x2 = x * x;
    let sin = x + x * x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0))));
    let cos = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0))));
    (sin, cos)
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

/// Re-posings of one slow step before it counts as not converging. It usually takes two or
/// three, and up to 12 on the paper grid, where one step turns the sheet by most of a degree
/// and the corrections shrink slowly; 8 made 44 of its designs fail as numerical.
const SLIP_PASSES: usize = 32;

/// How closely a facet change inside a step is located, radians: the finest step the options
/// allow (0.01°), so a coarse step places the change where the finest would.
pub const EVENT_TOL: f64 = crate::model::options::STEP_DEG_RANGE.0 * PI / 180.0;
/// Facet changes located inside one step, at most (more are taken as they come).
const EVENT_DEPTH: u32 = 4;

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

    proptest::proptest! {
        /// The series for a small turn gives the arctangent form's rotation vector to rounding,
        /// on both sides of its cut-off, about any axis.
        #[test]
        fn a_small_turn_s_rotation_vector_is_the_arctangent_s(angle in 1e-9f64..0.04, z in -1.0f64..1.0, az in 0.0f64..std::f64::consts::TAU) {
            let axis = Vector3::new((1.0 - z * z).sqrt() * az.cos(), (1.0 - z * z).sqrt() * az.sin(), z);
            let m = crate::math::rotation(axis, angle);
            let v = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) * 0.5;
            let by_atan2 = v * (v.norm().atan2(0.5 * (m.trace() - 1.0)) / v.norm());
            let got = rotation_vector(&m);
            proptest::prop_assert!((got - by_atan2).norm() <= 4.0 * f64::EPSILON * angle, "{got} against {by_atan2}");
            proptest::prop_assert!((got - axis * angle).norm() <= 1e-15 + 1e-12 * angle, "{got} against {}", axis * angle);
        }

        /// A turn's sine and cosine by the series agree with the library's to rounding, on both
        /// sides of the cut-off and of zero.
        #[test]
        fn a_small_turn_s_sine_and_cosine_are_the_library_s(x in -0.04f64..0.04) {
            let ((s, c), (ls, lc)) = (small_turn_sin_cos(x), x.sin_cos());
            proptest::prop_assert!((s - ls).abs() <= 2.0 * f64::EPSILON * x.abs() && (c - lc).abs() <= 2.0 * f64::EPSILON, "{x}: {s} {c} against {ls} {lc}");
        }
    }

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
