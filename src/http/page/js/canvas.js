// Drawing in millimetres on a canvas sized to its box: the view, the grid, the scale bar and
// the marks every plot is made of.

import { DPR } from './dom.js';

// Sizes a canvas to its box at the device's pixel ratio; drawing is in CSS pixels.
export function setup(canvas) {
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
export function fitView(points, w, h, pad = 30, minSpan = 100) {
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
export const toPx = (v, [x, y]) => [v.w / 2 + (x - v.cx) * v.s, v.h / 2 - (y - v.cy) * v.s];
export const toMm = (v, px, py) => [v.cx + (px - v.w / 2) / v.s, v.cy - (py - v.h / 2) / v.s];

export function niceStep(raw) {
  const p = Math.pow(10, Math.floor(Math.log10(raw)));
  for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}

export function grid(ctx, v, labels = true) {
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

export function scaleBar(ctx, v) {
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

export function polyline(ctx, v, pts) {
  ctx.beginPath();
  pts.forEach((p, i) => {
    const [x, y] = toPx(v, p);
    if (i === 0) ctx.moveTo(x, y);
    else ctx.lineTo(x, y);
  });
  ctx.stroke();
}

export function dot(ctx, x, y, r, fill, stroke) {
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
