#![allow(dead_code)]
use origami_crawl::Design;

pub fn design_i() -> Design {
    Design { b: 90.0, h: 130.0, theta1: 109.0, theta2: 79.0, theta3: 80.0, theta_v: 45.0, x_v: 45.0, y_v: 80.0 }
}
pub fn design_ii() -> Design {
    Design { b: 90.0, h: 130.0, theta1: 110.0, theta2: 70.0, theta3: 70.0, theta_v: 90.0, x_v: 45.0, y_v: 50.0 }
}
pub fn design_iii() -> Design {
    Design { b: 90.0, h: 135.0, theta1: 140.0, theta2: 100.0, theta3: 60.0, theta_v: 60.0, x_v: 27.0, y_v: 36.0 }
}
pub fn public_designs() -> [Design; 3] {
    [design_i(), design_ii(), design_iii()]
}

use proptest::prelude::*;
use proptest::strategy::ValueTree;

/// Random valid designs over a wide range (not only the paper's grid).
pub fn valid_design() -> impl Strategy<Value = Design> {
    (60.0f64..150.0, 60.0f64..200.0, 15.0f64..170.0, 15.0f64..165.0, 15.0f64..165.0, 0.0f64..360.0, 0.1f64..0.9, 0.1f64..0.9)
        .prop_map(|(b, h, t1, t2, t3, tv, fx, fy)| Design { b, h, theta1: t1, theta2: t2, theta3: t3, theta_v: tv, x_v: fx * b, y_v: fy * h })
        .prop_filter("valid design", |d| d.validate().is_ok() && d.theta4() > 10.0)
}

/// A crawler on `sheet`, folded fast from flat to `beta_deg` (the first half of the §7 cycle).
pub fn folded_fast<'a>(sheet: &'a origami_crawl::FlatSheet, options: &'a origami_crawl::ModelOptions, beta_deg: f64) -> origami_crawl::Crawler<'a> {
    use origami_crawl::model::crawl::{Crawler, Phase, ramp};
    let mut crawler = Crawler::new(sheet, options);
    for b in ramp(std::f64::consts::PI, beta_deg.to_radians(), options.step_deg.to_radians()) {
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

/// A database path under the temp dir, removed (with its WAL files) on drop.
pub struct TempDb(std::path::PathBuf);

impl TempDb {
    pub fn new(tag: &str) -> TempDb {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let k = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let db = TempDb(std::env::temp_dir().join(format!("origami-crawl-test-{}-{tag}-{k}.db", std::process::id())));
        db.remove();
        db
    }
    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
    pub fn remove(&self) {
        for suffix in ["", "-wal", "-shm"] {
            let _ = std::fs::remove_file(format!("{}{suffix}", self.0.display()));
        }
    }
}

impl Drop for TempDb {
    fn drop(&mut self) {
        self.remove();
    }
}
