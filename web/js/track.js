// track.js — a run's stored telemetry as frames, fetched and parsed by a Web Worker
// (track-worker.js) so that a long run opens without freezing the page: the worker
// fetches windows of the run's time side by side and hands each page back as frames.
import { auth } from './api.js';

// Resolves to the frames ({t_s, vehicles}) in time order; onFrames(frames, rows) gets
// each part as it comes, in time order. nVehicles sizes the windows (the store keeps a
// row per vehicle every 10 simulated s). The promise's cancel() stops the worker (the
// operator left the screen).
export function loadTrack(runId, durationS, nVehicles, onFrames = null) {
  const worker = new Worker(new URL('./track-worker.js', import.meta.url));
  const done = new Promise((resolve, reject) => {
    const parts = [];
    worker.onmessage = (ev) => {
      const m = ev.data;
      if (m.type === 'frames') {
        parts.push(m.frames);
        if (onFrames) onFrames(m.frames, m.rows);
      } else {
        worker.terminate();
        if (m.type === 'done') resolve(parts.flat());
        else {
          const e = new Error(m.message); e.status = m.status;
          if (m.status === 401) window.dispatchEvent(new CustomEvent('shoal-unauthorized', { detail: { error: { message: m.message } } }));
          reject(e);
        }
      }
    };
    worker.onerror = (e) => { worker.terminate(); reject(new Error(`the track worker failed: ${e.message}`)); };
    worker.postMessage({ url: new URL(`/api/runs/${runId}/telemetry`, location.href).href, token: auth.token, duration: durationS || 0, windowS: (10 * 900) / Math.max(1, nVehicles || 1), parallel: 4 });
  });
  done.cancel = () => worker.terminate();
  return done;
}
