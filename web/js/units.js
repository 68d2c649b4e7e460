// units.js — the operator's choice of units for the readouts, metric (m, km, m/s) or
// nautical (ft, nmi, kn), kept in this browser. Inside the post everything stays SI,
// as the server sends it; only what is shown changes. 1 nmi = 1852 m and 1 ft =
// 0.3048 m exactly (international definitions), 1 kn = 1852/3600 m/s.

const KEY = 'shoal.units';
export const NMI_M = 1852;
export const FT_M = 0.3048;
export const KN_MPS = 1852 / 3600;

export const getUnits = () => (localStorage.getItem(KEY) === 'nautical' ? 'nautical' : 'metric');
export function setUnits(u) {
  localStorage.setItem(KEY, u === 'nautical' ? 'nautical' : 'metric');
  window.dispatchEvent(new CustomEvent('shoal-units', { detail: getUnits() }));
}
const f = (v, d) => (v === null || v === undefined || !isFinite(v) ? '–' : Number(v).toFixed(d));

// a distance on the map: m or km; ft under a tenth of a mile, else nmi
export function fmtLen(m) {
  if (getUnits() === 'nautical') return Math.abs(m) < 0.1 * NMI_M ? `${f(m / FT_M, 0)} ft` : `${f(m / NMI_M, 2)} nmi`;
  return Math.abs(m) >= 1000 ? `${f(m / 1000, 2)} km` : `${f(m, 0)} m`;
}
// a depth or altitude: m or ft
export const fmtDepth = (m, d = 1) => (getUnits() === 'nautical' ? `${f(m / FT_M, Math.max(0, d - 1))} ft` : `${f(m, d)} m`);
// a speed: m/s or kn
export const fmtSpeed = (mps, d = 2) => (getUnits() === 'nautical' ? `${f(mps / KN_MPS, Math.max(1, d - 1))} kn` : `${f(mps, d)} m/s`);
// an area: km² or nmi²
export function fmtArea(m2) {
  if (getUnits() === 'nautical') return `${f(m2 / (NMI_M * NMI_M), m2 >= NMI_M * NMI_M ? 2 : 3)} nmi²`;
  return `${f(m2 / 1e6, m2 >= 1e6 ? 2 : 3)} km²`;
}
