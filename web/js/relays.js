// relays.js — the Runs list and the Relays screens. A relay is telemetry from real
// vehicles (or a gateway) posted to the server: shown the same way as a run — its
// stored track, then live fixes from the websocket — with depth and speed plots. A
// vehicle heard over MAVLink (shoald --mavlink-udp) also shows its flight mode, whether
// it is armed, its battery, and the age of its link (since its last fix came in).
/* global L */
import { get, getAllTelemetry, Telemetry } from './api.js';
import { h, fill, $, fmt } from './ui.js';
import { Scene } from './scene.js';
import { Plots } from './plots.js';

export async function enterRuns(ctx) {
  ctx.setMapMode('plain');
  const { panel } = ctx;
  fill(panel, h('h2', {}, 'Runs'), h('div', { id: 'run-list' }, 'Loading…'));
  try {
    const r = await get('/api/runs?limit=200');
    fill($('#run-list', panel), r.runs.length ? h('table', { class: 'list' }, h('tr', {}, h('th', {}, 'Run'), h('th', {}, 'Plan'), h('th', {}, 'Seed'), h('th', {}, 'State'), h('th', {}, 'Started')),
      r.runs.map((x) => h('tr', {}, h('td', {}, h('a', { href: `#/runs/${x.id}` }, `run ${x.id}`)), h('td', {}, h('a', { href: `#/plans/${x.plan_id}` }, x.plan_id)), h('td', {}, x.seed),
        h('td', {}, h('span', { class: `badge state-${x.state}` }, x.state)), h('td', { class: 'muted' }, (x.started_at || x.created_at || '').replace('T', ' ').slice(0, 16))))) : h('p', {}, 'No runs yet: plan a mission and start one.'));
  } catch (e) { $('#run-list', panel).textContent = e.message; }
  return () => {};
}

export async function enterRelays(ctx) {
  ctx.setMapMode('plain');
  const { panel } = ctx;
  fill(panel, h('h2', {}, 'Relays'), h('p', { class: 'help' }, 'Telemetry from real vehicles: POST JSON frames or NMEA 0183 to /api/relays/NAME/telemetry, or let shoald hear MAVLink over UDP (--mavlink-udp: one relay per system, mavlink-SYSID) and NMEA over UDP or TCP (--nmea-udp, --nmea-tcp).'), h('div', { id: 'relay-list' }, 'Loading…'));
  try {
    const r = await get('/api/relays');
    fill($('#relay-list', panel), r.relays.length ? h('table', { class: 'list' }, h('tr', {}, h('th', {}, 'Relay'), h('th', {}, 'Fixes'), h('th', {}, 'Last heard')),
      r.relays.map((x) => h('tr', {}, h('td', {}, h('a', { href: `#/relays/${encodeURIComponent(x.name)}` }, x.name)), h('td', { class: 'num' }, x.frames), h('td', { class: 'muted' }, x.last_seen_at.replace('T', ' ').slice(0, 19))))) : h('p', {}, 'No relay has sent anything yet.'));
  } catch (e) { $('#relay-list', panel).textContent = e.message; }
  return () => {};
}

