// identify.js — the Identify screen (issue 8, after seed 001 §5): upload a trial log
// (CSV, columns as `shoal sim --csv` writes them, or mapped), pick the fit — yaw (rudder
// steps → Nomoto K, T), pitch (relay test → M_q), surge (tow test → X_u, X_|u|u),
// validate (the log replayed through a vehicle model) or geometry (ellipsoid added
// masses) — and see the figures with the logged series against the fitted ones. The
// server does the work (POST /api/identify/{kind}); its refusals name the option or the
// log's column and row.
/* global uPlot */
import { get, ApiError, authHeaders } from './api.js';
import { h, fill, $, fmt, notice, readFile } from './ui.js';
import { vehicleColour } from './map.js';

const KINDS = {
  yaw: { label: 'Yaw: rudder steps → Nomoto K, T', needs: 't, delta_r, r (or psi)', opts: ['vehicle', 'speed', 'from', 'to', 'max_delay', 'no_bias', 'greybox', 'columns'] },
  pitch: { label: 'Pitch: relay test → M_q', needs: 't, delta_s, theta (or z)', opts: ['vehicle', 'speed', 'output', 'settle', 'stern_moment', 'from', 'to', 'columns'] },
  surge: { label: 'Surge: tow test → X_u, X_|u|u', needs: 'u, force', opts: ['columns'] },
  validate: { label: 'Validate: replay the trial through a model', needs: 't, rpm, delta_r, delta_s, x, y (or lat, lon), psi, u, z', opts: ['vehicle', 'current_n', 'current_e', 'from', 'to', 'columns'] },
  geometry: { label: 'Geometry: added masses of the equivalent ellipsoid', needs: '', opts: ['vehicle', 'length', 'diameter', 'mass', 'rho'] },
};
const FIELDS = {
  vehicle: { label: 'Vehicle model', type: 'vehicle' },
  speed: { label: 'Trial speed', unit: 'm/s', step: 0.1 },
  from: { label: 'From', unit: 's of the log' },
  to: { label: 'To', unit: 's of the log' },
  max_delay: { label: 'Input delay up to', unit: 's' },
  no_bias: { label: 'No yaw-rate bias', type: 'bool' },
  output: { label: 'Relay output', type: 'select', options: ['', 'pitch', 'depth'] },
  settle: { label: 'Skip the first', unit: 's of the cycle' },
  stern_moment: { label: 'Stern-plane moment', unit: 'N m/rad (blank: the file\'s)' },
  current_n: { label: 'Current north', unit: 'm/s' },
  current_e: { label: 'Current east', unit: 'm/s' },
  length: { label: 'Length', unit: 'm' },
  diameter: { label: 'Diameter', unit: 'm' },
  mass: { label: 'Mass', unit: 'kg' },
  rho: { label: 'Water density', unit: 'kg/m³' },
  columns: { label: 'Column map', type: 'text', placeholder: 'NAME=COL,… e.g. r=yaw_rate,t=1' },
  greybox: { label: 'Grey-box: fit the file\'s', type: 'text', placeholder: 'e.g. N_ur,N_uudr (needs the replay columns)' },
};

