//! Request counts and latencies by route, kept in memory and written in the Prometheus text
//! format (by hand: a few counters need no crate).

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Upper bounds of the latency histogram's buckets, seconds.
const BUCKETS: [f64; 12] = [0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 5.0];

#[derive(Default)]
struct RouteStats {
    by_status: BTreeMap<u16, u64>,
    /// Requests no slower than each bucket's bound (not cumulative here; summed when written).
    buckets: [u64; BUCKETS.len()],
    count: u64,
    sum_s: f64,
}

/// Requests by (method, route), the route as matched (`/v1/jobs/{id}`), so that ids do not
/// make new series.
#[derive(Clone, Default)]
pub struct Metrics {
    routes: Arc<Mutex<BTreeMap<(String, String), RouteStats>>>,
}

impl Metrics {
    fn record(&self, method: &str, route: &str, status: u16, seconds: f64) {
        let mut routes = self.routes.lock().unwrap_or_else(|e| e.into_inner());
        let stats = routes.entry((method.to_string(), route.to_string())).or_default();
        *stats.by_status.entry(status).or_default() += 1;
        if let Some(b) = BUCKETS.iter().position(|&le| seconds <= le) {
            stats.buckets[b] += 1;
        }
        stats.count += 1;
        stats.sum_s += seconds;
    }

    /// The request series in the Prometheus text format.
    pub fn write_requests(&self, out: &mut String) {
        let routes = self.routes.lock().unwrap_or_else(|e| e.into_inner());
        out.push_str("# HELP origami_crawl_http_requests_total HTTP requests answered, by method, route and status.\n");
        out.push_str("# TYPE origami_crawl_http_requests_total counter\n");
        for ((method, route), s) in routes.iter() {
            for (status, n) in &s.by_status {
                let _ = writeln!(
                    out,
                    "origami_crawl_http_requests_total{{method=\"{method}\",route=\"{}\",status=\"{status}\"}} {n}",
                    label(route)
                );
            }
        }
        out.push_str(
            "# HELP origami_crawl_http_request_duration_seconds Time to answer HTTP requests, by method and route.\n",
        );
        out.push_str("# TYPE origami_crawl_http_request_duration_seconds histogram\n");
        for ((method, route), s) in routes.iter() {
            let route = label(route);
            let mut cumulative = 0;
            for (le, n) in BUCKETS.iter().zip(s.buckets) {
                cumulative += n;
                let _ = writeln!(
                    out,
                    "origami_crawl_http_request_duration_seconds_bucket{{method=\"{method}\",route=\"{route}\",le=\"{le}\"}} {cumulative}"
                );
            }
            let _ = writeln!(
                out,
                "origami_crawl_http_request_duration_seconds_bucket{{method=\"{method}\",route=\"{route}\",le=\"+Inf\"}} {}",
                s.count
            );
            let _ = writeln!(
                out,
                "origami_crawl_http_request_duration_seconds_sum{{method=\"{method}\",route=\"{route}\"}} {}",
                s.sum_s
            );
            let _ = writeln!(
                out,
                "origami_crawl_http_request_duration_seconds_count{{method=\"{method}\",route=\"{route}\"}} {}",
                s.count
            );
        }
    }
}

/// A label value with Prometheus's escapes.
fn label(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"").replace('\n', "\\n")
}

/// Middleware: times every request and counts it under its matched route.
pub async fn track(State(metrics): State<Metrics>, req: Request, next: Next) -> Response {
    let t0 = Instant::now();
    let route = req.extensions().get::<MatchedPath>().map_or("unmatched", |p| p.as_str()).to_string();
    // Methods as a client may invent them would make new series without end.
    let method = match req.method().as_str() {
        m @ ("GET" | "HEAD" | "POST" | "PUT" | "PATCH" | "DELETE" | "OPTIONS" | "TRACE" | "CONNECT") => m,
        _ => "other",
    }
    .to_string();
    let response = next.run(req).await;
    metrics.record(&method, &route, response.status().as_u16(), t0.elapsed().as_secs_f64());
    response
}
