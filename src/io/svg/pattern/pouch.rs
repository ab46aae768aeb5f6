//! The pouch as built: the model sees only a point mass on crease C, so its size and outline
//! are a build choice, made here to keep clear of the other creases and the edges.

use crate::model::design::PointId;
use crate::model::options::ModelOptions;
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;

/// The pouch drawn on crease C: the model sees it only as a point mass at `pouch_position`
/// (a fraction of V to E_C), so its size is a build choice. It is centred there (kept 15% of
/// the crease from either end), 40% of the crease long at most, half as wide as long at most,
/// and its near corners keep a fifth of their room from creases B and D and the edges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pouch {
    /// Its centre's distance from V along C, mm.
    pub from_v_mm: f64,
    /// Along C, mm.
    pub length_mm: f64,
    /// Across C, mm.
    pub width_mm: f64,
    /// Its corners in the pattern's frame (the lower-left corner at the origin), mm.
    pub corners: [Vector2<f64>; 4],
}

impl Pouch {
    pub fn on(sheet: &FlatSheet, options: &ModelOptions) -> Pouch {
        let d = sheet.design();
        let origin = Vector2::new(d.x_v, d.y_v);
        let c = sheet.point(PointId::EC);
        let len = c.norm();
        let dir = c / len;
        let across = Vector2::new(-dir.y, dir.x);
        let t = (options.pouch_position * len).clamp(0.15 * len, 0.85 * len);
        let mut half_l = (0.2 * len).min(t - 0.1 * len).min(0.95 * len - t);
        // Room from creases B and D at the pouch's near end: a sector of over 90° leaves V nearest.
        let narrowest = d.theta2.min(d.theta3).min(90.0).to_radians();
        let mut half_w = (half_l / 2.0).min(0.8 * (t - half_l) * narrowest.sin());
        let corners = |l: f64, w: f64| {
            [
                origin + dir * (t - l) - across * w,
                origin + dir * (t + l) - across * w,
                origin + dir * (t + l) + across * w,
                origin + dir * (t - l) + across * w,
            ]
        };
        let inside = |p: &Vector2<f64>| p.x > 0.0 && p.y > 0.0 && p.x < d.b && p.y < d.h;
        for _ in 0..60 {
            if corners(half_l, half_w).iter().all(inside) {
                break;
            }
            (half_l, half_w) = (half_l * 0.9, half_w * 0.9);
        }
        Pouch { from_v_mm: t, length_mm: 2.0 * half_l, width_mm: 2.0 * half_w, corners: corners(half_l, half_w) }
    }
}

#[cfg(test)]
mod tests {
    use super::super::samples::*;
    use super::*;

    #[test]
    fn the_pouch_lies_on_c_between_creases_b_and_d_and_inside_the_sheet() {
        for d in designs() {
            for position in [0.0, 0.3, 0.5, 0.9, 1.0] {
                let s = sheet(&d);
                let pouch = Pouch::on(&s, &ModelOptions { pouch_position: position, ..ModelOptions::default() });
                let v = Vector2::new(d.x_v, d.y_v);
                let c = s.point(PointId::EC);
                assert!(
                    pouch.length_mm > 0.05 * c.norm()
                        && pouch.width_mm > 0.0
                        && pouch.width_mm <= pouch.length_mm / 2.0 + 1e-9,
                    "{pouch:?}"
                );
                for p in pouch.corners {
                    assert!(p.x > 0.0 && p.y > 0.0 && p.x < d.b && p.y < d.h, "{d:?}: {p:?} off the sheet");
                    // Within sectors θ2 and θ3: its angle from C between −θ2 and θ3.
                    let r = p - v;
                    let off = (c.x * r.y - c.y * r.x).atan2(c.dot(&r)).to_degrees();
                    assert!(off > -d.theta2 && off < d.theta3, "{d:?}: a corner {off:.1}° from C");
                }
            }
        }
    }
}
