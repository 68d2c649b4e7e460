// editor.test.mjs — the mission editor and the shell around it (issue 19), in Debian's
// Chromium against a real shoald started with the demo mission: unsaved work is
// guarded on every way out of the screen (another screen of the app, signing out),
// the Sign out button only where there are tokens, drawing free of the graticule with
// a snap toggle, the area list after a rename, the drawing's and the form's refusals
// told in words, and the first open. Each step waits for what it checks.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdtempSync, mkdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { ROOT, OUT, SHOALD, startShoald, stopShoald, launchChromium, openPage } from './lib.mjs';

let dir, browser, page;
const servers = [];
const problems = [];
const dialogs = [];   // the questions the page asked
const answers = [];   // how the next ones are answered (true: OK); OK once they run out

const shot = (name) => page.screenshot({ path: join(OUT, `${name}.png`) });
const screenReady = (hash) => page.waitForFunction((h) => document.body.dataset.ready === h, hash, { timeout: 30000 });

async function newPage(size = [1600, 1000], expected = /status of 422/) {
  if (page) await page.close();
  page = await openPage(browser, size, expected, problems);
  page.removeAllListeners('dialog');
  page.on('dialog', (d) => { dialogs.push(d.message()); return (answers.length ? answers.shift() : true) ? d.accept() : d.dismiss(); });
}
// a mission's editor (unsaved work on the screen before is left: the question is
// answered OK when no answer is queued)
async function openEditor(base, id) {
  await page.goto(`${base}/#/missions/${id}`);
  await screenReady(`#/missions/${id}`);
}
// a field typed and left, as the operator does (the change is taken on leaving it)
async function typeField(field, value) {
  const sel = `[data-field="${field}"]`;
  await page.fill(sel, value);
  await page.press(sel, 'Tab');
}
// a new mission with one field changed: unsaved work
async function unsavedMission(base) {
  await openEditor(base, 'new');
  await page.click('button.tab[data-tab="general"]');
  await typeField('name', 'Work in progress');
  await page.locator('#unsaved').waitFor();
}

before(async () => {
  mkdirSync(OUT, { recursive: true });
  dir = mkdtempSync(join(tmpdir(), 'shoal-e2e-editor-'));
  servers.push(await startShoald(join(dir, 'open.db'), ['--demo', join(ROOT, 'examples', 'missions', 'three-areas.json')]));
  browser = await launchChromium();
  await newPage();
});

