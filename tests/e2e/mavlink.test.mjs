// mavlink.test.mjs — real vehicles on shoald (issue 20), with an independent MAVLink
// implementation (npm node-mavlink + mavlink-mappings, tests/mavlink/vehicle.mjs)
// playing the vehicle over loopback UDP: telemetry in (on the websocket and in the
// store with the right values), the mission upload with a lost message (retries) and a
// refusal (NACK), signing, bad input counted and dropped, the CRC_EXTRA table checked
// against mavlink-mappings', and NMEA over UDP and TCP (with a reconnect). No timing
// assertions: every wait is for a state, bounded only so a failure does not hang.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import dgram from 'node:dgram';
import net from 'node:net';
import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import mm from 'mavlink-mappings';
import { ROOT, OUT, startShoald, stopShoald, launchChromium, openPage } from './lib.mjs';
import { Vehicle, telemetry, common, minimal } from '../mavlink/vehicle.mjs';
import { connectWs } from '../mavlink/ws.mjs';

const KEY = Buffer.from('00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff', 'hex');
let dir, main, signed, tcpServer, tcpPort, mavPort, nmeaPort, sMavPort;
const tcpSockets = [];
const opened = []; // sockets a failed test left open: closed in after(), so the file ends
const track = (x) => { opened.push(x); return x; };

function freeUdpPort() {
  return new Promise((r) => { const s = dgram.createSocket('udp4'); s.bind(0, '127.0.0.1', () => { const p = s.address().port; s.close(() => r(p)); }); });
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
async function until(what, fn, ms = 20000) {
  const end = Date.now() + ms;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error(`waited ${ms} ms for ${what}`);
    await sleep(50);
  }
}
async function api(srv, method, path, body) {
  const r = await fetch(srv.base + path, { method, headers: body ? { 'content-type': 'application/json' } : {}, body: body ? JSON.stringify(body) : undefined });
  const t = await r.text();
  let json = null;
  try { json = JSON.parse(t); } catch { /* text */ }
  return { status: r.status, json, text: t };
}
const metric = (text, name) => { const m = text.match(new RegExp(`^${name.replace(/[{}"]/g, (c) => `\\${c}`)} (\\d+)`, 'm')); return m ? Number(m[1]) : -1; };

before(async () => {
  dir = mkdtempSync(join(tmpdir(), 'shoal-mavlink-'));
  tcpServer = net.createServer((s) => { tcpSockets.push(s); s.on('error', () => {}); });
  await new Promise((r) => tcpServer.listen(0, '127.0.0.1', r));
  tcpPort = tcpServer.address().port;
  mavPort = await freeUdpPort();
  nmeaPort = await freeUdpPort();
  main = await startShoald(join(dir, 'main.db'), ['--mavlink-udp', `127.0.0.1:${mavPort}`, '--nmea-udp', `127.0.0.1:${nmeaPort}`,
    '--nmea-tcp', `127.0.0.1:${tcpPort}`, '--nmea-relay', 'gnss', '--listen-rate', '400', '--mavlink-names', '9=bluerov']);
  sMavPort = await freeUdpPort();
  signed = await startShoald(join(dir, 'signed.db'), ['--mavlink-udp', `127.0.0.1:${sMavPort}`, '--mavlink-key', KEY.toString('hex'), '--demo', '']);
});

after(async () => {
  for (const x of opened) { try { x.close(); } catch { /* closed already */ } }
  await stopShoald(main?.server);
  await stopShoald(signed?.server);
  for (const s of tcpSockets) s.destroy();
  tcpServer?.close();
  rmSync(dir, { recursive: true, force: true });
});

test('CRC_EXTRA of every message the decoder knows equals mavlink-mappings\'', () => {
  const src = readFileSync(join(ROOT, 'server', 'mavlink.c'), 'utf8');
  const ids = Object.fromEntries(readFileSync(join(ROOT, 'server', 'mavlink.h'), 'utf8').matchAll(/MAV_MSG_(\w+) = (\d+)/g).toArray?.() ?? [...readFileSync(join(ROOT, 'server', 'mavlink.h'), 'utf8').matchAll(/MAV_MSG_(\w+) = (\d+)/g)].map((m) => [m[1], Number(m[2])]));
  const rows = [...src.matchAll(/\{MAV_MSG_(\w+), (\d+), (\d+), (\d+)\}/g)];
  assert.ok(rows.length >= 17, 'the table was read');
  for (const [, name, crc] of rows) {
    const id = ids[name];
    assert.equal(Number(crc), mm.MSG_ID_MAGIC_NUMBER[id], `CRC_EXTRA of ${name} (${id})`);
  }
});

