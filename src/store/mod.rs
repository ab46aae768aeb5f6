//! The SQLite store, and nothing else: sweeps and their designs stored chunk by chunk (each
//! chunk with its completion mark in one transaction, so a killed run resumes cleanly), merging
//! of shard databases, and the design queries (keyset pagination) shared by the CLI and the
//! HTTP API, and the service's inverse-design jobs ([`JobRow`]). Readers open the file
//! read-only and never migrate it.

use crate::error::FieldError;
use crate::model::analysis::{Class, ModeKind};
use crate::model::contact::StandError;
use crate::model::options::{MODEL_VERSION, ModelOptions};
use crate::sweep::{Counts, DesignRecord, FailureCode, Grid, Plan, Shard};
use serde::Serialize;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteRow, SqliteSynchronous};
use sqlx::{Acquire, QueryBuilder, Row, Sqlite};
use std::path::{Path, PathBuf};
use std::time::Duration;

mod jobs;
mod results;
pub use jobs::{JobPage, JobRow, JobStatus, NewJob};
pub use results::result_key;

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");

/// Rows per INSERT statement: at 27 bound values a row, under SQLite's 32766 parameters.
const INSERT_ROWS: usize = 1000;

/// Largest page a query returns.
pub const MAX_PAGE: u32 = 10_000;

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
    /// A query parameter or input that cannot be used.
    #[error("{0}")]
    Bad(#[from] FieldError),
    /// The database holds something this version cannot read.
    #[error("database content: {0}")]
    Corrupt(String),
    /// The analysis of a chunk failed (a panic in the model).
    #[error("{0}")]
    Compute(String),
}

impl From<sqlx::Error> for StoreError {
    fn from(e: sqlx::Error) -> StoreError {
        match sqlite_code(&e) {
            Some(SQLITE_NOTADB) => StoreError::NotAStore("not an SQLite database".into()),
            Some(SQLITE_CANTOPEN) => StoreError::CannotOpen("cannot open or create the file (is its directory there, and may it be written?)".into()),
            Some(SQLITE_READONLY) => StoreError::CannotOpen("the file is read-only (sweep and merge write to it; query only reads)".into()),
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

/// A pool for writing. Entering WAL mode needs the file to itself, and that lock is not waited
/// for by SQLite's busy timeout: a reader holding it for a moment is waited for here.
async fn connect_for_writing(options: SqliteConnectOptions) -> Result<SqlitePool, StoreError> {
    let mut waited = Duration::ZERO;
    loop {
        match SqlitePoolOptions::new().max_connections(4).connect_with(options.clone()).await {
            Err(e) if sqlite_code(&e) == Some(SQLITE_BUSY) && waited < Duration::from_secs(60) => {
                tokio::time::sleep(Duration::from_millis(50)).await;
                waited += Duration::from_millis(50);
            }
            other => return Ok(other?),
        }
    }
}

/// Turns the file to rollback-journal mode. Best effort: while another writer has it open it
/// stays in WAL mode, which is fine. Leaving WAL needs the file to itself, a lock SQLite's busy
/// timeout does not wait for, and a connection just closed may hold it a moment longer: a few
/// short retries.
async fn leave_wal(path: &Path) {
    let options = SqliteConnectOptions::new().filename(path).busy_timeout(Duration::from_millis(100));
    for _ in 0..10 {
        let Ok(mut conn) = sqlx::ConnectOptions::connect(&options).await else { return };
        let mode: Result<String, sqlx::Error> = sqlx::query_scalar("PRAGMA journal_mode = DELETE").fetch_one(&mut conn).await;
        let _ = sqlx::Connection::close(conn).await;
        match mode {
            Ok(m) if m.eq_ignore_ascii_case("delete") => return,
            Err(e) if sqlite_code(&e) != Some(SQLITE_BUSY) => return,
            _ => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    }
}

/// The schema version this program's migrations make.
fn schema_version() -> i64 {
    MIGRATOR.iter().map(|m| m.version).max().unwrap_or(0)
}

fn newer_schema(applied: i64) -> StoreError {
    StoreError::NotAStore(format!("written by a newer origami-crawl (schema {applied}, this version's is {})", schema_version()))
}

/// `path` with `suffix` appended to its file name, as SQLite names its -wal and -shm files.
fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.as_os_str().to_os_string();
    name.push(suffix);
    PathBuf::from(name)
}

/// Does the file's header say WAL mode (format versions 2 at bytes 18 and 19)?
fn in_wal_mode(path: &Path) -> bool {
    let mut header = [0u8; 20];
    std::fs::File::open(path).and_then(|mut f| std::io::Read::read_exact(&mut f, &mut header)).is_ok() && header[18] == 2 && header[19] == 2
}

/// Refuses a path that is there but is no file: a directory, a device (`/dev/zero`), a pipe.
/// SQLite would only say "disk I/O error".
fn not_a_file(path: &Path) -> Result<(), StoreError> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(StoreError::NotAStore("is a directory, not a database file".into())),
        Ok(m) if !m.is_file() => Err(StoreError::NotAStore("is not a regular file (a device or a pipe?), not a database file".into())),
        _ => Ok(()),
    }
}

fn bad(field: &str, rule: impl Into<String>) -> StoreError {
    StoreError::Bad(FieldError::new(field, rule))
}

/// A sweep as stored.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepInfo {
    pub id: i64,
    /// Canonical grid JSON ([`Grid::spec_json`]).
    pub grid: String,
    /// Model options JSON.
    pub options: String,
    pub model_version: String,
    pub shard: Shard,
    pub chunk_size: u64,
    /// Designs in this sweep's slice.
    pub designs: u64,
    /// "running" or "done".
    pub status: String,
    /// The counts of the designs stored so far (all of them once done); None for a sweep
    /// stored by an older version and not counted since.
    pub counts: Option<Counts>,
    /// A process stored a chunk of it in the last [`HEARTBEAT_S`] seconds: it runs.
    pub beating: bool,
    pub started_at: String,
    pub finished_at: Option<String>,
}

impl SweepInfo {
    pub fn plan(&self) -> Result<Plan, StoreError> {
        let grid: Grid = serde_json::from_str(&self.grid).map_err(|e| StoreError::Corrupt(format!("sweep {} grid: {e}", self.id)))?;
        if self.chunk_size == 0 {
            return Err(StoreError::Corrupt(format!("sweep {} has chunk size 0", self.id)));
        }
        Ok(Plan { grid, shard: self.shard, chunk_size: self.chunk_size })
    }
}

/// Which chunks of a sweep are stored: one bit per chunk of the grid, so bounded by the grid's
/// size cap rather than by memory of rows.
#[derive(Clone, Debug)]
pub struct ChunkSet {
    bits: Vec<u64>,
    len: u64,
    n_chunks: u64,
}

