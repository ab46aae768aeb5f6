//! The service under attack and under load (issue 18): one test per defect found, against a
//! real server on 127.0.0.1 (a free port, its own database), with short limits set as a user
//! would set them. Nothing here talks to any other address.

mod common;
use common::server::{self, Running};
use common::{TempDb, wall};
use origami_crawl::http::Config;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::Command;
use std::time::{Duration, Instant};

async fn start(tag: &str, configure: impl FnOnce(&mut Config)) -> Running {
    start_on(TempDb::new(tag), configure).await
}

/// A server with one worker on an existing database (a restart).
async fn start_on(db: TempDb, configure: impl FnOnce(&mut Config)) -> Running {
    server::start_on(db, 1, configure).await
}

/// A second connection to the server's database, on which progress can no longer be written:
/// the trigger refuses it as a full disk does, until it is dropped.
async fn fill_the_disk(s: &Running) -> sqlx::SqlitePool {
    let url = format!("sqlite://{}", s.db.path().display());
    let side = sqlx::sqlite::SqlitePoolOptions::new().max_connections(1).connect(&url).await.unwrap();
    sqlx::query("CREATE TRIGGER disk_full BEFORE UPDATE OF progress ON jobs WHEN NEW.progress IS NOT NULL BEGIN SELECT RAISE(ABORT, 'database or disk is full'); END")
        .execute(&side)
        .await
        .unwrap();
    side
}

fn error_field(doc: &Value) -> Option<&str> {
    doc["error"]["field"].as_str()
}

fn design_iii() -> Value {
    json!({"b": 90, "h": 135, "theta1": 140, "theta2": 100, "theta3": 60, "theta_v": 60, "x_v": 27, "y_v": 36})
}

/// Writes `head` on a new connection and reads until the server closes it (at most 30 s).
fn exchange(addr: &str, head: &[u8]) -> String {
    let mut tcp = TcpStream::connect(addr).unwrap();
    tcp.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let _ = tcp.write_all(head);
    let mut answer = Vec::new();
    let _ = tcp.read_to_end(&mut answer);
    String::from_utf8_lossy(&answer).into_owned()
}

fn status_line(answer: &str) -> u16 {
    answer.split(' ').nth(1).and_then(|s| s.parse().ok()).unwrap_or(0)
}

/// Item 1: an answer larger than --max-response-mb is refused, naming the fields that make it
/// large, rather than held in memory for a client that may never read it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_answer_over_the_cap_is_413_naming_steps_or_points() {
    let s = start("response-cap", |c| c.max_response_bytes = 1 << 20).await;
    let schedule = json!({"segments": [{"beta_min": 120, "beta_max": 180, "cycles": 40}]});
    let (status, doc) = s
        .post("/v1/simulate", &json!({"design": design_iii(), "schedule": schedule, "steps": true, "points": true}))
        .await;
    assert_eq!(status, StatusCode::PAYLOAD_TOO_LARGE, "{doc}");
    assert_eq!(error_field(&doc), Some("points"));
    let message = doc["error"]["message"].as_str().unwrap();
    assert!(message.contains("--max-response-mb") && message.contains("origami-crawl simulate"), "{message}");
    let (status, doc) = s.post("/v1/simulate", &json!({"design": design_iii(), "schedule": schedule})).await;
    assert_eq!(status, StatusCode::OK, "{doc}");
    assert_eq!(Config::new("x".into()).max_response_bytes, 16 << 20, "the documented default");
    s.server.stop().await;
}

