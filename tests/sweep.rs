//! The design-space sweep: grid numbering and shards, counts against a direct loop over
//! `analyze`, resumption after a crash, merged shards, queries, and the CLI end to end.

mod common;
use common::{TempDb, bin, block_on, pool};
use origami_crawl::ModelOptions;
use origami_crawl::jobs::sweep::{RunOutcome, run_sweep};
use origami_crawl::store::{DesignQuery, Order, QueryParam, Store, StoredDesign};
use origami_crawl::sweep::{Counts, DesignRecord, FailureCode, Grid, Plan, Shard};
use origami_crawl::{Class, ModeKind, analyze};
use std::path::{Path, PathBuf};

/// 576 designs, about half invalid (θ2 + θ3 ≥ 180°, θ4 out of range), with failures of
/// each kind and several crawling classes among the rest.
fn small_grid() -> Grid {
    Grid {
        b: vec![90.0],
        h: vec![90.0, 135.0],
        theta1: vec![60.0, 140.0],
        theta2: vec![40.0, 80.0, 120.0],
        theta3: vec![40.0, 60.0, 100.0],
        theta_v: vec![10.0, 90.0, 170.0, 250.0],
        x_v: vec![27.0, 63.0],
        y_v: vec![36.0, 72.0],
    }
}

/// A bigger grid for queries: 972 designs, 440 crawling across five classes.
fn query_grid() -> Grid {
    Grid {
        b: vec![90.0],
        h: vec![135.0],
        theta1: vec![60.0, 100.0, 140.0],
        theta2: vec![40.0, 80.0, 120.0],
        theta3: vec![40.0, 60.0, 100.0],
        theta_v: vec![10.0, 90.0, 170.0, 250.0],
        x_v: vec![27.0, 45.0, 63.0],
        y_v: vec![36.0, 72.0, 108.0],
    }
}

/// Runs (or resumes) a sweep to the end in a store at `path`.
fn sweep_to_end(path: &Path, plan: &Plan) -> (RunOutcome, Vec<StoredDesign>) {
    block_on(async {
        let store = Store::open(path).await.unwrap();
        let outcome = run_sweep(&store, plan, &ModelOptions::default(), pool(), None, |_, _| {}).await.unwrap();
        let rows = store.designs(outcome.summary.sweep_id).await.unwrap();
        store.close().await;
        (outcome, rows)
    })
}

fn records(rows: &[StoredDesign]) -> Vec<DesignRecord> {
    rows.iter().map(|r| r.record.clone()).collect()
}

/// A grid document parsed and checked, as `sweep --grid FILE` reads it.
fn grid_json(text: &str) -> Result<Grid, origami_crawl::FieldError> {
    let grid: Grid = origami_crawl::io::parse(text)?;
    grid.validate()?;
    Ok(grid)
}

#[test]
fn grid_numbering_is_mixed_radix_over_every_combination() {
    let paper = Grid::paper();
    assert_eq!(paper.len(), 2_211_840);
    paper.validate().unwrap();
    let first = paper.design(0).unwrap();
    assert_eq!(
        (first.b, first.h, first.theta1, first.theta_v, first.x_v, first.y_v),
        (90.0, 90.0, 20.0, 10.0, 27.0, 36.0)
    );
    let last = paper.design(paper.len() - 1).unwrap();
    assert_eq!(
        (last.h, last.theta1, last.theta2, last.theta3, last.theta_v, last.x_v, last.y_v),
        (135.0, 170.0, 170.0, 170.0, 350.0, 63.0, 108.0)
    );
    // y_v varies fastest.
    assert_eq!(paper.design(1).unwrap().y_v, 54.0);
    assert_eq!(paper.design(5).unwrap().x_v, 45.0);

    let g = small_grid();
    let designs: Vec<_> = (0..g.len()).map(|i| g.design(i).unwrap()).collect();
    let mut keys: Vec<String> = designs.iter().map(|d| format!("{d:?}")).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len() as u64, g.len(), "every index is a different design");
    for d in &designs {
        assert!(g.b.contains(&d.b) && g.h.contains(&d.h) && g.theta_v.contains(&d.theta_v) && g.y_v.contains(&d.y_v));
    }
}

