// shapes.js — the mission editor's drawing tools that Geoman has not: a circle as a
// polygon of a stated number of vertices, and an area grown or shrunk by a distance
// (offset). Pure functions of [lon, lat] rings (GeoJSON order) in degrees; distances in
// metres. No DOM, no Leaflet: missions.js calls them and puts the result in the document.

const R = 6371008.8; // mean Earth radius (IUGG), m: the spherical formulas below
const D2R = Math.PI / 180;

// The point at distance d (m) and bearing b (rad, clockwise from north) from lat/lon
// (degrees): the great-circle destination on a sphere (Williams, Aviation Formulary
// v1.47, "Lat/lon given radial and distance").
export function destination(lat, lon, d, b) {
  const p1 = lat * D2R, l1 = lon * D2R, dr = d / R;
  const p2 = Math.asin(Math.sin(p1) * Math.cos(dr) + Math.cos(p1) * Math.sin(dr) * Math.cos(b));
  const l2 = l1 + Math.atan2(Math.sin(b) * Math.sin(dr) * Math.cos(p1), Math.cos(dr) - Math.sin(p1) * Math.sin(p2));
  return [((l2 / D2R + 540) % 360) - 180, p2 / D2R];
}

// A circle of radius r (m) about lat/lon as a closed ring of n vertices (3..720), wound
// counter-clockwise (RFC 7946 §3.1.6's right-hand rule for a shell): bearings taken
// from north going west.
export function circleRing(lat, lon, r, n) {
  if (!(r > 0)) throw new Error('the radius must be more than 0 m');
  if (!(Number.isInteger(n) && n >= 3 && n <= 720)) throw new Error('a circle takes 3 to 720 vertices');
  const ring = [];
  for (let k = 0; k < n; k++) ring.push(destination(lat, lon, r, (-2 * Math.PI * k) / n).map((v) => Math.round(v * 1e7) / 1e7));
  ring.push(ring[0].slice());
  return ring;
}

// Local metres about a reference (equirectangular: exact enough across an area of a few
// tens of km, where the editor works) and back.
function frame(rings) {
  const pts = rings.flat();
  const lat0 = pts.reduce((a, p) => a + p[1], 0) / pts.length, lon0 = pts.reduce((a, p) => a + p[0], 0) / pts.length;
  const kx = R * D2R * Math.cos(lat0 * D2R), ky = R * D2R;
  return { to: ([x, y]) => [(x - lon0) * kx, (y - lat0) * ky], from: ([x, y]) => [Math.round((lon0 + x / kx) * 1e7) / 1e7, Math.round((lat0 + y / ky) * 1e7) / 1e7] };
}
const signedArea = (r) => { let s = 0; for (let k = 0; k < r.length; k++) { const a = r[k], b = r[(k + 1) % r.length]; s += a[0] * b[1] - b[0] * a[1]; } return s / 2; };

// One open ring (no repeated last point) in metres moved outward by d (m; negative:
// inward), where outward is to the right of travel for a counter-clockwise ring. Mitred
// corners; a corner sharper than the miter limit is bevelled (two points), so a spike
// cannot shoot out far past d.
function offsetOpen(pts, d) {
  const n = pts.length, out = [];
  const ccw = signedArea(pts) > 0 ? 1 : -1;
  const normal = (a, b) => { const dx = b[0] - a[0], dy = b[1] - a[1], l = Math.hypot(dx, dy) || 1; return [(ccw * dy) / l, (-ccw * dx) / l]; };
  for (let k = 0; k < n; k++) {
    const prev = pts[(k - 1 + n) % n], cur = pts[k], next = pts[(k + 1) % n];
    const n1 = normal(prev, cur), n2 = normal(cur, next);
    const bx = n1[0] + n2[0], by = n1[1] + n2[1], bl = Math.hypot(bx, by);
    const cosHalf = bl / 2; // cos of half the turn between the two normals
    if (cosHalf > 0.5) {
      // the miter: along the bisector, d / cos(half) from the corner (at most 2 d)
      const s = d / cosHalf;
      out.push([cur[0] + (bx / bl) * s, cur[1] + (by / bl) * s]);
    } else {
      out.push([cur[0] + n1[0] * d, cur[1] + n1[1] * d], [cur[0] + n2[0] * d, cur[1] + n2[1] * d]);
    }
  }
  return out;
}

