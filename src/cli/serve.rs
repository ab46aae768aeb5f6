//! `serve`: the HTTP service, until SIGTERM or ctrl-c.

use super::{CliError, flag_error};
use crate::http::{Config, Server, ServeError, TOKEN_ENV};
use clap::Args;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ServeArgs {
    /// SQLite database, created if missing (default: $ORIGAMI_CRAWL_DB, else ./origami-crawl.db).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Address to listen on; any but a loopback address needs a token.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: String,
    /// Job workers, compute slots and sweep threads (default: the machine's cores).
    #[arg(long, allow_hyphen_values = true)]
    pub workers: Option<String>,
    /// Most jobs waiting to run; beyond it a submission gets 429.
    #[arg(long, default_value = "64", allow_hyphen_values = true)]
    pub queue: String,
    /// Token that requests starting work (POST, DELETE) must carry as `Authorization: Bearer`
    /// (default: $ORIGAMI_CRAWL_TOKEN).
    #[arg(long)]
    pub token: Option<String>,
    /// Largest grid a sweep request may ask for, designs.
    #[arg(long, allow_hyphen_values = true)]
    pub max_sweep_designs: Option<String>,
    /// Longest time budget a job may ask for, seconds (at most 600).
    #[arg(long, allow_hyphen_values = true)]
    pub max_job_seconds: Option<String>,
    /// Print the OpenAPI document and exit (`> api/openapi.json` regenerates the committed one).
    #[arg(long)]
    pub print_openapi: bool,
    /// Open the web page in the desktop's browser once listening (xdg-open, open or start).
    #[arg(long)]
    pub open: bool,
}

/// Most workers and queue places a server may be given.
const MAX_WORKERS: usize = 256;
const MAX_QUEUE: usize = 1_000_000;

fn whole(flag: &str, text: &str, lo: u64, hi: u64) -> Result<u64, CliError> {
    crate::error::whole_in("", text, lo, hi).map_err(|e| flag_error(flag, e.rule))
}

fn config(args: &ServeArgs) -> Result<Config, CliError> {
    let mut config = Config::new(super::sweep::db_path(args.db.as_deref()));
    let bad_addr = || flag_error("--addr", format!("must be HOST:PORT, e.g. 127.0.0.1:8080 (got {})", crate::error::quote(&args.addr)));
    // A name (localhost) is looked up where it is given; the first address it has is used.
    config.addr = match args.addr.parse::<SocketAddr>() {
        Ok(addr) => addr,
        Err(_) => std::net::ToSocketAddrs::to_socket_addrs(&args.addr).ok().and_then(|mut a| a.next()).ok_or_else(bad_addr)?,
    };
    if let Some(w) = &args.workers {
        config.workers = whole("--workers", w, 1, MAX_WORKERS as u64)? as usize;
    }
    config.queue = whole("--queue", &args.queue, 1, MAX_QUEUE as u64)? as usize;
    config.token = args.token.clone().or_else(|| std::env::var(TOKEN_ENV).ok()).filter(|t| !t.is_empty());
    if let Some(m) = &args.max_sweep_designs {
        config.max_sweep_designs = whole("--max-sweep-designs", m, 1, crate::sweep::MAX_GRID_DESIGNS)?;
    }
    if let Some(s) = &args.max_job_seconds {
        config.max_job_seconds = whole("--max-job-seconds", s, 1, crate::inverse::job::MAX_SECONDS as u64)? as f64;
    }
    Ok(config)
}

pub fn run(args: ServeArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if args.print_openapi {
        out.write_all(crate::http::openapi_json().as_bytes())?;
        return Ok(());
    }
    let config = config(&args)?;
    init_logging();
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build().map_err(|e| CliError::Failed(e.to_string()))?;
    runtime.block_on(async {
        let db = config.db.clone();
        let server = Server::start(config).await.map_err(|e| match e {
            ServeError::Store(e) => super::sweep::store_error(&db, e),
            e @ ServeError::NeedsToken(_) => flag_error("--addr", e.to_string().trim_start_matches("--addr: ").to_string()),
            e @ ServeError::Bind(..) => CliError::Failed(e.to_string()),
        })?;
        // The one line a script waits for: where to send requests.
        writeln!(out, "origami-crawl: listening on http://{}", server.addr())?;
        out.flush()?;
        tracing::info!(addr = %server.addr(), "listening");
        if args.open {
            open_page(&format!("http://{}/", server.addr()));
        }
        stop_signal().await;
        tracing::info!("stopping: running jobs go back to the queue");
        server.stop().await;
        tracing::info!("stopped");
        Ok(())
    })
}

/// The page in the desktop's browser; a machine without one only logs why not.
fn open_page(url: &str) {
    let (program, lead): (&str, &[&str]) = if cfg!(target_os = "macos") {
        ("open", &[])
    } else if cfg!(windows) {
        ("cmd", &["/C", "start", ""])
    } else {
        ("xdg-open", &[])
    };
    let opened = std::process::Command::new(program).args(lead).arg(url).stdin(std::process::Stdio::null()).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn();
    if let Err(e) = opened {
        tracing::warn!("--open: cannot run {program} ({e}); open {url} by hand");
    }
}

/// One line per request on stderr; RUST_LOG overrides the level (default info).
fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr())).with_target(false).try_init();
}

/// SIGTERM or ctrl-c.
async fn stop_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}
