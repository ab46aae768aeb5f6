//! Reading designs back: one by id, a sweep's all, and the design queries shared by the CLI
//! and the HTTP API, filtered, ordered by a metric or by grid index, a page at a time by a
//! keyset cursor.

use super::atlas::parse_windows;
use super::{DESIGN_COLUMNS, QueryParam, Store, StoreError, bad_query, check_limit, not_a_cursor};
use crate::api_names::api_names;
use crate::inverse::atlas::{AtlasEntry, AtlasSpec};
use crate::model::analysis::{Class, ModeKind};
use crate::model::contact::StandError;
use crate::model::design::Design;
use crate::sweep::{DesignRecord, FailureCode};
use serde::Serialize;
use sqlx::{QueryBuilder, Sqlite};

/// A stored design: its row id, its sweep, and the record.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct StoredDesign {
    pub id: i64,
    pub sweep_id: i64,
    #[serde(flatten)]
    pub record: DesignRecord,
    /// In listings: the row id of this design's mirror image in the same sweep (its crease
    /// pattern reflected about the sheet's vertical mid-line: the same motion mirrored, a left
    /// turn for a right one, the same L and |κ_T|), when the sweep holds it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mirror_id: Option<i64>,
    /// What the design does robustly, from the sweep's atlas: in listings that filter or order
    /// on it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub atlas: Option<AtlasEntry>,
}

/// What a query is ordered by. Ties (and the default order) go by grid index.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Order {
    /// Grid order.
    #[default]
    Index,
    L,
    LMin,
    LT,
    Alpha,
    /// |κ_T|: the straightest crawlers first (ascending).
    KappaT,
    /// The atlas's tightest robust turn either way, mm: the tightest turners first.
    RobustRadius,
}

api_names!(Order(self) { Index => "index", L => "L", LMin => "L_min", LT => "L_T", Alpha => "alpha", KappaT => "kappa_T", RobustRadius => "robust_radius" });

impl Order {
    /// The metric column; None for grid order.
    fn column(self) -> Option<&'static str> {
        match self {
            Order::Index => None,
            Order::L => Some("l_mm"),
            Order::LMin => Some("l_min_mm"),
            Order::LT => Some("l_t_mm"),
            Order::Alpha => Some("alpha_deg"),
            Order::KappaT => Some("abs(kappa_t_deg)"),
            Order::RobustRadius => Some("robust_radius_mm"),
        }
    }

    /// The metric of a stored design this order sorts by.
    pub fn value_of(self, d: &StoredDesign) -> Option<f64> {
        match self {
            Order::RobustRadius => d.atlas.as_ref().and_then(AtlasEntry::robust_radius_mm),
            _ => self.value(&d.record),
        }
    }

    /// The metric of a record this order sorts by (None for the atlas's).
    pub fn value(self, r: &DesignRecord) -> Option<f64> {
        match self {
            Order::Index | Order::RobustRadius => None,
            Order::L => r.l_mm,
            Order::LMin => r.l_min_mm,
            Order::LT => r.l_t_mm,
            Order::Alpha => r.alpha_deg,
            Order::KappaT => r.kappa_t_deg.map(f64::abs),
        }
    }
}

/// Designs of one sweep that pass every given filter. Ordering by a metric keeps only the
/// designs that have it (the valid ones).
#[derive(Clone, Debug, PartialEq)]
pub struct DesignQuery {
    /// None: the latest sweep.
    pub sweep_id: Option<i64>,
    pub class: Option<Class>,
    /// Only designs with a class (valid, crawling, classified).
    pub classified: bool,
    /// L ≥ this, mm.
    pub min_l_mm: Option<f64>,
    /// L ≤ this, mm.
    pub max_l_mm: Option<f64>,
    pub max_n_change: Option<u32>,
    /// N_change exactly this.
    pub n_change: Option<u32>,
    /// The design has every one of these mode kinds.
    pub modes: Vec<ModeKind>,
    /// The atlas's filters: what the design does in every scenario of a default job's box.
    pub robust: RobustFilter,
    /// One design of each mirror pair (the one first in grid order); not in [`Self::matches`].
    pub distinct: bool,
    pub order: Order,
    pub descending: bool,
    /// 1 ..= [`MAX_PAGE`](super::MAX_PAGE).
    pub limit: u32,
    /// From the previous page's `next_cursor`.
    pub cursor: Option<String>,
}

