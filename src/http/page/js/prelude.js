'use strict';
// The page: plain DOM and canvas over the public /v1 API, nothing loaded from elsewhere.
// One closure: this file opens it, end.js closes it, and src/http/page.rs joins the files of
// js/ between them in a fixed order, so they share its scope as one script.
(() => {
  const $ = (id) => document.getElementById(id);
  const PRESETS = JSON.parse($('presets').textContent);
  const DPR = () => window.devicePixelRatio || 1;
  const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
  const fmt = (x, d = 1) => (x === null || x === undefined || !Number.isFinite(x) ? '–' : x.toLocaleString('en-GB', { minimumFractionDigits: d, maximumFractionDigits: d }));
  const whole = (x) => (Number.isFinite(x) ? Math.round(x).toLocaleString('en-GB') : '–');
  const css = (name) => getComputedStyle(document.documentElement).getPropertyValue(name).trim();
  // An element holding `children`: nodes, and strings or numbers as text, never parsed as
  // markup (what the API or the user wrote goes into the page only so).
  const elem = (tag, ...children) => {
    const e = document.createElement(tag);
    e.append(...children);
    return e;
  };
  // The heading cell of a table row, and a row of a name and its value.
  const rowHead = (text) => Object.assign(elem('th', text), { scope: 'row' });
  const keyRow = ([k, v]) => elem('tr', rowHead(k), elem('td', v));

