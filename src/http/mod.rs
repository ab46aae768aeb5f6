//! The HTTP service (axum on tokio): thin handlers over the library, the same JSON documents as
//! the CLI, the same SQLite database. One file per endpoint group; [`error`] holds the one
//! error answer, [`input`] the strict readers of bodies and query strings.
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
pub mod input;
pub mod jobs;
pub mod meta;
pub mod metrics;
pub mod page;
pub mod schema;
pub mod simulate;
pub mod sweeps;

use crate::jobs::queue::{JobQueue, QueueConfig};
use crate::jobs::sweep::SweepRunner;
use crate::store::{Store, StoreError};
use axum::Router;
use axum::extract::{Request, State};
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use error::ApiError;
use serde::Serialize;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use tokio::sync::watch;
use tower_http::request_id::{MakeRequestId, PropagateRequestIdLayer, RequestId, SetRequestIdLayer};
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Longest page a listing returns.
pub const MAX_LIST: u64 = 1000;
/// The default of `--max-response-mb`.
pub const DEFAULT_MAX_RESPONSE_MB: usize = 16;
/// The environment variable that holds the token, when `--token` is not given.
pub const TOKEN_ENV: &str = "ORIGAMI_CRAWL_TOKEN";

/// How the server runs.
#[derive(Clone, Debug)]
pub struct Config {
    pub db: PathBuf,
    pub addr: SocketAddr,
    /// Job workers, and the slots of the compute pool and the sweep's threads.
    pub workers: usize,
    /// Most jobs waiting to run.
    pub queue: usize,
    /// Every request to /v1 and /metrics must carry it as a Bearer token.
    pub token: Option<String>,
    /// Largest grid a sweep request may ask for.
    pub max_sweep_designs: u64,
    /// Longest time budget a job may ask for, seconds.
    pub max_job_seconds: f64,
    /// Largest answer, bytes: a larger one is refused (413) rather than held for a slow reader.
    pub max_response_bytes: usize,
    /// Most connections open at once; beyond it a new one is answered 503 at once.
    pub max_connections: usize,
    /// How long a request's headers may take to arrive.
    pub header_timeout: Duration,
    /// How long a request's body may take to arrive.
    pub body_timeout: Duration,
    /// How long a keep-alive connection may sit idle.
    pub idle_timeout: Duration,
    /// Host names (beside the loopback ones) that requests may name in Host and Origin.
    pub allow_hosts: Vec<String>,
}

impl Config {
    /// Loopback, the database given, the machine's cores as workers, a queue of 64, sweeps of at
    /// most the paper's grid, answers of at most 16 MiB, 512 connections, timeouts of 10 s
    /// (headers), 30 s (bodies) and 60 s (idle).
    pub fn new(db: PathBuf) -> Config {
        Config {
            db,
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            workers: std::thread::available_parallelism().map_or(1, |n| n.get()),
            queue: 64,
            token: None,
            max_sweep_designs: crate::sweep::Grid::paper().len(),
            max_job_seconds: crate::inverse::job::MAX_SECONDS,
            max_response_bytes: DEFAULT_MAX_RESPONSE_MB << 20,
            max_connections: 512,
            header_timeout: Duration::from_secs(10),
            body_timeout: Duration::from_secs(30),
            idle_timeout: Duration::from_secs(60),
            allow_hosts: Vec::new(),
        }
    }
}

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

/// Who may ask: the token every `/v1` path and `/metrics` needs when the server has one, and
/// the Host and Origin a request may name (see [`Site`]).
#[derive(Clone)]
struct Gate {
    token: Option<Arc<str>>,
    site: Arc<Site>,
}

/// The names this server answers to. On a loopback address only loopback names (and
/// `--allow-host`'s) may be the Host, so that a DNS-rebound name cannot read answers; anywhere,
/// an Origin must be the Host itself (or an allowed name), so that a page of another site
/// cannot start work.
struct Site {
    loopback: bool,
    allowed: Vec<String>,
}

impl Site {
    fn host_ok(&self, host: &str) -> bool {
        let name = host_name(host);
        !self.loopback || is_loopback_name(&name) || self.allowed.contains(&name)
    }

    fn origin_ok(&self, origin: &str, host: Option<&str>) -> bool {
        let Some((_, authority)) = origin.split_once("://") else { return false };
        host.is_some_and(|h| h.eq_ignore_ascii_case(authority)) || self.allowed.contains(&host_name(authority))
    }
}

/// The host of `host[:port]` or `[v6]:port`, lower case.
fn host_name(authority: &str) -> String {
    let a = authority.trim().to_ascii_lowercase();
    if let Some(rest) = a.strip_prefix('[') {
        return rest.split(']').next().unwrap_or_default().to_string();
    }
    a.rsplit_once(':')
        .filter(|(_, port)| port.bytes().all(|b| b.is_ascii_digit()))
        .map_or(a.clone(), |(h, _)| h.to_string())
}

