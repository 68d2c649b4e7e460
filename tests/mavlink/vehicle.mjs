// vehicle.mjs — a MAVLink vehicle played by an independent implementation (the npm
// packages node-mavlink and mavlink-mappings, pinned in package-lock.json), for the
// tests of shoald's MAVLink listener and mission upload (tests/e2e/mavlink.test.mjs) and
// the fuzz corpus (tests/fuzz/corpus/mavlink, made by `node tests/mavlink/vehicle.mjs
// corpus DIR`). It sends telemetry over loopback UDP and answers the mission protocol
// as a vehicle does (mavlink.io/en/services/mission.html): MISSION_COUNT → it asks
// MISSION_REQUEST_INT seq by seq → MISSION_ITEM_INT → its MISSION_ACK. Faults on
// demand: ignore the first COUNT or the first copy of an item (a lost message: the
// ground station must time out and resend), or refuse with a MAV_MISSION_RESULT.
import dgram from 'node:dgram';
import { mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import pkg from 'node-mavlink';

const { minimal, common, MavLinkProtocolV1, MavLinkProtocolV2, MavLinkPacketSplitter, MavLinkPacketParser, MavLinkPacketSignature } = pkg;
export { minimal, common, MavLinkProtocolV1, MavLinkProtocolV2, MavLinkPacketSignature };

const REGISTRY = { ...minimal.REGISTRY, ...common.REGISTRY };

export class Vehicle {
  // sysid, compid; to: {host, port} of shoald's listener; key: a 32-byte Buffer to sign with
  constructor({ sysid = 1, compid = 1, to, key = null }) {
    Object.assign(this, { sysid, compid, to, key });
    this.seq = 0;
    this.received = [];      // every packet shoald sent: { name, data, signed, signatureOk }
    this.missions = {};      // mission_type → items received
    this.faults = { dropCount: 0, dropItem: new Set(), nack: {} }; // nack[type] = MAV_MISSION_RESULT
    this.rx = null;
  }

  async open() {
    this.sock = dgram.createSocket('udp4');
    await new Promise((r) => this.sock.bind(0, '127.0.0.1', r));
    const splitter = new MavLinkPacketSplitter();
    const parser = new MavLinkPacketParser();
    splitter.pipe(parser);
    parser.on('data', (p) => this.#onPacket(p));
    this.sock.on('message', (buf) => splitter.write(buf));
    return this;
  }

  close() { this.sock.close(); }

  // the frame as bytes (v2, signed with the key when there is one; v1 when asked)
  frame(msg, { v1 = false, key = this.key } = {}) {
    if (v1) return new MavLinkProtocolV1(this.sysid, this.compid).serialize(msg, this.seq++ & 255);
    const proto = new MavLinkProtocolV2(this.sysid, this.compid, key ? MavLinkProtocolV2.IFLAG_SIGNED : 0);
    const buf = proto.serialize(msg, this.seq++ & 255);
    if (!key) return buf;
    // node-mavlink stamps Date.now() (ms); the signing spec wants each frame of a link
    // newer than the last (10 µs units), so the stamp is made strictly increasing here
    const signed = proto.sign(buf, 1, key);
    const sig = new MavLinkPacketSignature(signed);
    this.stamp = Math.max(sig.timestamp, (this.stamp ?? 0) + 1);
    sig.timestamp = this.stamp;
    sig.signature = sig.calculate(key);
    return signed;
  }

  sendRaw(buf) {
    return new Promise((r, j) => this.sock.send(buf, this.to.port, this.to.host, (e) => (e ? j(e) : r())));
  }

  send(msg, opts) { return this.sendRaw(this.frame(msg, opts)); }

  #onPacket(p) {
    const clazz = REGISTRY[p.header.msgid];
    if (!clazz) return;
    const data = p.protocol.data(p.payload, clazz);
    const signed = !!p.signature;
    const signatureOk = signed && this.key ? p.signature.matches(this.key) : false;
    this.received.push({ name: clazz.MSG_NAME, data, signed, signatureOk });
    if (this.rx) this.rx(clazz.MSG_NAME, data);
    if (clazz.MSG_NAME === 'MISSION_COUNT') this.#onCount(data);
    else if (clazz.MSG_NAME === 'MISSION_ITEM_INT') this.#onItem(data);
  }

  #request(type, seq) {
    const r = new common.MissionRequestInt();
    Object.assign(r, { targetSystem: 255, targetComponent: 190, seq, missionType: type });
    return this.send(r);
  }

  #ack(type, result) {
    const a = new common.MissionAck();
    Object.assign(a, { targetSystem: 255, targetComponent: 190, type: result, missionType: type });
    return this.send(a);
  }

  #onCount(d) {
    if (this.faults.dropCount > 0) { this.faults.dropCount--; return; } // "lost"
    this.expect = { type: d.missionType, count: d.count, next: 0, items: [] };
    if (d.count === 0) return this.#finish();
    this.#request(d.missionType, 0);
  }

  #onItem(d) {
    const x = this.expect;
    if (!x || d.missionType !== x.type) return;
    const key = `${x.type}:${d.seq}`;
    if (this.faults.dropItem.has(key)) { this.faults.dropItem.delete(key); return; } // "lost"
    if (d.seq !== x.next) { this.#request(x.type, x.next); return; }
    x.items.push(d);
    x.next++;
    if (x.next < x.count) this.#request(x.type, x.next);
    else this.#finish();
  }

  #finish() {
    const x = this.expect;
    this.missions[x.type] = x.items;
    const nack = this.faults.nack[x.type];
    this.#ack(x.type, nack ?? 0);
    this.expect = null;
  }
}

