//! The design atlas: built chunk by chunk after a sweep and resumed after a stop, entries equal
//! to the library's own, capability queries that filter and order as the in-memory twin does,
//! and the search's starting designs drawn from it.

mod common;
use common::{TempDb, block_on, pool};
use origami_crawl::Design;
use origami_crawl::ModelOptions;
use origami_crawl::inverse::Job;
use origami_crawl::inverse::atlas::{AtlasEntry, AtlasReach, AtlasSpec};
use origami_crawl::jobs::atlas::run_atlas;
use origami_crawl::jobs::sweep::run_sweep;
use origami_crawl::store::{DesignQuery, Order, RobustFilter, Store, StoreError};
use origami_crawl::sweep::{Grid, Plan, Shard};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// 288 designs, about half of them crawlers that turn one way, the other or both.
fn grid() -> Grid {
    Grid {
        b: vec![90.0],
        h: vec![135.0],
        theta1: vec![60.0, 100.0, 140.0],
        theta2: vec![40.0, 80.0, 100.0],
        theta3: vec![40.0, 60.0],
        theta_v: vec![10.0, 90.0, 170.0, 250.0],
        x_v: vec![27.0, 63.0],
        y_v: vec![36.0, 72.0],
    }
}

/// Sweeps `plan` and builds its atlas, stopping the atlas after `stop_after` chunks if given;
/// returns the sweep's id and whether the atlas is complete.
fn sweep_and_atlas(path: &Path, plan: &Plan, stop_after: Option<u64>) -> (i64, bool) {
    block_on(async {
        let store = Store::open(path).await.unwrap();
        let outcome = run_sweep(&store, plan, &ModelOptions::default(), pool(), None, |_, _| {}).await.unwrap();
        let sweep = store.sweep(outcome.summary.sweep_id).await.unwrap().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        // The first call says where the build starts; each later one follows a stored chunk.
        let mut calls = 0;
        let summary = run_atlas(&store, &sweep, &AtlasSpec::default(), pool(), &stop, |_, _| {
            calls += 1;
            if stop_after.is_some_and(|k| calls > k) {
                stop.store(true, Ordering::Relaxed);
            }
        })
        .await
        .unwrap();
        store.close().await;
        (sweep.id, summary.complete)
    })
}

/// Every design of the sweep that has an entry, with it, in grid order.
fn entries(path: &Path, sweep_id: i64) -> Vec<(u64, AtlasEntry)> {
    block_on(async {
        let store = Store::open(path).await.unwrap();
        let q = DesignQuery {
            sweep_id: Some(sweep_id),
            robust: RobustFilter { straight_step_min_mm: Some(0.0), ..RobustFilter::default() },
            limit: 10_000,
            ..DesignQuery::default()
        };
        let straight = store.query(&q).await.unwrap().rows;
        let q = DesignQuery {
            sweep_id: Some(sweep_id),
            order: Order::RobustRadius,
            limit: 10_000,
            ..DesignQuery::default()
        };
        let turning = store.query(&q).await.unwrap().rows;
        store.close().await;
        let mut all: Vec<(u64, AtlasEntry)> =
            straight.into_iter().chain(turning).map(|r| (r.record.index, r.atlas.expect("an atlas row"))).collect();
        all.sort_by_key(|(i, _)| *i);
        all.dedup_by_key(|(i, _)| *i);
        all
    })
}

