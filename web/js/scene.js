// scene.js — a group of vehicles on the map, fed one telemetry frame at a time (live
// from the websocket or replayed from the store): each vehicle's icon with heading and
// threat ring, its true trail, its own navigation estimate (hollow circle, tied to the
// truth), what the operator post last heard of it (grey square, coloured by the age of
// that report), the acoustic links from the leader coloured by the age of the leader's
// last status at the follower, the side-scan swath painted as it grows, the RHAB buoy,
// and contacts as the events report them.
/* global L */
import { vehicleColour, vehicleIcon } from './map.js';
import { fmt, fmtDuration } from './ui.js';

const TRAIL_MIN_M = 4;        // a trail point only every few metres
const TRAIL_MAX = 6000;       // points per vehicle kept on the map
const ageColour = (s) => (s < 0 || s === undefined || s === null ? '#999' : s <= 20 ? '#2e7d32' : s <= 90 ? '#f9a825' : '#c62828');

export class Scene {
  constructor(map, opts = {}) {
    this.map = map;
    this.opts = opts;
    this.layer = L.layerGroup().addTo(map);
    this.swathRenderer = L.canvas({ padding: 0.3 });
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
    this.onZoom = () => this.restyleSwaths();
    map.on('zoomend', this.onZoom);
  }
  destroy() { this.map.off('zoomend', this.onZoom); this.layer.remove(); }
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
      trail: L.polyline([], { color: c, weight: 1.5, opacity: 0.8, interactive: false }).addTo(this.trailLayer),
      est: L.circleMarker([0, 0], { radius: 5, color: c, weight: 1.5, fill: false, interactive: false }),
      estTie: L.polyline([], { color: c, weight: 1, dashArray: '2 3', interactive: false }),
      post: L.marker([0, 0], { interactive: false, keyboard: false, icon: L.divIcon({ className: 'post-icon', html: '', iconSize: [10, 10] }) }),
      link: L.polyline([], { weight: 1.5, opacity: 0.8, interactive: false }),
      swath: null, swathM: 0,
    };
    this.v.set(id, s);
    return s;
  }
  // One vehicle's state at t (fields as the frame's; relays give fewer).
  update(t, vs, rhab) {
    for (const f of vs) {
      if (!isFinite(f.lat) || !isFinite(f.lon)) continue;
      const id = f.id ?? f.vehicle;
      const s = this.vehicle(id, f.id ? `${f.id}` : f.vehicle);
      const ll = [f.lat, f.lon];
      s.last = f; s.t = t;
      const head = f.heading_deg ?? 0;
      const key = `${Math.round(head / 3)}|${f.threat}|${this.selected === id}`;
      if (!s.icon) {
        s.icon = L.marker(ll, { icon: vehicleIcon(s.index, head, f.threat, s.label, this.selected === id), zIndexOffset: 1000, keyboard: false })
          .on('click', () => this.select(id)).addTo(this.iconLayer);
        s.icon.bindTooltip('', { direction: 'top', offset: [0, -16] });
      } else {
        s.icon.setLatLng(ll);
        if (s.iconKey !== key) s.icon.setIcon(vehicleIcon(s.index, head, f.threat, s.label, this.selected === id));
      }
      s.iconKey = key;
      s.icon.setTooltipContent(`${s.label}: ${f.mode || ''} · ${fmt(f.depth_m, 1)} m · ${fmt(f.u_mps ?? f.sog_mps, 2)} m/s${f.battery_wh !== undefined ? ` · ${fmt(f.battery_wh, 0)} Wh` : ''}`);
      const moved = !s.lastTrail || this.map.distance(s.lastTrail, ll) >= TRAIL_MIN_M;
      if (moved && f.mode !== 'deck') {
        s.trail.addLatLng(ll);
        const pts = s.trail.getLatLngs();
        if (pts.length > TRAIL_MAX) s.trail.setLatLngs(pts.filter((_, k) => k % 2 === 0 || k > pts.length - 200));
        this.paintSwath(s, f, ll);
        s.lastTrail = ll;
      }
      if (isFinite(f.est_lat)) {
        const e = [f.est_lat, f.est_lon];
        s.est.setLatLng(e); s.estTie.setLatLngs([ll, e]);
        if (!this.linkLayer.hasLayer(s.est)) { s.est.addTo(this.linkLayer); s.estTie.addTo(this.linkLayer); }
      }
      if (f.post) {
        s.post.setLatLng([f.post.lat, f.post.lon]);
        const el = s.post.getElement();
        if (!this.linkLayer.hasLayer(s.post)) s.post.addTo(this.linkLayer);
        if (el) el.style.background = ageColour(f.post.age_s);
      }
    }
    // the acoustic links: the leader to each follower, by the age of the leader's news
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
    if (rhab && isFinite(rhab.lat)) {
      if (!this.rhab) this.rhab = L.marker([rhab.lat, rhab.lon], { interactive: true, icon: L.divIcon({ className: 'rhab-icon', html: '◆', iconSize: [16, 16], iconAnchor: [8, 8] }) }).bindTooltip('RHAB buoy (USBL, radio to the post)').addTo(this.layer);
      else this.rhab.setLatLng([rhab.lat, rhab.lon]);
    }
  }
  // The swath as a thick line in metres: the frame says how far the sonar sees each side
  // (swath_m); without it (older frames, relays) the planned range while surveying.
  paintSwath(s, f, ll) {
    let w = f.swath_m;
    if (w === undefined) w = f.mode === 'survey' && f.altitude_m > 0 && f.altitude_m < 2.5 * (this.opts.altitude || 5) ? this.swathRange : 0;
    if (!(w > 0)) { s.swath = null; s.swathM = 0; return; }
    if (!s.swath || Math.abs(w - s.swathM) > 0.15 * s.swathM) {
      const start = s.lastTrail ? [s.lastTrail] : [];
      s.swath = L.polyline(start, { renderer: this.swathRenderer, color: s.colour, opacity: 0.16, lineCap: 'butt', lineJoin: 'round', interactive: false, weight: 1 });
      s.swath.swathM = w;
      s.swathM = w;
      this.restyleOne(s.swath);
      s.swath.addTo(this.swathLayer);
    }
    s.swath.addLatLng(ll);
  }
  restyleOne(line) { line.setStyle({ weight: Math.max(1, (2 * line.swathM) / this.map.metresPerPixel()) }); }
  restyleSwaths() { this.swathLayer.eachLayer((l) => this.restyleOne(l)); }
  contact(ev) {
    if (!isFinite(ev.lat)) return;
    const documented = ev.kind === 'documented';
    const fa = ev.kind === 'detection' && ev.other < 0;
    const m = L.circleMarker([ev.lat, ev.lon], {
      radius: documented ? 7 : 5, color: documented ? '#1b5e20' : fa ? '#757575' : '#e65100', weight: 2,
      fillColor: documented ? '#66bb6a' : fa ? '#bdbdbd' : '#ffb74d', fillOpacity: 0.9,
    }).bindTooltip(`${ev.kind} by vehicle ${ev.vehicle} at ${fmtDuration(ev.t_s)}: ${ev.text || ''}`);
    m.addTo(this.contactLayer);
  }
  select(id) {
    this.selected = id;
    for (const s of this.v.values()) { s.iconKey = ''; if (s.last) s.icon.setIcon(vehicleIcon(s.index, s.last.heading_deg ?? 0, s.last.threat, s.label, id === s.id)); }
    this.onSelect(id);
  }
  position(id) { const s = this.v.get(id); return s && s.last ? [s.last.lat, s.last.lon] : null; }
}
