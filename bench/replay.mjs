// bench/replay.mjs — the operator post's browser benchmark (make e2e-bench): two long
// 6-vehicle runs of examples/missions/holes-20km2.json, flown as fast as shoald goes
// (run 1 stopped after 6 simulated hours, the issue's case; run 2 to its end, about
// 18 h) are stored, then each replay is opened in Debian's Chromium, with a long-task
// observer and a Chromium performance trace (build/bench/replay-trace-runN.json, for
// DevTools' Performance panel). Then a live run of the same plan at 600× for
// BENCH_LIVE_S (20) wall seconds: the map's frame intervals (target p95 < 33 ms). Prints the time from the click to the whole track drawn and
// the long tasks (main-thread tasks over 50 ms) meanwhile; exits non-zero past the
// targets (< 2 s, no task over 200 ms). Timings live here, never in the tests.
import { mkdirSync, readFileSync, existsSync } from 'node:fs';
import { join } from 'node:path';
import { ROOT, startShoald, stopShoald, launchChromium } from '../tests/e2e/lib.mjs';

const OPEN_TARGET_MS = 2000, TASK_TARGET_MS = 200;
const OUT = process.env.BENCH_OUT || join(ROOT, 'build', 'bench');
const MISSION = process.env.BENCH_MISSION || join(ROOT, 'examples', 'missions', 'holes-20km2.json');
const ROUNDS = Number(process.env.BENCH_ROUNDS || 3);

async function api(base, method, path, body) {
  const r = await fetch(base + path, { method, headers: body ? { 'Content-Type': 'application/json' } : {}, body: body ? (typeof body === 'string' ? body : JSON.stringify(body)) : undefined });
  const json = await r.json().catch(() => null);
  if (!r.ok) throw new Error(`${method} ${path}: ${r.status} ${JSON.stringify(json)}`);
  return json;
}

// The plan flown as fast as shoald goes, stopped once it has stored stopAtS simulated
// seconds (0: to its end).
async function storedRun(base, planId, seed, stopAtS) {
  const r = await api(base, 'POST', `/api/plans/${planId}/runs`, { seed, time_scale: 0, rate_hz: 1 });
  for (;;) {
    const run = await api(base, 'GET', `/api/runs/${r.id}`);
    if (!['queued', 'running', 'paused'].includes(run.state)) return run;
    // a second stop while the first one ends the run (its figures and gaps being
    // stored) is a 409: the run is ending, as asked
    if (stopAtS && (await api(base, 'GET', `/api/runs/${r.id}/telemetry?from=${stopAtS}&limit=1`)).length) await api(base, 'POST', `/api/runs/${r.id}/stop`).catch((e) => { if (!/: 409 /.test(e.message)) throw e; });
    await new Promise((res) => setTimeout(res, stopAtS ? 50 : 500));
  }
}

async function runs(base, fresh) {
  const got = fresh ? [] : await Promise.all([1, 2].map((id) => api(base, 'GET', `/api/runs/${id}`).catch(() => null)));
  if (got.length === 2 && got.every((r) => r && r.summary)) return got;
  const m = await api(base, 'POST', '/api/missions', readFileSync(MISSION, 'utf8'));
  const p = await api(base, 'POST', `/api/missions/${m.id}/plans`);
  // the issue's case (6 h of 6 vehicles), then the whole plan
  return [await storedRun(base, p.id, 8, 6 * 3600), await storedRun(base, p.id, 7, 0)];
}

async function countRows(base, run) {
  let n = 0;
  for (let v = 1; v <= run.summary.energy_wh.length; v++) {
    for (let from = 0; ;) {
      const pg = await api(base, 'GET', `/api/runs/${run.id}/telemetry?vehicle=${v}&from=${from}&limit=1000`);
      n += pg.length;
      if (pg.length < 1000) break;
      from = pg[pg.length - 1].t_s + 1e-6;
    }
  }
  return n;
}

