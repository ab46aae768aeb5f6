//! Friction (docs/model.md §4): the friction law μ(ψ), and the quasi-static step's in-plane motion,
//! the rigid motion that minimises frictional dissipation Σ μᵢ Nᵢ |Δpᵢ|.
//!
//! The step problem is posed in the world plane, linearised in the rotation: contact i moves by
//! uᵢ = Δt + Δφ·J rᵢ + δᵢ, where rᵢ is its position relative to a reference point, δᵢ the
//! displacement the shape change alone would give it, and J the quarter turn. A contact with
//! uᵢ = 0 sticks: it is the anchor.

use crate::api_names::api_names;
use crate::error::{FieldError, num};
use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// μ as a function of the angle ψ between the substrate and the face in contact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FrictionLaw {
    /// μ independent of ψ (the default, μ = 0.4).
    Constant { mu: f64 },
    /// μ0 + (μ90 − μ0) sin ψ.
    Sine { mu0: f64, mu90: f64 },
    /// Linear interpolation in a table of (ψ in degrees, μ), clamped at its ends.
    Table { points: Vec<[f64; 2]> },
}

impl Default for FrictionLaw {
    fn default() -> Self {
        FrictionLaw::Constant { mu: 0.4 }
    }
}

/// Largest friction coefficient accepted: well above any paper on a table.
pub const MAX_MU: f64 = 10.0;

/// Most rows a friction table may have.
pub const MAX_TABLE_POINTS: usize = 1000;

impl FrictionLaw {
    /// μ at ψ (radians), for a law that passes [`FrictionLaw::validate`] (NaN for an empty table).
    ///
    /// ```
    /// use origami_crawl::FrictionLaw;
    /// let law = FrictionLaw::Sine { mu0: 0.4, mu90: 0.2 };
    /// assert!((law.mu(std::f64::consts::FRAC_PI_2) - 0.2).abs() < 1e-15);
    /// let table = FrictionLaw::Table { points: vec![[0.0, 0.4], [90.0, 0.2]] };
    /// assert!((table.mu(45f64.to_radians()) - 0.3).abs() < 1e-12);
    /// ```
    pub fn mu(&self, psi: f64) -> f64 {
        match self {
            FrictionLaw::Constant { mu } => *mu,
            FrictionLaw::Sine { mu0, mu90 } => mu0 + (mu90 - mu0) * psi.sin(),
            FrictionLaw::Table { points } => {
                let x = psi.to_degrees();
                let k = points.partition_point(|p| p[0] < x);
                match (points.get(k.wrapping_sub(1)), points.get(k)) {
                    (None, Some(b)) => b[1],
                    (Some(a), None) => a[1],
                    (Some(a), Some(b)) => a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]),
                    (None, None) => f64::NAN,
                }
            }
        }
    }

    /// μ of a face whose normal makes the angle ψ with the table's, given cos ψ in [0, 1]: the
    /// model's contacts know the cosine, and the sine law needs only sin ψ = √((1 − c)(1 + c))
    /// (no arccosine; the product keeps the digits that 1 − c² loses near a flat face).
    ///
    /// ```
    /// use origami_crawl::FrictionLaw;
    /// let law = FrictionLaw::Sine { mu0: 0.4, mu90: 0.2 };
    /// let psi = 0.3f64;
    /// assert!((law.mu_at_cos(psi.cos()) - law.mu(psi)).abs() < 1e-15);
    /// assert_eq!(law.mu_at_cos(1.0), 0.4);
    /// ```
    pub fn mu_at_cos(&self, cos_psi: f64) -> f64 {
        match self {
            FrictionLaw::Constant { mu } => *mu,
            FrictionLaw::Sine { mu0, mu90 } => mu0 + (mu90 - mu0) * ((1.0 - cos_psi) * (1.0 + cos_psi)).max(0.0).sqrt(),
            FrictionLaw::Table { .. } => self.mu(cos_psi.acos()),
        }
    }

    /// μ at ψ = 0, the face lying flat: the scale that every other μ is measured against.
    pub fn mu_flat(&self) -> f64 {
        self.mu(0.0)
    }

    /// Every μ must be finite in (0, 10]; a table needs 1 to 1000 rows with ψ increasing
    /// strictly in [0°, 90°]. Paths are relative to the law (`mu`, `points[2]`).
    pub fn validate(&self) -> Result<(), FieldError> {
        let positive = |path: &str, v: f64| {
            if v.is_finite() && v > 0.0 && v <= MAX_MU {
                Ok(())
            } else {
                Err(FieldError::new(path, format!("must be a finite number in (0, {MAX_MU}] (got {})", num(v))))
            }
        };
        match self {
            FrictionLaw::Constant { mu } => positive("mu", *mu),
            FrictionLaw::Sine { mu0, mu90 } => positive("mu0", *mu0).and(positive("mu90", *mu90)),
            FrictionLaw::Table { points } => {
                if points.is_empty() || points.len() > MAX_TABLE_POINTS {
                    return Err(FieldError::new(
                        "points",
                        format!("needs 1 to {MAX_TABLE_POINTS} [psi_deg, mu] rows (got {})", points.len()),
                    ));
                }
                for (i, p) in points.iter().enumerate() {
                    let at = format!("points[{i}]");
                    positive(&at, p[1])?;
                    if !(p[0].is_finite() && (0.0..=90.0).contains(&p[0])) {
                        return Err(FieldError::new(at, format!("ψ must lie in [0, 90] degrees (got {})", num(p[0]))));
                    }
                    if i > 0 && p[0] <= points[i - 1][0] {
                        return Err(FieldError::new(at, "ψ must increase strictly from row to row"));
                    }
                }
                Ok(())
            }
        }
    }
}

