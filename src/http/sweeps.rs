//! `/v1/sweeps`: sweeps of the design space, over [`crate::jobs::sweep::SweepRunner`] and the
//! store's keyset-paginated queries.

use super::error::{ApiError, ErrorBody};
use super::input::{Body, Query};
use super::{AppState, MAX_LIST, json};
use crate::error::{FieldError, quote};
use crate::inverse::atlas::AtlasSpec;
use crate::model::analysis::{Class, ModeKind};
use crate::model::options::ModelOptions;
use crate::store::{DesignQuery, Order, Page, SweepInfo};
use crate::sweep::{Counts, Grid, Plan, Shard};
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::Response;
use serde::{Deserialize, Serialize};

/// A sweep to start.
#[derive(Clone, Debug, Default, Deserialize, Serialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepRequest {
    /// The values of each design field, every combination a design (default: the paper's
    /// grid, 2,211,840 designs).
    #[serde(default)]
    pub grid: Option<Grid>,
    #[serde(default)]
    pub options: ModelOptions,
}

/// A sweep as the service shows it.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct SweepOut {
    pub id: i64,
    /// running (in this server, or in another process that stored a chunk of it in the last
    /// 30 s), done, or stopped (unfinished, not running: it resumes when the server starts
    /// again).
    pub status: String,
    /// Designs in the sweep (its shard of the grid).
    pub designs: u64,
    /// Designs analysed and stored so far.
    pub stored: u64,
    /// The counts of the designs stored so far (all of them once done).
    pub counts: Counts,
    #[schema(value_type = Grid)]
    pub grid: serde_json::Value,
    #[schema(value_type = ModelOptions)]
    pub options: serde_json::Value,
    pub model_version: String,
    /// I/N: the slice of the grid's chunks.
    pub shard: String,
    pub started_at: String,
    pub finished_at: Option<String>,
    /// Why it stopped early in this run of the server, if it did.
    pub error: Option<String>,
    /// Its design atlas (what each design does robustly, which capability queries filter on
    /// and searches start from), if one is stored or being built.
    pub atlas: Option<AtlasOut>,
}

/// A sweep's atlas as the service shows it.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct AtlasOut {
    /// building (in this server), done, or stopped (it resumes when the server starts again).
    pub status: String,
    /// Designs with an entry so far.
    pub entries: u64,
    /// While building: the sweep's designs looked at so far.
    pub looked_at: Option<u64>,
}

#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct SweepList {
    pub sweeps: Vec<SweepOut>,
}

async fn sweep_out(app: &AppState, info: SweepInfo) -> Result<SweepOut, ApiError> {
    let live = app.sweeps.current().filter(|(id, _)| *id == info.id && info.status != "done").map(|(_, p)| p);
    let building = app.sweeps.atlas_progress().filter(|(id, _, _)| *id == info.id).map(|(_, done, _)| done);
    let atlas = app.store.atlas_of(info.id, &AtlasSpec::default()).await?.map(|a| AtlasOut {
        status: match (building, a.status.as_str()) {
            (Some(_), _) => "building",
            (None, "done") => "done",
            _ => "stopped",
        }
        .to_string(),
        entries: a.entries,
        looked_at: building,
    });
    let (status, stored, counts) = match (&live, info.status.as_str(), info.counts) {
        (Some(p), _, _) => ("running", p.stored, p.counts),
        (None, "done", Some(c)) => ("done", info.designs, c),
        _ => {
            let c = match info.counts {
                Some(c) => c,
                None => app.store.recount(info.id).await?,
            };
            (if info.beating { "running" } else { "stopped" }, c.designs, c)
        }
    };
    Ok(SweepOut {
        id: info.id,
        status: status.to_string(),
        designs: info.designs,
        stored,
        counts,
        grid: serde_json::from_str(&info.grid).unwrap_or_default(),
        options: serde_json::from_str(&info.options).unwrap_or_default(),
        model_version: info.model_version,
        shard: info.shard.to_string(),
        started_at: info.started_at,
        finished_at: info.finished_at,
        error: app.sweeps.error(info.id),
        atlas,
    })
}

