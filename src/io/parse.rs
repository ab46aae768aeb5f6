//! Strict JSON: unknown fields rejected, errors that name the field by its JSON path and quote
//! at most a short prefix of what was given.

use crate::error::FieldError;
use serde::de::DeserializeOwned;

/// Longest message kept from the JSON parser, in characters.
const MAX_MESSAGE: usize = 240;

/// Longest list of expected fields kept after an unknown one, in characters: with the path and
/// the file it is named in, the error stays one short line (the analysis options alone list
/// 240 characters of names).
const MAX_EXPECTED: usize = 120;

/// Parses `text` as a `T`, rejecting unknown fields and trailing characters.
///
/// ```
/// use origami_crawl::{Design, io::parse};
/// let e = parse::<Design>(r#"{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27}"#).unwrap_err();
/// assert_eq!(e.to_string(), "y_v: is required");
/// let e = parse::<Design>(r#"{"b":NaN}"#).unwrap_err();
/// assert!(e.rule.contains("NaN and Infinity are not JSON"));
/// ```
pub fn parse<T: DeserializeOwned>(text: &str) -> Result<T, FieldError> {
    parse_bytes(text.as_bytes())
}

/// [`parse_bytes`], refusing an array given where an object is read: serde reads a struct from
/// an array of its fields in order, and the documents say object.
///
/// ```
/// use origami_crawl::{Design, io::parse_strict};
/// let e = parse_strict::<Design>(b"[90,135,140,100,60,60,27,36]").unwrap_err();
/// assert_eq!(e.rule, "must be a JSON object, not an array");
/// ```
pub fn parse_strict<T: DeserializeOwned + serde::Serialize>(bytes: &[u8]) -> Result<T, FieldError> {
    let value: T = parse_bytes(bytes)?;
    if let (Ok(given), Ok(read)) = (serde_json::from_slice::<serde_json::Value>(bytes), serde_json::to_value(&value)) {
        objects_stay_objects(&given, &read, "")?;
    }
    Ok(value)
}

/// Refuses an array given where what was read is an object.
fn objects_stay_objects(given: &serde_json::Value, read: &serde_json::Value, path: &str) -> Result<(), FieldError> {
    use serde_json::Value;
    match (given, read) {
        (Value::Array(_), Value::Object(_)) => Err(FieldError::new(path, "must be a JSON object, not an array")),
        (Value::Object(g), Value::Object(r)) => {
            g.iter().filter_map(|(k, v)| r.get(k).map(|w| (k, v, w))).try_for_each(|(k, v, w)| {
                let at = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                objects_stay_objects(v, w, &at)
            })
        }
        (Value::Array(g), Value::Array(r)) if g.len() == r.len() => {
            g.iter().zip(r).enumerate().try_for_each(|(i, (v, w))| objects_stay_objects(v, w, &format!("{path}[{i}]")))
        }
        _ => Ok(()),
    }
}

/// How the rule of a syntax error begins.
pub const NOT_JSON: &str = "not valid JSON";

/// [`parse`] for raw bytes (a request body); text that is not UTF-8 is an error, not a panic.
pub fn parse_bytes<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, FieldError> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(FieldError::new("", "empty document (expected a JSON object)"));
    }
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let (line, column) = (inner.line(), inner.column());
        let syntax = inner.is_syntax() || inner.is_eof();
        let mut msg = inner.to_string();
        // serde_json appends " at line L column C"; keep the message to one short line.
        if let Some(i) = msg.find(" at line ") {
            msg.truncate(i);
        }
        let path = if path == "." { String::new() } else { shorten_path(&path) };
        if syntax && msg.starts_with("number out of range") {
            // Valid JSON syntax (JSON sets no bound on numbers); only too large for a number here.
            return FieldError::new(path, "is out of range (a number must lie within ±1.7e308)");
        }
        if syntax {
            let at = format!("line {line} column {column}");
            let rule = if looks_like_non_finite(bytes, line, column) {
                format!("{NOT_JSON} at {at}: numbers must be finite (NaN and Infinity are not JSON)")
            } else {
                format!("{NOT_JSON} at {at}: {}", shorten(&msg))
            };
            return FieldError::new(path, rule);
        }
        field_error(path, &msg)
    })?;
    de.end().map_err(|e| {
        FieldError::new("", format!("trailing characters after the document (line {} column {})", e.line(), e.column()))
    })?;
    Ok(value)
}

