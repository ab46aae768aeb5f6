//! `GET /`: the web page. Plain HTML, CSS and JavaScript (`page/`), put together at compile
//! time into one document with the example jobs as presets, so the binary serves it with no
//! files beside it and the browser fetches nothing but the `/v1` API. The script is one
//! closure over the files of `page/js/`, joined in the order below: `prelude.js` opens it
//! (with the helpers every part uses) and `end.js` closes it, so the parts share its scope.
//! What a part runs as the page loads may use the functions of any part but the constants of
//! earlier ones only; `start.js`, last, draws the first view.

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
    include_str!("page/js/prelude.js"),
    include_str!("page/js/api.js"),
    include_str!("page/js/canvas.js"),
    include_str!("page/js/tabs.js"),
    include_str!("page/js/target.js"),
    include_str!("page/js/bounds.js"),
    include_str!("page/js/job.js"),
    include_str!("page/js/result.js"),
    include_str!("page/js/crawl.js"),
    include_str!("page/js/sweep.js"),
    include_str!("page/js/whatif.js"),
    include_str!("page/js/start.js"),
    include_str!("page/js/end.js"),
    "</script>\n</body>\n</html>\n",
);

pub async fn page() -> impl IntoResponse {
    // No other site may frame the page (clickjacking): both the old header and CSP's.
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
            (header::X_FRAME_OPTIONS, "DENY"),
            (header::CONTENT_SECURITY_POLICY, "frame-ancestors 'none'"),
        ],
        PAGE,
    )
}
