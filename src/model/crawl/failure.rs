//! Why the sheet cannot go on (docs/model.md §10): the failures a step can end in, physics
//! apart from numerics, and the one name each has in every document.

use crate::api_names::api_names;
use crate::model::contact::StandError;
use serde::{Deserialize, Serialize};

/// Why the sheet cannot go on. The first three are physics (docs/model.md §7, §10), "cannot
/// stand" with its cause; `Numerical` is a solver that did not converge, reported apart so that it
/// is never counted as physics. Serialized as its name (`cannot_stand`, …); the cause has its own
/// field where a document carries one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Failure {
    CannotStand(StandError),
    FacetCollision,
    NoAnchor,
    Numerical,
}

/// A failure's kind, without its cause: its name in every document and schema.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[schema(as = Failure)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    CannotStand,
    FacetCollision,
    NoAnchor,
    Numerical,
}

api_names!(FailureKind(self) { CannotStand => "cannot_stand", FacetCollision => "facet_collision", NoAnchor => "no_anchor", Numerical => "numerical" });

impl Failure {
    pub fn kind(&self) -> FailureKind {
        match self {
            Failure::CannotStand(_) => FailureKind::CannotStand,
            Failure::FacetCollision => FailureKind::FacetCollision,
            Failure::NoAnchor => FailureKind::NoAnchor,
            Failure::Numerical => FailureKind::Numerical,
        }
    }

    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// Why the sheet could not stand, for that failure.
    pub fn cause(&self) -> Option<StandError> {
        match self {
            Failure::CannotStand(cause) => Some(*cause),
            _ => None,
        }
    }
}

impl From<StandError> for Failure {
    fn from(cause: StandError) -> Failure {
        Failure::CannotStand(cause)
    }
}

impl Serialize for Failure {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.kind().serialize(s)
    }
}

impl utoipa::PartialSchema for Failure {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        <FailureKind as utoipa::PartialSchema>::schema()
    }
}

impl utoipa::ToSchema for Failure {}

impl<'de> Deserialize<'de> for Failure {
    /// From its name; a cannot-stand failure read back has no cause (it is kept apart).
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Failure, D::Error> {
        Ok(match FailureKind::deserialize(d)? {
            FailureKind::CannotStand => Failure::CannotStand(StandError::NoStableFacet),
            FailureKind::FacetCollision => Failure::FacetCollision,
            FailureKind::NoAnchor => Failure::NoAnchor,
            FailureKind::Numerical => Failure::Numerical,
        })
    }
}
