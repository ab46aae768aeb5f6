// The target path: the presets, a canvas to click and drag points on, and the same points as
// text, with undo.

import { clearErrors } from './api.js';
import { dot, fitView, grid, polyline, scaleBar, setup, toMm, toPx } from './canvas.js';
import { $, css } from './dom.js';
import { fmt } from './util.js';

export const PRESETS = JSON.parse($('presets').textContent);

export const target = { points: [], history: [], view: null, drag: null };
const targetCanvas = $('target-canvas');

function remember() {
  target.history.push(JSON.stringify(target.points));
  if (target.history.length > 200) target.history.shift();
}

export function setPoints(points, { fit = false, record = true } = {}) {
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

export function drawTarget() {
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