#[test]
fn grid_files_are_validated_with_field_names() {
    let ok = r#"{"b":[90],"h":[135],"theta1":[60],"theta2":[40],"theta3":[40],"theta_v":[10],"x_v":[27],"y_v":[36]}"#;
    assert_eq!(grid_json(ok).unwrap().len(), 1);
    let cases = [
        (r#"{"b":[],"h":[135],"theta1":[60],"theta2":[40],"theta3":[40],"theta_v":[10],"x_v":[27],"y_v":[36]}"#, "b"),
        (
            r#"{"b":[90],"h":[135,135],"theta1":[60],"theta2":[40],"theta3":[40],"theta_v":[10],"x_v":[27],"y_v":[36]}"#,
            "h[1]",
        ),
        (r#"{"b":[90],"h":[135],"theta1":[60],"theta2":[40],"theta3":[40],"theta_v":[10],"x_v":[27]}"#, "y_v"),
        (
            r#"{"b":[90],"h":[135],"theta1":["a"],"theta2":[40],"theta3":[40],"theta_v":[10],"x_v":[27],"y_v":[36]}"#,
            "theta1[0]",
        ),
        (
            r#"{"b":[90],"h":[135],"theta1":[60],"theta2":[40],"theta3":[40],"theta_v":[10],"x_v":[27],"y_v":[36],"z":[1]}"#,
            "z",
        ),
    ];
    for (text, field) in cases {
        let e = grid_json(text).unwrap_err();
        assert_eq!(e.path, field, "{text}: {e}");
    }
    // Too many designs.
    let axis: Vec<f64> = (0..300).map(f64::from).collect();
    let huge = Grid {
        b: axis.clone(),
        h: axis.clone(),
        theta1: axis.clone(),
        theta2: axis.clone(),
        theta3: axis.clone(),
        theta_v: axis.clone(),
        x_v: axis.clone(),
        y_v: axis,
    };
    assert!(huge.validate().is_err());
}

#[test]
fn shards_parse_one_based_and_partition_the_chunks() {
    assert_eq!("2/3".parse::<Shard>().unwrap(), Shard { index: 2, count: 3 });
    for bad in ["0/3", "4/3", "1/0", "a/b", "3", "", "-1/3", "1/3/4"] {
        assert!(bad.parse::<Shard>().is_err(), "{bad}");
    }
    let g = small_grid();
    let whole = Plan::new(g.clone(), Shard::WHOLE).with_chunk_size(10);
    let mut all: Vec<u64> = (1..=3)
        .flat_map(|i| Plan::new(g.clone(), Shard::new(i, 3).unwrap()).with_chunk_size(10).chunks().collect::<Vec<_>>())
        .collect();
    all.sort_unstable();
    assert_eq!(all, whole.chunks().collect::<Vec<_>>());
    let designs: u64 =
        (1..=3).map(|i| Plan::new(g.clone(), Shard::new(i, 3).unwrap()).with_chunk_size(10).designs()).sum();
    assert_eq!(designs, g.len());
    // The last chunk is short, and the chunks tile the grid.
    assert_eq!(whole.chunk_range(whole.n_chunks() - 1).end, g.len());
}

#[test]
fn small_grid_counts_equal_a_direct_loop_over_analyze() {
    let grid = small_grid();
    let options = ModelOptions::default();
    // The direct loop, counted from the analysis reports alone.
    let mut direct = Counts::default();
    for i in 0..grid.len() {
        direct.designs += 1;
        match analyze(&grid.design(i).unwrap(), &options) {
            Err(_) => direct.failures.invalid += 1,
            Ok(a) => match a.report.failure {
                Some(f) => {
                    *direct.failure_mut(f.into()) += 1;
                    if let Some(cause) = f.cause() {
                        *direct.cause_mut(cause) += 1;
                    }
                }
                None => {
                    direct.valid += 1;
                    direct.crawl += a.report.crawls as u64;
                    if let Some(c) = a.report.class {
                        direct.classified += 1;
                        *direct.class_mut(c) += 1;
                    }
                }
            },
        }
    }
    assert!(direct.failures.invalid > 0 && direct.valid > 0 && direct.crawl > 0, "{direct:?}");
    assert!(
        direct.failures.cannot_stand + direct.failures.facet_collision + direct.failures.no_anchor > 0,
        "{direct:?}"
    );
    let c = direct.cannot_stand_causes;
    assert_eq!(
        c.no_stable_facet + c.vertex_down + c.pouch_side_down,
        direct.failures.cannot_stand,
        "every cannot-stand has a cause"
    );
    assert!(direct.classified < direct.crawl, "some crawlers change contact more than twice: {direct:?}");

    let db = TempDb::new("direct");
    let plan = Plan::new(grid.clone(), Shard::WHOLE).with_chunk_size(50);
    let (outcome, rows) = sweep_to_end(db.path(), &plan);
    assert!(outcome.complete);
    assert_eq!(outcome.summary.counts, direct);
    assert_eq!(outcome.summary.computed, grid.len());
    assert_eq!(rows.len() as u64, grid.len());

    // Each stored row is the design's record, field by field as the report says.
    for (i, row) in rows.iter().enumerate() {
        let r = &row.record;
        assert_eq!(r.index, i as u64);
        assert_eq!(r.design, grid.design(i as u64).unwrap());
        match analyze(&r.design, &options) {
            Err(e) => {
                assert_eq!(r.failure, Some(FailureCode::Invalid));
                assert_eq!(r.error.as_deref(), Some(r.design.validate().unwrap_err().code()));
                let _ = e;
                assert!(!r.valid && r.n_change.is_none() && r.l_mm.is_none());
            }
            Ok(a) => {
                let rep = a.report;
                assert_eq!(r.valid, rep.failure.is_none());
                assert_eq!(r.failure, rep.failure.map(FailureCode::from));
                assert_eq!(r.class, rep.class);
                assert_eq!(r.n_change, Some(rep.n_change as u32));
                if r.valid {
                    assert_eq!(r.l_mm, Some(rep.l_mm));
                    assert_eq!(r.l_min_mm, Some(rep.l_min_mm));
                    assert_eq!(r.l_t_mm, Some(rep.l_t_mm));
                    assert_eq!(r.alpha_deg, Some(rep.alpha_deg));
                    assert_eq!(r.kappa_t_deg, Some(rep.kappa_t_deg));
                    assert_eq!(r.modes.len(), rep.modes.len());
                    for (m, n) in r.modes.iter().zip(&rep.modes) {
                        assert_eq!(m.kind, n.kind);
                        // JSON text round trip: equal to the last bit or two.
                        assert!((m.length_mm - n.length_mm).abs() <= 1e-12 * n.length_mm.abs().max(1.0));
                        assert!((m.direction_deg - n.direction_deg).abs() <= 1e-12 * n.direction_deg.abs().max(1.0));
                    }
                } else {
                    assert!(r.l_mm.is_none() && r.modes.is_empty());
                }
            }
        }
        // Never NaN: absent numbers are None.
        for x in [r.l_mm, r.l_min_mm, r.l_t_mm, r.alpha_deg, r.kappa_t_deg, r.failure_beta].into_iter().flatten() {
            assert!(x.is_finite());
        }
    }
    // Re-running the finished sweep computes nothing and reports the same counts.
    let (again, rows_again) = sweep_to_end(db.path(), &plan);
    assert_eq!(
        (again.summary.sweep_id, again.summary.counts, again.summary.computed),
        (outcome.summary.sweep_id, direct, 0)
    );
    assert_eq!(rows_again, rows);
}

#[test]
fn resume_after_a_crash_gives_identical_results() {
    let grid = small_grid();
    let plan = Plan::new(grid.clone(), Shard::WHOLE).with_chunk_size(37);
    assert!(plan.n_chunks() >= 6);
    let whole_db = TempDb::new("uninterrupted");
    let (whole, whole_rows) = sweep_to_end(whole_db.path(), &plan);

    let db = TempDb::new("crash");
    let options = ModelOptions::default();
    block_on(async {
        // "Crash" after 2 chunks, then after 3 more: the sweep stays running, and each stored
        // chunk is whole.
        for (k, stored_after) in [(2u64, 2 * 37), (3, 5 * 37)] {
            let store = Store::open(db.path()).await.unwrap();
            let out = run_sweep(&store, &plan, &options, pool(), Some(k), |_, _| {}).await.unwrap();
            assert!(!out.complete);
            assert_eq!(out.summary.computed, k * 37);
            assert_eq!(out.summary.counts.designs, stored_after);
            let info = store.sweep(out.summary.sweep_id).await.unwrap().unwrap();
            assert_eq!(info.status, "running");
            // The counts so far are kept with the sweep as chunks commit (issue 18).
            assert_eq!(info.counts, Some(out.summary.counts));
            drop(store); // no orderly close either
        }
    });
    let (resumed, rows) = sweep_to_end(db.path(), &plan);
    assert!(resumed.complete);
    assert_eq!(resumed.summary.computed, grid.len() - 5 * 37);
    assert_eq!(resumed.summary.counts, whole.summary.counts);
    assert_eq!(records(&rows), records(&whole_rows));
    block_on(async {
        let store = Store::open(db.path()).await.unwrap();
        let info = store.sweep(resumed.summary.sweep_id).await.unwrap().unwrap();
        assert_eq!((info.status.as_str(), info.counts), ("done", Some(whole.summary.counts)));
        assert_eq!(store.sweeps().await.unwrap().len(), 1, "the same command resumed the same sweep");
        // Storing a chunk again (a second process racing on it) adds nothing.
        let chunk: Vec<DesignRecord> = records(&rows)[..37].to_vec();
        store.insert_chunk(info.id, 0, &chunk).await.unwrap();
        assert_eq!(store.counts(info.id).await.unwrap(), whole.summary.counts);
        store.close().await;
    });
}

#[test]
fn shards_merged_equal_the_unsharded_run() {
    let grid = small_grid();
    let whole_db = TempDb::new("unsharded");
    let whole_plan = Plan::new(grid.clone(), Shard::WHOLE).with_chunk_size(40);
    let (whole, whole_rows) = sweep_to_end(whole_db.path(), &whole_plan);

    let shard_dbs: Vec<TempDb> = (1..=3).map(|i| TempDb::new(&format!("shard{i}"))).collect();
    let mut total = Counts::default();
    for (i, db) in (1..=3).zip(&shard_dbs) {
        let plan = Plan::new(grid.clone(), Shard::new(i, 3).unwrap()).with_chunk_size(40);
        let (out, rows) = sweep_to_end(db.path(), &plan);
        assert!(out.complete);
        assert_eq!(out.summary.counts.designs, plan.designs());
        assert_eq!(rows.len() as u64, plan.designs());
        total.designs += out.summary.counts.designs;
        total.valid += out.summary.counts.valid;
    }
    assert_eq!((total.designs, total.valid), (whole.summary.counts.designs, whole.summary.counts.valid));

    let merged_db = TempDb::new("merged");
    block_on(async {
        let store = Store::open(merged_db.path()).await.unwrap();
        // Shards 3 and 1 first: the merged sweep is incomplete until shard 2 joins.
        for (k, db) in [&shard_dbs[2], &shard_dbs[0]].into_iter().enumerate() {
            let m = store.merge_from(db.path()).await.unwrap();
            assert_eq!(m.len(), 1);
            assert_eq!(m[0].status, "running", "after {} shard(s)", k + 1);
        }
        let m = store.merge_from(shard_dbs[1].path()).await.unwrap();
        assert_eq!(m[0].status, "done");
        let id = m[0].sweep_id;
        let info = store.sweep(id).await.unwrap().unwrap();
        assert_eq!(info.shard, Shard::WHOLE);
        assert_eq!(info.counts, Some(whole.summary.counts));
        let rows = store.designs(id).await.unwrap();
        assert_eq!(records(&rows), records(&whole_rows));
        // Merging again stores nothing twice.
        for db in &shard_dbs {
            let again = store.merge_from(db.path()).await.unwrap();
            assert_eq!((again[0].sweep_id, again[0].added), (id, 0));
        }
        assert_eq!(store.designs(id).await.unwrap().len() as u64, grid.len());
        assert_eq!(store.counts(id).await.unwrap(), whole.summary.counts);
        // The unsharded command on the merged database finds everything done.
        let out = run_sweep(&store, &whole_plan, &ModelOptions::default(), pool(), None, |_, _| {}).await.unwrap();
        assert_eq!((out.summary.sweep_id, out.summary.computed, out.summary.counts), (id, 0, whole.summary.counts));
        // A file that is no sweep database is refused, and a missing one too.
        let not_db = TempDb::new("not-a-db");
        std::fs::write(not_db.path(), b"hello").unwrap();
        assert!(matches!(store.merge_from(not_db.path()).await, Err(origami_crawl::store::StoreError::BadInput(_))));
        assert!(store.merge_from(Path::new("/nonexistent/x.db")).await.is_err());
        store.close().await;
    });
}

/// The in-memory twin of a query: filter, then sort by (metric, grid index).
fn expected(all: &[DesignRecord], q: &DesignQuery) -> Vec<u64> {
    let mut keep: Vec<&DesignRecord> = all.iter().filter(|r| q.matches(r)).collect();
    keep.sort_by(|a, b| {
        let key = |r: &DesignRecord| q.order.value(r).unwrap_or(0.0);
        key(a).total_cmp(&key(b)).then(a.index.cmp(&b.index))
    });
    if q.descending {
        keep.reverse();
    }
    keep.iter().map(|r| r.index).collect()
}

/// Every page of a query, following the cursors.
async fn all_pages(store: &Store, q: &DesignQuery) -> Vec<u64> {
    let mut q = q.clone();
    let mut got = Vec::new();
    for _ in 0..10_000 {
        let page = store.query(&q).await.unwrap();
        assert!(page.rows.len() <= q.limit as usize);
        got.extend(page.rows.iter().map(|r| r.record.index));
        match page.next_cursor {
            Some(c) => q.cursor = Some(c),
            None => return got,
        }
    }
    panic!("pagination does not end");
}

#[test]
fn queries_filter_and_order_like_an_in_memory_filter() {
    let db = TempDb::new("query");
    let plan = Plan::new(query_grid(), Shard::WHOLE).with_chunk_size(200);
    let (outcome, rows) = sweep_to_end(db.path(), &plan);
    let all = records(&rows);
    let present: Vec<Class> = Class::ALL.into_iter().filter(|c| all.iter().any(|r| r.class == Some(*c))).collect();
    assert!(present.len() >= 4, "{present:?}");
    let l_median = {
        let mut l: Vec<f64> = all.iter().filter_map(|r| r.l_mm).collect();
        l.sort_by(f64::total_cmp);
        l[l.len() / 2]
    };

    let mut queries = Vec::new();
    // The atlas's order has its own test (tests/atlas.rs): this sweep has no atlas.
    for order in Order::ALL.into_iter().filter(|o| *o != Order::RobustRadius) {
        for descending in [false, true] {
            queries.push(DesignQuery { order, descending, ..DesignQuery::default() });
            queries.push(DesignQuery {
                order,
                descending,
                min_l_mm: Some(l_median),
                max_n_change: Some(1),
                ..DesignQuery::default()
            });
        }
    }
    for class in &present {
        queries.push(DesignQuery {
            class: Some(*class),
            order: Order::LMin,
            descending: true,
            ..DesignQuery::default()
        });
        queries.push(DesignQuery { class: Some(*class), ..DesignQuery::default() });
    }
    for modes in [
        vec![ModeKind::Straight],
        vec![ModeKind::Left, ModeKind::Right],
        vec![ModeKind::Straight, ModeKind::Left, ModeKind::Right],
    ] {
        queries.push(DesignQuery { modes: modes.clone(), order: Order::Alpha, ..DesignQuery::default() });
        queries.push(DesignQuery {
            modes,
            max_n_change: Some(0),
            order: Order::LT,
            descending: true,
            ..DesignQuery::default()
        });
    }
    queries.push(DesignQuery { min_l_mm: Some(1e9), ..DesignQuery::default() });

    block_on(async {
        let store = Store::open(db.path()).await.unwrap();
        for mut q in queries {
            let want = expected(&all, &q);
            for limit in [7, 1000] {
                q.limit = limit;
                let got = all_pages(&store, &q).await;
                assert_eq!(got, want, "{q:?}");
            }
            // The page holds full rows with their ids and the latest sweep by default.
            q.limit = 3;
            let page = store.query(&q).await.unwrap();
            assert_eq!(page.sweep_id, outcome.summary.sweep_id);
            for row in &page.rows {
                let r = &rows[row.record.index as usize];
                assert_eq!((row.id, &row.record), (r.id, &r.record));
            }
        }
        // Filters checked directly on the rows too, not only against the twin.
        let q = DesignQuery {
            class: Some(present[0]),
            min_l_mm: Some(l_median),
            max_n_change: Some(2),
            modes: vec![ModeKind::Left],
            limit: 10_000,
            ..DesignQuery::default()
        };
        for row in store.query(&q).await.unwrap().rows {
            let r = row.record;
            assert!(
                r.class == Some(present[0])
                    && r.l_mm.unwrap() >= l_median
                    && r.n_change.unwrap() <= 2
                    && r.has_mode(ModeKind::Left)
            );
        }
        store.close().await;
    });
}

#[test]
fn queries_reject_bad_parameters() {
    let db = TempDb::new("query-bad");
    let plan = Plan::new(small_grid(), Shard::WHOLE).with_chunk_size(400);
    let (outcome, _) = sweep_to_end(db.path(), &plan);
    block_on(async {
        let store = Store::open(db.path()).await.unwrap();
        let base = DesignQuery { order: Order::L, limit: 5, ..DesignQuery::default() };
        let page = store.query(&base).await.unwrap();
        let cursor = page.next_cursor.clone().expect("more than 5 rows");
        let store = &store;
        let field = |q: DesignQuery| async move {
            match store.query(&q).await {
                Err(origami_crawl::store::StoreError::BadQuery { param, .. }) => param,
                other => panic!("{q:?}: {other:?}"),
            }
        };
        assert_eq!(field(DesignQuery { limit: 0, ..base.clone() }).await, QueryParam::Limit);
        assert_eq!(
            field(DesignQuery { limit: origami_crawl::store::MAX_PAGE + 1, ..base.clone() }).await,
            QueryParam::Limit
        );
        assert_eq!(field(DesignQuery { min_l_mm: Some(f64::NAN), ..base.clone() }).await, QueryParam::MinL);
        let missing = store.query(&DesignQuery { sweep_id: Some(outcome.summary.sweep_id + 7), ..base.clone() }).await;
        assert!(matches!(missing, Err(origami_crawl::store::StoreError::NotFound(_))), "{missing:?}");
        assert_eq!(field(DesignQuery { cursor: Some("garbage".into()), ..base.clone() }).await, QueryParam::Cursor);
        assert_eq!(
            field(DesignQuery { cursor: Some(cursor.clone()), order: Order::Alpha, ..base.clone() }).await,
            QueryParam::Cursor
        );
        assert_eq!(
            field(DesignQuery { cursor: Some(cursor.clone()), descending: true, ..base.clone() }).await,
            QueryParam::Cursor
        );
        let next = store.query(&DesignQuery { cursor: Some(cursor), ..base.clone() }).await.unwrap();
        assert!(next.rows.iter().all(|r| !page.rows.iter().any(|p| p.id == r.id)));
        store.clone().close().await;
    });
}

// ---- The command line, end to end ----

fn write_grid(db: &TempDb, grid: &Grid) -> PathBuf {
    let path = PathBuf::from(format!("{}.grid.json", db.path().display()));
    std::fs::write(&path, serde_json::to_string(grid).unwrap()).unwrap();
    path
}

fn stdout_json(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON document")
}

/// Exit status 2 and one stderr line that names `field`.
fn assert_input_error(out: &std::process::Output, field: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    assert!(stderr.contains(field), "{field} in {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn cli_sweep_query_and_merge() {
    let db = TempDb::new("cli");
    let grid = small_grid();
    let grid_path = write_grid(&db, &grid);
    let out =
        bin().args(["sweep", "--threads", "2", "--grid"]).arg(&grid_path).arg("--db").arg(db.path()).output().unwrap();
    let summary = stdout_json(&out);
    assert!(out.stderr.is_empty(), "no progress bar when stderr is not a terminal");
    for key in ["sweep_id", "designs", "valid", "crawl", "failures", "classes", "seconds"] {
        assert!(summary.get(key).is_some(), "{key} in {summary}");
    }
    assert_eq!(summary["designs"], grid.len());
    let failures: u64 = ["cannot_stand", "facet_collision", "no_anchor", "numerical", "model_error", "invalid"]
        .iter()
        .map(|k| summary["failures"][k].as_u64().unwrap())
        .sum();
    assert_eq!(failures + summary["valid"].as_u64().unwrap(), grid.len());
    let classes: u64 = Class::ALL.iter().map(|c| summary["classes"][c.name()].as_u64().unwrap()).sum();
    assert_eq!(classes, summary["classified"].as_u64().unwrap());
    assert!(summary["classified"].as_u64().unwrap() <= summary["crawl"].as_u64().unwrap());

    // The same command again resumes (here: finds it done) with the same counts.
    let again =
        stdout_json(&bin().args(["sweep", "--grid"]).arg(&grid_path).arg("--db").arg(db.path()).output().unwrap());
    assert_eq!(
        (&again["sweep_id"], &again["classes"], &again["failures"], &again["computed"]),
        (&summary["sweep_id"], &summary["classes"], &summary["failures"], &serde_json::json!(0))
    );

    // Query: JSON lines with ids, filtered and ordered; the DB from the environment variable.
    let out = bin()
        .args([
            "query",
            "--order",
            "L_min",
            "--desc",
            "--mode",
            "left",
            "--min-L",
            "5",
            "--max-n-change",
            "3",
            "--limit",
            "4",
        ])
        .env("ORIGAMI_CRAWL_DB", db.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let lines: Vec<serde_json::Value> =
        String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(!lines.is_empty() && lines.len() <= 4);
    let mut last = f64::INFINITY;
    for l in &lines {
        assert!(l["id"].as_i64().is_some());
        let l_min = l["L_min_mm"].as_f64().unwrap();
        assert!(l_min <= last && l["L_mm"].as_f64().unwrap() >= 5.0 && l["n_change"].as_u64().unwrap() <= 3);
        assert!(l["modes"].as_array().unwrap().iter().any(|m| m["kind"] == "left"));
        last = l_min;
    }
    // --n-change and --max-L keep exactly what they say, and together with the rest no fewer.
    let out = bin()
        .args(["query", "--n-change", "2", "--max-L", "30", "--quiet"])
        .arg("--db")
        .arg(db.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let kept: Vec<serde_json::Value> =
        String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(!kept.is_empty());
    assert!(kept.iter().all(|l| l["n_change"] == 2 && l["L_mm"].as_f64().unwrap() <= 30.0));
    let out = bin().args(["query", "--class", "turn_only"]).arg("--db").arg(db.path()).output().unwrap();
    let n = String::from_utf8(out.stdout).unwrap().lines().filter(|l| l.contains("\"class\":\"turn_only\"")).count();
    assert_eq!(n as u64, summary["classes"]["turn_only"].as_u64().unwrap());

    // Bad flags: exit 2, one line naming the flag.
    let run = |args: &[&str]| bin().args(args).arg("--db").arg(db.path()).output().unwrap();
    assert_input_error(&run(&["sweep", "--shard", "4/3"]), "--shard");
    assert_input_error(&run(&["sweep", "--shard", "x"]), "--shard");
    assert_input_error(&run(&["sweep", "--threads", "0"]), "--threads");
    assert_input_error(&run(&["query", "--class", "flying"]), "--class");
    assert_input_error(&run(&["query", "--mode", "up"]), "--mode");
    assert_input_error(&run(&["query", "--order", "beauty"]), "--order");
    assert_input_error(&run(&["query", "--limit", "-1"]), "--limit");
    assert_input_error(&run(&["query", "--max-n-change", "-2"]), "--max-n-change");
    assert_input_error(&run(&["query", "--min-L", "abc"]), "--min-L");
    assert_input_error(&run(&["query", "--max-L", "inf"]), "--max-L");
    assert_input_error(&run(&["query", "--n-change", "1.5"]), "--n-change");
    assert_input_error(&run(&["query", "--sweep", "999"]), "--sweep");
    let bad_grid = PathBuf::from(format!("{}.bad.json", db.path().display()));
    std::fs::write(
        &bad_grid,
        r#"{"b":[90],"h":[],"theta1":[60],"theta2":[40],"theta3":[40],"theta_v":[10],"x_v":[27],"y_v":[36]}"#,
    )
    .unwrap();
    assert_input_error(
        &bin().args(["sweep", "--grid"]).arg(&bad_grid).arg("--db").arg(db.path()).output().unwrap(),
        "h",
    );
    let missing = TempDb::new("missing");
    assert_input_error(&bin().args(["query", "--db"]).arg(missing.path()).output().unwrap(), "--db");
    assert!(!missing.path().exists(), "a query does not create a database");

    // Shards on "several machines", merged: the same counts as the one run.
    let shards: Vec<TempDb> = (1..=2).map(|i| TempDb::new(&format!("cli-shard{i}"))).collect();
    for (i, s) in shards.iter().enumerate() {
        let out = bin()
            .args(["sweep", "--shard", &format!("{}/2", i + 1), "--grid"])
            .arg(&grid_path)
            .arg("--db")
            .arg(s.path())
            .output()
            .unwrap();
        stdout_json(&out);
    }
    let merged = TempDb::new("cli-merged");
    let out = bin()
        .arg("merge")
        .arg(shards[0].path())
        .arg(shards[1].path())
        .arg("--into")
        .arg(merged.path())
        .output()
        .unwrap();
    let doc = stdout_json(&out);
    let sweep = &doc["sweeps"][0];
    assert_eq!(sweep["status"], "done");
    assert_eq!(sweep["counts"]["classes"], summary["classes"]);
    assert_eq!(sweep["counts"]["failures"], summary["failures"]);
    assert_eq!(sweep["added"], grid.len());
    assert_input_error(
        &bin().arg("merge").arg(missing.path()).arg("--into").arg(merged.path()).output().unwrap(),
        "missing",
    );
    assert_input_error(
        &bin().arg("merge").arg(merged.path()).arg("--into").arg(merged.path()).output().unwrap(),
        "cli-merged",
    );
    for p in [grid_path, bad_grid] {
        let _ = std::fs::remove_file(p);
    }
}

/// A four-design grid: a sweep of it takes milliseconds.
fn tiny_grid(theta_v: f64) -> Grid {
    Grid {
        b: vec![90.0],
        h: vec![135.0],
        theta1: vec![140.0],
        theta2: vec![100.0, 80.0],
        theta3: vec![60.0],
        theta_v: vec![theta_v, 90.0],
        x_v: vec![27.0],
        y_v: vec![36.0],
    }
}

/// `sweep` of `grid` into `db` through the command line; returns the summary.
fn cli_sweep(db: &TempDb, grid: &Grid) -> serde_json::Value {
    let grid_path = write_grid(db, grid);
    let out =
        bin().args(["sweep", "--threads", "1", "--grid"]).arg(&grid_path).arg("--db").arg(db.path()).output().unwrap();
    let _ = std::fs::remove_file(grid_path);
    stdout_json(&out)
}

/// What a write would change: the file's length and a hash of its bytes, its modification time,
/// and whether SQLite files sit beside it (a hash, so that a failure prints one line).
fn snapshot(path: &Path) -> (usize, u64, std::time::SystemTime, bool) {
    use std::hash::{Hash, Hasher};
    let bytes = std::fs::read(path).unwrap();
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    let beside = ["-wal", "-shm"].iter().any(|s| Path::new(&format!("{}{s}", path.display())).exists());
    (bytes.len(), h.finish(), std::fs::metadata(path).unwrap().modified().unwrap(), beside)
}

fn lines(out: &std::process::Output) -> Vec<serde_json::Value> {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn cli_query_never_writes_its_database() {
    let empty = TempDb::new("q-empty");
    std::fs::write(empty.path(), b"").unwrap();
    let other = TempDb::new("q-other");
    block_on(async {
        let options = sqlx::sqlite::SqliteConnectOptions::new().filename(other.path()).create_if_missing(true);
        let mut conn = sqlx::ConnectOptions::connect(&options).await.unwrap();
        sqlx::query("CREATE TABLE t (x)").execute(&mut conn).await.unwrap();
        sqlx::Connection::close(conn).await.unwrap();
    });
    for db in [&empty, &other] {
        let before = snapshot(db.path());
        let out = bin().arg("query").arg("--db").arg(db.path()).output().unwrap();
        assert_input_error(&out, db.path().file_name().unwrap().to_str().unwrap());
        assert!(String::from_utf8_lossy(&out.stderr).contains("not an origami-crawl database"));
        assert_eq!(snapshot(db.path()), before, "{}", db.path().display());
    }
    // Writers refuse another program's database too, before writing a byte of it.
    let before = snapshot(other.path());
    let grid_path = write_grid(&other, &tiny_grid(60.0));
    assert_input_error(
        &bin().args(["sweep", "--grid"]).arg(&grid_path).arg("--db").arg(other.path()).output().unwrap(),
        "other",
    );
    assert_input_error(
        &bin().arg("merge").arg(empty.path()).arg("--into").arg(other.path()).output().unwrap(),
        "q-empty",
    );
    assert_eq!(snapshot(other.path()), before);
    let _ = std::fs::remove_file(grid_path);
}

#[test]
fn cli_a_file_that_is_not_sqlite_is_bad_input_everywhere() {
    let text = TempDb::new("not-sqlite");
    std::fs::write(text.path(), "just text\n").unwrap();
    let store = TempDb::new("not-sqlite-store");
    cli_sweep(&store, &tiny_grid(60.0));
    let name = text.path().file_name().unwrap().to_str().unwrap();
    let grid_path = write_grid(&store, &tiny_grid(60.0));
    let runs = [
        bin().arg("sweep").arg("--grid").arg(&grid_path).arg("--db").arg(text.path()).output().unwrap(),
        bin().arg("query").arg("--db").arg(text.path()).output().unwrap(),
        bin().arg("merge").arg(text.path()).arg("--into").arg(store.path()).output().unwrap(),
        bin().arg("merge").arg(store.path()).arg("--into").arg(text.path()).output().unwrap(),
    ];
    let _ = std::fs::remove_file(grid_path);
    for out in &runs {
        assert_input_error(out, name);
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("not an SQLite database"),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert_eq!(std::fs::read_to_string(text.path()).unwrap(), "just text\n");
}

/// A database with only the first migration applied, as the first release wrote it.
fn old_schema_db(db: &TempDb) {
    let dir = std::env::temp_dir().join(format!(
        "origami-crawl-old-migrations-{}-{}",
        std::process::id(),
        db.path().file_name().unwrap().to_str().unwrap()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("migrations/0001_sweeps.sql"),
        dir.join("0001_sweeps.sql"),
    )
    .unwrap();
    block_on(async {
        let migrator = sqlx::migrate::Migrator::new(dir.as_path()).await.unwrap();
        let options = sqlx::sqlite::SqliteConnectOptions::new().filename(db.path()).create_if_missing(true);
        let pool = sqlx::sqlite::SqlitePoolOptions::new().max_connections(1).connect_with(options).await.unwrap();
        migrator.run(&pool).await.unwrap();
        pool.close().await;
    });
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn cli_an_older_schema_is_to_be_migrated_and_a_newer_refused() {
    let db = TempDb::new("old-schema");
    old_schema_db(&db);
    let before = snapshot(db.path());
    let out = bin().arg("query").arg("--db").arg(db.path()).output().unwrap();
    assert_input_error(&out, "old-schema");
    let line = String::from_utf8_lossy(&out.stderr);
    assert!(line.contains("older") && line.contains("migrate") && line.contains("sweep or merge"), "{line}");
    assert_eq!(snapshot(db.path()), before, "query migrates nothing");
    // Opened for writing, it is migrated, and then read.
    cli_sweep(&db, &tiny_grid(60.0));
    assert_eq!(lines(&bin().arg("query").arg("--db").arg(db.path()).output().unwrap()).len(), 4);

    // A schema from a later version is refused by readers and writers alike.
    block_on(async {
        let options = sqlx::sqlite::SqliteConnectOptions::new().filename(db.path());
        let mut conn = sqlx::ConnectOptions::connect(&options).await.unwrap();
        sqlx::query("INSERT INTO _sqlx_migrations (version, description, success, checksum, execution_time) VALUES (99, 'future', 1, x'00', 0)").execute(&mut conn).await.unwrap();
        sqlx::Connection::close(conn).await.unwrap();
    });
    let grid_path = write_grid(&db, &tiny_grid(30.0));
    let runs = [
        bin().arg("query").arg("--db").arg(db.path()).output().unwrap(),
        bin().arg("sweep").arg("--grid").arg(&grid_path).arg("--db").arg(db.path()).output().unwrap(),
    ];
    let _ = std::fs::remove_file(grid_path);
    for out in runs {
        assert_input_error(&out, "old-schema");
        assert!(String::from_utf8_lossy(&out.stderr).contains("newer"), "{}", String::from_utf8_lossy(&out.stderr));
    }
}

#[cfg(unix)]
#[test]
fn cli_a_read_only_archive_is_queried_without_a_write() {
    use std::os::unix::fs::PermissionsExt;
    let db = TempDb::new("archive");
    cli_sweep(&db, &tiny_grid(60.0));
    std::fs::set_permissions(db.path(), std::fs::Permissions::from_mode(0o444)).unwrap();
    let before = snapshot(db.path());
    assert!(!before.3, "a clean close leaves no -wal or -shm file");
    // CI runs as root, whom 0444 does not stop: the bytes, the time and the directory tell.
    let rows = lines(&bin().args(["query", "--limit", "3"]).arg("--db").arg(db.path()).output().unwrap());
    assert_eq!(rows.len(), 3);
    assert_eq!(snapshot(db.path()), before);

    // A WAL-mode file whose writer closed (no -wal file) opens read-only too.
    std::fs::set_permissions(db.path(), std::fs::Permissions::from_mode(0o644)).unwrap();
    block_on(async {
        let options = sqlx::sqlite::SqliteConnectOptions::new()
            .filename(db.path())
            .journal_mode(sqlx::sqlite::SqliteJournalMode::Wal);
        sqlx::Connection::close(sqlx::ConnectOptions::connect(&options).await.unwrap()).await.unwrap();
    });
    std::fs::set_permissions(db.path(), std::fs::Permissions::from_mode(0o444)).unwrap();
    assert_eq!(&std::fs::read(db.path()).unwrap()[18..20], &[2, 2], "in WAL mode");
    let before = snapshot(db.path());
    assert!(!before.3);
    assert_eq!(lines(&bin().arg("query").arg("--db").arg(db.path()).output().unwrap()).len(), 4);
    // SQLite makes the -shm it needs for a WAL file (the directory is writable); the file itself
    // stays as it was.
    let after = snapshot(db.path());
    assert_eq!((after.0, after.1, after.2), (before.0, before.1, before.2));
    std::fs::set_permissions(db.path(), std::fs::Permissions::from_mode(0o644)).unwrap();
}

/// stderr is the one line `query: sweep ID of DB (how)`; a long DB path may be shortened.
fn assert_note(out: &std::process::Output, id: &serde_json::Value, db: &TempDb, how: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    let name = db.path().file_name().unwrap().to_str().unwrap();
    assert!(
        stderr.starts_with(&format!("query: sweep {id} of ")) && stderr.ends_with(&format!("{name} {how}")),
        "{stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}

#[test]
fn cli_query_says_which_sweep_it_read() {
    let db = TempDb::new("which-sweep");
    let first = cli_sweep(&db, &tiny_grid(60.0));
    let second = cli_sweep(&db, &tiny_grid(30.0));
    assert_ne!(first["sweep_id"], second["sweep_id"]);
    let out = bin().arg("query").arg("--db").arg(db.path()).output().unwrap();
    assert!(lines(&out).iter().all(|r| r["sweep_id"] == second["sweep_id"]));
    assert_note(&out, &second["sweep_id"], &db, "(the latest of 2 sweeps; done, 4 designs)\n");
    let out = bin()
        .arg("query")
        .arg("--db")
        .arg(db.path())
        .arg("--sweep")
        .arg(first["sweep_id"].to_string())
        .output()
        .unwrap();
    assert!(lines(&out).iter().all(|r| r["sweep_id"] == first["sweep_id"]));
    assert_note(
        &out,
        &first["sweep_id"],
        &db,
        &format!("(one of 2 sweeps; the latest is {}; done, 4 designs)\n", second["sweep_id"]),
    );
    let out = bin().args(["query", "--quiet"]).arg("--db").arg(db.path()).output().unwrap();
    assert_eq!(lines(&out).len(), 4);
    assert!(out.stderr.is_empty());
    // A database with no sweep yet says so.
    let fresh = TempDb::new("no-sweep");
    block_on(async { Store::open(fresh.path()).await.unwrap().close().await });
    let out = bin().arg("query").arg("--db").arg(fresh.path()).output().unwrap();
    assert_input_error(&out, "no sweep");
}

#[test]
fn cli_query_into_a_closed_pipe_ends_quietly() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let db = TempDb::new("pipe");
    let summary = cli_sweep(&db, &small_grid());
    for quiet in [false, true] {
        let mut cmd = bin();
        cmd.arg("query").arg("--db").arg(db.path());
        if quiet {
            cmd.arg("--quiet");
        }
        let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        // `| head -1`: one line read, then the pipe closed while hundreds of rows remain.
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
        assert_eq!(serde_json::from_str::<serde_json::Value>(&first).unwrap()["index"], 0);
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{:?}", out.status);
        if quiet {
            assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
        } else {
            assert_note(&out, &summary["sweep_id"], &db, "(its only sweep; done, 576 designs)\n");
        }
    }
}

#[test]
fn cli_sweep_reads_its_grid_from_standard_input() {
    use std::io::Write;
    use std::process::Stdio;
    let db = TempDb::new("grid-stdin");
    let mut child = bin()
        .args(["sweep", "--grid", "-", "--db"])
        .arg(db.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(serde_json::to_string(&tiny_grid(60.0)).unwrap().as_bytes()).unwrap();
    let summary = stdout_json(&child.wait_with_output().unwrap());
    assert_eq!(summary["designs"], 4);
}

#[test]
fn a_panic_in_one_designs_model_is_recorded_and_the_sweep_goes_on() {
    use origami_crawl::model::analysis::analyze_sheet;
    use origami_crawl::sweep::{analyze_chunk, analyze_chunk_with};
    let grid = small_grid();
    let options = ModelOptions::default();
    // The injected fault: the model panics on every design with θv = 170°.
    let faulty = |sheet: &origami_crawl::FlatSheet, o: &ModelOptions| {
        if sheet.design().theta_v == 170.0 {
            panic!("injected fault at θv = 170");
        }
        analyze_sheet(sheet, o).unwrap()
    };
    let records = analyze_chunk_with(&grid, 0..grid.len(), &options, &faulty).unwrap();
    let clean = analyze_chunk(&grid, 0..grid.len(), &options).unwrap();
    assert_eq!(records.len() as u64, grid.len(), "every design has a record");
    let mut hit = 0;
    for (r, c) in records.iter().zip(&clean) {
        if r.design.theta_v == 170.0 && r.design.validate().is_ok() {
            hit += 1;
            assert_eq!(r.failure, Some(FailureCode::ModelError));
            assert_eq!(r.error.as_deref(), Some("injected fault at θv = 170"));
            assert!(!r.valid && r.modes.is_empty());
        } else {
            assert_eq!(r, c, "the others as without the fault");
        }
    }
    assert!(hit > 10, "{hit} designs hit the fault");
    // Stored, they count as model errors and the sweep's counts stay whole.
    let db = TempDb::new("fault");
    block_on(async {
        let store = Store::open(db.path()).await.unwrap();
        let plan = Plan::new(grid.clone(), Shard::WHOLE).with_chunk_size(grid.len());
        let info = store.begin_sweep(&plan, &options).await.unwrap();
        store.insert_chunk(info.id, 0, &records).await.unwrap();
        let counts = store.finish_sweep(info.id).await.unwrap().expect("one chunk: done");
        assert_eq!(counts.failures.model_error, hit);
        assert_eq!(counts, Counts::of(&records));
        let stored = store.designs(info.id).await.unwrap();
        assert!(stored.iter().any(|d| d.record.failure == Some(FailureCode::ModelError)
            && d.record.error.as_deref() == Some("injected fault at θv = 170")));
        store.close().await;
    });
}

#[test]
fn stores_opened_at_once_on_a_new_file_all_open() {
    // Two CLI jobs started together on a fresh database race to apply its migrations; the
    // loser's first migration failed ("table sweeps already exists") and so did its job.
    for round in 0..4 {
        let db = TempDb::new(&format!("race-{round}"));
        block_on(async {
            let opens: Vec<_> = (0..6)
                .map(|_| {
                    let path = db.path().to_path_buf();
                    tokio::spawn(async move { Store::open(&path).await })
                })
                .collect();
            for open in opens {
                let store = open.await.unwrap().unwrap_or_else(|e| panic!("round {round}: {e}"));
                assert!(store.sweeps().await.unwrap().is_empty());
            }
        });
    }
}