/// Which contact sticks during a slow step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum AnchorRule {
    /// The motion minimises dissipation; the anchor (if any) follows from its optimality.
    MinDissipation,
    /// The paper's wording ("contact points with higher static friction forces tend to stick
    /// and act as anchor points"): the contact with the largest μN sticks, and the sheet moves
    /// about it (a point: Δφ minimises the others' dissipation; an edge: held in place and
    /// heading). It anchors the step only if it meets the sticking criterion |f| ≤ μN against
    /// the others' friction; if not, the step counts as having no anchor.
    #[default]
    MaxFriction,
}

api_names!(AnchorRule(self) { MinDissipation => "min_dissipation", MaxFriction => "max_friction" });

/// How an iterative solve ended, as Clarabel reports a `SolverStatus`: whether its convergence
/// test passed, after how many iterations, and what that test measured at the end (a relative
/// quantity, dimensionless). A closed-form solve is converged after one iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveStatus {
    pub converged: bool,
    pub iterations: u32,
    pub residual: f64,
}

impl SolveStatus {
    pub const EXACT: SolveStatus = SolveStatus { converged: true, iterations: 1, residual: 0.0 };
}

/// The in-plane motion of one slow step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slip {
    pub dt: Vector2<f64>,
    pub dphi: f64,
    /// The index of the sticking contact, or None when every contact slips.
    pub anchor: Option<usize>,
    pub dissipation: f64,
    pub status: SolveStatus,
}

impl Slip {
    /// No contacts: nothing moves.
    pub const NONE: Slip =
        Slip { dt: Vector2::new(0.0, 0.0), dphi: 0.0, anchor: None, dissipation: 0.0, status: SolveStatus::EXACT };
    /// No answer: the problem was not finite (or its answer overflowed). Not converged.
    pub const UNSOLVED: Slip =
        Slip { status: SolveStatus { converged: false, iterations: 0, residual: f64::INFINITY }, ..Slip::NONE };
}

fn perp(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

/// The world displacement of a contact at `r` whose shape change alone moves it by `d`, when
/// the sheet moves by (`dt`, `dphi`) to first order in the rotation.
pub fn motion(r: Vector2<f64>, d: Vector2<f64>, dt: Vector2<f64>, dphi: f64) -> Vector2<f64> {
    dt + perp(r) * dphi + d
}

/// Σ wᵢ |uᵢ|: the frictional dissipation of the motion (`dt`, `dphi`), in the units of w × mm.
pub fn dissipation(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64], dt: Vector2<f64>, dphi: f64) -> f64 {
    (0..r.len()).map(|i| w[i] * motion(r[i], d[i], dt, dphi).norm()).sum()
}

/// The step's motion under `rule`. `r`: contact positions relative to any reference point;
/// `d`: their shape-change displacements; `w`: μN; `body`: which contact each one belongs to,
/// the index of its first member (a resting edge's two ends share one; a point is its own).
/// The first n of each are used, n the shortest length; none gives [`Slip::NONE`]; μN must not
/// be negative. `hint`: the likely outcome (Some(anchor index) or None for no-stick), checked
/// first. Input that is not finite, or overflows, gives [`Slip::UNSOLVED`]. An anchor is the
/// index of its contact's first member.
pub fn solve_step(
    rule: AnchorRule,
    r: &[Vector2<f64>],
    d: &[Vector2<f64>],
    w: &[f64],
    body: &[u8],
    hint: Option<Option<usize>>,
) -> Slip {
    let n = r.len().min(d.len()).min(w.len()).min(body.len());
    let (r, d, w, body) = (&r[..n], &d[..n], &w[..n], &body[..n]);
    // Bodies need at most nine contacts, each naming an earlier (or its own) first member;
    // anything else is read as points, each its own contact.
    let grouped = n <= 9
        && body.iter().enumerate().any(|(i, &b)| b as usize != i)
        && body.iter().enumerate().all(|(i, &b)| b as usize <= i && body[b as usize] == b);
    let contacts = Contacts { r, d, w, body };
    match rule {
        AnchorRule::MinDissipation if grouped => finite_or_unsolved(contacts.min_dissipation(hint)),
        AnchorRule::MinDissipation => min_dissipation_hinted(r, d, w, hint),
        AnchorRule::MaxFriction => {
            let heaviest = if grouped { contacts.heaviest() } else { (0..n).max_by(|&a, &b| w[a].total_cmp(&w[b])) };
            let friction = |k: usize| if grouped { contacts.friction(k) } else { w[k] };
            let first = |k: usize| !grouped || body[k] as usize == k;
            // Two contacts of equal friction (to rounding, as on a mirror-symmetric sheet): the
            // rule does not say which sticks, and picking one by rounding makes the sheet
            // alternate between them from step to step. Minimum dissipation decides.
            let tied = heaviest
                .is_some_and(|k| (0..n).any(|j| j != k && first(j) && friction(j) >= friction(k) * (1.0 - TIE)));
            if tied {
                return solve_step(AnchorRule::MinDissipation, r, d, w, body, hint);
            }
            match heaviest {
                Some(k) => {
                    let (slip, holds) = if grouped { contacts.stick(k) } else { stick_at(k, r, d, w) };
                    // The sheet still moves about it, as the paper fixes its anchor's place;
                    // but a contact that cannot hold the others' friction is no anchor.
                    finite_or_unsolved(if holds { slip } else { Slip { anchor: None, ..slip } })
                }
                None => Slip::NONE,
            }
        }
    }
}

/// Two contacts' static friction equal to this fraction are a tie for `max_friction`:
/// rounding, not physics.
const TIE: f64 = 1e-9;

