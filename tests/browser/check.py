#!/usr/bin/env python3
"""The web page in a real browser: headless Chromium driven by Selenium, against a server of its
own on a free loopback port over a fresh database.

It stores a small sweep, loads the page, picks a preset and submits a job with a small budget,
waits for the result, checks that the predicted path, the crease pattern and the downloads
appear and that the crawl animation advances (its beta readout changes), shows an API error
next to its field, opens the sweep explorer and a design in it and makes it a job's start, and
runs a small sweep from the explorer. Any
error in the browser's console fails it. It saves a screenshot of each stage (1280x800, and one
at a phone's width) into --shots.

    python3 tests/browser/check.py --shots docs/web [--binary target/release/origami-crawl]

Exit status 0 when every check passes. Nothing contacts an address other than 127.0.0.1.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request

# Selenium must not look for drivers on the network: the driver is Debian's.
os.environ.setdefault("SE_OFFLINE", "true")
os.environ.setdefault("SE_AVOID_STATS", "true")

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.options import Options  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.common.exceptions import TimeoutException  # noqa: E402
from selenium.webdriver.support.ui import Select, WebDriverWait  # noqa: E402

# A small grid (75,600 designs, a few seconds) with single-mode and three-mode designs in it.
GRID = {
    "b": [90], "h": [90, 135],
    "theta1": [40, 60, 80, 100, 120, 140, 160], "theta2": [40, 60, 80, 100, 120], "theta3": [40, 60, 80, 100],
    "theta_v": list(range(10, 360, 20)), "x_v": [27, 45, 63], "y_v": [36, 54, 72, 90, 108],
}
WIDE = (1280, 800)
PHONE = (390, 844)


class Failed(Exception):
    pass


def check(ok, what):
    if not ok:
        raise Failed(what)
    print(f"ok: {what}", flush=True)


def request(url, body=None, method=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": "application/json"} if data else {})
    with urllib.request.urlopen(req, timeout=30) as r:
        return r.status, r.read()


def start_server(binary, db, log):
    proc = subprocess.Popen([binary, "serve", "--db", db, "--addr", "127.0.0.1:0", "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=log, text=True)
    line = proc.stdout.readline()
    if "listening on " not in line:
        proc.kill()
        raise Failed(f"the server did not start: {line!r}")
    return proc, line.split("listening on ", 1)[1].strip()


def store_sweep(url):
    status, body = request(f"{url}/v1/sweeps", {"grid": GRID})
    sweep = json.loads(body)
    t0 = time.time()
    while sweep["status"] != "done":
        if time.time() - t0 > 120:
            raise Failed(f"the sweep did not finish: {sweep}")
        time.sleep(0.5)
        sweep = json.loads(request(f"{url}/v1/sweeps/{sweep['id']}")[1])
    print(f"sweep {sweep['id']}: {sweep['designs']} designs, {sweep['counts']['crawl']} crawl, in {time.time() - t0:.1f} s", flush=True)
    return sweep


def browser():
    options = Options()
    options.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for arg in ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu", f"--window-size={WIDE[0]},{WIDE[1]}",
                "--hide-scrollbars", "--no-first-run", "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--disable-default-apps", "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1"]:
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = Service(shutil.which("chromedriver") or "/usr/bin/chromedriver")
    return webdriver.Chrome(options=options, service=service)


def viewport(driver, size):
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {"width": size[0], "height": size[1], "deviceScaleFactor": 1, "mobile": size[0] < 600})


def console_clean(driver, stage, allowed=()):
    bad = [e for e in driver.get_log("browser") if e["level"] == "SEVERE" and not any(a in e["message"] for a in allowed)]
    for e in bad:
        print(f"console: {e['level']} {e['message']}", flush=True)
    check(not bad, f"no error in the console ({stage})")


def shot(driver, shots, name, element=None):
    if element is not None:
        driver.execute_script("arguments[0].scrollIntoView({block: 'start'}); window.scrollBy(0, -8);", element)
        time.sleep(0.2)
    path = os.path.join(shots, name)
    driver.save_screenshot(path)
    print(f"screenshot: {path}", flush=True)


def text(driver, id_):
    return driver.find_element(By.ID, id_).text.strip()


# Every visible piece of text that reaches past the viewport's right edge (or its left), as
# "tag#id.class 'text' at left-right px": a figure's value off a phone's screen.
OVERFLOWING_TEXT = """
const out = [];
const width = document.documentElement.clientWidth;
const walk = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
for (let node = walk.nextNode(); node; node = walk.nextNode()) {
  if (!node.textContent.trim()) continue;
  const el = node.parentElement;
  if (!el || !el.getClientRects().length || getComputedStyle(el).visibility === 'hidden') continue;
  // Text for screen readers only sits in a 1 px box: no one sees it.
  const box = el.getBoundingClientRect();
  if (box.width <= 1 && box.height <= 1) continue;
  const range = document.createRange();
  range.selectNodeContents(node);
  for (const r of range.getClientRects()) {
    if (r.width > 0 && (r.right > width + 1 || r.left < -1)) {
      out.push(`${el.tagName.toLowerCase()}${el.id ? '#' + el.id : ''}${el.className ? '.' + el.className : ''} '${node.textContent.trim().slice(0, 30)}' at ${Math.round(r.left)}-${Math.round(r.right)} px`);
      break;
    }
  }
}
return out;
"""


def overflowing_text(driver):
    return driver.execute_script(OVERFLOWING_TEXT)


def smallest_text_px(img, svg):
    """The smallest text of an SVG shown in `img`, in screen pixels: its font-size in the
    picture's units times the picture's scale on the screen."""
    view_w = float(re.search(r'viewBox="0 0 ([0-9.]+) ', svg).group(1))
    smallest = min(float(f) for f in re.findall(r'font-size="([0-9.]+)"', svg))
    return smallest * img.size["width"] / view_w


def blue_pixels(driver, canvas_id):
    """Pixels of the predicted path's blue (#1f5fbf) on a canvas."""
    return driver.execute_script("""
        const c = document.getElementById(arguments[0]);
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0;
        for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - 31) < 30 && Math.abs(d[i+1] - 95) < 30 && Math.abs(d[i+2] - 191) < 30) n++;
        return n;""", canvas_id)


