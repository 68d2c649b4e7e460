// report.js — the printable report of a run (report.html?run=ID), for the browser's
// Print: what was flown (mission, plan, seed, faults, times), the outcome and the
// summary's figures, each vehicle's energy and lanes, the contacts, a sketch of the
// areas, the gaps and the tracks, and the plots of the run (depth, speed, battery,
// distance to the neighbour, coverage) at page width with legends. The data are the
// run screen's: the REST API, the stored track through the Web Worker (track.js).
/* global uPlot */
import { get } from './api.js';
import { loadTrack } from './track.js';
import { vehicleColour } from './map.js';
import { CHARTS } from './plots.js';
import { h, fill, fmt, fmtDuration, fmtLatLon, fmtObjects } from './ui.js';
import { progressOf } from './runtools.js';
import { fmtArea } from './units.js';

const $ = (s) => document.querySelector(s);
const status = (t) => { $('#status').textContent = t; };

// The plots: the run screen's charts and two of the report's own.
const PLOTS = [
  CHARTS.find((c) => c.key === 'depth'),
  CHARTS.find((c) => c.key === 'speed'),
  { key: 'battery', title: 'Battery (Wh)', get: (v) => v.battery_wh },
  CHARTS.find((c) => c.key === 'sep'),
  { key: 'coverage', title: 'Coverage of the areas (%)', group: true, get: (v) => (v.coverage_fraction === undefined ? null : 100 * v.coverage_fraction) },
];

function plot(box, spec, frames, nv, width) {
  const xs = frames.map((f) => f.t_s);
  const series = [{ label: 'time', value: (u, v) => (v === null || v === undefined ? '–' : fmtDuration(v)) }];
  const data = [xs];
  const lines = spec.group ? 1 : nv;
  for (let k = 0; k < lines; k++) {
    series.push({ label: spec.group ? 'group' : `vehicle ${k + 1}`, stroke: spec.group ? '#2e7d32' : vehicleColour(k), width: 1.3, spanGaps: true });
    data.push(frames.map((f) => { const v = spec.group ? f.vehicles[0] : f.vehicles.find((x) => x.id === k + 1); const y = v ? spec.get(v) : null; return y === undefined || (typeof y === 'number' && !isFinite(y)) ? null : y; }));
  }
  // eslint-disable-next-line no-new
  new uPlot({
    width, height: 170, series, legend: { show: true, live: false },
    scales: { x: { time: false }, y: spec.invert ? { dir: -1 } : {} },
    axes: [{ space: 70, values: (u, vals) => vals.map((v) => fmtDuration(v).replace(/:\d\d$/, '')), grid: { stroke: '#eef1f4' } }, { size: 52, grid: { stroke: '#eef1f4' } }],
    cursor: { show: false },
  }, data, box);
}

// The areas, the gaps and the tracks on a small equirectangular sketch (SVG): enough to
// see where each vehicle went, not a chart.
function sketch(mission, gaps, frames, nv) {
  const rings = [];
  for (const f of mission.areas?.features || []) for (const r of f.geometry?.coordinates || []) rings.push({ r, cls: 'area' });
  for (const f of mission.exclusions?.features || []) for (const r of f.geometry?.coordinates || []) rings.push({ r, cls: 'excl' });
  for (const f of gaps?.features || []) for (const r of f.geometry?.coordinates || []) rings.push({ r, cls: 'gap' });
  const tracks = Array.from({ length: nv }, () => []);
  for (const fr of frames) for (const v of fr.vehicles) if (v.mode !== 'deck' && isFinite(v.lon)) tracks[v.id - 1]?.push([v.lon, v.lat]);
  const all = [...rings.flatMap((x) => x.r), ...tracks.flat()];
  if (!all.length) return h('p', { class: 'muted' }, 'Nothing to draw.');
  let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
  for (const [x, y] of all) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
  const k = Math.cos((((y0 + y1) / 2) * Math.PI) / 180), W = 700;
  const sx = Math.max(1e-9, (x1 - x0) * k), sy = Math.max(1e-9, y1 - y0), s = (W - 20) / Math.max(sx, sy * 1.2);
  const H = Math.round(sy * s + 20);
  const px = ([x, y]) => `${(10 + (x - x0) * k * s).toFixed(1)},${(10 + (y1 - y) * s).toFixed(1)}`;
  const ns = 'http://www.w3.org/2000/svg';
  const el = (tag, a) => { const e = document.createElementNS(ns, tag); for (const [n, v] of Object.entries(a)) e.setAttribute(n, v); return e; };
  const svg = el('svg', { class: 'sketch', viewBox: `0 0 ${W} ${H}`, id: 'report-sketch' });
  const style = { area: { fill: '#1565c022', stroke: '#1565c0' }, excl: { fill: '#8a520033', stroke: '#8a5200' }, gap: { fill: '#ef535055', stroke: '#b71c1c' } };
  for (const { r, cls } of rings) svg.append(el('polygon', { points: r.map(px).join(' '), ...style[cls], 'stroke-width': 1, class: cls }));
  tracks.forEach((t, i) => { if (t.length > 1) svg.append(el('polyline', { points: t.map(px).join(' '), fill: 'none', stroke: vehicleColour(i), 'stroke-width': 1.2, class: 'track' })); });
  return svg;
}

