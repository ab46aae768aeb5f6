//! `serve`: the HTTP service, until SIGTERM or ctrl-c.

use super::{CliError, flag_error};
use crate::http::{Config, ServeError, Server, TOKEN_ENV};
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
    /// Token that every request to /v1 and /metrics must carry as `Authorization: Bearer`
    /// (default: $ORIGAMI_CRAWL_TOKEN); no spaces.
    #[arg(long)]
    pub token: Option<String>,
    /// Largest grid a sweep request may ask for, designs (default: the paper's 2,211,840).
    #[arg(long, allow_hyphen_values = true)]
    pub max_sweep_designs: Option<String>,
    /// Largest answer, MiB: a larger one is refused (413) and the CLI suggested.
    #[arg(long, default_value = "16", allow_hyphen_values = true)]
    pub max_response_mb: String,
    /// Most connections open at once; beyond it a new one gets 503 at once.
    #[arg(long, default_value = "512", allow_hyphen_values = true)]
    pub max_connections: String,
    /// Seconds a request's headers may take to arrive.
    #[arg(long, default_value = "10", allow_hyphen_values = true)]
    pub header_timeout: String,
    /// Seconds a request's body may take to arrive (408 after).
    #[arg(long, default_value = "30", allow_hyphen_values = true)]
    pub body_timeout: String,
    /// Seconds a keep-alive connection may sit idle.
    #[arg(long, default_value = "60", allow_hyphen_values = true)]
    pub idle_timeout: String,
    /// A host name requests may give in Host and Origin besides the loopback ones (repeat for
    /// several): on a loopback address any other is refused (403), against DNS rebinding.
    #[arg(long, value_name = "NAME")]
    pub allow_host: Vec<String>,
    /// Longest a job may run, seconds (at most 600): the cap a job's budget.seconds may ask
    /// for, and the time cap of a job that gives none.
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
const MAX_RESPONSE_MB: u64 = 4096;
const MAX_CONNECTIONS: u64 = 65_536;
const MAX_TIMEOUT_S: u64 = 3600;

fn whole(flag: &str, text: &str, lo: u64, hi: u64) -> Result<u64, CliError> {
    crate::error::whole_in("", text, lo, hi).map_err(|e| flag_error(flag, e.rule))
}

fn config(args: &ServeArgs) -> Result<Config, CliError> {
    let mut config = Config::new(super::sweep::db_path(args.db.as_deref()));
    let bad_addr = || {
        flag_error(
            "--addr",
            format!("must be HOST:PORT, e.g. 127.0.0.1:8080 (got {})", crate::error::quote(&args.addr)),
        )
    };
    // A name (localhost) is looked up where it is given; the first address it has is used.
    config.addr = match args.addr.parse::<SocketAddr>() {
        Ok(addr) => addr,
        Err(_) => {
            std::net::ToSocketAddrs::to_socket_addrs(&args.addr).ok().and_then(|mut a| a.next()).ok_or_else(bad_addr)?
        }
    };
    if let Some(w) = &args.workers {
        config.workers = whole("--workers", w, 1, MAX_WORKERS as u64)? as usize;
    }
    config.queue = whole("--queue", &args.queue, 1, MAX_QUEUE as u64)? as usize;
    config.token = args.token.clone().or_else(|| std::env::var(TOKEN_ENV).ok().filter(|t| !t.is_empty()));
    if let Some(problem) = config.token.as_deref().and_then(crate::http::token_problem) {
        return Err(flag_error("--token", problem));
    }
    config.max_response_bytes = (whole("--max-response-mb", &args.max_response_mb, 1, MAX_RESPONSE_MB)? as usize) << 20;
    config.max_connections = whole("--max-connections", &args.max_connections, 1, MAX_CONNECTIONS)? as usize;
    let seconds = |flag: &str, text: &str| whole(flag, text, 1, MAX_TIMEOUT_S).map(std::time::Duration::from_secs);
    config.header_timeout = seconds("--header-timeout", &args.header_timeout)?;
    config.body_timeout = seconds("--body-timeout", &args.body_timeout)?;
    config.idle_timeout = seconds("--idle-timeout", &args.idle_timeout)?;
    for host in &args.allow_host {
        let name = host.trim();
        if name.is_empty() || name.contains(|c: char| c.is_whitespace() || c == '/' || c == ',') {
            return Err(flag_error(
                "--allow-host",
                format!("must be a host name such as crawler.lan (got {})", crate::error::quote(host)),
            ));
        }
        config.allow_hosts.push(name.to_string());
    }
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
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let served = runtime.block_on(async {
        let db = config.db.clone();
        let server = Server::start(config).await.map_err(|e| match e {
            ServeError::Store(e) => super::sweep::store_error(&db, e),
            e @ ServeError::NeedsToken(_) => {
                flag_error("--addr", e.to_string().trim_start_matches("--addr: ").to_string())
            }
            ServeError::BadToken(problem) => flag_error("--token", problem),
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
    });
    // Work on a blocking thread has been told to stop and its results are no longer wanted:
    // the process does not wait for a long analysis to notice (dropping the runtime would).
    runtime.shutdown_timeout(std::time::Duration::from_millis(500));
    served
}

/// The page in the desktop's browser. The opener is waited for on its own thread (no zombie
/// is left), and a machine without a browser or display is told why, with the address.
fn open_page(url: &str) {
    let (program, lead): (&str, &[&str]) = if cfg!(target_os = "macos") {
        ("open", &[])
    } else if cfg!(windows) {
        ("cmd", &["/C", "start", ""])
    } else {
        ("xdg-open", &[])
    };
    let opened = std::process::Command::new(program)
        .args(lead)
        .arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    let mut child = match opened {
        Ok(child) => child,
        Err(e) => {
            eprintln!(
                "origami-crawl: --open: cannot run {program} ({}); open {url} by hand",
                crate::error::io_message(&e)
            );
            return;
        }
    };
    let (program, url) = (program.to_string(), url.to_string());
    std::thread::spawn(move || match child.wait() {
        Ok(status) if status.success() => tracing::info!("--open: {program} opened {url}"),
        Ok(status) => {
            eprintln!("origami-crawl: --open: {program} failed ({status}: no browser or display?); open {url} by hand")
        }
        Err(e) => eprintln!("origami-crawl: --open: {program}: {}; open {url} by hand", crate::error::io_message(&e)),
    });
}

/// One line per request on stderr; RUST_LOG overrides the level (default info).
fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .try_init();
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
