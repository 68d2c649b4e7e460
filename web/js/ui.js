// ui.js — small DOM helpers shared by the screens: element building, number and time
// formatting, notices, and forms bound to paths of a JSON document whose inputs carry
// the API's field name (data-field) so a 422's problems land next to their input.

export function h(tag, attrs = {}, ...kids) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') el.className = v;
    else if (k === 'style' && typeof v === 'object') Object.assign(el.style, v);
    else if (k.startsWith('on') && typeof v === 'function') el.addEventListener(k.slice(2), v);
    else if (k === 'dataset') Object.assign(el.dataset, v);
    else if (v === true) el.setAttribute(k, '');
    else el.setAttribute(k, v);
  }
  for (const kid of kids.flat(Infinity)) {
    if (kid === null || kid === undefined || kid === false) continue;
    el.append(kid instanceof Node ? kid : document.createTextNode(String(kid)));
  }
  return el;
}

// el's children become kids, the absent ones (null, undefined, false) left out
export function fill(el, ...kids) {
  el.replaceChildren(...kids.flat(Infinity).filter((k) => k !== null && k !== undefined && k !== false));
}

export const $ = (sel, root = document) => root.querySelector(sel);
export const $$ = (sel, root = document) => [...root.querySelectorAll(sel)];

export function fmtDuration(s) {
  if (s === null || s === undefined || !isFinite(s)) return '–';
  const neg = s < 0; s = Math.abs(s);
  const hh = Math.floor(s / 3600), mm = Math.floor((s % 3600) / 60), ss = Math.floor(s % 60);
  return `${neg ? '−' : ''}${hh}:${String(mm).padStart(2, '0')}:${String(ss).padStart(2, '0')}`;
}
// A run summary's objects: found of placed, documented, declined (issue 23: past every
// vehicle's allowance; absent from summaries before it) and false alarms.
export function fmtObjects(s) {
  const declined = s.contacts_declined ? `, ${s.contacts_declined} declined` : '';
  return `${s.contacts_detected} of ${s.objects_placed} (${s.contacts_documented} documented${declined}, ${s.false_alarms} false alarms)`;
}
export const fmt = (v, d = 1) => (v === null || v === undefined || (typeof v === 'number' && !isFinite(v)) ? '–' : Number(v).toFixed(d));
export const km = (m) => fmt(m / 1000, 2);
// a position as the operator reads it: 50.30818° N, 4.13693° W
export const fmtLatLon = (lat, lon, d = 5) => `${Math.abs(lat).toFixed(d)}° ${lat >= 0 ? 'N' : 'S'}, ${Math.abs(lon).toFixed(d)}° ${lon >= 0 ? 'E' : 'W'}`;

let noticeTimer = null;
export function notice(text, kind = 'info') {
  const el = document.getElementById('notice');
  el.textContent = text;
  el.className = `notice ${kind}`;
  el.hidden = false;
  clearTimeout(noticeTimer);
  noticeTimer = setTimeout(() => { el.hidden = true; }, kind === 'error' ? 9000 : 4000);
}

// A screen left: its errors and warnings go with it (a message about the move itself,
// "Created mission 3", stays)
export function clearNotice() {
  const el = document.getElementById('notice');
  if (el && !el.hidden && /\b(error|warn)\b/.test(el.className)) { el.hidden = true; clearTimeout(noticeTimer); }
}

// Reads and writes a value at a dotted path with [i] indices ("areas.features[2].properties.name").
export function pathParts(path) {
  return path.replace(/\[(\d+)\]/g, '.$1').split('.').filter((p) => p !== '');
}
export function getPath(obj, path) {
  let o = obj;
  for (const p of pathParts(path)) { if (o === null || o === undefined) return undefined; o = o[p]; }
  return o;
}
export function setPath(obj, path, value) {
  const parts = pathParts(path);
  let o = obj;
  for (let i = 0; i < parts.length - 1; i++) {
    if (o[parts[i]] === undefined || o[parts[i]] === null) o[parts[i]] = /^\d+$/.test(parts[i + 1]) ? [] : {};
    o = o[parts[i]];
  }
  const last = parts[parts.length - 1];
  if (value === undefined) delete o[last]; else o[last] = value;
}

// A form field bound to doc at `path` (relative to `base`). spec: {path, label, unit,
// type: number|int|text|select|bool, options, min, max, step, optional, help, default (a
// bool's value when the document leaves it out)}.
// Blank optional numbers are removed from the document (the server's default applies).
export function field(doc, base, spec, onChange) {
  const full = base ? `${base}.${spec.path}` : spec.path;
  const cur = getPath(doc, full);
  let input;
  if (spec.type === 'select') {
    input = h('select', {}, (spec.options || []).map((o) => h('option', { value: o, selected: cur === o }, o)));
    if (spec.optional) input.prepend(h('option', { value: '', selected: cur === undefined }, '(default)'));
  } else if (spec.type === 'bool') {
    input = h('input', { type: 'checkbox', checked: cur === undefined ? !!spec.default : !!cur });
  } else {
    input = h('input', {
      type: spec.type === 'text' ? 'text' : 'number', value: cur ?? '', step: spec.step ?? (spec.type === 'int' ? 1 : 'any'),
      min: spec.min, max: spec.max, placeholder: spec.placeholder || (spec.optional ? 'default' : ''),
    });
  }
  input.dataset.field = full;
  input.name = full;
  input.addEventListener('change', () => {
    let v;
    if (spec.type === 'bool') v = input.checked;
    else if (spec.type === 'select' || spec.type === 'text') v = input.value === '' && spec.optional ? undefined : input.value;
    else if (input.value === '') v = spec.optional ? undefined : null;
    else v = Number(input.value);
    setPath(doc, full, v);
    clearFieldError(input);
    if (onChange) onChange(full, v);
  });
  return h('label', { class: 'field', title: spec.help || '' },
    h('span', { class: 'label' }, spec.label), input, spec.unit ? h('span', { class: 'unit' }, spec.unit) : null,
    h('span', { class: 'field-error', role: 'alert' }));
}

export function clearFieldError(input) {
  input.classList.remove('invalid');
  const e = input.parentElement && input.parentElement.querySelector('.field-error');
  if (e) e.textContent = '';
}

// Puts each {field, message} next to its input inside root; returns the problems that
// have no input on the screen, for a list at the top.
export function showFieldErrors(root, errors) {
  $$('.invalid', root).forEach(clearFieldError);
  const rest = [];
  for (const er of errors) {
    const input = er.field && root.querySelector(`[data-field="${CSS.escape(er.field)}"]`);
    if (input) {
      input.classList.add('invalid');
      const slot = input.parentElement.querySelector('.field-error');
      if (slot) slot.textContent = er.message;
    } else rest.push(er);
  }
  return rest;
}

export function download(name, text, type = 'application/octet-stream') {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = h('a', { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

export function readFile(accept) {
  return new Promise((resolve) => {
    const input = h('input', { type: 'file', accept, style: { display: 'none' } });
    input.addEventListener('change', () => {
      const f = input.files[0];
      input.remove();
      if (!f) return resolve(null);
      if (f.size > 20 * 1024 * 1024) return resolve({ name: f.name, error: 'the file is larger than 20 MiB' });
      f.text().then((text) => resolve({ name: f.name, text }));
    });
    document.body.append(input);
    input.click();
  });
}
