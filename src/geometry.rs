//! The design (MODEL.md §1) and the flat sheet it cuts: creases, crease ends, corners, panels.
//!
//! Frame: the *sheet frame* has its origin at the vertex V, x along the sheet's width, y along
//! its height, z out of the top (pouch) side. Lengths in mm; angles in radians inside, degrees
//! in [`Design`] (the interface type).

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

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

impl PointId {
    pub const ALL: [PointId; 9] = [
        PointId::V,
        PointId::EA,
        PointId::EB,
        PointId::EC,
        PointId::ED,
        PointId::KBL,
        PointId::KBR,
        PointId::KTR,
        PointId::KTL,
    ];
    pub const CORNERS: [PointId; 4] = [PointId::KBL, PointId::KBR, PointId::KTR, PointId::KTL];

    pub fn index(self) -> usize {
        self as usize
    }
    pub fn from_index(i: usize) -> PointId {
        Self::ALL[i]
    }
    pub fn name(self) -> &'static str {
        match self {
            PointId::V => "V",
            PointId::EA => "E_A",
            PointId::EB => "E_B",
            PointId::EC => "E_C",
            PointId::ED => "E_D",
            PointId::KBL => "K_BL",
            PointId::KBR => "K_BR",
            PointId::KTR => "K_TR",
            PointId::KTL => "K_TL",
        }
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
pub struct PointSet(pub u16);

impl PointSet {
    pub const EMPTY: PointSet = PointSet(0);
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
    pub fn iter(self) -> impl Iterator<Item = PointId> {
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

/// A crawler design as users write it: mm and degrees (MODEL.md §1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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
    pub fn theta4(&self) -> f64 {
        360.0 - self.theta1 - self.theta2 - self.theta3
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
}

/// A violated design condition (MODEL.md §1). `field` names the input field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DesignError {
    #[error("{field}: must be a finite number")]
    NotFinite { field: &'static str },
    #[error("{field}: must be > 0 mm (got {value})")]
    NotPositive { field: &'static str, value: f64 },
    #[error("{field}: the vertex must lie strictly inside the sheet (0 < {field} < {limit}, got {value})")]
    VertexOutside { field: &'static str, value: f64, limit: f64 },
    #[error("{field}: every sector angle must lie in (0°, 180°) (got {value}°)")]
    SectorRange { field: &'static str, value: f64 },
    #[error("theta2: theta2 + theta3 must be < 180° so that crease C can be the valley (got {sum}°)")]
    ValleyNotOdd { sum: f64 },
}

impl DesignError {
    pub fn field(&self) -> &'static str {
        match self {
            DesignError::NotFinite { field }
            | DesignError::NotPositive { field, .. }
            | DesignError::VertexOutside { field, .. }
            | DesignError::SectorRange { field, .. } => field,
            DesignError::ValleyNotOdd { .. } => "theta2",
        }
    }
    /// A short machine code for stores and APIs.
    pub fn code(&self) -> &'static str {
        match self {
            DesignError::NotFinite { .. } => "not_finite",
            DesignError::NotPositive { .. } => "not_positive",
            DesignError::VertexOutside { .. } => "vertex_outside",
            DesignError::SectorRange { .. } => "sector_range",
            DesignError::ValleyNotOdd { .. } => "valley_not_odd",
        }
    }
}

impl Design {
    /// Checks every condition of MODEL.md §1, in the order of the fields.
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
            if value <= 0.0 {
                return Err(DesignError::NotPositive { field, value });
            }
        }
        for (field, value, limit) in [("x_v", self.x_v, self.b), ("y_v", self.y_v, self.h)] {
            if !(value > 0.0 && value < limit) {
                return Err(DesignError::VertexOutside { field, value, limit });
            }
        }
        let theta4 = self.theta4();
        for (field, value) in [
            ("theta1", self.theta1),
            ("theta2", self.theta2),
            ("theta3", self.theta3),
            ("theta4", theta4),
        ] {
            if !(value > 0.0 && value < 180.0) {
                return Err(DesignError::SectorRange { field, value });
            }
        }
        let sum = self.theta2 + self.theta3;
        if sum >= 180.0 {
            return Err(DesignError::ValleyNotOdd { sum });
        }
        Ok(())
    }
}

/// A panel of the flat sheet: a convex polygon V, crease end, corners…, crease end.
#[derive(Clone, Debug)]
pub struct PanelShape {
    /// Polygon vertices, CCW, starting at V.
    pub polygon: Vec<PointId>,
    pub area: f64,
    /// Area centroid, sheet frame (relative to V).
    pub centroid: Vector2<f64>,
    /// Second moment of area about the centroid, per unit area (the covariance), sheet frame.
    pub covariance: Matrix2<f64>,
}

/// The flat sheet: everything about a design that does not depend on β.
#[derive(Clone, Debug)]
pub struct FlatSheet {
    pub design: Design,
    /// Sector angles θ1..θ4, radians.
    pub theta: [f64; 4],
    /// (sin θi, cos θi), for the closed forms.
    pub theta_sin_cos: [(f64, f64); 4],
    /// Flat unit direction of each crease A..D.
    pub crease_dir: [Vector2<f64>; 4],
    /// Flat position of each point, relative to V, indexed by [`PointId::index`].
    pub points: [Vector2<f64>; 9],
    pub panels: [PanelShape; 4],
    /// The panels each point belongs to, as bit masks over [`Panel`].
    pub point_panels: [u8; 9],
    /// The panel whose rotation carries each point (any of its panels gives the same place).
    pub home_panel: [Panel; 9],
    pub area: f64,
}

impl FlatSheet {
    pub fn new(design: &Design) -> Result<FlatSheet, DesignError> {
        design.validate()?;
        let d = design;
        let deg = PI / 180.0;
        let theta = [d.theta1 * deg, d.theta2 * deg, d.theta3 * deg, d.theta4() * deg];
        let phi_a = d.theta_v * deg;
        let phi = [phi_a, phi_a + theta[0], phi_a + theta[0] + theta[1], phi_a + theta[0] + theta[1] + theta[2]];
        let crease_dir = phi.map(|p| Vector2::new(p.cos(), p.sin()));

        let mut points = [Vector2::zeros(); 9];
        // Corners relative to V.
        let corners = [
            Vector2::new(-d.x_v, -d.y_v),
            Vector2::new(d.b - d.x_v, -d.y_v),
            Vector2::new(d.b - d.x_v, d.h - d.y_v),
            Vector2::new(-d.x_v, d.h - d.y_v),
        ];
        for (k, c) in PointId::CORNERS.iter().zip(corners) {
            points[k.index()] = c;
        }
        for (i, dir) in crease_dir.iter().enumerate() {
            points[1 + i] = ray_to_boundary(*dir, d);
        }

        // Sector i spans [phi[i], phi[i] + theta[i]); crease i starts it, crease i+1 ends it.
        let mut point_panels = [0u8; 9];
        point_panels[PointId::V.index()] = 0b1111;
        for i in 0..4 {
            // Crease i bounds sector i (its start) and sector i-1 (its end).
            point_panels[1 + i] |= 1 << i | 1 << ((i + 3) % 4);
        }
        let mut panel_corners: [Vec<(f64, PointId)>; 4] = Default::default();
        for k in PointId::CORNERS {
            let p = points[k.index()];
            let ang = p.y.atan2(p.x);
            let sector = (0..4)
                .find(|&i| (ang - phi[i]).rem_euclid(TAU) < theta[i])
                .unwrap_or(3);
            point_panels[k.index()] |= 1 << sector;
            panel_corners[sector].push(((ang - phi[sector]).rem_euclid(TAU), k));
        }

        let panels: [PanelShape; 4] = std::array::from_fn(|i| {
            let mut polygon = vec![PointId::V, PointId::from_index(1 + i)];
            let mut cs = panel_corners[i].clone();
            cs.sort_by(|a, b| a.0.total_cmp(&b.0));
            polygon.extend(cs.into_iter().map(|c| c.1));
            polygon.push(PointId::from_index(1 + (i + 1) % 4));
            let verts: Vec<Vector2<f64>> = polygon.iter().map(|p| points[p.index()]).collect();
            let (area, centroid, covariance) = polygon_moments(&verts);
            PanelShape { polygon, area, centroid, covariance }
        });
        let home_panel = std::array::from_fn(|i| {
            let mask = point_panels[i];
            // Prefer P2 (the identity rotation), then the lowest-numbered panel.
            if mask & 0b0010 != 0 {
                Panel::P2
            } else {
                Panel::ALL[mask.trailing_zeros() as usize]
            }
        });
        let area = panels.iter().map(|p| p.area).sum();
        let theta_sin_cos = theta.map(f64::sin_cos);
        Ok(FlatSheet { design: *design, theta, theta_sin_cos, crease_dir, points, panels, point_panels, home_panel, area })
    }

