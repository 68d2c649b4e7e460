// run-tools.test.mjs — the run screen's tools (issue 19), in Debian's Chromium against a
// real shoald: a run's exports (tracks as GeoJSON, KML and GPX read back by GDAL's
// ogrinfo with the plan exports' conventions: vehicles 1..N, z = −depth; telemetry and
// contacts as CSV and GeoJSON) and its printable report; the gaps the swaths missed
// drawn and "Replan the gaps" making and planning a mission of them; the timeline with
// each vehicle's progress and the coverage building up as a replay's slider moves; the
// alarm panel raised by a live run's comms loss, with its tone, acknowledgement and
// mute; the unit choice. The runs are two vehicles over examples/missions/convex.json
// with a modem fault (comms loss) and a battery fault (the reserve): the run goes home
// early and leaves gaps. No timings here: every step waits for what it checks.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { mkdtempSync, mkdirSync, rmSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { ROOT, OUT, startShoald, stopShoald, launchChromium, openPage } from './lib.mjs';

let server, dir, base, browser, page;
const problems = [];
const S = {};
const FAULTS = 'comms:2@600,battery:1@2500';

const shot = (name) => page.screenshot({ path: join(OUT, `${name}.png`) });
const api = async (method, path, body) => {
  const r = await fetch(base + path, { method, headers: body ? { 'Content-Type': 'application/json' } : {}, body: body ? JSON.stringify(body) : undefined });
  return { status: r.status, json: await r.json().catch(() => null) };
};
const ended = async (id) => {
  for (let seen = 0; ; seen++) {
    const r = await api('GET', `/api/runs/${id}`);
    if (!['queued', 'running', 'paused'].includes(r.json.state) && (r.json.summary || r.json.state === 'failed' || seen > 600)) return r.json;
    await new Promise((res) => setTimeout(res, 200));
  }
};
const screenReady = (hash) => page.waitForFunction((h) => document.body.dataset.ready === h, hash, { timeout: 30000 });
async function openRun(id) {
  await page.goto(`${base}/#/runs`);
  await screenReady('#/runs');
  await page.evaluate((i) => { location.hash = `#/runs/${i}`; }, id);
  await screenReady(`#/runs/${id}`);
}
const ogr = (args) => {
  const r = spawnSync('ogrinfo', ['-ro', ...args], { encoding: 'utf8' });
  assert.equal(r.status, 0, `ogrinfo ${args.join(' ')}: ${r.stderr}`);
  return r.stdout;
};
const hasOgr = spawnSync('sh', ['-c', 'command -v ogrinfo'], { encoding: 'utf8' }).status === 0;

before(async () => {
  mkdirSync(OUT, { recursive: true });
  dir = mkdtempSync(join(tmpdir(), 'shoal-e2e-tools-'));
  ({ server, base } = await startShoald(join(dir, 'shoal.db')));
  const doc = JSON.parse(readFileSync(join(ROOT, 'examples', 'missions', 'convex.json'), 'utf8'));
  doc.fleet.count = 2;
  S.doc = doc;
  const m = await api('POST', '/api/missions', doc);
  const p = await api('POST', `/api/missions/${m.json.id}/plans`);
  S.plan = p.json.id;
  S.planned = p.json.summary.duration_s;
  const r = await api('POST', `/api/plans/${S.plan}/runs`, { seed: 1, time_scale: 0, rate_hz: 1, faults: FAULTS });
  S.run = await ended(r.json.id);
  assert.ok(S.run.summary, `the run flew to its end (${S.run.state}: ${S.run.error || ''})`);
  browser = await launchChromium();
  page = await openPage(browser, [1600, 1000], /status of 409/, problems);
});