#[utoipa::path(
    post,
    path = "/v1/sweeps",
    operation_id = "start_sweep",
    tag = "sweeps",
    description = "Starts a sweep of a grid in the background (202), on its own threads; one runs at a time (409 while one \
runs). The same grid and options as a stored sweep resume that sweep, or answer it if done (200). Without a grid, the paper's \
2,211,840 designs (about 2.5 minutes on 2 cores). Limits: a body of at most 2 MiB (413); a grid of at most the server's \
--max-sweep-designs (default the paper's grid, 2,211,840 designs) and 100,000 values per field (422). Needs the server's token, when it \
has one (401).",
    request_body(content = SweepRequest, example = json!({
        "grid": {"b": [90], "h": [90, 135], "theta1": [60, 140], "theta2": [40, 80], "theta3": [60], "theta_v": [10, 90, 170], "x_v": [27], "y_v": [36, 54]}
    })),
    security((), ("bearer" = [])),
    responses(
        (status = 200, description = "That sweep is already done", body = SweepOut, links(
            ("GetSweep" = (operation_id = "get_sweep", parameters(("id" = "$response.body#/id")))),
            ("ListSweepDesigns" = (operation_id = "list_sweep_designs", parameters(("id" = "$response.body#/id")))),
        )),
        (status = 202, description = "Started (or resumed)", body = SweepOut, headers(("Location" = String, description = "The sweep's URL")), links(
            ("GetSweep" = (operation_id = "get_sweep", parameters(("id" = "$response.body#/id")))),
            ("ListSweepDesigns" = (operation_id = "list_sweep_designs", parameters(("id" = "$response.body#/id")))),
        )),
        (status = 400, description = "The body is not JSON", body = ErrorBody),
        (status = 401, description = "The server has a token and the request did not carry it", body = ErrorBody),
        (status = 409, description = "A sweep is running", body = ErrorBody),
        (status = 413, description = "The body is larger than 2 MiB", body = ErrorBody),
        (status = 422, description = "Invalid grid or options; `field` names it", body = ErrorBody),
        (status = 429, description = "The server is stopping", body = ErrorBody, headers(("Retry-After" = u64, description = "Seconds to wait"))),
    )
)]
pub async fn start(State(app): State<AppState>, Body(req): Body<SweepRequest>) -> Result<Response, ApiError> {
    let grid = req.grid.unwrap_or_else(Grid::paper);
    grid.within(app.limits.max_sweep_designs)?;
    grid.validate().map_err(|e| e.within("grid"))?;
    req.options.validate().map_err(|e| e.within("options"))?;
    let (info, started) = app.sweeps.start(Plan::new(grid, Shard::WHOLE), req.options).await?;
    let out = sweep_out(&app, info).await?;
    let mut response = json(if started { StatusCode::ACCEPTED } else { StatusCode::OK }, &out);
    if let Ok(location) = format!("/v1/sweeps/{}", out.id).parse() {
        response.headers_mut().insert(header::LOCATION, location);
    }
    Ok(response)
}

#[utoipa::path(
    get,
    path = "/v1/sweeps",
    operation_id = "list_sweeps",
    tag = "sweeps",
    description = "Every stored sweep, oldest first, with its progress and counts.",
    responses((status = 200, description = "The sweeps", body = SweepList))
)]
pub async fn list(State(app): State<AppState>) -> Result<Response, ApiError> {
    let mut sweeps = Vec::new();
    for info in app.store.sweeps().await? {
        sweeps.push(sweep_out(&app, info).await?);
    }
    Ok(json(StatusCode::OK, &SweepList { sweeps }))
}

/// A sweep id from the path: anything but a stored sweep's id is 404.
async fn find(app: &AppState, id: &str) -> Result<SweepInfo, ApiError> {
    let missing = || ApiError::not_found(format!("no sweep {}", quote(id)));
    let n: i64 = match id {
        "latest" => app.store.latest_sweep().await?.ok_or_else(|| ApiError::not_found("no sweep is stored yet"))?,
        _ => id.parse().map_err(|_| missing())?,
    };
    app.store.sweep(n).await?.ok_or_else(missing)
}

