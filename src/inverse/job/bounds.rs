//! The search box: each design parameter's range (the job's, defaults filled in), and the map
//! between the free parameters' [0, 1] box and designs.

use crate::error::{FieldError, in_range, num};
use crate::model::design::{Design, LENGTH_RANGE_MM, SECTOR_RANGE_DEG, THETA_V_RANGE_DEG};
use serde::{Deserialize, Serialize};

/// The design parameters' search ranges, each [lo, hi] (lo = hi fixes it). Missing ones take
/// the defaults: b fixed at 90 mm, h in [90, 135] mm, the others their valid ranges.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Bounds {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub b: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta1: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta2: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta3: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta_v: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x_v: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub y_v: Option<[f64; 2]>,
}

/// The eight design parameters in [`Design`]'s order, with their names.
pub const PARAMETERS: [&str; 8] = ["b", "h", "theta1", "theta2", "theta3", "theta_v", "x_v", "y_v"];

/// Each parameter's valid range, in [`PARAMETERS`] order (the vertex's up to the largest sheet).
pub const PARAMETER_RANGES: [(f64, f64); 8] = [
    LENGTH_RANGE_MM,
    LENGTH_RANGE_MM,
    SECTOR_RANGE_DEG,
    SECTOR_RANGE_DEG,
    SECTOR_RANGE_DEG,
    THETA_V_RANGE_DEG,
    (0.0, LENGTH_RANGE_MM.1),
    (0.0, LENGTH_RANGE_MM.1),
];

/// A design's parameters in [`PARAMETERS`] order.
pub fn parameter_values(design: &Design) -> [f64; 8] {
    [design.b, design.h, design.theta1, design.theta2, design.theta3, design.theta_v, design.x_v, design.y_v]
}

impl Bounds {
    /// Every parameter's range, defaults filled in, in [`PARAMETERS`] order.
    pub fn ranges(&self) -> [[f64; 2]; 8] {
        let s = [SECTOR_RANGE_DEG.0, SECTOR_RANGE_DEG.1];
        let b = self.b.unwrap_or([90.0, 90.0]);
        let h = self.h.unwrap_or([90.0, 135.0]);
        // The vertex inside the sheet: a margin of 1 mm from every edge of the smallest sheet.
        let x_v = self.x_v.unwrap_or([1.0, b[0] - 1.0]);
        let y_v = self.y_v.unwrap_or([1.0, h[1] - 1.0]);
        [
            b,
            h,
            self.theta1.unwrap_or(s),
            self.theta2.unwrap_or(s),
            self.theta3.unwrap_or(s),
            self.theta_v.unwrap_or([0.0, 360.0]),
            x_v,
            y_v,
        ]
    }

    fn given(&self) -> [Option<[f64; 2]>; 8] {
        [self.b, self.h, self.theta1, self.theta2, self.theta3, self.theta_v, self.x_v, self.y_v]
    }

    /// Each given range lies within the parameter's valid range, with lo ≤ hi.
    pub fn validate(&self) -> Result<(), FieldError> {
        for ((name, range), (vlo, vhi)) in PARAMETERS.iter().zip(self.given()).zip(PARAMETER_RANGES) {
            let Some([lo, hi]) = range else { continue };
            for (i, v) in [lo, hi].into_iter().enumerate() {
                let path = format!("{name}[{i}]");
                in_range(&path, v, vlo, vhi, if name.starts_with("theta") { "°" } else { " mm" })?;
            }
            if lo > hi {
                return Err(FieldError::new(*name, format!("lo must be ≤ hi (got [{}, {}])", num(lo), num(hi))));
            }
        }
        let [b, h, .., x_v, y_v] = self.ranges();
        if x_v[0] >= b[1] || x_v[1] <= 0.0 {
            return Err(FieldError::new("x_v", format!("must reach inside the sheet, 0 < x_v < b ≤ {}", num(b[1]))));
        }
        if y_v[0] >= h[1] || y_v[1] <= 0.0 {
            return Err(FieldError::new("y_v", format!("must reach inside the sheet, 0 < y_v < h ≤ {}", num(h[1]))));
        }
        Ok(())
    }

    /// The design at `x`, the free parameters' positions in [0, 1] (fixed ones skipped).
    pub fn design(&self, x: &[f64]) -> Design {
        let mut free = x.iter();
        let v: Vec<f64> = self
            .ranges()
            .iter()
            .map(
                |[lo, hi]| {
                    if hi > lo { lo + (hi - lo) * free.next().copied().unwrap_or(0.5).clamp(0.0, 1.0) } else { *lo }
                },
            )
            .collect();
        Design { b: v[0], h: v[1], theta1: v[2], theta2: v[3], theta3: v[4], theta_v: v[5], x_v: v[6], y_v: v[7] }
    }

    /// Where `design` lies in the free parameters' [0, 1] box (None if outside the bounds).
    pub fn position(&self, design: &Design) -> Option<Vec<f64>> {
        let mut x = Vec::new();
        for ([lo, hi], v) in self.ranges().into_iter().zip(parameter_values(design)) {
            if hi > lo {
                if !(lo..=hi).contains(&v) {
                    return None;
                }
                x.push((v - lo) / (hi - lo));
            } else if v != lo {
                return None;
            }
        }
        Some(x)
    }

    /// How many parameters are free.
    pub fn dimensions(&self) -> usize {
        self.ranges().iter().filter(|[lo, hi]| hi > lo).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_map_the_unit_box_onto_designs_and_back() {
        let b = Bounds::default();
        assert_eq!(b.dimensions(), 7);
        let x = vec![0.5, 0.25, 0.5, 0.1, 0.7, 0.3, 0.9];
        let d = b.design(&x);
        assert_eq!(d.b, 90.0);
        let back = b.position(&d).unwrap();
        assert!(back.iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-12));
    }
}
