//! Merging shard databases: every sweep of another store joins the whole-grid sweep of the same
//! grid, options, model version and chunk size here, its designs and chunk marks copied with
//! what is already here skipped, and their atlases with them.

use super::atlas::find_or_create_atlas;
use super::connect::{applied_schema_sql, schema_version, store_tables_sql};
use super::sweeps::{SweepRow, find_or_create_sweep};
use super::{DESIGN_COLUMNS, SWEEP_COLUMNS, Store, StoreError};
use crate::sweep::{Grid, Shard};
use serde::Serialize;
use sqlx::Acquire;
use std::path::Path;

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

impl Store {
    /// Copies every sweep of the database at `input` into this one. Sweeps of the same grid,
    /// options, model version and chunk size join one whole-grid sweep, whatever shard they
    /// were, so merged shards equal the unsharded run. Idempotent: designs and chunks already
    /// here are skipped. Each input sweep is copied in one transaction.
    pub async fn merge_from(&self, input: &Path) -> Result<Vec<MergedSweep>, StoreError> {
        if !input.is_file() {
            return Err(StoreError::NotFound(format!("no database at {}", input.display())));
        }
        let name =
            input.to_str().ok_or_else(|| StoreError::BadInput("the path must be valid UTF-8".into()))?.to_string();
        let mut conn = self.pool.acquire().await?;
        sqlx::query("ATTACH DATABASE ? AS merge_src").bind(&name).persistent(false).execute(&mut *conn).await.map_err(
            |e| match StoreError::from(e) {
                StoreError::NotAStore(rule) | StoreError::CannotOpen(rule) => StoreError::BadInput(rule),
                e => StoreError::BadInput(format!("cannot open as a database: {e}")),
            },
        )?;
        let result = merge_attached(&mut conn).await;
        // Detach whatever happened, so the pooled connection is clean again.
        let detached = sqlx::query("DETACH DATABASE merge_src").persistent(false).execute(&mut *conn).await;
        let merged = result?;
        detached?;
        drop(conn);
        for m in &merged {
            self.finish_sweep(m.sweep_id).await?;
            let n_chunks =
                self.sweep(m.sweep_id).await?.map(|s| s.plan()).transpose()?.map_or(0, |p| p.chunks().count() as u64);
            for atlas in self.atlases(m.sweep_id).await? {
                self.finish_atlas(atlas.id, n_chunks).await?;
            }
        }
        let mut out = Vec::with_capacity(merged.len());
        for mut m in merged {
            m.status = self.sweep(m.sweep_id).await?.map_or_else(String::new, |s| s.status);
            out.push(m);
        }
        Ok(out)
    }
}

/// `INSERT INTO designs ({DESIGN_COLUMNS}) SELECT …` from `merge_src`, the sweep id (the first
/// column) bound to the target sweep.
fn merge_designs_sql() -> String {
    let rest = DESIGN_COLUMNS.strip_prefix("sweep_id, ").expect("DESIGN_COLUMNS starts with sweep_id");
    format!(
        "INSERT INTO designs ({DESIGN_COLUMNS}) SELECT ?, {rest} FROM merge_src.designs WHERE sweep_id = ? ON CONFLICT (sweep_id, design_index) DO NOTHING"
    )
}

