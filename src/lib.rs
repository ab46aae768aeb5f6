//! origami-crawl: predicts, sweeps and designs single-vertex origami crawlers.
//!
//! # Architecture
//!
//! Dependencies point one way, from the adapters down to the model:
//!
//! ```text
//! model            the forward model (docs/model.md): design → sheet → folded(β) → facet → forces
//!   ↑                → step → schedule → analysis. Pure: no I/O, no async.
//! calibrate, inverse, sweep, reference
//!   ↑              pure computation over the model (fits, inverse design, the design grid,
//!                  the reference solvers tests compare against)
//! store, jobs, io  SQLite (sqlx), the workers that run long work, JSON documents
//!   ↑
//! http, cli        thin adapters: requests and flags in, documents out
//!   ↑
//! bench            timings of all of the above (`bench http` drives the service)
//! ```
//!
//! [`math`] (small geometry), [`error`] ([`FieldError`], the one error for bad input),
//! `api_names` (the enums' API names, one macro) and `whole_number` (counts read from `5` or
//! `5.0`) sit under everything. Every public entry point
//! validates all it takes and caps the work it will do. Units at every interface: mm and degrees.
//!
//! ```
//! use origami_crawl::{Design, ModelOptions, Schedule, FlatSheet, run_schedule};
//! let design = Design { b: 90.0, h: 135.0, theta1: 140.0, theta2: 100.0, theta3: 60.0, theta_v: 60.0, x_v: 27.0, y_v: 36.0 };
//! let sheet = FlatSheet::new(&design).unwrap();
//! let run = run_schedule(&sheet, &ModelOptions::default(), &Schedule::single(157.0, 163.0, 3), false).unwrap();
//! assert!(run.failure.is_none() && run.cycles[2].step_mm > 1.0);
//! ```

mod api_names;
pub mod bench;
pub mod calibrate;
pub mod cli;
pub mod error;
pub mod http;
pub mod inverse;
pub mod io;
pub mod jobs;
pub mod math;
pub mod model;
pub mod reference;
pub mod store;
pub mod sweep;
mod whole_number;

pub use error::FieldError;
pub use math::Pose;
pub use model::analysis::{Analysis, Class, Mode, ModeKind, Report, analyze, analyze_sheet};
pub use model::crawl::{Anchor, Crawler, Failure, Phase, Step};
pub use model::design::{Design, DesignError, PointId, PointSet};
pub use model::friction::{AnchorRule, FrictionLaw};
pub use model::options::{
    AnalysisOptions, EdgeHold, InflationRule, MODEL_VERSION, ModelOptions, NChangeRule, StepRule,
};
pub use model::schedule::{CycleResult, FailureAt, Run, Schedule, Segment, Start, run_schedule};
pub use model::sheet::FlatSheet;
