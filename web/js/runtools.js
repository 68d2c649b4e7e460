// runtools.js — the run screen's tools around the scene (run.js uses them): the exports
// of a run (GET /api/runs/{id}/export, the printable report), the gaps the swaths
// missed (GET /api/runs/{id}/gaps) with "Replan the gaps" (POST /api/runs/{id}/replan),
// the timeline of the run's time against the planned duration with each vehicle's
// progress and ETA, and the alarm panel: critical threat, comms loss, battery reserve
// and keep-out entry, each raised once per state change (the events are state changes),
// acknowledged by the operator, with a tone (WebAudio) that can be muted (kept in the
// browser).
/* global L */
import { withToken } from './api.js';
import { h, fill, fmt, fmtDuration } from './ui.js';
import { vehicleColour } from './map.js';
import { fmtArea } from './units.js';

// -- exports --

// The run's files, named after the run; the QGC files are the plan's (the plan screen).
export function exportBar(id) {
  const link = (label, q, name, title) => h('a', { class: 'button', href: withToken(`/api/runs/${id}/export?${q}`), download: name, title, dataset: { export: q } }, label);
  return h('div', { id: 'run-exports' },
    h('div', { class: 'toolbar' }, h('span', { class: 'muted' }, 'Tracks '),
      link('GeoJSON', 'layer=tracks&format=geojson', `run-${id}-tracks.geojson`, 'One line a vehicle, z = −depth (RFC 7946)'),
      link('KML', 'layer=tracks&format=kml', `run-${id}-tracks.kml`, 'Google Earth: absolute altitudes, negative below the surface'),
      link('GPX', 'layer=tracks&format=gpx', `run-${id}-tracks.gpx`, 'One track a vehicle, <ele> = −depth, times from the run\'s start')),
    h('div', { class: 'toolbar' }, h('span', { class: 'muted' }, 'Data '),
      link('Telemetry CSV', 'layer=telemetry&format=csv', `run-${id}-telemetry.csv`, 'Every stored row (every 10 simulated s)'),
      link('Contacts GeoJSON', 'layer=contacts&format=geojson', `run-${id}-contacts.geojson`, 'The contacts the vehicles reported'),
      link('Contacts CSV', 'layer=contacts&format=csv', `run-${id}-contacts.csv`, 'The contacts the vehicles reported'),
      h('a', { class: 'button', id: 'run-report', href: `report.html?run=${id}`, target: '_blank', rel: 'opener', title: 'The summary and the plots on a page for the browser\'s Print' }, 'Report…')));
}

// -- gaps --

export function drawGaps(layer, gj) {
  layer.clearLayers();
  if (!gj || !gj.features) return;
  const figs = new Map((gj.gaps || []).map((g) => [g.name, g]));
  L.geoJSON(gj.features, {
    pmIgnore: true, snapIgnore: true,
    style: () => ({ color: '#b71c1c', weight: 1.5, dashArray: '5 3', fillColor: '#ef5350', fillOpacity: 0.28 }),
    onEachFeature: (f, l) => {
      const g = figs.get(f.properties.name);
      l.bindTooltip(`${f.properties.name}: ${g ? `${fmtArea(g.unseen_m2)} unseen` : 'unseen'}`);
    },
  }).addTo(layer);
}

export function gapsText(gj) {
  const n = gj.features.length;
  if (!n) return 'none: the swaths saw every area';
  const unseen = (gj.gaps || []).reduce((a, g) => a + g.unseen_m2, 0);
  const dropped = gj.dropped?.below_min_area?.count || 0;
  return `${n} area${n === 1 ? '' : 's'}, ${fmtArea(unseen)} unseen${dropped ? ` (${dropped} smaller than ${fmt(gj.min_area_m2, 0)} m² left out)` : ''}`;
}

// -- progress and timeline --

// What a vehicle has flown of its plan at plan time tau (its progress τ): lanes and
// legs whose planned end it has passed, the share of its planned time, and what is left.
export function progressOf(pv, tau) {
  const legs = pv?.legs || [];
  const end = legs.length ? legs[legs.length - 1].t_end_s : 0;
  const lanes = legs.filter((l) => l.kind === 'lane');
  const doneBy = (l) => l.t_end_s <= tau + 1e-6;
  return {
    lanes: lanes.length, lanesDone: lanes.filter(doneBy).length, legs: legs.length, legsDone: legs.filter(doneBy).length,
    fraction: end > 0 ? Math.min(1, Math.max(0, tau / end)) : 0, left: Math.max(0, end - tau), end,
  };
}

