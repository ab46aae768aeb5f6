//! `GET /` and `GET /js/{name}`: the web page. Plain HTML, CSS and JavaScript (`page/`), compiled
//! into the binary, so it serves the page with no files beside it and the browser fetches
//! nothing but the page, its scripts and the `/v1` API. The document is put together at compile
//! time with the example jobs as presets; its script is the ES modules of `page/js/`, each
//! importing what it uses from the others, served one by one from [`MODULES`]. The page loads
//! `start.js`, the entry module, which imports the rest. Neither path is in the OpenAPI
//! document (they are the page, not the API), and both are open without the token, so that the
//! page loads in a browser that has none yet.

use super::error::ApiError;
use axum::extract::Path;
use axum::http::header;
use axum::response::{IntoResponse, Response};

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
    "}</script>\n<script type=\"module\" src=\"/js/start.js\"></script>\n</body>\n</html>\n",
);

/// The page's script, a module a file, by the name it is served and imported under.
pub const MODULES: &[(&str, &str)] = &[
    ("api.js", include_str!("page/js/api.js")),
    ("bounds.js", include_str!("page/js/bounds.js")),
    ("canvas.js", include_str!("page/js/canvas.js")),
    ("crawl.js", include_str!("page/js/crawl.js")),
    ("dom.js", include_str!("page/js/dom.js")),
    ("job.js", include_str!("page/js/job.js")),
    ("result.js", include_str!("page/js/result.js")),
    ("start.js", include_str!("page/js/start.js")),
    ("sweep.js", include_str!("page/js/sweep.js")),
    ("tabs.js", include_str!("page/js/tabs.js")),
    ("target.js", include_str!("page/js/target.js")),
    ("util.js", include_str!("page/js/util.js")),
    ("whatif.js", include_str!("page/js/whatif.js")),
];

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

/// One module of the page's script; a name not in [`MODULES`] is 404.
pub async fn module(Path(name): Path<String>) -> Response {
    let Some((_, text)) = MODULES.iter().find(|(n, _)| *n == name) else {
        return ApiError::not_found(format!(
            "no script {} here: the page's scripts are {}",
            crate::error::quote(&name),
            MODULES.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
        ))
        .into_response();
    };
    // Revalidated on every load, as the page is, so that a new binary's page never runs an old
    // module; nosniff, so that nothing but this type runs it as a script.
    (
        [
            (header::CONTENT_TYPE, "text/javascript; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        ],
        *text,
    )
        .into_response()
}
