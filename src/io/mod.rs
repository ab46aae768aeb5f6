//! Documents in and out: strict parsing of the JSON users send ([`parse`]), the JSON the
//! interfaces print and serve ([`documents`]), FOLD crease patterns ([`fold`]) and SVG
//! pictures ([`svg`]), in degrees and mm. Shared by the CLI and the
//! HTTP API, so that both speak exactly the same documents.

pub mod artifacts;
pub mod documents;
pub mod fold;
mod parse;
pub mod svg;

pub(crate) use parse::shorten_to;
pub use parse::{NOT_JSON, parse, parse_bytes, parse_strict};
