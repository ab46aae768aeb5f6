#!/usr/bin/env python3
"""Closed-loop client for origami-crawl: follows a camera tracker's CSV of poses and re-plans.

    python3 replan_client.py --url http://127.0.0.1:8080 --job JOB_ID --csv poses.csv \
        [--token T] [--every-poll 1.0] [--once] [--seconds S]

The CSV has the header `cycle,x_mm,y_mm,heading_deg` (cycle = cycles done since the start of
the run). For every new row the client sends POST /v1/jobs/{id}/replan with what was run so
far, every pose seen so far and the plan in hand, and prints the fit, the verdict and the
segments to run next. It assumes the operator runs what it prints. Standard library only.

Exit status: 0 when the file was processed (--once) or the target was reached; 1 on an error
that stops the client (the job cannot be read, the CSV has no valid header, a re-plan failed
with --once, or no plan is left from a pose short of the target's end); 130 on Ctrl-C.
"""

import argparse
import csv
import json
import math
import os
import sys
import time
import urllib.error
import urllib.request

COLUMNS = ("cycle", "x_mm", "y_mm", "heading_deg")
MAX_TRIES = 6  # attempts of one request while the server answers 429/503
MAX_WAIT_S = 60.0  # the longest Retry-After honoured


class ApiError(Exception):
    """An HTTP error answered by the server (or a network failure, status 0)."""

    def __init__(self, status, code, message, field=None):
        super().__init__(message)
        self.status, self.code, self.message, self.field = status, code, message, field

    def __str__(self):
        text = self.message if not self.field or self.message.startswith(self.field) else f"{self.field}: {self.message}"
        return f"HTTP {self.status} {self.code}: {text}" if self.status else text


def api_error(err):
    """The ApiError of an urllib HTTPError, from the server's {"error": {...}} body."""
    raw = err.read().decode("utf-8", "replace")
    try:
        body = json.loads(raw)["error"]
        return ApiError(err.code, body.get("code", "error"), body.get("message", ""), body.get("field"))
    except (ValueError, KeyError, TypeError, AttributeError):
        return ApiError(err.code, "error", raw.strip()[:300] or err.reason)


def retry_after(err):
    """Seconds to wait from a Retry-After header (1 when absent or not a number)."""
    try:
        return min(max(float(err.headers.get("Retry-After", "1")), 0.0), MAX_WAIT_S)
    except (TypeError, ValueError):
        return 1.0


class Server:
    """The origami-crawl HTTP API: JSON requests, bearer token, retries on 429/503."""

    def __init__(self, url, token=None, timeout=120.0):
        self.url, self.token, self.timeout = url.rstrip("/"), token, timeout

    def request(self, method, path, body=None):
        """Sends one request and answers its JSON body; raises ApiError on failure."""
        data = None if body is None else json.dumps(body).encode()
        headers = {"Accept": "application/json"}
        if data is not None:
            headers["Content-Type"] = "application/json"
        if self.token:
            headers["Authorization"] = f"Bearer {self.token}"
        for attempt in range(1, MAX_TRIES + 1):
            req = urllib.request.Request(self.url + path, data=data, headers=headers, method=method)
            try:
                with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                    return json.loads(resp.read().decode("utf-8"))
            except urllib.error.HTTPError as err:
                wait = retry_after(err)
                error = api_error(err)
                if err.code not in (429, 503) or attempt == MAX_TRIES:
                    raise error from None
                say(f"  server busy ({error}); retrying in {wait:g} s")
                time.sleep(wait)
            except (urllib.error.URLError, OSError) as err:
                raise ApiError(0, "network", f"cannot reach {self.url}: {getattr(err, 'reason', err)}") from None
            except ValueError as err:
                raise ApiError(0, "bad_answer", f"the server's answer is not JSON: {err}") from None
        raise AssertionError("unreachable")


def say(text, err=False):
    """Prints one line at once (the output is often piped to a log)."""
    print(text, file=sys.stderr if err else sys.stdout, flush=True)


def wait_for_answer(server, job_id, every):
    """The job's result document, waiting while the job is queued or running."""
    told = False
    while True:
        job = server.request("GET", f"/v1/jobs/{job_id}")
        if job.get("result") and job.get("status") in ("done", "cancelled"):
            return job["result"]
        if job.get("status") not in ("queued", "running"):
            raise ApiError(0, "no_answer", f"job {job_id} is {job.get('status')} without an answer: {job.get('error')}")
        if not told:
            say(f"job {job_id} is {job['status']}: waiting for its answer")
            told = True
        time.sleep(every)