impl ChunkSet {
    pub fn new(n_chunks: u64) -> ChunkSet {
        ChunkSet { bits: vec![0; n_chunks.div_ceil(64) as usize], len: 0, n_chunks }
    }
    pub fn contains(&self, chunk: u64) -> bool {
        chunk < self.n_chunks && self.bits[(chunk / 64) as usize] & (1 << (chunk % 64)) != 0
    }
    /// Ignores chunks outside the grid.
    pub fn insert(&mut self, chunk: u64) {
        if chunk >= self.n_chunks {
            return;
        }
        let w = &mut self.bits[(chunk / 64) as usize];
        if *w & (1 << (chunk % 64)) == 0 {
            self.len += 1;
        }
        *w |= 1 << (chunk % 64);
    }
    pub fn len(&self) -> u64 {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// A stored design: its row id, its sweep, and the record.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct StoredDesign {
    pub id: i64,
    pub sweep_id: i64,
    #[serde(flatten)]
    pub record: DesignRecord,
    /// In listings: the row id of this design's mirror image in the same sweep (its crease
    /// pattern reflected about the sheet's vertical mid-line: the same motion mirrored, a left
    /// turn for a right one, the same L and |κ_T|), when the sweep holds it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mirror_id: Option<i64>,
}

/// What a query is ordered by. Ties (and the default order) go by grid index.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Order {
    /// Grid order.
    #[default]
    Index,
    L,
    LMin,
    LT,
    Alpha,
    /// |κ_T|: the straightest crawlers first (ascending).
    KappaT,
}

impl Order {
    pub const ALL: [Order; 6] = [Order::Index, Order::L, Order::LMin, Order::LT, Order::Alpha, Order::KappaT];

    /// The API name: index, L, L_min, L_T, alpha, kappa_T.
    pub fn name(self) -> &'static str {
        match self {
            Order::Index => "index",
            Order::L => "L",
            Order::LMin => "L_min",
            Order::LT => "L_T",
            Order::Alpha => "alpha",
            Order::KappaT => "kappa_T",
        }
    }

    pub fn from_name(name: &str) -> Option<Order> {
        Order::ALL.into_iter().find(|o| o.name() == name)
    }

    /// The metric column; None for grid order.
    fn column(self) -> Option<&'static str> {
        match self {
            Order::Index => None,
            Order::L => Some("l_mm"),
            Order::LMin => Some("l_min_mm"),
            Order::LT => Some("l_t_mm"),
            Order::Alpha => Some("alpha_deg"),
            Order::KappaT => Some("abs(kappa_t_deg)"),
        }
    }

    /// The metric of a record this order sorts by.
    pub fn value(self, r: &DesignRecord) -> Option<f64> {
        match self {
            Order::Index => None,
            Order::L => r.l_mm,
            Order::LMin => r.l_min_mm,
            Order::LT => r.l_t_mm,
            Order::Alpha => r.alpha_deg,
            Order::KappaT => r.kappa_t_deg.map(f64::abs),
        }
    }
}

/// Designs of one sweep that pass every given filter. Ordering by a metric keeps only the
/// designs that have it (the valid ones).
#[derive(Clone, Debug, PartialEq)]
pub struct DesignQuery {
    /// None: the latest sweep.
    pub sweep_id: Option<i64>,
    pub class: Option<Class>,
    /// Only designs with a class (valid, crawling, classified).
    pub classified: bool,
    /// L ≥ this, mm.
    pub min_l_mm: Option<f64>,
    /// L ≤ this, mm.
    pub max_l_mm: Option<f64>,
    pub max_n_change: Option<u32>,
    /// N_change exactly this.
    pub n_change: Option<u32>,
    /// The design has every one of these mode kinds.
    pub modes: Vec<ModeKind>,
    /// One design of each mirror pair (the one first in grid order); not in [`Self::matches`].
    pub distinct: bool,
    pub order: Order,
    pub descending: bool,
    /// 1 ..= [`MAX_PAGE`].
    pub limit: u32,
    /// From the previous page's `next_cursor`.
    pub cursor: Option<String>,
}

impl Default for DesignQuery {
    fn default() -> Self {
        DesignQuery {
            sweep_id: None,
            class: None,
            classified: false,
            min_l_mm: None,
            max_l_mm: None,
            max_n_change: None,
            n_change: None,
            modes: Vec::new(),
            distinct: false,
            order: Order::Index,
            descending: false,
            limit: 100,
            cursor: None,
        }
    }
}

impl DesignQuery {
    /// Does a record pass the filters (the in-memory twin of the SQL, for checks)?
    pub fn matches(&self, r: &DesignRecord) -> bool {
        self.class.is_none_or(|c| r.class == Some(c))
            && (!self.classified || r.class.is_some())
            && self.min_l_mm.is_none_or(|m| r.l_mm.is_some_and(|l| l >= m))
            && self.max_l_mm.is_none_or(|m| r.l_mm.is_some_and(|l| l <= m))
            && self.max_n_change.is_none_or(|k| r.n_change.is_some_and(|n| n <= k))
            && self.n_change.is_none_or(|k| r.n_change == Some(k))
            && self.modes.iter().all(|k| r.has_mode(*k))
            && (self.order == Order::Index || self.order.value(r).is_some())
    }
}

/// One page of a query; pass `next_cursor` back for the next one (None: no more rows).
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Page {
    pub sweep_id: i64,
    pub rows: Vec<StoredDesign>,
    pub next_cursor: Option<String>,
}

/// Where a page ended: the last row's (order value, grid index), tied to the query's sweep,
/// order and direction so that it cannot silently continue a different listing.
#[derive(Clone, Debug, PartialEq)]
struct Cursor {
    sweep_id: i64,
    order: Order,
    descending: bool,
    value: Option<f64>,
    index: u64,
}

impl Cursor {
    fn encode(&self) -> String {
        let value = self.value.map_or("-".to_string(), |v| format!("{:016x}", v.to_bits()));
        let dir = if self.descending { "desc" } else { "asc" };
        format!("{}.{}.{}.{}.{}", self.sweep_id, self.order.name(), dir, value, self.index)
    }

    fn decode(s: &str) -> Option<Cursor> {
        let mut parts = s.split('.');
        let sweep_id = parts.next()?.parse().ok()?;
        let order = Order::from_name(parts.next()?)?;
        let descending = match parts.next()? {
            "asc" => false,
            "desc" => true,
            _ => return None,
        };
        let value = match parts.next()? {
            "-" => None,
            hex => Some(f64::from_bits(u64::from_str_radix(hex, 16).ok()?)).filter(|v| v.is_finite()),
        };
        let index = parts.next()?.parse().ok()?;
        if parts.next().is_some() || (order == Order::Index) != value.is_none() {
            return None;
        }
        Some(Cursor { sweep_id, order, descending, value, index })
    }
}

/// What one input added to a merged database.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MergedSweep {
    /// The sweep in the input.
    pub from_sweep: i64,
    pub from_shard: Shard,
    /// The whole-grid sweep it joined in the merged database.
    pub sweep_id: i64,
    /// Designs new to the merged database.
    pub added: u64,
    pub status: String,
}