    pub fn point(&self, p: PointId) -> Vector2<f64> {
        self.points[p.index()]
    }

    pub fn panels_of(&self, p: PointId) -> impl Iterator<Item = Panel> + '_ {
        let mask = self.point_panels[p.index()];
        Panel::ALL.into_iter().filter(move |q| mask & (1 << *q as u8) != 0)
    }

    /// A length scale of the sheet, for relative tolerances.
    pub fn scale(&self) -> f64 {
        self.design.b.max(self.design.h)
    }
}

/// Where the ray from V in direction `dir` leaves the sheet, relative to V.
fn ray_to_boundary(dir: Vector2<f64>, d: &Design) -> Vector2<f64> {
    let mut t = f64::INFINITY;
    let (lo_x, hi_x, lo_y, hi_y) = (-d.x_v, d.b - d.x_v, -d.y_v, d.h - d.y_v);
    if dir.x > 0.0 {
        t = t.min(hi_x / dir.x);
    } else if dir.x < 0.0 {
        t = t.min(lo_x / dir.x);
    }
    if dir.y > 0.0 {
        t = t.min(hi_y / dir.y);
    } else if dir.y < 0.0 {
        t = t.min(lo_y / dir.y);
    }
    dir * t
}

/// Area, centroid and area covariance of a simple polygon (triangle fan from its first vertex).
fn polygon_moments(v: &[Vector2<f64>]) -> (f64, Vector2<f64>, Matrix2<f64>) {
    let mut area = 0.0;
    let mut first = Vector2::zeros();
    let mut second = Matrix2::zeros();
    for k in 1..v.len().saturating_sub(1) {
        let (a, b, c) = (v[0], v[k], v[k + 1]);
        let ar = 0.5 * ((b - a).perp(&(c - a)));
        let cen = (a + b + c) / 3.0;
        area += ar;
        first += ar * cen;
        // E[x xᵀ] over a triangle = (Σ vᵢvᵢᵀ + 9 c cᵀ) / 12.
        second += ar * (a * a.transpose() + b * b.transpose() + c * c.transpose() + 9.0 * cen * cen.transpose()) / 12.0;
    }
    if area <= 0.0 {
        return (0.0, v[0], Matrix2::zeros());
    }
    let centroid = first / area;
    let covariance = second / area - centroid * centroid.transpose();
    (area, centroid, covariance)
}

#[cfg(test)]
mod tests {
    use super::*;

