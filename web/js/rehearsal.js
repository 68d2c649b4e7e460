// rehearsal.js — rehearsals on the post (issue 25): the plan screen's Rehearse form and
// the list of the plan's rehearsals; the rehearsal screen (#/rehearsals/ID) with its
// progress and ETA as the server streams them (websocket topic "rehearsal:ID", a poll
// beside it in case the socket is down), Stop, and once finished the figures of the
// batch — histograms of pod achieved, duration, energy per vehicle and navigation
// error with the plan's figure marked, the pod measured against the planned in words,
// and the seeds that did not finish, lost a vehicle or collided, each one click from its
// replay.
import { get, post, Telemetry } from './api.js';
import { h, fill, $, fmt, fmtDuration, notice } from './ui.js';

const FINAL = ['finished', 'stopped', 'failed', 'interrupted'];

// The form and the list under a plan (plan.js puts it on the plan screen).
export function rehearsalPanel(planId) {
  const list = h('div', { id: 'plan-rehearsals' }, '…');
  const form = h('form', { id: 'rehearse-form', class: 'card write', onsubmit: (e) => { e.preventDefault(); start(); } },
    h('div', { class: 'row' },
      h('label', { class: 'field' }, h('span', { class: 'label' }, 'Runs'), h('input', { name: 'runs', type: 'number', min: 1, max: 10000, step: 1, value: 50, dataset: { field: 'runs' } }), h('span', { class: 'unit' }, 'seeds'), h('span', { class: 'field-error' })),
      h('label', { class: 'field' }, h('span', { class: 'label' }, 'First seed'), h('input', { name: 'first_seed', type: 'number', min: 0, step: 1, value: 1, dataset: { field: 'first_seed' } }), h('span', { class: 'field-error' }))),
    h('label', { class: 'field wide' }, h('span', { class: 'label' }, 'Faults'), h('input', { name: 'faults', type: 'text', placeholder: 'in every seed, e.g. comms:1@600', dataset: { field: 'faults' } }), h('span', { class: 'field-error' })),
    h('button', { class: 'primary', type: 'submit', id: 'rehearse' }, 'Rehearse'),
    h('p', { class: 'help' }, 'Flies the plan once per seed on the server (at a lower priority than live runs) and compares what the runs achieved with what the plan promised.'));
  async function start() {
    const f = form;
    const body = { runs: Number(f.runs.value), first_seed: Number(f.first_seed.value) };
    if (f.faults.value.trim()) body.faults = f.faults.value.replace(/\s+/g, '');
    f.querySelectorAll('.field-error').forEach((x) => { x.textContent = ''; });
    try {
      const r = await post(`/api/plans/${planId}/rehearsals`, body);
      location.hash = `#/rehearsals/${r.id}`;
    } catch (e) {
      const slot = e.field && f.querySelector(`[data-field="${e.field}"]`);
      if (slot) slot.parentElement.querySelector('.field-error').textContent = e.message; else notice(e.message, 'error');
    }
  }
  get(`/api/plans/${planId}/rehearsals?limit=50`).then((r) => {
    fill(list, r.rehearsals.length ? h('ul', {}, r.rehearsals.map((x) => h('li', {}, h('a', { href: `#/rehearsals/${x.id}` }, `rehearsal ${x.id}`),
      ` · ${x.runs} seeds from ${x.first_seed} · ${x.state}${x.state === 'running' ? ` (${x.done} done)` : ''}`))) : h('p', { class: 'help' }, 'None yet.'));
  }).catch(() => fill(list, ''));
  return h('div', {}, form, list);
}

