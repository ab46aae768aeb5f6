//! What the queue shows of a job: its status, progress, documents and children, and how a
//! submission was taken.

use super::{Live, guard, lock};
use crate::inverse::{Job, Progress};
use crate::jobs::track::TrackRequest;
use crate::store::{JobKind, JobRow, JobStatus};
use serde::Serialize;

/// A job as the service shows it.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct JobOut {
    pub id: String,
    pub status: JobStatus,
    /// Answered from the result cache instead of searched (in a submission's answer: this
    /// submission was answered from the cache at once).
    pub cached: bool,
    /// How the search is going (while it runs) or went: evaluations, the best exactly checked
    /// error so far (mm), seconds. Null before it starts and for cached answers.
    pub progress: Option<Progress>,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// Why a failed job failed.
    pub error: Option<String>,
    /// A re-plan's or a closed-loop run's: the job whose sheet it runs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parent: Option<String>,
    /// A closed-loop run's: the world and the looks it was asked for, every default written
    /// out (left out of listings).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<TrackRequest>)]
    pub track: Option<serde_json::Value>,
    /// The job's re-plans in the order they were made (left out of listings and of re-plans).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub replans: Vec<ReplanSummary>,
    /// The job as submitted, every default written out (left out of listings).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Job>)]
    pub job: Option<serde_json::Value>,
    /// The result document, as `optimise` prints it: once done, or when cancelled after an
    /// answer was found (its best so far); a closed-loop run's, as `track` writes it. Left out
    /// of listings.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<JobResult<'static>>)]
    pub result: Option<serde_json::Value>,
}

/// A job's result document: a search's or a re-plan's answer, or a closed-loop run's paths.
#[derive(Serialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum JobResult<'a> {
    Answer(Box<crate::io::documents::InverseOut<'a>>),
    Track(Box<crate::inverse::track::Tracked>),
}

impl JobOut {
    pub(super) fn of(row: &JobRow, live: Option<&Live>) -> JobOut {
        JobOut::build(row, live, true)
    }

    /// The listing's form: without the job and the result (neither is parsed).
    pub(super) fn summary_of(row: &JobRow, live: Option<&Live>) -> JobOut {
        JobOut::build(row, live, false)
    }

    fn build(row: &JobRow, live: Option<&Live>, documents: bool) -> JobOut {
        let parse =
            |text: &Option<String>| text.as_deref().and_then(|t| serde_json::from_str::<serde_json::Value>(t).ok());
        let (mut status, mut progress) =
            (row.status, row.progress.as_deref().and_then(|p| serde_json::from_str::<Progress>(p).ok()));
        let mut error = row.error.clone();
        if let Some(live) = live
            && !row.status.is_final()
        {
            status = *live.status.borrow();
            progress = lock(&live.progress).or(progress);
            // The search reports between rounds and checks, which can be seconds apart: its
            // clock is read now, so that a running job's progress moves at every look.
            if status == JobStatus::Running
                && let Some(started) = lock(&live.started)
            {
                let elapsed_s = started.elapsed().as_secs_f64();
                progress = Some(
                    progress
                        .map_or(Progress { evaluations: 0, best_error_mm: None, elapsed_s, cycles_done: None }, |p| {
                            Progress { elapsed_s: p.elapsed_s.max(elapsed_s), ..p }
                        }),
                );
            }
            error = guard(&live.error).clone().or(error);
        }
        JobOut {
            id: row.id.clone(),
            status,
            cached: row.cached,
            progress,
            created_at: row.created_at.clone(),
            started_at: row.started_at.clone(),
            finished_at: row.finished_at.clone(),
            error,
            job: if documents { serde_json::from_str(&row.job).ok() } else { None },
            result: if documents { parse(&row.result) } else { None },
            parent: row.parent.clone(),
            track: if documents && row.kind() == JobKind::Track {
                row.run.as_deref().and_then(|t| serde_json::from_str(t).ok())
            } else {
                None
            },
            replans: Vec::new(),
        }
    }
}

/// One re-plan as its parent job lists it.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct ReplanSummary {
    pub id: String,
    pub created_at: String,
    /// The cycles run when it was made.
    pub cycles_done: Option<u64>,
    pub met: Option<bool>,
    pub verdict: Option<String>,
}

impl ReplanSummary {
    pub(super) fn of(row: &JobRow) -> ReplanSummary {
        let doc =
            row.result.as_deref().and_then(|t| serde_json::from_str::<serde_json::Value>(t).ok()).unwrap_or_default();
        ReplanSummary {
            id: row.id.clone(),
            created_at: row.created_at.clone(),
            cycles_done: doc["fitted"]["cycles_done"].as_u64(),
            met: doc["met"].as_bool(),
            verdict: doc["verdict"].as_str().map(str::to_string),
        }
    }
}

/// How a submission was taken.
#[derive(Clone, Debug)]
pub enum Submitted {
    /// A new job, queued.
    Queued(JobOut),
    /// The same job was already queued or running: that one.
    Existing(JobOut),
    /// Answered from the result cache: a done job.
    Cached(JobOut),
}

impl Submitted {
    pub fn job(&self) -> &JobOut {
        match self {
            Submitted::Queued(j) | Submitted::Existing(j) | Submitted::Cached(j) => j,
        }
    }
}
