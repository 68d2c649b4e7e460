// map.js — the one Leaflet map every screen draws on. Offline first: the default base is
// a lon/lat graticule with a scale bar over Natural Earth's land (built into web/vendor
// by make web), the cursor's position and a measuring tool, nothing fetched from away; the operator may add raster
// charts served by shoald from a local MBTiles file (/tiles/{z}/{x}/{y}), a tile URL of
// their own (kept in this browser), and a coastline or chart GeoJSON loaded from a file.
/* global L */
import { withToken } from './api.js';
import { fmtLen, fmtArea } from './units.js';

export const COLOURS = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2',
  '#7f7f7f', '#bcbd22', '#393b79', '#ad494a', '#637939', '#7b4173', '#e7ba52', '#3182bd'];
export const vehicleColour = (i) => COLOURS[i % COLOURS.length];

const STEPS = [30, 10, 5, 2, 1, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002, 0.001, 0.0005, 0.0002, 0.0001];

// A graticule label. The line's value comes from adding steps and is a hair off the
// round number (-122.00000000001 or -121.99999999999): rounded to the label's minutes
// first, so it never reads "122°-0.0′W" nor "121°60.0′W".
export function fmtDeg(v, pos, neg, step) {
  const mdec = step < 1 / 60 ? (step < 0.001 ? 2 : 1) : 0;
  const k = 10 ** mdec;
  const tenths = Math.round(Math.abs(v) * 60 * k); // whole label units of minutes
  const d = Math.floor(tenths / (60 * k));
  const m = (tenths - d * 60 * k) / k;
  const hemi = tenths === 0 ? '' : v > 0 ? pos : neg;
  return `${d}°${m.toFixed(mdec).padStart(mdec ? 3 + mdec : 2, '0')}′${hemi}`;
}

// Lines of latitude and longitude at a spacing that gives a handful on the screen,
// labelled on the left and bottom edges.
const Graticule = L.LayerGroup.extend({
  onAdd(map) {
    L.LayerGroup.prototype.onAdd.call(this, map);
    map.on('moveend zoomend resize', this.redraw, this);
    this.redraw();
  },
  onRemove(map) {
    map.off('moveend zoomend resize', this.redraw, this);
    L.LayerGroup.prototype.onRemove.call(this, map);
  },
  redraw() {
    const map = this._map;
    if (!map) return;
    this.clearLayers();
    const b = map.getBounds();
    const span = Math.max(b.getEast() - b.getWest(), b.getNorth() - b.getSouth());
    const step = STEPS.find((s) => span / s >= 4) || STEPS[STEPS.length - 1];
    // not Geoman's: drawing never snaps to it, "Edit vertices" never gives it handles
    const style = { color: '#6b8aa8', weight: 1, opacity: 0.55, interactive: false, pmIgnore: true, snapIgnore: true };
    const s0 = Math.max(-85, b.getSouth()), n0 = Math.min(85, b.getNorth());
    for (let lat = Math.ceil(s0 / step) * step; lat <= n0; lat += step) {
      this.addLayer(L.polyline([[lat, b.getWest()], [lat, b.getEast()]], style));
      const p = map.latLngToContainerPoint([lat, b.getWest()]);
      this.addLayer(L.marker(map.containerPointToLatLng([4, p.y]), {
        interactive: false, keyboard: false, pmIgnore: true, snapIgnore: true,
        icon: L.divIcon({ className: 'grat-label', html: fmtDeg(lat, 'N', 'S', step), iconSize: null }),
      }));
    }
    for (let lon = Math.ceil(b.getWest() / step) * step; lon <= b.getEast(); lon += step) {
      this.addLayer(L.polyline([[s0, lon], [n0, lon]], style));
      const size = map.getSize();
      const p = map.latLngToContainerPoint([b.getSouth(), lon]);
      this.addLayer(L.marker(map.containerPointToLatLng([p.x + 3, size.y - 16]), {
        interactive: false, keyboard: false, pmIgnore: true, snapIgnore: true,
        icon: L.divIcon({ className: 'grat-label', html: fmtDeg(lon, 'E', 'W', step), iconSize: null }),
      }));
    }
  },
});

