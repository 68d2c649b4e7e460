// run-view.test.mjs — the Run screen on stored runs (issue 19), in Debian's Chromium
// against a real shoald: a long run's replay loaded by a Web Worker part by part and
// drawn decimated by zoom, the map fitted above the plots, the event log's threat
// noise collapsed, vehicles back on deck shown as such, an aborted run shown as
// aborted, and the plots' legends, readout, zoom and pop-out. No timings here (they are
// bench/replay.mjs's): every step waits for what it checks.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, mkdirSync, rmSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { ROOT, OUT, startShoald, stopShoald, launchChromium, openPage } from './lib.mjs';

let server, dir, base, browser, page;
const problems = [];
const workers = [];
const S = {};

const shot = (name) => page.screenshot({ path: join(OUT, `${name}.png`) });
const api = async (method, path, body) => {
  const r = await fetch(base + path, { method, headers: body ? { 'Content-Type': 'application/json' } : {}, body: body ? (typeof body === 'string' ? body : JSON.stringify(body)) : undefined });
  return { status: r.status, json: await r.json().catch(() => null) };
};
const ended = async (id) => {
  let seen = 0;
  for (;;) {
    const r = await api('GET', `/api/runs/${id}`);
    // ended, with its summary (stored with the final state; a failed run has none)
    if (!['queued', 'running', 'paused'].includes(r.json.state)) {
      if (r.json.summary || r.json.state === 'failed' || seen++ > 50) return r.json;
    }
    await new Promise((res) => setTimeout(res, 200));
  }
};
const screenReady = (hash) => page.waitForFunction((h) => document.body.dataset.ready === h, hash, { timeout: 30000 });
const trackLoaded = () => page.waitForFunction(() => document.querySelector('#panel').dataset.track === 'loaded', null, { timeout: 60000 });
async function openReplay(id) {
  await page.goto(`${base}/#/runs`);
  await screenReady('#/runs');
  await page.evaluate((i) => { location.hash = `#/runs/${i}`; }, id);
  await screenReady(`#/runs/${id}`);
  await trackLoaded();
}

before(async () => {
  mkdirSync(OUT, { recursive: true });
  dir = mkdtempSync(join(tmpdir(), 'shoal-e2e-run-'));
  ({ server, base } = await startShoald(join(dir, 'shoal.db')));
  // three vehicles over three areas, flown as fast as shoald goes: a long stored run
  const doc = JSON.parse(readFileSync(join(ROOT, 'examples', 'missions', 'three-areas.json'), 'utf8'));
  doc.fleet.count = 3;
  const m = await api('POST', '/api/missions', doc);
  const p = await api('POST', `/api/missions/${m.json.id}/plans`);
  S.plan = p.json.id;
  const r = await api('POST', `/api/plans/${S.plan}/runs`, { seed: 3, time_scale: 0, rate_hz: 1 });
  S.run = await ended(r.json.id);
  assert.ok(S.run.state === 'finished' && S.run.summary, `the long run flew to its end (${S.run.state}: ${S.run.error || ''}, summary ${!!S.run.summary})`);
  browser = await launchChromium();
  page = await openPage(browser, [1600, 1000], /^$/, problems);
  page.on('worker', (w) => workers.push(w.url()));
});