/// A step's contacts grouped into bodies (see [`solve_step`]).
#[derive(Clone, Copy)]
struct Contacts<'a> {
    r: &'a [Vector2<f64>],
    d: &'a [Vector2<f64>],
    w: &'a [f64],
    body: &'a [u8],
}

impl Contacts<'_> {
    /// The contacts whose first member is `k`, as a bit mask over the indices.
    fn members(&self, k: usize) -> u16 {
        (0..self.r.len()).filter(|&i| self.body[i] as usize == k).fold(0, |m, i| m | 1 << i)
    }

    /// A body's static friction: the sum of its members' μN.
    fn friction(&self, k: usize) -> f64 {
        (0..self.r.len()).filter(|&i| self.body[i] as usize == k).map(|i| self.w[i]).sum()
    }

    /// The first members, heaviest body first.
    fn by_weight(&self) -> ([usize; 9], usize) {
        let mut order = [0usize; 9];
        let mut m = 0;
        for i in 0..self.r.len().min(9) {
            if self.body[i] as usize == i {
                order[m] = i;
                m += 1;
            }
        }
        order[..m].sort_by(|&a, &b| self.friction(b).total_cmp(&self.friction(a)));
        (order, m)
    }

    fn heaviest(&self) -> Option<usize> {
        let (order, m) = self.by_weight();
        (m > 0).then(|| order[0])
    }

    /// The body whose first member is `k` sticks: a point by [`stick_at`]; a body of several
    /// points is held in place and heading (the rigid motion that best keeps its members still,
    /// exact for a rigid edge), and holds if its friction exceeds the others' ([`bodies_hold`]).
    fn stick(&self, k: usize) -> (Slip, bool) {
        let members = self.members(k);
        if members.count_ones() <= 1 {
            return stick_at(k, self.r, self.d, self.w);
        }
        let (r, d, w) = (self.r, self.d, self.w);
        let inside = |i: usize| members & (1 << i) != 0;
        let count = members.count_ones() as f64;
        let (mut rc, mut dc) = (Vector2::zeros(), Vector2::zeros());
        for i in (0..r.len()).filter(|&i| inside(i)) {
            rc += r[i] / count;
            dc += d[i] / count;
        }
        let (mut num, mut den) = (0.0, 0.0);
        for i in (0..r.len()).filter(|&i| inside(i)) {
            let a = perp(r[i] - rc);
            num -= a.dot(&(d[i] - dc));
            den += a.norm_squared();
        }
        let dphi = if den > 0.0 { num / den } else { 0.0 };
        let dt = -dc - perp(rc) * dphi;
        let slip =
            Slip { dt, dphi, anchor: Some(k), dissipation: dissipation(r, d, w, dt, dphi), status: SolveStatus::EXACT };
        let still_tol = 1e-9 * d.iter().map(|v| v.norm()).fold(0.0, f64::max) + 1e-300;
        let mut force = Vector2::zeros();
        let mut held = members;
        for i in (0..r.len()).filter(|&i| !inside(i)) {
            let u = motion(r[i], d[i], dt, dphi);
            let un = u.norm();
            if un <= still_tol {
                held |= 1 << i;
            } else {
                force += u * (w[i] / un);
            }
        }
        (slip, bodies_hold(w, held, force))
    }

    /// The minimum-dissipation motion when each body either sticks whole or slips: every body
    /// tried as the anchor (heaviest first, `hint` before them), then the no-stick problem.
    fn min_dissipation(&self, hint: Option<Option<usize>>) -> Slip {
        let n = self.r.len();
        match hint {
            Some(Some(k)) if k < n => {
                let (slip, holds) = self.stick(self.body[k] as usize);
                if holds {
                    return slip;
                }
            }
            Some(None) if n == 3 => {
                if let Some(slip) = force_triangle(self.r, self.d, self.w) {
                    return slip;
                }
            }
            _ => {}
        }
        let (order, m) = self.by_weight();
        let mut best: Option<Slip> = None;
        for &k in &order[..m] {
            let (slip, holds) = self.stick(k);
            if holds {
                return slip;
            }
            if best.as_ref().is_none_or(|b| slip.dissipation < b.dissipation) {
                best = Some(slip);
            }
        }
        match best {
            Some(best) => no_stick(self.r, self.d, self.w, best),
            None => Slip::NONE,
        }
    }
}

/// Whether a body of still contacts (`held`, a bit mask) holds the others' friction F: the
/// paper's sticking criterion for one contact, |F| ≤ Σ μN over its points. The moment that
/// keeps its heading is the edge's to carry: the criterion bounds the force alone.
fn bodies_hold(w: &[f64], held: u16, force: Vector2<f64>) -> bool {
    let capacity: f64 = (0..w.len()).filter(|&i| held & (1 << i) != 0).map(|i| w[i]).sum();
    force.norm() <= capacity * (1.0 + 1e-12)
}

/// The turn about the reference point (the origin of `r`) that dissipates least, the reference
/// held still: Σ wᵢ |Δφ J rᵢ + δᵢ| minimised over Δφ alone, every contact slipping. Not finite:
/// [`Slip::UNSOLVED`].
pub fn least_dissipation_turn(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64]) -> Slip {
    let n = r.len().min(d.len()).min(w.len()).min(9);
    // A weightless contact at the reference, stuck: the others' dissipation is minimised in Δφ
    // with Δt = 0.
    let (mut rr, mut dd, mut ww) = ([Vector2::zeros(); 10], [Vector2::zeros(); 10], [0.0; 10]);
    rr[..n].copy_from_slice(&r[..n]);
    dd[..n].copy_from_slice(&d[..n]);
    ww[..n].copy_from_slice(&w[..n]);
    let slip = stick_at(n, &rr[..=n], &dd[..=n], &ww[..=n]).0;
    finite_or_unsolved(Slip { anchor: None, ..slip })
}