#[utoipa::path(
    get,
    path = "/v1/sweeps/{id}",
    operation_id = "get_sweep",
    tag = "sweeps",
    description = "A sweep: status, designs stored of how many, and the counts so far.",
    params(("id" = String, Path, description = "The sweep's id, or `latest` for the most recent sweep", pattern = "^([0-9]{1,18}|latest)$")),
    responses(
        (status = 200, description = "The sweep", body = SweepOut),
        (status = 404, description = "No such sweep", body = ErrorBody),
    )
)]
pub async fn get(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let info = find(&app, &id).await?;
    Ok(json(StatusCode::OK, &sweep_out(&app, info).await?))
}

/// A deleted sweep.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct SweepDeleted {
    pub id: i64,
    /// Designs it held, now deleted with it (and its atlases).
    pub designs: u64,
}

#[utoipa::path(
    delete,
    path = "/v1/sweeps/{id}",
    operation_id = "delete_sweep",
    tag = "sweeps",
    description = "Deletes a sweep with its designs and atlases. A sweep running in this server is stopped first (a queued \
one never starts), so another sweep can start and it does not resume after a restart. The deletion is one transaction, about \
7 s a million designs. A sweep another process is running (it stored a chunk in the last 30 s) is 409. The id may later be \
given to a new sweep. Needs the server's token, when it has one (401).",
    params(("id" = String, Path, description = "The sweep's id as the sweep gives it (not `latest`, no leading zero)", pattern = "^[1-9][0-9]{0,17}$")),
    security((), ("bearer" = [])),
    responses(
        (status = 200, description = "Deleted", body = SweepDeleted),
        (status = 401, description = "The server has a token and the request did not carry it", body = ErrorBody),
        (status = 404, description = "No such sweep", body = ErrorBody),
        (status = 409, description = "Another process is running it", body = ErrorBody),
    )
)]
pub async fn delete(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    // By its id as the sweep gives it, only: `latest` or `06` would delete a sweep under a name a
    // client (or Schemathesis) cannot match to the one it was given.
    if id.starts_with('0') || id == "latest" {
        return Err(ApiError::not_found(format!("no sweep {}; a sweep is deleted by its id as given", quote(&id))));
    }
    let info = find(&app, &id).await?;
    let designs = app.sweeps.delete(info.id).await?;
    Ok(json(StatusCode::OK, &SweepDeleted { id: info.id, designs }))
}

