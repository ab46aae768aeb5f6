//! The rules a JSON Schema can state, written into the generated document: pair lengths,
//! number ranges, list lengths, the cursor's minimum length. The types' own derives cannot say
//! them (a `[f64; 2]` becomes a bare array), so they are added here, from the library's own
//! constants, and a test checks that every place named still exists. Rules a schema cannot
//! state (θ2 + θ3 < 180°, x_v < b, β_min < β_max, a table's ψ increasing) stay 422s, listed in
//! [`CROSS_FIELD_RULES`] and in the document's description.

use crate::inverse::job::{
    FRICTION_RATIO_HI_RANGE, FRICTION_RATIO_LO_RANGE, MAX_BETA_ERROR_DEG, MAX_EVALUATIONS, MAX_MIN_SECTOR_DEG,
    MAX_SECONDS, MAX_SEGMENTS as MAX_JOB_SEGMENTS, MAX_TARGET_MM, MAX_TARGET_POINTS,
};
use crate::inverse::replan::{BETA_OFFSET_RANGE_DEG, FRICTION_RATIO_RANGE, MAX_OBSERVATIONS};
use crate::jobs::queue::MAX_SERVICE_REPLAN_SECONDS;
use crate::model::design::{LENGTH_RANGE_MM, SECTOR_RANGE_DEG, THETA_V_RANGE_DEG};
use crate::model::friction::{MAX_MU, MAX_TABLE_POINTS};
use crate::model::options::{MAX_BETA_OFFSET_DEG, POUCH_BETA_RANGE_DEG, STEP_DEG_RANGE};
use crate::model::schedule::{MAX_CYCLES, MAX_SEGMENTS, MAX_START_MM};
use serde_json::{Value, json};

/// The rules only the server checks, answered 422 with the field named.
pub const CROSS_FIELD_RULES: &str = "Rules between fields, which a schema cannot state, are answered 422 with the field named: \
a design's θ2 + θ3 < 180° and the other conditions of docs/model.md §1 (0 < x_v < b, 0 < y_v < h); a segment's beta_min < beta_max; \
a schedule of at most 100,000 cycles in all (10,000 and 1,000,000 β steps per simulate request); a friction table's ψ increasing \
row to row, within [0, 90]°; a job's bounds with lo ≤ hi and a vertex range reaching inside the sheet, a target 1 mm to 10 m long \
within 10 m of the origin, a beta_range at least 1° wide and no narrower than options.step_deg; a grid without repeated values and \
within the server's --max-sweep-designs; a job's min_window_deg no wider than its beta_range and its uncertainty.beta_error_deg under half \
of min_window_deg; a re-plan's observations in increasing order of cycles_done and within executed, which the job's design must be able to run.";

const JOB_CURSOR: &str = "^j[1-9][0-9]{0,17}$";
const DESIGN_CURSOR: &str =
    "^[0-9]{1,18}[.](index[.](asc|desc)[.]-|(L|L_min|L_T|alpha|kappa_T)[.](asc|desc)[.][0-9a-f]{16})[.][0-9]{1,18}$";

fn range(lo: f64, hi: f64) -> Value {
    json!({"minimum": lo, "maximum": hi})
}

fn pair() -> Value {
    json!({"minItems": 2, "maxItems": 2})
}

fn merge(node: &mut Value, patch: &Value) {
    if let (Some(node), Some(patch)) = (node.as_object_mut(), patch.as_object()) {
        for (k, v) in patch {
            node.insert(k.clone(), v.clone());
        }
    }
}

