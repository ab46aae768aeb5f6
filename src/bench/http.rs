//! `bench http`: the service under load on loopback. A server is started in this process on a
//! free 127.0.0.1 port (a fresh database in the temp dir), and keep-alive clients drive it:
//! `POST /v1/simulate` with a 10-cycle schedule on Design III, then `GET /v1/jobs/{id}` of a
//! finished (cached) job. The same simulate request is also timed in process (parse, run,
//! serialise), so that the HTTP overhead shows as a ratio. The clients are a small hand-written
//! HTTP/1.1 client, so that what is measured is the server.

use crate::http::{Config, Server};
use crate::io::documents::SimulationOut;
use crate::model::sheet::FlatSheet;
use serde::Serialize;
use std::time::{Duration, Instant};
use tokio::io::{AsyncBufReadExt, AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::net::TcpStream;

/// Design III, 157°–163°, ten cycles: the request every simulate client sends.
const SIMULATE_BODY: &str = r#"{"design":{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36},"schedule":{"segments":[{"beta_min":157,"beta_max":163,"cycles":10}]}}"#;
/// A small job, run once to have a finished job to look up.
const JOB_BODY: &str = r#"{"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"budget":{"evaluations":300}}"#;

/// One load phase's figures.
#[derive(Clone, Debug, Serialize)]
pub struct Load {
    pub requests: u64,
    /// Answers that were not the expected status, or broken connections.
    pub errors: u64,
    pub seconds: f64,
    pub requests_per_s: f64,
    pub p50_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
}

/// What `bench http` prints.
#[derive(Clone, Debug, Serialize)]
pub struct HttpReport {
    pub connections: usize,
    /// The server's job workers and compute slots (the machine's cores).
    pub workers: usize,
    pub simulate: Load,
    /// The same, one connection: latency without queueing.
    pub simulate_one_connection: Load,
    pub cached_job_lookup: Load,
    /// The same simulate request in process (parse, check, run, serialise), median, ms.
    pub in_process_simulate_ms: f64,
    /// One connection's median latency over the in-process time: the HTTP overhead on one
    /// request's latency.
    pub latency_over_in_process: f64,
    /// Core time per request under load (cores / requests per second) over the in-process
    /// time: the HTTP overhead on throughput.
    pub core_time_over_in_process: f64,
}

/// A keep-alive HTTP/1.1 connection that sends one request at a time.
struct Conn {
    io: BufReader<TcpStream>,
    line: String,
}

impl Conn {
    async fn open(addr: std::net::SocketAddr) -> std::io::Result<Conn> {
        let tcp = TcpStream::connect(addr).await?;
        tcp.set_nodelay(true)?;
        Ok(Conn { io: BufReader::new(tcp), line: String::new() })
    }

    /// Sends a request (already written out) and reads the answer; returns its status.
    async fn send(&mut self, request: &[u8]) -> std::io::Result<u16> {
        self.io.get_mut().write_all(request).await?;
        self.line.clear();
        self.io.read_line(&mut self.line).await?;
        let status = self
            .line
            .split(' ')
            .nth(1)
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| std::io::Error::other("no status line"))?;
        let mut length = None;
        loop {
            self.line.clear();
            if self.io.read_line(&mut self.line).await? == 0 {
                return Err(std::io::Error::other("closed"));
            }
            let header = self.line.trim_end();
            if header.is_empty() {
                break;
            }
            if let Some((name, value)) = header.split_once(':')
                && name.eq_ignore_ascii_case("content-length")
            {
                length = value.trim().parse::<usize>().ok();
            }
        }
        let mut body = vec![0; length.ok_or_else(|| std::io::Error::other("no content-length"))?];
        self.io.read_exact(&mut body).await?;
        Ok(status)
    }
}

fn post(path: &str, body: &str) -> Vec<u8> {
    format!(
        "POST {path} HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\r\n{body}",
        body.len()
    )
    .into_bytes()
}

fn get(path: &str) -> Vec<u8> {
    format!("GET {path} HTTP/1.1\r\nhost: 127.0.0.1\r\n\r\n").into_bytes()
}