test('telemetry from a vehicle: on the websocket and in the store with the right values', async () => {
  const ws = track(await connectWs(main.wsPort));
  ws.send({ type: 'subscribe', relay: 'bluerov' });
  await ws.waitFor((m) => m.type === 'subscribed');
  const v = track(await new Vehicle({ sysid: 9, to: { host: '127.0.0.1', port: mavPort } }).open());
  for (const m of telemetry()) { await v.send(m); await sleep(5); }
  const f = await ws.waitFor((m) => m.type === 'frame' && m.relay === 'bluerov');
  const x = f.vehicles[0];
  assert.equal(x.vehicle, 'bluerov');
  assert.ok(Math.abs(x.lat - 47.1234567) < 1e-7 && Math.abs(x.lon - 8.7654321) < 1e-7, JSON.stringify(x));
  assert.ok(Math.abs(x.depth_m - 10) < 0.01, `depth from SCALED_PRESSURE2: ${x.depth_m}`);
  assert.equal(x.heading_deg, 90);
  assert.ok(Math.abs(x.speed_mps - 1.2) < 1e-9 && Math.abs(x.course_deg - 90) < 1e-9);
  assert.equal(x.altitude_m, 3.5);
  assert.equal(x.battery_v, 15.8);
  assert.equal(x.battery_pct, 76);
  assert.ok(Math.abs(x.roll_deg - 0.1 * 180 / Math.PI) < 1e-3 && Math.abs(x.pitch_deg + 0.05 * 180 / Math.PI) < 1e-3);
  assert.equal(x.mode, 'AUTO');
  assert.equal(x.armed, true);
  const modeEv = await ws.waitFor((m) => m.type === 'event' && m.kind === 'mode');
  assert.equal(modeEv.mode, 'AUTO');
  const txt = await ws.waitFor((m) => m.type === 'event' && m.kind === 'statustext');
  assert.equal(txt.text, 'Leak check passed');
  // a change of mode is one event; the same heartbeat again is none
  const hb = telemetry()[0];
  await v.send(hb);
  await v.send(Object.assign(hb, { customMode: 19 }));
  await ws.waitFor((m) => m.type === 'event' && m.kind === 'mode' && m.mode === 'MANUAL');
  assert.equal(ws.messages.filter((m) => m.type === 'event' && m.kind === 'mode').length, 2);
  const stored = await until('the stored fix', async () => { const r = await api(main, 'GET', '/api/relays/bluerov/telemetry'); return r.status === 200 && r.json?.length ? r.json : null; });
  const b = stored[0].body;
  assert.ok(Math.abs(b.depth_m - 10) < 0.01, JSON.stringify(stored[0]));
  assert.equal(b.mode, 'AUTO');
  assert.equal(b.battery_v, 15.8);
  const relays = await until('the relay listed', async () => { const r = await api(main, 'GET', '/api/relays'); return r.json.relays.find((y) => y.name === 'bluerov' && y.frames >= 1); });
  assert.ok(relays.frames >= 1);
  ws.close();
  v.close();
});

async function demoPlan(srv) {
  const ms = await api(srv, 'GET', '/api/missions');
  const id = ms.json.missions[0].id;
  const p = await api(srv, 'POST', `/api/missions/${id}/plans`);
  assert.equal(p.status, 201, p.text);
  return p.json.id;
}

