//! Closed-form kinematics: closure of the rotation chain and agreement with a direct
//! spherical solve, over random valid designs and β.

mod common;

use origami_crawl::FlatSheet;
use origami_crawl::math::{rotation, wrap};
use origami_crawl::model::design::Panel;
use origami_crawl::model::kinematics::{FoldedShape, MassModel, fold_angles, panel_rotations, reachable};
use origami_crawl::reference::fold_angles_spherical;
use proptest::prelude::*;

proptest! {
    #![proptest_config(common::seeded(2000, 102))]

    #[test]
    fn closure_and_spherical_solve(design in common::valid_design(), beta_deg in 60.0f64..179.9) {
        let sheet = FlatSheet::new(&design).unwrap();
        let beta = beta_deg.to_radians();
        // Past the lock-up angle no configuration exists; margin for the double root there.
        prop_assume!(reachable(&sheet, beta - 0.5f64.to_radians()));
        let f = fold_angles(&sheet, beta);
        let r = panel_rotations(&sheet, &f);
        // R_P4 · Rot(A, ρ_A) = R_P1.
        let closure = (r[3] * rotation(sheet.crease_dir()[0].push(0.0), f.rho[0]) - r[0]).norm();
        prop_assert!(closure < 1e-9, "closure error {closure}");
        // The folded shape turns its panels by the closed forms' own sines and cosines: as the
        // angles' do.
        let shape = FoldedShape::new(&sheet, &MassModel::new(&sheet, 3e-4, 0.0, 0.5), beta);
        for p in Panel::ALL {
            let (closed, by_trig) = (shape.panel_rotation(p), r[p as usize]);
            prop_assert!((closed - by_trig).norm() < 1e-13, "{p:?}: {closed} against {by_trig}");
        }
        let g = fold_angles_spherical(&sheet, beta);
        for i in 0..4 {
            let diff = wrap(f.rho[i] - g.rho[i]).abs().to_degrees();
            prop_assert!(diff < 1e-7, "crease {i}: closed form {f:?} vs spherical {g:?}");
        }
        // The mountain branch: A, B, D fold the other way from the valley C.
        prop_assert!(f.rho[2] > 0.0);
    }

    #[test]
    fn folding_preserves_every_length_within_a_panel(design in common::valid_design(), beta_deg in 100.0f64..179.9) {
        let sheet = FlatSheet::new(&design).unwrap();
        prop_assume!(reachable(&sheet, beta_deg.to_radians()));
        let mass = MassModel::new(&sheet, 3e-4, 0.0, 0.5);
        let shape = FoldedShape::new(&sheet, &mass, beta_deg.to_radians());
        for panel in sheet.panels() {
            for &a in &panel.polygon {
                for &b in &panel.polygon {
                    let flat = (sheet.point(a) - sheet.point(b)).norm();
                    let folded = (shape.point(a) - shape.point(b)).norm();
                    prop_assert!((flat - folded).abs() < 1e-9, "{a}–{b}: {flat} vs {folded}");
                }
            }
        }
        // The COM is the area-weighted mean of the panels' folded centroids.
        let com = Panel::ALL.iter().map(|&p| shape.panel_centroid(p) * sheet.panels()[p as usize].area).sum::<nalgebra::Vector3<f64>>() / sheet.area();
        prop_assert!((com - shape.com()).norm() < 1e-9);
        // The sheet really folds as asked: the dihedral angle between P2 and P3 across crease C
        // is ρ_C = 180° − β, and every fold angle is the angle between its panels' normals.
        let normal = |p: Panel| shape.panel_rotation(p).column(2).into_owned();
        let rho = shape.fold_angles().rho;
        for (a, b, crease) in [(Panel::P1, Panel::P2, 1), (Panel::P2, Panel::P3, 2), (Panel::P3, Panel::P4, 3), (Panel::P4, Panel::P1, 0)] {
            let between = normal(a).dot(&normal(b)).clamp(-1.0, 1.0).acos();
            prop_assert!((between - rho[crease].abs()).abs() < 1e-7, "crease {crease}: normals {between} vs |ρ| {}", rho[crease].abs());
        }
        prop_assert!((rho[2] - (std::f64::consts::PI - beta_deg.to_radians())).abs() < 1e-12);
    }
}

#[test]
fn flat_at_180() {
    let sheet = FlatSheet::new(&common::design_iii()).unwrap();
    let f = fold_angles(&sheet, std::f64::consts::PI);
    assert_eq!(f.rho, [0.0; 4]);
}