/// The answer, unless it is not finite: then no answer. Every contact's term enters the
/// dissipation (0·NaN and 0·∞ are NaN), so a NaN or infinite input, or one that overflows,
/// shows there; checking the answer costs less than checking the input.
fn finite_or_unsolved(slip: Slip) -> Slip {
    if slip.dt.x.is_finite() && slip.dt.y.is_finite() && slip.dphi.is_finite() && slip.dissipation.is_finite() {
        slip
    } else {
        Slip::UNSOLVED
    }
}

/// The exact minimum-dissipation motion: for each candidate anchor k (uₖ = 0) a 1-D convex
/// problem in Δφ, accepted when the anchor's reaction fits in its friction cone; if none fits,
/// the smooth no-stick problem by Newton's method.
pub fn min_dissipation(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64]) -> Slip {
    min_dissipation_hinted(r, d, w, None)
}

/// [`min_dissipation`], first testing the outcome `hint` against the optimality conditions
/// (both are exact certificates, so a confirmed hint is the answer).
pub fn min_dissipation_hinted(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64], hint: Option<Option<usize>>) -> Slip {
    let n = r.len().min(d.len()).min(w.len());
    let (r, d, w) = (&r[..n], &d[..n], &w[..n]);
    if n == 0 {
        return Slip::NONE;
    }
    finite_or_unsolved(solve_hinted(r, d, w, hint))
}

fn solve_hinted(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64], hint: Option<Option<usize>>) -> Slip {
    let n = r.len();
    match hint {
        Some(Some(k)) if k < n => {
            let (slip, holds) = stick_at(k, r, d, w);
            if holds {
                return slip;
            }
        }
        Some(None) if n == 3 => {
            if let Some(slip) = force_triangle(r, d, w) {
                return slip;
            }
        }
        _ => {}
    }
    // Heaviest first: the likeliest anchor. (A sheet has at most nine contacts; longer inputs
    // from other callers take the heap.)
    let (mut small, mut large) = ([0usize; 9], Vec::new());
    let order: &mut [usize] = if n <= small.len() {
        &mut small[..n]
    } else {
        large.resize(n, 0);
        &mut large
    };
    for (i, o) in order.iter_mut().enumerate() {
        *o = i;
    }
    order.sort_by(|&a, &b| w[b].total_cmp(&w[a]));
    let mut best: Option<Slip> = None;
    for &k in order.iter() {
        let (slip, holds) = stick_at(k, r, d, w);
        if holds {
            return slip;
        }
        if best.as_ref().is_none_or(|b| slip.dissipation < b.dissipation) {
            best = Some(slip);
        }
    }
    match best {
        Some(best) => no_stick(r, d, w, best),
        None => Slip::NONE,
    }
}

/// Contact k sticks: Δt = −δₖ − Δφ·J rₖ, and Δφ minimises the others' dissipation. Returns the
/// motion and whether it is optimal: whether the anchor can hold the others' friction
/// (|F| ≤ wₖ), shared with a second contact where one is left still too.
fn stick_at(k: usize, r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64]) -> (Slip, bool) {
    let n = r.len();
    let a = |i: usize| perp(r[i] - r[k]);
    let b = |i: usize| d[i] - d[k];
    let others = || (0..n).filter(move |&i| i != k);
    // g'(s) = Σ wᵢ aᵢ·uᵢ/|uᵢ| with uᵢ = s aᵢ + bᵢ, increasing in s; its root lies between the
    // terms' own minimisers.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in others() {
        let aa = a(i).norm_squared();
        if aa > 0.0 {
            let s = -a(i).dot(&b(i)) / aa;
            lo = lo.min(s);
            hi = hi.max(s);
        }
    }
    let mut status = SolveStatus::EXACT;
    let s = if lo > hi {
        0.0
    } else {
        let deriv = |s: f64| {
            let (mut g1, mut g2) = (0.0, 0.0);
            for i in others() {
                let (ai, u) = (a(i), a(i) * s + b(i));
                let un = u.norm();
                if un > 1e-300 {
                    g1 += w[i] * ai.dot(&u) / un;
                    g2 += w[i] * (ai.norm_squared() * un * un - ai.dot(&u).powi(2)) / (un * un * un);
                }
            }
            (g1, g2)
        };
        // Safeguarded Newton on g' from no turn (steps turn little). Near a kink the curvature
        // explodes and Newton's steps shrink without g' doing so: then bisect. Converged when
        // g' vanishes to rounding or the bracket closes.
        let gscale: f64 = others().map(|i| w[i] * a(i).norm()).sum();
        let mut s = 0.0f64.clamp(lo, hi);
        let mut last = f64::INFINITY;
        status = SolveStatus { converged: false, iterations: 0, residual: f64::INFINITY };
        for it in 1..=200 {
            let (g1, g2) = deriv(s);
            status.iterations = it;
            status.residual = g1.abs() / gscale.max(1e-300);
            if g1.abs() <= 1e-14 * gscale || hi - lo <= 1e-15 * (1.0 + s.abs()) {
                status.converged = true;
                break;
            }
            if g1 > 0.0 {
                hi = s
            } else {
                lo = s
            }
            let newton = s - g1 / g2;
            let use_newton = g2 > 0.0 && newton > lo && newton < hi && g1.abs() < 0.5 * last;
            s = if use_newton { newton } else { 0.5 * (lo + hi) };
            last = g1.abs();
        }
        s
    };
    let dt = -d[k] - perp(r[k]) * s;
    let slip = Slip { dt, dphi: s, anchor: Some(k), dissipation: dissipation(r, d, w, dt, s), status };
    // The slipping contacts' friction, which the anchor (and any contact left still with it)
    // must hold: force F and moment M about the origin of r.
    let still_tol = 1e-9 * d.iter().map(|v| v.norm()).fold(0.0, f64::max) + 1e-300;
    let (mut force, mut moment) = (Vector2::zeros(), 0.0);
    let mut still = None;
    let mut n_still = 0;
    for i in others() {
        let u = motion(r[i], d[i], dt, s);
        let un = u.norm();
        if un <= still_tol {
            still = Some(i);
            n_still += 1;
        } else {
            let f = u * (w[i] / un);
            force += f;
            moment += r[i].perp(&f);
        }
    }
    let holds = match (n_still, still) {
        (0, _) => force.norm() <= w[k] * (1.0 + 1e-12),
        (1, Some(j)) => pair_holds(r[k], r[j], w[k], w[j], force, moment),
        // Three or more contacts still: the sheet as a whole does not move.
        _ => true,
    };
    (slip, holds)
}