/// A sweep database.
#[derive(Clone, Debug)]
pub struct Store {
    pool: SqlitePool,
    path: PathBuf,
    /// Opened by [`Store::open`]; closing a writer leaves the file in rollback-journal mode.
    writer: bool,
}

impl Store {
    /// Opens the database for writing, creating the file if missing, and applies the migrations.
    /// A file that already holds another program's tables is refused rather than written into.
    pub async fn open(path: &Path) -> Result<Store, StoreError> {
        let options = SqliteConnectOptions::new()
            .filename(path)
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(Duration::from_secs(60))
            // 64 MiB page cache: the metric indexes take random inserts.
            .pragma("cache_size", "-65536");
        not_a_file(path)?;
        if std::fs::metadata(path).is_ok_and(|m| m.len() > 0) {
            Store::refuse_foreign(path).await?;
        }
        let pool = connect_for_writing(options).await?;
        let store = Store { pool, path: path.to_path_buf(), writer: true };
        if let Err(e) = store.migrate().await {
            store.pool.close().await;
            return Err(e);
        }
        Ok(store)
    }

    /// Refuses, before writing a byte, a file that is not SQLite or holds another program's
    /// tables: a mistyped --db must not gain sweep tables.
    async fn refuse_foreign(path: &Path) -> Result<(), StoreError> {
        let options = SqliteConnectOptions::new().filename(path).read_only(true).busy_timeout(Duration::from_secs(10));
        let mut conn = sqlx::ConnectOptions::connect(&options).await?;
        let tables: Result<Vec<String>, sqlx::Error> = sqlx::query_scalar("SELECT name FROM sqlite_master WHERE type = 'table'").fetch_all(&mut conn).await;
        let _ = sqlx::Connection::close(conn).await;
        let tables = tables?;
        if !tables.is_empty() && !tables.iter().any(|t| t == "_sqlx_migrations") {
            return Err(StoreError::NotAStore("not an origami-crawl database (it holds other tables)".into()));
        }
        Ok(())
    }

    async fn migrate(&self) -> Result<(), StoreError> {
        match MIGRATOR.run(&self.pool).await {
            Ok(()) => Ok(()),
            Err(sqlx::migrate::MigrateError::Execute(db)) => Err(StoreError::from(db)),
            Err(sqlx::migrate::MigrateError::VersionMissing(v)) => Err(newer_schema(v)),
            Err(e) => Err(e.into()),
        }
    }

    /// Opens an existing database read-only: nothing is created, migrated or written, so a
    /// typo leaves no file behind and an archive on read-only media can be queried. It must be
    /// a database this version wrote.
    pub async fn open_read_only(path: &Path) -> Result<Store, StoreError> {
        not_a_file(path)?;
        if !path.is_file() {
            return Err(StoreError::NotFound(format!("no database at {}", path.display())));
        }
        let options = SqliteConnectOptions::new().filename(path).read_only(true).busy_timeout(Duration::from_secs(10));
        match Store::connect_checked(path, options.clone()).await {
            // A WAL-mode file needs a -shm beside it; on read-only media none can be made (the
            // first read says so, not the connect). With no -wal file no writer has it open, so
            // it can be read as immutable.
            Err(StoreError::CannotOpen(_)) if in_wal_mode(path) && !sibling(path, "-wal").exists() => Store::connect_checked(path, options.immutable(true)).await,
            other => other,
        }
    }

    /// A read-only pool over a database whose schema is this version's.
    async fn connect_checked(path: &Path, options: SqliteConnectOptions) -> Result<Store, StoreError> {
        let store = Store::connect_read_only(path, options).await?;
        if let Err(e) = store.check_schema().await {
            store.pool.close().await;
            return Err(e);
        }
        Ok(store)
    }

    async fn connect_read_only(path: &Path, options: SqliteConnectOptions) -> Result<Store, StoreError> {
        let pool = SqlitePoolOptions::new().max_connections(4).connect_with(options).await?;
        Ok(Store { pool, path: path.to_path_buf(), writer: false })
    }

