// missions.js — the Missions screen (list, create, duplicate, delete, import) and the
// mission editor: search areas and exclusion zones drawn and edited on the map (vertex
// drag, holes by cutting, whole-shape drag), GeoJSON and KML in and out, and the forms
// of the mission document (seed 000 MM-1's mission set: areas with their hydrology, the
// transit hydrology, the search objects, the survey requirements and the fleet). The
// document is the API's own JSON; every input carries the API's field path, so the
// server's validation (422) is shown next to the field it names.
/* global L, toGeoJSON */
import { api, get, post, ApiError } from './api.js';
import { h, fill, $, field, showFieldErrors, notice, download, readFile, getPath, setPath } from './ui.js';
import { polygonAreaM2, fmtArea, areaLabel, areaLabelIcon, fmtDDM, parseCoord } from './map.js';
import { circleRing, offsetRings } from './shapes.js';

const escapeHtml = (t) => String(t ?? '').replace(/[<>&"]/g, (c) => ({ '<': '&lt;', '>': '&gt;', '&': '&amp;', '"': '&quot;' }[c]));
// an area's label on the map: its name and its surface
const labelHtml = (f, i) => `${escapeHtml(f.properties?.name || `area ${i + 1}`)} · ${fmtArea(polygonAreaM2(f.geometry?.coordinates))}`;

const AREA_STYLE = { color: '#1565c0', weight: 2, fillOpacity: 0.12 };
const AREA_SELECTED = { color: '#0d47a1', weight: 4, fillOpacity: 0.22 };
const EXCL_STYLE = { color: '#c62828', weight: 2, dashArray: '6 4', fillOpacity: 0.15, fillColor: '#e57373' };
const BOTTOMS = ['sand', 'mud', 'gravel', 'rock', 'mixed', 'clay', 'unknown'];

// ---- the list ----------------------------------------------------------------------------

export async function enterList(ctx) {
  const { panel } = ctx;
  fill(panel, h('h2', {}, 'Missions'),
    h('div', { class: 'toolbar' },
      h('a', { class: 'button primary write', href: '#/missions/new', id: 'new-mission' }, 'New mission'),
      h('button', { class: 'write', onclick: () => importDocument(ctx) }, 'Import mission JSON…')),
    h('div', { id: 'mission-list' }, 'Loading…'),
    h('div', { id: 'first-steps' }));
  ctx.setMapMode('plain');
  const layer = L.featureGroup().addTo(ctx.map);
  const data = await renderList(ctx);
  if (data) await drawMissions(ctx, layer, data.missions);
  return () => layer.remove();
}

// The missions' areas on the map (the newest twenty), each shape opening its mission,
// the map fitted to them; and a word on what to do next.
async function drawMissions(ctx, layer, missions) {
  const hint = $('#first-steps', ctx.panel);
  const shown = missions.slice(0, 20);
  const docs = await Promise.all(shown.map((m) => get(`/api/missions/${m.id}`).then((r) => r.document).catch(() => null)));
  docs.forEach((d, k) => {
    if (!d) return;
    const m = shown[k], open = () => { location.hash = `#/missions/${m.id}`; };
    const g = L.featureGroup().addTo(layer), areas = [];
    L.geoJSON(d.areas, { style: AREA_STYLE, pmIgnore: true }).eachLayer((l) => {
      l.bindTooltip(`${m.name}: ${l.feature.properties?.name || 'area'} — click to open`, { sticky: true });
      l.on('click', open);
      g.addLayer(l);
      areas.push(l);
    });
    if (d.exclusions) L.geoJSON(d.exclusions, { style: EXCL_STYLE, interactive: false, pmIgnore: true }).addTo(g);
    if (d.launch) L.marker([d.launch.lat, d.launch.lon], { interactive: false, keyboard: false, pmIgnore: true, icon: L.divIcon({ className: 'launch-icon', html: '⚓', iconSize: [24, 24], iconAnchor: [12, 12] }) }).addTo(g);
    const row = ctx.panel.querySelector(`#mission-list tr[data-id="${m.id}"]`);
    if (row) {
      row.addEventListener('mouseenter', () => areas.forEach((l) => l.setStyle(AREA_SELECTED)));
      row.addEventListener('mouseleave', () => areas.forEach((l) => l.setStyle(AREA_STYLE)));
    }
  });
  if (layer.getBounds().isValid()) ctx.map.fitBounds(layer.getBounds().pad(0.1), { animate: false });
  const first = missions[0];
  fill(hint, h('div', { class: 'card hint' }, h('h4', {}, 'What next'),
    first ? h('ol', {},
      h('li', {}, 'Open ', h('a', { href: `#/missions/${first.id}` }, first.name), ' (or click its areas on the map) to see and edit its search areas, exclusion zones and survey settings.'),
      h('li', {}, h('strong', {}, 'Plan ▶'), ' in the editor lays out the lanes for the fleet and checks time and energy.'),
      h('li', {}, 'On the plan, ', h('strong', {}, 'Start run'), ' flies it in the simulator; ', h('a', { href: '#/runs' }, 'Runs'), ' has the live and stored ones.'),
      h('li', { class: 'write' }, h('a', { href: '#/missions/new' }, 'New mission'), ' draws one from scratch on the map.'))
      : h('p', {}, h('a', { href: '#/missions/new', class: 'write' }, 'New mission'), ' draws the search areas on the map; or import a mission document (JSON).')));
}

async function renderList(ctx) {
  const box = $('#mission-list', ctx.panel);
  let data;
  try { data = await get('/api/missions?limit=200'); } catch (e) { box.textContent = e.message; return null; }
  if (!data.missions.length) { fill(box, h('p', {}, 'No missions yet: start a new one, or import a mission document.')); return data; }
  fill(box, h('table', { class: 'list' },
    h('thead', {}, h('tr', {}, h('th', {}, 'Mission'), h('th', {}, 'Rev.'), h('th', {}, 'Updated'), h('th', {}))),
    h('tbody', {}, data.missions.map((m) => h('tr', { dataset: { id: m.id } },
      h('td', {}, h('a', { href: `#/missions/${m.id}` }, m.name)),
      h('td', {}, m.revision),
      h('td', { class: 'muted' }, m.updated_at.replace('T', ' ').slice(0, 16)),
      h('td', { class: 'actions' },
        h('button', { class: 'write', title: 'Copy as a new mission', onclick: () => duplicate(ctx, m.id) }, 'Duplicate'),
        h('button', { class: 'danger write', title: 'Delete with its plans and runs', onclick: () => remove(ctx, m) }, 'Delete')))))),
  h('p', { class: 'muted' }, `${data.total} mission${data.total === 1 ? '' : 's'}`));
  return data;
}

async function duplicate(ctx, id) {
  try {
    const m = await get(`/api/missions/${id}`);
    m.document.name = `${m.document.name} (copy)`.slice(0, 120);
    const r = await post('/api/missions', m.document);
    notice(`Copied as mission ${r.id}`);
    await renderList(ctx);
  } catch (e) { notice(e.message, 'error'); }
}

async function remove(ctx, m) {
  if (!window.confirm(`Delete "${m.name}" with all its plans and runs?`)) return;
  try { await api('DELETE', `/api/missions/${m.id}`); notice('Deleted'); await renderList(ctx); } catch (e) { notice(e.message, 'error'); }
}

async function importDocument() {
  const f = await readFile('.json,application/json');
  if (!f) return;
  if (f.error) return notice(f.error, 'error');
  let doc;
  try { doc = JSON.parse(f.text); } catch (e) { return notice(`${f.name}: not JSON (${e.message})`, 'error'); }
  try {
    const r = await post('/api/missions', doc);
    location.hash = `#/missions/${r.id}`;
  } catch (e) {
    // open it in the editor anyway, with the problems shown, so nothing is lost
    sessionStorage.setItem('shoal.importDoc', JSON.stringify(doc));
    sessionStorage.setItem('shoal.importErrors', JSON.stringify(e.errors || []));
    location.hash = '#/missions/new';
  }
}

// ---- the editor --------------------------------------------------------------------------

function template(map) {
  const c = map.getCenter();
  const pt = { lat: +c.lat.toFixed(6), lon: +c.lng.toFixed(6) };
  return {
    name: 'New mission', origin: { ...pt }, launch: { ...pt },
    areas: { type: 'FeatureCollection', features: [] },
    exclusions: { type: 'FeatureCollection', features: [] },
    transit_hydrology: { depth_m: 30, current: { speed_mps: 0.2, toward_deg: 90 }, sound_speed_mps: 1500, sea_state: 2, bottom: 'mixed' },
    objects: [{ class: 'target', size_m: [2, 1, 0.5], expected_count: 1 }],
    requirements: { sensor: 'sidescan', range_m: 50, altitude_m: 5, pod: 0.9, overlap: 0.1, document_contacts: false, energy_reserve: 0.2 },
    fleet: { vehicle: 'remus100', count: 3, formation: 'line-abreast', cruise_speed_mps: 1.5, endurance_wh: 1000 },
  };
}

const round7 = (v) => Math.round(v * 1e7) / 1e7;
function cleanRings(geom) {
  return geom.coordinates.map((ring) => ring.map(([x, y]) => [round7(x), round7(y)]));
}

export async function enterEditor(ctx, params) {
  const { map, panel } = ctx;
  ctx.setMapMode('edit');
  const st = {
    id: params.id === 'new' ? null : Number(params.id), revision: 0, doc: null, dirty: false,
    tab: 'areas', sel: null, errors: [], drawKind: 'area', viewingRevision: null, vehicles: [],
  };
  const layers = L.featureGroup().addTo(map);
  const labels = L.layerGroup().addTo(map); // names and km² (not Geoman's layers: not edited)
  let launchMarker = null, pickLaunch = false;
  try { st.vehicles = (await get('/api/vehicles')).vehicles.map((v) => v.name); } catch { st.vehicles = ['remus100']; }

  if (st.id === null) {
    const imported = sessionStorage.getItem('shoal.importDoc');
    if (imported) {
      st.doc = JSON.parse(imported);
      st.errors = JSON.parse(sessionStorage.getItem('shoal.importErrors') || '[]');
      sessionStorage.removeItem('shoal.importDoc'); sessionStorage.removeItem('shoal.importErrors');
      st.dirty = true;
    } else st.doc = template(map);
  } else {
    const rev = params.query.get('revision');
    try {
      const m = await get(`/api/missions/${st.id}${rev ? `?revision=${Number(rev)}` : ''}`);
      st.doc = m.document; st.revision = m.revision; st.viewingRevision = rev ? Number(rev) : null;
      st.current = m.current_revision || m.revision;
    } catch (e) { fill(panel, h('h2', {}, 'Mission'), h('p', { class: 'error' }, e.message)); return () => layers.remove(); }
  }
  const doc = () => st.doc;
  ctx.editor = { st, doc }; // for the browser console (and the browser tests)
  // undo and redo: the document as it was after each change (drawn, dragged, cut, typed)
  const hist = { past: [], future: [], now: JSON.stringify(st.doc), saved: st.dirty ? null : JSON.stringify(st.doc) };
  const markDirty = () => {
    const j = JSON.stringify(st.doc);
    if (j !== hist.now) { hist.past.push(hist.now); if (hist.past.length > 100) hist.past.shift(); hist.future = []; hist.now = j; }
    st.dirty = hist.now !== hist.saved;
    renderHeader();
  };
  function travel(from, to) {
    if (!from.length) return notice(from === hist.past ? 'Nothing to undo' : 'Nothing to redo');
    to.push(hist.now);
    hist.now = from.pop();
    st.doc = JSON.parse(hist.now);
    st.dirty = hist.now !== hist.saved;
    if (st.sel && !doc()[st.sel.kind === 'area' ? 'areas' : 'exclusions']?.features[st.sel.index]) st.sel = null;
    if (map.pm.globalEditModeEnabled()) map.pm.disableGlobalEditMode();
    drawShapes(false); renderPanel();
  }
  const undo = () => travel(hist.past, hist.future);
  const redo = () => travel(hist.future, hist.past);
  const onUndoKey = (e) => {
    if (!(e.ctrlKey || e.metaKey) || e.target.closest('input, select, textarea')) return; // a field keeps its own undo
    const k = e.key.toLowerCase();
    if (k === 'z' && !e.shiftKey) { e.preventDefault(); undo(); } else if (k === 'y' || (k === 'z' && e.shiftKey)) { e.preventDefault(); redo(); }
  };
  document.addEventListener('keydown', onUndoKey);
  const savedNow = () => { hist.saved = JSON.stringify(st.doc); hist.now = hist.saved; };

  // -- map side --
  function featureLayer(kind, i, feat) {
    const lyr = L.geoJSON(feat, { style: kind === 'area' ? AREA_STYLE : EXCL_STYLE }).getLayers()[0];
    if (!lyr) return null;
    lyr._shoal = { kind, index: i };
    lyr.bindTooltip(shapeName(kind, i, feat), { sticky: true });
    lyr.on('click', () => { select(kind, i); });
    return lyr;
  }
  function drawShapes(fit) {
    layers.clearLayers();
    labels.clearLayers();
    (doc().areas?.features || []).forEach((f, i) => {
      const l = featureLayer('area', i, f);
      if (!l) return;
      layers.addLayer(l);
      l._label = areaLabel(l, labelHtml(f, i)).addTo(labels);
    });
    (doc().exclusions?.features || []).forEach((f, i) => { const l = featureLayer('exclusion', i, f); if (l) layers.addLayer(l); });
    highlight();
    if (launchMarker) launchMarker.remove();
    const la = doc().launch;
    if (la && isFinite(la.lat) && isFinite(la.lon)) {
      launchMarker = L.marker([la.lat, la.lon], {
        draggable: true, title: 'Launch / recovery point (drag to move)',
        icon: L.divIcon({ className: 'launch-icon', html: '⚓', iconSize: [24, 24], iconAnchor: [12, 12] }),
      }).addTo(layers);
      launchMarker.on('dragend', () => {
        const p = launchMarker.getLatLng();
        doc().launch = { lat: round7(p.lat), lon: round7(p.lng) };
        markDirty(); renderPanel();
      });
    }
    if (fit && layers.getLayers().length > 1) map.fitBounds(layers.getBounds().pad(0.15));
  }
  function highlight() {
    layers.eachLayer((l) => {
      if (!l._shoal) return;
      const on = st.sel && st.sel.kind === l._shoal.kind && st.sel.index === l._shoal.index;
      l.setStyle(l._shoal.kind === 'area' ? (on ? AREA_SELECTED : AREA_STYLE) : { ...EXCL_STYLE, weight: on ? 4 : 2 });
    });
  }
  // geometry back from the layers (after a vertex drag, a cut, a shape drag)
  function syncFromLayers() {
    const keep = { area: new Map(), exclusion: new Map() };
    layers.eachLayer((l) => {
      if (!l._shoal) return;
      let g = l.toGeoJSON().geometry;
      if (g.type === 'MultiPolygon') {
        // a cut that split the shape: keep the largest piece, and say so
        const ringArea = (r) => Math.abs(r.reduce((s, p, k) => s + (k ? (r[k - 1][0] * p[1] - p[0] * r[k - 1][1]) : 0), 0));
        const best = g.coordinates.reduce((a, b) => (ringArea(b[0]) > ringArea(a[0]) ? b : a));
        notice('That cut split the shape in two: the larger piece is kept', 'warn');
        g = { type: 'Polygon', coordinates: best };
      }
      keep[l._shoal.kind].set(l._shoal.index, { type: 'Polygon', coordinates: cleanRings(g) });
    });
    for (const [kind, key] of [['area', 'areas'], ['exclusion', 'exclusions']]) {
      const fc = doc()[key];
      if (!fc) continue;
      fc.features = fc.features.flatMap((f, i) => (keep[kind].has(i) ? [{ ...f, geometry: keep[kind].get(i) }] : []));
    }
    st.sel = null;
    markDirty();
    drawShapes(false);
    renderPanel();
  }
  const onCreate = (e) => {
    let g = e.layer.toGeoJSON().geometry;
    // Geoman's circle is a centre and a radius: the mission takes a polygon of the
    // stated number of vertices (shapes.js)
    if (e.shape === 'Circle') {
      const c = e.layer.getLatLng(), n = circleVertices();
      try { g = { type: 'Polygon', coordinates: [circleRing(c.lat, c.lng, e.layer.getRadius(), n)] }; } catch (err) { e.layer.remove(); notice(err.message, 'error'); return; }
    }
    e.layer.remove();
    if (g.type !== 'Polygon') return;
    const d = doc();
    if (st.drawKind === 'area') {
      d.areas = d.areas || { type: 'FeatureCollection', features: [] };
      const n = d.areas.features.length + 1;
      let name = `area-${n}`;
      while (d.areas.features.some((f) => f.properties?.name === name)) name += 'b';
      d.areas.features.push({ type: 'Feature', properties: { name, priority: 1, hydrology: JSON.parse(JSON.stringify(d.transit_hydrology || { depth_m: 30 })) }, geometry: { type: 'Polygon', coordinates: cleanRings(g) } });
      st.sel = { kind: 'area', index: d.areas.features.length - 1 };
    } else {
      d.exclusions = d.exclusions || { type: 'FeatureCollection', features: [] };
      d.exclusions.features.push({ type: 'Feature', properties: { name: `exclusion-${d.exclusions.features.length + 1}` }, geometry: { type: 'Polygon', coordinates: cleanRings(g) } });
      st.sel = { kind: 'exclusion', index: d.exclusions.features.length - 1 };
    }
    st.tab = 'areas';
    markDirty(); drawShapes(false); renderPanel();
  };
  // a cut replaces the shape by a new layer (Geoman removes the old one on its own):
  // the new geometry goes to the feature the old layer stood for
  const onCut = (e) => {
    const from = e.originalLayer && e.originalLayer._shoal;
    if (!from) return;
    e.layer._shoal = from;
    if (!layers.hasLayer(e.layer)) layers.addLayer(e.layer);
    if (layers.hasLayer(e.originalLayer)) layers.removeLayer(e.originalLayer);
    syncFromLayers();
  };
  const onEdit = () => syncFromLayers();
  // Geoman refuses a corner that would make the outline cross itself (its hint line turns
  // red) without a word: say why the click did nothing
  const onMapClick = (e) => {
    const poly = map.pm.Draw.Polygon;
    if (poly && poly.enabled() && poly._doesSelfIntersect) {
      notice('That corner would make the outline cross itself, so it was not added: put it where the red line turns back to its normal colour', 'warn');
      return;
    }
    if (!pickLaunch) return;
    pickLaunch = false;
    map.getContainer().classList.remove('picking');
    doc().launch = { lat: round7(e.latlng.lat), lon: round7(e.latlng.lng) };
    markDirty(); drawShapes(false); renderPanel();
  };
  // the operator's units changed (units.js): the areas' labels again
  const onUnits = () => drawShapes(false);
  window.addEventListener('shoal-units', onUnits);
  map.on('pm:create', onCreate);
  map.on('pm:cut', onCut);
  map.on('click', onMapClick);
  layers.on('pm:edit pm:dragend', onEdit);
  // snapping to the mission's own shapes only (the graticule and the coastline are not
  // Geoman's: map.js), and only while the operator wants it
  const snapOn = () => localStorage.getItem('shoal.snap') !== 'off';
  const circleVertices = () => { const n = Number(localStorage.getItem('shoal.circleVertices')); return n >= 3 && n <= 720 ? n : 32; };
  map.pm.setGlobalOptions({ layerGroup: layers, snappable: snapOn(), snapDistance: 15, allowSelfIntersection: false });

  function select(kind, index) {
    st.sel = { kind, index };
    st.tab = 'areas';
    highlight();
    renderPanel();
  }

  // -- panel side --
  function renderHeader() {
    const hd = $('#editor-head', panel);
    if (!hd) return;
    const title = st.id === null ? 'New mission' : `Mission ${st.id}`;
    fill(hd, h('h2', {}, title, st.viewingRevision ? ` — revision ${st.viewingRevision}` : (st.revision ? ` · rev. ${st.revision}` : ''),
      st.dirty ? h('span', { class: 'badge warn', id: 'unsaved' }, 'unsaved') : null));
    const u = $('#undo', panel), r = $('#redo', panel);
    if (u) u.disabled = !hist.past.length;
    if (r) r.disabled = !hist.future.length;
  }
  function tabButton(id, label) {
    const bad = st.errors.some((e) => tabOf(e.field) === id);
    return h('button', { class: `tab${st.tab === id ? ' active' : ''}${bad ? ' has-error' : ''}`, dataset: { tab: id }, onclick: () => { st.tab = id; renderPanel(); } }, label);
  }
  function tabOf(f) {
    if (!f) return 'general';
    if (f.startsWith('areas') || f.startsWith('exclusions')) return 'areas';
    if (f.startsWith('transit_hydrology')) return 'transit';
    if (f.startsWith('objects')) return 'objects';
    if (f.startsWith('requirements')) return 'survey';
    if (f.startsWith('fleet')) return 'fleet';
    return 'general';
  }
  function renderPanel() {
    const body = {
      general: generalTab, areas: areasTab, transit: () => hydrologyForm('transit_hydrology', 'Transit hydrology: the water between the areas and to the launch'),
      objects: objectsTab, survey: surveyTab, fleet: fleetTab, revisions: revisionsTab,
    }[st.tab]();
    const errs = h('div', { id: 'errors' });
    fill(panel,
      h('div', { id: 'editor-head' }),
      st.viewingRevision ? h('div', { class: 'banner' }, `You are looking at revision ${st.viewingRevision}. `,
        h('button', { class: 'write', onclick: restoreRevision }, 'Restore as a new revision'), ' ', h('a', { href: `#/missions/${st.id}` }, 'back to the current one')) : null,
      h('div', { class: 'toolbar' },
        h('button', { class: 'primary write', id: 'save', onclick: save, disabled: !!st.viewingRevision }, st.id === null ? 'Create' : 'Save'),
        h('button', { id: 'plan', class: 'write', onclick: plan, disabled: !!st.viewingRevision }, 'Plan ▶'),
        h('button', { id: 'undo', title: 'Undo (Ctrl+Z)', onclick: undo, disabled: !hist.past.length }, '↶'),
        h('button', { id: 'redo', title: 'Redo (Ctrl+Y, Ctrl+Shift+Z)', onclick: redo, disabled: !hist.future.length }, '↷'),
        h('span', { class: 'sep' }),
        h('button', { onclick: importShapes, title: 'Areas and exclusions from a GeoJSON or KML file' }, 'Import…'),
        h('button', { onclick: () => exportShapes('geojson') }, 'GeoJSON'),
        h('button', { onclick: () => exportShapes('kml') }, 'KML'),
        h('button', { onclick: () => download(`${slug(doc().name)}.mission.json`, JSON.stringify(doc(), null, 2), 'application/json') }, 'Document')),
      errs,
      h('nav', { class: 'tabs' }, tabButton('general', 'General'), tabButton('areas', 'Areas'), tabButton('transit', 'Transit'),
        tabButton('objects', 'Objects'), tabButton('survey', 'Survey'), tabButton('fleet', 'Fleet'), st.id !== null ? tabButton('revisions', 'Revisions') : null),
      h('div', { class: 'tab-body' }, body));
    renderHeader();
    const rest = showFieldErrors(panel, st.errors);
    if (st.errors.length) {
      const who = st.errors.local ? 'Before saving' : 'The server found';
      errs.append(h('div', { class: 'error-box' }, h('strong', {}, `${who} ${st.errors.length} problem${st.errors.length > 1 ? 's' : ''}`),
        h('ul', {}, st.errors.map((er) => h('li', {}, h('a', { href: '#', title: er.field || '', onclick: (ev) => { ev.preventDefault(); gotoField(er.field); } }, fieldLabel(doc(), er.field)), ': ', er.message)))));
    }
    return rest;
  }
  function gotoField(f) {
    const m = /^(areas|exclusions)\.features\[(\d+)\]/.exec(f || '');
    if (m) st.sel = { kind: m[1] === 'areas' ? 'area' : 'exclusion', index: Number(m[2]) };
    st.tab = tabOf(f);
    highlight();
    renderPanel();
    const input = panel.querySelector(`[data-field="${CSS.escape(f)}"]`);
    if (input) input.focus();
  }
  // a change to an area's name, priority or depth shows in the list and on the map at once
  const F = (spec, base) => field(doc(), base, spec, (path, v) => {
    if (spec.type === 'text' && typeof v === 'string' && v !== v.trim()) { setPath(doc(), path, v.trim()); }
    markDirty();
    if (/^(areas|exclusions)\.features\[\d+\]\.properties\./.test(path)) refreshShapeList();
  });
  function refreshShapeList() {
    for (const [id, make] of [['area-list', areaList], ['exclusion-list', exclusionList]]) {
      const el = $(`#${id}`, panel), fresh = make();
      if (el && fresh) el.replaceWith(fresh);
    }
    layers.eachLayer((l) => {
      if (!l._shoal) return;
      const f = doc()[l._shoal.kind === 'area' ? 'areas' : 'exclusions']?.features[l._shoal.index];
      if (f) l.setTooltipContent(shapeName(l._shoal.kind, l._shoal.index, f));
      if (f && l._label) l._label.setIcon(areaLabelIcon(labelHtml(f, l._shoal.index)));
    });
  }

  function generalTab() {
    return [
      F({ path: 'name', label: 'Name', type: 'text' }),
      h('h4', {}, 'Origin of the local frame'), h('p', { class: 'help' }, 'Put it near the work site: the planners work on the plane tangent here.'),
      h('div', { class: 'row' }, F({ path: 'origin.lat', label: 'Latitude', unit: '°', min: -90, max: 90 }), F({ path: 'origin.lon', label: 'Longitude', unit: '°', min: -180, max: 180 })),
      h('button', { onclick: () => { const b = layers.getBounds(); if (!b.isValid()) return; const c = b.getCenter(); doc().origin = { lat: round7(c.lat), lon: round7(c.lng) }; markDirty(); renderPanel(); } }, 'Origin at the centre of the shapes'),
      h('h4', {}, 'Launch and recovery'),
      h('div', { class: 'row' }, F({ path: 'launch.lat', label: 'Latitude', unit: '°', min: -90, max: 90 }), F({ path: 'launch.lon', label: 'Longitude', unit: '°', min: -180, max: 180 })),
      h('button', { onclick: () => { pickLaunch = true; map.getContainer().classList.add('picking'); notice('Click the map where the boat launches the vehicles'); } }, 'Pick on the map'),
    ];
  }
  function drawButtons() {
    const set = (k) => { st.drawKind = k; map.pm.enableDraw('Polygon'); notice(`Click the map to place the ${k === 'area' ? 'search area' : 'exclusion zone'}'s corners; click the first one to close it`); };
    const kindNow = () => ($('#draw-as', panel)?.value === 'exclusion' ? 'exclusion' : 'area');
    const shape = (tool) => {
      st.drawKind = kindNow();
      map.pm.enableDraw(tool);
      notice(tool === 'Circle' ? `Click the centre, then the edge: ${st.drawKind === 'area' ? 'a search area' : 'an exclusion zone'} of ${circleVertices()} vertices` : 'Click one corner, then the opposite one');
    };
    return [h('div', { class: 'toolbar' },
      h('button', { id: 'draw-area', onclick: () => set('area') }, '+ Search area'),
      h('button', { id: 'draw-exclusion', onclick: () => set('exclusion') }, '+ Exclusion zone')),
    h('div', { class: 'toolbar', id: 'shape-tools' },
      h('button', { id: 'draw-rectangle', title: 'Two opposite corners (edges along the meridians and parallels)', onclick: () => shape('Rectangle') }, '▭ Rectangle'),
      h('button', { id: 'draw-circle', title: 'A centre and a radius, as a polygon of the vertices given', onclick: () => shape('Circle') }, '◯ Circle'),
      h('label', { class: 'check', title: 'A circle\'s vertices (kept in this browser)' }, 'of ', h('input', { id: 'circle-vertices', type: 'number', min: 3, max: 720, step: 1, value: circleVertices(), class: 'narrow', onchange: (e) => { const n = Math.round(Number(e.target.value)); if (n >= 3 && n <= 720) localStorage.setItem('shoal.circleVertices', String(n)); else { e.target.value = circleVertices(); notice('A circle takes 3 to 720 vertices', 'error'); } } }), ' vertices'),
      h('label', { class: 'check' }, 'as ', h('select', { id: 'draw-as', onchange: (e) => { st.drawAs = e.target.value; } }, h('option', { value: 'area', selected: st.drawAs !== 'exclusion' }, 'search area'), h('option', { value: 'exclusion', selected: st.drawAs === 'exclusion' }, 'exclusion zone')))),
    h('div', { class: 'toolbar' },
      h('button', { title: 'Cut a hole (an island or shoal) out of a shape', onclick: () => { map.pm.enableGlobalCutMode(); notice('Draw the hole over the shape'); } }, 'Cut a hole'),
      h('button', { title: 'Drag vertices; click a midpoint to add one, right-click a vertex to remove it', onclick: () => { map.pm.toggleGlobalEditMode(); } }, 'Edit vertices'),
      h('label', { class: 'check', title: 'While drawing or dragging, a vertex within 15 px of another shape\'s vertex or edge jumps onto it' },
        h('input', { type: 'checkbox', id: 'snap', checked: snapOn(), onchange: (e) => { localStorage.setItem('shoal.snap', e.target.checked ? 'on' : 'off'); map.pm.setGlobalOptions({ snappable: e.target.checked }); } }), ' Snap to shapes'))];
  }
  // Grow or shrink the chosen shape by a distance (shapes.js): the shell out, its holes in
  function offsetForm(key, i) {
    const apply = () => {
      const d = Number($('#offset-m', panel).value);
      const f = doc()[key].features[i];
      try {
        const r = offsetRings(f.geometry.coordinates, d);
        f.geometry = { type: 'Polygon', coordinates: r.rings };
        if (r.dropped) notice(`${r.dropped} hole${r.dropped > 1 ? 's' : ''} closed up and went`, 'warn');
        markDirty(); drawShapes(false); renderPanel();
      } catch (err) { notice(err.message, 'error'); }
    };
    return h('div', { class: 'toolbar', id: 'offset-form' }, h('span', { class: 'muted' }, 'Offset'),
      h('input', { id: 'offset-m', type: 'number', step: 'any', value: 50, class: 'narrow', title: 'metres: more than 0 grows the shape, less than 0 shrinks it' }), ' m ',
      h('button', { id: 'offset-apply', onclick: apply }, 'Grow / shrink'));
  }
  function areaList() {
    const d = doc();
    const areaErr = (i) => st.errors.some((e) => (e.field || '').startsWith(`areas.features[${i}]`));
    const items = (d.areas?.features || []).map((f, i) => h('li', {
      class: `${st.sel?.kind === 'area' && st.sel.index === i ? 'selected' : ''}${areaErr(i) ? ' has-error' : ''}`,
      onclick: () => { select('area', i); const l = layers.getLayers().find((x) => x._shoal?.kind === 'area' && x._shoal.index === i); if (l) map.fitBounds(l.getBounds().pad(0.3)); },
    }, h('span', { class: 'swatch area' }), f.properties?.name || `area ${i + 1}`, h('span', { class: 'muted' }, ` · priority ${f.properties?.priority ?? 1} · ${f.properties?.hydrology?.depth_m ?? '?'} m`),
    f.geometry?.coordinates?.length > 1 ? h('span', { class: 'muted' }, ` · ${f.geometry.coordinates.length - 1} hole(s)`) : null));
    return items.length ? h('ul', { class: 'pick', id: 'area-list' }, items) : null;
  }
  function exclusionList() {
    const excl = (doc().exclusions?.features || []).map((f, i) => h('li', {
      class: st.sel?.kind === 'exclusion' && st.sel.index === i ? 'selected' : '', onclick: () => select('exclusion', i),
    }, h('span', { class: 'swatch excl' }), f.properties?.name || `exclusion ${i + 1}`));
    return excl.length ? h('ul', { class: 'pick', id: 'exclusion-list' }, excl) : null;
  }
  function areasTab() {
    const d = doc();
    const out = [drawButtons(), h('h4', {}, 'Search areas'), areaList() || h('p', { class: 'help' }, 'None yet: draw one on the map.'),
      h('h4', {}, 'Exclusion zones'), exclusionList() || h('p', { class: 'help' }, 'None.')];
    if (st.sel?.kind === 'area' && d.areas.features[st.sel.index]) {
      const i = st.sel.index, base = `areas.features[${i}].properties`;
      out.push(h('div', { class: 'card', id: 'area-form' }, h('h4', {}, 'Selected area'),
        F({ path: 'name', label: 'Name', type: 'text' }, base),
        F({ path: 'priority', label: 'Priority', type: 'int', min: 1, max: 100, help: '1 is searched first; the lowest priority goes first when time or energy run short' }, base),
        vertexTable('areas', i),
        offsetForm('areas', i),
        hydrologyForm(`${base}.hydrology`, 'Hydrology of this area'),
        h('button', { class: 'danger', onclick: () => { d.areas.features.splice(i, 1); st.sel = null; markDirty(); drawShapes(false); renderPanel(); } }, 'Delete this area')));
    } else if (st.sel?.kind === 'exclusion' && d.exclusions.features[st.sel.index]) {
      const i = st.sel.index, base = `exclusions.features[${i}].properties`;
      if (!d.exclusions.features[i].properties) d.exclusions.features[i].properties = {};
      out.push(h('div', { class: 'card' }, h('h4', {}, 'Selected exclusion zone'),
        F({ path: 'name', label: 'Name', type: 'text', optional: true }, base), F({ path: 'reason', label: 'Reason', type: 'text', optional: true }, base),
        offsetForm('exclusions', i),
        h('button', { class: 'danger', onclick: () => { d.exclusions.features.splice(i, 1); st.sel = null; markDirty(); drawShapes(false); renderPanel(); } }, 'Delete this zone')));
    }
    return out;
  }
  // The outline's corners typed as numbers: decimal degrees, or degrees and minutes (the
  // cursor readout's choice), either taken as typed, or degrees, minutes and seconds
  function vertexTable(key, i) {
    const ring = doc()[key].features[i].geometry.coordinates[0];
    const dd = localStorage.getItem('shoal.coordFormat') === 'dd';
    const cell = (k, j, kind) => {
      const v = ring[k][j];
      const input = h('input', {
        type: 'text', value: dd ? v.toFixed(7) : fmtDDM(v, ...(j === 1 ? ['N', 'S'] : ['E', 'W']), 4), spellcheck: 'false',
        dataset: { field: `${key}.features[${i}].geometry.coordinates[0][${k}][${j}]` },
        onchange: (e) => {
          const x = parseCoord(e.target.value, kind);
          const err = e.target.parentElement.querySelector('.field-error');
          if (x === null) { e.target.classList.add('invalid'); err.textContent = `not a ${kind === 'lat' ? 'latitude' : 'longitude'}: try 50.30123, 50°18.074′N or 50 18 04.4 N`; return; }
          ring[k][j] = round7(x);
          if (k === 0) ring[ring.length - 1][j] = ring[0][j]; // the ring stays closed
          st.vertexOpen = true;
          markDirty(); drawShapes(false); renderPanel();
        },
      });
      return h('td', { class: 'field' }, input, h('span', { class: 'field-error' }));
    };
    return h('details', { id: 'vertex-table', open: !!st.vertexOpen, ontoggle: (e) => { st.vertexOpen = e.target.open; } },
      h('summary', {}, `Corners (${ring.length - 1})`),
      h('table', { class: 'vertices' }, h('tr', {}, h('th', {}, '#'), h('th', {}, 'latitude'), h('th', {}, 'longitude')),
        ring.slice(0, -1).map((_, k) => h('tr', {}, h('td', { class: 'muted' }, k + 1), cell(k, 1, 'lat'), cell(k, 0, 'lon')))));
  }
  function profileTable(base, key, cols, dflt) {
    const rows = getPath(doc(), `${base}.${key}`) || [];
    return h('div', { class: 'profile' },
      h('table', {}, h('tr', {}, cols.map((c) => h('th', {}, `${c.label} (${c.unit})`)), h('th', {})),
        rows.map((r, i) => h('tr', {}, cols.map((c) => h('td', {}, field(doc(), `${base}.${key}[${i}]`, { path: c.path, label: '', min: c.min, max: c.max }, markDirty))),
          h('td', {}, h('button', { title: 'Remove this row', onclick: () => { rows.splice(i, 1); if (!rows.length) delete getPath(doc(), base)[key]; markDirty(); renderPanel(); } }, '×'))))),
      h('button', { onclick: () => { const hy = getPath(doc(), base); hy[key] = hy[key] || []; const last = hy[key][hy[key].length - 1]; hy[key].push(last ? { ...last, depth_m: (last.depth_m || 0) + 10 } : { ...dflt }); markDirty(); renderPanel(); } }, `+ ${key === 'current_profile' ? 'current' : 'sound speed'} at a depth`));
  }
  function hydrologyForm(base, title) {
    if (!getPath(doc(), base)) setPath(doc(), base, { depth_m: 30 });
    const hy = getPath(doc(), base);
    const useProfile = Array.isArray(hy.current_profile);
    return h('div', { class: 'hydrology' }, h('h4', {}, title),
      F({ path: 'depth_m', label: 'Water depth', unit: 'm', min: 0, max: 11000 }, base),
      h('label', { class: 'field' }, h('span', { class: 'label' }, 'Current'),
        h('select', { onchange: (e) => { if (e.target.value === 'profile') { hy.current_profile = [{ depth_m: 0, speed_mps: hy.current?.speed_mps ?? 0, toward_deg: hy.current?.toward_deg ?? 0 }]; delete hy.current; } else { hy.current = { speed_mps: hy.current_profile?.[0]?.speed_mps ?? 0, toward_deg: hy.current_profile?.[0]?.toward_deg ?? 0 }; delete hy.current_profile; } markDirty(); renderPanel(); } },
          h('option', { value: 'uniform', selected: !useProfile }, 'the same at every depth'), h('option', { value: 'profile', selected: useProfile }, 'a profile over depth'))),
      useProfile ? profileTable(base, 'current_profile', [{ path: 'depth_m', label: 'depth', unit: 'm', min: 0 }, { path: 'speed_mps', label: 'speed', unit: 'm/s', min: 0 }, { path: 'toward_deg', label: 'toward', unit: '°', min: 0, max: 360 }], { depth_m: 0, speed_mps: 0.2, toward_deg: 0 })
        : h('div', { class: 'row' }, F({ path: 'current.speed_mps', label: 'Speed', unit: 'm/s', min: 0, optional: true }, base), F({ path: 'current.toward_deg', label: 'Toward', unit: '° true', min: 0, max: 360, optional: true }, base)),
      F({ path: 'sound_speed_mps', label: 'Sound speed', unit: 'm/s', min: 1400, max: 1600, optional: true, help: 'blank: 1500, or the mean of the profile' }, base),
      h('details', { open: Array.isArray(hy.sound_speed_profile) }, h('summary', {}, 'Sound-speed profile'), profileTable(base, 'sound_speed_profile', [{ path: 'depth_m', label: 'depth', unit: 'm', min: 0 }, { path: 'speed_mps', label: 'speed', unit: 'm/s', min: 1400, max: 1600 }], { depth_m: 0, speed_mps: 1500 })),
      h('div', { class: 'row' }, F({ path: 'sea_state', label: 'Sea state', unit: 'Douglas 0–9', type: 'int', min: 0, max: 9, optional: true }, base),
        F({ path: 'bottom', label: 'Bottom', type: 'select', options: BOTTOMS, optional: true }, base)));
  }
  function objectsTab() {
    const objs = doc().objects || (doc().objects = []);
    const areaNames = (doc().areas?.features || []).map((f) => f.properties?.name).filter(Boolean);
    return [h('p', { class: 'help' }, 'What is searched for: the planner sizes the sweep to find them with the required probability.'),
      objs.map((o, i) => h('div', { class: 'card' },
        h('div', { class: 'row' }, F({ path: 'class', label: 'Class', type: 'text' }, `objects[${i}]`), F({ path: 'expected_count', label: 'Expected', unit: 'count', type: 'int', min: 1 }, `objects[${i}]`)),
        h('div', { class: 'row' }, F({ path: 'size_m[0]', label: 'Length', unit: 'm', min: 0 }, `objects[${i}]`), F({ path: 'size_m[1]', label: 'Width', unit: 'm', min: 0 }, `objects[${i}]`), F({ path: 'size_m[2]', label: 'Height', unit: 'm', min: 0 }, `objects[${i}]`)),
        h('div', { class: 'row' }, F({ path: 'detectability', label: 'Detectability', unit: '× sensor', min: 0, max: 2, optional: true }, `objects[${i}]`),
          h('label', { class: 'field' }, h('span', { class: 'label' }, 'Areas'),
            h('input', { type: 'text', value: (o.areas || []).join(', '), placeholder: `all (${areaNames.join(', ')})`, dataset: { field: `objects[${i}].areas` }, onchange: (e) => { const v = e.target.value.split(',').map((s) => s.trim()).filter(Boolean); if (v.length) o.areas = v; else delete o.areas; markDirty(); } }),
            h('span', { class: 'field-error' }))),
        o.truth ? h('p', { class: 'help' }, `${o.truth.length} ground-truth position(s) for simulated runs `, h('button', { onclick: () => { delete o.truth; markDirty(); renderPanel(); } }, 'clear')) : null,
        h('button', { class: 'danger', onclick: () => { objs.splice(i, 1); markDirty(); renderPanel(); } }, 'Remove'))),
      h('button', { onclick: () => { objs.push({ class: 'target', size_m: [2, 1, 0.5], expected_count: 1 }); markDirty(); renderPanel(); } }, '+ Object class')];
  }
  function surveyTab() {
    const b = 'requirements';
    return [
      h('div', { class: 'row' }, F({ path: 'sensor', label: 'Sensor', type: 'select', options: ['sidescan', 'camera', 'magnetometer'] }, b), F({ path: 'range_m', label: 'Range', unit: 'm per side', min: 0 }, b)),
      h('div', { class: 'row' }, F({ path: 'altitude_m', label: 'Altitude', unit: 'm above the floor', min: 0 }, b), F({ path: 'pod', label: 'Probability of detection', unit: '0–1', min: 0, max: 1, step: 0.01 }, b)),
      h('div', { class: 'row' }, F({ path: 'overlap', label: 'Overlap', unit: '0–1', min: 0, max: 1, step: 0.05 }, b), F({ path: 'pod_law', label: 'Detection law', type: 'select', options: ['exponential', 'inverse-cube', 'definite-range'], optional: true }, b)),
      h('div', { class: 'row' }, F({ path: 'energy_reserve', label: 'Energy reserve', unit: '0–1 of endurance', min: 0, max: 1, step: 0.05 }, b), F({ path: 'max_duration_h', label: 'Time limit', unit: 'h (blank: none)', min: 0, optional: true }, b)),
      h('div', { class: 'row' }, F({ path: 'nadir_gap_m', label: 'Nadir gap', unit: 'm', min: 0, optional: true, help: 'blank: twice the altitude for side-scan' }, b), F({ path: 'margin_m', label: 'Margin', unit: 'm', min: 0, optional: true }, b)),
      F({ path: 'document_contacts', label: 'Document contacts with the camera', type: 'bool' }, b),
      h('div', { class: 'row' }, F({ path: 'max_position_error_m', label: 'Navigation budget', unit: 'm at 2σ', min: 0, optional: true, help: 'blank: the error at which neighbouring swaths stop overlapping' }, b),
        F({ path: 'range_from_water', label: 'Plan with the range the water allows', type: 'bool', help: 'side-scan: each area\'s spacing from the range its sound-speed profile, bottom and sea state allow' }, b)),
      F({ path: 'surfacing', label: 'Surface for GNSS fixes', type: 'bool', default: true, help: 'off under ice, in a shipping lane or for a covert survey: where the buoy\'s fixes are too few the lanes are laid closer instead' }, b),
    ];
  }
  function fleetTab() {
    const b = 'fleet';
    return [
      h('div', { class: 'row' }, F({ path: 'vehicle', label: 'Vehicle model', type: 'select', options: st.vehicles }, b), F({ path: 'count', label: 'Vehicles', unit: '1 leader + followers', type: 'int', min: 1, max: 16 }, b)),
      h('div', { class: 'row' }, F({ path: 'formation', label: 'Formation', type: 'select', options: ['line-abreast', 'echelon', 'column', 'partition'] }, b), F({ path: 'cruise_speed_mps', label: 'Cruise speed', unit: 'm/s', min: 0, max: 10, step: 0.1 }, b)),
      h('div', { class: 'row' }, F({ path: 'endurance_wh', label: 'Endurance', unit: 'Wh per vehicle', min: 0 }, b), F({ path: 'hotel_w', label: 'Hotel load', unit: 'W', min: 0, optional: true }, b), F({ path: 'payload_w', label: 'Payload', unit: 'W', min: 0, optional: true }, b)),
      h('div', { class: 'row' }, F({ path: 'buoy', label: 'Relay buoy over the leader', type: 'bool', default: true, help: 'without it: no USBL fixes, and the leader surfaces every report interval to reach the post by radio' }, b),
        F({ path: 'report_interval_s', label: 'Report interval', unit: 's, without the buoy', min: 120, max: 86400, optional: true }, b)),
    ];
  }
  function revisionsTab() {
    const box = h('div', {}, 'Loading…');
    get(`/api/missions/${st.id}/revisions`).then((r) => {
      fill(box, h('table', { class: 'list', id: 'revisions' }, h('tr', {}, h('th', {}, 'Rev.'), h('th', {}, 'Saved'), h('th', {}, 'Name'), h('th', {})),
        r.revisions.map((v) => h('tr', {}, h('td', {}, v.revision), h('td', { class: 'muted' }, v.created_at.replace('T', ' ').slice(0, 19)), h('td', {}, v.name || ''),
          h('td', {}, v.revision === (st.current || st.revision) && !st.viewingRevision ? h('span', { class: 'muted' }, 'current') : h('a', { href: `#/missions/${st.id}?revision=${v.revision}` }, 'view'))))));
    }).catch((e) => fill(box, h('p', { class: 'error' }, e.message)));
    const plans = h('div', {}, '');
    get(`/api/missions/${st.id}/plans`).then((r) => {
      const list = r.plans || [];
      fill(plans, h('h4', {}, 'Plans'), list.length ? h('ul', {}, list.map((p) => h('li', {}, h('a', { href: `#/plans/${p.id}` }, `plan ${p.id}`), ` of revision ${p.revision}`, p.summary ? ` · ${p.summary.feasible ? 'feasible' : 'not feasible'}` : ''))) : h('p', { class: 'help' }, 'None yet.'));
    }).catch(() => {});
    return [box, plans];
  }

  // -- actions --
  // what the server would refuse or accept wrongly, told before sending: names of only spaces
  function localProblems() {
    const d = doc(), out = [];
    const blank = (v) => typeof v !== 'string' || v.trim() === '';
    if (blank(d.name)) out.push({ field: 'name', message: 'a name needs a letter or a digit, not only spaces' });
    (d.areas?.features || []).forEach((f, i) => { if (blank(f.properties?.name)) out.push({ field: `areas.features[${i}].properties.name`, message: 'an area needs a name with a letter or a digit, not only spaces' }); });
    return out;
  }
  async function save() {
    const local = localProblems();
    if (local.length) {
      st.errors = Object.assign(local, { local: true });
      renderPanel();
      notice(`Not saved: ${local.length} problem(s), shown next to their fields`, 'error');
      return false;
    }
    try {
      if (st.id === null) {
        const r = await post('/api/missions', doc());
        st.dirty = false; st.errors = [];
        notice(`Created mission ${r.id}`);
        location.hash = `#/missions/${r.id}`;
        return true;
      }
      const r = await api('PUT', `/api/missions/${st.id}`, doc(), { 'If-Match': String(st.revision) });
      st.revision = r.revision; st.current = r.revision; st.dirty = false; st.errors = [];
      savedNow();
      notice(`Saved revision ${r.revision}`);
      renderPanel();
      return true;
    } catch (e) {
      if (e.status === 409) notice(`Someone saved a newer revision meanwhile: reload to see it (${e.message})`, 'error');
      else if (e instanceof ApiError && e.errors.length) { st.errors = e.errors; renderPanel(); notice(`Not saved: ${e.errors.length} problem(s), shown next to their fields`, 'error'); }
      else notice(e.message, 'error');
      return false;
    }
  }
  async function plan() {
    if ((st.dirty || st.id === null) && !(await save())) return;
    if (st.id === null) return;
    const btn = $('#plan', panel);
    btn.disabled = true; btn.textContent = 'Planning…';
    try {
      const r = await post(`/api/missions/${st.id}/plans`);
      location.hash = `#/plans/${r.id}`;
    } catch (e) {
      if (e.errors?.length) { st.errors = e.errors; renderPanel(); }
      notice(`The planners refused: ${e.message}`, 'error');
      btn.disabled = false; btn.textContent = 'Plan ▶';
    }
  }
  async function restoreRevision() {
    try {
      const cur = await get(`/api/missions/${st.id}`);
      const r = await api('PUT', `/api/missions/${st.id}`, doc(), { 'If-Match': String(cur.revision) });
      notice(`Restored as revision ${r.revision}`);
      location.hash = `#/missions/${st.id}`;
    } catch (e) { notice(e.message, 'error'); }
  }
  async function importShapes() {
    const f = await readFile('.geojson,.json,.kml,application/json,application/vnd.google-earth.kml+xml');
    if (!f) return;
    if (f.error) return notice(f.error, 'error');
    let gj;
    try {
      if (/\.kml$/i.test(f.name) || f.text.trimStart().startsWith('<')) {
        const xml = new DOMParser().parseFromString(f.text, 'text/xml');
        if (xml.querySelector('parsererror')) throw new Error('not well-formed XML');
        gj = toGeoJSON.kml(xml);
      } else gj = JSON.parse(f.text);
    } catch (e) { return notice(`${f.name}: ${e.message}`, 'error'); }
    if (gj.areas && gj.fleet) { st.doc = gj; markDirty(); drawShapes(true); renderPanel(); return notice('Loaded the whole mission document: save to keep it'); }
    const feats = gj.type === 'FeatureCollection' ? gj.features : gj.type === 'Feature' ? [gj] : [{ type: 'Feature', properties: {}, geometry: gj }];
    let na = 0, ne = 0;
    const d = doc();
    for (const ft of feats) {
      const g = ft && ft.geometry;
      if (!g) continue;
      const polys = g.type === 'Polygon' ? [g.coordinates] : g.type === 'MultiPolygon' ? g.coordinates : [];
      for (const rings of polys) {
        const p = ft.properties || {};
        const geom = { type: 'Polygon', coordinates: rings.map((r) => r.map(([x, y]) => [round7(x), round7(y)])) };
        if (/exclu/i.test(`${p.role || ''} ${p.kind || ''} ${p.type || ''}`)) {
          d.exclusions = d.exclusions || { type: 'FeatureCollection', features: [] };
          d.exclusions.features.push({ type: 'Feature', properties: { name: String(p.name || `exclusion-${d.exclusions.features.length + 1}`), ...(p.reason || p.description ? { reason: String(p.reason || p.description) } : {}) }, geometry: geom });
          ne++;
        } else {
          const name = String(p.name || `area-${d.areas.features.length + 1}`);
          d.areas.features.push({ type: 'Feature', properties: { name, priority: Number(p.priority) || 1, hydrology: p.hydrology || JSON.parse(JSON.stringify(d.transit_hydrology)) }, geometry: geom });
          na++;
        }
      }
    }
    if (!na && !ne) return notice(`${f.name}: no polygons in it`, 'error');
    markDirty(); drawShapes(true); renderPanel();
    notice(`Imported ${na} area(s) and ${ne} exclusion zone(s) from ${f.name}`);
  }
  function exportShapes(kind) {
    const d = doc();
    const feats = [...(d.areas?.features || []).map((f) => ({ ...f, properties: { ...f.properties, role: 'area' } })),
      ...(d.exclusions?.features || []).map((f) => ({ ...f, properties: { ...(f.properties || {}), role: 'exclusion' } }))];
    if (kind === 'geojson') return download(`${slug(d.name)}.geojson`, JSON.stringify({ type: 'FeatureCollection', features: feats }, null, 1), 'application/geo+json');
    const esc = escapeHtml;
    const ring = (r) => r.map(([x, y]) => `${x},${y},0`).join(' ');
    const pm = (f) => `<Placemark><name>${esc(f.properties.name)}</name><styleUrl>#${f.properties.role}</styleUrl>
<ExtendedData><Data name="role"><value>${f.properties.role}</value></Data>${f.properties.priority ? `<Data name="priority"><value>${f.properties.priority}</value></Data>` : ''}</ExtendedData>
<Polygon><outerBoundaryIs><LinearRing><coordinates>${ring(f.geometry.coordinates[0])}</coordinates></LinearRing></outerBoundaryIs>${f.geometry.coordinates.slice(1).map((r) => `<innerBoundaryIs><LinearRing><coordinates>${ring(r)}</coordinates></LinearRing></innerBoundaryIs>`).join('')}</Polygon></Placemark>`;
    const kml = `<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><name>${esc(d.name)}</name>
<Style id="area"><LineStyle><color>ffc06515</color><width>2</width></LineStyle><PolyStyle><color>3fc06515</color></PolyStyle></Style>
<Style id="exclusion"><LineStyle><color>ff2828c6</color><width>2</width></LineStyle><PolyStyle><color>3f7373e5</color></PolyStyle></Style>
${feats.map(pm).join('\n')}</Document></kml>`;
    download(`${slug(d.name)}.kml`, kml, 'application/vnd.google-earth.kml+xml');
  }

  drawShapes(true);
  renderPanel();
  const beforeUnload = (e) => { if (st.dirty && !ctx.leaveConfirmed) { e.preventDefault(); e.returnValue = ''; } };
  ctx.setGuard(() => (st.dirty ? `"${doc().name || 'This mission'}" has unsaved changes. Leave and lose them?` : null));
  window.addEventListener('beforeunload', beforeUnload);
  return () => {
    map.off('pm:create', onCreate); map.off('pm:cut', onCut); map.off('click', onMapClick);
    map.pm.disableDraw(); if (map.pm.globalEditModeEnabled()) map.pm.disableGlobalEditMode();
    if (map.pm.globalCutModeEnabled && map.pm.globalCutModeEnabled()) map.pm.disableGlobalCutMode();
    window.removeEventListener('beforeunload', beforeUnload);
    document.removeEventListener('keydown', onUndoKey);
    window.removeEventListener('shoal-units', onUnits);
    delete ctx.editor;
    layers.remove(); labels.remove();
  };
}

export function slug(s) { return String(s || 'mission').toLowerCase().replace(/[^a-z0-9]+/g, '-').replace(/^-|-$/g, '').slice(0, 60) || 'mission'; }

// what the editor calls a shape (its list, tooltips, errors)
function shapeName(kind, i, feat) {
  const n = feat?.properties?.name;
  return kind === 'area' ? `area "${n || i + 1}"` : `exclusion zone "${n || i + 1}"`;
}
const KEY_WORDS = {
  depth_m: 'water depth', speed_mps: 'speed', toward_deg: 'direction', sound_speed_mps: 'sound speed', sea_state: 'sea state',
  range_m: 'range', altitude_m: 'altitude', pod: 'probability of detection', overlap: 'overlap', energy_reserve: 'energy reserve',
  max_duration_h: 'time limit', nadir_gap_m: 'nadir gap', margin_m: 'margin', cruise_speed_mps: 'cruise speed', endurance_wh: 'endurance',
  hotel_w: 'hotel load', payload_w: 'payload', buoy: 'relay buoy', report_interval_s: 'report interval', surfacing: 'surfacing for fixes', max_position_error_m: 'navigation budget', range_from_water: 'range from the water', count: 'number of vehicles', expected_count: 'expected count', size_m: 'size',
  current_profile: 'current profile', sound_speed_profile: 'sound-speed profile', transit_hydrology: 'transit hydrology',
  requirements: 'survey', fleet: 'fleet', objects: 'object', origin: 'origin', launch: 'launch point', lat: 'latitude', lon: 'longitude',
  geometry: 'outline', name: 'name', priority: 'priority', hydrology: 'hydrology', current: 'current', bottom: 'bottom', reason: 'reason',
  class: 'class', detectability: 'detectability', areas: 'areas', sensor: 'sensor', formation: 'formation', vehicle: 'vehicle model',
};
// "areas.features[0].properties.hydrology.depth_m" as the operator reads it:
// area "east-bank" › hydrology › water depth
export function fieldLabel(d, path) {
  if (!path) return 'the mission';
  const parts = [];
  let rest = path;
  const shape = /^(areas|exclusions)\.features\[(\d+)\]\.?/.exec(rest);
  if (shape) {
    const i = Number(shape[2]);
    parts.push(shapeName(shape[1] === 'areas' ? 'area' : 'exclusion', i, d?.[shape[1]]?.features?.[i]));
    rest = rest.slice(shape[0].length).replace(/^properties\.?/, '');
  }
  const ring = /^geometry\.coordinates\[(\d+)\](?:\[(\d+)\])?/.exec(rest);
  if (ring) {
    parts.push(Number(ring[1]) === 0 ? 'outline' : `hole ${ring[1]}`);
    if (ring[2] !== undefined) parts.push(`corner ${Number(ring[2]) + 1}`);
    rest = rest.slice(ring[0].length).replace(/^\.?/, '');
  }
  for (const seg of rest.split('.').filter(Boolean)) {
    const m = /^([^[]+)((?:\[\d+\])*)$/.exec(seg) || [seg, seg, ''];
    const idx = [...m[2].matchAll(/\[(\d+)\]/g)].map((x) => Number(x[1]) + 1);
    const word = KEY_WORDS[m[1]] || m[1].replace(/_/g, ' ');
    parts.push(idx.length ? `${word} ${idx.join('.')}` : word);
  }
  return parts.join(' › ');
}
