//! Where a schedule puts the sheet and which way its first cycle sends it, as the build sheet
//! says it in words: a person lays the sheet down by an edge, not by an angle alone.

/// Where a schedule puts the sheet on the table and where its first cycle takes it, in world mm
/// and degrees CCW from the table's x axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// The flat sheet's COM at the start.
    pub com: [f64; 2],
    /// The sheet's own x axis on the table.
    pub heading_deg: f64,
    /// The direction of the first cycle's COM motion on the table; None when it barely moves.
    pub travel_deg: Option<f64>,
}

/// Degrees into (−180, 180].
fn wrapped(deg: f64) -> f64 {
    let w = deg.rem_euclid(360.0);
    if w > 180.0 { w - 360.0 } else { w }
}

impl Placement {
    /// The direction of travel in the sheet's own frame (its x axis 0°), degrees.
    pub fn travel_in_sheet_deg(&self) -> Option<f64> {
        self.travel_deg.map(|t| wrapped(t - self.heading_deg))
    }

    /// How to lay the sheet down and which way it goes, in words.
    ///
    /// ```
    /// use origami_crawl::io::svg::Placement;
    /// let p = Placement { com: [0.0, 0.0], heading_deg: -90.0, travel_deg: Some(0.0) };
    /// let [place, travel] = p.words();
    /// assert!(place.contains("right edge (K_BR–K_TR) faces -90.0°"), "{place}");
    /// assert!(travel.contains("90.0° in the sheet's frame") && travel.contains("top edge"), "{travel}");
    /// ```
    pub fn words(&self) -> [String; 2] {
        // Rounded to what is printed, so that −0.01 reads 0.0, not −0.0.
        let [x, y] = self.com.map(|c| if c.abs() < 0.05 { 0.0 } else { c });
        let place = format!(
            "On the table: put the COM on ({x:.1}, {y:.1}) mm and turn the sheet so that its right edge (K_BR–K_TR) faces {:.1}° CCW from the table's x axis; the black arrow, the sheet's x axis, points that way.",
            wrapped(self.heading_deg)
        );
        let travel = match (self.travel_deg, self.travel_in_sheet_deg()) {
            (Some(t), Some(a)) => {
                let edge = ["right", "top", "left", "bottom"][(((a + 45.0).rem_euclid(360.0)) / 90.0) as usize % 4];
                format!(
                    "Direction of travel (the green arrow): the first cycle moves the COM towards {a:.1}° in the sheet's frame, {:.1}° on the table; the {edge} edge leads.",
                    wrapped(t)
                )
            }
            _ => "Direction of travel: the first cycle barely moves the COM, so none is drawn.".to_string(),
        };
        [place, travel]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_words_say_where_to_put_the_sheet_and_which_edge_leads() {
        let p = Placement { com: [1.0, 2.0], heading_deg: 350.0, travel_deg: Some(-100.0) };
        let [place, travel] = p.words();
        assert!(place.contains("(1.0, 2.0) mm") && place.contains("faces -10.0°"), "{place}");
        // −100° on the table is −90° in a sheet turned to −10°: the bottom edge leads.
        assert!(
            travel.contains("towards -90.0° in the sheet's frame, -100.0° on the table; the bottom edge leads"),
            "{travel}"
        );
        let still = Placement { travel_deg: None, ..p };
        assert!(still.words()[1].contains("none is drawn"));
    }
}
