//! The docs name the tree's files: every `src/…`, `tests/…`, `examples/…` and `api/…` path that
//! the README and `docs/` name exists, so that a file moved or split cannot leave a doc
//! pointing at nothing.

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
