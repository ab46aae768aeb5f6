//! `/v1/designs/{id}`: one stored design of a sweep, its crease pattern, FOLD file and
//! deflation path.

use super::error::{ApiError, ErrorBody};
use super::{AppState, file, json};
use crate::error::quote;
use crate::io::fold::fold_file;
use crate::io::svg::{pattern_svg, trajectory_svg};
use crate::model::analysis;
use crate::model::crawl::beta_deg;
use crate::model::options::ModelOptions;
use crate::model::sheet::FlatSheet;
use crate::store::StoredDesign;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

async fn find(app: &AppState, id: &str) -> Result<StoredDesign, ApiError> {
    let missing = || ApiError::not_found(format!("no design {}", quote(id)));
    let n: i64 = id.parse().map_err(|_| missing())?;
    app.store.design(n).await?.ok_or_else(missing)
}

/// The design's sheet; an invalid design (the grid holds them) has none to draw.
fn sheet_of(d: &StoredDesign) -> Result<FlatSheet, ApiError> {
    FlatSheet::new(&d.record.design)
        .map_err(|e| ApiError::not_found(format!("design {} is invalid ({e}): it has no crease pattern", d.id)))
}

/// The options the design's sweep analysed it with.
async fn options_of(app: &AppState, d: &StoredDesign) -> Result<ModelOptions, ApiError> {
    let info = app
        .store
        .sweep(d.sweep_id)
        .await?
        .ok_or_else(|| ApiError::internal(format!("design {}: its sweep {} is missing", d.id, d.sweep_id)))?;
    serde_json::from_str(&info.options).map_err(|e| ApiError::internal(format!("sweep {} options: {e}", d.sweep_id)))
}

#[utoipa::path(
    get,
    path = "/v1/designs/{id}",
    operation_id = "get_design",
    tag = "sweeps",
    description = "A stored design by its id (as listed by `/v1/sweeps/{id}/designs`): the design and its analysis.",
    params(("id" = i64, Path, description = "The design's id")),
    responses(
        (status = 200, description = "The design", body = StoredDesign),
        (status = 404, description = "No such design", body = ErrorBody),
    )
)]
pub async fn get(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    Ok(json(StatusCode::OK, &find(&app, &id).await?))
}

#[utoipa::path(
    get,
    path = "/v1/designs/{id}/pattern.svg",
    operation_id = "design_pattern_svg",
    tag = "sweeps",
    description = "The design's crease pattern to cut, as SVG (mm). 404 for an invalid design.",
    params(("id" = i64, Path, description = "The design's id")),
    responses(
        (status = 200, description = "The picture", body = String, content_type = "image/svg+xml"),
        (status = 404, description = "No such design, or an invalid one", body = ErrorBody),
    )
)]
pub async fn pattern(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let d = find(&app, &id).await?;
    Ok(file("image/svg+xml", pattern_svg(&sheet_of(&d)?, &crate::model::options::ModelOptions::default(), None))
        .into_response())
}

#[utoipa::path(
    get,
    path = "/v1/designs/{id}/design.fold",
    operation_id = "design_fold",
    tag = "sweeps",
    description = "The design's crease pattern as a FOLD 1.2 file, folded as at the analysis's lowest β. 404 for an invalid design.",
    params(("id" = i64, Path, description = "The design's id")),
    responses(
        (status = 200, description = "The FOLD file", body = crate::io::fold::Fold, content_type = "application/json"),
        (status = 404, description = "No such design, or an invalid one", body = ErrorBody),
    )
)]
pub async fn fold(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let d = find(&app, &id).await?;
    let sheet = sheet_of(&d)?;
    let options = options_of(&app, &d).await?;
    let fold = fold_file(&sheet, options.analysis.beta_min_deg);
    Ok(file("application/json", serde_json::to_string_pretty(&fold).unwrap_or_default()).into_response())
}

#[utoipa::path(
    get,
    path = "/v1/designs/{id}/trajectory.svg",
    operation_id = "design_trajectory_svg",
    tag = "sweeps",
    description = "The design's deflation path (its COM while β unfolds slowly back to 180°), modes coloured: straight black, \
left green, right orange. The analysis is run again with its sweep's options, on the server's compute pool (429 when busy). \
404 for an invalid design.",
    params(("id" = i64, Path, description = "The design's id")),
    responses(
        (status = 200, description = "The picture", body = String, content_type = "image/svg+xml"),
        (status = 404, description = "No such design, or an invalid one", body = ErrorBody),
        (status = 429, description = "Every compute slot is busy", body = ErrorBody, headers(("Retry-After" = u64, description = "Seconds to wait"))),
    )
)]
pub async fn trajectory(State(app): State<AppState>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let d = find(&app, &id).await?;
    let sheet = sheet_of(&d)?;
    let options = options_of(&app, &d).await?;
    let svg = app
        .compute
        .run(move || {
            let a = analysis::analyze_sheet(&sheet, &options)?;
            // As the analysis measures it: from the last fast step, along the slow ones short of
            // flat. A design that failed while folding has no deflation path to draw.
            let path: Vec<_> = match a.inflation_steps.checked_sub(1).and_then(|k| a.steps.get(k)) {
                Some(start) => std::iter::once(start)
                    .chain(a.steps.iter().skip(a.inflation_steps).filter(|s| s.beta < std::f64::consts::PI))
                    .map(|s| (beta_deg(s.beta), s.com))
                    .collect(),
                None => Vec::new(),
            };
            let r = &a.report;
            let class = r.class.map_or("no class", |c| c.name());
            let caption = match r.failure {
                Some(f) => match r.failure_beta {
                    Some(beta) => format!("design {}: {} at β = {beta:.1}°", d.id, f.name()),
                    None => format!("design {}: {}", d.id, f.name()),
                },
                None => format!("design {}: {class}, L = {:.1} mm", d.id, r.l_mm),
            };
            Ok::<_, crate::error::FieldError>(trajectory_svg(&path, &r.modes, &caption))
        })
        .await??;
    Ok(file("image/svg+xml", svg).into_response())
}
