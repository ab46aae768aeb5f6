//! The forward model (docs/model.md §1–§7): pure computation, no I/O and no async.
//!
//! Data flows one way: [`design`] (what users write) → [`sheet`] (the flat sheet it cuts) →
//! [`kinematics`] (the folded shape at β) → [`contact`] (resting facet and normal forces) →
//! [`friction`] (μ(ψ) and the slow step's motion) → [`crawl`] (one β step) → [`schedule`]
//! (cycles and runs) → [`analysis`] (the paper's one-design analysis). [`options`] holds every
//! choice the model leaves open (docs/model.md §9).

pub mod analysis;
pub mod contact;
pub mod crawl;
pub mod design;
pub mod friction;
pub mod kinematics;
pub mod options;
pub mod schedule;
pub mod sheet;
