//! Resting on the substrate (docs/model.md §3): the convex hull's facets, quasi-static facet
//! tracking with tipping, and the normal forces.
//!
//! Frames: facets live in the body frame. The *ground frame* of a facet turns the body so that
//! the facet's outward normal points along −z (the minimal rotation that does so); the world
//! frame is the ground frame turned about z and shifted (see [`crate::math::Pose`]).

mod forces;
mod hull;
mod settle;

pub use forces::{ForceError, normal_forces};
pub use hull::{COPLANAR_TOL, Facet, convex_hull_2d, hull_facets};
pub use settle::{Balance, StandError, Support, balance, flat_facet, ground_rotation, settle, still_rests};