impl Default for DesignQuery {
    fn default() -> Self {
        DesignQuery {
            sweep_id: None,
            class: None,
            classified: false,
            min_l_mm: None,
            max_l_mm: None,
            max_n_change: None,
            n_change: None,
            modes: Vec::new(),
            robust: RobustFilter::default(),
            distinct: false,
            order: Order::Index,
            descending: false,
            limit: 100,
            cursor: None,
        }
    }
}

impl DesignQuery {
    /// Does a record pass the filters (the in-memory twin of the SQL, for checks)?
    pub fn matches(&self, r: &DesignRecord) -> bool {
        self.class.is_none_or(|c| r.class == Some(c))
            && (!self.classified || r.class.is_some())
            && self.min_l_mm.is_none_or(|m| r.l_mm.is_some_and(|l| l >= m))
            && self.max_l_mm.is_none_or(|m| r.l_mm.is_some_and(|l| l <= m))
            && self.max_n_change.is_none_or(|k| r.n_change.is_some_and(|n| n <= k))
            && self.n_change.is_none_or(|k| r.n_change == Some(k))
            && self.modes.iter().all(|k| r.has_mode(*k))
            && (self.order == Order::Index || self.order.value(r).is_some())
    }
}

/// What a design must do robustly, by the sweep's atlas ([`crate::inverse::atlas`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RobustFilter {
    /// Turns left at a radius of at most this, mm.
    pub left_radius_max_mm: Option<f64>,
    pub right_radius_max_mm: Option<f64>,
    /// Goes straight with a step of at least this, mm per cycle.
    pub straight_step_min_mm: Option<f64>,
}

impl RobustFilter {
    pub fn is_empty(&self) -> bool {
        *self == RobustFilter::default()
    }

    /// Does an atlas entry pass (the in-memory twin of the SQL)?
    pub fn matches(&self, e: &AtlasEntry) -> bool {
        let within = |limit: Option<f64>, v: Option<f64>| limit.is_none_or(|m| v.is_some_and(|v| v <= m));
        within(self.left_radius_max_mm, e.left_radius_mm)
            && within(self.right_radius_max_mm, e.right_radius_mm)
            && self.straight_step_min_mm.is_none_or(|m| e.straight_step_mm.is_some_and(|s| s >= m))
    }
}

/// One page of a query; pass `next_cursor` back for the next one (None: no more rows).
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Page {
    pub sweep_id: i64,
    pub rows: Vec<StoredDesign>,
    pub next_cursor: Option<String>,
}

/// Where a page ended: the last row's (order value, grid index), tied to the query's sweep,
/// order and direction so that it cannot silently continue a different listing.
#[derive(Clone, Debug, PartialEq)]
struct Cursor {
    sweep_id: i64,
    order: Order,
    descending: bool,
    value: Option<f64>,
    index: u64,
}

impl Cursor {
    fn encode(&self) -> String {
        let value = self.value.map_or("-".to_string(), |v| format!("{:016x}", v.to_bits()));
        let dir = if self.descending { "desc" } else { "asc" };
        format!("{}.{}.{}.{}.{}", self.sweep_id, self.order.name(), dir, value, self.index)
    }

    fn decode(s: &str) -> Option<Cursor> {
        let mut parts = s.split('.');
        let sweep_id = parts.next()?.parse().ok()?;
        let order = Order::from_name(parts.next()?)?;
        let descending = match parts.next()? {
            "asc" => false,
            "desc" => true,
            _ => return None,
        };
        let value = match parts.next()? {
            "-" => None,
            hex => Some(f64::from_bits(u64::from_str_radix(hex, 16).ok()?)).filter(|v| v.is_finite()),
        };
        let index = parts.next()?.parse().ok()?;
        if parts.next().is_some() || (order == Order::Index) != value.is_none() {
            return None;
        }
        Some(Cursor { sweep_id, order, descending, value, index })
    }
}

/// Row `m` is the mirror image of row `designs`: the crease pattern reflected about the sheet's
/// vertical mid-line (x → b − x). Reflection reverses the creases' order, so that C stays the
/// valley: θ1' = θ4, θ2' = θ3, θ3' = θ2, θv' = 180° − θv (mod 360°), x_v' = b − x_v, y_v' = y_v.
/// The exact terms let SQLite seek `designs_mirror`; the computed ones allow rounding.
const MIRROR: &str = "m.sweep_id = designs.sweep_id AND m.theta2 = designs.theta3 AND m.theta3 = designs.theta2 AND m.y_v = designs.y_v \
     AND m.b = designs.b AND m.h = designs.h AND abs(m.theta1 - (360.0 - designs.theta1 - designs.theta2 - designs.theta3)) < 1e-6 \
     AND abs(m.x_v - (designs.b - designs.x_v)) < 1e-6 \
     AND abs((m.theta_v + designs.theta_v - 180.0) - 360.0 * round((m.theta_v + designs.theta_v - 180.0) / 360.0)) < 1e-6";