class CsvFollower:
    """Reads complete new lines of a growing CSV file (tail -f style) as numbered rows."""

    def __init__(self, path):
        self.path, self.offset, self.line_no, self.columns, self.pending = path, 0, 0, None, b""

    def poll(self, final):
        """New rows as (line number, fields); with `final` an unterminated last line counts too.

        Raises ValueError on a missing or wrong header, OSError when the file cannot be read."""
        with open(self.path, "rb") as f:
            f.seek(self.offset)
            chunk = f.read()
        self.offset += len(chunk)
        lines = (self.pending + chunk).split(b"\n")
        self.pending = b"" if final else lines.pop()
        rows = []
        for raw in lines:
            self.line_no += 1
            text = raw.decode("utf-8", "replace").strip().lstrip("\ufeff")
            if not text:
                continue
            fields = [x.strip() for x in next(csv.reader([text]))]
            if self.columns is None:
                if not all(c in fields for c in COLUMNS):
                    raise ValueError(f"line {self.line_no}: the header must name {','.join(COLUMNS)} (got {text!r})")
                self.columns = [fields.index(c) for c in COLUMNS]
                continue
            rows.append((self.line_no, fields))
        return rows

    def parse(self, fields):
        """(cycle, x, y, heading) of a row's fields; ValueError saying what is wrong."""
        if len(fields) <= max(self.columns):
            raise ValueError(f"expected {len(self.columns)} fields {','.join(COLUMNS)}, got {len(fields)}")
        values = []
        for name, i in zip(COLUMNS, self.columns):
            try:
                v = float(fields[i])
            except ValueError:
                raise ValueError(f"{name} is not a number ({fields[i]!r})") from None
            if not math.isfinite(v):
                raise ValueError(f"{name} is not finite ({fields[i]!r})")
            values.append(v)
        if not (values[0].is_integer() and 0 <= values[0] < 2**32):
            raise ValueError(f"cycle must be a whole number of cycles >= 0 (got {fields[self.columns[0]]!r})")
        return int(values[0]), values[1], values[2], values[3]


def cycles_of(segments):
    """The number of cycles of a list of segments."""
    return sum(s["cycles"] for s in segments)


def executed_upto(start, pieces, cycles):
    """The schedule actually run until `cycles` cycles are done.

    `pieces` are (from_cycle, segments) in order: each plan told to the operator, run from its
    from_cycle until the next plan began. A window that goes on across a re-plan is one segment."""
    segments = []
    for i, (begin, plan) in enumerate(pieces):
        left = min(pieces[i + 1][0] if i + 1 < len(pieces) else cycles, cycles) - begin
        for s in plan:
            if left <= 0:
                break
            n = min(s["cycles"], left)
            last = segments[-1] if segments else None
            if last and (last["beta_min"], last["beta_max"]) == (s["beta_min"], s["beta_max"]):
                last["cycles"] += n
            else:
                segments.append({**s, "cycles": n})
            left -= n
    return {"start": start, "segments": segments}


def unwrap(heading, reference):
    """`heading` moved by whole turns to lie within 180° of `reference` (headings are continuous)."""
    return heading + 360.0 * round((reference - heading) / 360.0)


def describe_segments(segments):
    """The segments as `β_min–β_max° ×cycles`, comma separated."""
    return ", ".join(f"{s['beta_min']:g}–{s['beta_max']:g}° ×{s['cycles']}" for s in segments)


def describe_fit(f):
    """The fit in a few words: the factor on μ90/μ0 and the μ90/μ0 it gives, β offset, residual."""
    if "friction_ratio" not in f:
        return "no fit in the answer"
    fitted, loose = f.get("fitted", []), f.get("undetermined", [])

    def mark(name):
        return " (not fitted)" if name not in fitted else (" (undetermined)" if name in loose else "")

    text = (f"μ90/μ0 ×{f['friction_ratio']:.3f} → {f['mu90_over_mu0']:.3f}{mark('friction_ratio')}, "
            f"β offset {f['beta_offset_deg']:+.2f}°{mark('beta_offset_deg')}, residual {f['residual_mm']:.2f} mm")
    return text + (f" [{f['note']}]" if f.get("note") else "")


