// run.js — the Run screen, live and replayed. Live: the websocket's frames, events,
// status and summary of a flying run, with pause/resume/stop and the operator's
// commands, which the server sends over the modelled links (they act when they reach a
// vehicle). Replay: the stored telemetry (every 10 simulated s) and events of an ended
// run, with a time scrubber and a speed control. Both draw the same scene, plots, event
// log and, for one vehicle chosen on the map, the vehicle panel after seed 001's remote
// station: each variable against its set-point, the autopilot's gains, tele-operation
// (rudder, stern plane, rpm) and its remaining waypoints.
/* global L */
import { get, post, Telemetry } from './api.js';
import { loadTrack } from './track.js';
import { h, fill, $, $$, fmt, fmtDuration, fmtLatLon, fmtObjects, notice, showFieldErrors } from './ui.js';
import { Scene } from './scene.js';
import { Plots } from './plots.js';
import { EventLog } from './eventlog.js';
import { drawMission, drawLegs } from './plan.js';
import { vehicleColour } from './map.js';
import { exportBar, drawGaps, gapsText, Timeline, progressRows, Alarms } from './runtools.js';
import { fmtDepth, fmtSpeed } from './units.js';

const EVENT_CAP = 5000;

export async function enterRun(ctx, params) {
  const { map, panel, bottom } = ctx;
  ctx.setMapMode('run');
  const id = Number(params.id);
  const base = L.layerGroup().addTo(map);
  let run, plan;
  try {
    run = await get(`/api/runs/${id}`);
    plan = (await get(`/api/plans/${run.plan_id}`)).plan;
  } catch (e) { fill(panel, h('h2', {}, `Run ${id}`), h('p', { class: 'error' }, e.message)); return () => base.remove(); }
  const mission = plan.mission, nv = plan.vehicles.length;
  // the drives' limits bound the tele-operation sliders
  const limits = await get(`/api/vehicles/${encodeURIComponent(mission.fleet.vehicle)}`).then((vd) => vd.limits).catch(() => null);
  drawMission(base, mission);

  let left = false; // the operator moved to another screen
  const st = { limits, live: ['queued', 'running', 'paused'].includes(run.state), state: run.state, t: 0, follow: false, sel: null, events: [], frames: 0, summary: run.summary || null, lastFrame: null, wpMode: false, waypoints: [] };
  const scene = new Scene(map, { swathRange: mission.requirements.range_m, altitude: mission.requirements.altitude_m, onSelect: (v) => selectVehicle(v) });
  bottom.hidden = false;
  fill(bottom, h('div', { id: 'plots', class: 'plots' }), h('div', { id: 'events', class: 'events' }));
  const plots = new Plots($('#plots', bottom), nv);
  // fitted with the plots open, to the map that is left above them
  map.invalidateSize({ pan: false });
  const fitTo = L.featureGroup(); drawMission(fitTo, mission);
  const fitBounds = fitTo.getBounds();
  if (fitBounds.isValid()) map.fitBounds(fitBounds.pad(0.08), { animate: false });
  // the first vehicles drawn (and, while a replay loads, the last): the view takes them
  // in too when they are outside it, until the operator moves the map
  let fittedVehicles = false, mapTouched = false;
  const touch = () => { mapTouched = true; };
  map.on('dragstart', touch);
  map.getContainer().addEventListener('wheel', touch, { passive: true });
  function fitVehicles(vs) {
    fittedVehicles = true;
    if (mapTouched || st.follow) return;
    const b = L.latLngBounds(fitBounds.isValid() ? [fitBounds.getSouthWest(), fitBounds.getNorthEast()] : []);
    for (const v of vs) if (isFinite(v.lat)) b.extend([v.lat, v.lon]);
    if (b.isValid() && !map.getBounds().contains(b)) map.fitBounds(b.pad(0.08), { animate: false });
  }
  const wpLayer = L.layerGroup().addTo(map);
  ctx.run = { scene, plots, st }; // for the browser console (and the browser tests)

  // the planned legs after the fit (projected once), in a task of their own, on one
  // canvas: hundreds of legs as SVG paths slow every frame of the map
  await new Promise((res) => setTimeout(res, 0));
  const legs = L.layerGroup().addTo(map);
  drawLegs(plan, { faint: true, renderer: L.canvas({ padding: 0.1 }) }).forEach((g) => g.addTo(legs));
  // the run's layers, each on or off (kept in the browser)
  // the gaps the swaths missed, once the run has ended (loadGaps)
  const gapLayer = L.layerGroup().addTo(map);
  const runLayers = { 'Planned legs': legs, Trails: scene.trailLayer, Swaths: scene.swathLayer, 'Links and estimates': scene.linkLayer, Contacts: scene.contactLayer, Gaps: gapLayer };
  const offLayers = new Set(JSON.parse(localStorage.getItem('shoal.runLayersOff') || '[]'));
  for (const [name, l] of Object.entries(runLayers)) if (offLayers.has(name)) map.removeLayer(l);
  const layerCtl = L.control.layers(null, runLayers, { collapsed: false, position: 'topright' }).addTo(map);
  layerCtl.getContainer().id = 'run-layers';
  const onOverlay = (e) => {
    if (!(e.name in runLayers)) return;
    if (e.type === 'overlayremove') offLayers.add(e.name); else offLayers.delete(e.name);
    localStorage.setItem('shoal.runLayersOff', JSON.stringify([...offLayers]));
  };
  map.on('overlayadd overlayremove', onOverlay);

  // -- panel --
  fill(panel,
    h('h2', {}, `Run ${id} `, h('span', { class: 'badge', id: 'run-state' }, run.state), h('span', { class: 'badge', id: 'run-mode' }, st.live ? 'live' : 'replay')),
    h('p', { class: 'muted' }, h('a', { href: `#/plans/${run.plan_id}` }, `plan ${run.plan_id}`), ` · `, h('a', { href: `#/missions/${run.mission_id}` }, mission.name), ` · seed ${run.seed}`, run.faults ? ` · faults ${run.faults}` : ''),
    h('div', { id: 'alarms', class: 'alarms' }),
    h('div', { class: 'clock' }, h('span', { id: 'sim-time' }, '0:00:00'), h('span', { class: 'muted' }, ' simulated · '), h('span', { id: 'frames' }, '0'), h('span', { class: 'muted' }, ' frames · coverage '), h('span', { id: 'coverage' }, '–')),
    h('div', { id: 'timeline', class: 'timeline' }),
    h('div', { id: 'transport', class: 'toolbar' }),
    h('div', { id: 'group-commands', class: 'toolbar' }),
    h('h4', {}, 'Vehicles'),
    h('table', { class: 'list', id: 'vehicle-table' }, h('tr', {}, h('th', {}, ''), h('th', {}, 'Mode'), h('th', {}, 'Depth'), h('th', {}, 'Speed'), h('th', {}, 'Battery'), h('th', {}, 'Link'), h('th', {}, 'Threat')),
      plan.vehicles.map((v) => h('tr', { dataset: { vehicle: v.id + 1 }, onclick: () => scene.select(v.id + 1) }, h('td', {}, h('span', { class: 'swatch', style: { background: vehicleColour(v.id) } }), ` ${v.id + 1}`),
        h('td', { class: 'mode' }, '–'), h('td', { class: 'num depth' }, '–'), h('td', { class: 'num speed' }, '–'), h('td', { class: 'num battery' }, '–'), h('td', { class: 'link' }, '–'), h('td', { class: 'threat' }, '–')))),
    h('div', { id: 'vehicle-panel' }),
    h('h4', {}, 'Progress ', h('span', { class: 'muted' }, 'of each vehicle\'s plan')),
    h('table', { class: 'list', id: 'progress-table' }),
    h('h4', {}, 'Contacts ', h('span', { class: 'muted', id: 'contact-count' }, '')),
    h('table', { class: 'list', id: 'contact-table' }),
    h('div', { id: 'run-summary' }),
    h('h4', {}, 'Gaps ', h('a', { href: '#', class: 'muted', id: 'gaps-text', title: 'Show them on the map', onclick: (e) => { e.preventDefault(); const b = gapLayer.getLayers()[0]?.getBounds(); if (b && b.isValid()) { mapTouched = true; map.fitBounds(b.pad(0.15), { animate: false }); } } }, 'when the run has ended')),
    h('div', { class: 'toolbar write' }, h('button', { id: 'replan-gaps', disabled: true, title: 'A new mission whose areas are the gaps, the rest as this one; planned, then its plan opens', onclick: () => replanGaps() }, 'Replan the gaps')),
    h('h4', {}, 'Export'),
    exportBar(id),
    h('p', { class: 'help' }, 'Keys: space play/pause · f follow the chosen vehicle · 1–9 choose a vehicle · Esc stop following'));

  // -- event log --
  const log = new EventLog($('#events', bottom), { vehicles: plan.vehicles.map((v) => v.id + 1), onPick: (e) => { if (isFinite(e.lat)) map.panTo([e.lat, e.lon]); } });
  // live: every event; replay: those the player has passed
  log.setSource(() => (st.live ? st.events : st.events.slice(0, player.ev)));
  const renderEvents = () => log.rerender();
  // the contacts so far, newest first: what was found where, and whether documented
  const contacts = [];
  function addContact(e, render = true) {
    if (e.kind === 'detection') {
      // one contact per object however often the swaths see it (the event names the
      // object); false alarms within 25 m of one another are one, as the leader has it
      const same = contacts.find((c) => (e.other >= 0 ? c.obj === e.other : c.fa && isFinite(e.lat) && map.distance([c.lat, c.lon], [e.lat, e.lon]) < 25));
      if (same) same.hits++;
      else contacts.push({ t: e.t_s, v: e.vehicle, lat: e.lat, lon: e.lon, fa: e.other < 0, obj: e.other, text: e.text, doc: false, hits: 1 });
    }
    else if (e.kind === 'documented') {
      const c = contacts.find((x) => x.obj === e.other && e.other >= 0);
      if (c) c.doc = true; else contacts.push({ t: e.t_s, v: e.vehicle, lat: e.lat, lon: e.lon, fa: false, obj: e.other, text: e.text, doc: true, hits: 0 });
    }
    if (render) renderContacts();
  }
  function renderContacts() {
    const real = contacts.filter((c) => !c.fa);
    $('#contact-count', panel).textContent = `${real.length} detected · ${real.filter((c) => c.doc).length} documented · ${contacts.length - real.length} false alarms`;
    fill($('#contact-table', panel), contacts.slice(-12).reverse().map((c) => h('tr', { class: 'clickable', onclick: () => map.setView([c.lat, c.lon], Math.max(map.getZoom(), 17)) },
      h('td', { class: 'muted' }, fmtDuration(c.t)), h('td', {}, `#${c.v}`), h('td', {}, c.fa ? 'false alarm' : c.doc ? 'documented' : 'detected', c.hits > 1 ? h('span', { class: 'muted' }, ` ×${c.hits}`) : null), h('td', { class: 'muted' }, fmtLatLon(c.lat, c.lon)))));
  }
  function resetContacts() { contacts.length = 0; fill($('#contact-table', panel)); $('#contact-count', panel).textContent = ''; }
  // live: every event as it comes; replay: kept, and shown as the player passes it
  // render false: kept for a later renderEvents(); live, the rows wait for the next
  // painted frame (paintLive), so a burst of events is one layout, not one each
  function addEvent(e, render = true) {
    st.events.push(e);
    if (st.events.length > EVENT_CAP) st.events.splice(0, st.events.length - EVENT_CAP);
    log.count(e);
    if (e.kind === 'recovered') { recoveredT.set(e.vehicle, e.t_s); live.frame = true; }
    if (!st.live) return;
    if (alarms.feed(e, render, false)) live.alarmed = true;
    if (e.kind === 'detection' || e.kind === 'documented') { scene.contact(e); addContact(e, false); live.found = true; }
    if (render) live.rows.push(e);
    schedulePaint();
  }

  // critical threat, comms loss, battery reserve and keep-out entry: raised once per
  // state change (the events carry the hysteresis), with a tone live; a replay raises
  // them as the player passes them, silently
  const alarms = new Alarms($('#alarms', panel));
  ctx.run.alarms = alarms;
  // the run's time against the planned duration; a replay's goes where it is clicked
  const timeline = new Timeline($('#timeline', panel), plan.summary?.duration_s || 0, st.live ? null : (t) => { player.moved = true; seek(Math.max(0, Math.min(t, player.duration))); });
  timeline.set(0, 0, undefined);

  // -- gaps: what the swaths missed, once the run has ended, and their replan --
  let gaps = null;
  async function loadGaps() {
    if (gaps || left) return;
    try { gaps = await get(`/api/runs/${id}/gaps`); } catch (e) { $('#gaps-text', panel).textContent = e.status === 409 ? 'not known for this run' : e.message; return; }
    if (left) return;
    drawGaps(gapLayer, gaps);
    $('#gaps-text', panel).textContent = gapsText(gaps);
    $('#replan-gaps', panel).disabled = !gaps.features.length;
    panel.dataset.gaps = String(gaps.features.length);
  }
  async function replanGaps() {
    const b = $('#replan-gaps', panel);
    b.disabled = true;
    try {
      const r = await post(`/api/runs/${id}/replan`, {});
      notice(`Mission ${r.mission_id} made of the gaps and planned: plan ${r.plan_id}`);
      location.hash = `#/plans/${r.plan_id}`;
    } catch (e) { b.disabled = false; notice(`${e.field ? `${e.field}: ` : ''}${e.message}`, 'error'); }
  }

  // -- live painting --
  // A live run at a high time scale sends frames and events faster than the screen
  // shows them (60 a second at 600×): each goes into the track, the plots and the lists
  // as it comes, and the map, the tables and the log are drawn once per animation frame
  // from the latest, so a frame of the map never waits for several of the group's.
  // The panel's figures (text nobody reads at 60 a second) at most every PANEL_MS.
  const PANEL_MS = 250;
  const live = { frame: false, panel: false, panelAt: 0, rows: [], found: false, alarmed: false, raf: 0 };
  function schedulePaint() { if (!live.raf && !left) live.raf = requestAnimationFrame(paintLive); }
  function paintLive(now) {
    live.raf = 0;
    if (left) return;
    // the log first: it reads where its list is scrolled, which costs a layout of the
    // page if anything was written before it in this frame
    if (live.rows.length) { const rows = live.rows; live.rows = []; log.append(rows); }
    if (live.frame && st.lastFrame) {
      live.frame = false; live.panel = true;
      scene.place();
      if (st.follow && st.sel) { const p = scene.position(st.sel); if (p) map.panTo(p, { animate: false }); }
    }
    if (live.panel && st.lastFrame) {
      if (now - live.panelAt >= PANEL_MS) { live.panel = false; live.panelAt = now; drawFrame(st.lastFrame); } else schedulePaint();
    }
    if (live.found) { live.found = false; renderContacts(); }
    if (live.alarmed) { live.alarmed = false; alarms.render(); }
  }

  // -- frames --
  // draw false: the frame only goes to the track and the plots (frames passed over in
  // one step of the player); toScene false: the scene has it already (a bulk load)
  function showFrame(fr, toPlots = true, draw = true, toScene = true) {
    st.t = fr.t_s;
    st.lastFrame = fr;
    st.frames++;
    if (toScene) scene.update(fr.t_s, fr.vehicles, fr.rhab, draw);
    if (toPlots) plots.push(fr.t_s, fr.vehicles);
    if (draw) drawFrame(fr);
  }
  // the panel and the view at a frame the scene has (the map drawn by scene.place())
  function drawFrame(fr) {
    if (!fittedVehicles || (player.loading && !player.moved)) fitVehicles(fr.vehicles);
    $('#sim-time', panel).textContent = fmtDuration(fr.t_s);
    $('#frames', panel).textContent = st.frames;
    const cov = coverageOf(fr);
    if (cov !== undefined) $('#coverage', panel).textContent = `${fmt(100 * cov, 1)} %`;
    timeline.set(fr.t_s, st.live ? fr.t_s : player.duration, cov);
    showVehicleRows(fr);
    progressRows($('#progress-table', panel), plan, fr, fr.t_s, outOfWater);
    if (st.follow && st.sel) { const p = scene.position(st.sel); if (p) map.panTo(p, { animate: false }); }
    if (st.sel) updateVehiclePanel();
  }
  // the group's coverage at a frame: the live frame's, or (stored rows) each vehicle's copy
  const coverageOf = (fr) => fr.coverage_fraction ?? fr.vehicles?.[0]?.coverage_fraction;
  // the run is over and this is its last frame (live, or the replay at its end)
  const atEnd = () => !['queued', 'running', 'paused'].includes(st.state) && (st.live || player.idx >= player.frames.length);
  // a vehicle out of the water (recovered, or on deck before launch) has no depth, speed,
  // link or threat to show; at the end of a run one still out is adrift or was stopped
  function vehicleMode(v) {
    if (v.mode === 'done' || recovered(v)) return 'recovered';
    if (v.mode === 'deck') return 'on deck';
    if (atEnd() && v.mode !== 'adrift') return `${st.state === 'stopped' ? 'stopped' : 'ended'} in ${v.mode}`;
    return v.mode;
  }
  // a "recovered" event may come after the last frame that shows the vehicle
  const recoveredT = new Map();
  const recovered = (v) => recoveredT.has(v.id) && (st.live || recoveredT.get(v.id) <= st.t + 1e-6);
  const outOfWater = (v) => v.mode === 'done' || v.mode === 'deck' || recovered(v);
  function showVehicleRows(fr) {
    if (!fr) return;
    for (const v of fr.vehicles) {
      const row = panel.querySelector(`#vehicle-table tr[data-vehicle="${v.id}"]`);
      if (!row) continue;
      const dry = outOfWater(v);
      row.classList.toggle('dry', dry);
      row.querySelector('.mode').textContent = vehicleMode(v);
      row.querySelector('.depth').textContent = dry ? '–' : fmtDepth(v.depth_m, 1);
      row.querySelector('.speed').textContent = dry ? '–' : fmtSpeed(v.u_mps, 2);
      row.querySelector('.battery').textContent = `${fmt(v.battery_wh, 0)} Wh`;
      const age = dry ? undefined : v.id === 1 ? v.post?.age_s : v.leader_age_s;
      const link = row.querySelector('.link');
      link.textContent = age === undefined || age === null || age < 0 ? '–' : `${fmt(age, 0)} s`;
      link.className = `link ${age === null || age < 0 || age === undefined ? '' : age <= 20 ? 'ok' : age <= 90 ? 'warn' : 'bad'}`;
      const th = row.querySelector('.threat');
      th.textContent = dry ? '–' : v.threat; th.className = `threat thr-${dry ? 'none' : v.threat}`;
    }
  }
  // what became of the run, from what the server says: its state, the summary's figures
  // and the events (an abort reaches the vehicles as a "command" event; the run then
  // "finishes" when all are home, with most of the plan undone)
  function outcome() {
    const s = st.summary, state = st.state;
    const abort = st.events.find((e) => (e.kind === 'command' || e.kind === 'sent') && /abort/.test(e.text || ''));
    const lanes = s && s.lanes_total ? `${s.lanes_done} of ${s.lanes_total} lanes flown` : '';
    const cov = s ? `${fmt(100 * s.coverage_fraction, 1)} % covered` : '';
    const tail = [lanes, cov].filter(Boolean).join(', ');
    if (state === 'failed') return { word: 'failed', cls: 'failed', text: `failed${run.error ? `: ${run.error}` : ''}` };
    if (state === 'stopped') return { word: 'stopped', cls: 'stopped', text: `stopped by the operator${tail ? ` — ${tail}` : ''}` };
    if (state !== 'finished') return { word: state, cls: state, text: state };
    if (abort) return { word: 'aborted', cls: 'failed', text: `aborted at ${fmtDuration(abort.t_s)}: every vehicle sent home${tail ? ` — ${tail}` : ''}` };
    if (s && !s.finished) return { word: 'ended', cls: 'stopped', text: `the time ran out before every vehicle was back${tail ? ` — ${tail}` : ''}` };
    if (s && s.lanes_total && s.lanes_done < s.lanes_total) return { word: 'finished short', cls: 'paused', text: `every vehicle back, the plan not all flown — ${tail}` };
    return { word: 'finished', cls: 'finished', text: `the plan flown and every vehicle back${tail ? ` — ${tail}` : ''}` };
  }
  function showSummary(s) {
    if (!s) return;
    st.summary = s;
    fill($('#run-summary', panel), h('h4', {}, 'Summary'), h('table', { class: 'kv', id: 'summary-table' },
      [['Duration', `${fmtDuration(s.duration_s)} (planned ${fmtDuration(s.planned_duration_s)})`], ['Outcome', outcome().text],
        ['Recovered / adrift', `${s.vehicles_recovered} / ${s.vehicles_adrift}`], ['Coverage', `${fmt(100 * s.coverage_fraction, 2)} %`],
        ['Objects found', fmtObjects(s)],
        ['pod achieved / expected', `${fmt(s.pod_achieved, 3)} / ${fmt(s.pod_expected, 3)}`], ['Closest approach', `${fmt(s.min_separation_m, 1)} m · ${s.collisions} collisions · ${s.floor_contacts} floor contacts`],
        ['Keep-outs', s.keepout_entries === undefined ? '–' : s.keepout_entries ? `${s.keepout_entries} entries, ${fmt(s.keepout_s, 0)} s inside` : 'never entered'],
        ['Navigation error', `${fmt(s.nav_error_rms_m, 1)} m rms, ${fmt(s.nav_error_max_m, 1)} m max`],
        ['Energy', (s.energy_wh || []).map((e, i) => `${i + 1}: ${fmt(e, 0)} Wh`).join(' · ')],
        ['Replans', `${s.replans ?? '–'} · lanes orphaned ${s.lanes_orphaned ?? '–'}, recovered ${s.lanes_recovered ?? '–'}`]].map(([k, v]) => h('tr', {}, h('th', {}, k), h('td', {}, v)))));
  }
  function setState(s) {
    st.state = s;
    const b = $('#run-state', panel), o = outcome();
    b.textContent = o.word; b.className = `badge state-${o.cls}`;
    b.title = `the server's state: ${s}`;
    renderTransport();
    // commands only to a flying run: the vehicle panel's buttons follow the state
    const can = st.live && s === 'running';
    $$('#vehicle-panel button.cmd', panel).forEach((x) => { x.disabled = !can || (x.dataset.flying === '1' && outOfWater(st.lastFrame?.vehicles.find((v) => v.id === st.sel) || {})); });
    showVehicleRows(st.lastFrame);
    if (st.summary) showSummary(st.summary);
    if (!['queued', 'running', 'paused'].includes(s)) loadGaps();
  }

  // -- transport: live controls or the replay player --
  const player = st.player = { playing: false, speed: 60, frames: [], idx: 0, ev: 0, raf: 0, wall: 0, duration: 0 };
  function renderTransport() {
    const tr = $('#transport', panel), gc = $('#group-commands', panel);
    // live controls are writes: a viewer's page hides them (body[data-role=viewer] .write)
    tr.classList.toggle('write', st.live);
    gc.classList.toggle('write', st.live);
    if (st.live) {
      const flying = st.state === 'running', paused = st.state === 'paused';
      // a re-render (each state report) keeps the operator's choice of fault and vehicle
      const kept = { kind: $('#fault-kind', panel)?.value, vehicle: $('#fault-vehicle', panel)?.value };
      fill(tr,
        h('button', { id: 'pause', disabled: !flying, onclick: () => runAction('pause') }, '❚❚ Pause'),
        h('button', { id: 'resume', disabled: !paused, onclick: () => runAction('resume') }, '▶ Resume'),
        h('button', { id: 'stop', class: 'danger', disabled: !(flying || paused || st.state === 'queued'), onclick: () => { if (confirm('End this run where it is?')) runAction('stop'); } }, '■ Stop'));
      fill(gc, h('span', { class: 'muted' }, 'Group: '),
        h('button', { disabled: !flying, title: 'Every vehicle circles where it is', onclick: () => command({ command: 'hold' }) }, 'Hold'),
        h('button', { disabled: !flying, onclick: () => command({ command: 'resume' }) }, 'Resume plan'),
        h('button', { disabled: !flying, class: 'danger', title: 'Every vehicle straight back to the launch', onclick: () => { if (confirm('Abort: every vehicle home now?')) command({ command: 'abort' }); } }, 'Abort'),
        // a rehearsal's fault now, as the plan's faults field schedules them (POST /api/runs/{id}/faults)
        h('span', { class: 'muted' }, ' Fault: '),
        h('select', { id: 'fault-kind', disabled: !flying }, ['thruster', 'comms', 'nav', 'battery'].map((k) => h('option', { value: k }, k))),
        h('select', { id: 'fault-vehicle', disabled: !flying }, plan.vehicles.map((v) => h('option', { value: v.id + 1 }, `vehicle ${v.id + 1}`))),
        h('button', { id: 'inject-fault', disabled: !flying, class: 'danger', title: 'The fault happens now, to that vehicle, as a scheduled one would', onclick: injectFault }, 'Inject'));
      if (kept.kind) $('#fault-kind', panel).value = kept.kind;
      if (kept.vehicle) $('#fault-vehicle', panel).value = kept.vehicle;
    } else {
      gc.replaceChildren();
      fill(tr,
        h('button', { id: 'play', onclick: togglePlay }, player.playing ? '❚❚' : '▶'),
        h('input', { id: 'scrubber', type: 'range', min: 0, max: Math.max(1, player.duration), step: 'any', value: st.t, oninput: (e) => { player.moved = true; seek(Number(e.target.value)); } }),
        h('select', { id: 'speed', onchange: (e) => { player.speed = Number(e.target.value); } }, [10, 30, 60, 120, 300, 600, 1200].map((x) => h('option', { value: x, selected: x === player.speed }, `${x}×`))));
    }
  }
  async function injectFault() {
    const spec = `${$('#fault-kind', panel).value}:${$('#fault-vehicle', panel).value}`;
    try { await post(`/api/runs/${id}/faults`, { faults: spec }); notice(`Fault ${spec} injected: its effects show in the events`); } catch (e) { notice(`${e.field ? `${e.field}: ` : ''}${e.message}`, 'error'); }
  }
  async function runAction(a) {
    try { const r = await post(`/api/runs/${id}/${a}`); if (r && r.state) setState(r.state); } catch (e) { notice(e.message, 'error'); }
  }
  async function command(body) {
    const vp = $('#vehicle-panel', panel);
    try { await post(`/api/runs/${id}/commands`, body); showFieldErrors(vp, []); notice(`Sent "${body.command}"${body.vehicle ? ` to vehicle ${body.vehicle}` : ''}: it travels the radio and acoustic links`); addEvent({ t_s: st.t, kind: 'sent', vehicle: body.vehicle || -1, text: `operator sent ${body.command}` }); return true; } catch (e) { showFieldErrors(vp, e.errors || []); notice(`${e.field ? `${e.field}: ` : ''}${e.message}`, 'error'); return false; }
  }
  function togglePlay() {
    if (st.live) { if (st.state === 'running') runAction('pause'); else if (st.state === 'paused') runAction('resume'); return; }
    player.playing = !player.playing;
    player.moved = true;
    if (player.playing && player.idx >= player.frames.length) seek(0);
    player.wall = performance.now();
    $('#play', panel).textContent = player.playing ? '❚❚' : '▶';
    if (player.playing) player.raf = requestAnimationFrame(tick);
  }
  function tick(now) {
    if (!player.playing) return;
    const dt = Math.min(0.5, (now - player.wall) / 1000);
    player.wall = now;
    advanceTo(st.t + dt * player.speed);
    // at the end of what is in: the end of the run, or (still loading) wait for more
    if (player.idx >= player.frames.length && !player.loading) { player.playing = false; renderTransport(); return; }
    player.raf = requestAnimationFrame(tick);
  }
  // replay: frames and events up to t, from where the player stands
  function advanceTo(t) {
    while (player.idx < player.frames.length && player.frames[player.idx].t_s <= t) {
      const last = player.idx + 1 >= player.frames.length || player.frames[player.idx + 1].t_s > t;
      showFrame(player.frames[player.idx++], true, last);
    }
    const rows = [];
    let found = false, alarmed = false;
    while (player.ev < st.events.length && st.events[player.ev].t_s <= t) {
      const e = st.events[player.ev++];
      if (e.kind === 'detection' || e.kind === 'documented') { scene.contact(e); addContact(e, false); found = true; }
      alarmed = alarms.feed(e, false, false) || alarmed;
      rows.push(e);
    }
    if (found) renderContacts();
    if (alarmed) alarms.render();
    // while a replay loads, the log waits for the end (its layout costs more than a part)
    if (player.loading) { /* renderEvents() when it is in */ } else if (rows.length > 40) renderEvents(); // many at once: the list anew
    else if (rows.length) log.append(rows);
    st.t = Math.max(st.t, Math.min(t, player.duration));
    const sc = $('#scrubber', panel);
    if (sc) sc.value = st.t;
    $('#sim-time', panel).textContent = fmtDuration(st.t);
    timeline.set(st.t, player.duration, st.lastFrame ? coverageOf(st.lastFrame) : undefined);
  }
  // the first index in list (sorted by t_s) past t
  const after = (list, t) => { let lo = 0, hi = list.length; while (lo < hi) { const m = (lo + hi) >> 1; if (list[m].t_s <= t) lo = m + 1; else hi = m; } return lo; };
  // a jump (back, or far ahead): the track up to t drawn at once, then played on from there
  function seek(t) {
    const to = after(player.frames, t);
    if (t < st.t || player.idx === 0 || to - player.idx > 30) {
      scene.clear(); resetContacts();
      const upto = player.frames.slice(0, to);
      scene.load(upto); plots.load(upto);
      player.idx = to; st.frames = Math.max(0, to - 1);
      player.ev = after(st.events, t);
      alarms.reset();
      for (let k = 0; k < player.ev; k++) {
        const e = st.events[k];
        if (e.kind === 'detection' || e.kind === 'documented') { scene.contact(e); addContact(e, false); }
        alarms.feed(e, false, false);
      }
      alarms.render();
      renderContacts();
      renderEvents();
      if (to) showFrame(player.frames[to - 1], false, true, false);
      else { st.t = 0; st.lastFrame = null; }
    }
    advanceTo(t);
    st.t = t;
  }

  // -- vehicle panel --
  function selectVehicle(v) {
    st.sel = v;
    plots.setSelected(v - 1);
    $$('#vehicle-table tr', panel).forEach((r) => r.classList.toggle('selected', r.dataset.vehicle === String(v)));
    renderVehiclePanel();
  }
  // following changes only its button: the open parts of the panel stay as they are
  function setFollow(on) {
    st.follow = on;
    const b = $('#follow', panel);
    if (b) b.textContent = on ? 'following' : 'follow';
  }
  function renderVehiclePanel() {
    const box = $('#vehicle-panel', panel);
    const v = st.sel;
    if (!v) { box.replaceChildren(); return; }
    const canCommand = st.live && st.state === 'running';
    const lastV = st.lastFrame?.vehicles.find((x) => x.id === v);
    fill(box, h('div', { class: 'card', id: 'vehicle-card' },
      h('h4', {}, h('span', { class: 'swatch', style: { background: vehicleColour(v - 1) } }), ` Vehicle ${v}${v === 1 ? ' (leader)' : ''}`,
        h('button', { class: 'small', id: 'follow', onclick: () => setFollow(!st.follow) }, st.follow ? 'following' : 'follow')),
      h('table', { class: 'kv', id: 'vehicle-vars' }),
      st.live ? [
        h('div', { class: 'toolbar write' }, h('button', { id: 'send-home', class: 'cmd', dataset: { flying: '1' }, disabled: !canCommand || (lastV && outOfWater(lastV)), onclick: () => command({ command: 'return', vehicle: v }) }, 'Send home')),
        h('details', { id: 'gains-box', class: 'write' }, h('summary', {}, 'Autopilot gains'), h('div', { id: 'gains' }, 'Loading…')),
        h('details', { id: 'teleop-box', class: 'write' }, h('summary', {}, 'Tele-operation'), teleopForm(v, canCommand)),
        h('details', { id: 'waypoints-box', class: 'write' }, h('summary', {}, 'Remaining waypoints'), waypointForm(v, canCommand))] : null));
    updateVehiclePanel();
    if (st.live) loadGains(v, canCommand);
  }
  function updateVehiclePanel() {
    const tb = $('#vehicle-vars', panel);
    if (!tb || !st.lastFrame) return;
    const f = st.lastFrame.vehicles.find((x) => x.id === st.sel);
    if (!f) return;
    const sp = (x, d, u) => (x === null || x === undefined ? '–' : `${fmt(x, d)} ${u}`);
    const spU = (x, fn, d) => (x === undefined ? '' : x === null ? '–' : fn(x, d)); // in the operator's units
    // out of the water: what was flown and what is left, not the last depth or link ages
    const rows = outOfWater(f) ? [['Mode', vehicleMode(f), ''], ['Position', fmtLatLon(f.lat, f.lon), ''], ['Battery', `${fmt(f.battery_wh, 0)} Wh`, `${fmt(f.energy_wh, 0)} Wh used`], ['Plan progress τ', fmtDuration(f.tau_s), '']] : [
      ['Mode', vehicleMode(f), ''], ['Heading', `${fmt(f.heading_deg, 1)}°`, f.heading_sp_deg !== undefined ? sp(f.heading_sp_deg, 1, '°') : ''],
      ['Depth', fmtDepth(f.depth_m, 2), spU(f.depth_sp_m, fmtDepth, 2)],
      ['Speed', fmtSpeed(f.u_mps, 2), spU(f.speed_sp_mps, fmtSpeed, 2)],
      ['Altitude', fmtDepth(f.altitude_m, 1), fmtDepth(mission.requirements.altitude_m, 1)],
      ['Pitch / roll', `${fmt(f.pitch_deg, 1)}° / ${fmt(f.roll_deg, 1)}°`, ''], ['Propeller', `${fmt(f.rpm, 0)} rpm`, ''],
      ['Rudder / stern', `${fmt(f.rudder_deg, 1)}° / ${fmt(f.stern_deg, 1)}°`, ''], ['Battery', `${fmt(f.battery_wh, 0)} Wh`, `${fmt(f.energy_wh, 0)} Wh used`],
      ['Threat', `${f.threat} (${fmt(f.threat_value, 2)})`, ''], ['Leader heard', f.leader_age_s < 0 ? 'never' : `${fmt(f.leader_age_s, 0)} s ago`, f.comm_ok ? 'link ok' : 'on its own clock'],
      ['Post heard', f.post ? `${fmt(f.post.age_s, 0)} s ago` : 'never', ''], ['Plan progress τ', fmtDuration(f.tau_s), ''],
    ];
    fill(tb, h('tr', {}, h('th', {}, ''), h('th', {}, 'value'), h('th', {}, 'set-point')), rows.map(([k, a, b]) => h('tr', {}, h('th', {}, k), h('td', {}, a), h('td', { class: 'muted' }, b))));
  }
  async function loadGains(v, canCommand) {
    const box = $('#gains', panel);
    let g;
    try { g = await get(`/api/runs/${id}/vehicles/${v}/gains`); } catch (e) { if (box) box.textContent = `Gains not available: ${e.message}`; return; }
    if (!box || st.sel !== v) return;
    const gains = g.gains || g;
    const loops = Object.keys(gains);
    fill(box, h('form', { id: 'gains-form', onsubmit: async (e) => {
      e.preventDefault();
      const out = {};
      for (const input of $$('input', e.target)) { const [loop, k] = input.name.split('.'); if (input.value !== '') { out[loop] = out[loop] || {}; out[loop][k] = Number(input.value); } }
      await command({ command: 'gains', vehicle: v, gains: out });
    } }, h('table', { class: 'gains' }, h('tr', {}, h('th', {}, 'loop'), Object.keys(gains[loops[0]] || {}).map((k) => h('th', {}, k))),
      loops.map((l) => h('tr', {}, h('th', {}, l), Object.entries(gains[l]).map(([k, x]) => h('td', {}, h('input', { type: 'number', step: 'any', min: 0, name: `${l}.${k}`, value: x, dataset: { field: `gains.${l}.${k}` } })))))),
    h('button', { type: 'submit', class: 'cmd', disabled: !canCommand }, 'Send gains')));
  }
  function teleopForm(v, canCommand) {
    const lim = st.limits || { rudder_deg: 13, stern_deg: 13, rpm: 1500 };
    const f = st.lastFrame?.vehicles.find((x) => x.id === v) || {};
    const slider = (name, label, min, max, val, unit) => h('label', { class: 'field' }, h('span', { class: 'label' }, label),
      h('input', { type: 'range', name, min, max, step: name === 'rpm' ? 10 : 0.5, value: val, oninput: (e) => { e.target.nextSibling.textContent = `${e.target.value} ${unit}`; } }), h('span', { class: 'unit' }, `${val} ${unit}`));
    return h('form', { id: 'teleop-form', onsubmit: (e) => { e.preventDefault(); const t = e.target; command({ command: 'teleop', vehicle: v, rudder_deg: Number(t.rudder.value), stern_deg: Number(t.stern.value), rpm: Number(t.rpm.value) }); } },
      h('p', { class: 'help' }, 'Manual fins and propeller: the vehicle flies them open-loop until you hand it back. Commands take the links\' delay to arrive.'),
      slider('rudder', 'Rudder', -Math.floor(lim.rudder_deg * 2) / 2, Math.floor(lim.rudder_deg * 2) / 2, Math.round(f.rudder_deg || 0), '°'),
      slider('stern', 'Stern plane', -Math.floor(lim.stern_deg * 2) / 2, Math.floor(lim.stern_deg * 2) / 2, Math.round(f.stern_deg || 0), '°'),
      slider('rpm', 'Propeller', 0, Math.floor(lim.rpm / 10) * 10, Math.min(Math.floor(lim.rpm / 10) * 10, Math.round((f.rpm || 0) / 10) * 10), 'rpm'),
      h('div', { class: 'toolbar' }, h('button', { type: 'submit', class: 'cmd', disabled: !canCommand }, 'Take control / send'), h('button', { type: 'button', class: 'cmd', disabled: !canCommand, onclick: () => command({ command: 'auto', vehicle: v }) }, 'Back to autopilot')));
  }
  function waypointForm(v, canCommand) {
    const list = h('ol', { id: 'waypoint-list' });
    const redraw = () => {
      wpLayer.clearLayers();
      fill(list, ...st.waypoints.map((w, i) => h('li', {}, `${fmt(w.lat, 5)}, ${fmt(w.lon, 5)} at `,
        h('input', { type: 'number', min: 0, step: 0.5, value: w.depth_m, class: 'narrow', dataset: { field: `waypoints[${i}].depth_m` }, onchange: (e) => { w.depth_m = Number(e.target.value); } }), ' m ',
        h('button', { class: 'small', onclick: () => { st.waypoints.splice(i, 1); redraw(); } }, '×'))));
      if (st.waypoints.length) {
        L.polyline(st.waypoints.map((w) => [w.lat, w.lon]), { color: vehicleColour(v - 1), dashArray: '5 5', weight: 2 }).addTo(wpLayer);
        st.waypoints.forEach((w, i) => {
          const mk = L.marker([w.lat, w.lon], { draggable: true, title: 'drag to move', icon: L.divIcon({ className: 'wp-icon', html: `${i + 1}`, iconSize: [18, 18] }) }).addTo(wpLayer);
          mk.on('dragend', () => { const p = mk.getLatLng(); w.lat = +p.lat.toFixed(7); w.lon = +p.lng.toFixed(7); redraw(); });
        });
      }
    };
    st.redrawWaypoints = redraw;
    setTimeout(redraw, 0);
    return h('div', {}, h('p', { class: 'help' }, 'They replace what the vehicle has left to fly; it goes home after the last one.'),
      h('div', { class: 'toolbar' },
        h('button', { id: 'wp-add', onclick: () => { st.wpMode = !st.wpMode; map.getContainer().classList.toggle('picking', st.wpMode); notice(st.wpMode ? 'Click the map to add waypoints' : 'Waypoint clicks off'); } }, 'Add on the map'),
        h('button', { id: 'wp-remaining', title: 'The corners of the legs it has left, as planned, to edit', onclick: () => { loadRemaining(v); redraw(); } }, 'Its remaining plan'),
        h('button', { onclick: () => { st.waypoints = []; redraw(); } }, 'Clear'),
        h('button', { class: 'cmd', disabled: !canCommand, onclick: async () => { if (!st.waypoints.length) return notice('Add waypoints first', 'error'); if (await command({ command: 'waypoints', vehicle: v, waypoints: st.waypoints.map((w) => ({ lon: w.lon, lat: w.lat, depth_m: w.depth_m })) })) { st.wpMode = false; map.getContainer().classList.remove('picking'); } } }, 'Send waypoints')),
      list);
  }
  // The vehicle's legs still ahead of it (plan time after its progress τ), as planned
  // before the run — changes made in the run (documentation, replans) are not in it —
  // less the way home, which the vehicle flies on its own after the last point.
  function loadRemaining(v) {
    const f = st.lastFrame?.vehicles.find((x) => x.id === v);
    const legs = plan.vehicles[v - 1]?.legs || [];
    let end = legs.length;
    while (end > 0 && legs[end - 1].kind === 'transit' && !legs[end - 1].area) end--;
    const pts = [];
    for (const leg of legs.slice(0, end)) {
      if (leg.t_end_s <= (f?.tau_s ?? 0)) continue;
      for (const [lon, lat, depth] of leg.path.slice(pts.length ? 1 : 0)) pts.push({ lon, lat, depth_m: +depth.toFixed(1) });
    }
    if (pts.length > 64) notice(`Its plan has ${pts.length} corners left: the first 64 are shown (a command takes 64)`, 'warn');
    st.waypoints = pts.slice(0, 64);
  }
  const onMapClick = (e) => {
    if (!st.wpMode || !st.sel) return;
    const f = st.lastFrame?.vehicles.find((x) => x.id === st.sel);
    st.waypoints.push({ lat: +e.latlng.lat.toFixed(7), lon: +e.latlng.lng.toFixed(7), depth_m: f ? Math.round(f.depth_m) : 10 });
    if (st.redrawWaypoints) st.redrawWaypoints();
  };
  map.on('click', onMapClick);
  // the operator's units changed (units.js): the readouts again
  const onUnits = () => { showVehicleRows(st.lastFrame); if (st.sel) updateVehiclePanel(); };
  window.addEventListener('shoal-units', onUnits);

  // -- keys --
  ctx.setKeys((e) => {
    if (e.key === ' ') { e.preventDefault(); togglePlay(); } else if (e.key === 'f' || e.key === 'F') { if (!st.sel) scene.select(1); setFollow(!st.follow); notice(st.follow ? `Following vehicle ${st.sel}` : 'Not following'); } else if (/^[1-9]$/.test(e.key) && Number(e.key) <= nv) scene.select(Number(e.key)); else if (e.key === 'Escape') { setFollow(false); st.wpMode = false; map.getContainer().classList.remove('picking'); }
  });

  // -- data --
  let ws = null, track = null;
  async function loadEvents() {
    let after = 0;
    for (let i = 0; i < 50; i++) {
      const page = await get(`/api/runs/${id}/events?after=${after}&limit=1000`);
      for (const r of page) addEvent({ ...r.body, vehicle: r.vehicle ?? r.body.vehicle }, false);
      if (page.length < 1000) break;
      after = page[page.length - 1].seq;
    }
    renderEvents();
  }
  if (st.live) {
    let lastT = -1;
    const seenSeq = new Set();
    ws = new Telemetry(ctx.config, (m) => {
      if (m.type === 'frame' && m.run === id) { if (m.t_s > lastT) { lastT = m.t_s; showFrame(m, true, false); live.frame = true; schedulePaint(); } } else if (m.type === 'event' && m.run === id) { if (!seenSeq.has(m.seq)) { seenSeq.add(m.seq); addEvent(m); } } else if (m.type === 'status' && m.run === id) { setState(m.state); } else if (m.type === 'summary' && m.run === id) { showSummary(m.summary); }
    }, (s) => ctx.setWsState(s));
    // what happened before we came: the stored track, then the live frames after it
    try {
      track = loadTrack(id, 0);
      const frames = await track;
      if (frames.length) {
        scene.load(frames); plots.load(frames); st.frames = frames.length - 1;
        showFrame(frames[frames.length - 1], false, true, false);
        lastT = frames[frames.length - 1].t_s;
      }
      const evs = await get(`/api/runs/${id}/events?after=0&limit=1000`);
      for (const r of evs) if (!seenSeq.has(r.seq)) { seenSeq.add(r.seq); addEvent({ ...r.body }, false); }
      renderEvents();
    } catch (e) { notice(e.message, 'error'); }
    ws.subscribe({ run: id });
    setState(run.state);
  } else {
    panel.querySelector('.clock').append(h('span', { id: 'loading', class: 'muted' }, ' · loading the stored track…'));
    // not awaited: the screen is ready at once and fills in as the track comes
    (async () => { try {
      // the track parsed off the page's thread (track.js), drawn part by part as it
      // comes, in time order; the view follows the loaded end until the operator takes
      // the scrubber or plays
      const take = (frames) => {
        if (!frames.length) return;
        for (const f of frames) player.frames.push(f);
        player.duration = player.frames[player.frames.length - 1].t_s;
        const sc = $('#scrubber', panel);
        if (sc) sc.max = Math.max(1, player.duration);
        if (!player.playing && !player.moved) advanceTo(player.duration);
      };
      // parts for up to PUMP_MS per task: the page answers between tasks, and each task
      // that changes the view costs a frame of the page (layout, paint, commit)
      const PUMP_MS = 30;
      const pending = [];
      let pumping = false, evReady = false, trackDone = false, finish;
      const finished = new Promise((res) => { finish = res; });
      const pump = () => {
        if (left) return;
        if (!evReady || !pending.length) { pumping = false; if (evReady && trackDone) finish(); return; }
        const t0 = performance.now();
        do take(pending.shift()); while (pending.length && performance.now() - t0 < PUMP_MS);
        setTimeout(pump, 0);
      };
      const queue = (frames) => { pending.push(frames); if (!pumping) { pumping = true; setTimeout(pump, 0); } };
      player.loading = true;
      setState(run.state);
      showSummary(run.summary);
      track = loadTrack(id, run.summary?.duration_s || 0, nv, (frames, n) => {
        const l = $('#loading', panel); if (l) l.textContent = ` · loading ${n} rows…`;
        queue(frames);
      });
      const evs = loadEvents();
      await evs;
      setState(run.state); // the outcome reads the events (an abort)
      evReady = true; // with the events in, the parts so far, then each as it comes
      queue([]);
      await track;
      trackDone = true;
      queue([]);
      await finished;
      player.loading = false;
      scene.flush(); // the whole track drawn now, not at the next FLUSH_MS
      renderEvents();
      const l = $('#loading', panel); if (l) l.remove();
      if (run.summary) $('#coverage', panel).textContent = `${fmt(100 * run.summary.coverage_fraction, 1)} % at the end`;
      panel.dataset.track = 'loaded';
    } catch (e) { if (!left) notice(e.message, 'error'); } })();
  }

  return () => {
    left = true;
    delete ctx.run;
    delete panel.dataset.track;
    player.playing = false; cancelAnimationFrame(player.raf);
    if (ws) ws.close();
    if (track) track.cancel();
    map.off('click', onMapClick);
    map.off('dragstart', touch);
    map.getContainer().removeEventListener('wheel', touch);
    map.getContainer().classList.remove('picking');
    // the toggles first: the layers going with the screen are not the operator's choice
    map.off('overlayadd overlayremove', onOverlay); layerCtl.remove();
    plots.destroy(); scene.destroy(); base.remove(); wpLayer.remove(); legs.remove(); gapLayer.remove();
    window.removeEventListener('shoal-units', onUnits);
    bottom.hidden = true; bottom.replaceChildren();
    ctx.setKeys(null);
  };
}
