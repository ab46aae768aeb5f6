//! Atlases as stored: one per sweep, spec and model version ([`AtlasSpec`]), its entries stored
//! chunk by chunk with each chunk's mark in one transaction (the sweep's chunks, so that a
//! killed build resumes where it stopped), and the entries read back for a search's first
//! screen.

use super::sweeps::ChunkSet;
use super::{NOW, Store, StoreError};
use crate::inverse::atlas::{AtlasEntry, AtlasSpec, AtlasWants, AtlasWindow};
use crate::inverse::job::PARAMETERS;
use crate::model::design::Design;
use crate::model::options::MODEL_VERSION;
use serde::Serialize;
use sqlx::{QueryBuilder, Row, Sqlite};

/// Rows per INSERT statement: 7 bound values a row.
const INSERT_ROWS: usize = 2000;

/// An atlas as stored.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct AtlasInfo {
    pub id: i64,
    pub sweep_id: i64,
    pub spec: AtlasSpec,
    pub model_version: String,
    /// "running" or "done".
    pub status: String,
    /// Designs with an entry so far.
    pub entries: u64,
    pub started_at: String,
    pub finished_at: Option<String>,
}

/// The windows as stored: each an array of its seven numbers, rounded to what they are known
/// to and written in their shortest form (a whole β as `165`).
fn windows_json(windows: &[AtlasWindow]) -> String {
    let r = |x: f64, scale: f64| format!("{}", (x * scale).round() / scale);
    let rows: Vec<String> = windows
        .iter()
        .map(|w| {
            let radius = w.radius_mm.map_or("null".to_string(), |x| r(x, 1e1));
            let fields = [
                r(w.beta_min, 1e2),
                r(w.beta_max, 1e2),
                r(w.step_mm, 1e2),
                r(w.turn_deg, 1e3),
                radius,
                r(w.step_min_mm, 1e2),
                r(w.turn_spread_deg, 1e3),
            ];
            format!("[{}]", fields.join(","))
        })
        .collect();
    format!("[{}]", rows.join(","))
}

pub(super) fn parse_windows(text: &str) -> Result<Vec<AtlasWindow>, StoreError> {
    type Row = (f64, f64, f64, f64, Option<f64>, f64, f64);
    let rows: Vec<Row> = serde_json::from_str(text).map_err(|e| StoreError::Corrupt(format!("atlas windows: {e}")))?;
    Ok(rows
        .into_iter()
        .map(|(beta_min, beta_max, step_mm, turn_deg, radius_mm, step_min_mm, turn_spread_deg)| AtlasWindow {
            beta_min,
            beta_max,
            step_mm,
            turn_deg,
            radius_mm,
            step_min_mm,
            turn_spread_deg,
        })
        .collect())
}

/// An entry from its stored columns.
pub(super) fn entry_of(row: &sqlx::sqlite::SqliteRow) -> Result<AtlasEntry, StoreError> {
    Ok(AtlasEntry {
        left_radius_mm: row.try_get("left_radius_mm")?,
        right_radius_mm: row.try_get("right_radius_mm")?,
        straight_step_mm: row.try_get("straight_step_mm")?,
        windows: parse_windows(&row.try_get::<String, _>("windows")?)?,
    })
}

fn info_of(row: &sqlx::sqlite::SqliteRow) -> Result<AtlasInfo, StoreError> {
    let spec: String = row.try_get("spec")?;
    Ok(AtlasInfo {
        id: row.try_get("id")?,
        sweep_id: row.try_get("sweep_id")?,
        spec: serde_json::from_str(&spec).map_err(|e| StoreError::Corrupt(format!("atlas spec: {e}")))?,
        model_version: row.try_get("model_version")?,
        status: row.try_get("status")?,
        entries: row.try_get::<i64, _>("entries")?.max(0) as u64,
        started_at: row.try_get("started_at")?,
        finished_at: row.try_get("finished_at")?,
    })
}

const ATLAS_COLUMNS: &str = "id, sweep_id, spec, model_version, status, started_at, finished_at, entries";

