//! The build sheet: the crease pattern to cut, at true scale (as the paper's Fig. 1A), with
//! every length a person marks written out, the pouch drawn to size, and how to lay the sheet
//! on the table and which way it will go.

mod notes;
mod paper;
mod placement;
mod pouch;
mod sketch;

pub use notes::crease_end_words;
use notes::notes;
pub use paper::CHECK_BAR_MM;
pub use placement::Placement;
pub use pouch::Pouch;
use sketch::{Shape, Sketch};

use super::label::{Rect, around};
use super::{MOUNTAIN, TRAVEL, VALLEY};
use crate::math::Pose;
use crate::model::crawl::Crawler;
use crate::model::design::{Crease, Design, PointId};
use crate::model::options::ModelOptions;
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use std::f64::consts::PI;

/// The crease pattern to cut, at true scale: the outline, the mountain creases blue, the valley
/// red and dashed, V with its sector angles, every corner and crease end named, the pouch to
/// size, the flat sheet's COM with its x axis and, from `placement` (a schedule's start), the
/// direction of travel; under the drawing, a line each: what to cut and fold, the face up, where
/// each crease meets the edge, V and its angles, the pouch, how to lay it down and which way it
/// goes, and a 50 mm print check with the paper it fits.
pub fn pattern_svg(sheet: &FlatSheet, options: &ModelOptions, placement: Option<&Placement>) -> String {
    let d: &Design = sheet.design();
    let v = Vector2::new(d.x_v, d.y_v);
    let at = |p: PointId| sheet.point(p) + v;
    let size = d.b.max(d.h);
    let font = (size * 0.04).clamp(3.0, 6.0);
    let mut k = Sketch::default();
    // The dimensions first: they stay where they are, and the labels keep off them.
    let gap = font * 2.8;
    let tick = |k: &mut Sketch, p: Vector2<f64>, along: Vector2<f64>| {
        k.line(p - along * font * 0.4, p + along * font * 0.4, r#"stroke="dimgray" stroke-width="0.3""#)
    };
    k.line(Vector2::new(0.0, -gap), Vector2::new(d.b, -gap), r#"stroke="dimgray" stroke-width="0.3""#);
    tick(&mut k, Vector2::new(0.0, -gap), Vector2::y());
    tick(&mut k, Vector2::new(d.b, -gap), Vector2::y());
    k.text(Vector2::new(d.b / 2.0, -gap - font * 1.25), font, &format!("b = {:.1} mm", d.b));
    k.line(Vector2::new(-gap, 0.0), Vector2::new(-gap, d.h), r#"stroke="dimgray" stroke-width="0.3""#);
    tick(&mut k, Vector2::new(-gap, 0.0), Vector2::x());
    tick(&mut k, Vector2::new(-gap, d.h), Vector2::x());
    k.text_up(Vector2::new(-gap - font * 0.45, d.h / 2.0), font, &format!("h = {:.1} mm", d.h));
    // The sheet and its creases.
    let outline = [PointId::KBL, PointId::KBR, PointId::KTR, PointId::KTL, PointId::KBL].map(at).to_vec();
    k.poly(outline, r#"stroke="black" stroke-width="0.6""#);
    let pouch = Pouch::on(sheet, options);
    let mut ring = pouch.corners.to_vec();
    ring.push(pouch.corners[0]);
    k.poly(ring, &format!(r#"stroke="{VALLEY}" stroke-width="0.35" fill="{VALLEY}" fill-opacity="0.12""#));
    for c in Crease::ALL {
        let (colour, dash) = if c == Crease::C { (VALLEY, r#" stroke-dasharray="3 1.5""#) } else { (MOUNTAIN, "") };
        k.line(v, at(PointId::crease_end(c)), &format!(r#"stroke="{colour}" stroke-width="0.8"{dash}"#));
    }
    k.line(Vector2::new(0.0, d.y_v), v, r#"stroke="darkgray" stroke-width="0.25" stroke-dasharray="1 1""#);
    k.line(Vector2::new(d.x_v, 0.0), v, r#"stroke="darkgray" stroke-width="0.25" stroke-dasharray="1 1""#);
    k.shapes.push(Shape::Dot(v, size * 0.008, r#"fill="black""#.into()));
    k.labels.keep_clear(Rect { min: v - Vector2::repeat(font * 0.3), max: v + Vector2::repeat(font * 0.3) });
    // The sector angles: an arc each at V, named in its middle.
    let rays: Vec<f64> = Crease::ALL.iter().map(|&c| at(PointId::crease_end(c)) - v).map(|r| r.y.atan2(r.x)).collect();
    let shortest = Crease::ALL.iter().map(|&c| (at(PointId::crease_end(c)) - v).norm()).fold(f64::INFINITY, f64::min);
    let arc_r = (font * 2.0).min(0.4 * shortest);
    let sectors = [d.theta1, d.theta2, d.theta3, d.theta4()];
    for (i, width) in sectors.iter().map(|w| w.to_radians()).enumerate() {
        // A small gap at either end keeps each sector's arc apart from its neighbours'.
        let gap = (4f64.to_radians()).min(width / 4.0);
        let arc: Vec<Vector2<f64>> = (0..=24)
            .map(|s| rays[i] + gap + (width - 2.0 * gap) * s as f64 / 24.0)
            .map(|a| v + Vector2::new(a.cos(), a.sin()) * arc_r)
            .collect();
        k.poly(arc, r#"stroke="dimgray" stroke-width="0.25""#);
    }
    // The COM, its x axis, and the direction of travel.
    let com = Crawler::at(sheet, options, Pose::default()).com();
    k.shapes.push(Shape::Dot(com, font * 0.35, r#"fill="none" stroke="black" stroke-width="0.4""#.into()));
    k.line(
        com - Vector2::new(font * 0.5, 0.0),
        com + Vector2::new(font * 0.5, 0.0),
        r#"stroke="black" stroke-width="0.3""#,
    );
    k.line(
        com - Vector2::new(0.0, font * 0.5),
        com + Vector2::new(0.0, font * 0.5),
        r#"stroke="black" stroke-width="0.3""#,
    );
    k.labels.keep_clear(Rect { min: com - Vector2::repeat(font * 0.5), max: com + Vector2::repeat(font * 0.5) });
    let reach = size * 0.2;
    let x_tip = k.arrow(com, Vector2::x(), reach, font * 0.8, r#"stroke="black" stroke-width="0.5""#);
    let travel = placement
        .and_then(Placement::travel_in_sheet_deg)
        .map(|a| Vector2::new(a.to_radians().cos(), a.to_radians().sin()));
    let travel_tip = travel.map(|dir| {
        k.arrow(com, dir, reach * 1.15, font * 1.0, &format!(r#"stroke="{TRAVEL}" stroke-width="0.9" class="travel""#))
    });
    // V's name in its widest sector, then each sector's name inside its own.
    let widest = (0..4).max_by(|&a, &b| sectors[a].total_cmp(&sectors[b])).unwrap_or(0);
    let middle = |i: usize| rays[i] + sectors[i].to_radians() / 2.0;
    k.label(&around(v, middle(widest), &[font * 1.1, font * 1.6], font * 0.8)[..6], font * 0.8, "V");
    for (i, width) in sectors.iter().map(|w| w.to_radians()).enumerate() {
        let name_size = font * 0.7;
        let mut places = Vec::new();
        for r in [arc_r + font * 0.9, arc_r + font * 1.6, arc_r + font * 2.5, arc_r + font * 3.5] {
            for f in [0.0, 0.2, -0.2, 0.35, -0.35] {
                let a = rays[i] + width * (0.5 + f);
                places.push(v + Vector2::new(a.cos(), a.sin()) * r - Vector2::new(0.0, 0.3 * name_size));
            }
        }
        k.label(&places, name_size, &format!("θ{}", i + 1));
    }
    // The crease ends' and the corners' names, just outside the sheet.
    for c in Crease::ALL {
        let end = at(PointId::crease_end(c));
        let out = end - v;
        k.label(&around(end, out.y.atan2(out.x), &[font * 1.0, font * 1.6], font * 0.8), font * 0.8, &format!("{c:?}"));
    }
    for (corner, towards) in
        [(PointId::KBL, 225.0f64), (PointId::KBR, 315.0), (PointId::KTR, 45.0), (PointId::KTL, 135.0)]
    {
        k.label(
            &around(at(corner), towards.to_radians(), &[font * 1.2, font * 1.8, font * 2.5], font * 0.7),
            font * 0.7,
            corner.name(),
        );
    }
    // The pouch's name beside it, on either side.
    let c_dir = (at(PointId::EC) - v).normalize();
    let centre = v + c_dir * pouch.from_v_mm;
    let side = Vector2::new(-c_dir.y, c_dir.x);
    let room = pouch.width_mm / 2.0 + font * 0.9;
    let places: Vec<Vector2<f64>> = [1.0, -1.0, 1.6, -1.6]
        .iter()
        .flat_map(|s| [0.0, 0.3, -0.3].map(|f| centre + side * room * *s + c_dir * pouch.length_mm * f))
        .collect();
    k.label(&places, font * 0.7, "pouch");
    k.label(&around(com, -PI / 4.0, &[font * 1.3, font * 2.0], font * 0.7), font * 0.7, "COM");
    k.label(&around(x_tip, 0.0, &[font * 1.6, font * 2.4], font * 0.7), font * 0.7, "sheet x");
    if let (Some(tip), Some(dir)) = (travel_tip, travel) {
        k.label(
            &around(tip, dir.y.atan2(dir.x), &[font * 1.6, font * 2.4, font * 3.2], font * 0.7),
            font * 0.7,
            "travel",
        );
    }
    k.into_svg(&notes(sheet, &pouch, placement), font)
}

/// The designs the build sheet's tests draw.
#[cfg(test)]
mod samples {
    use crate::model::design::Design;
    use crate::model::sheet::FlatSheet;

    /// The paper's three, a symmetric sheet, and an S-curve answer whose vertex sits near an
    /// edge (crease C 15 mm long: its labels crowd).
    pub(super) fn designs() -> [Design; 5] {
        [
            Design::PAPER_I,
            Design::PAPER_II,
            Design::PAPER_III,
            Design {
                b: 90.0,
                h: 108.2,
                theta1: 117.4,
                theta2: 62.6,
                theta3: 62.6,
                theta_v: 270.0,
                x_v: 45.0,
                y_v: 34.7,
            },
            Design {
                b: 90.0,
                h: 104.7,
                theta1: 94.29,
                theta2: 41.6,
                theta3: 94.97,
                theta_v: 234.95,
                x_v: 75.05,
                y_v: 68.85,
            },
        ]
    }

    pub(super) fn sheet(d: &Design) -> FlatSheet {
        FlatSheet::new(d).unwrap()
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::samples::*;
    use super::*;

    #[test]
    fn the_build_sheet_writes_out_what_a_person_cuts_and_marks() {
        let placement = Placement { com: [10.0, -5.0], heading_deg: -85.8, travel_deg: Some(4.0) };
        for d in designs() {
            for p in [None, Some(&placement)] {
                let svg = pattern_svg(&sheet(&d), &ModelOptions::default(), p);
                assert_well_formed(&svg);
                assert_text_inside(&svg);
                // The print check: a 50 mm bar at true scale (the viewBox is in mm), and the paper.
                let bar = svg.split("id=\"print-check\"").nth(1).unwrap().split("<line").nth(1).unwrap();
                assert!((attr(bar, "x2").unwrap() - attr(bar, "x1").unwrap() - CHECK_BAR_MM).abs() < 0.02, "{bar}");
                assert!(
                    svg.contains("50 mm: print at 100%, then measure") && svg.contains(": fits A4 portrait."),
                    "{svg}"
                );
                // The notes, read as one text (a note may wrap onto the next line).
                let said: Vec<String> = text_boxes(&svg).into_iter().map(|b| b.4).collect();
                let said = said.join(" ");
                for c in ["A", "B", "C", "D"] {
                    assert!(said.contains(&format!("Crease {c} meets the ")), "{c}");
                }
                assert!(said.contains(" mm along C × ") && said.contains(" mm from V ("), "{said}");
                for k in 1..=4 {
                    assert!(svg.contains(&format!(">θ{k}</text>")), "θ{k} drawn at V");
                }
                // The labels in the drawing cover one another nowhere.
                let boxes = text_boxes(&svg);
                for (i, a) in boxes.iter().enumerate() {
                    for b in &boxes[i + 1..] {
                        let apart = a.2 <= b.0 || b.2 <= a.0 || a.3 <= b.1 || b.3 <= a.1;
                        assert!(apart, "{d:?}: {:?} overlaps {:?}", a.4, b.4);
                    }
                }
                assert_eq!(svg.contains("class=\"travel\""), p.is_some(), "the travel arrow only with a schedule");
                assert_eq!(svg.contains("Direction of travel (the green arrow)"), p.is_some());
            }
        }
    }

    #[test]
    fn the_vertex_name_sits_on_no_crease() {
        for d in designs() {
            let svg = pattern_svg(&sheet(&d), &ModelOptions::default(), None);
            let label = svg.split("<text").find(|t| t.contains(">V</text>")).unwrap();
            let size = attr(label, "font-size").unwrap();
            // The glyph's middle: a third of its height above the baseline.
            let p = Vector2::new(attr(label, "x").unwrap(), attr(label, "y").unwrap() - size / 3.0);
            for crease in svg
                .split("<line")
                .filter(|l| l.contains(r#"stroke-width="0.8""#) && (l.contains(MOUNTAIN) || l.contains(VALLEY)))
            {
                let (a, b) = (
                    Vector2::new(attr(crease, "x1").unwrap(), attr(crease, "y1").unwrap()),
                    Vector2::new(attr(crease, "x2").unwrap(), attr(crease, "y2").unwrap()),
                );
                let t = ((p - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
                let off = (p - (a + (b - a) * t)).norm();
                assert!(off >= 0.6 * size, "{d:?}: V is {off:.2} from a crease (font {size:.2})");
            }
        }
    }
}