    /// The schema is the one this program's migrations make, all of them applied.
    async fn check_schema(&self) -> Result<(), StoreError> {
        let tables: i64 = sqlx::query_scalar("SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name IN ('sweeps', 'designs', 'sweep_chunks', '_sqlx_migrations')")
            .fetch_one(&self.pool)
            .await?;
        if tables != 4 {
            return Err(StoreError::NotAStore("not an origami-crawl database (no sweep tables)".into()));
        }
        let applied: i64 = sqlx::query_scalar("SELECT coalesce(max(version), 0) FROM _sqlx_migrations WHERE success").fetch_one(&self.pool).await?;
        let ours = schema_version();
        if applied > ours {
            return Err(newer_schema(applied));
        }
        if applied < ours {
            return Err(StoreError::NotAStore(format!(
                "written by an older origami-crawl (schema {applied}, this version's is {ours}); open it once for writing (sweep or merge) to migrate it"
            )));
        }
        Ok(())
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Closes the connections (checkpointing the WAL). A writer then turns the file back to
    /// rollback-journal mode when no one else has it open, so that readers need no -wal or
    /// -shm file beside it: an archive on read-only media opens, and a query creates nothing.
    pub async fn close(self) {
        self.pool.close().await;
        if self.writer {
            leave_wal(&self.path).await;
        }
    }

    /// The sweep of this plan and these options, created if new (re-running resumes it).
    pub async fn begin_sweep(&self, plan: &Plan, options: &ModelOptions) -> Result<SweepInfo, StoreError> {
        let options_json = serde_json::to_string(options).map_err(|e| bad("options", e.to_string()))?;
        let mut conn = self.pool.acquire().await?;
        let id = find_or_create_sweep(&mut conn, &plan.grid.spec_json(), &options_json, MODEL_VERSION, plan.shard, plan.chunk_size, plan.designs()).await?;
        drop(conn);
        self.sweep(id).await?.ok_or_else(|| StoreError::NotFound(format!("sweep {id}")))
    }

    pub async fn sweep(&self, id: i64) -> Result<Option<SweepInfo>, StoreError> {
        let row = sqlx::query(SWEEP_SELECT_BY_ID).bind(id).fetch_optional(&self.pool).await?;
        row.map(|r| sweep_from_row(&r)).transpose()
    }

    /// Every sweep, oldest first.
    pub async fn sweeps(&self) -> Result<Vec<SweepInfo>, StoreError> {
        let rows = sqlx::query(SWEEP_SELECT_ALL).fetch_all(&self.pool).await?;
        rows.iter().map(sweep_from_row).collect()
    }

    /// The most recently created sweep.
    pub async fn latest_sweep(&self) -> Result<Option<i64>, StoreError> {
        Ok(sqlx::query_scalar("SELECT max(id) FROM sweeps").fetch_one(&self.pool).await?)
    }

    /// The chunks of a sweep already stored.
    pub async fn done_chunks(&self, sweep_id: i64, n_chunks: u64) -> Result<ChunkSet, StoreError> {
        let mut set = ChunkSet::new(n_chunks);
        let mut after = -1i64;
        // Paged, so that a huge grid's bookkeeping never sits in memory as rows.
        loop {
            let page: Vec<i64> = sqlx::query_scalar("SELECT chunk FROM sweep_chunks WHERE sweep_id = ? AND chunk > ? ORDER BY chunk LIMIT 65536")
                .bind(sweep_id)
                .bind(after)
                .fetch_all(&self.pool)
                .await?;
            let Some(&last) = page.last() else { break };
            page.iter().for_each(|&c| set.insert(c as u64));
            after = last;
        }
        Ok(set)
    }

    /// Stores one chunk's records and marks the chunk done, in one transaction. Designs already
    /// stored (another run of the same sweep) are left as they are.
    pub async fn insert_chunk(&self, sweep_id: i64, chunk: u64, records: &[DesignRecord]) -> Result<(), StoreError> {
        let mut tx = self.pool.begin().await?;
        for batch in records.chunks(INSERT_ROWS) {
            let mut qb = QueryBuilder::<Sqlite>::new(format!("INSERT INTO designs ({DESIGN_COLUMNS}) "));
            let mut bad_modes = None;
            qb.push_values(batch, |mut b, r| {
                let modes = if r.modes.is_empty() { None } else { serde_json::to_string(&r.modes).map_err(|e| bad_modes = Some(e.to_string())).ok() };
                let d = &r.design;
                b.push_bind(sweep_id)
                    .push_bind(r.index as i64)
                    .push_bind(d.b)
                    .push_bind(d.h)
                    .push_bind(d.theta1)
                    .push_bind(d.theta2)
                    .push_bind(d.theta3)
                    .push_bind(d.theta_v)
                    .push_bind(d.x_v)
                    .push_bind(d.y_v)
                    .push_bind(r.valid)
                    .push_bind(r.crawls)
                    .push_bind(r.failure.map(FailureCode::name))
                    .push_bind(r.failure_beta)
                    .push_bind(r.error.clone())
                    .push_bind(r.class.map(|c| c.name()))
                    .push_bind(r.n_change.map(i64::from))
                    .push_bind(r.l_mm)
                    .push_bind(r.kappa_t_deg)
                    .push_bind(r.l_min_mm)
                    .push_bind(r.l_t_mm)
                    .push_bind(r.alpha_deg)
                    .push_bind(r.has_mode(ModeKind::Straight))
                    .push_bind(r.has_mode(ModeKind::Left))
                    .push_bind(r.has_mode(ModeKind::Right))
                    .push_bind(modes)
                    .push_bind(r.failure_cause.map(|c| c.name()))
                    .push_bind(r.n_anchor_change.map(i64::from));
            });
            if let Some(e) = bad_modes {
                return Err(StoreError::Compute(format!("chunk {chunk}: modes not serialisable: {e}")));
            }
            qb.push(" ON CONFLICT (sweep_id, design_index) DO NOTHING");
            qb.build().execute(&mut *tx).await?;
        }
        let new_chunk = sqlx::query(
            "INSERT INTO sweep_chunks (sweep_id, chunk, designs, finished_at)
             VALUES (?, ?, ?, strftime('%Y-%m-%dT%H:%M:%fZ', 'now')) ON CONFLICT DO NOTHING",
        )
        .bind(sweep_id)
        .bind(chunk as i64)
        .bind(records.len() as i64)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        // The counts so far, kept with the sweep: a chunk stored by another run is not
        // counted twice, and a sweep not counted yet is counted once, this chunk with it.
        if new_chunk == 1 {
            let stored: Option<String> = sqlx::query_scalar("SELECT counts FROM sweeps WHERE id = ?").bind(sweep_id).fetch_one(&mut *tx).await?;
            let counts = match stored.map(|c| serde_json::from_str::<Counts>(&c)) {
                Some(Ok(mut c)) => {
                    records.iter().for_each(|r| c.add(r));
                    c
                }
                _ => count_designs(&mut *tx, sweep_id).await?,
            };
            sqlx::query("UPDATE sweeps SET counts = ? WHERE id = ? AND status = 'running'")
                .bind(serde_json::to_string(&counts).expect("counts serialise"))
                .bind(sweep_id)
                .execute(&mut *tx)
                .await?;
        }
        sqlx::query("UPDATE sweeps SET heartbeat_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ?").bind(sweep_id).execute(&mut *tx).await?;
        tx.commit().await?;
        Ok(())
    }

    /// The run of a sweep has ended (stopped or finished): no longer beating, so that a server
    /// started again at once resumes it rather than leaving it to a process that is gone.
    pub async fn end_heartbeat(&self, sweep_id: i64) -> Result<(), StoreError> {
        sqlx::query("UPDATE sweeps SET heartbeat_at = NULL WHERE id = ?").bind(sweep_id).execute(&self.pool).await?;
        Ok(())
    }

    /// Counts a sweep stored before counts were kept as chunks commit, and keeps the count.
    pub async fn recount(&self, sweep_id: i64) -> Result<Counts, StoreError> {
        let counts = self.counts(sweep_id).await?;
        sqlx::query("UPDATE sweeps SET counts = ? WHERE id = ? AND status = 'running'")
            .bind(serde_json::to_string(&counts).expect("counts serialise"))
            .bind(sweep_id)
            .execute(&self.pool)
            .await?;
        Ok(counts)
    }

    /// The counts of what a sweep has stored so far: one pass over its designs, a sum for every
    /// failure, cause and class by its API name.
    pub async fn counts(&self, sweep_id: i64) -> Result<Counts, StoreError> {
        count_designs(&self.pool, sweep_id).await
    }

    /// Marks the sweep done with its counts if every chunk of its slice is stored; returns the
    /// counts then (None while chunks are missing). Idempotent.
    pub async fn finish_sweep(&self, sweep_id: i64) -> Result<Option<Counts>, StoreError> {
        let info = self.sweep(sweep_id).await?.ok_or_else(|| StoreError::NotFound(format!("sweep {sweep_id}")))?;
        if let (Some(counts), "done") = (info.counts, info.status.as_str()) {
            return Ok(Some(counts));
        }
        let expected = info.plan()?.chunks().count() as i64;
        let stored: i64 = sqlx::query_scalar("SELECT count(*) FROM sweep_chunks WHERE sweep_id = ?").bind(sweep_id).fetch_one(&self.pool).await?;
        if stored < expected {
            return Ok(None);
        }
        let counts = self.counts(sweep_id).await?;
        let json = serde_json::to_string(&counts).expect("counts serialise");
        sqlx::query("UPDATE sweeps SET status = 'done', counts = ?, finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ?")
            .bind(json)
            .bind(sweep_id)
            .execute(&self.pool)
            .await?;
        // Approximate statistics so the planner picks the right index for queries.
        sqlx::query("PRAGMA analysis_limit = 1000").execute(&self.pool).await?;
        sqlx::query("ANALYZE").execute(&self.pool).await?;
        Ok(Some(counts))
    }

    /// Every stored design of a sweep, in grid order (checks and exports; small sweeps).
    pub async fn designs(&self, sweep_id: i64) -> Result<Vec<StoredDesign>, StoreError> {
        let sql = format!("SELECT id, {DESIGN_COLUMNS} FROM designs WHERE sweep_id = ? ORDER BY design_index");
        let rows = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(sweep_id).fetch_all(&self.pool).await?;
        rows.iter().map(design_from_row).collect()
    }

    /// One stored design by its row id.
    pub async fn design(&self, id: i64) -> Result<Option<StoredDesign>, StoreError> {
        let sql = format!("SELECT id, {DESIGN_COLUMNS} FROM designs WHERE id = ?");
        let row = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(id).fetch_optional(&self.pool).await?;
        row.as_ref().map(design_from_row).transpose()
    }

    /// One page of designs matching the query.
    pub async fn query(&self, q: &DesignQuery) -> Result<Page, StoreError> {
        if q.limit == 0 || q.limit > MAX_PAGE {
            return Err(bad("limit", format!("must lie in 1..={MAX_PAGE} (got {})", q.limit)));
        }
        for (name, value) in [("min_L", q.min_l_mm), ("max_L", q.max_l_mm)] {
            if value.is_some_and(|m| !m.is_finite()) {
                return Err(bad(name, "must be a finite number"));
            }
        }
        let sweep_id = match q.sweep_id {
            Some(id) => {
                if self.sweep(id).await?.is_none() {
                    return Err(StoreError::NotFound(format!("no sweep {id} in {}", self.path.display())));
                }
                id
            }
            None => self.latest_sweep().await?.ok_or_else(|| StoreError::NotFound(format!("no sweep in {}", self.path.display())))?,
        };
        let cursor = match &q.cursor {
            None => None,
            Some(s) => {
                let c = Cursor::decode(s).ok_or_else(|| bad("cursor", "not a cursor this API made"))?;
                if (c.sweep_id, c.order, c.descending) != (sweep_id, q.order, q.descending) {
                    return Err(bad("cursor", "made for another sweep, order or direction"));
                }
                Some(c)
            }
        };

        let mut qb = QueryBuilder::<Sqlite>::new(format!("SELECT id, {DESIGN_COLUMNS}, (SELECT m.id FROM designs m WHERE {MIRROR} LIMIT 1) FROM designs WHERE sweep_id = "));
        qb.push_bind(sweep_id);
        if let Some(c) = q.class {
            qb.push(" AND class = ").push_bind(c.name());
        }
        if q.classified {
            qb.push(" AND class IS NOT NULL");
        }
        if q.distinct {
            qb.push(format!(" AND NOT EXISTS (SELECT 1 FROM designs m WHERE {MIRROR} AND m.design_index < designs.design_index)"));
        }
        if let Some(m) = q.min_l_mm {
            qb.push(" AND l_mm >= ").push_bind(m);
        }
        if let Some(m) = q.max_l_mm {
            qb.push(" AND l_mm <= ").push_bind(m);
        }
        if let Some(k) = q.max_n_change {
            qb.push(" AND n_change <= ").push_bind(i64::from(k));
        }
        if let Some(k) = q.n_change {
            qb.push(" AND n_change = ").push_bind(i64::from(k));
        }
        for kind in &q.modes {
            qb.push(match kind {
                ModeKind::Straight => " AND has_straight = 1",
                ModeKind::Left => " AND has_left = 1",
                ModeKind::Right => " AND has_right = 1",
            });
        }
        let (cmp, cmp_eq, dir) = if q.descending { ("<", "<=", "DESC") } else { (">", ">=", "ASC") };
        match q.order.column() {
            None => {
                if let Some(c) = &cursor {
                    qb.push(format!(" AND design_index {cmp} ")).push_bind(c.index as i64);
                }
                qb.push(format!(" ORDER BY design_index {dir}"));
            }
            Some(col) => {
                qb.push(format!(" AND {col} IS NOT NULL"));
                if let Some(c) = &cursor {
                    let v = c.value.expect("decoded metric cursors carry a value");
                    // The redundant range term lets SQLite seek the index to the cursor.
                    qb.push(format!(" AND {col} {cmp_eq} ")).push_bind(v);
                    qb.push(format!(" AND ({col} {cmp} ")).push_bind(v);
                    qb.push(format!(" OR design_index {cmp} ")).push_bind(c.index as i64).push(")");
                }
                qb.push(format!(" ORDER BY {col} {dir}, design_index {dir}"));
            }
        }
        // One row more than asked tells whether another page exists.
        qb.push(" LIMIT ").push_bind(i64::from(q.limit) + 1);
        let rows = qb.build().fetch_all(&self.pool).await?;
        let mut rows = rows.iter().map(|r| Ok(StoredDesign { mirror_id: r.try_get(design_column_count() + 1)?, ..design_from_row(r)? })).collect::<Result<Vec<_>, StoreError>>()?;
        let more = rows.len() > q.limit as usize;
        rows.truncate(q.limit as usize);
        let next_cursor = match rows.last() {
            Some(last) if more => Some(Cursor { sweep_id, order: q.order, descending: q.descending, value: q.order.value(&last.record), index: last.record.index }.encode()),
            _ => None,
        };
        Ok(Page { sweep_id, rows, next_cursor })
    }

    /// Copies every sweep of the database at `input` into this one. Sweeps of the same grid,
    /// options, model version and chunk size join one whole-grid sweep, whatever shard they
    /// were, so merged shards equal the unsharded run. Idempotent: designs and chunks already
    /// here are skipped. Each input sweep is copied in one transaction.
    pub async fn merge_from(&self, input: &Path) -> Result<Vec<MergedSweep>, StoreError> {
        if !input.is_file() {
            return Err(StoreError::NotFound(format!("no database at {}", input.display())));
        }
        let name = input.to_str().ok_or_else(|| bad("input", "the path must be valid UTF-8"))?.to_string();
        let mut conn = self.pool.acquire().await?;
        sqlx::query("ATTACH DATABASE ? AS merge_src").bind(&name).persistent(false).execute(&mut *conn).await.map_err(|e| match StoreError::from(e) {
            StoreError::NotAStore(rule) | StoreError::CannotOpen(rule) => bad("input", rule),
            e => bad("input", format!("cannot open as a database: {e}")),
        })?;
        let result = merge_attached(&mut conn).await;
        // Detach whatever happened, so the pooled connection is clean again.
        let detached = sqlx::query("DETACH DATABASE merge_src").persistent(false).execute(&mut *conn).await;
        let merged = result?;
        detached?;
        drop(conn);
        for m in &merged {
            self.finish_sweep(m.sweep_id).await?;
        }
        let mut out = Vec::with_capacity(merged.len());
        for mut m in merged {
            m.status = self.sweep(m.sweep_id).await?.map_or_else(String::new, |s| s.status);
            out.push(m);
        }
        Ok(out)
    }
}

async fn find_or_create_sweep(
    conn: &mut sqlx::SqliteConnection,
    grid: &str,
    options: &str,
    model_version: &str,
    shard: Shard,
    chunk_size: u64,
    designs: u64,
) -> Result<i64, StoreError> {
    sqlx::query(
        "INSERT INTO sweeps (grid, options, model_version, shard_index, shard_count, chunk_size, designs, status, started_at)
         VALUES (?, ?, ?, ?, ?, ?, ?, 'running', strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
         ON CONFLICT (grid, options, model_version, shard_index, shard_count, chunk_size) DO NOTHING",
    )
    .bind(grid)
    .bind(options)
    .bind(model_version)
    .bind(shard.index as i64)
    .bind(shard.count as i64)
    .bind(chunk_size as i64)
    .bind(designs as i64)
    .execute(&mut *conn)
    .await?;
    let id = sqlx::query_scalar("SELECT id FROM sweeps WHERE grid = ? AND options = ? AND model_version = ? AND shard_index = ? AND shard_count = ? AND chunk_size = ?")
        .bind(grid)
        .bind(options)
        .bind(model_version)
        .bind(shard.index as i64)
        .bind(shard.count as i64)
        .bind(chunk_size as i64)
        .fetch_one(&mut *conn)
        .await?;
    Ok(id)
}

/// [`Store::counts`] on any connection (a transaction's too).
async fn count_designs<'e>(db: impl sqlx::Executor<'e, Database = Sqlite>, sweep_id: i64) -> Result<Counts, StoreError> {
    let sum = |column: &str, name: &str| format!("coalesce(sum({column} = '{name}'), 0)");
    let mut terms = vec!["count(*)".to_string(), "coalesce(sum(valid), 0)".into(), "coalesce(sum(valid AND crawls), 0)".into(), "coalesce(sum(class IS NOT NULL), 0)".into()];
    terms.extend(FailureCode::ALL.iter().map(|f| sum("failure", f.name())));
    terms.extend(StandError::ALL.iter().map(|c| sum("failure_cause", c.name())));
    terms.extend(Class::ALL.iter().map(|c| sum("class", c.name())));
    let sql = format!("SELECT {} FROM designs WHERE sweep_id = ?", terms.join(", "));
    let row = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(sweep_id).fetch_one(db).await?;
    let n = |i: usize| -> Result<u64, StoreError> { Ok(row.try_get::<i64, _>(i)?.max(0) as u64) };
    let mut c = Counts { designs: n(0)?, valid: n(1)?, crawl: n(2)?, classified: n(3)?, ..Counts::default() };
    let mut k = 4;
    for f in FailureCode::ALL {
        *c.failure_mut(f) = n(k)?;
        k += 1;
    }
    for cause in StandError::ALL {
        *c.cause_mut(cause) = n(k)?;
        k += 1;
    }
    for class in Class::ALL {
        *c.class_mut(class) = n(k)?;
        k += 1;
    }
    Ok(c)
}

async fn merge_attached(conn: &mut sqlx::SqliteConnection) -> Result<Vec<MergedSweep>, StoreError> {
    let is_store: i64 =
        sqlx::query_scalar("SELECT count(*) FROM merge_src.sqlite_master WHERE type = 'table' AND name IN ('sweeps', 'designs', 'sweep_chunks', '_sqlx_migrations')")
            .persistent(false)
            .fetch_one(&mut *conn)
            .await
            .map_err(|e| match StoreError::from(e) {
                StoreError::NotAStore(rule) => bad("input", rule),
                e => bad("input", format!("not a sweep database: {e}")),
            })?;
    if is_store != 4 {
        return Err(bad("input", "not an origami-crawl database (no sweep tables)"));
    }
    let theirs: i64 = sqlx::query_scalar("SELECT coalesce(max(version), 0) FROM merge_src._sqlx_migrations WHERE success").persistent(false).fetch_one(&mut *conn).await?;
    let ours = schema_version();
    if theirs != ours {
        let age = if theirs < ours { "an older" } else { "a newer" };
        return Err(bad("input", format!("written by {age} origami-crawl (schema {theirs}, this version's is {ours}); open it with this version first")));
    }
    let sources = sqlx::query("SELECT id, grid, options, model_version, shard_index, shard_count, chunk_size, started_at FROM merge_src.sweeps ORDER BY id")
        .persistent(false)
        .fetch_all(&mut *conn)
        .await?;
    let mut merged = Vec::with_capacity(sources.len());
    for src in &sources {
        let (src_id, grid, options, version): (i64, String, String, String) = (src.try_get(0)?, src.try_get(1)?, src.try_get(2)?, src.try_get(3)?);
        let from_shard = Shard { index: src.try_get::<i64, _>(4)? as u32, count: src.try_get::<i64, _>(5)? as u32 };
        let chunk_size: i64 = src.try_get(6)?;
        let started_at: String = src.try_get(7)?;
        let parsed: Grid = serde_json::from_str(&grid).map_err(|e| StoreError::Corrupt(format!("input sweep {src_id} grid: {e}")))?;
        let mut tx = conn.begin().await?;
        let target = find_or_create_sweep(&mut tx, &grid, &options, &version, Shard::WHOLE, chunk_size as u64, parsed.len()).await?;
        let added = sqlx::query(MERGE_DESIGNS).bind(target).bind(src_id).persistent(false).execute(&mut *tx).await?.rows_affected();
        sqlx::query(
            "INSERT INTO sweep_chunks (sweep_id, chunk, designs, finished_at)
             SELECT ?, chunk, designs, finished_at FROM merge_src.sweep_chunks WHERE sweep_id = ? ON CONFLICT DO NOTHING",
        )
        .bind(target)
        .bind(src_id)
        .persistent(false)
        .execute(&mut *tx)
        .await?;
        // Designs came in beside the chunks' own path: an unfinished sweep is counted afresh.
        sqlx::query("UPDATE sweeps SET started_at = min(started_at, ?), counts = CASE WHEN status = 'done' THEN counts END WHERE id = ?")
            .bind(started_at)
            .bind(target)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        merged.push(MergedSweep { from_sweep: src_id, from_shard, sweep_id: target, added, status: String::new() });
    }
    Ok(merged)
}

const DESIGN_COLUMNS: &str = "sweep_id, design_index, b, h, theta1, theta2, theta3, theta_v, x_v, y_v, valid, crawls, failure, \
     failure_beta, error, class, n_change, l_mm, kappa_t_deg, l_min_mm, l_t_mm, alpha_deg, has_straight, has_left, has_right, modes, \
     failure_cause, n_anchor_change";

/// Columns of `SELECT id, {DESIGN_COLUMNS}` after the id, counted from the list itself so that
/// a new column cannot shift what follows it.
fn design_column_count() -> usize {
    DESIGN_COLUMNS.split(',').count()
}

/// Row `m` is the mirror image of row `designs`: the crease pattern reflected about the sheet's
/// vertical mid-line (x → b − x). Reflection reverses the creases' order, so that C stays the
/// valley: θ1' = θ4, θ2' = θ3, θ3' = θ2, θv' = 180° − θv (mod 360°), x_v' = b − x_v, y_v' = y_v.
/// The exact terms let SQLite seek `designs_mirror`; the computed ones allow rounding.
const MIRROR: &str = "m.sweep_id = designs.sweep_id AND m.theta2 = designs.theta3 AND m.theta3 = designs.theta2 AND m.y_v = designs.y_v \
     AND m.b = designs.b AND m.h = designs.h AND abs(m.theta1 - (360.0 - designs.theta1 - designs.theta2 - designs.theta3)) < 1e-6 \
     AND abs(m.x_v - (designs.b - designs.x_v)) < 1e-6 \
     AND abs((m.theta_v + designs.theta_v - 180.0) - 360.0 * round((m.theta_v + designs.theta_v - 180.0) / 360.0)) < 1e-6";

const MERGE_DESIGNS: &str = "INSERT INTO designs (sweep_id, design_index, b, h, theta1, theta2, theta3, theta_v, x_v, y_v, valid, crawls, \
     failure, failure_beta, error, class, n_change, l_mm, kappa_t_deg, l_min_mm, l_t_mm, alpha_deg, has_straight, has_left, has_right, modes, \
     failure_cause, n_anchor_change)
     SELECT ?, design_index, b, h, theta1, theta2, theta3, theta_v, x_v, y_v, valid, crawls, failure, failure_beta, error, class, n_change, \
     l_mm, kappa_t_deg, l_min_mm, l_t_mm, alpha_deg, has_straight, has_left, has_right, modes, failure_cause, n_anchor_change
     FROM merge_src.designs WHERE sweep_id = ? ON CONFLICT (sweep_id, design_index) DO NOTHING";

/// How recent a sweep's last stored chunk must be for it to count as running elsewhere, s.
pub const HEARTBEAT_S: u64 = 30;

const SWEEP_SELECT_BY_ID: &str = "SELECT id, grid, options, model_version, shard_index, shard_count, chunk_size, designs, status, counts, \
     started_at, finished_at, coalesce(heartbeat_at > strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-30 seconds'), 0) FROM sweeps WHERE id = ?";
const SWEEP_SELECT_ALL: &str = "SELECT id, grid, options, model_version, shard_index, shard_count, chunk_size, designs, status, counts, \
     started_at, finished_at, coalesce(heartbeat_at > strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-30 seconds'), 0) FROM sweeps ORDER BY id";

fn sweep_from_row(r: &SqliteRow) -> Result<SweepInfo, StoreError> {
    let id: i64 = r.try_get(0)?;
    let counts: Option<String> = r.try_get(9)?;
    let counts = counts.map(|c| serde_json::from_str(&c).map_err(|e| StoreError::Corrupt(format!("sweep {id} counts: {e}")))).transpose()?;
    Ok(SweepInfo {
        id,
        grid: r.try_get(1)?,
        options: r.try_get(2)?,
        model_version: r.try_get(3)?,
        shard: Shard { index: r.try_get::<i64, _>(4)? as u32, count: r.try_get::<i64, _>(5)? as u32 },
        chunk_size: r.try_get::<i64, _>(6)?.max(0) as u64,
        designs: r.try_get::<i64, _>(7)?.max(0) as u64,
        status: r.try_get(8)?,
        counts,
        started_at: r.try_get(10)?,
        finished_at: r.try_get(11)?,
        beating: r.try_get::<i64, _>(12)? != 0,
    })
}

/// A row of `SELECT id, {DESIGN_COLUMNS}`.
fn design_from_row(r: &SqliteRow) -> Result<StoredDesign, StoreError> {
    let id: i64 = r.try_get(0)?;
    let corrupt = |what: &str| StoreError::Corrupt(format!("design {id}: {what}"));
    let failure: Option<String> = r.try_get(13)?;
    let failure = failure.map(|f| FailureCode::from_name(&f).ok_or_else(|| corrupt("unknown failure"))).transpose()?;
    let class: Option<String> = r.try_get(16)?;
    let class = class.map(|c| Class::from_name(&c).ok_or_else(|| corrupt("unknown class"))).transpose()?;
    let modes: Option<String> = r.try_get(26)?;
    let cause: Option<String> = r.try_get(27)?;
    let failure_cause = cause.map(|c| StandError::from_name(&c).ok_or_else(|| corrupt("unknown cannot-stand cause"))).transpose()?;
    let modes = match modes {
        None => Vec::new(),
        Some(m) => serde_json::from_str(&m).map_err(|e| corrupt(&format!("modes: {e}")))?,
    };
    let n_change: Option<i64> = r.try_get(17)?;
    let n_anchor_change: Option<i64> = r.try_get(28)?;
    Ok(StoredDesign {
        id,
        sweep_id: r.try_get(1)?,
        record: DesignRecord {
            index: r.try_get::<i64, _>(2)?.max(0) as u64,
            design: crate::model::design::Design {
                b: r.try_get(3)?,
                h: r.try_get(4)?,
                theta1: r.try_get(5)?,
                theta2: r.try_get(6)?,
                theta3: r.try_get(7)?,
                theta_v: r.try_get(8)?,
                x_v: r.try_get(9)?,
                y_v: r.try_get(10)?,
            },
            valid: r.try_get(11)?,
            crawls: r.try_get(12)?,
            failure,
            failure_cause,
            failure_beta: r.try_get(14)?,
            error: r.try_get(15)?,
            class,
            n_change: n_change.map(|n| n.clamp(0, u32::MAX as i64) as u32),
            n_anchor_change: n_anchor_change.map(|n| n.clamp(0, u32::MAX as i64) as u32),
            l_mm: r.try_get(18)?,
            kappa_t_deg: r.try_get(19)?,
            l_min_mm: r.try_get(20)?,
            l_t_mm: r.try_get(21)?,
            alpha_deg: r.try_get(22)?,
            modes,
        },
        mirror_id: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block_on<F: std::future::Future>(f: F) -> F::Output {
        tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap().block_on(f)
    }

    /// A path under the temp dir, removed (with SQLite's -wal and -shm files) on drop.
    struct TempPath(PathBuf);

    impl TempPath {
        fn new(tag: &str) -> TempPath {
            static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
            let k = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            let p = TempPath(std::env::temp_dir().join(format!("origami-crawl-store-unit-{}-{tag}-{k}.db", std::process::id())));
            p.remove();
            p
        }
        fn remove(&self) {
            for suffix in ["", "-wal", "-shm"] {
                let _ = std::fs::remove_file(sibling(&self.0, suffix));
            }
        }
    }

    impl Drop for TempPath {
        fn drop(&mut self) {
            self.remove();
        }
    }

    #[test]
    fn cursors_round_trip() {
        let cursors = [
            Cursor { sweep_id: 1, order: Order::Index, descending: false, value: None, index: 0 },
            Cursor { sweep_id: 42, order: Order::Index, descending: true, value: None, index: u64::MAX },
            Cursor { sweep_id: 3, order: Order::L, descending: false, value: Some(12.345), index: 17 },
            Cursor { sweep_id: 3, order: Order::Alpha, descending: true, value: Some(-0.0), index: 2_211_839 },
            Cursor { sweep_id: -1, order: Order::LMin, descending: true, value: Some(f64::MIN_POSITIVE), index: 5 },
            Cursor { sweep_id: 7, order: Order::LT, descending: false, value: Some(-1e300), index: 9 },
        ];
        for c in cursors {
            let decoded = Cursor::decode(&c.encode()).unwrap_or_else(|| panic!("{c:?} as {}", c.encode()));
            assert_eq!(decoded, c);
            // The value's bits survive, not only its value (−0 stays −0).
            assert_eq!(decoded.value.map(f64::to_bits), c.value.map(f64::to_bits));
        }
    }

    #[test]
    fn malformed_cursors_are_rejected() {
        let one = format!("{:016x}", 1.0f64.to_bits());
        let bad = [
            String::new(),
            "garbage".into(),
            "1.index.asc.-".into(),
            "1.index.asc.-.5.6".into(),
            "x.index.asc.-.5".into(),
            "1.bogus.asc.-.5".into(),
            "1.index.up.-.5".into(),
            "1.index.ASC.-.5".into(),
            format!("1.index.asc.{one}.5"),
            "1.L.asc.-.5".into(),
            "1.L.asc.zz.5".into(),
            format!("1.L.asc.{:016x}.5", f64::INFINITY.to_bits()),
            format!("1.L.asc.{:016x}.5", f64::NAN.to_bits()),
            format!("1.L.asc.{one}.-5"),
            format!("1.L.asc.{one}.18446744073709551616"),
            format!("1.L.asc.1{one}.5"),
            "9223372036854775808.index.asc.-.5".into(),
            "1..asc.-.5".into(),
        ];
        for s in bad {
            assert_eq!(Cursor::decode(&s), None, "{s:?}");
        }
    }

    #[test]
    fn chunk_sets_count_each_chunk_once_and_ignore_chunks_outside() {
        let mut set = ChunkSet::new(130);
        assert!(set.is_empty() && !set.contains(0));
        for c in [0, 63, 64, 129, 129, 0] {
            set.insert(c);
        }
        assert_eq!(set.len(), 4);
        assert!([0, 63, 64, 129].iter().all(|&c| set.contains(c)));
        assert!([1, 62, 65, 128].iter().all(|&c| !set.contains(c)));
        // Chunks outside the grid are ignored, within the last word's spare bits too.
        for c in [130, 191, 192, u64::MAX] {
            set.insert(c);
            assert!(!set.contains(c), "{c}");
        }
        assert_eq!(set.len(), 4);

        let mut empty = ChunkSet::new(0);
        empty.insert(0);
        assert!(empty.is_empty() && !empty.contains(0));
        let mut exact = ChunkSet::new(64);
        (0..64).for_each(|c| exact.insert(c));
        assert_eq!(exact.len(), 64);
    }

    #[test]
    fn orders_are_found_by_their_api_names_only() {
        for o in Order::ALL {
            assert_eq!(Order::from_name(o.name()), Some(o));
            assert_eq!(o.column().is_none(), o == Order::Index);
        }
        let names: Vec<&str> = Order::ALL.iter().map(|o| o.name()).collect();
        assert_eq!(names, ["index", "L", "L_min", "L_T", "alpha", "kappa_T"]);
        for name in ["", "l", "l_min", "L_MIN", "LMin", "Index", "alpha ", "kappa_t", "KappaT"] {
            assert_eq!(Order::from_name(name), None, "{name:?}");
        }
    }

    #[test]
    fn read_only_opens_refuse_what_is_not_a_store_and_change_nothing() {
        let text = TempPath::new("text");
        std::fs::write(&text.0, "hello, not a database\n").unwrap();
        let empty = TempPath::new("empty");
        std::fs::write(&empty.0, b"").unwrap();
        let other = TempPath::new("other");
        block_on(async {
            let options = SqliteConnectOptions::new().filename(&other.0).create_if_missing(true);
            let mut conn = sqlx::ConnectOptions::connect(&options).await.unwrap();
            sqlx::query("CREATE TABLE t (x)").execute(&mut conn).await.unwrap();
            sqlx::Connection::close(conn).await.unwrap();
        });
        for (file, word) in [(&text, "not an SQLite database"), (&empty, "not an origami-crawl database"), (&other, "not an origami-crawl database")] {
            let before = std::fs::read(&file.0).unwrap();
            match block_on(Store::open_read_only(&file.0)) {
                Err(StoreError::NotAStore(rule)) => assert!(rule.contains(word), "{rule}"),
                other => panic!("{}: {other:?}", file.0.display()),
            }
            assert_eq!(std::fs::read(&file.0).unwrap(), before, "{}", file.0.display());
            assert!(!sibling(&file.0, "-wal").exists() && !sibling(&file.0, "-shm").exists());
        }
        let missing = TempPath::new("missing");
        assert!(matches!(block_on(Store::open_read_only(&missing.0)), Err(StoreError::NotFound(_))));
        assert!(!missing.0.exists());
        // Opened for writing, another program's database is refused too, before any write.
        let before = std::fs::read(&other.0).unwrap();
        assert!(matches!(block_on(Store::open(&other.0)), Err(StoreError::NotAStore(_))));
        assert_eq!(std::fs::read(&other.0).unwrap(), before);
        assert!(matches!(block_on(Store::open(&text.0)), Err(StoreError::NotAStore(_))));
    }

    #[test]
    fn a_closed_store_is_read_with_no_files_beside_it() {
        let db = TempPath::new("closed");
        block_on(async { Store::open(&db.0).await.unwrap().close().await });
        // The writer left rollback-journal mode: no -wal or -shm is needed to read it.
        assert!(!in_wal_mode(&db.0));
        assert!(!sibling(&db.0, "-wal").exists() && !sibling(&db.0, "-shm").exists());
        let before = std::fs::read(&db.0).unwrap();
        block_on(async {
            let store = Store::open_read_only(&db.0).await.unwrap();
            assert_eq!(store.latest_sweep().await.unwrap(), None);
            store.close().await;
        });
        assert_eq!(std::fs::read(&db.0).unwrap(), before);
        assert!(!sibling(&db.0, "-wal").exists() && !sibling(&db.0, "-shm").exists());
    }

    #[test]
    fn a_store_another_writer_holds_stays_in_wal_mode() {
        let db = TempPath::new("two-writers");
        block_on(async {
            let first = Store::open(&db.0).await.unwrap();
            let second = Store::open(&db.0).await.unwrap();
            second.close().await;
            assert!(in_wal_mode(&db.0), "the first writer still has it open");
            assert_eq!(first.latest_sweep().await.unwrap(), None);
            first.close().await;
        });
        assert!(!in_wal_mode(&db.0));
    }

    #[test]
    fn sqlite_errors_read_as_plain_words() {
        let e = block_on(Store::open(Path::new("/nonexistent-origami-dir/sub/x.db"))).unwrap_err();
        assert!(matches!(e, StoreError::CannotOpen(_)), "{e:?}");
        assert!(!e.to_string().contains("code:"), "{e}");
    }
}
