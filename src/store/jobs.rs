//! Inverse-design jobs as the service keeps them: one row per submitted job, its status, its
//! progress while it runs and its result once done. The queue ([`crate::jobs::queue`]) is the
//! only writer; readers page through them by submission order.

use super::{NOW, Store, StoreError, check_limit, not_a_cursor};
use crate::api_names::api_names;

/// Where a job is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Done,
    Failed,
    Cancelled,
}

api_names!(JobStatus(self) { Queued => "queued", Running => "running", Done => "done", Failed => "failed", Cancelled => "cancelled" });

impl JobStatus {
    /// Done, failed or cancelled: nothing will change it again.
    pub fn is_final(self) -> bool {
        matches!(self, JobStatus::Done | JobStatus::Failed | JobStatus::Cancelled)
    }
}

/// A stored job. The JSON columns are kept as text: the job as submitted (canonical), the
/// progress and the result document as the queue wrote them.
#[derive(Clone, Debug, PartialEq)]
pub struct JobRow {
    pub seq: i64,
    pub id: String,
    pub key: String,
    pub job: String,
    pub status: JobStatus,
    pub cached: bool,
    pub progress: Option<String>,
    pub result: Option<String>,
    pub error: Option<String>,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// A re-plan's or a closed-loop run's: the job whose sheet it runs.
    pub parent: Option<String>,
    /// A re-plan's or a closed-loop run's request, as JSON.
    pub run: Option<String>,
}

/// The kinds of job, told apart by the key's prefix (a search's key is its digest).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobKind {
    /// An inverse-design search.
    Search,
    /// A re-plan of the parent's sheet from a run of it (recorded done).
    Replan,
    /// A simulated closed-loop run of the parent's answer, queued and run as a search is.
    Track,
}

const REPLAN_KEY: &str = "replan:";
const TRACK_KEY: &str = "track:";

/// The key of a closed-loop run of `parent` asked by `request` (canonical JSON).
pub fn track_key(parent: &str, request: &str) -> String {
    format!("{TRACK_KEY}{parent}:{request}")
}

impl JobRow {
    pub fn kind(&self) -> JobKind {
        if self.key.starts_with(REPLAN_KEY) {
            JobKind::Replan
        } else if self.key.starts_with(TRACK_KEY) {
            JobKind::Track
        } else {
            JobKind::Search
        }
    }
}

const JOB_COLUMNS: &str =
    "seq, id, key, job, status, cached, progress, result, error, created_at, started_at, finished_at, parent, run";

/// A row of `SELECT {JOB_COLUMNS}` as SQLite holds it.
#[derive(sqlx::FromRow)]
struct JobRecord {
    seq: i64,
    id: String,
    key: String,
    job: String,
    status: String,
    cached: bool,
    progress: Option<String>,
    result: Option<String>,
    error: Option<String>,
    created_at: String,
    started_at: Option<String>,
    finished_at: Option<String>,
    parent: Option<String>,
    run: Option<String>,
}

impl TryFrom<JobRecord> for JobRow {
    type Error = StoreError;

    fn try_from(r: JobRecord) -> Result<JobRow, StoreError> {
        let status = JobStatus::from_name(&r.status)
            .ok_or_else(|| StoreError::Corrupt(format!("job {}: unknown status", r.seq)))?;
        Ok(JobRow {
            seq: r.seq,
            id: r.id,
            key: r.key,
            job: r.job,
            status,
            cached: r.cached,
            progress: r.progress,
            result: r.result,
            error: r.error,
            created_at: r.created_at,
            started_at: r.started_at,
            finished_at: r.finished_at,
            parent: r.parent,
            run: r.run,
        })
    }
}

fn job_rows(rows: Vec<JobRecord>) -> Result<Vec<JobRow>, StoreError> {
    rows.into_iter().map(JobRow::try_from).collect()
}

/// A new job: queued, or (answered from the cache) done with its result.
#[derive(Clone, Debug)]
pub struct NewJob<'a> {
    pub id: &'a str,
    pub key: &'a str,
    pub job: &'a str,
    /// Some: recorded done with this result, answered from the cache.
    pub cached_result: Option<&'a str>,
}