    pub fn design_iii() -> Design {
        Design { b: 90.0, h: 135.0, theta1: 140.0, theta2: 100.0, theta3: 60.0, theta_v: 60.0, x_v: 27.0, y_v: 36.0 }
    }

    #[test]
    fn panels_tile_the_sheet() {
        let s = FlatSheet::new(&design_iii()).unwrap();
        assert!((s.area - 90.0 * 135.0).abs() < 1e-9);
        let com: Vector2<f64> = s.panels.iter().map(|p| p.area * p.centroid).sum::<Vector2<f64>>() / s.area;
        assert!((com - Vector2::new(45.0 - 27.0, 67.5 - 36.0)).norm() < 1e-9);
        // Each corner belongs to exactly one panel; each crease end to two.
        for k in PointId::CORNERS {
            assert_eq!(s.point_panels[k.index()].count_ones(), 1);
        }
        // The sheet's covariance: rectangle about its centre is (b²/12, h²/12).
        let mut cov = Matrix2::zeros();
        for p in &s.panels {
            let d = p.centroid - com;
            cov += p.area * (p.covariance + d * d.transpose());
        }
        cov /= s.area;
        assert!((cov[(0, 0)] - 90.0f64.powi(2) / 12.0).abs() < 1e-7);
        assert!((cov[(1, 1)] - 135.0f64.powi(2) / 12.0).abs() < 1e-7);
        assert!(cov[(0, 1)].abs() < 1e-7);
    }

    #[test]
    fn mirrored_design_keeps_c_the_valley_and_reflects_every_crease() {
        let d = design_iii();
        let m = d.mirrored();
        m.validate().unwrap();
        let s = FlatSheet::new(&d).unwrap();
        let sm = FlatSheet::new(&m).unwrap();
        let reflect = |v: Vector2<f64>| Vector2::new(-v.x, v.y);
        // A' = img(A), B' = img(D), C' = img(C), D' = img(B).
        for (old, new) in [(0, 0), (3, 1), (2, 2), (1, 3)] {
            assert!((reflect(s.crease_dir[old]) - sm.crease_dir[new]).norm() < 1e-12);
        }
        for k in PointId::CORNERS {
            let p = s.point(k);
            assert!(sm.points[5..].iter().any(|q| (reflect(p) - q).norm() < 1e-12));
        }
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
        ];
        for (d, field) in cases {
            let e = d.validate().unwrap_err();
            assert_eq!(e.field(), field, "{e}");
        }
    }
}