#[test]
fn an_atlas_resumed_after_a_stop_equals_one_built_at_once_and_each_entry_is_the_librarys() {
    let plan = Plan::new(grid(), Shard::WHOLE).with_chunk_size(50);
    assert!(plan.n_chunks() >= 5);
    let whole = TempDb::new("atlas-whole");
    let (id, complete) = sweep_and_atlas(whole.path(), &plan, None);
    assert!(complete);
    let db = TempDb::new("atlas-stopped");
    let (stopped_id, complete) = sweep_and_atlas(db.path(), &plan, Some(2));
    assert!(!complete, "stopped after two chunks");
    let (_, complete) = sweep_and_atlas(db.path(), &plan, None);
    assert!(complete);
    let (a, b) = (entries(whole.path(), id), entries(db.path(), stopped_id));
    assert!(a.len() > 40, "{} entries", a.len());
    let rounded = |e: &[(u64, AtlasEntry)]| {
        e.iter()
            .map(|(i, e)| (*i, e.left_radius_mm, e.right_radius_mm, e.straight_step_mm, e.windows.len()))
            .collect::<Vec<_>>()
    };
    assert_eq!(rounded(&a), rounded(&b));
    // An entry as stored is the entry computed for that design, the windows to their rounding.
    let g = grid();
    for (index, stored) in a.iter().step_by(7) {
        let fresh =
            AtlasEntry::of(&g.design(*index).unwrap(), &ModelOptions::default(), &AtlasSpec::default()).unwrap();
        assert_eq!(
            (stored.left_radius_mm, stored.right_radius_mm, stored.straight_step_mm),
            (fresh.left_radius_mm, fresh.right_radius_mm, fresh.straight_step_mm)
        );
        assert_eq!(stored.windows.len(), fresh.windows.len());
        for (s, f) in stored.windows.iter().zip(&fresh.windows) {
            assert!(
                (s.step_min_mm - f.step_min_mm).abs() <= 5e-3 && (s.turn_deg - f.turn_deg).abs() <= 5e-4,
                "{s:?} {f:?}"
            );
        }
    }
}

#[test]
fn capability_queries_filter_and_order_as_the_entries_say() {
    let plan = Plan::new(grid(), Shard::WHOLE);
    let db = TempDb::new("atlas-query");
    let (id, _) = sweep_and_atlas(db.path(), &plan, None);
    let all = entries(db.path(), id);
    let filters = [
        RobustFilter { left_radius_max_mm: Some(80.0), straight_step_min_mm: Some(0.0), ..RobustFilter::default() },
        RobustFilter { right_radius_max_mm: Some(150.0), ..RobustFilter::default() },
        RobustFilter {
            straight_step_min_mm: Some(10.0),
            left_radius_max_mm: Some(1e9),
            right_radius_max_mm: Some(1e9),
        },
    ];
    block_on(async {
        let store = Store::open(db.path()).await.unwrap();
        for robust in filters {
            let mut want: Vec<&(u64, AtlasEntry)> =
                all.iter().filter(|(_, e)| robust.matches(e) && e.robust_radius_mm().is_some()).collect();
            want.sort_by(|a, b| {
                a.1.robust_radius_mm().unwrap().total_cmp(&b.1.robust_radius_mm().unwrap()).then(a.0.cmp(&b.0))
            });
            let want: Vec<u64> = want.iter().map(|(i, _)| *i).collect();
            assert!(!want.is_empty(), "{robust:?} keeps something");
            // Pages of 3, through the cursor, in the order of the tightest robust turn.
            let mut q = DesignQuery {
                sweep_id: Some(id),
                robust,
                order: Order::RobustRadius,
                limit: 3,
                ..DesignQuery::default()
            };
            let mut got = Vec::new();
            loop {
                let page = store.query(&q).await.unwrap();
                got.extend(page.rows.iter().map(|r| r.record.index));
                match page.next_cursor {
                    Some(c) => q.cursor = Some(c),
                    None => break,
                }
            }
            assert_eq!(got, want, "{robust:?}");
        }
        // A negative radius is refused, naming the filter.
        let q = DesignQuery {
            sweep_id: Some(id),
            robust: RobustFilter { left_radius_max_mm: Some(-1.0), ..RobustFilter::default() },
            ..DesignQuery::default()
        };
        assert!(matches!(store.query(&q).await, Err(StoreError::BadQuery { .. })));
        store.close().await;
    });
    // A sweep with no atlas says how to build one.
    let bare = TempDb::new("atlas-none");
    block_on(async {
        let store = Store::open(bare.path()).await.unwrap();
        let outcome = run_sweep(&store, &plan, &ModelOptions::default(), pool(), None, |_, _| {}).await.unwrap();
        let q = DesignQuery {
            sweep_id: Some(outcome.summary.sweep_id),
            order: Order::RobustRadius,
            ..DesignQuery::default()
        };
        match store.query(&q).await {
            Err(StoreError::NotFound(m)) => assert!(m.contains("sweep --atlas"), "{m}"),
            other => panic!("{other:?}"),
        }
        store.close().await;
    });
}

