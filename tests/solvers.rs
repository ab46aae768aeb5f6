//! The fast exact step solver against the Clarabel SOCP, and the normal-force QP against
//! Clarabel and the barycentric solution.

mod common;

use nalgebra::Vector2;
use origami_crawl::FlatSheet;
use origami_crawl::ModelOptions;
use origami_crawl::model::contact;
use origami_crawl::model::crawl::{Phase, ramp};
use origami_crawl::model::friction::min_dissipation;
use origami_crawl::reference;
use origami_crawl::reference::min_dissipation_clarabel;
use proptest::prelude::*;
use rand::{Rng, SeedableRng, rngs::StdRng};

/// Compares the two solvers on one problem. Returns the relative objective difference
/// (fast − clarabel) and whether the fast anchor is among the contacts Clarabel leaves still.
fn compare(r: &[Vector2<f64>], d: &[Vector2<f64>], w: &[f64]) -> (f64, bool, String) {
    let fast = min_dissipation(r, d, w);
    let dnorm = d.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let tol = 1e-6 * dnorm;
    let reference = min_dissipation_clarabel(r, d, w, tol).expect("clarabel solves");
    let floor = 1e-12 * (0..r.len()).map(|i| w[i] * d[i].norm()).sum::<f64>();
    let rel =
        (fast.dissipation - reference.dissipation) / fast.dissipation.max(reference.dissipation).max(floor).max(1e-300);
    let still: Vec<usize> = (0..r.len())
        .filter(|&i| (reference.dt + Vector2::new(-r[i].y, r[i].x) * reference.dphi + d[i]).norm() <= tol)
        .collect();
    let same = match fast.anchor {
        Some(k) => still.contains(&k),
        None => still.is_empty(),
    };
    (rel, same, format!("fast {fast:?}, clarabel {reference:?}, still {still:?}"))
}

fn vec2(range: f64) -> impl Strategy<Value = Vector2<f64>> {
    (-range..range, -range..range).prop_map(|(x, y)| Vector2::new(x, y))
}

/// Thousands of random contact problems, seeded: the fast solver is never worse than
/// Clarabel by more than 1e-9 relative, Clarabel is never worse by more than 1e-7, the
/// anchors agree, and for at least `percent_tight` of them the objectives agree to 1e-9 both
/// ways. (The rest are Clarabel stopping short on badly scaled cones: the fast one is better.)
fn sampled_agreement(seed: u64, count: usize, percent_tight: usize, weight: impl Fn(&mut StdRng) -> f64) {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut tight = 0;
    for _ in 0..count {
        let n = rng.random_range(3..=5);
        let v = |rng: &mut StdRng, s: f64| Vector2::new(rng.random_range(-s..s), rng.random_range(-s..s));
        let r: Vec<_> = (0..n).map(|_| v(&mut rng, 100.0)).collect();
        let d: Vec<_> = (0..n).map(|_| v(&mut rng, 1.0)).collect();
        let w: Vec<_> = (0..n).map(|_| weight(&mut rng)).collect();
        let (rel, same, msg) = compare(&r, &d, &w);
        assert!((-1e-7..=1e-9).contains(&rel), "objective differs by {rel:e}: {msg}");
        assert!(same, "anchors differ: {msg}");
        tight += usize::from(rel.abs() <= 1e-9);
    }
    eprintln!("{tight} of {count} within 1e-9 both ways");
    assert!(tight * 100 >= count * percent_tight, "only {tight} of {count} within 1e-9");
}

#[test]
fn fast_solver_equals_clarabel() {
    sampled_agreement(7, 4000, 99, |rng| rng.random_range(0.1..20.0));
}

#[test]
fn fast_solver_equals_clarabel_with_nearly_weightless_contacts() {
    // Log-uniform weights down to 1e-5: nearly weightless contacts make flat valleys.
    sampled_agreement(11, 2000, 95, |rng| 10f64.powf(rng.random_range(-5.0..1.3)));
}