fn is_loopback_name(name: &str) -> bool {
    name == "localhost"
        || name.ends_with(".localhost")
        || name.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// The paths the token guards: everything but the page, the health check and the document.
fn guarded(path: &str) -> bool {
    path == "/metrics" || path == "/v1" || path.starts_with("/v1/")
}

async fn gate(State(gate): State<Gate>, req: Request, next: Next) -> Response {
    let headers = req.headers();
    let host = headers.get(header::HOST).and_then(|v| v.to_str().ok());
    if let Some(h) = host
        && !gate.site.host_ok(h)
    {
        return ApiError::forbidden(format!(
            "this server does not answer to the name {} (give it with --allow-host to allow it)",
            crate::error::quote(&host_name(h))
        ))
        .into_response();
    }
    if let Some(origin) = headers.get(header::ORIGIN)
        && !gate.site.origin_ok(origin.to_str().unwrap_or_default(), host)
    {
        return ApiError::forbidden("a request from another site's page is refused (its Origin is not this server)")
            .into_response();
    }
    // A browser names who made the request: an `<img>` or a script of another page (even a
    // page of another port of this host, "same-site") may not probe which ids exist. Clients
    // that are not browsers send no such header.
    if let Some(made_by) = headers.get("sec-fetch-site").and_then(|v| v.to_str().ok())
        && guarded(req.uri().path())
        && !matches!(made_by, "same-origin" | "none")
    {
        return ApiError::forbidden(format!(
            "a request made by another page ({}) is refused: only this server's page may ask",
            crate::error::quote(made_by)
        ))
        .into_response();
    }
    if let Some(token) = &gate.token
        && guarded(req.uri().path())
    {
        let given = headers.get(header::AUTHORIZATION).and_then(|v| v.to_str().ok()).and_then(bearer);
        if !given.is_some_and(|g| same(g.as_bytes(), token.as_bytes())) {
            return ApiError::unauthorized().into_response();
        }
    }
    next.run(req).await
}

/// The credentials of `Bearer <token>`; the scheme's name is case-insensitive (RFC 7235).
fn bearer(value: &str) -> Option<&str> {
    let (scheme, rest) = value.trim_start().split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| rest.trim())
}

/// Why a token cannot be the server's: a client could never send it as given.
pub fn token_problem(token: &str) -> Option<&'static str> {
    if token.trim().is_empty() {
        Some("must not be empty or blank")
    } else if token.chars().any(|c| c.is_whitespace() || c.is_control()) {
        Some("must not hold spaces or control characters (a Bearer header could not carry it)")
    } else {
        None
    }
}

/// The query parameters each operation of the document takes, by path and method.
type Parameters = std::collections::HashMap<String, std::collections::HashMap<String, Vec<String>>>;

fn parameters(doc: &utoipa::openapi::OpenApi) -> Parameters {
    use utoipa::openapi::path::ParameterIn;
    let mut out = Parameters::new();
    for (path, item) in &doc.paths.paths {
        let by_method = out.entry(path.clone()).or_default();
        let ops = [
            ("GET", &item.get),
            ("POST", &item.post),
            ("DELETE", &item.delete),
            ("PUT", &item.put),
            ("PATCH", &item.patch),
        ];
        for (method, op) in ops {
            if let Some(op) = op {
                let names = op
                    .parameters
                    .iter()
                    .flatten()
                    .filter_map(|p| match p {
                        utoipa::openapi::RefOr::T(p) if matches!(p.parameter_in, ParameterIn::Query) => {
                            Some(p.name.clone())
                        }
                        _ => None,
                    })
                    .collect();
                by_method.insert(method.to_string(), names);
            }
        }
    }
    out
}

/// Refuses a query parameter the operation does not take (422, the parameter named), on every
/// path: the page's too, which takes none.
async fn known_parameters(State(known): State<Arc<Parameters>>, req: Request, next: Next) -> Response {
    if let Some(query) = req.uri().query().filter(|q| !q.is_empty()) {
        let route = req.extensions().get::<axum::extract::MatchedPath>().map(|p| p.as_str().to_string());
        let method = if req.method() == Method::HEAD { "GET".to_string() } else { req.method().as_str().to_string() };
        let takes = match route.as_deref() {
            Some(route) => match known.get(route) {
                Some(ops) => ops.get(&method).map(Vec::as_slice),
                None => Some(&[][..]),
            },
            None => None,
        };
        if let Some(takes) = takes {
            let pairs: Vec<(String, String)> = serde_urlencoded::from_str(query).unwrap_or_default();
            if let Some((name, _)) = pairs.iter().find(|(k, _)| !takes.contains(k)) {
                return input::unknown_parameter(name).into_response();
            }
        }
    }
    next.run(req).await
}

/// Compares without stopping at the first difference, so timing does not reveal the token.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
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