test('mission upload: the export\'s items and the keep-outs as a fence, through a lost count and a lost item', async () => {
  const planId = await demoPlan(main);
  const v = track(await new Vehicle({ sysid: 9, to: { host: '127.0.0.1', port: mavPort } }).open());
  await v.send(telemetry()[0]); // heard from: the upload goes to this address
  await until('the heartbeat', async () => (await api(main, 'GET', '/metrics')).text.match(/shoal_mavlink_frames_total\{status="ok"\} ([1-9]\d*)/));
  await sleep(100);
  v.faults.dropCount = 1;             // the first MISSION_COUNT is "lost"
  v.faults.dropItem.add('0:2');       // and the first copy of mission item 2
  const ws = track(await connectWs(main.wsPort));
  ws.send({ type: 'subscribe', relay: 'bluerov' });
  await ws.waitFor((m) => m.type === 'subscribed');
  const r = await api(main, 'POST', `/api/plans/${planId}/upload`, { vehicle: 1, target: { sysid: 9, compid: 1 } });
  let ans = r.json;
  assert.ok(r.status === 200 || r.status === 202, r.text);
  if (r.status === 202) ans = (await ws.waitFor((m) => m.type === 'event' && m.kind === 'upload' && m.state !== 'running', 60000));
  assert.equal(ans.state, 'accepted', JSON.stringify(ans));
  assert.ok(ans.retries >= 2, `a retry for the lost count and one for the lost item: ${ans.retries}`);
  const qgc = (await api(main, 'GET', `/api/plans/${planId}/export?format=qgc&vehicle=1`)).json;
  const items = v.missions[0];
  assert.equal(items.length, qgc.mission.items.length + 1, 'home, then every item of the .plan');
  assert.equal(items[0].x, Math.round(qgc.mission.plannedHomePosition[0] * 1e7));
  qgc.mission.items.forEach((it, i) => {
    const g = items[i + 1];
    assert.equal(g.seq, i + 1);
    assert.equal(g.command, it.command);
    assert.equal(g.frame, it.frame);
    assert.equal(g.x, Math.round(it.params[4] * 1e7));
    assert.equal(g.y, Math.round(it.params[5] * 1e7));
    assert.ok(Math.abs(g.z - it.params[6]) < 1e-3);
  });
  const fence = v.missions[1];
  const verts = qgc.geoFence.polygons.reduce((n, p) => n + p.polygon.length, 0);
  assert.ok(verts > 0, 'the demo mission has keep-outs');
  assert.equal(fence.length, verts);
  assert.ok(fence.every((f) => f.command === 5002 || f.command === 5001));
  assert.equal(fence[0].param1, qgc.geoFence.polygons[0].polygon.length);
  const evs = ws.messages.filter((m) => m.type === 'event' && m.kind === 'upload');
  assert.ok(evs.some((e) => e.state === 'running' && e.retries > 0), 'a retry is an event');
  assert.ok(evs.some((e) => e.state === 'accepted'));
  // a refusal reaches the operator as such
  v.faults.nack[1] = 4; // MAV_MISSION_NO_SPACE for the fence
  const n = await api(main, 'POST', `/api/plans/${planId}/upload`, { vehicle: 1, target: { sysid: 9 } });
  assert.equal(n.status, 502, n.text);
  assert.equal(n.json.state, 'failed');
  assert.equal(n.json.result, 'MAV_MISSION_NO_SPACE');
  assert.equal(n.json.phase, 'fence');
  assert.match(n.json.message, /refused the fence/);
  // the wrong target, a viewer's bad body
  assert.equal((await api(main, 'POST', `/api/plans/${planId}/upload`, { vehicle: 1, target: { sysid: 42 } })).status, 409);
  assert.equal((await api(main, 'POST', `/api/plans/${planId}/upload`, { vehicle: 1 })).status, 422);
  assert.equal((await api(main, 'POST', `/api/plans/${planId}/upload`, { vehicle: 99, target: { sysid: 9 } })).status, 422);
  ws.close();
  v.close();
});

test('the post: a MAVLink vehicle\'s mode, armed and link age on the relay screen; "Upload to vehicle" with its answer', async () => {
  const v = track(await new Vehicle({ sysid: 9, to: { host: '127.0.0.1', port: mavPort } }).open());
  for (const m of telemetry()) await v.send(m);
  const browser = await launchChromium();
  opened.push(browser);
  const problems = [];
  const page = await openPage(browser, [1400, 900], /^$/, problems);
  await page.goto(`${main.base}/#/relays/bluerov`);
  await page.waitForFunction(() => /AUTO · armed/.test(document.querySelector('#relay-vehicles')?.textContent || ''));
  await page.waitForFunction(() => /\d+ s/.test(document.querySelector('#relay-vehicles .link-age')?.textContent || ''));
  assert.match(await page.textContent('#relay-vehicles'), /15\.8 V · 76 %/);
  await page.screenshot({ path: join(OUT, '20-mavlink-relay.png') });
  const planId = await demoPlan(main);
  await page.goto(`${main.base}/#/plans/${planId}`);
  await page.waitForSelector('#upload-form');
  await page.fill('#upload-form input[name=sysid]', '9');
  await page.click('#upload-vehicle');
  await page.waitForFunction(() => /accepted/.test(document.querySelector('#upload-state')?.textContent || ''), null, { timeout: 60000 });
  assert.match(await page.textContent('#upload-state'), /bluerov: accepted · fence · \d+\/\d+ items \(100 %\) · MAV_MISSION_ACCEPTED/);
  await page.screenshot({ path: join(OUT, '20-mavlink-upload.png') });
  assert.deepEqual(problems, []);
  await browser.close();
  v.close();
});

