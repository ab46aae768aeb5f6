//! The build sheet: the crease pattern to cut, at true scale (as the paper's Fig. 1A), with
//! every length a person marks written out, the pouch drawn to size, and how to lay the sheet
//! on the table and which way it will go.

use super::label::{Labels, Rect, around, text_width};
use super::{MOUNTAIN, TRAVEL, VALLEY, escape, wrap};
use crate::math::Pose;
use crate::model::crawl::Crawler;
use crate::model::design::{Crease, Design, PointId};
use crate::model::options::ModelOptions;
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use std::f64::consts::PI;
use std::fmt::Write;

/// The length of the crease pattern's print check, mm.
pub const CHECK_BAR_MM: f64 = 50.0;
/// The text under the drawing, mm (about 10 pt printed).
const NOTE_MM: f64 = 3.5;
/// The narrowest build sheet, mm: its notes need the room.
const MIN_WIDTH_MM: f64 = 180.0;

/// Where a schedule puts the sheet on the table and where its first cycle takes it, in world mm
/// and degrees CCW from the table's x axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// The flat sheet's COM at the start.
    pub com: [f64; 2],
    /// The sheet's own x axis on the table.
    pub heading_deg: f64,
    /// The direction of the first cycle's COM motion on the table; None when it barely moves.
    pub travel_deg: Option<f64>,
}

/// Degrees into (−180, 180].
fn wrapped(deg: f64) -> f64 {
    let w = deg.rem_euclid(360.0);
    if w > 180.0 { w - 360.0 } else { w }
}

impl Placement {
    /// The direction of travel in the sheet's own frame (its x axis 0°), degrees.
    pub fn travel_in_sheet_deg(&self) -> Option<f64> {
        self.travel_deg.map(|t| wrapped(t - self.heading_deg))
    }

    /// How to lay the sheet down and which way it goes, in words.
    ///
    /// ```
    /// use origami_crawl::io::svg::Placement;
    /// let p = Placement { com: [0.0, 0.0], heading_deg: -90.0, travel_deg: Some(0.0) };
    /// let [place, travel] = p.words();
    /// assert!(place.contains("right edge (K_BR–K_TR) faces -90.0°"), "{place}");
    /// assert!(travel.contains("90.0° in the sheet's frame") && travel.contains("top edge"), "{travel}");
    /// ```
    pub fn words(&self) -> [String; 2] {
        // Rounded to what is printed, so that −0.01 reads 0.0, not −0.0.
        let [x, y] = self.com.map(|c| if c.abs() < 0.05 { 0.0 } else { c });
        let place = format!(
            "On the table: put the COM on ({x:.1}, {y:.1}) mm and turn the sheet so that its right edge (K_BR–K_TR) faces {:.1}° CCW from the table's x axis; the black arrow, the sheet's x axis, points that way.",
            wrapped(self.heading_deg)
        );
        let travel = match (self.travel_deg, self.travel_in_sheet_deg()) {
            (Some(t), Some(a)) => {
                let edge = ["right", "top", "left", "bottom"][(((a + 45.0).rem_euclid(360.0)) / 90.0) as usize % 4];
                format!(
                    "Direction of travel (the green arrow): the first cycle moves the COM towards {a:.1}° in the sheet's frame, {:.1}° on the table; the {edge} edge leads.",
                    wrapped(t)
                )
            }
            _ => "Direction of travel: the first cycle barely moves the COM, so none is drawn.".to_string(),
        };
        [place, travel]
    }
}

/// The pouch drawn on crease C: the model sees it only as a point mass at `pouch_position`
/// (a fraction of V to E_C), so its size is a build choice. It is centred there (kept 15% of
/// the crease from either end), 40% of the crease long at most, half as wide as long at most,
/// and its near corners keep a fifth of their room from creases B and D and the edges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pouch {
    /// Its centre's distance from V along C, mm.
    pub from_v_mm: f64,
    /// Along C, mm.
    pub length_mm: f64,
    /// Across C, mm.
    pub width_mm: f64,
    /// Its corners in the pattern's frame (the lower-left corner at the origin), mm.
    pub corners: [Vector2<f64>; 4],
}