/// serde's messages for a missing or unknown field name the field: move it into the path.
fn field_error(path: String, msg: &str) -> FieldError {
    let named = |prefix: &str| msg.strip_prefix(prefix).and_then(|rest| rest.split('`').next()).map(str::to_string);
    // serde_path_to_error's path may end with the offending key already.
    let at = |field: &str| {
        let field = shorten_text(field);
        if path == field || path.ends_with(&format!(".{field}")) {
            path.clone()
        } else {
            FieldError::new(field, "").within(&path).path
        }
    };
    if let Some(field) = named("missing field `") {
        return FieldError::new(at(&field), "is required");
    }
    if let Some(field) = named("unknown field `") {
        let expected = msg
            .split_once(", expected ")
            .map(|(_, e)| format!(" (expected {})", shorten_to(&shorten(e), MAX_EXPECTED)))
            .unwrap_or_default();
        return FieldError::new(at(&field), format!("is not a field here{expected}"));
    }
    FieldError::new(path, shorten(msg))
}

/// Does the JSON text hold NaN or Infinity where parsing stopped?
fn looks_like_non_finite(bytes: &[u8], line: usize, column: usize) -> bool {
    let Some(text) = bytes.split(|&b| b == b'\n').nth(line.saturating_sub(1)) else { return false };
    let from = column.saturating_sub(2).min(text.len());
    let rest = String::from_utf8_lossy(&text[from..text.len().min(from + 12)]).to_ascii_lowercase();
    ["nan", "inf", "-inf"].iter().any(|w| rest.trim_start_matches([' ', ':', ',', '[']).starts_with(w))
}

/// A parser message with every quotation cut to a short prefix, and the whole kept short.
fn shorten(msg: &str) -> String {
    let mut out = String::new();
    let mut quoted = String::new();
    let mut open: Option<char> = None;
    for c in msg.chars() {
        match open {
            Some(q) if c == q => {
                out.push_str(&shorten_text(&quoted));
                out.push(c);
                quoted.clear();
                open = None;
            }
            Some(_) => quoted.push(c),
            None => {
                out.push(c);
                if c == '"' || c == '`' {
                    open = Some(c);
                }
            }
        }
    }
    out.push_str(&shorten_text(&quoted));
    shorten_to(&out, MAX_MESSAGE)
}

/// A JSON path with every key cut to a short prefix.
fn shorten_path(path: &str) -> String {
    path.split('.').map(shorten_text).collect::<Vec<_>>().join(".")
}

fn shorten_text(s: &str) -> String {
    shorten_to(s, 32)
}

/// `s` cut to its first `n` characters, an ellipsis marking the cut.
pub(crate) fn shorten_to(s: &str, n: usize) -> String {
    match s.char_indices().nth(n) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::design::Design;
    use crate::model::schedule::Schedule;

    #[test]
    fn messages_name_the_path_and_never_echo_much() {
        let long = "x".repeat(100_000);
        let e = parse::<Design>(&format!(r#"{{"b":"{long}"}}"#)).unwrap_err();
        assert_eq!(e.path, "b");
        assert!(e.rule.len() < 200, "{} characters", e.rule.len());
        let e = parse::<Design>(&format!(r#"{{"{long}":1}}"#)).unwrap_err();
        assert!(e.to_string().len() < 400, "{} characters", e.to_string().len());
        let e = parse::<Schedule>(r#"{"segments":[{"beta_min":1,"beta_max":2,"cycles":-3}]}"#).unwrap_err();
        assert_eq!(e.path, "segments[0].cycles");
        let e = parse::<Schedule>(r#"{"segments":[{"beta_min":1,"beta_max":2}]}"#).unwrap_err();
        assert_eq!(e.to_string(), "segments[0].cycles: is required");
        let e = parse::<Schedule>(r#"{"segments":[],"speed":1}"#).unwrap_err();
        assert_eq!(e.path, "speed");
        assert!(e.rule.starts_with("is not a field here"), "{e}");
    }

    #[test]
    fn syntax_errors_say_where_and_hint_at_nan_only_for_nan() {
        let e = parse::<Design>("").unwrap_err();
        assert!(e.rule.starts_with("empty document"), "{e}");
        let e = parse::<Design>(r#"{"b": Infinity}"#).unwrap_err();
        assert!(e.rule.contains("NaN and Infinity"), "{e}");
        let e = parse::<Design>(r#"{"b": 90,"#).unwrap_err();
        assert!(e.rule.starts_with("not valid JSON at line 1") && !e.rule.contains("NaN"), "{e}");
        let e = parse::<Design>(
            r#"{"b":90,"h":135,"theta1":140,"theta2":100,"theta3":60,"theta_v":60,"x_v":27,"y_v":36} x"#,
        )
        .unwrap_err();
        assert!(e.rule.starts_with("trailing characters"), "{e}");
        assert!(parse_bytes::<Design>(&[0xff, 0xfe]).is_err());
    }
}
