//! The HTTP service against a real server on 127.0.0.1 (a free port, a fresh database):
//! every endpoint and every error class, a job's lifecycle with cancel, the cached repost,
//! pagination, the 429 path, the token, sweeps, the committed OpenAPI document, and restart
//! recovery after the process is killed mid-job. Nothing here talks to any other address.

mod common;
use common::server::{self, Running, status_json};
use common::{TempDb, wall};
use origami_crawl::http::{Config, Server};
use origami_crawl::inverse::Job;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::io::BufRead;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A server in this process with two workers.
async fn start(tag: &str, configure: impl FnOnce(&mut Config)) -> Running {
    server::start_on(TempDb::new(tag), 2, configure).await
}

fn error_of(body: &Value) -> (&str, Option<&str>) {
    let e = &body["error"];
    assert!(e["message"].as_str().is_some_and(|m| !m.is_empty()), "{body}");
    (e["code"].as_str().unwrap_or_else(|| panic!("not an error: {body}")), e["field"].as_str())
}

fn design_iii() -> Value {
    serde_json::from_str(&std::fs::read_to_string("examples/design-iii.json").unwrap()).unwrap()
}

/// A job whose tolerance no design meets: it runs its whole evaluation budget, about a
/// millisecond an evaluation.
fn endless_job(evaluations: u64, seed: u64) -> Value {
    json!({"target":{"points":[[0,0],[100,0],[100,8]]},"tolerance_mm":0.01,"seed":seed,"max_segments":2,"max_cycles":30,"budget":{"evaluations":evaluations,"seconds":600}})
}

