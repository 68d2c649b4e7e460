// operator.test.mjs — the operator post end to end, in Debian's Chromium driven by
// playwright-core, against a real shoald on loopback ports with a fresh SQLite file:
// draw a search area by clicking on the map, fill the forms, see the server's
// validation error next to its field, plan, see the lanes, start a run, see vehicles
// move and frames arrive, pause and resume, use the vehicle panel, open the replay and
// watch a relay. Every step leaves a screenshot in $E2E_OUT (build/test-output/e2e).
// The tests run in order and share the server and the browser, as an operator would.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { deflateSync } from 'node:zlib';
import { mkdtempSync, mkdirSync, rmSync, writeFileSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { ROOT, OUT, SHOAL, startShoald, stopShoald, launchChromium, openPage } from './lib.mjs';

let server, dir, base, browser, page;
const problems = []; // console errors and page errors: the post must have none
// the one tile of the test chart (before() makes the chart before anything awaits)
const CHART_TILE = { z: 12, ...tileOf(-4.16, 50.31, 12) };

const shot = (name) => page.screenshot({ path: join(OUT, `${name}.png`) });
const api = async (method, path, body, type = 'application/json') => {
  const r = await fetch(base + path, { method, headers: body ? { 'Content-Type': type } : {}, body: body ? (typeof body === 'string' ? body : JSON.stringify(body)) : undefined });
  return { status: r.status, json: await r.json().catch(() => null) };
};
const text = (sel) => page.locator(sel).first().innerText();
const screenReady = (hash) => page.waitForFunction((h) => document.body.dataset.ready === h, hash, { timeout: 30000 });

before(async () => {
  mkdirSync(OUT, { recursive: true });
  dir = mkdtempSync(join(tmpdir(), 'shoal-e2e-'));
  const chart = join(dir, 'chart.mbtiles');
  makeChart(chart);
  ({ server, base } = await startShoald(join(dir, 'shoal.db'),
    ['--demo', join(ROOT, 'examples', 'missions', 'three-areas.json'), '--tiles', chart]));
  browser = await launchChromium();
  // the 422 of a rejected mission is the server doing its job (the test provokes one)
  page = await openPage(browser, [1600, 950], /status of 422/, problems);
});

after(async () => {
  if (browser) await browser.close();
  await stopShoald(server);
  if (dir) rmSync(dir, { recursive: true, force: true });
});

const S = {}; // what one step leaves for the next

// A 256 × 256 PNG of one colour, for a chart tile.
function solidPng(r, g, b) {
  const crcTable = Array.from({ length: 256 }, (_, n) => { let c = n; for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1; return c >>> 0; });
  const crc = (buf) => { let c = 0xffffffff; for (const x of buf) c = crcTable[(c ^ x) & 0xff] ^ (c >>> 8); return (c ^ 0xffffffff) >>> 0; };
  const chunk = (type, data) => {
    const t = Buffer.concat([Buffer.from(type), data]);
    const len = Buffer.alloc(4); len.writeUInt32BE(data.length);
    const c = Buffer.alloc(4); c.writeUInt32BE(crc(t));
    return Buffer.concat([len, t, c]);
  };
  const ihdr = Buffer.alloc(13); ihdr.writeUInt32BE(256, 0); ihdr.writeUInt32BE(256, 4); ihdr[8] = 8; ihdr[9] = 2;
  const row = Buffer.concat([Buffer.from([0]), Buffer.from(Array.from({ length: 256 }, () => [r, g, b]).flat())]);
  const raw = Buffer.concat(Array.from({ length: 256 }, () => row));
  return Buffer.concat([Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]), chunk('IHDR', ihdr), chunk('IDAT', deflateSync(raw)), chunk('IEND', Buffer.alloc(0))]);
}
// The XYZ tile holding lon/lat at zoom z.
function tileOf(lon, lat, z) {
  const n = 2 ** z, r = (lat * Math.PI) / 180;
  return { x: Math.floor(((lon + 180) / 360) * n), y: Math.floor(((1 - Math.log(Math.tan(r) + 1 / Math.cos(r)) / Math.PI) / 2) * n) };
}
// The chart the server is started with: one tile, under the map's first view, in an
// MBTiles file (TMS rows) made with the sqlite3 tool.
function makeChart(path) {
  const png = join(dir, 'tile.png');
  writeFileSync(png, solidPng(0xf2, 0xe6, 0xc8));
  execFileSync('sqlite3', [path, `CREATE TABLE metadata(name TEXT, value TEXT); INSERT INTO metadata VALUES('format', 'png'), ('name', 'e2e chart');
    CREATE TABLE tiles(zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER, tile_data BLOB);
    INSERT INTO tiles VALUES(${CHART_TILE.z}, ${CHART_TILE.x}, ${2 ** CHART_TILE.z - 1 - CHART_TILE.y}, readfile('${png}'));`]);
}

