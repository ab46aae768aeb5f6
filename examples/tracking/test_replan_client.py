"""Tests of replan_client.py against a real origami-crawl server (standard library only).

    ORIGAMI_CRAWL_BIN=target/release/origami-crawl python3 -m unittest examples/tracking/test_replan_client.py

The server binary is $ORIGAMI_CRAWL_BIN (default target/release/origami-crawl under the repository
root). The tests start `serve` on 127.0.0.1 with a database in a temporary directory, submit
examples/jobs/short-line.json, and run the client with --once on CSV files made from the job's own
predicted path. The server is stopped and the directory removed at the end.
"""

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.request
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CLIENT = HERE / "replan_client.py"
HEADER = "cycle,x_mm,y_mm,heading_deg\n"


def start_server(binary, workdir):
    """Starts `serve` on a free loopback port; answers (process, base URL)."""
    out_path, log_path = workdir / "serve.out", workdir / "serve.log"
    env = {k: v for k, v in os.environ.items() if k != "ORIGAMI_CRAWL_TOKEN"}
    with open(out_path, "wb") as out, open(log_path, "wb") as log:
        proc = subprocess.Popen([binary, "serve", "--db", str(workdir / "t.db"), "--addr", "127.0.0.1:0"],
                                stdout=out, stderr=log, stdin=subprocess.DEVNULL, env=env)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        match = re.search(r"listening on (http://127\.0\.0\.1:\d+)", out_path.read_text(errors="replace"))
        if match:
            return proc, match.group(1)
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    stop_server(proc)
    raise RuntimeError(f"the server did not start: {log_path.read_text(errors='replace')[-2000:]}")


def stop_server(proc):
    """Stops the server (SIGTERM, then SIGKILL if it does not stop in 30 s) and reaps it."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def post_json(url, body):
    """POSTs JSON and answers the decoded JSON answer."""
    req = urllib.request.Request(url, data=json.dumps(body).encode(), headers={"Content-Type": "application/json"}, method="POST")
    with urllib.request.urlopen(req, timeout=120) as resp:
        return json.loads(resp.read())


class ReplanClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        binary = os.environ.get("ORIGAMI_CRAWL_BIN") or str(ROOT / "target" / "release" / "origami-crawl")
        if not os.access(binary, os.X_OK):
            raise unittest.SkipTest(f"no server binary at {binary} (set ORIGAMI_CRAWL_BIN)")
        cls.tmp = Path(tempfile.mkdtemp(prefix="replan-client-"))
        cls.addClassCleanup(shutil.rmtree, cls.tmp, ignore_errors=True)
        cls.server, cls.url = start_server(binary, cls.tmp)
        cls.addClassCleanup(stop_server, cls.server)
        job = json.loads((ROOT / "examples" / "jobs" / "short-line.json").read_text())
        out = post_json(cls.url + "/v1/jobs?wait=60", job)
        if out.get("status") != "done":
            raise RuntimeError(f"the job did not finish: {out.get('status')} {out.get('error')}")
        cls.job_id, cls.predicted = out["id"], out["result"]["predicted"]["cycles"]

    def pose_row(self, cycles_done):
        """A CSV row of the answer's predicted pose after `cycles_done` cycles."""
        c = self.predicted[cycles_done - 1]
        return f"{cycles_done},{c['com'][0]:.3f},{c['com'][1]:.3f},{c['heading_deg']:.3f}\n"

    def run_client(self, csv_text):
        """Runs the client with --once on a CSV of `csv_text`; answers the finished process."""
        path = self.tmp / f"poses-{self.id().rsplit('.', 1)[-1]}.csv"
        path.write_text(csv_text)
        args = [sys.executable, str(CLIENT), "--url", self.url, "--job", self.job_id, "--csv", str(path), "--once"]
        proc = subprocess.run(args, capture_output=True, text=True, timeout=300)
        self.assertNotIn("Traceback", proc.stdout + proc.stderr)
        self.assertIsNone(self.server.poll(), "the server stopped")
        return proc

    def test_replans_from_predicted_poses(self):
        rows = [self.pose_row(k) for k in range(1, min(2, len(self.predicted)) + 1)]
        proc = self.run_client(HEADER + "".join(rows))
        self.assertEqual(proc.returncode, 0, proc.stdout + proc.stderr)
        self.assertRegex(proc.stdout, r"(?m)^cycle 1: μ90/μ0 ×[0-9.]+")
        self.assertRegex(proc.stdout, r"next \([a-z]+ plan, re-plan \w+\): [0-9.]+–[0-9.]+° ×\d+|target reached")

    def test_malformed_row_is_reported_and_skipped(self):
        proc = self.run_client(HEADER + "1,not-a-number,0,0\n" + self.pose_row(1) + self.pose_row(1))
        self.assertEqual(proc.returncode, 0, proc.stdout + proc.stderr)
        self.assertIn("row 2: x_mm is not a number ('not-a-number'); skipped", proc.stderr)
        self.assertIn("row 4: cycle 1 is not after the previous row's 1; skipped", proc.stderr)
        self.assertRegex(proc.stdout, r"(?m)^cycle 1: .*(next \(|target reached)")


if __name__ == "__main__":
    unittest.main()