impl Store {
    /// The atlas of a sweep under `spec` and this model version, created if new (building it
    /// again resumes it).
    pub async fn begin_atlas(&self, sweep_id: i64, spec: &AtlasSpec) -> Result<i64, StoreError> {
        let mut conn = self.pool.acquire().await?;
        find_or_create_atlas(&mut conn, sweep_id, &spec.key(), MODEL_VERSION).await
    }

    /// The atlases of a sweep, oldest first.
    pub async fn atlases(&self, sweep_id: i64) -> Result<Vec<AtlasInfo>, StoreError> {
        let sql = format!("SELECT {ATLAS_COLUMNS} FROM atlases WHERE sweep_id = ? ORDER BY id");
        let rows = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(sweep_id).fetch_all(&self.pool).await?;
        rows.iter().map(info_of).collect()
    }

    /// The atlas of a sweep under `spec` and this model version, if there is one.
    pub async fn atlas_of(&self, sweep_id: i64, spec: &AtlasSpec) -> Result<Option<AtlasInfo>, StoreError> {
        let sql = format!("SELECT {ATLAS_COLUMNS} FROM atlases WHERE sweep_id = ? AND spec = ? AND model_version = ?");
        let row = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(sweep_id)
            .bind(spec.key())
            .bind(MODEL_VERSION)
            .fetch_optional(&self.pool)
            .await?;
        row.as_ref().map(info_of).transpose()
    }

    /// The latest finished atlas under `spec`, this model version and a sweep of these options
    /// (canonical JSON): what a job of those options and that box can start from.
    pub async fn atlas_for(&self, options_json: &str, spec: &AtlasSpec) -> Result<Option<AtlasInfo>, StoreError> {
        let sql = format!(
            "SELECT {ATLAS_COLUMNS} FROM atlases WHERE spec = ? AND model_version = ? AND status = 'done' \
             AND sweep_id IN (SELECT id FROM sweeps WHERE options = ? AND model_version = ?) ORDER BY id DESC LIMIT 1"
        );
        let row = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(spec.key())
            .bind(MODEL_VERSION)
            .bind(options_json)
            .bind(MODEL_VERSION)
            .fetch_optional(&self.pool)
            .await?;
        row.as_ref().map(info_of).transpose()
    }

    /// The chunks of an atlas already stored.
    pub async fn done_atlas_chunks(&self, atlas_id: i64, n_chunks: u64) -> Result<ChunkSet, StoreError> {
        self.chunk_marks(
            "SELECT chunk FROM atlas_chunks WHERE atlas_id = ? AND chunk > ? ORDER BY chunk LIMIT 65536",
            atlas_id,
            n_chunks,
        )
        .await
    }

    /// Stores one chunk's entries (by grid index) and marks the chunk done, in one transaction.
    pub async fn insert_atlas_chunk(
        &self,
        atlas_id: i64,
        chunk: u64,
        entries: &[(u64, AtlasEntry)],
    ) -> Result<(), StoreError> {
        let mut tx = self.pool.begin().await?;
        for batch in entries.chunks(INSERT_ROWS) {
            let mut qb = QueryBuilder::<Sqlite>::new(
                "INSERT INTO atlas_designs (atlas_id, atlas_index, left_radius_mm, right_radius_mm, robust_radius_mm, straight_step_mm, windows) ",
            );
            qb.push_values(batch, |mut b, (index, e)| {
                b.push_bind(atlas_id)
                    .push_bind(*index as i64)
                    .push_bind(e.left_radius_mm)
                    .push_bind(e.right_radius_mm)
                    .push_bind(e.robust_radius_mm())
                    .push_bind(e.straight_step_mm)
                    .push_bind(windows_json(&e.windows));
            });
            qb.push(" ON CONFLICT DO NOTHING");
            qb.build().execute(&mut *tx).await?;
        }
        let sql = format!(
            "INSERT INTO atlas_chunks (atlas_id, chunk, finished_at) VALUES (?, ?, {NOW}) ON CONFLICT DO NOTHING"
        );
        let new_chunk = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(atlas_id)
            .bind(chunk as i64)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        if new_chunk == 1 {
            sqlx::query("UPDATE atlases SET entries = entries + ? WHERE id = ?")
                .bind(entries.len() as i64)
                .bind(atlas_id)
                .execute(&mut *tx)
                .await?;
        }
        tx.commit().await?;
        Ok(())
    }

