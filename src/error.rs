//! The one error for bad input: which field, and which rule it breaks. Every public entry point
//! returns it; the CLI prints it as one line and exits 2, the HTTP API answers 422 with it.

use std::fmt;

/// Bad input: the field's path as in the JSON (`design.theta2`, `segments[1].cycles`; empty
/// for the document as a whole) and the rule it breaks, in words that do not repeat the path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldError {
    pub path: String,
    pub rule: String,
}

impl FieldError {
    pub fn new(path: impl Into<String>, rule: impl Into<String>) -> FieldError {
        FieldError { path: path.into(), rule: rule.into() }
    }

    /// The same error seen from the document that holds the field at `parent`:
    /// `theta2` within `design` is `design.theta2`; `[3]` within `points` is `points[3]`.
    ///
    /// ```
    /// use origami_crawl::FieldError;
    /// let e = FieldError::new("theta2", "must be < 180°").within("design");
    /// assert_eq!(e.to_string(), "design.theta2: must be < 180°");
    /// assert_eq!(FieldError::new("[0].cycles", "…").within("segments").path, "segments[0].cycles");
    /// ```
    pub fn within(mut self, parent: &str) -> FieldError {
        self.path = match (parent.is_empty(), self.path.is_empty()) {
            (true, _) => self.path,
            (false, true) => parent.to_string(),
            (false, false) if self.path.starts_with('[') => format!("{parent}{}", self.path),
            (false, false) => format!("{parent}.{}", self.path),
        };
        self
    }
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() { f.write_str(&self.rule) } else { write!(f, "{}: {}", self.path, self.rule) }
    }
}

impl std::error::Error for FieldError {}

/// Longest quotation of user input in a message, in characters.
const QUOTE_CHARS: usize = 32;

/// Text the user gave, quoted for a message: one line, at most a short prefix.
///
/// ```
/// let long = "x".repeat(1000);
/// assert_eq!(origami_crawl::error::quote(&long).chars().count(), 32 + 3);
/// ```
pub fn quote(text: &str) -> String {
    let mut out = String::from("\"");
    for (i, c) in text.chars().enumerate() {
        if i == QUOTE_CHARS {
            out.push('…');
            break;
        }
        out.extend(c.escape_debug());
    }
    out.push('"');
    out
}

/// A whole number in `lo..=hi`, written as `text`; else the rule it breaks, at `path`.
///
/// ```
/// use origami_crawl::error::whole_in;
/// assert_eq!(whole_in("limit", " 7", 1, 10), Ok(7));
/// assert_eq!(whole_in("limit", "0", 1, 10).unwrap_err().rule, "must be a whole number in 1..=10 (got \"0\")");
/// ```
pub fn whole_in(path: &str, text: &str, lo: u64, hi: u64) -> Result<u64, FieldError> {
    match text.trim().parse::<u64>() {
        Ok(n) if (lo..=hi).contains(&n) => Ok(n),
        _ => Err(FieldError::new(path, format!("must be a whole number in {lo}..={hi} (got {})", quote(text)))),
    }
}

/// A number the user gave, for a message: as written when short, else in scientific notation
/// (a 309-digit number is not repeated in full).
///
/// ```
/// assert_eq!(origami_crawl::error::num(135.0), "135");
/// assert_eq!(origami_crawl::error::num(1e308), "1e308");
/// ```
pub fn num(v: f64) -> String {
    let plain = v.to_string();
    if plain.len() <= 16 { plain } else { format!("{v:e}") }
}

/// Checks `lo ≤ v ≤ hi` (and that `v` is finite); the rule names the range and the value.
pub fn in_range(path: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), FieldError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(FieldError::new(path, format!("must lie in [{}, {}]{unit} (got {})", num(lo), num(hi), num(v))))
    }
}

/// The message a panic carried, for the one line that reports it.
///
/// ```
/// let payload = std::panic::catch_unwind(|| panic!("boom {}", 1)).unwrap_err();
/// assert_eq!(origami_crawl::error::panic_message(&*payload), "boom 1");
/// ```
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    let text = payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("a panic without a message");
    // One line, and short: the message may hold data.
    let line = text.lines().next().unwrap_or_default();
    match line.char_indices().nth(200) {
        Some((i, _)) => format!("{}…", &line[..i]),
        None => line.to_string(),
    }
}

/// An I/O error in a few words, without the OS's error number ("(os error 98)" helps no one).
///
/// ```
/// let e = std::io::Error::from_raw_os_error(98);
/// assert!(!origami_crawl::error::io_message(&e).contains("os error"));
/// ```
pub fn io_message(e: &std::io::Error) -> String {
    use std::io::ErrorKind;
    match e.kind() {
        ErrorKind::NotFound => "no such file".into(),
        ErrorKind::PermissionDenied => "permission denied".into(),
        _ => {
            let text = e.to_string();
            text.split(" (os error").next().unwrap_or(&text).to_lowercase()
        }
    }
}
