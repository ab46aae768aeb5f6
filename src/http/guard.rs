//! Who may ask, checked before any handler runs: the token, the Host and Origin a request may
//! name, the browser's word on which page made it, and the query parameters an operation takes.

use super::error::ApiError;
use super::input;
use axum::extract::{Request, State};
use axum::http::{Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::sync::Arc;

/// Who may ask: the token every `/v1` path and `/metrics` needs when the server has one, and
/// the Host and Origin a request may name (see [`Site`]).
#[derive(Clone)]
pub(super) struct Gate {
    pub(super) token: Option<Arc<str>>,
    pub(super) site: Arc<Site>,
}

/// The names this server answers to. On a loopback address only loopback names (and
/// `--allow-host`'s) may be the Host, so that a DNS-rebound name cannot read answers; anywhere,
/// an Origin must be the Host itself (or an allowed name), so that a page of another site
/// cannot start work.
pub(super) struct Site {
    pub(super) loopback: bool,
    pub(super) allowed: Vec<String>,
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

/// The paths the token guards: everything but the page (and its scripts), the health check and
/// the document.
pub(super) fn guarded(path: &str) -> bool {
    path == "/metrics" || path == "/v1" || path.starts_with("/v1/")
}

pub(super) async fn gate(State(gate): State<Gate>, req: Request, next: Next) -> Response {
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

/// Compares without stopping at the first difference, so timing does not reveal the token.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The query parameters each operation of the document takes, by path and method.
pub(super) type Parameters = std::collections::HashMap<String, std::collections::HashMap<String, Vec<String>>>;

pub(super) fn parameters(doc: &utoipa::openapi::OpenApi) -> Parameters {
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
pub(super) async fn known_parameters(State(known): State<Arc<Parameters>>, req: Request, next: Next) -> Response {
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
