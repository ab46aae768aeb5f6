// A job from the form: read strictly, submitted, followed to its end (or cancelled) with its
// progress shown, its answer handed to the result.

import { api, clearErrors, showError } from './api.js';
import { PARAMS } from './bounds.js';
import { crawl, pause } from './crawl.js';
import { $ } from './dom.js';
import { showResult } from './result.js';
import { target } from './target.js';
import { fmt, sleep, whole } from './util.js';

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
  const maxEval = budget.evaluations || 20000;
  const maxSec = budget.seconds;
  let frac = 0;
  let text;
  if (out.status === 'queued') text = 'Queued: waiting for a worker…';
  else if (!p) text = out.status === 'running' ? 'Starting…' : `${out.status}${out.cached ? ' (answered from the cache)' : ''}`;
  else {
    frac = Math.min(1, Math.max(p.evaluations / maxEval, maxSec ? p.elapsed_s / maxSec : 0));
    text = `${out.status === 'running' ? 'Running' : out.status}: ${whole(p.evaluations)} of ${whole(maxEval)} evaluations · best error ` +
      `${p.best_error_mm === null || p.best_error_mm === undefined ? '–' : fmt(p.best_error_mm, 2) + ' mm'} · ${fmt(p.elapsed_s)} s` +
      (maxSec ? ` of ${fmt(maxSec, 0)} s` : '');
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
