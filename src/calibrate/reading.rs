//! The readings of the paper's printed coordinates: a discrete alternative that calibration
//! compares, since the paper does not say from which corner x_v and y_v are measured.

use crate::api_names::api_names;
use crate::model::design::Design;
use serde::{Deserialize, Serialize};

/// How the paper's printed design coordinates are read (docs/model.md §1 fixes the first).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reading {
    /// x_v, y_v from the lower-left corner; θv counter-clockwise from +x (the default).
    LowerLeft,
    LowerRight,
    UpperLeft,
    UpperRight,
    /// Lower-left, with θv measured clockwise.
    LowerLeftClockwise,
}

api_names!(Reading(self) {
    LowerLeft => "lower_left",
    LowerRight => "lower_right",
    UpperLeft => "upper_left",
    UpperRight => "upper_right",
    LowerLeftClockwise => "lower_left_clockwise",
});

impl Reading {
    /// The design as this reading understands the printed numbers.
    pub fn apply(&self, d: &Design) -> Design {
        match self {
            Reading::LowerLeft => *d,
            Reading::LowerRight => Design { x_v: d.b - d.x_v, ..*d },
            Reading::UpperLeft => Design { y_v: d.h - d.y_v, ..*d },
            Reading::UpperRight => Design { x_v: d.b - d.x_v, y_v: d.h - d.y_v, ..*d },
            Reading::LowerLeftClockwise => Design { theta_v: (360.0 - d.theta_v).rem_euclid(360.0), ..*d },
        }
    }
}
