//! The friction law μ(ψ) (docs/model.md §4): how slippery a contact is, from the angle of the
//! face it touches the table with.

use crate::error::{FieldError, num};
use serde::{Deserialize, Serialize};

/// μ as a function of the angle ψ between the substrate and the face in contact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FrictionLaw {
    /// μ independent of ψ (the default, μ = 0.4).
    Constant { mu: f64 },
    /// μ0 + (μ90 − μ0) sin ψ.
    Sine { mu0: f64, mu90: f64 },
    /// Linear interpolation in a table of (ψ in degrees, μ), clamped at its ends.
    Table { points: Vec<[f64; 2]> },
}

impl Default for FrictionLaw {
    fn default() -> Self {
        FrictionLaw::Constant { mu: 0.4 }
    }
}

/// Largest friction coefficient accepted: well above any paper on a table.
pub const MAX_MU: f64 = 10.0;

/// Most rows a friction table may have.
pub const MAX_TABLE_POINTS: usize = 1000;

impl FrictionLaw {
    /// μ at ψ (radians), for a law that passes [`FrictionLaw::validate`] (NaN for an empty table).
    ///
    /// ```
    /// use origami_crawl::FrictionLaw;
    /// let law = FrictionLaw::Sine { mu0: 0.4, mu90: 0.2 };
    /// assert!((law.mu(std::f64::consts::FRAC_PI_2) - 0.2).abs() < 1e-15);
    /// let table = FrictionLaw::Table { points: vec![[0.0, 0.4], [90.0, 0.2]] };
    /// assert!((table.mu(45f64.to_radians()) - 0.3).abs() < 1e-12);
    /// ```
    pub fn mu(&self, psi: f64) -> f64 {
        match self {
            FrictionLaw::Constant { mu } => *mu,
            FrictionLaw::Sine { mu0, mu90 } => mu0 + (mu90 - mu0) * psi.sin(),
            FrictionLaw::Table { points } => {
                let x = psi.to_degrees();
                let k = points.partition_point(|p| p[0] < x);
                match (points.get(k.wrapping_sub(1)), points.get(k)) {
                    (None, Some(b)) => b[1],
                    (Some(a), None) => a[1],
                    (Some(a), Some(b)) => a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]),
                    (None, None) => f64::NAN,
                }
            }
        }
    }

    /// μ of a face whose normal makes the angle ψ with the table's, given cos ψ in [0, 1]: the
    /// model's contacts know the cosine, and the sine law needs only sin ψ = √((1 − c)(1 + c))
    /// (no arccosine; the product keeps the digits that 1 − c² loses near a flat face).
    ///
    /// ```
    /// use origami_crawl::FrictionLaw;
    /// let law = FrictionLaw::Sine { mu0: 0.4, mu90: 0.2 };
    /// let psi = 0.3f64;
    /// assert!((law.mu_at_cos(psi.cos()) - law.mu(psi)).abs() < 1e-15);
    /// assert_eq!(law.mu_at_cos(1.0), 0.4);
    /// ```
    pub fn mu_at_cos(&self, cos_psi: f64) -> f64 {
        match self {
            FrictionLaw::Constant { mu } => *mu,
            FrictionLaw::Sine { mu0, mu90 } => mu0 + (mu90 - mu0) * ((1.0 - cos_psi) * (1.0 + cos_psi)).max(0.0).sqrt(),
            FrictionLaw::Table { .. } => self.mu(cos_psi.acos()),
        }
    }

    /// μ at ψ = 0, the face lying flat: the scale that every other μ is measured against.
    pub fn mu_flat(&self) -> f64 {
        self.mu(0.0)
    }

    /// Every μ must be finite in (0, 10]; a table needs 1 to 1000 rows with ψ increasing
    /// strictly in [0°, 90°]. Paths are relative to the law (`mu`, `points[2]`).
    pub fn validate(&self) -> Result<(), FieldError> {
        let positive = |path: &str, v: f64| {
            if v.is_finite() && v > 0.0 && v <= MAX_MU {
                Ok(())
            } else {
                Err(FieldError::new(path, format!("must be a finite number in (0, {MAX_MU}] (got {})", num(v))))
            }
        };
        match self {
            FrictionLaw::Constant { mu } => positive("mu", *mu),
            FrictionLaw::Sine { mu0, mu90 } => positive("mu0", *mu0).and(positive("mu90", *mu90)),
            FrictionLaw::Table { points } => {
                if points.is_empty() || points.len() > MAX_TABLE_POINTS {
                    return Err(FieldError::new(
                        "points",
                        format!("needs 1 to {MAX_TABLE_POINTS} [psi_deg, mu] rows (got {})", points.len()),
                    ));
                }
                for (i, p) in points.iter().enumerate() {
                    let at = format!("points[{i}]");
                    positive(&at, p[1])?;
                    if !(p[0].is_finite() && (0.0..=90.0).contains(&p[0])) {
                        return Err(FieldError::new(at, format!("ψ must lie in [0, 90] degrees (got {})", num(p[0]))));
                    }
                    if i > 0 && p[0] <= points[i - 1][0] {
                        return Err(FieldError::new(at, "ψ must increase strictly from row to row"));
                    }
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        /// μ from ψ's cosine is μ at its arccosine for every law, from a flat face to an
        /// upright one.
        #[test]
        fn mu_at_the_cosine_is_mu_at_the_angle(cos in 0.0f64..=1.0, mu0 in 0.05f64..2.0, mu90 in 0.05f64..2.0) {
            for law in [FrictionLaw::Constant { mu: mu0 }, FrictionLaw::Sine { mu0, mu90 }, FrictionLaw::Table { points: vec![[0.0, mu0], [30.0, mu90], [90.0, mu0]] }] {
                let (by_cos, by_angle) = (law.mu_at_cos(cos), law.mu(cos.acos()));
                proptest::prop_assert!((by_cos - by_angle).abs() <= 1e-14, "{law:?} at cos ψ = {cos}: {by_cos} against {by_angle}");
            }
        }
    }
}