    /// Marks an atlas done once `n_chunks` chunks are stored; returns whether it is done.
    pub async fn finish_atlas(&self, atlas_id: i64, n_chunks: u64) -> Result<bool, StoreError> {
        let stored: i64 = sqlx::query_scalar("SELECT count(*) FROM atlas_chunks WHERE atlas_id = ?")
            .bind(atlas_id)
            .fetch_one(&self.pool)
            .await?;
        if (stored as u64) < n_chunks {
            return Ok(false);
        }
        let sql =
            format!("UPDATE atlases SET status = 'done', finished_at = coalesce(finished_at, {NOW}) WHERE id = ?");
        sqlx::query(sqlx::AssertSqlSafe(sql)).bind(atlas_id).execute(&self.pool).await?;
        Ok(true)
    }

    /// The valid designs of a sweep's grid indexes `range` that stand (the rest can have no
    /// window), in grid order.
    pub async fn standing_designs(
        &self,
        sweep_id: i64,
        range: std::ops::Range<u64>,
    ) -> Result<Vec<(u64, Design)>, StoreError> {
        let rows = sqlx::query(
            "SELECT design_index, b, h, theta1, theta2, theta3, theta_v, x_v, y_v FROM designs \
             WHERE sweep_id = ? AND design_index >= ? AND design_index < ? AND valid AND coalesce(failure, '') <> 'cannot_stand' ORDER BY design_index",
        )
        .bind(sweep_id)
        .bind(range.start as i64)
        .bind(range.end as i64)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(|row| Ok((row.try_get::<i64, _>("design_index")?.max(0) as u64, design_of(row)?))).collect()
    }

    /// At most `limit` designs of an atlas inside `wants.ranges`, those that do more of what
    /// `wants` asks first, then in an order `wants.seed` shuffles, with their entries.
    pub async fn atlas_candidates(
        &self,
        atlas: &AtlasInfo,
        wants: &AtlasWants,
        limit: u32,
    ) -> Result<Vec<(Design, AtlasEntry)>, StoreError> {
        let mut qb = QueryBuilder::<Sqlite>::new(format!(
            "SELECT {DESIGN_AND_ENTRY} FROM atlas_designs JOIN designs ON designs.sweep_id = "
        ));
        qb.push_bind(atlas.sweep_id)
            .push(" AND designs.design_index = atlas_index WHERE atlas_id = ")
            .push_bind(atlas.id);
        for (column, [lo, hi]) in PARAMETERS.into_iter().zip(wants.ranges) {
            qb.push(format!(" AND {column} BETWEEN ")).push_bind(lo).push(" AND ").push_bind(hi);
        }
        // How much of what the target asks for the design does: each sense it turns in at the
        // radius asked for or tighter, and a straight window.
        qb.push(" ORDER BY coalesce(left_radius_mm <= ").push_bind(wants.left_radius_mm.unwrap_or(-1.0)).push(", 0)");
        qb.push(" + coalesce(right_radius_mm <= ").push_bind(wants.right_radius_mm.unwrap_or(-1.0)).push(", 0)");
        qb.push(" + (straight_step_mm IS NOT NULL) DESC, (atlas_index * 40503 + ")
            .push_bind((wants.seed % 65521) as i64)
            .push(") % 65521, atlas_index");
        qb.push(" LIMIT ").push_bind(i64::from(limit));
        let rows = qb.build().fetch_all(&self.reads).await?;
        rows.iter().map(|row| Ok((design_of(row)?, entry_of(row)?))).collect()
    }

