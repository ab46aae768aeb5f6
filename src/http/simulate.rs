//! `POST /v1/simulate` and `POST /v1/analyze`: the forward model, answered with the documents
//! the CLI prints.

use super::error::{ApiError, ErrorBody};
use super::input::Body;
use super::{AppState, json_bytes};
use crate::error::FieldError;
use crate::io::documents::{AnalysisOut, SimulationOut};
use crate::model::analysis;
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::{MAX_RECORDED_STEPS, Schedule, run_schedule};
use crate::model::sheet::FlatSheet;
use axum::extract::State;
use axum::response::Response;
use serde::{Deserialize, Serialize};

/// Most cycles one simulate request may run.
pub const MAX_CYCLES: u32 = 10_000;
/// Most β steps one simulate request may take (about two seconds of work).
pub const MAX_STEPS: u64 = 1_000_000;

/// A schedule to run on a design.
#[derive(Clone, Debug, Deserialize, Serialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulateRequest {
    pub design: Design,
    /// At most 10,000 cycles in all, and at most 1,000,000 β steps of `options.step_deg`.
    pub schedule: Schedule,
    /// The model's options (default: its documented defaults).
    #[serde(default)]
    pub options: ModelOptions,
    /// Also answer every β step (pose, COM, contacts, anchor); at most 100,000 steps.
    #[serde(default)]
    pub steps: bool,
    /// With `steps`, also each step's nine points in world coordinates (mm), and the four panels
    /// as polygons of their names.
    #[serde(default)]
    pub points: bool,
}

/// A design to analyse.
#[derive(Clone, Debug, Deserialize, Serialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AnalyzeRequest {
    pub design: Design,
    #[serde(default)]
    pub options: ModelOptions,
}

/// Checks what the library does not: this service's caps on one request's work.
fn check(req: &SimulateRequest) -> Result<FlatSheet, FieldError> {
    let sheet = FlatSheet::new(&req.design).map_err(|e| FieldError::from(e).within("design"))?;
    req.options.validate().map_err(|e| e.within("options"))?;
    req.schedule.validate().map_err(|e| e.within("schedule"))?;
    let cycles = req.schedule.cycles();
    if cycles > u64::from(MAX_CYCLES) {
        return Err(FieldError::new(
            "schedule.segments",
            format!("a request may run at most {MAX_CYCLES} cycles (this one runs {cycles})"),
        ));
    }
    let steps = req.schedule.steps(&req.options);
    let cap = if req.steps { MAX_RECORDED_STEPS.min(MAX_STEPS) } else { MAX_STEPS };
    if steps > cap {
        let what = if req.steps { "with steps, a request" } else { "a request" };
        return Err(FieldError::new(
            "schedule.segments",
            format!("{what} may take at most {cap} steps of step_deg (this one takes {steps})"),
        ));
    }
    if req.points && !req.steps {
        return Err(FieldError::new("points", "needs steps: true"));
    }
    Ok(sheet)
}

/// 413 for an answer over the server's cap: a slow reader must not hold it in memory. The
/// fields that make it large are named, and the CLI, which writes it as it goes, suggested.
fn too_large_answer(bytes: usize, max: usize, points: bool) -> ApiError {
    let (field, fewer) = if points { ("points", "without `points`") } else { ("steps", "without `steps`") };
    let mb = |b: usize| b.div_ceil(1 << 20);
    let message = format!(
        "{field}: the answer would be {} MiB, more than this server's {} MiB (--max-response-mb): ask {fewer} or for fewer cycles, or run `origami-crawl simulate --steps --points` on the command line, which has no such cap",
        mb(bytes),
        mb(max)
    );
    ApiError::too_large(message).at(field)
}

