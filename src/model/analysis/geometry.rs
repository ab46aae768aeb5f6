//! The shape of a COM path apart from what it means: the analysis labels its turns, and a
//! schedule's cycles sum them, from the same per-segment lengths, tangents and turns.

use crate::math::wrap;
use nalgebra::Vector2;

/// The shape of a COM path: per segment between consecutive points its length, tangent
/// angle, and the turn from the previous segment's tangent (0 for the first). A segment too
/// short to have a direction (1e-9 mm) takes its predecessor's (a leading run, the first
/// real one's).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PathGeometry {
    pub len: Vec<f64>,
    pub tangent: Vec<f64>,
    pub turn: Vec<f64>,
}

impl PathGeometry {
    /// ```
    /// use nalgebra::Vector2;
    /// use origami_crawl::model::analysis::PathGeometry;
    /// // East, a pause, then north-east: one turn of 45°, none at the pause.
    /// let p = [Vector2::new(0.0, 0.0), Vector2::new(1.0, 0.0), Vector2::new(1.0, 0.0), Vector2::new(2.0, 1.0)];
    /// let g = PathGeometry::of(p.into_iter());
    /// assert_eq!(g.len.len(), 3);
    /// assert_eq!(g.turn[1], 0.0);
    /// assert!((g.net_turn() - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    /// assert!((g.length() - (1.0 + 2f64.sqrt())).abs() < 1e-15);
    /// ```
    pub fn of(points: impl Iterator<Item = Vector2<f64>>) -> PathGeometry {
        let points: Vec<Vector2<f64>> = points.collect();
        let n = points.len().saturating_sub(1);
        let (mut len, mut tangent) = (vec![0.0; n], vec![f64::NAN; n]);
        for i in 0..n {
            let d = points[i + 1] - points[i];
            len[i] = d.norm();
            tangent[i] = if len[i] > 1e-9 {
                d.y.atan2(d.x)
            } else if i > 0 {
                tangent[i - 1]
            } else {
                f64::NAN
            };
        }
        let first = tangent.iter().copied().find(|t| t.is_finite()).unwrap_or(0.0);
        for t in tangent.iter_mut().take_while(|t| t.is_nan()) {
            *t = first;
        }
        let turn = (0..n).map(|i| if i == 0 { 0.0 } else { wrap(tangent[i] - tangent[i - 1]) }).collect();
        PathGeometry { len, tangent, turn }
    }

    /// Net change of the tangent direction along the path, radians (CCW positive).
    pub fn net_turn(&self) -> f64 {
        self.turn.iter().fold(0.0, |acc, t| acc + t)
    }

    pub fn length(&self) -> f64 {
        self.len.iter().fold(0.0, |acc, l| acc + l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn path_geometry_gives_repeated_points_the_direction_around_them() {
        let (a, b, c) = (Vector2::new(0.0, 0.0), Vector2::new(3.0, 4.0), Vector2::new(3.0, 10.0));
        let g = PathGeometry::of([a, a, a, b, b, c, c].into_iter());
        assert_eq!(g.len, vec![0.0, 0.0, 5.0, 0.0, 6.0, 0.0]);
        // The pauses before the first move take its direction; later ones the last move's.
        let first = 4f64.atan2(3.0);
        assert_eq!(&g.tangent[..4], &[first; 4]);
        assert_eq!(g.tangent[4], PI / 2.0);
        assert_eq!(g.tangent[5], PI / 2.0);
        // One turn, where the direction changes, and none at a pause.
        let turns: Vec<usize> = (0..g.turn.len()).filter(|&i| g.turn[i] != 0.0).collect();
        assert_eq!(turns, vec![4]);
        assert!((g.net_turn() - (PI / 2.0 - first)).abs() < 1e-15);
        assert_eq!(g.length(), 11.0);
        // A path that never moves, one point, none: no direction to invent, nothing NaN.
        let still = PathGeometry::of([b; 5].into_iter());
        assert!(still.tangent.iter().chain(&still.turn).all(|x| *x == 0.0) && still.length() == 0.0);
        assert_eq!(PathGeometry::of(std::iter::once(a)), PathGeometry::default());
        assert_eq!(PathGeometry::of(std::iter::empty()).net_turn(), 0.0);
    }
}
