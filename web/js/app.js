// app.js — the operator post's shell: loads the server's configuration, builds the map
// once, and routes the location hash to a screen (#/missions, #/missions/ID,
// #/plans/ID, #/runs, #/runs/ID, #/rehearsals/ID, #/relays, #/relays/NAME, #/identify). A screen's enter() returns
// the function that takes its layers, timers and sockets down again.
import { get, auth, withToken } from './api.js';
import { $, notice, clearNotice, readFile } from './ui.js';
import { createMap } from './map.js';
import { enterList, enterEditor } from './missions.js';
import { enterPlan } from './plan.js';
import { enterRun } from './run.js';
import { enterRuns, enterRelays, enterRelay } from './relays.js';
import { enterIdentify } from './identify.js';
import { enterRehearsal } from './rehearsal.js';
import { getUnits, setUnits } from './units.js';

const ROUTES = [
  [/^#\/missions\/?$/, enterList, []],
  [/^#\/missions\/(new|\d+)$/, enterEditor, ['id']],
  [/^#\/plans\/(\d+)$/, enterPlan, ['id']],
  [/^#\/runs\/?$/, enterRuns, []],
  [/^#\/runs\/(\d+)$/, enterRun, ['id']],
  [/^#\/rehearsals\/(\d+)$/, enterRehearsal, ['id']],
  [/^#\/relays\/?$/, enterRelays, []],
  [/^#\/relays\/([A-Za-z0-9._-]+)$/, enterRelay, ['name']],
  [/^#\/identify\/?$/, enterIdentify, []],
];

// Asks for a token until the server takes one (GET /api/whoami), then shows who is
// signed in. The role decides what the screens show: body[data-role=viewer] hides the
// write actions (the server refuses them with 403 anyway).
async function signIn(message) {
  const dlg = $('#signin'), input = $('#token-input'), err = $('#token-error');
  for (;;) {
    if (auth.token) {
      try {
        const me = await get('/api/whoami');
        dlg.hidden = true;
        return me;
      } catch (e) {
        if (e.status !== 401) return { role: 'viewer', name: null, error: e.message };
        message = e.message;
        auth.token = '';
      }
    }
    dlg.hidden = false;
    err.hidden = !message;
    err.textContent = message || '';
    input.value = '';
    input.focus();
    await new Promise((resolve) => {
      $('#signin-form').onsubmit = (ev) => { ev.preventDefault(); auth.token = input.value.trim(); resolve(); };
    });
    message = auth.token ? '' : 'Enter a token';
  }
}

function showWho(me, config) {
  document.body.dataset.role = me.role;
  const who = $('#who');
  who.hidden = config.auth !== 'token';
  who.textContent = me.name ? `${me.name} · ${me.role}` : me.role;
  who.className = `muted role-${me.role}`;
  $('#sign-out').hidden = config.auth !== 'token';
  $('#api-link').href = withToken('/api/openapi.json');
}

async function main() {
  let config;
  try { config = await get('/api/config'); } catch (e) { config = { ws_port: Number(location.port) + 1, ws_path: '/' }; notice(`No server configuration: ${e.message}`, 'error'); }
  const me = config.auth === 'token' ? await signIn('') : { role: 'open', name: null };
  showWho(me, config);
  // the screen's question before it is left (the editor's unsaved work): asked on a move
  // to another screen of the app and before signing out, not only on a reload
  let guard = null;
  const mayLeave = () => { const q = guard && guard(); return !q || window.confirm(q); };
  $('#sign-out').addEventListener('click', () => {
    if (!mayLeave()) return;
    guard = null;
    ctx.leaveConfirmed = true; // the page's own beforeunload question is answered
    auth.token = '';
    location.reload();
  });
  // a token revoked while the page is open: ask again, then redraw the screen
  let asking = false;
  window.addEventListener('shoal-unauthorized', async (ev) => {
    if (asking) return;
    asking = true;
    config.auth = 'token'; // a token made while this page was open closes the open mode
    auth.token = '';
    showWho(await signIn(ev.detail?.error?.message || 'The token was refused'), config);
    asking = false;
    route();
  });
  const mapApi = createMap($('#map'), config);
  const panel = $('#panel'), bottom = $('#bottom');
  let keys = null;
  const ctx = {
    config, map: mapApi.map, mapApi, panel, bottom,
    setMapMode(mode) { document.body.dataset.mode = mode; setTimeout(() => mapApi.map.invalidateSize(), 0); },
    setKeys(fn) { keys = fn; },
    // fn() → a question while the screen has work that leaving would lose, else null
    setGuard(fn) { guard = fn; },
    setWsState(s) { const el = $('#ws-state'); el.textContent = `telemetry ${s}`; el.className = `ws-${s}`; },
  };
  window.shoal = ctx; // for the browser console (and the browser tests)
  // Geoman's toolbar stays off: the editor's own buttons drive it, so it shows only there
  if (mapApi.map.pm) mapApi.map.pm.removeControls();

  let leave = null, seq = 0, shown = null;
  async function route() {
    if (!location.hash) history.replaceState(null, '', '#/missions'); // the first screen, by name
    if (shown !== null && location.hash !== shown && !mayLeave()) {
      history.replaceState(null, '', shown); // stay: the address goes back without a new route
      return;
    }
    if (shown !== location.hash) clearNotice();
    shown = location.hash;
    guard = null;
    const my = ++seq;
    delete document.body.dataset.ready;
    if (leave) { try { leave(); } catch (e) { console.warn(e); } leave = null; }
    const [path, query] = (location.hash || '#/missions').split('?');
    const q = new URLSearchParams(query || '');
    for (const [re, enter, names] of ROUTES) {
      const m = re.exec(path);
      if (!m) continue;
      const params = { query: q };
      names.forEach((n, i) => { params[n] = decodeURIComponent(m[i + 1]); });
      document.querySelectorAll('header nav a').forEach((a) => a.classList.toggle('active', path.startsWith(a.getAttribute('href'))));
      bottom.hidden = true;
      const done = await enter(ctx, params);
      if (my !== seq) { if (done) done(); return; } // the operator moved on meanwhile
      leave = done;
      document.body.dataset.ready = location.hash; // the screen is drawn (the browser tests wait on it)
      return;
    }
    location.hash = '#/missions';
  }
  window.addEventListener('hashchange', route);
  document.addEventListener('keydown', (e) => {
    if (e.target.closest('input, select, textarea') || e.ctrlKey || e.metaKey || e.altKey) return;
    if (e.key === '?') { $('#help').hidden = !$('#help').hidden; return; }
    if (keys) keys(e);
  });
  $('#map-settings').addEventListener('click', () => { $('#settings').hidden = !$('#settings').hidden; });
  // metric or nautical readouts (units.js); the screens listen for shoal-units
  $('#units').value = getUnits();
  $('#units').addEventListener('change', (e) => setUnits(e.target.value));
  $('#load-coast').addEventListener('click', async () => {
    const f = await readFile('.geojson,.json');
    if (!f) return;
    try { mapApi.loadCoastline(JSON.parse(f.text)); notice(`Loaded ${f.name}`); } catch (e) { notice(`${f.name}: ${e.message}`, 'error'); }
  });
  $('#clear-coast').addEventListener('click', () => mapApi.clearCoastline());
  $('#tile-url').value = localStorage.getItem('shoal.tileUrl') || '';
  $('#tile-url').addEventListener('change', (e) => { mapApi.setCustomTiles(e.target.value.trim()); notice(e.target.value ? 'Custom tiles added to the layer menu' : 'Custom tiles removed'); });
  get('/api/health').then((hh) => { $('#server-state').textContent = `${hh.server || 'shoald'} up`; }).catch(() => { $('#server-state').textContent = 'server unreachable'; });
  await route();
}

window.addEventListener('error', (e) => notice(`Page error: ${e.message}`, 'error'));
main();