test('the missions list shows the demo mission', async () => {
  await page.goto(`${base}/#/missions`);
  await screenReady('#/missions');
  await page.locator('#mission-list a', { hasText: 'Plymouth approaches' }).waitFor();
  await shot('01-missions');
});

test('the map: the local chart where it has tiles, a coastline GeoJSON loaded from a file', async () => {
  const { z, x, y } = CHART_TILE;
  // the list fits the map to the demo's areas: back to the chart's one zoom level
  await page.evaluate((zz) => { window.shoal.map.setView([50.31, -4.16], zz, { animate: false }); }, z);
  const sel = `.leaflet-tile-pane img[src*="/tiles/${z}/${x}/${y}?"]`;
  await page.waitForFunction((s) => { const i = document.querySelector(s); return i && i.complete && i.naturalWidth === 256; }, sel);
  const blanks = await page.evaluate(() => [...document.querySelectorAll('.leaflet-tile-pane img')].filter((i) => i.complete && i.naturalWidth === 1).length);
  assert.ok(blanks > 0, 'tiles the chart does not have come back blank');
  const coast = join(dir, 'coast.geojson');
  writeFileSync(coast, JSON.stringify({ type: 'FeatureCollection', features: [{ type: 'Feature', properties: { name: 'Rame Head' }, geometry: { type: 'Polygon', coordinates: [[[-4.23, 50.31], [-4.2, 50.31], [-4.2, 50.33], [-4.23, 50.33], [-4.23, 50.31]]] } }] }));
  const before = await page.locator('.leaflet-overlay-pane path').count();
  await page.click('#map-settings');
  const chooser = page.waitForEvent('filechooser');
  await page.click('#load-coast');
  await (await chooser).setFiles(coast);
  await page.waitForFunction((n) => document.querySelectorAll('.leaflet-overlay-pane path').length > n, before);
  await shot('01b-map-chart-and-coastline');
  await page.click('#map-settings');
});

