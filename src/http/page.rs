//! `GET /`: the service's page. A placeholder until the web page replaces this one handler.

use axum::http::header;
use axum::response::IntoResponse;

pub async fn page() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>origami-crawl</title></head>\
<body><p>origami-crawl: the API is described by <a href=\"/openapi.json\">/openapi.json</a>.</p></body></html>\n",
    )
}
