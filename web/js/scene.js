// scene.js — a group of vehicles on the map, fed one telemetry frame at a time (live
// from the websocket or replayed from the store): each vehicle's icon with heading and
// threat ring, its true trail, its own navigation estimate (hollow circle, tied to the
// truth), what the operator post last heard of it (grey square, coloured by the age of
// that report), the acoustic links from the leader coloured by the age of the leader's
// last status at the follower, the side-scan swath painted as it grows, the RHAB buoy,
// and contacts as the events report them.
/* global L */
import { vehicleColour, vehicleIcon } from './map.js';
import { fmt, fmtDuration, fmtLatLon } from './ui.js';

const TRAIL_MIN_M = 4;        // a trail point only every few metres
// Trails and swaths reach the map at most this often: a canvas change repaints and
// uploads the whole canvas (a few ms each on a software compositor), while the icons
// move every frame. At 2 a second the heavy frames are under 5 % of a live run's.
const FLUSH_MS = 500;
const SHOWN_PX = 2;           // drawn points at least this many pixels apart: decimated by zoom
const ageColour = (s) => (s < 0 || s === undefined || s === null ? '#999' : s <= 20 ? '#2e7d32' : s <= 90 ? '#f9a825' : '#c62828');
// the square of a short distance in metres (equirectangular: exact enough for spacing)
function d2(a, b) {
  const dy = (a[0] - b[0]) * 111195, dx = (a[1] - b[1]) * 111195 * Math.cos((a[0] * Math.PI) / 180);
  return dx * dx + dy * dy;
}
// the points at least minM apart, the first and the last kept
export function decimate(pts, minM) {
  if (pts.length < 3) return pts.slice();
  const m2 = minM * minM, out = [pts[0]];
  for (let k = 1; k < pts.length - 1; k++) if (d2(out[out.length - 1], pts[k]) >= m2) out.push(pts[k]);
  out.push(pts[pts.length - 1]);
  return out;
}

// A line drawn as pieces of at most PIECE points, so that a growing track touches only
// its last piece on the map (one long polyline is re-projected whole on every change).
// Each piece carries w, the swath's half-width it is drawn with.
const PIECE = 400;
class Pieces {
  constructor(layer, style) { this.layer = layer; this.style = style; this.list = []; this.from = 0; }
  start(w, first) { this.list.push({ w, pts: first ? [first] : [], line: null, dirty: true }); }
  lastPt() { const p = this.list[this.list.length - 1]; return p && p.pts[p.pts.length - 1]; }
  push(ll) {
    let p = this.list[this.list.length - 1];
    if (!p) { this.start(0); p = this.list[0]; }
    if (p.pts.length >= PIECE) { this.start(p.w, p.pts[p.pts.length - 1]); p = this.list[this.list.length - 1]; }
    p.pts.push(ll);
    p.dirty = true;
  }
  flush() {
    for (let k = this.from; k < this.list.length; k++) {
      const p = this.list[k];
      if (!p.dirty) continue;
      p.dirty = false;
      if (!p.line) { p.line = L.polyline(p.pts, this.style(p)); p.line.addTo(this.layer); } else p.line.setLatLngs(p.pts);
    }
    this.from = Math.max(0, this.list.length - 1);
  }
  clear() { for (const p of this.list) if (p.line) p.line.remove(); this.list = []; this.from = 0; }
}

