// ws.mjs — the least websocket client the MAVLink tests need (RFC 6455 over node:net):
// the handshake, masked text frames out, unmasked text frames in (shoald sends no
// fragments to a client for messages under its frame size). Node 20 has no WebSocket
// without a flag, and the browser tests' Chromium is more than these tests need.
import net from 'node:net';
import { randomBytes } from 'node:crypto';

export function connectWs(port, path = '/') {
  return new Promise((resolve, reject) => {
    const sock = net.connect(port, '127.0.0.1');
    const key = randomBytes(16).toString('base64');
    let buf = Buffer.alloc(0), open = false;
    const messages = [], waiters = [];
    const ws = {
      messages,
      send(obj) {
        const data = Buffer.from(JSON.stringify(obj));
        const mask = randomBytes(4);
        const head = data.length < 126 ? Buffer.from([0x81, 0x80 | data.length]) : Buffer.from([0x81, 0x80 | 126, data.length >> 8, data.length & 255]);
        const body = Buffer.from(data.map((b, i) => b ^ mask[i & 3]));
        sock.write(Buffer.concat([head, mask, body]));
      },
      // resolves with the first message (past or future) for which pred is true
      waitFor(pred, ms = 20000) {
        const hit = messages.find(pred);
        if (hit) return Promise.resolve(hit);
        return new Promise((res, rej) => {
          const timer = setTimeout(() => rej(new Error(`no such websocket message in ${ms} ms; got ${JSON.stringify(messages.slice(-5))}`)), ms);
          waiters.push({ pred, res: (m) => { clearTimeout(timer); res(m); } });
        });
      },
      close() { sock.destroy(); },
    };
    sock.on('error', reject);
    sock.on('connect', () => sock.write(`GET ${path} HTTP/1.1\r\nHost: 127.0.0.1:${port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: ${key}\r\nSec-WebSocket-Version: 13\r\n\r\n`));
    sock.on('data', (d) => {
      buf = Buffer.concat([buf, d]);
      if (!open) {
        const end = buf.indexOf('\r\n\r\n');
        if (end < 0) return;
        if (!/^HTTP\/1\.1 101/.test(buf.subarray(0, end).toString())) return reject(new Error(buf.toString()));
        buf = buf.subarray(end + 4);
        open = true;
        resolve(ws);
      }
      for (;;) {
        if (buf.length < 2) return;
        let len = buf[1] & 127, off = 2;
        if (len === 126) { if (buf.length < 4) return; len = buf.readUInt16BE(2); off = 4; }
        else if (len === 127) { if (buf.length < 10) return; len = Number(buf.readBigUInt64BE(2)); off = 10; }
        if (buf.length < off + len) return;
        const op = buf[0] & 15, payload = buf.subarray(off, off + len);
        buf = buf.subarray(off + len);
        if (op !== 1) continue;
        const m = JSON.parse(payload.toString());
        messages.push(m);
        for (let i = waiters.length - 1; i >= 0; i--) if (waiters[i].pred(m)) { waiters[i].res(m); waiters.splice(i, 1); }
      }
    });
  });
}
