//! Benchmarks, run by `origami-crawl bench`: the forward model's speed ([`model`]) and inverse
//! design over example jobs ([`inverse`]). Figures are medians, with baselines measured in the
//! same process so that ratios survive a noisy machine.

pub mod inverse;
pub mod model;

pub use model::{BenchReport, run};
