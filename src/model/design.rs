//! The design (docs/model.md §1) as users write it, its validity, and the names of its parts: the
//! nine points, the four creases and the four panels.
//!
//! Frame: the *sheet frame* has its origin at the vertex V, x along the sheet's width, y along
//! its height, z out of the top (pouch) side. Lengths in mm and angles in degrees in [`Design`]
//! (the interface type); radians inside the model.

use crate::api_names::api_names;
use crate::error::{FieldError, num};
use serde::{Deserialize, Serialize};

/// One of the nine points of the folded sheet. The names are the API's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum PointId {
    V,
    #[serde(rename = "E_A")]
    EA,
    #[serde(rename = "E_B")]
    EB,
    #[serde(rename = "E_C")]
    EC,
    #[serde(rename = "E_D")]
    ED,
    #[serde(rename = "K_BL")]
    KBL,
    #[serde(rename = "K_BR")]
    KBR,
    #[serde(rename = "K_TR")]
    KTR,
    #[serde(rename = "K_TL")]
    KTL,
}

api_names!(PointId(self) {
    V => "V",
    EA => "E_A",
    EB => "E_B",
    EC => "E_C",
    ED => "E_D",
    KBL => "K_BL",
    KBR => "K_BR",
    KTR => "K_TR",
    KTL => "K_TL",
});

impl PointId {
    pub const CORNERS: [PointId; 4] = [PointId::KBL, PointId::KBR, PointId::KTR, PointId::KTL];

    pub fn index(self) -> usize {
        self as usize
    }
    pub fn from_index(i: usize) -> PointId {
        Self::ALL[i]
    }
    /// The end of crease `c` on the sheet boundary.
    pub fn crease_end(c: Crease) -> PointId {
        [PointId::EA, PointId::EB, PointId::EC, PointId::ED][c as usize]
    }
}

impl std::fmt::Display for PointId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A set of points, as a bit mask over [`PointId::index`]. Contact sets and facets are these.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PointSet(u16);

impl PointSet {
    pub const EMPTY: PointSet = PointSet(0);
    pub const ALL: PointSet = PointSet(0x1ff);
    /// How many points are in one set and not the other.
    pub fn differences(self, other: PointSet) -> usize {
        (self.0 ^ other.0).count_ones() as usize
    }
    pub fn with(self, p: PointId) -> PointSet {
        PointSet(self.0 | 1 << p.index())
    }
    pub fn contains(self, p: PointId) -> bool {
        self.0 & (1 << p.index()) != 0
    }
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
    pub fn intersection(self, other: PointSet) -> PointSet {
        PointSet(self.0 & other.0)
    }
    pub fn iter(self) -> impl Iterator<Item = PointId> + Clone {
        PointId::ALL.into_iter().filter(move |p| self.contains(*p))
    }
    pub fn names(self) -> Vec<&'static str> {
        self.iter().map(PointId::name).collect()
    }
}

impl FromIterator<PointId> for PointSet {
    fn from_iter<I: IntoIterator<Item = PointId>>(iter: I) -> Self {
        iter.into_iter().fold(PointSet::EMPTY, PointSet::with)
    }
}

/// The four creases, CCW from A. C is the actuated valley.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Crease {
    A = 0,
    B = 1,
    C = 2,
    D = 3,
}

impl Crease {
    pub const ALL: [Crease; 4] = [Crease::A, Crease::B, Crease::C, Crease::D];
}

/// The four panels: P1 between A and B, P2 between B and C, P3 between C and D, P4 between D and A.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Panel {
    P1 = 0,
    P2 = 1,
    P3 = 2,
    P4 = 3,
}

impl Panel {
    pub const ALL: [Panel; 4] = [Panel::P1, Panel::P2, Panel::P3, Panel::P4];
}

/// A crawler design as users write it: mm and degrees (docs/model.md §1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Design {
    pub b: f64,
    pub h: f64,
    pub theta1: f64,
    pub theta2: f64,
    pub theta3: f64,
    pub theta_v: f64,
    pub x_v: f64,
    pub y_v: f64,
}

