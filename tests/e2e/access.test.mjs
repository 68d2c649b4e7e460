// access.test.mjs — the operator post on a server that needs tokens (issue 9), in
// Debian's Chromium against a real shoald whose fresh database holds an operator's and
// a viewer's token (made with `shoald token create`, as an administrator would): the
// post asks for a token, refuses a wrong one, shows the role, hides every write action
// from the viewer (who still watches a run live over the websocket), and gives them
// back to the operator. Screenshots go to $E2E_OUT like the operator tests'.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdtempSync, mkdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { ROOT, OUT, SHOALD, startShoald, stopShoald, launchChromium, openPage } from './lib.mjs';

let server, dir, base, browser, page, operator, viewer;
const problems = [];

const shot = (name) => page.screenshot({ path: join(OUT, `${name}.png`) });
const api = async (token, method, path, body) => {
  const headers = { Authorization: `Bearer ${token}` };
  if (body) headers['Content-Type'] = 'application/json';
  const r = await fetch(base + path, { method, headers, body: body ? JSON.stringify(body) : undefined });
  return { status: r.status, json: await r.json().catch(() => null) };
};
const screenReady = (hash) => page.waitForFunction((h) => document.body.dataset.ready === h, hash, { timeout: 30000 });
const token = (role, name, db) => execFileSync(SHOALD, ['token', 'create', '--role', role, '--name', name, '--db', db,
  '--migrations', join(ROOT, 'migrations')], { encoding: 'utf8', stdio: ['ignore', 'pipe', 'ignore'] }).trim();

async function signIn(t) {
  await page.waitForSelector('#signin:not([hidden])');
  await page.fill('#token-input', t);
  await page.click('#token-submit');
}

before(async () => {
  mkdirSync(OUT, { recursive: true });
  dir = mkdtempSync(join(tmpdir(), 'shoal-e2e-access-'));
  const db = join(dir, 'shoal.db');
  operator = token('operator', 'ops', db);
  viewer = token('viewer', 'screen', db);
  ({ server, base } = await startShoald(db, ['--demo', join(ROOT, 'examples', 'missions', 'three-areas.json')]));
  browser = await launchChromium();
  // the 401s of the wrong token are the server doing its job
  page = await openPage(browser, [1400, 900], /status of 401/, problems);
});

after(async () => {
  if (browser) await browser.close();
  await stopShoald(server);
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test('the post asks for a token and refuses a wrong one', async () => {
  const cfg = await (await fetch(`${base}/api/config`)).json();
  assert.equal(cfg.auth, 'token');
  assert.equal((await fetch(`${base}/api/missions`)).status, 401);
  await page.goto(`${base}/#/missions`);
  await page.waitForSelector('#signin:not([hidden])');
  await shot('20-signin');
  await signIn('shoal_0000000000000000000000000000000000000000deadbeef');
  await page.waitForFunction(() => /unknown or revoked/.test(document.querySelector('#token-error').textContent));
  assert.equal(await page.isVisible('#signin'), true);
});

test('a viewer sees the missions and a live run, and no write action', async () => {
  await signIn(viewer);
  await screenReady('#/missions');
  assert.equal(await page.locator('#who').innerText(), 'screen · viewer');
  assert.equal(await page.evaluate(() => document.body.dataset.role), 'viewer');
  await page.waitForSelector('#mission-list a, table a[href^="#/missions/"]');
  assert.equal(await page.isVisible('#new-mission'), false);
  assert.equal(await page.locator('button:has-text("Delete")').first().isVisible(), false);
  assert.equal(await page.locator('button:has-text("Duplicate")').first().isVisible(), false);
  await shot('21-viewer-missions');
  // the mission editor: readable, but no Save or Plan
  const list = await api(viewer, 'GET', '/api/missions');
  const id = list.json.missions[0].id;
  await page.goto(`${base}/#/missions/${id}`);
  await screenReady(`#/missions/${id}`);
  assert.equal(await page.isVisible('#save'), false);
  assert.equal(await page.isVisible('#plan'), false);
  // the server refuses the viewer's writes whatever the page shows
  assert.equal((await api(viewer, 'POST', `/api/missions/${id}/plans`, {})).status, 403);
  // the operator plans and starts a run; the viewer watches it live
  const plan = await api(operator, 'POST', `/api/missions/${id}/plans`, {});
  assert.equal(plan.status, 201);
  await page.goto(`${base}/#/plans/${plan.json.id}`);
  await screenReady(`#/plans/${plan.json.id}`);
  assert.equal(await page.isVisible('#start-run'), false);
  assert.equal(await page.isVisible('#replan'), false);
  const exportHref = await page.locator('a[href*="export?format=geojson"]').getAttribute('href');
  assert.match(exportHref, /access_token=/, 'a download link carries the token');
  assert.equal((await fetch(base + exportHref)).status, 200);
  const run = await api(operator, 'POST', `/api/plans/${plan.json.id}/runs`, { seed: 3, time_scale: 30, rate_hz: 4 });
  assert.equal(run.status, 201);
  await page.goto(`${base}/#/runs/${run.json.id}`);
  await screenReady(`#/runs/${run.json.id}`);
  await page.waitForFunction(() => document.querySelector('#ws-state').textContent === 'telemetry open');
  await page.waitForFunction(() => Number(document.querySelector('#frames')?.textContent) > 4, null, { timeout: 30000 });
  assert.equal(await page.isVisible('#pause'), false);
  assert.equal(await page.isVisible('#stop'), false);
  await shot('22-viewer-run-live');
  assert.equal((await api(viewer, 'POST', `/api/runs/${run.json.id}/pause`)).status, 403);
  assert.equal((await api(operator, 'POST', `/api/runs/${run.json.id}/stop`)).status, 200);
});

test('signed out and in again as the operator, the write actions are back', async () => {
  await page.goto(`${base}/#/missions`);
  await screenReady('#/missions');
  await page.click('#sign-out');
  await signIn(operator);
  await screenReady('#/missions');
  assert.equal(await page.locator('#who').innerText(), 'ops · operator');
  assert.equal(await page.isVisible('#new-mission'), true);
  assert.equal(await page.locator('button:has-text("Delete")').first().isVisible(), true);
  await shot('23-operator-missions');
  assert.deepEqual(problems, []);
});
