//! `sweep`, `merge` and `query`: adapters over [`crate::sweep`] and [`crate::store`]. The store
//! is async (sqlx); each command runs it on its own single-threaded tokio runtime, and the
//! sweep computes on a separate rayon pool.

use super::{CliError, flag_error, load, load_options, one_standard_input, shown};
use crate::error::{FieldError, quote};
use crate::jobs;
use crate::model::analysis::{Class, ModeKind};
use crate::store::{DesignQuery, Order, QueryParam, Store, StoreError};
use crate::sweep::{Grid, Plan, Shard};
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Most compute threads a sweep may ask for.
pub const MAX_THREADS: usize = 256;

/// The database when neither `--db` nor this variable is given is `origami-crawl.db`.
pub const DB_ENV: &str = "ORIGAMI_CRAWL_DB";

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// `paper` (the paper's grid) or a grid JSON file listing each design field's values.
    #[arg(long, default_value = "paper")]
    pub grid: String,
    /// SQLite database, created if missing (default: $ORIGAMI_CRAWL_DB, else ./origami-crawl.db).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// I/N: run the I-th (1-based) of N deterministic slices.
    #[arg(long)]
    pub shard: Option<String>,
    /// Compute threads, 1 to 256 (default: all cores).
    #[arg(long, allow_hyphen_values = true)]
    pub threads: Option<String>,
    /// Model options JSON file (default: the model's documented defaults).
    #[arg(long)]
    pub options: Option<PathBuf>,
    /// Largest grid to sweep, designs (default: the paper's 2,211,840); raise it to sweep more.
    #[arg(long, allow_hyphen_values = true)]
    pub max_designs: Option<String>,
    /// Also build the sweep's design atlas: what each design does robustly in a default job's
    /// uncertainty box, which `query` filters on and searches start from. Resumes as the sweep does.
    #[arg(long)]
    pub atlas: bool,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Sweep databases to join (read, never written).
    #[arg(required = true, value_name = "DB")]
    pub inputs: Vec<PathBuf>,
    /// The database to join them into, created if missing.
    #[arg(long)]
    pub into: PathBuf,
}

#[derive(Args, Debug)]
pub struct QueryArgs {
    /// Sweep database, opened read-only (default: $ORIGAMI_CRAWL_DB, else ./origami-crawl.db).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Sweep id (default: the latest sweep).
    #[arg(long, allow_hyphen_values = true)]
    pub sweep: Option<String>,
    /// Keep designs of this class: straight_only, turn_only, straight_and_turn, left_and_right,
    /// two_straight_directions or three_modes.
    #[arg(long)]
    pub class: Option<String>,
    /// Keep designs whose deflation path is at least this long, mm.
    #[arg(long = "min-L", allow_hyphen_values = true)]
    pub min_l: Option<String>,
    /// Keep designs whose deflation path is at most this long, mm.
    #[arg(long = "max-L", allow_hyphen_values = true)]
    pub max_l: Option<String>,
    /// Keep designs with at most this many contact-set changes (N_change).
    #[arg(long, allow_hyphen_values = true)]
    pub max_n_change: Option<String>,
    /// Keep designs with exactly this many contact-set changes (N_change).
    #[arg(long, allow_hyphen_values = true)]
    pub n_change: Option<String>,
    /// Keep designs with a mode of this kind: straight, left or right; repeat to require several.
    #[arg(long)]
    pub mode: Vec<String>,
    /// Keep designs that turn left at a radius of at most this, mm, in every scenario of a
    /// default job's uncertainty box (needs the sweep's atlas: `sweep --atlas`).
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    pub turns_left_within: Option<String>,
    /// Keep designs that turn right at a radius of at most this, mm, robustly (the atlas).
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    pub turns_right_within: Option<String>,
    /// Keep designs that go straight with a step of at least this, mm per cycle, robustly (the atlas).
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    pub straight_step_at_least: Option<String>,
    /// Order by L_min, L_T, L, alpha, kappa_T (|κ_T|), robust_radius (the atlas's tightest robust
    /// turn) or index (grid order, the default); designs without the metric are left out.
    #[arg(long)]
    pub order: Option<String>,
    /// Largest first (default: smallest first).
    #[arg(long)]
    pub desc: bool,
    /// At most this many designs (default: all).
    #[arg(long, allow_hyphen_values = true)]
    pub limit: Option<String>,
    /// Do not say on stderr which sweep was read.
    #[arg(long, short)]
    pub quiet: bool,
}