#[utoipa::path(
    get,
    path = "/v1/sweeps/{id}/designs",
    operation_id = "list_sweep_designs",
    tag = "sweeps",
    description = "A sweep's stored designs that pass every filter, a page at a time by keyset cursor. Ordering by a metric \
keeps only designs that have it (the valid ones); ties go by grid index. Limits: `limit` 1 to 1,000.",
    params(
        ("id" = String, Path, description = "The sweep's id, or `latest` for the most recent sweep", pattern = "^([0-9]{1,18}|latest)$"),
        ("class" = Option<Class>, Query, description = "Only designs of this class"),
        ("classified" = Option<bool>, Query, description = "Only designs with a class (valid crawlers whose modes were classified)"),
        ("distinct" = Option<bool>, Query, description = "One design of each mirror pair (the same motion mirrored; each row's `mirror_id` names its pair): the first in grid order"),
        ("mode" = Option<Vec<ModeKind>>, Query, description = "Only designs with a mode of this kind; repeat to require several", style = Form, explode),
        ("min_L" = Option<f64>, Query, description = "Only designs whose deflation path is at least this long, mm"),
        ("max_L" = Option<f64>, Query, description = "Only designs whose deflation path is at most this long, mm"),
        ("max_n_change" = Option<i32>, Query, description = "Only designs with at most this many contact-set changes", minimum = 0),
        ("n_change" = Option<i32>, Query, description = "Only designs with exactly this many contact-set changes (N_change)", minimum = 0),
        ("turns_left_within" = Option<f64>, Query, description = "Only designs that turn left at a radius of at most this, mm, in every scenario of a default job's uncertainty box (the sweep's atlas; 404 without one)", minimum = 0),
        ("turns_right_within" = Option<f64>, Query, description = "Only designs that turn right at a radius of at most this, mm, robustly (the atlas)", minimum = 0),
        ("straight_step_at_least" = Option<f64>, Query, description = "Only designs that go straight with a step of at least this, mm per cycle, robustly (the atlas)", minimum = 0),
        ("order" = Option<String>, Query, description = "index (grid order, the default), L, L_min, L_T, alpha, kappa_T (by |κ_T|: with desc false, the straightest crawlers first) or robust_radius (the atlas's tightest robust turn, tightest first)", pattern = "^(index|L|L_min|L_T|alpha|kappa_T|robust_radius)$"),
        ("desc" = Option<bool>, Query, description = "Largest first"),
        ("limit" = Option<u32>, Query, description = "Designs per page, 1 to 1,000 (default 100)", minimum = 1, maximum = 1000),
        ("cursor" = Option<String>, Query, description = "The previous page's `next_cursor`"),
    ),
    responses(
        (status = 200, description = "One page", body = Page, links(
            ("GetDesign" = (operation_id = "get_design", parameters(("id" = "$response.body#/rows/0/id")))),
            ("DesignPatternSvg" = (operation_id = "design_pattern_svg", parameters(("id" = "$response.body#/rows/0/id")))),
            ("DesignFold" = (operation_id = "design_fold", parameters(("id" = "$response.body#/rows/0/id")))),
            ("DesignTrajectorySvg" = (operation_id = "design_trajectory_svg", parameters(("id" = "$response.body#/rows/0/id")))),
        )),
        (status = 400, description = "The query cannot be read", body = ErrorBody),
        (status = 404, description = "No such sweep, or an atlas filter or order on a sweep with no atlas", body = ErrorBody),
        (status = 422, description = "Invalid parameter; `field` names it", body = ErrorBody),
    )
)]
pub async fn designs(
    State(app): State<AppState>,
    Path(id): Path<String>,
    mut query: Query,
) -> Result<Response, ApiError> {
    let info = find(&app, &id).await?;
    let mut q = DesignQuery { sweep_id: Some(info.id), ..DesignQuery::default() };
    if let Some(c) = query.text("class")? {
        let names: Vec<&str> = Class::ALL.iter().map(|c| c.name()).collect();
        q.class = Some(Class::from_name(&c).ok_or_else(|| {
            FieldError::new("class", format!("must be one of {} (got {})", names.join(", "), quote(&c)))
        })?);
    }
    q.classified = query.flag("classified")?.unwrap_or(false);
    q.distinct = query.flag("distinct")?.unwrap_or(false);
    for m in query.all("mode") {
        let kind = ModeKind::from_name(&m)
            .ok_or_else(|| FieldError::new("mode", format!("must be straight, left or right (got {})", quote(&m))))?;
        if !q.modes.contains(&kind) {
            q.modes.push(kind);
        }
    }
    q.min_l_mm = query.number("min_L")?;
    q.max_l_mm = query.number("max_L")?;
    q.robust.left_radius_max_mm = query.number("turns_left_within")?;
    q.robust.right_radius_max_mm = query.number("turns_right_within")?;
    q.robust.straight_step_min_mm = query.number("straight_step_at_least")?;
    q.max_n_change = query.whole("max_n_change", 0, i32::MAX as u64)?.map(|n| n as u32);
    q.n_change = query.whole("n_change", 0, i32::MAX as u64)?.map(|n| n as u32);
    if let Some(o) = query.text("order")? {
        q.order = Order::from_name(&o).ok_or_else(|| {
            FieldError::new(
                "order",
                format!("must be index, L, L_min, L_T, alpha, kappa_T or robust_radius (got {})", quote(&o)),
            )
        })?;
    }
    q.descending = query.flag("desc")?.unwrap_or(false);
    q.limit = query.whole("limit", 1, MAX_LIST)?.unwrap_or(100) as u32;
    q.cursor = query.text("cursor")?;
    query.finish()?;
    Ok(json(StatusCode::OK, &app.store.query(&q).await?))
}