/// Two still contacts k and j share the load (F, M): Rₖ + Rⱼ = F, rₖ×Rₖ + rⱼ×Rⱼ = M. The
/// component along the line jk is indeterminate (a rigid bar), so they hold if some split
/// keeps |Rₖ| ≤ wₖ and |Rⱼ| ≤ wⱼ.
fn pair_holds(rk: Vector2<f64>, rj: Vector2<f64>, wk: f64, wj: f64, force: Vector2<f64>, moment: f64) -> bool {
    let bar = rj - rk;
    let len = bar.norm();
    if len <= 1e-300 {
        return force.norm() <= (wk + wj) * (1.0 + 1e-12);
    }
    let e = bar / len;
    let n = perp(e);
    // (rₖ − rⱼ) × Rₖ = M − rⱼ × F fixes Rₖ's component across the bar.
    let p = -(moment - rj.perp(&force)) / len;
    let slack = 1.0 + 1e-12;
    let (ak, fn_) = (wk * wk * slack - p * p, force.dot(&n) - p);
    let aj = wj * wj * slack - fn_ * fn_;
    if ak < 0.0 || aj < 0.0 {
        return false;
    }
    force.dot(&e).abs() <= ak.sqrt() + aj.sqrt()
}

/// Every contact slips. At the optimum the friction forces balance, Σ wᵢ ûᵢ = 0, and so do
/// their moments. With three contacts the first fixes the ûᵢ up to one rotation θ (the force
/// triangle, either way round), the second fixes θ (A cos θ + B sin θ = 0), and then
/// Δt + Δφ J rᵢ − λᵢ ûᵢ = −δᵢ is a 6×6 linear system; a root with every λᵢ > 0 satisfies the
/// optimality conditions, so it is the minimum. (Projecting each equation across ûᵢ removes
/// the λᵢ and leaves 3×3.) Otherwise (more contacts, or no such root)
/// the smoothed problem Σ wᵢ √(|uᵢ|² + ε²) is solved by Newton's method as ε shrinks.
fn no_stick(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64], best_anchor: Slip) -> Slip {
    let mut slip = if r.len() == 3 { force_triangle(r, d, w) } else { None }.unwrap_or_else(|| smoothed(r, d, w));
    if !slip.status.converged && slip.dissipation.is_finite() {
        let gap = duality_gap(r, d, w, slip.dt, slip.dphi);
        if gap <= 1e-9 {
            slip.status = SolveStatus { converged: true, residual: gap, ..slip.status };
        }
    }
    if slip.dissipation <= best_anchor.dissipation {
        return slip;
    }
    // No anchor can hold, so the minimum slips everywhere and lies at or below every anchored
    // motion. Above the best of them beyond rounding, the no-stick solve fell short.
    let gap = (slip.dissipation - best_anchor.dissipation) / best_anchor.dissipation.max(1e-300);
    let converged = slip.status.converged && gap <= 1e-9;
    Slip {
        status: SolveStatus { converged, iterations: slip.status.iterations, residual: gap.max(slip.status.residual) },
        ..best_anchor
    }
}

/// The relative duality gap of the motion (`dt`, `dphi`), an upper bound on how far its
/// dissipation P lies above the minimum. Every friction force fᵢ = −wᵢ ûᵢ is within its cone;
/// what they leave unbalanced (g = Σ Aᵢᵀ fᵢ, Aᵢ x = Δt + Δφ J rᵢ) is removed by the
/// correction cᵢ = wᵢ Aᵢ (Σ wⱼ AⱼᵀAⱼ)⁻¹ g (least Σ |cᵢ|²/wᵢ, so a contact without
/// friction gets none), and the forces are shrunk until every one
/// fits its cone again. Those forces are dual feasible, so D = −Σ fᵢ·δᵢ ≤ min P (weak
/// duality). Where the minimiser is not unique (a tie between motions) a solver's step can
/// wander without end while this gap is at rounding level.
fn duality_gap(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64], dt: Vector2<f64>, dphi: f64) -> f64 {
    let n = r.len();
    let a = |i: usize, x: &Vector3<f64>| Vector2::new(x.x, x.y) + perp(r[i]) * x.z;
    let at = |i: usize, f: Vector2<f64>| Vector3::new(f.x, f.y, perp(r[i]).dot(&f));
    let mut f = vec![Vector2::zeros(); n];
    let (mut g, mut m) = (Vector3::zeros(), Matrix3::zeros());
    for i in 0..n {
        let u = motion(r[i], d[i], dt, dphi);
        let un = u.norm();
        f[i] = if un > 0.0 { u * (-w[i] / un) } else { Vector2::zeros() };
        g += at(i, f[i]);
        let c = [at(i, Vector2::new(1.0, 0.0)), at(i, Vector2::new(0.0, 1.0))];
        m += (c[0] * c[0].transpose() + c[1] * c[1].transpose()) * w[i];
    }
    let Some(mu) = m.try_inverse().map(|inv| inv * g) else { return f64::INFINITY };
    let mut shrink: f64 = 1.0;
    for i in 0..n {
        if w[i] > 0.0 {
            f[i] -= a(i, &mu) * w[i];
            shrink = shrink.max(f[i].norm() / w[i]);
        }
    }
    let primal = dissipation(r, d, w, dt, dphi);
    let dual = -(0..n).map(|i| f[i].dot(&d[i])).sum::<f64>() / shrink;
    ((primal - dual) / primal.max(1e-300)).max(0.0)
}

