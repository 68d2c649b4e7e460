// rehearsal.test.mjs — rehearsals on the post (issue 25), in Debian's Chromium against a
// real shoald: the plan screen's Rehearse form starts a batch, the rehearsal screen's
// progress bar follows it over the websocket to the end, the histograms are drawn with
// the plan's figure, the pod is judged in words, and a seed that went wrong (a thruster
// fault, said in the run's outcome line) opens as a replayable run of that seed. The mission
// is tests/data/mc-box.json (a small box: a seed takes a fraction of a second).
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
  dir = mkdtempSync(join(tmpdir(), 'shoal-e2e-reh-'));
  srv = await startShoald(join(dir, 'shoal.db'), ['--demo', '', '--rehearsal-threads', '2']);
  browser = await launchChromium();
  // the one refusal the test asks for (a fault for vehicle 9) is the browser's 422 line
  page = await openPage(browser, [1600, 1000], /status of 422/, problems);
});
after(async () => {
  await browser?.close();
  await stopShoald(srv?.server);
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test('a rehearsal from the plan screen: progress to the end, histograms with the plan marked, a bad seed replayed', async () => {
  const doc = JSON.parse(readFileSync(join(ROOT, 'tests', 'data', 'mc-box.json'), 'utf8'));
  const m = await api('POST', '/api/missions', doc);
  const plan = await api('POST', `/api/missions/${m.id}/plans`);
  await page.goto(`${srv.base}/#/plans/${plan.id}`);
  await screenReady(`#/plans/${plan.id}`);
  // a fault for a vehicle the plan has not: the server's reason beside the field
  await page.fill('#rehearse-form input[name=faults]', 'thruster:9@600');
  await page.click('#rehearse');
  await page.waitForFunction(() => /vehicle/.test(document.querySelector('#rehearse-form [data-field=faults]').parentElement.querySelector('.field-error').textContent));
  // twelve seeds, the vehicle's thruster failing at 600 s in each
  await page.fill('#rehearse-form input[name=runs]', '12');
  await page.fill('#rehearse-form input[name=faults]', 'thruster:1@600');
  await page.screenshot({ path: join(OUT, 'reh-01-form.png') });
  await page.click('#rehearse');
  await page.waitForFunction(() => /^#\/rehearsals\/\d+$/.test(location.hash) && document.body.dataset.ready === location.hash, null, { timeout: 30000 });
  const rid = Number(await page.evaluate(() => location.hash.split('/')[2]));
  // the bar reaches the end and the state says finished (the websocket carries it)
  await page.waitForFunction(() => document.querySelector('#rehearsal-state')?.textContent === 'finished', null, { timeout: 240000 });
  assert.equal(await page.evaluate(() => document.querySelector('#rehearsal-progress').value), 12);
  await page.locator('#rehearsal-histograms figure').first().waitFor();
  const counts = await page.$$eval('#rehearsal-histograms figure', (fs) => fs.map((f) => Number(f.dataset.n)));
  assert.deepEqual(counts.slice(0, 3), [12, 12, 12], 'pod, duration and energy: one value a seed (one vehicle)');
  assert.match(await page.locator('#rehearsal-pod').innerText(), /objects placed: pod .* planned/);
  // every seed lost its vehicle: each is listed with its reason and a replay button
  const bad = await page.$$eval('#rehearsal-bad li', (li) => li.map((x) => x.textContent));
  assert.equal(bad.length, 12);
  assert.match(bad[0], /^seed 1: vehicle 1 lost its thruster at 600 s/); // the run's own outcome line
  await page.screenshot({ path: join(OUT, 'reh-02-results.png'), fullPage: true });
  // the API says the same as the screen
  const r = await api('GET', `/api/rehearsals/${rid}`);
  assert.equal(r.state, 'finished');
  assert.equal(r.summary.runs, 12);
  // the third bad seed replayed as a run of that seed
  await page.click('#rehearsal-bad li:nth-child(3) button.replay-seed');
  await page.waitForFunction(() => /^#\/runs\/\d+$/.test(location.hash) && document.body.dataset.ready === location.hash, null, { timeout: 30000 });
  const run = await api('GET', `/api/runs/${await page.evaluate(() => location.hash.split('/')[2])}`);
  assert.equal(run.seed, 3);
  assert.equal(run.faults, 'thruster:1@600');
  await page.screenshot({ path: join(OUT, 'reh-03-replay.png') });
  // the plan screen lists the rehearsal
  await page.goto(`${srv.base}/#/plans/${plan.id}`);
  await screenReady(`#/plans/${plan.id}`);
  await page.waitForFunction((id) => document.querySelector('#plan-rehearsals')?.textContent.includes(`rehearsal ${id}`), rid);
  assert.deepEqual(problems, []);
});