def coloured_pixels(driver, canvas_id):
    """Pixels of a canvas that are neither white nor grey: the points of a plot."""
    return driver.execute_script("""
        const c = document.getElementById(arguments[0]);
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0;
        for (let i = 0; i < d.length; i += 4) if (d[i+3] > 0 && Math.max(Math.abs(d[i] - d[i+1]), Math.abs(d[i+1] - d[i+2])) > 40) n++;
        return n;""", canvas_id)


def run(driver, url, shots):
    wait = WebDriverWait(driver, 90, poll_frequency=0.2)
    by_id = lambda i: driver.find_element(By.ID, i)  # noqa: E731
    viewport(driver, WIDE)
    driver.get(url + "/")
    wait.until(lambda d: d.execute_script("return document.readyState") == "complete")
    check(driver.title == "origami-crawl", "the page loads")
    console_clean(driver, "load")

    # The target: a preset, then one point dragged (drag) and undone.
    driver.find_element(By.CSS_SELECTOR, "[data-preset='right-angle']").click()
    check("3 points" in text(driver, "target-info"), "the right-angle preset sets three points")
    driver.find_element(By.CSS_SELECTOR, "[data-preset='line']").click()
    check(by_id("points").get_attribute("value").splitlines() == ["0, 0", "400, 0"], "the line preset sets its points")
    driver.find_element(By.CSS_SELECTOR, "[data-preset='s-curve']").click()
    check("81 points" in text(driver, "target-info"), "the S-curve preset sets its points")
    shot(driver, shots, "1-target.png")

    # An API error shows next to the field it names (the 422 is the only console error allowed).
    tol = by_id("tolerance")
    tol.clear()
    tol.send_keys("-1")
    by_id("submit").click()
    wait.until(lambda d: text(d, "err-tolerance_mm") != "")
    check("tolerance_mm" in text(driver, "err-tolerance_mm") and tol.get_attribute("aria-invalid") == "true", "a 422 shows next to the tolerance field")
    console_clean(driver, "the refused job", allowed=("status of 422",))
    tol.clear()
    tol.send_keys("8")

    # A job that cannot be met runs with live progress until cancelled.
    tol.clear()
    tol.send_keys("0.01")
    by_id("seconds").clear()
    by_id("seconds").send_keys("60")
    by_id("submit").click()
    wait.until(lambda d: text(d, "progress-text").startswith("Running") and "evaluations" in text(d, "progress-text"))
    time.sleep(1.0)
    check(0 < float(by_id("progress").get_attribute("value")) < 1, f"the progress bar moves ({text(driver, 'progress-text')})")
    before = text(driver, "progress-text")
    time.sleep(2.5)
    after = text(driver, "progress-text")
    check(after != before, f"the progress text changes while the job runs ({before!r} -> {after!r})")
    shot(driver, shots, "1-running.png")
    by_id("cancel").click()
    wait.until(lambda d: d.find_element(By.ID, "submit").is_enabled())
    check(text(driver, "progress-text").startswith("cancelled"), f"cancel stops the job ({text(driver, 'progress-text')})")
    tol.clear()
    tol.send_keys("8")

    # The job, with a small budget.
    by_id("seconds").clear()
    by_id("seconds").send_keys("20")
    by_id("evaluations").clear()
    by_id("evaluations").send_keys("3000")
    t0 = time.time()
    by_id("submit").click()
    wait.until(lambda d: d.find_element(By.ID, "progress-box").is_displayed())
    progress = text(driver, "progress-text")
    check(progress != "", f"the progress shows ({progress})")
    wait.until(lambda d: d.find_element(By.ID, "result").is_displayed())
    print(f"the job finished in {time.time() - t0:.1f} s: {text(driver, 'progress-text')}", flush=True)
    check("evaluations" in text(driver, "progress-text"), "the progress gives evaluations, best error and time")
    check(blue_pixels(driver, "path-canvas") > 200, "the predicted path is drawn")
    check(len(driver.find_elements(By.CSS_SELECTOR, "#schedule tbody tr")) >= 1, "the schedule table has rows")
    check("Hausdorff" in text(driver, "errors"), "the error figures show")
    check(by_id("capability").is_displayed() and "holds" in text(driver, "capability-summary").lower(), f"what the answer would take shows beside the verdict ({text(driver, 'capability-summary')})")
    wait.until(lambda d: d.execute_script("const i = document.getElementById('pattern'); return i.complete && i.naturalWidth > 0"))
    check(True, "the crease pattern loads")
    links = {a.text: a.get_attribute("href") for a in driver.find_elements(By.CSS_SELECTOR, "#downloads a")}
    check(sorted(links) == ["design.fold", "path.svg", "pattern.svg", "result.json"], f"the four downloads are offered ({sorted(links)})")
    bodies = {}
    for name in ["design.fold", "path.svg", "pattern.svg"]:
        status, bodies[name] = request(links[name])
        check(status == 200 and len(bodies[name]) > 100, f"{name} downloads")
    pattern_svg, path_svg = bodies["pattern.svg"].decode(), bodies["path.svg"].decode()
    check('class="travel"' in pattern_svg and "Direction of travel" in pattern_svg, "the crease pattern draws and says the direction of travel")
    check('id="travel"' in path_svg, "the path draws the direction of travel")
    shown_px = smallest_text_px(by_id("pattern"), pattern_svg)
    check(shown_px >= 10, f"the crease pattern's smallest text shows at {shown_px:.1f} px (at least 10)")
    result = driver.execute_script("return fetch(arguments[0]).then(r => r.json())", links["result.json"])
    check("schedule" in result and "predicted" in result, "result.json holds the result")
    shot(driver, shots, "2-result.png", by_id("result"))

    # Watch it crawl.
    wait.until(lambda d: d.find_element(By.ID, "play").is_enabled())
    first = text(driver, "beta")
    by_id("play").click()
    time.sleep(1.5)
    later = text(driver, "beta")
    check(first != later and later.endswith("°"), f"the animation advances (β {first} → {later})")
    check("cycle" in text(driver, "crawl-where"), "the readout says which cycle")
    by_id("follow").click()
    time.sleep(0.5)
    shot(driver, shots, "3-crawl.png", by_id("pattern").find_element(By.XPATH, ".."))
    by_id("play").click()
    check(by_id("play").text == "Play", "pause stops it")
    console_clean(driver, "result")

    # What if the table differs: a world off the model, open and closed loop over the API.
    driver.execute_script("const r = document.getElementById('whatif-ratio'); r.value = '0.8'; r.dispatchEvent(new Event('input'));")
    check(text(driver, "whatif-ratio-out") == "0.80", "the friction slider shows its value")
    # Looks every 2 cycles: enough of them that Stop lands while the run is under way.
    Select(by_id("whatif-every")).select_by_value("2")
    t0 = time.time()
    by_id("whatif-run").click()
    check(by_id("whatif-run").text == "Stop", "while it runs, the button stops it")
    # The service runs the loop (POST /v1/jobs/{id}/track); stop this one after two re-plans.
    try:
        wait.until(lambda d: text(d, "whatif-summary").startswith("2 re-plans") or text(d, "err-whatif"))
    except TimeoutException:
        print(f"the what-if run is at: {text(driver, 'whatif-summary')}", flush=True)
        raise
    by_id("whatif-run").click()
    wait.until(lambda d: text(d, "whatif-summary").startswith("Open loop") or text(d, "err-whatif"))
    print(f"the what-if run took {time.time() - t0:.1f} s", flush=True)
    check(not text(driver, "err-whatif"), f"the closed loop runs ({text(driver, 'err-whatif')})")
    summary = text(driver, "whatif-summary")
    check("closed loop" in summary and "re-plans" in summary, f"it reports both loops ({summary})")
    check(re.search(r"stopped after [1-9]\d* cycles", summary) is not None and by_id("whatif-run").text == "Run", f"Stop ends it after the re-plan under way ({summary})")
    # The closed loop's path after a few re-plans may be short beside the open loop's, on a
    # canvas scaled to both: a few dozen pixels of its blue.
    closed = blue_pixels(driver, "whatif-canvas")
    check(closed > 10, f"the closed-loop path is drawn ({closed} pixels of its blue)")
    shot(driver, shots, "7-whatif.png", by_id("whatif"))
    console_clean(driver, "what if")

    # Phone width: the same page in one column.
    viewport(driver, PHONE)
    time.sleep(0.4)
    width = driver.execute_script("return document.documentElement.scrollWidth")
    check(width <= PHONE[0] + 1, f"nothing overflows at {PHONE[0]} px (page {width} px wide)")
    # Nor does any text run off the screen inside a box that scrolls or clips it.
    off = overflowing_text(driver)
    check(not off, f"no text runs past the screen's edge at {PHONE[0]} px ({'; '.join(off[:8])})")
    shot(driver, shots, "6-phone.png", by_id("result"))
    by_id("tab-sweep").click()
    wait.until(lambda d: "plotted" in text(d, "sweep-info"))
    width = driver.execute_script("return document.documentElement.scrollWidth")
    check(width <= PHONE[0] + 1, f"nor in the sweep explorer (page {width} px wide)")
    off = overflowing_text(driver)
    check(not off, f"nor any text in the sweep explorer ({'; '.join(off[:8])})")
    by_id("tab-design").click()
    viewport(driver, WIDE)
    driver.execute_script("window.scrollTo(0, 0)")

    # The sweep explorer.
    by_id("tab-sweep").click()
    wait.until(lambda d: "plotted" in text(d, "sweep-info"))
    check(len(driver.find_elements(By.CSS_SELECTOR, "#sweep-table tbody tr")) > 0, f"designs are listed ({text(driver, 'sweep-info')})")
    check(min(coloured_pixels(driver, "plot-single"), coloured_pixels(driver, "plot-three")) > 50, "both plots show points")
    Select(by_id("n-change")).select_by_value("2")
    by_id("sweep-show").click()
    wait.until(lambda d: "plotted" in text(d, "sweep-info"))
    n_changes = {td.text for td in driver.find_elements(By.CSS_SELECTOR, "#sweep-table tbody td:nth-child(3)")}
    check(n_changes <= {"2"}, f"the N_change filter holds ({n_changes})")
    Select(by_id("n-change")).select_by_value("")
    by_id("sweep-show").click()
    wait.until(lambda d: "plotted" in text(d, "sweep-info"))
    # A point of the plot opens its design.
    clicked = driver.execute_script("""
        const c = document.getElementById('plot-three');
        const r = c.getBoundingClientRect();
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        const k = window.devicePixelRatio || 1;
        for (let y = 0; y < c.height; y += 2) for (let x = 60 * k; x < c.width; x += 2) {
          const i = 4 * (y * c.width + x);
          if (d[i+3] > 0 && Math.abs(d[i] - d[i+1]) > 40) {
            c.dispatchEvent(new MouseEvent('click', {clientX: r.left + x / k, clientY: r.top + y / k, bubbles: true}));
            return true;
          }
        }
        return false;""")
    if clicked:
        wait.until(lambda d: d.find_element(By.ID, "design-detail").is_displayed())
        check(True, "clicking a plotted point opens its design")
    else:
        driver.find_element(By.CSS_SELECTOR, "#sweep-table tbody button").click()
    wait.until(lambda d: d.find_element(By.ID, "design-detail").is_displayed())
    wait.until(lambda d: d.execute_script(
        "return ['detail-pattern', 'detail-trajectory'].every(i => { const e = document.getElementById(i); return e.complete && e.naturalWidth > 0; })"))
    check(True, "the design's pattern and trajectory load")
    _, detail_svg = request(by_id("detail-pattern").get_attribute("src"))
    shown_px = smallest_text_px(by_id("detail-pattern"), detail_svg.decode())
    check(shown_px >= 10, f"and the design's crease pattern's smallest text shows at {shown_px:.1f} px (at least 10)")
    shot(driver, shots, "4-sweep.png", by_id("sweep-form"))
    shot(driver, shots, "5-sweep-design.png", by_id("design-detail"))
    design = driver.execute_script("return fetch('/v1/designs/' + document.getElementById('detail-title').textContent.match(/\\d+/)[0]).then(r => r.json())")
    by_id("use-design").click()
    check(by_id("view-design").is_displayed() and float(by_id("lo-theta1").get_attribute("value")) == design["design"]["theta1"],
          "the design becomes the job's bounds")
    # A small sweep started from the explorer, its progress shown, then explored.
    # One sweep (or atlas) runs at a time: the stored sweep's atlas is let finish first.
    t0 = time.time()
    while any(s["status"] == "running" or (s.get("atlas") or {}).get("status") == "building" for s in json.loads(request(f"{url}/v1/sweeps")[1])["sweeps"]):
        if time.time() - t0 > 600:
            raise Failed("the stored sweep's atlas was not built in 10 min")
        time.sleep(1)
    by_id("tab-sweep").click()
    before = by_id("sweep-id").get_attribute("value")
    by_id("sweep-run").click()
    WebDriverWait(driver, 300).until(lambda d: " done: " in text(d, "sweep-run-info") or text(d, "err-sweep-run"))
    check(" done: 2,916 of 2,916 designs stored" in text(driver, "sweep-run-info"), f"the explorer runs a small sweep ({text(driver, 'sweep-run-info')} {text(driver, 'err-sweep-run')})")
    wait.until(lambda d: "plotted" in text(d, "sweep-info"))
    check(by_id("sweep-id").get_attribute("value") != before, "and shows it")
    console_clean(driver, "sweep explorer")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--shots", required=True, help="directory for the screenshots (created)")
    ap.add_argument("--binary", default="target/release/origami-crawl")
    a = ap.parse_args()
    os.makedirs(a.shots, exist_ok=True)
    t0 = time.time()
    work = tempfile.mkdtemp(prefix="origami-crawl-browser-")
    log = open(os.path.join(work, "serve.log"), "w")
    server, url = start_server(a.binary, os.path.join(work, "page.db"), log)
    driver = None
    failed = True
    try:
        store_sweep(url)
        driver = browser()
        run(driver, url, a.shots)
        failed = False
    except (Failed, TimeoutException) as e:
        print(f"FAILED: {type(e).__name__} {e}", file=sys.stderr)
        if driver is not None:
            shot(driver, a.shots, "failure.png")
        return 1
    finally:
        if driver is not None:
            driver.quit()
        server.terminate()
        server.wait(timeout=30)
        log.close()
        if failed:
            # The server's own account of what it was doing, and its store, for the one who debugs.
            with open(os.path.join(work, "serve.log")) as f:
                print("the server's log ends:\n" + "".join(f.readlines()[-30:]), file=sys.stderr)
            print(f"kept {work}", file=sys.stderr)
        else:
            shutil.rmtree(work, ignore_errors=True)
    print(f"browser check passed in {time.time() - t0:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