/// Item 2: a job whose store write fails (here a trigger that refuses progress, as a full
/// disk does) is stopped and failed with the reason, its worker freed; its failure reaches the
/// store once the store takes writes again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_whose_store_write_fails_is_failed_and_frees_its_worker() {
    let s = start("full-disk", |_| {}).await;
    let side = fill_the_disk(&s).await;
    let job = json!({"target": {"points": [[0, 0], [100, 0], [100, 8]]}, "tolerance_mm": 0.01, "seed": 7, "max_segments": 2, "max_cycles": 30, "budget": {"evaluations": 1000000, "seconds": 600}});
    let (status, queued) = s.post("/v1/jobs", &job).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{queued}");
    let id = queued["id"].as_str().unwrap().to_string();
    let failed = s.until(&id, Duration::from_secs(60), |d| d["status"] == "failed").await;
    assert!(failed["error"].as_str().is_some_and(|e| e.contains("database")), "{failed}");
    // Failed as everyone sees it: no busy worker, no running job, no cancel, a new job on resubmission.
    let metrics = s.http.get(format!("{}/metrics", s.url)).send().await.unwrap().text().await.unwrap();
    for line in [
        "origami_crawl_workers_busy 0",
        "origami_crawl_jobs{status=\"running\"} 0",
        "origami_crawl_jobs{status=\"failed\"} 1",
    ] {
        assert!(metrics.contains(line), "{line} not in\n{metrics}");
    }
    let (status, _) = s.send(s.http.delete(format!("{}/v1/jobs/{id}", s.url))).await;
    assert_eq!(status, StatusCode::CONFLICT);
    let (status, again) = s.post("/v1/jobs", &job).await;
    assert_eq!(status, StatusCode::ACCEPTED);
    assert_ne!(again["id"], queued["id"], "a resubmission is a new job, not the failed one");
    // Space returns: the failure is recorded.
    sqlx::query("DROP TRIGGER disk_full").execute(&side).await.unwrap();
    let t0 = Instant::now();
    loop {
        let row: (String, Option<String>) =
            sqlx::query_as("SELECT status, error FROM jobs WHERE id = ?").bind(&id).fetch_one(&side).await.unwrap();
        if row.0 == "failed" {
            assert!(row.1.is_some_and(|e| e.contains("database")));
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "the failure never reached the store");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    side.close().await;
    s.server.stop().await;
}

