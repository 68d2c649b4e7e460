#!/usr/bin/python3
# keepout_check.py — an independent reader of Shoal's plans (issue 16): every leg of
# every vehicle measured against the mission's area holes and exclusion zones with
# shapely (GEOS), on a local transverse-Mercator projection (pyproj) about the mission
# origin. Debian's python3-shapely and python3-pyproj; nothing of Shoal's geometry.
#   keepout_check.py MISSION.json PLAN.json [TOLERANCE_M]
# Prints one JSON line: metres inside the zones (each shrunk by the tolerance, 0.5 m by
# default), metres within the plan's clearance less the tolerance, per zone, and the
# worst leg. Exit 0 always; the caller judges.
import json
import sys

from pyproj import Transformer
from shapely.geometry import LineString, Polygon
from shapely.ops import transform

mission = json.load(open(sys.argv[1]))
plan = json.load(open(sys.argv[2]))
tol = float(sys.argv[3]) if len(sys.argv) > 3 else 0.5
o = mission["origin"]
tm = Transformer.from_crs("EPSG:4326", f"+proj=tmerc +lat_0={o['lat']} +lon_0={o['lon']} +k=1 +x_0=0 +y_0=0 +ellps=WGS84",
                          always_xy=True)


def proj(geom):
    return transform(lambda x, y, z=None: tm.transform(x, y), geom)


summary = plan["summary"]
clearance = summary.get("clearance_m", 0.0) or 0.0
zones = []  # (name, polygon, clearance)
for i, f in enumerate((mission.get("exclusions") or {}).get("features", [])):
    props = f.get("properties") or {}
    ring = f["geometry"]["coordinates"][0]
    c = props.get("clearance_m", clearance)
    zones.append((f"exclusion {i + 1}", proj(Polygon(ring)), c))
for f in mission["areas"]["features"]:
    for r, ring in enumerate(f["geometry"]["coordinates"][1:], 1):
        zones.append((f"hole {r} of {f['properties']['name']}", proj(Polygon(ring)), clearance))

inside = within = 0.0
worst = (0.0, None)
per_zone = {}
for v in plan["vehicles"]:
    legs = v["legs"]
    for li, leg in enumerate(legs):
        pts = [(p[0], p[1]) for p in leg["path"]]
        if len(pts) < 2:
            continue
        line = proj(LineString(pts))
        for name, poly, c in zones:
            shrunk = poly.buffer(-tol)
            a = line.intersection(shrunk).length if not shrunk.is_empty else 0.0
            # the launch and recovery legs may start within a clearance (keepout.h)
            b = 0.0
            if c - tol > 0 and li not in (0, len(legs) - 1):
                b = line.intersection(poly.buffer(c - tol, 32)).length
            if a > 0 or b > 0:
                inside += a
                within += b
                per_zone[name] = per_zone.get(name, 0.0) + a
                if a + b > worst[0]:
                    worst = (a + b, f"vehicle {v['id']} leg {li + 1} ({leg['kind']}) {name}: {a:.1f} m inside, {b:.1f} m within {c:g} m")
print(json.dumps({"zones": len(zones), "inside_m": round(inside, 2), "within_clearance_m": round(within, 2),
                  "per_zone_inside_m": {k: round(x, 2) for k, x in per_zone.items()}, "worst": worst[1]}))
