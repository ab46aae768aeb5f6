//! A target with the path predicted for it (or a tracking experiment's two loops), the sheet at
//! its start with its x axis and its direction of travel; a caption and a legend, a line each,
//! in a band under the drawing.

use super::{MOUNTAIN, TRAVEL, VALLEY, escape, wrap};
use nalgebra::Vector2;
use std::fmt::Write;

/// The flat sheet where a schedule starts, in world mm: its outline (K_BL, K_BR, K_TR, K_TL),
/// its COM, its heading (radians, the sheet's own x axis) and the direction its first cycle
/// moves the COM (radians; None when it barely moves).
#[derive(Clone, Copy, Debug)]
pub struct StartPose {
    pub outline: [Vector2<f64>; 4],
    pub com: Vector2<f64>,
    pub heading: f64,
    pub travel: Option<f64>,
}

/// Width of [`path_svg`]'s picture and its text sizes, in its own units (a 1000-wide viewBox,
/// drawn 200 mm wide): fixed, so that text reads the same on a 10 mm and a 3 m path.
const PATH_W: f64 = 1000.0;
const PATH_FONT: f64 = 16.0;
const PATH_PAD: f64 = 20.0;

/// How a legend line shows what it names.
#[derive(Clone)]
enum Swatch {
    /// A short stroke of this style.
    Stroke(String),
    /// A ring of this radius and style.
    Ring(f64, String),
}

const TARGET_STYLE: &str = r#"stroke="silver" stroke-width="6" stroke-linecap="round" stroke-linejoin="round""#;
const OTHER_STYLE: &str = r#"stroke="darkorange" stroke-width="2" stroke-dasharray="8 5""#;
const SHEET_STYLE: &str = r#"stroke="black" stroke-width="1.5""#;
const SWITCH_R: f64 = 7.0;

