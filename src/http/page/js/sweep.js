// The sweep explorer: the stored sweeps, their designs plotted and listed under a filter, a
// design opened and made a job's start, and a small sweep run for a database with none.

import { api, clearErrors, showError } from './api.js';
import { PARAMS } from './bounds.js';
import { dot, niceStep, setup } from './canvas.js';
import { $, css, elem, keyRow } from './dom.js';
import { designTable } from './result.js';
import { selectTab, tabs } from './tabs.js';
import { fmt, sleep, whole } from './util.js';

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

export const sweep = {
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
      select.replaceChildren();
      for (const s of doc.sweeps.slice().reverse()) {
        const o = document.createElement('option');
        o.value = s.id;
        // The atlas: what searches start from, built in the background after the sweep.
        const atlas = !s.atlas ? 'no atlas yet'
          : s.atlas.status === 'building' ? `atlas building, ${whole(s.atlas.looked_at || 0)} of ${whole(s.designs)} designs looked at`
          : `atlas ${s.atlas.status}, ${whole(s.atlas.entries)} designs`;
        o.textContent = `#${s.id} · ${s.status} · ${whole(s.designs)} · ${atlas}`;
        o.title = `${whole(s.stored)} of ${whole(s.designs)} designs stored, ${whole(s.counts.crawl)} crawl; ${atlas}`;
        select.appendChild(o);
      }
      if (!doc.sweeps.length) {
        $('sweep-info').textContent = 'No sweep stored yet: run a small one below, or `origami-crawl sweep` (or POST /v1/sweeps).';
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
      tbody.replaceChildren();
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
      const b = elem('button', 'Open');
      b.type = 'button';
      b.setAttribute('aria-label', `Open design ${row.id}`);
      b.addEventListener('click', () => this.openDesign(row.id));
      const cls = row.class ? row.class.replace(/_/g, ' ') : row.valid ? 'unclassified' : '–';
      const tr = elem('tr', ...[row.id, cls, row.n_change ?? '–', fmt(row.L_mm), fmt(row.kappa_T_deg)].map((x) => elem('td', x)), elem('td', b));
      tr.dataset.id = row.id;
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
      t.querySelector('tbody').prepend(...rows.map(keyRow));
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

// A small grid, for a database with no sweep yet: POST /v1/sweeps, then its progress.
const SMALL_GRID = {
  b: [90], h: [90, 135], theta1: [60, 100, 140], theta2: [40, 80, 120], theta3: [40, 80],
  theta_v: [10, 50, 90, 130, 170, 210, 250, 290, 330], x_v: [27, 45, 63], y_v: [36, 54, 72],
};

async function runSmallSweep() {
  const button = $('sweep-run');
  const info = $('sweep-run-info');
  $('err-sweep-run').textContent = '';
  button.disabled = true;
  try {
    let { doc } = await api('POST', '/v1/sweeps', { grid: SMALL_GRID });
    const id = doc.id;
    while (doc.status === 'running') {
      info.textContent = `sweep #${id}: ${whole(doc.stored)} of ${whole(doc.designs)} designs stored…`;
      await sleep(1000);
      ({ doc } = await api('GET', `/v1/sweeps/${id}`));
    }
    info.textContent = `sweep #${id} ${doc.status}: ${whole(doc.stored)} of ${whole(doc.designs)} designs stored${doc.error ? ` (${doc.error})` : ''}`;
    await sweep.loadSweeps();
    $('sweep-id').value = String(id);
    await sweep.show();
  } catch (err) {
    showError(err, {}, 'err-sweep-run');
  } finally {
    button.disabled = false;
  }
}

$('sweep-run').addEventListener('click', runSmallSweep);
$('sweep-form').addEventListener('submit', (e) => {
  e.preventDefault();
  sweep.show();
});
$('sweep-id').addEventListener('change', () => sweep.show());
$('sweep-more').addEventListener('click', () => sweep.more());
$('use-design').addEventListener('click', () => sweep.useDesign());
for (const pl of Object.values(sweep.plots)) pl.canvas.addEventListener('click', (e) => sweep.hit(pl, e));
