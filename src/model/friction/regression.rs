//! Regression vectors for the step solvers: problems found by the mirror test, the paper grid
//! and tests/fuzz.rs, each once a wrong or unconverged answer.

use super::no_stick::{duality_gap, smoothed};
use super::step::stick_at;
use super::*;
use crate::reference::min_dissipation_clarabel;
use nalgebra::Vector2;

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
    assert!(fast.status.converged(), "{fast:?}");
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
    assert!(fast.status.converged() && fast.status.residual() <= 1e-9, "{fast:?}");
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
        assert!(!solve_step(rule, &r, &d, &w, &[0, 1, 2], None).status.converged());
        assert!(
            !solve_step(rule, &r, &[v(1e300, 0.0), v(-1e300, 0.0), v(0.0, 1e300)], &w, &[0, 1, 2], None)
                .status
                .converged()
        );
        assert!(!solve_step(rule, &r, &[v(0.1, 0.0); 3], &[1.0, f64::NAN, 1.0], &[0, 1, 2], None).status.converged());
        assert!(
            !solve_step(rule, &[v(f64::NAN, 0.0), r[1], r[2]], &[v(0.1, 0.0); 3], &[0.0, 1.0, 1.0], &[0, 1, 2], None)
                .status
                .converged()
        );
    }
    // Finite and ordinary: solved as before.
    assert!(min_dissipation(&r, &[v(0.1, 0.0), v(0.0, 0.2), v(-0.1, 0.1)], &w).status.converged());
}