test('signing: signed frames are taken, unsigned and badly signed ones refused; the upload is signed', async () => {
  const good = track(await new Vehicle({ sysid: 3, to: { host: '127.0.0.1', port: sMavPort }, key: KEY }).open());
  const plain = track(await new Vehicle({ sysid: 4, to: { host: '127.0.0.1', port: sMavPort } }).open());
  const forger = track(await new Vehicle({ sysid: 5, to: { host: '127.0.0.1', port: sMavPort }, key: Buffer.alloc(32, 1) }).open());
  for (const m of telemetry()) { await good.send(m); await plain.send(m); await forger.send(m); }
  await until('the signed vehicle stored', async () => (await api(signed, 'GET', '/api/relays/mavlink-3/telemetry')).json?.length);
  const mt = (await api(signed, 'GET', '/metrics')).text;
  assert.ok(metric(mt, 'shoal_mavlink_frames_total{status="unsigned"}') >= 7, mt);
  assert.ok(metric(mt, 'shoal_mavlink_frames_total{status="signature"}') >= 7, mt);
  assert.equal((await api(signed, 'GET', '/api/relays/mavlink-4/telemetry')).json?.length ?? 0, 0);
  assert.equal((await api(signed, 'GET', '/api/relays/mavlink-5/telemetry')).json?.length ?? 0, 0);
  // a replayed signed frame (same timestamp) is refused
  const again = good.frame(telemetry()[6]);
  await good.sendRaw(again);
  await good.sendRaw(again);
  await until('the replay counted', async () => metric((await api(signed, 'GET', '/metrics')).text, 'shoal_mavlink_frames_total{status="replay"}') >= 1);
  // the demo is off here: a mission of its own
  const doc = readFileSync(join(ROOT, 'examples', 'missions', 'three-areas.json'), 'utf8');
  const m = await api(signed, 'POST', '/api/missions', JSON.parse(doc));
  assert.equal(m.status, 201, m.text);
  const p = await api(signed, 'POST', `/api/missions/${m.json.id}/plans`);
  const r = await api(signed, 'POST', `/api/plans/${p.json.id}/upload`, { vehicle: 2, target: { sysid: 3, compid: 1 } });
  assert.equal(r.status, 200, r.text);
  const mission = good.received.filter((x) => x.name.startsWith('MISSION_'));
  assert.ok(mission.length > 2 && mission.every((x) => x.signed && x.signatureOk), 'every mission frame signed with the key');
  good.close(); plain.close(); forger.close();
});