export class Scene {
  constructor(map, opts = {}) {
    this.map = map;
    this.opts = opts;
    this.layer = L.layerGroup().addTo(map);
    this.swathRenderer = L.canvas({ padding: 0.1 });
    this.trailRenderer = L.canvas({ padding: 0.1 });
    this.swathLayer = L.layerGroup().addTo(this.layer);
    this.trailLayer = L.layerGroup().addTo(this.layer);
    this.linkLayer = L.layerGroup().addTo(this.layer);
    this.contactLayer = L.layerGroup().addTo(this.layer);
    this.iconLayer = L.layerGroup().addTo(this.layer);
    this.v = new Map();
    this.selected = null;
    this.onSelect = opts.onSelect || (() => {});
    this.rhab = null;
    this.swathRange = opts.swathRange || 0;
    this.minM = SHOWN_PX * map.metresPerPixel();
    this.onZoom = () => { this.minM = SHOWN_PX * this.map.metresPerPixel(); this.redecimate(); };
    map.on('zoomend', this.onZoom);
  }
  destroy() { this.map.off('zoomend', this.onZoom); clearTimeout(this.flushTimer); this.layer.remove(); }
  clear() {
    this.swathLayer.clearLayers(); this.trailLayer.clearLayers(); this.linkLayer.clearLayers(); this.contactLayer.clearLayers(); this.iconLayer.clearLayers();
    this.v.clear();
    if (this.rhab) { this.rhab.remove(); this.rhab = null; }
  }
  vehicle(id, label) {
    let s = this.v.get(id);
    if (s) return s;
    const i = this.v.size;
    const c = vehicleColour(typeof id === 'number' ? id - 1 : i);
    s = {
      id, index: typeof id === 'number' ? id - 1 : i, label: label || String(id), colour: c, last: null, lastTrail: null, icon: null,
      trail: new Pieces(this.trailLayer, () => ({ renderer: this.trailRenderer, color: c, weight: 1.5, opacity: 0.8, interactive: false })),
      swath: new Pieces(this.swathLayer, (p) => ({ renderer: this.swathRenderer, color: c, opacity: 0.16, lineCap: 'butt', lineJoin: 'round', interactive: false, weight: this.swathWeight(p.w) })),
      pts: [], segs: [], seg: null,
      est: L.circleMarker([0, 0], { radius: 5, color: c, weight: 1.5, fill: false, interactive: false }),
      estTie: L.polyline([], { color: c, weight: 1, dashArray: '2 3', interactive: false }),
      post: L.marker([0, 0], { interactive: false, keyboard: false, icon: L.divIcon({ className: 'post-icon', html: '', iconSize: [10, 10] }) }),
      link: L.polyline([], { weight: 1.5, opacity: 0.8, interactive: false }),
    };
    this.v.set(id, s);
    return s;
  }
  // The vehicles' states at t (fields as the frame's; relays give fewer). draw false
  // only keeps the track (a replay loading or jumping): place() and flush() draw it.
  update(t, vs, rhab, draw = true) {
    for (const f of vs) {
      if (!isFinite(f.lat) || !isFinite(f.lon)) continue;
      const id = f.id ?? f.vehicle;
      const s = this.vehicle(id, f.id ? `${f.id}` : f.vehicle);
      const ll = [f.lat, f.lon];
      s.last = f; s.t = t;
      this.ingest(s, f, ll);
    }
    if (rhab && isFinite(rhab.lat)) this.lastRhab = rhab;
    if (draw) this.place();
  }
  // A whole track at once (frames in time order): drawn once, at the last state of each.
  load(frames) {
    for (const fr of frames) this.update(fr.t_s, fr.vehicles, fr.rhab, false);
    this.place(true);
  }
  // now: the trails and swaths drawn at once, not at the next FLUSH_MS
  place(now = false) {
    for (const s of this.v.values()) if (s.last) this.placeOne(s);
    this.placeLinks();
    if (now) this.flush(); else this.flushSoon();
  }
  ingest(s, f, ll) {
    if (f.mode === 'deck' || (s.lastTrail && d2(s.lastTrail, ll) < TRAIL_MIN_M * TRAIL_MIN_M)) return;
    s.pts.push(ll);
    if (this.far(s.trail.lastPt(), ll)) s.trail.push(ll);
    this.paintSwath(s, f, ll);
    s.lastTrail = ll;
  }
  placeOne(s) {
    const f = s.last, id = s.id, ll = [f.lat, f.lon];
    const head = f.heading_deg ?? 0;
    // a new icon only when the threat ring or the selection changes; a turn rotates the
    // one there (a new icon is a new element: parsed, styled and laid out again)
    const key = `${f.threat}|${this.selected === id}`, turn = Math.round(head / 3);
    if (!s.icon) {
      s.icon = L.marker(ll, { icon: vehicleIcon(s.index, head, f.threat, s.label, this.selected === id), zIndexOffset: 1000, keyboard: false })
        .on('click', () => this.select(id)).addTo(this.iconLayer);
      s.icon.bindTooltip('', { direction: 'top', offset: [0, -16] });
    } else {
      s.icon.setLatLng(ll);
      if (s.iconKey !== key) s.icon.setIcon(vehicleIcon(s.index, head, f.threat, s.label, this.selected === id));
      else if (s.iconTurn !== turn) { const svg = s.icon.getElement()?.firstElementChild; if (svg) svg.style.transform = `rotate(${head}deg)`; }
    }
    s.iconKey = key; s.iconTurn = turn;
    s.icon.setTooltipContent(`${s.label}: ${f.mode || ''} · ${fmt(f.depth_m, 1)} m · ${fmt(f.u_mps ?? f.sog_mps, 2)} m/s${f.battery_wh !== undefined ? ` · ${fmt(f.battery_wh, 0)} Wh` : ''}`);
    if (isFinite(f.est_lat)) {
      const e = [f.est_lat, f.est_lon];
      s.est.setLatLng(e); s.estTie.setLatLngs([ll, e]);
      if (!this.linkLayer.hasLayer(s.est)) { s.est.addTo(this.linkLayer); s.estTie.addTo(this.linkLayer); }
    }
    if (f.post) {
      s.post.setLatLng([f.post.lat, f.post.lon]);
      if (!this.linkLayer.hasLayer(s.post)) s.post.addTo(this.linkLayer);
      const el = s.post.getElement();
      if (el) el.style.background = ageColour(f.post.age_s);
    }
  }
  // the acoustic links: the leader to each follower, by the age of the leader's news
  placeLinks() {
    const lead = this.v.get(1);
    for (const s of this.v.values()) {
      if (!lead || s === lead || !s.last || !lead.last || s.last.leader_age_s === undefined || s.last.mode === 'deck' || lead.last.mode === 'deck') {
        s.link.remove();
        continue;
      }
      s.link.setLatLngs([[lead.last.lat, lead.last.lon], [s.last.lat, s.last.lon]]);
      s.link.setStyle({ color: ageColour(s.last.leader_age_s), dashArray: s.last.comm_ok ? null : '4 4' });
      if (!this.linkLayer.hasLayer(s.link)) s.link.addTo(this.linkLayer);
    }
    const rhab = this.lastRhab;
    if (rhab) {
      if (!this.rhab) this.rhab = L.marker([rhab.lat, rhab.lon], { interactive: true, icon: L.divIcon({ className: 'rhab-icon', html: '◆', iconSize: [16, 16], iconAnchor: [8, 8] }) }).bindTooltip('RHAB buoy (USBL, radio to the post)').addTo(this.layer);
      else this.rhab.setLatLng([rhab.lat, rhab.lon]);
    }
  }
  far(a, b) { return !a || d2(a, b) >= this.minM * this.minM; }
  // what changed since the last flush onto the map
  flush() {
    clearTimeout(this.flushTimer); this.flushTimer = 0;
    this.flushed = performance.now();
    for (const s of this.v.values()) { s.trail.flush(); s.swath.flush(); }
  }
  flushSoon() {
    if (this.flushTimer) return;
    const wait = FLUSH_MS - (performance.now() - (this.flushed || 0));
    if (wait <= 0) this.flush(); else this.flushTimer = setTimeout(() => this.flush(), wait);
  }
  // the zoom changed: the drawn points again, as far apart as the new scale wants
  redecimate() {
    for (const s of this.v.values()) {
      s.trail.clear();
      for (const p of decimate(s.pts, this.minM)) s.trail.push(p);
      s.swath.clear();
      for (const g of s.segs) { s.swath.start(g.w); for (const p of decimate(g.pts, this.minM)) s.swath.push(p); }
    }
    this.flush();
  }
  // The swath as a thick line in metres: the frame says how far the sonar sees each side
  // (swath_m); without it (older frames, relays) the planned range while surveying. A
  // new line where the width changes by more than 15 %.
  paintSwath(s, f, ll) {
    let w = f.swath_m;
    if (w === undefined) w = f.mode === 'survey' && f.altitude_m > 0 && f.altitude_m < 2.5 * (this.opts.altitude || 5) ? this.swathRange : 0;
    if (!(w > 0)) { s.seg = null; return; }
    if (!s.seg || Math.abs(w - s.seg.w) > 0.15 * s.seg.w) {
      s.seg = { w, pts: s.lastTrail ? [s.lastTrail] : [] };
      s.segs.push(s.seg);
      s.swath.start(w, s.lastTrail);
    }
    s.seg.pts.push(ll);
    if (this.far(s.swath.lastPt(), ll)) s.swath.push(ll);
  }
  swathWeight(w) { return Math.max(1, (2 * w) / this.map.metresPerPixel()); }
  contact(ev) {
    if (!isFinite(ev.lat)) return;
    const documented = ev.kind === 'documented';
    const fa = ev.kind === 'detection' && ev.other < 0;
    const m = L.circleMarker([ev.lat, ev.lon], {
      radius: documented ? 7 : 5, color: documented ? '#1b5e20' : fa ? '#757575' : '#e65100', weight: 2,
      fillColor: documented ? '#66bb6a' : fa ? '#bdbdbd' : '#ffb74d', fillOpacity: 0.9,
    }).bindTooltip(`${fa ? 'false alarm' : ev.kind} by vehicle ${ev.vehicle} at ${fmtDuration(ev.t_s)}: ${fmtLatLon(ev.lat, ev.lon)}`);
    m.addTo(this.contactLayer);
  }
  select(id) {
    this.selected = id;
    for (const s of this.v.values()) { s.iconKey = ''; if (s.last) s.icon.setIcon(vehicleIcon(s.index, s.last.heading_deg ?? 0, s.last.threat, s.label, id === s.id)); }
    this.onSelect(id);
  }
  position(id) { const s = this.v.get(id); return s && s.last ? [s.last.lat, s.last.lon] : null; }
}