after(async () => {
  if (browser) await browser.close();
  await stopShoald(server);
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test('exports of a run: tracks (GeoJSON, KML, GPX) through ogrinfo, telemetry and contacts; the printable report', async () => {
  const id = S.run.id;
  await openRun(id);
  await page.waitForFunction(() => document.querySelector('#panel').dataset.track === 'loaded', null, { timeout: 60000 });
  const links = await page.$$eval('#run-exports a[data-export]', (as) => as.map((a) => ({ href: a.href, name: a.getAttribute('download'), q: a.dataset.export })));
  assert.equal(links.length, 6, `six exports (${links.map((l) => l.q).join(', ')})`);
  await page.locator('#run-exports').scrollIntoViewIfNeeded();
  await shot('run-10-exports');
  const files = {};
  for (const l of links) {
    const r = await fetch(l.href);
    assert.equal(r.status, 200, `${l.q}: ${r.status}`);
    files[l.q] = join(dir, l.name);
    writeFileSync(files[l.q], Buffer.from(await r.arrayBuffer()));
  }
  // what the store holds, to compare with
  const rows = [];
  for (let from = 0; ;) {
    const page1 = (await api('GET', `/api/runs/${id}/telemetry?from=${from}&limit=1000`)).json;
    if (page1.length < 1000) { rows.push(...page1); break; }
    // the last instant may straddle the page: again, whole, from a hair before it
    const last = page1[page1.length - 1].t_s;
    rows.push(...page1.filter((x) => x.t_s !== last));
    from = last - 1e-6;
  }
  const contacts = (await api('GET', `/api/runs/${id}/contacts?limit=1000`)).json;

  const gj = JSON.parse(readFileSync(files['layer=tracks&format=geojson'], 'utf8'));
  assert.deepEqual(gj.features.map((f) => f.properties.vehicle), [1, 2], 'one line a vehicle, numbered from 1');
  const deepest = Math.max(...rows.map((r) => r.body.depth_m));
  const lowestZ = Math.min(...gj.features.flatMap((f) => f.geometry.coordinates.map((c) => c[2])));
  assert.ok(deepest > 1 && Math.abs(lowestZ + deepest) < 0.01, `z = −depth (deepest ${deepest} m, lowest z ${lowestZ})`);
  const csv = readFileSync(files['layer=telemetry&format=csv'], 'utf8').trim().split('\n');
  assert.equal(csv.length, rows.length + 1, 'every stored row, and the header');
  assert.match(csv[0], /^t_s,vehicle,mode,lon,lat,depth_m,/);
  const ccsv = readFileSync(files['layer=contacts&format=csv'], 'utf8').trim().split('\n');
  assert.equal(ccsv.length, contacts.length + 1);
  const cgj = JSON.parse(readFileSync(files['layer=contacts&format=geojson'], 'utf8'));
  assert.equal(cgj.features.length, contacts.length);
  if (hasOgr) {
    const g = ogr(['-so', '-al', files['layer=tracks&format=geojson']]);
    assert.match(g, /Geometry: 3D Line String/);
    assert.match(g, /Feature Count: 2/);
    const vs = [...ogr(['-al', '-geom=NO', files['layer=tracks&format=geojson']]).matchAll(/vehicle \(Integer\) = (\d+)/g)].map((x) => Number(x[1]));
    assert.deepEqual(vs, [1, 2]);
    assert.match(ogr(['-so', '-al', files['layer=tracks&format=kml']]), /Feature Count: 2/);
    const gpx = ogr(['-so', files['layer=tracks&format=gpx'], 'tracks']);
    assert.match(gpx, /Feature Count: 2/);
    const ele = ogr(['-sql', 'SELECT MIN(ele) AS lowest FROM track_points', files['layer=tracks&format=gpx']]);
    const lowest = Number((ele.match(/lowest \(Real\) = (-?[\d.]+)/) || [])[1]);
    assert.ok(Math.abs(lowest + deepest) < 0.01, `GPX <ele> = −depth (${lowest})`);
    assert.match(ogr(['-so', '-al', files['layer=contacts&format=geojson']]), new RegExp(`Feature Count: ${contacts.length}`));
  } else console.error('run-tools: ogrinfo checks skipped: no ogrinfo (deploy/install-deps.sh installs gdal-bin)');

  // the report: its own page, for the browser's Print
  const [rep] = await Promise.all([page.context().waitForEvent('page'), page.click('#run-report')]);
  rep.on('pageerror', (e) => problems.push(`report: ${e.message}`));
  await rep.setViewportSize({ width: 1000, height: 1400 });
  await rep.waitForFunction(() => document.body.dataset.ready, null, { timeout: 60000 });
  assert.equal(await rep.evaluate(() => document.body.dataset.ready), 'report', await rep.locator('#status').innerText());
  const got = await rep.evaluate(() => ({ plots: document.querySelectorAll('.plot canvas').length, legends: document.querySelectorAll('.plot .u-legend').length, tracks: document.querySelectorAll('#report-sketch .track').length, gaps: document.querySelectorAll('#report-sketch .gap').length, vehicles: document.querySelectorAll('#report-vehicles tr').length, title: document.querySelector('h1').textContent }));
  assert.equal(got.plots, 5, 'five plots');
  assert.equal(got.legends, 5, 'each with its legend');
  assert.equal(got.tracks, 2, 'both tracks sketched');
  assert.ok(got.gaps >= 1, 'the gaps sketched');
  assert.equal(got.vehicles, 3);
  assert.match(got.title, new RegExp(`^Run ${id}: `));
  await rep.screenshot({ path: join(OUT, 'run-11-report.png'), fullPage: true });
  await rep.emulateMedia({ media: 'print' });
  assert.equal(await rep.locator('#print').isVisible(), false, 'the toolbar is not printed');
  await rep.screenshot({ path: join(OUT, 'run-12-report-print.png'), fullPage: true });
  await rep.close();
});

test('the timeline: time against the planned duration, each vehicle\'s progress and ETA, coverage building up as the slider moves', async () => {
  const dur = S.run.summary.duration_s; // the replay the exports' test opened
  const at = async (t) => {
    await page.evaluate((x) => { const sc = document.querySelector('#scrubber'); sc.value = x; sc.dispatchEvent(new Event('input')); }, t);
    return page.evaluate(() => ({ t: Number(document.querySelector('#timeline').dataset.t), cov: Number(document.querySelector('#timeline').dataset.coverage), text: document.querySelector('#timeline-text').textContent, rows: [...document.querySelectorAll('#progress-table tr')].map((r) => r.innerText.replace(/\s+/g, ' ')) }));
  };
  const a = await at(1500), b = await at(3000), c = await at(dur);
  assert.ok(a.cov <= b.cov && b.cov > 0 && b.cov <= c.cov && c.cov > a.cov, `coverage builds up (${a.cov}, ${b.cov}, ${c.cov})`);
  assert.ok(Math.abs(c.cov - S.run.summary.coverage_fraction) < 0.02, `the end's coverage is the summary's (${c.cov} vs ${S.run.summary.coverage_fraction})`);
  assert.match(b.text, /^0:50:00 of \d+:\d\d:\d\d planned · \d+ %/);
  assert.equal(b.rows.length, 2, 'a progress row a vehicle');
  for (const r of b.rows) assert.match(r, /\d+\/\d+ lanes \d+ % (ETA \d+:\d\d:\d\d|back|plan flown)/);
  const lanes = (r) => Number(r.match(/(\d+)\/\d+ lanes/)[1]);
  assert.ok(lanes(a.rows[1]) <= lanes(b.rows[1]), 'lanes done grow with time');
  await at(3000);
  await page.locator('#timeline').scrollIntoViewIfNeeded();
  await shot('run-15-timeline-replay');
  // the bar seeks where it is clicked
  const box = await page.locator('#timeline .tl-bar').boundingBox();
  await page.mouse.click(box.x + box.width * 0.25, box.y + box.height / 2);
  const t = Number(await page.evaluate(() => document.querySelector('#timeline').dataset.t));
  const span = Math.max(S.planned, dur) * (Math.max(dur) <= S.planned ? 1 : 1.02);
  assert.ok(Math.abs(t - 0.25 * span) < 0.03 * span, `clicked at a quarter: ${t} of ${span}`);
});

test('units: nautical readouts (ft, kn) on the run screen, kept in the browser; metric again', async () => {
  await page.evaluate(() => { const sc = document.querySelector('#scrubber'); sc.value = 1500; sc.dispatchEvent(new Event('input')); });
  const metric = await page.locator('#vehicle-table tr[data-vehicle="2"] .depth').innerText();
  assert.match(metric, /^\d+\.\d m$/);
  await page.selectOption('#units', 'nautical');
  const row = await page.evaluate(() => ({ depth: document.querySelector('#vehicle-table tr[data-vehicle="2"] .depth').textContent, speed: document.querySelector('#vehicle-table tr[data-vehicle="2"] .speed').textContent }));
  assert.match(row.depth, /^\d+ ft$/);
  assert.match(row.speed, /^\d+\.\d kn$/);
  const ft = Number(row.depth.split(' ')[0]), m = Number(metric.split(' ')[0]);
  assert.ok(Math.abs(ft * 0.3048 - m) < 0.4, `${ft} ft is ${m} m`);
  await page.locator('#vehicle-table').scrollIntoViewIfNeeded();
  await shot('run-18-units-nautical');
  assert.equal(await page.evaluate(() => localStorage.getItem('shoal.units')), 'nautical', 'kept in the browser');
  await page.selectOption('#units', 'metric');
  assert.match(await page.locator('#vehicle-table tr[data-vehicle="2"] .depth').innerText(), /^\d+\.\d m$/);
  assert.equal(await page.evaluate(() => localStorage.getItem('shoal.units')), 'metric');
});

test('alarms in a replay: raised silently as the slider passes the events; the rules for threat and keep-out', async () => {
  await page.evaluate(() => localStorage.removeItem('shoal.alarmsMuted'));
  await page.evaluate(() => { const sc = document.querySelector('#scrubber'); sc.value = 3000; sc.dispatchEvent(new Event('input')); });
  const replay = await page.evaluate(() => ({ items: [...document.querySelectorAll('#alarm-list li')].map((l) => l.dataset.key), beeps: window.shoal.run.alarms.beeps }));
  // at 3000 s: both vehicles' comms loss (cleared by 1504 s, not yet acknowledged) and the battery of vehicle 1
  assert.deepEqual(replay.items.sort(), ['battery:1', 'comms:1', 'comms:2']);
  assert.equal(replay.beeps, 0, 'a replay is silent');
  // the rules, from the events' kinds: critical threat and keep-out entry
  const rules = await page.evaluate(async () => {
    const { alarmOf } = await import('./js/runtools.js');
    return [alarmOf({ kind: 'threat', text: 'threat critical: a vehicle 4.0 m away' }), alarmOf({ kind: 'threat', text: 'threat low' }), alarmOf({ kind: 'keepout', text: 'x' }), alarmOf({ kind: 'keepout_exit' }), alarmOf({ kind: 'lane_done' })];
  });
  assert.deepEqual(rules, [['threat', 'raise'], ['threat', 'clear'], ['keepout', 'raise'], ['keepout', 'clear'], null]);

});

test('gaps drawn on an ended run; "Replan the gaps" makes a mission of them with the same hydrology and opens its plan', async () => {
  const id = S.run.id;
  const gaps = (await api('GET', `/api/runs/${id}/gaps`)).json;
  assert.ok(gaps.features.length >= 1, 'the faulted run left gaps');
  // the replay the exports' test opened
  await page.waitForFunction(() => document.querySelector('#panel').dataset.gaps !== undefined, null, { timeout: 30000 });
  assert.equal(await page.evaluate(() => document.querySelector('#panel').dataset.gaps), String(gaps.features.length));
  assert.match(await page.locator('#gaps-text').innerText(), new RegExp(`^${gaps.features.length} areas?, [\\d.]+ km² unseen`));
  const drawn = await page.evaluate(() => document.querySelectorAll('.leaflet-overlay-pane path[stroke="#b71c1c"]').length);
  assert.equal(drawn, gaps.features.length, 'each gap drawn');
  assert.equal(await page.locator('#run-layers').getByText('Gaps').count(), 1, 'a layer of its own');
  await page.locator('#gaps-text').scrollIntoViewIfNeeded();
  await page.click('#gaps-text'); // the map on them
  await shot('run-13-gaps');
  await page.click('#replan-gaps');
  await page.waitForFunction(() => /^#\/plans\/\d+$/.test(document.body.dataset.ready || ''), null, { timeout: 60000 });
  const planId = Number((await page.evaluate(() => location.hash)).split('/')[2]);
  const plan = (await api('GET', `/api/plans/${planId}`)).json;
  const m = plan.plan.mission;
  assert.match(m.name, new RegExp(` gaps r${id}$`));
  assert.deepEqual(m.areas.features.map((f) => f.properties.name), gaps.features.map((f) => f.properties.name));
  const src = S.doc.areas.features[0].properties.hydrology;
  for (const f of m.areas.features) assert.deepEqual(f.properties.hydrology, src, 'the source area\'s hydrology');
  assert.deepEqual(m.requirements, S.doc.requirements);
  assert.deepEqual(m.fleet, S.doc.fleet);
  await shot('run-14-gaps-replanned');
  // a run without gaps to replan: refused, in words
  const none = await api('POST', '/api/runs/999/replan', {});
  assert.equal(none.status, 404);
});

test('alarms live: a comms loss raised once a vehicle with a tone, acknowledged, muted (kept in the browser)', async () => {
  // live: the same faults at 120× (the modem fails at 600 s, comms are lost at ~710 s)
  const r = await api('POST', `/api/plans/${S.plan}/runs`, { seed: 1, time_scale: 120, rate_hz: 2, faults: FAULTS });
  const live = r.json.id;
  await openRun(live);
  await page.waitForFunction(() => document.querySelectorAll('#alarm-list li.alarm-comms').length >= 2, null, { timeout: 120000 });
  await api('POST', `/api/runs/${live}/pause`);
  // while it flies its gaps are not known yet, and there is nothing to replan
  const g409 = await api('GET', `/api/runs/${live}/gaps`);
  assert.equal(g409.status, 409);
  assert.match(g409.json.error.message, /its gaps are known when it ends/);
  assert.equal((await api('POST', `/api/runs/${live}/replan`, {})).status, 409);
  const bad = await api('GET', `/api/runs/${live}/export?layer=telemetry&format=kml`);
  assert.equal(bad.status, 400);
  assert.equal(bad.json.error.field, 'format');
  const s1 = await page.evaluate(() => ({ raised: window.shoal.run.alarms.raised, beeps: window.shoal.run.alarms.beeps, ringing: document.querySelector('#alarms').classList.contains('ringing'), unacked: document.querySelector('#alarms').dataset.unacked }));
  assert.equal(s1.raised, 2, 'one alarm a vehicle, once');
  assert.equal(s1.beeps, 2, 'each with its tone');
  assert.ok(s1.ringing);
  await page.locator('#alarms').scrollIntoViewIfNeeded();
  await shot('run-16-alarms-live');
  await page.click('#alarm-list li[data-key="comms:2"] button.ack');
  assert.equal(await page.evaluate(() => document.querySelector('#alarms').dataset.unacked), '1');
  await page.click('#alarm-ack-all');
  assert.equal(await page.evaluate(() => document.querySelector('#alarms').classList.contains('ringing')), false);
  await page.click('#alarm-mute');
  assert.equal(await page.evaluate(() => localStorage.getItem('shoal.alarmsMuted')), '1');
  // the mute is kept: a new screen reads it
  await openRun(live);
  assert.match(await page.locator('#alarm-mute').innerText(), /^tone muted$/);
  await shot('run-17-alarms-acknowledged-muted');
  await page.click('#alarm-mute');
  await api('POST', `/api/runs/${live}/stop`);
  await ended(live);
});

test('no page errors', () => {
  assert.deepEqual(problems, []);
});
