//! Sweeps as stored: a sweep's row (found or created by its grid, options, model version, shard
//! and chunk size, so that re-running resumes it), its designs stored chunk by chunk with each
//! chunk's mark and the counts so far in one transaction, the heartbeat of the process running
//! it, and its end.

use super::{DESIGN_COLUMNS, NOW, SWEEP_COLUMNS, Store, StoreError};
use crate::model::analysis::{Class, ModeKind};
use crate::model::contact::StandError;
use crate::model::options::{MODEL_VERSION, ModelOptions};
use crate::sweep::{Counts, DesignRecord, FailureCode, Grid, Plan, Shard};
use serde::Serialize;
use sqlx::{QueryBuilder, Row, Sqlite};

/// Rows per INSERT statement: at 27 bound values a row, under SQLite's 32766 parameters.
const INSERT_ROWS: usize = 1000;

/// How recent a sweep's last stored chunk must be for it to count as running elsewhere, s.
pub const HEARTBEAT_S: u64 = 30;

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
        let grid: Grid = serde_json::from_str(&self.grid)
            .map_err(|e| StoreError::Corrupt(format!("sweep {} grid: {e}", self.id)))?;
        if self.chunk_size == 0 {
            return Err(StoreError::Corrupt(format!("sweep {} has chunk size 0", self.id)));
        }
        Ok(Plan { grid, shard: self.shard, chunk_size: self.chunk_size })
    }
}

/// A row of `SELECT {SWEEP_COLUMNS}`, as SQLite holds it.
#[derive(sqlx::FromRow)]
pub(super) struct SweepRow {
    pub id: i64,
    pub grid: String,
    pub options: String,
    pub model_version: String,
    pub shard_index: i64,
    pub shard_count: i64,
    pub chunk_size: i64,
    pub designs: i64,
    pub status: String,
    pub counts: Option<String>,
    pub started_at: String,
    pub finished_at: Option<String>,
    pub beating: i64,
}

impl SweepRow {
    pub fn shard(&self) -> Shard {
        Shard { index: self.shard_index as u32, count: self.shard_count as u32 }
    }
}

impl TryFrom<SweepRow> for SweepInfo {
    type Error = StoreError;

