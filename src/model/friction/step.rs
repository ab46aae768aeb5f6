//! The quasi-static step's motion (docs/model.md §4): which contact sticks under each anchor
//! rule, and the motion about it; the no-stick problem, every contact slipping, is `no_stick`'s.

use super::no_stick::{force_triangle, no_stick};
use super::status::SolveStatus;
use crate::api_names::api_names;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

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
    pub const UNSOLVED: Slip = Slip { status: SolveStatus::NumericalError, ..Slip::NONE };
}

pub(super) fn perp(v: Vector2<f64>) -> Vector2<f64> {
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
        let (force, _, held) = slipping_friction(r, d, w, members, dt, dphi);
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

/// The friction of the contacts outside `held` (a bit mask) in the motion (`dt`, `dphi`): μN
/// against the motion of each that slips, as a force and a moment about the origin of `r`; and
/// `held` with the contacts left still added.
fn slipping_friction(
    r: &[Vector2<f64>],
    d: &[Vector2<f64>],
    w: &[f64],
    mut held: u16,
    dt: Vector2<f64>,
    dphi: f64,
) -> (Vector2<f64>, f64, u16) {
    let n = r.len().min(d.len()).min(w.len());
    let still_tol = 1e-9 * d[..n].iter().map(|v| v.norm()).fold(0.0, f64::max) + 1e-300;
    let (mut force, mut moment) = (Vector2::zeros(), 0.0);
    let given = held;
    for i in (0..n).filter(|&i| given & (1 << i) == 0) {
        let u = motion(r[i], d[i], dt, dphi);
        let un = u.norm();
        if un <= still_tol {
            held |= 1 << i;
        } else {
            let f = -u * (w[i] / un);
            force += f;
            moment += r[i].perp(&f);
        }
    }
    (force, moment, held)
}

/// Whether a resting edge whose ends `a` and `b` stick can hold the others' friction as a line:
/// Coulomb's law at each end, the tangential force there at most its own μN (`w`), the two
/// together balancing the force and the moment of the contacts that slip in the motion (`dt`,
/// `dphi`). The default test bounds the force alone; this bounds the moment too, to which an end
/// carrying little weight adds little. The edge's part along its own line is free, so the test
/// is whether two intervals of it meet.
pub fn ends_hold(
    r: &[Vector2<f64>],
    d: &[Vector2<f64>],
    w: &[f64],
    (a, b): (usize, usize),
    dt: Vector2<f64>,
    dphi: f64,
) -> bool {
    let (force, moment, _) = slipping_friction(r, d, w, (1 << a) | (1 << b), dt, dphi);
    let edge = r[a] - r[b];
    let length = edge.norm();
    if length <= 0.0 {
        return bodies_hold(w, (1 << a) | (1 << b), force);
    }
    let (along, across) = (edge / length, perp(edge / length));
    // f_a + f_b = −F and r_a × f_a + r_b × f_b = −M fix f_a's part across the edge.
    let u = (r[b].perp(&force) - moment) / length;
    let (ca, cb) = (w[a] * (1.0 + 1e-12), w[b] * (1.0 + 1e-12));
    let g = -force - across * u;
    let (ge, gn) = (g.dot(&along), g.dot(&across));
    if u.abs() > ca || gn.abs() > cb {
        return false;
    }
    let (ta, tb) = ((ca * ca - u * u).sqrt(), (cb * cb - gn * gn).sqrt());
    (-ta).max(ge - tb) <= ta.min(ge + tb)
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
pub(super) fn stick_at(k: usize, r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64]) -> (Slip, bool) {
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
        for it in 1..=200 {
            let (g1, g2) = deriv(s);
            let residual = g1.abs() / gscale.max(1e-300);
            if g1.abs() <= 1e-14 * gscale || hi - lo <= 1e-15 * (1.0 + s.abs()) {
                status = SolveStatus::Solved { iterations: it, residual };
                break;
            }
            // How the solve ends should the limit come first.
            status = SolveStatus::MaxIterations { iterations: it, residual };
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

#[cfg(test)]
mod tests {
    use super::*;

    /// An edge from (10, 0) to (−10, 0); a contact at (0, 10) slipping along +x with μN 4 pulls
    /// on it with 4 and turns it with 40: each end must take 2 across the edge.
    fn pulled_edge(w_b: f64) -> bool {
        let r = [Vector2::new(10.0, 0.0), Vector2::new(-10.0, 0.0), Vector2::new(0.0, 10.0)];
        let d = [Vector2::zeros(), Vector2::zeros(), Vector2::new(1.0, 0.0)];
        ends_hold(&r, &d, &[5.0, w_b, 4.0], (0, 1), Vector2::zeros(), 0.0)
    }

    #[test]
    fn an_edge_holds_as_a_line_while_each_end_can_take_its_share() {
        assert!(pulled_edge(5.0));
        assert!(pulled_edge(2.0 + 1e-9));
        // Light at one end: the force is within the edge's Σ μN, the moment is not.
        assert!(!pulled_edge(1.9));
        assert!(bodies_hold(&[5.0, 1.9], 0b11, Vector2::new(-4.0, 0.0)));
    }
}