/// The service's routes (`api`, the page and the fallback) with their layers: request ids,
/// one log line per request, panics caught, errors in the one form, metrics by route, the
/// token check.
fn router(api: axum::Router<AppState>, state: AppState, who: Gate, known: Parameters) -> Router {
    let metrics = state.metrics.clone();
    let ids = RequestIds { prefix: rand::random(), next: Arc::default() };
    api.route("/", axum::routing::get(page::page))
        .fallback(|| async { ApiError::not_found("nothing here: see /openapi.json for the paths") })
        .with_state(state)
        .layer(middleware::from_fn_with_state(Arc::new(known), known_parameters))
        .layer(middleware::from_fn_with_state(who, gate))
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

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(
        "--addr: {0} is not a loopback address: give a token (--token or ${TOKEN_ENV}), which every request to /v1 and /metrics must then carry"
    )]
    NeedsToken(SocketAddr),
    #[error("--addr: cannot listen on {0}: {1}")]
    Bind(SocketAddr, String),
    #[error("--token: {0}")]
    BadToken(&'static str),
    #[error("{0}")]
    Store(#[from] StoreError),
}

/// A running server.
pub struct Server {
    addr: SocketAddr,
    stop: watch::Sender<bool>,
    task: tokio::task::JoinHandle<()>,
}

impl Server {
    /// Opens (or creates) the database, puts interrupted jobs back in the queue, resumes an
    /// unfinished sweep, binds and starts answering.
    pub async fn start(config: Config) -> Result<Server, ServeError> {
        if let Some(problem) = config.token.as_deref().and_then(token_problem) {
            return Err(ServeError::BadToken(problem));
        }
        let token = config.token.clone();
        if !config.addr.ip().is_loopback() && token.is_none() {
            return Err(ServeError::NeedsToken(config.addr));
        }
        let workers = config.workers.max(1);
        let bind_error = |e: std::io::Error| ServeError::Bind(config.addr, crate::error::io_message(&e));
        let listener = tokio::net::TcpListener::bind(config.addr).await.map_err(bind_error)?;
        let addr = listener.local_addr().map_err(bind_error)?;
        let store = Store::open(&config.db).await?;
        let queue_config = QueueConfig {
            workers,
            capacity: config.queue.max(1),
            max_job_seconds: config.max_job_seconds.min(crate::inverse::job::MAX_SECONDS),
        };
        let jobs = JobQueue::start(store.clone(), queue_config).await?;
        let sweeps = SweepRunner::new(store.clone(), workers)?;
        match sweeps.resume_unfinished().await {
            Ok(ids) if !ids.is_empty() => tracing::info!("resuming sweeps {ids:?}"),
            Ok(_) => {}
            Err(e) => tracing::warn!("unfinished sweeps not resumed: {e}"),
        }
        // The document is the routes' own: one build serves both.
        let (api, doc) = routes();
        let state = AppState {
            store: store.clone(),
            jobs: jobs.clone(),
            sweeps: sweeps.clone(),
            compute: compute::Compute::new(workers),
            metrics: metrics::Metrics::default(),
            limits: Arc::new(Limits {
                max_sweep_designs: config.max_sweep_designs,
                max_response_bytes: config.max_response_bytes,
            }),
            openapi: axum::body::Bytes::from(pretty_json(&doc)),
        };
        let site = Site {
            loopback: config.addr.ip().is_loopback(),
            allowed: config.allow_hosts.iter().map(|h| h.trim().to_ascii_lowercase()).collect(),
        };
        let gate = Gate { token: token.map(Arc::from), site: Arc::new(site) };
        let app = router(api, state, gate, parameters(&doc));
        let limits = conn::ConnLimits {
            header: config.header_timeout,
            body: config.body_timeout,
            idle: config.idle_timeout,
            max_connections: config.max_connections,
        };
        let (stop, stopped) = watch::channel(false);
        let task = tokio::spawn(async move {
            let until_stopped = |mut rx: watch::Receiver<bool>| async move {
                let _ = rx.wait_for(|s| *s).await;
            };
            let serving = conn::serve(listener, app, limits, stopped.clone());
            let background = async {
                until_stopped(stopped.clone()).await;
                // Long work sees the stop at once; bounded all the same, so that a stop ends the
                // server (work cut off here runs again after a restart, as after a kill).
                let _ =
                    tokio::time::timeout(conn::DRAIN, async { tokio::join!(jobs.shutdown(), sweeps.shutdown()) }).await;
            };
            tokio::join!(serving, background);
            store.close().await;
        });
        Ok(Server { addr, stop, task })
    }

    /// Where it listens (the port chosen, when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Stops taking work, cancels running jobs (they run again after a restart), halts a
    /// running sweep (its chunk in flight dropped), closes idle connections and waits for open
    /// requests and the background work (each at most [`conn::DRAIN`]), closes the database.
    pub async fn stop(self) {
        self.stop.send_replace(true);
        let _ = self.task.await;
    }
}
