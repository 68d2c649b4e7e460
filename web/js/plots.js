// plots.js — the run's time series with uPlot, after seed 000 Figs. 2.12–2.14: the
// distance of each vehicle to its neighbour (the leader, for a follower) and the
// control action (rudder, rpm), plus depth, speed and navigation error. Buffers are
// capped: past the cap every other old sample is dropped, so a long run keeps its
// shape at a bounded cost. Redraws are batched to a few per second.
/* global uPlot */
import { vehicleColour, distanceM } from './map.js';

const CAP = 4000;

export const CHARTS = [
  { key: 'sep', title: 'Distance to neighbour (m)', get: (v) => { const n = v.neighbours_m || []; const o = v.id === 1 ? n.filter((d, j) => j !== 0 && d >= 0) : [n[0]]; const d = Math.min(...o.filter((x) => x >= 0)); return isFinite(d) ? d : null; } },
  { key: 'rudder', title: 'Rudder (°)', get: (v) => v.rudder_deg },
  { key: 'rpm', title: 'Propeller (rpm)', get: (v) => v.rpm },
  { key: 'depth', title: 'Depth (m)', get: (v) => v.depth_m, sp: (v) => v.depth_sp_m, invert: true },
  { key: 'speed', title: 'Speed through water (m/s)', get: (v) => v.u_mps, sp: (v) => v.speed_sp_mps },
  { key: 'nav', title: 'Navigation error (m)', get: (v) => (isFinite(v.est_lat) ? distanceM(v.lon, v.lat, v.est_lon, v.est_lat) : null) },
];

export class Plots {
  constructor(el, nVehicles, opts = {}) {
    this.el = el;
    this.n = nVehicles;
    this.charts = [];
    this.data = [];
    this.dirty = false;
    this.selected = 0;
    el.replaceChildren();
    for (const c of opts.charts || CHARTS) {
      const box = document.createElement('div');
      box.className = 'plot';
      box.dataset.chart = c.key;
      el.append(box);
      const series = [{}];
      for (let k = 0; k < nVehicles; k++) series.push({ label: `${k + 1}`, stroke: vehicleColour(k), width: 1.2, spanGaps: true });
      if (c.sp) series.push({ label: 'set-point', stroke: '#000', width: 1, dash: [4, 3], spanGaps: true });
      const d = series.map(() => []);
      const u = new uPlot({
        title: c.title, width: 300, height: 150, series, legend: { show: false },
        scales: { x: { time: false }, y: c.invert ? { dir: -1 } : {} },
        axes: [{ values: (u_, vals) => vals.map((s) => `${Math.floor(s / 3600)}:${String(Math.floor((s % 3600) / 60)).padStart(2, '0')}`) }, { size: 52 }],
        cursor: { drag: { x: true, y: false } },
      }, d, box);
      this.charts.push({ spec: c, u, box });
      this.data.push(d);
    }
    this.resize();
    this.ro = new ResizeObserver(() => this.resize());
    this.ro.observe(el);
    this.timer = setInterval(() => this.flush(), 400);
  }
  destroy() { clearInterval(this.timer); this.ro.disconnect(); this.charts.forEach((c) => c.u.destroy()); this.el.replaceChildren(); }
  resize() {
    for (const c of this.charts) {
      // uPlot's height is the canvas and axes; its title and legend sit outside it
      const w = c.box.clientWidth || 300, extra = 26;
      c.u.setSize({ width: w, height: Math.max(60, (c.box.clientHeight || 160) - extra) });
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
      if (spec.sp) {
        const v = byId[this.selected + 1];
        const y = v ? spec.sp(v) : null;
        d[this.n + 1].push(y === undefined ? null : y);
      }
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
  flush() {
    if (!this.dirty) return;
    this.dirty = false;
    this.charts.forEach((c, i) => c.u.setData(this.data[i]));
  }
}