// The telemetry a BlueROV2-like ArduSub vehicle sends, with the values the tests expect.
export function telemetry({ lat = 47.1234567, lon = 8.7654321, depth = 10, density = 1025, atm = 101325 } = {}) {
  const hb = Object.assign(new minimal.Heartbeat(), { type: 12, autopilot: 3, baseMode: 0x80 | 0x01, customMode: 3, systemStatus: 4, mavlinkVersion: 3 });
  const att = Object.assign(new common.Attitude(), { timeBootMs: 1000, roll: 0.1, pitch: -0.05, yaw: 1.0, rollspeed: 0, pitchspeed: 0, yawspeed: 0 });
  const p2 = Object.assign(new common.ScaledPressure2(), { timeBootMs: 1000, pressAbs: (atm + density * 9.80665 * depth) / 100, pressDiff: 0, temperature: 1500 });
  const sys = Object.assign(new common.SysStatus(), { voltageBattery: 15800, currentBattery: 120, batteryRemaining: 76, load: 100 });
  const dist = Object.assign(new common.DistanceSensor(), { timeBootMs: 1000, minDistance: 20, maxDistance: 5000, currentDistance: 350, type: 1, id: 0, orientation: 25, covariance: 0 });
  const text = Object.assign(new common.StatusText(), { severity: 6, text: 'Leak check passed' });
  const gpi = Object.assign(new common.GlobalPositionInt(), { timeBootMs: 1000, lat: Math.round(lat * 1e7), lon: Math.round(lon * 1e7), alt: -10000, relativeAlt: -10000, vx: 0, vy: 120, vz: 0, hdg: 9000 });
  return [hb, att, p2, sys, dist, text, gpi];
}

// `node tests/mavlink/vehicle.mjs corpus DIR`: seed frames for the decoder's fuzz corpus.
if (process.argv[2] === 'corpus') {
  const dir = process.argv[3];
  mkdirSync(dir, { recursive: true });
  const v = new Vehicle({ sysid: 7, to: null });
  const key = Buffer.alloc(32, 7);
  const msgs = telemetry();
  msgs.forEach((m, i) => {
    writeFileSync(join(dir, `v2-${m.constructor.MSG_NAME.toLowerCase()}`), v.frame(m));
    if (i < 2) writeFileSync(join(dir, `v1-${m.constructor.MSG_NAME.toLowerCase()}`), v.frame(m, { v1: true }));
  });
  writeFileSync(join(dir, 'v2-signed-global_position_int'), v.frame(msgs[6], { key }));
  writeFileSync(join(dir, 'v2-several'), Buffer.concat(msgs.map((m) => v.frame(m))));
  const ack = Object.assign(new common.MissionAck(), { targetSystem: 255, targetComponent: 190, type: 14, missionType: 0 });
  writeFileSync(join(dir, 'v2-mission_ack'), v.frame(ack));
  const req = Object.assign(new common.MissionRequestInt(), { targetSystem: 255, targetComponent: 190, seq: 3, missionType: 1 });
  writeFileSync(join(dir, 'v2-mission_request_int'), v.frame(req));
}