after(async () => {
  if (browser) await browser.close();
  await stopShoald(server);
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test('a long replay: the track fetched and parsed by a Web Worker, drawn part by part, decimated by zoom', async () => {
  const id = S.run.id;
  // what the store holds: its first and last instants
  const first = (await api('GET', `/api/runs/${id}/telemetry?limit=1`)).json[0].t_s;
  const tail = (await api('GET', `/api/runs/${id}/telemetry?from=${Math.max(0, S.run.summary.duration_s - 120)}&limit=1000`)).json;
  const last = tail[tail.length - 1].t_s;
  await openReplay(id);
  assert.ok(workers.some((u) => /track-worker\.js$/.test(u)), `the track came through the worker (${workers.join(', ')})`);
  const got = await page.evaluate(() => ({ frames: window.shoal.run.st.player.frames.map((f) => f.t_s), max: Number(document.querySelector('#scrubber').max), value: Number(document.querySelector('#scrubber').value), loading: !!document.querySelector('#loading') }));
  assert.ok(got.frames.length > 1000, `a long run (${got.frames.length} frames)`);
  assert.equal(got.frames[0], first);
  assert.equal(got.frames[got.frames.length - 1], last);
  assert.ok(got.frames.every((t, k) => !k || t > got.frames[k - 1]), 'the parts in time order, none twice');
  assert.ok(Math.abs(got.max - last) < 1 && got.value >= got.max - 1, 'the scrubber spans the run and stands at its end');
  assert.equal(got.loading, false);
  await shot('run-01-replay-long-loaded');
  // decimated by zoom: closer in, more of the stored points are drawn; all are kept
  const drawn = () => page.evaluate(() => { const s = window.shoal.run.scene.v.get(1); return { shown: s.trail.list.reduce((a, p) => a + p.pts.length, 0), kept: s.pts.length }; });
  const far = await drawn();
  await page.evaluate(() => { const m = window.shoal.map; m.setZoom(m.getZoom() + 3, { animate: false }); });
  await page.waitForFunction((n) => window.shoal.run.scene.v.get(1).trail.list.reduce((a, p) => a + p.pts.length, 0) > n, far.shown);
  const near = await drawn();
  assert.equal(near.kept, far.kept);
  assert.ok(far.shown < far.kept, `fewer points drawn far out (${far.shown} of ${far.kept})`);
  // scrubbing back and forth redraws the track to that time
  const scrub = (t) => page.evaluate((v) => { const sc = document.querySelector('#scrubber'); sc.value = v; sc.dispatchEvent(new Event('input')); }, t);
  await scrub(Math.round(got.max / 2));
  await page.waitForFunction(() => window.shoal.run.st.player.idx < window.shoal.run.st.player.frames.length);
  await scrub(got.max);
  await page.waitForFunction(() => window.shoal.run.st.player.idx === window.shoal.run.st.player.frames.length);
});

test('the run view is fitted above the plots: the launch and the vehicles in sight', async () => {
  await openReplay(S.run.id);
  const map = await page.locator('#map').boundingBox();
  const bottom = await page.locator('#bottom').boundingBox();
  assert.ok(map.y + map.height <= bottom.y + 1, 'the map ends where the plots begin');
  const inMap = async (sel) => {
    const boxes = await page.locator(sel).evaluateAll((els) => els.map((e) => { const r = e.getBoundingClientRect(); return { x: r.x + r.width / 2, y: r.y + r.height / 2 }; }));
    assert.ok(boxes.length > 0, `${sel} drawn`);
    for (const b of boxes) assert.ok(b.x > map.x && b.x < map.x + map.width && b.y > map.y && b.y < map.y + map.height, `${sel} at ${b.x}, ${b.y} is inside the map (${JSON.stringify(map)})`);
  };
  await inMap('.launch-icon');
  await inMap('.veh-icon');
  await shot('run-02-replay-fitted');
});

test('the event log: threat chatter collapsed, repeats folded, chips by kind, rows whole, positions in lat/lon', async () => {
  await openReplay(S.run.id);
  const events = [];
  for (let after = 0; ;) {
    const pg = (await api('GET', `/api/runs/${S.run.id}/events?after=${after}&limit=1000`)).json;
    events.push(...pg);
    if (pg.length < 1000) break;
    after = pg[pg.length - 1].seq;
  }
  const threats = events.filter((e) => e.body.kind === 'threat').length;
  const rows = () => page.evaluate(() => [...document.querySelectorAll('#event-list .ev')].map((r) => ({ k: r.querySelector('.k').textContent, x: r.querySelector('.x').textContent, rep: r.querySelector('.rep').textContent })));
  let shown = await rows();
  const threatRows = shown.filter((r) => r.k === 'threat');
  assert.ok(threats > 100 && threatRows.length < threats / 3, `threat changes collapsed (${threatRows.length} rows of ${threats})`);
  const rises = threatRows.filter((r) => /^threat (high|critical)/.test(r.x)).length;
  assert.ok(threatRows.length - rises <= rises, 'the others are falls back from high or critical');
  assert.ok(!shown.some((r) => /threat low/.test(r.x) && !threatRows.length), 'no low-threat chatter');
  // repeats folded, where the run has any: an event right after one of its kind, vehicle
  // and words (numbers aside) within 120 s (events are state changes since issue 23, so
  // a run without a storm may have none)
  const key = (b) => `${b.kind}|${b.vehicle}|${(b.text || '').replace(/[-\d.]+/g, '#')}`;
  const repeats = events.some((e, i) => i > 0 && !['threat', 'detection', 'documented'].includes(e.body.kind) &&
    key(e.body) === key(events[i - 1].body) && e.body.t_s - events[i - 1].body.t_s <= 120);
  if (repeats) assert.ok(shown.some((r) => /×\d+/.test(r.rep)), 'repeats of one event folded into one row with a count');
  // positions in latitude and longitude, not the engine's local metres
  const det = shown.filter((r) => r.k === 'detection');
  assert.ok(det.length > 0);
  for (const r of det) assert.match(r.x, /\d+\.\d{5}° [NS], \d+\.\d{5}° [EW]/);
  assert.ok(!shown.some((r) => /\(-?\d+, -?\d+\)/.test(r.x)), 'no "(x, y)" in metres left');
  // rows wrap: nothing cut at the pane's edge
  const cut = await page.evaluate(() => [...document.querySelectorAll('#event-list .ev .x')].filter((x) => x.scrollWidth > x.clientWidth + 1).length);
  assert.equal(cut, 0, 'no row cut');
  const wide = await page.evaluate(() => { const l = document.querySelector('#event-list'); return l.scrollWidth > l.clientWidth + 1; });
  assert.equal(wide, false, 'the list does not scroll sideways');
  await shot('run-03-event-log');
  // every threat change, when asked
  await page.check('#ev-all-threats');
  await page.waitForFunction((n) => [...document.querySelectorAll('#event-list .ev .k')].filter((k) => k.textContent === 'threat').length > n, threatRows.length);
  await page.uncheck('#ev-all-threats');
  // chips: a kind off, then one kind only, then all again
  await page.click('#ev-chips .chip[data-kind="threat"]');
  await page.waitForFunction(() => ![...document.querySelectorAll('#event-list .ev .k')].some((k) => k.textContent === 'threat'));
  assert.match(await page.locator('#ev-chips .chip[data-kind="threat"]').getAttribute('aria-pressed'), /false/);
  await page.dblclick('#ev-chips .chip[data-kind="detection"]');
  await page.waitForFunction(() => { const k = [...document.querySelectorAll('#event-list .ev .k')]; return k.length > 0 && k.every((x) => x.textContent === 'detection'); });
  await shot('run-04-event-log-detections-only');
  await page.dblclick('#ev-chips .chip[data-kind="detection"]');
  await page.waitForFunction(() => [...document.querySelectorAll('#event-list .ev .k')].some((k) => k.textContent !== 'detection'));
  shown = await rows();
  assert.ok(shown.some((r) => r.k === 'threat'), 'every kind back');
});

test('after the end: vehicles back on deck show no stale depth, speed, link or threat; one still out says so', async () => {
  await openReplay(S.run.id);
  const rows = await page.evaluate(() => [...document.querySelectorAll('#vehicle-table tr[data-vehicle]')].map((r) => ({
    v: r.dataset.vehicle, mode: r.querySelector('.mode').textContent, depth: r.querySelector('.depth').textContent, speed: r.querySelector('.speed').textContent,
    link: r.querySelector('.link').textContent, linkBad: r.querySelector('.link').classList.contains('bad'), threat: r.querySelector('.threat').textContent })));
  const last = await page.evaluate(() => window.shoal.run.st.player.frames.at(-1).vehicles.map((v) => ({ id: v.id, mode: v.mode })));
  for (const r of rows) {
    const mode = last.find((v) => String(v.id) === r.v).mode;
    if (mode === 'done') assert.deepEqual([r.mode, r.depth, r.speed, r.link, r.threat, r.linkBad], ['recovered', '–', '–', '–', '–', false], `vehicle ${r.v} back on deck`);
    else assert.match(r.mode, /^(ended in|adrift)/, `vehicle ${r.v} still out when the run ended: "${r.mode}", not "${mode}" as if flying`);
  }
  assert.ok(rows.some((r) => r.mode === 'recovered'));
  // one of those on deck (which ones depends on the run: since issue 23 the last one home
  // may come in after the last stored frame)
  const onDeck = last.find((v) => v.mode === 'done').id;
  await page.click(`#vehicle-table tr[data-vehicle="${onDeck}"]`);
  await page.locator('#vehicle-vars').waitFor();
  assert.doesNotMatch(await page.locator('#vehicle-vars').innerText(), /Leader heard|Depth/, 'no link ages or depth for a vehicle on deck');
  await shot('run-05-ended-vehicles');
});

test('an aborted run: shown as aborted, with what was flown, and no commands once it has ended', async () => {
  const r = await api('POST', `/api/plans/${S.plan}/runs`, { seed: 4, time_scale: 150, rate_hz: 2 });
  const id = r.json.id;
  await page.goto(`${base}/#/runs`);
  await screenReady('#/runs');
  await page.evaluate((i) => { location.hash = `#/runs/${i}`; }, id);
  await screenReady(`#/runs/${id}`);
  assert.equal(await page.locator('#run-mode').innerText(), 'live');
  await page.waitForFunction(() => document.querySelector('#run-state').textContent === 'running' && Number(document.querySelector('#frames').textContent) > 3, null, { timeout: 30000 });
  await page.click('#vehicle-table tr[data-vehicle="2"]');
  await page.locator('#send-home').waitFor();
  await page.waitForFunction(() => !document.querySelector('#send-home').disabled);
  await page.click('#group-commands button:has-text("Abort")'); // the confirm is accepted
  await page.waitForFunction(() => document.querySelector('#run-state').textContent === 'aborted', null, { timeout: 60000 });
  const run = (await api('GET', `/api/runs/${id}`)).json;
  assert.equal(run.state, 'finished', 'the server calls it finished…');
  assert.equal(run.summary.finished, true);
  assert.ok(run.summary.lanes_done < run.summary.lanes_total);
  assert.equal(await page.locator('#run-state').getAttribute('title'), "the server's state: finished");
  await page.locator('#summary-table').waitFor();
  const outcome = await page.locator('#summary-table tr:has(th:text-is("Outcome")) td').innerText();
  assert.match(outcome, /^aborted at \d+:\d\d:\d\d: every vehicle sent home — \d+ of \d+ lanes flown, [\d.]+ % covered$/, '…the post says what happened');
  assert.equal(await page.locator('#summary-table th:text-is("Finished")').count(), 0, 'no "Finished: yes"');
  assert.ok(await page.locator('#send-home').isDisabled(), 'Send home is off once the run has ended');
  assert.equal(await page.locator('#group-commands button:not([disabled])').count(), 0, 'and the group commands');
  await shot('run-06-aborted');
  // and so in its replay
  await openReplay(id);
  assert.equal(await page.locator('#run-state').innerText(), 'aborted');
});

test('the plots: chosen by chips, side by side and readable, ticks, a legend that reads under the cursor, zoom and a pop-out', async () => {
  await page.goto(`${base}/#/runs`); // (a page of the post: about:blank has no storage)
  await page.evaluate(() => localStorage.removeItem('shoal.plots.sep,rudder,rpm,depth,speed,nav'));
  await openReplay(S.run.id);
  assert.equal(await page.locator('#plots .plot').count(), 3, 'three at first');
  for (const b of await page.locator('#plots .plot canvas').evaluateAll((cs) => cs.map((c) => c.getBoundingClientRect()).map((r) => ({ w: r.width, h: r.height })))) {
    assert.ok(b.w >= 250 && b.h >= 150, `a plot ${b.w} × ${b.h} px`);
  }
  const ticks = await page.evaluate(() => window.shoal.run.plots.charts.filter((c) => c.u).map((c) => c.u.axes[1]._splits?.length || 0));
  assert.ok(ticks.every((n) => n >= 3), `three or more y ticks on each (${ticks})`);
  // the legend: each vehicle by its colour, and the values under the cursor
  const depth = page.locator('#plots .plot[data-chart="depth"]');
  assert.match(await depth.locator('.u-legend').innerText(), /time[\s\S]*1[\s\S]*2[\s\S]*3/);
  const over = await depth.locator('.u-over').boundingBox();
  await page.mouse.move(over.x + over.width * 0.4, over.y + over.height / 2);
  await page.waitForFunction(() => /\d:\d\d:\d\d/.test(document.querySelector('#plots .plot[data-chart="depth"] .u-legend .u-series:first-child .u-value').textContent));
  const v1 = await depth.locator('.u-legend .u-series:nth-child(2) .u-value').innerText();
  assert.match(v1, /^-?\d+(\.\d+)?$/, `vehicle 1's depth under the cursor (${v1})`);
  await shot('run-07-plots-hover');
  // zoom with the wheel, all again with a double click
  const span = () => page.evaluate(() => { const u = window.shoal.run.plots.charts.find((c) => c.spec.key === 'depth').u; return u.scales.x.max - u.scales.x.min; });
  const all = await span();
  await page.mouse.wheel(0, -300);
  await page.waitForFunction((a) => { const u = window.shoal.run.plots.charts.find((c) => c.spec.key === 'depth').u; return u.scales.x.max - u.scales.x.min < a * 0.95; }, all);
  await page.mouse.dblclick(over.x + over.width * 0.4, over.y + over.height / 2);
  await page.waitForFunction((a) => { const u = window.shoal.run.plots.charts.find((c) => c.spec.key === 'depth').u; return u.scales.x.max - u.scales.x.min >= a * 0.99; }, all);
  assert.ok((await span()) >= all * 0.99);
  // another variable
  await page.click('#plots .plot-choice .chip[data-chart="rudder"]');
  await page.waitForFunction(() => document.querySelectorAll('#plots .plot').length === 4);
  // full size
  await depth.locator('.pop-out').click();
  await page.locator('.plot-pop canvas').first().waitFor();
  const big = await page.locator('.plot-pop canvas').first().boundingBox();
  assert.ok(big.width > 1200 && big.height > 500, `the pop-out is large (${big.width} × ${big.height})`);
  await shot('run-08-plot-pop-out');
  await page.keyboard.press('Escape');
  await page.waitForFunction(() => !document.querySelector('.plot-pop'));
  await page.click('#plots .plot-choice .chip[data-chart="rudder"]');
});

test('the run\'s layers on and off: trails, swaths, links, planned legs, contacts (kept for the next run opened)', async () => {
  await page.goto(`${base}/#/runs`); // (a page of the post: about:blank has no storage)
  await page.evaluate(() => localStorage.removeItem('shoal.runLayersOff'));
  await openReplay(S.run.id);
  const ctl = page.locator('#run-layers');
  const names = await ctl.locator('label').allInnerTexts();
  for (const n of ['Planned legs', 'Trails', 'Swaths', 'Links and estimates', 'Contacts']) assert.ok(names.some((t) => t.trim() === n), `${n} toggle (${names})`);
  const onMap = () => page.evaluate(() => { const r = window.shoal.run.scene; return { trails: window.shoal.map.hasLayer(r.trailLayer), swaths: window.shoal.map.hasLayer(r.swathLayer), contacts: window.shoal.map.hasLayer(r.contactLayer) }; });
  assert.deepEqual(await onMap(), { trails: true, swaths: true, contacts: true });
  const contacts = await page.locator('.leaflet-overlay-pane path.leaflet-interactive').count();
  await ctl.locator('label:has-text("Trails") input').uncheck();
  await ctl.locator('label:has-text("Contacts") input').uncheck();
  assert.deepEqual(await onMap(), { trails: false, swaths: true, contacts: false });
  assert.ok(await page.locator('.leaflet-overlay-pane path.leaflet-interactive').count() < contacts, 'the contact markers are gone');
  await shot('run-09-layers-toggled');
  // the choice holds for the next run screen
  await openReplay(S.run.id);
  assert.deepEqual(await onMap(), { trails: false, swaths: true, contacts: false });
  assert.equal(await page.locator('#run-layers label:has-text("Trails") input').isChecked(), false);
  await page.locator('#run-layers label:has-text("Trails") input').check();
  await page.locator('#run-layers label:has-text("Contacts") input').check();
  assert.deepEqual(await onMap(), { trails: true, swaths: true, contacts: true });
});

test('no console errors on the run screens', () => {
  assert.deepEqual(problems, []);
});