/// (JSON pointer below `/components/schemas`, what to add there).
fn rules() -> Vec<(String, Value)> {
    let mut out: Vec<(String, Value)> = Vec::new();
    let mut add = |at: &str, v: Value| out.push((at.to_string(), v));
    let length = range(LENGTH_RANGE_MM.0, LENGTH_RANGE_MM.1);
    let sector = range(SECTOR_RANGE_DEG.0, SECTOR_RANGE_DEG.1);
    let theta_v = range(THETA_V_RANGE_DEG.0, THETA_V_RANGE_DEG.1);
    let vertex = json!({"exclusiveMinimum": 0.0, "maximum": LENGTH_RANGE_MM.1});
    let design: [(&str, &Value); 8] = [
        ("b", &length),
        ("h", &length),
        ("theta1", &sector),
        ("theta2", &sector),
        ("theta3", &sector),
        ("theta_v", &theta_v),
        ("x_v", &vertex),
        ("y_v", &vertex),
    ];
    for (field, rule) in design {
        add(&format!("/Design/properties/{field}"), rule.clone());
        // A job's bound on the field: [lo, hi] within the field's valid range.
        let bound_item =
            if field.ends_with("_v") && field != "theta_v" { range(0.0, LENGTH_RANGE_MM.1) } else { rule.clone() };
        add(&format!("/Bounds/properties/{field}"), pair());
        add(&format!("/Bounds/properties/{field}/items"), bound_item);
        add(&format!("/Grid/properties/{field}"), json!({"minItems": 1, "maxItems": crate::sweep::MAX_AXIS_VALUES}));
    }
    let beta = range(0.0, 180.0);
    add("/Segment/properties/beta_min", beta.clone());
    add("/Segment/properties/beta_max", beta.clone());
    add("/Segment/properties/cycles", json!({"minimum": 1, "maximum": MAX_CYCLES}));
    add("/Schedule/properties/segments", json!({"minItems": 1, "maxItems": MAX_SEGMENTS}));
    add("/Start/properties/com", pair());
    add("/Start/properties/com/items", range(-MAX_START_MM, MAX_START_MM));
    add("/Start/properties/heading_deg", range(-3600.0, 3600.0));
    add("/Start/properties/beta_deg", beta.clone());
    add("/StartHeading/properties/heading_deg", range(-3600.0, 3600.0));
    add("/ModelOptions/properties/step_deg", range(STEP_DEG_RANGE.0, STEP_DEG_RANGE.1));
    add("/ModelOptions/properties/areal_density_g_per_mm2", json!({"exclusiveMinimum": 0.0, "maximum": 1.0}));
    add("/ModelOptions/properties/pouch_mass_g", range(0.0, 10_000.0));
    add("/ModelOptions/properties/pouch_position", range(0.0, 1.0));
    add("/ModelOptions/properties/beta_offset_deg", range(-MAX_BETA_OFFSET_DEG, MAX_BETA_OFFSET_DEG));
    add("/AnalysisOptions/properties/beta_min_deg", json!({"exclusiveMinimum": 0.0, "exclusiveMaximum": 180.0}));
    add("/AnalysisOptions/properties/straight_kappa_per_mm", range(0.0, 1e3));
    add("/AnalysisOptions/properties/straight_direction_tol_deg", range(0.0, 180.0));
    add("/AnalysisOptions/properties/crawl_min_length_mm", range(0.0, 1e6));
    add("/AnalysisOptions/properties/min_mode_mm", range(0.0, 1e6));
    add("/AnalysisOptions/properties/no_anchor_max_fraction", range(0.0, 1.0));
    let mu = json!({"exclusiveMinimum": 0.0, "maximum": MAX_MU});
    add("/FrictionLaw/oneOf/0/properties/mu", mu.clone());
    add("/FrictionLaw/oneOf/1/properties/mu0", mu.clone());
    add("/FrictionLaw/oneOf/1/properties/mu90", mu);
    add("/FrictionLaw/oneOf/2/properties/points", json!({"minItems": 1, "maxItems": MAX_TABLE_POINTS}));
    // [ψ, μ]: ψ in [0, 90]°, μ in (0, 10].
    add(
        "/FrictionLaw/oneOf/2/properties/points/items",
        json!({"minItems": 2, "maxItems": 2, "prefixItems": [{"type": "number", "minimum": 0.0, "maximum": 90.0}, {"type": "number", "exclusiveMinimum": 0.0, "maximum": MAX_MU}]}),
    );
    for k in 0..3 {
        add(&format!("/FrictionLaw/oneOf/{k}"), json!({"additionalProperties": false}));
    }
    add("/Target/properties/points", json!({"minItems": 2, "maxItems": MAX_TARGET_POINTS}));
    add("/Target/properties/points/items", pair());
    add("/Target/properties/points/items/items", range(-MAX_TARGET_MM, MAX_TARGET_MM));
    add("/Job/properties/tolerance_mm", json!({"exclusiveMinimum": 0.0, "maximum": MAX_TARGET_MM}));
    add("/Job/properties/beta_range", pair());
    add("/Job/properties/beta_range/items", range(POUCH_BETA_RANGE_DEG.0, POUCH_BETA_RANGE_DEG.1));
    add("/Job/properties/max_segments", json!({"minimum": 1, "maximum": MAX_JOB_SEGMENTS}));
    add("/Job/properties/max_cycles", json!({"minimum": 1, "maximum": MAX_CYCLES}));
    add("/Budget/properties/seconds", json!({"exclusiveMinimum": 0.0, "maximum": MAX_SECONDS}));
    add("/Budget/properties/evaluations", json!({"minimum": 1, "maximum": MAX_EVALUATIONS}));
    add("/Job/properties/min_window_deg", range(0.0, 180.0));
    // [lo, hi] around 1.
    let (lo, hi) = (FRICTION_RATIO_LO_RANGE, FRICTION_RATIO_HI_RANGE);
    add(
        "/Uncertainty/properties/friction_ratio",
        json!({"minItems": 2, "maxItems": 2, "prefixItems": [{"type": "number", "minimum": lo.0, "maximum": lo.1}, {"type": "number", "minimum": hi.0, "maximum": hi.1}]}),
    );
    add("/Uncertainty/properties/beta_error_deg", range(0.0, MAX_BETA_ERROR_DEG));
    add("/Fabrication/properties/min_crease_mm", range(0.0, LENGTH_RANGE_MM.1));
    add("/Fabrication/properties/min_vertex_margin_mm", range(0.0, LENGTH_RANGE_MM.1));
    add("/Fabrication/properties/min_sector_deg", range(0.0, MAX_MIN_SECTOR_DEG));
    add("/ReplanRequest/properties/observed", json!({"minItems": 1, "maxItems": MAX_OBSERVATIONS}));
    add("/ReplanRequest/properties/seconds", json!({"exclusiveMinimum": 0.0, "maximum": MAX_SERVICE_REPLAN_SECONDS}));
    add("/TrackRequest/properties/friction_ratio", range(FRICTION_RATIO_RANGE.0, FRICTION_RATIO_RANGE.1));
    add("/TrackRequest/properties/beta_offset_deg", range(BETA_OFFSET_RANGE_DEG.0, BETA_OFFSET_RANGE_DEG.1));
    add("/TrackRequest/properties/every", json!({"minimum": 1, "maximum": crate::inverse::track::MAX_EVERY}));
    add("/TrackRequest/properties/noise_mm", range(0.0, crate::inverse::track::MAX_NOISE_MM));
    add(
        "/TrackRequest/properties/replan_seconds",
        range(crate::inverse::track::MIN_REPLAN_SECONDS, MAX_SERVICE_REPLAN_SECONDS),
    );
    add("/Observation/properties/com", pair());
    add("/Observation/properties/com/items", range(-MAX_START_MM, MAX_START_MM));
    add("/Observation/properties/heading_deg", range(-3600.0, 3600.0));
    out
}

