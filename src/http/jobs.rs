//! `/v1/jobs`: inverse-design jobs, over [`crate::jobs::queue::JobQueue`].

use super::error::{ApiError, ErrorBody};
use super::input::{Body, Query};
use super::{AppState, MAX_LIST, file, json};
use crate::inverse::Job;
use crate::inverse::track::Tracked;
use crate::io::artifacts::Answer;
use crate::jobs::queue::{JobOut, Submitted};
use crate::jobs::track::TrackRequest;
use crate::store::JobStatus;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use std::sync::Arc;
use std::time::Duration;

/// Longest `?wait`, seconds.
pub const MAX_WAIT_S: u64 = 60;

/// One page of jobs, newest first.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct JobList {
    /// Summaries: without `job` and `result`.
    pub jobs: Vec<JobOut>,
    /// Pass as `cursor` for the next page; null on the last.
    pub next_cursor: Option<String>,
}

fn answer(status: StatusCode, job: &JobOut) -> Response {
    let mut response = json(status, job);
    if let Ok(location) = format!("/v1/jobs/{}", job.id).parse() {
        response.headers_mut().insert(header::LOCATION, location);
    }
    response
}

#[utoipa::path(
    post,
    path = "/v1/jobs",
    operation_id = "submit_job",
    tag = "jobs",
    description = "Submits an inverse-design job (the `optimise` job document: only `target` and `tolerance_mm` are required). \
A job whose answer is in the result cache is answered at once, 200 with `cached: true` (the job done before, or a new done job \
recorded for it); the same job already queued or running is answered with that job (202); else it is queued (202) and its \
Location is `/v1/jobs/{id}`. With `?wait=S` (at most 60 s) the answer waits for the job to finish: 200 with the result if it \
does in time, else 202 as it is then. Limits: a body of at most 2 MiB (413); a target of 2 to 1,000 points within 10 m of the \
origin, 1 mm to 10 m long; a budget of at most 600 s (or the server's --max-job-seconds, the time cap of a job that gives none) and 10,000,000 evaluations (422). \
When the queue is full (the server's --queue), 429 with Retry-After. Needs the server's token, when it has one (401).",
    request_body(content = Job, example = json!({"target": {"points": [[0, 0], [100, 0]]}, "tolerance_mm": 5, "budget": {"evaluations": 300}})),
    params(("wait" = Option<u64>, Query, description = "Seconds to wait for the job to finish, 0 to 60", minimum = 0, maximum = 60)),
    security((), ("bearer" = [])),
    responses(
        (status = 200, description = "Done: answered from the cache, or finished within `wait`", body = JobOut, links(
            ("GetJob" = (operation_id = "get_job", parameters(("id" = "$response.body#/id")))),
            ("CancelJob" = (operation_id = "cancel_job", parameters(("id" = "$response.body#/id")))),
            ("JobPathSvg" = (operation_id = "job_path_svg", parameters(("id" = "$response.body#/id")))),
            ("JobPatternSvg" = (operation_id = "job_pattern_svg", parameters(("id" = "$response.body#/id")))),
            ("JobDesignFold" = (operation_id = "job_design_fold", parameters(("id" = "$response.body#/id")))),
        )),
        (status = 202, description = "Queued or running", body = JobOut, headers(("Location" = String, description = "The job's URL")), links(
            ("GetJob" = (operation_id = "get_job", parameters(("id" = "$response.body#/id")))),
            ("CancelJob" = (operation_id = "cancel_job", parameters(("id" = "$response.body#/id")))),
            ("JobPathSvg" = (operation_id = "job_path_svg", parameters(("id" = "$response.body#/id")))),
            ("JobPatternSvg" = (operation_id = "job_pattern_svg", parameters(("id" = "$response.body#/id")))),
            ("JobDesignFold" = (operation_id = "job_design_fold", parameters(("id" = "$response.body#/id")))),
        )),
        (status = 400, description = "The body is not JSON, or the query cannot be read", body = ErrorBody),
        (status = 401, description = "The server has a token and the request did not carry it", body = ErrorBody),
        (status = 413, description = "The body is larger than 2 MiB", body = ErrorBody),
        (status = 422, description = "Invalid job or parameter; `field` names it", body = ErrorBody),
        (status = 429, description = "The queue is full, or the server is stopping", body = ErrorBody, headers(("Retry-After" = u64, description = "Seconds to wait"))),
    )
)]
pub async fn submit(State(app): State<AppState>, mut query: Query, Body(job): Body<Job>) -> Result<Response, ApiError> {
    let wait = query.whole("wait", 0, MAX_WAIT_S)?.unwrap_or(0);
    query.finish()?;
    let submitted = app.jobs.submit(job).await?;
    let out = match submitted {
        Submitted::Cached(out) => return Ok(answer(StatusCode::OK, &out)),
        Submitted::Queued(out) | Submitted::Existing(out) => out,
    };
    if wait == 0 {
        return Ok(answer(StatusCode::ACCEPTED, &out));
    }
    let now = app.jobs.wait(&out.id, Duration::from_secs(wait)).await?.unwrap_or_else(|| Arc::new(out));
    let status = if now.status == JobStatus::Done { StatusCode::OK } else { StatusCode::ACCEPTED };
    Ok(answer(status, &now))
}

