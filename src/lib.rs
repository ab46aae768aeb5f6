//! origami-crawl: predicts, sweeps and designs single-vertex origami crawlers.
//!
//! Data flows one way: design → flat sheet ([`geometry`]) → folded shape(β) ([`kinematics`])
//! → resting facet and normal forces ([`contact`]) → friction and the slow step's motion
//! ([`friction`]) → steps, cycles, schedules ([`crawl`]) → the one-design analysis
//! ([`analysis`]). [`options`] holds every open model choice; [`cli`] is a thin adapter.

pub mod analysis;
pub mod bench;
pub mod calibrate;
pub mod cli;
pub mod contact;
pub mod crawl;
pub mod friction;
pub mod geometry;
pub mod kinematics;
pub mod options;
pub mod output;
pub mod store;
pub mod sweep;
