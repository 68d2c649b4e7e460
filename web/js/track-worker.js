// track-worker.js — a Web Worker that fetches a run's stored telemetry and parses it off
// the page's thread (run.js, through track.js). The run's time is cut into windows
// fetched side by side, each page by page (1,000 rows a page, keyed by t_s); each page
// goes back as frames ({t_s, vehicles}) as soon as it is parsed, so the page shows
// progress and never holds one long task. Messages in: {url, token, duration, windows};
// out: {type: 'frames', window, frames, rows} per page, then {type: 'done', rows} or
// {type: 'error', status, message}.

const PAGE = 1000;

async function getPage(url, token) {
  const res = await fetch(url, { headers: token ? { Authorization: `Bearer ${token}` } : {} });
  const text = await res.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = null; }
  if (!res.ok) {
    const e = new Error((data && data.error && data.error.message) || `HTTP ${res.status}`);
    e.status = res.status;
    throw e;
  }
  return Array.isArray(data) ? data : [];
}

// rows of one instant into one frame (the server sorts by t_s, then vehicle)
function framesOf(rows) {
  const out = [];
  for (const r of rows) {
    let f = out[out.length - 1];
    if (!f || f.t_s !== r.t_s) { f = { t_s: r.t_s, vehicles: [] }; out.push(f); }
    f.vehicles.push(r.body);
  }
  return out;
}

let total = 0;
// one window [from, to) whole, page by page
async function fetchWindow(url, token, from, to) {
  const rows = [];
  for (;;) {
    const page = await getPage(`${url}${url.includes('?') ? '&' : '?'}from=${from}&to=${to}&limit=${PAGE}`, token);
    if (page.length < PAGE) { rows.push(...page); return rows; }
    // rows of the last instant may straddle the page: take that instant again, whole
    const last = page[page.length - 1].t_s;
    let cut = page.length;
    while (cut > 0 && page[cut - 1].t_s === last) cut--;
    // from a microsecond before it: the JSON's t_s is the stored one rounded (12
    // digits), maybe a hair above it, and t_s >= that would skip the instant
    if (cut > 0) { rows.push(...page.slice(0, cut)); from = last - 1e-6; } else { rows.push(...page); from = last + 1e-6; }
  }
}

// The windows of windowS seconds fetched `parallel` at a time, and handed back in time
// order as each one (and those before it) is in: the page draws the track as it comes.
onmessage = async (ev) => {
  const { url, token, duration, windowS, parallel } = ev.data;
  const n = duration > 0 && windowS > 0 ? Math.max(1, Math.ceil(duration / windowS)) : 1;
  const step = n > 1 ? windowS : 0;
  const done = new Array(n);
  let next = 0, posted = 0;
  total = 0;
  const flush = () => {
    while (posted < n && done[posted]) {
      total += done[posted].length;
      postMessage({ type: 'frames', frames: framesOf(done[posted]), rows: total });
      done[posted] = null;
      posted++;
    }
  };
  async function lane() {
    while (next < n) {
      const w = next++;
      done[w] = await fetchWindow(url, token, w * step, w === n - 1 ? 1e12 : (w + 1) * step);
      flush();
    }
  }
  try {
    await Promise.all(Array.from({ length: Math.min(n, parallel || 4) }, lane));
    postMessage({ type: 'done', rows: total });
  } catch (e) {
    postMessage({ type: 'error', status: e.status || 0, message: e.message });
  }
};
