// plots.js — the run's time series with uPlot, after seed 000 Figs. 2.12–2.14: the
// distance of each vehicle to its neighbour (the leader, for a follower) and the
// control action (rudder, rpm), plus depth, speed and navigation error. The operator
// chooses which show (chips; three by default, side by side), each with axis ticks, a
// legend that reads the values under the cursor, zoom (drag, wheel) and pan
// (Shift+wheel), and a full-size pop-out. Buffers are capped: past the cap every other
// old sample is dropped, so a long run keeps its shape at a bounded cost. Redraws are
// batched to a few per second.
/* global uPlot */
import { vehicleColour, distanceM } from './map.js';
import { h } from './ui.js';

const CAP = 4000;

export const CHARTS = [
  { key: 'sep', title: 'Distance to neighbour (m)', get: (v) => { const n = v.neighbours_m || []; const o = v.id === 1 ? n.filter((d, j) => j !== 0 && d >= 0) : [n[0]]; const d = Math.min(...o.filter((x) => x >= 0)); return isFinite(d) ? d : null; } },
  { key: 'rudder', title: 'Rudder (°)', get: (v) => v.rudder_deg },
  { key: 'rpm', title: 'Propeller (rpm)', get: (v) => v.rpm },
  { key: 'depth', title: 'Depth (m)', get: (v) => v.depth_m, sp: (v) => v.depth_sp_m, invert: true },
  { key: 'speed', title: 'Speed through water (m/s)', get: (v) => v.u_mps, sp: (v) => v.speed_sp_mps },
  { key: 'nav', title: 'Navigation error (m)', get: (v) => (isFinite(v.est_lat) ? distanceM(v.lon, v.lat, v.est_lon, v.est_lat) : null) },
];

const DEFAULT_SHOWN = ['sep', 'depth', 'speed'];
const fmtT = (s) => `${Math.floor(s / 3600)}:${String(Math.floor((s % 3600) / 60)).padStart(2, '0')}:${String(Math.floor(s % 60)).padStart(2, '0')}`;

// The x range zoomed by the wheel about the cursor, panned with Shift+wheel; a drag
// zooms to the dragged span, a double click shows everything again (uPlot's own).
function wheelZoom(onZoom) {
  return {
    hooks: {
      ready: (u) => {
        u.over.addEventListener('wheel', (e) => {
          e.preventDefault();
          const { min, max } = u.scales.x;
          if (min === null || max === null || !(max > min)) return;
          const span = max - min;
          let lo, hi;
          if (e.shiftKey) { const d = (e.deltaY > 0 ? 0.15 : -0.15) * span; lo = min + d; hi = max + d; } else {
            const at = u.posToVal(e.offsetX, 'x'), k = e.deltaY > 0 ? 1.25 : 0.8;
            lo = at - (at - min) * k; hi = at + (max - at) * k;
          }
          const all = u.data[0];
          if (all.length) { lo = Math.max(lo, all[0]); hi = Math.min(hi, all[all.length - 1]); }
          if (hi - lo > 1) { u.setScale('x', { min: lo, max: hi }); onZoom(true); }
        }, { passive: false });
        u.over.addEventListener('dblclick', () => onZoom(false));
      },
      setSelect: (u) => { if (u.select.width > 2) onZoom(true); },
    },
  };
}

