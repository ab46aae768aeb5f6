"""Schemathesis hooks for .ci/run: keep schema-valid requests within the rules between fields.

The document states every rule a JSON Schema can state. The rules between fields that it cannot
state (listed in its description, and answered 422 with the field named) are kept here, for
positive cases only, so that the positive-data check needs no 422 allowance: a schema-valid
request the server refuses is then a rule the document should have stated. Easy ones are
repaired (order a pair, sort a table, drop a cursor); the rest drop the case. Negative cases are
left alone: they must be refused anyway.
"""

import math

import schemathesis
from schemathesis import GenerationMode

SECTOR = (1.0, 179.0)  # a design's sector angles, degrees
MAX_SCHEDULE_CYCLES = 100_000
SIMULATE_MAX_CYCLES = 10_000
SIMULATE_MAX_STEPS = 1_000_000
SIMULATE_MAX_RECORDED = 100_000
GRID_CAP = 1000  # the CI server's --max-sweep-designs
DEFAULT_STEP_DEG = 0.5
DEFAULT_BETA_RANGE = (120.0, 180.0)


def _positive(case):
    meta = case.meta
    return meta is None or meta.generation.mode == GenerationMode.POSITIVE


def _num(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _design_ok(d):
    if not isinstance(d, dict) or not all(_num(d.get(k)) for k in ("b", "h", "theta1", "theta2", "theta3", "x_v", "y_v")):
        return True  # not this rule's business: the schema decides
    theta4 = 360.0 - d["theta1"] - d["theta2"] - d["theta3"]
    return (
        0 < d["x_v"] < d["b"]
        and 0 < d["y_v"] < d["h"]
        and SECTOR[0] <= theta4 <= SECTOR[1]
        and d["theta2"] + d["theta3"] < 180.0
    )


def _count(x):
    return int(x) if _num(x) and x == int(x) else 0


def _bounds_ok(job):
    """Each range ordered; the vertex's ranges reaching inside the sheet and leaving room for the
    fabrication margins, the sector ranges for the smallest sector."""
    bounds = job.get("bounds") if isinstance(job.get("bounds"), dict) else {}
    for pair in bounds.values():
        if isinstance(pair, list) and len(pair) == 2 and all(_num(x) for x in pair):
            pair.sort()

    def given(name, default):
        r = bounds.get(name)
        return r if isinstance(r, list) and len(r) == 2 and all(_num(x) for x in r) else default

    fab = job.get("fabrication") if isinstance(job.get("fabrication"), dict) else {}
    margin = fab.get("min_vertex_margin_mm", 10.0) if _num(fab.get("min_vertex_margin_mm", 10.0)) else 10.0
    sector = fab.get("min_sector_deg", 20.0) if _num(fab.get("min_sector_deg", 20.0)) else 20.0
    b, h = given("b", [90.0, 90.0]), given("h", [90.0, 135.0])
    x_v, y_v = given("x_v", [1.0, b[0] - 1.0]), given("y_v", [1.0, h[1] - 1.0])
    if x_v[0] >= b[1] or x_v[1] <= 0 or y_v[0] >= h[1] or y_v[1] <= 0:
        return False
    if max(x_v[0], margin) > min(x_v[1], b[1] - margin) or max(y_v[0], margin) > min(y_v[1], h[1] - margin):
        return False
    t1 = given("theta1", [1.0, 179.0])
    t2, t3 = given("theta2", [1.0, 179.0]), given("theta3", [1.0, 179.0])
    return max(t1[0], sector) <= min(t1[1], 180.0) and all(max(t[0], sector) <= min(t[1], 180.0 - sector) for t in (t2, t3))


def _segments(schedule):
    segs = schedule.get("segments") if isinstance(schedule, dict) else None
    return [s for s in segs if isinstance(s, dict)] if isinstance(segs, list) else []


def _order_pair(obj, lo, hi):
    """Puts obj[lo] < obj[hi] by swapping; False when they are equal."""
    a, b = obj.get(lo), obj.get(hi)
    if not (_num(a) and _num(b)):
        return True
    if a > b:
        obj[lo], obj[hi] = b, a
    return a != b


def _schedule_ok(schedule):
    total = 0
    for s in _segments(schedule):
        if not _order_pair(s, "beta_min", "beta_max"):
            return False
        total += _count(s.get("cycles"))
    return total <= MAX_SCHEDULE_CYCLES


def _step_deg(options):
    step = options.get("step_deg") if isinstance(options, dict) else None
    return step if _num(step) and step > 0 else DEFAULT_STEP_DEG


def _options_ok(options):
    """A friction table's ψ increasing row to row: sort it and drop repeated ψ."""
    friction = options.get("friction") if isinstance(options, dict) else None
    points = friction.get("points") if isinstance(friction, dict) else None
    if isinstance(points, list) and all(isinstance(p, list) and len(p) == 2 and _num(p[0]) for p in points):
        seen, kept = set(), []
        for p in sorted(points, key=lambda p: p[0]):
            if p[0] not in seen:
                seen.add(p[0])
                kept.append(p)
        friction["points"] = kept
    return True


def _simulate_ok(body):
    schedule, options = body.get("schedule"), body.get("options")
    if not (_design_ok(body.get("design")) and _schedule_ok(schedule) and _options_ok(options)):
        return False
    step = _step_deg(options)
    cycles = sum(_count(s.get("cycles")) for s in _segments(schedule))
    steps = sum(
        2 * _count(s.get("cycles")) * math.ceil((s["beta_max"] - s["beta_min"]) / step)
        for s in _segments(schedule)
        if _num(s.get("beta_min")) and _num(s.get("beta_max"))
    )
    if body.get("points") and not body.get("steps"):
        return False
    return cycles <= SIMULATE_MAX_CYCLES and steps <= SIMULATE_MAX_STEPS and (not body.get("steps") or steps <= SIMULATE_MAX_RECORDED)


def _job_ok(job):
    if not isinstance(job, dict):
        return True
    _options_ok(job.get("options"))
    points = (job.get("target") or {}).get("points") if isinstance(job.get("target"), dict) else None
    if isinstance(points, list) and all(isinstance(p, list) and len(p) == 2 and all(_num(x) for x in p) for p in points):
        length = sum(math.dist(a, b) for a, b in zip(points, points[1:]))
        if not 1.0 <= length <= 10_000.0:
            return False
    if not _bounds_ok(job):
        return False
    lo, hi = DEFAULT_BETA_RANGE
    beta_range = job.get("beta_range")
    if isinstance(beta_range, list) and len(beta_range) == 2 and all(_num(x) for x in beta_range):
        beta_range.sort()
        lo, hi = beta_range
    step = _step_deg(job.get("options"))
    width = hi - lo
    min_window = job.get("min_window_deg", 4.0)
    min_window = min_window if _num(min_window) else 4.0
    if width < max(1.0, step) or min_window > width:
        return False
    # No uncertainty is the default box (β ± 0.5°); null is none.
    uncertainty = job.get("uncertainty", {})
    if isinstance(uncertainty, dict) and _num(uncertainty.get("beta_error_deg", 0.5)):
        if 2 * uncertainty.get("beta_error_deg", 0.5) >= max(min_window, step):
            return False
    return True


def _grid_ok(grid):
    if not isinstance(grid, dict):
        return True
    size = 1
    for values in grid.values():
        if isinstance(values, list):
            size *= len(values)
            if len(set(map(repr, values))) != len(values):
                return False
    return size <= GRID_CAP


def _to_near_flat(beta):
    return 170.0 + beta / 18.0 if _num(beta) and 0 <= beta <= 180 else beta


def _near_flat(schedule):
    """Maps a schedule's windows, and the β it starts folded to, into 170°-180°: the job's sheet
    must be able to run what was executed, and the hook cannot see the sheet; this near flat,
    every sheet the search returns folds without collision. (Two clean-clone CI runs had a start
    at β ≈ 0° refused, 422: the sheet collides on the way there.)"""
    for s in _segments(schedule):
        for k in ("beta_min", "beta_max"):
            if k in s:
                s[k] = _to_near_flat(s[k])
    start = schedule.get("start") if isinstance(schedule, dict) else None
    if isinstance(start, dict) and "beta_deg" in start:
        start["beta_deg"] = _to_near_flat(start["beta_deg"])


JOB_CYCLE_CAP = 200  # a job's plans run at most max(200, twice its length in mm) cycles
REPLAN_CYCLES = 250  # runs of at most 2,000,000 β steps even at the finest step_deg (0.01°)


def _fewer_cycles(schedule, most):
    segs = _segments(schedule)
    total = sum(_count(s.get("cycles")) for s in segs)
    if total > most:
        for s in segs:
            s["cycles"] = max(1, _count(s.get("cycles")) * most // total)


def _replan_ok(body):
    executed = body.get("executed")
    # Mapped first: two windows' ends may meet once squeezed into 170°-180°.
    _near_flat(executed)
    _fewer_cycles(executed, REPLAN_CYCLES)
    if not _schedule_ok(executed):
        return False
    total = sum(_count(s.get("cycles")) for s in _segments(executed))
    following = body.get("following")
    if isinstance(following, dict):
        if not _schedule_ok(following.get("schedule")):
            return False
        # The plan in hand began at a cycle of executed, not beyond it, and runs within the
        # job's cycle cap (at least JOB_CYCLE_CAP, whatever the job).
        following["from_cycle"] = min(_count(following.get("from_cycle")), total, JOB_CYCLE_CAP // 2)
        _fewer_cycles(following.get("schedule"), JOB_CYCLE_CAP - following["from_cycle"])
        if following["from_cycle"] + sum(_count(s.get("cycles")) for s in _segments(following.get("schedule"))) > JOB_CYCLE_CAP:
            return False
    observed = body.get("observed")
    if isinstance(observed, list):
        for o in observed:
            if isinstance(o, dict) and _count(o.get("cycles_done")) > total:
                o["cycles_done"] = total
        done = [_count(o.get("cycles_done")) for o in observed if isinstance(o, dict)]
        if len(set(done)) != len(done):
            return False
        observed.sort(key=lambda o: _count(o.get("cycles_done")) if isinstance(o, dict) else 0)
    return True


@schemathesis.hook
def filter_case(context, case):
    if not _positive(case):
        return True
    if isinstance(case.query, dict):
        # A cursor is made by the listing it continues: a drawn one belongs to none.
        case.query.pop("cursor", None)
    body = case.body
    if not isinstance(body, dict):
        return True
    path, method = context.operation.path, context.operation.method.upper()
    if method != "POST":
        return True
    if path == "/v1/simulate":
        return _simulate_ok(body)
    if path == "/v1/analyze":
        return _design_ok(body.get("design")) and _options_ok(body.get("options"))
    if path == "/v1/jobs":
        return _job_ok(body)
    if path == "/v1/sweeps":
        # No grid is the paper's, far above the CI server's cap.
        return body.get("grid") is not None and _grid_ok(body.get("grid")) and _options_ok(body.get("options"))
    if path == "/v1/jobs/{id}/replan":
        return _replan_ok(body)
    return True