/// Item 2, the other way out: the server stops while the store still refuses writes, so the
/// failure is never recorded. At the next start the job is one left running, as after kill -9,
/// and is queued and run again; it is not left "running" with no worker.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_failed_by_the_store_runs_again_after_a_restart() {
    let s = start("full-disk-restart", |_| {}).await;
    let side = fill_the_disk(&s).await;
    let job = json!({"target": {"points": [[0, 0], [60, 0]]}, "tolerance_mm": 3, "seed": 3, "max_segments": 2, "budget": {"evaluations": 3000, "seconds": 600}});
    let (status, queued) = s.post("/v1/jobs", &job).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{queued}");
    let id = queued["id"].as_str().unwrap().to_string();
    s.until(&id, wall(60), |d| d["status"] == "failed").await;
    s.server.stop().await;
    let stored: (String,) =
        sqlx::query_as("SELECT status FROM jobs WHERE id = ?").bind(&id).fetch_one(&side).await.unwrap();
    assert_eq!(stored.0, "running", "the store never took the job's failure");
    sqlx::query("DROP TRIGGER disk_full").execute(&side).await.unwrap();
    side.close().await;
    let s = start_on(s.db, |_| {}).await;
    let t0 = Instant::now();
    let done = loop {
        let (_, doc) = s.get(&format!("/v1/jobs/{id}")).await;
        if doc["status"] == "done" {
            break doc;
        }
        assert!(["queued", "running"].contains(&doc["status"].as_str().unwrap_or("")), "{doc}");
        assert!(t0.elapsed() < wall(120), "the job never ran again: {doc}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    assert!(done["result"]["design"].is_object(), "{done}");
    s.server.stop().await;
}

/// Item 3: headers, bodies and idle keep-alive connections are timed out (1 s, 1 s and 2 s
/// here), connections beyond the cap are answered 503 at once, and stopping takes less than
/// 5 s whatever the clients do.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_and_idle_clients_time_out_and_connections_are_capped() {
    let s = start("slow", |c| {
        c.header_timeout = Duration::from_secs(1);
        c.body_timeout = Duration::from_secs(1);
        c.idle_timeout = Duration::from_secs(2);
        c.max_connections = 4;
    })
    .await;
    let addr = s.addr.clone();
    let answers = tokio::task::spawn_blocking(move || {
        let idle: Vec<TcpStream> = (0..4).map(|_| TcpStream::connect(&addr).unwrap()).collect();
        std::thread::sleep(Duration::from_millis(300));
        let over = exchange(&addr, b"");
        // The idle ones are closed by the server, not by the 30 s read bound.
        let closed: Vec<bool> = idle
            .into_iter()
            .map(|mut t| {
                t.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
                let mut b = Vec::new();
                t.read_to_end(&mut b).is_ok()
            })
            .collect();
        let half_head = exchange(&addr, b"GET /healthz HTTP/1.1\r\nhost: 127.0.0.1\r\n");
        let half_body = exchange(&addr, b"POST /v1/analyze HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: application/json\r\ncontent-length: 100\r\n\r\n{\"design\":");
        (over, closed, half_head, half_body)
    })
    .await
    .unwrap();
    let (over, closed, half_head, half_body) = answers;
    assert_eq!(status_line(&over), 503, "{over}");
    assert!(over.contains("\"code\":\"busy\""), "{over}");
    assert_eq!(closed, [true; 4], "idle connections are closed");
    assert!(half_head.is_empty() || status_line(&half_head) == 408, "{half_head}");
    assert_eq!(status_line(&half_body), 408, "{half_body}");
    assert_eq!(s.get("/healthz").await.0, StatusCode::OK, "the closed connections freed their places");
    s.server.stop().await;

    // Twenty clients sending headers slowly do not hold the server's stop.
    let s = start("slow-stop", |_| {}).await;
    let mut slow = Vec::new();
    for _ in 0..20 {
        let mut t = TcpStream::connect(&s.addr).unwrap();
        t.write_all(b"GET /healthz HTTP/1.1\r\nhost: 127.").unwrap();
        slow.push(t);
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    let t0 = Instant::now();
    s.server.stop().await;
    assert!(t0.elapsed() < wall(5), "stopping took {:?}", t0.elapsed());
}

/// A connection that sends nothing, one byte, or half its headers is closed at the header
/// timeout (2 s here), not at the idle one (20 s): it was held for the idle one.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_slow_to_send_its_headers_is_closed_at_the_header_timeout() {
    let s = start("header-timeout", |c| {
        c.header_timeout = Duration::from_secs(2);
        c.idle_timeout = Duration::from_secs(20);
    })
    .await;
    let addr = s.addr.clone();
    let sent: [&'static [u8]; 3] = [b"", b"G", b"GET /healthz HTTP/1.1\r\nhost: 127.0.0.1\r\n"];
    let held = tokio::task::spawn_blocking(move || {
        sent.map(|bytes| {
            let mut t = TcpStream::connect(&addr).unwrap();
            t.write_all(bytes).unwrap();
            t.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
            let t0 = std::time::Instant::now();
            let mut b = Vec::new();
            let _ = t.read_to_end(&mut b);
            t0.elapsed()
        })
    })
    .await
    .unwrap();
    for (case, held) in ["nothing", "one byte", "half a header"].into_iter().zip(held) {
        assert!(held < Duration::from_secs(10), "{case}: held {held:?}");
    }
    s.server.stop().await;
}

/// A chunked body is refused at once (411), JSON as every error: one announcing 3 MiB and
/// sending a byte was held till the 30 s body timeout.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_chunked_body_is_refused_at_once() {
    let s = start("chunked", |_| {}).await;
    let addr = s.addr.clone();
    let t0 = Instant::now();
    let answer = tokio::task::spawn_blocking(move || {
        exchange(&addr, b"POST /v1/analyze HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: application/json\r\ntransfer-encoding: chunked\r\n\r\n300000\r\n{")
    })
    .await
    .unwrap();
    assert_eq!(status_line(&answer), 411, "{answer}");
    assert!(answer.contains("\"code\":\"length_required\""), "{answer}");
    assert!(t0.elapsed() < wall(20), "held {:?}, as if till the body timeout", t0.elapsed());
    s.server.stop().await;
}