export class Plots {
  // opts.charts: the charts to choose from (CHARTS); opts.shown: the keys shown at first.
  // The choice is kept in the browser.
  constructor(el, nVehicles, opts = {}) {
    this.el = el;
    this.n = nVehicles;
    this.specs = opts.charts || CHARTS;
    this.charts = [];
    this.data = [];
    this.dirty = false;
    this.selected = 0;
    this.zoomed = new Set();
    this.pop = null;
    const kept = (localStorage.getItem(`shoal.plots.${this.specs.map((c) => c.key).join(',')}`) || '').split(',').filter((k) => this.specs.some((c) => c.key === k));
    this.shown = new Set(kept.length ? kept : opts.shown || this.specs.filter((c) => DEFAULT_SHOWN.includes(c.key)).map((c) => c.key));
    if (!this.shown.size) this.specs.slice(0, 3).forEach((c) => this.shown.add(c.key));
    el.replaceChildren();
    this.bar = h('div', { class: 'plot-choice' });
    this.grid = h('div', { class: 'plot-grid' });
    el.append(this.bar, this.grid);
    this.specs.forEach((c, ci) => {
      this.bar.append(h('button', { class: 'chip', dataset: { chart: c.key }, title: `Show or hide: ${c.title}`, onclick: () => this.toggle(c.key) }, c.title.replace(/ \(.*\)$/, '')));
      this.data.push(this.emptyData());
      this.charts.push({ spec: c, index: ci, u: null, box: null });
    });
    this.layout();
    this.ro = new ResizeObserver(() => this.resize());
    this.ro.observe(el);
    this.timer = setInterval(() => this.flushSpread(), 400);
  }
  emptyData() { return Array.from({ length: this.n + 1 + 1 }, () => []); }
  series(c) {
    const s = [{ label: 'time', value: (u, v) => (v === null || v === undefined ? '–' : fmtT(v)) }];
    for (let k = 0; k < this.n; k++) s.push({ label: `${k + 1}`, stroke: vehicleColour(k), width: 1.4, spanGaps: true, value: (u, v) => (v === null || v === undefined ? '–' : v.toFixed(Math.abs(v) >= 100 ? 0 : Math.abs(v) >= 10 ? 1 : 2)) });
    s.push({ label: 'set-point', stroke: '#000', width: 1, dash: [4, 3], spanGaps: true, show: !!c.sp });
    return s;
  }
  make(c, box, width, height) {
    return new uPlot({
      width, height, series: this.series(c.spec), legend: { show: true, live: true },
      scales: { x: { time: false }, y: c.spec.invert ? { dir: -1 } : {} },
      axes: [{ space: 60, values: (u_, vals) => vals.map((v) => fmtT(v).replace(/:\d\d$/, '')), grid: { stroke: '#eef1f4' } },
        { size: 50, space: 24, grid: { stroke: '#eef1f4' } }],
      cursor: { drag: { x: true, y: false }, focus: { prox: 16 } },
      focus: { alpha: 0.35 },
      plugins: [wheelZoom((on) => { if (on) this.zoomed.add(c.spec.key); else this.zoomed.delete(c.spec.key); })],
    }, this.data[c.index], box);
  }
  // the shown charts, side by side, each with its title and pop-out button
  layout() {
    for (const c of this.charts) if (c.u) { c.u.destroy(); c.u = null; }
    this.grid.replaceChildren();
    this.bar.querySelectorAll('.chip').forEach((b) => { const on = this.shown.has(b.dataset.chart); b.classList.toggle('on', on); b.setAttribute('aria-pressed', String(on)); });
    const list = this.charts.filter((c) => this.shown.has(c.spec.key));
    this.grid.style.gridTemplateColumns = `repeat(${Math.max(1, list.length)}, minmax(0, 1fr))`;
    for (const c of list) {
      c.box = h('div', { class: 'plot-body' });
      this.grid.append(h('div', { class: 'plot', dataset: { chart: c.spec.key } },
        h('div', { class: 'plot-head' }, h('span', {}, c.spec.title), h('button', { class: 'small pop-out', title: 'Full size (Esc closes)', onclick: () => this.popOut(c) }, '⤢')),
        c.box));
      c.u = this.make(c, c.box, 300, 120);
    }
    this.resize();
  }
  toggle(key) {
    if (this.shown.has(key)) { if (this.shown.size > 1) this.shown.delete(key); } else this.shown.add(key);
    localStorage.setItem(`shoal.plots.${this.specs.map((c) => c.key).join(',')}`, [...this.shown].join(','));
    this.layout();
  }
  popOut(c) {
    this.closePop();
    const body = h('div');
    const wrap = h('div', { class: 'plot-pop', dataset: { chart: c.spec.key }, onclick: (e) => { if (e.target === wrap) this.closePop(); } },
      h('div', { class: 'card' },
        h('div', { class: 'plot-head' }, h('strong', {}, c.spec.title), h('span', { class: 'muted' }, ' · drag: zoom · wheel: zoom · Shift+wheel: pan · double-click: all'),
          h('button', { class: 'small', onclick: () => this.closePop() }, 'Close')),
        body));
    document.body.append(wrap);
    const u = this.make(c, body, Math.round(window.innerWidth * 0.86), Math.round(window.innerHeight * 0.62));
    this.onKey = (e) => { if (e.key === 'Escape') this.closePop(); };
    document.addEventListener('keydown', this.onKey);
    this.pop = { c, u, wrap };
  }
  closePop() {
    if (!this.pop) return;
    this.pop.u.destroy(); this.pop.wrap.remove();
    document.removeEventListener('keydown', this.onKey);
    this.zoomed.delete(this.pop.c.spec.key);
    this.pop = null;
  }
  destroy() { clearInterval(this.timer); cancelAnimationFrame(this.raf); this.ro.disconnect(); this.closePop(); this.charts.forEach((c) => c.u && c.u.destroy()); this.el.replaceChildren(); }
  resize() {
    for (const c of this.charts) {
      if (!c.u) continue;
      // uPlot's height is the canvas and axes; the legend sits below it
      const legend = c.u.root.querySelector('.u-legend');
      const w = c.box.clientWidth || 300, extra = (legend ? legend.offsetHeight : 20) + 4;
      c.u.setSize({ width: w, height: Math.max(80, (c.box.clientHeight || 160) - extra) });
    }
  }
  setSelected(k) { this.selected = k; }
  // one frame: vehicles with id 1..n
  push(t, vehicles, cap = true) {
    const byId = [];
    for (const v of vehicles) byId[v.id] = v;
    for (let ci = 0; ci < this.charts.length; ci++) {
      const spec = this.charts[ci].spec, d = this.data[ci];
      d[0].push(t);
      for (let k = 0; k < this.n; k++) {
        const v = byId[k + 1];
        const y = v && v.mode !== 'deck' ? spec.get(v) : null;
        d[k + 1].push(y === undefined ? null : y);
      }
      const sv = spec.sp ? byId[this.selected + 1] : null;
      const sy = sv ? spec.sp(sv) : null;
      d[this.n + 1].push(sy === undefined ? null : sy);
      if (cap && d[0].length > CAP) {
        const half = d[0].length - CAP / 2;
        for (const arr of d) {
          const old = arr.splice(0, half);
          arr.unshift(...old.filter((_, j) => j % 2 === 0));
        }
      }
    }
    this.dirty = true;
  }
  // A whole track at once (a replay opened or jumped): every stride-th frame and the
  // last, so that no more than CAP samples are kept.
  load(frames) {
    for (const d of this.data) for (const arr of d) arr.length = 0;
    const stride = Math.max(1, Math.ceil(frames.length / CAP));
    for (let i = 0; i < frames.length; i += stride) this.push(frames[i].t_s, frames[i].vehicles, false);
    if (frames.length && (frames.length - 1) % stride) this.push(frames[frames.length - 1].t_s, frames[frames.length - 1].vehicles, false);
    this.dirty = true;
    this.flush();
  }
  reset() { for (const d of this.data) for (const arr of d) arr.length = 0; this.dirty = true; this.flush(); }
  // every chart now (a track loaded, the data reset)
  flush() {
    if (!this.dirty) return;
    this.dirty = false;
    cancelAnimationFrame(this.raf); this.raf = 0;
    for (const c of this.charts) if (c.u) this.redraw(c.u, c);
    if (this.pop) this.redraw(this.pop.u, this.pop.c);
  }
  // as data comes: one chart per animation frame, so a frame of the map never waits for
  // all of them (a chart of 4,000 samples of seven series takes several ms to draw)
  flushSpread() {
    if (!this.dirty || this.raf) return;
    this.dirty = false;
    const todo = this.charts.filter((c) => c.u).map((c) => [c.u, c]);
    if (this.pop) todo.push([this.pop.u, this.pop.c]);
    const next = () => {
      this.raf = 0;
      const job = todo.shift();
      if (!job) return;
      // a chart closed or re-made meanwhile is left to the next round
      if (job[0] === job[1].u || (this.pop && job[0] === this.pop.u)) this.redraw(job[0], job[1]);
      if (todo.length) this.raf = requestAnimationFrame(next);
    };
    this.raf = requestAnimationFrame(next);
  }
  // a chart the operator zoomed keeps its range as data comes
  redraw(u, c) { u.setData(this.data[c.index], !this.zoomed.has(c.spec.key)); }
}