/// The document with every rule above written in, the cursors given a minimum length, and
/// the rules between fields listed in its description.
pub fn tighten(doc: utoipa::openapi::OpenApi) -> utoipa::openapi::OpenApi {
    let Ok(mut v) = serde_json::to_value(&doc) else { return doc };
    grid_point(&mut v);
    let planned = v.pointer("/components/schemas/Schedule").cloned();
    for (at, patch) in rules() {
        if let Some(node) = v.pointer_mut(&format!("/components/schemas{at}")) {
            merge(node, &patch);
        }
    }
    planned_schedule(&mut v, planned);
    if let Some(paths) = v.pointer_mut("/paths").and_then(Value::as_object_mut) {
        for (path, item) in paths.iter_mut() {
            let guarded = super::guarded(path);
            for op in item.as_object_mut().into_iter().flat_map(|item| item.values_mut()) {
                for p in op.get_mut("parameters").and_then(Value::as_array_mut).into_iter().flatten() {
                    if p["name"] == "cursor" {
                        // The forms the store's cursors take (jobs: j<seq>; designs:
                        // sweep.order.direction.value.index).
                        let pattern = if path.starts_with("/v1/jobs") { JOB_CURSOR } else { DESIGN_CURSOR };
                        merge(&mut p["schema"], &json!({"minLength": 1, "pattern": pattern}));
                    }
                }
                answers_of_the_gate(op, guarded);
            }
        }
    }
    if let Some(text) = v.pointer_mut("/info/description")
        && let Some(s) = text.as_str()
    {
        *text = Value::String(format!("{s} {CROSS_FIELD_RULES}"));
    }
    serde_json::from_value(v).unwrap_or(doc)
}

/// A sweep row's design is a grid point as swept, which may break docs/model.md §1 (a grid may
/// hold θ1 = 0, and the paper's has points with θ4 ≤ 0; the row's `error` says which rule): it
/// gets the design's shape without the ranges an input must keep.
fn grid_point(v: &mut Value) {
    let Some(mut point) = v.pointer("/components/schemas/Design").cloned() else { return };
    point["description"] = json!(
        "A grid point as swept, in mm and degrees. Unlike a Design sent in, it may break docs/model.md §1; the row's `valid` and `error` say so."
    );
    if let Some(record) = v.pointer_mut("/components/schemas/DesignRecord/properties/design") {
        *record = json!({"$ref": "#/components/schemas/GridPoint"});
    }
    if let Some(schemas) = v.pointer_mut("/components/schemas").and_then(Value::as_object_mut) {
        schemas.insert("GridPoint".into(), point);
    }
}

