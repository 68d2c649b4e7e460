// plan.js — the Plan screen: what the global planner made of a mission revision. Lanes
// per vehicle in their colours with the sweep direction, transits dashed, turns thin,
// camera documentation dotted; the summary (duration, lengths, energy per vehicle
// against the budget, pod per area, warnings, feasibility beside whether the requirements
// are met, the keep-outs' clearance and what they take of each area, the proposed fix); the
// exports the server writes; the upload of a vehicle's plan to a real vehicle over MAVLink;
// the form that starts a simulated run of the plan, and the one that rehearses it over
// many seeds (rehearsal.js).
/* global L */
import { get, post, withToken, authHeaders, Telemetry } from './api.js';
import { h, fill, $, fmt, fmtDuration, km, notice } from './ui.js';
import { vehicleColour, arrowIcon, bearingDeg } from './map.js';
import { rehearsalPanel } from './rehearsal.js';

// the areas whose pod as laid falls short of the required, for the badge
const shortAreas = (s) => (s.areas || []).filter((a) => a.pod_shortfall > 0).map((a) => a.name).join(', ');
// an area in m² or km², as operators read them
const m2 = (x) => (!(x > 0) ? '0' : x >= 1e5 ? `${fmt(x / 1e6, 2)} km²` : `${fmt(x, 0)} m²`);

export function drawMission(layer, mission) {
  L.geoJSON(mission.areas, { style: { color: '#1565c0', weight: 2, fillOpacity: 0.06 }, interactive: false }).addTo(layer);
  if (mission.exclusions) L.geoJSON(mission.exclusions, { style: { color: '#c62828', weight: 2, dashArray: '6 4', fillOpacity: 0.12 }, interactive: false }).addTo(layer);
  if (mission.launch) {
    L.marker([mission.launch.lat, mission.launch.lon], { interactive: false, icon: L.divIcon({ className: 'launch-icon', html: '⚓', iconSize: [24, 24], iconAnchor: [12, 12] }) }).addTo(layer);
  }
}

const legStyle = (kind, c, faint) => ({
  lane: { color: c, weight: 3, opacity: faint ? 0.35 : 0.9 },
  transit: { color: c, weight: 2, dashArray: '8 6', opacity: faint ? 0.3 : 0.8 },
  turn: { color: c, weight: 1.2, opacity: faint ? 0.25 : 0.6 },
  document: { color: '#111', weight: 2, dashArray: '2 4', opacity: 0.9 },
}[kind] || { color: c, weight: 1 });
// The legs of a plan as map layers, one group per vehicle (so each can be hidden).
export function drawLegs(plan, opts = {}) {
  const groups = [];
  for (const v of plan.vehicles) {
    const c = vehicleColour(v.id);
    const g = L.featureGroup();
    let lane = 0;
    if (opts.faint) {
      // no tooltips: one multi-line per kind, not a layer per leg (a large plan has
      // thousands of legs, each a layer to project and draw)
      const byKind = new Map();
      for (const leg of v.legs) {
        if (!byKind.has(leg.kind)) byKind.set(leg.kind, []);
        byKind.get(leg.kind).push(leg.path.map((p) => [p[1], p[0]]));
      }
      for (const [kind, lines] of byKind) g.addLayer(L.polyline(lines, { ...legStyle(kind, c, true), interactive: false, renderer: opts.renderer }));
      groups.push(g);
      continue;
    }
    for (const leg of v.legs) {
      const ll = leg.path.map((p) => [p[1], p[0]]);
      const line = L.polyline(ll, { ...legStyle(leg.kind, c, false), interactive: true, renderer: opts.renderer });
      line.bindTooltip(`vehicle ${v.id + 1} · ${leg.kind}${leg.area ? ` in ${leg.area}` : ''} · ${fmt(leg.length_m, 0)} m · ${fmtDuration(leg.t_start_s)}–${fmtDuration(leg.t_end_s)}`, { sticky: true });
      g.addLayer(line);
      if (leg.kind === 'lane' && leg.path.length >= 2 && lane++ % 2 === 0) {
        const a = leg.path[0], b = leg.path[leg.path.length - 1];
        const mid = [(a[1] + b[1]) / 2, (a[0] + b[0]) / 2];
        g.addLayer(L.marker(mid, { interactive: false, keyboard: false, icon: arrowIcon(c, bearingDeg(a, b)) }));
      }
    }
    groups.push(g);
  }
  return groups;
}