test('bad input: wrong CRC, truncated, unknown id, garbage, a flood — counted, dropped, the server answers', async () => {
  const before_ = (await api(main, 'GET', '/metrics')).text;
  const v = track(await new Vehicle({ sysid: 11, to: { host: '127.0.0.1', port: mavPort } }).open());
  const good = v.frame(telemetry()[6]);
  const badCrc = Buffer.from(good); badCrc[12] ^= 0xff;
  const unknown = Buffer.from(good); unknown[7] = 0xe7; unknown[8] = 0x03; // msgid 999
  await v.sendRaw(badCrc);
  await v.sendRaw(good.subarray(0, 20));
  await v.sendRaw(unknown);
  await v.sendRaw(Buffer.from('this is not MAVLink at all'));
  await v.sendRaw(Buffer.alloc(3000, 0xfd)); // oversize
  const m1 = await until('the bad frames counted', async () => {
    const t = (await api(main, 'GET', '/metrics')).text;
    return metric(t, 'shoal_mavlink_frames_total{status="crc"}') > metric(before_, 'shoal_mavlink_frames_total{status="crc"}') &&
      metric(t, 'shoal_mavlink_frames_total{status="truncated"}') > metric(before_, 'shoal_mavlink_frames_total{status="truncated"}') &&
      metric(t, 'shoal_mavlink_frames_total{status="unknown_message"}') > metric(before_, 'shoal_mavlink_frames_total{status="unknown_message"}') &&
      metric(t, 'shoal_listen_dropped_total{listener="mavlink-udp",reason="oversize"}') >= 1 ? t : null;
  });
  assert.ok(metric(m1, 'shoal_listen_dropped_total{listener="mavlink-udp",reason="malformed"}') >= 4);
  // a flood from one address: over the rate, dropped and counted
  const flood = track(dgram.createSocket('udp4'));
  for (let i = 0; i < 3000; i++) flood.send(good, mavPort, '127.0.0.1');
  await until('the flood counted', async () => metric((await api(main, 'GET', '/metrics')).text, 'shoal_listen_dropped_total{listener="mavlink-udp",reason="rate"}') > 0);
  flood.close();
  assert.equal((await api(main, 'GET', '/api/health')).status, 200);
  // a source outside the allow list: dropped, counted, nothing stored
  const fencedPort = await freeUdpPort();
  const fenced = await startShoald(join(dir, 'fenced.db'), ['--mavlink-udp', `127.0.0.1:${fencedPort}`, '--listen-allow', '10.0.0.0/8,192.168.2.0/24', '--demo', '']);
  try {
    const w = track(await new Vehicle({ sysid: 12, to: { host: '127.0.0.1', port: fencedPort } }).open());
    for (const m of telemetry()) await w.send(m);
    await until('the refused source counted', async () => metric((await api(fenced, 'GET', '/metrics')).text, 'shoal_listen_dropped_total{listener="mavlink-udp",reason="source"}') >= 7);
    assert.equal((await api(fenced, 'GET', '/api/relays')).json.relays.length, 0);
  } finally { await stopShoald(fenced.server); }
  // the metrics as Prometheus reads them
  const text = (await api(main, 'GET', '/metrics')).text;
  writeFileSync(join(dir, 'metrics.txt'), text);
  const said = execFileSync('sh', ['-c', `promtool check metrics < ${join(dir, 'metrics.txt')} 2>&1 || true`]).toString();
  assert.equal(said.trim(), '', said);
  v.close();
});

test('NMEA over UDP and over TCP (with a reconnect) into the same relay', async () => {
  const gga = (hh) => { const body = `GPGGA,${hh}0000.00,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,`; let c = 0; for (const ch of body) c ^= ch.charCodeAt(0); return `$${body}*${c.toString(16).toUpperCase().padStart(2, '0')}\r\n`; };
  const u = track(dgram.createSocket('udp4'));
  await new Promise((r) => u.send(Buffer.from(gga('10')), nmeaPort, '127.0.0.1', r));
  await until('the UDP fix', async () => (await api(main, 'GET', '/api/relays/gnss/telemetry')).json?.length === 1);
  await new Promise((r) => u.send(Buffer.from('$GPGGA,garbage*00\r\n'), nmeaPort, '127.0.0.1', r));
  await until('the bad line counted', async () => metric((await api(main, 'GET', '/metrics')).text, 'shoal_listen_dropped_total{listener="nmea-udp",reason="malformed"}') >= 1);
  u.close();
  const s1 = await until('shoald connected', () => tcpSockets[0]);
  s1.write(gga('11').slice(0, 20)); // a line in two pieces
  await sleep(20);
  s1.write(gga('11').slice(20));
  await until('the first TCP fix', async () => (await api(main, 'GET', '/api/relays/gnss/telemetry')).json?.length === 2);
  s1.destroy(); // the source goes away; shoald reconnects
  const s2 = await until('shoald reconnected', () => tcpSockets[1]);
  s2.write(gga('12'));
  const r = await until('the fix after the reconnect', async () => { const x = (await api(main, 'GET', '/api/relays/gnss/telemetry')).json; return x?.length === 3 ? x : null; });
  assert.ok(r.every((f) => Math.abs(f.body.lat - 48.1173) < 1e-4 && f.body.vehicle === 'gnss'), JSON.stringify(r));
  assert.ok(metric((await api(main, 'GET', '/metrics')).text, 'shoal_nmea_tcp_connects_total') >= 2);
});
