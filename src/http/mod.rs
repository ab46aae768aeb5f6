//! The HTTP service (axum on tokio): thin handlers over the library, the same JSON documents as
//! the CLI, the same SQLite database. One file per endpoint group; [`error`] holds the one
//! error answer, [`input`] the strict readers of bodies and query strings. This file holds the
//! routes, the layers around them and the OpenAPI document; `server.rs` the server's
//! configuration and life ([`Server`]), `guard.rs` who may ask (the token, Host, Origin).
//!
//! CPU work never runs on the async runtime: inverse jobs on the job queue's workers
//! ([`crate::jobs::queue`]), simulate, analyze and trajectories on a bounded pool of blocking
//! threads ([`compute`]), sweeps on their own rayon pool ([`crate::jobs::sweep::SweepRunner`]).
//! The runtime itself only parses, looks up and answers, so health checks and lookups stay
//! fast while every worker is busy.

pub mod compute;
pub mod conn;
pub mod designs;
pub mod error;
mod guard;
pub mod input;
pub mod jobs;
pub mod meta;
pub mod metrics;
pub mod page;
pub mod schema;
mod server;
pub mod simulate;
pub mod sweeps;

pub use guard::token_problem;
pub use server::{Config, DEFAULT_MAX_RESPONSE_MB, ServeError, Server, TOKEN_ENV};

use crate::jobs::queue::JobQueue;
use crate::jobs::sweep::SweepRunner;
use crate::store::Store;
use axum::Router;
use axum::extract::Request;
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use error::ApiError;
// `guarded` here too, so that the document's rules (schema.rs) name the same guarded paths.
use guard::{Gate, Parameters, guarded};
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use tower_http::request_id::{MakeRequestId, PropagateRequestIdLayer, RequestId, SetRequestIdLayer};
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Longest page a listing returns.
pub const MAX_LIST: u64 = 1000;

/// The limits handlers check beyond the library's.
#[derive(Clone, Debug)]
pub struct Limits {
    pub max_sweep_designs: u64,
    pub max_response_bytes: usize,
}

/// What every handler shares.
#[derive(Clone)]
pub struct AppState {
    pub store: Store,
    pub jobs: JobQueue,
    pub sweeps: SweepRunner,
    pub compute: compute::Compute,
    pub metrics: metrics::Metrics,
    pub limits: Arc<Limits>,
    openapi: axum::body::Bytes,
}

/// A JSON answer.
pub(crate) fn json<T: Serialize + ?Sized>(status: StatusCode, value: &T) -> Response {
    match serde_json::to_vec(value) {
        Ok(bytes) => {
            (status, [(header::CONTENT_TYPE, HeaderValue::from_static("application/json"))], bytes).into_response()
        }
        Err(e) => ApiError::internal(format!("the answer cannot be written: {e}")).into_response(),
    }
}

/// An answer already serialised as JSON.
pub(crate) fn json_bytes(bytes: Result<Vec<u8>, serde_json::Error>) -> Result<Response, ApiError> {
    let bytes = bytes.map_err(|e| ApiError::internal(format!("the answer cannot be written: {e}")))?;
    Ok(([(header::CONTENT_TYPE, HeaderValue::from_static("application/json"))], bytes).into_response())
}

/// A file: a picture or a FOLD document.
pub(crate) fn file(content_type: &'static str, body: String) -> Response {
    ([(header::CONTENT_TYPE, HeaderValue::from_static(content_type))], body).into_response()
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "origami-crawl",
        description = "Forward model, sweep and inverse design of single-vertex origami crawlers, over HTTP. JSON in mm and \
degrees, the same documents as the command line. Errors are `{\"error\":{\"code\",\"message\",\"field\"}}`: 400 a body that is \
not JSON or a query string that cannot be read, 401 a missing token, 404 nothing there, 405 a method the path does not take, \
409 a conflict with the state (a sweep running, a job without a result), 413 a body over 2 MiB, 422 input that breaks a rule \
(`field` names it: a JSON path or a query parameter), 429 busy (Retry-After says when to come back); 403 a Host that is not \
this server's name (on loopback: a loopback name or one given with --allow-host) or an Origin of another site, 408 a body slower \
than --body-timeout, 411 a body sent chunked (without a Content-Length), 413 also an answer over --max-response-mb, 415 a body \
not declared JSON, 503 over --max-connections. On a \
loopback address the server needs no token; on any other it has one, and every request to /v1 and /metrics must carry it as \
`Authorization: Bearer <token>`; /, /healthz and /openapi.json stay open.",
        license(name = "MIT")
    ),
    components(schemas(error::ErrorBody)),
    modifiers(&BearerScheme),
    tags(
        (name = "model", description = "The forward model"),
        (name = "jobs", description = "Inverse design: target path → sheet and schedule"),
        (name = "sweeps", description = "Sweeps of the design space and their designs"),
        (name = "service", description = "Health, metrics, this document"),
    )
)]
struct ApiDoc;

struct BearerScheme;

impl utoipa::Modify for BearerScheme {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
        let components = openapi.components.get_or_insert_with(Default::default);
        let scheme = HttpBuilder::new()
            .scheme(HttpAuthScheme::Bearer)
            .description(Some(
                "The server's token (--token or $ORIGAMI_CRAWL_TOKEN); needed only when the server has one",
            ))
            .build();
        components.add_security_scheme("bearer", SecurityScheme::Http(scheme));
    }
}

