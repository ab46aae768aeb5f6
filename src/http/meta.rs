//! `GET /healthz`, `GET /metrics` (Prometheus text) and `GET /openapi.json`.

use super::{AppState, json};
use crate::model::options::MODEL_VERSION;
use axum::extract::State;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use std::fmt::Write;

#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct Health {
    /// Always "ok": the server answers.
    pub status: &'static str,
    pub version: &'static str,
    pub model_version: &'static str,
}

#[utoipa::path(
    get,
    path = "/healthz",
    operation_id = "healthz",
    tag = "service",
    description = "Answers at once, whatever the workers are doing.",
    responses((status = 200, description = "The server answers", body = Health))
)]
pub async fn healthz() -> Response {
    json(StatusCode::OK, &Health { status: "ok", version: env!("CARGO_PKG_VERSION"), model_version: MODEL_VERSION })
}

#[utoipa::path(
    get,
    path = "/metrics",
    operation_id = "metrics",
    tag = "service",
    description = "Prometheus text format: requests and latency by route, the job queue's depth, jobs by status, busy workers \
and compute slots, the running sweep's progress.",
    responses((status = 200, description = "The metrics", body = String, content_type = "text/plain"))
)]
pub async fn metrics(State(app): State<AppState>) -> Response {
    let mut out = String::new();
    app.metrics.write_requests(&mut out);
    let gauge = |out: &mut String, name: &str, help: &str, value: usize| {
        let _ = write!(out, "# HELP {name} {help}\n# TYPE {name} gauge\n{name} {value}\n");
    };
    gauge(&mut out, "origami_crawl_queue_depth", "Jobs waiting for a worker.", app.jobs.depth());
    gauge(&mut out, "origami_crawl_workers", "Job workers.", app.jobs.config().workers);
    gauge(&mut out, "origami_crawl_workers_busy", "Job workers running a job.", app.jobs.busy());
    gauge(
        &mut out,
        "origami_crawl_compute_slots",
        "Slots for simulate, analyze and trajectory requests.",
        app.compute.size(),
    );
    gauge(&mut out, "origami_crawl_compute_slots_busy", "Slots computing now.", app.compute.running());
    out.push_str("# HELP origami_crawl_jobs Stored jobs by status.\n# TYPE origami_crawl_jobs gauge\n");
    match app.jobs.counts().await {
        Ok(counts) => {
            for (status, n) in counts {
                let _ = writeln!(out, "origami_crawl_jobs{{status=\"{}\"}} {n}", status.name());
            }
        }
        Err(e) => tracing::warn!("metrics: jobs by status: {e}"),
    }
    let (stored, total) = app.sweeps.current().map_or((0, 0), |(_, p)| (p.stored, p.total));
    gauge(
        &mut out,
        "origami_crawl_sweep_designs_stored",
        "Designs stored by the running sweep (0 when none runs).",
        stored as usize,
    );
    gauge(&mut out, "origami_crawl_sweep_designs", "Designs of the running sweep (0 when none runs).", total as usize);
    ([(header::CONTENT_TYPE, "text/plain; version=0.0.4; charset=utf-8")], out).into_response()
}

#[utoipa::path(
    get,
    path = "/openapi.json",
    operation_id = "openapi",
    tag = "service",
    description = "This document.",
    responses((status = 200, description = "The OpenAPI document", body = Object, content_type = "application/json"))
)]
pub async fn openapi(State(app): State<AppState>) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], app.openapi.clone()).into_response()
}
