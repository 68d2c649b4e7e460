// web/tools/land.mjs — the offline land layer, made at `make web` from Natural Earth
// (the world-atlas npm package's TopoJSON, decoded with topojson-client): the 1:10m land
// cut into 5° cells, one GeoJSON file each (web/vendor/land/LAT_LON.json, only the cells
// with land), that map.js loads for what is in view from zoom 6; and the 1:50m land
// whole (web/vendor/land/world-50m.json) below that. Polygons are clipped to their cell
// (Sutherland–Hodgman: the land is drawn filled, without an outline, so the cuts do
// not show) and their coordinates rounded to 1e-5° (about a metre).
// Usage: node web/tools/land.mjs OUT_DIR
import { readFileSync, writeFileSync, mkdirSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import { join } from 'node:path';
import { feature } from 'topojson-client';

const CELL = 5;
const out = process.argv[2] || 'web/vendor/land';
const require = createRequire(import.meta.url);
const topo = (name) => JSON.parse(readFileSync(require.resolve(`world-atlas/${name}`), 'utf8'));
const r5 = (v) => Math.round(v * 1e5) / 1e5;

// every outer ring and hole of the land, as [[lon, lat], ...] polygons
function polygons(t) {
  const f = feature(t, t.objects.land);
  const geoms = f.type === 'FeatureCollection' ? f.features.map((x) => x.geometry) : [f.geometry];
  return geoms.flatMap((g) => (g.type === 'Polygon' ? [g.coordinates] : g.type === 'MultiPolygon' ? g.coordinates : []));
}

// one ring clipped to the rectangle [x0, x1] × [y0, y1]
function clipRing(ring, x0, y0, x1, y1) {
  const edges = [
    [(p) => p[0] >= x0, (a, b) => [x0, a[1] + ((b[1] - a[1]) * (x0 - a[0])) / (b[0] - a[0])]],
    [(p) => p[0] <= x1, (a, b) => [x1, a[1] + ((b[1] - a[1]) * (x1 - a[0])) / (b[0] - a[0])]],
    [(p) => p[1] >= y0, (a, b) => [a[0] + ((b[0] - a[0]) * (y0 - a[1])) / (b[1] - a[1]), y0]],
    [(p) => p[1] <= y1, (a, b) => [a[0] + ((b[0] - a[0]) * (y1 - a[1])) / (b[1] - a[1]), y1]],
  ];
  let pts = ring.slice(0, -1);
  for (const [inside, cut] of edges) {
    const next = [];
    for (let k = 0; k < pts.length; k++) {
      const a = pts[(k + pts.length - 1) % pts.length], b = pts[k];
      if (inside(b)) { if (!inside(a)) next.push(cut(a, b)); next.push(b); } else if (inside(a)) next.push(cut(a, b));
    }
    pts = next;
    if (!pts.length) return null;
  }
  const ringOut = pts.map(([x, y]) => [r5(x), r5(y)]).filter((p, k, all) => !k || p[0] !== all[k - 1][0] || p[1] !== all[k - 1][1]);
  if (ringOut.length < 3) return null;
  ringOut.push(ringOut[0]);
  return ringOut;
}

function bbox(ring) {
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const [x, y] of ring) { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); }
  return [x0, y0, x1, y1];
}

rmSync(out, { recursive: true, force: true });
mkdirSync(out, { recursive: true });
const cells = new Map();
for (const poly of polygons(topo('land-10m.json'))) {
  const [bx0, by0, bx1, by1] = bbox(poly[0]);
  for (let cy = Math.floor(by0 / CELL) * CELL; cy < by1; cy += CELL) {
    for (let cx = Math.floor(bx0 / CELL) * CELL; cx < bx1; cx += CELL) {
      const outer = clipRing(poly[0], cx, cy, cx + CELL, cy + CELL);
      if (!outer) continue;
      const holes = poly.slice(1).map((h) => clipRing(h, cx, cy, cx + CELL, cy + CELL)).filter(Boolean);
      const key = `${cy}_${cx}`;
      if (!cells.has(key)) cells.set(key, []);
      cells.get(key).push([outer, ...holes]);
    }
  }
}
for (const [key, polys] of cells) {
  writeFileSync(join(out, `${key}.json`), JSON.stringify({ type: 'Feature', properties: {}, geometry: { type: 'MultiPolygon', coordinates: polys } }));
}
const world = polygons(topo('land-50m.json')).map((p) => p.map((ring) => ring.map(([x, y]) => [Math.round(x * 1e3) / 1e3, Math.round(y * 1e3) / 1e3])));
writeFileSync(join(out, 'world-50m.json'), JSON.stringify({ type: 'Feature', properties: {}, geometry: { type: 'MultiPolygon', coordinates: world } }));
writeFileSync(join(out, 'index.json'), JSON.stringify({ cell: CELL, cells: [...cells.keys()].sort(), source: 'Natural Earth 1:10m and 1:50m land (world-atlas 2.0.2)' }));
console.log(`land: ${cells.size} cells of ${CELL}° in ${out}`);