proptest! {
    #![proptest_config(common::seeded(3000, 104))]

    #[test]
    fn min_norm_forces_match_clarabel_and_balance(
        n in 3usize..=7,
        q in prop::collection::vec(vec2(60.0), 7),
        t in prop::collection::vec(0.05f64..1.0, 7),
    ) {
        // A COM strictly inside the contacts' hull: a convex combination of them.
        let sum: f64 = t[..n].iter().sum();
        let com = (0..n).map(|i| q[i] * (t[i] / sum)).sum::<Vector2<f64>>();
        let mut fast = vec![0.0; n];
        contact::normal_forces(&q[..n], com, 10.0, &mut fast).expect("COM inside");
        // Force and moment balance.
        let total: f64 = fast.iter().sum();
        prop_assert!((total - 10.0).abs() < 1e-9);
        let moment = (0..n).map(|i| (q[i] - com) * fast[i]).sum::<Vector2<f64>>();
        prop_assert!(moment.norm() < 1e-8, "moment {moment}");
        prop_assert!(fast.iter().all(|&f| f >= 0.0));
        // Three contacts are barycentric (random triangles are rarely slivers), more the QP.
        let reference = reference::normal_forces_clarabel(&q[..n], com, 10.0).expect("solved");
        let err = fast.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prop_assert!(err < 1e-6, "fast {fast:?} clarabel {reference:?}");
    }
}

/// Three contacts nearly on one line: a sliver, |area| ≤ 1e-9·edge², so they go through the
/// minimum-norm solve (whose dual has a ridge there). The edge a–b runs along x from
/// (x0, 0); the apex c lies 1e-10 to 1e-9 of the edge's length off it. With the COM
/// inside, three contacts balance it only one way: the convex weights it was made with.
/// With the COM on the edge, the apex carries nothing.
fn sliver(len: f64, along: f64, rel_height: f64) -> [Vector2<f64>; 3] {
    [Vector2::new(0.0, 0.0), Vector2::new(len, 0.0), Vector2::new(along * len, rel_height * len)]
}

fn is_sliver(q: &[Vector2<f64>; 3]) -> bool {
    let area = (q[1] - q[0]).perp(&(q[2] - q[0])).abs();
    let size = (q[1] - q[0]).norm_squared().max((q[2] - q[0]).norm_squared()).max((q[2] - q[1]).norm_squared());
    area <= 1e-9 * size
}

proptest! {
    #![proptest_config(common::seeded(2000, 105))]

    #[test]
    fn sliver_forces_match_clarabel_and_the_weights_that_made_the_com(
        x0 in -60.0f64..60.0,
        len in 20.0f64..150.0,
        along in 0.05f64..0.95,
        exponent in -10.0f64..-9.0,
        below in any::<bool>(),
        t in prop::collection::vec(0.05f64..1.0, 3),
        on_edge in any::<bool>(),
        edge_at in 0.0f64..1.0,
        turn in 0.0f64..std::f64::consts::TAU,
    ) {
        let rel = 10f64.powf(exponent) * if below { -1.0 } else { 1.0 };
        let local = sliver(len, along, rel);
        // The rule `normal_forces` routes by: these never see the barycentric formula.
        prop_assert!(is_sliver(&local));
        let sum: f64 = t.iter().sum();
        let weights: Vec<f64> = if on_edge { vec![1.0 - edge_at, edge_at, 0.0] } else { t.iter().map(|x| x / sum).collect() };
        let com_local = (0..3).map(|i| local[i] * weights[i]).sum::<Vector2<f64>>();
        // Along x, shifted only in x, so that the thin coordinates stay exact.
        let q: Vec<_> = local.iter().map(|p| p + Vector2::new(x0, 0.0)).collect();
        let com = com_local + Vector2::new(x0, 0.0);
        let mut fast = [0.0; 3];
        let status = contact::normal_forces(&q, com, 1.0, &mut fast).expect("COM inside");
        prop_assert!(status.converged(), "{status:?}");
        // The balance equations hold under any linear map of the plane about the COM, so the
        // forces are those of the sliver stretched across its edge into a proper triangle,
        // which Clarabel solves well (on the sliver itself its tolerances, relative to the
        // contacts' extent, barely see the moment across the edge).
        let stretch = |p: Vector2<f64>| Vector2::new(p.x, p.y / rel.abs());
        let stretched: Vec<_> = q.iter().map(|p| stretch(*p)).collect();
        let reference = reference::normal_forces_clarabel(&stretched, stretch(com), 1.0).expect("solved");
        for i in 0..3 {
            prop_assert!(fast[i].is_finite() && fast[i] >= 0.0);
            prop_assert!((fast[i] - reference[i]).abs() < 1e-6, "fast {fast:?} clarabel {reference:?}");
            prop_assert!((fast[i] - weights[i]).abs() < 1e-5, "fast {fast:?} weights {weights:?}");
        }
        // Any orientation: turning the points loses about 1e-14 mm across an edge whose apex is
        // at least 2e-9 mm off it, so the weights hold to about 1e-5.
        let (s, c) = turn.sin_cos();
        let rot = |p: Vector2<f64>| Vector2::new(c * p.x - s * p.y + x0, s * p.x + c * p.y - x0);
        let q: Vec<_> = local.iter().map(|p| rot(*p)).collect();
        let mut turned = [0.0; 3];
        contact::normal_forces(&q, rot(com_local), 1.0, &mut turned).expect("COM inside");
        for i in 0..3 {
            prop_assert!((turned[i] - weights[i]).abs() < 1e-4, "turned {turned:?} weights {weights:?}");
        }
    }
}