#[utoipa::path(
    post,
    path = "/v1/simulate",
    operation_id = "simulate",
    tag = "model",
    description = "Runs an actuation schedule on a design and answers the `simulate` document: per-cycle COM, heading, \
step, turn, tangent change, anchors and contacts; with `steps` every β step, with `points` also each step's nine world points and the flat sheet's `panels` (polygons of point names). \
Limits: a body of at most 2 MiB (413); at most 10,000 cycles and 1,000,000 β steps per request, at most 100,000 steps with \
`steps` (422); an answer of at most the server's --max-response-mb (default 16 MiB; 413, `field` naming `steps` or `points`). Computed on the server's bounded pool: 429 with Retry-After when every slot stays busy.",
    request_body(content = SimulateRequest, example = json!({
        "design": {"b": 90, "h": 135, "theta1": 140, "theta2": 100, "theta3": 60, "theta_v": 60, "x_v": 27, "y_v": 36},
        "schedule": {"segments": [{"beta_min": 157, "beta_max": 163, "cycles": 10}]}
    })),
    responses(
        (status = 200, description = "The simulate document", body = SimulationOut),
        (status = 400, description = "The body is not JSON", body = ErrorBody),
        (status = 413, description = "The body is larger than 2 MiB, or the answer larger than --max-response-mb", body = ErrorBody),
        (status = 422, description = "Invalid input; `field` names it", body = ErrorBody),
        (status = 429, description = "Every compute slot is busy", body = ErrorBody, headers(("Retry-After" = u64, description = "Seconds to wait"))),
    )
)]
pub async fn simulate(State(app): State<AppState>, Body(req): Body<SimulateRequest>) -> Result<Response, ApiError> {
    let sheet = check(&req)?;
    let points = req.points;
    let bytes = app
        .compute
        .run(move || {
            let run = run_schedule(&sheet, &req.options, &req.schedule, req.steps).map_err(|e| e.within("schedule"))?;
            Ok::<_, FieldError>(serde_json::to_vec(&SimulationOut::new(
                &req.design,
                &req.options,
                &run,
                req.steps,
                req.points,
            )))
        })
        .await??;
    let max = app.limits.max_response_bytes;
    if let Ok(b) = &bytes
        && b.len() > max
    {
        return Err(too_large_answer(b.len(), max, points));
    }
    json_bytes(bytes)
}

#[utoipa::path(
    post,
    path = "/v1/analyze",
    operation_id = "analyze",
    tag = "model",
    description = "The paper's one-design analysis (180° → β_min fast, → 180° slow) and answers the `analyze` document: \
failures, modes, N_change, L, κ_T, class. Limits: a body of at most 2 MiB (413). Computed on the server's bounded pool: \
429 with Retry-After when every slot stays busy.",
    request_body(content = AnalyzeRequest, example = json!({
        "design": {"b": 90, "h": 130, "theta1": 110, "theta2": 70, "theta3": 70, "theta_v": 90, "x_v": 45, "y_v": 50}
    })),
    responses(
        (status = 200, description = "The analyze document", body = AnalysisOut),
        (status = 400, description = "The body is not JSON", body = ErrorBody),
        (status = 413, description = "The body is larger than 2 MiB", body = ErrorBody),
        (status = 422, description = "Invalid input; `field` names it", body = ErrorBody),
        (status = 429, description = "Every compute slot is busy", body = ErrorBody, headers(("Retry-After" = u64, description = "Seconds to wait"))),
    )
)]
pub async fn analyze(State(app): State<AppState>, Body(req): Body<AnalyzeRequest>) -> Result<Response, ApiError> {
    let sheet = FlatSheet::new(&req.design).map_err(|e| FieldError::from(e).within("design"))?;
    req.options.validate().map_err(|e| e.within("options"))?;
    let bytes = app
        .compute
        .run(move || {
            let analysis = analysis::analyze_sheet(&sheet, &req.options)?;
            Ok::<_, FieldError>(serde_json::to_vec(&AnalysisOut::new(&req.design, &req.options, &analysis)))
        })
        .await??;
    json_bytes(bytes)
}