// The comms windows of a plan (issue 22): when the buoy over the leader reaches the
// post by radio, each node's TDMA slot, and the sub-groups — a member beyond the
// leader's modem range at times and the member relaying for it — with the re-forming
// the planner did or offered.
function commsWindows(c, duration) {
  const windows = c.post_windows || [];
  const subs = c.sub_groups || [];
  const rf = c.reform;
  return h('div', { id: 'plan-comms-windows' },
    h('h4', {}, 'Comms windows'),
    h('table', { class: 'list', id: 'plan-radio-windows' },
      c.buoy === false
        ? h('tr', {}, h('th', { title: 'No relay buoy: the leader surfaces every report interval within the radio\'s range of the post, reports the group as it last heard it and takes the post\'s commands' }, 'Leader up to report, from'), h('th', {}, 'to'), h('th', {}, 'length'))
        : h('tr', {}, h('th', { title: 'The buoy keeps station over the leader and relays to the post by radio while within its range' }, 'Buoy to post, from'), h('th', {}, 'to'), h('th', {}, 'length')),
      windows.length ? windows.map((w) => h('tr', {}, h('td', { class: 'num' }, fmtDuration(w.from_s)), h('td', { class: 'num' }, fmtDuration(w.to_s)), h('td', { class: 'num' }, fmtDuration(w.to_s - w.from_s))))
        : h('tr', {}, h('td', { colspan: 3, class: 'bad' }, `no window: the post hears nothing for ${fmtDuration(duration)}`))),
    h('p', { class: 'muted', id: 'plan-slots' }, `TDMA cycle ${fmt(c.cycle_s, 0)} s: `
      + (c.slots || []).map((sl) => `${sl.node === 'buoy' ? (c.buoy === false ? 'buoy (none: unused)' : 'buoy') : `vehicle ${sl.number}`} at ${fmt(sl.start_s, 0)} s`).join(', ')),
    subs.length ? h('table', { class: 'list', id: 'plan-subgroups' },
      h('tr', {}, h('th', {}, 'Vehicle'), h('th', { title: 'The member that sends its statuses on to the leader and the leader\'s plan changes on to it' }, 'Relay'),
        h('th', {}, 'Beyond the leader'), h('th', {}, 'Widest from the relay'), h('th', { title: 'Beyond the leader and the relay both' }, 'Out of reach')),
      subs.map((g) => h('tr', {}, h('td', { class: 'num' }, g.vehicle), h('td', { class: 'num', title: (g.relays || []).length > 1 ? `relays by the stretch of the plan: vehicles ${g.relays.join(', ')}` : '' }, g.relay === null ? '–' : `${g.relay}${(g.relays || []).length > 1 ? ` (+${g.relays.length - 1} by stretch)` : ''}`), h('td', { class: 'num' }, fmtDuration(g.beyond_leader_s)),
        h('td', { class: 'num' }, g.widest_from_relay_m === null ? '–' : `${fmt(g.widest_from_relay_m, 0)} m`),
        h('td', { class: `num${g.unreached_s > 0 ? ' bad' : ''}` }, g.unreached_s > 0 ? fmtDuration(g.unreached_s) : 'none'))))
      : h('p', { class: 'muted', id: 'plan-subgroups-none' }, `every member within ${fmt(c.range_m, 0)} m of the leader: one group, no relay`),
    rf ? h('p', { id: 'plan-reform', class: rf.taken ? '' : 'warn' }, rf.taken
      ? `Re-formed to work in ${fmt(rf.tile_m, 0)} m tiles: ${fmt(rf.before_lead_spread_m, 0)} → ${fmt(c.lead_spread_m, 0)} m from the leader, ${fmtDuration(rf.before_unreached_s)} → ${fmtDuration(c.unreached_s)} out of reach, ${fmtDuration(rf.before_duration_s)} → ${fmtDuration(rf.tiled_duration_s)}`
      : `Not re-formed: ${fmt(rf.tile_m, 0)} m tiles would bring it to ${fmt(rf.tiled_lead_spread_m, 0)} m and ${fmtDuration(rf.tiled_unreached_s)} out of reach but need ${fmt(rf.tiled_energy_wh, 0)} Wh and ${fmtDuration(rf.tiled_duration_s)}`) : null);
}