fn force_triangle(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64]) -> Option<Slip> {
    let cos12 = (w[2] * w[2] - w[0] * w[0] - w[1] * w[1]) / (2.0 * w[0] * w[1]);
    if !(cos12 > -1.0 && cos12 < 1.0) {
        return None;
    }
    let sin12 = (1.0 - cos12 * cos12).sqrt();
    let mut best: Option<Slip> = None;
    for side in [1.0, -1.0] {
        let e0 = Vector2::new(1.0, 0.0);
        let e1 = Vector2::new(cos12, side * sin12);
        let e2 = -(e0 * w[0] + e1 * w[1]) / w[2];
        let e = [e0, e1, e2];
        let (mut a, mut b) = (0.0, 0.0);
        for i in 0..3 {
            a += w[i] * r[i].perp(&e[i]);
            b += w[i] * r[i].dot(&e[i]);
        }
        let theta0 = (-a).atan2(b);
        for theta in [theta0, theta0 + std::f64::consts::PI] {
            let (st, ct) = theta.sin_cos();
            // Across each ûᵢ the motion has no component: nᵢ·(Δt + Δφ J rᵢ) = −nᵢ·δᵢ with
            // nᵢ = J ûᵢ, three equations for (Δt, Δφ); then λᵢ = ûᵢ·uᵢ must be positive.
            let u: [Vector2<f64>; 3] =
                std::array::from_fn(|i| Vector2::new(ct * e[i].x - st * e[i].y, st * e[i].x + ct * e[i].y));
            let m = Matrix3::from_fn(|i, k| {
                let nrm = perp(u[i]);
                [nrm.x, nrm.y, nrm.dot(&perp(r[i]))][k]
            });
            let rhs = Vector3::new(-perp(u[0]).dot(&d[0]), -perp(u[1]).dot(&d[1]), -perp(u[2]).dot(&d[2]));
            let Some(x) = m.try_inverse().map(|inv| inv * rhs) else { continue };
            let (dt, dphi) = (x.xy(), x.z);
            if (0..3).all(|i| u[i].dot(&motion(r[i], d[i], dt, dphi)) > 0.0) {
                let slip = Slip {
                    dt,
                    dphi,
                    anchor: None,
                    dissipation: dissipation(r, d, w, dt, dphi),
                    status: SolveStatus::EXACT,
                };
                if best.as_ref().is_none_or(|s| slip.dissipation < s.dissipation) {
                    best = Some(slip);
                }
            }
        }
    }
    best
}

/// Σ wᵢ √(|uᵢ|² + ε²) by Newton with backtracking, ε from the motions' size down to rounding.
fn smoothed(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64]) -> Slip {
    let n = r.len();
    let scale = d.iter().map(|v| v.norm()).fold(0.0, f64::max).max(1e-300);
    let smooth = |x: &Vector3<f64>, eps: f64| {
        (0..n).map(|i| w[i] * (motion(r[i], d[i], x.xy(), x.z).norm_squared() + eps * eps).sqrt()).sum::<f64>()
    };
    let lever = r.iter().map(|v| v.norm()).fold(1.0, f64::max);
    let mut x = Vector3::zeros();
    let mut eps = scale;
    let mut status = SolveStatus { converged: false, iterations: 0, residual: f64::INFINITY };
    while eps > 1e-13 * scale {
        status.converged = false;
        for _ in 0..50 {
            status.iterations += 1;
            let mut grad = Vector3::zeros();
            let mut hess = Matrix3::zeros();
            for i in 0..n {
                let u = motion(r[i], d[i], x.xy(), x.z);
                let s = (u.norm_squared() + eps * eps).sqrt();
                let c = [Vector2::new(1.0, 0.0), Vector2::new(0.0, 1.0), perp(r[i])];
                let au = Vector3::new(c[0].dot(&u), c[1].dot(&u), c[2].dot(&u));
                let ata = Matrix3::from_fn(|a, b| c[a].dot(&c[b]));
                grad += au * (w[i] / s);
                hess += (ata / s - au * au.transpose() / (s * s * s)) * w[i];
            }
            let Some(step) = hess.try_inverse().map(|h| -(h * grad)) else { break };
            let f0 = smooth(&x, eps);
            let mut t = 1.0;
            let descends = loop {
                if smooth(&(x + step * t), eps) <= f0 + 1e-4 * t * grad.dot(&step) {
                    break true;
                }
                if t <= 1e-12 {
                    break false;
                }
                t *= 0.5;
            };
            let size = |s: Vector3<f64>| (s.xy().norm() + s.z.abs() * lever) / scale;
            // Backtracking that found no descent leaves x where it is: x is the minimum to
            // rounding if the full step is negligible; if not, the objective is flat along it (a
            // tie between motions), where a step can be astronomically long.
            if !descends {
                status.residual = size(step);
                status.converged = status.residual <= 1e-12;
                break;
            }
            x += step * t;
            status.residual = size(step * t);
            if status.residual <= 1e-12 {
                status.converged = true;
                break;
            }
        }
        eps *= 0.1;
    }
    Slip { dt: x.xy(), dphi: x.z, anchor: None, dissipation: dissipation(r, d, w, x.xy(), x.z), status }
}

