//! A server in this process for the HTTP tests: on 127.0.0.1 port 0, over its own database,
//! with a client and the poll the tests share. Nothing here talks to any other address.

use super::TempDb;
use origami_crawl::http::{Config, Server};
use reqwest::StatusCode;
use serde_json::Value;
use std::time::{Duration, Instant};

pub struct Running {
    pub server: Server,
    pub url: String,
    pub addr: String,
    pub http: reqwest::Client,
    pub db: TempDb,
}

/// A server over `db` (a fresh one, or a restart's) with `workers` workers; `configure` sets
/// the rest.
pub async fn start_on(db: TempDb, workers: usize, configure: impl FnOnce(&mut Config)) -> Running {
    let mut config = Config::new(db.path().to_path_buf());
    config.addr = "127.0.0.1:0".parse().unwrap();
    config.workers = workers;
    configure(&mut config);
    let server = Server::start(config).await.expect("the server starts");
    let addr = server.addr().to_string();
    Running { server, url: format!("http://{addr}"), addr, http: reqwest::Client::new(), db }
}

/// The status and the body: its JSON, or its text as a JSON string.
pub async fn status_json(r: reqwest::Response) -> (StatusCode, Value) {
    let status = r.status();
    let text = r.text().await.unwrap();
    (status, serde_json::from_str(&text).unwrap_or(Value::String(text)))
}

impl Running {
    pub async fn send(&self, req: reqwest::RequestBuilder) -> (StatusCode, Value) {
        status_json(req.send().await.unwrap()).await
    }
    pub async fn get(&self, path: &str) -> (StatusCode, Value) {
        self.send(self.http.get(format!("{}{path}", self.url))).await
    }
    pub async fn post(&self, path: &str, body: &Value) -> (StatusCode, Value) {
        self.send(self.http.post(format!("{}{path}", self.url)).json(body)).await
    }
    pub async fn delete(&self, path: &str) -> (StatusCode, Value) {
        self.send(self.http.delete(format!("{}{path}", self.url))).await
    }
    /// A body sent as given, declared JSON.
    pub async fn post_raw(&self, path: &str, body: &str) -> (StatusCode, Value) {
        self.send(
            self.http
                .post(format!("{}{path}", self.url))
                .header("content-type", "application/json")
                .body(body.to_string()),
        )
        .await
    }
    /// Polls a job every 20 ms until `done` says so (or panics after `within`).
    pub async fn until(&self, id: &str, within: Duration, done: impl Fn(&Value) -> bool) -> Value {
        let t0 = Instant::now();
        loop {
            let (status, job) = self.get(&format!("/v1/jobs/{id}")).await;
            assert_eq!(status, StatusCode::OK, "{job}");
            if done(&job) {
                return job;
            }
            assert!(t0.elapsed() < within, "job {id} never got there: {job}");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
    pub async fn stop(self) {
        self.server.stop().await;
    }
}
