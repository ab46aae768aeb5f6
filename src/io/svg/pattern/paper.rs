//! The printed page: the bar that shows whether a print kept true scale, and the paper the
//! sheet fits.

/// The length of the crease pattern's print check, mm.
pub const CHECK_BAR_MM: f64 = 50.0;

/// The smallest common paper a picture of `w` × `h` mm fits, either way round, inside a
/// printer's margins.
pub(super) fn paper_for(w: f64, h: f64) -> String {
    let (short, long) = (w.min(h), w.max(h));
    let turned = |pw: f64| if w <= pw - 10.0 { "portrait" } else { "landscape" };
    for (name, pw, ph) in [
        ("A4", 210.0, 297.0),
        ("US Letter", 215.9, 279.4),
        ("A3", 297.0, 420.0),
        ("A2", 420.0, 594.0),
        ("A1", 594.0, 841.0),
        ("A0", 841.0, 1189.0),
    ] {
        // A printer keeps about 5 mm of each edge blank.
        if short <= pw - 10.0 && long <= ph - 10.0 {
            return format!("fits {name} {}", turned(pw));
        }
    }
    "larger than A0: print it in tiles at 100%".into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pattern_names_the_smallest_paper_it_fits() {
        assert_eq!(paper_for(180.0, 250.0), "fits A4 portrait");
        assert_eq!(paper_for(250.0, 180.0), "fits A4 landscape");
        assert_eq!(paper_for(203.0, 265.0), "fits US Letter portrait");
        assert_eq!(paper_for(300.0, 400.0), "fits A2 portrait");
        assert!(paper_for(2000.0, 100.0).starts_with("larger than A0"));
    }
}
