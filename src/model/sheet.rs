//! The flat sheet a design cuts (docs/model.md §1): crease directions, the nine points, the four
//! panels with their areas and moments. Everything about a design that does not depend on β.
//!
//! Frame: the sheet frame, origin at V (see [`crate::model::design`]). Lengths in mm, angles
//! in radians.

use super::design::{Design, DesignError, Panel, PointId};
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::{PI, TAU};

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

/// The flat sheet: everything about a design that does not depend on β. Made only from a valid
/// design ([`FlatSheet::new`]), so its fields are read through methods.
#[derive(Clone, Debug)]
pub struct FlatSheet {
    pub(crate) design: Design,
    /// Sector angles θ1..θ4, radians.
    pub(crate) theta: [f64; 4],
    /// (sin θi, cos θi), for the closed forms.
    pub(crate) theta_sin_cos: [(f64, f64); 4],
    /// Flat unit direction of each crease A..D.
    pub(crate) crease_dir: [Vector2<f64>; 4],
    /// Flat position of each point, relative to V, indexed by [`PointId::index`].
    pub(crate) points: [Vector2<f64>; 9],
    pub(crate) panels: [PanelShape; 4],
    /// The panels each point belongs to, as bit masks over [`Panel`].
    pub(crate) point_panels: [u8; 9],
    /// The panel whose rotation carries each point (any of its panels gives the same place).
    pub(crate) home_panel: [Panel; 9],
    /// The panels whose boundary runs straight from one point to another (a crease on two, a
    /// stretch of the sheet's edge on one), as bit masks over [`Panel`]; zero if none does.
    pub(crate) edge_panels: [[u8; 9]; 9],
    pub(crate) area: f64,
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
            let sector = (0..4).find(|&i| (ang - phi[i]).rem_euclid(TAU) < theta[i]).unwrap_or(3);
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
            if mask & 0b0010 != 0 { Panel::P2 } else { Panel::ALL[mask.trailing_zeros() as usize] }
        });
        let mut edge_panels = [[0u8; 9]; 9];
        for (i, panel) in panels.iter().enumerate() {
            let m = panel.polygon.len();
            for k in 0..m {
                let (a, b) = (panel.polygon[k].index(), panel.polygon[(k + 1) % m].index());
                edge_panels[a][b] |= 1 << i;
                edge_panels[b][a] |= 1 << i;
            }
        }
        let area = panels.iter().map(|p| p.area).sum();
        let theta_sin_cos = theta.map(f64::sin_cos);
        Ok(FlatSheet {
            design: *design,
            theta,
            theta_sin_cos,
            crease_dir,
            points,
            panels,
            point_panels,
            home_panel,
            edge_panels,
            area,
        })
    }

    pub fn design(&self) -> &Design {
        &self.design
    }
    /// Sector angles θ1..θ4, radians.
    pub fn theta(&self) -> [f64; 4] {
        self.theta
    }
    /// (sin θi, cos θi) of the sector angles.
    pub fn theta_sin_cos(&self) -> [(f64, f64); 4] {
        self.theta_sin_cos
    }
    /// Flat unit direction of each crease A..D, sheet frame.
    pub fn crease_dir(&self) -> &[Vector2<f64>; 4] {
        &self.crease_dir
    }
    /// Flat position of a point relative to V, mm.
    pub fn point(&self, p: PointId) -> Vector2<f64> {
        self.points[p.index()]
    }
    /// Flat positions of the nine points relative to V, indexed by [`PointId::index`].
    pub fn points(&self) -> &[Vector2<f64>; 9] {
        &self.points
    }
    pub fn panels(&self) -> &[PanelShape; 4] {
        &self.panels
    }
    /// The panel whose rotation carries each point.
    pub fn home_panel(&self, p: PointId) -> Panel {
        self.home_panel[p.index()]
    }
    /// How many panels hold the point (one for a corner, two for a crease end, four for V).
    pub fn panel_count(&self, p: PointId) -> u32 {
        self.point_panels[p.index()].count_ones()
    }
    /// Area of the sheet, mm².
    pub fn area(&self) -> f64 {
        self.area
    }

    /// The panels whose boundary runs straight from `a` to `b`: a crease's two, one for a
    /// stretch of the sheet's edge, none if the two points are not neighbours on a panel.
    pub fn edge_panels(&self, a: PointId, b: PointId) -> impl Iterator<Item = Panel> + '_ {
        let mask = self.edge_panels[a.index()][b.index()];
        Panel::ALL.into_iter().filter(move |q| mask & (1 << *q as u8) != 0)
    }

    /// Whether a panel's boundary runs straight from `a` to `b`.
    pub fn is_edge(&self, a: PointId, b: PointId) -> bool {
        a != b && self.edge_panels[a.index()][b.index()] != 0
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
    use crate::model::design::PointId;

    pub fn design_iii() -> Design {
        Design::PAPER_III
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
}
