// A job's answer: the verdict, what it would take, the error figures, the schedule, the
// sheet, the downloads and the predicted path over the target.

import { dot, fitView, grid, polyline, scaleBar, setup, toPx } from './canvas.js';
import { prepareCrawl } from './crawl.js';
import { $, css, elem, keyRow } from './dom.js';
import { fmt, whole } from './util.js';
import { whatif } from './whatif.js';

// The job document shown: {out, ...}. Set here only: other modules read it (an import is a
// live, read-only view of it).
export let shown = null;
const pathCanvas = $('path-canvas');

// What the answer would take, beside the verdict: the service's own summary (the radius the
// target asks for against the sheets' tightest robust turns, the tolerance and box it holds
// in), and its suggestions.
function showCapability(c) {
  $('capability').hidden = !c;
  if (!c) return;
  $('capability-summary').textContent = c.summary ? `${c.summary}.` : '';
  $('capability-suggestions').replaceChildren(...(c.suggestions || []).map((s) => elem('li', `${s}.`)));
}

export function showResult(out) {
  const r = out.result;
  const job = out.job;
  shown = { out };
  $('result').hidden = false;
  // A loop still running for the answer shown before stops at its next re-plan.
  Object.assign(whatif, { open: null, closed: null, replans: [], stop: whatif.running });
  $('whatif-summary').textContent = '';
  $('err-whatif').textContent = '';
  const e = r.error;
  const verdict = document.createElement('span');
  // The verdict says whether the answer holds on a real table: robust, met at nominal only
  // (a miss, coloured as one), or not met.
  verdict.className = r.met ? 'met' : 'unmet';
  verdict.textContent = `${r.verdict || (r.met ? 'Within tolerance' : 'Not within tolerance')}.`;
  $('result-summary').replaceChildren(verdict, ` Nominal Hausdorff error ${fmt(e.hausdorff_mm, 2)} mm against a tolerance of ${fmt(job.tolerance_mm, 2)} mm; ` +
    `search ended: ${r.ending}, ${whole(r.evaluations)} evaluations in ${fmt(r.seconds)} s${r.cached || out.cached ? ' (answered from the cache)' : ''}. Job ${out.id}.`);

  showCapability(r.capability);

  const dl = $('errors');
  dl.replaceChildren();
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
  tbody.replaceChildren();
  r.schedule.segments.forEach((seg, i) => {
    const cycles = r.predicted.cycles.filter((c) => c.segment === i);
    const dist = cycles.reduce((a, c) => a + c.step_mm, 0);
    const turn = cycles.reduce((a, c) => a + c.turn_deg, 0);
    tbody.appendChild(elem('tr', ...[i + 1, fmt(seg.beta_min), fmt(seg.beta_max), whole(seg.cycles), fmt(dist), fmt(turn)].map((x) => elem('td', x))));
  });
  if (r.schedule.start) {
    const td = elem('td', `start: COM (${fmt(r.schedule.start.com[0])}, ${fmt(r.schedule.start.com[1])}) mm, heading ${fmt(r.schedule.start.heading_deg)}°`);
    td.colSpan = 6;
    tbody.appendChild(elem('tr', td));
  }
  designTable($('design-table'), r.design);

  const base = `/v1/jobs/${encodeURIComponent(out.id)}`;
  $('pattern').src = `${base}/pattern.svg`;
  const links = $('downloads');
  links.replaceChildren();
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

export function designTable(table, d) {
  const t4 = 360 - d.theta1 - d.theta2 - d.theta3;
  const rows = [['b', `${fmt(d.b, 2)} mm`], ['h', `${fmt(d.h, 2)} mm`], ['θ1', `${fmt(d.theta1, 2)}°`], ['θ2', `${fmt(d.theta2, 2)}°`],
    ['θ3', `${fmt(d.theta3, 2)}°`], ['θ4', `${fmt(t4, 2)}°`], ['θv', `${fmt(d.theta_v, 2)}°`], ['vertex V (x_v, y_v)', `(${fmt(d.x_v, 2)}, ${fmt(d.y_v, 2)}) mm`]];
  table.querySelector('tbody').replaceChildren(...rows.map(keyRow));
}

// A canvas cleared to a grid fitted to the target and `others`, with the target drawn over
// its tolerance band: the start of every path plot.
export function targetPlot(canvas, tgt, others) {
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

export function drawPath() {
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