/// A row of `SELECT id, {DESIGN_COLUMNS}` as SQLite holds it; listings add `mirror_id`.
#[derive(sqlx::FromRow)]
struct DesignRow {
    id: i64,
    sweep_id: i64,
    design_index: i64,
    b: f64,
    h: f64,
    theta1: f64,
    theta2: f64,
    theta3: f64,
    theta_v: f64,
    x_v: f64,
    y_v: f64,
    valid: bool,
    crawls: bool,
    failure: Option<String>,
    failure_beta: Option<f64>,
    error: Option<String>,
    class: Option<String>,
    n_change: Option<i64>,
    l_mm: Option<f64>,
    kappa_t_deg: Option<f64>,
    l_min_mm: Option<f64>,
    l_t_mm: Option<f64>,
    alpha_deg: Option<f64>,
    modes: Option<String>,
    failure_cause: Option<String>,
    n_anchor_change: Option<i64>,
    #[sqlx(default)]
    mirror_id: Option<i64>,
    #[sqlx(default)]
    left_radius_mm: Option<f64>,
    #[sqlx(default)]
    right_radius_mm: Option<f64>,
    #[sqlx(default)]
    straight_step_mm: Option<f64>,
    #[sqlx(default)]
    windows: Option<String>,
}

impl TryFrom<DesignRow> for StoredDesign {
    type Error = StoreError;

    fn try_from(r: DesignRow) -> Result<StoredDesign, StoreError> {
        let id = r.id;
        let corrupt = |what: &str| StoreError::Corrupt(format!("design {id}: {what}"));
        let failure =
            r.failure.map(|f| FailureCode::from_name(&f).ok_or_else(|| corrupt("unknown failure"))).transpose()?;
        let class = r.class.map(|c| Class::from_name(&c).ok_or_else(|| corrupt("unknown class"))).transpose()?;
        let failure_cause = r
            .failure_cause
            .map(|c| StandError::from_name(&c).ok_or_else(|| corrupt("unknown cannot-stand cause")))
            .transpose()?;
        let modes = match r.modes {
            None => Vec::new(),
            Some(m) => serde_json::from_str(&m).map_err(|e| corrupt(&format!("modes: {e}")))?,
        };
        let count = |n: Option<i64>| n.map(|n| n.clamp(0, u32::MAX as i64) as u32);
        let atlas = match &r.windows {
            None => None,
            Some(w) => Some(AtlasEntry {
                left_radius_mm: r.left_radius_mm,
                right_radius_mm: r.right_radius_mm,
                straight_step_mm: r.straight_step_mm,
                windows: parse_windows(w)?,
            }),
        };
        Ok(StoredDesign {
            id,
            sweep_id: r.sweep_id,
            record: DesignRecord {
                index: r.design_index.max(0) as u64,
                design: Design {
                    b: r.b,
                    h: r.h,
                    theta1: r.theta1,
                    theta2: r.theta2,
                    theta3: r.theta3,
                    theta_v: r.theta_v,
                    x_v: r.x_v,
                    y_v: r.y_v,
                },
                valid: r.valid,
                crawls: r.crawls,
                failure,
                failure_cause,
                failure_beta: r.failure_beta,
                error: r.error,
                class,
                n_change: count(r.n_change),
                n_anchor_change: count(r.n_anchor_change),
                l_mm: r.l_mm,
                kappa_t_deg: r.kappa_t_deg,
                l_min_mm: r.l_min_mm,
                l_t_mm: r.l_t_mm,
                alpha_deg: r.alpha_deg,
                modes,
            },
            mirror_id: r.mirror_id,
            atlas,
        })
    }
}

fn stored(rows: Vec<DesignRow>) -> Result<Vec<StoredDesign>, StoreError> {
    rows.into_iter().map(StoredDesign::try_from).collect()
}

impl Store {
    /// Every stored design of a sweep, in grid order (checks and exports; small sweeps).
    pub async fn designs(&self, sweep_id: i64) -> Result<Vec<StoredDesign>, StoreError> {
        let sql = format!("SELECT id, {DESIGN_COLUMNS} FROM designs WHERE sweep_id = ? ORDER BY design_index");
        stored(sqlx::query_as(sqlx::AssertSqlSafe(sql)).bind(sweep_id).fetch_all(&self.reads).await?)
    }