#[utoipa::path(
    get,
    path = "/v1/jobs",
    operation_id = "list_jobs",
    tag = "jobs",
    description = "Lists jobs, newest first, a page at a time (summaries without `job` and `result`). Limits: `limit` 1 to 1,000.",
    params(
        ("status" = Option<JobStatus>, Query, description = "Only jobs of this status"),
        ("limit" = Option<u32>, Query, description = "Jobs per page, 1 to 1,000 (default 100)", minimum = 1, maximum = 1000),
        ("cursor" = Option<String>, Query, description = "The previous page's `next_cursor`"),
    ),
    responses(
        (status = 200, description = "One page", body = JobList, links(
            ("GetJob" = (operation_id = "get_job", parameters(("id" = "$response.body#/jobs/0/id")))),
            ("JobPathSvg" = (operation_id = "job_path_svg", parameters(("id" = "$response.body#/jobs/0/id")))),
            ("JobPatternSvg" = (operation_id = "job_pattern_svg", parameters(("id" = "$response.body#/jobs/0/id")))),
            ("JobDesignFold" = (operation_id = "job_design_fold", parameters(("id" = "$response.body#/jobs/0/id")))),
        )),
        (status = 400, description = "The query cannot be read", body = ErrorBody),
        (status = 422, description = "Invalid parameter; `field` names it", body = ErrorBody),
    )
)]
pub async fn list(State(app): State<AppState>, mut query: Query) -> Result<Response, ApiError> {
    let status = match query.text("status")? {
        None => None,
        Some(s) => Some(JobStatus::from_name(&s).ok_or_else(|| {
            crate::error::FieldError::new(
                "status",
                format!("must be queued, running, done, failed or cancelled (got {})", crate::error::quote(&s)),
            )
        })?),
    };
    let limit = query.whole("limit", 1, MAX_LIST)?.unwrap_or(100) as u32;
    let cursor = query.text("cursor")?;
    query.finish()?;
    let (jobs, next_cursor) = app.jobs.list(status, limit, cursor.as_deref()).await?;
    Ok(json(StatusCode::OK, &JobList { jobs, next_cursor }))
}

async fn find(app: &AppState, id: &str) -> Result<Arc<JobOut>, ApiError> {
    app.jobs.get(id).await?.ok_or_else(|| ApiError::not_found(format!("no job {}", crate::error::quote(id))))
}

#[utoipa::path(
    get,
    path = "/v1/jobs/{id}",
    operation_id = "get_job",
    tag = "jobs",
    description = "A job: its status (queued, running, done, failed, cancelled), progress (evaluations, best error so far, \
seconds), the job, and its result once done.",
    params(("id" = String, Path, description = "The job's id")),
    responses(
        (status = 200, description = "The job", body = JobOut),
        (status = 404, description = "No such job", body = ErrorBody),
    )
)]
pub async fn get(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    Ok(json(StatusCode::OK, &*find(&app, &id).await?))
}

#[utoipa::path(
    delete,
    path = "/v1/jobs/{id}",
    operation_id = "cancel_job",
    tag = "jobs",
    description = "Cancels a job: a queued one at once, a running one within a fraction of a second (its best answer so far, \
if any, is kept as its result but not cached). Answers the job as it is then: 200 once cancelled, 202 if it is still \
stopping after a few seconds. Cancelling a cancelled job again is no error; a done or failed job cannot be cancelled (409). \
Needs the server's token, when it has one (401).",
    params(("id" = String, Path, description = "The job's id")),
    security((), ("bearer" = [])),
    responses(
        (status = 200, description = "Cancelled", body = JobOut),
        (status = 202, description = "Still stopping", body = JobOut),
        (status = 401, description = "The server has a token and the request did not carry it", body = ErrorBody),
        (status = 404, description = "No such job", body = ErrorBody),
        (status = 409, description = "The job is already done or failed", body = ErrorBody),
    )
)]
pub async fn cancel(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let out = app.jobs.cancel(&id).await?;
    let status = if out.status == JobStatus::Cancelled { StatusCode::OK } else { StatusCode::ACCEPTED };
    Ok(json(status, &*out))
}

