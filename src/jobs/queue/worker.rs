//! The workers: each takes the oldest queued job, runs it on a blocking thread (a search, or a
//! closed-loop run of a job's answer) and records how it ended.

use super::{Inner, Live, PROGRESS_WRITE_INTERVAL, answered, guard, lock};
use crate::inverse::{Ending, InverseError, Job, Progress, Unanswered};
use crate::jobs::inverse;
use crate::jobs::track::TrackRequest;
use crate::store::{JobKind, JobRow, JobStatus, StoreError};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

/// One worker: takes the oldest queued job and runs it, until the server stops.
pub(super) async fn work(inner: Arc<Inner>) {
    loop {
        let id = loop {
            let woken = inner.wake.notified();
            tokio::pin!(woken);
            woken.as_mut().enable();
            if *inner.stopping.borrow() {
                return;
            }
            if let Some(id) = guard(&inner.state).queue.pop_front() {
                break id;
            }
            woken.await;
        };
        let live = guard(&inner.state).live.get(&id).cloned();
        if let Some(live) = live {
            inner.busy.fetch_add(1, Ordering::Relaxed);
            match run(&inner, &id, &live).await {
                Ok(()) => {
                    guard(&inner.state).live.remove(&id);
                }
                Err(e) => fail_when_stored(&inner, &id, &live, &e),
            }
            inner.busy.fetch_sub(1, Ordering::Relaxed);
        }
    }
}

/// Why a search failed, in words (not the ending's Rust name).
fn failure(e: &InverseError) -> String {
    let why = match e {
        InverseError::NoAnswer(Unanswered::Time) => "its time budget (budget.seconds) was spent",
        InverseError::NoAnswer(Unanswered::Evaluations) => "its evaluation budget (budget.evaluations) was spent",
        InverseError::NoAnswer(Unanswered::Exhausted) => "every design the bounds allow was tried",
        InverseError::NoAnswer(Unanswered::Cancelled) => "it was cancelled",
        InverseError::Invalid(_) => return e.to_string(),
    };
    format!("the search ended before any schedule was checked: {why}")
}

/// How often a failure the store refused is offered to it again.
const RECORD_RETRY: Duration = Duration::from_secs(1);

/// A job whose store write failed (a full disk, a broken database): its search is stopped,
/// it is failed at once as readers see it (GET, DELETE, a resubmission, the metrics), its
/// worker is freed, and its failure is written as soon as the store takes it. If the server
/// stops first, the job is queued again at the next start, like any job a stop interrupted.
fn fail_when_stored(inner: &Arc<Inner>, id: &str, live: &Arc<Live>, e: &StoreError) {
    let reason = format!("the database could not be written ({e}); the job was stopped");
    tracing::error!(job = %id, "job: {reason}");
    *guard(&live.error) = Some(reason.clone());
    guard(&inner.state).unrecorded += 1;
    live.status.send_replace(JobStatus::Failed);
    let (inner, id, live) = (inner.clone(), id.to_string(), live.clone());
    tokio::spawn(async move {
        let progress = lock(&live.progress).map(|p| serde_json::to_string(&p).unwrap_or_default());
        let mut stopping = inner.stopping.subscribe();
        loop {
            match inner.store.finish_job(&id, JobStatus::Failed, progress.as_deref(), None, Some(&reason)).await {
                Ok(()) => break,
                Err(e) => tracing::warn!(job = %id, "the job's failure is not recorded yet: {e}"),
            }
            if *stopping.borrow() {
                break;
            }
            tokio::select! {
                _ = tokio::time::sleep(RECORD_RETRY) => {}
                _ = stopping.changed() => {}
            }
        }
        let mut state = guard(&inner.state);
        state.unrecorded = state.unrecorded.saturating_sub(1);
        state.live.remove(&id);
    });
}