// Equal-width bins (Sturges) of the finite values; the plan's figure a red line.
function histogram(title, unit, values, planned, digits = 1) {
  const W = 300, H = 130, L = 36, B = 28;
  const canvas = h('canvas', { width: W, height: H, class: 'histogram' });
  const v = values.filter((x) => Number.isFinite(x));
  const box = h('figure', { class: 'hist card', dataset: { n: String(v.length) } }, h('figcaption', {}, title), canvas,
    h('p', { class: 'help' }, v.length ? `${v.length} values · mean ${fmt(v.reduce((a, b) => a + b, 0) / v.length, digits)} ${unit}${Number.isFinite(planned) ? ` · planned ${fmt(planned, digits)} ${unit}` : ' · no planned figure'}` : 'no values'));
  if (!v.length) return box;
  let lo = Math.min(...v), hi = Math.max(...v);
  if (Number.isFinite(planned)) { lo = Math.min(lo, planned); hi = Math.max(hi, planned); }
  if (hi - lo < 1e-12) { lo -= 0.5 * (Math.abs(lo) || 1) * 0.01; hi += 0.5 * (Math.abs(hi) || 1) * 0.01; }
  const nb = Math.max(1, Math.min(40, Math.ceil(Math.log2(v.length)) + 1));
  const counts = new Array(nb).fill(0);
  for (const x of v) counts[Math.min(nb - 1, Math.floor(((x - lo) / (hi - lo)) * nb))]++;
  const top = Math.max(...counts);
  const g = canvas.getContext('2d');
  const px = (x) => L + ((x - lo) / (hi - lo)) * (W - L - 8);
  g.font = '10px sans-serif';
  g.fillStyle = '#1565c0';
  counts.forEach((c, i) => {
    const x0 = px(lo + (i * (hi - lo)) / nb), x1 = px(lo + ((i + 1) * (hi - lo)) / nb);
    const bh = (c / top) * (H - B - 10);
    g.fillRect(x0 + 1, H - B - bh, Math.max(1, x1 - x0 - 2), bh);
  });
  g.strokeStyle = '#555';
  g.beginPath(); g.moveTo(L, H - B); g.lineTo(W - 8, H - B); g.moveTo(L, H - B); g.lineTo(L, 6); g.stroke();
  g.fillStyle = '#333';
  g.fillText(String(top), 4, 14);
  g.fillText('0', 4, H - B);
  g.fillText(fmt(lo, digits), L, H - B + 14);
  const hiText = fmt(hi, digits);
  g.fillText(hiText, W - 8 - g.measureText(hiText).width, H - B + 14);
  g.fillText(unit, L + (W - L) / 2 - 10, H - 4);
  if (Number.isFinite(planned)) {
    g.strokeStyle = '#c62828';
    g.lineWidth = 2;
    g.beginPath(); g.moveTo(px(planned), 6); g.lineTo(px(planned), H - B); g.stroke();
  }
  return box;
}

// The pod measured against the planned, as a statistician would say it.
function podInWords(s) {
  if (!Number.isFinite(s.pod_measured)) return 'No objects were placed: nothing to compare.';
  const z = s.pod_z, se = s.pod_standard_error;
  const base = `Found ${s.objects_found} of ${s.objects_placed} objects placed: pod ${fmt(s.pod_measured, 3)} ± ${fmt(se, 3)} (one standard error) against ${fmt(s.pod_expected, 3)} planned`;
  if (!Number.isFinite(z)) return `${base}; every run found everything, so the difference cannot be scaled by its error.`;
  const verdict = Math.abs(z) <= 1.96 ? 'within the statistical error (|z| ≤ 1.96): the runs bear the plan out'
    : z < 0 ? 'below the plan by more than the statistical error (z < −1.96): the plan promises more than the runs achieve'
      : 'above the plan by more than the statistical error (z > 1.96): the plan is cautious';
  return `${base}; z = ${fmt(z, 2)}, ${verdict}.`;
}

// One line on a seed that went wrong, from its stored figures.
function seedReason(r) {
  if (r.outcome) return r.outcome + (r.collisions ? `; ${r.collisions} collision${r.collisions > 1 ? 's' : ''} (closest ${fmt(r.min_separation_m, 2)} m)` : '');
  const why = [];
  if (!r.finished) why.push(`did not finish: ${r.lanes_done} of ${r.lanes_total} lanes, ${r.vehicles_recovered} recovered, ${r.vehicles_adrift} adrift at ${fmtDuration(r.duration_s)}`);
  else if (r.vehicles_adrift) why.push(`${r.vehicles_adrift} vehicle${r.vehicles_adrift > 1 ? 's' : ''} adrift: ${r.lanes_done} of ${r.lanes_total} lanes flown, ended at ${fmtDuration(r.duration_s)}`);
  if (r.collisions) why.push(`${r.collisions} collision${r.collisions > 1 ? 's' : ''} (closest ${fmt(r.min_separation_m, 2)} m)`);
  if (r.floor_contacts) why.push(`${r.floor_contacts} floor contacts`);
  return why.join('; ');
}