    /// One stored design by its row id.
    pub async fn design(&self, id: i64) -> Result<Option<StoredDesign>, StoreError> {
        let sql = format!("SELECT id, {DESIGN_COLUMNS} FROM designs WHERE id = ?");
        let row: Option<DesignRow> =
            sqlx::query_as(sqlx::AssertSqlSafe(sql)).bind(id).fetch_optional(&self.pool).await?;
        row.map(StoredDesign::try_from).transpose()
    }

    /// One page of designs matching the query.
    pub async fn query(&self, q: &DesignQuery) -> Result<Page, StoreError> {
        check_limit(q.limit)?;
        for (param, value) in [(QueryParam::MinL, q.min_l_mm), (QueryParam::MaxL, q.max_l_mm)] {
            if value.is_some_and(|m| !m.is_finite()) {
                return Err(bad_query(param, "must be a finite number"));
            }
        }
        let sweep_id = match q.sweep_id {
            Some(id) => {
                if self.sweep(id).await?.is_none() {
                    return Err(StoreError::NotFound(format!("no sweep {id} in {}", self.path.display())));
                }
                id
            }
            None => self
                .latest_sweep()
                .await?
                .ok_or_else(|| StoreError::NotFound(format!("no sweep in {}", self.path.display())))?,
        };
        let cursor = match &q.cursor {
            None => None,
            Some(s) => {
                let c = Cursor::decode(s).ok_or_else(not_a_cursor)?;
                if (c.sweep_id, c.order, c.descending) != (sweep_id, q.order, q.descending) {
                    return Err(bad_query(QueryParam::Cursor, "made for another sweep, order or direction"));
                }
                Some(c)
            }
        };

        let robust = &q.robust;
        for (param, value) in [
            (QueryParam::LeftRadius, robust.left_radius_max_mm),
            (QueryParam::RightRadius, robust.right_radius_max_mm),
            (QueryParam::StraightStep, robust.straight_step_min_mm),
        ] {
            if value.is_some_and(|m| !(m.is_finite() && m >= 0.0)) {
                return Err(bad_query(param, "must be a finite number ≥ 0"));
            }
        }
        let atlas = if robust.is_empty() && q.order != Order::RobustRadius {
            None
        } else {
            let spec = AtlasSpec::default();
            let atlas = self.atlas_of(sweep_id, &spec).await?.ok_or_else(|| {
                StoreError::NotFound(format!(
                    "sweep {sweep_id} has no atlas yet: build it with `origami-crawl sweep --atlas`"
                ))
            })?;
            Some(atlas.id)
        };
        let mut qb = QueryBuilder::<Sqlite>::new(format!(
            "SELECT id, {DESIGN_COLUMNS}, (SELECT m.id FROM designs m WHERE {MIRROR} LIMIT 1) AS mirror_id"
        ));
        match atlas {
            None => qb.push(" FROM designs"),
            Some(id) => qb
                .push(", left_radius_mm, right_radius_mm, straight_step_mm, windows FROM designs JOIN atlas_designs ON atlas_id = ")
                .push_bind(id)
                .push(" AND atlas_index = design_index"),
        };
        qb.push(" WHERE sweep_id = ").push_bind(sweep_id);
        for (column, cmp, value) in [
            ("left_radius_mm", "<=", robust.left_radius_max_mm),
            ("right_radius_mm", "<=", robust.right_radius_max_mm),
            ("straight_step_mm", ">=", robust.straight_step_min_mm),
        ] {
            if let Some(v) = value {
                qb.push(format!(" AND {column} {cmp} ")).push_bind(v);
            }
        }
        if let Some(c) = q.class {
            qb.push(" AND class = ").push_bind(c.name());
        }
        if q.classified {
            qb.push(" AND class IS NOT NULL");
        }
        if q.distinct {
            qb.push(format!(
                " AND NOT EXISTS (SELECT 1 FROM designs m WHERE {MIRROR} AND m.design_index < designs.design_index)"
            ));
        }
        if let Some(m) = q.min_l_mm {
            qb.push(" AND l_mm >= ").push_bind(m);
        }
        if let Some(m) = q.max_l_mm {
            qb.push(" AND l_mm <= ").push_bind(m);
        }
        if let Some(k) = q.max_n_change {
            qb.push(" AND n_change <= ").push_bind(i64::from(k));
        }
        if let Some(k) = q.n_change {
            qb.push(" AND n_change = ").push_bind(i64::from(k));
        }
        for kind in &q.modes {
            qb.push(match kind {
                ModeKind::Straight => " AND has_straight = 1",
                ModeKind::Left => " AND has_left = 1",
                ModeKind::Right => " AND has_right = 1",
            });
        }
        let (cmp, cmp_eq, dir) = if q.descending { ("<", "<=", "DESC") } else { (">", ">=", "ASC") };
        match q.order.column() {
            None => {
                if let Some(c) = &cursor {
                    qb.push(format!(" AND design_index {cmp} ")).push_bind(c.index as i64);
                }
                qb.push(format!(" ORDER BY design_index {dir}"));
            }
            Some(col) => {
                qb.push(format!(" AND {col} IS NOT NULL"));
                if let Some(c) = &cursor {
                    let v = c.value.expect("decoded metric cursors carry a value");
                    // The redundant range term lets SQLite seek the index to the cursor.
                    qb.push(format!(" AND {col} {cmp_eq} ")).push_bind(v);
                    qb.push(format!(" AND ({col} {cmp} ")).push_bind(v);
                    qb.push(format!(" OR design_index {cmp} ")).push_bind(c.index as i64).push(")");
                }
                qb.push(format!(" ORDER BY {col} {dir}, design_index {dir}"));
            }
        }
        // One row more than asked tells whether another page exists.
        qb.push(" LIMIT ").push_bind(i64::from(q.limit) + 1);
        let mut rows = stored(qb.build_query_as().fetch_all(&self.reads).await?)?;
        let more = rows.len() > q.limit as usize;
        rows.truncate(q.limit as usize);
        let next_cursor = match rows.last() {
            Some(last) if more => Some(
                Cursor {
                    sweep_id,
                    order: q.order,
                    descending: q.descending,
                    value: q.order.value_of(last),
                    index: last.record.index,
                }
                .encode(),
            ),
            _ => None,
        };
        Ok(Page { sweep_id, rows, next_cursor })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cursors_round_trip() {
        let cursors = [
            Cursor { sweep_id: 1, order: Order::Index, descending: false, value: None, index: 0 },
            Cursor { sweep_id: 42, order: Order::Index, descending: true, value: None, index: u64::MAX },
            Cursor { sweep_id: 3, order: Order::L, descending: false, value: Some(12.345), index: 17 },
            Cursor { sweep_id: 3, order: Order::Alpha, descending: true, value: Some(-0.0), index: 2_211_839 },
            Cursor { sweep_id: -1, order: Order::LMin, descending: true, value: Some(f64::MIN_POSITIVE), index: 5 },
            Cursor { sweep_id: 7, order: Order::LT, descending: false, value: Some(-1e300), index: 9 },
        ];
        for c in cursors {
            let decoded = Cursor::decode(&c.encode()).unwrap_or_else(|| panic!("{c:?} as {}", c.encode()));
            assert_eq!(decoded, c);
            // The value's bits survive, not only its value (−0 stays −0).
            assert_eq!(decoded.value.map(f64::to_bits), c.value.map(f64::to_bits));
        }
    }

    #[test]
    fn malformed_cursors_are_rejected() {
        let one = format!("{:016x}", 1.0f64.to_bits());
        let bad = [
            String::new(),
            "garbage".into(),
            "1.index.asc.-".into(),
            "1.index.asc.-.5.6".into(),
            "x.index.asc.-.5".into(),
            "1.bogus.asc.-.5".into(),
            "1.index.up.-.5".into(),
            "1.index.ASC.-.5".into(),
            format!("1.index.asc.{one}.5"),
            "1.L.asc.-.5".into(),
            "1.L.asc.zz.5".into(),
            format!("1.L.asc.{:016x}.5", f64::INFINITY.to_bits()),
            format!("1.L.asc.{:016x}.5", f64::NAN.to_bits()),
            format!("1.L.asc.{one}.-5"),
            format!("1.L.asc.{one}.18446744073709551616"),
            format!("1.L.asc.1{one}.5"),
            "9223372036854775808.index.asc.-.5".into(),
            "1..asc.-.5".into(),
        ];
        for s in bad {
            assert_eq!(Cursor::decode(&s), None, "{s:?}");
        }
    }

    #[test]
    fn orders_are_found_by_their_api_names_only() {
        for o in Order::ALL {
            assert_eq!(Order::from_name(o.name()), Some(o));
            assert_eq!(o.column().is_none(), o == Order::Index);
        }
        let names: Vec<&str> = Order::ALL.iter().map(|o| o.name()).collect();
        assert_eq!(names, ["index", "L", "L_min", "L_T", "alpha", "kappa_T", "robust_radius"]);
        for name in ["", "l", "l_min", "L_MIN", "LMin", "Index", "alpha ", "kappa_t", "KappaT"] {
            assert_eq!(Order::from_name(name), None, "{name:?}");
        }
    }
}