// Land from Natural Earth, built into web/vendor/land/ by `make web` (web/tools/land.mjs):
// the 1:10m cells of 5° in view from zoom 6, the 1:50m world below; filled on a canvas
// in a pane under the charts' tiles, so a chart covers it where it has tiles.
function landLayer(map) {
  const pane = map.createPane('land');
  pane.style.zIndex = 150;
  pane.style.pointerEvents = 'none';
  const style = { renderer: L.canvas({ pane: 'land', padding: 0.2 }), pane: 'land', stroke: false, fillColor: '#ece3c6', fillOpacity: 1, interactive: false, pmIgnore: true, snapIgnore: true };
  const group = L.layerGroup();
  const cells = new Map();
  let index = null, world = null, cell = 5;
  const load = (name) => fetch(`vendor/land/${name}.json`).then((r) => (r.ok ? r.json() : Promise.reject(new Error(`land ${name}: ${r.status}`))));
  const layerOf = (gj) => L.geoJSON(gj, { style: () => style, pmIgnore: true, snapIgnore: true, interactive: false });
  async function update() {
    if (!map.hasLayer(group)) return;
    if (!index) {
      index = await load('index').catch(() => ({ cells: [] }));
      index.set = new Set(index.cells);
      cell = index.cell || 5;
    }
    const fine = map.getZoom() >= 6;
    if (!fine) {
      for (const l of cells.values()) if (l !== 'loading') group.removeLayer(l);
      if (!world) { world = 'loading'; load('world-50m').then((gj) => { world = layerOf(gj); if (map.getZoom() < 6) group.addLayer(world); }).catch(() => { world = null; }); } else if (world !== 'loading') group.addLayer(world);
      return;
    }
    if (world && world !== 'loading') group.removeLayer(world);
    const b = map.getBounds();
    for (let y = Math.floor(b.getSouth() / cell) * cell; y < b.getNorth(); y += cell) {
      for (let x = Math.floor(b.getWest() / cell) * cell; x < b.getEast(); x += cell) {
        const key = `${y}_${x}`;
        if (!index.set.has(key)) continue;
        const l = cells.get(key);
        if (!l) {
          cells.set(key, 'loading');
          load(key).then((gj) => { const ly = layerOf(gj); cells.set(key, ly); if (map.getZoom() >= 6) group.addLayer(ly); }).catch(() => cells.delete(key));
        } else if (l !== 'loading') group.addLayer(l);
      }
    }
  }
  map.on('moveend', update);
  group.on('add', update);
  group.cellsLoaded = () => [...cells.entries()].filter(([, l]) => l !== 'loading').map(([k]) => k);
  return group;
}