impl Pouch {
    pub fn on(sheet: &FlatSheet, options: &ModelOptions) -> Pouch {
        let d = sheet.design();
        let origin = Vector2::new(d.x_v, d.y_v);
        let c = sheet.point(PointId::EC);
        let len = c.norm();
        let dir = c / len;
        let across = Vector2::new(-dir.y, dir.x);
        let t = (options.pouch_position * len).clamp(0.15 * len, 0.85 * len);
        let mut half_l = (0.2 * len).min(t - 0.1 * len).min(0.95 * len - t);
        // Room from creases B and D at the pouch's near end: a sector of over 90° leaves V nearest.
        let narrowest = d.theta2.min(d.theta3).min(90.0).to_radians();
        let mut half_w = (half_l / 2.0).min(0.8 * (t - half_l) * narrowest.sin());
        let corners = |l: f64, w: f64| {
            [
                origin + dir * (t - l) - across * w,
                origin + dir * (t + l) - across * w,
                origin + dir * (t + l) + across * w,
                origin + dir * (t - l) + across * w,
            ]
        };
        let inside = |p: &Vector2<f64>| p.x > 0.0 && p.y > 0.0 && p.x < d.b && p.y < d.h;
        for _ in 0..60 {
            if corners(half_l, half_w).iter().all(inside) {
                break;
            }
            (half_l, half_w) = (half_l * 0.9, half_w * 0.9);
        }
        Pouch { from_v_mm: t, length_mm: 2.0 * half_l, width_mm: 2.0 * half_w, corners: corners(half_l, half_w) }
    }
}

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

/// What the drawing holds, in the pattern's frame (mm, y up), before it is framed.
enum Shape {
    Line(Vector2<f64>, Vector2<f64>, String),
    Poly(Vec<Vector2<f64>>, String),
    Dot(Vector2<f64>, f64, String),
    Text { at: Vector2<f64>, size: f64, text: String, upright: bool },
}

/// Shapes, and the labels that keep off them.
#[derive(Default)]
struct Sketch {
    shapes: Vec<Shape>,
    labels: Labels,
}

