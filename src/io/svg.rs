//! Pictures, as SVG in mm: the crease pattern to cut, a target with the path predicted for it,
//! and a design's deflation path with its modes coloured. Plain strings, no dependencies.

use crate::model::analysis::{Mode, ModeKind};
use crate::model::design::{Crease, Design, PointId};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use std::fmt::Write;

/// The colours the paper uses: mountains blue, the valley red.
const MOUNTAIN: &str = "#1f5fbf";
const VALLEY: &str = "#d62728";

/// Maps world mm onto the picture: y up in the world, down in SVG; a margin around the box.
struct Frame {
    min: Vector2<f64>,
    max: Vector2<f64>,
    margin: f64,
}

impl Frame {
    fn around(points: impl Iterator<Item = Vector2<f64>>, margin: f64) -> Frame {
        let (mut min, mut max) = (Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY));
        for p in points {
            min = min.inf(&p);
            max = max.sup(&p);
        }
        if !min.x.is_finite() {
            (min, max) = (Vector2::zeros(), Vector2::repeat(1.0));
        }
        // Never a zero-size picture.
        let pad = ((max - min).max() * 0.02).max(1.0);
        Frame { min: min - Vector2::repeat(pad), max: max + Vector2::repeat(pad), margin }
    }
    fn x(&self, p: Vector2<f64>) -> f64 {
        p.x - self.min.x + self.margin
    }
    fn y(&self, p: Vector2<f64>) -> f64 {
        self.max.y - p.y + self.margin
    }
    fn width(&self) -> f64 {
        self.max.x - self.min.x + 2.0 * self.margin
    }
    fn height(&self) -> f64 {
        self.max.y - self.min.y + 2.0 * self.margin
    }
    fn open(&self, out: &mut String, title: &str) {
        let (w, h) = (self.width(), self.height());
        let _ = write!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.1}mm" height="{h:.1}mm" viewBox="0 0 {w:.2} {h:.2}" font-family="sans-serif"><title>{}</title><rect width="100%" height="100%" fill="white"/>"#,
            escape(title)
        );
    }
    fn polyline(&self, out: &mut String, pts: &[Vector2<f64>], style: &str) {
        let coords: Vec<String> = pts.iter().map(|p| format!("{:.2},{:.2}", self.x(*p), self.y(*p))).collect();
        let _ = write!(out, r#"<polyline fill="none" {style} points="{}"/>"#, coords.join(" "));
    }
    fn line(&self, out: &mut String, a: Vector2<f64>, b: Vector2<f64>, style: &str) {
        let _ = write!(out, r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" {style}/>"#, self.x(a), self.y(a), self.x(b), self.y(b));
    }
    fn text(&self, out: &mut String, p: Vector2<f64>, size: f64, anchor: &str, text: &str) {
        let _ = write!(out, r#"<text x="{:.2}" y="{:.2}" font-size="{size:.2}" text-anchor="{anchor}">{}</text>"#, self.x(p), self.y(p), escape(text));
    }
    fn dot(&self, out: &mut String, p: Vector2<f64>, r: f64, style: &str) {
        let _ = write!(out, r#"<circle cx="{:.2}" cy="{:.2}" r="{r:.2}" {style}/>"#, self.x(p), self.y(p));
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The crease pattern to cut (as the paper's Fig. 1A): the sheet's outline, the mountain
/// creases blue, the valley red, the vertex, and the dimensions in mm and degrees.
pub fn pattern_svg(sheet: &FlatSheet) -> String {
    let d: &Design = sheet.design();
    let origin = Vector2::new(d.x_v, d.y_v);
    let at = |p: PointId| sheet.point(p) + origin;
    let size = d.b.max(d.h);
    let font = size * 0.045;
    let frame = Frame::around([Vector2::zeros(), Vector2::new(d.b, d.h)].into_iter(), size * 0.22);
    let mut s = String::new();
    frame.open(&mut s, "crease pattern");
    let outline = [PointId::KBL, PointId::KBR, PointId::KTR, PointId::KTL, PointId::KBL].map(at);
    frame.polyline(&mut s, &outline, r#"stroke="black" stroke-width="0.6""#);
    for c in [Crease::A, Crease::B, Crease::C, Crease::D] {
        let (colour, dash) = if c == Crease::C { (VALLEY, r#" stroke-dasharray="3 1.5""#) } else { (MOUNTAIN, "") };
        let end = at(PointId::crease_end(c));
        frame.line(&mut s, origin, end, &format!(r#"stroke="{colour}" stroke-width="0.8"{dash}"#));
        // The crease's name just outside the sheet, where its end meets the edge.
        let label = end + (end - origin).normalize() * font * 1.1 - Vector2::new(0.0, font * 0.35);
        frame.text(&mut s, label, font * 0.8, "middle", &format!("{c:?}"));
    }
    frame.dot(&mut s, origin, size * 0.01, r#"fill="black""#);
    frame.text(&mut s, origin + Vector2::new(font * 0.6, -font * 1.2), font * 0.8, "start", "V");
    // Dimensions: b under the sheet, h to its left, the vertex's place from the lower-left corner.
    let gap = font * 1.5;
    frame.line(&mut s, Vector2::new(0.0, -gap), Vector2::new(d.b, -gap), r#"stroke="dimgray" stroke-width="0.3""#);
    frame.text(&mut s, Vector2::new(d.b / 2.0, -gap - font * 1.2), font, "middle", &format!("b = {:.1} mm", d.b));
    frame.line(&mut s, Vector2::new(-gap, 0.0), Vector2::new(-gap, d.h), r#"stroke="dimgray" stroke-width="0.3""#);
    let h_at = Vector2::new(-gap - font * 0.6, d.h / 2.0);
    let _ = write!(
        s,
        r#"<text x="{:.2}" y="{:.2}" font-size="{font:.2}" text-anchor="middle" transform="rotate(-90 {:.2} {:.2})">h = {:.1} mm</text>"#,
        frame.x(h_at),
        frame.y(h_at),
        frame.x(h_at),
        frame.y(h_at),
        d.h
    );
    frame.line(&mut s, Vector2::new(0.0, d.y_v), origin, r#"stroke="darkgray" stroke-width="0.25" stroke-dasharray="1 1""#);
    frame.line(&mut s, Vector2::new(d.x_v, 0.0), origin, r#"stroke="darkgray" stroke-width="0.25" stroke-dasharray="1 1""#);
    frame.text(&mut s, Vector2::new(d.x_v / 2.0, d.y_v + font * 0.4), font * 0.7, "middle", &format!("x_v = {:.1}", d.x_v));
    frame.text(&mut s, Vector2::new(d.x_v + font * 0.4, d.y_v / 2.0), font * 0.7, "start", &format!("y_v = {:.1}", d.y_v));
    let angles = format!("θ1 = {:.1}°  θ2 = {:.1}°  θ3 = {:.1}°  θ4 = {:.1}°  θv = {:.1}°", d.theta1, d.theta2, d.theta3, d.theta4(), d.theta_v);
    frame.text(&mut s, Vector2::new(d.b / 2.0, d.h + font * 1.4), font * 0.75, "middle", &angles);
    frame.text(&mut s, Vector2::new(d.b / 2.0, d.h + font * 2.6), font * 0.7, "middle", "mountain A, B, D (blue)   valley C (red, dashed)");
    s.push_str("</svg>\n");
    s
}

/// A scale bar of a round length near a fifth of `span`, at the picture's lower left.
fn scale_bar(frame: &Frame, s: &mut String, span: f64, font: f64) {
    let raw = span / 5.0;
    let unit = 10f64.powf(raw.log10().floor());
    let len = [1.0, 2.0, 5.0, 10.0].into_iter().map(|k| k * unit).rfind(|l| *l <= raw).unwrap_or(unit);
    let a = Vector2::new(frame.min.x, frame.min.y) + Vector2::new(font, font);
    frame.line(s, a, a + Vector2::new(len, 0.0), r#"stroke="black" stroke-width="0.8""#);
    frame.text(s, a + Vector2::new(len / 2.0, font * 0.5), font * 0.8, "middle", &format!("{len} mm"));
}

/// The target (grey) and the predicted path (blue) over each other: cycle ends dotted, segment
/// switches marked, the start ringed, the error figures and a scale bar.
pub fn path_svg(target: &[Vector2<f64>], predicted: &[Vector2<f64>], switches: &[usize], caption: &str) -> String {
    let frame = Frame::around(target.iter().chain(predicted).copied(), 0.0);
    let span = (frame.max - frame.min).max();
    let font = span * 0.022;
    let frame = Frame { margin: font * 2.0, ..frame };
    let mut s = String::new();
    frame.open(&mut s, "target and predicted path");
    let w = span * 0.004;
    frame.polyline(&mut s, target, &format!(r#"stroke="silver" stroke-width="{:.2}" stroke-linecap="round""#, w * 4.0));
    frame.polyline(&mut s, predicted, &format!(r#"stroke="{MOUNTAIN}" stroke-width="{w:.2}""#));
    for p in predicted.iter().skip(1) {
        frame.dot(&mut s, *p, w * 1.2, &format!(r#"fill="{MOUNTAIN}""#));
    }
    for &i in switches {
        if let Some(p) = predicted.get(i) {
            frame.dot(&mut s, *p, w * 3.0, &format!(r#"fill="none" stroke="{VALLEY}" stroke-width="{:.2}""#, w * 0.8));
        }
    }
    if let Some(p) = predicted.first() {
        frame.dot(&mut s, *p, w * 3.5, &format!(r#"fill="none" stroke="black" stroke-width="{w:.2}""#));
    }
    scale_bar(&frame, &mut s, span, font);
    frame.text(&mut s, Vector2::new(frame.min.x, frame.max.y) + Vector2::new(0.0, -font), font, "start", caption);
    frame.text(&mut s, Vector2::new(frame.min.x, frame.max.y) + Vector2::new(0.0, -2.2 * font), font * 0.8, "start", "grey: target   blue: predicted, dots at cycle ends   red rings: segment switches");
    s.push_str("</svg>\n");
    s
}

/// A design's deflation path (COM positions by β), each mode in its colour: straight black,
/// left green, right orange; transition points grey.
pub fn trajectory_svg(path: &[(f64, Vector2<f64>)], modes: &[Mode], caption: &str) -> String {
    let frame = Frame::around(path.iter().map(|p| p.1), 0.0);
    let span = (frame.max - frame.min).max();
    let font = span * 0.04;
    let frame = Frame { margin: font * 2.5, ..frame };
    let mut s = String::new();
    frame.open(&mut s, "deflation path");
    let w = span * 0.006;
    let colour = |beta: f64| {
        modes.iter().find(|m| beta >= m.beta_min - 1e-9 && beta <= m.beta_max + 1e-9).map_or("silver", |m| match m.kind {
            ModeKind::Straight => "black",
            ModeKind::Left => "forestgreen",
            ModeKind::Right => "darkorange",
        })
    };
    for pair in path.windows(2) {
        let beta = 0.5 * (pair[0].0 + pair[1].0);
        frame.line(&mut s, pair[0].1, pair[1].1, &format!(r#"stroke="{}" stroke-width="{w:.2}" stroke-linecap="round""#, colour(beta)));
    }
    if let (Some(first), Some(last)) = (path.first(), path.last()) {
        frame.text(&mut s, first.1, font * 0.7, "start", &format!("{:.0}°", first.0));
        frame.text(&mut s, last.1, font * 0.7, "start", &format!("{:.0}°", last.0));
    }
    scale_bar(&frame, &mut s, span, font);
    frame.text(&mut s, Vector2::new(frame.min.x, frame.max.y) + Vector2::new(0.0, -font), font, "start", caption);
    frame.text(&mut s, Vector2::new(frame.min.x, frame.max.y) + Vector2::new(0.0, -2.2 * font), font * 0.75, "start", "straight black, left green, right orange, transitions grey");
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pictures_are_well_formed_and_finite() {
        let d = Design { b: 90.0, h: 135.0, theta1: 140.0, theta2: 100.0, theta3: 60.0, theta_v: 60.0, x_v: 27.0, y_v: 36.0 };
        let pattern = pattern_svg(&FlatSheet::new(&d).unwrap());
        let path = path_svg(&[Vector2::zeros(), Vector2::new(100.0, 0.0)], &[Vector2::zeros(), Vector2::new(50.0, 1.0), Vector2::new(99.0, 0.5)], &[1], "error <1 mm");
        let flat = trajectory_svg(&[(120.0, Vector2::zeros()), (120.5, Vector2::zeros())], &[], "");
        for svg in [&pattern, &path, &flat] {
            assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
            assert_eq!(svg.matches('<').count(), svg.matches('>').count());
        }
        assert_eq!(pattern.matches(VALLEY).count(), 1);
        assert_eq!(pattern.matches(MOUNTAIN).count(), 3);
        assert!(path.contains("&lt;1 mm"));
    }
}