// One opening of the replay in a new page: from the click to the first view (the screen
// and the first part of the track drawn, the scrubber usable) and to the whole track
// (the scrubber at its end), and the long tasks meanwhile.
async function openOnce(browser, base, run, tracePath) {
  const page = await browser.newPage({ viewport: { width: 1600, height: 1000 } });
  await page.addInitScript(() => {
    window.__longTasks = [];
    new PerformanceObserver((l) => { for (const e of l.getEntries()) window.__longTasks.push({ start: e.startTime, ms: e.duration }); }).observe({ type: 'longtask', buffered: true });
  });
  await page.goto(`${base}/#/runs`);
  await page.waitForFunction(() => document.body.dataset.ready === '#/runs');
  if (tracePath) await browser.startTracing(page, { path: tracePath, screenshots: false, categories: ['devtools.timeline', 'disabled-by-default-devtools.timeline'] });
  const t0 = await page.evaluate(() => { window.__longTasks = []; return performance.now(); });
  await page.evaluate((id) => { location.hash = `#/runs/${id}`; }, run.id);
  await page.waitForFunction((id) => document.body.dataset.ready === `#/runs/${id}` && document.querySelector('#scrubber') && Number(document.querySelector('#frames')?.textContent) > 0, run.id, { timeout: 120000, polling: 20 });
  const tFirst = await page.evaluate(() => performance.now());
  // (the post before issue 19 had no shoal.run and drew the track before the screen was ready)
  await page.waitForFunction(() => (document.querySelector('#panel').dataset.track === 'loaded' || !window.shoal.run) && !document.querySelector('#loading')
    && Number(document.querySelector('#scrubber').value) >= Number(document.querySelector('#scrubber').max) - 1, null, { timeout: 120000, polling: 20 });
  const t1 = await page.evaluate(() => performance.now());
  // and the page answers: a frame gets painted within the next task
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0))));
  if (tracePath) await browser.stopTracing();
  const lt = await page.evaluate((s) => window.__longTasks.filter((e) => e.start >= s - 1), t0);
  await page.close();
  return { first: tFirst - t0, open: t1 - t0, worst: lt.reduce((a, e) => Math.max(a, e.ms), 0), n50: lt.length, n200: lt.filter((e) => e.ms > TASK_TARGET_MS).length, total: lt.reduce((a, e) => a + e.ms, 0) };
}

// A live run of the plan at 600× opened in a page: the intervals between the map's
// animation frames over LIVE_S wall seconds (p50, p95, p99) and the long tasks meanwhile.
const LIVE_S = Number(process.env.BENCH_LIVE_S || 20), FRAME_TARGET_MS = 33;
async function liveOnce(browser, base, planId) {
  const r = await api(base, 'POST', `/api/plans/${planId}/runs`, { seed: 9, time_scale: 600, rate_hz: 2 });
  const page = await browser.newPage({ viewport: { width: 1600, height: 1000 } });
  await page.addInitScript(() => {
    window.__longTasks = [];
    new PerformanceObserver((l) => { for (const e of l.getEntries()) window.__longTasks.push({ start: e.startTime, ms: e.duration }); }).observe({ type: 'longtask', buffered: true });
  });
  try {
    await page.goto(`${base}/#/runs/${r.id}`);
    await page.waitForFunction(() => Number(document.querySelector('#frames')?.textContent) > 5, null, { timeout: 60000 });
    const res = await page.evaluate((ms) => new Promise((done) => {
      const gaps = [], t0 = performance.now(); let last = t0;
      window.__longTasks = [];
      const f0 = Number(document.querySelector('#frames').textContent);
      const step = (now) => {
        gaps.push(now - last); last = now;
        if (now - t0 < ms) requestAnimationFrame(step);
        else done({ gaps, frames: Number(document.querySelector('#frames').textContent) - f0, lt: window.__longTasks.map((e) => e.ms) });
      };
      requestAnimationFrame(step);
    }), LIVE_S * 1000);
    const g = res.gaps.slice(1).sort((a, b) => a - b), q = (x) => g[Math.min(g.length - 1, Math.floor(x * g.length))];
    return { p50: q(0.5), p95: q(0.95), p99: q(0.99), telemetry: res.frames, n50: res.lt.length, worst: Math.max(0, ...res.lt) };
  } finally {
    await api(base, 'POST', `/api/runs/${r.id}/stop`).catch(() => {});
    await page.close();
  }
}