#[test]
fn min_norm_forces_reduce_to_barycentric() {
    // Three contacts of a proper triangle: barycentric, as Clarabel's QP has it. Doubling a
    // contact (four contacts, the QP) must give the same forces, the doubled one's split
    // evenly: the minimum-norm split of one force between two coincident points.
    let q = [Vector2::new(0.0, 0.0), Vector2::new(10.0, 0.0), Vector2::new(0.0, 10.0)];
    let com = Vector2::new(2.0, 3.0);
    let mut bary = [0.0; 3];
    contact::normal_forces(&q, com, 1.0, &mut bary).unwrap();
    assert!((bary[0] - 0.5).abs() < 1e-12 && (bary[1] - 0.2).abs() < 1e-12 && (bary[2] - 0.3).abs() < 1e-12);
    let reference = reference::normal_forces_clarabel(&q, com, 1.0).unwrap();
    for (a, b) in bary.iter().zip(&reference) {
        assert!((a - b).abs() < 1e-7);
    }
    // Splitting a contact into two coincident ones halves its force in the min-norm solution.
    let q4 = [q[0], q[1], q[2], q[2]];
    let mut four = [0.0; 4];
    contact::normal_forces(&q4, com, 1.0, &mut four).unwrap();
    assert!((four[0] - 0.5).abs() < 1e-9 && (four[1] - 0.2).abs() < 1e-9);
    assert!((four[2] - 0.15).abs() < 1e-9 && (four[3] - 0.15).abs() < 1e-9);
    // Outside the hull there is no solution.
    assert_eq!(
        contact::normal_forces(&q4, Vector2::new(20.0, 20.0), 1.0, &mut four),
        Err(contact::ForceError::Outside)
    );
}

#[test]
fn solvers_agree_on_every_slow_step_of_the_public_designs() {
    // Real runs pass through ties where two contacts stick at once (an anchor hand-over).
    // There an interior-point method stalls about 1e-8 short of the kink, so: the fast solver
    // is never worse than Clarabel by more than 1e-9, Clarabel is within 1e-7 of it, the fast
    // anchor is one that Clarabel also leaves still, and most steps meet the 1e-9 bound.
    let options = ModelOptions::default();
    let (mut checked, mut tight) = (0, 0);
    for design in common::public_designs() {
        let sheet = FlatSheet::new(&design).unwrap();
        let mut crawler = common::folded_fast(&sheet, &options, 120.0);
        let step = options.step_deg;
        for b in ramp(crawler.beta().to_degrees(), 180.0 - step, step) {
            let (_, support, s) = crawler.preview(b.to_radians(), Phase::Deflate).unwrap();
            if support.facet().points == crawler.support().facet().points {
                let p = crawler.slip_problem(&support, &s, crawler.pose());
                let (rel, same, msg) = compare(&p.r[..p.n], &p.d[..p.n], &p.w[..p.n]);
                assert!((-1e-7..=1e-9).contains(&rel), "β {b}: objective differs by {rel:e}: {msg}");
                assert!(same, "β {b}: anchors differ: {msg}");
                checked += 1;
                tight += usize::from(rel.abs() <= 1e-9);
            }
            crawler.step(b, Phase::Deflate).unwrap();
        }
    }
    assert!(checked > 300, "only {checked} steps compared");
    assert!(tight * 10 >= checked * 9, "only {tight} of {checked} within 1e-9");
}