export class Timeline {
  // planned: the plan's duration (s); onSeek(t) for a replay (null live: it only shows)
  constructor(el, planned, onSeek) {
    this.el = el; this.planned = planned || 0; this.onSeek = onSeek;
    this.fill = h('div', { class: 'tl-fill' });
    this.cov = h('div', { class: 'tl-cov', title: 'coverage' });
    this.mark = h('div', { class: 'tl-planned', title: 'the planned end' });
    this.bar = h('div', { class: 'tl-bar', title: onSeek ? 'click to go to that time' : '' }, this.fill, this.cov, this.mark);
    this.text = h('div', { class: 'tl-text', id: 'timeline-text' });
    fill(el, this.bar, this.text);
    this.span = Math.max(1, this.planned);
    if (onSeek) this.bar.addEventListener('click', (e) => { const r = this.bar.getBoundingClientRect(); onSeek(((e.clientX - r.left) / r.width) * this.span); });
  }
  // t: the run's time; end: how far the run goes (a replay's duration, or t live);
  // coverage: the fraction seen so far (undefined: not known)
  set(t, end, coverage) {
    this.span = Math.max(1, this.planned, end || 0, t) * (this.planned && Math.max(end || 0, t) <= this.planned ? 1 : 1.02);
    const pct = (x) => `${(100 * Math.min(1, x / this.span)).toFixed(2)}%`;
    this.fill.style.width = pct(t);
    this.mark.style.left = pct(this.planned);
    this.mark.hidden = !this.planned;
    this.cov.style.width = coverage === undefined ? '0' : `${(100 * coverage).toFixed(2)}%`;
    this.el.dataset.t = String(t);
    this.el.dataset.coverage = coverage === undefined ? '' : String(coverage);
    const over = this.planned && t > this.planned;
    this.text.textContent = `${fmtDuration(t)} of ${fmtDuration(this.planned)} planned · ${this.planned ? fmt((100 * t) / this.planned, 0) : '–'} %${over ? ' (over the plan)' : ''}${coverage === undefined ? '' : ` · coverage ${fmt(100 * coverage, 1)} %`}`;
  }
}

// The per-vehicle rows: lanes done of planned, the share of the plan, and the ETA (the
// run's time when it will have flown the rest of its plan, at the plan's pace).
export function progressRows(table, plan, frame, t, dry) {
  if (!frame) return;
  for (const v of frame.vehicles) {
    const pv = plan.vehicles[v.id - 1];
    let row = table.querySelector(`tr[data-vehicle="${v.id}"]`);
    if (!row) {
      row = h('tr', { dataset: { vehicle: v.id } }, h('td', {}, h('span', { class: 'swatch', style: { background: vehicleColour(v.id - 1) } }), ` ${v.id}`),
        h('td', { class: 'pcell' }, h('div', { class: 'pbar' }, h('div', { class: 'pfill', style: { background: vehicleColour(v.id - 1) } }))),
        h('td', { class: 'lanes num' }), h('td', { class: 'pct num' }), h('td', { class: 'eta' }));
      table.append(row);
    }
    const p = progressOf(pv, v.tau_s || 0);
    const back = dry(v);
    row.querySelector('.pfill').style.width = `${(100 * p.fraction).toFixed(1)}%`;
    row.querySelector('.lanes').textContent = `${p.lanesDone}/${p.lanes} lanes`;
    row.querySelector('.pct').textContent = `${fmt(100 * p.fraction, 0)} %`;
    row.querySelector('.eta').textContent = back ? 'back' : p.left <= 0 ? 'plan flown' : `ETA ${fmtDuration(t + p.left)}`;
    row.title = `${p.legsDone} of ${p.legs} legs · ${fmtDuration(p.left)} of plan left`;
  }
}

// -- alarms --

const MUTE_KEY = 'shoal.alarmsMuted';
// The tone's audio context, made when the page is idle after the operator's first click
// or key: a browser lets a page sound only after a gesture, and making the context takes
// a few hundred ms in some browsers, which a live run's first alarm should not wait for.
let audio = null;
const makeAudio = () => { if (!audio) try { audio = new AudioContext(); } catch { /* no audio here */ } };
const onGesture = () => { (window.requestIdleCallback || setTimeout)(makeAudio); };
document.addEventListener('pointerdown', onGesture, { once: true, capture: true });
document.addEventListener('keydown', onGesture, { once: true, capture: true });
const KINDS = { threat: 'Critical threat', comms: 'Comms loss', battery: 'Battery reserve', keepout: 'Keep-out entry' };

// What an event does to the alarms: [type, 'raise' | 'clear'] or null.
export function alarmOf(e) {
  if (e.kind === 'keepout') return ['keepout', 'raise'];
  if (e.kind === 'keepout_exit') return ['keepout', 'clear'];
  if (e.kind === 'comm_loss') return ['comms', 'raise'];
  if (e.kind === 'comm_restore') return ['comms', 'clear'];
  if (e.kind === 'threat') return ['threat', /^threat critical/.test(e.text || '') ? 'raise' : 'clear'];
  if (e.kind === 'fault' && /battery/.test(e.text || '')) return ['battery', 'raise'];
  if (e.kind === 'recovered') return ['battery', 'clear'];
  return null;
}