/// What a worker runs: a search, or a closed-loop run of a job's answer.
enum Work {
    /// `job` as stored (the result cache's key) and `seconds` the server's cap where it has none.
    Search {
        job: Job,
        seeds: Vec<crate::model::design::Design>,
        reach: Option<crate::inverse::atlas::AtlasReach>,
        seconds: f64,
    },
    Track {
        job: Job,
        answer: Box<crate::io::artifacts::Answer>,
        request: TrackRequest,
        seconds: f64,
    },
}

impl Work {
    /// The work a stored row asks for; Err says why it cannot run.
    async fn of(inner: &Inner, row: &JobRow) -> Result<Work, String> {
        let job: Job = crate::io::parse(&row.job).map_err(|e| format!("the stored job cannot be read: {e}"))?;
        if row.kind() == JobKind::Track {
            let request = row.run.as_deref().ok_or("the stored run has no request")?;
            let request: TrackRequest =
                crate::io::parse(request).map_err(|e| format!("the stored request cannot be read: {e}"))?;
            let parent = row.parent.as_deref().ok_or("the stored run has no job")?;
            let (_, _, answer) = answered(&inner.store, parent).await.map_err(|e| e.to_string())?;
            return Ok(Work::Track { job, answer: Box::new(answer), request, seconds: inner.config.max_job_seconds });
        }
        let seeds = inverse::seeds(&inner.store, &job).await.unwrap_or_else(|e| {
            tracing::warn!(job = %row.id, "no stored designs to start from: {e}");
            Vec::new()
        });
        let reach = inverse::reach(&inner.store, &job).await.unwrap_or_else(|e| {
            tracing::warn!(job = %row.id, "no atlas to suggest from: {e}");
            None
        });
        Ok(Work::Search { job, seeds, reach, seconds: inner.config.max_job_seconds })
    }

    /// Runs it to its end (CPU-bound: on a blocking thread), telling `live` how it goes.
    fn run(&self, live: &Live) -> Result<serde_json::Value, InverseError> {
        match self {
            Work::Search { job, seeds, reach, seconds } => {
                // A job with no time cap of its own runs under the server's.
                let mut job = job.clone();
                job.budget.seconds = Some(job.budget.seconds_or(*seconds));
                inverse::solve(
                    &job,
                    seeds,
                    reach.as_ref(),
                    &|p: &Progress| *guard(&live.progress) = Some(*p),
                    &live.cancel,
                )
            }
            Work::Track { job, answer, request, seconds } => {
                let progress = |p: crate::inverse::track::TrackProgress| {
                    let elapsed_s = lock(&live.started).map_or(0.0, |t| t.elapsed().as_secs_f64());
                    *guard(&live.progress) = Some(Progress {
                        evaluations: p.replans as u64,
                        best_error_mm: None,
                        elapsed_s,
                        cycles_done: Some(p.cycles_done),
                    });
                };
                crate::jobs::track::run(
                    job,
                    &answer.design,
                    &answer.schedule,
                    request,
                    *seconds,
                    &progress,
                    &live.cancel,
                )
            }
        }
    }
}