#[cfg(test)]
mod regression {
    use super::*;
    use crate::reference::min_dissipation_clarabel;

    /// A step where every anchor's reaction exceeds its friction, beside a kink of a heavy
    /// contact: a plain Newton start there stalls at the kink. Found by the mirror test.
    #[test]
    fn no_stick_beside_a_heavy_kink() {
        let r = [
            Vector2::new(-28.9166520872813, -85.79808338212733),
            Vector2::new(40.19649422878024, 80.73558199683089),
            Vector2::new(-43.50085514142364, 80.82402748179882),
        ];
        let d = [
            Vector2::new(-0.015714772048546877, -0.04072422583200819),
            Vector2::new(0.05435696306503246, 0.22835501886493148),
            Vector2::new(0.053876977727952635, 0.019867221226036236),
        ];
        let w = [8.065029509308204, 7.271578223517664, 1.299662823206458];
        for k in 0..3 {
            assert!(!stick_at(k, &r, &d, &w).1);
        }
        let fast = min_dissipation(&r, &d, &w);
        let reference = min_dissipation_clarabel(&r, &d, &w, 1e-7).unwrap();
        assert_eq!(fast.anchor, None);
        assert_eq!(reference.anchor, None);
        assert!((fast.dissipation - reference.dissipation).abs() < 1e-12 * reference.dissipation);
        // The smoothed fallback (used for four or more contacts) reaches the same minimum.
        let smooth = smoothed(&r, &d, &w);
        assert!((smooth.dissipation - reference.dissipation).abs() < 1e-10 * reference.dissipation);
    }

    /// A square sheet of the paper grid (θ = 120°, 60°, 60°, θv = 270°, vertex centred) on
    /// its four corners, mirror-symmetric: every contact slips outwards, and the motions from
    /// all slipping to the left or right pair sticking dissipate exactly alike. The smoothed
    /// solve used to take a 1e114 mm step along that tie; 19 designs failed as numerical.
    #[test]
    fn a_tie_between_motions_is_certified_not_numerical() {
        let v = Vector2::new;
        let r = [
            v(-39.068946652012116, -64.23736568887924),
            v(39.06894665201056, -64.23736568888015),
            v(39.06894665201168, 25.76263431111984),
            v(-39.0689466520111, 25.762634311120763),
        ];
        let d = [
            v(-0.09780348171163666, -0.0595305069116705),
            v(0.09780348171162245, -0.05953050691169892),
            v(0.09780348171163666, -0.05953050691171313),
            v(-0.09780348171166509, -0.05953050691169892),
        ];
        let w = [3.4283422975218487, 3.428342297521849, 8.548336913564158, 8.54833691356416];
        let reference = min_dissipation_clarabel(&r, &d, &w, 1e-7).unwrap();
        let fast = min_dissipation(&r, &d, &w);
        assert!(fast.status.converged, "{fast:?}");
        assert!(
            (fast.dissipation - reference.dissipation).abs() < 1e-12 * reference.dissipation,
            "{fast:?} vs {reference:?}"
        );
        // The motion stays within the tie (the sideways slip is at most the corners' spread).
        assert!(fast.dt.norm() < 0.2 && fast.dphi.abs() < 1e-9, "{fast:?}");
        // The smoothed solve alone does not converge by its step (the minimiser is a segment),
        // but its duality gap is at rounding level; a motion off the tie has a real gap.
        let smooth = smoothed(&r, &d, &w);
        assert!(smooth.dt.norm() < 0.2, "{smooth:?}");
        assert!(duality_gap(&r, &d, &w, smooth.dt, smooth.dphi) < 1e-12);
        assert!(duality_gap(&r, &d, &w, reference.dt + v(0.0, 0.01), reference.dphi) > 1e-3);
    }

    /// A contact with no normal force (so no friction) beside three that slip: its friction
    /// cone is a point, so the certificate puts no correction on it. Once a backtracking that
    /// found no descent stopped taking its tiny step, this design's step counted as numerical.
    #[test]
    fn a_frictionless_contact_does_not_spoil_the_certificate() {
        let v = Vector2::new;
        let r = [
            v(-19.861438774351907, 3.4691352695954123),
            v(66.05688141349164, -53.03648232179356),
            v(68.65682896350702, 36.92595579955332),
            v(-18.821459754345756, 39.45411051813416),
        ];
        let d = [
            v(-7.788781107365139e-5, 8.798021106315446e-6),
            v(0.15482014121566579, -0.031678534861832475),
            v(0.1828328921176876, -0.032483748718874494),
            v(0.011127212549730814, -0.0003132875217062292),
        ];
        let w = [12.936026691937807, 6.305456435457186, 0.0, 6.67946051999587];
        let fast = min_dissipation_hinted(&r, &d, &w, Some(None));
        let reference = min_dissipation_clarabel(&r, &d, &w, 1e-7).unwrap();
        assert!(fast.status.converged && fast.status.residual <= 1e-9, "{fast:?}");
        assert!(fast.dissipation <= reference.dissipation * (1.0 + 1e-12), "{fast:?} vs {reference:?}");
    }