/// Issue 32 §10: what hyper refuses itself (a bad or repeated Content-Length, HTTP/0.9, a URI
/// or headers too long) is answered in the JSON error form too, and the connection closed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn requests_hyper_cannot_parse_get_the_json_error_form() {
    let s = start("unparsable", |_| {}).await;
    let addr = s.addr.clone();
    let answers = tokio::task::spawn_blocking(move || {
        let get = |extra: &str| format!("GET /healthz HTTP/1.1\r\nhost: 127.0.0.1\r\n{extra}\r\n").into_bytes();
        [
            (get("content-length: x\r\n"), 400, "bad_request"),
            (get("content-length: 1\r\ncontent-length: 2\r\n"), 400, "bad_request"),
            (b"GET /\r\n\r\n".to_vec(), 400, "bad_request"),
            (format!("GET /{} HTTP/1.1\r\nhost: 127.0.0.1\r\n\r\n", "a".repeat(70_000)).into_bytes(), 414, "too_large"),
            (get(&format!("x-big: {}\r\n", "a".repeat(500_000))), 431, "too_large"),
        ]
        .map(|(request, status, code)| (exchange(&addr, &request), status, code))
    })
    .await
    .unwrap();
    for (answer, status, code) in answers {
        assert_eq!(status_line(&answer), status, "{answer}");
        let (head, body) = answer.split_once("\r\n\r\n").unwrap();
        assert!(head.contains("content-type: application/json") && head.contains("connection: close"), "{head}");
        let doc: Value = serde_json::from_str(body).unwrap();
        assert_eq!(doc["error"]["code"], code, "{answer}");
    }
    assert_eq!(s.get("/healthz").await.0, StatusCode::OK, "the app's answers are its own");
    s.server.stop().await;
}

/// Item 4: a body not declared JSON is 415 (what a `no-cors` fetch sends), a foreign Origin or
/// another page's request (Sec-Fetch-Site) is 403, and on loopback only a loopback Host (or one given with --allow-host) is answered.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cross_site_requests_cannot_start_work() {
    let s = start("cross-site", |c| c.allow_hosts = vec!["crawler.lan".into()]).await;
    // No other site may frame the page.
    let page = s.http.get(format!("{}/", s.url)).send().await.unwrap();
    assert_eq!(
        (
            page.headers()["x-frame-options"].to_str().unwrap(),
            page.headers()["content-security-policy"].to_str().unwrap()
        ),
        ("DENY", "frame-ancestors 'none'")
    );
    let body = json!({"design": design_iii()}).to_string();
    let url = format!("{}/v1/analyze", s.url);
    let (status, doc) = s.send(s.http.post(&url).body(body.clone())).await;
    assert_eq!(
        (status, doc["error"]["code"].as_str()),
        (StatusCode::UNSUPPORTED_MEDIA_TYPE, Some("unsupported_media_type"))
    );
    let (status, _) = s.send(s.http.post(&url).header("content-type", "text/plain").body(body.clone())).await;
    assert_eq!(status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    for origin in ["https://evil.example", "null", "http://127.0.0.1:1"] {
        let (status, doc) = s
            .send(
                s.http
                    .post(&url)
                    .header("content-type", "application/json")
                    .header("origin", origin)
                    .body(body.clone()),
            )
            .await;
        assert_eq!((status, doc["error"]["code"].as_str()), (StatusCode::FORBIDDEN, Some("forbidden")), "{origin}");
    }
    let (status, _) = s
        .send(
            s.http
                .post(&url)
                .header("content-type", "application/json")
                .header("origin", s.url.clone())
                .body(body.clone()),
        )
        .await;
    assert_eq!(status, StatusCode::OK, "the page's own origin");
    // Another page's `<img>` or script, cross-site or of another port (same-site), may not
    // probe which ids exist; the page's own requests, and a link typed in, are answered.
    let svg = format!("{}/v1/jobs/0000000000000000/path.svg", s.url);
    for (made_by, code) in [("cross-site", 403), ("same-site", 403), ("same-origin", 404), ("none", 404)] {
        let (status, _) = s.send(s.http.get(&svg).header("sec-fetch-site", made_by)).await;
        assert_eq!(status.as_u16(), code, "Sec-Fetch-Site: {made_by}");
    }
    let page = s.http.get(format!("{}/", s.url)).header("sec-fetch-site", "cross-site").send().await.unwrap();
    assert_eq!(page.status(), StatusCode::OK, "a link from another site opens the page");
    let addr = s.addr.clone();
    let hosts = tokio::task::spawn_blocking(move || {
        ["evil.example", "localhost:8080", "crawler.lan", "[::1]:1"].map(|h| {
            status_line(&exchange(
                &addr,
                format!("GET /healthz HTTP/1.1\r\nhost: {h}\r\nconnection: close\r\n\r\n").as_bytes(),
            ))
        })
    })
    .await
    .unwrap();
    assert_eq!(hosts, [403, 200, 200, 200], "a DNS-rebound name is refused");
    s.server.stop().await;
}