export class Alarms {
  constructor(box) {
    this.box = box;
    this.list = []; // {key, type, vehicle, t, text, active, acked, cleared_t}
    this.raised = 0; // how many were raised (the browser tests read it)
    this.beeps = 0;
    this.muted = localStorage.getItem(MUTE_KEY) === '1';
    this.ctx = null;
    this.render();
  }
  reset() { this.list = []; this.render(); }
  // one event; sound: whether a new alarm sounds (live, not a replay); true when the
  // alarms changed (render false: the caller renders once after many)
  feed(e, sound = false, render = true) {
    const a = alarmOf(e);
    if (!a) return false;
    const [type, what] = a, key = `${type}:${e.vehicle}`;
    const on = this.list.find((x) => x.key === key && x.active);
    if (what === 'raise') {
      if (on) return false; // still raised: a state it is already in
      // one row per vehicle and kind: raised again before anyone acknowledged it, the
      // row counts the times (a vehicle in and out of a keep-out is one line, not ten)
      const old = this.list.find((x) => x.key === key);
      if (old) Object.assign(old, { t: e.t_s, text: e.text || KINDS[type], active: true, acked: false, n: (old.n || 1) + 1 });
      else this.list.push({ key, type, vehicle: e.vehicle, t: e.t_s, text: e.text || KINDS[type], active: true, acked: false, n: 1 });
      this.raised++;
      if (sound) this.beep(type);
    } else if (on) {
      on.active = false; on.cleared_t = e.t_s;
      // cleared and seen: gone; cleared before anyone saw it: stays until acknowledged
      if (on.acked) this.list.splice(this.list.indexOf(on), 1);
    } else return false;
    if (render) this.render();
    return true;
  }
  ack(a) {
    a.acked = true;
    if (!a.active) this.list.splice(this.list.indexOf(a), 1);
    this.render();
  }
  ackAll() { for (const a of [...this.list]) this.ack(a); }
  setMuted(m) { this.muted = m; localStorage.setItem(MUTE_KEY, m ? '1' : '0'); this.render(); }
  // a short two-tone chime; critical threat and keep-out higher than the others
  beep(type) {
    if (this.muted) return;
    this.beeps++;
    // no gesture yet: the page may not sound (the panel still shows the alarm)
    if (!audio && navigator.userActivation?.hasBeenActive) makeAudio();
    if (!audio) return;
    try {
      const c = audio, t0 = c.currentTime;
      const hi = type === 'threat' || type === 'keepout';
      for (const [i, f] of [hi ? 880 : 660, hi ? 1175 : 880].entries()) {
        const o = c.createOscillator(), g = c.createGain();
        o.frequency.value = f; o.type = 'square';
        g.gain.setValueAtTime(0.0001, t0 + i * 0.18);
        g.gain.exponentialRampToValueAtTime(0.12, t0 + i * 0.18 + 0.02);
        g.gain.exponentialRampToValueAtTime(0.0001, t0 + i * 0.18 + 0.16);
        o.connect(g).connect(c.destination);
        o.start(t0 + i * 0.18); o.stop(t0 + i * 0.18 + 0.17);
      }
    } catch { /* no audio here: the panel still shows it */ }
  }
  render() {
    const unacked = this.list.filter((a) => !a.acked).length;
    this.box.classList.toggle('ringing', unacked > 0);
    this.box.dataset.unacked = String(unacked);
    fill(this.box,
      h('div', { class: 'alarm-head' }, h('strong', {}, 'Alarms'), h('span', { class: 'muted', id: 'alarm-count' }, this.list.length ? ` ${this.list.filter((a) => a.active).length} active · ${unacked} unacknowledged` : ' none'),
        h('span', { class: 'spacer' }),
        unacked ? h('button', { class: 'small', id: 'alarm-ack-all', onclick: () => this.ackAll() }, 'Acknowledge all') : null,
        h('button', { class: 'small', id: 'alarm-mute', 'aria-pressed': String(this.muted), title: 'The alarm tone on or off (kept in this browser)', onclick: () => this.setMuted(!this.muted) }, this.muted ? 'tone muted' : 'tone on')),
      this.list.length ? h('ul', { id: 'alarm-list' }, this.list.map((a) => h('li', { class: `alarm alarm-${a.type}${a.acked ? ' acked' : ''}${a.active ? '' : ' cleared'}`, dataset: { key: a.key } },
        h('span', { class: 't' }, fmtDuration(a.t)), ' ', h('strong', {}, KINDS[a.type]), ` · #${a.vehicle} `, a.n > 1 ? h('span', { class: 'count' }, `×${a.n} `) : null, h('span', { class: 'muted' }, a.active ? a.text : `cleared at ${fmtDuration(a.cleared_t)}`),
        a.acked ? null : h('button', { class: 'small ack', onclick: () => this.ack(a) }, 'Acknowledge')))) : null);
  }
}
