//! The one error answer: `{"error":{"code","message","field"}}` with its status. Bad input
//! ([`FieldError`]) becomes 422 here and nowhere else.

use crate::error::FieldError;
use crate::jobs::queue::QueueError;
use crate::jobs::sweep::StartError;
use crate::store::{QueryParam, StoreError};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// What every error answer holds.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct ErrorBody {
    pub error: ErrorDetail,
}

#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct ErrorDetail {
    /// bad_request, unauthorized, forbidden, not_found, method_not_allowed, timeout, conflict,
    /// too_large, unsupported_media_type, invalid, busy or internal.
    pub code: &'static str,
    /// One line: `<field>: <rule>` for invalid input.
    pub message: String,
    /// The JSON path (or query parameter) at fault, for invalid input; else null.
    pub field: Option<String>,
}

/// An error answer.
#[derive(Clone, Debug)]
pub struct ApiError {
    status: StatusCode,
    detail: ErrorDetail,
    retry_after_s: Option<u64>,
}

impl ApiError {
    fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> ApiError {
        ApiError { status, detail: ErrorDetail { code, message: message.into(), field: None }, retry_after_s: None }
    }

    /// 422: the input is readable but breaks a rule; the field names where.
    pub fn invalid(e: FieldError) -> ApiError {
        let mut error = ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid", e.to_string());
        error.detail.field = (!e.path.is_empty()).then_some(e.path);
        error
    }

    /// 400: the body is not JSON, or the query string cannot be read.
    pub fn bad_request(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::BAD_REQUEST, "bad_request", message)
    }

    pub fn unauthorized() -> ApiError {
        ApiError::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            "this server has a token: requests to /v1 and /metrics need the header Authorization: Bearer <the server's token>",
        )
    }

    /// 403: the request names a host this server does not answer to, or comes from another
    /// site's page.
    pub fn forbidden(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::FORBIDDEN, "forbidden", message)
    }

    /// 408: the body did not arrive in time.
    pub fn timeout(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::REQUEST_TIMEOUT, "timeout", message)
    }

    /// 415: a body that is not declared JSON.
    pub fn unsupported_media_type(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::UNSUPPORTED_MEDIA_TYPE, "unsupported_media_type", message)
    }

    pub fn not_found(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::NOT_FOUND, "not_found", message)
    }

    pub fn method_not_allowed() -> ApiError {
        ApiError::new(
            StatusCode::METHOD_NOT_ALLOWED,
            "method_not_allowed",
            "this path does not take that method (the Allow header lists those it takes)",
        )
    }

    pub fn conflict(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::CONFLICT, "conflict", message)
    }

    /// 411: a body without a Content-Length (chunked), which could announce any size.
    pub fn length_required(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::LENGTH_REQUIRED, "length_required", message)
    }

    pub fn too_large(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::PAYLOAD_TOO_LARGE, "too_large", message)
    }

    /// 429: try again after `retry_after_s` seconds.
    pub fn busy(message: impl Into<String>, retry_after_s: u64) -> ApiError {
        ApiError { retry_after_s: Some(retry_after_s), ..ApiError::new(StatusCode::TOO_MANY_REQUESTS, "busy", message) }
    }

    /// 503: the work did not finish within its time cap; trying again may.
    pub fn unavailable(message: impl Into<String>, retry_after_s: u64) -> ApiError {
        ApiError {
            retry_after_s: Some(retry_after_s),
            ..ApiError::new(StatusCode::SERVICE_UNAVAILABLE, "busy", message)
        }
    }

    /// 500: the server's own failure (its database), never the input's.
    pub fn internal(message: impl Into<String>) -> ApiError {
        let message = message.into();
        tracing::error!("internal error: {message}");
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", message)
    }

    /// The same error, naming the field at fault.
    pub fn at(mut self, field: &str) -> ApiError {
        self.detail.field = Some(field.to_string());
        self
    }

    pub fn status(&self) -> StatusCode {
        self.status
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_vec(&ErrorBody { error: self.detail }).unwrap_or_default();
        let mut response =
            (self.status, [(header::CONTENT_TYPE, HeaderValue::from_static("application/json"))], body).into_response();
        if let Some(s) = self.retry_after_s {
            response.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        if self.status == StatusCode::UNAUTHORIZED {
            response.headers_mut().insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        response
    }
}

impl From<FieldError> for ApiError {
    fn from(e: FieldError) -> ApiError {
        ApiError::invalid(e)
    }
}

/// The query parameter of this API a store's query parameter comes from.
fn query_parameter(param: QueryParam) -> &'static str {
    match param {
        QueryParam::Limit => "limit",
        QueryParam::Cursor => "cursor",
        QueryParam::MinL => "min_L",
        QueryParam::MaxL => "max_L",
        QueryParam::LeftRadius => "turns_left_within",
        QueryParam::RightRadius => "turns_right_within",
        QueryParam::StraightStep => "straight_step_at_least",
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> ApiError {
        match e {
            StoreError::BadQuery { param, rule } => ApiError::invalid(FieldError::new(query_parameter(param), rule)),
            StoreError::BadInput(rule) => ApiError::invalid(FieldError::new("", rule)),
            StoreError::NotFound(m) => ApiError::not_found(m),
            StoreError::Busy => ApiError::unavailable(e.to_string(), 5),
            e => ApiError::internal(e.to_string()),
        }
    }
}

impl From<QueueError> for ApiError {
    fn from(e: QueueError) -> ApiError {
        match e {
            QueueError::Invalid(e) => ApiError::invalid(e),
            QueueError::Full { retry_after_s, .. } => ApiError::busy(e.to_string(), retry_after_s),
            QueueError::Stopping => ApiError::busy(e.to_string(), 5),
            QueueError::NotFound(_) => ApiError::not_found(e.to_string()),
            QueueError::Finished { .. } => ApiError::conflict(e.to_string()),
            QueueError::Store(e) => e.into(),
            QueueError::Unanswered { .. } => ApiError::conflict(e.to_string()),
            QueueError::OutOfTime(_) => ApiError::unavailable(e.to_string(), 1),
            QueueError::Replanning(_) => ApiError::busy(e.to_string(), 1),
        }
    }
}

impl From<StartError> for ApiError {
    fn from(e: StartError) -> ApiError {
        match e {
            StartError::Busy(_) | StartError::Elsewhere(_) => ApiError::conflict(e.to_string()),
            StartError::NoSuch(_) => ApiError::not_found(e.to_string()),
            StartError::Stopping => ApiError::busy(e.to_string(), 5),
            StartError::Store(e) => e.into(),
        }
    }
}
