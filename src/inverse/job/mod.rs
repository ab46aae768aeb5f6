//! An inverse-design job as users write it, its defaults, its checks and its canonical form.

mod bounds;
mod checks;

pub use bounds::{Bounds, PARAMETER_RANGES, PARAMETERS, parameter_values};

use crate::error::{FieldError, in_range, num};
use crate::model::design::{Design, PointId};
use crate::model::options::ModelOptions;
use crate::model::schedule::MAX_CYCLES;
use crate::model::sheet::FlatSheet;
use serde::{Deserialize, Serialize};

/// Most points a target may list.
pub const MAX_TARGET_POINTS: usize = 1000;
/// Targets lie within this distance of the origin, mm, and are at most this long.
pub const MAX_TARGET_MM: f64 = 10_000.0;
/// Shortest target, mm: below this there is nothing to follow.
pub const MIN_TARGET_LENGTH_MM: f64 = 1.0;
/// The budget's caps: no job runs longer than ten minutes or more evaluations than this.
pub const MAX_SECONDS: f64 = 600.0;
pub const MAX_EVALUATIONS: u64 = 10_000_000;
/// Most segments a job may ask for.
pub const MAX_SEGMENTS: u32 = 64;
/// The ranges of an uncertainty box's factors on μ90/μ0: lo, then hi.
pub const FRICTION_RATIO_LO_RANGE: (f64, f64) = (0.5, 1.0);
pub const FRICTION_RATIO_HI_RANGE: (f64, f64) = (1.0, 2.0);
/// The widest β error an uncertainty box may allow, degrees.
pub const MAX_BETA_ERROR_DEG: f64 = 5.0;
/// The largest smallest sector angle a fabrication rule may ask, degrees.
pub const MAX_MIN_SECTOR_DEG: f64 = 89.0;

/// The path the centre of mass should follow, mm.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
// For the schema (no other fields); reading is by hand, below.
#[serde(deny_unknown_fields)]
pub struct Target {
    pub points: Vec<[f64; 2]>,
}

/// Read from an object only: serde would read a struct from a list of its fields too, and a
/// bare list of points would then fail at its first number, far from the mistake.
///
/// ```
/// use origami_crawl::{inverse::Target, io::parse};
/// let e = parse::<Target>("[[0,0],[200,0]]").unwrap_err();
/// assert!(e.rule.contains(r#"{"points": [[x, y], …]}"#), "{e}");
/// ```
impl<'de> Deserialize<'de> for Target {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Target, D::Error> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Fields {
            points: Vec<[f64; 2]>,
        }
        struct Object;
        impl<'de> serde::de::Visitor<'de> for Object {
            type Value = Target;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(r#"an object {"points": [[x, y], …]}, the points in mm"#)
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Target, A::Error> {
                let Fields { points } = Fields::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(Target { points })
            }
        }
        d.deserialize_map(Object)
    }
}

/// A fixed start heading of the flat sheet, degrees CCW from world x.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StartHeading {
    pub heading_deg: f64,
}

/// How long the search may go on: its evaluations, and a time cap if one is given (whichever
/// runs out first ends it). Evaluations alone give the same answer on any machine and under any
/// load; a time cap does not.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Budget {
    /// A time cap, seconds; none by default (the service applies its own, `--max-job-seconds`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
    /// Runs of the forward model: analyses and exact simulations.
    #[serde(deserialize_with = "crate::whole_number::u64")]
    pub evaluations: u64,
}

/// The default evaluation budget: about what a 30 s search used on the machines the defaults
/// were measured on (docs/benchmarks.md).
pub const DEFAULT_EVALUATIONS: u64 = 20_000;

impl Default for Budget {
    fn default() -> Self {
        Budget { seconds: None, evaluations: DEFAULT_EVALUATIONS }
    }
}