export function createMap(el, config) {
  const map = L.map(el, { zoomControl: true, preferCanvas: false, worldCopyJump: false, keyboard: false })
    .setView([50.31, -4.16], 12);
  // the container changes size with the layout (panels, wall-screen sizes), not only
  // with the window, which is all Leaflet watches
  new ResizeObserver(() => map.invalidateSize({ pan: false })).observe(el);
  const graticule = new Graticule().addTo(map);
  L.control.scale({ imperial: false, maxWidth: 160 }).addTo(map);
  cursorReadout().addTo(map);
  measureTool().addTo(map);
  const bases = { 'Graticule only (offline)': L.layerGroup() };
  if (config.tiles) {
    bases['Chart (local MBTiles)'] = L.tileLayer(withToken('/tiles/{z}/{x}/{y}?blank=1'), {
      minZoom: config.tiles.minzoom ?? 0, maxZoom: 20, maxNativeZoom: config.tiles.maxzoom ?? 18,
      attribution: config.tiles.name || 'local chart',
    });
  }
  const custom = localStorage.getItem('shoal.tileUrl');
  if (custom) bases['Custom tiles'] = L.tileLayer(custom, { maxZoom: 20 });
  const chosen = localStorage.getItem('shoal.base');
  (bases[chosen] || bases['Chart (local MBTiles)'] || bases['Graticule only (offline)']).addTo(map);
  const land = landLayer(map).addTo(map);
  const overlays = { 'Land (Natural Earth, offline)': land, Graticule: graticule };
  const coast = L.geoJSON(null, { style: { color: '#7a6a3a', weight: 1.2, fillColor: '#e8dfc0', fillOpacity: 0.6 }, interactive: false, pmIgnore: true, snapIgnore: true });
  const saved = localStorage.getItem('shoal.coastline');
  if (saved) {
    try { coast.addData(JSON.parse(saved)); coast.addTo(map); } catch { localStorage.removeItem('shoal.coastline'); }
  }
  overlays['Coastline / chart (GeoJSON)'] = coast;
  const layers = L.control.layers(bases, overlays, { position: 'topright' }).addTo(map);
  map.on('baselayerchange', (e) => localStorage.setItem('shoal.base', e.name));
  // the scale of metres to pixels at the centre, for swaths drawn in metres
  map.metresPerPixel = () => {
    const c = map.getCenter();
    return 40075016.686 * Math.cos((c.lat * Math.PI) / 180) / (256 * 2 ** map.getZoom());
  };
  return {
    map, land,
    loadCoastline(geojson) {
      coast.clearLayers();
      coast.addData(geojson);
      if (!map.hasLayer(coast)) coast.addTo(map);
      try { localStorage.setItem('shoal.coastline', JSON.stringify(geojson)); } catch { /* too big to keep */ }
    },
    clearCoastline() { coast.clearLayers(); localStorage.removeItem('shoal.coastline'); },
    setCustomTiles(url) {
      if (url) localStorage.setItem('shoal.tileUrl', url); else localStorage.removeItem('shoal.tileUrl');
      if (bases['Custom tiles']) { map.removeLayer(bases['Custom tiles']); layers.removeLayer(bases['Custom tiles']); delete bases['Custom tiles']; }
      if (url) { bases['Custom tiles'] = L.tileLayer(url, { maxZoom: 20 }); layers.addBaseLayer(bases['Custom tiles'], 'Custom tiles'); }
    },
  };
}

