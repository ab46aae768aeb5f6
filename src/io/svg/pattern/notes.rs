//! The notes under the drawing, a line each: what to cut and fold, and every length a person
//! marks, measured as they would measure it (from the nearer corner).

use super::{Placement, Pouch};
use crate::model::design::{Crease, Design, PointId};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;

/// Where a crease meets the edge, as a person measures it: the edge and the distance from its
/// nearer corner, mm.
pub fn crease_end_words(d: &Design, end: Vector2<f64>) -> String {
    let eps = 1e-6 * d.b.max(d.h);
    let (edge, from_a, a, from_b, b) = if end.y.abs() < eps {
        ("bottom", end.x, "K_BL", d.b - end.x, "K_BR")
    } else if (end.x - d.b).abs() < eps {
        ("right", end.y, "K_BR", d.h - end.y, "K_TR")
    } else if (end.y - d.h).abs() < eps {
        ("top", d.b - end.x, "K_TR", end.x, "K_TL")
    } else {
        ("left", d.h - end.y, "K_TL", end.y, "K_BL")
    };
    let (mm, corner) = if from_a <= from_b { (from_a, a) } else { (from_b, b) };
    if mm < 0.05 { format!("at {corner}") } else { format!("{edge} edge, {mm:.1} mm from {corner}") }
}

/// The notes under the drawing, one a thing to do or measure.
pub(super) fn notes(sheet: &FlatSheet, pouch: &Pouch, placement: Option<&Placement>) -> Vec<String> {
    let d = sheet.design();
    let v = Vector2::new(d.x_v, d.y_v);
    let mut notes = vec![
        "Cut the outline (black). Fold A, B and D as mountains (blue, solid) and C as the valley (red, dashed)."
            .to_string(),
        "FACE UP: the side drawn here looks up from the table; the pouch goes on it, across crease C.".to_string(),
    ];
    for c in Crease::ALL {
        notes.push(format!("Crease {c:?} meets the {}", crease_end_words(d, sheet.point(PointId::crease_end(c)) + v)));
    }
    notes.push(format!(
        "V at x_v = {:.1} mm, y_v = {:.1} mm from K_BL. Sectors at V: θ1 = {:.1}° (A to B), θ2 = {:.1}° (B to C), θ3 = {:.1}° (C to D), θ4 = {:.1}° (D to A); crease A leaves V at θv = {:.1}° from the sheet's x axis.",
        d.x_v,
        d.y_v,
        d.theta1,
        d.theta2,
        d.theta3,
        d.theta4(),
        d.theta_v
    ));
    notes.push(format!(
        "Pouch (shaded): {:.1} mm along C × {:.1} mm across, centred on C {:.1} mm from V ({:.0}% of the way to E_C), on the face up.",
        pouch.length_mm,
        pouch.width_mm,
        pouch.from_v_mm,
        100.0 * pouch.from_v_mm / sheet.point(PointId::EC).norm()
    ));
    match placement {
        Some(p) => notes.extend(p.words()),
        None => notes.push(
            "No schedule: which way it goes depends on the β window it runs; the black arrow is the sheet's x axis."
                .into(),
        ),
    }
    notes
}

#[cfg(test)]
mod tests {
    use super::super::samples::*;
    use super::*;

    #[test]
    fn crease_ends_are_measured_from_the_nearer_corner() {
        let d = Design::PAPER_III;
        let s = sheet(&d);
        let v = Vector2::new(d.x_v, d.y_v);
        let words: Vec<String> =
            Crease::ALL.iter().map(|&c| crease_end_words(&d, s.point(PointId::crease_end(c)) + v)).collect();
        // A at 60° from (27, 36) meets the top at x = 27 + 99/tan 60°; D runs along +x.
        assert_eq!(
            words,
            [
                "top edge, 5.8 mm from K_TR",
                "left edge, 26.2 mm from K_BL",
                "bottom edge, 42.2 mm from K_BR",
                "right edge, 36.0 mm from K_BR"
            ]
        );
    }
}
