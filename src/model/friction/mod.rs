//! Friction (docs/model.md §4): the friction law μ(ψ), and the quasi-static step's in-plane motion,
//! the rigid motion that minimises frictional dissipation Σ μᵢ Nᵢ |Δpᵢ|.
//!
//! The step problem is posed in the world plane, linearised in the rotation: contact i moves by
//! uᵢ = Δt + Δφ·J rᵢ + δᵢ, where rᵢ is its position relative to a reference point, δᵢ the
//! displacement the shape change alone would give it, and J the quarter turn. A contact with
//! uᵢ = 0 sticks: it is the anchor.

mod law;
mod no_stick;
mod status;
mod step;

pub use law::{FrictionLaw, MAX_MU, MAX_TABLE_POINTS};
pub use status::SolveStatus;
pub use step::{
    AnchorRule, Slip, dissipation, ends_hold, least_dissipation_turn, min_dissipation, min_dissipation_hinted, motion,
    solve_step,
};

#[cfg(test)]
mod regression;
