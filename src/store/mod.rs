//! The SQLite store, and nothing else: sweeps and their designs stored chunk by chunk (each
//! chunk with its completion mark in one transaction, so a killed run resumes cleanly), merging
//! of shard databases, and the design queries (keyset pagination) shared by the CLI and the
//! HTTP API, and the service's inverse-design jobs ([`JobRow`]). Readers open the file
//! read-only and never migrate it.
//!
//! By file: `connect` opens and closes the database, `sweeps` stores sweeps chunk by chunk,
//! `query` reads designs back a page at a time, `merge` joins shard databases, `jobs` and
//! `results` keep the service's jobs and answers.

use sqlx::sqlite::SqlitePool;
use std::fmt;
use std::path::PathBuf;

mod atlas;
mod connect;
mod jobs;
mod merge;
mod query;
mod results;
mod sweeps;
pub use atlas::AtlasInfo;
pub use jobs::{JobKind, JobPage, JobRow, JobStatus, NewJob, track_key};
pub use merge::MergedSweep;
pub use query::{DesignQuery, Order, Page, RobustFilter, StoredDesign};
pub use results::result_key;
pub use sweeps::{ChunkSet, HEARTBEAT_S, SweepInfo};

/// Largest page a query returns.
pub const MAX_PAGE: u32 = 10_000;

/// The time now, as every timestamp column holds it (ISO 8601, UTC, milliseconds).
const NOW: &str = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

/// The columns of a design as stored, in the order [`Store::insert_chunk`] binds them. Every
/// read of designs selects `id, {DESIGN_COLUMNS}`.
const DESIGN_COLUMNS: &str = "sweep_id, design_index, b, h, theta1, theta2, theta3, theta_v, x_v, y_v, valid, crawls, failure, \
     failure_beta, error, class, n_change, l_mm, kappa_t_deg, l_min_mm, l_t_mm, alpha_deg, has_straight, has_left, has_right, modes, \
     failure_cause, n_anchor_change";

/// The columns every read of a sweep selects, `beating` computed: a chunk stored in the last
/// [`HEARTBEAT_S`] seconds (spelt out, as a const cannot be formatted; a test keeps them equal).
const SWEEP_COLUMNS: &str = "id, grid, options, model_version, shard_index, shard_count, chunk_size, designs, status, counts, \
     started_at, finished_at, coalesce(heartbeat_at > strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-30 seconds'), 0) AS beating";

/// A sweep database.
#[derive(Clone, Debug)]
pub struct Store {
    pool: SqlitePool,
    /// The long reads (design listings and counts): read-only connections of their own, a few,
    /// so that a flood of listings never holds a connection a job needs to write (the writer's
    /// pool itself, for a read-only store).
    reads: SqlitePool,
    path: PathBuf,
    /// Opened by [`Store::open`]; closing a writer leaves the file in rollback-journal mode.
    writer: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database: {}", sqlite_message(.0))]
    Db(sqlx::Error),
    #[error("database schema: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    /// The file is not a database of this program (not SQLite, or another program's tables).
    #[error("{0}")]
    NotAStore(String),
    /// A missing database, sweep or input file.
    #[error("{0}")]
    NotFound(String),
    /// The file cannot be opened or created as asked (a missing directory, no permission).
    #[error("{0}")]
    CannotOpen(String),
    /// A query parameter that cannot be used, and the rule it breaks (in words that do not name
    /// it): each adapter names the parameter its own way, a flag or a query parameter.
    #[error("{param}: {rule}")]
    BadQuery { param: QueryParam, rule: String },
    /// Other input that cannot be used, the field (if any) named in the words: a database to
    /// merge from that is no sweep database of this version, a sweep's grid or options that
    /// break a rule, a job ended with a status that is not final.
    #[error("{0}")]
    BadInput(String),
    /// The database holds something this version cannot read.
    #[error("database content: {0}")]
    Corrupt(String),
    /// The analysis of a chunk failed (a panic in the model).
    #[error("{0}")]
    Compute(String),
    /// Every connection for long reads stayed busy past the wait: try again.
    #[error("the database is busy with other reads; try again shortly")]
    Busy,
}

/// The parameter of a listing ([`DesignQuery`], [`Store::jobs`]) that [`StoreError::BadQuery`]
/// finds wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum QueryParam {
    /// [`DesignQuery::limit`], or the limit of [`Store::jobs`].
    Limit,
    /// [`DesignQuery::cursor`], or the cursor of [`Store::jobs`].
    Cursor,
    /// [`DesignQuery::min_l_mm`].
    MinL,
    /// [`DesignQuery::max_l_mm`].
    MaxL,
    /// [`RobustFilter::left_radius_max_mm`].
    LeftRadius,
    RightRadius,
    StraightStep,
}

/// The Rust name of the parameter; the CLI and the HTTP API each use their own.
impl fmt::Display for QueryParam {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            QueryParam::Limit => "limit",
            QueryParam::Cursor => "cursor",
            QueryParam::MinL => "min_l_mm",
            QueryParam::MaxL => "max_l_mm",
            QueryParam::LeftRadius => "left_radius_max_mm",
            QueryParam::RightRadius => "right_radius_max_mm",
            QueryParam::StraightStep => "straight_step_min_mm",
        })
    }
}

fn bad_query(param: QueryParam, rule: impl Into<String>) -> StoreError {
    StoreError::BadQuery { param, rule: rule.into() }
}

/// A page size in 1 ..= [`MAX_PAGE`].
fn check_limit(limit: u32) -> Result<(), StoreError> {
    if limit == 0 || limit > MAX_PAGE {
        return Err(bad_query(QueryParam::Limit, format!("must lie in 1..={MAX_PAGE} (got {limit})")));
    }
    Ok(())
}

/// A cursor that does not decode.
fn not_a_cursor() -> StoreError {
    bad_query(QueryParam::Cursor, "not a cursor this API made")
}

impl From<sqlx::Error> for StoreError {
    fn from(e: sqlx::Error) -> StoreError {
        match sqlite_code(&e) {
            Some(SQLITE_NOTADB) => StoreError::NotAStore("not an SQLite database".into()),
            Some(SQLITE_CANTOPEN) => StoreError::CannotOpen(
                "cannot open or create the file (is its directory there, and may it be written?)".into(),
            ),
            Some(SQLITE_READONLY) => {
                StoreError::CannotOpen("the file is read-only (sweep and merge write to it; query only reads)".into())
            }
            _ if matches!(e, sqlx::Error::PoolTimedOut) => StoreError::Busy,
            _ => StoreError::Db(e),
        }
    }
}

const SQLITE_BUSY: i32 = 5;
const SQLITE_READONLY: i32 = 8;
const SQLITE_CANTOPEN: i32 = 14;
const SQLITE_NOTADB: i32 = 26;

/// SQLite's primary result code of a database error (extended codes carry it in the low byte).
fn sqlite_code(e: &sqlx::Error) -> Option<i32> {
    match e {
        sqlx::Error::Database(d) => d.code()?.parse::<i32>().ok().map(|c| c & 0xff),
        _ => None,
    }
}

/// SQLite's own words for an error, without sqlx's "error returned from database: (code: N)".
fn sqlite_message(e: &sqlx::Error) -> String {
    match e {
        sqlx::Error::Database(d) => d.message().to_string(),
        e => e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_heartbeat_column_reads_heartbeat_s() {
        assert!(SWEEP_COLUMNS.contains(&format!("'now', '-{HEARTBEAT_S} seconds'")), "{SWEEP_COLUMNS}");
    }
}
