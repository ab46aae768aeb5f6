//! Text placed where it covers no other text and no line: each label tries its candidate
//! places in order and takes the first free one, else the one that covers least.

use nalgebra::Vector2;

/// An axis-aligned box in the drawing's frame (mm, y up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Rect {
    pub min: Vector2<f64>,
    pub max: Vector2<f64>,
}

/// Width of a text, mm: about 0.6 em a character, generous for sans-serif.
pub(super) fn text_width(text: &str, size: f64) -> f64 {
    0.6 * size * text.chars().count() as f64
}

impl Rect {
    /// The box a text of `size` takes centred on `at`, its baseline's middle: ascent 0.8 em,
    /// descent 0.25 em.
    pub(super) fn of_text(at: Vector2<f64>, size: f64, text: &str) -> Rect {
        let w = text_width(text, size);
        Rect {
            min: Vector2::new(at.x - w / 2.0, at.y - 0.25 * size),
            max: Vector2::new(at.x + w / 2.0, at.y + 0.8 * size),
        }
    }

    fn overlaps(&self, o: &Rect) -> bool {
        self.min.x < o.max.x && o.min.x < self.max.x && self.min.y < o.max.y && o.min.y < self.max.y
    }

    /// Whether the segment a–b passes through the box (Liang–Barsky clipping).
    fn crossed_by(&self, a: Vector2<f64>, b: Vector2<f64>) -> bool {
        let d = b - a;
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in
            [(-d.x, a.x - self.min.x), (d.x, self.max.x - a.x), (-d.y, a.y - self.min.y), (d.y, self.max.y - a.y)]
        {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
        t0 < t1
    }
}

/// What is drawn so far: the lines labels must keep off, and the labels placed.
#[derive(Default)]
pub(super) struct Labels {
    segments: Vec<(Vector2<f64>, Vector2<f64>)>,
    placed: Vec<Rect>,
}

impl Labels {
    /// A line no label may cover.
    pub(super) fn line(&mut self, a: Vector2<f64>, b: Vector2<f64>) {
        self.segments.push((a, b));
    }

    /// A polyline no label may cover.
    pub(super) fn polyline(&mut self, pts: &[Vector2<f64>]) {
        for w in pts.windows(2) {
            self.line(w[0], w[1]);
        }
    }

    /// A box no label may cover (a text placed by hand, a mark).
    pub(super) fn keep_clear(&mut self, r: Rect) {
        self.placed.push(r);
    }

    /// How much `r` covers: the boxes it overlaps and the lines it crosses.
    fn covers(&self, r: &Rect) -> usize {
        self.placed.iter().filter(|p| p.overlaps(r)).count()
            + self.segments.iter().filter(|(a, b)| r.crossed_by(*a, *b)).count()
    }

    /// The first of `candidates` (baseline middles) where the text covers nothing, else the
    /// first free place on widening rings about the first candidate, else the place that covers
    /// least; the text is kept clear of from then on.
    pub(super) fn place(&mut self, candidates: &[Vector2<f64>], size: f64, text: &str) -> Vector2<f64> {
        let first = candidates.first().copied().unwrap_or_else(Vector2::zeros);
        let rings = around(first, 0.0, &(1..=8).map(|k| k as f64 * size).collect::<Vec<_>>(), 0.0);
        let mut best = (usize::MAX, first);
        for c in candidates.iter().copied().chain(rings) {
            let n = self.covers(&Rect::of_text(c, size, text));
            if n < best.0 {
                best = (n, c);
            }
            if n == 0 {
                break;
            }
        }
        self.placed.push(Rect::of_text(best.1, size, text));
        best.1
    }

    /// Every box placed or kept clear, for the picture's bounds.
    pub(super) fn boxes(&self) -> &[Rect] {
        &self.placed
    }
}

/// Baseline middles that put a text's centre on rings about `at`: from the
/// direction `towards` (radians) outwards, alternating sides, at each radius in turn.
pub(super) fn around(at: Vector2<f64>, towards: f64, radii: &[f64], size: f64) -> Vec<Vector2<f64>> {
    let mut out = Vec::new();
    for &r in radii {
        for k in 0..16 {
            let turn = ((k + 1) / 2) as f64 * std::f64::consts::PI / 8.0 * if k % 2 == 1 { 1.0 } else { -1.0 };
            let a = towards + turn;
            // The glyphs' middle is about a third of the size above the baseline.
            out.push(at + Vector2::new(a.cos(), a.sin()) * r - Vector2::new(0.0, 0.3 * size));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_label_moves_off_a_line_and_off_another_label() {
        let mut labels = Labels::default();
        labels.line(Vector2::new(-10.0, 0.0), Vector2::new(10.0, 0.0));
        // The first place sits on the line; the second is free.
        let at = labels.place(&[Vector2::new(0.0, -0.5), Vector2::new(0.0, 3.0)], 2.0, "V");
        assert_eq!(at, Vector2::new(0.0, 3.0));
        let next = labels.place(&[Vector2::new(0.0, 3.0), Vector2::new(0.0, 6.0)], 2.0, "W");
        assert_eq!(next, Vector2::new(0.0, 6.0));
        // With its own places taken, a label looks further out.
        let crowded = labels.place(&[Vector2::new(0.0, -0.5)], 2.0, "X");
        assert!(
            crowded != Vector2::new(0.0, -0.5) && labels.covers(&Rect::of_text(crowded, 2.0, "X")) == 1,
            "{crowded:?}"
        );
    }

    #[test]
    fn a_segment_crosses_a_box_only_where_it_passes_through() {
        let r = Rect { min: Vector2::new(0.0, 0.0), max: Vector2::new(2.0, 1.0) };
        assert!(r.crossed_by(Vector2::new(-1.0, 0.5), Vector2::new(3.0, 0.5)));
        assert!(r.crossed_by(Vector2::new(1.0, 0.5), Vector2::new(1.2, 0.6)));
        assert!(!r.crossed_by(Vector2::new(-1.0, 2.0), Vector2::new(3.0, 2.0)));
        assert!(!r.crossed_by(Vector2::new(-1.0, -1.0), Vector2::new(-0.5, 3.0)));
        assert!(!r.crossed_by(Vector2::new(3.0, 0.0), Vector2::new(4.0, 5.0)));
    }
}