after(async () => {
  if (browser) await browser.close();
  for (const s of servers) await stopShoald(s.server);
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test('first open: the demo mission\'s areas drawn and in view, and what to do next', async () => {
  const { base } = servers[0];
  await page.goto(`${base}/`);
  await screenReady('#/missions');
  await page.waitForFunction(() => document.querySelectorAll('.leaflet-overlay-pane path.leaflet-interactive[stroke="#1565c0"]').length >= 3);
  const doc = (await (await fetch(`${base}/api/missions/1`)).json()).document;
  const inView = await page.evaluate((fc) => {
    const b = window.shoal.map.getBounds();
    return fc.features.every((f) => f.geometry.coordinates[0].every(([lon, lat]) => b.contains([lat, lon])));
  }, doc.areas);
  assert.ok(inView, 'the map is fitted to the areas');
  const hint = await page.locator('#first-steps').innerText();
  assert.match(hint, /What next[\s\S]*Open Plymouth approaches[\s\S]*Plan ▶[\s\S]*Start run/);
  await shot('ed-00-first-open');
  // an area on the map opens its mission
  const p = await page.locator('.leaflet-overlay-pane path.leaflet-interactive[stroke="#1565c0"]').first().boundingBox();
  await page.mouse.click(p.x + p.width / 2, p.y + p.height / 2);
  await screenReady('#/missions/1');
});

test('land from Natural Earth, offline: Plymouth on land, the Sound in the water; the world below zoom 6', async () => {
  const { base } = servers[0];
  await page.goto(`${base}/#/missions`);
  await screenReady('#/missions');
  await page.evaluate(() => window.shoal.map.setView([50.33, -4.15], 11, { animate: false }));
  await page.waitForFunction(() => window.shoal.mapApi.land.cellsLoaded().includes('50_-5'));
  // the land canvas's pixel under a point: opaque on land, clear on the water
  await page.evaluate(() => {
    window.landAlpha = (la, lo) => {
      const m = window.shoal.map, c = m.getPane('land').querySelector('canvas');
      if (!c) return -1;
      const p = m.latLngToContainerPoint([la, lo]), mr = m.getContainer().getBoundingClientRect(), cr = c.getBoundingClientRect();
      const k = c.width / cr.width;
      return c.getContext('2d').getImageData(Math.round((p.x + mr.x - cr.x) * k), Math.round((p.y + mr.y - cr.y) * k), 1, 1).data[3];
    };
  });
  await page.waitForFunction(() => window.landAlpha(50.395, -4.125) > 200); // Plymouth is land
  assert.equal(await page.evaluate(() => window.landAlpha(50.25, -4.15)), 0, 'south of the breakwater is sea');
  await shot('ed-11-land-plymouth');
  await page.evaluate(() => window.shoal.map.setView([50, -4], 4, { animate: false }));
  await page.waitForFunction(() => window.landAlpha(48.5, 2.5) > 200); // France, from the 1:50m world
  assert.equal(await page.evaluate(() => window.landAlpha(45, -20)), 0, 'the Atlantic');
});

test('unsaved work: moving to another screen asks first, and staying keeps it', async () => {
  const { base } = servers[0];
  await unsavedMission(base);
  answers.push(false);
  const asked = dialogs.length;
  await page.click('header nav a[href="#/runs"]');
  await page.waitForFunction((n) => document.querySelector('#unsaved') && location.hash === '#/missions/new', null);
  assert.equal(dialogs.length, asked + 1, 'the post asked');
  assert.match(dialogs[dialogs.length - 1], /Work in progress.*unsaved/);
  assert.equal(await page.inputValue('[data-field="name"]'), 'Work in progress', 'the work is still there');
  await shot('ed-01-unsaved-kept');
  answers.push(true);
  await page.click('header nav a[href="#/runs"]');
  await screenReady('#/runs');
  assert.equal(dialogs.length, asked + 2);
  // nothing unsaved: no question
  await page.click('header nav a[href="#/missions"]');
  await screenReady('#/missions');
  assert.equal(dialogs.length, asked + 2);
});

test('Sign out: hidden without tokens; with them, it asks before losing unsaved work', async () => {
  const { base } = servers[0];
  await page.goto(`${base}/#/missions`);
  await screenReady('#/missions');
  assert.equal(await page.locator('#sign-out').isVisible(), false, 'no Sign out on an open server');
  assert.equal(await page.locator('#sign-out').evaluate((b) => getComputedStyle(b).display), 'none');
  const db = join(dir, 'tokens.db');
  const tok = execFileSync(SHOALD, ['token', 'create', '--role', 'operator', '--name', 'ops', '--db', db, '--migrations', join(ROOT, 'migrations')],
    { encoding: 'utf8', stdio: ['ignore', 'pipe', 'ignore'] }).trim();
  const secured = await startShoald(db);
  servers.push(secured);
  await newPage([1600, 1000], /status of 40[13]/);
  await page.goto(`${secured.base}/#/missions`);
  await page.waitForSelector('#signin:not([hidden])');
  await page.fill('#token-input', tok);
  await page.click('#token-submit');
  await screenReady('#/missions');
  assert.equal(await page.locator('#sign-out').isVisible(), true);
  await unsavedMission(secured.base);
  answers.push(false);
  const asked = dialogs.length;
  await page.click('#sign-out');
  await page.waitForFunction((n) => document.querySelector('#unsaved'), null);
  assert.equal(dialogs.length, asked + 1);
  assert.equal(await page.locator('#signin').isHidden(), true, 'still signed in');
  assert.equal(await page.evaluate(() => sessionStorage.getItem('shoal.token')), tok);
  answers.push(true);
  await page.click('#sign-out');
  await page.waitForSelector('#signin:not([hidden])');
  assert.equal(dialogs.length, asked + 2, 'one question, not a second one from the reload');
  await shot('ed-02-signed-out');
  await newPage();
});

// an area drawn by clicks at these offsets from the map's middle, each click waited
// for (Geoman puts a marker on each corner it takes)
async function drawArea(corners) {
  const box = await page.locator('#map').boundingBox();
  const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  await page.click('#draw-area');
  for (const [dx, dy] of corners) {
    const n = await page.locator('.leaflet-marker-pane .marker-icon').count();
    await page.mouse.click(cx + dx, cy + dy);
    await page.waitForFunction((k) => document.querySelectorAll('.leaflet-marker-pane .marker-icon').length > k, n);
  }
  await page.mouse.click(cx + corners[0][0], cy + corners[0][1]);
}

test('drawing ignores the graticule: no snapping onto its lines, no handles on them; snapping to shapes is a toggle', async () => {
  const { base } = servers[0];
  await openEditor(base, 'new');
  await page.evaluate(() => { const m = window.shoal.map; m.setView([50.31, -4.16], 15, { animate: false }); });
  await page.click('button.tab[data-tab="areas"]');
  assert.equal(await page.isChecked('#snap'), true, 'snapping to shapes is on by default');
  // a graticule line of latitude across the map, and a corner clicked 6 px off it
  const line = await page.evaluate(() => {
    const paths = [...document.querySelectorAll('.leaflet-overlay-pane path')].filter((p) => p.getAttribute('stroke') === '#6b8aa8');
    const r = paths.map((p) => p.getBoundingClientRect()).find((b) => b.height < 3 && b.width > 300 && b.y > 300 && b.y < 700);
    return r && { y: r.y + r.height / 2 };
  });
  assert.ok(line, 'a graticule line of latitude in the middle of the map');
  const box = await page.locator('#map').boundingBox();
  const cx = box.x + box.width / 2;
  const dy = line.y + 6 - (box.y + box.height / 2);
  const corners = [[-150, dy], [150, dy - 40], [170, dy + 180], [-140, dy + 170]];
  await drawArea(corners);
  await page.locator('#area-list li').first().waitFor();
  const [stored, expected] = await page.evaluate(([x, y]) => {
    const m = window.shoal.map, r = m.getContainer().getBoundingClientRect();
    const ll = m.containerPointToLatLng([x - r.x, y - r.y]);
    return [window.shoal.editor.doc().areas.features[0].geometry.coordinates[0][0], [ll.lng, ll.lat]];
  }, [cx + corners[0][0], line.y + 6]);
  const mPerPx = await page.evaluate(() => window.shoal.map.metresPerPixel());
  const off = Math.hypot((stored[0] - expected[0]) * 111320 * Math.cos((50.31 * Math.PI) / 180), (stored[1] - expected[1]) * 111320) / mPerPx;
  assert.ok(off < 1.5, `the corner stays where it was clicked (${off.toFixed(2)} px off), not on the graticule 6 px away`);
  // Edit vertices: handles on the area's four corners only
  await page.click('button:has-text("Edit vertices")');
  await page.waitForFunction(() => document.querySelectorAll('.marker-icon:not(.marker-icon-middle)').length > 0);
  assert.equal(await page.locator('.marker-icon:not(.marker-icon-middle)').count(), 4, 'four vertex handles');
  await shot('ed-03-edit-vertices-no-graticule-handles');
  await page.click('button:has-text("Edit vertices")');
  // the toggle: off, Geoman does not snap; kept for the next visit
  await page.uncheck('#snap');
  assert.equal(await page.evaluate(() => window.shoal.map.pm.getGlobalOptions().snappable), false);
  await page.check('#snap');
  assert.equal(await page.evaluate(() => window.shoal.map.pm.getGlobalOptions().snappable), true);
});

test('a rename shows in the area list and on the map at once', async () => {
  const { base } = servers[0];
  await openEditor(base, 1);
  await page.click('button.tab[data-tab="areas"]');
  await page.click('#area-list li >> nth=0');
  await page.locator('#area-form').waitFor();
  await typeField('areas.features[0].properties.name', 'u-bank');
  await typeField('areas.features[0].properties.hydrology.depth_m', '32');
  await page.waitForFunction(() => /^u-bank · priority \d+ · 32 m/.test(document.querySelector('#area-list li').textContent));
  assert.equal(await page.evaluate(() => window.shoal.editor.doc().areas.features[0].properties.name), 'u-bank');
  const tip = await page.evaluate(() => { let t = ''; window.shoal.map.eachLayer((l) => { if (l._shoal?.kind === 'area' && l._shoal.index === 0) t = l.getTooltip().getContent(); }); return t; });
  assert.equal(tip, 'area "u-bank"');
  await shot('ed-04-renamed-in-list');
  answers.push(true); // leave without saving
  await page.goto(`${base}/#/missions`);
  await screenReady('#/missions');
});

test('drawing: a corner that would cross the outline is refused with a word; the area keeps its corners', async () => {
  const { base } = servers[0];
  await openEditor(base, 'new');
  await page.evaluate(() => { const m = window.shoal.map; m.setView([50.31, -4.16], 15, { animate: false }); });
  await page.click('button.tab[data-tab="areas"]');
  const box = await page.locator('#map').boundingBox();
  const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  await page.click('#draw-area');
  const corner = async (dx, dy) => {
    const n = await page.locator('.leaflet-marker-pane .marker-icon').count();
    await page.mouse.click(cx + dx, cy + dy);
    await page.waitForFunction((k) => document.querySelectorAll('.leaflet-marker-pane .marker-icon').length > k, n);
  };
  await corner(-150, -100);
  await corner(150, 100);
  await corner(150, -100);
  // across the first edge: Geoman will not take it
  const n = await page.locator('.leaflet-marker-pane .marker-icon').count();
  await page.mouse.move(cx - 140, cy + 90);
  await page.mouse.click(cx - 150, cy + 100);
  await page.waitForFunction(() => /cross itself/.test(document.querySelector('#notice').textContent) && !document.querySelector('#notice').hidden);
  assert.equal(await page.locator('.leaflet-marker-pane .marker-icon').count(), n, 'not added');
  await shot('ed-05-self-crossing-refused');
  await corner(0, -200);
  await page.mouse.click(cx - 150, cy - 100);
  await page.locator('#area-list li').first().waitFor();
  assert.equal(await page.evaluate(() => window.shoal.editor.doc().areas.features[0].geometry.coordinates[0].length), 5, 'four corners and the closing one');
});

test('the form: a name of only spaces refused before saving, the server\'s problems in words that wrap, and errors left on their screen', async () => {
  const { base } = servers[0];
  // (the area drawn by the test before is still there, unsaved)
  await page.click('#area-list li');
  await page.locator('#area-form').waitFor();
  await typeField('areas.features[0].properties.name', '    ');
  await page.click('#save');
  await page.locator('.error-box').waitFor();
  assert.match(await page.locator('.error-box').innerText(), /Before saving 1 problem[\s\S]*area "1" › name: an area needs a name/);
  assert.match(await page.locator('[data-field="areas.features[0].properties.name"] ~ .field-error').innerText(), /not only spaces/);
  assert.equal(await page.evaluate(() => location.hash), '#/missions/new', 'not created');
  // a problem the server finds: its path read as words
  await typeField('areas.features[0].properties.name', 'north-spit');
  await typeField('areas.features[0].properties.hydrology.depth_m', '-5');
  await page.click('#save');
  await page.waitForFunction(() => /The server found/.test(document.querySelector('.error-box')?.textContent || ''));
  const boxText = await page.locator('.error-box').innerText();
  assert.match(boxText, /area "north-spit" › hydrology › water depth/);
  assert.doesNotMatch(boxText, /features\[0\]/, 'no raw JSON path');
  assert.equal(await page.locator('.error-box').evaluate((b) => b.scrollWidth <= b.clientWidth + 1), true, 'nothing overflows the box');
  await shot('ed-06-errors-in-words');
  assert.equal(await page.locator('#notice.error').isVisible(), true);
  answers.push(true); // leave without saving
  await page.click('header nav a[href="#/runs"]');
  await screenReady('#/runs');
  assert.equal(await page.locator('#notice').isHidden(), true, 'the editor\'s error toast stayed with the editor');
  await shot('ed-07-next-screen-no-stale-toast');
});

test('map tools: the cursor\'s position, a distance and bearing measured, each area\'s name and km² on the map', async () => {
  const { base } = servers[0];
  await openEditor(base, 1);
  // every area labelled with its surface, as the editor computes it on the sphere
  const labels = await page.locator('.area-label').allInnerTexts();
  const doc = (await (await fetch(`${base}/api/missions/1`)).json()).document;
  assert.equal(labels.length, doc.areas.features.length);
  for (const f of doc.areas.features) assert.ok(labels.some((t) => t.startsWith(`${f.properties.name} · `) && / · \d+\.\d{2,3} km²$/.test(t)), `${f.properties.name} labelled (${labels})`);
  // the cursor readout: where the mouse is, in degrees and minutes, or decimal on a click
  const box = await page.locator('#map').boundingBox();
  const at = { x: box.x + box.width * 0.7, y: box.y + box.height * 0.3 };
  await page.mouse.move(at.x, at.y);
  const want = await page.evaluate(([x, y]) => { const m = window.shoal.map, r = m.getContainer().getBoundingClientRect(); const ll = m.containerPointToLatLng([x - r.x, y - r.y]); return [ll.lat, ll.lng]; }, [at.x, at.y]);
  await page.waitForFunction(() => /°\d\d\.\d{3}′[NS] \d+°\d\d\.\d{3}′[EW]/.test(document.querySelector('#cursor-pos').textContent));
  const ddm = await page.locator('#cursor-pos').innerText();
  const m = /(\d+)°(\d\d\.\d{3})′([NS]) (\d+)°(\d\d\.\d{3})′([EW])/.exec(ddm);
  const lat = (Number(m[1]) + Number(m[2]) / 60) * (m[3] === 'S' ? -1 : 1), lon = (Number(m[4]) + Number(m[5]) / 60) * (m[6] === 'W' ? -1 : 1);
  assert.ok(Math.abs(lat - want[0]) < 1e-4 && Math.abs(lon - want[1]) < 1e-4, `${ddm} is the cursor's ${want}`);
  await page.click('#cursor-pos');
  assert.match(await page.locator('#cursor-pos').innerText(), /^-?\d+\.\d{6}, -?\d+\.\d{6}$/);
  await page.click('#cursor-pos');
  // measure: two legs; the total is the sum of their great-circle lengths
  await page.click('#measure');
  const p = [[0.3, 0.5], [0.6, 0.5], [0.6, 0.8]].map(([fx, fy]) => ({ x: box.x + box.width * fx, y: box.y + box.height * fy }));
  for (const q of p) await page.mouse.click(q.x, q.y);
  await page.waitForFunction(() => window.shoal.map.measured?.legs === 2);
  const lls = await page.evaluate((pts) => { const m = window.shoal.map, r = m.getContainer().getBoundingClientRect(); return pts.map((q) => m.containerPointToLatLng([q.x - r.x, q.y - r.y])); }, p);
  const hav = (a, b) => { const r = Math.PI / 180, dl = (b.lat - a.lat) * r, dn = (b.lng - a.lng) * r; const x = Math.sin(dl / 2) ** 2 + Math.cos(a.lat * r) * Math.cos(b.lat * r) * Math.sin(dn / 2) ** 2; return 2 * 6371008.8 * Math.asin(Math.sqrt(x)); };
  const total = hav(lls[0], lls[1]) + hav(lls[1], lls[2]);
  const shown = await page.locator('.measure-label').allInnerTexts();
  assert.equal(shown.length, 2);
  assert.match(shown[0], /^[\d.]+ (m|km) · 09\d°$/, `the first leg runs east (${shown[0]})`);
  assert.match(shown[1], /· 18\d°\ntotal ([\d.]+) (m|km)$/);
  const [, n, unit] = /total ([\d.]+) (m|km)/.exec(shown[1]);
  assert.ok(Math.abs(Number(n) * (unit === 'km' ? 1000 : 1) - total) < 15, `total ${shown[1]} ≈ ${total.toFixed(0)} m`);
  assert.equal(await page.evaluate(() => window.shoal.editor.st.dirty), false, 'measuring is not an edit');
  await shot('ed-08-measure-and-area-labels');
  await page.keyboard.press('Escape');
  await page.waitForFunction(() => !document.querySelector('.measure-label'));
});

test('undo and redo: a drawn area, a rename and a deletion taken back and forth (Ctrl+Z, Ctrl+Y, the buttons)', async () => {
  const { base } = servers[0];
  await openEditor(base, 'new');
  await page.evaluate(() => { window.shoal.map.setView([50.31, -4.16], 15, { animate: false }); });
  await page.click('button.tab[data-tab="areas"]');
  assert.equal(await page.isDisabled('#undo'), true, 'nothing to undo yet');
  await drawArea([[-150, -100], [150, -100], [150, 100], [-150, 100]]);
  await page.locator('#area-list li').first().waitFor();
  const areas = () => page.evaluate(() => window.shoal.editor.doc().areas.features.map((f) => f.properties.name));
  await typeField('areas.features[0].properties.name', 'renamed');
  assert.deepEqual(await areas(), ['renamed']);
  await page.click('button:has-text("Delete this area")');
  assert.deepEqual(await areas(), []);
  await page.locator('#map').click({ position: { x: 5, y: 300 } }); // the keys go to the page, not a field
  await page.keyboard.press('Control+z');
  await page.waitForFunction(() => window.shoal.editor.doc().areas.features.length === 1);
  assert.deepEqual(await areas(), ['renamed']);
  assert.equal(await page.locator('#area-list li').count(), 1, 'the list and the map follow');
  await page.keyboard.press('Control+z');
  assert.deepEqual(await areas(), ['area-1']);
  await page.click('#undo');
  assert.deepEqual(await areas(), []);
  assert.equal(await page.locator('#unsaved').count(), 0, 'back to the start: nothing unsaved');
  await page.click('#redo');
  assert.deepEqual(await areas(), ['area-1']);
  await page.keyboard.press('Control+y');
  assert.deepEqual(await areas(), ['renamed']);
  await page.locator('#unsaved').waitFor();
  await shot('ed-09-undo-redo');
});

test('the corners typed in: decimal degrees, degrees and minutes, degrees minutes seconds; nonsense refused', async () => {
  const { base } = servers[0];
  await openEditor(base, 1);
  await page.click('button.tab[data-tab="areas"]');
  await page.click('#area-list li >> nth=0');
  await page.click('#vertex-table summary');
  const ring = () => page.evaluate(() => window.shoal.editor.doc().areas.features[0].geometry.coordinates[0]);
  const n = (await ring()).length;
  assert.equal(await page.locator('#vertex-table tr').count(), n, 'a row per corner, and the head');
  const lat0 = '[data-field="areas.features[0].geometry.coordinates[0][0][1]"]', lon0 = '[data-field="areas.features[0].geometry.coordinates[0][0][0]"]';
  assert.match(await page.inputValue(lat0), /^\d+°\d\d\.\d{4}′N$/, 'shown in degrees and minutes');
  await page.fill(lat0, '50°18.000′N');
  await page.press(lat0, 'Tab');
  await page.waitForFunction(() => window.shoal.editor.doc().areas.features[0].geometry.coordinates[0][0][1] === 50.3);
  await page.fill(lon0, '4 10 30 W');
  await page.press(lon0, 'Tab');
  await page.waitForFunction(() => window.shoal.editor.doc().areas.features[0].geometry.coordinates[0][0][0] === -4.175);
  let r = await ring();
  assert.deepEqual(r[r.length - 1], [-4.175, 50.3], 'the ring stays closed');
  const lat1 = '[data-field="areas.features[0].geometry.coordinates[0][1][1]"]';
  await page.fill(lat1, '50.29876');
  await page.press(lat1, 'Tab');
  await page.waitForFunction(() => window.shoal.editor.doc().areas.features[0].geometry.coordinates[0][1][1] === 50.29876);
  const before = JSON.stringify(await ring());
  await page.fill(lat1, '95 N');
  await page.press(lat1, 'Tab');
  await page.waitForFunction((s) => /not a latitude/.test(document.querySelector(`${s} ~ .field-error`).textContent), lat1);
  assert.equal(JSON.stringify(await ring()), before, 'nonsense changes nothing');
  await shot('ed-10-vertex-table');
});

test('no console errors in the editor', () => {
  assert.deepEqual(problems, []);
});
