//! The drawing as shapes in the pattern's frame (mm, y up), each registered with the label
//! placer as it is drawn, then framed into one SVG with the notes and the print check.

use super::paper::{CHECK_BAR_MM, paper_for};
use crate::io::svg::label::{Labels, Rect, text_width};
use crate::io::svg::{escape, wrap};
use nalgebra::Vector2;
use std::fmt::Write;

/// The text under the drawing, mm (about 10 pt printed).
const NOTE_MM: f64 = 3.5;
/// The narrowest build sheet, mm: its notes need the room.
const MIN_WIDTH_MM: f64 = 180.0;

/// What the drawing holds, in the pattern's frame (mm, y up), before it is framed.
pub(super) enum Shape {
    Line(Vector2<f64>, Vector2<f64>, String),
    Poly(Vec<Vector2<f64>>, String),
    Dot(Vector2<f64>, f64, String),
    Text { at: Vector2<f64>, size: f64, text: String, upright: bool },
}

/// Shapes, and the labels that keep off them.
#[derive(Default)]
pub(super) struct Sketch {
    pub(super) shapes: Vec<Shape>,
    pub(super) labels: Labels,
}

impl Sketch {
    pub(super) fn line(&mut self, a: Vector2<f64>, b: Vector2<f64>, style: &str) {
        self.labels.line(a, b);
        self.shapes.push(Shape::Line(a, b, style.into()));
    }
    pub(super) fn poly(&mut self, pts: Vec<Vector2<f64>>, style: &str) {
        self.labels.polyline(&pts);
        self.shapes.push(Shape::Poly(pts, style.into()));
    }
    pub(super) fn arrow(
        &mut self,
        from: Vector2<f64>,
        dir: Vector2<f64>,
        len: f64,
        head: f64,
        style: &str,
    ) -> Vector2<f64> {
        let tip = from + dir * len;
        let side = Vector2::new(-dir.y, dir.x) * head * 0.5;
        self.line(from, tip, style);
        self.poly(vec![tip - dir * head + side, tip, tip - dir * head - side], style);
        tip
    }
    /// A label at the first free place of `candidates`.
    pub(super) fn label(&mut self, candidates: &[Vector2<f64>], size: f64, text: &str) {
        let at = self.labels.place(candidates, size, text);
        self.shapes.push(Shape::Text { at, size, text: text.into(), upright: true });
    }
    /// A text set by hand, kept clear of later labels.
    pub(super) fn text(&mut self, at: Vector2<f64>, size: f64, text: &str) {
        self.labels.keep_clear(Rect::of_text(at, size, text));
        self.shapes.push(Shape::Text { at, size, text: text.into(), upright: true });
    }
    /// A text read from below the page's left edge (turned a quarter CCW), centred on `at`'s y.
    pub(super) fn text_up(&mut self, at: Vector2<f64>, size: f64, text: &str) {
        let w = text_width(text, size);
        self.labels.keep_clear(Rect {
            min: Vector2::new(at.x - 0.8 * size, at.y - w / 2.0),
            max: Vector2::new(at.x + 0.25 * size, at.y + w / 2.0),
        });
        self.shapes.push(Shape::Text { at, size, text: text.into(), upright: false });
    }

