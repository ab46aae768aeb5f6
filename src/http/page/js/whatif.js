// What if the table differs from the model: the answer run open loop and closed loop, re-planned
// over the API, against a world whose friction and fold angle are off.

import { api, showError } from './api.js';
import { polyline, scaleBar, toPx } from './canvas.js';
import { $, css } from './dom.js';
import { shown, targetPlot } from './result.js';
import { fmt, sleep, whole } from './util.js';

// The closed loop is the service's (POST /v1/jobs/{id}/track, a job of its own): the world,
// the looks and the re-plans are run there; the page shows its progress and draws its paths.
export const whatif = { open: null, closed: null, replans: [], running: false, stop: false };

// The Run button stops a loop that is running.
function whatIfButton() {
  if (whatif.running) whatif.stop = true;
  else runWhatIf();
}

const FINAL = ['done', 'failed', 'cancelled'];

async function runWhatIf() {
  if (!shown || whatif.running) return;
  const out = shown.out;
  const job = out.job;
  const ratio = Number($('whatif-ratio').value);
  const offset = Number($('whatif-offset').value);
  const every = Number($('whatif-every').value);
  whatif.running = true;
  whatif.stop = false;
  $('whatif-run').textContent = 'Stop';
  $('err-whatif').textContent = '';
  Object.assign(whatif, { open: null, closed: null, replans: [] });
  drawWhatIf();
  try {
    const asked = { friction_ratio: ratio, beta_offset_deg: offset, every };
    let run = (await api('POST', `/v1/jobs/${encodeURIComponent(out.id)}/track`, asked)).doc;
    const url = `/v1/jobs/${encodeURIComponent(run.id)}`;
    let cancelling = false;
    while (!FINAL.includes(run.status)) {
      if (whatif.stop && !cancelling) {
        cancelling = true;
        run = (await api('DELETE', url)).doc;
        continue;
      }
      await sleep(250);
      run = (await api('GET', url)).doc;
      const p = run.progress;
      if (p && !FINAL.includes(run.status)) {
        $('whatif-summary').textContent = `${whole(p.evaluations)} re-plans so far, ${whole(p.cycles_done ?? 0)} cycles run…`;
      }
    }
    const t = run.result;
    if (!t) {
      $('whatif-summary').textContent = run.status === 'failed' ? '' : 'Stopped before the first look.';
      if (run.status === 'failed') $('err-whatif').textContent = `The run failed: ${run.error}`;
      return;
    }
    whatif.open = t.open_loop;
    whatif.closed = t.closed_loop;
    whatif.replans = t.replans.map((r) => r.observed.com);
    const met = (m) => (m ? 'met' : 'missed');
    const mm = (e) => (e ? `${fmt(e.hausdorff_mm, 2)} mm (its end ${fmt(e.final_mm, 2)} mm)` : 'could not run');
    const cycles = t.closed_loop.length - 1;
    const closed = t.cancelled
      ? `closed loop stopped after ${whole(cycles)} cycles, short of the target's end`
      : `closed loop ${mm(t.closed_loop_error)} from the target (${met(t.closed_met)})`;
    const last = t.replans[t.replans.length - 1];
    const own = " (the job's own: the poses did not determine it)";
    const fit = last
      ? `, last fit μ90/μ0 ×${fmt(last.friction_ratio, 3)}${last.ratio_undetermined ? own : ''} (world ×${fmt(ratio, 2)}), β offset ${fmt(last.beta_offset_deg, 2)}° (world ${fmt(offset, 2)}°).`
      : '.';
    $('whatif-summary').textContent =
      `Open loop ${mm(t.open_loop_error)} from the target (${met(t.open_met)}), ${closed}; tolerance ${fmt(job.tolerance_mm, 2)} mm; ${t.replans.length} re-plans` +
      fit + (t.failure ? ` The world could not run the schedule (${t.failure}).` : '');
  } catch (e) {
    showError(e, {}, 'err-whatif');
  } finally {
    whatif.running = false;
    $('whatif-run').textContent = 'Run';
    drawWhatIf();
  }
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