fn api() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(simulate::simulate))
        .routes(routes!(simulate::analyze))
        .routes(routes!(jobs::submit, jobs::list))
        .routes(routes!(jobs::get, jobs::cancel))
        .routes(routes!(jobs::replan))
        .routes(routes!(jobs::track))
        .routes(routes!(jobs::path_svg))
        .routes(routes!(jobs::pattern_svg))
        .routes(routes!(jobs::design_fold))
        .routes(routes!(sweeps::start, sweeps::list))
        .routes(routes!(sweeps::get, sweeps::delete))
        .routes(routes!(sweeps::designs))
        .routes(routes!(designs::get))
        .routes(routes!(designs::pattern))
        .routes(routes!(designs::fold))
        .routes(routes!(designs::trajectory))
        .routes(routes!(meta::healthz))
        .routes(routes!(meta::metrics))
        .routes(routes!(meta::openapi))
}

/// The OpenAPI document of the service (also committed as `api/openapi.json`).
pub fn openapi() -> utoipa::openapi::OpenApi {
    routes().1
}

/// The routes and their document, every rule a schema can state written in.
fn routes() -> (axum::Router<AppState>, utoipa::openapi::OpenApi) {
    let (api, doc) = api().split_for_parts();
    (api, schema::tighten(doc))
}

/// [`openapi`] as the server serves it: pretty JSON, one newline at the end.
pub fn openapi_json() -> String {
    pretty_json(&openapi())
}

fn pretty_json(doc: &utoipa::openapi::OpenApi) -> String {
    let mut text = doc.to_pretty_json().unwrap_or_default();
    text.push('\n');
    text
}

/// Request ids: a random prefix per process, then a counter.
#[derive(Clone)]
struct RequestIds {
    prefix: u32,
    next: Arc<AtomicU64>,
}

impl MakeRequestId for RequestIds {
    fn make_request_id<B>(&mut self, _: &axum::http::Request<B>) -> Option<RequestId> {
        let n = self.next.fetch_add(1, Ordering::Relaxed);
        HeaderValue::from_str(&format!("{:08x}-{n}", self.prefix)).ok().map(RequestId::new)
    }
}

/// Every error is the one JSON form, whoever made it (axum's own 404, 405 and rejections, a
/// caught panic): a plain-text error answer is rewritten, its status and headers kept.
async fn json_errors(req: Request, next: Next) -> Response {
    let response = next.run(req).await;
    let status = response.status();
    let is_json =
        response.headers().get(header::CONTENT_TYPE).is_some_and(|v| v.as_bytes().starts_with(b"application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return response;
    }
    let (parts, body) = response.into_parts();
    let text = axum::body::to_bytes(body, 4096)
        .await
        .map(|b| String::from_utf8_lossy(&b).trim().to_string())
        .unwrap_or_default();
    let error = match status {
        StatusCode::NOT_FOUND => ApiError::not_found("nothing here: see /openapi.json for the paths"),
        StatusCode::METHOD_NOT_ALLOWED => ApiError::method_not_allowed(),
        StatusCode::PAYLOAD_TOO_LARGE => ApiError::too_large(text),
        s if s.is_server_error() => ApiError::internal(if text.is_empty() {
            "internal error (a bug; please report it)".to_string()
        } else {
            text
        }),
        _ => ApiError::bad_request(if text.is_empty() {
            status.canonical_reason().unwrap_or("bad request").to_string()
        } else {
            text
        }),
    };
    let mut fixed = error.into_response();
    *fixed.status_mut() = status;
    for (name, value) in parts.headers.iter() {
        if name != header::CONTENT_TYPE && name != header::CONTENT_LENGTH {
            fixed.headers_mut().insert(name.clone(), value.clone());
        }
    }
    fixed
}

/// The service's routes (`api`, the page and its scripts, the fallback) with their layers:
/// request ids, one log line per request, panics caught, errors in the one form, metrics by
/// route, the token check.
fn router(api: axum::Router<AppState>, state: AppState, who: Gate, known: Parameters) -> Router {
    let metrics = state.metrics.clone();
    let ids = RequestIds { prefix: rand::random(), next: Arc::default() };
    api.route("/", axum::routing::get(page::page))
        .route("/js/{name}", axum::routing::get(page::module))
        .fallback(|| async { ApiError::not_found("nothing here: see /openapi.json for the paths") })
        .with_state(state)
        .layer(middleware::from_fn_with_state(Arc::new(known), guard::known_parameters))
        .layer(middleware::from_fn_with_state(who, guard::gate))
        .layer(middleware::from_fn_with_state(metrics, metrics::track))
        .layer(middleware::from_fn(json_errors))
        .layer(tower_http::catch_panic::CatchPanicLayer::new())
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(|req: &axum::http::Request<_>| {
                    let id = req.headers().get("x-request-id").and_then(|v| v.to_str().ok()).unwrap_or("-");
                    tracing::info_span!("request", id = %id, method = %req.method(), uri = %req.uri())
                })
                .on_request(())
                .on_response(
                    DefaultOnResponse::new().level(tracing::Level::INFO).latency_unit(tower_http::LatencyUnit::Micros),
                )
                .on_failure(()),
        )
        .layer(SetRequestIdLayer::x_request_id(ids))
}
