// draw-tools.test.mjs — the mission editor's shape tools and the map's labels (issue
// 19), in Debian's Chromium against a real shoald: a rectangle from two corners, a
// circle as a polygon of the stated number of vertices (an exclusion zone here), an
// area grown and shrunk by a distance (and a shrink past nothing refused in words), the
// mission saved with them (the server validates every shape); the unit choice on the
// editor's area labels; the graticule's labels never "122°-0.0′W" (the line's value a
// hair off the round number). Each step waits for what it checks.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, mkdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { OUT, startShoald, stopShoald, launchChromium, openPage } from './lib.mjs';

let dir, srv, browser, page;
const problems = [];
const shot = (name) => page.screenshot({ path: join(OUT, `${name}.png`) });
const screenReady = (hash) => page.waitForFunction((h) => document.body.dataset.ready === h, hash, { timeout: 30000 });
const doc = () => page.evaluate(() => window.shoal.editor.doc());
// the area of a ring of [lon, lat] in m² (equirectangular about its first point: the
// shapes here are a few hundred metres across)
function areaM2(ring) {
  const R = 6371008.8, d = Math.PI / 180, kx = R * d * Math.cos(ring[0][1] * d), ky = R * d;
  let s = 0;
  for (let k = 0; k < ring.length - 1; k++) s += ring[k][0] * kx * ring[k + 1][1] * ky - ring[k + 1][0] * kx * ring[k][1] * ky;
  return Math.abs(s / 2);
}

