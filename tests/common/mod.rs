#![allow(dead_code)]
pub mod server;

use origami_crawl::Design;

pub fn design_i() -> Design {
    Design::PAPER_I
}
pub fn design_ii() -> Design {
    Design::PAPER_II
}
pub fn design_iii() -> Design {
    Design::PAPER_III
}
pub fn public_designs() -> [Design; 3] {
    [design_i(), design_ii(), design_iii()]
}

use proptest::prelude::*;
use proptest::strategy::ValueTree;

/// Random valid designs over a wide range (not only the paper's grid).
pub fn valid_design() -> impl Strategy<Value = Design> {
    (
        60.0f64..150.0,
        60.0f64..200.0,
        15.0f64..170.0,
        15.0f64..165.0,
        15.0f64..165.0,
        0.0f64..360.0,
        0.1f64..0.9,
        0.1f64..0.9,
    )
        .prop_map(|(b, h, t1, t2, t3, tv, fx, fy)| Design {
            b,
            h,
            theta1: t1,
            theta2: t2,
            theta3: t3,
            theta_v: tv,
            x_v: fx * b,
            y_v: fy * h,
        })
        .prop_filter("valid design", |d| d.validate().is_ok() && d.theta4() > 10.0)
}

/// A crawler on `sheet`, folded fast from flat to `beta_deg` (the first half of the §7 cycle).
pub fn folded_fast<'a>(
    sheet: &'a origami_crawl::FlatSheet,
    options: &'a origami_crawl::ModelOptions,
    beta_deg: f64,
) -> origami_crawl::Crawler<'a> {
    use origami_crawl::model::crawl::{Crawler, Phase, ramp};
    let mut crawler = Crawler::new(sheet, options);
    for b in ramp(180.0, beta_deg, options.step_deg) {
        crawler.step(b, Phase::Inflate).unwrap();
    }
    crawler
}

/// Proptest settings with a fixed seed: CI runs the same cases every time (a failure found
/// once is found again), and `cases` sets how many.
pub fn seeded(cases: u32, seed: u64) -> ProptestConfig {
    ProptestConfig { cases, rng_seed: proptest::test_runner::RngSeed::Fixed(seed), ..ProptestConfig::default() }
}

/// `n` values of a strategy, drawn with a fixed seed: for tests that judge a sample as a whole.
pub fn sample<S: Strategy>(strategy: S, n: usize, seed: u64) -> Vec<S::Value> {
    let mut runner = proptest::test_runner::TestRunner::new(seeded(n as u32, seed));
    (0..n).map(|_| strategy.new_tree(&mut runner).expect("a value").current()).collect()
}

/// The crate's binary, for tests of the command line.
pub fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_origami-crawl"))
}

/// A wall-clock bound a test may assert where the bound is the behaviour (a cancel that stops,
/// a runtime that stays responsive): `seconds` (at least 5) times `$ORIGAMI_CRAWL_TEST_SLACK`
/// (default 1), so that a slow machine can allow more.
pub fn wall(seconds: u64) -> std::time::Duration {
    let slack = std::env::var("ORIGAMI_CRAWL_TEST_SLACK")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 1.0)
        .unwrap_or(1.0);
    std::time::Duration::from_secs_f64(seconds.max(5) as f64 * slack)
}

/// A scratch directory under the temp dir, removed with all it holds on drop: the one temporary
/// type of the tests.
pub struct Scratch(std::path::PathBuf);

impl Scratch {
    pub fn new(tag: &str) -> Scratch {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let k = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let dir = std::env::temp_dir().join(format!("origami-crawl-test-{}-{tag}-{k}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }
    /// The path of `name` in the directory (not created).
    pub fn path(&self, name: &str) -> std::path::PathBuf {
        self.0.join(name)
    }
    /// `name` written with `text`, and its path.
    pub fn file(&self, name: &str, text: &str) -> std::path::PathBuf {
        let p = self.path(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A file written with `text` in a scratch directory of its own: its path, and the directory
/// that removes it.
pub struct TempFile(pub std::path::PathBuf, Scratch);

impl TempFile {
    pub fn with(text: &str) -> TempFile {
        let dir = Scratch::new("file");
        TempFile(dir.file("file.json", text), dir)
    }
}

/// A database path in a scratch directory of its own (so that its WAL files go with it).
pub struct TempDb {
    dir: Scratch,
    db: std::path::PathBuf,
}

impl TempDb {
    pub fn new(tag: &str) -> TempDb {
        let dir = Scratch::new(tag);
        let db = dir.path("store.db");
        TempDb { dir, db }
    }
    pub fn path(&self) -> &std::path::Path {
        &self.db
    }
    /// The scratch directory the database sits in, for files that go with it.
    pub fn dir(&self) -> &Scratch {
        &self.dir
    }
    /// Removes the database and its WAL files (the directory stays).
    pub fn remove(&self) {
        for suffix in ["", "-wal", "-shm"] {
            let _ = std::fs::remove_file(format!("{}{suffix}", self.db.display()));
        }
    }
}

/// Runs a future to its end on a runtime of its own (for tests that are not async).
pub fn block_on<F: std::future::Future>(f: F) -> F::Output {
    tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap().block_on(f)
}

/// A rayon pool of two threads, as the sweep's.
pub fn pool() -> std::sync::Arc<rayon::ThreadPool> {
    std::sync::Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap())
}
