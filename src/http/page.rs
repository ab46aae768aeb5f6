//! `GET /`: the web page. Plain HTML, CSS and JavaScript (`page/`), put together at compile
//! time into one document with the example jobs as presets, so the binary serves it with no
//! files beside it and the browser fetches nothing but the `/v1` API.

use axum::http::header;
use axum::response::IntoResponse;

/// The whole page.
pub const PAGE: &str = concat!(
    include_str!("page/head.html"),
    "<style>\n",
    include_str!("page/page.css"),
    "</style>\n</head>\n<body>\n",
    include_str!("page/index.html"),
    "<script id=\"presets\" type=\"application/json\">{\"line\":",
    include_str!("../../examples/jobs/line.json"),
    ",\"arc\":",
    include_str!("../../examples/jobs/arc.json"),
    ",\"s-curve\":",
    include_str!("../../examples/jobs/s-curve.json"),
    ",\"right-angle\":",
    include_str!("../../examples/jobs/right-angle.json"),
    "}</script>\n<script>\n",
    include_str!("page/page.js"),
    "</script>\n</body>\n</html>\n",
);

pub async fn page() -> impl IntoResponse {
    ([(header::CONTENT_TYPE, "text/html; charset=utf-8"), (header::CACHE_CONTROL, "no-cache")], PAGE)
}
