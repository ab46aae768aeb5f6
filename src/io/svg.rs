//! Pictures, as SVG in mm: the crease pattern to cut, a target with the path predicted for it,
//! and a design's deflation path with its modes coloured. Plain strings, no dependencies.

use crate::math::Pose;
use crate::model::analysis::{Mode, ModeKind};
use crate::model::crawl::Crawler;
use crate::model::design::{Crease, Design, PointId};
use crate::model::options::ModelOptions;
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

/// The crease pattern to cut, at true scale (as the paper's Fig. 1A): the sheet's outline, the
/// mountain creases blue, the valley red, the vertex, and the dimensions in mm and degrees; the
/// build marks: the face that goes up, the pouch on the valley crease, the flat sheet's COM
/// and, with `heading_deg` (a schedule's start), the arrow that points along that heading on
/// the table.
pub fn pattern_svg(sheet: &FlatSheet, options: &ModelOptions, heading_deg: Option<f64>) -> String {
    let d: &Design = sheet.design();
    let origin = Vector2::new(d.x_v, d.y_v);
    let at = |p: PointId| sheet.point(p) + origin;
    let size = d.b.max(d.h);
    let font = size * 0.045;
    // Room below the b dimension for the print check, as wide as its bar.
    let check_y = -font * 5.2;
    let frame = Frame::around([Vector2::new(0.0, check_y - font), Vector2::new(d.b.max(CHECK_BAR_MM), d.h)].into_iter(), size * 0.22);
    let frame = Frame { max: frame.max + Vector2::new(0.0, font * 3.8), ..frame };
    let mut s = String::new();
    frame.open(&mut s, "crease pattern");
    // The COM of the flat sheet, in the pattern's frame (its lower-left corner at the origin).
    let com = Crawler::at(sheet, options, Pose::default()).com();
    let pouch = origin + (at(PointId::EC) - origin) * options.pouch_position;
    let c_dir = (at(PointId::EC) - origin).normalize();
    let (pw, pl) = (font * 0.9, font * 2.4);
    let corners = [pouch - c_dir * pl / 2.0, pouch + c_dir * pl / 2.0].map(|p| (frame.x(p), frame.y(p)));
    let _ = write!(
        s,
        r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="{VALLEY}" stroke-opacity="0.25" stroke-width="{pw:.2}" stroke-linecap="round"/>"#,
        corners[0].0, corners[0].1, corners[1].0, corners[1].1
    );
    let side = Vector2::new(-c_dir.y, c_dir.x) * font * 1.2;
    let label = if side.y >= 0.0 { pouch + side } else { pouch - side };
    frame.text(&mut s, label, font * 0.7, "middle", "pouch");
    frame.dot(&mut s, com, font * 0.35, r#"fill="none" stroke="black" stroke-width="0.4""#);
    frame.line(&mut s, com - Vector2::new(font * 0.5, 0.0), com + Vector2::new(font * 0.5, 0.0), r#"stroke="black" stroke-width="0.3""#);
    frame.line(&mut s, com - Vector2::new(0.0, font * 0.5), com + Vector2::new(0.0, font * 0.5), r#"stroke="black" stroke-width="0.3""#);
    frame.text(&mut s, com + Vector2::new(font * 0.6, -font * 1.1), font * 0.7, "start", "COM");
    // The sheet's own x axis is its heading: an arrow from the COM along it.
    let tip = com + Vector2::new(size * 0.22, 0.0);
    frame.line(&mut s, com, tip, r#"stroke="black" stroke-width="0.6""#);
    frame.polyline(&mut s, &[tip + Vector2::new(-font * 0.8, font * 0.4), tip, tip + Vector2::new(-font * 0.8, -font * 0.4)], r#"stroke="black" stroke-width="0.6""#);
    let heading = match heading_deg {
        Some(h) => format!("on the table this arrow points {:.1}° CCW from world x (the start heading)", h),
        None => "the heading: the sheet's x axis".to_string(),
    };
    frame.text(&mut s, Vector2::new(d.b / 2.0, d.h + font * 6.1), font * 0.62, "middle", &heading);
    frame.text(&mut s, Vector2::new(d.b / 2.0, d.h + font * 5.0), font * 0.7, "middle", "FACE UP: this side, as drawn, looks up from the table");
    let outline = [PointId::KBL, PointId::KBR, PointId::KTR, PointId::KTL, PointId::KBL].map(at);
    frame.polyline(&mut s, &outline, r#"stroke="black" stroke-width="0.6""#);
    for c in Crease::ALL {
        let (colour, dash) = if c == Crease::C { (VALLEY, r#" stroke-dasharray="3 1.5""#) } else { (MOUNTAIN, "") };
        let end = at(PointId::crease_end(c));
        frame.line(&mut s, origin, end, &format!(r#"stroke="{colour}" stroke-width="0.8"{dash}"#));
        // The crease's name just outside the sheet, where its end meets the edge.
        let label = end + (end - origin).normalize() * font * 1.1 - Vector2::new(0.0, font * 0.35);
        frame.text(&mut s, label, font * 0.8, "middle", &format!("{c:?}"));
    }
    frame.dot(&mut s, origin, size * 0.01, r#"fill="black""#);
    // V's name in the widest sector about it, so that no crease runs through it.
    let mut rays: Vec<f64> = Crease::ALL.iter().map(|&c| at(PointId::crease_end(c)) - origin).map(|r| r.y.atan2(r.x)).collect();
    rays.sort_by(f64::total_cmp);
    let widest = (0..rays.len())
        .map(|k| {
            let (a, b) = (rays[k], if k + 1 < rays.len() { rays[k + 1] } else { rays[0] + std::f64::consts::TAU });
            (b - a, 0.5 * (a + b))
        })
        .fold((0.0, 0.0), |best, g| if g.0 > best.0 { g } else { best });
    let towards = Vector2::new(widest.1.cos(), widest.1.sin());
    // The text's anchor is its baseline's middle: centred on the point, a third of its height down.
    frame.text(&mut s, origin + towards * font * 1.3 - Vector2::new(0.0, font * 0.3), font * 0.8, "middle", "V");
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
    frame.text(&mut s, Vector2::new(d.b / 2.0, d.h + font * 2.7), font * 0.75, "middle", &angles);
    frame.text(&mut s, Vector2::new(d.b / 2.0, d.h + font * 3.9), font * 0.7, "middle", "mountain A, B, D (blue)   valley C (red, dashed)");
    // The print check: a printer's "fit to page" would scale the sheet, and this bar with it.
    let bar = [Vector2::new(0.0, check_y), Vector2::new(CHECK_BAR_MM, check_y)];
    frame.line(&mut s, bar[0], bar[1], r#"stroke="black" stroke-width="0.5""#);
    for end in bar {
        frame.line(&mut s, end - Vector2::new(0.0, font * 0.4), end + Vector2::new(0.0, font * 0.4), r#"stroke="black" stroke-width="0.5""#);
    }
    frame.text(&mut s, Vector2::new(CHECK_BAR_MM / 2.0, check_y + font * 0.35), font * 0.6, "middle", &format!("{CHECK_BAR_MM} mm: print at 100%, then measure"));
    let paper = paper_for(frame.width(), frame.height());
    frame.text(&mut s, Vector2::new(0.0, check_y - font * 1.2), font * 0.6, "start", &format!("{:.0} × {:.0} mm: {paper}", frame.width(), frame.height()));
    s.push_str("</svg>\n");
    s
}

/// The length of the crease pattern's print check, mm.
pub const CHECK_BAR_MM: f64 = 50.0;

/// The smallest common paper a picture of `w` × `h` mm fits, either way round, inside a
/// printer's margins.
fn paper_for(w: f64, h: f64) -> String {
    let (short, long) = (w.min(h), w.max(h));
    let turned = |pw: f64| if w <= pw - 10.0 { "portrait" } else { "landscape" };
    for (name, pw, ph) in [("A4", 210.0, 297.0), ("US Letter", 215.9, 279.4), ("A3", 297.0, 420.0), ("A2", 420.0, 594.0), ("A1", 594.0, 841.0), ("A0", 841.0, 1189.0)] {
        // A printer keeps about 5 mm of each edge blank.
        if short <= pw - 10.0 && long <= ph - 10.0 {
            return format!("fits {name} {}", turned(pw));
        }
    }
    "larger than A0: print it in tiles at 100%".into()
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

/// The flat sheet where a schedule starts, in world mm: its outline (K_BL, K_BR, K_TR, K_TL),
/// its COM and its heading (radians, the sheet's own x axis).
#[derive(Clone, Copy, Debug)]
pub struct StartPose {
    pub outline: [Vector2<f64>; 4],
    pub com: Vector2<f64>,
    pub heading: f64,
}

/// Width of [`path_svg`]'s picture and its text sizes, in its own units (a 1000-wide viewBox,
/// drawn 200 mm wide): fixed, so that text reads the same on a 10 mm and a 3 m path.
const PATH_W: f64 = 1000.0;
const PATH_FONT: f64 = 16.0;
const PATH_PAD: f64 = 20.0;

/// Lines of at most `width` units of `font`-sized text (about 0.6 em a character), broken at
/// spaces.
fn wrap(text: &str, font: f64, width: f64) -> Vec<String> {
    let most = ((width / (0.6 * font)) as usize).max(8);
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > most {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// The target (grey) and the predicted path (blue) over each other: cycle ends dotted, segment
/// switches ringed red, the worst scenario's path dashed orange, the sheet at its start with
/// its heading arrow; below the drawing, in a band of its own (text never lies over it), the
/// caption lines, a legend and a scale bar.
pub fn path_svg(target: &[Vector2<f64>], predicted: &[Vector2<f64>], worst: Option<&[Vector2<f64>]>, switches: &[usize], start: Option<&StartPose>, caption: &[String]) -> String {
    let legend = "grey: target   blue: predicted (nominal), dots at cycle ends   red rings: segment switches   orange dashes: the worst scenario   black: the sheet at its start, arrow its heading";
    drawing(target, predicted, worst, switches, start, caption, legend)
}

/// A tracking experiment: the target, the closed loop in the world (blue, rings where the
/// controller re-planned) and the open loop (orange dashes).
pub fn track_svg(target: &[Vector2<f64>], closed: &[Vector2<f64>], open: &[Vector2<f64>], replans: &[usize], start: Option<&StartPose>, caption: &[String]) -> String {
    let legend = "grey: target   blue: closed loop in the world, dots at cycle ends   red rings: re-plans   orange dashes: open loop (the first answer) in the same world   black: the sheet at its start";
    drawing(target, closed, Some(open), replans, start, caption, legend)
}

fn drawing(
    target: &[Vector2<f64>],
    predicted: &[Vector2<f64>],
    worst: Option<&[Vector2<f64>]>,
    switches: &[usize],
    start: Option<&StartPose>,
    caption: &[String],
    legend: &str,
) -> String {
    let sheet = start.map(|p| p.outline.to_vec()).unwrap_or_default();
    let data = Frame::around(target.iter().chain(predicted).chain(worst.unwrap_or(&[])).chain(&sheet).copied(), 0.0);
    let (w_mm, h_mm) = ((data.max.x - data.min.x).max(1e-9), (data.max.y - data.min.y).max(1e-9));
    // The drawing fills the width; a very flat target still gets a fifth of it in height.
    let inner = PATH_W - 2.0 * PATH_PAD;
    let scale = (inner / w_mm).min(inner / h_mm.max(w_mm / 5.0).max(1e-9));
    let plot_h = h_mm * scale + 2.0 * PATH_PAD;
    let to = |p: Vector2<f64>| (PATH_PAD + (p.x - data.min.x) * scale, PATH_PAD + (data.max.y - p.y) * scale);
    let mut lines: Vec<(String, f64)> = Vec::new();
    for c in caption {
        lines.extend(wrap(c, PATH_FONT, inner).into_iter().map(|l| (l, PATH_FONT)));
    }
    lines.extend(wrap(legend, PATH_FONT * 0.8, inner).into_iter().map(|l| (l, PATH_FONT * 0.8)));
    let band = lines.iter().map(|(_, f)| f * 1.4).sum::<f64>() + PATH_FONT * 3.0;
    let height = plot_h + band;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="200mm" height="{:.1}mm" viewBox="0 0 {PATH_W} {height:.1}" font-family="sans-serif"><title>target and predicted path</title><rect width="100%" height="100%" fill="white"/>"#,
        200.0 * height / PATH_W
    );
    let poly = |s: &mut String, pts: &[Vector2<f64>], style: &str| {
        let coords: Vec<String> = pts.iter().map(|p| to(*p)).map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
        let _ = write!(s, r#"<polyline fill="none" {style} points="{}"/>"#, coords.join(" "));
    };
    let dot = |s: &mut String, p: Vector2<f64>, r: f64, style: &str| {
        let (x, y) = to(p);
        let _ = write!(s, r#"<circle cx="{x:.1}" cy="{y:.1}" r="{r:.1}" {style}/>"#);
    };
    if let Some(p) = start {
        let mut ring = p.outline.to_vec();
        ring.push(p.outline[0]);
        poly(&mut s, &ring, r#"stroke="black" stroke-width="1.5" fill-opacity="0""#);
        // The arrow: a fifth of the sheet's size, from the COM along the heading.
        let size = (p.outline[2] - p.outline[0]).norm() * 0.3;
        let dir = Vector2::new(p.heading.cos(), p.heading.sin());
        let tip = p.com + dir * size;
        let side = Vector2::new(-dir.y, dir.x) * size * 0.25;
        poly(&mut s, &[p.com, tip], r#"stroke="black" stroke-width="2""#);
        poly(&mut s, &[tip - dir * size * 0.35 + side, tip, tip - dir * size * 0.35 - side], r#"stroke="black" stroke-width="2""#);
    }
    poly(&mut s, target, r#"stroke="silver" stroke-width="6" stroke-linecap="round" stroke-linejoin="round""#);
    if let Some(w) = worst {
        poly(&mut s, w, r#"stroke="darkorange" stroke-width="2" stroke-dasharray="8 5""#);
    }
    poly(&mut s, predicted, &format!(r#"stroke="{MOUNTAIN}" stroke-width="2""#));
    for p in predicted.iter().skip(1) {
        dot(&mut s, *p, 2.5, &format!(r#"fill="{MOUNTAIN}""#));
    }
    for &i in switches {
        if let Some(p) = predicted.get(i) {
            dot(&mut s, *p, 7.0, &format!(r#"fill="none" stroke="{VALLEY}" stroke-width="2""#));
        }
    }
    if let Some(p) = predicted.first() {
        dot(&mut s, *p, 8.0, r#"fill="none" stroke="black" stroke-width="2""#);
    }
    // The band: a rule, the caption and legend lines, the scale bar.
    let _ = write!(s, r#"<line x1="0" y1="{plot_h:.1}" x2="{PATH_W}" y2="{plot_h:.1}" stroke="gainsboro" stroke-width="1"/>"#);
    let mut y = plot_h + PATH_FONT * 0.5;
    for (line, font) in &lines {
        y += font * 1.4;
        let _ = write!(s, r#"<text x="{PATH_PAD}" y="{y:.1}" font-size="{font:.1}">{}</text>"#, escape(line));
    }
    // A round length near a fifth of the width, drawn under the text.
    let raw = inner / scale / 5.0;
    let unit = 10f64.powf(raw.log10().floor());
    let len = [1.0, 2.0, 5.0, 10.0].into_iter().map(|k| k * unit).rfind(|l| *l <= raw).unwrap_or(unit);
    let bar_y = y + PATH_FONT * 1.2;
    let _ = write!(
        s,
        r#"<line x1="{PATH_PAD}" y1="{bar_y:.1}" x2="{:.1}" y2="{bar_y:.1}" stroke="black" stroke-width="3"/><text x="{:.1}" y="{:.1}" font-size="{:.1}">{} mm</text>"#,
        PATH_PAD + len * scale,
        PATH_PAD + len * scale + PATH_FONT * 0.5,
        bar_y + PATH_FONT * 0.35,
        PATH_FONT * 0.8,
        crate::error::num(len)
    );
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

    /// A number attribute of an SVG element's tag.
    fn attr(tag: &str, name: &str) -> Option<f64> {
        let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
        tag[at..].split('"').next()?.parse().ok()
    }

    /// A text's box (x0, y0, x1, y1) from its SVG attributes: 0.6 em a character, ascent 0.8 em,
    /// descent 0.25 em (generous for sans-serif).
    fn text_boxes(svg: &str) -> Vec<(f64, f64, f64, f64, String)> {
        svg.split("<text")
            .skip(1)
            .map(|t| {
                let (tag, rest) = t.split_once('>').unwrap();
                let body = rest.split("</text>").next().unwrap().replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&");
                let (x, y, f) = (attr(tag, "x").unwrap(), attr(tag, "y").unwrap(), attr(tag, "font-size").unwrap());
                let w = 0.6 * f * body.chars().count() as f64;
                let x0 = if tag.contains("text-anchor=\"middle\"") { x - w / 2.0 } else { x };
                (x0, y - 0.8 * f, x0 + w, y + 0.25 * f, body)
            })
            .collect()
    }

    /// Every point a path picture draws: polyline vertices and circle centres.
    fn drawn_points(svg: &str) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        for part in svg.split("points=\"").skip(1) {
            for xy in part.split('"').next().unwrap().split(' ') {
                let (x, y) = xy.split_once(',').unwrap();
                out.push((x.parse().unwrap(), y.parse().unwrap()));
            }
        }
        for part in svg.split("<circle").skip(1) {
            out.push((attr(part, "cx").unwrap(), attr(part, "cy").unwrap()));
        }
        out
    }

    #[test]
    fn no_text_overlaps_text_or_the_drawing_on_a_tiny_or_a_huge_path() {
        for length in [10.0, 3000.0] {
            let target: Vec<Vector2<f64>> = (0..=20).map(|k| Vector2::new(length * k as f64 / 20.0, length * 0.1 * (k as f64 * 0.3).sin())).collect();
            let predicted: Vec<Vector2<f64>> = target.iter().map(|p| p + Vector2::new(0.0, length * 0.01)).collect();
            let worst: Vec<Vector2<f64>> = target.iter().map(|p| p - Vector2::new(0.0, length * 0.02)).collect();
            let outline = [Vector2::new(-45.0, -60.0), Vector2::new(45.0, -60.0), Vector2::new(45.0, 60.0), Vector2::new(-45.0, 60.0)];
            let start = StartPose { outline, com: Vector2::zeros(), heading: 0.5 };
            let caption = vec![
                "Met at nominal only: misses by 12.34 mm (20.34 mm against a tolerance of 8 mm) at μ90/μ0 ×0.9, β_min −0.5°, β_max +0.5°".to_string(),
                "Nominal: Hausdorff 1.23 mm".into(),
            ];
            let svg = path_svg(&target, &predicted, Some(&worst), &[5, 12], Some(&start), &caption);
            let boxes = text_boxes(&svg);
            assert!(boxes.len() >= 4, "{svg}");
            for (i, a) in boxes.iter().enumerate() {
                assert!(a.2 <= PATH_W, "{} runs off the picture", a.4);
                for b in &boxes[i + 1..] {
                    let apart = a.2 <= b.0 || b.2 <= a.0 || a.3 <= b.1 || b.3 <= a.1;
                    assert!(apart, "{length} mm: {:?} overlaps {:?}", a.4, b.4);
                }
                for (x, y) in drawn_points(&svg) {
                    assert!(!(x > a.0 && x < a.2 && y > a.1 && y < a.3), "{length} mm: {:?} covers a drawn point ({x}, {y})", a.4);
                }
            }
        }
    }

    #[test]
    fn the_vertex_name_sits_on_no_crease() {
        let designs =
            [Design::PAPER_I, Design::PAPER_II, Design::PAPER_III, Design { b: 90.0, h: 108.2, theta1: 117.4, theta2: 62.6, theta3: 62.6, theta_v: 270.0, x_v: 45.0, y_v: 34.7 }];
        for d in designs {
            let svg = pattern_svg(&FlatSheet::new(&d).unwrap(), &ModelOptions::default(), None);
            let label = svg.split("<text").find(|t| t.contains(">V</text>")).unwrap();
            let size = attr(label, "font-size").unwrap();
            // The glyph's middle: a third of its height above the baseline.
            let (x, y) = (attr(label, "x").unwrap(), attr(label, "y").unwrap() - size / 3.0);
            for crease in svg.split("<line").filter(|l| l.contains(r#"stroke-width="0.8""#) && (l.contains(MOUNTAIN) || l.contains(VALLEY))) {
                let (a, b) = (Vector2::new(attr(crease, "x1").unwrap(), attr(crease, "y1").unwrap()), Vector2::new(attr(crease, "x2").unwrap(), attr(crease, "y2").unwrap()));
                let p = Vector2::new(x, y);
                let t = ((p - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
                let off = (p - (a + (b - a) * t)).norm();
                assert!(off >= 0.6 * size, "{d:?}: V is {off:.2} from a crease (font {size:.2})");
            }
        }
    }

    #[test]
    fn a_pattern_names_the_smallest_paper_it_fits() {
        assert_eq!(paper_for(180.0, 250.0), "fits A4 portrait");
        assert_eq!(paper_for(250.0, 180.0), "fits A4 landscape");
        assert_eq!(paper_for(203.0, 265.0), "fits US Letter portrait");
        assert_eq!(paper_for(300.0, 400.0), "fits A2 portrait");
        assert!(paper_for(2000.0, 100.0).starts_with("larger than A0"));
    }

    #[test]
    fn pictures_are_well_formed_and_finite() {
        let d = Design { b: 90.0, h: 135.0, theta1: 140.0, theta2: 100.0, theta3: 60.0, theta_v: 60.0, x_v: 27.0, y_v: 36.0 };
        let pattern = pattern_svg(&FlatSheet::new(&d).unwrap(), &ModelOptions::default(), Some(30.0));
        let path = path_svg(
            &[Vector2::zeros(), Vector2::new(100.0, 0.0)],
            &[Vector2::zeros(), Vector2::new(50.0, 1.0), Vector2::new(99.0, 0.5)],
            None,
            &[1],
            None,
            &["error <1 mm".into()],
        );
        let flat = trajectory_svg(&[(120.0, Vector2::zeros()), (120.5, Vector2::zeros())], &[], "");
        for svg in [&pattern, &path, &flat] {
            assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
            assert_eq!(svg.matches('<').count(), svg.matches('>').count());
        }
        // The print check: a 50 mm bar at true scale (the viewBox is in mm), and the paper.
        assert!(pattern.contains("fits A4 portrait"), "{pattern}");
        let bar = pattern.split("<line").find(|l| l.contains(r#"stroke-width="0.5""#)).unwrap();
        let coord = |k: &str| attr(bar, k).unwrap();
        assert!((coord("x2") - coord("x1") - CHECK_BAR_MM).abs() < 0.02 && coord("y1") == coord("y2"), "{bar}");
        assert!(pattern.contains("50 mm: print at 100%"));
        // The valley crease, and the pouch on it.
        assert_eq!(pattern.matches(VALLEY).count(), 2);
        assert_eq!(pattern.matches(MOUNTAIN).count(), 3);
        assert!(path.contains("&lt;1 mm"));
    }
}