impl Budget {
    /// The time the work may take, seconds: the cap given, else `cap`.
    pub fn seconds_or(&self, cap: f64) -> f64 {
        self.seconds.unwrap_or(cap)
    }
}
fn default_beta_range() -> [f64; 2] {
    [120.0, 180.0]
}
fn default_max_segments() -> u32 {
    8
}
fn default_uncertainty() -> Option<Uncertainty> {
    Some(Uncertainty::default())
}
fn default_min_window_deg() -> f64 {
    4.0
}

/// What the real table and pouch may differ by from the model: the search scores a candidate by
/// its worst case over nominal and the corners of this box (see [`crate::inverse::robust`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Uncertainty {
    /// Factors on μ90/μ0 of the job's friction law, [lo, hi] with lo ≤ 1 ≤ hi.
    pub friction_ratio: [f64; 2],
    /// How far each window's β_min and β_max may each be off, degrees.
    pub beta_error_deg: f64,
}

impl Default for Uncertainty {
    fn default() -> Self {
        Uncertainty { friction_ratio: [0.9, 1.1], beta_error_deg: 0.5 }
    }
}

impl Uncertainty {
    /// Checks the box's factors against their ranges and against the job's windows (the β error
    /// must leave every window open: under half of `min_window_deg`, or of the β step if that is
    /// larger). The path names the field.
    pub fn check(&self, min_window_deg: f64, step_deg: f64) -> Result<(), FieldError> {
        let [lo, hi] = self.friction_ratio;
        in_range("friction_ratio[0]", lo, FRICTION_RATIO_LO_RANGE.0, FRICTION_RATIO_LO_RANGE.1, "")?;
        in_range("friction_ratio[1]", hi, FRICTION_RATIO_HI_RANGE.0, FRICTION_RATIO_HI_RANGE.1, "")?;
        in_range("beta_error_deg", self.beta_error_deg, 0.0, MAX_BETA_ERROR_DEG, "°")?;
        if 2.0 * self.beta_error_deg >= min_window_deg.max(step_deg) {
            return Err(FieldError::new(
                "beta_error_deg",
                format!("must be under half of min_window_deg ({}°): the window must stay open", num(min_window_deg)),
            ));
        }
        Ok(())
    }
}

/// What a sheet must have to be cut and folded by hand. The defaults suit a 90 mm sheet.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Fabrication {
    /// Every crease, V to the sheet's edge, at least this long, mm.
    pub min_crease_mm: f64,
    /// The vertex at least this far from every edge, mm.
    pub min_vertex_margin_mm: f64,
    /// Every sector angle θ1…θ4 at least this, degrees.
    pub min_sector_deg: f64,
}

impl Default for Fabrication {
    fn default() -> Self {
        Fabrication { min_crease_mm: 10.0, min_vertex_margin_mm: 10.0, min_sector_deg: 20.0 }
    }
}

/// A sheet's measures that fabrication limits: shortest crease and the vertex's least distance
/// from an edge (mm), smallest sector angle (degrees).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SheetMeasures {
    pub shortest_crease_mm: f64,
    pub vertex_margin_mm: f64,
    pub smallest_sector_deg: f64,
}

impl SheetMeasures {
    /// The measures of a valid sheet.
    pub fn of(sheet: &FlatSheet) -> SheetMeasures {
        let d = sheet.design();
        let creases = [PointId::EA, PointId::EB, PointId::EC, PointId::ED];
        SheetMeasures {
            shortest_crease_mm: creases.iter().map(|&e| sheet.point(e).norm()).fold(f64::INFINITY, f64::min),
            vertex_margin_mm: d.x_v.min(d.b - d.x_v).min(d.y_v).min(d.h - d.y_v),
            smallest_sector_deg: [d.theta1, d.theta2, d.theta3, d.theta4()].into_iter().fold(f64::INFINITY, f64::min),
        }
    }
}

impl Fabrication {
    /// How far a sheet falls short of the limits, mm and degrees added (0 when it meets them).
    pub fn shortfall(&self, m: &SheetMeasures) -> f64 {
        (self.min_crease_mm - m.shortest_crease_mm).max(0.0)
            + (self.min_vertex_margin_mm - m.vertex_margin_mm).max(0.0)
            + (self.min_sector_deg - m.smallest_sector_deg).max(0.0)
    }