impl Design {
    /// The paper's Designs I, II and III (`examples/design-i.json` … `design-iii.json`).
    pub const PAPER_I: Design =
        Design { b: 90.0, h: 130.0, theta1: 109.0, theta2: 79.0, theta3: 80.0, theta_v: 45.0, x_v: 45.0, y_v: 80.0 };
    pub const PAPER_II: Design =
        Design { b: 90.0, h: 130.0, theta1: 110.0, theta2: 70.0, theta3: 70.0, theta_v: 90.0, x_v: 45.0, y_v: 50.0 };
    pub const PAPER_III: Design =
        Design { b: 90.0, h: 135.0, theta1: 140.0, theta2: 100.0, theta3: 60.0, theta_v: 60.0, x_v: 27.0, y_v: 36.0 };

    pub fn theta4(&self) -> f64 {
        360.0 - self.theta1 - self.theta2 - self.theta3
    }

    /// What the design is, for a title: the paper's name for one of its designs, else its
    /// numbers.
    ///
    /// ```
    /// use origami_crawl::model::design::Design;
    /// assert_eq!(Design::PAPER_III.name(), "the paper's Design III");
    /// let d = Design { theta_v: 65.0, ..Design::PAPER_III };
    /// assert_eq!(d.name(), "b 90 × h 135 mm, θ1 140° θ2 100° θ3 60° θ_v 65°, V at (27, 36) mm");
    /// ```
    pub fn name(&self) -> String {
        let paper = [("I", Design::PAPER_I), ("II", Design::PAPER_II), ("III", Design::PAPER_III)];
        if let Some((n, _)) = paper.iter().find(|(_, d)| d == self) {
            return format!("the paper's Design {n}");
        }
        format!(
            "b {} × h {} mm, θ1 {}° θ2 {}° θ3 {}° θ_v {}°, V at ({}, {}) mm",
            num(self.b),
            num(self.h),
            num(self.theta1),
            num(self.theta2),
            num(self.theta3),
            num(self.theta_v),
            num(self.x_v),
            num(self.y_v)
        )
    }

    /// The design reflected in the vertical line through the vertex (x → −x). It must crawl as
    /// the mirror image of this one. A ray at φ maps to 180° − φ, which reverses the CCW order;
    /// C must stay the valley, so the images relabel as A' = A, B' = D, C' = C, D' = B, and
    /// the sectors become (θ4, θ3, θ2, θ1).
    pub fn mirrored(&self) -> Design {
        Design {
            theta_v: (180.0 - self.theta_v).rem_euclid(360.0),
            theta1: self.theta4(),
            theta2: self.theta3,
            theta3: self.theta2,
            x_v: self.b - self.x_v,
            ..*self
        }
    }

    /// The design halfway between this one and its mirror image: θ1 = θ4, θ2 = θ3, the vertex
    /// on the sheet's mid-line, θ_v at 90° or 270° (whichever is nearer). It is its own mirror
    /// image, so it crawls straight on, whatever the friction and the β window.
    ///
    /// ```
    /// use origami_crawl::model::design::Design;
    /// let d = Design { b: 90.0, h: 100.0, theta1: 100.0, theta2: 70.0, theta3: 90.0, theta_v: 80.0, x_v: 40.0, y_v: 50.0 };
    /// let s = d.symmetrized();
    /// assert_eq!((s.theta1, s.theta2, s.theta3, s.theta_v, s.x_v), (100.0, 80.0, 80.0, 90.0, 45.0));
    /// assert_eq!(s.mirrored(), s);
    /// ```
    pub fn symmetrized(&self) -> Design {
        let side = 0.5 * (self.theta2 + self.theta3);
        let theta_v = if self.theta_v.to_radians().sin() >= 0.0 { 90.0 } else { 270.0 };
        Design { theta1: 180.0 - side, theta2: side, theta3: side, theta_v, x_v: 0.5 * self.b, ..*self }
    }

