//! Reading requests strictly: a JSON body of bounded size ([`Body`]), and query strings whose
//! every parameter is known ([`Query`]). Unreadable input is 400; readable input that breaks a
//! rule is 422, the field named; a body not declared JSON is 415.

use super::conn::BodyTimeout;
use super::error::ApiError;
use crate::error::{FieldError, quote, whole_in};
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::{header, request::Parts};
use http_body_util::BodyExt;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// Largest request body, bytes.
pub const MAX_BODY_BYTES: usize = 2 << 20;

/// A JSON body parsed strictly ([`crate::io::parse_bytes`]: unknown fields rejected, and an
/// object wherever the document says object). It must be declared JSON (`Content-Type:
/// application/json` or a `+json` type), else 415: a page of another site can send a body
/// without a Content-Type from a browser's `no-cors` fetch, never one declared JSON. It must
/// arrive within the connection's [`BodyTimeout`], else 408, and carry a Content-Length, else
/// 411.
pub struct Body<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned + Serialize> FromRequest<S> for Body<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, _: &S) -> Result<Self, ApiError> {
        let kind = req.headers().get(header::CONTENT_TYPE).map(|k| k.to_str().unwrap_or_default().to_ascii_lowercase());
        let essence = kind.as_deref().map(|k| k.split(';').next().unwrap_or_default().trim().to_string());
        match essence.as_deref() {
            Some(e) if e == "application/json" || e.ends_with("+json") => {}
            Some(e) => {
                return Err(ApiError::unsupported_media_type(format!(
                    "the body must be JSON (Content-Type: application/json), not {}",
                    quote(e)
                )));
            }
            None => {
                return Err(ApiError::unsupported_media_type(
                    "the body must be JSON, declared with Content-Type: application/json",
                ));
            }
        }
        let too_large = || {
            ApiError::too_large(format!(
                "the body may be at most {} bytes ({} MiB)",
                MAX_BODY_BYTES,
                MAX_BODY_BYTES >> 20
            ))
        };
        let declared =
            req.headers().get(header::CONTENT_LENGTH).and_then(|v| v.to_str().ok()).and_then(|v| v.parse::<u64>().ok());
        if declared.is_some_and(|n| n > MAX_BODY_BYTES as u64) {
            return Err(too_large());
        }
        // A chunked body's size is known only as it trickles in: one announcing 3 MiB would
        // be refused only when 2 MiB had come, or at the body timeout. Every JSON client sends
        // the length of a body it holds.
        if declared.is_none() && req.headers().contains_key(header::TRANSFER_ENCODING) {
            return Err(ApiError::length_required(
                "the body must be sent with a Content-Length (a chunked body is not read)",
            ));
        }
        let limit = req.extensions().get::<BodyTimeout>().map_or(DEFAULT_BODY_TIMEOUT, |t| t.0);
        let mut body = req.into_body();
        let mut bytes = Vec::new();
        let reading = async {
            while let Some(frame) = body.frame().await {
                let frame = frame.map_err(|_| ApiError::bad_request("the body could not be read"))?;
                if let Ok(data) = frame.into_data() {
                    if bytes.len() + data.len() > MAX_BODY_BYTES {
                        return Err(too_large());
                    }
                    bytes.extend_from_slice(&data);
                }
            }
            Ok(())
        };
        tokio::time::timeout(limit, reading)
            .await
            .map_err(|_| ApiError::timeout(format!("the body did not arrive within {} s", limit.as_secs())))??;
        parse_json(&bytes).map(Body)
    }
}

/// The body's bound where no connection set one (a router served some other way).
const DEFAULT_BODY_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(30);

/// JSON whose syntax is broken is 400, with its line and column; JSON of the wrong shape or
/// breaking a rule is 422, the field named.
pub fn parse_json<T: DeserializeOwned + Serialize>(bytes: &[u8]) -> Result<T, ApiError> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(ApiError::bad_request("the body is empty (expected a JSON object)"));
    }
    // Syntax first, apart from any type: `{"a":1,}` is a stray comma, not a field.
    if let Err(e) = serde_json::from_slice::<serde::de::IgnoredAny>(bytes) {
        let rule =
            crate::io::parse_bytes::<serde::de::IgnoredAny>(bytes).err().map_or_else(|| e.to_string(), |f| f.rule);
        return Err(ApiError::bad_request(rule));
    }
    if let Err(e) = std::str::from_utf8(bytes) {
        return Err(ApiError::bad_request(format!("the body is not UTF-8 (at byte {})", e.valid_up_to())));
    }
    // A lone surrogate (`"\ud800"`) passes the syntax pass above, which skips strings: it is
    // still broken JSON text, not a broken rule.
    crate::io::parse_strict(bytes).map_err(|e| {
        if e.rule.starts_with(crate::io::NOT_JSON) { ApiError::bad_request(e.rule) } else { ApiError::invalid(e) }
    })
}

/// 422 for a query parameter the path does not take.
pub fn unknown_parameter(name: &str) -> ApiError {
    FieldError::new(quote(name).trim_matches('"'), "is not a query parameter of this path").into()
}

/// A query string's parameters, each of which the handler must know: take the ones it reads,
/// then [`Query::finish`] refuses any left.
pub struct Query {
    pairs: Vec<(String, String)>,
}

impl<S: Send + Sync> FromRequestParts<S> for Query {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, ApiError> {
        let text = parts.uri.query().unwrap_or_default();
        let pairs: Vec<(String, String)> =
            serde_urlencoded::from_str(text).map_err(|_| ApiError::bad_request("the query string cannot be read"))?;
        Ok(Query { pairs })
    }
}

impl Query {
    /// Every value given for `name`, in order.
    pub fn all(&mut self, name: &str) -> Vec<String> {
        let (taken, rest): (Vec<_>, Vec<_>) = std::mem::take(&mut self.pairs).into_iter().partition(|(k, _)| k == name);
        self.pairs = rest;
        taken.into_iter().map(|(_, v)| v).collect()
    }

    /// The value of `name`, if given (once at most).
    pub fn text(&mut self, name: &str) -> Result<Option<String>, ApiError> {
        let mut values = self.all(name);
        if values.len() > 1 {
            return Err(FieldError::new(name, "is given more than once").into());
        }
        Ok(values.pop())
    }

    /// A whole number in `lo..=hi`, if given.
    pub fn whole(&mut self, name: &str, lo: u64, hi: u64) -> Result<Option<u64>, ApiError> {
        let Some(v) = self.text(name)? else { return Ok(None) };
        Ok(Some(whole_in(name, &v, lo, hi)?))
    }

    /// A finite number, if given.
    pub fn number(&mut self, name: &str) -> Result<Option<f64>, ApiError> {
        let Some(v) = self.text(name)? else { return Ok(None) };
        match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(FieldError::new(name, format!("must be a finite number (got {})", quote(&v))).into()),
        }
    }

    /// true or false, if given.
    pub fn flag(&mut self, name: &str) -> Result<Option<bool>, ApiError> {
        let Some(v) = self.text(name)? else { return Ok(None) };
        match v.as_str() {
            "true" => Ok(Some(true)),
            "false" => Ok(Some(false)),
            _ => Err(FieldError::new(name, format!("must be true or false (got {})", quote(&v))).into()),
        }
    }

    /// Refuses a parameter this path does not take.
    pub fn finish(self) -> Result<(), ApiError> {
        match self.pairs.first() {
            Some((k, _)) => Err(unknown_parameter(k)),
            None => Ok(()),
        }
    }
}