fn parse_number<T: std::str::FromStr>(flag: &str, text: &str, what: &str) -> Result<T, CliError> {
    text.trim().parse().map_err(|_| flag_error(flag, format!("must be {what} (got {})", quote(text))))
}

/// `--db` > $ORIGAMI_CRAWL_DB > origami-crawl.db.
pub fn db_path(flag: Option<&Path>) -> PathBuf {
    flag.map(Path::to_path_buf)
        .or_else(|| std::env::var_os(DB_ENV).filter(|v| !v.is_empty()).map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("origami-crawl.db"))
}

/// No file where the query looks: named by where the path came from, so that a user who gave
/// no --db learns which default was used.
fn missing_database(flag_given: bool, path: &Path) -> CliError {
    let from_env = std::env::var_os(DB_ENV).is_some_and(|v| !v.is_empty());
    match (flag_given, from_env) {
        (true, _) => flag_error("--db", format!("no database at {}", shown(path))),
        (false, true) => flag_error(&format!("${DB_ENV}"), format!("no database at {}", shown(path))),
        (false, false) => CliError::input(
            shown(path),
            FieldError::new("", format!("no database here (the default without --db or ${DB_ENV})")),
        ),
    }
}

pub(super) fn runtime() -> Result<tokio::runtime::Runtime, CliError> {
    tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| CliError::Failed(e.to_string()))
}

/// The flag of `query` a store's query parameter comes from.
fn query_flag(param: QueryParam) -> &'static str {
    match param {
        QueryParam::Limit => "--limit",
        QueryParam::Cursor => "--cursor",
        QueryParam::MinL => "--min-L",
        QueryParam::MaxL => "--max-L",
        QueryParam::LeftRadius => "--turns-left-within",
        QueryParam::RightRadius => "--turns-right-within",
        QueryParam::StraightStep => "--straight-step-at-least",
    }
}

/// A store error as the CLI reports it: `db` names the database the error is about.
pub(super) fn store_error(db: &Path, e: StoreError) -> CliError {
    let db = shown(db);
    match e {
        StoreError::BadQuery { param, rule } => flag_error(query_flag(param), rule),
        StoreError::BadInput(rule)
        | StoreError::NotAStore(rule)
        | StoreError::NotFound(rule)
        | StoreError::CannotOpen(rule) => CliError::input(db, FieldError::new("", rule)),
        StoreError::Compute(rule) => CliError::Failed(format!("sweep: {rule}")),
        e => CliError::Failed(format!("{db}: {e}")),
    }
}

fn write_json(out: &mut dyn Write, value: &impl serde::Serialize) -> Result<(), CliError> {
    serde_json::to_writer(&mut *out, value)?;
    writeln!(out)?;
    Ok(())
}

fn load_grid(arg: &str) -> Result<Grid, CliError> {
    if arg.is_empty() {
        return Err(flag_error("--grid", "needs a value: paper or a grid JSON file"));
    }
    if arg == "paper" {
        return Ok(Grid::paper());
    }
    load(Path::new(arg), Grid::validate)
}