export async function enterRelay(ctx, params) {
  const { map, panel, bottom } = ctx;
  ctx.setMapMode('run');
  const name = params.name;
  const scene = new Scene(map, {});
  const names = [];
  const idOf = (v) => { let i = names.indexOf(v); if (i < 0) { names.push(v); i = names.length - 1; } return i + 1; };
  fill(panel, h('h2', {}, `Relay ${name} `, h('span', { class: 'badge', id: 'relay-live' }, 'live')),
    h('div', { class: 'clock' }, h('span', { id: 'relay-time' }, '–'), h('span', { class: 'muted' }, ' UTC · '), h('span', { id: 'relay-count' }, '0'), h('span', { class: 'muted' }, ' fixes')),
    h('table', { class: 'list', id: 'relay-vehicles' }));
  bottom.hidden = false;
  fill(bottom, h('div', { id: 'plots', class: 'plots' }));
  const charts = [{ key: 'depth', title: 'Depth (m)', get: (v) => v.depth_m, invert: true }, { key: 'speed', title: 'Speed over ground (m/s)', get: (v) => v.sog_mps ?? v.speed_mps }, { key: 'heading', title: 'Heading (°)', get: (v) => v.heading_deg }];
  let plots = null;
  let count = 0, t0 = null;
  const rows = new Map();
  function show(t, fixes, live = false) {
    const vs = fixes.map((f) => ({ ...f, id: idOf(f.vehicle), mode: 'relay', flight_mode: f.mode })); // mode: how the scene draws it
    scene.update(t, vs);
    if (!plots || plots.n < names.length) { if (plots) plots.destroy(); plots = new Plots($('#plots', bottom), Math.max(1, names.length), { charts, shown: charts.map((c) => c.key) }); }
    if (t0 === null) t0 = t;
    plots.push(t - t0, vs);
    count += fixes.length;
    $('#relay-count', panel).textContent = count;
    $('#relay-time', panel).textContent = new Date(t * 1000).toISOString().replace('T', ' ').slice(0, 19);
    for (const v of vs) rows.set(v.vehicle, { ...v, heard: live ? Date.now() / 1000 : v.t_s ?? t });
    drawRows();
  }
  // the vehicles' table; the link age ticks on between fixes
  function drawRows() {
    const now = Date.now() / 1000;
    const age = (v) => (v.heard === undefined ? '–' : `${fmt(Math.max(0, now - v.heard), 0)} s`);
    fill($('#relay-vehicles', panel), h('tr', {}, h('th', {}, 'Vehicle'), h('th', {}, 'Position'), h('th', {}, 'Depth'), h('th', {}, 'Heading'), h('th', {}, 'Mode'), h('th', {}, 'Battery'), h('th', { title: 'Time since its last fix came in' }, 'Link age')),
      [...rows.values()].map((v) => h('tr', { dataset: { vehicle: v.vehicle } }, h('td', {}, v.vehicle), h('td', {}, `${fmt(v.lat, 5)}, ${fmt(v.lon, 5)}`), h('td', { class: 'num' }, `${fmt(v.depth_m, 1)} m`), h('td', { class: 'num' }, `${fmt(v.heading_deg, 0)}°`),
        h('td', { class: 'mode' }, v.flight_mode === undefined ? '–' : `${v.flight_mode}${v.armed === undefined ? '' : v.armed ? ' · armed' : ' · disarmed'}`),
        h('td', { class: 'num' }, v.battery_v === undefined ? '–' : `${fmt(v.battery_v, 1)} V${v.battery_pct === undefined ? '' : ` · ${fmt(v.battery_pct, 0)} %`}`),
        h('td', { class: `num link-age${now - v.heard > 10 ? ' bad' : ''}` }, age(v)))));
  }
  const ticker = setInterval(() => { if (rows.size) drawRows(); }, 1000);
  let last = -Infinity;
  const ws = new Telemetry(ctx.config, (m) => { if (m.type === 'frame' && m.relay === name && m.t_s >= last) { last = m.t_s; show(m.t_s, m.vehicles, true); } }, (s) => ctx.setWsState(s));
  try {
    const stored = await getAllTelemetry(`/api/relays/${encodeURIComponent(name)}/telemetry`, 50000);
    for (const r of stored) { show(r.t_s, [r.body]); last = Math.max(last, r.t_s); }
    const g = L.featureGroup(); scene.trailLayer.eachLayer((l) => g.addLayer(L.polyline(l.getLatLngs())));
    if (g.getBounds().isValid()) map.fitBounds(g.getBounds().pad(0.3), { maxZoom: 16 });
  } catch (e) { panel.append(h('p', { class: 'error' }, e.message)); }
  ws.subscribe({ relay: name });
  return () => { clearInterval(ticker); ws.close(); scene.destroy(); if (plots) plots.destroy(); bottom.hidden = true; bottom.replaceChildren(); };
}