export async function enterIdentify(ctx) {
  const { panel, bottom } = ctx;
  ctx.setMapMode('identify');
  let vehicles = [];
  try { vehicles = (await get('/api/vehicles')).vehicles.map((v) => v.name); } catch { /* the field says so */ }
  const st = { kind: 'yaw', file: null, values: { vehicle: vehicles[0] || '', speed: '' }, charts: [] };
  bottom.hidden = false;
  fill(bottom, h('div', { id: 'identify-plots', class: 'identify-plots' }));

  function input(key) {
    const f = FIELDS[key];
    const v = st.values[key] ?? '';
    const set = (val) => { st.values[key] = val; };
    let el;
    if (f.type === 'vehicle') el = h('select', { onchange: (e) => set(e.target.value) }, h('option', { value: '' }, '(none)'), vehicles.map((n) => h('option', { value: n, selected: n === v }, n)));
    else if (f.type === 'select') el = h('select', { onchange: (e) => set(e.target.value) }, f.options.map((o) => h('option', { value: o, selected: o === v }, o || '(from the log)')));
    else if (f.type === 'bool') el = h('input', { type: 'checkbox', checked: !!v, onchange: (e) => set(e.target.checked ? '1' : '') });
    else el = h('input', { type: f.type === 'text' ? 'text' : 'number', step: f.step ?? 'any', value: v, placeholder: f.placeholder || '', onchange: (e) => set(e.target.value) });
    el.dataset.field = key;
    el.name = key;
    return h('label', { class: 'field' }, h('span', { class: 'label' }, f.label), el, f.unit ? h('span', { class: 'unit' }, f.unit) : null, h('span', { class: 'field-error' }));
  }
  function render() {
    const k = KINDS[st.kind];
    fill(panel,
      h('h2', {}, 'Identify a vehicle'),
      h('p', { class: 'help' }, 'From trial logs, after seed 001 §5. A log is a CSV with a header row; ', h('code', {}, 'shoal sim --csv'), ' writes one.'),
      h('label', { class: 'field' }, h('span', { class: 'label' }, 'Fit'),
        h('select', { id: 'identify-kind', onchange: (e) => { st.kind = e.target.value; render(); } }, Object.entries(KINDS).map(([key, x]) => h('option', { value: key, selected: key === st.kind }, x.label)))),
      st.kind !== 'geometry' ? h('div', { class: 'toolbar' }, h('button', { id: 'identify-file', onclick: pick }, 'Trial log…'), h('span', { class: 'muted', id: 'identify-file-name' }, st.file ? `${st.file.name} (${Math.round(st.file.text.length / 1024)} KiB)` : `needs ${k.needs}`)) : null,
      h('div', { class: 'row wrap' }, k.opts.map(input)),
      h('button', { class: 'primary', id: 'identify-run', onclick: run }, 'Fit ▶'),
      h('div', { id: 'identify-error' }),
      h('div', { id: 'identify-result' }));
  }
  async function pick() {
    const f = await readFile('.csv,text/csv,text/plain');
    if (!f) return;
    if (f.error) return notice(f.error, 'error');
    st.file = f;
    render();
  }
  async function run() {
    const q = new URLSearchParams();
    for (const key of KINDS[st.kind].opts) if (st.values[key] !== undefined && st.values[key] !== '') q.set(key, st.values[key]);
    if (st.kind !== 'geometry' && !st.file) return notice('Choose the trial log first', 'error');
    fill($('#identify-error', panel));
    panel.querySelectorAll('.invalid').forEach((x) => x.classList.remove('invalid'));
    panel.querySelectorAll('.field-error').forEach((x) => { x.textContent = ''; });
    const btn = $('#identify-run', panel);
    btn.disabled = true; btn.textContent = 'Fitting…';
    try {
      const res = await fetch(`/api/identify/${st.kind}?${q}`, { method: 'POST', headers: authHeaders({ 'Content-Type': 'text/csv' }), body: st.kind === 'geometry' ? '' : st.file.text });
      const body = await res.json().catch(() => null);
      if (!res.ok) throw new ApiError(res.status, body);
      show(body);
    } catch (e) {
      const slot = e.field && panel.querySelector(`[data-field="${e.field}"]`);
      if (slot) { slot.classList.add('invalid'); slot.parentElement.querySelector('.field-error').textContent = e.message; }
      fill($('#identify-error', panel), h('div', { class: 'error-box', id: 'identify-refused' }, h('strong', {}, 'Refused: '), e.field ? h('code', {}, e.field) : null, e.field ? ': ' : '', e.message));
    } finally { btn.disabled = false; btn.textContent = 'Fit ▶'; }
  }
  function rows(obj, prefix = '') {
    return Object.entries(obj).filter(([k]) => k !== 'series').flatMap(([k, v]) => (v && typeof v === 'object' && !Array.isArray(v)
      ? rows(v, `${prefix}${k}.`)
      : [h('tr', {}, h('th', {}, `${prefix}${k}`), h('td', {}, Array.isArray(v) ? v.map((x) => fmt(x, 4)).join(', ') : typeof v === 'number' ? (Number.isInteger(v) ? String(v) : Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(3) : fmt(v, 4)) : String(v)))]));
  }
  function show(r) {
    fill($('#identify-result', panel), h('table', { class: 'kv', id: 'identify-summary' }, rows(r)));
    st.charts.forEach((c) => c.destroy());
    st.charts = [];
    const box = $('#identify-plots', bottom);
    fill(box);
    const s = r.series || {};
    const line = (title, x, ys) => {
      const el = h('div', { class: 'plot' });
      box.append(el);
      const series = [{}, ...ys.map(([label], i) => ({ label, stroke: i === 0 ? '#555' : vehicleColour(i), width: i === 0 ? 1 : 1.6, spanGaps: true }))];
      const u = new uPlot({ title, width: Math.max(300, el.clientWidth || 400), height: Math.max(120, (box.clientHeight || 240) - 60), series, scales: { x: { time: false } }, axes: [{}, { size: 56 }] }, [x, ...ys.map(([, y]) => y)], el);
      st.charts.push(u);
    };
    if (st.kind === 'yaw' && s.t) { line('Yaw rate (rad/s): logged and fitted', s.t, [['logged r', s.r], ['fit', s.r_fit]]); line('Rudder (rad)', s.t, [['delta_r', s.delta_r]]); }
    if (st.kind === 'pitch' && s.t) { const yk = s.theta ? 'theta' : 'z'; line(`${yk} in the relay test`, s.t, [[yk, s[yk]]]); line('Stern plane (rad)', s.t, [['delta_s', s.delta_s]]); }
    if (st.kind === 'surge' && s.u) {
      const idx = s.u.map((_, i) => i).sort((a, b) => s.u[a] - s.u[b]);
      const pick = (arr) => idx.map((i) => arr[i]);
      line('Tow force (N) against speed (m/s)', pick(s.u), [['logged', pick(s.force)], ['fit', pick(s.force_fit)]]);
    }
    if (st.kind === 'validate' && s.t) {
      const err = s.t.map((_, i) => Math.hypot(s.x[i] - s.x_model[i], s.y[i] - s.y_model[i]));
      line('Position error (m)', s.t, [['error', err]]);
      box.append(trackPlot(s));
    }
    // the grid shares the width out once every plot is in it: fit each chart to its cell
    requestAnimationFrame(() => st.charts.forEach((u) => u.setSize({ width: Math.max(280, u.root.parentElement.clientWidth - 8), height: u.height })));
  }
  // the logged and replayed tracks, north up, equal scales
  function trackPlot(s) {
    const W = 360, H = 220, xs = [...s.y, ...s.y_model], ys = [...s.x, ...s.x_model];
    const minX = Math.min(...xs), maxX = Math.max(...xs), minY = Math.min(...ys), maxY = Math.max(...ys);
    const k = Math.min((W - 20) / (maxX - minX || 1), (H - 20) / (maxY - minY || 1));
    const pts = (east, north) => east.map((e, i) => `${(10 + (e - minX) * k).toFixed(1)},${(H - 10 - (north[i] - minY) * k).toFixed(1)}`).join(' ');
    const svg = document.createElementNS('http://www.w3.org/2000/svg', 'svg');
    svg.setAttribute('width', W); svg.setAttribute('height', H); svg.setAttribute('id', 'identify-track');
    svg.innerHTML = `<polyline points="${pts(s.y, s.x)}" fill="none" stroke="#555" stroke-width="1.5"/>
      <polyline points="${pts(s.y_model, s.x_model)}" fill="none" stroke="${vehicleColour(1)}" stroke-width="1.5" stroke-dasharray="4 3"/>
      <text x="12" y="14" font-size="11">logged (grey) and the model (dashed); ${((maxX - minX) || 0).toFixed(0)} m across</text>`;
    return h('div', { class: 'plot track' }, svg);
  }
  render();
  return () => { st.charts.forEach((c) => c.destroy()); bottom.hidden = true; fill(bottom); };
}