fn path_style() -> String {
    format!(r#"stroke="{MOUNTAIN}" stroke-width="2""#)
}
fn switch_style() -> String {
    format!(r#"fill="none" stroke="{VALLEY}" stroke-width="2""#)
}
fn travel_style() -> String {
    format!(r#"stroke="{TRAVEL}" stroke-width="3""#)
}

/// The target (grey) and the predicted path (blue) over each other: cycle ends dotted, segment
/// switches ringed red, the worst scenario's path dashed orange, the sheet at its start with
/// its x axis (black) and its direction of travel (green); below the drawing, in a band of its
/// own (text never lies over it), the caption lines, the legend a line an entry, a scale bar.
pub fn path_svg(
    target: &[Vector2<f64>],
    predicted: &[Vector2<f64>],
    worst: Option<&[Vector2<f64>]>,
    switches: &[usize],
    start: Option<&StartPose>,
    caption: &[String],
) -> String {
    let legend = [
        (Swatch::Stroke(TARGET_STYLE.into()), "the target"),
        (Swatch::Stroke(path_style()), "predicted (nominal), dots at cycle ends"),
        (Swatch::Ring(SWITCH_R, switch_style()), "segment switches"),
        (Swatch::Stroke(OTHER_STYLE.into()), "the worst scenario"),
        (
            Swatch::Stroke(SHEET_STYLE.into()),
            "the sheet at its start; its black arrow: the sheet's x axis, to place it by",
        ),
        (Swatch::Stroke(travel_style()), "the direction of travel: where the first cycle moves the COM"),
    ];
    drawing(target, predicted, worst, switches, start, caption, &legend)
}

/// A tracking experiment: the target, the closed loop in the world (blue, rings where the
/// controller re-planned) and the open loop (orange dashes).
pub fn track_svg(
    target: &[Vector2<f64>],
    closed: &[Vector2<f64>],
    open: &[Vector2<f64>],
    replans: &[usize],
    start: Option<&StartPose>,
    caption: &[String],
) -> String {
    let legend = [
        (Swatch::Stroke(TARGET_STYLE.into()), "the target"),
        (Swatch::Stroke(path_style()), "the closed loop in the world, dots at cycle ends"),
        (Swatch::Ring(SWITCH_R, switch_style()), "re-plans"),
        (Swatch::Stroke(OTHER_STYLE.into()), "the open loop (the first answer) in the same world"),
        (Swatch::Stroke(SHEET_STYLE.into()), "the sheet at its start; its black arrow: the sheet's x axis"),
        (Swatch::Stroke(travel_style()), "the direction of travel of the first cycle"),
    ];
    drawing(target, closed, Some(open), replans, start, caption, &legend)
}

fn drawing(
    target: &[Vector2<f64>],
    predicted: &[Vector2<f64>],
    worst: Option<&[Vector2<f64>]>,
    switches: &[usize],
    start: Option<&StartPose>,
    caption: &[String],
    legend: &[(Swatch, &str)],
) -> String {
    let sheet = start.map(|p| p.outline.to_vec()).unwrap_or_default();
    let data =
        super::Frame::around(target.iter().chain(predicted).chain(worst.unwrap_or(&[])).chain(&sheet).copied(), 0.0);
    let (w_mm, h_mm) = ((data.max.x - data.min.x).max(1e-9), (data.max.y - data.min.y).max(1e-9));
    // The drawing fills the width; a very flat target still gets a fifth of it in height.
    let inner = PATH_W - 2.0 * PATH_PAD;
    let scale = (inner / w_mm).min(inner / h_mm.max(w_mm / 5.0).max(1e-9));
    let plot_h = h_mm * scale + 2.0 * PATH_PAD;
    let to = |p: Vector2<f64>| (PATH_PAD + (p.x - data.min.x) * scale, PATH_PAD + (data.max.y - p.y) * scale);
    let caption_lines: Vec<String> = caption.iter().flat_map(|c| wrap(c, PATH_FONT, inner)).collect();
    // A legend entry's text starts after its swatch.
    let swatch_w = PATH_FONT * 2.5;
    let legend_font = PATH_FONT * 0.8;
    let legend_lines: Vec<(Option<Swatch>, String)> = legend
        .iter()
        .flat_map(|(swatch, text)| {
            wrap(text, legend_font, inner - swatch_w)
                .into_iter()
                .enumerate()
                .map(move |(i, l)| ((i == 0).then(|| swatch.clone()), l))
        })
        .collect();
    let band =
        caption_lines.len() as f64 * PATH_FONT * 1.4 + legend_lines.len() as f64 * legend_font * 1.5 + PATH_FONT * 3.5;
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
        poly(&mut s, &ring, &format!(r#"{SHEET_STYLE} fill-opacity="0""#));
        // The arrows: from the COM, the x axis a third of the sheet's diagonal, travel longer.
        let size = (p.outline[2] - p.outline[0]).norm() * 0.3;
        let arrow = |s: &mut String, angle: f64, len: f64, style: &str| {
            let dir = Vector2::new(angle.cos(), angle.sin());
            let tip = p.com + dir * len;
            let side = Vector2::new(-dir.y, dir.x) * size * 0.25;
            poly(s, &[p.com, tip], style);
            poly(s, &[tip - dir * size * 0.35 + side, tip, tip - dir * size * 0.35 - side], style);
        };
        arrow(&mut s, p.heading, size, r#"stroke="black" stroke-width="2""#);
        if let Some(t) = p.travel {
            s.push_str(r#"<g id="travel">"#);
            arrow(&mut s, t, size * 1.4, &travel_style());
            s.push_str("</g>");
        }
    }
    poly(&mut s, target, TARGET_STYLE);
    if let Some(w) = worst {
        poly(&mut s, w, OTHER_STYLE);
    }
    poly(&mut s, predicted, &path_style());
    for p in predicted.iter().skip(1) {
        dot(&mut s, *p, 2.5, &format!(r#"fill="{MOUNTAIN}""#));
    }
    for &i in switches {
        if let Some(p) = predicted.get(i) {
            dot(&mut s, *p, SWITCH_R, &switch_style());
        }
    }
    if let Some(p) = predicted.first() {
        dot(&mut s, *p, 8.0, r#"fill="none" stroke="black" stroke-width="2""#);
    }
    // The band: a rule, the caption, the legend a line an entry, the scale bar.
    let _ = write!(
        s,
        r#"<line x1="0" y1="{plot_h:.1}" x2="{PATH_W}" y2="{plot_h:.1}" stroke="gainsboro" stroke-width="1"/>"#
    );
    let mut y = plot_h + PATH_FONT * 0.5;
    for line in &caption_lines {
        y += PATH_FONT * 1.4;
        let _ = write!(s, r#"<text x="{PATH_PAD}" y="{y:.1}" font-size="{PATH_FONT:.1}">{}</text>"#, escape(line));
    }
    y += PATH_FONT * 0.3;
    for (swatch, line) in &legend_lines {
        y += legend_font * 1.5;
        let mid = y - legend_font * 0.35;
        match swatch {
            Some(Swatch::Stroke(style)) => {
                let _ = write!(
                    s,
                    r#"<line x1="{PATH_PAD}" y1="{mid:.1}" x2="{:.1}" y2="{mid:.1}" {style}/>"#,
                    PATH_PAD + swatch_w * 0.75
                );
            }
            Some(Swatch::Ring(r, style)) => {
                let _ =
                    write!(s, r#"<circle cx="{:.1}" cy="{mid:.1}" r="{r:.1}" {style}/>"#, PATH_PAD + swatch_w * 0.35);
            }
            None => {}
        }
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{y:.1}" font-size="{legend_font:.1}">{}</text>"#,
            PATH_PAD + swatch_w,
            escape(line)
        );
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

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;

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
            let target: Vec<Vector2<f64>> = (0..=20)
                .map(|k| Vector2::new(length * k as f64 / 20.0, length * 0.1 * (k as f64 * 0.3).sin()))
                .collect();
            let predicted: Vec<Vector2<f64>> = target.iter().map(|p| p + Vector2::new(0.0, length * 0.01)).collect();
            let worst: Vec<Vector2<f64>> = target.iter().map(|p| p - Vector2::new(0.0, length * 0.02)).collect();
            let outline = [
                Vector2::new(-45.0, -60.0),
                Vector2::new(45.0, -60.0),
                Vector2::new(45.0, 60.0),
                Vector2::new(-45.0, 60.0),
            ];
            let start = StartPose { outline, com: Vector2::zeros(), heading: 0.5, travel: Some(-1.0) };
            let caption = vec![
                "Met at nominal only: misses by 12.34 mm (20.34 mm against a tolerance of 8 mm) at μ90/μ0 ×0.9, β_min −0.5°, β_max +0.5°".to_string(),
                "Nominal: Hausdorff 1.23 mm".into(),
            ];
            let svg = path_svg(&target, &predicted, Some(&worst), &[5, 12], Some(&start), &caption);
            assert_well_formed(&svg);
            assert_text_inside(&svg);
            let boxes = text_boxes(&svg);
            // The caption, six legend entries a line each, the scale bar.
            assert!(boxes.len() >= 9, "{svg}");
            for (i, a) in boxes.iter().enumerate() {
                for b in &boxes[i + 1..] {
                    let apart = a.2 <= b.0 || b.2 <= a.0 || a.3 <= b.1 || b.3 <= a.1;
                    assert!(apart, "{length} mm: {:?} overlaps {:?}", a.4, b.4);
                }
                for (x, y) in drawn_points(&svg) {
                    assert!(
                        !(x > a.0 && x < a.2 && y > a.1 && y < a.3),
                        "{length} mm: {:?} covers a drawn point ({x}, {y})",
                        a.4
                    );
                }
            }
        }
    }

    #[test]
    fn the_legend_names_each_mark_on_a_line_of_its_own_and_the_travel_arrow_is_drawn() {
        let outline = [
            Vector2::new(-45.0, -60.0),
            Vector2::new(45.0, -60.0),
            Vector2::new(45.0, 60.0),
            Vector2::new(-45.0, 60.0),
        ];
        let start = StartPose { outline, com: Vector2::zeros(), heading: -1.5, travel: Some(0.0) };
        let svg = path_svg(
            &[Vector2::zeros(), Vector2::new(300.0, 0.0)],
            &[Vector2::zeros(), Vector2::new(290.0, 2.0)],
            None,
            &[],
            Some(&start),
            &[],
        );
        let texts: Vec<String> = text_boxes(&svg).into_iter().map(|b| b.4).collect();
        for entry in ["the target", "predicted (nominal), dots at cycle ends", "segment switches", "the worst scenario"]
        {
            assert!(texts.iter().any(|t| t == entry), "{entry:?} in {texts:?}");
        }
        assert!(svg.contains(r#"<g id="travel">"#), "{svg}");
        let still = StartPose { travel: None, ..start };
        assert!(
            !path_svg(&[Vector2::zeros(), Vector2::new(300.0, 0.0)], &[Vector2::zeros()], None, &[], Some(&still), &[])
                .contains("id=\"travel\"")
        );
    }
}