/// An answer's schedule may have no segments (a re-plan that has reached the target's end),
/// which a schedule sent in may not: answers get the schedule's shape without that minimum.
fn planned_schedule(v: &mut Value, schedule: Option<Value>) {
    let Some(mut planned) = schedule else { return };
    planned["description"] = json!(
        "A schedule as planned: like a Schedule sent in, but with no segments when there is nothing left to run."
    );
    merge(&mut planned["properties"]["segments"], &json!({"maxItems": MAX_SEGMENTS}));
    if let Some(out) = v.pointer_mut("/components/schemas/InverseOut/properties/schedule") {
        *out = json!({"$ref": "#/components/schemas/PlannedSchedule"});
    }
    if let Some(schemas) = v.pointer_mut("/components/schemas").and_then(Value::as_object_mut) {
        schemas.insert("PlannedSchedule".into(), planned);
    }
}

/// The answers every operation may give from the layers before its handler: 401 on a guarded
/// path (which then lists the token as its security), 403 for a foreign Host or Origin, 422 for
/// a query parameter it does not take; with a body also 408 and 415.
fn answers_of_the_gate(op: &mut Value, guarded: bool) {
    let has_body = op.get("requestBody").is_some();
    if guarded && op.get("security").is_none() {
        op["security"] = json!([{}, {"bearer": []}]);
    }
    let Some(responses) = op.get_mut("responses").and_then(Value::as_object_mut) else { return };
    let error = |description: &str| json!({"description": description, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorBody"}}}});
    let mut gate = vec![
        ("403", "The Host is not this server's name, or the Origin another site's"),
        ("422", "A query parameter this path does not take; `field` names it"),
    ];
    if guarded {
        gate.push(("401", "The server has a token and the request did not carry it"));
    }
    for (status, description) in gate.into_iter().chain(
        has_body
            .then_some([
                ("408", "The body did not arrive within --body-timeout"),
                ("415", "The body is not declared JSON (Content-Type: application/json)"),
            ])
            .into_iter()
            .flatten(),
    ) {
        responses.entry(status.to_string()).or_insert_with(|| error(description));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rule_names_a_place_in_the_document() {
        let v = serde_json::to_value(crate::http::openapi()).unwrap();
        for (at, _) in rules() {
            assert!(v.pointer(&format!("/components/schemas{at}")).is_some(), "{at} is not in the document");
        }
        assert_eq!(v.pointer("/components/schemas/Job/properties/beta_range/maxItems"), Some(&json!(2)));
    }

    /// A grid may hold θ1 = 0 (Schemathesis sent one), and a sweep answers that row: its schema
    /// must allow it while a design sent in keeps the range.
    #[test]
    fn a_sweep_row_may_hold_a_grid_point_no_input_may() {
        let v = serde_json::to_value(crate::http::openapi()).unwrap();
        let schemas = &v["components"]["schemas"];
        assert_eq!(schemas["DesignRecord"]["properties"]["design"]["$ref"], json!("#/components/schemas/GridPoint"));
        assert_eq!(schemas["Design"]["properties"]["theta1"]["minimum"].as_f64(), Some(SECTOR_RANGE_DEG.0));
        for field in ["b", "theta1", "x_v"] {
            let rule = schemas["GridPoint"]["properties"][field].as_object().unwrap();
            assert!(!rule.contains_key("minimum") && !rule.contains_key("exclusiveMinimum"), "{field}: {rule:?}");
        }
    }

    /// A re-plan at the target's end answers a schedule of no segments; a schedule sent in needs one.
    #[test]
    fn an_answer_may_plan_nothing_a_request_may_not() {
        let v = serde_json::to_value(crate::http::openapi()).unwrap();
        let schemas = &v["components"]["schemas"];
        assert_eq!(
            schemas["InverseOut"]["properties"]["schedule"]["$ref"],
            json!("#/components/schemas/PlannedSchedule")
        );
        assert_eq!(schemas["Schedule"]["properties"]["segments"]["minItems"], json!(1));
        assert!(schemas["PlannedSchedule"]["properties"]["segments"].get("minItems").is_none());
        assert_eq!(schemas["PlannedSchedule"]["properties"]["segments"]["maxItems"], json!(MAX_SEGMENTS));
    }
}
