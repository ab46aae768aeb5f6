//! Benchmarks, run by `origami-crawl bench`: the forward model's speed ([`model`]) and inverse
//! design over example jobs ([`inverse`]), and the HTTP service under load on loopback ([`http`]). Figures are medians, with baselines measured in the
//! same process so that ratios survive a noisy machine.

pub mod http;
pub mod inverse;
pub mod model;
pub mod track;

pub use model::{BenchReport, run};
