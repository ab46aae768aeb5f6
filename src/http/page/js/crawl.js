// The answer's sheet crawling, frame by frame from the model's own steps, with play, pause
// and a scrubber.

import { api, showError } from './api.js';
import { dot, fitView, grid, polyline, scaleBar, setup, toPx } from './canvas.js';
import { $, css } from './dom.js';
import { fmt } from './util.js';

const EDGE = ['E_A', 'E_B', 'E_C', 'E_D'];

export const crawl = { ready: false, playing: false, p: 0, last: 0, raf: 0 };
const crawlCanvas = $('crawl-canvas');

export async function prepareCrawl(out) {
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
  // The flat sheet's four panels, as polygons of the steps' point names.
  crawl.panels = sim.panels;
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

export function drawCrawl() {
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

export function pause() {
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
