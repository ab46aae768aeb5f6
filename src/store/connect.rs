//! Opening and closing a store: writers in WAL mode with synchronous=NORMAL, migrated on open
//! and turned back to rollback-journal mode on close; readers read-only, never migrating, and
//! refusing a file this version did not write.

use super::{SQLITE_BUSY, Store, StoreError, sqlite_code};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous};
use std::path::{Path, PathBuf};
use std::time::Duration;

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");
/// Runs of the migrations before a failure is the store's: one per migration a racing process
/// may apply first, and one more.
const MIGRATE_ATTEMPTS: u64 = 10;

/// The tables a database of this program holds, for a check that it is one.
const STORE_TABLES: &str = "'sweeps', 'designs', 'sweep_chunks', '_sqlx_migrations'";

/// Connections for long reads, and how long a read waits for one before it is told the
/// database is busy (HTTP 503): listings over a large sweep take seconds each.
const READ_CONNECTIONS: u32 = 3;
const READ_WAIT: Duration = Duration::from_secs(20);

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
        let mode: Result<String, sqlx::Error> =
            sqlx::query_scalar("PRAGMA journal_mode = DELETE").fetch_one(&mut conn).await;
        let _ = sqlx::Connection::close(conn).await;
        match mode {
            Ok(m) if m.eq_ignore_ascii_case("delete") => return,
            Err(e) if sqlite_code(&e) != Some(SQLITE_BUSY) => return,
            _ => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    }
}

/// The schema version this program's migrations make.
pub(super) fn schema_version() -> i64 {
    MIGRATOR.iter().map(|m| m.version).max().unwrap_or(0)
}

fn newer_schema(applied: i64) -> StoreError {
    StoreError::NotAStore(format!(
        "written by a newer origami-crawl (schema {applied}, this version's is {})",
        schema_version()
    ))
}

/// Counts [`STORE_TABLES`] in `schema` (`main`, or a database attached under that name): all
/// four are there in a store.
pub(super) fn store_tables_sql(schema: &str) -> String {
    format!("SELECT count(*) FROM {schema}.sqlite_master WHERE type = 'table' AND name IN ({STORE_TABLES})")
}

/// The schema version of the store in `schema`: its last migration applied.
pub(super) fn applied_schema_sql(schema: &str) -> String {
    format!("SELECT coalesce(max(version), 0) FROM {schema}._sqlx_migrations WHERE success")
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
    std::fs::File::open(path).and_then(|mut f| std::io::Read::read_exact(&mut f, &mut header)).is_ok()
        && header[18] == 2
        && header[19] == 2
}

/// Refuses a path that is there but is no file: a directory, a device (`/dev/zero`), a pipe.
/// SQLite would only say "disk I/O error".
fn not_a_file(path: &Path) -> Result<(), StoreError> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(StoreError::NotAStore("is a directory, not a database file".into())),
        Ok(m) if !m.is_file() => {
            Err(StoreError::NotAStore("is not a regular file (a device or a pipe?), not a database file".into()))
        }
        _ => Ok(()),
    }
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
        // Made lazily: the file is in WAL mode by now, and the migrations come first.
        let reads =
            SqlitePoolOptions::new().max_connections(READ_CONNECTIONS).acquire_timeout(READ_WAIT).connect_lazy_with(
                SqliteConnectOptions::new()
                    .filename(path)
                    .read_only(true)
                    .busy_timeout(Duration::from_secs(10))
                    .pragma("cache_size", "-16384"),
            );
        let store = Store { pool, reads, path: path.to_path_buf(), writer: true };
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
        let tables: Result<Vec<String>, sqlx::Error> =
            sqlx::query_scalar("SELECT name FROM sqlite_master WHERE type = 'table'").fetch_all(&mut conn).await;
        let _ = sqlx::Connection::close(conn).await;
        let tables = tables?;
        if !tables.is_empty() && !tables.iter().any(|t| t == "_sqlx_migrations") {
            return Err(StoreError::NotAStore("not an origami-crawl database (it holds other tables)".into()));
        }
        Ok(())
    }

    async fn migrate(&self) -> Result<(), StoreError> {
        // Processes opening a new file at once race to apply the same migration: the loser's
        // fails ("table … already exists") and rolls back whole, and run again it finds the
        // winner's recorded and goes on.
        let mut attempt = 1;
        loop {
            return match MIGRATOR.run(&self.pool).await {
                Ok(()) => Ok(()),
                Err(sqlx::migrate::MigrateError::Execute(_) | sqlx::migrate::MigrateError::ExecuteMigration(..))
                    if attempt < MIGRATE_ATTEMPTS =>
                {
                    tokio::time::sleep(Duration::from_millis(50 * attempt)).await;
                    attempt += 1;
                    continue;
                }
                Err(sqlx::migrate::MigrateError::Execute(db)) => Err(StoreError::from(db)),
                Err(sqlx::migrate::MigrateError::VersionMissing(v)) => Err(newer_schema(v)),
                Err(e) => Err(e.into()),
            };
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
            Err(StoreError::CannotOpen(_)) if in_wal_mode(path) && !sibling(path, "-wal").exists() => {
                Store::connect_checked(path, options.immutable(true)).await
            }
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
        Ok(Store { reads: pool.clone(), pool, path: path.to_path_buf(), writer: false })
    }

    /// The schema is the one this program's migrations make, all of them applied.
    async fn check_schema(&self) -> Result<(), StoreError> {
        let tables: i64 =
            sqlx::query_scalar(sqlx::AssertSqlSafe(store_tables_sql("main"))).fetch_one(&self.pool).await?;
        if tables != 4 {
            return Err(StoreError::NotAStore("not an origami-crawl database (no sweep tables)".into()));
        }
        let applied: i64 =
            sqlx::query_scalar(sqlx::AssertSqlSafe(applied_schema_sql("main"))).fetch_one(&self.pool).await?;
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
        self.reads.close().await;
        self.pool.close().await;
        if self.writer {
            leave_wal(&self.path).await;
        }
    }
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
            let p = TempPath(
                std::env::temp_dir().join(format!("origami-crawl-store-unit-{}-{tag}-{k}.db", std::process::id())),
            );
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
        for (file, word) in [
            (&text, "not an SQLite database"),
            (&empty, "not an origami-crawl database"),
            (&other, "not an origami-crawl database"),
        ] {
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