pub fn run_sweep(args: SweepArgs, out: &mut dyn Write) -> Result<(), CliError> {
    one_standard_input(&[("--grid", Some(Path::new(&args.grid))), ("--options", args.options.as_deref())])?;
    let grid = load_grid(&args.grid)?;
    let max = match &args.max_designs {
        None => Grid::paper().len(),
        Some(m) => parse_number::<u64>("--max-designs", m, "a whole number of designs")?,
    };
    grid.within(max).map_err(|e| flag_error("--grid", format!("{}; --max-designs lifts the cap", e.rule)))?;
    let shard = match &args.shard {
        None => Shard::WHOLE,
        Some(s) => s.parse::<Shard>().map_err(|rule| flag_error("--shard", rule))?,
    };
    let threads = match &args.threads {
        None => 0, // rayon's default: every core
        Some(t) => match parse_number::<usize>("--threads", t, &format!("a whole number in 1..={MAX_THREADS}"))? {
            n @ 1..=MAX_THREADS => n,
            n => return Err(flag_error("--threads", format!("must be a whole number in 1..={MAX_THREADS} (got {n})"))),
        },
    };
    let options = load_options(args.options.as_deref())?;
    let plan = Plan::new(grid, shard);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("sweep-{i}"))
        .build()
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let path = db_path(args.db.as_deref());

    let bar = super::progress_bar(plan.designs(), "designs");
    let mut resumed_at = None;
    let progress = |stored: u64, _total: u64| {
        bar.set_position(stored);
        // A resumed sweep starts part way: the rate (and ETA) should count only this run's work.
        if resumed_at.replace(stored).is_none() {
            bar.reset_eta();
        }
    };
    let pool = Arc::new(pool);
    let outcome = runtime()?.block_on(async {
        let store = Store::open(&path).await.map_err(|e| store_error(&path, e))?;
        let outcome = jobs::sweep::run_sweep(&store, &plan, &options, pool.clone(), None, progress).await;
        let outcome = match outcome {
            Ok(o) if args.atlas => build_atlas(&store, o.summary.sweep_id, pool).await.map(|a| (o, Some(a))),
            o => o.map(|o| (o, None)),
        };
        store.close().await;
        outcome.map_err(|e| store_error(&path, e))
    });
    bar.finish_and_clear();
    let (outcome, atlas) = outcome?;
    let mut doc = serde_json::to_value(&outcome.summary)?;
    if let Some(atlas) = atlas {
        doc["atlas"] = serde_json::to_value(atlas)?;
    }
    write_json(out, &doc)
}

/// Builds the default atlas of a stored sweep, with its own progress bar.
async fn build_atlas(
    store: &Store,
    sweep_id: i64,
    pool: Arc<rayon::ThreadPool>,
) -> Result<jobs::atlas::AtlasSummary, StoreError> {
    let sweep = store.sweep(sweep_id).await?.ok_or_else(|| StoreError::NotFound(format!("sweep {sweep_id}")))?;
    let bar = super::progress_bar(sweep.designs, "designs in the atlas");
    let never = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let spec = crate::inverse::atlas::AtlasSpec::default();
    let summary = jobs::atlas::run_atlas(store, &sweep, &spec, pool, &never, |done, _| bar.set_position(done)).await;
    bar.finish_and_clear();
    summary
}

pub fn run_merge(args: MergeArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let into_canon = std::fs::canonicalize(&args.into).ok();
    for input in &args.inputs {
        if !input.is_file() {
            return Err(CliError::input(shown(input), FieldError::new("", "no such database")));
        }
        if into_canon.is_some() && std::fs::canonicalize(input).ok() == into_canon {
            return Err(CliError::input(shown(input), FieldError::new("", "is the --into database itself")));
        }
    }
    let merged = runtime()?.block_on(async {
        // Every input is checked before --into is created or changed.
        for input in &args.inputs {
            Store::open_read_only(input).await.map_err(|e| store_error(input, e))?.close().await;
        }
        let store = Store::open(&args.into).await.map_err(|e| store_error(&args.into, e))?;
        let merged = merge_all(&store, &args).await;
        store.close().await;
        merged
    })?;
    write_json(out, &serde_json::json!({ "into": args.into.display().to_string(), "sweeps": merged }))
}

