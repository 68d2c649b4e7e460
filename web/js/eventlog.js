// eventlog.js — a run's event log under the map (run.js), readable over a long run:
// threat changes collapsed (a vehicle's threat shows when it reaches high or critical,
// and when it falls back from there: a hysteresis of two levels, so the low/medium
// chatter of vehicles hundreds of metres apart stays out unless asked for), repeats of
// one event folded into one row with a count, filter chips by kind with their counts,
// rows that wrap rather than being cut, and positions in latitude and longitude.
import { h, fill, fmtDuration, fmtLatLon } from './ui.js';

const LEVELS = { none: 0, low: 1, medium: 2, high: 3, critical: 4 };
const REPEAT_S = 120;  // the same event again within this: one row, counted
const ROWS = 400;      // rows kept in the list

export const threatLevel = (e) => {
  const m = /^threat (\w+)/.exec(e.text || '');
  return m && m[1] in LEVELS ? LEVELS[m[1]] : null;
};

export class EventLog {
  constructor(el, { vehicles = [], onPick = () => {} } = {}) {
    this.el = el;
    this.onPick = onPick;
    this.counts = new Map();
    this.off = new Set();
    this.allThreats = false;
    this.reset();
    fill(el,
      h('div', { class: 'toolbar ev-tools' },
        h('select', { id: 'ev-vehicle', onchange: () => this.rerender() }, h('option', { value: '' }, 'every vehicle'), vehicles.map((v) => h('option', { value: v }, `vehicle ${v}`)), h('option', { value: '-1' }, 'the group')),
        h('input', { id: 'ev-text', type: 'search', placeholder: 'filter…', oninput: () => this.rerender() }),
        h('label', { class: 'check', title: 'Every change of threat level, low and medium too' }, h('input', { type: 'checkbox', id: 'ev-all-threats', onchange: (e) => { this.allThreats = e.target.checked; this.rerender(); } }), ' every threat change')),
      h('div', { class: 'chips', id: 'ev-chips', title: 'Click: hide or show a kind · double-click: that kind only (again: all)' }),
      h('div', { class: 'event-list', id: 'event-list' }));
    this.list = el.querySelector('#event-list');
    this.chips = el.querySelector('#ev-chips');
    this.source = () => [];
  }
  // what the log shows is source()'s events (run.js: those up to the player's time)
  setSource(fn) { this.source = fn; }
  reset() { this.level = new Map(); this.last = null; }
  // an event known to the run: its kind counted for the chips
  count(e) {
    const n = (this.counts.get(e.kind) || 0) + 1;
    this.counts.set(e.kind, n);
    const chip = this.chips && this.chips.querySelector(`[data-kind="${CSS.escape(e.kind)}"]`);
    if (chip) chip.querySelector('.n').textContent = n;
    else if (this.chips) this.renderChips();
  }
  renderChips() {
    fill(this.chips, [...this.counts.keys()].sort().map((k) => h('button', {
      class: `chip ev-${k}${this.off.has(k) ? '' : ' on'}`, dataset: { kind: k }, 'aria-pressed': String(!this.off.has(k)),
      onclick: () => { if (this.off.has(k)) this.off.delete(k); else this.off.add(k); this.renderChips(); this.rerender(); },
      ondblclick: () => {
        const only = this.off.size === this.counts.size - 1 && !this.off.has(k);
        this.off = only ? new Set() : new Set([...this.counts.keys()].filter((x) => x !== k));
        this.renderChips(); this.rerender();
      },
    }, k, ' ', h('span', { class: 'n' }, this.counts.get(k)))));
  }
  passes(e) {
    const v = this.el.querySelector('#ev-vehicle').value, q = this.el.querySelector('#ev-text').value.toLowerCase();
    return !this.off.has(e.kind) && (!v || String(e.vehicle) === v) && (!q || `${e.kind} ${e.text}`.toLowerCase().includes(q));
  }
  // a threat change worth a row: reaching high or critical, or falling two levels from the
  // level last shown; every one when asked. Updates the level shown.
  worthShowing(e) {
    if (e.kind !== 'threat' || this.allThreats) return true;
    const lv = threatLevel(e);
    if (lv === null) return true;
    const shown = this.level.get(e.vehicle) ?? 0;
    if ((lv >= LEVELS.high && lv !== shown) || (shown >= LEVELS.high && lv <= shown - 2)) { this.level.set(e.vehicle, lv); return true; }
    return false;
  }
  text(e) {
    let t = e.text || '';
    // the engine says where in local metres ("contact at (207, 443)"): the operator reads lat/lon
    if (isFinite(e.lat) && isFinite(e.lon)) t = t.replace(/\(\s*-?[\d.]+\s*,\s*-?[\d.]+\s*\)/, fmtLatLon(e.lat, e.lon));
    return t;
  }
  // same kind, vehicle and words (numbers aside) as the row before, soon after it
  repeatOf(e) {
    const r = this.last;
    if (e.kind === 'detection' || e.kind === 'documented') return null; // each says where
    return r && r.kind === e.kind && r.vehicle === e.vehicle && r.key === (e.text || '').replace(/[-\d.]+/g, '#') && e.t_s - r.t1 <= REPEAT_S ? r : null;
  }
  row(e) {
    const r = { kind: e.kind, vehicle: e.vehicle, key: (e.text || '').replace(/[-\d.]+/g, '#'), t0: e.t_s, t1: e.t_s, n: 1 };
    r.el = h('div', { class: `ev ev-${e.kind}`, onclick: () => this.onPick(e) },
      h('span', { class: 't' }, fmtDuration(e.t_s)), h('span', { class: 'k' }, e.kind), h('span', { class: 'v' }, e.vehicle > 0 ? `#${e.vehicle}` : 'group'),
      h('span', { class: 'x' }, this.text(e)), h('span', { class: 'rep muted' }));
    return r;
  }
  // events in time order into rows (new ones, or counts on the row they repeat)
  take(events, out) {
    for (const e of events) {
      if (!this.worthShowing(e) || !this.passes(e)) continue;
      const rep = this.repeatOf(e);
      if (rep) {
        rep.n++; rep.t1 = e.t_s;
        rep.el.querySelector('.rep').textContent = ` ×${rep.n} to ${fmtDuration(rep.t1)}`;
        rep.el.querySelector('.x').textContent = this.text(e);
      } else { this.last = this.row(e); out.push(this.last.el); }
    }
  }
  // the whole list again from source()
  rerender() {
    this.reset();
    const els = [];
    this.take(this.source(), els);
    fill(this.list, els.slice(-ROWS));
    this.list.scrollTop = this.list.scrollHeight;
  }
  // the events after those shown
  append(events) {
    const stick = this.list.scrollTop + this.list.clientHeight >= this.list.scrollHeight - 20;
    const els = [];
    this.take(events, els);
    if (!els.length) return;
    this.list.append(...els);
    while (this.list.childElementCount > ROWS) this.list.firstChild.remove();
    if (stick) this.list.scrollTop = this.list.scrollHeight;
  }
}
