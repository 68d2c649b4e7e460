// api.js — the operator post's only way to the server: the REST API under /api and the
// telemetry websocket. Errors come back as ApiError carrying the server's
// {code, message, field} and, for a rejected mission, the whole list of problems, so a
// form can put each message next to the field it names.

export class ApiError extends Error {
  constructor(status, body) {
    const e = (body && body.error) || {};
    super(e.message || `HTTP ${status}`);
    this.status = status;
    this.code = e.code || '';
    this.field = e.field || '';
    this.errors = (body && body.errors) || (e.message ? [{ field: e.field || '', message: e.message }] : []);
  }
}

// The access token (issue 9): kept for this browser tab's session only, sent as
// Authorization: Bearer on every request, and as ?access_token= where a header cannot
// go (the websocket, map tiles, download links).
const TOKEN_KEY = 'shoal.token';
export const auth = {
  get token() { return sessionStorage.getItem(TOKEN_KEY) || ''; },
  set token(t) { if (t) sessionStorage.setItem(TOKEN_KEY, t); else sessionStorage.removeItem(TOKEN_KEY); },
};
export function authHeaders(headers = {}) {
  return auth.token ? { ...headers, Authorization: `Bearer ${auth.token}` } : { ...headers };
}
export function withToken(url) {
  if (!auth.token) return url;
  return `${url}${url.includes('?') ? '&' : '?'}access_token=${encodeURIComponent(auth.token)}`;
}

export async function api(method, path, body, headers = {}) {
  const opt = { method, headers: authHeaders(headers) };
  if (body !== undefined) {
    opt.headers['Content-Type'] = 'application/json';
    opt.body = typeof body === 'string' ? body : JSON.stringify(body);
  }
  let res;
  try {
    res = await fetch(path, opt);
  } catch (err) {
    throw new ApiError(0, { error: { code: 'ENET', message: `the server did not answer (${err.message})`, field: '' } });
  }
  const text = await res.text();
  let data = null;
  if (text) {
    try { data = JSON.parse(text); } catch { data = text; }
  }
  // a token revoked or gone: the shell asks for one again (app.js)
  if (res.status === 401) window.dispatchEvent(new CustomEvent('shoal-unauthorized', { detail: data }));
  if (!res.ok) throw new ApiError(res.status, typeof data === 'object' ? data : null);
  return data;
}

export const get = (p) => api('GET', p);
export const post = (p, b) => api('POST', p, b === undefined ? {} : b);

// Every page of a list the server hands out `limit` at a time, keyed by `from` (stored
// telemetry: t_s ascending). Stops at `max` rows so a huge run cannot stall the page.
export async function getAllTelemetry(base, max = 200000, onPage = null) {
  const out = [];
  let from = 0;
  for (;;) {
    const page = await get(`${base}${base.includes('?') ? '&' : '?'}from=${from}&limit=1000`);
    if (!Array.isArray(page) || page.length === 0) break;
    out.push(...page);
    if (onPage) onPage(out.length);
    if (page.length < 1000 || out.length >= max) break;
    const last = page[page.length - 1].t_s;
    // rows of the last instant may straddle the page: take that instant again, whole
    let cut = page.length;
    while (cut > 0 && page[cut - 1].t_s === last) cut--;
    if (cut === 0) { from = last + 1e-6; continue; }
    out.length -= page.length - cut;
    from = last - 1e-6; // the JSON's t_s is rounded (12 digits), maybe a hair above the stored one
  }
  return out;
}

// The telemetry websocket: reconnects with a backoff and re-sends the subscription.
export class Telemetry {
  constructor(config, onMessage, onState) {
    this.config = config;
    this.onMessage = onMessage;
    this.onState = onState || (() => {});
    this.sub = null;
    this.ws = null;
    this.closed = false;
    this.backoff = 500;
  }
  url() {
    if (this.config.ws_url) {
      // a path behind a proxy (/ws) or a whole URL
      const u = this.config.ws_url.startsWith('/') ? `${location.protocol === 'https:' ? 'wss:' : 'ws:'}//${location.host}${this.config.ws_url}` : this.config.ws_url;
      return withToken(u);
    }
    const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
    return withToken(`${proto}//${location.hostname}:${this.config.ws_port}${this.config.ws_path || '/'}`);
  }
  subscribe(sub) {
    this.sub = sub;
    if (this.ws && this.ws.readyState === 1) this.ws.send(JSON.stringify({ type: 'subscribe', ...sub }));
    else if (!this.ws) this.open();
  }
  open() {
    if (this.closed) return;
    const ws = new WebSocket(this.url());
    this.ws = ws;
    this.onState('connecting');
    ws.onopen = () => {
      this.backoff = 500;
      this.onState('open');
      if (this.sub) ws.send(JSON.stringify({ type: 'subscribe', ...this.sub }));
    };
    ws.onmessage = (ev) => {
      let m;
      try { m = JSON.parse(ev.data); } catch { return; }
      this.onMessage(m);
    };
    ws.onclose = () => {
      this.ws = null;
      if (this.closed) return;
      this.onState('closed');
      setTimeout(() => this.open(), this.backoff);
      this.backoff = Math.min(this.backoff * 2, 10000);
    };
    ws.onerror = () => {}; // onclose follows and retries
  }
  close() {
    this.closed = true;
    if (this.ws) this.ws.close();
    this.ws = null;
  }
}