class Tracker:
    """The closed loop's state: the plans told to the operator, the poses seen, and the re-plans."""

    def __init__(self, server, job_id, answer, seconds=None):
        self.server, self.job_id, self.seconds = server, job_id, seconds
        self.start = answer["schedule"]["start"]
        self.plan = answer["schedule"]  # the plan in hand, with its start
        self.pieces = [(0, answer["schedule"]["segments"])]
        self.observed = []
        self.last_cycle = None
        self.failed = 0  # re-plans that failed
        self.finished = None  # "reached" or "stuck" once there is nothing left to run

    def plan_from(self):
        """The cycle at which the plan in hand began."""
        return self.pieces[-1][0]

    def row(self, line_no, cycle, x, y, heading):
        """Handles one observed pose: re-plans and prints what to run next."""
        if self.last_cycle is not None and cycle <= self.last_cycle:
            say(f"row {line_no}: cycle {cycle} is not after the previous row's {self.last_cycle}; skipped", err=True)
            return
        end = self.plan_from() + cycles_of(self.plan["segments"])
        if cycle > end:
            say(f"row {line_no}: cycle {cycle} is beyond the plan in hand, which ends at cycle {end}; skipped", err=True)
            return
        reference = self.observed[-1]["heading_deg"] if self.observed else self.start["heading_deg"]
        h = unwrap(heading, reference)
        if h != heading:
            say(f"row {line_no}: heading {heading:g}° read as {h:g}° (continuous from {reference:.2f}°)")
        self.last_cycle = cycle
        self.observed.append({"cycles_done": cycle, "com": [x, y], "heading_deg": h})
        if cycle == 0:
            say(f"cycle 0: start pose recorded (nothing run yet); run {describe_segments(self.plan['segments'])}")
            return
        body = {
            "executed": executed_upto(self.start, self.pieces, cycle),
            "observed": self.observed,
            "following": {"schedule": self.plan, "from_cycle": self.plan_from()},
        }
        if self.seconds is not None:
            body["seconds"] = self.seconds
        try:
            out = self.server.request("POST", f"/v1/jobs/{self.job_id}/replan", body)
        except ApiError as e:
            self.failed += 1
            if e.status in (401, 403, 404):
                raise
            if e.status in (400, 413, 422):
                self.observed.pop()  # refused: this pose is not kept for later re-plans
                self.last_cycle = self.observed[-1]["cycles_done"] if self.observed else None
                say(f"row {line_no}: re-plan refused ({e}); row skipped", err=True)
            else:
                say(f"cycle {cycle}: re-plan failed ({e}); keep running the plan in hand: "
                    f"{describe_segments(self.rest(cycle)) or 'nothing left'}", err=True)
            return
        self.take(cycle, out)

    def rest(self, cycle):
        """The plan in hand's segments still to run after `cycle` cycles."""
        skip, rest = cycle - self.plan_from(), []
        for s in self.plan["segments"]:
            if skip >= s["cycles"]:
                skip -= s["cycles"]
                continue
            rest.append({**s, "cycles": s["cycles"] - skip})
            skip = 0
        return rest

    def take(self, cycle, out):
        """Adopts a re-plan's answer (a JobOut) as the plan in hand and prints it."""
        result = out.get("result") or {}
        fit, schedule = result.get("fitted") or {}, result.get("schedule") or {}
        segments = schedule.get("segments", [])
        line = f"cycle {cycle}: {describe_fit(fit)} | {result.get('verdict', '')}"
        if segments:
            kept = "kept" if fit.get("kept") else "new"
            say(f"{line} | next ({kept} plan, re-plan {out.get('id')}): {describe_segments(segments)}")
            self.plan = schedule
            self.pieces.append((cycle, segments))
        elif fit.get("reached_end"):
            say(f"{line} | target reached")
            self.finished = "reached"
        else:
            say(f"{line} | no plan from here: stop the run")
            self.finished = "stuck"


def main(argv=None):
    """Parses the arguments, reads the job and follows the CSV; answers the exit status."""
    p = argparse.ArgumentParser(description="Follow a tracker's CSV of poses and re-plan an origami-crawl job.")
    p.add_argument("--url", required=True, help="the server, e.g. http://127.0.0.1:8080")
    p.add_argument("--job", required=True, help="the job's id")
    p.add_argument("--csv", required=True, help="the tracker's CSV: cycle,x_mm,y_mm,heading_deg")
    p.add_argument("--token", default=os.environ.get("ORIGAMI_CRAWL_TOKEN"), help="the server's token (default $ORIGAMI_CRAWL_TOKEN)")
    p.add_argument("--every-poll", type=float, default=1.0, help="seconds between looks at the file (default 1)")
    p.add_argument("--once", action="store_true", help="process the file as it is, then exit")
    p.add_argument("--seconds", type=float, help="time cap of each re-plan (server default 2, at most 10)")
    args = p.parse_args(argv)
    if not args.every_poll > 0:
        p.error("--every-poll must be > 0")
    server = Server(args.url, args.token, timeout=120.0 + (args.seconds or 0))
    try:
        answer = wait_for_answer(server, args.job, args.every_poll)
        tracker = Tracker(server, args.job, answer, args.seconds)
        say(f"job {args.job}: start {tracker.start['com']} heading {tracker.start['heading_deg']:.2f}°; "
            f"run {describe_segments(tracker.plan['segments'])}")
        follower, waiting = CsvFollower(args.csv), False
        while True:
            try:
                rows = follower.poll(final=args.once)
            except FileNotFoundError:
                if args.once:
                    raise
                if not waiting:
                    say(f"waiting for {args.csv}")
                    waiting = True
                rows = []
            for line_no, fields in rows:
                try:
                    values = follower.parse(fields)
                except ValueError as e:
                    say(f"row {line_no}: {e}; skipped", err=True)
                    continue
                tracker.row(line_no, *values)
                if tracker.finished:
                    return 0 if tracker.finished == "reached" else 1
            if args.once:
                return 1 if tracker.failed else 0
            time.sleep(args.every_poll)
    except ApiError as e:
        say(f"error: {e}", err=True)
    except (OSError, ValueError) as e:
        say(f"error: {args.csv}: {e}", err=True)
    except KeyboardInterrupt:
        return 130
    return 1


if __name__ == "__main__":
    sys.exit(main())