    /// Whether the design can be made; an invalid design cannot.
    pub fn allows(&self, design: &Design) -> bool {
        FlatSheet::new(design).is_ok_and(|sheet| self.shortfall(&SheetMeasures::of(&sheet)) <= 1e-9)
    }
}

/// Which error decides `met`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Judge {
    /// The COM at the start and at every cycle's end (the paper's trajectory).
    #[default]
    CycleEnds,
    /// The COM at every β step: what the sheet sweeps within each cycle too.
    Swept,
}

/// An inverse-design job. Only `target` and `tolerance_mm` are required.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Job {
    pub target: Target,
    /// None: the start heading is free (the search chooses it).
    #[serde(default)]
    pub start: Option<StartHeading>,
    pub tolerance_mm: f64,
    #[serde(default)]
    pub budget: Budget,
    #[serde(default, deserialize_with = "crate::whole_number::u64")]
    pub seed: u64,
    #[serde(default)]
    pub bounds: Bounds,
    /// The β range the schedule may use, degrees: within the pouch's 120°–180°, which the model
    /// is validated on (all of it by default).
    #[serde(default = "default_beta_range")]
    pub beta_range: [f64; 2],
    #[serde(default = "default_max_segments", deserialize_with = "crate::whole_number::u32")]
    pub max_segments: u32,
    /// Most cycles in the whole schedule; None (the default): what the target's length needs
    /// ([`Job::cycle_cap`]).
    #[serde(default, deserialize_with = "crate::whole_number::option_u32")]
    pub max_cycles: Option<u32>,
    /// The narrowest β window the schedule may use, degrees: in a narrower one a few β steps
    /// decide the motion, and a real pouch's error is a large share of it.
    #[serde(default = "default_min_window_deg")]
    pub min_window_deg: f64,
    /// None (`"uncertainty": null`): the nominal search, judged at the model's options alone.
    #[serde(default = "default_uncertainty")]
    pub uncertainty: Option<Uncertainty>,
    #[serde(default)]
    pub fabrication: Fabrication,
    #[serde(default)]
    pub judge: Judge,
    #[serde(default)]
    pub options: ModelOptions,
}

impl Job {
    /// A job with every default: follow `points` to within `tolerance_mm`.
    pub fn new(points: Vec<[f64; 2]>, tolerance_mm: f64) -> Job {
        Job {
            target: Target { points },
            start: None,
            tolerance_mm,
            budget: Budget::default(),
            seed: 0,
            bounds: Bounds::default(),
            beta_range: default_beta_range(),
            max_segments: default_max_segments(),
            max_cycles: None,
            min_window_deg: default_min_window_deg(),
            uncertainty: default_uncertainty(),
            fabrication: Fabrication::default(),
            judge: Judge::default(),
            options: ModelOptions::default(),
        }
    }
    /// The cycle cap: the job's, or what the target needs at a slow crawl (a millimetre a
    /// cycle, over twice its length) and never under 200. A cap is a safety bound, not a
    /// preference: the planner prefers fewer cycles by itself.
    pub fn cycle_cap(&self) -> u32 {
        self.max_cycles.unwrap_or_else(|| (2.0 * self.target_length()).ceil().clamp(200.0, MAX_CYCLES as f64) as u32)
    }

