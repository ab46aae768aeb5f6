//! The crease pattern as a FOLD 1.2 file (the format Origami Simulator and the FOLD reference
//! library read): the flat sheet's vertices, its boundary and creases with their mountain or
//! valley assignment and target fold angles, and the four panels as faces.

use crate::model::design::{Crease, Design, PointId};
use crate::model::kinematics::fold_angles;
use crate::model::sheet::FlatSheet;
use serde::Serialize;

/// A FOLD 1.2 document (the fields this program writes).
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct Fold {
    pub file_spec: f64,
    pub file_creator: String,
    pub file_title: String,
    pub file_classes: Vec<&'static str>,
    pub frame_classes: Vec<&'static str>,
    pub frame_attributes: Vec<&'static str>,
    pub frame_unit: &'static str,
    /// What the frame shows: the β it is folded at.
    pub frame_title: String,
    /// The pouch's fold angle β the creases are folded as at, degrees.
    #[serde(rename = "origami_crawl:beta_deg")]
    pub beta_deg: f64,
    /// Flat positions, mm, the sheet's lower-left corner at the origin.
    pub vertices_coords: Vec<[f64; 2]>,
    pub edges_vertices: Vec<[usize; 2]>,
    /// B (boundary), M (mountain: creases A, B, D) or V (valley: crease C).
    pub edges_assignment: Vec<&'static str>,
    /// Fold angles in degrees (valley positive, as FOLD has it) at `beta_deg`; null on the
    /// boundary, which has none (Origami Simulator draws a line as faint as its angle is small:
    /// a 0 hid the outline).
    #[serde(rename = "edges_foldAngle")]
    pub edges_fold_angle: Vec<Option<f64>>,
    /// Each panel, counter-clockwise.
    pub faces_vertices: Vec<Vec<usize>>,
}

/// The FOLD file of a design, its creases folded as they are at `beta_deg` (say the schedule's
/// lowest β), so that a simulator folds it to that shape. Titled by what the design is
/// ([`Design::name`]).
pub fn fold_file(sheet: &FlatSheet, beta_deg: f64) -> Fold {
    let d: &Design = sheet.design();
    let origin = nalgebra::Vector2::new(d.x_v, d.y_v);
    // Vertices: the nine points, a crease end that falls on a corner merged with it.
    let mut coords: Vec<[f64; 2]> = Vec::new();
    let mut index = [0usize; 9];
    for p in PointId::ALL {
        let v = sheet.point(p) + origin;
        let found = coords.iter().position(|c| (c[0] - v.x).hypot(c[1] - v.y) < 1e-9);
        index[p.index()] = found.unwrap_or_else(|| {
            coords.push([v.x, v.y]);
            coords.len() - 1
        });
    }
    // The boundary, walked counter-clockwise from the lower-left corner.
    let perimeter = |c: &[f64; 2]| -> f64 {
        let (x, y, b, h) = (c[0], c[1], d.b, d.h);
        let eps = 1e-9 * b.max(h);
        if y.abs() <= eps {
            x
        } else if (x - b).abs() <= eps {
            b + y
        } else if (y - h).abs() <= eps {
            b + h + (b - x)
        } else {
            2.0 * b + h + (h - y)
        }
    };
    let mut boundary: Vec<usize> = (0..coords.len()).filter(|&i| i != index[PointId::V.index()]).collect();
    boundary.sort_by(|&a, &b| perimeter(&coords[a]).total_cmp(&perimeter(&coords[b])));
    let mut edges = Vec::new();
    let (mut assignment, mut angle) = (Vec::new(), Vec::new());
    for k in 0..boundary.len() {
        edges.push([boundary[k], boundary[(k + 1) % boundary.len()]]);
        assignment.push("B");
        angle.push(None);
    }
    let rho = fold_angles(sheet, beta_deg.to_radians());
    for c in Crease::ALL {
        edges.push([index[PointId::V.index()], index[PointId::crease_end(c).index()]]);
        assignment.push(if c == Crease::C { "V" } else { "M" });
        angle.push(Some(rho.of(c).to_degrees()));
    }
    let mut faces: Vec<Vec<usize>> = sheet
        .panels()
        .iter()
        .map(|panel| {
            let mut f: Vec<usize> = panel.polygon.iter().map(|p| index[p.index()]).collect();
            f.dedup();
            if f.len() > 1 && f.first() == f.last() {
                f.pop();
            }
            f
        })
        .collect();
    faces.retain(|f| f.len() >= 3);
    Fold {
        file_spec: 1.2,
        file_creator: format!("origami-crawl {}", env!("CARGO_PKG_VERSION")),
        file_title: format!("origami crawler: {}", d.name()),
        file_classes: vec!["singleModel"],
        frame_classes: vec!["creasePattern"],
        frame_attributes: vec!["2D"],
        frame_unit: "mm",
        frame_title: format!("folded at β = {}°", crate::error::num((beta_deg * 100.0).round() / 100.0)),
        beta_deg,
        vertices_coords: coords,
        edges_vertices: edges,
        edges_assignment: assignment,
        edges_fold_angle: angle,
        faces_vertices: faces,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pattern_is_a_planar_map_with_one_valley() {
        let d = Design::PAPER_III;
        let f = fold_file(&FlatSheet::new(&d).unwrap(), 120.0);
        let (v, e, faces) = (f.vertices_coords.len(), f.edges_vertices.len(), f.faces_vertices.len());
        // Euler: V − E + F = 1 for a disc.
        assert_eq!(v as i64 - e as i64 + faces as i64, 1, "{v} vertices, {e} edges, {faces} faces");
        assert_eq!(f.edges_assignment.iter().filter(|a| **a == "V").count(), 1);
        assert_eq!(f.edges_assignment.iter().filter(|a| **a == "M").count(), 3);
        // Every face is counter-clockwise and the faces tile the sheet.
        let area = |face: &Vec<usize>| {
            (0..face.len())
                .map(|k| {
                    let (a, b) = (f.vertices_coords[face[k]], f.vertices_coords[face[(k + 1) % face.len()]]);
                    a[0] * b[1] - a[1] * b[0]
                })
                .sum::<f64>()
                / 2.0
        };
        assert!(f.faces_vertices.iter().all(|face| area(face) > 0.0));
        assert!((f.faces_vertices.iter().map(area).sum::<f64>() - 90.0 * 135.0).abs() < 1e-6);
        // The valley folds positive, the mountains negative, by the closed forms at 120°.
        let valley = f.edges_assignment.iter().position(|a| *a == "V").unwrap();
        assert!((f.edges_fold_angle[valley].unwrap() - 60.0).abs() < 1e-9);
        assert!(f.edges_assignment.iter().zip(&f.edges_fold_angle).all(|(a, x)| match *a {
            "M" => x.is_some_and(|x| x < 0.0),
            "V" => x.is_some_and(|x| x > 0.0),
            _ => x.is_none(),
        }));
        assert_eq!(
            (f.file_title.as_str(), f.frame_title.as_str(), f.beta_deg),
            ("origami crawler: the paper's Design III", "folded at β = 120°", 120.0)
        );
    }
}
