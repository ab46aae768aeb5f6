// The one way the page asks the server (the public /v1 API, the token if one is given), and
// where its errors show: next to the field they name.

import { $ } from './dom.js';
import { sleep } from './util.js';

class ApiError extends Error {
  constructor(status, code, message, field) {
    super(message);
    this.status = status;
    this.code = code;
    this.field = field;
  }
}

export async function api(method, path, body) {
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
export function clearErrors(root) {
  root.querySelectorAll('.error').forEach((e) => (e.textContent = ''));
  root.querySelectorAll('[aria-invalid]').forEach((e) => e.removeAttribute('aria-invalid'));
}

export function showError(err, slots, fallback) {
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
