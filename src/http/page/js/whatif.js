// What if the table differs from the model: the answer run open loop and closed loop, re-planned
// over the API, against a world whose friction and fold angle are off.

import { api, showError } from './api.js';
import { polyline, scaleBar, toPx } from './canvas.js';
import { $, css } from './dom.js';
import { shown, targetPlot } from './result.js';
import { fmt } from './util.js';

// The closed loop over the API: the world is POST /v1/simulate under the truth's options, the
// controller sees its cycle-end poses every K cycles and asks POST /v1/jobs/{id}/replan.
export const whatif = { open: null, closed: null, replans: [], running: false };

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
      (fit ? `, last fit μ90/μ0 ${fitted(fit, 'friction_ratio', `×${fmt(fit.friction_ratio, 3)}`)} (world ×${fmt(ratio, 2)}), β offset ${fitted(fit, 'beta_offset_deg', `${fmt(fit.beta_offset_deg, 2)}°`)} (world ${fmt(offset, 2)}°).` : '.') + note;
  } catch (e) {
    showError(e, {}, 'err-whatif');
  } finally {
    whatif.running = false;
    $('whatif-run').textContent = 'Run';
    drawWhatIf();
  }
}

// A fitted value, or the job's own where the fit did not move it or the poses could not tell
// it apart.
function fitted(fit, name, value) {
  const own = !(fit.fitted || []).includes(name) || (fit.undetermined || []).includes(name);
  return own ? `${value} (the job's own: the poses did not determine it)` : value;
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

export function drawWhatIf() {
  if (!shown) return;
  const canvas = $('whatif-canvas');
  const tgt = shown.out.job.target.points;
  const paths = [whatif.open, whatif.closed].filter(Boolean);
  const { ctx, v } = targetPlot(canvas, tgt, [].concat(...paths));
  // The open loop's dashes over the closed loop's line: where the two paths are one, both show.
  if (whatif.closed) {
    ctx.strokeStyle = css('--predicted');
    ctx.lineWidth = 3;
    polyline(ctx, v, whatif.closed);
  }
  if (whatif.open) {
    ctx.strokeStyle = css('--switch');
    ctx.lineWidth = 2;
    ctx.setLineDash([6, 4]);
    polyline(ctx, v, whatif.open);
    ctx.setLineDash([]);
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