/// Merges every input into `store`; one entry per whole-grid sweep of the result, with its counts.
async fn merge_all(store: &Store, args: &MergeArgs) -> Result<Vec<serde_json::Value>, CliError> {
    let mut all = Vec::new();
    for input in &args.inputs {
        all.extend(store.merge_from(input).await.map_err(|e| store_error(input, e))?);
    }
    let mut ids: Vec<i64> = all.iter().map(|m| m.sweep_id).collect();
    ids.sort_unstable();
    ids.dedup();
    let mut sweeps = Vec::new();
    for id in ids {
        let info = store.sweep(id).await.map_err(|e| store_error(&args.into, e))?;
        let counts = store.counts(id).await.map_err(|e| store_error(&args.into, e))?;
        let added: u64 = all.iter().filter(|m| m.sweep_id == id).map(|m| m.added).sum();
        sweeps.push(serde_json::json!({
            "sweep_id": id,
            "status": info.map(|i| i.status),
            "added": added,
            "counts": counts,
        }));
    }
    Ok(sweeps)
}

/// The query flags as a [`DesignQuery`] (limit and cursor left to the caller).
fn design_query(args: &QueryArgs) -> Result<(DesignQuery, Option<u64>), CliError> {
    let mut q = DesignQuery::default();
    if let Some(s) = &args.sweep {
        q.sweep_id = Some(parse_number::<i64>("--sweep", s, "a sweep id")?);
    }
    if let Some(c) = &args.class {
        let names: Vec<&str> = Class::ALL.iter().map(|c| c.name()).collect();
        q.class =
            Some(Class::from_name(c).ok_or_else(|| {
                flag_error("--class", format!("must be one of {} (got {})", names.join(", "), quote(c)))
            })?);
    }
    let length = |flag: &str, m: &Option<String>| -> Result<Option<f64>, CliError> {
        let Some(m) = m else { return Ok(None) };
        let v: f64 = parse_number(flag, m, "a number of mm")?;
        if !v.is_finite() {
            return Err(flag_error(flag, format!("must be a finite number of mm (got {})", quote(m))));
        }
        Ok(Some(v))
    };
    q.min_l_mm = length("--min-L", &args.min_l)?;
    q.max_l_mm = length("--max-L", &args.max_l)?;
    q.robust.left_radius_max_mm = length("--turns-left-within", &args.turns_left_within)?;
    q.robust.right_radius_max_mm = length("--turns-right-within", &args.turns_right_within)?;
    q.robust.straight_step_min_mm = length("--straight-step-at-least", &args.straight_step_at_least)?;
    let count = |flag: &str, k: &Option<String>| {
        k.as_ref().map(|k| parse_number::<u32>(flag, k, "a whole number ≥ 0")).transpose()
    };
    q.max_n_change = count("--max-n-change", &args.max_n_change)?;
    q.n_change = count("--n-change", &args.n_change)?;
    for m in &args.mode {
        let kind: ModeKind = ModeKind::from_name(m)
            .ok_or_else(|| flag_error("--mode", format!("must be straight, left or right (got {})", quote(m))))?;
        if !q.modes.contains(&kind) {
            q.modes.push(kind);
        }
    }
    if let Some(o) = &args.order {
        q.order = Order::from_name(o).ok_or_else(|| {
            flag_error(
                "--order",
                format!("must be L_min, L_T, L, alpha, kappa_T, robust_radius or index (got {})", quote(o)),
            )
        })?;
    }
    q.descending = args.desc;
    let limit = match &args.limit {
        None => None,
        Some(l) => Some(parse_number::<u64>("--limit", l, "a whole number ≥ 0")?),
    };
    Ok((q, limit))
}