    /// Whether the design is its own mirror image (to 1e-9 in degrees and mm).
    pub fn is_symmetric(&self) -> bool {
        let m = self.mirrored();
        let turn = (m.theta_v - self.theta_v + 180.0).rem_euclid(360.0) - 180.0;
        [m.theta1 - self.theta1, m.theta2 - self.theta2, turn, m.x_v - self.x_v].iter().all(|d| d.abs() < 1e-9)
    }
}

/// The range every length of a design must lie in, mm: a sheet between a millimetre and ten
/// metres. (The geometry of docs/model.md §1 asks only for b, h > 0; without an upper bound a
/// 1e308 mm sheet overflows.)
pub const LENGTH_RANGE_MM: (f64, f64) = (1.0, 10_000.0);

/// The range of each sector angle θ1..θ4, degrees. The geometry (docs/model.md §1) asks for
/// (0°, 180°); a sector of under a degree makes the closed forms divide by nearly zero, and the
/// paper's grid (multiples of 10°) has none, so its counts are the same either way.
pub const SECTOR_RANGE_DEG: (f64, f64) = (1.0, 179.0);

/// θv may be written in [−360°, 360°]: any direction, either way round.
pub const THETA_V_RANGE_DEG: (f64, f64) = (-360.0, 360.0);