/// The job's result, read as the files are drawn from it; 409 while there is none.
/// The job, answer and (a closed-loop run's) paths that `id`'s files draw: a closed-loop run
/// draws its parent's sheet.
async fn answer_of(app: &AppState, id: &str) -> Result<(Job, Answer, Option<Tracked>), ApiError> {
    let out = find(app, id).await?;
    if out.track.is_some()
        && let Some(parent) = &out.parent
    {
        let tracked = match &out.result {
            Some(doc) => Some(serde_json::from_value(doc.clone()).map_err(|e| ApiError::internal(e.to_string()))?),
            None => None,
        };
        let (job, answer, _) = Box::pin(answer_of(app, parent)).await?;
        return Ok((job, answer, tracked));
    }
    let Some(result) = &out.result else {
        return Err(ApiError::conflict(format!(
            "job {} is {} and has no result",
            crate::error::quote(id),
            out.status.name()
        )));
    };
    let answer = Answer::of(result).map_err(ApiError::internal)?;
    let job: Job =
        out.job.as_ref().and_then(|j| serde_json::from_value(j.clone()).ok()).ok_or_else(|| {
            ApiError::internal(format!("job {}: the stored job cannot be read", crate::error::quote(id)))
        })?;
    Ok((job, answer, None))
}

#[utoipa::path(
    get,
    path = "/v1/jobs/{id}/path.svg",
    operation_id = "job_path_svg",
    tag = "jobs",
    description = "The target and the result's predicted path, as SVG (mm).",
    params(("id" = String, Path, description = "The job's id")),
    responses(
        (status = 200, description = "The picture", body = String, content_type = "image/svg+xml"),
        (status = 404, description = "No such job", body = ErrorBody),
        (status = 409, description = "The job has no result (yet)", body = ErrorBody),
    )
)]
pub async fn path_svg(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let svg = match answer_of(&app, &id).await? {
        (job, answer, Some(tracked)) => answer.track_svg(&job, &tracked),
        (job, answer, None) => answer.path_svg(&job),
    };
    Ok(file("image/svg+xml", svg).into_response())
}

#[utoipa::path(
    get,
    path = "/v1/jobs/{id}/pattern.svg",
    operation_id = "job_pattern_svg",
    tag = "jobs",
    description = "The result's crease pattern to cut, as SVG at true scale (mm), with the face that goes up, the pouch, the COM and the start heading marked.",
    params(("id" = String, Path, description = "The job's id")),
    responses(
        (status = 200, description = "The picture", body = String, content_type = "image/svg+xml"),
        (status = 404, description = "No such job", body = ErrorBody),
        (status = 409, description = "The job has no result (yet)", body = ErrorBody),
    )
)]
pub async fn pattern_svg(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let (job, answer, _) = answer_of(&app, &id).await?;
    Ok(file("image/svg+xml", answer.pattern_svg(&job)).into_response())
}

#[utoipa::path(
    get,
    path = "/v1/jobs/{id}/design.fold",
    operation_id = "job_design_fold",
    tag = "jobs",
    description = "The result's crease pattern as a FOLD 1.2 file, folded as at the schedule's lowest β.",
    params(("id" = String, Path, description = "The job's id")),
    responses(
        (status = 200, description = "The FOLD file", body = crate::io::fold::Fold, content_type = "application/json"),
        (status = 404, description = "No such job", body = ErrorBody),
        (status = 409, description = "The job has no result (yet)", body = ErrorBody),
    )
)]
pub async fn design_fold(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let (_, answer, _) = answer_of(&app, &id).await?;
    Ok(file("application/json", answer.fold_json()).into_response())
}