async fn merge_attached(conn: &mut sqlx::SqliteConnection) -> Result<Vec<MergedSweep>, StoreError> {
    let is_store: i64 = sqlx::query_scalar(sqlx::AssertSqlSafe(store_tables_sql("merge_src")))
        .persistent(false)
        .fetch_one(&mut *conn)
        .await
        .map_err(|e| match StoreError::from(e) {
            StoreError::NotAStore(rule) => StoreError::BadInput(rule),
            e => StoreError::BadInput(format!("not a sweep database: {e}")),
        })?;
    if is_store != 4 {
        return Err(StoreError::BadInput("not an origami-crawl database (no sweep tables)".into()));
    }
    let theirs: i64 = sqlx::query_scalar(sqlx::AssertSqlSafe(applied_schema_sql("merge_src")))
        .persistent(false)
        .fetch_one(&mut *conn)
        .await?;
    let ours = schema_version();
    if theirs != ours {
        let age = if theirs < ours { "an older" } else { "a newer" };
        return Err(StoreError::BadInput(format!(
            "written by {age} origami-crawl (schema {theirs}, this version's is {ours}); open it with this version first"
        )));
    }
    let sql = format!("SELECT {SWEEP_COLUMNS} FROM merge_src.sweeps ORDER BY id");
    let sources: Vec<SweepRow> =
        sqlx::query_as(sqlx::AssertSqlSafe(sql)).persistent(false).fetch_all(&mut *conn).await?;
    let mut merged = Vec::with_capacity(sources.len());
    for src in &sources {
        let parsed: Grid = serde_json::from_str(&src.grid)
            .map_err(|e| StoreError::Corrupt(format!("input sweep {} grid: {e}", src.id)))?;
        let mut tx = conn.begin().await?;
        let target = find_or_create_sweep(
            &mut tx,
            &src.grid,
            &src.options,
            &src.model_version,
            Shard::WHOLE,
            src.chunk_size as u64,
            parsed.len(),
        )
        .await?;
        let added = sqlx::query(sqlx::AssertSqlSafe(merge_designs_sql()))
            .bind(target)
            .bind(src.id)
            .persistent(false)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        sqlx::query(
            "INSERT INTO sweep_chunks (sweep_id, chunk, designs, finished_at)
             SELECT ?, chunk, designs, finished_at FROM merge_src.sweep_chunks WHERE sweep_id = ? ON CONFLICT DO NOTHING",
        )
        .bind(target)
        .bind(src.id)
        .persistent(false)
        .execute(&mut *tx)
        .await?;
        // Designs came in beside the chunks' own path: an unfinished sweep is counted afresh.
        sqlx::query("UPDATE sweeps SET started_at = min(started_at, ?), counts = CASE WHEN status = 'done' THEN counts END WHERE id = ?")
            .bind(&src.started_at)
            .bind(target)
            .execute(&mut *tx)
            .await?;
        merge_atlases(&mut tx, src.id, target).await?;
        tx.commit().await?;
        merged.push(MergedSweep {
            from_sweep: src.id,
            from_shard: src.shard(),
            sweep_id: target,
            added,
            status: String::new(),
        });
    }
    Ok(merged)
}

/// Copies the atlases of input sweep `from` into the atlases of the same spec and model version
/// of sweep `into`, entries and chunk marks, what is here already skipped. They are marked done
/// when the merged sweep is ([`Store::merge_from`]).
async fn merge_atlases(conn: &mut sqlx::SqliteConnection, from: i64, into: i64) -> Result<(), StoreError> {
    let atlases: Vec<(i64, String, String)> =
        sqlx::query_as("SELECT id, spec, model_version FROM merge_src.atlases WHERE sweep_id = ? ORDER BY id")
            .bind(from)
            .persistent(false)
            .fetch_all(&mut *conn)
            .await?;
    for (id, spec, model_version) in atlases {
        let target = find_or_create_atlas(&mut *conn, into, &spec, &model_version).await?;
        sqlx::query(
            "INSERT INTO atlas_designs (atlas_id, atlas_index, left_radius_mm, right_radius_mm, robust_radius_mm, straight_step_mm, windows)
             SELECT ?, atlas_index, left_radius_mm, right_radius_mm, robust_radius_mm, straight_step_mm, windows FROM merge_src.atlas_designs WHERE atlas_id = ? ON CONFLICT DO NOTHING",
        )
        .bind(target)
        .bind(id)
        .persistent(false)
        .execute(&mut *conn)
        .await?;
        sqlx::query(
            "UPDATE atlases SET entries = (SELECT count(*) FROM atlas_designs WHERE atlas_id = ?) WHERE id = ?",
        )
        .bind(target)
        .bind(target)
        .execute(&mut *conn)
        .await?;
        sqlx::query("INSERT INTO atlas_chunks (atlas_id, chunk, finished_at) SELECT ?, chunk, finished_at FROM merge_src.atlas_chunks WHERE atlas_id = ? ON CONFLICT DO NOTHING")
            .bind(target)
            .bind(id)
            .persistent(false)
            .execute(&mut *conn)
            .await?;
    }
    Ok(())
}
