// lib.mjs — what the browser test files share: free loopback ports, a real shoald
// started on them (and stopped), and Debian's Chromium launched headless for
// playwright-core. Not a test file itself (node --test picks *.test.mjs).
import { spawn } from 'node:child_process';
import { join, resolve } from 'node:path';
import net from 'node:net';
import { chromium } from 'playwright-core';

export const ROOT = resolve(import.meta.dirname, '..', '..');
export const OUT = process.env.E2E_OUT || join(ROOT, 'build', 'test-output', 'e2e');
export const SHOALD = process.env.SHOALD_BIN || join(ROOT, 'build', 'shoald');
export const SHOAL = process.env.SHOAL_BIN || join(ROOT, 'build', 'shoal');
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';

function freePort() {
  return new Promise((res, rej) => {
    const s = net.createServer();
    s.once('error', rej);
    s.listen(0, '127.0.0.1', () => { const p = s.address().port; s.close(() => res(p)); });
  });
}

// shoald on two free ports with the checkout's web root, migrations and vehicles and
// the extra arguments; resolves once /api/health answers: { server, base, port, wsPort }.
export async function startShoald(db, extra = []) {
  const port = await freePort();
  let wsPort = await freePort();
  while (wsPort === port) wsPort = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const server = spawn(SHOALD, ['--port', String(port), '--ws-port', String(wsPort), '--db', db,
    '--web-root', join(ROOT, 'web'), '--migrations', join(ROOT, 'migrations'), '--vehicles', join(ROOT, 'engine', 'vehicles'),
    '--workers', '2', '--log-level', 'warn', ...extra], { stdio: ['ignore', 'inherit', 'inherit'] });
  const end = Date.now() + 15000;
  for (;;) {
    try { if ((await fetch(`${base}/api/health`)).ok) break; } catch { /* not yet */ }
    if (Date.now() > end) throw new Error(`shoald did not answer ${base}/api/health in 15 s`);
    await new Promise((r) => setTimeout(r, 100));
  }
  return { server, base, port, wsPort };
}

export async function stopShoald(server) {
  if (!server) return;
  server.kill('SIGTERM');
  await new Promise((r) => server.once('exit', r));
}

export function launchChromium() {
  return chromium.launch({
    executablePath: CHROMIUM,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-quic', '--no-first-run',
      '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage'],
  });
}

// A page of the browser at viewport [w, h] that accepts dialogs and pushes every page
// error, and every console error but the answers the test provokes on purpose (Chromium
// logs each 4xx as one: `expected`, e.g. /status of 422/), onto problems.
export async function openPage(browser, [width, height], expected, problems) {
  const page = await browser.newPage({ viewport: { width, height } });
  page.setDefaultTimeout(20000);
  page.on('console', (m) => { if (m.type() === 'error' && !expected.test(m.text())) problems.push(`console: ${m.text()}`); });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('dialog', (d) => d.accept());
  return page;
}

// JSON calls to a started shoald (srv from startShoald): the answer, or a throw with
// the status and the body when it is not 2xx.
export function apiOf(srv) {
  return async (method, path, body) => {
    const r = await fetch(`${srv.base}${path}`, { method, headers: body ? { 'Content-Type': 'application/json' } : {}, body: body ? JSON.stringify(body) : undefined });
    const j = await r.json();
    if (!r.ok) throw new Error(`${method} ${path}: ${r.status} ${JSON.stringify(j)}`);
    return j;
  };
}

// Waits until the post has drawn the screen of hash (app.js sets body[data-ready]).
export const waitScreen = (page, hash) => page.waitForFunction((h) => document.body.dataset.ready === h, hash, { timeout: 30000 });