/// Runs one job to its end and records how it ended.
async fn run(inner: &Inner, id: &str, live: &Arc<Live>) -> Result<(), StoreError> {
    let store = &inner.store;
    let Some(row) = store.job(id).await? else { return Ok(()) };
    let work = match Work::of(inner, &row).await {
        Ok(work) => work,
        Err(why) => {
            store.finish_job(id, JobStatus::Failed, None, None, Some(&why)).await?;
            live.status.send_replace(JobStatus::Failed);
            return Ok(());
        }
    };
    store.start_job(id).await?;
    live.status.send_replace(JobStatus::Running);
    // A search's answer goes to the result cache, under the job as stored.
    let cached_as = match &work {
        Work::Search { job, .. } => Some(job.clone()),
        Work::Track { .. } => None,
    };
    let solving = {
        let live = live.clone();
        tokio::task::spawn_blocking(move || {
            *guard(&live.started) = Some(std::time::Instant::now());
            work.run(&live)
        })
    };
    tokio::pin!(solving);
    let mut written: Option<Progress> = None;
    let outcome = loop {
        tokio::select! {
            outcome = &mut solving => break outcome,
            _ = tokio::time::sleep(PROGRESS_WRITE_INTERVAL) => {
                let now = lock(&live.progress);
                if now.is_some() && now != written {
                    if let Err(e) = store.job_progress(id, &serde_json::to_string(&now).unwrap_or_default()).await {
                        // The search must not run on, detached, with no one to record it.
                        live.cancel.store(true, Ordering::Relaxed);
                        let _ = (&mut solving).await;
                        return Err(e);
                    }
                    written = now;
                }
            }
        }
    };
    // The last word on progress is the answer's own: its evaluations include the final checks.
    let last = match &outcome {
        Ok(Ok(doc)) if cached_as.is_some() => Some(Progress {
            evaluations: doc["evaluations"].as_u64().unwrap_or_default(),
            best_error_mm: doc["error"]["hausdorff_mm"].as_f64(),
            elapsed_s: doc["seconds"].as_f64().unwrap_or_default(),
            cycles_done: None,
        }),
        _ => {
            let elapsed_s = lock(&live.started).map(|t| t.elapsed().as_secs_f64());
            lock(&live.progress).map(|p| Progress { elapsed_s: elapsed_s.unwrap_or(p.elapsed_s), ..p })
        }
    };
    *guard(&live.progress) = last;
    let progress = last.map(|p| serde_json::to_string(&p).unwrap_or_default());
    let by_user = live.by_user.load(Ordering::Relaxed);
    let stopped = live.cancel.load(Ordering::Relaxed) && !by_user;
    let end = |status: JobStatus| {
        live.status.send_replace(status);
    };
    match outcome {
        Ok(Ok(doc)) if doc["ending"] == serde_json::json!(Ending::Cancelled) || doc["cancelled"] == true => {
            if stopped {
                store.unstart_job(id).await?;
                end(JobStatus::Queued);
            } else {
                store.finish_job(id, JobStatus::Cancelled, progress.as_deref(), Some(&doc.to_string()), None).await?;
                end(JobStatus::Cancelled);
            }
        }
        Ok(Ok(doc)) => {
            if let Some(job) = &cached_as {
                inverse::keep(store, job, &doc).await?;
            }
            store.finish_job(id, JobStatus::Done, progress.as_deref(), Some(&doc.to_string()), None).await?;
            end(JobStatus::Done);
        }
        Ok(Err(InverseError::NoAnswer(Unanswered::Cancelled))) if stopped => {
            store.unstart_job(id).await?;
            end(JobStatus::Queued);
        }
        Ok(Err(InverseError::NoAnswer(Unanswered::Cancelled))) => {
            store.finish_job(id, JobStatus::Cancelled, progress.as_deref(), None, None).await?;
            end(JobStatus::Cancelled);
        }
        Ok(Err(e)) => {
            store.finish_job(id, JobStatus::Failed, progress.as_deref(), None, Some(&failure(&e))).await?;
            end(JobStatus::Failed);
        }
        Err(e) => {
            let why = match e.try_into_panic() {
                Ok(payload) => {
                    format!("internal error: {} (a bug; please report it)", crate::error::panic_message(&*payload))
                }
                Err(_) => "the search was stopped".to_string(),
            };
            store.finish_job(id, JobStatus::Failed, progress.as_deref(), None, Some(&why)).await?;
            end(JobStatus::Failed);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_search_without_an_answer_says_why_in_words() {
        let text = failure(&InverseError::NoAnswer(Unanswered::Time));
        assert_eq!(
            text,
            "the search ended before any schedule was checked: its time budget (budget.seconds) was spent"
        );
        assert!(!failure(&InverseError::NoAnswer(Unanswered::Evaluations)).contains("Evaluations"));
    }
}