/// A violated design condition (docs/model.md §1). Displayed, it is the rule alone; [`DesignError::field`]
/// names the input field and [`DesignError::code`] is a stable name for stores and APIs.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DesignError {
    #[error("must be a finite number")]
    NotFinite { field: &'static str },
    #[error("must lie in [{}, {}] mm (got {})", num(LENGTH_RANGE_MM.0), num(LENGTH_RANGE_MM.1), num(*.value))]
    Length { field: &'static str, value: f64 },
    #[error("the vertex must lie strictly inside the sheet, 0 < {field} < {} (got {})", num(*.limit), num(*.value))]
    VertexOutside { field: &'static str, value: f64, limit: f64 },
    #[error("every sector angle must lie in [{}°, {}°] (got {}°)", num(SECTOR_RANGE_DEG.0), num(SECTOR_RANGE_DEG.1), num(*.value))]
    SectorRange { field: &'static str, value: f64 },
    #[error("must lie in [{}°, {}°] (got {}°)", num(THETA_V_RANGE_DEG.0), num(THETA_V_RANGE_DEG.1), num(*.value))]
    ThetaV { value: f64 },
    #[error("theta2 + theta3 must be < 180° so that crease C can be the valley (got {}°)", num(*.sum))]
    ValleyNotOdd { sum: f64 },
}

impl DesignError {
    pub fn field(&self) -> &'static str {
        match self {
            DesignError::NotFinite { field }
            | DesignError::Length { field, .. }
            | DesignError::VertexOutside { field, .. }
            | DesignError::SectorRange { field, .. } => field,
            DesignError::ThetaV { .. } => "theta_v",
            DesignError::ValleyNotOdd { .. } => "theta2",
        }
    }
    /// A short machine code for stores and APIs.
    pub fn code(&self) -> &'static str {
        match self {
            DesignError::NotFinite { .. } => "not_finite",
            DesignError::Length { .. } => "length_range",
            DesignError::VertexOutside { .. } => "vertex_outside",
            DesignError::SectorRange { .. } => "sector_range",
            DesignError::ThetaV { .. } => "angle_range",
            DesignError::ValleyNotOdd { .. } => "valley_not_odd",
        }
    }
}

impl From<DesignError> for FieldError {
    fn from(e: DesignError) -> FieldError {
        FieldError::new(e.field(), e.to_string())
    }
}

impl Design {
    /// Checks every condition of docs/model.md §1, in the order of the fields, and the physical
    /// ranges above.
    ///
    /// ```
    /// use origami_crawl::Design;
    /// let d = Design::PAPER_III;
    /// assert!(d.validate().is_ok());
    /// let e = Design { theta2: 120.0, ..d }.validate().unwrap_err();
    /// assert_eq!((e.field(), e.code()), ("theta2", "valley_not_odd"));
    /// ```
    pub fn validate(&self) -> Result<(), DesignError> {
        let fields = [
            ("b", self.b),
            ("h", self.h),
            ("theta1", self.theta1),
            ("theta2", self.theta2),
            ("theta3", self.theta3),
            ("theta_v", self.theta_v),
            ("x_v", self.x_v),
            ("y_v", self.y_v),
        ];
        for (field, value) in fields {
            if !value.is_finite() {
                return Err(DesignError::NotFinite { field });
            }
        }
        for (field, value) in [("b", self.b), ("h", self.h)] {
            if !(LENGTH_RANGE_MM.0..=LENGTH_RANGE_MM.1).contains(&value) {
                return Err(DesignError::Length { field, value });
            }
        }
        for (field, value, limit) in [("x_v", self.x_v, self.b), ("y_v", self.y_v, self.h)] {
            if !(value > 0.0 && value < limit) {
                return Err(DesignError::VertexOutside { field, value, limit });
            }
        }
        let theta4 = self.theta4();
        for (field, value) in
            [("theta1", self.theta1), ("theta2", self.theta2), ("theta3", self.theta3), ("theta4", theta4)]
        {
            if !(SECTOR_RANGE_DEG.0..=SECTOR_RANGE_DEG.1).contains(&value) {
                return Err(DesignError::SectorRange { field, value });
            }
        }
        if !(THETA_V_RANGE_DEG.0..=THETA_V_RANGE_DEG.1).contains(&self.theta_v) {
            return Err(DesignError::ThetaV { value: self.theta_v });
        }
        let sum = self.theta2 + self.theta3;
        if sum >= 180.0 {
            return Err(DesignError::ValleyNotOdd { sum });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design_iii() -> Design {
        Design::PAPER_III
    }

    #[test]
    fn invalid_designs_name_the_field() {
        let ok = design_iii();
        let cases: Vec<(Design, &str)> = vec![
            (Design { b: f64::NAN, ..ok }, "b"),
            (Design { h: -1.0, ..ok }, "h"),
            (Design { x_v: 90.0, ..ok }, "x_v"),
            (Design { y_v: 0.0, ..ok }, "y_v"),
            (Design { theta1: 180.0, ..ok }, "theta1"),
            (Design { theta1: 20.0, theta2: 20.0, theta3: 20.0, ..ok }, "theta4"),
            (Design { theta2: 120.0, theta3: 70.0, theta1: 100.0, ..ok }, "theta2"),
            // Finite but absurd: no 1e307 mm sheet, no sector of a millionth of a degree.
            (Design { b: 1e307, x_v: 1.0, ..ok }, "b"),
            (Design { h: 0.5, y_v: 0.25, ..ok }, "h"),
            (Design { theta3: 1e-6, ..ok }, "theta3"),
            (Design { theta_v: 1e9, ..ok }, "theta_v"),
        ];
        for (d, field) in cases {
            let e = d.validate().unwrap_err();
            assert_eq!(e.field(), field, "{e}");
        }
        // The rule alone, then with its path.
        let e = Design { b: 1e308, ..ok }.validate().unwrap_err();
        assert_eq!(e.to_string(), "must lie in [1, 10000] mm (got 1e308)");
        assert_eq!(FieldError::from(e).within("design").to_string(), "design.b: must lie in [1, 10000] mm (got 1e308)");
    }

    #[test]
    fn point_sets_count_and_name() {
        let s: PointSet = [PointId::KBL, PointId::EC].into_iter().collect();
        assert_eq!(s.len(), 2);
        assert_eq!(s.names(), vec!["E_C", "K_BL"]);
        assert_eq!(s.differences(PointSet::EMPTY.with(PointId::EC)), 1);
        assert_eq!(PointSet::ALL.len(), 9);
    }
}