fn percentile(sorted: &[u64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[k.min(sorted.len() - 1)] as f64 / 1000.0
}

/// `connections` clients send `request` back to back for `seconds` (after a warm-up of a
/// second, not counted).
async fn load(
    addr: std::net::SocketAddr,
    request: Vec<u8>,
    expect: u16,
    connections: usize,
    seconds: f64,
) -> Result<Load, String> {
    let warm_up = Duration::from_secs(1);
    let t0 = Instant::now();
    let (from, until) = (t0 + warm_up, t0 + warm_up + Duration::from_secs_f64(seconds));
    let mut clients = Vec::new();
    for _ in 0..connections {
        let request = request.clone();
        clients.push(tokio::spawn(async move {
            let mut conn = Conn::open(addr).await.map_err(|e| e.to_string())?;
            let (mut micros, mut errors) = (Vec::new(), 0u64);
            loop {
                let start = Instant::now();
                if start >= until {
                    break;
                }
                let ok = matches!(conn.send(&request).await, Ok(s) if s == expect);
                if !ok {
                    errors += 1;
                    conn = Conn::open(addr).await.map_err(|e| e.to_string())?;
                }
                if start >= from {
                    micros.push(start.elapsed().as_micros() as u64);
                }
            }
            Ok::<_, String>((micros, errors))
        }));
    }
    let (mut all, mut errors) = (Vec::new(), 0);
    for c in clients {
        let (micros, e) = c.await.map_err(|e| e.to_string())??;
        all.extend(micros);
        errors += e;
    }
    all.sort_unstable();
    Ok(Load {
        requests: all.len() as u64,
        errors,
        seconds,
        requests_per_s: all.len() as f64 / seconds,
        p50_ms: percentile(&all, 0.5),
        p99_ms: percentile(&all, 0.99),
        max_ms: percentile(&all, 1.0),
    })
}

/// The simulate request as the handler does it, without HTTP: median time, ms.
fn in_process(runs: usize) -> f64 {
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let t0 = Instant::now();
            let req: crate::http::simulate::SimulateRequest =
                crate::io::parse(SIMULATE_BODY).expect("the bench's request parses");
            let sheet = FlatSheet::new(&req.design).expect("Design III is valid");
            let run = crate::model::schedule::run_schedule(&sheet, &req.options, &req.schedule, false)
                .expect("the schedule is valid");
            let bytes = serde_json::to_vec(&SimulationOut::new(&req.design, &req.options, &run, false, false))
                .unwrap_or_default();
            std::hint::black_box(bytes);
            t0.elapsed().as_secs_f64() * 1000.0
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// Runs the benchmark: `seconds` of load per phase over `connections` connections.
pub fn run(seconds: f64, connections: usize) -> Result<HttpReport, String> {
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build().map_err(|e| e.to_string())?;
    let db = std::env::temp_dir().join(format!("origami-crawl-bench-http-{}.db", std::process::id()));
    let remove =
        || ["", "-wal", "-shm"].iter().for_each(|s| drop(std::fs::remove_file(format!("{}{s}", db.display()))));
    remove();
    let mut config = Config::new(db.clone());
    config.addr = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
    let workers = config.workers;
    let outcome = runtime.block_on(async {
        let server = Server::start(config).await.map_err(|e| e.to_string())?;
        let addr = server.addr();
        let measured = async {
            let simulate = load(addr, post("/v1/simulate", SIMULATE_BODY), 200, connections, seconds).await?;
            let single = load(addr, post("/v1/simulate", SIMULATE_BODY), 200, 1, seconds).await?;
            let mut conn = Conn::open(addr).await.map_err(|e| e.to_string())?;
            // The job runs once; its id is then read from the listing.
            conn.send(&post("/v1/jobs?wait=60", JOB_BODY)).await.map_err(|e| e.to_string())?;
            let id = job_id(addr).await?;
            let lookup = load(addr, get(&format!("/v1/jobs/{id}")), 200, connections, seconds).await?;
            Ok::<_, String>((simulate, single, lookup))
        }
        .await;
        server.stop().await;
        measured
    });
    remove();
    let (simulate, simulate_one_connection, cached_job_lookup) = outcome?;
    let in_process_simulate_ms = in_process(2000);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    Ok(HttpReport {
        connections,
        workers,
        latency_over_in_process: simulate_one_connection.p50_ms / in_process_simulate_ms,
        core_time_over_in_process: cores * 1000.0 / simulate.requests_per_s.max(1e-9) / in_process_simulate_ms,
        in_process_simulate_ms,
        simulate,
        simulate_one_connection,
        cached_job_lookup,
    })
}

/// The id of the newest job, read with a one-off request.
async fn job_id(addr: std::net::SocketAddr) -> Result<String, String> {
    let mut tcp = TcpStream::connect(addr).await.map_err(|e| e.to_string())?;
    tcp.write_all(b"GET /v1/jobs?limit=1 HTTP/1.1\r\nhost: 127.0.0.1\r\nconnection: close\r\n\r\n")
        .await
        .map_err(|e| e.to_string())?;
    let mut answer = String::new();
    tcp.read_to_string(&mut answer).await.map_err(|e| e.to_string())?;
    let body = answer.split("\r\n\r\n").nth(1).unwrap_or_default();
    let page: serde_json::Value = serde_json::from_str(body).map_err(|e| format!("jobs listing: {e}"))?;
    page["jobs"][0]["id"].as_str().map(str::to_string).ok_or_else(|| "no job was recorded".to_string())
}
