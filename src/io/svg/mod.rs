//! Pictures, as SVG in mm: the crease pattern to cut (the build sheet), a target with the path
//! predicted for it, and a design's deflation path with its modes coloured. Plain strings, no
//! dependencies.

mod label;
mod path;
mod pattern;

pub use path::{StartPose, path_svg, track_svg};
pub use pattern::{CHECK_BAR_MM, Placement, Pouch, crease_end_words, pattern_svg};

use crate::model::analysis::{Mode, ModeKind};
use nalgebra::Vector2;
use std::fmt::Write;

/// The colours the paper uses: mountains blue, the valley red.
const MOUNTAIN: &str = "#1f5fbf";
const VALLEY: &str = "#d62728";
/// The direction of travel, on the build sheet and the path.
const TRAVEL: &str = "#1a9850";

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
    fn line(&self, out: &mut String, a: Vector2<f64>, b: Vector2<f64>, style: &str) {
        let _ = write!(
            out,
            r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" {style}/>"#,
            self.x(a),
            self.y(a),
            self.x(b),
            self.y(b)
        );
    }
    fn text(&self, out: &mut String, p: Vector2<f64>, size: f64, anchor: &str, text: &str) {
        let _ = write!(
            out,
            r#"<text x="{:.2}" y="{:.2}" font-size="{size:.2}" text-anchor="{anchor}">{}</text>"#,
            self.x(p),
            self.y(p),
            escape(text)
        );
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A design's deflation path (COM positions by β), each mode in its colour: straight black,
/// left green, right orange; transition points grey. The β at either end is written beside it,
/// and the caption, the legend and a scale bar sit in a band under the path.
pub fn trajectory_svg(path: &[(f64, Vector2<f64>)], modes: &[Mode], caption: &str) -> String {
    let data = Frame::around(path.iter().map(|p| p.1), 0.0);
    let span = (data.max - data.min).max();
    let font = span * 0.04;
    let ends: Vec<(Vector2<f64>, String)> = [path.first(), path.last()]
        .into_iter()
        .flatten()
        .map(|(beta, p)| (*p + Vector2::new(font * 0.4, -font * 0.25), format!("{beta:.0}°")))
        .collect();
    // The frame holds the end labels too, so that none runs off the picture.
    let reach = ends.iter().map(|(p, t)| p.x + label::text_width(t, font * 0.7)).fold(data.max.x, f64::max);
    let frame = Frame { max: Vector2::new(reach, data.max.y), margin: font * 1.5, ..data };
    let legend = "straight black, left green, right orange, transitions grey";
    let inner = frame.width() - 2.0 * font;
    let lines: Vec<(String, f64)> = wrap(caption, font, inner)
        .into_iter()
        .map(|l| (l, font))
        .chain(wrap(legend, font * 0.75, inner).into_iter().map(|l| (l, font * 0.75)))
        .collect();
    let band = lines.iter().map(|(_, f)| f * 1.4).sum::<f64>() + font * 2.5;
    let (w, plot_h) = (frame.width(), frame.height());
    let h = plot_h + band;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.1}mm" height="{h:.1}mm" viewBox="0 0 {w:.2} {h:.2}" font-family="sans-serif"><title>deflation path</title><rect width="100%" height="100%" fill="white"/>"#
    );
    let stroke = span * 0.006;
    let colour = |beta: f64| {
        modes.iter().find(|m| beta >= m.beta_min - 1e-9 && beta <= m.beta_max + 1e-9).map_or("silver", |m| {
            match m.kind {
                ModeKind::Straight => "black",
                ModeKind::Left => "forestgreen",
                ModeKind::Right => "darkorange",
            }
        })
    };
    for pair in path.windows(2) {
        let beta = 0.5 * (pair[0].0 + pair[1].0);
        frame.line(
            &mut s,
            pair[0].1,
            pair[1].1,
            &format!(r#"stroke="{}" stroke-width="{stroke:.2}" stroke-linecap="round""#, colour(beta)),
        );
    }
    for (p, text) in &ends {
        frame.text(&mut s, *p, font * 0.7, "start", text);
    }
    let mut y = plot_h;
    for (line, size) in &lines {
        y += size * 1.4;
        let _ = write!(s, r#"<text x="{font:.2}" y="{y:.2}" font-size="{size:.2}">{}</text>"#, escape(line));
    }
    // A round length near a fifth of the path's span.
    let raw = span / 5.0;
    let unit = 10f64.powf(raw.log10().floor());
    let len = [1.0, 2.0, 5.0, 10.0].into_iter().map(|k| k * unit).rfind(|l| *l <= raw).unwrap_or(unit);
    let bar_y = y + font * 1.0;
    let _ = write!(
        s,
        r#"<line x1="{font:.2}" y1="{bar_y:.2}" x2="{:.2}" y2="{bar_y:.2}" stroke="black" stroke-width="{:.2}"/><text x="{:.2}" y="{:.2}" font-size="{:.2}">{} mm</text>"#,
        font + len,
        stroke * 1.3,
        font * 1.5 + len,
        bar_y + font * 0.3,
        font * 0.8,
        crate::error::num(len)
    );
    s.push_str("</svg>\n");
    s
}

/// What the pictures' tests read back from the SVG text.
#[cfg(test)]
mod testing {
    /// A number attribute of an SVG element's tag.
    pub(super) fn attr(tag: &str, name: &str) -> Option<f64> {
        let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
        tag[at..].split('"').next()?.parse().ok()
    }

    /// Each upright text's box (x0, y0, x1, y1) and its text, from its SVG attributes: 0.6 em a
    /// character, ascent 0.8 em, descent 0.25 em (generous for sans-serif).
    pub(super) fn text_boxes(svg: &str) -> Vec<(f64, f64, f64, f64, String)> {
        svg.split("<text")
            .skip(1)
            .filter(|t| !t.split_once('>').unwrap().0.contains("rotate("))
            .map(|t| {
                let (tag, rest) = t.split_once('>').unwrap();
                let body = rest
                    .split("</text>")
                    .next()
                    .unwrap()
                    .replace("&lt;", "<")
                    .replace("&gt;", ">")
                    .replace("&quot;", "\"")
                    .replace("&amp;", "&");
                let (x, y, f) = (attr(tag, "x").unwrap(), attr(tag, "y").unwrap(), attr(tag, "font-size").unwrap());
                let w = 0.6 * f * body.chars().count() as f64;
                let x0 = if tag.contains("text-anchor=\"middle\"") { x - w / 2.0 } else { x };
                (x0, y - 0.8 * f, x0 + w, y + 0.25 * f, body)
            })
            .collect()
    }

    /// The picture's viewBox width and height.
    pub(super) fn view_box(svg: &str) -> (f64, f64) {
        let v: Vec<f64> = svg
            .split("viewBox=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .split(' ')
            .map(|x| x.parse().unwrap())
            .collect();
        (v[2], v[3])
    }

    /// Every text lies inside the picture.
    pub(super) fn assert_text_inside(svg: &str) {
        let (w, h) = view_box(svg);
        for (x0, y0, x1, y1, body) in text_boxes(svg) {
            assert!(
                x0 >= -0.01 && y0 >= -0.01 && x1 <= w + 0.01 && y1 <= h + 0.01,
                "{body:?} ({x0:.1}, {y0:.1})-({x1:.1}, {y1:.1}) leaves the {w:.1} × {h:.1} picture"
            );
        }
    }

    /// Well-formed enough to open, and no number that is not one.
    pub(super) fn assert_well_formed(svg: &str) {
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
        assert_eq!(svg.matches('<').count(), svg.matches('>').count());
    }
}

#[cfg(test)]
mod tests {
    use super::testing::*;
    use super::*;

    #[test]
    fn a_deflation_path_keeps_its_text_inside() {
        let path: Vec<(f64, Vector2<f64>)> =
            (0..=60).map(|k| (120.0 + k as f64, Vector2::new(k as f64 * 0.2, (k as f64 * 0.05).sin()))).collect();
        let svg = trajectory_svg(
            &path,
            &[],
            "design 12345: straight then left, L = 12.3 mm, n_change = 2, a long caption that runs on",
        );
        assert_well_formed(&svg);
        assert_text_inside(&svg);
        let flat = trajectory_svg(&[(120.0, Vector2::zeros()), (120.5, Vector2::zeros())], &[], "");
        assert_well_formed(&flat);
    }
}