async function main() {
  const id = Number(new URLSearchParams(location.search).get('run'));
  $('#print').addEventListener('click', () => window.print());
  if (!(id > 0)) { status('No run: open this page as report.html?run=ID'); return; }
  $('#back').href = `./#/runs/${id}`;
  const run = await get(`/api/runs/${id}`);
  const plan = (await get(`/api/plans/${run.plan_id}`)).plan;
  const mission = plan.mission, nv = plan.vehicles.length, s = run.summary;
  document.title = `Shoal — run ${id} report`;
  let gaps = null;
  try { gaps = await get(`/api/runs/${id}/gaps`); } catch { /* not ended, or not kept */ }
  const contacts = await get(`/api/runs/${id}/contacts?limit=1000`);
  status('Loading the stored track…');
  const frames = await loadTrack(id, s?.duration_s || 0, nv);
  const last = frames[frames.length - 1];
  const kv = (rows) => h('table', { class: 'kv' }, rows.map(([k, v]) => h('tr', {}, h('th', {}, k), h('td', {}, v))));
  const W = Math.min(700, $('#report').clientWidth || 700);
  const plotBoxes = PLOTS.map((p) => h('div', { class: 'plot', dataset: { plot: p.key } }, h('h3', {}, p.title)));
  fill($('#report'),
    h('h1', {}, `Run ${id}: ${mission.name}`),
    h('p', { class: 'muted' }, `plan ${run.plan_id} · seed ${run.seed}${run.faults ? ` · faults ${run.faults}` : ''} · ${nv} vehicle${nv === 1 ? '' : 's'} (${mission.fleet.vehicle}) · started ${run.started_at || '–'} · ended ${run.ended_at || '–'} · printed ${new Date().toISOString().slice(0, 16).replace('T', ' ')} UTC`),
    h('h2', {}, 'Outcome'),
    s ? kv([
      ['State', run.state], ['Duration', `${fmtDuration(s.duration_s)} (planned ${fmtDuration(s.planned_duration_s)})`],
      ['Coverage', `${fmt(100 * s.coverage_fraction, 2)} %`], ['Lanes flown', s.lanes_total ? `${s.lanes_done} of ${s.lanes_total}` : '–'],
      ['Recovered / adrift', `${s.vehicles_recovered} / ${s.vehicles_adrift}`],
      ['Objects found', fmtObjects(s)],
      ['pod achieved / expected', `${fmt(s.pod_achieved, 3)} / ${fmt(s.pod_expected, 3)}`],
      ['Closest approach', `${fmt(s.min_separation_m, 1)} m · ${s.collisions} collisions · ${s.floor_contacts} floor contacts`],
      ['Keep-outs', s.keepout_entries ? `${s.keepout_entries} entries, ${fmt(s.keepout_s, 0)} s inside` : 'never entered'],
      ['Navigation error', `${fmt(s.nav_error_rms_m, 1)} m rms, ${fmt(s.nav_error_max_m, 1)} m max`],
      ['Gaps', gaps ? (gaps.features.length ? `${gaps.features.length} areas, ${fmtArea(gaps.gaps.reduce((a, g) => a + g.unseen_m2, 0))} unseen` : 'none') : 'not known'],
    ]) : h('p', {}, `No summary: the run is ${run.state}.`),
    h('h2', {}, 'Vehicles'),
    h('table', { id: 'report-vehicles' }, h('tr', {}, h('th', {}, 'vehicle'), h('th', { class: 'num' }, 'lanes'), h('th', { class: 'num' }, 'plan flown'), h('th', { class: 'num' }, 'energy used'), h('th', {}, 'last mode'), h('th', {}, 'last position')),
      plan.vehicles.map((pv, k) => {
        const v = last?.vehicles.find((x) => x.id === k + 1);
        const p = progressOf(pv, v?.tau_s || 0);
        return h('tr', {}, h('td', {}, h('span', { class: 'swatch', style: { background: vehicleColour(k) } }), ` ${k + 1}${k === 0 ? ' (leader)' : ''}`),
          h('td', { class: 'num' }, `${p.lanesDone} / ${p.lanes}`), h('td', { class: 'num' }, `${fmt(100 * p.fraction, 0)} %`),
          h('td', { class: 'num' }, s?.energy_wh ? `${fmt(s.energy_wh[k], 0)} Wh` : '–'), h('td', {}, v?.mode || '–'), h('td', {}, v ? fmtLatLon(v.lat, v.lon) : '–'));
      })),
    h('h2', {}, 'Where they went'), sketch(mission, gaps, frames, nv),
    h('p', { class: 'muted' }, 'Blue: the areas; brown: keep-outs; red: the gaps the swaths missed; lines: the tracks, one colour a vehicle.'),
    h('h2', {}, 'Plots'), plotBoxes,
    h('h2', {}, `Contacts (${contacts.length}${contacts.length >= 1000 ? ', the first 1000' : ''})`),
    contacts.length ? h('table', { id: 'report-contacts' }, h('tr', {}, h('th', {}, 'time'), h('th', {}, 'vehicle'), h('th', {}, 'object'), h('th', {}, 'documented'), h('th', {}, 'position')),
      contacts.map((c) => h('tr', {}, h('td', {}, fmtDuration(c.t_s)), h('td', {}, `#${c.vehicle}`), h('td', {}, c.object || 'false alarm'), h('td', {}, c.documented ? 'yes' : 'no'), h('td', {}, fmtLatLon(c.lat, c.lon))))) : h('p', { class: 'muted' }, 'None.'));
  PLOTS.forEach((p, i) => plot(plotBoxes[i], p, frames, nv, W));
  status(`${frames.length} stored instants`);
  document.body.dataset.ready = 'report';
}

main().catch((e) => { status(`The report could not be made: ${e.message}`); document.body.dataset.ready = 'error'; });