#[utoipa::path(
    post,
    path = "/v1/jobs/{id}/replan",
    operation_id = "replan_job",
    tag = "jobs",
    description = "Closed loop: re-fits the model to a run of the job's sheet and plans the rest of its target, within the request. \
The body is what was run (`executed`, a schedule with its start, exactly as run) and seen (`observed`: poses `{cycles_done, com, heading_deg}` \
in increasing order of `cycles_done`, none beyond `executed`). The fit moves the table's μ90/μ0 and the pouch's β offset (with one observation \
after a cycle, whichever of the two fits it better alone); the plan starts at the last pose seen, under the fitted options and the job's scenarios about them, \
and keeps the plan in hand (`following`, by default the job's answer, never an earlier re-plan; `fitted.plan_in_hand` says which) when it still holds. The answer, a result of the \
same shape as the job's with `fitted`, is stored as a done child job (201, Location its URL; its path.svg, pattern.svg and design.fold are \
served as any job's), and `GET /v1/jobs/{id}` lists the re-plans in order. The id may be a re-plan's: its parent is re-planned. Limits: \
`seconds` at most 10 (default 2; 503 with Retry-After when nothing was found in time), at most 10,000 observations, an `executed` of at most \
2,000,000 β steps; an `executed` the sheet cannot run, observations out of order or beyond `executed`, a `following.from_cycle` beyond it, or a `following` that runs past the job's cycle cap, are 422 naming the field. 409 while \
the job has no answer. Needs the server's token, when it has one (401).",
    params(("id" = String, Path, description = "The job's id, or one of its re-plans'")),
    request_body(content = crate::jobs::queue::ReplanRequest, example = json!({"executed": {"start": {"com": [0, 0], "heading_deg": 0}, "segments": [{"beta_min": 150, "beta_max": 180, "cycles": 5}]}, "observed": [{"cycles_done": 5, "com": [80, 1], "heading_deg": 0.5}]})),
    security((), ("bearer" = [])),
    responses(
        (status = 201, description = "The re-plan, a done child job", body = JobOut, headers(("Location" = String, description = "The re-plan's URL")), links(
            ("GetJob" = (operation_id = "get_job", parameters(("id" = "$response.body#/id")))),
            ("JobPathSvg" = (operation_id = "job_path_svg", parameters(("id" = "$response.body#/id")))),
        )),
        (status = 400, description = "The body is not JSON", body = ErrorBody),
        (status = 401, description = "The server has a token and the request did not carry it", body = ErrorBody),
        (status = 404, description = "No such job", body = ErrorBody),
        (status = 409, description = "The job has no answer to re-plan (yet)", body = ErrorBody),
        (status = 413, description = "The body is larger than 2 MiB", body = ErrorBody),
        (status = 422, description = "Invalid run; `field` names it", body = ErrorBody),
        (status = 429, description = "As many re-plans are running as the server has workers", body = ErrorBody, headers(("Retry-After" = u64, description = "Seconds to wait"))),
        (status = 503, description = "Nothing was found within `seconds`", body = ErrorBody, headers(("Retry-After" = u64, description = "Seconds to wait"))),
    )
)]
pub async fn replan(
    State(app): State<AppState>,
    Path(id): Path<String>,
    Body(request): Body<crate::jobs::queue::ReplanRequest>,
) -> Result<Response, ApiError> {
    let out = app.jobs.replan(&id, request).await?;
    Ok(answer(StatusCode::CREATED, &out))
}

#[utoipa::path(
    post,
    path = "/v1/jobs/{id}/track",
    operation_id = "track_job",
    tag = "jobs",
    description = "A simulated closed-loop run of the job's answer, queued as a job of its own (202, Location its URL): the world is the \
model under the job's options with μ90/μ0 multiplied by `friction_ratio` (μ at 0° kept) and `beta_offset_deg` added to the pouch's error; \
the controller sees the world's cycle-end pose every `every` cycles (with Gaussian noise of `noise_mm`, from `seed`), re-plans as \
`POST /v1/jobs/{id}/replan` does and runs the first `every` cycles of each new plan, to the target's end. Beside it the open loop, the \
answer run in the same world. `GET /v1/jobs/{run id}` shows its progress (`evaluations` the re-plans so far, `cycles_done` the world's \
cycles) and, once done, both paths with their errors; its path.svg draws them; `DELETE` cancels it. The same request while one runs is that \
run. The id may be a child's: its parent's answer runs. Limits: `friction_ratio` 0.5 to 2, `beta_offset_deg` −3 to 3, `replan_seconds` at \
most 10 (default 2); the re-plans share the server's job time, past which the plan in hand runs on without re-plans \
(`replans_out_of_time`). 409 while the job has no answer. Needs the server's token, when it has one (401).",
    params(("id" = String, Path, description = "The job's id, or one of its children's")),
    request_body(content = TrackRequest, example = json!({"friction_ratio": 0.9, "beta_offset_deg": 0.5, "every": 5})),
    security((), ("bearer" = [])),
    responses(
        (status = 202, description = "Queued or running", body = JobOut, headers(("Location" = String, description = "The run's URL")), links(
            ("GetJob" = (operation_id = "get_job", parameters(("id" = "$response.body#/id")))),
            ("CancelJob" = (operation_id = "cancel_job", parameters(("id" = "$response.body#/id")))),
        )),
        (status = 400, description = "The body is not JSON", body = ErrorBody),
        (status = 401, description = "The server has a token and the request did not carry it", body = ErrorBody),
        (status = 404, description = "No such job", body = ErrorBody),
        (status = 409, description = "The job has no answer to run (yet)", body = ErrorBody),
        (status = 413, description = "The body is larger than 2 MiB", body = ErrorBody),
        (status = 422, description = "Invalid request; `field` names it", body = ErrorBody),
        (status = 429, description = "The queue is full, or the server is stopping", body = ErrorBody, headers(("Retry-After" = u64, description = "Seconds to wait"))),
    )
)]
pub async fn track(
    State(app): State<AppState>,
    Path(id): Path<String>,
    Body(request): Body<TrackRequest>,
) -> Result<Response, ApiError> {
    let submitted = app.jobs.track(&id, request).await?;
    Ok(answer(StatusCode::ACCEPTED, submitted.job()))
}