    /// An atlas's designs that turn left (else right) robustly, in any bounds, with their
    /// entries: with `at_most_mm`, up to `limit` of those whose tightest turn that way is at most
    /// that, loosest first; without, the `limit` tightest.
    pub async fn atlas_turning(
        &self,
        atlas: &AtlasInfo,
        left: bool,
        at_most_mm: Option<f64>,
        limit: u32,
    ) -> Result<Vec<(Design, AtlasEntry)>, StoreError> {
        let column = if left { "left_radius_mm" } else { "right_radius_mm" };
        let (filter, order) = if at_most_mm.is_some() { ("<= ?", "DESC") } else { ("IS NOT NULL", "") };
        let sql = format!(
            "SELECT {DESIGN_AND_ENTRY} FROM atlas_designs JOIN designs ON designs.sweep_id = ? AND designs.design_index = atlas_index \
             WHERE atlas_id = ? AND {column} {filter} ORDER BY {column} {order}, atlas_index LIMIT ?"
        );
        let mut q = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(atlas.sweep_id).bind(atlas.id);
        if let Some(r) = at_most_mm {
            q = q.bind(r);
        }
        let rows = q.bind(i64::from(limit)).fetch_all(&self.reads).await?;
        rows.iter().map(|row| Ok((design_of(row)?, entry_of(row)?))).collect()
    }
}

/// The columns [`design_of`] and [`entry_of`] read.
const DESIGN_AND_ENTRY: &str =
    "b, h, theta1, theta2, theta3, theta_v, x_v, y_v, left_radius_mm, right_radius_mm, straight_step_mm, windows";

fn design_of(row: &sqlx::sqlite::SqliteRow) -> Result<Design, StoreError> {
    Ok(Design {
        b: row.try_get("b")?,
        h: row.try_get("h")?,
        theta1: row.try_get("theta1")?,
        theta2: row.try_get("theta2")?,
        theta3: row.try_get("theta3")?,
        theta_v: row.try_get("theta_v")?,
        x_v: row.try_get("x_v")?,
        y_v: row.try_get("y_v")?,
    })
}

/// The id of the atlas of this sweep, spec and model version, created (running) if there is none.
pub(super) async fn find_or_create_atlas(
    conn: &mut sqlx::SqliteConnection,
    sweep_id: i64,
    spec: &str,
    model_version: &str,
) -> Result<i64, StoreError> {
    let insert = format!(
        "INSERT INTO atlases (sweep_id, spec, model_version, status, started_at) VALUES (?, ?, ?, 'running', {NOW}) ON CONFLICT DO NOTHING"
    );
    sqlx::query(sqlx::AssertSqlSafe(insert)).bind(sweep_id).bind(spec).bind(model_version).execute(&mut *conn).await?;
    Ok(sqlx::query_scalar("SELECT id FROM atlases WHERE sweep_id = ? AND spec = ? AND model_version = ?")
        .bind(sweep_id)
        .bind(spec)
        .bind(model_version)
        .fetch_one(&mut *conn)
        .await?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_round_trip_at_their_stored_precision() {
        let w = AtlasWindow {
            beta_min: 130.5,
            beta_max: 180.0,
            step_mm: 11.953_21,
            turn_deg: -0.561_234,
            radius_mm: Some(1220.456),
            step_min_mm: 11.2,
            turn_spread_deg: 0.05,
        };
        let straight = AtlasWindow { radius_mm: None, ..w };
        let back = parse_windows(&windows_json(&[w, straight])).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].radius_mm, Some(1220.5));
        assert_eq!(back[1].radius_mm, None);
        assert!((back[0].step_mm - w.step_mm).abs() <= 5e-3 && (back[0].turn_deg - w.turn_deg).abs() <= 5e-4);
        assert!(
            windows_json(&[straight]).starts_with("[[130.5,180,11.95,-0.561,null,"),
            "{}",
            windows_json(&[straight])
        );
        assert!(parse_windows("[[1,2]]").is_err());
    }
}