    /// Every point drawn and every text's box, for the frame.
    fn extent(&self) -> (Vector2<f64>, Vector2<f64>) {
        let (mut min, mut max) = (Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY));
        let mut take = |p: Vector2<f64>| {
            min = min.inf(&p);
            max = max.sup(&p);
        };
        for s in &self.shapes {
            match s {
                Shape::Line(a, b, _) => [*a, *b].into_iter().for_each(&mut take),
                Shape::Poly(pts, _) => pts.iter().copied().for_each(&mut take),
                Shape::Dot(p, r, _) => {
                    [p - Vector2::repeat(*r), p + Vector2::repeat(*r)].into_iter().for_each(&mut take)
                }
                Shape::Text { .. } => {}
            }
        }
        for r in self.labels.boxes() {
            take(r.min);
            take(r.max);
        }
        (min, max)
    }

    /// The picture: the drawing framed with a margin of `pad` (at least [`MIN_WIDTH_MM`] wide),
    /// the notes under it a line each, then the print check.
    pub(super) fn into_svg(self, notes: &[String], pad: f64) -> String {
        let (min, max) = self.extent();
        let drawn_w = max.x - min.x + 2.0 * pad;
        let width = drawn_w.max(MIN_WIDTH_MM);
        let dx = (width - drawn_w) / 2.0 + pad;
        let to = |p: Vector2<f64>| (p.x - min.x + dx, max.y - p.y + pad);
        let drawn_h = max.y - min.y + 2.0 * pad;
        // A note's second and later lines are indented, so that each note reads as one.
        let (inner, indent) = (width - 2.0 * pad, 2.0 * NOTE_MM);
        let lines: Vec<(f64, String)> = notes
            .iter()
            .flat_map(|n| {
                let mut first = wrap(n, NOTE_MM, inner).into_iter();
                let head = first.next().map(|l| (0.0, l));
                let rest: String = first.collect::<Vec<_>>().join(" ");
                head.into_iter().chain(
                    wrap(&rest, NOTE_MM, inner - indent)
                        .into_iter()
                        .filter(|l| !l.is_empty())
                        .map(move |l| (indent, l)),
                )
            })
            .collect();
        let line_h = NOTE_MM * 1.35;
        let bar_y = drawn_h + line_h * (lines.len() as f64 + 1.0);
        let height = bar_y + line_h * 1.2 + NOTE_MM;
        let check = format!(
            "{CHECK_BAR_MM} mm: print at 100%, then measure. {width:.0} × {height:.0} mm: {}.",
            paper_for(width, height)
        );
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.1}mm" height="{height:.1}mm" viewBox="0 0 {width:.2} {height:.2}" font-family="sans-serif"><title>crease pattern</title><rect width="100%" height="100%" fill="white"/>"#
        );
        for shape in &self.shapes {
            match shape {
                Shape::Line(a, b, style) => {
                    let ((x1, y1), (x2, y2)) = (to(*a), to(*b));
                    let _ = write!(s, r#"<line x1="{x1:.2}" y1="{y1:.2}" x2="{x2:.2}" y2="{y2:.2}" {style}/>"#);
                }
                Shape::Poly(pts, style) => {
                    let coords: Vec<String> =
                        pts.iter().map(|p| to(*p)).map(|(x, y)| format!("{x:.2},{y:.2}")).collect();
                    let fill = if style.contains("fill=") { "" } else { r#"fill="none" "# };
                    let _ = write!(s, r#"<polyline {fill}{style} points="{}"/>"#, coords.join(" "));
                }
                Shape::Dot(p, r, style) => {
                    let (x, y) = to(*p);
                    let _ = write!(s, r#"<circle cx="{x:.2}" cy="{y:.2}" r="{r:.2}" {style}/>"#);
                }
                Shape::Text { at, size, text, upright } => {
                    let (x, y) = to(*at);
                    let turn =
                        if *upright { String::new() } else { format!(r#" transform="rotate(-90 {x:.2} {y:.2})""#) };
                    let _ = write!(
                        s,
                        r#"<text x="{x:.2}" y="{y:.2}" font-size="{size:.2}" text-anchor="middle"{turn}>{}</text>"#,
                        escape(text)
                    );
                }
            }
        }
        let mut y = drawn_h;
        for (indent, line) in &lines {
            y += line_h;
            let _ =
                write!(s, r#"<text x="{:.2}" y="{y:.2}" font-size="{NOTE_MM}">{}</text>"#, pad + indent, escape(line));
        }
        // The print check: a printer's "fit to page" would scale the sheet, and this bar with it.
        let (x0, x1) = (pad, pad + CHECK_BAR_MM);
        let (up, down) = (bar_y - 1.5, bar_y + 1.5);
        let _ = write!(
            s,
            r#"<g id="print-check" stroke="black" stroke-width="0.5"><line x1="{x0:.2}" y1="{bar_y:.2}" x2="{x1:.2}" y2="{bar_y:.2}"/><line x1="{x0:.2}" y1="{up:.2}" x2="{x0:.2}" y2="{down:.2}"/><line x1="{x1:.2}" y1="{up:.2}" x2="{x1:.2}" y2="{down:.2}"/></g>"#
        );
        let _ = write!(
            s,
            r#"<text x="{pad:.2}" y="{:.2}" font-size="{NOTE_MM}">{}</text>"#,
            bar_y + line_h * 1.2,
            escape(&check)
        );
        s.push_str("</svg>\n");
        s
    }
}