test('a new mission: draw an area by clicking on the map, fill the forms, see a validation error, create it', async () => {
  await page.click('#new-mission');
  await screenReady('#/missions/new');
  // zoom in on the map centre, so the drawn area is a few hundred metres across
  await page.evaluate(() => { const m = window.shoal.map; m.setView(m.getCenter(), 15, { animate: false }); });
  await page.click('button.tab[data-tab="areas"]');
  await page.click('#draw-area');
  const box = await page.locator('#map').boundingBox();
  const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  const corners = [[-160, -110], [170, -120], [190, 100], [-150, 120]];
  for (const [dx, dy] of corners) { await page.mouse.click(cx + dx, cy + dy); await page.waitForTimeout(150); }
  await page.mouse.click(cx + corners[0][0], cy + corners[0][1]); // back on the first corner closes it
  await page.locator('#area-list li').first().waitFor();
  assert.equal(await page.locator('#area-list li').count(), 1);
  await page.locator('#area-form').waitFor();
  // an island: cut a hole out of the area
  await page.click('button:has-text("Cut a hole")');
  const hole = [[-40, -30], [40, -30], [40, 30], [-40, 30]];
  for (const [dx, dy] of hole) { await page.mouse.click(cx + dx, cy + dy); await page.waitForTimeout(150); }
  await page.mouse.click(cx + hole[0][0], cy + hole[0][1]);
  await page.waitForFunction(() => /1 hole/.test(document.querySelector('#area-list')?.textContent || ''));
  await page.click('#area-list li');
  await page.locator('#area-form').waitFor();
  await page.fill('[data-field="areas.features[0].properties.name"]', 'east-bank');
  await page.press('[data-field="areas.features[0].properties.name"]', 'Tab');
  await page.fill('[data-field="areas.features[0].properties.hydrology.depth_m"]', '28');
  await page.press('[data-field="areas.features[0].properties.hydrology.depth_m"]', 'Tab');
  await shot('02-editor-drawn');

  await page.click('button.tab[data-tab="general"]');
  await page.fill('[data-field="name"]', 'E2E: east bank search');
  await page.press('[data-field="name"]', 'Tab');
  await page.click('button.tab[data-tab="fleet"]');
  await page.fill('[data-field="fleet.count"]', '2');
  await page.press('[data-field="fleet.count"]', 'Tab');
  await page.click('button.tab[data-tab="survey"]');
  await page.fill('[data-field="requirements.pod"]', '1.5'); // out of (0, 1)
  await page.press('[data-field="requirements.pod"]', 'Tab');
  await page.click('#save');
  const err = page.locator('[data-field="requirements.pod"] ~ .field-error');
  await err.waitFor();
  assert.match(await err.innerText(), /\(0, 1\)/);
  assert.ok(await page.locator('[data-field="requirements.pod"].invalid').count() === 1, 'the pod input is marked');
  assert.match(await text('.error-box'), /survey › probability of detection/); // the path read as words
  await shot('03-editor-validation-error');

  await page.fill('[data-field="requirements.pod"]', '0.9');
  await page.press('[data-field="requirements.pod"]', 'Tab');
  await page.click('#save');
  await page.waitForFunction(() => /^#\/missions\/\d+$/.test(location.hash) && document.body.dataset.ready === location.hash);
  S.mission = Number(/(\d+)$/.exec(await page.evaluate(() => location.hash))[1]);
  const stored = await api('GET', `/api/missions/${S.mission}`);
  assert.equal(stored.json.document.name, 'E2E: east bank search');
  assert.equal(stored.json.document.areas.features[0].properties.name, 'east-bank');
  const rings = stored.json.document.areas.features[0].geometry.coordinates;
  assert.equal(rings[0].length, 5, 'four corners and the closing one');
  assert.equal(rings.length, 2, 'the outline and the hole');
  await shot('04-editor-saved');
});

test('import a KML area with a hole, save a second revision, view the first', async () => {
  // a 300 m square east of the drawn area, with a 100 m island in it
  const o = await page.evaluate(() => { const b = window.shoal.map.getBounds(); return { lon: b.getEast(), lat: b.getCenter().lat }; });
  const dLat = 300 / 111320, dLon = 300 / (111320 * Math.cos((o.lat * Math.PI) / 180));
  const sq = (x0, y0, w, hgt) => [[x0, y0], [x0 + w, y0], [x0 + w, y0 + hgt], [x0, y0 + hgt], [x0, y0]].map(([x, y]) => `${x.toFixed(7)},${y.toFixed(7)},0`).join(' ');
  const kml = `<?xml version="1.0" encoding="UTF-8"?><kml xmlns="http://www.opengis.net/kml/2.2"><Document><Placemark><name>island-box</name>
<Polygon><outerBoundaryIs><LinearRing><coordinates>${sq(o.lon + dLon, o.lat, dLon, dLat)}</coordinates></LinearRing></outerBoundaryIs>
<innerBoundaryIs><LinearRing><coordinates>${sq(o.lon + dLon * 1.33, o.lat + dLat * 0.33, dLon / 3, dLat / 3)}</coordinates></LinearRing></innerBoundaryIs></Polygon></Placemark></Document></kml>`;
  const file = join(dir, 'island-box.kml');
  writeFileSync(file, kml);
  await page.click('button.tab[data-tab="areas"]');
  const chooser = page.waitForEvent('filechooser');
  await page.click('button:has-text("Import…")');
  await (await chooser).setFiles(file);
  await page.waitForFunction(() => document.querySelectorAll('#area-list li').length === 2);
  assert.match(await text('#area-list'), /island-box.*1 hole/s);
  await page.waitForTimeout(600); // the map's fit to both areas is animated
  await shot('04b-editor-kml-imported');
  await page.click('#save');
  await page.waitForFunction(() => /rev\. 2/.test(document.querySelector('#editor-head').textContent));
  await page.click('button.tab[data-tab="revisions"]');
  await page.waitForFunction(() => document.querySelectorAll('#revisions tr').length === 3); // the head and two
  await page.click(`#revisions a[href="#/missions/${S.mission}?revision=1"]`);
  await screenReady(`#/missions/${S.mission}?revision=1`);
  await page.locator('.banner').waitFor();
  await page.click('button.tab[data-tab="areas"]');
  assert.equal(await page.locator('#area-list li').count(), 1, 'revision 1 had one area');
  await shot('04c-editor-revision-1');
  await page.goto(`${base}/#/missions/${S.mission}`);
  await screenReady(`#/missions/${S.mission}`);
});

test('plan it: lanes drawn per vehicle, the summary and exports', async () => {
  await page.click('#plan');
  await page.waitForFunction(() => /^#\/plans\/\d+$/.test(location.hash) && document.body.dataset.ready === location.hash, null, { timeout: 60000 });
  S.plan = Number(/(\d+)$/.exec(await page.evaluate(() => location.hash))[1]);
  await page.locator('#plan-summary').waitFor();
  const lines = await page.locator('.leaflet-overlay-pane path').count();
  assert.ok(lines > 10, `lanes, turns and transits drawn (${lines} paths)`);
  assert.match(await text('#feasible'), /feasible/);
  assert.ok(await page.locator('a.button[href*="format=qgc"]').count() === 1);
  await shot('05-plan');
});

test('start a run: vehicles move, frames arrive, pause and resume', async () => {
  await page.fill('#run-form [name="time_scale"]', '120');
  await page.fill('#run-form [name="rate_hz"]', '4');
  await page.click('#start-run');
  await page.waitForFunction(() => /^#\/runs\/\d+$/.test(location.hash) && document.body.dataset.ready === location.hash);
  S.run = Number(/(\d+)$/.exec(await page.evaluate(() => location.hash))[1]);
  await page.waitForFunction(() => Number(document.querySelector('#frames')?.textContent) > 8, null, { timeout: 30000 });
  assert.equal(await page.locator('.veh-icon').count(), 2, 'both vehicles on the map');
  const p0 = await page.evaluate(() => window.shoal.map.latLngToContainerPoint(window.shoal.map.getCenter()) && [...document.querySelectorAll('.veh-icon')].map((e) => e.style.transform).join('|'));
  await page.waitForTimeout(1500);
  const p1 = await page.evaluate(() => [...document.querySelectorAll('.veh-icon')].map((e) => e.style.transform).join('|'));
  assert.notEqual(p0, p1, 'the vehicle icons moved');
  await shot('06-run-live');

  await page.click('#pause');
  await page.waitForFunction(() => document.querySelector('#run-state').textContent === 'paused');
  await page.waitForTimeout(600);
  const t0 = await text('#sim-time');
  await page.waitForTimeout(1500);
  assert.equal(await text('#sim-time'), t0, 'no frames while paused');
  await shot('07-run-paused');
  await page.keyboard.press('Space'); // play/pause from the keyboard
  await page.waitForFunction(() => document.querySelector('#run-state').textContent === 'running');
  await page.waitForFunction((t) => document.querySelector('#sim-time').textContent !== t, t0);
});

test('the vehicle panel: variables against set-points, commands over the links', async () => {
  await page.click('#vehicle-table tr[data-vehicle="2"]');
  await page.locator('#vehicle-card').waitFor();
  await page.waitForFunction(() => document.querySelectorAll('#vehicle-vars tr').length > 5);
  assert.match(await text('#vehicle-vars'), /Depth/);
  await page.keyboard.press('f');
  // the gains it flies, changed from the form
  await page.click('#gains-box summary');
  await page.locator('#gains-form input[name="heading.kp"]').waitFor();
  const kp = Number(await page.locator('#gains-form input[name="heading.kp"]').inputValue());
  await page.fill('#gains-form input[name="heading.kp"]', String(kp * 0.8));
  await page.click('#gains-form button[type="submit"]');
  await page.waitForFunction(() => /Sent "gains"/.test(document.querySelector('#notice').textContent));
  // tele-operation: hard over, then it is flown by hand until handed back
  await page.click('#teleop-box summary');
  await page.locator('#teleop-form input[name="rudder"]').fill(await page.locator('#teleop-form input[name="rudder"]').getAttribute('max'));
  await page.click('#teleop-form button[type="submit"]');
  await page.waitForFunction(() => document.querySelector('#vehicle-table tr[data-vehicle="2"] .mode').textContent === 'teleop', null, { timeout: 30000 });
  await shot('08-vehicle-panel-teleop');
  await page.click('#teleop-form button:has-text("Back to autopilot")');
  await page.waitForFunction(() => document.querySelector('#vehicle-table tr[data-vehicle="2"] .mode').textContent !== 'teleop', null, { timeout: 30000 });
  // two new waypoints clicked on the map
  await page.click('#waypoints-box summary');
  await page.click('#wp-remaining'); // what it has left, as planned, to edit
  await page.waitForFunction(() => document.querySelectorAll('#waypoint-list li').length > 2);
  await page.click('#waypoints-box button:has-text("Clear")');
  await page.click('#wp-add');
  await page.keyboard.press('f'); // stop following, so the map holds still for the clicks
  const mb = await page.locator('#map').boundingBox();
  // away from the middle, where the followed vehicles and the buoy are (a click on them
  // is theirs, not the map's)
  await page.mouse.click(mb.x + mb.width * 0.15, mb.y + mb.height * 0.2);
  await page.mouse.click(mb.x + mb.width * 0.25, mb.y + mb.height * 0.8);
  await page.waitForFunction(() => document.querySelectorAll('#waypoint-list li').length === 2);
  await page.click('#waypoints-box button:has-text("Send waypoints")');
  await page.waitForFunction(() => /Sent "waypoints"/.test(document.querySelector('#notice').textContent));
  await shot('08b-vehicle-panel-waypoints');
  const r = await api('POST', `/api/runs/${S.run}/commands`, { command: 'hold' });
  assert.equal(r.status, 202);
  await page.waitForFunction(() => [...document.querySelectorAll('#event-list .ev .k')].some((k) => k.textContent === 'command'), null, { timeout: 30000 });
  await page.dblclick('#ev-chips .chip[data-kind="command"]'); // that kind only
  assert.ok(await page.locator('#event-list .ev').count() >= 1, 'the filtered log shows the command');
  assert.equal(await page.locator('#event-list .ev:not(.ev-command)').count(), 0, 'and nothing else');
  await shot('09-event-log-filtered');
  await page.dblclick('#ev-chips .chip[data-kind="command"]'); // every kind again
});

test('stop the run and open its replay: scrubber and speed', async () => {
  await page.click('#stop');
  await page.waitForFunction(() => ['stopped', 'finished'].includes(document.querySelector('#run-state').textContent));
  await page.goto(`${base}/#/runs`);
  await screenReady('#/runs');
  await page.click(`#run-list a[href="#/runs/${S.run}"]`);
  await screenReady(`#/runs/${S.run}`);
  await page.locator('#scrubber').waitFor();
  assert.equal(await text('#run-mode'), 'replay');
  await page.locator('#scrubber').fill('0');
  await page.selectOption('#speed', '600');
  await page.click('#play');
  await page.waitForTimeout(1500);
  const v = Number(await page.locator('#scrubber').inputValue());
  assert.ok(v > 0, `the replay advanced (${v} s)`);
  assert.ok(await page.locator('.veh-icon').count() === 2);
  await shot('10-replay');
  await page.click('#play');
});

test('a relay: stored fixes, then live ones over the websocket', async () => {
  const t = Math.floor(Date.now() / 1000) - 60;
  const fixes = [];
  for (let k = 0; k < 5; k++) fixes.push({ vehicle: 'auv-7', t: t + 10 * k, lat: 50.3 + 0.0004 * k, lon: -4.15 + 0.0006 * k, depth_m: 12 + k, heading_deg: 45 });
  assert.equal((await api('POST', '/api/relays/trial-boat/telemetry', { frames: fixes })).status, 202);
  await page.goto(`${base}/#/relays`);
  await screenReady('#/relays');
  await page.click('#relay-list a[href="#/relays/trial-boat"]');
  await screenReady('#/relays/trial-boat');
  await page.waitForFunction(() => Number(document.querySelector('#relay-count').textContent) === 5);
  await page.waitForFunction(() => document.querySelector('#ws-state').textContent === 'telemetry open');
  await page.waitForTimeout(300);
  await api('POST', '/api/relays/trial-boat/telemetry', { vehicle: 'auv-7', t: t + 60, lat: 50.3024, lon: -4.1464, depth_m: 15, heading_deg: 50 });
  await page.waitForFunction(() => Number(document.querySelector('#relay-count').textContent) === 6);
  assert.match(await text('#relay-vehicles'), /auv-7/);
  await shot('11-relay');
});

test('an infeasible plan: what falls short and the proposed fix', async () => {
  const doc = readFileSync(join(ROOT, 'examples', 'missions', 'holes-20km2.json'), 'utf8');
  const m = await api('POST', '/api/missions', doc);
  assert.equal(m.status, 201);
  const p = await api('POST', `/api/missions/${m.json.id}/plans`);
  assert.equal(p.status, 201);
  await page.goto(`${base}/#/plans/${p.json.id}`);
  await screenReady(`#/plans/${p.json.id}`);
  assert.equal(await text('#feasible'), 'not feasible');
  assert.match(await text('#proposed-fix'), /vehicles/);
  assert.ok(await page.locator('.bar.over').count() > 0, 'the vehicles over the energy budget are marked');
  await shot('05b-plan-infeasible');
});

test('identify: a zig-zag log fitted (Nomoto K, T) and replayed through the model; a bad log refused', async () => {
  const log = join(dir, 'zigzag.csv');
  execFileSync(SHOAL, ['sim', '--vehicle', 'remus100', '--rpm', '1500', '--zigzag', '10/10', '--execute-at', '40', '--duration', '240',
    '--csv', log], { env: { ...process.env, SHOAL_VEHICLE_DIR: join(ROOT, 'engine', 'vehicles') }, stdio: 'ignore' });
  await page.goto(`${base}/#/identify`);
  await screenReady('#/identify');
  let chooser = page.waitForEvent('filechooser');
  await page.click('#identify-file');
  await (await chooser).setFiles(log);
  await page.waitForFunction(() => /zigzag\.csv/.test(document.querySelector('#identify-file-name').textContent));
  await page.selectOption('[data-field="vehicle"]', 'remus100');
  await page.fill('[data-field="speed"]', '1.5');
  await page.press('[data-field="speed"]', 'Tab');
  await page.fill('[data-field="from"]', '40');
  await page.press('[data-field="from"]', 'Tab');
  await page.click('#identify-run');
  await page.locator('#identify-summary').waitFor();
  const summary = await text('#identify-summary');
  const fit = Number(/fit_percent\s+([\d.]+)/.exec(summary)[1]);
  assert.ok(fit > 85, `the Nomoto fit explains the yaw rate (${fit} %)`);
  assert.match(summary, /derived\.N_ur/);
  assert.ok(await page.locator('#identify-plots canvas').count() >= 2, 'logged against fitted, and the rudder');
  await shot('13-identify-yaw');
  // the file's own coefficients, fitted on the full model's replay
  await page.fill('[data-field="greybox"]', 'N_ur,N_uudr');
  await page.press('[data-field="greybox"]', 'Tab');
  await page.click('#identify-run');
  // hundreds of replays of the full model under the sanitizers: give it time on a busy machine
  await page.waitForFunction(() => /greybox\.values\.N_ur/.test(document.querySelector('#identify-summary')?.textContent || ''), null, { timeout: 90000 });
  await page.fill('[data-field="greybox"]', '');
  await page.press('[data-field="greybox"]', 'Tab');

  await page.selectOption('#identify-kind', 'validate');
  await page.selectOption('[data-field="vehicle"]', 'remus100');
  await page.click('#identify-run');
  await page.waitForFunction(() => /mean_error_m/.test(document.querySelector('#identify-summary')?.textContent || ''));
  const mean = Number(/mean_error_m\s+([\d.]+)/.exec(await text('#identify-summary'))[1]);
  assert.ok(mean < 1, `the model replays its own log (${mean} m)`);
  await page.locator('#identify-track').waitFor();
  await shot('13b-identify-validate');

  const bad = join(dir, 'backwards.csv');
  writeFileSync(bad, `t,delta_r,r\n${Array.from({ length: 120 }, (_, i) => `${i === 60 ? 1 : i * 0.1},${i > 30 ? 0.1 : 0},${i > 30 ? 0.01 : 0}`).join('\n')}\n`);
  await page.selectOption('#identify-kind', 'yaw');
  chooser = page.waitForEvent('filechooser');
  await page.click('#identify-file');
  await (await chooser).setFiles(bad);
  await page.waitForFunction(() => /backwards/.test(document.querySelector('#identify-file-name').textContent));
  await page.click('#identify-run');
  await page.locator('#identify-refused').waitFor();
  assert.match(await text('#identify-refused'), /\bt\b/);
  await shot('13c-identify-refused');
});

test('a small laptop and a wall screen: the replay at 1366 × 768, the plan at 2560 × 1440', async () => {
  await page.setViewportSize({ width: 1366, height: 768 });
  await page.goto(`${base}/#/runs/${S.run}`);
  await screenReady(`#/runs/${S.run}`);
  const map = await page.locator('#map').boundingBox();
  assert.ok(map.width > 700 && map.height > 300, `the map keeps room (${map.width} × ${map.height})`);
  await shot('12a-replay-laptop');
  await page.setViewportSize({ width: 2560, height: 1440 });
  await page.goto(`${base}/#/plans/${S.plan}`);
  await screenReady(`#/plans/${S.plan}`);
  await shot('12-plan-wall-screen');
  await page.setViewportSize({ width: 1600, height: 950 });
});

test('no console errors on any screen', () => {
  assert.deepEqual(problems, []);
});