before(async () => {
  mkdirSync(OUT, { recursive: true });
  dir = mkdtempSync(join(tmpdir(), 'shoal-e2e-draw-'));
  srv = await startShoald(join(dir, 'shoal.db'), ['--demo', '']);
  browser = await launchChromium();
  page = await openPage(browser, [1600, 1000], /^$/, problems);
  page.on('dialog', (d) => d.accept());
});
after(async () => {
  await browser?.close();
  await stopShoald(srv?.server);
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test('rectangle, circle of N vertices, offset: drawn, grown, shrunk, refused in words, saved', async () => {
  await page.goto(`${srv.base}/#/missions/new`);
  await screenReady('#/missions/new');
  await page.evaluate(() => localStorage.removeItem('shoal.circleVertices'));
  await page.evaluate(() => window.shoal.map.setView([50.31, -4.16], 15, { animate: false }));
  await page.click('button.tab[data-tab="areas"]');
  const box = await page.locator('#map').boundingBox();
  const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  // a rectangle: two opposite corners
  await page.click('#draw-rectangle');
  await page.mouse.click(cx - 200, cy - 120);
  await page.mouse.click(cx + 100, cy + 60);
  await page.locator('#area-list li').first().waitFor();
  let d = await doc();
  const rect = d.areas.features[0].geometry.coordinates[0];
  assert.equal(rect.length, 5, 'four corners and the closing one');
  const lons = new Set(rect.map((p) => p[0])), lats = new Set(rect.map((p) => p[1]));
  assert.equal(lons.size, 2, 'edges along the meridians');
  assert.equal(lats.size, 2, 'and the parallels');
  const a0 = areaM2(rect);
  const [w, hgt] = await page.evaluate(([r]) => { const m = window.shoal.map; const lo = [...new Set(r.map((p) => p[0]))], la = [...new Set(r.map((p) => p[1]))]; return [m.distance([la[0], lo[0]], [la[0], lo[1]]), m.distance([la[0], lo[0]], [la[1], lo[0]])]; }, [rect]);

  // a circle of 24 vertices, as an exclusion zone
  await page.fill('#circle-vertices', '24');
  await page.press('#circle-vertices', 'Tab');
  await page.selectOption('#draw-as', 'exclusion');
  await page.click('#draw-circle');
  await page.mouse.click(cx + 250, cy - 50);
  await page.mouse.click(cx + 330, cy - 50);
  await page.locator('#exclusion-list li').first().waitFor();
  d = await doc();
  const circ = d.exclusions.features[0].geometry.coordinates[0];
  assert.equal(circ.length, 25, '24 vertices and the closing one');
  const r = await page.evaluate(([c]) => { const m = window.shoal.map; const n = c.length - 1; const lat = c.slice(0, n).reduce((a, p) => a + p[1], 0) / n, lon = c.slice(0, n).reduce((a, p) => a + p[0], 0) / n; return c.slice(0, n).map((p) => m.distance([lat, lon], [p[1], p[0]])); }, [circ]);
  const mean = r.reduce((a, x) => a + x, 0) / r.length;
  assert.ok(r.every((x) => Math.abs(x - mean) < 0.5), `every vertex on the circle (${Math.min(...r).toFixed(2)}–${Math.max(...r).toFixed(2)} m)`);
  const px = await page.evaluate(() => { const m = window.shoal.map; return m.distance(m.containerPointToLatLng([0, 0]), m.containerPointToLatLng([80, 0])); });
  assert.ok(Math.abs(mean - px) < 0.1 * px, `the radius is the one drawn (${mean.toFixed(1)} m, 80 px = ${px.toFixed(1)} m)`);
  assert.equal(await page.evaluate(() => localStorage.getItem('shoal.circleVertices')), '24', 'the count is kept');
  await shot('ed-12-rectangle-and-circle');

  // the rectangle grown by 50 m: (w + 100)(h + 100)
  await page.click('#area-list li');
  await page.locator('#offset-form').waitFor();
  await page.fill('#offset-m', '50');
  await page.click('#offset-apply');
  d = await doc();
  const grown = areaM2(d.areas.features[0].geometry.coordinates[0]);
  const want = (w + 100) * (hgt + 100);
  assert.ok(Math.abs(grown - want) < 0.01 * want, `grown: ${grown.toFixed(0)} m² (want ${want.toFixed(0)})`);
  await shot('ed-13-offset-grown');
  // shrunk back by 50 m: the rectangle as it was
  await page.fill('#offset-m', '-50');
  await page.click('#offset-apply');
  d = await doc();
  assert.ok(Math.abs(areaM2(d.areas.features[0].geometry.coordinates[0]) - a0) < 0.01 * a0, 'shrunk back');
  // past nothing: refused, in words, the shape as it was
  const before1 = JSON.stringify(d.areas.features[0].geometry);
  await page.fill('#offset-m', '-5000');
  await page.click('#offset-apply');
  await page.waitForFunction(() => /leaves nothing of the area/.test(document.querySelector('#notice').textContent) && !document.querySelector('#notice').hidden);
  assert.equal(JSON.stringify((await doc()).areas.features[0].geometry), before1);
  // undo takes the offsets back one by one
  await page.click('#map', { position: { x: 5, y: box.height - 60 } });
  await page.keyboard.press('Control+z');
  await page.keyboard.press('Control+z');
  assert.ok(Math.abs(areaM2((await doc()).areas.features[0].geometry.coordinates[0]) - a0) < 0.01 * a0, 'undone to the rectangle');

  // the server takes every shape
  await page.click('#save');
  await page.waitForFunction(() => /^#\/missions\/\d+$/.test(location.hash) || document.querySelector('.error-box'), null, { timeout: 30000 });
  assert.equal(await page.locator('.error-box').count(), 0, await page.locator('.error-box').first().innerText().catch(() => ''));
  const id = Number((await page.evaluate(() => location.hash)).split('/')[2]);
  const stored = await (await fetch(`${srv.base}/api/missions/${id}`)).json();
  assert.equal(stored.document.exclusions.features[0].geometry.coordinates[0].length, 25);
});

test('units: the editor\'s area labels in nmi² when nautical, km² when metric', async () => {
  await page.locator('.area-label').first().waitFor();
  assert.match(await page.locator('.area-label').first().innerText(), /km²$/);
  await page.selectOption('#units', 'nautical');
  await page.waitForFunction(() => /nmi²$/.test(document.querySelector('.area-label').textContent));
  await shot('ed-14-units-nautical');
  await page.selectOption('#units', 'metric');
  await page.waitForFunction(() => /km²$/.test(document.querySelector('.area-label').textContent));
});

test('graticule labels: rounded before they are cut, never "-0.0′" nor "60′"', async () => {
  const direct = await page.evaluate(async () => {
    const { fmtDeg } = await import('./js/map.js');
    return [fmtDeg(-122.00000000001, 'E', 'W', 0.01), fmtDeg(-121.99999999999, 'E', 'W', 0.01), fmtDeg(50.99999999, 'N', 'S', 0.1), fmtDeg(-4.1666666667, 'E', 'W', 0.01)];
  });
  assert.deepEqual(direct, ['122°00.0′W', '122°00.0′W', '51°00′N', '4°10.0′W']);
  // on the map where the bug showed (the keep-out test's plan, 122° W), at several zooms
  const bad = [];
  for (const z of [12, 13, 14, 15, 16, 17]) {
    await page.evaluate((zz) => window.shoal.map.setView([36.95, -122.0], zz, { animate: false }), z);
    const labels = await page.$$eval('.grat-label', (ls) => ls.map((l) => l.textContent));
    assert.ok(labels.length >= 4, `labels at zoom ${z}`);
    for (const t of labels) if (!/^\d+°\d\d(\.\d+)?′[NSEW]?$/.test(t) || /60(\.0+)?′/.test(t)) bad.push(`z${z}: ${t}`);
  }
  assert.deepEqual(bad, []);
  await shot('ed-15-graticule-labels-122W');
});

test('no page errors', () => {
  assert.deepEqual(problems, []);
});