/// One page of jobs, newest first; pass `next_cursor` back for the next.
#[derive(Clone, Debug, PartialEq)]
pub struct JobPage {
    pub rows: Vec<JobRow>,
    pub next_cursor: Option<String>,
}

impl Store {
    pub async fn insert_job(&self, new: &NewJob<'_>) -> Result<JobRow, StoreError> {
        let (status, cached) = if new.cached_result.is_some() { ("done", true) } else { ("queued", false) };
        let sql = format!(
            "INSERT INTO jobs (id, key, job, status, cached, result, created_at, finished_at)
             VALUES (?, ?, ?, ?, ?, ?, {NOW}, CASE WHEN ? THEN {NOW} END)"
        );
        sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(new.id)
            .bind(new.key)
            .bind(new.job)
            .bind(status)
            .bind(cached)
            .bind(new.cached_result)
            .bind(cached)
            .execute(&self.pool)
            .await?;
        self.job(new.id).await?.ok_or_else(|| StoreError::NotFound(format!("job {}", new.id)))
    }

    /// Records a re-plan of `parent`: a done job holding the original job, the run it was
    /// asked about and its result.
    pub async fn insert_replan(
        &self,
        id: &str,
        parent: &str,
        job: &str,
        run: &str,
        result: &str,
    ) -> Result<JobRow, StoreError> {
        let sql = format!(
            "INSERT INTO jobs (id, key, job, status, cached, result, created_at, started_at, finished_at, parent, run)
             VALUES (?, ?, ?, 'done', 0, ?, {NOW}, {NOW}, {NOW}, ?, ?)"
        );
        sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(id)
            .bind(format!("{REPLAN_KEY}{parent}"))
            .bind(job)
            .bind(result)
            .bind(parent)
            .bind(run)
            .execute(&self.pool)
            .await?;
        self.job(id).await?.ok_or_else(|| StoreError::NotFound(format!("job {id}")))
    }

    /// Queues a closed-loop run of `parent`'s answer: a job holding the parent's job and the
    /// request, whose key is the request's own (`request` is its canonical JSON), so that the
    /// same request is one run.
    pub async fn insert_track(&self, id: &str, parent: &str, job: &str, request: &str) -> Result<JobRow, StoreError> {
        let sql = format!(
            "INSERT INTO jobs (id, key, job, status, cached, created_at, parent, run)
             VALUES (?, ?, ?, 'queued', 0, {NOW}, ?, ?)"
        );
        sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(id)
            .bind(track_key(parent, request))
            .bind(job)
            .bind(parent)
            .bind(request)
            .execute(&self.pool)
            .await?;
        self.job(id).await?.ok_or_else(|| StoreError::NotFound(format!("job {id}")))
    }

    /// A job's re-plans in the order they were made, at most [`super::MAX_PAGE`] (the latest).
    pub async fn replans(&self, parent: &str) -> Result<Vec<JobRow>, StoreError> {
        let sql = format!(
            "SELECT {JOB_COLUMNS} FROM (SELECT {JOB_COLUMNS} FROM jobs WHERE parent = ? AND key LIKE '{REPLAN_KEY}%' \
             ORDER BY seq DESC LIMIT ?) ORDER BY seq"
        );
        job_rows(
            sqlx::query_as(sqlx::AssertSqlSafe(sql))
                .bind(parent)
                .bind(i64::from(super::MAX_PAGE))
                .fetch_all(&self.pool)
                .await?,
        )
    }

    pub async fn job(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = ?");
        let row: Option<JobRecord> =
            sqlx::query_as(sqlx::AssertSqlSafe(sql)).bind(id).fetch_optional(&self.pool).await?;
        row.map(JobRow::try_from).transpose()
    }

    /// The most recent job of this key with one of these statuses.
    pub async fn job_by_key(&self, key: &str, statuses: &[JobStatus]) -> Result<Option<JobRow>, StoreError> {
        let list = statuses.iter().map(|s| format!("'{}'", s.name())).collect::<Vec<_>>().join(", ");
        let sql =
            format!("SELECT {JOB_COLUMNS} FROM jobs WHERE key = ? AND status IN ({list}) ORDER BY seq DESC LIMIT 1");
        let row: Option<JobRecord> =
            sqlx::query_as(sqlx::AssertSqlSafe(sql)).bind(key).fetch_optional(&self.pool).await?;
        row.map(JobRow::try_from).transpose()
    }