    fn try_from(r: SweepRow) -> Result<SweepInfo, StoreError> {
        let id = r.id;
        let counts = r
            .counts
            .as_deref()
            .map(|c| serde_json::from_str(c).map_err(|e| StoreError::Corrupt(format!("sweep {id} counts: {e}"))))
            .transpose()?;
        Ok(SweepInfo {
            id,
            shard: r.shard(),
            grid: r.grid,
            options: r.options,
            model_version: r.model_version,
            chunk_size: r.chunk_size.max(0) as u64,
            designs: r.designs.max(0) as u64,
            status: r.status,
            counts,
            started_at: r.started_at,
            finished_at: r.finished_at,
            beating: r.beating != 0,
        })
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

impl Store {
    /// The sweep of this plan and these options, created if new (re-running resumes it).
    pub async fn begin_sweep(&self, plan: &Plan, options: &ModelOptions) -> Result<SweepInfo, StoreError> {
        let options_json = serde_json::to_string(options).map_err(|e| StoreError::BadInput(format!("options: {e}")))?;
        let mut conn = self.pool.acquire().await?;
        let id = find_or_create_sweep(
            &mut conn,
            &plan.grid.spec_json(),
            &options_json,
            MODEL_VERSION,
            plan.shard,
            plan.chunk_size,
            plan.designs(),
        )
        .await?;
        drop(conn);
        self.sweep(id).await?.ok_or_else(|| StoreError::NotFound(format!("sweep {id}")))
    }

    /// The stored sweep of this plan and these options, if there is one (nothing is created).
    pub async fn find_sweep(&self, plan: &Plan, options: &ModelOptions) -> Result<Option<SweepInfo>, StoreError> {
        let options_json = serde_json::to_string(options).map_err(|e| StoreError::BadInput(format!("options: {e}")))?;
        let sql = format!(
            "SELECT {SWEEP_COLUMNS} FROM sweeps WHERE grid = ? AND options = ? AND model_version = ? AND shard_index = ? AND shard_count = ? AND chunk_size = ?"
        );
        let row: Option<SweepRow> = sqlx::query_as(sqlx::AssertSqlSafe(sql))
            .bind(plan.grid.spec_json())
            .bind(options_json)
            .bind(MODEL_VERSION)
            .bind(plan.shard.index as i64)
            .bind(plan.shard.count as i64)
            .bind(plan.chunk_size as i64)
            .fetch_optional(&self.pool)
            .await?;
        row.map(SweepInfo::try_from).transpose()
    }

    pub async fn sweep(&self, id: i64) -> Result<Option<SweepInfo>, StoreError> {
        let sql = format!("SELECT {SWEEP_COLUMNS} FROM sweeps WHERE id = ?");
        let row: Option<SweepRow> =
            sqlx::query_as(sqlx::AssertSqlSafe(sql)).bind(id).fetch_optional(&self.pool).await?;
        row.map(SweepInfo::try_from).transpose()
    }

    /// Every sweep, oldest first.
    pub async fn sweeps(&self) -> Result<Vec<SweepInfo>, StoreError> {
        let sql = format!("SELECT {SWEEP_COLUMNS} FROM sweeps ORDER BY id");
        let rows: Vec<SweepRow> = sqlx::query_as(sqlx::AssertSqlSafe(sql)).fetch_all(&self.pool).await?;
        rows.into_iter().map(SweepInfo::try_from).collect()
    }

    /// Deletes sweep `id` with its designs and atlases, in one transaction (about 7 s a
    /// million designs); returns how many designs it held, or None if there is no such sweep.
    /// Its id may be given to a sweep made later.
    pub async fn delete_sweep(&self, id: i64) -> Result<Option<u64>, StoreError> {
        let mut tx = self.pool.begin().await?;
        let atlases = "SELECT id FROM atlases WHERE sweep_id = ?1";
        for sql in [
            format!("DELETE FROM atlas_designs WHERE atlas_id IN ({atlases})"),
            format!("DELETE FROM atlas_chunks WHERE atlas_id IN ({atlases})"),
            "DELETE FROM atlases WHERE sweep_id = ?1".to_string(),
            "DELETE FROM sweep_chunks WHERE sweep_id = ?1".to_string(),
        ] {
            sqlx::query(sqlx::AssertSqlSafe(sql)).bind(id).execute(&mut *tx).await?;
        }
        let designs =
            sqlx::query("DELETE FROM designs WHERE sweep_id = ?").bind(id).execute(&mut *tx).await?.rows_affected();
        let gone = sqlx::query("DELETE FROM sweeps WHERE id = ?").bind(id).execute(&mut *tx).await?.rows_affected();
        tx.commit().await?;
        Ok((gone > 0).then_some(designs))
    }

    /// The most recently created sweep.
    pub async fn latest_sweep(&self) -> Result<Option<i64>, StoreError> {
        Ok(sqlx::query_scalar("SELECT max(id) FROM sweeps").fetch_one(&self.pool).await?)
    }

    /// The chunks of a sweep already stored.
    pub async fn done_chunks(&self, sweep_id: i64, n_chunks: u64) -> Result<ChunkSet, StoreError> {
        self.chunk_marks(
            "SELECT chunk FROM sweep_chunks WHERE sweep_id = ? AND chunk > ? ORDER BY chunk LIMIT 65536",
            sweep_id,
            n_chunks,
        )
        .await
    }

    /// The chunk marks `sql` pages through (binding the owner's id and the last chunk seen).
    pub(super) async fn chunk_marks(&self, sql: &'static str, id: i64, n_chunks: u64) -> Result<ChunkSet, StoreError> {
        let mut set = ChunkSet::new(n_chunks);
        let mut after = -1i64;
        // Paged, so that a huge grid's bookkeeping never sits in memory as rows.
        loop {
            let page: Vec<i64> = sqlx::query_scalar(sql).bind(id).bind(after).fetch_all(&self.pool).await?;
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
                let modes = if r.modes.is_empty() {
                    None
                } else {
                    serde_json::to_string(&r.modes).map_err(|e| bad_modes = Some(e.to_string())).ok()
                };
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
        let sql = format!(
            "INSERT INTO sweep_chunks (sweep_id, chunk, designs, finished_at) VALUES (?, ?, ?, {NOW}) ON CONFLICT DO NOTHING"
        );
        let new_chunk = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(sweep_id)
            .bind(chunk as i64)
            .bind(records.len() as i64)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        // The counts so far, kept with the sweep: a chunk stored by another run is not
        // counted twice, and a sweep not counted yet is counted once, this chunk with it.
        if new_chunk == 1 {
            let stored: Option<String> =
                sqlx::query_scalar("SELECT counts FROM sweeps WHERE id = ?").bind(sweep_id).fetch_one(&mut *tx).await?;
            let counts = match stored.map(|c| serde_json::from_str::<Counts>(&c)) {
                Some(Ok(mut c)) => {
                    records.iter().for_each(|r| c.add(r));
                    c
                }
                _ => count_designs(&mut *tx, sweep_id).await?,
            };
            keep_running_counts(&mut *tx, sweep_id, &counts).await?;
        }
        sqlx::query(sqlx::AssertSqlSafe(format!("UPDATE sweeps SET heartbeat_at = {NOW} WHERE id = ?")))
            .bind(sweep_id)
            .execute(&mut *tx)
            .await?;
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
        keep_running_counts(&self.pool, sweep_id, &counts).await?;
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
        let stored: i64 = sqlx::query_scalar("SELECT count(*) FROM sweep_chunks WHERE sweep_id = ?")
            .bind(sweep_id)
            .fetch_one(&self.pool)
            .await?;
        if stored < expected {
            return Ok(None);
        }
        let counts = self.counts(sweep_id).await?;
        let sql = format!("UPDATE sweeps SET status = 'done', counts = ?, finished_at = {NOW} WHERE id = ?");
        sqlx::query(sqlx::AssertSqlSafe(sql)).bind(counts_json(&counts)).bind(sweep_id).execute(&self.pool).await?;
        // Approximate statistics so the planner picks the right index for queries.
        sqlx::query("PRAGMA analysis_limit = 1000").execute(&self.pool).await?;
        sqlx::query("ANALYZE").execute(&self.pool).await?;
        Ok(Some(counts))
    }
}

/// The id of the sweep of this grid, options, model version, shard and chunk size, created
/// (running, started now) if there is none.
pub(super) async fn find_or_create_sweep(
    conn: &mut sqlx::SqliteConnection,
    grid: &str,
    options: &str,
    model_version: &str,
    shard: Shard,
    chunk_size: u64,
    designs: u64,
) -> Result<i64, StoreError> {
    let key = |sql| {
        let q = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(grid).bind(options).bind(model_version);
        q.bind(shard.index as i64).bind(shard.count as i64).bind(chunk_size as i64)
    };
    // The sweep's key first in both statements: the columns of the table's UNIQUE constraint.
    let insert = format!(
        "INSERT INTO sweeps (grid, options, model_version, shard_index, shard_count, chunk_size, designs, status, started_at)
         VALUES (?, ?, ?, ?, ?, ?, ?, 'running', {NOW})
         ON CONFLICT (grid, options, model_version, shard_index, shard_count, chunk_size) DO NOTHING"
    );
    key(insert).bind(designs as i64).execute(&mut *conn).await?;
    let select = "SELECT id FROM sweeps WHERE grid = ? AND options = ? AND model_version = ? AND shard_index = ? AND shard_count = ? AND chunk_size = ?";
    Ok(key(select.to_string()).fetch_one(&mut *conn).await?.try_get("id")?)
}

fn counts_json(counts: &Counts) -> String {
    serde_json::to_string(counts).expect("counts serialise")
}

/// Keeps the counts so far of a sweep still running (a done sweep's are final).
async fn keep_running_counts<'e>(
    db: impl sqlx::Executor<'e, Database = Sqlite>,
    sweep_id: i64,
    counts: &Counts,
) -> Result<(), StoreError> {
    sqlx::query("UPDATE sweeps SET counts = ? WHERE id = ? AND status = 'running'")
        .bind(counts_json(counts))
        .bind(sweep_id)
        .execute(db)
        .await?;
    Ok(())
}

/// The name a sum of [`count_designs`] goes by: the column and the value it counts.
fn count_name(column: &str, value: &str) -> String {
    format!("{column}.{value}")
}

/// [`Store::counts`] on any connection (a transaction's too).
async fn count_designs<'e>(
    db: impl sqlx::Executor<'e, Database = Sqlite>,
    sweep_id: i64,
) -> Result<Counts, StoreError> {
    let sum = |column: &str, value: &str| {
        format!("coalesce(sum({column} = '{value}'), 0) AS \"{}\"", count_name(column, value))
    };
    let mut terms = vec![
        "count(*) AS designs".to_string(),
        "coalesce(sum(valid), 0) AS valid".into(),
        "coalesce(sum(valid AND crawls), 0) AS crawl".into(),
        "coalesce(sum(class IS NOT NULL), 0) AS classified".into(),
    ];
    terms.extend(FailureCode::ALL.iter().map(|f| sum("failure", f.name())));
    terms.extend(StandError::ALL.iter().map(|c| sum("failure_cause", c.name())));
    terms.extend(Class::ALL.iter().map(|c| sum("class", c.name())));
    let sql = format!("SELECT {} FROM designs WHERE sweep_id = ?", terms.join(", "));
    let row = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(sweep_id).fetch_one(db).await?;
    let n = |name: &str| -> Result<u64, StoreError> { Ok(row.try_get::<i64, _>(name)?.max(0) as u64) };
    let mut c = Counts {
        designs: n("designs")?,
        valid: n("valid")?,
        crawl: n("crawl")?,
        classified: n("classified")?,
        ..Counts::default()
    };
    for f in FailureCode::ALL {
        *c.failure_mut(f) = n(&count_name("failure", f.name()))?;
    }
    for cause in StandError::ALL {
        *c.cause_mut(cause) = n(&count_name("failure_cause", cause.name()))?;
    }
    for class in Class::ALL {
        *c.class_mut(class) = n(&count_name("class", class.name()))?;
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