/// Item 5: the default cap is the paper's grid, and passing it names the grid as a whole.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_default_sweep_cap_is_the_paper_grid_and_names_the_grid() {
    let s = start("sweep-cap", |_| {}).await;
    assert_eq!(Config::new("x".into()).max_sweep_designs, 2_211_840);
    let many: Vec<f64> = (0..100).map(|i| 10.0 + i as f64).collect();
    let grid = json!({"b": many, "h": many, "theta1": many, "theta2": many, "theta3": many, "theta_v": many, "x_v": many, "y_v": many});
    let (status, doc) = s.post("/v1/sweeps", &json!({"grid": grid})).await;
    assert_eq!((status, error_field(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, Some("grid")), "{doc}");
    assert!(doc["error"]["message"].as_str().unwrap().contains("2211840"), "{doc}");
    assert_eq!(s.get("/v1/sweeps").await.1["sweeps"], json!([]), "nothing started");
    s.server.stop().await;
}

/// Item 6 (and the sweep queries): every /v1 path and /metrics need the token; a sweep keeps
/// its counts as chunks commit, so a listing counts nothing; order=kappa_T, /latest,
/// classified=true.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_token_guards_v1_and_metrics_and_sweeps_keep_their_counts() {
    let s = start("guarded", |c| c.token = Some("tok".into())).await;
    for path in ["/v1/sweeps", "/v1/jobs", "/v1/sweeps/latest", "/metrics"] {
        assert_eq!(s.get(path).await.0, StatusCode::UNAUTHORIZED, "{path}");
    }
    for path in ["/", "/healthz", "/openapi.json"] {
        assert_eq!(s.get(path).await.0, StatusCode::OK, "{path}");
    }
    let auth = |r: reqwest::RequestBuilder| r.header("authorization", "BEARER tok");
    let grid = json!({"b": [90], "h": [90, 135], "theta1": [60, 140], "theta2": [40, 80], "theta3": [60], "theta_v": [10, 90, 170], "x_v": [27], "y_v": [36, 54]});
    let (status, started) =
        s.send(auth(s.http.post(format!("{}/v1/sweeps", s.url))).json(&json!({"grid": grid}))).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{started}");
    let t0 = Instant::now();
    let done = loop {
        let (_, doc) = s.send(auth(s.http.get(format!("{}/v1/sweeps/latest", s.url)))).await;
        if doc["status"] == "done" {
            break doc;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "{doc}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    assert_eq!(done["id"], started["id"]);
    let (_, page) =
        s.send(auth(s.http.get(format!("{}/v1/sweeps/latest/designs?order=kappa_T&limit=1000", s.url)))).await;
    let kappas: Vec<f64> =
        page["rows"].as_array().unwrap().iter().map(|r| r["kappa_T_deg"].as_f64().unwrap().abs()).collect();
    assert!(!kappas.is_empty() && kappas.windows(2).all(|w| w[0] <= w[1]), "{kappas:?}");
    let (_, page) =
        s.send(auth(s.http.get(format!("{}/v1/sweeps/latest/designs?classified=true&limit=1000", s.url)))).await;
    let rows = page["rows"].as_array().unwrap();
    assert!(
        rows.iter().all(|r| r["class"].is_string())
            && rows.len() as u64 == done["counts"]["classified"].as_u64().unwrap(),
        "{page}"
    );
    s.server.stop().await;

    // Counts kept with an unfinished sweep, chunk by chunk: what a recount finds.
    let store = origami_crawl::store::Store::open(s.db.path()).await.unwrap();
    let g: origami_crawl::sweep::Grid = serde_json::from_value(
        json!({"b": [90], "h": [90, 135], "theta1": [60, 100, 140], "theta2": [40, 80], "theta3": [60], "theta_v": [10, 90, 170], "x_v": [27], "y_v": [36, 54]}),
    )
    .unwrap();
    let plan = origami_crawl::sweep::Plan {
        chunk_size: 16,
        ..origami_crawl::sweep::Plan::new(g, origami_crawl::sweep::Shard::WHOLE)
    };
    let pool = std::sync::Arc::new(rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap());
    let options = origami_crawl::ModelOptions::default();
    let run = origami_crawl::jobs::sweep::run_sweep(&store, &plan, &options, pool, Some(2), |_, _| {}).await.unwrap();
    assert!(!run.complete);
    let info = store.sweep(run.summary.sweep_id).await.unwrap().unwrap();
    assert_eq!(info.counts, Some(store.counts(info.id).await.unwrap()));
    assert_eq!(info.counts.unwrap().designs, 32);
    // Item 13: a run marks its sweep beating as chunks commit (another process sees it running) and stops when it ends.
    assert!(!info.beating, "a run that ended beats no more");
    store.close().await;
}

/// Item 7: an array where the document says object is refused, at every depth.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn arrays_are_not_objects() {
    let s = start("arrays", |_| {}).await;
    let (status, doc) = s.post("/v1/analyze", &json!([[90, 135, 140, 100, 60, 60, 27, 36]])).await;
    assert_eq!((status, error_field(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, None), "{doc}");
    let (status, doc) = s.post("/v1/analyze", &json!({"design": [90, 135, 140, 100, 60, 60, 27, 36]})).await;
    assert_eq!((status, error_field(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, Some("design")), "{doc}");
    let (status, doc) = s.post("/v1/sweeps", &json!([])).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{doc}");
    assert_eq!(s.get("/v1/sweeps").await.1["sweeps"], json!([]), "no sweep started");
    s.server.stop().await;
}

/// Item 8: JSON syntax errors are 400 with line and column; schema errors 422 with the field.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn syntax_errors_are_syntax_and_schema_errors_name_the_field() {
    let s = start("syntax", |_| {}).await;
    let (status, doc) = s.post_raw("/v1/analyze", "{\"a\":1,}").await;
    assert_eq!((status, error_field(&doc)), (StatusCode::BAD_REQUEST, None), "{doc}");
    assert!(doc["error"]["message"].as_str().unwrap().contains("line 1 column 8"), "{doc}");
    let (status, doc) = s.post_raw("/v1/analyze", "{\"design\":{\"b\":1e309}}").await;
    assert_eq!((status, error_field(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, Some("design.b")), "{doc}");
    let (status, doc) = s.post_raw("/v1/analyze", "{\"design\":{\"b\":90},\"x\":1}").await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{doc}");
    s.server.stop().await;
}

/// Item 9: a long id is cut in the answer to DELETE, as in GET's.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_long_id_is_not_echoed_in_full() {
    let s = start("long-id", |_| {}).await;
    let id = "x".repeat(10_000);
    for req in [s.http.delete(format!("{}/v1/jobs/{id}", s.url)), s.http.get(format!("{}/v1/jobs/{id}", s.url))] {
        let (status, doc) = s.send(req).await;
        assert_eq!(status, StatusCode::NOT_FOUND);
        assert!(doc.to_string().len() < 200, "{doc}");
    }
    s.server.stop().await;
}

/// Item 10: a query parameter a path does not take is refused, on every path.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_query_parameters_are_refused_everywhere() {
    let s = start("query", |_| {}).await;
    for path in [
        "/healthz?x=1",
        "/openapi.json?x=1",
        "/?x=1",
        "/metrics?x=1",
        "/v1/sweeps?x=1",
        "/v1/jobs/0123456789abcdef?x=1",
        "/v1/designs/1?x=1",
    ] {
        let (status, doc) = s.get(path).await;
        assert_eq!((status, error_field(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, Some("x")), "{path}: {doc}");
    }
    let (status, doc) =
        s.send(s.http.post(format!("{}/v1/analyze?speed=3", s.url)).json(&json!({"design": design_iii()}))).await;
    assert_eq!((status, error_field(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, Some("speed")));
    assert_eq!(s.get("/v1/jobs?limit=1").await.0, StatusCode::OK, "known ones are read");
    s.server.stop().await;
}

fn cli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_origami-crawl")).args(args).output().unwrap()
}

fn tiny_grid(dir: &std::path::Path) -> String {
    let path = dir.join("grid.json");
    std::fs::write(
        &path,
        r#"{"b":[90],"h":[135],"theta1":[140],"theta2":[100],"theta3":[60],"theta_v":[60,90],"x_v":[27],"y_v":[36]}"#,
    )
    .unwrap();
    path.display().to_string()
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("origami-crawl-hardening-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Item 11: a WAL-mode database whose -shm cannot be made (read-only storage; here a
/// directory stands where the -shm file would be) is still queried, as immutable.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_wal_database_on_read_only_storage_can_be_queried() {
    let dir = temp_dir("wal");
    let db = dir.join("archive.db");
    let db_s = db.display().to_string();
    let out = cli(&["sweep", "--grid", &tiny_grid(&dir), "--db", &db_s]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let pool =
        sqlx::sqlite::SqlitePoolOptions::new().max_connections(1).connect(&format!("sqlite://{db_s}")).await.unwrap();
    sqlx::query("PRAGMA journal_mode = WAL").execute(&pool).await.unwrap();
    pool.close().await;
    let _ = std::fs::remove_file(dir.join("archive.db-wal"));
    let _ = std::fs::remove_file(dir.join("archive.db-shm"));
    std::fs::create_dir(dir.join("archive.db-shm")).unwrap();
    let out = cli(&["query", "--db", &db_s, "--limit", "1"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().count(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Item 12: --db naming a directory or a device is bad input (exit 2), said as such.
#[test]
fn a_db_that_is_a_directory_or_a_device_is_bad_input() {
    let dir = temp_dir("not-a-file");
    let grid = tiny_grid(&dir);
    for (db, says) in [(dir.display().to_string(), "is a directory"), ("/dev/zero".to_string(), "not a regular file")] {
        for args in [vec!["sweep", "--grid", &grid, "--db", &db], vec!["serve", "--db", &db, "--addr", "127.0.0.1:0"]] {
            let out = cli(&args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
            assert!(stderr.contains(says) && !stderr.contains("disk I/O"), "{args:?}: {stderr}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Item 13: a blank token is refused; the scheme's name is case-insensitive; no "(os error
/// N)"; `--open` without a browser says so; the job error's words are in the queue's unit tests.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn smaller_ones() {
    for token in [" ", "two words"] {
        let out = cli(&["serve", "--token", token, "--addr", "127.0.0.1:0"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains("--token"), "{stderr}");
    }
    let s = start("bearer", |c| c.token = Some("tok".into())).await;
    for scheme in ["Bearer", "bearer", "BEARER"] {
        let (status, _) =
            s.send(s.http.get(format!("{}/v1/jobs", s.url)).header("authorization", format!("{scheme} tok"))).await;
        assert_eq!(status, StatusCode::OK, "{scheme}");
    }
    // The port is taken: the message has no OS error number.
    let dir = temp_dir("smaller");
    let db = dir.join("s.db").display().to_string();
    let out = cli(&["serve", "--db", &db, "--addr", &s.addr]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(3) && stderr.contains("cannot listen") && !stderr.contains("os error"),
        "{stderr}"
    );
    s.server.stop().await;

    // --open where the opener fails: said, with the address.
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let opener = bin.join("xdg-open");
    std::fs::write(&opener, "#!/bin/sh\nexit 3\n").unwrap();
    std::fs::set_permissions(&opener, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let mut child = Command::new(env!("CARGO_BIN_EXE_origami-crawl"))
        .args(["serve", "--db", &db, "--addr", "127.0.0.1:0", "--open"])
        .env("PATH", path)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let said = tokio::task::spawn_blocking(move || {
        let mut text = String::new();
        let mut buf = [0u8; 512];
        let t0 = Instant::now();
        while !text.contains("by hand") && t0.elapsed() < Duration::from_secs(30) {
            match stderr.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => text.push_str(&String::from_utf8_lossy(&buf[..n])),
            }
        }
        text
    })
    .await
    .unwrap();
    let _ = child.kill();
    let _ = child.wait();
    assert!(said.contains("--open: xdg-open failed") && said.contains("by hand"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Mirror pairs: a design and its mirror image (θ1' = θ4, θ2' = θ3, θ3' = θ2, θv' = 180° − θv,
/// x_v' = b − x_v) move the same, mirrored (the same L and |κ_T|); each row names its pair, and distinct=true keeps one
/// of each.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mirror_pairs_are_marked_and_distinct_keeps_one_of_each() {
    let s = start("mirror", |c| c.workers = 2).await;
    let grid = json!({"b": [90], "h": [135], "theta1": [100, 130], "theta2": [60, 70], "theta3": [60, 70], "theta_v": [10, 170], "x_v": [27, 63], "y_v": [36]});
    let (status, started) = s.post("/v1/sweeps", &json!({"grid": grid})).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{started}");
    let t0 = Instant::now();
    while s.get("/v1/sweeps/latest").await.1["status"] != "done" {
        assert!(t0.elapsed() < Duration::from_secs(120));
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let (_, all) = s.get("/v1/sweeps/latest/designs?limit=1000").await;
    let rows = all["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 32);
    let by_id: std::collections::HashMap<i64, &Value> = rows.iter().map(|r| (r["id"].as_i64().unwrap(), r)).collect();
    let mut paired = 0;
    for r in rows {
        let Some(m) = r["mirror_id"].as_i64() else { continue };
        paired += 1;
        let m = by_id[&m];
        assert_eq!(m["mirror_id"], r["id"], "a pair both ways");
        let (d, e) = (&r["design"], &m["design"]);
        assert_eq!(e["theta2"], d["theta3"]);
        assert_eq!(r["valid"], m["valid"]);
        if let (Some(a), Some(b)) = (r["L_mm"].as_f64(), m["L_mm"].as_f64()) {
            assert!((a - b).abs() <= 1e-6 * a.abs().max(1.0), "same path length: {a} vs {b}");
            let (ka, kb) = (r["kappa_T_deg"].as_f64().unwrap().abs(), m["kappa_T_deg"].as_f64().unwrap().abs());
            assert!((ka - kb).abs() <= 1e-6 * ka.max(1.0), "as much turning: {ka} vs {kb}");
        }
    }
    assert!(paired >= 2, "the grid holds mirror pairs");
    let (_, distinct) = s.get("/v1/sweeps/latest/designs?limit=1000&distinct=true").await;
    assert_eq!(distinct["rows"].as_array().unwrap().len(), 32 - paired / 2);
    s.server.stop().await;
}

/// A closed-loop run is a queued job: a server stopped with one waiting queues it again at the
/// next start, and there it runs as a closed-loop run (its result the two loops), not as the
/// search its row also holds.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_closed_loop_run_left_queued_runs_after_a_restart() {
    let s = start("track-restart", |_| {}).await;
    let job: Value = serde_json::from_str(&std::fs::read_to_string("examples/jobs/short-line.json").unwrap()).unwrap();
    let (status, done) = s.post("/v1/jobs?wait=60", &job).await;
    assert_eq!((status, &done["status"]), (StatusCode::OK, &json!("done")), "{done}");
    let id = done["id"].as_str().unwrap().to_string();
    // The one worker busy with a search that does not end, the run waits behind it.
    let endless = json!({"target": {"points": [[0, 0], [300, 0], [300, 300]]}, "tolerance_mm": 0.01, "seed": 5,
        "budget": {"evaluations": 200000, "seconds": 600}});
    let (_, busy) = s.post("/v1/jobs", &endless).await;
    let busy = busy["id"].as_str().unwrap().to_string();
    let (status, run) =
        s.post(&format!("/v1/jobs/{id}/track"), &json!({"friction_ratio": 0.9, "replan_seconds": 0.5})).await;
    assert_eq!((status, &run["status"]), (StatusCode::ACCEPTED, &json!("queued")), "{run}");
    let run_id = run["id"].as_str().unwrap().to_string();
    s.server.stop().await;

    let s = start_on(s.db, |_| {}).await;
    s.delete(&format!("/v1/jobs/{busy}")).await;
    let ran = s.until(&run_id, wall(120), |d| d["status"] == "done").await;
    assert_eq!((&ran["parent"], &ran["track"]["friction_ratio"]), (&json!(id), &json!(0.9)), "{ran}");
    assert!(ran["result"]["closed_loop"].as_array().is_some_and(|p| p.len() > 1), "{ran}");
    assert!(ran["result"]["schedule"].is_null(), "it ran as a search: {ran}");
    s.stop().await;
}
