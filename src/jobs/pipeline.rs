//! The pipeline the sweep and the atlas share: rayon computes chunk k+1 off the async runtime
//! while chunk k is stored, so at most two chunks are in memory and a killed run loses at most
//! the chunks in flight.

use crate::store::StoreError;
use std::ops::Range;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A chunk's computation, run on the pool: it looks at `halt` between designs and may return
/// early once it is set.
pub(super) type Work<T> = Box<dyn FnOnce(&AtomicBool) -> T + Send>;

/// Chunks computed on `pool` one ahead of the caller, which stores each as it comes:
///
/// ```text
/// if let Some(c) = todo.next() { line.start(c, work(c)) }
/// while let Some((c, done)) = line.finish().await? {
///     if let Some(n) = todo.next() { line.start(n, work(n)) }  // computed while c is stored
///     store(c, done)
/// }
/// ```
///
/// Setting `halt` ends the run at once: the chunk in flight is dropped unfinished, never given
/// back (a resumed run computes it again).
pub(super) struct Pipeline<T> {
    pool: Arc<rayon::ThreadPool>,
    halt: Arc<AtomicBool>,
    range: Box<dyn Fn(u64) -> Range<u64> + Send + Sync>,
    in_flight: Option<(u64, tokio::task::JoinHandle<T>)>,
}

impl<T: Send + 'static> Pipeline<T> {
    /// `range(c)` names chunk c's designs in an error.
    pub fn new(
        pool: &Arc<rayon::ThreadPool>,
        halt: &Arc<AtomicBool>,
        range: impl Fn(u64) -> Range<u64> + Send + Sync + 'static,
    ) -> Pipeline<T> {
        Pipeline { pool: pool.clone(), halt: halt.clone(), range: Box::new(range), in_flight: None }
    }

    /// Starts computing chunk `c` (after the one in flight has been finished).
    pub fn start(&mut self, c: u64, work: Work<T>) {
        let (pool, halt) = (self.pool.clone(), self.halt.clone());
        self.in_flight = Some((c, tokio::task::spawn_blocking(move || pool.install(|| work(&halt)))));
    }

    /// The chunk in flight, whole; None when there is none or the run is halted.
    pub async fn finish(&mut self) -> Result<Option<(u64, T)>, StoreError> {
        let Some((c, handle)) = self.in_flight.take() else { return Ok(None) };
        let done = handle.await.map_err(|e| chunk_failed((self.range)(c), e))?;
        // Checked after the chunk: a halt is never unset, so one that cut it short is seen.
        Ok((!self.halt.load(Ordering::Relaxed)).then_some((c, done)))
    }
}

/// A chunk's analysis that did not finish: a panic in the model (a bug), or a cancelled task.
pub(super) fn chunk_failed(designs: Range<u64>, e: tokio::task::JoinError) -> StoreError {
    let why = match e.try_into_panic() {
        Ok(payload) => format!("internal error: {} (a bug; please report it)", crate::error::panic_message(&*payload)),
        Err(_) => "the analysis was cancelled".to_string(),
    };
    StoreError::Compute(format!("designs {}..{}: {why}", designs.start, designs.end))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runtime() -> tokio::runtime::Runtime {
        tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap()
    }

    #[test]
    fn a_panicking_chunk_is_one_plain_line() {
        let e =
            runtime().block_on(async { tokio::task::spawn_blocking(|| panic!("boom at step 3")).await.unwrap_err() });
        let text = chunk_failed(0..16384, e).to_string();
        assert_eq!(text, "designs 0..16384: internal error: boom at step 3 (a bug; please report it)");
        assert!(!text.contains("panicked") && !text.contains("chunk"), "{text}");
    }

    /// Every chunk is given back in order; a halt set while a chunk runs gives back none after
    /// it, and not the one it cut short.
    #[test]
    fn chunks_come_back_in_order_and_a_halt_gives_back_no_cut_chunk() {
        let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap());
        for halt_in in [None, Some(0u64), Some(2)] {
            let halt = Arc::new(AtomicBool::new(false));
            let work = |c: u64| -> Work<(u64, bool)> {
                let h = halt.clone();
                Box::new(move |seen: &AtomicBool| {
                    if Some(c) == halt_in {
                        h.store(true, Ordering::Relaxed);
                    }
                    (c, !seen.load(Ordering::Relaxed))
                })
            };
            let kept = runtime().block_on(async {
                let (mut line, mut todo, mut kept) = (Pipeline::new(&pool, &halt, |c| c..c + 1), 0..5u64, Vec::new());
                if let Some(c) = todo.next() {
                    line.start(c, work(c));
                }
                while let Some((c, (d, whole))) = line.finish().await.unwrap() {
                    if let Some(n) = todo.next() {
                        line.start(n, work(n));
                    }
                    assert!(whole && c == d, "chunk {c} given back cut short");
                    kept.push(c);
                }
                assert_eq!(halt.load(Ordering::Relaxed), halt_in.is_some());
                kept
            });
            // The chunk after one given back may already run: a halt set in chunk k gives
            // back chunks before k only.
            match halt_in {
                None => assert_eq!(kept, [0, 1, 2, 3, 4]),
                Some(k) => assert!(kept.iter().all(|&c| c < k), "{kept:?} after a halt in {k}"),
            }
        }
    }
}