// The QGroundControl export: one vehicle's .plan (vehicles 1..N, 1 the leader, as the
// server numbers them) or every vehicle's in a zip; one link, its target chosen beside it.
function qgcExport(id, n) {
  const target = (v) => (v === 'all'
    ? { href: withToken(`/api/plans/${id}/export?format=qgc&vehicle=all`), download: `plan-${id}-qgc.zip` }
    : { href: withToken(`/api/plans/${id}/export?format=qgc&vehicle=${v}`), download: `plan-${id}-vehicle-${v}.plan` });
  const link = h('a', { class: 'button', ...target('all') }, 'QGC .plan');
  const pick = h('select', { title: 'Which vehicle\'s QGroundControl plan', onchange: (e) => Object.assign(link, target(e.target.value)) },
    h('option', { value: 'all' }, 'every vehicle (zip)'),
    Array.from({ length: n }, (_, i) => h('option', { value: String(i + 1) }, `vehicle ${i + 1}${i === 0 ? ' (leader)' : ''}`)));
  return h('span', { class: 'qgc-export' }, link, pick);
}

// "Upload to vehicle" (issue 20): one vehicle's plan and the keep-outs as a fence sent by
// shoald over the MAVLink mission protocol to a system it hears (--mavlink-udp). The
// server answers when the vehicle has accepted or refused (or after 10 s with "running":
// then the upload's events on the vehicle's relay stream carry it on); the vehicle's
// answer — MAV_MISSION_ACCEPTED or its refusal — is shown as it said it.
function vehicleUpload(ctx, id, n) {
  const out = h('div', { id: 'upload-state', class: 'help', role: 'status' });
  let ws = null;
  const show = (a) => {
    const pct = a.total ? Math.round((100 * a.sent) / a.total) : 0;
    out.className = a.state === 'accepted' ? 'ok' : a.state === 'failed' ? 'error' : 'help';
    out.textContent = `${a.vehicle}: ${a.state} · ${a.phase} · ${a.sent}/${a.total} items (${pct} %)${a.retries ? ` · ${a.retries} retries` : ''}${a.result ? ` · ${a.result}` : ''} — ${a.message}`;
    if (a.state !== 'running' && ws) { ws.close(); ws = null; }
  };
  async function send(e) {
    e.preventDefault();
    const f = e.target;
    const body = { vehicle: Number(f.vehicle.value), target: { sysid: Number(f.sysid.value), compid: Number(f.compid.value) } };
    out.className = 'help';
    out.textContent = 'sending…';
    let r, a;
    try {
      r = await fetch(`/api/plans/${id}/upload`, { method: 'POST', headers: authHeaders({ 'Content-Type': 'application/json' }), body: JSON.stringify(body) });
      a = await r.json();
    } catch (err) { out.className = 'error'; out.textContent = `the server did not answer (${err.message})`; return; }
    if (a.error) { out.className = 'error'; out.textContent = a.error.message; return; }
    show(a);
    if (a.state === 'running') {
      ws = new Telemetry(ctx.config, (m) => { if (m.type === 'event' && m.kind === 'upload' && m.upload === a.upload) show(m); }, () => {});
      ws.subscribe({ relay: a.vehicle });
    }
  }
  const form = h('form', { id: 'upload-form', class: 'card write', onsubmit: send },
    h('div', { class: 'row' },
      h('label', { class: 'field' }, h('span', { class: 'label' }, 'Plan of'), h('select', { name: 'vehicle' }, Array.from({ length: n }, (_, i) => h('option', { value: String(i + 1) }, `vehicle ${i + 1}${i === 0 ? ' (leader)' : ''}`)))),
      h('label', { class: 'field' }, h('span', { class: 'label' }, 'System id'), h('input', { name: 'sysid', type: 'number', min: 1, max: 255, step: 1, value: 1 })),
      h('label', { class: 'field' }, h('span', { class: 'label' }, 'Component'), h('input', { name: 'compid', type: 'number', min: 0, max: 255, step: 1, value: 1 }))),
    h('button', { class: 'primary', type: 'submit', id: 'upload-vehicle' }, 'Upload to vehicle'), out);
  return { form, stop: () => { if (ws) ws.close(); } };
}