function segmentsCross(a, b, c, e) {
  const o = (p, q, r) => Math.sign((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]));
  return o(a, b, c) * o(a, b, e) < 0 && o(c, e, a) * o(c, e, b) < 0;
}
// whether an open ring crosses itself (any two edges that are not neighbours)
export function selfCrosses(pts) {
  const n = pts.length;
  for (let i = 0; i < n; i++) for (let j = i + 2; j < n; j++) {
    if (i === 0 && j === n - 1) continue;
    if (segmentsCross(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n])) return true;
  }
  return false;
}

function inside(p, ring) {
  let c = false;
  for (let i = 0, j = ring.length - 1; i < ring.length; j = i++) {
    const a = ring[i], b = ring[j];
    if ((a[1] > p[1]) !== (b[1] > p[1]) && p[0] < ((b[0] - a[0]) * (p[1] - a[1])) / (b[1] - a[1]) + a[0]) c = !c;
  }
  return c;
}
function distToRing(p, ring) {
  let best = Infinity;
  for (let k = 0; k < ring.length; k++) {
    const a = ring[k], b = ring[(k + 1) % ring.length], dx = b[0] - a[0], dy = b[1] - a[1];
    const t = Math.max(0, Math.min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy || 1)));
    best = Math.min(best, Math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy));
  }
  return best;
}
// whether ring g is ring r moved out by d (in for d < 0): every vertex on that side of r
// and about |d| from it. A ring shrunk past itself fails (its vertices end up outside
// or closer than |d|), even where its winding survives (a rectangle flipped both ways).
const isOffsetOf = (g, r, d) => g.every((p) => inside(p, r) === d < 0 && distToRing(p, r) > 0.98 * Math.abs(d));

// A polygon's rings ([shell, ...holes], closed, [lon, lat]) grown by d metres (negative:
// shrunk): the shell moves out by d, each hole in by d (growing the area shrinks its
// holes), a hole that closes up is dropped. Throws, saying why, when the result would
// cross itself or the shell would vanish (shrinking a narrow area too far).
export function offsetRings(rings, d) {
  if (!isFinite(d) || d === 0) throw new Error('the distance must be a number of metres other than 0');
  const f = frame(rings);
  const open = (r) => r.slice(0, r.length - 1).map(f.to);
  const shell = open(rings[0]);
  const a0 = Math.abs(signedArea(shell));
  const grown = offsetOpen(shell, d);
  // a shell shrunk past itself turns inside out: its winding flips
  if (Math.sign(signedArea(grown)) !== Math.sign(signedArea(shell)) || Math.abs(signedArea(grown)) < 1e-6 * a0 || !isOffsetOf(grown, shell, d)) {
    throw new Error(d < 0 ? `shrinking by ${-d} m leaves nothing of the area (or cuts it apart): try a smaller distance` : `growing by ${d} m does not make one outline: try a smaller distance`);
  }
  if (selfCrosses(grown)) throw new Error(`offsetting by ${d} m makes the outline cross itself: try a smaller distance`);
  const out = [grown];
  let dropped = 0;
  for (const hole of rings.slice(1)) {
    const hp = open(hole);
    const g = offsetOpen(hp, -d);
    if (Math.sign(signedArea(g)) !== Math.sign(signedArea(hp)) || selfCrosses(g) || !isOffsetOf(g, hp, -d)) { dropped++; continue; }
    out.push(g);
  }
  return { rings: out.map((r) => { const c = r.map(f.from); c.push(c[0].slice()); return c; }), dropped };
}
