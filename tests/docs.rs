//! The docs name the tree's files and code: every `src/…`, `tests/…`, `examples/…` and `api/…`
//! path that the README and `docs/` name exists, and every code name they give in backticks
//! (`jobs::queue::JobQueue`, `JobQueue::submit`) is declared where it says, so that a file moved
//! or split, or an item renamed, cannot leave a doc pointing at nothing.

use std::path::Path;

/// The paths a text names: runs of path characters that start with one of the tree's folders.
fn named_paths(text: &str) -> Vec<String> {
    let roots = ["src/", "tests/", "examples/", "api/", "migrations/"];
    let is_path = |c: char| c.is_ascii_alphanumeric() || "_-./".contains(c);
    let mut out = Vec::new();
    for (i, _) in text.char_indices() {
        let rest = &text[i..];
        let before = text[..i].chars().next_back();
        if before.is_some_and(|c| is_path(c) || c == '$' || c == '{') || !roots.iter().any(|r| rest.starts_with(r)) {
            continue;
        }
        let path: String = rest.chars().take_while(|&c| is_path(c)).collect();
        let path = path.trim_end_matches(['.', '-']);
        // A glob or a placeholder (`tests/*.rs`, `src/…`, `migrations/NNNN_what.sql`; the
        // tree's own names are lower case) names no one file.
        let placeholder = path.chars().any(|c| c.is_ascii_uppercase());
        if placeholder
            || rest[path.len()..].starts_with(['*', '…', '{', '<'])
            || path.ends_with('/') && path.matches('/').count() == 1
        {
            continue;
        }
        out.push(path.to_string());
    }
    out
}

#[test]
fn every_path_the_docs_name_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut docs = vec![root.join("README.md"), root.join("CONTRIBUTING.md")];
    for entry in std::fs::read_dir(root.join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            docs.push(path);
        }
    }
    let mut missing = Vec::new();
    let mut named = 0;
    for doc in &docs {
        let text = std::fs::read_to_string(doc).unwrap();
        for path in named_paths(&text) {
            named += 1;
            if !root.join(&path).exists() {
                missing.push(format!("{}: {path}", doc.strip_prefix(root).unwrap().display()));
            }
        }
    }
    assert!(named > 20, "the docs name only {named} paths: the scan is broken");
    assert!(missing.is_empty(), "the docs name files that do not exist:\n{}", missing.join("\n"));
}

#[test]
fn the_scan_finds_paths_and_skips_globs() {
    let text = "see `src/model/crawl/mod.rs`, then tests/http.rs. Not tests/*.rs, $HOME/src/x, src/… or api/X.json.";
    assert_eq!(named_paths(text), vec!["src/model/crawl/mod.rs", "tests/http.rs"]);
}

/// The code names a text gives in backticks: paths of two or more segments (`jobs::queue`,
/// `JobQueue::submit`, `inverse::replan::replan()`), of the tree's own modules or types.
fn code_names(text: &str) -> Vec<String> {
    let ident = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    text.split('`')
        .skip(1)
        .step_by(2)
        .map(|span| span.trim_end_matches("()").trim_start_matches("crate::").trim_start_matches("origami_crawl::"))
        .filter(|span| span.contains("::") && span.split("::").all(ident))
        .map(str::to_string)
        .collect()
}

/// Crates the docs may name that are not this one.
const OTHER_CRATES: [&str; 22] = [
    "std",
    "core",
    "sqlx",
    "axum",
    "tokio",
    "serde",
    "serde_json",
    "utoipa",
    "utoipa_axum",
    "clarabel",
    "argmin",
    "nalgebra",
    "rayon",
    "rand",
    "tower",
    "tower_http",
    "hyper",
    "reqwest",
    "proptest",
    "clap",
    "tracing",
    "thiserror",
];

/// Every `.rs` file under `dir` (or `dir` itself, a file).
fn rust_files(dir: &Path) -> Vec<std::path::PathBuf> {
    if dir.is_file() {
        return vec![dir.to_path_buf()];
    }
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(rust_files(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    out
}

/// Whether `text` declares `name`: an item (fn, struct, enum, trait, const, static, type, mod,
/// macro) or an enum variant (a line that starts with it, indented).
fn declares(text: &str, name: &str) -> bool {
    let ends = |rest: &str| !rest.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_');
    let item = ["fn ", "struct ", "enum ", "trait ", "const ", "static ", "type ", "mod ", "macro_rules! "]
        .iter()
        .any(|k| text.match_indices(&format!("{k}{name}")).any(|(i, m)| ends(&text[i + m.len()..])));
    item || text.lines().any(|l| l.trim_start().strip_prefix(name).is_some_and(&ends) && l.starts_with("    "))
}

/// What is wrong with a code name, if anything: its modules are walked down `src/`, and what is
/// left must be declared within the last module found (a type's method anywhere in it).
fn unresolved(src: &Path, name: &str) -> Option<String> {
    let segments: Vec<&str> = name.split("::").collect();
    let mut module = src.to_path_buf();
    let mut at = 0;
    for s in &segments {
        let (file, dir) = (module.join(format!("{s}.rs")), module.join(s));
        if dir.join("mod.rs").exists() {
            module = dir;
        } else if file.exists() {
            module = file;
        } else {
            break;
        }
        at += 1;
    }
    if at == 0 && !segments[0].starts_with(|c: char| c.is_ascii_uppercase()) {
        return (!OTHER_CRATES.contains(&segments[0])).then(|| format!("no module {}", segments[0]));
    }
    let text: String = rust_files(&module).iter().map(|f| std::fs::read_to_string(f).unwrap()).collect();
    segments[at..].iter().find(|s| !declares(&text, s)).map(|s| format!("nothing declares {s} in {}", module.display()))
}

#[test]
fn every_code_name_the_docs_give_is_in_the_code() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text: String = [
        "docs/architecture.md",
        "docs/model.md",
        "docs/closed-loop.md",
        "docs/inverse-design.md",
        "docs/sweep.md",
        "docs/service.md",
        "docs/testing.md",
        "docs/calibration.md",
        "docs/commands.md",
        "docs/web.md",
        "README.md",
        "CONTRIBUTING.md",
    ]
    .iter()
    .map(|d| std::fs::read_to_string(root.join(d)).unwrap())
    .collect();
    let names = code_names(&text);
    assert!(names.len() > 20, "only {} code names found: the scan is broken", names.len());
    let wrong: Vec<String> =
        names.iter().filter_map(|n| unresolved(&root.join("src"), n).map(|why| format!("{n}: {why}"))).collect();
    assert!(wrong.is_empty(), "the docs name code that is not there:\n{}", wrong.join("\n"));
}

#[test]
fn a_stale_code_name_is_found() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    assert_eq!(code_names("`cli::run`, `JobQueue::submit()`, `a b`, `x`"), ["cli::run", "JobQueue::submit"]);
    assert_eq!(unresolved(&src, "cli::run"), None);
    assert_eq!(unresolved(&src, "JobQueue::submit"), None);
    assert_eq!(unresolved(&src, "inverse::budget::Meter"), None);
    assert_eq!(unresolved(&src, "std::sync::Arc"), None);
    assert!(unresolved(&src, "cli::main").is_some());
    assert!(unresolved(&src, "Queue::submit").is_some());
    assert!(unresolved(&src, "names::api_names").is_some());
}
