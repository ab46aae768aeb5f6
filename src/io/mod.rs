//! JSON in and out: strict parsing of the documents users send ([`parse`]), and the documents
//! the interfaces print and serve ([`documents`]), in degrees and mm. Shared by the CLI and the
//! HTTP API, so that both speak exactly the same documents.

pub mod documents;
mod parse;

pub use parse::{parse, parse_bytes};