    /// Jobs newest first, optionally of one status; `limit` 1..=[`super::MAX_PAGE`].
    pub async fn jobs(
        &self,
        status: Option<JobStatus>,
        limit: u32,
        cursor: Option<&str>,
    ) -> Result<JobPage, StoreError> {
        check_limit(limit)?;
        let before = match cursor {
            None => i64::MAX,
            Some(c) => {
                c.strip_prefix('j').and_then(|n| n.parse::<i64>().ok()).filter(|n| *n > 0).ok_or_else(not_a_cursor)?
            }
        };
        let filter = status.map_or(String::new(), |s| format!(" AND status = '{}'", s.name()));
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE seq < ?{filter} ORDER BY seq DESC LIMIT ?");
        let mut rows = job_rows(
            sqlx::query_as(sqlx::AssertSqlSafe(sql))
                .bind(before)
                .bind(i64::from(limit) + 1)
                .fetch_all(&self.pool)
                .await?,
        )?;
        let more = rows.len() > limit as usize;
        rows.truncate(limit as usize);
        let next_cursor = if more { rows.last().map(|r| format!("j{}", r.seq)) } else { None };
        Ok(JobPage { rows, next_cursor })
    }

    /// Jobs left queued or running (by a server that stopped) go back to the queue; returns
    /// the queued jobs' ids in submission order.
    pub async fn requeue_jobs(&self) -> Result<Vec<String>, StoreError> {
        sqlx::query("UPDATE jobs SET status = 'queued', progress = NULL, started_at = NULL WHERE status = 'running'")
            .execute(&self.pool)
            .await?;
        Ok(sqlx::query_scalar("SELECT id FROM jobs WHERE status = 'queued' ORDER BY seq").fetch_all(&self.pool).await?)
    }

    pub async fn start_job(&self, id: &str) -> Result<(), StoreError> {
        let sql = format!(
            "UPDATE jobs SET status = 'running', started_at = {NOW}, progress = NULL WHERE id = ? AND status = 'queued'"
        );
        sqlx::query(sqlx::AssertSqlSafe(sql)).bind(id).execute(&self.pool).await?;
        Ok(())
    }

    pub async fn job_progress(&self, id: &str, progress_json: &str) -> Result<(), StoreError> {
        sqlx::query("UPDATE jobs SET progress = ? WHERE id = ? AND status = 'running'")
            .bind(progress_json)
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Ends a job: done, failed or cancelled, with its last progress and its result or error.
    pub async fn finish_job(
        &self,
        id: &str,
        status: JobStatus,
        progress: Option<&str>,
        result: Option<&str>,
        error: Option<&str>,
    ) -> Result<(), StoreError> {
        if !status.is_final() {
            return Err(StoreError::BadInput("a job ends done, failed or cancelled".into()));
        }
        let sql = format!(
            "UPDATE jobs SET status = ?, progress = coalesce(?, progress), result = ?, error = ?, finished_at = {NOW} WHERE id = ?"
        );
        sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(status.name())
            .bind(progress)
            .bind(result)
            .bind(error)
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// A running job goes back to the queue (the server is stopping: it runs again later).
    pub async fn unstart_job(&self, id: &str) -> Result<(), StoreError> {
        sqlx::query(
            "UPDATE jobs SET status = 'queued', progress = NULL, started_at = NULL WHERE id = ? AND status = 'running'",
        )
        .bind(id)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// Jobs by status.
    pub async fn job_counts(&self) -> Result<Vec<(JobStatus, u64)>, StoreError> {
        #[derive(sqlx::FromRow)]
        struct StatusCount {
            status: String,
            n: i64,
        }
        let rows: Vec<StatusCount> =
            sqlx::query_as("SELECT status, count(*) AS n FROM jobs GROUP BY status").fetch_all(&self.pool).await?;
        let mut counts: Vec<(JobStatus, u64)> = JobStatus::ALL.iter().map(|s| (*s, 0)).collect();
        for r in rows {
            if let Some(slot) = counts.iter_mut().find(|(s, _)| s.name() == r.status) {
                slot.1 = r.n.max(0) as u64;
            }
        }
        Ok(counts)
    }
}
