//! The server's life: its configuration, binding and the checks before it, the background work
//! it starts and resumes, serving, and the stop that drains it all.

use super::guard::{Gate, Site, parameters, token_problem};
use super::{AppState, Limits, compute, conn, metrics, pretty_json, router, routes};
use crate::jobs::queue::{JobQueue, QueueConfig};
use crate::jobs::sweep::SweepRunner;
use crate::store::{Store, StoreError};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::watch;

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