pub fn run_query(args: QueryArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let (mut q, limit) = design_query(&args)?;
    let path = db_path(args.db.as_deref());
    if !path.is_file() {
        return Err(missing_database(args.db.is_some(), &path));
    }
    runtime()?.block_on(async {
        let store = Store::open_read_only(&path).await.map_err(|e| store_error(&path, e))?;
        let result = async {
            let note = choose_sweep(&store, &path, &mut q).await?;
            if !args.quiet {
                // Which sweep was read, where the JSON lines on stdout cannot say it; stderr
                // may be closed too, and that stops nothing.
                let _ = writeln!(std::io::stderr(), "{note}");
            }
            write_rows(&store, &path, q, limit, out).await
        }
        .await;
        store.close().await;
        result
    })
}

/// Fixes the query's sweep (the latest unless --sweep), so that every page reads the same one
/// even if a sweep starts meanwhile; returns the line that tells the user which it is.
async fn choose_sweep(store: &Store, path: &Path, q: &mut DesignQuery) -> Result<String, CliError> {
    let sweeps = store.sweeps().await.map_err(|e| store_error(path, e))?;
    let latest = sweeps
        .iter()
        .map(|s| s.id)
        .max()
        .ok_or_else(|| CliError::input(shown(path), FieldError::new("", "holds no sweep yet (run sweep first)")))?;
    let id = q.sweep_id.unwrap_or(latest);
    let Some(info) = sweeps.iter().find(|s| s.id == id) else {
        return Err(flag_error("--sweep", format!("no sweep {id} in {}; the latest is {latest}", shown(path))));
    };
    q.sweep_id = Some(id);
    let which = match sweeps.len() {
        1 => "its only sweep".to_string(),
        n if id == latest => format!("the latest of {n} sweeps"),
        n => format!("one of {n} sweeps; the latest is {latest}"),
    };
    let state = match &info.counts {
        Some(c) if info.status == "done" => format!("done, {} designs", c.designs),
        _ => "not finished: rerun its sweep command to complete it".to_string(),
    };
    Ok(format!("query: sweep {id} of {} ({which}; {state})", shown(path)))
}

/// Pages through with the library's cursor, so memory stays bounded for any result size.
async fn write_rows(
    store: &Store,
    path: &Path,
    mut q: DesignQuery,
    limit: Option<u64>,
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let mut left = limit.unwrap_or(u64::MAX);
    while left > 0 {
        q.limit = left.min(1000) as u32;
        let page = store.query(&q).await.map_err(|e| store_error(path, e))?;
        for row in &page.rows {
            write_json(out, row)?;
        }
        left -= page.rows.len() as u64;
        match page.next_cursor {
            Some(c) => q.cursor = Some(c),
            None => break,
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn store_errors_are_one_line_with_the_place_once() {
        let db = Path::new("/data/sweeps.db");
        let e = store_error(
            db,
            StoreError::Compute("designs 0..16384: internal error: boom (a bug; please report it)".into()),
        );
        assert_eq!(
            (e.exit_code(), e.to_string().as_str()),
            (3, "sweep: designs 0..16384: internal error: boom (a bug; please report it)")
        );
        let e = store_error(db, StoreError::CannotOpen("cannot open or create the file".into()));
        assert_eq!((e.exit_code(), e.to_string().as_str()), (2, "/data/sweeps.db: cannot open or create the file"));
        let e = store_error(db, StoreError::BadInput("not an SQLite database".into()));
        assert_eq!(e.to_string(), "/data/sweeps.db: not an SQLite database");
        let e =
            store_error(db, StoreError::BadQuery { param: QueryParam::MinL, rule: "must be a finite number".into() });
        assert_eq!((e.exit_code(), e.to_string().as_str()), (2, "--min-L: must be a finite number"));
        let long = PathBuf::from(format!("/{}/x.db", "d".repeat(500)));
        let e = store_error(&long, StoreError::NotAStore("not an SQLite database".into()));
        assert!(e.to_string().len() < 120 && e.to_string().ends_with("d/x.db: not an SQLite database"), "{e}");
    }
}
