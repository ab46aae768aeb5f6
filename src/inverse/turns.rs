//! What a design can turn robustly: for each β window whose turn keeps its sense in every
//! scenario of the job's box, its loosest radius over the scenarios and how far its turn per
//! cycle moves between them. A design keeps, each way, the windows no other of its windows beats
//! on both (a Pareto front); the search keeps the same over every design it scores.

use crate::model::design::Design;
use nalgebra::Vector2;
use std::sync::Mutex;

/// Turns of less than this per cycle (radians, about 0.06°) are taken as straight.
pub const MIN_TURN_RAD: f64 = 1e-3;

/// The radius of a cycle's turn, mm: the circle through its start and end whose tangent turns
/// by `turn` (radians) between them, the chord being |step|.
///
/// ```
/// use origami_crawl::inverse::turns::radius_of;
/// let quarter = radius_of(nalgebra::Vector2::new(100.0, 100.0), std::f64::consts::FRAC_PI_2);
/// assert!((quarter - 100.0).abs() < 1e-9);
/// ```
pub fn radius_of(step: Vector2<f64>, turn: f64) -> f64 {
    let half = (0.5 * turn.abs()).sin();
    if half > 0.0 { step.norm() / (2.0 * half) } else { f64::INFINITY }
}

/// One window's robust turn: its loosest radius over the scenarios (mm), and the largest
/// relative change of its turn per cycle between them (0.05: the turn may be 5% off nominal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turn {
    pub radius_mm: f64,
    pub spread: f64,
}

impl Turn {
    /// Whether `self` is as tight and as steady as `other`, and better in one.
    fn beats(&self, other: &Turn) -> bool {
        self.radius_mm <= other.radius_mm
            && self.spread <= other.spread
            && (self.radius_mm < other.radius_mm || self.spread < other.spread)
    }
}

/// The robust turns a design makes each way: the windows no other of its windows beats on both
/// radius and spread.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Turns {
    left: Vec<Turn>,
    right: Vec<Turn>,
}

impl Turns {
    /// Takes a window's robust turn in the sense of `turn` (CCW positive, radians).
    pub fn offer(&mut self, turn: f64, t: Turn) {
        if !(t.radius_mm.is_finite() && t.spread.is_finite()) || turn.abs() < MIN_TURN_RAD {
            return;
        }
        let side = if turn > 0.0 { &mut self.left } else { &mut self.right };
        if side.iter().any(|s| s.beats(&t) || *s == t) {
            return;
        }
        side.retain(|s| !t.beats(s));
        side.push(t);
    }

    /// The tightest radius, mm, of the turns in the sense of `turn` whose spread is at most
    /// `spread`.
    pub fn tightest(&self, turn: f64, spread: f64) -> Option<f64> {
        let side = if turn > 0.0 { &self.left } else { &self.right };
        side.iter().filter(|t| t.spread <= spread).map(|t| t.radius_mm).min_by(f64::total_cmp)
    }
}

/// The robust turns of every design the search scored, each way, with the design that makes
/// each: a Pareto front over radius and spread, ties to the lesser place in the search box, so
/// that the order in which designs are scored does not matter.
#[derive(Debug, Default)]
pub struct Seen(Mutex<[Vec<SeenTurn>; 2]>);

/// A turn seen, the place in the search box of the design that makes it, and the design.
type SeenTurn = (Turn, Vec<f64>, Design);

impl Seen {
    /// Takes the turns of the design at `x` (its place in the search box).
    pub fn offer(&self, x: &[f64], design: &Design, turns: &Turns) {
        let mut fronts = self.0.lock().unwrap_or_else(|p| p.into_inner());
        for (front, side) in fronts.iter_mut().zip([&turns.left, &turns.right]) {
            for t in side {
                let lesser = |other: &SeenTurn| other.0.beats(t) || (other.0 == *t && other.1.as_slice() <= x);
                if front.iter().any(lesser) {
                    continue;
                }
                front.retain(|(o, ox, _)| !(t.beats(o) || (*o == *t && x < ox.as_slice())));
                front.push((*t, x.to_vec(), *design));
            }
        }
    }

    /// The tightest radius seen in the sense of `turn` with a spread of at most `spread`, mm,
    /// and the design that turns it.
    pub fn tightest(&self, turn: f64, spread: f64) -> Option<(f64, Design)> {
        let fronts = self.0.lock().unwrap_or_else(|p| p.into_inner());
        fronts[usize::from(turn <= 0.0)]
            .iter()
            .filter(|(t, _, _)| t.spread <= spread)
            .min_by(|a, b| {
                a.0.radius_mm.total_cmp(&b.0.radius_mm).then(a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal))
            })
            .map(|(t, _, d)| (t.radius_mm, *d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The front answers as every turn offered would, whatever their order.
        #[test]
        fn the_front_answers_as_all_its_turns_would(turns in proptest::collection::vec((1.0..500.0f64, 0.0..0.5f64, prop::bool::ANY), 0..40), spread in 0.0..0.6f64) {
            let mut front = Turns::default();
            let mut reversed = Turns::default();
            for &(r, s, left) in &turns {
                front.offer(if left { 0.1 } else { -0.1 }, Turn { radius_mm: r, spread: s });
            }
            for &(r, s, left) in turns.iter().rev() {
                reversed.offer(if left { 0.1 } else { -0.1 }, Turn { radius_mm: r, spread: s });
            }
            for sense in [0.1, -0.1] {
                let all = turns.iter().filter(|t| (t.2 == (sense > 0.0)) && t.1 <= spread).map(|t| t.0).min_by(f64::total_cmp);
                prop_assert_eq!(front.tightest(sense, spread), all);
                prop_assert_eq!(reversed.tightest(sense, spread), all);
            }
        }
    }

    #[test]
    fn the_search_keeps_the_lesser_design_of_equal_turns() {
        let design = |h: f64| Design { h, ..Design::PAPER_III };
        let turns = |r: f64| {
            let mut t = Turns::default();
            t.offer(0.1, Turn { radius_mm: r, spread: 0.1 });
            t
        };
        let (a, b) = (Seen::default(), Seen::default());
        a.offer(&[0.2], &design(100.0), &turns(50.0));
        a.offer(&[0.1], &design(110.0), &turns(50.0));
        b.offer(&[0.1], &design(110.0), &turns(50.0));
        b.offer(&[0.2], &design(100.0), &turns(50.0));
        assert_eq!(a.tightest(0.1, 1.0), Some((50.0, design(110.0))));
        assert_eq!(b.tightest(0.1, 1.0), Some((50.0, design(110.0))));
        assert_eq!(a.tightest(-0.1, 1.0), None);
        assert_eq!(a.tightest(0.1, 0.05), None);
    }
}