    #[test]
    fn the_duality_gap_bounds_the_distance_from_the_minimum() {
        // Random problems: at any motion the gap is at least its true relative excess over
        // the minimum (weak duality), and at an answer where every contact slips it vanishes.
        use rand::{Rng, SeedableRng, rngs::StdRng};
        let mut rng = StdRng::seed_from_u64(17);
        let mut next = || rng.random_range(-1.0f64..1.0);
        let mut slipping = 0;
        for _ in 0..2000 {
            let n = 3 + (next().abs() * 3.0) as usize;
            let r: Vec<_> = (0..n).map(|_| Vector2::new(100.0 * next(), 100.0 * next())).collect();
            let d: Vec<_> = (0..n).map(|_| Vector2::new(next(), next())).collect();
            let w: Vec<_> = (0..n).map(|_| 0.1 + 10.0 * next().abs()).collect();
            let best = min_dissipation(&r, &d, &w);
            let other = (best.dt + Vector2::new(0.1 * next(), 0.1 * next()), best.dphi + 1e-3 * next());
            let p = dissipation(&r, &d, &w, other.0, other.1);
            let excess = (p - best.dissipation) / p;
            let gap = duality_gap(&r, &d, &w, other.0, other.1);
            assert!(gap >= excess - 1e-12, "gap {gap} below the excess {excess}");
            if best.anchor.is_none() {
                slipping += 1;
                assert!(duality_gap(&r, &d, &w, best.dt, best.dphi) < 1e-9, "{best:?}");
            }
        }
        assert!(slipping > 5, "only {slipping} answers without an anchor");
    }

    /// A sheet on a 40 mm edge (two ends, 1 mN of friction each) and a lighter corner 60 mm off
    /// it, whose shape change drags the corner sideways. As one contact the edge sticks whole:
    /// neither end moves, so no pivot. As two points, one end sticks alone and the sheet
    /// pivots about it.
    #[test]
    fn an_edge_sticks_as_one_contact_without_pivoting() {
        let v = Vector2::new;
        let r = [v(-20.0, 0.0), v(20.0, 0.0), v(5.0, 60.0)];
        let d = [v(0.0, 0.0), v(0.0, 0.0), v(0.3, 0.1)];
        let w = [1.0, 1.0, 0.9];
        for rule in [AnchorRule::MaxFriction, AnchorRule::MinDissipation] {
            let slip = solve_step(rule, &r, &d, &w, &[0, 0, 2], None);
            assert_eq!(slip.anchor, Some(0), "{rule:?}: {slip:?}");
            for i in 0..2 {
                assert!(motion(r[i], d[i], slip.dt, slip.dphi).norm() < 1e-15, "{rule:?}: end {i} moves");
            }
            assert!(slip.dphi.abs() < 1e-15 && slip.dt.norm() < 1e-15, "{rule:?}: {slip:?}");
        }
        let points = solve_step(AnchorRule::MinDissipation, &r, &d, &w, &[0, 1, 2], None);
        let still = (0..2).filter(|&i| motion(r[i], d[i], points.dt, points.dphi).norm() < 1e-12).count();
        assert!(points.dphi.abs() > 1e-4 && still == 1, "as points: {points:?}");
    }

    /// Found by tests/fuzz.rs: a displacement of 1e207 mm and ∞ came back "converged"
    /// (EXACT) with an infinite motion and NaN dissipation.
    #[test]
    fn non_finite_or_overflowing_problems_are_unsolved() {
        let v = Vector2::new;
        let r = [v(0.0, 0.0), v(10.0, 0.0), v(0.0, 10.0)];
        let d = [v(-2.6917749298503755e207, f64::INFINITY), v(0.0, 0.0), v(0.0, 0.0)];
        let w = [1.0, 1.0, 1.0];
        for rule in [AnchorRule::MinDissipation, AnchorRule::MaxFriction] {
            assert!(!solve_step(rule, &r, &d, &w, &[0, 1, 2], None).status.converged);
            assert!(
                !solve_step(rule, &r, &[v(1e300, 0.0), v(-1e300, 0.0), v(0.0, 1e300)], &w, &[0, 1, 2], None)
                    .status
                    .converged
            );
            assert!(!solve_step(rule, &r, &[v(0.1, 0.0); 3], &[1.0, f64::NAN, 1.0], &[0, 1, 2], None).status.converged);
            assert!(
                !solve_step(
                    rule,
                    &[v(f64::NAN, 0.0), r[1], r[2]],
                    &[v(0.1, 0.0); 3],
                    &[0.0, 1.0, 1.0],
                    &[0, 1, 2],
                    None
                )
                .status
                .converged
            );
        }
        // Finite and ordinary: solved as before.
        assert!(min_dissipation(&r, &[v(0.1, 0.0), v(0.0, 0.2), v(-0.1, 0.1)], &w).status.converged);
    }

    proptest::proptest! {
        /// μ from ψ's cosine is μ at its arccosine for every law, from a flat face to an
        /// upright one.
        #[test]
        fn mu_at_the_cosine_is_mu_at_the_angle(cos in 0.0f64..=1.0, mu0 in 0.05f64..2.0, mu90 in 0.05f64..2.0) {
            for law in [FrictionLaw::Constant { mu: mu0 }, FrictionLaw::Sine { mu0, mu90 }, FrictionLaw::Table { points: vec![[0.0, mu0], [30.0, mu90], [90.0, mu0]] }] {
                let (by_cos, by_angle) = (law.mu_at_cos(cos), law.mu(cos.acos()));
                proptest::prop_assert!((by_cos - by_angle).abs() <= 1e-14, "{law:?} at cos ψ = {cos}: {by_cos} against {by_angle}");
            }
        }
    }
}