    /// The bounds the search works in: the job's, narrowed to what the fabrication limits
    /// allow (vertex margin, sector angles). An error names a bound that cannot meet them.
    pub fn search_bounds(&self) -> Result<Bounds, FieldError> {
        let f = &self.fabrication;
        let [b, h, t1, t2, t3, tv, x_v, y_v] = self.bounds.ranges();
        let m = f.min_vertex_margin_mm;
        let s = f.min_sector_deg;
        let narrow = |name: &str, r: [f64; 2], lo: f64, hi: f64, why: &str| -> Result<Option<[f64; 2]>, FieldError> {
            let out = [r[0].max(lo), r[1].min(hi)];
            if out[0] > out[1] {
                return Err(FieldError::new(
                    format!("bounds.{name}"),
                    format!("[{}, {}] leaves nothing that meets fabrication: {why}", num(r[0]), num(r[1])),
                ));
            }
            Ok(Some(out))
        };
        let vertex = format!("the vertex at least {} mm from every edge", num(m));
        let sector = format!("every sector at least {}°", num(s));
        Ok(Bounds {
            b: Some(b),
            h: Some(h),
            theta1: narrow("theta1", t1, s, 180.0, &sector)?,
            theta2: narrow("theta2", t2, s, 180.0 - s, &sector)?,
            theta3: narrow("theta3", t3, s, 180.0 - s, &sector)?,
            theta_v: Some(tv),
            x_v: narrow("x_v", x_v, m, b[1] - m, &vertex)?,
            y_v: narrow("y_v", y_v, m, h[1] - m, &vertex)?,
        })
    }

    /// The job's canonical JSON, defaults written out: equal jobs have equal canonical forms,
    /// so this (with the model version) keys the result cache.
    pub fn canonical(&self) -> String {
        serde_json::to_string(self).expect("a job of finite numbers serialises")
    }

    /// The target's length, mm.
    pub fn target_length(&self) -> f64 {
        self.target.points.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum()
    }

    /// A tolerance over a tenth of the target's length lets a path pass that follows little of
    /// the target: the verdict says so (the job is still answered).
    ///
    /// ```
    /// use origami_crawl::inverse::Job;
    /// assert!(Job::new(vec![[0.0, 0.0], [400.0, 0.0]], 500.0).tolerance_warning().is_some());
    /// assert!(Job::new(vec![[0.0, 0.0], [400.0, 0.0]], 8.0).tolerance_warning().is_none());
    /// ```
    pub fn tolerance_warning(&self) -> Option<String> {
        let length = self.target_length();
        (self.tolerance_mm > TOLERANCE_SHARE_WARNED * length).then(|| {
            format!(
                "warning: the tolerance, {} mm, is more than a tenth of the target's length ({} mm): a path that far off follows little of it",
                num(self.tolerance_mm),
                num((length * 10.0).round() / 10.0)
            )
        })
    }
}

/// The share of the target's length above which a tolerance is warned of.
const TOLERANCE_SHARE_WARNED: f64 = 0.1;

#[cfg(test)]
mod tests {
    use super::*;

    fn job() -> Job {
        Job::new(vec![[0.0, 0.0], [300.0, 0.0]], 6.0)
    }

    #[test]
    fn defaults_fill_in_and_the_canonical_form_ignores_how_they_were_written() {
        let short: Job = crate::io::parse(r#"{"target":{"points":[[0,0],[300,0]]},"tolerance_mm":6}"#).unwrap();
        let long: Job = crate::io::parse(
            r#"{"target":{"points":[[0,0],[300,0]]},"tolerance_mm":6,"budget":{"evaluations":20000},"seed":0,"beta_range":[120,180],"max_segments":8,"min_window_deg":4,"uncertainty":{"friction_ratio":[0.9,1.1],"beta_error_deg":0.5},"judge":"cycle_ends"}"#,
        )
        .unwrap();
        assert_eq!(short, job());
        assert_eq!(short.canonical(), long.canonical());
        assert_ne!(short.canonical(), Job { seed: 1, ..job() }.canonical());
        // `null` asks for the nominal search; leaving it out, for the default box.
        let nominal: Job =
            crate::io::parse(r#"{"target":{"points":[[0,0],[300,0]]},"tolerance_mm":6,"uncertainty":null}"#).unwrap();
        assert_eq!(nominal, Job { uncertainty: None, ..job() });
        assert_eq!(job().cycle_cap(), 600);
    }
}