// Degrees and decimal minutes, as charts and GPS read them: 50°18.234′N
export function fmtDDM(v, pos, neg, dec = 3) {
  const a = Math.abs(v);
  let d = Math.floor(a), m = Number(((a - d) * 60).toFixed(dec));
  if (m >= 60) { d += 1; m = 0; }
  return `${d}°${m.toFixed(dec).padStart(3 + dec, '0')}′${v >= 0 ? pos : neg}`;
}
// A latitude or longitude as typed: decimal degrees (-4.169483), degrees and decimal
// minutes (50°18.234′N, 50 18.234 N) or degrees, minutes and seconds (4°10′30″W,
// 4 10 30 W); null when it is none of them or out of range.
export function parseCoord(text, kind) {
  const s = String(text).trim().toUpperCase().replace(/,/g, '.');
  const hemi = (s.match(/[NSEW]/) || [])[0];
  const nums = s.match(/-?\d+(\.\d+)?/g) || [];
  if (!nums.length || nums.length > 3 || /[^-\d.\sNSEW°′″'"]/.test(s)) return null;
  const [d, m = 0, sec = 0] = nums.map(Number);
  if (m < 0 || m >= 60 || sec < 0 || sec >= 60 || (nums.length > 1 && !Number.isInteger(d))) return null;
  let neg = nums[0].startsWith('-');
  if (hemi) {
    if ((kind === 'lat') !== 'NS'.includes(hemi) || neg) return null;
    neg = hemi === 'S' || hemi === 'W';
  }
  const v = (Math.abs(d) + m / 60 + sec / 3600) * (neg ? -1 : 1);
  return Math.abs(v) <= (kind === 'lat' ? 90 : 180) ? v : null;
}
// The cursor's position under the map, in degrees and minutes or decimal degrees (a
// click on it switches, kept in the browser).
function cursorReadout() {
  const C = L.Control.extend({
    options: { position: 'bottomleft' },
    onAdd(map) {
      const el = L.DomUtil.create('div', 'cursor-readout leaflet-bar');
      el.id = 'cursor-pos';
      el.title = 'The cursor\'s position (click: degrees and minutes / decimal degrees)';
      let dd = localStorage.getItem('shoal.coordFormat') === 'dd', last = null;
      const show = () => {
        if (!last) { el.textContent = '–'; return; }
        el.textContent = dd ? `${last.lat.toFixed(6)}, ${last.lng.toFixed(6)}` : `${fmtDDM(last.lat, 'N', 'S')} ${fmtDDM(last.lng, 'E', 'W')}`;
      };
      map.on('mousemove', (e) => { last = e.latlng; show(); });
      L.DomEvent.on(el, 'click', (e) => { L.DomEvent.stop(e); dd = !dd; localStorage.setItem('shoal.coordFormat', dd ? 'dd' : 'ddm'); show(); });
      L.DomEvent.disableClickPropagation(el);
      show();
      return el;
    },
  });
  return new C();
}
// Distance and bearing: clicks on the map lay a line, each leg and the total labelled
// (metres or km, and the bearing, true); the button or Esc ends it.
function measureTool() {
  const C = L.Control.extend({
    options: { position: 'topleft' },
    onAdd(map) {
      const bar = L.DomUtil.create('div', 'leaflet-bar measure-control');
      const a = L.DomUtil.create('a', '', bar);
      a.href = '#'; a.id = 'measure'; a.title = 'Measure distance and bearing (click points; Esc or this button ends)'; a.setAttribute('role', 'button');
      a.innerHTML = '<svg width="18" height="18" viewBox="0 0 18 18" style="vertical-align:middle"><path d="M2 12 L12 2 L16 6 L6 16 Z" fill="none" stroke="#333" stroke-width="1.4"/><path d="M5 9 l2 2 M7 7 l1.5 1.5 M9 5 l2 2 M11 3 l1.5 1.5" stroke="#333" stroke-width="1.2"/></svg>';
      const layer = L.layerGroup();
      let pts = [], on = false;
      const redraw = () => {
        layer.clearLayers();
        if (!pts.length) return;
        L.polyline(pts, { color: '#000', weight: 2, dashArray: '6 4', interactive: false, pmIgnore: true, snapIgnore: true }).addTo(layer);
        let total = 0;
        pts.forEach((p, k) => {
          L.circleMarker(p, { radius: 3, color: '#000', weight: 1.5, fillColor: '#fff', fillOpacity: 1, interactive: false, pmIgnore: true, snapIgnore: true }).addTo(layer);
          if (!k) return;
          const d = distanceM(pts[k - 1].lng, pts[k - 1].lat, p.lng, p.lat);
          total += d;
          const b = bearingDeg([pts[k - 1].lng, pts[k - 1].lat], [p.lng, p.lat]);
          L.marker(p, { interactive: false, keyboard: false, pmIgnore: true, icon: L.divIcon({ className: 'measure-label', html: `${fmtLen(d)} · ${b.toFixed(0).padStart(3, '0')}°${k > 1 ? `<br>total ${fmtLen(total)}` : ''}`, iconSize: null, iconAnchor: [-6, 8] }) }).addTo(layer);
        });
        map.measured = { total, legs: pts.length - 1 };
      };
      const click = (e) => { pts.push(e.latlng); redraw(); };
      const key = (e) => { if (e.key === 'Escape') stop(); };
      function start() { on = true; pts = []; map.measured = { total: 0, legs: 0 }; layer.addTo(map); map.on('click', click); document.addEventListener('keydown', key); a.classList.add('active'); map.getContainer().classList.add('picking'); }
      function stop() { on = false; map.off('click', click); document.removeEventListener('keydown', key); a.classList.remove('active'); map.getContainer().classList.remove('picking'); layer.clearLayers(); layer.remove(); }
      L.DomEvent.on(a, 'click', (e) => { L.DomEvent.stop(e); if (on) stop(); else start(); });
      L.DomEvent.disableClickPropagation(bar);
      return bar;
    },
  });
  return new C();
}

// A vehicle: an arrow pointing along its heading, ringed by its threat level.
export function vehicleIcon(i, headingDeg, threat, label, selected) {
  const c = vehicleColour(i);
  const ring = { none: 'transparent', low: '#e6c200', medium: '#ff8c00', high: '#e03000', critical: '#b00000' }[threat] || 'transparent';
  const html = `<svg width="34" height="34" viewBox="-17 -17 34 34" style="transform:rotate(${headingDeg}deg)">
    <circle r="14" fill="none" stroke="${ring}" stroke-width="3"/>
    ${selected ? '<circle r="16" fill="none" stroke="#000" stroke-width="1.5" stroke-dasharray="3 2"/>' : ''}
    <path d="M0,-12 L7,9 L0,5 L-7,9 Z" fill="${c}" stroke="#fff" stroke-width="1.5"/></svg>
    <span class="veh-label">${label}</span>`;
  return L.divIcon({ className: 'veh-icon', html, iconSize: [34, 34], iconAnchor: [17, 17] });
}

// A small arrowhead, for the sweep direction of a lane.
export function arrowIcon(colour, bearingDeg) {
  const html = `<svg width="14" height="14" viewBox="-7 -7 14 14" style="transform:rotate(${bearingDeg}deg)">
    <path d="M0,-6 L5,5 L0,2 L-5,5 Z" fill="${colour}"/></svg>`;
  return L.divIcon({ className: 'arrow-icon', html, iconSize: [14, 14], iconAnchor: [7, 7] });
}

export function bearingDeg(a, b) {
  // a, b: [lon, lat]; the initial great-circle bearing, which is exact enough on a lane
  const r = Math.PI / 180;
  const y = Math.sin((b[0] - a[0]) * r) * Math.cos(b[1] * r);
  const x = Math.cos(a[1] * r) * Math.sin(b[1] * r) - Math.sin(a[1] * r) * Math.cos(b[1] * r) * Math.cos((b[0] - a[0]) * r);
  return ((Math.atan2(y, x) / r) + 360) % 360;
}

// The area in m² of a GeoJSON polygon's rings ([lon, lat]; holes taken off), on the
// sphere of the mean Earth radius.
export function polygonAreaM2(rings) {
  const R = 6371008.8, r = Math.PI / 180;
  const ring = (c) => {
    let s = 0;
    for (let k = 0; k < c.length - 1; k++) s += (c[k + 1][0] - c[k][0]) * r * (2 + Math.sin(c[k][1] * r) + Math.sin(c[k + 1][1] * r));
    return Math.abs((s * R * R) / 2);
  };
  return (rings || []).reduce((a, c, k) => a + (k ? -1 : 1) * ring(c), 0);
}
// areas in the operator's units (units.js), re-exported for the screens that draw them
export { fmtArea };
// A name and an area on the map, at the shape's middle.
export const areaLabelIcon = (html) => L.divIcon({ className: 'area-label', html, iconSize: null, iconAnchor: [0, 0] });
export function areaLabel(layer, html) {
  return L.marker(layer.getBounds().getCenter(), { interactive: false, keyboard: false, pmIgnore: true, snapIgnore: true, icon: areaLabelIcon(html) });
}

// Distance in metres between two lon/lat points (haversine; the mean Earth radius).
export function distanceM(lon1, lat1, lon2, lat2) {
  const r = Math.PI / 180;
  const dlat = (lat2 - lat1) * r, dlon = (lon2 - lon1) * r;
  const a = Math.sin(dlat / 2) ** 2 + Math.cos(lat1 * r) * Math.cos(lat2 * r) * Math.sin(dlon / 2) ** 2;
  return 2 * 6371008.8 * Math.asin(Math.min(1, Math.sqrt(a)));
}