impl Sketch {
    fn line(&mut self, a: Vector2<f64>, b: Vector2<f64>, style: &str) {
        self.labels.line(a, b);
        self.shapes.push(Shape::Line(a, b, style.into()));
    }
    fn poly(&mut self, pts: Vec<Vector2<f64>>, style: &str) {
        self.labels.polyline(&pts);
        self.shapes.push(Shape::Poly(pts, style.into()));
    }
    fn arrow(&mut self, from: Vector2<f64>, dir: Vector2<f64>, len: f64, head: f64, style: &str) -> Vector2<f64> {
        let tip = from + dir * len;
        let side = Vector2::new(-dir.y, dir.x) * head * 0.5;
        self.line(from, tip, style);
        self.poly(vec![tip - dir * head + side, tip, tip - dir * head - side], style);
        tip
    }
    /// A label at the first free place of `candidates`.
    fn label(&mut self, candidates: &[Vector2<f64>], size: f64, text: &str) {
        let at = self.labels.place(candidates, size, text);
        self.shapes.push(Shape::Text { at, size, text: text.into(), upright: true });
    }
    /// A text set by hand, kept clear of later labels.
    fn text(&mut self, at: Vector2<f64>, size: f64, text: &str) {
        self.labels.keep_clear(Rect::of_text(at, size, text));
        self.shapes.push(Shape::Text { at, size, text: text.into(), upright: true });
    }
    /// A text read from below the page's left edge (turned a quarter CCW), centred on `at`'s y.
    fn text_up(&mut self, at: Vector2<f64>, size: f64, text: &str) {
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
}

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

/// The notes under the drawing, one a thing to do or measure.
fn notes(sheet: &FlatSheet, pouch: &Pouch, placement: Option<&Placement>) -> Vec<String> {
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

impl Sketch {
    /// The picture: the drawing framed with a margin of `pad` (at least [`MIN_WIDTH_MM`] wide),
    /// the notes under it a line each, then the print check.
    fn into_svg(self, notes: &[String], pad: f64) -> String {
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

/// The smallest common paper a picture of `w` × `h` mm fits, either way round, inside a
/// printer's margins.
fn paper_for(w: f64, h: f64) -> String {
    let (short, long) = (w.min(h), w.max(h));
    let turned = |pw: f64| if w <= pw - 10.0 { "portrait" } else { "landscape" };
    for (name, pw, ph) in [
        ("A4", 210.0, 297.0),
        ("US Letter", 215.9, 279.4),
        ("A3", 297.0, 420.0),
        ("A2", 420.0, 594.0),
        ("A1", 594.0, 841.0),
        ("A0", 841.0, 1189.0),
    ] {
        // A printer keeps about 5 mm of each edge blank.
        if short <= pw - 10.0 && long <= ph - 10.0 {
            return format!("fits {name} {}", turned(pw));
        }
    }
    "larger than A0: print it in tiles at 100%".into()
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;

    /// The paper's three, a symmetric sheet, and an S-curve answer whose vertex sits near an
    /// edge (crease C 15 mm long: its labels crowd).
    fn designs() -> [Design; 5] {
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

    fn sheet(d: &Design) -> FlatSheet {
        FlatSheet::new(d).unwrap()
    }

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

    #[test]
    fn the_pouch_lies_on_c_between_creases_b_and_d_and_inside_the_sheet() {
        for d in designs() {
            for position in [0.0, 0.3, 0.5, 0.9, 1.0] {
                let s = sheet(&d);
                let pouch = Pouch::on(&s, &ModelOptions { pouch_position: position, ..ModelOptions::default() });
                let v = Vector2::new(d.x_v, d.y_v);
                let c = s.point(PointId::EC);
                assert!(
                    pouch.length_mm > 0.05 * c.norm()
                        && pouch.width_mm > 0.0
                        && pouch.width_mm <= pouch.length_mm / 2.0 + 1e-9,
                    "{pouch:?}"
                );
                for p in pouch.corners {
                    assert!(p.x > 0.0 && p.y > 0.0 && p.x < d.b && p.y < d.h, "{d:?}: {p:?} off the sheet");
                    // Within sectors θ2 and θ3: its angle from C between −θ2 and θ3.
                    let r = p - v;
                    let off = (c.x * r.y - c.y * r.x).atan2(c.dot(&r)).to_degrees();
                    assert!(off > -d.theta2 && off < d.theta3, "{d:?}: a corner {off:.1}° from C");
                }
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

    #[test]
    fn the_words_say_where_to_put_the_sheet_and_which_edge_leads() {
        let p = Placement { com: [1.0, 2.0], heading_deg: 350.0, travel_deg: Some(-100.0) };
        let [place, travel] = p.words();
        assert!(place.contains("(1.0, 2.0) mm") && place.contains("faces -10.0°"), "{place}");
        // −100° on the table is −90° in a sheet turned to −10°: the bottom edge leads.
        assert!(
            travel.contains("towards -90.0° in the sheet's frame, -100.0° on the table; the bottom edge leads"),
            "{travel}"
        );
        let still = Placement { travel_deg: None, ..p };
        assert!(still.words()[1].contains("none is drawn"));
    }

    #[test]
    fn a_pattern_names_the_smallest_paper_it_fits() {
        assert_eq!(paper_for(180.0, 250.0), "fits A4 portrait");
        assert_eq!(paper_for(250.0, 180.0), "fits A4 landscape");
        assert_eq!(paper_for(203.0, 265.0), "fits US Letter portrait");
        assert_eq!(paper_for(300.0, 400.0), "fits A2 portrait");
        assert!(paper_for(2000.0, 100.0).starts_with("larger than A0"));
    }
}
