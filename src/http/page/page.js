'use strict';
// The page: plain DOM and canvas over the public /v1 API, nothing loaded from elsewhere.
(() => {
  const $ = (id) => document.getElementById(id);
  const PRESETS = JSON.parse($('presets').textContent);
  const DPR = () => window.devicePixelRatio || 1;
  const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
  const fmt = (x, d = 1) => (x === null || x === undefined || !Number.isFinite(x) ? '–' : x.toLocaleString('en-GB', { minimumFractionDigits: d, maximumFractionDigits: d }));
  const whole = (x) => (Number.isFinite(x) ? Math.round(x).toLocaleString('en-GB') : '–');
  const css = (name) => getComputedStyle(document.documentElement).getPropertyValue(name).trim();

  // ---- API -------------------------------------------------------------------------------

  class ApiError extends Error {
    constructor(status, code, message, field) {
      super(message);
      this.status = status;
      this.code = code;
      this.field = field;
    }
  }

  async function api(method, path, body) {
    for (let attempt = 0; ; attempt++) {
      let r;
      try {
        const init = { method, headers: {} };
        // A server with a token wants it on every request that starts work (POST, DELETE).
        const token = $('api-token').value.trim();
        if (token) init.headers.Authorization = `Bearer ${token}`;
        if (body !== undefined) {
          init.headers['Content-Type'] = 'application/json';
          init.body = JSON.stringify(body);
        }
        r = await fetch(path, init);
      } catch (e) {
        throw new ApiError(0, 'network', `the server cannot be reached (${e.message})`, null);
      }
      // Busy, or out of time (a re-plan): the server says when to come back.
      if ((r.status === 429 || r.status === 503) && attempt < 5) {
        await sleep(1000 * (Number(r.headers.get('Retry-After')) || 1));
        continue;
      }
      const text = await r.text();
      let doc = null;
      try {
        doc = text ? JSON.parse(text) : null;
      } catch (_) {
        doc = null;
      }
      if (!r.ok) {
        const e = (doc && doc.error) || {};
        throw new ApiError(r.status, e.code || `http_${r.status}`, e.message || text || r.statusText, e.field || null);
      }
      return { status: r.status, doc };
    }
  }

  // Errors go next to the field the API names; `slots` maps a field prefix to an element id.
  function clearErrors(root) {
    root.querySelectorAll('.error').forEach((e) => (e.textContent = ''));
    root.querySelectorAll('[aria-invalid]').forEach((e) => e.removeAttribute('aria-invalid'));
  }

  function showError(err, slots, fallback) {
    const field = err.field || '';
    let id = fallback;
    let best = -1;
    for (const [prefix, slot] of Object.entries(slots)) {
      if ((field === prefix || field.startsWith(prefix + '.') || field.startsWith(prefix + '[')) && prefix.length > best) {
        id = slot.error;
        best = prefix.length;
        for (const input of slot.inputs ? slot.inputs(field) : []) input.setAttribute('aria-invalid', 'true');
      }
    }
    const el = $(id);
    const prefix = err.status ? `${err.status} ${err.code}: ` : '';
    const hint = err.status === 401 ? ' (enter it as the API token at the foot of the page)' : '';
    el.textContent = prefix + err.message + hint;
  }

  // ---- Canvases ----------------------------------------------------------------------------

  // Sizes a canvas to its box at the device's pixel ratio; drawing is in CSS pixels.
  function setup(canvas) {
    if (!canvas.dataset.h) canvas.dataset.h = canvas.getAttribute('height');
    const w = canvas.clientWidth || 300;
    const h = Math.round(Math.min(Number(canvas.dataset.h), Math.max(260, w * 0.85)));
    canvas.style.height = h + 'px';
    const dpr = DPR();
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
    const ctx = canvas.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return { ctx, w, h };
  }

  // World mm to canvas px, y up.
  function fitView(points, w, h, pad = 30, minSpan = 100) {
    let [x0, x1, y0, y1] = [Infinity, -Infinity, Infinity, -Infinity];
    for (const [x, y] of points) {
      x0 = Math.min(x0, x);
      x1 = Math.max(x1, x);
      y0 = Math.min(y0, y);
      y1 = Math.max(y1, y);
    }
    if (!Number.isFinite(x0)) [x0, x1, y0, y1] = [-50, 350, -150, 150];
    const cx = (x0 + x1) / 2;
    const cy = (y0 + y1) / 2;
    const spanX = Math.max(x1 - x0, minSpan);
    const spanY = Math.max(y1 - y0, minSpan);
    const s = Math.min((w - 2 * pad) / spanX, (h - 2 * pad) / spanY);
    return { s, cx, cy, w, h };
  }
  const toPx = (v, [x, y]) => [v.w / 2 + (x - v.cx) * v.s, v.h / 2 - (y - v.cy) * v.s];
  const toMm = (v, px, py) => [v.cx + (px - v.w / 2) / v.s, v.cy - (py - v.h / 2) / v.s];

  function niceStep(raw) {
    const p = Math.pow(10, Math.floor(Math.log10(raw)));
    for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
    return 10 * p;
  }

  function grid(ctx, v, labels = true) {
    const minor = niceStep(12 / v.s);
    const major = minor * 5;
    const [xa, ya] = toMm(v, 0, v.h);
    const [xb, yb] = toMm(v, v.w, 0);
    ctx.save();
    ctx.lineWidth = 1;
    for (const [step, colour] of [[minor, '#eef0f4'], [major, '#d9dde5']]) {
      ctx.strokeStyle = colour;
      ctx.beginPath();
      for (let x = Math.ceil(xa / step) * step; x <= xb; x += step) {
        const [px] = toPx(v, [x, 0]);
        ctx.moveTo(Math.round(px) + 0.5, 0);
        ctx.lineTo(Math.round(px) + 0.5, v.h);
      }
      for (let y = Math.ceil(ya / step) * step; y <= yb; y += step) {
        const [, py] = toPx(v, [0, y]);
        ctx.moveTo(0, Math.round(py) + 0.5);
        ctx.lineTo(v.w, Math.round(py) + 0.5);
      }
      ctx.stroke();
    }
    if (labels) {
      ctx.fillStyle = '#7a8191';
      ctx.font = '11px system-ui, sans-serif';
      ctx.textBaseline = 'top';
      for (let x = Math.ceil(xa / major) * major; x <= xb; x += major) {
        const [px] = toPx(v, [x, 0]);
        ctx.fillText(`${Math.round(x)}`, px + 2, 2);
      }
      ctx.textBaseline = 'bottom';
      for (let y = Math.ceil(ya / major) * major; y <= yb; y += major) {
        const [, py] = toPx(v, [0, y]);
        ctx.fillText(`${Math.round(y)}`, 2, py - 1);
      }
      ctx.textBaseline = 'bottom';
      ctx.fillText('mm', v.w - 24, v.h - 3);
    }
    ctx.restore();
  }

  function scaleBar(ctx, v) {
    const mm = niceStep(80 / v.s);
    const px = mm * v.s;
    const [x, y] = [v.w - px - 40, v.h - 12];
    ctx.save();
    ctx.fillStyle = 'rgba(255,255,255,0.85)';
    ctx.fillRect(x - 6, y - 20, px + 12, 26);
    ctx.strokeStyle = '#333';
    ctx.fillStyle = '#333';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x, y);
    ctx.lineTo(x + px, y);
    ctx.stroke();
    ctx.font = '11px system-ui, sans-serif';
    ctx.textBaseline = 'alphabetic';
    ctx.fillText(`${mm} mm`, x, y - 5);
    ctx.restore();
  }

  function polyline(ctx, v, pts) {
    ctx.beginPath();
    pts.forEach((p, i) => {
      const [x, y] = toPx(v, p);
      if (i === 0) ctx.moveTo(x, y);
      else ctx.lineTo(x, y);
    });
    ctx.stroke();
  }

  function dot(ctx, x, y, r, fill, stroke) {
    ctx.beginPath();
    ctx.arc(x, y, r, 0, 2 * Math.PI);
    if (fill) {
      ctx.fillStyle = fill;
      ctx.fill();
    }
    if (stroke) {
      ctx.strokeStyle = stroke;
      ctx.stroke();
    }
  }

  // ---- Tabs --------------------------------------------------------------------------------

  const tabs = [$('tab-design'), $('tab-sweep')];
  function selectTab(tab, focus) {
    for (const t of tabs) {
      const on = t === tab;
      t.setAttribute('aria-selected', String(on));
      t.tabIndex = on ? 0 : -1;
      $(t.getAttribute('aria-controls')).hidden = !on;
    }
    if (focus) tab.focus();
    if (tab.id === 'tab-sweep') sweep.open();
    redrawAll();
  }
  tabs.forEach((t, i) => {
    t.addEventListener('click', () => selectTab(t, false));
    t.addEventListener('keydown', (e) => {
      if (e.key === 'ArrowRight' || e.key === 'ArrowLeft') {
        e.preventDefault();
        selectTab(tabs[(i + (e.key === 'ArrowRight' ? 1 : tabs.length - 1)) % tabs.length], true);
      }
    });
  });

  // ---- Target editor -----------------------------------------------------------------------

  const target = { points: [], history: [], view: null, drag: null };
  const targetCanvas = $('target-canvas');

  function remember() {
    target.history.push(JSON.stringify(target.points));
    if (target.history.length > 200) target.history.shift();
  }

  function setPoints(points, { fit = false, record = true } = {}) {
    if (record) remember();
    target.points = points.map(([x, y]) => [x, y]);
    if (fit) target.view = null;
    syncText();
    drawTarget();
  }

  function pathLength(pts) {
    let L = 0;
    for (let i = 1; i < pts.length; i++) L += Math.hypot(pts[i][0] - pts[i - 1][0], pts[i][1] - pts[i - 1][1]);
    return L;
  }

  function syncText() {
    $('points').value = target.points.map(([x, y]) => `${+x.toFixed(2)}, ${+y.toFixed(2)}`).join('\n');
    $('points').removeAttribute('aria-invalid');
    $('target-info').textContent = `${target.points.length} points, ${fmt(pathLength(target.points))} mm long`;
    $('undo').disabled = target.history.length === 0;
  }

  function drawTarget() {
    const { ctx, w, h } = setup(targetCanvas);
    if (!target.view || target.view.w !== w || target.view.h !== h) {
      const pts = target.points.length ? target.points : [[-20, -100], [420, 100]];
      target.view = fitView(pts, w, h, 40, 150);
    }
    const v = target.view;
    ctx.clearRect(0, 0, w, h);
    grid(ctx, v);
    if (target.points.length) {
      ctx.strokeStyle = css('--target');
      ctx.lineWidth = 3;
      ctx.lineJoin = 'round';
      polyline(ctx, v, target.points);
      const many = target.points.length > 30;
      target.points.forEach((p, i) => {
        const [x, y] = toPx(v, p);
        if (i === 0) dot(ctx, x, y, 6, '#137333');
        else if (i === target.points.length - 1) dot(ctx, x, y, 4.5, '#1d2330');
        else dot(ctx, x, y, many ? 2 : 4.5, many ? '#1d2330' : '#fff', many ? null : '#1d2330');
      });
    }
    scaleBar(ctx, v);
  }

  function nearestPoint(px, py) {
    let best = -1;
    let bestD = 10;
    target.points.forEach((p, i) => {
      const [x, y] = toPx(target.view, p);
      const d = Math.hypot(x - px, y - py);
      if (d < bestD) {
        best = i;
        bestD = d;
      }
    });
    return best;
  }

  const round = (x) => Math.round(x * 2) / 2;
  targetCanvas.addEventListener('pointerdown', (e) => {
    if (e.button !== 0) return;
    const r = targetCanvas.getBoundingClientRect();
    const px = e.clientX - r.left;
    const py = e.clientY - r.top;
    const i = nearestPoint(px, py);
    remember();
    if (i >= 0) {
      target.drag = { i, moved: false };
      targetCanvas.setPointerCapture(e.pointerId);
    } else {
      const [x, y] = toMm(target.view, px, py);
      target.points.push([round(x), round(y)]);
      syncText();
      drawTarget();
    }
  });
  targetCanvas.addEventListener('pointermove', (e) => {
    if (!target.drag) return;
    const r = targetCanvas.getBoundingClientRect();
    const [x, y] = toMm(target.view, e.clientX - r.left, e.clientY - r.top);
    target.points[target.drag.i] = [round(x), round(y)];
    target.drag.moved = true;
    syncText();
    drawTarget();
  });
  const endDrag = () => {
    // A click on a point that did not move it changes nothing to undo.
    if (target.drag && !target.drag.moved) target.history.pop();
    target.drag = null;
    syncText();
  };
  targetCanvas.addEventListener('pointerup', endDrag);
  targetCanvas.addEventListener('pointercancel', endDrag);

  $('undo').addEventListener('click', () => {
    if (!target.history.length) return;
    target.points = JSON.parse(target.history.pop());
    syncText();
    drawTarget();
  });
  $('clear').addEventListener('click', () => setPoints([]));
  $('fit').addEventListener('click', () => {
    target.view = null;
    drawTarget();
  });
  $('points').addEventListener('change', () => {
    const lines = $('points').value.split('\n').map((l) => l.trim()).filter((l) => l);
    const pts = [];
    for (const [k, line] of lines.entries()) {
      const parts = line.split(/[\s,;]+/).filter((s) => s).map(Number);
      if (parts.length !== 2 || !parts.every(Number.isFinite)) {
        $('err-target').textContent = `line ${k + 1}: expected two numbers "x, y" (got "${line}")`;
        $('points').setAttribute('aria-invalid', 'true');
        return;
      }
      pts.push(parts);
    }
    $('err-target').textContent = '';
    setPoints(pts, { fit: true });
  });

  for (const b of document.querySelectorAll('[data-preset]')) {
    b.addEventListener('click', () => {
      const job = PRESETS[b.dataset.preset];
      setPoints(job.target.points, { fit: true });
      $('tolerance').value = job.tolerance_mm;
      clearErrors($('view-design'));
    });
  }

  // ---- Bounds ------------------------------------------------------------------------------

  const PARAMS = [
    ['b', 'b, mm'], ['h', 'h, mm'], ['theta1', 'θ1, °'], ['theta2', 'θ2, °'], ['theta3', 'θ3, °'],
    ['theta_v', 'θv, °'], ['x_v', 'x_v, mm'], ['y_v', 'y_v, mm'],
  ];
  for (const [name, label] of PARAMS) {
    const tr = document.createElement('tr');
    tr.innerHTML = `<th scope="row">${label}</th>
      <td><input type="number" step="any" id="lo-${name}" aria-label="${label} lowest"></td>
      <td><input type="number" step="any" id="hi-${name}" aria-label="${label} highest"></td>`;
    $('bounds-rows').appendChild(tr);
  }
  $('bounds-clear').addEventListener('click', () => {
    for (const [name] of PARAMS) $(`lo-${name}`).value = $(`hi-${name}`).value = '';
  });

  // ---- Job ---------------------------------------------------------------------------------

  const JOB_SLOTS = {
    target: { error: 'err-target', inputs: () => [$('points')] },
    tolerance_mm: { error: 'err-tolerance_mm', inputs: () => [$('tolerance')] },
    'budget.seconds': { error: 'err-budget.seconds', inputs: () => [$('seconds')] },
    'budget.evaluations': { error: 'err-budget.evaluations', inputs: () => [$('evaluations')] },
    budget: { error: 'err-budget.seconds', inputs: () => [$('seconds'), $('evaluations')] },
    start: { error: 'err-start', inputs: () => [$('heading')] },
    bounds: {
      error: 'err-bounds',
      inputs: (field) => {
        const name = field.split('.')[1] ? field.split('.')[1].replace(/\[.*$/, '') : '';
        return PARAMS.some(([n]) => n === name) ? [$(`lo-${name}`), $(`hi-${name}`)] : [];
      },
    },
  };

  class InputError extends Error {
    constructor(field, message) {
      super(message);
      this.field = field;
    }
  }

  function number(input, field, { optional = false } = {}) {
    const text = input.value.trim();
    if (text === '') {
      if (optional) return undefined;
      throw new InputError(field, `${field}: is required`);
    }
    const x = Number(text);
    if (!Number.isFinite(x)) throw new InputError(field, `${field}: must be a number (got "${text}")`);
    return x;
  }

  function buildJob() {
    const job = { target: { points: target.points }, tolerance_mm: number($('tolerance'), 'tolerance_mm') };
    const seconds = number($('seconds'), 'budget.seconds', { optional: true });
    const evaluations = number($('evaluations'), 'budget.evaluations', { optional: true });
    if (seconds !== undefined || evaluations !== undefined) {
      job.budget = {};
      if (seconds !== undefined) job.budget.seconds = seconds;
      if (evaluations !== undefined) job.budget.evaluations = evaluations;
    }
    const heading = number($('heading'), 'start.heading_deg', { optional: true });
    if (heading !== undefined) job.start = { heading_deg: heading };
    const bounds = {};
    for (const [name] of PARAMS) {
      const lo = number($(`lo-${name}`), `bounds.${name}`, { optional: true });
      const hi = number($(`hi-${name}`), `bounds.${name}`, { optional: true });
      if (lo === undefined && hi === undefined) continue;
      if (lo === undefined || hi === undefined) throw new InputError(`bounds.${name}`, `bounds.${name}: give both lo and hi (equal values fix it)`);
      bounds[name] = [lo, hi];
    }
    if (Object.keys(bounds).length) job.bounds = bounds;
    return job;
  }

  let current = null; // the job followed: {id, token}
  function setRunning(on) {
    $('submit').disabled = on;
    $('cancel').disabled = !on;
  }

  function showProgress(out, job) {
    $('progress-box').hidden = false;
    const p = out.progress;
    const budget = job.budget || {};
    const maxEval = budget.evaluations || 200000;
    const maxSec = budget.seconds || 30;
    let frac = 0;
    let text;
    if (out.status === 'queued') text = 'Queued: waiting for a worker…';
    else if (!p) text = out.status === 'running' ? 'Starting…' : `${out.status}${out.cached ? ' (answered from the cache)' : ''}`;
    else {
      frac = Math.min(1, Math.max(p.evaluations / maxEval, p.elapsed_s / maxSec));
      text = `${out.status === 'running' ? 'Running' : out.status}: ${whole(p.evaluations)} of ${whole(maxEval)} evaluations · best error ` +
        `${p.best_error_mm === null || p.best_error_mm === undefined ? '–' : fmt(p.best_error_mm, 2) + ' mm'} · ${fmt(p.elapsed_s)} s of ${fmt(maxSec, 0)} s`;
    }
    if (['done', 'failed', 'cancelled'].includes(out.status)) frac = 1;
    $('progress').value = frac;
    $('progress-text').textContent = text;
  }

  $('job-form').addEventListener('submit', async (e) => {
    e.preventDefault();
    clearErrors($('view-design'));
    let job;
    try {
      job = buildJob();
    } catch (err) {
      showError(err, JOB_SLOTS, 'err-job');
      return;
    }
    const token = {};
    current = { id: null, token };
    // The last result goes while the next job runs, so what shows is never a mix of two.
    pause();
    crawl.ready = false;
    crawl.out = null;
    $('result').hidden = true;
    setRunning(true);
    try {
      let { doc: out } = await api('POST', '/v1/jobs', job);
      current.id = out.id;
      while (out.status === 'queued' || out.status === 'running') {
        showProgress(out, job);
        await sleep(300);
        if (current.token !== token) return;
        out = (await api('GET', `/v1/jobs/${out.id}`)).doc;
      }
      if (!out.result && out.status === 'done') out = (await api('GET', `/v1/jobs/${out.id}`)).doc;
      if (!out.job) out.job = job;
      showProgress(out, job);
      if (out.result) showResult(out);
      else if (out.status === 'cancelled') $('err-job').textContent = 'Cancelled before any answer was checked.';
      else $('err-job').textContent = `The job ${out.status}${out.error ? ': ' + out.error : ''}.`;
    } catch (err) {
      if (current.token === token) showError(err, JOB_SLOTS, 'err-job');
    } finally {
      if (current.token === token) setRunning(false);
    }
  });

  $('cancel').addEventListener('click', async () => {
    if (!current || !current.id) return;
    $('cancel').disabled = true;
    try {
      await api('DELETE', `/v1/jobs/${current.id}`);
    } catch (err) {
      // Finished meanwhile (409): the poll shows the result.
      if (err.status !== 409) showError(err, {}, 'err-job');
    }
  });

  // ---- Result ------------------------------------------------------------------------------

  let shown = null; // the job document shown: {out, ...}
  const pathCanvas = $('path-canvas');

  function showResult(out) {
    const r = out.result;
    const job = out.job;
    shown = { out };
    $('result').hidden = false;
    // A loop still running for the answer shown before stops at its next re-plan.
    Object.assign(whatif, { open: null, closed: null, replans: [], stop: whatif.running });
    $('whatif-summary').textContent = '';
    $('err-whatif').textContent = '';
    const e = r.error;
    $('result-summary').innerHTML = '';
    const verdict = document.createElement('span');
    // The verdict says whether the answer holds on a real table: robust, met at nominal only
    // (a miss, coloured as one), or not met.
    verdict.className = r.met ? 'met' : 'unmet';
    verdict.textContent = `${r.verdict || (r.met ? 'Within tolerance' : 'Not within tolerance')}.`;
    $('result-summary').append(verdict, ` Nominal Hausdorff error ${fmt(e.hausdorff_mm, 2)} mm against a tolerance of ${fmt(job.tolerance_mm, 2)} mm; ` +
      `search ended: ${r.ending}, ${whole(r.evaluations)} evaluations in ${fmt(r.seconds)} s${r.cached || out.cached ? ' (answered from the cache)' : ''}. Job ${out.id}.`);

    const dl = $('errors');
    dl.innerHTML = '';
    const fig = (k, val) => {
      const dt = document.createElement('dt');
      dt.textContent = k;
      const dd = document.createElement('dd');
      dd.textContent = val;
      dl.append(dt, dd);
    };
    fig('Hausdorff error', `${fmt(e.hausdorff_mm, 2)} mm`);
    fig('mean error', `${fmt(e.mean_mm, 2)} mm`);
    fig('end point error', `${fmt(e.final_mm, 2)} mm`);
    if (r.swept_hausdorff_mm != null) fig('Hausdorff over every step (swept)', `${fmt(r.swept_hausdorff_mm, 2)} mm`);
    if (r.convergence) {
      const c = r.convergence;
      fig(`fine step ${fmt(c.step_deg, 2)}°: off the reported path`, c.error_mm == null ? 'does not run' : `${fmt(c.error_mm, 2)} mm`);
    }
    for (const sc of (r.robust && r.robust.scenarios) || []) {
      if (sc.label === 'nominal') continue;
      fig(`Hausdorff at ${sc.label}`, sc.error ? `${fmt(sc.error.hausdorff_mm, 2)} mm${sc.met ? ' (met)' : ' (miss)'}` : (sc.failure && sc.failure.failure) || '–');
    }

    const tbody = $('schedule').querySelector('tbody');
    tbody.innerHTML = '';
    r.schedule.segments.forEach((seg, i) => {
      const cycles = r.predicted.cycles.filter((c) => c.segment === i);
      const dist = cycles.reduce((a, c) => a + c.step_mm, 0);
      const turn = cycles.reduce((a, c) => a + c.turn_deg, 0);
      const tr = document.createElement('tr');
      tr.innerHTML = `<td>${i + 1}</td><td>${fmt(seg.beta_min)}</td><td>${fmt(seg.beta_max)}</td><td>${whole(seg.cycles)}</td><td>${fmt(dist)}</td><td>${fmt(turn)}</td>`;
      tbody.appendChild(tr);
    });
    if (r.schedule.start) {
      const tr = document.createElement('tr');
      tr.innerHTML = `<td colspan="6">start: COM (${fmt(r.schedule.start.com[0])}, ${fmt(r.schedule.start.com[1])}) mm, heading ${fmt(r.schedule.start.heading_deg)}°</td>`;
      tbody.appendChild(tr);
    }
    designTable($('design-table'), r.design);

    const base = `/v1/jobs/${encodeURIComponent(out.id)}`;
    $('pattern').src = `${base}/pattern.svg`;
    const links = $('downloads');
    links.innerHTML = '';
    const blob = URL.createObjectURL(new Blob([JSON.stringify(r, null, 2) + '\n'], { type: 'application/json' }));
    for (const [name, href] of [['design.fold', `${base}/design.fold`], ['pattern.svg', `${base}/pattern.svg`], ['path.svg', `${base}/path.svg`], ['result.json', blob]]) {
      const li = document.createElement('li');
      const a = document.createElement('a');
      a.href = href;
      a.download = name;
      a.textContent = name;
      li.appendChild(a);
      links.appendChild(li);
    }
    drawPath();
    prepareCrawl(out);
    $('result-title').tabIndex = -1;
    $('result-title').focus({ preventScroll: false });
  }

  function designTable(table, d) {
    const t4 = 360 - d.theta1 - d.theta2 - d.theta3;
    const rows = [['b', `${fmt(d.b, 2)} mm`], ['h', `${fmt(d.h, 2)} mm`], ['θ1', `${fmt(d.theta1, 2)}°`], ['θ2', `${fmt(d.theta2, 2)}°`],
      ['θ3', `${fmt(d.theta3, 2)}°`], ['θ4', `${fmt(t4, 2)}°`], ['θv', `${fmt(d.theta_v, 2)}°`], ['vertex V (x_v, y_v)', `(${fmt(d.x_v, 2)}, ${fmt(d.y_v, 2)}) mm`]];
    table.querySelector('tbody').innerHTML = rows.map(([k, v]) => `<tr><th scope="row">${k}</th><td>${v}</td></tr>`).join('');
  }

  // A canvas cleared to a grid fitted to the target and `others`, with the target drawn over
  // its tolerance band: the start of every path plot.
  function targetPlot(canvas, tgt, others) {
    const { ctx, w, h } = setup(canvas);
    const v = fitView(tgt.concat(others), w, h, 30, 60);
    ctx.clearRect(0, 0, w, h);
    grid(ctx, v);
    ctx.lineJoin = ctx.lineCap = 'round';
    // The tolerance as a band about the target.
    ctx.strokeStyle = 'rgba(138,143,153,0.18)';
    ctx.lineWidth = Math.max(2, 2 * shown.out.job.tolerance_mm * v.s);
    polyline(ctx, v, tgt);
    ctx.strokeStyle = css('--target');
    ctx.lineWidth = 4;
    polyline(ctx, v, tgt);
    return { ctx, v };
  }

  function drawPath() {
    if (!shown) return;
    const r = shown.out.result;
    const tgt = shown.out.job.target.points;
    const path = r.predicted.path;
    const { ctx, v } = targetPlot(pathCanvas, tgt, path);
    ctx.strokeStyle = css('--predicted');
    ctx.lineWidth = 2;
    polyline(ctx, v, path);
    const cycles = r.predicted.cycles;
    path.forEach((p, i) => {
      const [x, y] = toPx(v, p);
      dot(ctx, x, y, path.length > 150 ? 1.6 : 2.4, css('--predicted'));
    });
    ctx.font = 'bold 11px system-ui, sans-serif';
    let label = null;
    for (let k = 1; k < cycles.length; k++) {
      if (cycles[k].segment === cycles[k - 1].segment) continue;
      const [x, y] = toPx(v, path[k]);
      ctx.fillStyle = css('--switch');
      ctx.fillRect(x - 4.5, y - 4.5, 9, 9);
      // The segment that starts here, unless it would sit on the last label.
      if (!label || Math.hypot(x - label[0], y - label[1]) > 16) {
        ctx.fillStyle = '#7a4300';
        ctx.fillText(`${cycles[k].segment + 1}`, x + 3, y - 7);
        label = [x, y];
      }
    }
    const [sx, sy] = toPx(v, path[0]);
    dot(ctx, sx, sy, 6, '#137333');
    ctx.fillStyle = '#137333';
    ctx.fillText('start', sx + 8, sy + 14);
    scaleBar(ctx, v);
  }

  // ---- Watch it crawl ----------------------------------------------------------------------

  const EDGE = ['E_A', 'E_B', 'E_C', 'E_D'];
  const CORNER = ['K_BL', 'K_BR', 'K_TR', 'K_TL'];

  // The four panels as polygons of point names, from the flat sheet (as the model builds them).
  function panelsOf(d) {
    const rad = Math.PI / 180;
    const theta = [d.theta1, d.theta2, d.theta3, 360 - d.theta1 - d.theta2 - d.theta3].map((t) => t * rad);
    const phi = [d.theta_v * rad];
    for (let i = 1; i < 4; i++) phi.push(phi[i - 1] + theta[i - 1]);
    const corners = [[-d.x_v, -d.y_v], [d.b - d.x_v, -d.y_v], [d.b - d.x_v, d.h - d.y_v], [-d.x_v, d.h - d.y_v]];
    const tau = 2 * Math.PI;
    const mod = (a) => ((a % tau) + tau) % tau;
    const inSector = [[], [], [], []];
    corners.forEach(([x, y], k) => {
      const ang = Math.atan2(y, x);
      let sector = [0, 1, 2, 3].find((i) => mod(ang - phi[i]) < theta[i]);
      if (sector === undefined) sector = 3;
      inSector[sector].push([mod(ang - phi[sector]), CORNER[k]]);
    });
    return [0, 1, 2, 3].map((i) => ['V', EDGE[i], ...inSector[i].sort((a, b) => a[0] - b[0]).map((c) => c[1]), EDGE[(i + 1) % 4]]);
  }

  const crawl = { ready: false, playing: false, p: 0, last: 0, raf: 0 };
  const crawlCanvas = $('crawl-canvas');

  async function prepareCrawl(out) {
    pause();
    crawl.ready = false;
    crawl.out = out;
    $('play').disabled = true;
    $('err-crawl').textContent = '';
    $('beta').textContent = '–';
    $('crawl-where').textContent = 'Folding the sheet…';
    const r = out.result;
    // A cycle of a segment repeats its first steady cycle moved rigidly (the model does not
    // depend on where the sheet is), so two cycles a segment give every frame at a small size.
    const short = { segments: r.schedule.segments.map((s) => ({ beta_min: s.beta_min, beta_max: s.beta_max, cycles: Math.min(s.cycles, 2) })) };
    if (r.schedule.start) short.start = r.schedule.start;
    let sim;
    try {
      sim = (await api('POST', '/v1/simulate', { design: r.design, schedule: short, options: out.job.options, steps: true, points: true })).doc;
    } catch (err) {
      showError(err, {}, 'err-crawl');
      $('crawl-where').textContent = '';
      return;
    }
    if (crawl.out !== out) return;
    const groups = [];
    let cur = [];
    let prev = null;
    for (const st of sim.steps) {
      // A cycle ends with its unfold; a fold between segments opens the next one.
      if (prev === 'deflate' && st.phase !== 'deflate') {
        groups.push(cur);
        cur = [];
      }
      cur.push(st);
      prev = st.phase;
    }
    if (cur.length) groups.push(cur);
    const templates = new Map();
    sim.cycles.forEach((c, i) => {
      const start = i === 0 ? sim.start : { com: sim.cycles[i - 1].com, heading_deg: sim.cycles[i - 1].heading_deg };
      if (groups[i]) templates.set(`${c.segment}:${c.cycle}`, { steps: groups[i], start });
    });
    const startHeading = r.schedule.start ? r.schedule.start.heading_deg : sim.start.heading_deg;
    const cycles = [];
    r.predicted.cycles.forEach((c, j) => {
      const t = templates.get(`${c.segment}:${Math.min(c.cycle, 1)}`);
      if (!t) return;
      const start = j === 0 ? { com: r.predicted.path[0], heading_deg: startHeading } : r.predicted.cycles[j - 1];
      const dh = (start.heading_deg - t.start.heading_deg) * Math.PI / 180;
      cycles.push({ c, steps: t.steps, cos: Math.cos(dh), sin: Math.sin(dh), from: t.start.com, to: start.com });
    });
    if (!cycles.length) {
      $('err-crawl').textContent = sim.failure ? `The sheet failed: ${sim.failure.failure} at β = ${fmt(sim.failure.beta)}°` : 'No cycles to show.';
      $('crawl-where').textContent = '';
      return;
    }
    crawl.cycles = cycles;
    crawl.panels = panelsOf(r.design);
    crawl.path = r.predicted.path;
    crawl.target = out.job.target.points;
    crawl.segments = r.schedule.segments;
    crawl.p = 0;
    crawl.ready = true;
    const n = cycles.length;
    // About 20 s for the whole schedule at the default speed.
    const speed = [1, 4, 16, 64].reduce((best, s) => (Math.abs(n / s - 20) < Math.abs(n / best - 20) ? s : best), 4);
    $('speed').value = String(speed);
    $('play').disabled = false;
    $('play').textContent = 'Play';
    drawCrawl();
  }

  function frameAt(p) {
    const n = crawl.cycles.length;
    const q = Math.min(Math.max(p, 0), n - 1e-9);
    const j = Math.floor(q);
    const cyc = crawl.cycles[j];
    const k = Math.min(cyc.steps.length - 1, Math.floor((q - j) * cyc.steps.length));
    return { j, cyc, st: cyc.steps[k] };
  }

  function place(cyc, [x, y, z]) {
    const dx = x - cyc.from[0];
    const dy = y - cyc.from[1];
    return [cyc.to[0] + cyc.cos * dx - cyc.sin * dy, cyc.to[1] + cyc.sin * dx + cyc.cos * dy, z];
  }

  function drawCrawl() {
    const { ctx, w, h } = setup(crawlCanvas);
    ctx.clearRect(0, 0, w, h);
    if (!crawl.ready) return;
    const d = crawl.out.result.design;
    const reach = 0.6 * Math.hypot(d.b, d.h);
    const { j, cyc, st } = frameAt(crawl.p);
    const com = place(cyc, [st.com[0], st.com[1], 0]);
    const extent = [];
    // Close up, the view follows the sheet and the grid moves under it.
    for (const [x, y] of $('follow').checked ? [com] : crawl.path.concat(crawl.target)) extent.push([x - reach, y - reach], [x + reach, y + reach]);
    const v = fitView(extent, w, h, 10, 100);
    grid(ctx, v, false);
    ctx.lineJoin = ctx.lineCap = 'round';
    ctx.strokeStyle = css('--target');
    ctx.lineWidth = 3;
    ctx.globalAlpha = 0.6;
    polyline(ctx, v, crawl.target);
    ctx.globalAlpha = 1;

    const pts = {};
    for (const [name, p] of Object.entries(st.points)) pts[name] = place(cyc, p);
    // The path so far.
    ctx.strokeStyle = css('--predicted');
    ctx.lineWidth = 2;
    polyline(ctx, v, crawl.path.slice(0, j + 1).concat([com]));

    // Panels lowest first, so the upper ones cover them as seen from above.
    const zmax = Math.max(1e-6, ...Object.values(pts).map((p) => p[2]));
    const panels = crawl.panels
      .map((names) => ({ names, z: names.reduce((a, n) => a + pts[n][2], 0) / names.length }))
      .sort((a, b) => a.z - b.z);
    for (const panel of panels) {
      const shade = Math.min(1, panel.z / zmax);
      ctx.fillStyle = `rgba(${Math.round(214 - 90 * shade)},${Math.round(226 - 80 * shade)},${Math.round(243 - 50 * shade)},0.88)`;
      ctx.strokeStyle = '#3b4252';
      ctx.lineWidth = 1;
      ctx.beginPath();
      panel.names.forEach((n, i) => {
        const [x, y] = toPx(v, pts[n]);
        if (i === 0) ctx.moveTo(x, y);
        else ctx.lineTo(x, y);
      });
      ctx.closePath();
      ctx.fill();
      ctx.stroke();
    }
    const [vx, vy] = toPx(v, pts.V);
    for (const e of EDGE) {
      const [x, y] = toPx(v, pts[e]);
      ctx.strokeStyle = e === 'E_C' ? css('--valley') : css('--mountain');
      ctx.setLineDash(e === 'E_C' ? [5, 3] : []);
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.moveTo(vx, vy);
      ctx.lineTo(x, y);
      ctx.stroke();
    }
    ctx.setLineDash([]);
    for (const c of st.contacts) {
      if (!pts[c.point]) continue;
      const [x, y] = toPx(v, pts[c.point]);
      dot(ctx, x, y, 4, '#111');
    }
    // The anchor is a point ("K_BR") or, since model 1.3, a resting edge ("E_C-K_BR"): ring
    // each of its ends.
    for (const name of st.anchor ? st.anchor.split('-') : []) {
      if (!pts[name]) continue;
      const [x, y] = toPx(v, pts[name]);
      ctx.lineWidth = 2.5;
      dot(ctx, x, y, 8, null, css('--switch'));
    }
    const [cx, cy] = toPx(v, com);
    ctx.strokeStyle = '#111';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(cx - 5, cy);
    ctx.lineTo(cx + 5, cy);
    ctx.moveTo(cx, cy - 5);
    ctx.lineTo(cx, cy + 5);
    ctx.stroke();
    scaleBar(ctx, v);

    const phase = { fold: 'slow fold', inflate: 'fast fold (inflating)', deflate: 'slow unfold (deflating)' }[st.phase] || st.phase;
    $('beta').textContent = `${fmt(st.beta)}°`;
    const seg = cyc.c.segment;
    $('crawl-where').textContent = `segment ${seg + 1} of ${crawl.segments.length} · cycle ${cyc.c.cycle + 1} of ${crawl.segments[seg].cycles} · ${phase} · ${st.hold}`;
    $('scrub').value = String(crawl.p / crawl.cycles.length);
  }

  function tick(now) {
    if (!crawl.playing) return;
    const dt = Math.min(0.1, (now - crawl.last) / 1000);
    crawl.last = now;
    crawl.p += dt * Number($('speed').value);
    if (crawl.p >= crawl.cycles.length) {
      crawl.p = crawl.cycles.length;
      drawCrawl();
      pause();
      $('play').textContent = 'Replay';
      return;
    }
    drawCrawl();
    crawl.raf = requestAnimationFrame(tick);
  }

  function play() {
    if (!crawl.ready) return;
    if (crawl.p >= crawl.cycles.length) crawl.p = 0;
    crawl.playing = true;
    crawl.last = performance.now();
    $('play').textContent = 'Pause';
    $('play').setAttribute('aria-pressed', 'true');
    crawl.raf = requestAnimationFrame(tick);
  }

  function pause() {
    crawl.playing = false;
    cancelAnimationFrame(crawl.raf);
    $('play').textContent = 'Play';
    $('play').setAttribute('aria-pressed', 'false');
  }

  $('play').addEventListener('click', () => (crawl.playing ? pause() : play()));
  $('follow').addEventListener('change', () => crawl.ready && drawCrawl());
  $('scrub').addEventListener('input', () => {
    if (!crawl.ready) return;
    crawl.p = Number($('scrub').value) * crawl.cycles.length;
    drawCrawl();
  });

  // ---- Sweep explorer ----------------------------------------------------------------------

  const MAX_POINTS = 4000;
  const N_COLOURS = ['--n0', '--n1', '--n2'];
  const nColour = (n) => css(N_COLOURS[n] || '--nx');
  const QUERY_SLOTS = {
    class: { error: 'err-class', inputs: () => [$('class')] },
    mode: { error: 'err-mode', inputs: () => [] },
    n_change: { error: 'err-n_change', inputs: () => [$('n-change')] },
    min_L: { error: 'err-min_L', inputs: () => [$('min-l')] },
    max_L: { error: 'err-max_L', inputs: () => [$('max-l')] },
  };

  const sweep = {
    opened: false,
    plots: {
      single: { canvas: $('plot-single'), rows: [], hits: [], note: 'Loading…' },
      three: { canvas: $('plot-three'), rows: [], hits: [], note: 'Loading…' },
    },
    selected: null,
    cursor: null,

    async open() {
      if (this.opened) return;
      this.opened = true;
      await this.loadSweeps();
    },

    async loadSweeps() {
      const select = $('sweep-id');
      try {
        const { doc } = await api('GET', '/v1/sweeps');
        select.innerHTML = '';
        for (const s of doc.sweeps.slice().reverse()) {
          const o = document.createElement('option');
          o.value = s.id;
          o.textContent = `#${s.id} · ${s.status} · ${whole(s.designs)}`;
          o.title = `${whole(s.stored)} of ${whole(s.designs)} designs stored, ${whole(s.counts.crawl)} crawl`;
          select.appendChild(o);
        }
        if (!doc.sweeps.length) {
          $('sweep-info').textContent = 'No sweep stored yet: run `origami-crawl sweep` (or POST /v1/sweeps) first.';
          this.plots.single.note = 'no sweep stored yet';
          this.plots.three.note = 'no sweep stored yet';
          this.draw();
          return;
        }
        await this.show();
      } catch (err) {
        this.plots.single.note = this.plots.three.note = 'the sweeps could not be listed';
        this.draw();
        showError(err, {}, 'err-sweep');
      }
    },

    params(extra) {
      const q = new URLSearchParams();
      const cls = extra.class !== undefined ? extra.class : $('class').value;
      if (cls) q.set('class', cls);
      // The table lists classified designs unless a class is chosen: the crawlers worth a look.
      else if (extra.table) q.set('classified', 'true');
      for (const m of document.querySelectorAll('input[name="mode"]:checked')) q.append('mode', m.value);
      if ($('n-change').value !== '') q.set('n_change', $('n-change').value);
      if ($('min-l').value.trim() !== '') q.set('min_L', $('min-l').value.trim());
      if ($('max-l').value.trim() !== '') q.set('max_L', $('max-l').value.trim());
      q.set('order', 'L');
      q.set('desc', 'true');
      q.set('limit', String(extra.limit || 1000));
      if (extra.cursor) q.set('cursor', extra.cursor);
      return q;
    },

    async rows(cls) {
      const id = $('sweep-id').value;
      let rows = [];
      let cursor = null;
      do {
        const { doc } = await api('GET', `/v1/sweeps/${id}/designs?${this.params({ class: cls, cursor })}`);
        rows = rows.concat(doc.rows);
        cursor = doc.next_cursor;
      } while (cursor && rows.length < MAX_POINTS);
      return { rows, more: !!cursor };
    },

    async show() {
      clearErrors($('view-sweep'));
      const id = $('sweep-id').value;
      if (!id) return;
      $('sweep-info').textContent = 'Loading…';
      const cls = $('class').value;
      const single = cls ? (['straight_only', 'turn_only'].includes(cls) ? [cls] : []) : ['straight_only', 'turn_only'];
      const three = cls ? (cls === 'three_modes' ? [cls] : []) : ['three_modes'];
      try {
        let more = false;
        const fetchAll = async (classes) => {
          let all = [];
          for (const c of classes) {
            const got = await this.rows(c);
            all = all.concat(got.rows);
            more = more || got.more;
          }
          return all;
        };
        this.plots.single.rows = await fetchAll(single);
        this.plots.three.rows = await fetchAll(three);
        this.plots.single.note = single.length ? '' : 'the class chosen is not single-mode';
        this.plots.three.note = three.length ? '' : 'the class chosen is not three modes';
        const { doc } = await api('GET', `/v1/sweeps/${id}/designs?${this.params({ limit: 25, table: true })}`);
        const tbody = $('sweep-table').querySelector('tbody');
        tbody.innerHTML = '';
        this.addRows(doc.rows);
        this.cursor = doc.next_cursor;
        $('sweep-more').hidden = !this.cursor;
        const n = this.plots.single.rows.length + this.plots.three.rows.length;
        $('sweep-info').textContent = `${whole(this.plots.single.rows.length)} single-mode and ${whole(this.plots.three.rows.length)} three-mode designs plotted` +
          (more ? ` (the ${whole(MAX_POINTS)} longest of each class)` : '') + (doc.rows.length ? '' : '; no design matches');
        if (!n && !doc.rows.length) this.selected = null;
        this.draw();
      } catch (err) {
        $('sweep-info').textContent = '';
        showError(err, QUERY_SLOTS, 'err-sweep-form');
      }
    },

    addRows(rows) {
      const tbody = $('sweep-table').querySelector('tbody');
      for (const row of rows) {
        const tr = document.createElement('tr');
        tr.dataset.id = row.id;
        tr.innerHTML = `<td>${row.id}</td><td>${row.class ? row.class.replace(/_/g, ' ') : row.valid ? 'unclassified' : '–'}</td><td>${row.n_change ?? '–'}</td><td>${fmt(row.L_mm)}</td><td>${fmt(row.kappa_T_deg)}</td><td></td>`;
        const b = document.createElement('button');
        b.type = 'button';
        b.textContent = 'Open';
        b.setAttribute('aria-label', `Open design ${row.id}`);
        b.addEventListener('click', () => this.openDesign(row.id));
        tr.lastChild.appendChild(b);
        if (this.selected && this.selected.id === row.id) tr.classList.add('selected');
        tbody.appendChild(tr);
      }
    },

    async more() {
      const id = $('sweep-id').value;
      try {
        const { doc } = await api('GET', `/v1/sweeps/${id}/designs?${this.params({ limit: 25, table: true, cursor: this.cursor })}`);
        this.addRows(doc.rows);
        this.cursor = doc.next_cursor;
        $('sweep-more').hidden = !this.cursor;
      } catch (err) {
        showError(err, QUERY_SLOTS, 'err-sweep-form');
      }
    },

    draw() {
      this.plot(this.plots.single, (r) => r.kappa_T_deg, (r) => r.L_mm / r.design.b, 'κ_T, °', 'L / b');
      this.plot(this.plots.three, (r) => r.L_T_mm / r.design.b, (r) => r.L_min_mm / r.design.b, 'L_T / b', 'L_min / b');
    },

    plot(pl, fx, fy, xlabel, ylabel) {
      const { ctx, w, h } = setup(pl.canvas);
      ctx.clearRect(0, 0, w, h);
      const m = { l: 52, r: 12, t: 24, b: 40 };
      const rows = pl.rows.filter((r) => Number.isFinite(fx(r)) && Number.isFinite(fy(r)));
      let [x0, x1, y0, y1] = [0, 1, 0, 1];
      // The axes hold 99.5 % of the points; the few beyond are drawn at the edge.
      const upTo = (values) => {
        const sorted = values.slice().sort((a, b) => a - b);
        return [sorted[0], sorted[Math.min(sorted.length - 1, Math.floor(sorted.length * 0.995))]];
      };
      if (rows.length) {
        [x0, x1] = upTo(rows.map(fx));
        [y0, y1] = upTo(rows.map(fy));
        x0 = Math.min(0, x0);
        y0 = Math.min(0, y0);
        if (x1 <= x0) x1 = x0 + 1;
        if (y1 <= y0) y1 = y0 + 1;
        x1 += (x1 - x0) * 0.04;
        y1 += (y1 - y0) * 0.04;
      }
      const X = (x) => m.l + ((Math.min(x, x1) - x0) / (x1 - x0)) * (w - m.l - m.r);
      const Y = (y) => h - m.b - ((Math.min(y, y1) - y0) / (y1 - y0)) * (h - m.t - m.b);
      const beyond = rows.filter((r) => fx(r) > x1 || fy(r) > y1).length;
      ctx.strokeStyle = '#c3c8d2';
      ctx.fillStyle = '#5b6475';
      ctx.font = '11px system-ui, sans-serif';
      ctx.lineWidth = 1;
      const xs = niceStep((x1 - x0) / 6);
      const ys = niceStep((y1 - y0) / 6);
      ctx.textAlign = 'center';
      ctx.textBaseline = 'top';
      for (let x = Math.ceil(x0 / xs) * xs; x <= x1; x += xs) {
        ctx.beginPath();
        ctx.moveTo(X(x), m.t);
        ctx.lineTo(X(x), h - m.b);
        ctx.stroke();
        ctx.fillText(+x.toFixed(6) + '', X(x), h - m.b + 4);
      }
      ctx.textAlign = 'right';
      ctx.textBaseline = 'middle';
      for (let y = Math.ceil(y0 / ys) * ys; y <= y1; y += ys) {
        ctx.beginPath();
        ctx.moveTo(m.l, Y(y));
        ctx.lineTo(w - m.r, Y(y));
        ctx.stroke();
        ctx.fillText(+y.toFixed(6) + '', m.l - 5, Y(y));
      }
      ctx.fillStyle = '#1d2330';
      ctx.font = '12px system-ui, sans-serif';
      ctx.textAlign = 'center';
      ctx.textBaseline = 'bottom';
      ctx.fillText(xlabel, m.l + (w - m.l - m.r) / 2, h - 4);
      ctx.save();
      ctx.translate(13, m.t + (h - m.t - m.b) / 2);
      ctx.rotate(-Math.PI / 2);
      ctx.textBaseline = 'middle';
      ctx.fillText(ylabel, 0, 0);
      ctx.restore();
      if (!rows.length) {
        ctx.fillStyle = '#5b6475';
        ctx.textBaseline = 'middle';
        ctx.fillText(pl.note || 'no design matches', m.l + (w - m.l - m.r) / 2, h / 2);
      }
      if (beyond) {
        ctx.fillStyle = '#5b6475';
        ctx.font = '11px system-ui, sans-serif';
        ctx.textAlign = 'right';
        ctx.textBaseline = 'top';
        ctx.fillText(`${beyond} beyond the axes, drawn at the edge`, w - m.r, 5);
      }
      pl.hits = [];
      // Higher N_change on top: the less efficient crawlers stand out.
      const order = rows.slice().sort((a, b) => (a.n_change ?? 9) - (b.n_change ?? 9));
      ctx.globalAlpha = 0.75;
      for (const r of order) {
        const px = X(fx(r));
        const py = Y(fy(r));
        dot(ctx, px, py, 3, nColour(r.n_change));
        pl.hits.push([px, py, r]);
      }
      ctx.globalAlpha = 1;
      const sel = this.selected && rows.find((r) => r.id === this.selected.id);
      if (sel) {
        ctx.lineWidth = 2;
        dot(ctx, X(fx(sel)), Y(fy(sel)), 7, null, '#111');
      }
    },

    hit(pl, e) {
      const rect = pl.canvas.getBoundingClientRect();
      const x = e.clientX - rect.left;
      const y = e.clientY - rect.top;
      let best = null;
      let bestD = 9;
      for (const [px, py, r] of pl.hits) {
        const d = Math.hypot(px - x, py - y);
        if (d < bestD) {
          best = r;
          bestD = d;
        }
      }
      if (best) this.openDesign(best.id);
    },

    async openDesign(id) {
      try {
        const { doc: d } = await api('GET', `/v1/designs/${id}`);
        this.selected = d;
        $('design-detail').hidden = false;
        $('detail-title').textContent = `Design ${d.id} (sweep ${d.sweep_id})`;
        const rows = [['class', (d.class || '–').replace(/_/g, ' ')], ['N_change', d.n_change ?? '–'], ['L', `${fmt(d.L_mm)} mm`], ['κ_T', `${fmt(d.kappa_T_deg)}°`],
          ['L_min', `${fmt(d.L_min_mm)} mm`], ['L_T', `${fmt(d.L_T_mm)} mm`], ['α', `${fmt(d.alpha_deg)}°`]];
        const t = $('detail-table');
        designTable(t, d.design);
        t.querySelector('tbody').insertAdjacentHTML('afterbegin', rows.map(([k, v]) => `<tr><th scope="row">${k}</th><td>${v}</td></tr>`).join(''));
        $('detail-pattern').src = `/v1/designs/${d.id}/pattern.svg`;
        $('detail-trajectory').src = `/v1/designs/${d.id}/trajectory.svg`;
        for (const tr of $('sweep-table').querySelectorAll('tr')) tr.classList.toggle('selected', tr.dataset.id === String(d.id));
        this.draw();
      } catch (err) {
        showError(err, {}, 'err-sweep-form');
      }
    },

    useDesign() {
      const d = this.selected && this.selected.design;
      if (!d) return;
      const m = Math.max(0, Number($('use-margin').value) || 0) / 100;
      const clamp = (x, lo, hi) => Math.min(hi, Math.max(lo, x));
      const r6 = (x) => +x.toFixed(6);
      const span = (name, v) => {
        let [lo, hi] = [v * (1 - m), v * (1 + m)];
        if (lo > hi) [lo, hi] = [hi, lo];
        if (name.startsWith('theta') && name !== 'theta_v') [lo, hi] = [clamp(lo, 1, 179), clamp(hi, 1, 179)];
        if (name === 'theta_v') [lo, hi] = [clamp(lo, -360, 360), clamp(hi, -360, 360)];
        return [r6(lo), r6(hi)];
      };
      for (const [name] of PARAMS) {
        const [lo, hi] = span(name, d[name]);
        $(`lo-${name}`).value = lo;
        $(`hi-${name}`).value = hi;
      }
      selectTab(tabs[0], false);
      $('bounds-box').open = true;
      $('err-bounds').textContent = '';
      $('lo-b').focus();
      $('bounds-box').scrollIntoView({ block: 'center' });
    },
  };

  $('sweep-form').addEventListener('submit', (e) => {
    e.preventDefault();
    sweep.show();
  });
  $('sweep-id').addEventListener('change', () => sweep.show());
  $('sweep-more').addEventListener('click', () => sweep.more());
  $('use-design').addEventListener('click', () => sweep.useDesign());
  for (const pl of Object.values(sweep.plots)) pl.canvas.addEventListener('click', (e) => sweep.hit(pl, e));

  // ---- What if the table differs -------------------------------------------------------------

  // The closed loop over the API: the world is POST /v1/simulate under the truth's options, the
  // controller sees its cycle-end poses every K cycles and asks POST /v1/jobs/{id}/replan.
  const whatif = { open: null, closed: null, replans: [], running: false };

  // The job's friction with μ90/μ0 multiplied by f and μ at 0° kept (as the service scales it).
  function scaledFriction(law, f) {
    if (f === 1) return law;
    if (law.kind === 'constant') return { kind: 'sine', mu0: law.mu, mu90: law.mu * f };
    if (law.kind === 'sine') return { kind: 'sine', mu0: law.mu0, mu90: law.mu90 * f };
    return { kind: 'table', points: law.points.map(([psi, mu]) => [psi, mu * (1 + (f - 1) * Math.sin(psi * Math.PI / 180))]) };
  }

  const cyclesOf = (segments) => segments.reduce((a, s) => a + s.cycles, 0);

  // The segments after the first `n` cycles, and the first `n` of them.
  function afterCycles(segments, n) {
    const out = [];
    for (const s of segments) {
      if (n >= s.cycles) { n -= s.cycles; continue; }
      out.push({ ...s, cycles: s.cycles - n });
      n = 0;
    }
    return out;
  }
  function firstCycles(segments, n) {
    const out = [];
    for (const s of segments) {
      if (n <= 0) break;
      const k = Math.min(n, s.cycles);
      out.push({ ...s, cycles: k });
      n -= k;
    }
    return out;
  }

  // The Run button stops a loop that is running.
  function whatIfButton() {
    if (whatif.running) whatif.stop = true;
    else runWhatIf();
  }

  async function runWhatIf() {
    if (!shown || whatif.running) return;
    const out = shown.out;
    const r = out.result;
    const job = out.job;
    const ratio = Number($('whatif-ratio').value);
    const offset = Number($('whatif-offset').value);
    const every = Number($('whatif-every').value);
    const truth = { ...job.options, friction: scaledFriction(job.options.friction, ratio), beta_offset_deg: (job.options.beta_offset_deg || 0) + offset };
    const path = (sim) => [sim.start.com].concat(sim.cycles.map((c) => c.com));
    whatif.running = true;
    whatif.stop = false;
    $('whatif-run').textContent = 'Stop';
    $('err-whatif').textContent = '';
    whatif.replans = [];
    whatif.closed = null;
    try {
      const open = (await api('POST', '/v1/simulate', { design: r.design, schedule: r.schedule, options: truth })).doc;
      whatif.open = path(open);
      let plan = r.schedule;
      let from = 0;
      const executed = { start: r.schedule.start, segments: [] };
      const observed = [];
      // A bound on the loop: the answer's cycles four times over.
      const cap = 4 * cyclesOf(r.schedule.segments) + 50;
      let fit = null;
      let note = '';
      while (cyclesOf(executed.segments) < cap && !whatif.stop) {
        const chunk = firstCycles(afterCycles(plan.segments, cyclesOf(executed.segments) - from), every);
        if (!chunk.length) break;
        for (const s of chunk) {
          const last = executed.segments[executed.segments.length - 1];
          if (last && last.beta_min === s.beta_min && last.beta_max === s.beta_max) last.cycles += s.cycles;
          else executed.segments.push({ ...s });
        }
        const world = (await api('POST', '/v1/simulate', { design: r.design, schedule: executed, options: truth })).doc;
        whatif.closed = path(world);
        if (world.failure) { note = ` The world could not run the schedule (${world.failure.failure}).`; break; }
        const seen = world.cycles[world.cycles.length - 1];
        observed.push({ cycles_done: world.cycles.length, com: seen.com, heading_deg: seen.heading_deg });
        const rp = (await api('POST', `/v1/jobs/${encodeURIComponent(out.id)}/replan`, { executed, observed, following: { schedule: plan, from_cycle: from } })).doc;
        whatif.replans.push(seen.com);
        fit = rp.result.fitted;
        drawWhatIf();
        $('whatif-summary').textContent = `${observed.length} re-plans so far; fit μ90/μ0 ×${fmt(fit.friction_ratio, 3)}, β offset ${fmt(fit.beta_offset_deg, 2)}°…`;
        if (fit.reached_end || rp.result.schedule.segments.length === 0) break;
        plan = rp.result.schedule;
        from = world.cycles.length;
      }
      const err = (pts) => hausdorff(job.target.points, pts);
      const tol = job.tolerance_mm;
      const eo = err(whatif.open);
      const met = (e) => (e <= tol ? 'met' : 'missed');
      let closed;
      if (whatif.stop && whatif.closed) {
        // Cut short, the path cannot be held to the whole target: how far it strays from it.
        closed = `closed loop stopped after ${cyclesOf(executed.segments)} cycles, its path so far within ${fmt(hausdorff(job.target.points, whatif.closed, true), 2)} mm of the target`;
      } else {
        const ec = err(whatif.closed || whatif.open);
        closed = `closed loop ${fmt(ec, 2)} mm from the target (${met(ec)})`;
        if (cyclesOf(executed.segments) >= cap) note += ` Stopped at ${cap} cycles (four times the answer's, and 50): the plans did not reach the end.`;
      }
      $('whatif-summary').textContent = `Open loop ${fmt(eo, 2)} mm from the target (${met(eo)}), ${closed}; tolerance ${fmt(tol, 2)} mm; ${whatif.replans.length} re-plans` +
        (fit ? `, last fit μ90/μ0 ×${fmt(fit.friction_ratio, 3)} (world ×${fmt(ratio, 2)}), β offset ${fmt(fit.beta_offset_deg, 2)}° (world ${fmt(offset, 2)}°).` : '.') + note;
    } catch (e) {
      showError(e, {}, 'err-whatif');
    } finally {
      whatif.running = false;
      $('whatif-run').textContent = 'Run';
      drawWhatIf();
    }
  }

  // The symmetric Hausdorff distance between two polylines, both resampled at 0.5 mm (as the
  // service measures it, by brute force: the paths here are short); one-sided, how far `b`
  // strays from `a`.
  function hausdorff(a, b, oneSided = false) {
    const dense = (pts) => {
      const out = [pts[0]];
      for (let i = 1; i < pts.length; i++) {
        const [p, q] = [pts[i - 1], pts[i]];
        const n = Math.max(1, Math.ceil(Math.hypot(q[0] - p[0], q[1] - p[1]) / 0.5));
        for (let k = 1; k <= n; k++) out.push([p[0] + (q[0] - p[0]) * k / n, p[1] + (q[1] - p[1]) * k / n]);
      }
      return out;
    };
    const seg = (p, u, w) => {
      const [dx, dy] = [w[0] - u[0], w[1] - u[1]];
      const l2 = dx * dx + dy * dy;
      const t = l2 > 0 ? Math.min(1, Math.max(0, ((p[0] - u[0]) * dx + (p[1] - u[1]) * dy) / l2)) : 0;
      return Math.hypot(p[0] - u[0] - t * dx, p[1] - u[1] - t * dy);
    };
    const far = (from, to) => Math.max(...dense(from).map((p) => {
      let d = to.length === 1 ? Math.hypot(p[0] - to[0][0], p[1] - to[0][1]) : Infinity;
      for (let i = 1; i < to.length; i++) d = Math.min(d, seg(p, to[i - 1], to[i]));
      return d;
    }));
    return oneSided ? far(b, a) : Math.max(far(a, b), far(b, a));
  }

  function drawWhatIf() {
    if (!shown) return;
    const canvas = $('whatif-canvas');
    const tgt = shown.out.job.target.points;
    const paths = [whatif.open, whatif.closed].filter(Boolean);
    const { ctx, v } = targetPlot(canvas, tgt, [].concat(...paths));
    if (whatif.open) {
      ctx.strokeStyle = css('--switch');
      ctx.lineWidth = 2;
      ctx.setLineDash([6, 4]);
      polyline(ctx, v, whatif.open);
      ctx.setLineDash([]);
    }
    if (whatif.closed) {
      ctx.strokeStyle = css('--predicted');
      ctx.lineWidth = 2;
      polyline(ctx, v, whatif.closed);
    }
    for (const p of whatif.replans) {
      const [x, y] = toPx(v, p);
      ctx.fillStyle = css('--switch');
      ctx.fillRect(x - 4, y - 4, 8, 8);
    }
    scaleBar(ctx, v);
  }

  const signed = (x, d) => `${x >= 0 ? '+' : '−'}${fmt(Math.abs(x), d)}`;
  $('whatif-ratio').addEventListener('input', () => { $('whatif-ratio-out').textContent = fmt(Number($('whatif-ratio').value), 2); });
  $('whatif-offset').addEventListener('input', () => { $('whatif-offset-out').textContent = signed(Number($('whatif-offset').value), 2); });
  $('whatif-run').addEventListener('click', whatIfButton);

  // ---- Start -------------------------------------------------------------------------------

  function redrawAll() {
    if (!$('view-design').hidden) {
      drawTarget();
      drawPath();
      drawWhatIf();
      if (crawl.ready) drawCrawl();
    } else sweep.draw();
  }
  let resizeTimer = 0;
  window.addEventListener('resize', () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => {
      target.view = null;
      redrawAll();
    }, 100);
  });

  setPoints(PRESETS['s-curve'].target.points, { fit: true, record: false });
  $('tolerance').value = PRESETS['s-curve'].tolerance_mm;
  if (location.hash === '#sweeps') selectTab(tabs[1], false);
})();