async function main() {
  mkdirSync(OUT, { recursive: true });
  // the stored run is kept (build/bench/replay.db) for the next time: flying it takes minutes
  const db = join(OUT, 'replay.db'), fresh = !existsSync(db);
  const bin = existsSync(join(ROOT, 'build', 'shoald')) ? join(ROOT, 'build', 'shoald') : undefined;
  if (bin) process.env.SHOALD_BIN = bin;
  // BENCH_WEB_ROOT: another web/ (an older post, for the timings before a change)
  const { server, base } = await startShoald(db, process.env.BENCH_WEB_ROOT ? ['--web-root', process.env.BENCH_WEB_ROOT] : []);
  let browser, failed = false;
  try {
    const list = await runs(base, fresh);
    browser = await launchChromium();
    for (const run of list) {
      const rows = await countRows(base, run);
      const events = (await api(base, 'GET', `/api/runs/${run.id}/events?after=0&limit=1000`)).length;
      console.log(`run ${run.id}: ${run.state}, ${(run.summary.duration_s / 3600).toFixed(2)} h simulated, ${run.summary.energy_wh.length} vehicles, ${rows} telemetry rows, ${events >= 1000 ? '≥ 1000' : events} events`);
      const results = [];
      for (let k = 0; k < ROUNDS; k++) results.push(await openOnce(browser, base, run, k === 0 ? join(OUT, `replay-trace-run${run.id}.json`) : null));
      const med = (f) => results.map(f).sort((a, b) => a - b)[Math.floor(results.length / 2)];
      for (const [i, r] of results.entries()) console.log(`  round ${i + 1}: first view ${r.first.toFixed(0)} ms · whole track ${r.open.toFixed(0)} ms · longest task ${r.worst.toFixed(0)} ms · ${r.n50} long tasks (> 50 ms), ${r.n200} over ${TASK_TARGET_MS} ms, ${r.total.toFixed(0)} ms in them`);
      const open = med((r) => r.open), worst = Math.max(...results.map((r) => r.worst));
      console.log(`  run ${run.id}: first view (median) ${med((r) => r.first).toFixed(0)} ms · whole track (median of ${results.length}) ${open.toFixed(0)} ms (target < ${OPEN_TARGET_MS}) · longest task ${worst.toFixed(0)} ms (target < ${TASK_TARGET_MS}) · trace ${join(OUT, `replay-trace-run${run.id}.json`)}`);
      failed = failed || open >= OPEN_TARGET_MS || worst >= TASK_TARGET_MS;
    }
    if (LIVE_S > 0) {
      const lv = await liveOnce(browser, base, list[0].plan_id);
      console.log(`live run at 600× (6 vehicles, ${LIVE_S} s): map frame p50 ${lv.p50.toFixed(1)} ms · p95 ${lv.p95.toFixed(1)} ms (target < ${FRAME_TARGET_MS}) · p99 ${lv.p99.toFixed(1)} ms · ${lv.telemetry} telemetry frames shown · ${lv.n50} long tasks, the longest ${lv.worst.toFixed(0)} ms`);
      failed = failed || lv.p95 >= FRAME_TARGET_MS;
    }
  } finally {
    if (browser) await browser.close();
    await stopShoald(server);
  }
  if (failed) { console.log('replay benchmark: over target'); process.exitCode = 1; }
}

main().catch((e) => { console.error(e); process.exitCode = 2; });