export async function enterRehearsal(ctx, params) {
  const { panel } = ctx;
  ctx.setMapMode('plain');
  const id = Number(params.id);
  let rh;
  try { rh = await get(`/api/rehearsals/${id}`); } catch (e) { fill(panel, h('h2', {}, `Rehearsal ${id}`), h('p', { class: 'error' }, e.message)); return () => {}; }
  const planP = get(`/api/plans/${rh.plan_id}`).catch(() => null);
  const bar = h('progress', { id: 'rehearsal-progress', max: rh.runs, value: rh.done });
  const status = h('span', { id: 'rehearsal-status' });
  const results = h('div', { id: 'rehearsal-results' });
  const stopBtn = h('button', { id: 'rehearsal-stop', class: 'write', onclick: async () => {
    try { await post(`/api/rehearsals/${id}/stop`); } catch (e) { notice(e.message, 'error'); }
  } }, 'Stop');
  fill(panel,
    h('h2', {}, `Rehearsal ${id}`, h('span', { class: 'badge', id: 'rehearsal-state' }, rh.state)),
    h('p', { class: 'muted' }, h('a', { href: `#/plans/${rh.plan_id}` }, `plan ${rh.plan_id}`), ` · ${rh.runs} seeds from ${rh.first_seed}${rh.faults ? ` · faults ${rh.faults}` : ''} · flown ${rh.where === 'mpi' ? 'under mpirun' : rh.where === 'import' ? 'elsewhere (imported)' : 'on the server'}`),
    h('div', { class: 'card' }, bar, ' ', status, ' ', stopBtn),
    results);

  let drawn = false;
  const show = async (r) => {
    rh = { ...rh, ...r };
    $('#rehearsal-state', panel).textContent = rh.state;
    $('#rehearsal-state', panel).className = `badge ${rh.state === 'finished' ? 'ok' : FINAL.includes(rh.state) ? 'warn' : ''}`;
    bar.max = rh.runs;
    bar.value = rh.done;
    const eta = Number.isFinite(rh.eta_s) && rh.state === 'running' ? ` · about ${fmtDuration(rh.eta_s)} to go` : '';
    status.textContent = `${rh.done} of ${rh.runs} seeds${eta}${rh.state === 'running' && rh.where === 'mpi' ? ' · under mpirun: the seeds arrive when it ends' : ''}${rh.error ? ` · ${rh.error}` : ''}`;
    stopBtn.disabled = FINAL.includes(rh.state);
    if (FINAL.includes(rh.state) && !drawn) {
      drawn = true;
      const full = await get(`/api/rehearsals/${id}`);
      rh = full;
      status.textContent = `${rh.done} of ${rh.runs} seeds${rh.error ? ` · ${rh.error}` : ''}`;
      drawResults(await get(`/api/rehearsals/${id}/runs`), await planP);
    }
  };

  function drawResults(runs, planDoc) {
    const s = rh.summary, res = runs.results || [];
    const ps = planDoc?.plan?.summary || {};
    const nv = res.length ? res[0].energy_wh.length : 0;
    const bad = res.filter((r) => !r.finished || r.vehicles_adrift || r.collisions || r.floor_contacts);
    const energy = [];
    res.forEach((r) => r.energy_wh.forEach((e) => energy.push(e)));
    const plannedEnergy = (ps.energy_wh || []).length ? Math.max(...ps.energy_wh) : NaN;
    fill(results,
      s ? h('div', { class: 'card', id: 'rehearsal-pod' }, h('h4', {}, 'Pod achieved against planned'), h('p', {}, podInWords(s))) : h('p', { class: 'help' }, 'Stopped before the end: the figures below are of the seeds flown; the batch summary needs every seed.'),
      s ? h('table', { class: 'kv', id: 'rehearsal-summary' },
        h('tr', {}, h('th', {}, 'Finished'), h('td', {}, `${s.finished} of ${s.runs}`)),
        h('tr', {}, h('th', {}, 'Collisions'), h('td', { class: s.collisions ? 'bad' : '' }, String(s.collisions))),
        h('tr', {}, h('th', {}, 'Floor contacts'), h('td', { class: s.floor_contacts ? 'bad' : '' }, String(s.floor_contacts))),
        h('tr', {}, h('th', {}, 'Keep-out entries'), h('td', { class: s.keepout_entries ? 'bad' : '' }, `${s.keepout_entries} in ${s.runs_with_keepout_entries} runs`)),
        h('tr', {}, h('th', {}, 'Duration'), h('td', {}, `${fmtDuration(s.duration_s?.mean)} mean (p5 ${fmtDuration(s.duration_s?.p5)}, p95 ${fmtDuration(s.duration_s?.p95)}) · planned ${fmtDuration(ps.duration_s)}`)),
        h('tr', {}, h('th', {}, 'Energy, busiest vehicle'), h('td', {}, `${fmt(s.energy_wh_max?.mean, 0)} Wh mean (p95 ${fmt(s.energy_wh_max?.p95, 0)}) · planned ${fmt(plannedEnergy, 0)} Wh`)),
        h('tr', {}, h('th', {}, 'Wall time'), h('td', {}, `${fmt(s.wall_s, 1)} s${s.real_time_factor ? ` · ${fmt(s.real_time_factor, 0)}× real time` : ''}`))) : null,
      h('div', { class: 'hist-grid', id: 'rehearsal-histograms' },
        histogram('Pod achieved per run', '', res.map((r) => r.pod_achieved), s ? s.pod_expected : NaN, 3),
        histogram('Duration per run', 'h', res.map((r) => r.duration_s / 3600), ps.duration_s / 3600, 2),
        histogram(`Energy per vehicle (${nv} a run)`, 'Wh', energy, plannedEnergy, 0),
        histogram('Navigation error, worst per run', 'm', res.map((r) => r.nav_error_max_m), NaN, 1)),
      h('h4', {}, `Seeds that went wrong (${bad.length})`),
      bad.length ? h('ul', { id: 'rehearsal-bad' }, bad.slice(0, 200).map((r) => h('li', {}, `seed ${r.seed}: ${seedReason(r)} `,
        h('button', { class: 'write replay-seed', dataset: { seed: String(r.seed) }, onclick: () => replay(r.seed) }, 'Replay this seed')))) : h('p', { class: 'help', id: 'rehearsal-bad' }, 'None: every seed finished with every vehicle recovered, without a collision or a floor contact.'));
  }

  // the seed flown again as an ordinary run, flat out, and opened for replay
  async function replay(seed) {
    try {
      const r = await post(`/api/plans/${rh.plan_id}/runs`, { seed, time_scale: 0, rate_hz: 1, ...(rh.faults ? { faults: rh.faults } : {}) });
      location.hash = `#/runs/${r.id}`;
    } catch (e) { notice(e.message, 'error'); }
  }

  let ws = null, timer = null;
  if (!FINAL.includes(rh.state)) {
    ws = new Telemetry(ctx.config, (m) => {
      if (m.type === 'rehearsal' && m.rehearsal === id) show({ state: m.state, done: m.done, runs: m.runs || rh.runs, eta_s: m.eta_s });
    }, (st) => ctx.setWsState(st));
    ws.subscribe({ rehearsal: id });
    // beside the socket: a proxy that drops it must not freeze the bar
    timer = setInterval(() => get(`/api/rehearsals/${id}`).then(show).catch(() => {}), 3000);
  }
  await show(rh);
  return () => { if (ws) ws.close(); clearInterval(timer); };
}