/// A request written by hand (a body that is too large, declared or streamed): the status of
/// the answer. Write errors are ignored: the server may stop reading once it has answered.
fn raw_status(addr: &str, head: &str, body: &[u8]) -> u16 {
    use std::io::{Read, Write};
    let mut tcp = std::net::TcpStream::connect(addr).unwrap();
    tcp.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let _ = tcp.write_all(head.as_bytes()).and_then(|()| tcp.write_all(body));
    let mut answer = Vec::new();
    let _ = tcp.read_to_end(&mut answer);
    let text = String::from_utf8_lossy(&answer);
    text.split(' ').nth(1).and_then(|s| s.parse().ok()).unwrap_or_else(|| panic!("no answer: {text:.200}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn simulate_and_analyze_answer_the_cli_documents_and_every_error_class() {
    let s = start("model", |_| {}).await;
    let schedule = json!({"segments":[{"beta_min":157,"beta_max":163,"cycles":10}]});
    let (status, doc) = s.post("/v1/simulate", &json!({"design": design_iii(), "schedule": schedule})).await;
    assert_eq!(status, StatusCode::OK, "{doc}");
    assert_eq!(doc["summary"]["cycles"], 10);
    assert!(doc.get("steps").is_none() && doc.get("panels").is_none());
    // The same document the CLI prints.
    let cli = Command::new(env!("CARGO_BIN_EXE_origami-crawl"))
        .args(["simulate", "--design", "examples/design-iii.json", "--schedule", "-"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .and_then(|mut c| {
            use std::io::Write;
            c.stdin.take().unwrap().write_all(schedule.to_string().as_bytes())?;
            c.wait_with_output()
        })
        .unwrap();
    assert_eq!(serde_json::from_slice::<Value>(&cli.stdout).unwrap(), doc);

    let (status, doc) =
        s.post("/v1/simulate", &json!({"design": design_iii(), "schedule": {"segments":[{"beta_min":157,"beta_max":163,"cycles":1}]}, "steps": true, "points": true})).await;
    assert_eq!(status, StatusCode::OK);
    assert!(doc["steps"][0]["points"]["K_TL"].as_array().is_some_and(|p| p.len() == 3), "{}", doc["steps"][0]);
    // With the points, the flat sheet's four panels as polygons of their names, each from V.
    let panels = doc["panels"].as_array().unwrap_or_else(|| panic!("no panels: {}", doc["panels"]));
    assert_eq!(panels.len(), 4);
    for panel in panels {
        let names: Vec<&str> = panel.as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
        assert!(
            names.len() >= 3 && names[0] == "V" && names.iter().all(|n| doc["steps"][0]["points"].get(n).is_some()),
            "{panel}"
        );
    }

    let (status, doc) =
        s.post("/v1/analyze", &json!({"design": design_iii(), "options": {"anchor_rule": "max_friction"}})).await;
    assert_eq!(status, StatusCode::OK, "{doc}");
    assert_eq!(doc["options"]["anchor_rule"], "max_friction");
    assert!(doc["modes"].is_array() && doc["valid"].is_boolean());

    // 422, the field named.
    let mut bad_design = design_iii();
    bad_design["theta2"] = json!(200);
    let cases = [
        (json!({"design": bad_design, "schedule": schedule}), "design.theta2"),
        (json!({"design": design_iii(), "schedule": schedule, "speed": 3}), "speed"),
        (json!({"design": design_iii()}), "schedule"),
        (
            json!({"design": design_iii(), "schedule": {"segments":[{"beta_min":163,"beta_max":157,"cycles":1}]}}),
            "schedule.segments[0].beta_min",
        ),
        (
            json!({"design": design_iii(), "schedule": {"segments":[{"beta_min":157,"beta_max":163,"cycles":10001}]}}),
            "schedule.segments",
        ),
        (
            json!({"design": design_iii(), "schedule": {"segments":[{"beta_min":0,"beta_max":180,"cycles":5000}]}}),
            "schedule.segments",
        ),
        (
            json!({"design": design_iii(), "schedule": {"segments":[{"beta_min":120,"beta_max":180,"cycles":1000}]}, "steps": true}),
            "schedule.segments",
        ),
        (json!({"design": design_iii(), "schedule": schedule, "points": true}), "points"),
        (json!({"design": design_iii(), "schedule": schedule, "options": {"step_deg": 0}}), "options.step_deg"),
    ];
    for (body, field) in cases {
        let (status, doc) = s.post("/v1/simulate", &body).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}: {doc}");
        assert_eq!(error_of(&doc), ("invalid", Some(field)), "{body}");
    }
    let (status, doc) = s.post("/v1/analyze", &json!({"design": {"b": 90}})).await;
    assert_eq!((status, error_of(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some("design.h"))));

    // 400: not JSON; 415: not sent as JSON.
    for (body, kind, code) in [
        ("{\"design\":", "application/json", 400),
        ("", "application/json", 400),
        ("{}", "text/plain", 415),
        ("[1,2", "application/json", 400),
    ] {
        let r =
            s.http.post(format!("{}/v1/analyze", s.url)).header("content-type", kind).body(body).send().await.unwrap();
        let (status, doc) = status_json(r).await;
        assert_eq!(
            (status.as_u16(), error_of(&doc).0),
            (code, if code == 400 { "bad_request" } else { "unsupported_media_type" }),
            "{body:?} as {kind}"
        );
    }
    // 400 too for text that is not JSON's: a byte that is not UTF-8, a lone surrogate.
    let bad_text: [&[u8]; 2] = [b"{\"design\": {\"b\": \"\xff\"}}", br#"{"design": {"b": "\ud800"}}"#];
    for body in bad_text {
        let r = s
            .http
            .post(format!("{}/v1/analyze", s.url))
            .header("content-type", "application/json")
            .body(body.to_vec())
            .send()
            .await
            .unwrap();
        let (status, doc) = status_json(r).await;
        assert_eq!(
            (status.as_u16(), error_of(&doc).0),
            (400, "bad_request"),
            "{}: {doc}",
            String::from_utf8_lossy(body)
        );
    }
    // 413 over 2 MiB declared; 411 for any body streamed in chunks, whose size is not known.
    let addr = s.url.trim_start_matches("http://").to_string();
    let declared = format!(
        "POST /v1/analyze HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n\r\n",
        3 << 20
    );
    let streamed = "POST /v1/analyze HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: application/json\r\ntransfer-encoding: chunked\r\nconnection: close\r\n\r\n";
    let chunk = [format!("{:x}\r\n", 3 << 20).into_bytes(), vec![b' '; 3 << 20], b"\r\n0\r\n\r\n".to_vec()].concat();
    let (a, b) =
        tokio::task::spawn_blocking(move || (raw_status(&addr, &declared, b"{}"), raw_status(&addr, streamed, &chunk)))
            .await
            .unwrap();
    assert_eq!((a, b), (413, 411));
    let padded = format!("{{\"design\":{},\"pad\":\"{}\"}}", design_iii(), "x".repeat((2 << 20) - 200));
    let (status, doc) = s.post("/v1/analyze", &serde_json::from_str(&padded).unwrap()).await;
    assert_eq!(
        (status, error_of(&doc)),
        (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some("pad"))),
        "just under 2 MiB is read"
    );
    // 404 and 405, in the same form; 405 with Allow.
    let (status, doc) = s.get("/v1/nothing").await;
    assert_eq!((status, error_of(&doc).0), (StatusCode::NOT_FOUND, "not_found"));
    let r = s.http.get(format!("{}/v1/simulate", s.url)).send().await.unwrap();
    assert_eq!(r.headers()["allow"], "POST");
    let (status, doc) = status_json(r).await;
    assert_eq!((status, error_of(&doc).0), (StatusCode::METHOD_NOT_ALLOWED, "method_not_allowed"));

    // Health, metrics by route, the page.
    let (status, doc) = s.get("/healthz").await;
    assert_eq!((status, doc["status"].as_str()), (StatusCode::OK, Some("ok")));
    let metrics = s.http.get(format!("{}/metrics", s.url)).send().await.unwrap().text().await.unwrap();
    for line in [
        "origami_crawl_http_requests_total{method=\"POST\",route=\"/v1/simulate\",status=\"200\"} 2",
        "origami_crawl_http_request_duration_seconds_count{method=\"POST\",route=\"/v1/analyze\"}",
        "origami_crawl_queue_depth 0",
        "origami_crawl_jobs{status=\"done\"} 0",
        "origami_crawl_workers_busy 0",
    ] {
        assert!(metrics.contains(line), "{line} not in\n{metrics}");
    }
    let page = s.http.get(format!("{}/", s.url)).send().await.unwrap();
    assert!(page.headers()["content-type"].to_str().unwrap().starts_with("text/html"));
    let mut whole = page.text().await.unwrap();
    for (_, module) in page_modules(&s, &whole).await {
        whole.push_str(&module);
    }
    page_calls_only_the_api(&whole);
    s.stop().await;
}

/// Every module of the page's script, by name with its text: those the page loads and those
/// they import, each served as JavaScript (a module of another type would not run).
async fn page_modules(s: &Running, page: &str) -> Vec<(String, String)> {
    // What follows `"/js/` in the page and `'./` in a module, up to the closing quote.
    let names = |text: &str, opening: &str, close: char| -> Vec<String> {
        text.match_indices(opening)
            .filter_map(|(at, _)| text[at + opening.len()..].split(close).next().map(str::to_string))
            .collect()
    };
    let mut todo = names(page, "\"/js/", '"');
    assert!(!todo.is_empty(), "the page loads no module");
    let mut modules: Vec<(String, String)> = Vec::new();
    while let Some(name) = todo.pop() {
        if modules.iter().any(|(n, _)| *n == name) {
            continue;
        }
        let r = s.http.get(format!("{}/js/{name}", s.url)).send().await.unwrap();
        assert_eq!(r.status(), StatusCode::OK, "/js/{name}");
        let content_type = r.headers()["content-type"].to_str().unwrap().to_string();
        assert_eq!(content_type, "text/javascript; charset=utf-8", "/js/{name}");
        assert_eq!(r.headers()["cache-control"], "no-cache", "/js/{name}");
        let text = r.text().await.unwrap();
        todo.extend(names(&text, "'./", '\''));
        modules.push((name, text));
    }
    modules
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_loads_its_modules_from_the_binary_without_the_token() {
    let s = start("modules", |c| c.token = Some("s3cret".into())).await;
    let page = s.http.get(format!("{}/", s.url)).send().await.unwrap().text().await.unwrap();
    assert!(page.contains("<script type=\"module\" src=\"/js/start.js\"></script>"), "{page}");
    let mut served: Vec<String> = page_modules(&s, &page).await.into_iter().map(|(name, _)| name).collect();
    served.sort();
    // Every file of the page's script is reached from the page, and nothing else is.
    let mut files: Vec<String> =
        std::fs::read_dir("src/http/page/js").unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    files.sort();
    assert_eq!(served, files);
    for path in ["/js/nope.js", "/js/", "/js/start.js/x", "/js/..%2Fpage.rs"] {
        let (status, doc) = s.get(path).await;
        assert_eq!((status, error_of(&doc).0), (StatusCode::NOT_FOUND, "not_found"), "{path}");
    }
    // They are the page's, not the API's.
    let (_, doc) = s.get("/openapi.json").await;
    assert!(doc["paths"].as_object().unwrap().keys().all(|p| !p.starts_with("/js")), "{doc}");
    s.stop().await;
}

/// The page works offline: nothing from another origin, and every path it names is the
/// public API's (or the API's document, linked), or one of its own modules.
fn page_calls_only_the_api(page: &str) {
    assert!(page.starts_with("<!doctype html>"), "{}", &page[..100.min(page.len())]);
    for absolute in ["http://", "https://", "\"//", "'//", "`//", "url("] {
        assert!(!page.contains(absolute), "the page names {absolute}");
    }
    let mut paths = 0;
    for quote in ['"', '\'', '`'] {
        for (at, _) in page.match_indices(&format!("{quote}/")) {
            let rest = &page[at + 1..];
            assert!(
                rest.starts_with("/v1/") || rest.starts_with("/openapi.json") || rest.starts_with("/js/"),
                "the page names {}",
                &rest[..40.min(rest.len())]
            );
            paths += 1;
        }
    }
    assert!(paths >= 5, "the page names only {paths} paths");
    for used in ["/v1/jobs", "/v1/simulate", "/v1/sweeps", "/v1/designs/"] {
        assert!(page.contains(used), "the page never calls {used}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_runs_shows_progress_keeps_its_files_and_is_answered_from_the_cache() {
    let s = start("lifecycle", |c| c.workers = 1).await;
    let job = endless_job(2000, 1);
    let (status, queued) = s.post("/v1/jobs", &job).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{queued}");
    let id = queued["id"].as_str().unwrap().to_string();
    assert!(["queued", "running"].contains(&queued["status"].as_str().unwrap()));
    let running = s
        .until(&id, Duration::from_secs(30), |j| {
            j["status"] == "running" && j["progress"]["evaluations"].as_u64().is_some_and(|n| n > 0)
        })
        .await;
    assert!(running["result"].is_null() && running["started_at"].is_string());
    // No files before there is a result.
    let (status, doc) = s.get(&format!("/v1/jobs/{id}/path.svg")).await;
    assert_eq!((status, error_of(&doc).0), (StatusCode::CONFLICT, "conflict"));
    // The same job again, while it runs, is that job.
    let (status, again) = s.post("/v1/jobs", &job).await;
    assert_eq!((status, again["id"].as_str()), (StatusCode::ACCEPTED, Some(id.as_str())));

    let done = s.until(&id, Duration::from_secs(60), |j| j["status"] == "done").await;
    let result = &done["result"];
    assert_eq!(result["ending"], "evaluations");
    assert_eq!(done["progress"]["evaluations"], result["evaluations"]);
    assert!(result["design"]["theta1"].is_number() && result["schedule"]["segments"].is_array());
    assert_eq!(done["job"]["seed"], 1);
    for (file, kind) in
        [("path.svg", "image/svg+xml"), ("pattern.svg", "image/svg+xml"), ("design.fold", "application/json")]
    {
        let r = s.http.get(format!("{}/v1/jobs/{id}/{file}", s.url)).send().await.unwrap();
        assert_eq!((r.status(), r.headers()["content-type"].to_str().unwrap()), (StatusCode::OK, kind), "{file}");
        let text = r.text().await.unwrap();
        if kind == "image/svg+xml" {
            assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{file}");
        } else {
            let fold: Value = serde_json::from_str(&text).unwrap();
            assert_eq!(fold["file_spec"], 1.2);
        }
    }

    // Posted again when done: the cached result at once, the same job.
    let (status, cached) = s.post("/v1/jobs?wait=5", &job).await;
    assert_eq!((status, cached["id"].as_str(), &cached["cached"]), (StatusCode::OK, Some(id.as_str()), &json!(true)));
    assert_eq!(cached["result"]["cached"], true);
    assert_eq!(cached["result"]["design"], result["design"]);

    // ?wait returns the result when the job finishes in time.
    let (status, waited) = s.post("/v1/jobs?wait=60", &endless_job(300, 2)).await;
    assert_eq!((status, waited["status"].as_str()), (StatusCode::OK, Some("done")), "{waited}");
    assert!(waited["result"]["design"].is_object());
    let (status, doc) = s.post("/v1/jobs?wait=61", &endless_job(300, 3)).await;
    assert_eq!((status, error_of(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some("wait"))));

    // Listing, newest first, by cursor.
    let (_, third) = s.post("/v1/jobs?wait=60", &endless_job(300, 4)).await;
    let mut seen = Vec::new();
    let mut path = "/v1/jobs?limit=1".to_string();
    loop {
        let (status, page) = s.get(&path).await;
        assert_eq!(status, StatusCode::OK, "{page}");
        let jobs = page["jobs"].as_array().unwrap();
        assert_eq!(jobs.len(), 1);
        assert!(jobs[0].get("result").is_none() && jobs[0].get("job").is_none(), "listings carry summaries");
        seen.push(jobs[0]["id"].as_str().unwrap().to_string());
        match page["next_cursor"].as_str() {
            Some(c) => path = format!("/v1/jobs?limit=1&cursor={c}"),
            None => break,
        }
    }
    assert_eq!(seen, [third["id"].as_str().unwrap(), waited["id"].as_str().unwrap(), id.as_str()]);
    let (_, page) = s.get("/v1/jobs?status=done&limit=2").await;
    assert_eq!(page["jobs"].as_array().unwrap().len(), 2);
    for (query, field) in [
        ("limit=0", "limit"),
        ("limit=1001", "limit"),
        ("status=finished", "status"),
        ("cursor=nope", "cursor"),
        ("colour=red", "colour"),
    ] {
        let (status, doc) = s.get(&format!("/v1/jobs?{query}")).await;
        assert_eq!((status, error_of(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some(field))), "{query}");
    }
    let (status, doc) = s.get("/v1/jobs?limit=%ZZ").await;
    assert_eq!((status, error_of(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some("limit"))));

    // Bad jobs are 422 with the field; unknown ones 404; a done one cannot be cancelled.
    for (body, field) in [
        (json!({"target":{"points":[[0,0]]},"tolerance_mm":5}), "target.points"),
        (json!({"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"budget":{"seconds":601}}), "budget.seconds"),
        (
            json!({"target":{"points":[[0,0],[100,0]]},"tolerance_mm":5,"budget":{"evaluations":10000001}}),
            "budget.evaluations",
        ),
        (json!({"target":{"points":[[0,0],[100,0]]}}), "tolerance_mm"),
    ] {
        let (status, doc) = s.post("/v1/jobs", &body).await;
        assert_eq!((status, error_of(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some(field))), "{body}");
    }
    let points: Vec<[f64; 2]> = (0..1001).map(|i| [i as f64 * 0.1, 0.0]).collect();
    let (status, doc) = s.post("/v1/jobs", &json!({"target":{"points":points},"tolerance_mm":5})).await;
    assert_eq!((status, error_of(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some("target.points"))));
    for path in ["/v1/jobs/0123456789abcdef", "/v1/jobs/0123456789abcdef/pattern.svg", "/v1/jobs/x/design.fold"] {
        let (status, doc) = s.get(path).await;
        assert_eq!((status, error_of(&doc).0), (StatusCode::NOT_FOUND, "not_found"), "{path}");
    }
    let (status, doc) = s.delete(&format!("/v1/jobs/{id}")).await;
    assert_eq!((status, error_of(&doc).0), (StatusCode::CONFLICT, "conflict"));
    let (status, _) = s.delete("/v1/jobs/0123456789abcdef").await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_ends_a_running_job_at_once_and_a_queued_one_without_running_it() {
    let s = start("cancel", |c| c.workers = 1).await;
    let (_, first) = s.post("/v1/jobs", &endless_job(10_000_000, 1)).await;
    let first = first["id"].as_str().unwrap().to_string();
    let (_, second) = s.post("/v1/jobs", &endless_job(10_000_000, 2)).await;
    let second = second["id"].as_str().unwrap().to_string();
    let running = s
        .until(&first, Duration::from_secs(30), |j| {
            j["status"] == "running" && j["progress"]["evaluations"].as_u64().is_some_and(|n| n > 0)
        })
        .await;
    let (_, queued) = s.get(&format!("/v1/jobs/{second}")).await;
    assert_eq!(queued["status"], "queued");
    // Its clock moves at every look, between the search's own reports too (issue 33: it stood
    // at 4.53 s for 7 s of a long check).
    let elapsed = |j: &Value| j["progress"]["elapsed_s"].as_f64().unwrap();
    tokio::time::sleep(Duration::from_millis(1200)).await;
    let (_, later) = s.get(&format!("/v1/jobs/{first}")).await;
    assert!(elapsed(&later) >= elapsed(&running) + 1.0, "{} then {}", running["progress"], later["progress"]);

    let (status, cancelled) = s.delete(&format!("/v1/jobs/{second}")).await;
    assert_eq!(
        (status, cancelled["status"].as_str(), cancelled["started_at"].is_null()),
        (StatusCode::OK, Some("cancelled"), true)
    );
    let t0 = Instant::now();
    let (status, cancelled) = s.delete(&format!("/v1/jobs/{first}")).await;
    assert!(t0.elapsed() < wall(5), "cancel took {:?}", t0.elapsed());
    assert_eq!((status, cancelled["status"].as_str()), (StatusCode::OK, Some("cancelled")), "{cancelled}");
    if !cancelled["result"].is_null() {
        assert_eq!(cancelled["result"]["ending"], "cancelled");
    }
    // Again: no error. A cancelled job's answer is not cached: posting it again queues it anew.
    let (status, _) = s.delete(&format!("/v1/jobs/{first}")).await;
    assert_eq!(status, StatusCode::OK);
    let (status, again) = s.post("/v1/jobs", &endless_job(10_000_000, 1)).await;
    assert_eq!(status, StatusCode::ACCEPTED);
    assert_ne!(again["id"].as_str(), Some(first.as_str()));
    let (status, _) = s.delete(&format!("/v1/jobs/{}", again["id"].as_str().unwrap())).await;
    assert_eq!(status, StatusCode::OK);
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_queue_answers_429_while_health_and_lookups_stay_fast() {
    let s = start("full", |c| {
        c.workers = 1;
        c.queue = 1;
    })
    .await;
    let (_, running) = s.post("/v1/jobs", &endless_job(10_000_000, 1)).await;
    let running = running["id"].as_str().unwrap().to_string();
    s.until(&running, Duration::from_secs(30), |j| j["status"] == "running").await;
    let (status, queued) = s.post("/v1/jobs", &endless_job(10_000_000, 2)).await;
    assert_eq!((status, queued["status"].as_str()), (StatusCode::ACCEPTED, Some("queued")));
    let r = s.http.post(format!("{}/v1/jobs", s.url)).json(&endless_job(10_000_000, 3)).send().await.unwrap();
    let retry = r.headers().get("retry-after").map(|v| v.to_str().unwrap().to_string());
    let (status, doc) = status_json(r).await;
    assert_eq!((status, error_of(&doc).0), (StatusCode::TOO_MANY_REQUESTS, "busy"));
    assert!(retry.is_some_and(|s| s.parse::<u64>().is_ok_and(|n| n > 0)));

    // The worker is busy (on an endless job); the runtime is not: a blocked runtime would not
    // answer until the job ended.
    let metrics = s.http.get(format!("{}/metrics", s.url)).send().await.unwrap().text().await.unwrap();
    assert!(
        metrics.contains("origami_crawl_queue_depth 1") && metrics.contains("origami_crawl_workers_busy 1"),
        "{metrics}"
    );
    let mut slowest = Duration::ZERO;
    for _ in 0..20 {
        let t0 = Instant::now();
        assert_eq!(s.get("/healthz").await.0, StatusCode::OK);
        assert_eq!(s.get(&format!("/v1/jobs/{running}")).await.0, StatusCode::OK);
        slowest = slowest.max(t0.elapsed());
    }
    assert!(slowest < wall(5), "health and a lookup took {slowest:?}");
    for id in [queued["id"].as_str().unwrap(), &running] {
        assert_eq!(s.delete(&format!("/v1/jobs/{id}")).await.0, StatusCode::OK);
    }
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_a_token_work_needs_it_and_lookups_do_not() {
    let s = start("token", |c| c.token = Some("s3cret".into())).await;
    let body = json!({"design": design_iii()});
    for auth in [None, Some("Bearer wrong"), Some("s3cret"), Some("Basic s3cret")] {
        let mut req = s.http.post(format!("{}/v1/analyze", s.url)).json(&body);
        if let Some(a) = auth {
            req = req.header("authorization", a);
        }
        let r = req.send().await.unwrap();
        assert_eq!(r.headers()["www-authenticate"], "Bearer");
        let (status, doc) = status_json(r).await;
        assert_eq!((status, error_of(&doc).0), (StatusCode::UNAUTHORIZED, "unauthorized"), "{auth:?}");
    }
    let r = s.http.post(format!("{}/v1/analyze", s.url)).bearer_auth("s3cret").json(&body).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    let r = s.http.delete(format!("{}/v1/jobs/0123456789abcdef", s.url)).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::UNAUTHORIZED);
    // Every /v1 path and /metrics need it, GETs too; the scheme's name in any case.
    for path in ["/v1/jobs", "/v1/sweeps", "/metrics"] {
        assert_eq!(
            s.http.get(format!("{}{path}", s.url)).send().await.unwrap().status(),
            StatusCode::UNAUTHORIZED,
            "{path}"
        );
        let r = s.http.get(format!("{}{path}", s.url)).header("authorization", "bearer s3cret").send().await.unwrap();
        assert_eq!(r.status(), StatusCode::OK, "{path}");
    }
    for path in ["/healthz", "/openapi.json", "/"] {
        assert_eq!(s.http.get(format!("{}{path}", s.url)).send().await.unwrap().status(), StatusCode::OK, "{path}");
    }
    s.stop().await;

    // Any address but loopback needs a token to start at all.
    let db = TempDb::new("exposed");
    let mut config = Config::new(db.path().to_path_buf());
    config.addr = "0.0.0.0:0".parse().unwrap();
    let e = Server::start(config).await.err().expect("refused");
    assert!(e.to_string().contains("token"), "{e}");
    assert!(!db.path().exists(), "nothing was created");
}

/// 960 designs: two lengths, a few sector angles and vertex places.
/// Every row of a designs listing, page by page.
async fn every_row(s: &Running, path: &str) -> Vec<Value> {
    let (mut rows, mut cursor) = (Vec::new(), None::<String>);
    loop {
        let page_path = match &cursor {
            Some(c) => format!("{path}&limit=1000&cursor={c}"),
            None => format!("{path}&limit=1000"),
        };
        let (status, page) = s.get(&page_path).await;
        assert_eq!(status, StatusCode::OK, "{page}");
        rows.extend(page["rows"].as_array().unwrap().iter().cloned());
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => return rows,
        }
    }
}

fn tiny_grid() -> Value {
    json!({"b":[90],"h":[90,135],"theta1":[60,100,140],"theta2":[40,80,100,120],"theta3":[40,60,100],"theta_v":[10,90,170,250],"x_v":[27,63],"y_v":[36,54,72,90,108]})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sweeps_run_in_the_background_one_at_a_time_and_page_their_designs() {
    let s = start("sweeps", |c| c.max_sweep_designs = 100_000).await;
    let (status, list) = s.get("/v1/sweeps").await;
    assert_eq!((status, list["sweeps"].as_array().map(Vec::len)), (StatusCode::OK, Some(0)));
    // Without a grid: the paper's, over this server's cap.
    let (status, doc) = s.post("/v1/sweeps", &json!({})).await;
    assert_eq!((status, error_of(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some("grid"))));
    let (status, doc) = s.post("/v1/sweeps", &json!({"grid": {"b": [90]}})).await;
    assert_eq!((status, error_of(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some("grid.h"))));

    // A grid large enough to be running when the second request comes.
    let mut big = tiny_grid();
    big["theta_v"] = json!((0..18).map(|k| 10 + 20 * k).collect::<Vec<_>>());
    big["theta1"] = json!([20, 40, 60, 80, 100, 120, 140, 160]);
    let (status, first) = s.post("/v1/sweeps", &json!({"grid": big})).await;
    assert_eq!((status, first["status"].as_str()), (StatusCode::ACCEPTED, Some("running")), "{first}");
    let (status, doc) = s.post("/v1/sweeps", &json!({"grid": tiny_grid()})).await;
    let id = first["id"].as_i64().unwrap();
    // One at a time: refused while the first runs. (Were the first done already, the second
    // would be accepted: so check which, rather than race the first sweep.)
    let (_, now) = s.get(&format!("/v1/sweeps/{id}")).await;
    if status == StatusCode::CONFLICT {
        assert_eq!(error_of(&doc).0, "conflict");
    } else {
        assert_eq!((status, now["status"].as_str()), (StatusCode::ACCEPTED, Some("done")), "{doc}");
    }
    let t0 = Instant::now();
    let done = loop {
        let (status, sweep) = s.get(&format!("/v1/sweeps/{id}")).await;
        assert_eq!(status, StatusCode::OK);
        assert!(sweep["stored"].as_u64().unwrap() <= sweep["designs"].as_u64().unwrap());
        if sweep["status"] == "done" {
            break sweep;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "{sweep}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert_eq!(done["stored"], done["designs"]);
    assert_eq!(done["counts"]["designs"], done["designs"]);
    // The same sweep again is the stored one, done.
    let (status, again) = s.post("/v1/sweeps", &json!({"grid": big})).await;
    assert_eq!((status, again["id"].as_i64()), (StatusCode::OK, Some(id)));

    // Pages by cursor return every matching design once, in order.
    let crawl = done["counts"]["crawl"].as_u64().unwrap();
    assert!(crawl > 20, "{done}");
    let mut seen = Vec::new();
    let mut path = format!("/v1/sweeps/{id}/designs?order=L&desc=true&limit=7");
    loop {
        let (status, page) = s.get(&path).await;
        assert_eq!(status, StatusCode::OK, "{page}");
        for row in page["rows"].as_array().unwrap() {
            seen.push((row["L_mm"].as_f64().unwrap(), row["id"].as_i64().unwrap()));
        }
        match page["next_cursor"].as_str() {
            Some(c) => path = format!("/v1/sweeps/{id}/designs?order=L&desc=true&limit=7&cursor={c}"),
            None => break,
        }
    }
    assert_eq!(seen.len() as u64, done["counts"]["valid"].as_u64().unwrap());
    assert!(seen.windows(2).all(|w| w[0].0 >= w[1].0));
    let (_, page) =
        s.get(&format!("/v1/sweeps/{id}/designs?mode=left&mode=right&min_L=1&max_n_change=4&limit=1000")).await;
    for row in page["rows"].as_array().unwrap() {
        let kinds: Vec<&str> = row["modes"].as_array().unwrap().iter().map(|m| m["kind"].as_str().unwrap()).collect();
        assert!(kinds.contains(&"left") && kinds.contains(&"right"));
        assert!(row["L_mm"].as_f64().unwrap() >= 1.0 && row["n_change"].as_u64().unwrap() <= 4);
    }
    // Exactly one N_change, L in a range: every such design, none other.
    let valid = every_row(&s, &format!("/v1/sweeps/{id}/designs?order=L")).await;
    let expected =
        valid.iter().filter(|r| r["n_change"] == 2 && (20.0..=40.0).contains(&r["L_mm"].as_f64().unwrap())).count();
    let exact = every_row(&s, &format!("/v1/sweeps/{id}/designs?n_change=2&min_L=20&max_L=40")).await;
    assert!(expected > 0 && exact.iter().all(|r| r["n_change"] == 2));
    assert_eq!(exact.len(), expected);
    let (_, page) = s.get(&format!("/v1/sweeps/{id}/designs?class=turn_only&limit=3")).await;
    assert!(page["rows"].as_array().unwrap().iter().all(|r| r["class"] == "turn_only"));
    for (query, field) in [
        ("class=round", "class"),
        ("mode=up", "mode"),
        ("order=size", "order"),
        ("desc=yes", "desc"),
        ("limit=1001", "limit"),
        ("min_L=abc", "min_L"),
        ("cursor=2.index.asc.-.5", "cursor"),
        ("limit=1&limit=2", "limit"),
        ("n_change=-1", "n_change"),
        ("max_L=x", "max_L"),
        ("turns_left_within=-1", "turns_left_within"),
        ("straight_step_at_least=inf", "straight_step_at_least"),
    ] {
        let (status, doc) = s.get(&format!("/v1/sweeps/{id}/designs?{query}")).await;
        assert_eq!((status, error_of(&doc)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some(field))), "{query}");
    }
    for path in [
        "/v1/sweeps/999",
        "/v1/sweeps/abc",
        "/v1/sweeps/999/designs",
        "/v1/designs/99999999",
        "/v1/designs/x/pattern.svg",
    ] {
        let (status, doc) = s.get(path).await;
        assert_eq!((status, error_of(&doc).0), (StatusCode::NOT_FOUND, "not_found"), "{path}");
    }

    // The finished sweep's atlas is built in the background; then capability queries answer.
    let t0 = Instant::now();
    loop {
        let (_, sweep) = s.get(&format!("/v1/sweeps/{id}")).await;
        if sweep["atlas"]["status"] == "done" {
            assert!(sweep["atlas"]["entries"].as_u64().unwrap() > 0, "{sweep}");
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(300), "{sweep}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let turners = every_row(&s, &format!("/v1/sweeps/{id}/designs?order=robust_radius&turns_right_within=150")).await;
    assert!(!turners.is_empty());
    let radii: Vec<f64> = turners.iter().map(|r| r["atlas"]["right_radius_mm"].as_f64().unwrap()).collect();
    assert!(radii.iter().all(|r| *r <= 150.0), "{radii:?}");
    let tightest: Vec<f64> = turners
        .iter()
        .map(|r| {
            r["atlas"]["left_radius_mm"]
                .as_f64()
                .unwrap_or(f64::INFINITY)
                .min(r["atlas"]["right_radius_mm"].as_f64().unwrap())
        })
        .collect();
    assert!(tightest.windows(2).all(|w| w[0] <= w[1]), "{tightest:?}");

    // One design, its pictures and FOLD file; an invalid design has none.
    let best = seen[0].1;
    let (status, design) = s.get(&format!("/v1/designs/{best}")).await;
    assert_eq!((status, design["sweep_id"].as_i64()), (StatusCode::OK, Some(id)));
    for (file, kind) in
        [("pattern.svg", "image/svg+xml"), ("trajectory.svg", "image/svg+xml"), ("design.fold", "application/json")]
    {
        let r = s.http.get(format!("{}/v1/designs/{best}/{file}", s.url)).send().await.unwrap();
        assert_eq!((r.status(), r.headers()["content-type"].to_str().unwrap()), (StatusCode::OK, kind), "{file}");
        let text = r.text().await.unwrap();
        assert!(text.starts_with(if kind == "application/json" { "{" } else { "<svg" }), "{file}");
        if file == "design.fold" {
            // Named by what it is and the β it is folded at, not by the row's id.
            let fold: Value = serde_json::from_str(&text).unwrap();
            let title = fold["file_title"].as_str().unwrap();
            assert!(
                title.starts_with("origami crawler: ")
                    && title.contains("θ_v")
                    && !title.contains(&format!("design {best}")),
                "{title}"
            );
            assert!(
                fold["origami_crawl:beta_deg"].as_f64().is_some()
                    && fold["frame_title"].as_str().unwrap().starts_with("folded at β = "),
                "{fold}"
            );
        }
    }
    let trajectory =
        s.http.get(format!("{}/v1/designs/{best}/trajectory.svg", s.url)).send().await.unwrap().text().await.unwrap();
    assert!(trajectory.contains("<line") && trajectory.contains(&format!("design {best}")));
    let (_, all) = s.get(&format!("/v1/sweeps/{id}/designs?limit=1000")).await;
    let invalid = all["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["failure"] == "invalid")
        .expect("the grid holds invalid designs");
    let (status, doc) = s.get(&format!("/v1/designs/{}/pattern.svg", invalid["id"])).await;
    assert_eq!((status, error_of(&doc).0), (StatusCode::NOT_FOUND, "not_found"));
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_served_openapi_document_is_the_committed_one() {
    let s = start("openapi", |_| {}).await;
    let served = s.http.get(format!("{}/openapi.json", s.url)).send().await.unwrap().text().await.unwrap();
    s.stop().await;
    let path = Path::new("api/openapi.json");
    if std::env::var_os("UPDATE_OPENAPI").is_some() {
        std::fs::write(path, &served).unwrap();
    }
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == served,
        "api/openapi.json differs from the served document; regenerate it with\n  cargo run --release -- serve --print-openapi > api/openapi.json\n(or UPDATE_OPENAPI=1 cargo test --release --test http openapi)"
    );
    let doc: Value = serde_json::from_str(&served).unwrap();
    for (path, method) in [
        ("/v1/simulate", "post"),
        ("/v1/jobs", "post"),
        ("/v1/jobs/{id}", "delete"),
        ("/v1/sweeps", "post"),
        ("/v1/sweeps/{id}/designs", "get"),
    ] {
        let op = &doc["paths"][path][method];
        assert!(
            op["responses"].as_object().is_some_and(|r| r.keys().any(|k| k.starts_with('4'))),
            "{method} {path} documents its errors"
        );
    }
    assert!(doc["paths"]["/v1/simulate"]["post"]["description"].as_str().unwrap().contains("10,000 cycles"));
}

/// The real binary, serving `db` on a free loopback port.
struct Process {
    child: Child,
    url: String,
}

fn spawn_server(db: &Path) -> Process {
    let mut child = Command::new(env!("CARGO_BIN_EXE_origami-crawl"))
        .args(["serve", "--addr", "127.0.0.1:0", "--workers", "1", "--db"])
        .arg(db)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let url = line.trim().rsplit(' ').next().unwrap().to_string();
    assert!(url.starts_with("http://127.0.0.1:"), "{line}");
    Process { child, url }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_killed_mid_run_runs_again_after_a_restart_with_the_same_result() {
    let db = TempDb::new("restart");
    let job_doc = endless_job(3000, 7);
    let http = reqwest::Client::new();
    let job_of = |url: &str, id: &str| {
        let (http, url) = (http.clone(), format!("{url}/v1/jobs/{id}"));
        async move { http.get(url).send().await.unwrap().json::<Value>().await.unwrap() }
    };
    let until_running = |url: String, id: String| {
        let job_of = &job_of;
        async move {
            let t0 = Instant::now();
            loop {
                let j = job_of(&url, &id).await;
                if j["status"] == "running" && j["progress"]["evaluations"].as_u64().is_some_and(|n| n > 0) {
                    return j;
                }
                assert_ne!(j["status"], "done", "the job finished before it could be stopped");
                assert!(t0.elapsed() < Duration::from_secs(30), "{j}");
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        }
    };

    // Killed (SIGKILL) while it runs.
    let mut first = spawn_server(db.path());
    let posted: Value =
        http.post(format!("{}/v1/jobs", first.url)).json(&job_doc).send().await.unwrap().json().await.unwrap();
    let id = posted["id"].as_str().unwrap().to_string();
    until_running(first.url.clone(), id.clone()).await;
    first.child.kill().unwrap();
    first.child.wait().unwrap();

    // Started again: the job runs again. Stopped politely (SIGTERM) while it runs, the server
    // exits 0 and the job goes back to the queue, not cancelled.
    let mut second = spawn_server(db.path());
    until_running(second.url.clone(), id.clone()).await;
    let term = Command::new("kill").args(["-TERM", &second.child.id().to_string()]).status().unwrap();
    assert!(term.success());
    let t0 = Instant::now();
    let exit = second.child.wait().unwrap();
    assert!(exit.success() && t0.elapsed() < Duration::from_secs(10), "{exit:?} after {:?}", t0.elapsed());

    let mut third = spawn_server(db.path());
    let t0 = Instant::now();
    let done = loop {
        let j = job_of(&third.url, &id).await;
        assert!(["queued", "running", "done"].contains(&j["status"].as_str().unwrap()), "{j}");
        if j["status"] == "done" {
            break j;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "{j}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    third.child.kill().unwrap();
    third.child.wait().unwrap();

    // The same answer as a run that was never interrupted.
    let job: Job = serde_json::from_value(job_doc).unwrap();
    let never = std::sync::atomic::AtomicBool::new(false);
    let uninterrupted = tokio::task::spawn_blocking(move || {
        origami_crawl::jobs::inverse::solve(&job, &[], None, &|_| {}, &never).unwrap()
    })
    .await
    .unwrap();
    assert_eq!(done["result"]["design"], uninterrupted["design"]);
    assert_eq!(done["result"]["schedule"], uninterrupted["schedule"]);
    assert_eq!(done["result"]["evaluations"], uninterrupted["evaluations"]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sweep_stopped_with_the_server_resumes_when_it_starts_again() {
    let db = TempDb::new("sweep-resume");
    let config = |db: &TempDb| {
        let mut c = Config::new(db.path().to_path_buf());
        c.addr = "127.0.0.1:0".parse().unwrap();
        c.workers = 2;
        c
    };
    let http = reqwest::Client::new();
    // Three chunks of 16,384 designs: stopped during the first, it resumes with the rest.
    let mut grid = tiny_grid();
    grid["theta_v"] = json!((0..18).map(|k| 10 + 20 * k).collect::<Vec<_>>());
    grid["theta1"] = json!([20, 40, 60, 80, 100, 120, 140, 160]);
    let server = Server::start(config(&db)).await.unwrap();
    let url = format!("http://{}", server.addr());
    let started: Value =
        http.post(format!("{url}/v1/sweeps")).json(&json!({"grid": grid})).send().await.unwrap().json().await.unwrap();
    let id = started["id"].as_i64().unwrap();
    server.stop().await;

    let server = Server::start(config(&db)).await.unwrap();
    let url = format!("http://{}", server.addr());
    let first: Value = http.get(format!("{url}/v1/sweeps/{id}")).send().await.unwrap().json().await.unwrap();
    assert!(
        first["stored"].as_u64().unwrap() < first["designs"].as_u64().unwrap(),
        "stopped part way: {}",
        first["stored"]
    );
    let t0 = Instant::now();
    let done = loop {
        let sweep: Value = http.get(format!("{url}/v1/sweeps/{id}")).send().await.unwrap().json().await.unwrap();
        if sweep["status"] == "done" {
            break sweep;
        }
        assert_eq!(sweep["status"], "running", "resumed at start: {sweep}");
        assert!(t0.elapsed() < Duration::from_secs(120));
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    server.stop().await;
    // Every design once: the counts are those of the grid analysed in one go.
    let grid: origami_crawl::sweep::Grid = serde_json::from_value(grid).unwrap();
    let options = origami_crawl::ModelOptions::default();
    let records = tokio::task::spawn_blocking(move || {
        origami_crawl::sweep::analyze_chunk(&grid, 0..grid.len(), &options).unwrap()
    })
    .await
    .unwrap();
    let direct = origami_crawl::sweep::Counts::of(&records);
    assert_eq!(done["counts"], serde_json::to_value(direct).unwrap());
}

/// Issue 32 §8, §9 and the sweep's DELETE: a server killed mid-sweep and started again at once
/// resumes the sweep once the dead run's heartbeat lapses; SIGTERM with a chunk in flight ends
/// the server at once; a deleted sweep is gone, frees the runner and does not come back.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sweep_killed_resumes_at_a_quick_restart_stops_at_sigterm_and_is_deleted() {
    let db = TempDb::new("sweep-kill");
    let http = reqwest::Client::new();
    let sweep_of = |url: &str, id: i64| {
        let (http, url) = (http.clone(), format!("{url}/v1/sweeps/{id}"));
        async move { http.get(url).send().await.unwrap().json::<Value>().await.unwrap() }
    };
    // Three chunks of 16,384 designs, each some seconds long at a fine step.
    let mut grid = tiny_grid();
    grid["theta_v"] = json!((0..18).map(|k| 10 + 20 * k).collect::<Vec<_>>());
    grid["theta1"] = json!([20, 40, 60, 80, 100, 120, 140, 160]);
    let body = json!({"grid": grid, "options": {"step_deg": 0.05}});
    let until_stored_over = async |url: &str, id: i64, n: u64| {
        let t0 = Instant::now();
        loop {
            let s = sweep_of(url, id).await;
            assert_ne!(s["status"], "stopped", "{s}");
            if s["stored"].as_u64().unwrap() > n {
                return s["stored"].as_u64().unwrap();
            }
            assert!(t0.elapsed() < Duration::from_secs(180), "{s}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    };
    let mut first = spawn_server(db.path());
    let posted: Value =
        http.post(format!("{}/v1/sweeps", first.url)).json(&body).send().await.unwrap().json().await.unwrap();
    let id = posted["id"].as_i64().unwrap();
    let stored = until_stored_over(&first.url, id, 0).await;
    first.child.kill().unwrap();
    first.child.wait().unwrap();

    // Started again at once: the dead run still beats, so the sweep waits for it to lapse,
    // shown running, then goes on.
    let mut second = spawn_server(db.path());
    assert_eq!(sweep_of(&second.url, id).await["status"], "running");
    until_stored_over(&second.url, id, stored).await;
    let term = Command::new("kill").args(["-TERM", &second.child.id().to_string()]).status().unwrap();
    assert!(term.success());
    let t0 = Instant::now();
    let exit = second.child.wait().unwrap();
    assert!(
        exit.success() && t0.elapsed() < Duration::from_secs(10),
        "{exit:?} after {:?} with a chunk in flight",
        t0.elapsed()
    );

    // Deleted while it runs: gone, and another sweep may start.
    let mut third = spawn_server(db.path());
    let url = third.url.clone();
    // Only by its own id: an alias would delete a sweep under a name a client cannot match.
    for alias in ["latest".to_string(), format!("0{id}")] {
        assert_eq!(
            http.delete(format!("{url}/v1/sweeps/{alias}")).send().await.unwrap().status(),
            StatusCode::NOT_FOUND,
            "{alias}"
        );
    }
    let r = http.delete(format!("{url}/v1/sweeps/{id}")).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    let deleted: Value = r.json().await.unwrap();
    assert_eq!(deleted["id"], id);
    assert!(deleted["designs"].as_u64().unwrap() >= stored, "{deleted}");
    assert_eq!(http.get(format!("{url}/v1/sweeps/{id}")).send().await.unwrap().status(), StatusCode::NOT_FOUND);
    assert_eq!(http.delete(format!("{url}/v1/sweeps/{id}")).send().await.unwrap().status(), StatusCode::NOT_FOUND);
    let other = http.post(format!("{url}/v1/sweeps")).json(&json!({"grid": tiny_grid()})).send().await.unwrap();
    assert_eq!(other.status(), StatusCode::ACCEPTED, "the runner is free");
    third.child.kill().unwrap();
    third.child.wait().unwrap();
    let mut fourth = spawn_server(db.path());
    let list: Value = http.get(format!("{}/v1/sweeps", fourth.url)).send().await.unwrap().json().await.unwrap();
    assert!(
        list["sweeps"].as_array().unwrap().iter().all(|s| s["designs"] == 2880),
        "the deleted one is not back: {list}"
    );
    fourth.child.kill().unwrap();
    fourth.child.wait().unwrap();
}

#[test]
fn bench_http_drives_the_service_and_reports_rates_and_latencies() {
    let out = Command::new(env!("CARGO_BIN_EXE_origami-crawl"))
        .args(["bench", "http", "--seconds", "0.3", "--connections", "2"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    for phase in ["simulate", "simulate_one_connection", "cached_job_lookup"] {
        assert_eq!(report[phase]["errors"], 0, "{phase}");
        assert!(
            report[phase]["requests"].as_u64().unwrap() > 0
                && report[phase]["p99_ms"].as_f64().unwrap() >= report[phase]["p50_ms"].as_f64().unwrap()
        );
    }
    assert!(
        report["in_process_simulate_ms"].as_f64().unwrap() > 0.0
            && report["core_time_over_in_process"].as_f64().unwrap() > 0.0
    );
    let bad = Command::new(env!("CARGO_BIN_EXE_origami-crawl"))
        .args(["bench", "http", "--connections", "0"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_replan_answers_within_the_request_and_is_listed_under_its_job() {
    let s = start("replan", |c| c.workers = 1).await;
    // No answer yet: 409.
    let (_, queued) = s.post("/v1/jobs", &endless_job(200_000, 9)).await;
    let busy = queued["id"].as_str().unwrap().to_string();
    let run = json!({"executed": {"segments": [{"beta_min": 150, "beta_max": 180, "cycles": 2}]}, "observed": [{"cycles_done": 2, "com": [1, 0], "heading_deg": 0}]});
    let (status, body) = s.post(&format!("/v1/jobs/{busy}/replan"), &run).await;
    assert_eq!((status, error_of(&body).0), (StatusCode::CONFLICT, "conflict"), "{body}");
    let (status, body) = s.post("/v1/jobs/0123456789abcdef/replan", &run).await;
    assert_eq!((status, error_of(&body).0), (StatusCode::NOT_FOUND, "not_found"));
    s.delete(&format!("/v1/jobs/{busy}")).await;

    let job: Value = serde_json::from_str(&std::fs::read_to_string("examples/jobs/short-line.json").unwrap()).unwrap();
    let (status, done) = s.post("/v1/jobs?wait=60", &job).await;
    assert_eq!((status, &done["status"]), (StatusCode::OK, &json!("done")), "{done}");
    let id = done["id"].as_str().unwrap();
    let answer = &done["result"];
    // What the answer predicts after its first cycle, observed exactly.
    let first = &answer["schedule"]["segments"][0];
    let executed = json!({"start": answer["schedule"]["start"], "segments": [{"beta_min": first["beta_min"], "beta_max": first["beta_max"], "cycles": 1}]});
    let cycle = &answer["predicted"]["cycles"][0];
    let seen = json!({"cycles_done": 1, "com": cycle["com"], "heading_deg": cycle["heading_deg"]});

    // Bad runs: 422 naming the field, never a 5xx.
    let bad = [
        (
            json!({"executed": executed, "observed": [seen, {"cycles_done": 0, "com": [0, 0], "heading_deg": 0}]}),
            "observed[1].cycles_done",
        ),
        (
            json!({"executed": executed, "observed": [{"cycles_done": 3, "com": [0, 0], "heading_deg": 0}]}),
            "observed[0].cycles_done",
        ),
        (
            json!({"executed": {"segments": [{"beta_min": 170, "beta_max": 160, "cycles": 1}]}, "observed": [seen]}),
            "executed.segments[0].beta_min",
        ),
        (json!({"executed": executed, "observed": []}), "observed"),
        (json!({"executed": executed, "observed": [seen], "seconds": 11}), "seconds"),
    ];
    for (body, field) in bad {
        let (status, answer) = s.post(&format!("/v1/jobs/{id}/replan"), &body).await;
        assert_eq!((status, error_of(&answer)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some(field))), "{body}");
    }

    let (status, child) =
        s.post(&format!("/v1/jobs/{id}/replan"), &json!({"executed": executed, "observed": [seen]})).await;
    assert_eq!(status, StatusCode::CREATED, "{child}");
    assert_eq!(child["parent"], json!(id));
    let result = &child["result"];
    assert_eq!(result["fitted"]["cycles_done"], 1);
    assert_eq!(result["schedule"]["start"]["com"], seen["com"]);
    assert!(result["verdict"].is_string() && result["fitted"]["friction_ratio"].is_number());
    let child_id = child["id"].as_str().unwrap().to_string();
    // A re-plan's id re-plans its parent's sheet; both are listed under the parent, in order.
    let (status, second) =
        s.post(&format!("/v1/jobs/{child_id}/replan"), &json!({"executed": executed, "observed": [seen]})).await;
    assert_eq!((status, &second["parent"]), (StatusCode::CREATED, &json!(id)));
    // Without `following`, each compared against the job's answer, never the earlier re-plan.
    assert_eq!(
        (&child["result"]["fitted"]["plan_in_hand"], &second["result"]["fitted"]["plan_in_hand"]),
        (&json!("answer"), &json!("answer"))
    );
    let named = json!({"executed": executed, "observed": [seen], "following": {"from_cycle": 0, "schedule": answer["schedule"]}});
    let (status, third) = s.post(&format!("/v1/jobs/{id}/replan"), &named).await;
    assert_eq!((status, &third["result"]["fitted"]["plan_in_hand"]), (StatusCode::CREATED, &json!("following")));
    let (_, parent) = s.get(&format!("/v1/jobs/{id}")).await;
    let listed: Vec<&str> = parent["replans"].as_array().unwrap().iter().map(|r| r["id"].as_str().unwrap()).collect();
    assert_eq!(listed, vec![child_id.as_str(), second["id"].as_str().unwrap(), third["id"].as_str().unwrap()]);
    let r = s.http.get(format!("{}/v1/jobs/{child_id}/path.svg", s.url)).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::OK);

    // A closed-loop run of the answer in a world off the model: a job of its own, under the job.
    let (status, body) = s.post(&format!("/v1/jobs/{busy}/track"), &json!({})).await;
    assert_eq!((status, error_of(&body).0), (StatusCode::CONFLICT, "conflict"), "{body}");
    for (body, field) in [
        (json!({"every": 0}), "every"),
        (json!({"friction_ratio": 3}), "friction_ratio"),
        (json!({"beta_offset_deg": -3.5}), "beta_offset_deg"),
        (json!({"replan_seconds": 0.001}), "replan_seconds"),
    ] {
        let (status, answer) = s.post(&format!("/v1/jobs/{id}/track"), &body).await;
        assert_eq!((status, error_of(&answer)), (StatusCode::UNPROCESSABLE_ENTITY, ("invalid", Some(field))), "{body}");
    }
    let asked = json!({"friction_ratio": 0.9, "beta_offset_deg": 0.5, "every": 5, "replan_seconds": 0.5});
    let (status, run) = s.post(&format!("/v1/jobs/{child_id}/track"), &asked).await;
    assert_eq!(
        (status, &run["parent"], &run["track"]["friction_ratio"]),
        (StatusCode::ACCEPTED, &json!(id), &json!(0.9)),
        "{run}"
    );
    let run_id = run["id"].as_str().unwrap().to_string();
    let ran = s.until(&run_id, Duration::from_secs(120), |d| d["status"] == "done").await;
    let result = &ran["result"];
    let cycles =
        result["executed"]["segments"].as_array().unwrap().iter().map(|s| s["cycles"].as_u64().unwrap()).sum::<u64>();
    assert!(cycles > 0 && result["closed_loop"].as_array().unwrap().len() as u64 == cycles + 1, "{result}");
    assert!(result["open_loop"].as_array().unwrap().len() > 1 && result["closed_met"].is_boolean());
    assert_eq!(ran["progress"]["cycles_done"].as_u64(), Some(cycles), "{ran}");
    // Its drawing is the closed and open loops; it is no re-plan of its parent.
    let svg = s.http.get(format!("{}/v1/jobs/{run_id}/path.svg", s.url)).send().await.unwrap().text().await.unwrap();
    assert!(svg.contains("the closed loop in the world") && svg.contains("re-plans"), "{svg}");
    let (_, parent) = s.get(&format!("/v1/jobs/{id}")).await;
    assert_eq!(parent["replans"].as_array().unwrap().len(), 3);
    s.stop().await;
}