#[test]
fn a_search_starts_from_atlas_designs_inside_its_bounds_the_same_for_a_seed() {
    let plan = Plan::new(grid(), Shard::WHOLE);
    let db = TempDb::new("atlas-seeds");
    let (sweep_id, _) = sweep_and_atlas(db.path(), &plan, None);
    let atlas = entries(db.path(), sweep_id);
    // A left turn of about 150 mm.
    let arc: Vec<[f64; 2]> =
        (0..=30).map(|k| (k as f64 / 30.0) * 1.2).map(|t: f64| [150.0 * t.sin(), 150.0 * (1.0 - t.cos())]).collect();
    let mut job = Job::new(arc, 8.0);
    job.bounds.theta1 = Some([60.0, 100.0]);
    block_on(async {
        let store = Store::open(db.path()).await.unwrap();
        let seeds = origami_crawl::jobs::inverse::seeds(&store, &job).await.unwrap();
        assert!(!seeds.is_empty() && seeds.len() <= 64);
        assert!(seeds.iter().all(|d| job.bounds.position(d).is_some()), "inside the bounds");
        assert_eq!(
            origami_crawl::jobs::inverse::seeds(&store, &job).await.unwrap(),
            seeds,
            "the same for the same seed"
        );
        // The first turn left, as the target asks.
        let first = AtlasEntry::of(&seeds[0], &job.options, &AtlasSpec::default()).unwrap();
        assert!(first.left_radius_mm.is_some(), "{first:?}");
        // The sheet a miss's suggestions would name: to the left, one that turns steadily enough
        // for the rest of the arc and as tightly as the bend asks, inside the bounds where the
        // atlas has one; none to the right, where the target does not turn.
        let reach = origami_crawl::jobs::inverse::reach(&store, &job).await.unwrap().expect("an atlas for the job");
        let [bend, no_bend] = origami_crawl::inverse::capability::bends(&job.target.points, job.tolerance_mm);
        assert!(no_bend.is_none() && AtlasReach::needed(&job)[1].is_none());
        let bend = bend.expect("the arc asks for a left turn");
        let (left, r) = reach.sheets[0].expect("the atlas turns left tightly enough");
        assert!(r <= bend.needed_radius_mm && job.bounds.position(&left).is_some(), "{r} mm: {left:?}");
        let of = |d: &Design| atlas.iter().find(|(i, _)| plan.grid.design(*i) == Some(*d)).map(|(_, e)| e.clone());
        assert_eq!(of(&left).and_then(|e| e.tightest(1.0, bend.allowed_spread(job.tolerance_mm))), Some(r));
        assert_eq!(reach.sheets[1], None);
        // A nominal job has no box: no atlas is made for it, and it starts from the sweep.
        job.uncertainty = None;
        let nominal = origami_crawl::jobs::inverse::seeds(&store, &job).await.unwrap();
        assert!(nominal.iter().all(|d| job.bounds.position(d).is_some()));
        store.close().await;
    });
}

#[test]
fn shards_merged_carry_their_atlases_and_equal_the_unsharded_atlas() {
    let whole_plan = Plan::new(grid(), Shard::WHOLE).with_chunk_size(50);
    let whole = TempDb::new("atlas-unsharded");
    let (whole_id, _) = sweep_and_atlas(whole.path(), &whole_plan, None);
    let shards: Vec<TempDb> = (1..=2).map(|i| TempDb::new(&format!("atlas-shard-{i}"))).collect();
    for (i, db) in shards.iter().enumerate() {
        let (_, complete) = sweep_and_atlas(
            db.path(),
            &Plan::new(grid(), Shard::new(i as u32 + 1, 2).unwrap()).with_chunk_size(50),
            None,
        );
        assert!(complete, "a shard's atlas is done when its own chunks are");
    }
    let merged = TempDb::new("atlas-merged");
    let id = block_on(async {
        let store = Store::open(merged.path()).await.unwrap();
        let mut id = 0;
        for db in &shards {
            id = store.merge_from(db.path()).await.unwrap()[0].sweep_id;
        }
        let atlases = store.atlases(id).await.unwrap();
        assert_eq!(atlases.len(), 1);
        assert_eq!(atlases[0].status, "done");
        store.close().await;
        id
    });
    let key = |e: Vec<(u64, AtlasEntry)>| {
        e.into_iter().map(|(i, e)| (i, e.left_radius_mm, e.right_radius_mm, e.straight_step_mm)).collect::<Vec<_>>()
    };
    assert_eq!(key(entries(merged.path(), id)), key(entries(whole.path(), whole_id)));
}
