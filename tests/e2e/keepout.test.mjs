// keepout.test.mjs — keep-outs on the post (issue 16), in Debian's Chromium against a
// real shoald: the plan screen says whether the plan meets the requirements beside
// whether it is feasible, with the clearance and what the keep-outs take of each area;
// a run whose vehicle drifts into a keep-out shows it in the summary and the log. The
// mission is tests/data/wreck-current.json (a wreck inside the area, a 1.1 m/s current
// across the lanes); the drift comes from a navigation fault over the API. Beside it, a
// fault injected from the live run screen reaches the run (POST /api/runs/{id}/faults).
// The plan screen's comms windows (issue 22): the buoy's radio windows to the post, the
// TDMA slots, and for a partition spread beyond the modem range its sub-groups and relays;
// without the buoy, the leader's surfacings to report.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { ROOT, OUT, startShoald, stopShoald, launchChromium, openPage, apiOf, waitScreen } from './lib.mjs';

let dir, srv, browser, page;
const problems = [];

const api = (method, path, body) => apiOf(srv)(method, path, body);
const screenReady = (hash) => waitScreen(page, hash);

before(async () => {
  dir = mkdtempSync(join(tmpdir(), 'shoal-e2e-ko-'));
  srv = await startShoald(join(dir, 'shoal.db'), ['--demo', '']);
  browser = await launchChromium();
  page = await openPage(browser, [1600, 1000], /^$/, problems);
});
after(async () => {
  await browser?.close();
  await stopShoald(srv?.server);
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test('keep-outs: the plan meets or misses the requirements apart from feasibility; a drift in is counted and logged', async () => {
  const doc = JSON.parse(readFileSync(join(ROOT, 'tests', 'data', 'wreck-current.json'), 'utf8'));
  const m = await api('POST', '/api/missions', doc);
  const plan = await api('POST', `/api/missions/${m.id}/plans`);
  assert.equal(plan.summary.keepout_m, 0, 'no leg within a clearance');
  await page.goto(`${srv.base}/#/plans/${plan.id}`);
  await screenReady(`#/plans/${plan.id}`);
  assert.equal(await page.locator('#feasible').innerText(), plan.summary.feasible ? 'feasible' : 'not feasible');
  const meets = await page.locator('#meets').innerText();
  assert.match(meets, plan.summary.meets_requirements ? /^meets the requirements$/ : /^short of the requirements in shelf-box$/);
  assert.match(await page.locator('#plan-keepouts td').innerText(), /clearance 6\.3 m · no leg within it/);
  assert.match(await page.locator('#plan-areas tr:nth-child(2) td:nth-last-child(3)').innerText(), /m² \/ /);
  // what the water lets the side-scan see there, and the navigation budget (issue 22)
  assert.match(await page.locator('#plan-areas tr:nth-child(2) td.sonar-range').innerText(), /^\d+\.\d m · (the range setting|noise|surface reverberation|refraction)/);
  assert.match(await page.locator('#plan-navigation td').innerText(), /m at worst \(2σ\), .* budget \d+\.\d m · USBL reach \d+ %/);
  // the area's predicted error against what its overlap absorbs (within: no widening)
  assert.match(await page.locator('#plan-areas tr:nth-child(2) td.nav-overlap').innerText(), /^\d+\.\d m \/ \d+\.\d m$/);
  // the comms plan: the TDMA slot, the post's windows, the picture age per phase
  assert.match(await page.locator('#plan-comms td').innerText(), /^TDMA slot 4\.0 s \(\d\.\d\d s needed\), cycle \d+ s · .* post reached \d+ % of the leader's time/);
  assert.deepEqual(await page.locator('#plan-picture tr td:first-child').allInnerTexts(), ['transit', 'survey shelf-box', 'return']);
  // the comms windows: the buoy's radio windows to the post as planned, the slots, one group
  const windows = plan.summary.comms.post_windows;
  assert.equal(await page.locator('#plan-radio-windows tr').count(), 1 + windows.length);
  assert.match(await page.locator('#plan-radio-windows tr:nth-child(2)').innerText(), /^0:00:00\s+\d+:\d\d:\d\d\s+\d+:\d\d:\d\d$/);
  assert.match(await page.locator('#plan-slots').innerText(), /^TDMA cycle 8 s: vehicle 1 at 0 s, buoy at 4 s$/);
  assert.match(await page.locator('#plan-subgroups-none').innerText(), /^every member within 3000 m of the leader: one group, no relay$/);
  assert.equal(await page.locator('#plan-reform').count(), 0);
  await page.screenshot({ path: join(OUT, 'ko-01-plan.png') });

  // the run: flat out, the navigation fault at 20,500 s pushes vehicle 1 into the wreck
  const run = await api('POST', `/api/plans/${plan.id}/runs`, { seed: 1, time_scale: 0, rate_hz: 1, faults: 'nav:1@20500' });
  const end = Date.now() + 120000;
  let s;
  for (;;) {
    const r = await api('GET', `/api/runs/${run.id}`);
    if (['finished', 'failed', 'stopped'].includes(r.state)) { s = r.summary; break; }
    assert.ok(Date.now() < end, `run ${run.id} still ${r.state}`);
    await new Promise((res) => setTimeout(res, 250));
  }
  assert.ok(s.keepout_entries >= 1 && s.keepout_s > 0, JSON.stringify(s));
  await page.goto(`${srv.base}/#/runs/${run.id}`);
  await screenReady(`#/runs/${run.id}`);
  await page.locator('#summary-table').waitFor();
  const row = await page.locator('#summary-table tr:has(th:text-is("Keep-outs")) td').innerText();
  assert.match(row, new RegExp(`^${s.keepout_entries} entries, \\d+ s inside$`));
  // the log has the entries (a kind of its own, in the alarm colour)
  await page.waitForFunction(() => document.querySelector('#ev-chips')?.textContent.includes('keepout'));
  await page.screenshot({ path: join(OUT, 'ko-02-run.png') });
  assert.deepEqual(problems, []);
});

test('comms windows: a partition spread beyond the modem range shows its re-forming and its relay', async () => {
  // tests/data/comms-strip.json: three vehicles on 7 km lanes, re-formed in tiles, vehicle
  // 2 beyond the leader at times and relayed by vehicle 3 (issue 22)
  const doc = JSON.parse(readFileSync(join(ROOT, 'tests', 'data', 'comms-strip.json'), 'utf8'));
  const m = await api('POST', '/api/missions', doc);
  const plan = await api('POST', `/api/missions/${m.id}/plans`);
  const c = plan.summary.comms;
  assert.ok(c.reform?.taken && c.sub_groups.length >= 1, JSON.stringify(c.reform));
  await page.goto(`${srv.base}/#/plans/${plan.id}`);
  await screenReady(`#/plans/${plan.id}`);
  assert.match(await page.locator('#plan-comms td').innerText(), /m modem reach \(\d+ m from the leader, 1 relayed\)/);
  assert.match(await page.locator('#plan-slots').innerText(), /^TDMA cycle 16 s: vehicle 1 at 0 s, vehicle 2 at 4 s, vehicle 3 at 8 s, buoy at 12 s$/);
  const rows = await page.locator('#plan-subgroups tr').allInnerTexts();
  assert.equal(rows.length, 1 + c.sub_groups.length);
  const g = c.sub_groups.find((x) => x.relay);
  assert.match(await page.locator(`#plan-subgroups tr:has(td:first-child:text-is("${g.vehicle}")) td:nth-child(2)`).innerText(), new RegExp(`^${g.relay}$`));
  assert.equal(await page.locator(`#plan-subgroups tr:has(td:first-child:text-is("${g.vehicle}")) td:last-child`).innerText(), 'none');
  assert.match(await page.locator('#plan-reform').innerText(), /^Re-formed to work in \d+ m tiles: \d+ → \d+ m from the leader, \d+:\d\d:\d\d → 0:00:00 out of reach, /);
  assert.ok(await page.locator('#plan-radio-windows tr').count() >= 2);
  await page.screenshot({ path: join(OUT, 'ko-03-comms.png') });
  assert.deepEqual(problems, []);
});

test('comms windows without the buoy: the leader\'s surfacings to report are the windows', async () => {
  // examples/missions/convex.json with fleet.buoy false: no relay buoy, so the leader
  // surfaces every report interval to reach the post by radio (issue 22)
  const doc = JSON.parse(readFileSync(join(ROOT, 'examples', 'missions', 'convex.json'), 'utf8'));
  doc.fleet.buoy = false;
  const m = await api('POST', '/api/missions', doc);
  const plan = await api('POST', `/api/missions/${m.id}/plans`);
  const c = plan.summary.comms;
  const radio = plan.summary.navigation.fix_schedule.filter((f) => f.reason === 'radio');
  assert.equal(c.buoy, false);
  assert.ok(radio.length >= 5 && c.post_windows.length >= radio.length, JSON.stringify(c.post_windows));
  await page.goto(`${srv.base}/#/plans/${plan.id}`);
  await screenReady(`#/plans/${plan.id}`);
  assert.match(await page.locator('#plan-radio-windows tr:first-child').innerText(), /^Leader up to report, from/);
  assert.equal(await page.locator('#plan-radio-windows tr').count(), 1 + c.post_windows.length);
  assert.equal(await page.locator('path.radio-surfacing').count(), radio.length);
  assert.match(await page.locator('#plan-slots').innerText(), /buoy \(none: unused\) at 4 s$/);
  await page.screenshot({ path: join(OUT, 'ko-04-no-buoy.png') });
  assert.deepEqual(problems, []);
});

test('a fault injected from the live run screen happens to that vehicle', async () => {
  const doc = JSON.parse(readFileSync(join(ROOT, 'tests', 'data', 'wreck-current.json'), 'utf8'));
  const m = await api('POST', '/api/missions', doc);
  const plan = await api('POST', `/api/missions/${m.id}/plans`);
  const run = await api('POST', `/api/plans/${plan.id}/runs`, { seed: 2, time_scale: 20, rate_hz: 2 });
  await page.goto(`${srv.base}/#/runs/${run.id}`);
  await screenReady(`#/runs/${run.id}`);
  await page.locator('#inject-fault:not([disabled])').waitFor();
  await page.selectOption('#fault-kind', 'comms');
  await page.selectOption('#fault-vehicle', '1');
  await page.click('#inject-fault');
  // the run's own events say it: vehicle 1's modem falls silent
  const end = Date.now() + 60000;
  for (;;) {
    const evs = await api('GET', `/api/runs/${run.id}/events?after=0&limit=1000`);
    if (evs.some((e) => e.body.kind === 'fault' && /^vehicle 1: modem silent/.test(e.body.text))) break;
    assert.ok(Date.now() < end, `no comms fault in the events: ${JSON.stringify(evs.filter((e) => e.body.kind === 'fault'))}`);
    await new Promise((res) => setTimeout(res, 200));
  }
  await page.screenshot({ path: join(OUT, 'ko-03-fault-injected.png') });
  await api('POST', `/api/runs/${run.id}/stop`);
  assert.deepEqual(problems, []);
});