export async function enterPlan(ctx, params) {
  const { map, panel } = ctx;
  ctx.setMapMode('plain');
  const id = Number(params.id);
  const layer = L.featureGroup().addTo(map);
  let p;
  try { p = await get(`/api/plans/${id}`); } catch (e) { fill(panel, h('h2', {}, `Plan ${id}`), h('p', { class: 'error' }, e.message)); return () => layer.remove(); }
  const plan = p.plan, s = plan.summary, m = plan.mission;
  drawMission(layer, m);
  const groups = drawLegs(plan);
  groups.forEach((g) => g.addTo(layer));
  // the GNSS surfacings the navigation budget asks for, and without the buoy the
  // leader's surfacings to report to the post by radio: where and when
  for (const f of s.navigation?.fix_schedule || []) {
    const radio = f.reason === 'radio';
    L.circleMarker([f.lat, f.lon], { radius: 4, color: radio ? '#00838f' : '#6a1b9a', weight: 2, fillOpacity: 0.6, className: radio ? 'fix-surfacing radio-surfacing' : 'fix-surfacing' })
      .bindTooltip(`vehicle ${f.vehicle}: surface ${radio ? 'to report to the post by radio (and a GNSS fix)' : 'for a GNSS fix'} at ${fmtDuration(f.t_s)} (from ${fmt(f.depth_m, 0)} m; ${fmt(f.cost_s, 0)} s, ${fmt(f.cost_wh, 1)} Wh)`).addTo(layer);
  }
  if (layer.getBounds().isValid()) map.fitBounds(layer.getBounds().pad(0.08));

  const upload = vehicleUpload(ctx, id, (plan.vehicles || []).length);
  const budget = s.energy_budget_wh;
  const energyRows = (s.energy_wh || []).map((e, i) => h('tr', {},
    h('td', {}, h('label', {}, h('input', { type: 'checkbox', checked: true, onchange: (ev) => (ev.target.checked ? groups[i].addTo(layer) : groups[i].remove()) }),
      h('span', { class: 'swatch', style: { background: vehicleColour(i) } }), ` ${i + 1}${i === 0 ? ' (leader)' : ''}`)),
    h('td', {}, h('div', { class: `bar${e > budget ? ' over' : ''}` }, h('div', { style: { width: `${Math.min(100, (100 * e) / (budget || 1))}%` } }))),
    h('td', { class: 'num' }, `${fmt(e, 0)} Wh`)));
  const fix = s.proposed_fix;
  fill(panel,
    h('h2', {}, `Plan ${id}`, h('span', { class: `badge ${s.feasible ? 'ok' : 'bad'}`, id: 'feasible', title: 'Can be flown as laid: energy, duration, currents and keep-outs' }, s.feasible ? 'feasible' : 'not feasible'),
      // as prominent as feasibility: a plan can be flyable and still fall short of the pod
      s.meets_requirements === undefined ? null : h('span', { class: `badge ${s.meets_requirements ? 'ok' : 'warn'}`, id: 'meets', title: 'Every area\'s pod as laid reaches the required pod' },
        s.meets_requirements ? 'meets the requirements' : `short of the requirements${shortAreas(s) ? ` in ${shortAreas(s)}` : ''}`)),
    h('p', { class: 'muted' }, h('a', { href: `#/missions/${p.mission_id}` }, m.name), ` · revision ${p.revision} · ${p.created_at.replace('T', ' ').slice(0, 16)}`),
    s.warnings?.length ? h('div', { class: 'error-box warn' }, h('strong', {}, 'Warnings'), h('ul', {}, s.warnings.map((w) => h('li', {}, w)))) : null,
    fix ? h('div', { class: 'card', id: 'proposed-fix' }, h('h4', {}, 'Proposed fix'), h('ul', {},
      fix.vehicles ? h('li', {}, `fly it with ${fix.vehicles} vehicles`) : null,
      fix.shortfall_wh ? h('li', {}, `or find ${fmt(fix.shortfall_wh, 0)} Wh more per busiest vehicle`) : null,
      fix.shortfall_s ? h('li', {}, `or allow ${fmtDuration(fix.shortfall_s)} more time`) : null,
      fix.drop_lowest_priority_areas ? h('li', {}, `or drop: ${[].concat(fix.drop_lowest_priority_areas).join(', ')}`) : null,
      fix.pod ? h('li', {}, `or accept a probability of detection of ${fix.pod}`) : null)) : null,
    h('table', { class: 'kv', id: 'plan-summary' },
      h('tr', {}, h('th', {}, 'Duration'), h('td', {}, fmtDuration(s.duration_s))),
      h('tr', {}, h('th', {}, 'Survey lanes'), h('td', {}, `${km(s.coverage_length_m)} km`)),
      h('tr', {}, h('th', {}, 'Transits'), h('td', {}, `${km(s.transit_length_m)} km`)),
      h('tr', {}, h('th', {}, 'Turns'), h('td', {}, `${s.turns} (radius ${fmt(s.turn_radius_m, 1)} m)`)),
      h('tr', {}, h('th', {}, 'Sweep width'), h('td', {}, `${fmt(s.sweep_width_m, 1)} m`)),
      s.clearance_m === undefined ? null : h('tr', { id: 'plan-keepouts' }, h('th', {}, 'Keep-outs'), h('td', { class: s.keepout_m > 0 ? 'bad' : '' },
        `clearance ${fmt(s.clearance_m, 1)} m · ${s.keepout_m > 0 ? `${fmt(s.keepout_m, 0)} m of ${s.keepout_legs} legs within it` : 'no leg within it'}`)),
      s.navigation ? h('tr', { id: 'plan-navigation' }, h('th', { title: 'The navigation error predicted along the legs (2σ) against the budget: the buoy\'s USBL fixes while in modem range, GNSS surfacings where it cannot reach' }, 'Navigation'),
        h('td', { class: s.navigation.within_budget ? '' : 'bad' }, `${fmt(s.navigation.predicted_max_m, 1)} m at worst (2σ), ${fmt(s.navigation.predicted_rms_m, 1)} m rms · budget ${fmt(s.navigation.budget_m, 1)} m · USBL reach ${fmt(100 * s.navigation.usbl_share, 0)} % of the time`
          + (s.navigation.surfacings ? ` · ${s.navigation.surfacings} GNSS surfacings (${fmtDuration(s.navigation.surfacing_s)}, ${fmt(s.navigation.surfacing_wh, 0)} Wh)` : ''))) : null,
      s.comms ? h('tr', { id: 'plan-comms' }, h('th', { title: 'The acoustic TDMA slot from the largest message, the bitrate and the delay to the modem\'s reach; the group\'s widest spread against that reach (the modem\'s setting or what the water allows); the windows in which the buoy over the leader reaches the post by radio' }, 'Comms'),
        h('td', { class: s.comms.beyond_range ? 'bad' : '' }, `TDMA slot ${fmt(s.comms.slot_s, 1)} s (${fmt(s.comms.slot_min_s, 2)} s needed), cycle ${fmt(s.comms.cycle_s, 0)} s · widest ${fmt(s.comms.worst_range_m, 0)} m of ${fmt(s.comms.range_m, 0)} m modem reach`
          + (s.comms.lead_spread_m === undefined ? '' : ` (${fmt(s.comms.lead_spread_m, 0)} m from the leader${(s.comms.sub_groups || []).some((g) => g.relay) ? `, ${s.comms.sub_groups.filter((g) => g.relay).length} relayed` : ''})`)
          + ` · post reached ${fmt(100 * s.comms.post_window_share, 0)} % of the leader's time`
          + ((s.comms.post_windows || []).length ? ` (${s.comms.post_windows.slice(0, 4).map((w) => `${fmtDuration(w.from_s)}–${fmtDuration(w.to_s)}`).join(', ')}${s.comms.post_windows.length > 4 ? ', …' : ''})` : '')
          + ` · ${fmt(100 * s.comms.loss_expected, 1)} % of messages lost`)) : null,
      s.documentation_m ? h('tr', {}, h('th', {}, 'Documentation'), h('td', {}, `${km(s.documentation_m)} km, ${fmtDuration(s.documentation_s)}`)) : null,
      h('tr', {}, h('th', {}, 'P(all found)'), h('td', {}, fmt(s.p_all_found, 3))),
      h('tr', {}, h('th', {}, 'Expected detections'), h('td', {}, fmt(s.expected_detections, 2)))),
    s.comms ? commsWindows(s.comms, s.duration_s) : null,
    s.comms?.picture_age_by_phase?.length ? h('h4', {}, 'Operator\'s picture') : null,
    s.comms?.picture_age_by_phase?.length ? h('table', { class: 'list', id: 'plan-picture' }, h('tr', {}, h('th', {}, 'Phase'), h('th', {}, 'Vehicle-hours'), h('th', { title: 'How old the post\'s last status of a vehicle is, on average: half a TDMA cycle, the delay and the losses within reach; the clock out of it' }, 'Picture age')),
      s.comms.picture_age_by_phase.map((f) => h('tr', {}, h('td', {}, f.phase === 'survey' ? `survey ${f.name}` : f.name), h('td', { class: 'num' }, fmt(f.vehicle_h, 1)),
        h('td', { class: `num${f.picture_age_s > 10 * s.comms.cycle_s ? ' warn' : ''}` }, f.picture_age_s < 120 ? `${fmt(f.picture_age_s, 1)} s` : fmtDuration(f.picture_age_s))))) : null,
    h('h4', {}, `Energy per vehicle (budget ${fmt(budget, 0)} Wh after the reserve)`),
    h('table', { class: 'energy' }, energyRows),
    h('h4', {}, 'Areas'),
    h('table', { class: 'list', id: 'plan-areas' }, h('tr', {}, h('th', {}, 'Area'), h('th', {}, 'Lanes'), h('th', {}, 'Spacing'), h('th', {}, 'Sweep'), h('th', {}, 'pod'), h('th', { title: 'Within a keep-out\'s clearance / outside, but reached by no lane' }, 'kept out / unreached'),
        h('th', { title: 'The side-scan range per side the water allows here (sound-speed profile, absorption, bottom, sea state) and what limits it' }, 'Sonar range'),
        h('th', { title: 'The navigation error predicted here (2σ across the track) against what the overlap of neighbouring swaths absorbs; where no surfacing is allowed and the fixes are scarce the lanes are laid closer' }, 'Nav error / overlap')),
      (s.areas || []).map((a) => h('tr', {}, h('td', {}, a.name), h('td', { class: 'num' }, a.lanes), h('td', { class: 'num' }, `${fmt(a.line_spacing_m, 1)} m`),
        h('td', { class: 'num' }, `${fmt(a.sweep_angle_deg, 0)}°`), h('td', { class: `num${a.pod_shortfall > 0 ? ' bad' : ''}`, title: (a.objects || []).map((o) => `${o.class}: ${o.pod}`).join(', ') + (a.pod_shortfall > 0 ? ` · ${fmt(a.pod_shortfall, 3)} short of the required pod` : '') }, fmt(a.pod_expected, 3)),
        h('td', { class: 'num' }, a.keepout_m2 === undefined ? '–' : `${m2(a.keepout_m2)} / ${m2(a.unreached_m2)}`),
        h('td', { class: `num sonar-range${a.sonar && a.sonar.planned_with_m < (m.requirements?.range_m ?? Infinity) ? ' warn' : ''}`, title: a.sonar ? `absorption ${fmt(a.sonar.absorption_db_km, 0)} dB/km · acoustic ${a.sonar.acoustic_range_m === null ? 'beyond 2 km' : `${fmt(a.sonar.acoustic_range_m, 1)} m`} · rays reach ${a.sonar.geometric_range_m === null ? 'every range' : `${fmt(a.sonar.geometric_range_m, 0)} m`} · planned with ${fmt(a.sonar.planned_with_m, 1)} m` : '' },
          a.sonar ? `${fmt(a.sonar.range_m, 1)} m · ${a.sonar.limited_by}` : '–'),
        h('td', { class: `num nav-overlap${a.navigation && a.navigation.predicted_max_m > a.navigation.overlap_absorbs_m + 0.25 ? ' bad' : ''}`, title: a.navigation?.widened_by_m > 0 ? `lanes laid ${fmt(2 * a.navigation.widened_by_m, 1)} m closer for the predicted error (no surfacing allowed)` : '' },
          a.navigation ? `${fmt(a.navigation.predicted_max_m, 1)} m / ${fmt(a.navigation.overlap_absorbs_m, 1)} m${a.navigation.widened_by_m > 0 ? ` · widened ${fmt(2 * a.navigation.widened_by_m, 1)} m` : ''}` : '–')))),
    h('h4', {}, 'Export'),
    h('div', { class: 'toolbar' }, ['geojson', 'kml', 'csv'].map((f) => h('a', { class: 'button', href: withToken(`/api/plans/${id}/export?format=${f}`), download: `plan-${id}.${f}` }, f.toUpperCase())),
      qgcExport(id, (plan.vehicles || []).length)),
    h('div', { class: 'toolbar' }, h('button', { id: 'replan', class: 'write', title: 'Run the planners again on the mission as it is now', onclick: replan }, 'Plan the current revision again'),
      h('a', { class: 'button', href: `#/missions/${p.mission_id}` }, 'Edit the mission')),
    h('h4', {}, 'Real vehicle (MAVLink)'), upload.form,
    h('h4', {}, 'Simulated run'),
    h('form', { id: 'run-form', class: 'card write', onsubmit: (e) => { e.preventDefault(); startRun(); } },
      h('div', { class: 'row' },
        h('label', { class: 'field' }, h('span', { class: 'label' }, 'Seed'), h('input', { name: 'seed', type: 'number', min: 0, step: 1, value: 1, dataset: { field: 'seed' } }), h('span', { class: 'field-error' })),
        h('label', { class: 'field' }, h('span', { class: 'label' }, 'Time scale'), h('input', { name: 'time_scale', type: 'number', min: 0, step: 'any', value: 60, dataset: { field: 'time_scale' } }), h('span', { class: 'unit' }, '× real time (0: flat out)'), h('span', { class: 'field-error' })),
        h('label', { class: 'field' }, h('span', { class: 'label' }, 'Frames'), h('input', { name: 'rate_hz', type: 'number', min: 0, step: 'any', value: 4, dataset: { field: 'rate_hz' } }), h('span', { class: 'unit' }, 'per s'), h('span', { class: 'field-error' }))),
      h('label', { class: 'field wide' }, h('span', { class: 'label' }, 'Faults'), h('input', { name: 'faults', type: 'text', placeholder: 'e.g. thruster:2@1800, comms:1@600 (kind thruster|comms|nav|battery : vehicle @ s)', dataset: { field: 'faults' } }), h('span', { class: 'field-error' })),
      h('button', { class: 'primary', type: 'submit', id: 'start-run' }, 'Start run ▶')),
    h('h4', {}, 'Runs of this plan'), h('div', { id: 'plan-runs' }, '…'),
    h('h4', {}, 'Rehearsal: many seeds'), rehearsalPanel(id));

  async function replan() {
    try { const r = await post(`/api/missions/${p.mission_id}/plans`); location.hash = `#/plans/${r.id}`; } catch (e) { notice(e.message, 'error'); }
  }
  async function startRun() {
    const f = $('#run-form', panel);
    const body = { seed: Number(f.seed.value), time_scale: Number(f.time_scale.value), rate_hz: Number(f.rate_hz.value) };
    if (f.faults.value.trim()) body.faults = f.faults.value.replace(/\s+/g, '');
    f.querySelectorAll('.field-error').forEach((x) => { x.textContent = ''; });
    try {
      const r = await post(`/api/plans/${id}/runs`, body);
      location.hash = `#/runs/${r.id}`;
    } catch (e) {
      const slot = e.field && f.querySelector(`[data-field="${e.field}"]`);
      if (slot) { slot.classList.add('invalid'); slot.parentElement.querySelector('.field-error').textContent = e.message; } else notice(e.message, 'error');
    }
  }
  get('/api/runs?limit=200').then((r) => {
    const mine = r.runs.filter((x) => x.plan_id === id);
    fill($('#plan-runs', panel), mine.length ? h('ul', {}, mine.map((x) => h('li', {}, h('a', { href: `#/runs/${x.id}` }, `run ${x.id}`), ` · seed ${x.seed} · ${x.state}`))) : h('p', { class: 'help' }, 'None yet.'));
  }).catch(() => {});
  return () => { upload.stop(); layer.remove(); };
}
