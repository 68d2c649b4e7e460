/* SPDX-License-Identifier: MIT
 * gaps.h — gap repair export: after a simulated (or flown) survey, the parts of each
 * search area its swaths did not see, as a new area set the planner takes. This module
 * owns turning achieved-coverage grids (sensors.h sns_map: 0 outside the area, 1 inside
 * and unseen, 2 seen) into GeoJSON (RFC 7946, WGS84 lon/lat through the mission frame,
 * as export.c) whose features are mission-document areas, and splicing them into a
 * mission document. It does not plan, simulate or read files.
 *
 * Geometry. The unseen cells of one map are merged into 4-connected components, each
 * traced along the cell edges into one Polygon: the outer boundary as the shell and
 * every enclosed patch of seen (or outside) cells as a hole. Only corners are emitted
 * (no collinear vertices). Two cells touching only at a corner would make a ring touch
 * itself or a hole touch the shell — rings the mission parser rejects — so where that
 * happens one of the two other cells of the 2×2 block is added to the gap first
 * (preferably one inside the area): the gap only ever grows, and every polygon is valid
 * (ply_check) and holds all of its unseen cells. Cells are whole squares, so a gap along
 * the area's edge may reach up to one cell beyond the original boundary.
 *
 * Limits, each conservative (nothing unseen is cut out of a polygon that is kept):
 *   - components with less than min_area_m2 of unseen cells are dropped (reported);
 *   - at most PLY_MAX_RINGS − 1 holes per polygon: the smallest holes are filled;
 *   - at most PLY_MAX_POINTS vertices per polygon: the component is redrawn on a grid
 *     2, 4, 8 … times coarser (a coarse cell is in when any of its cells is), which can
 *     make it overlap a neighbouring gap by up to one coarse cell;
 *   - at most MSN_MAX_AREA_M2 per polygon: components are cut at tiles of a quarter
 *     of that area (adjacent pieces share an edge, they do not overlap);
 *   - at most MSN_MAX_AREAS features: the ones kept are those of the highest-priority
 *     source areas (priority 1 first), then the largest unseen area; the others are
 *     counted in "dropped.over_limit" and "truncated" is true;
 *   - maps of at most GAP_MAX_CELLS cells with cells of GAP_MIN_CELL_M..GAP_MAX_CELL_M.
 *
 * Output (gap_geojson): a FeatureCollection
 *   {"type": "FeatureCollection",
 *    "features": [{"type": "Feature",
 *                  "properties": {"name": "<area>-gap-<k>", "priority": …,
 *                                 "hydrology": {…the source area's, in the document
 *                                                schema of engine/mission.c…}},
 *                  "geometry": {"type": "Polygon", "coordinates": […]}}, …],
 *    "sources": {"<area>": ["<area>-gap-1", …], …},          every area given a map
 *    "gaps": [{"name", "area", "unseen_m2", "polygon_m2", "grid_m", "holes_filled"}, …],
 *    "dropped": {"below_min_area": {"count", "unseen_m2"},
 *                "over_limit": {"count", "unseen_m2"}},
 *    "min_area_m2": …, "truncated": false}
 * Features are ordered by source area, then by unseen area (gap-1 the largest); "gaps"
 * runs beside "features" with the figures (polygon_m2 ≥ unseen_m2; grid_m is the map's
 * cell unless the polygon was coarsened). A feature's properties are exactly what an
 * area of a mission document takes (name, priority, hydrology) and nothing more,
 * because msn_parse refuses unknown keys: the report lives in the foreign members
 * beside "features", which is also why the whole collection is not itself a valid
 * mission "areas" member — take its "features". Names are the source name cut to fit
 * MSN_NAME (at a UTF-8 boundary) and kept unique.
 *
 * Splicing into a mission (what gap_splice does, and the same with jq):
 *   1. "areas" := {"type": "FeatureCollection", "features": <the gap features>};
 *   2. every object with an "areas" list: each name is replaced by the gap names of
 *      that area from "sources" (none when the area has no gaps); an object whose list
 *      ends up empty is removed (it is not expected in any gap); objects without
 *      "areas" (every area) stay;
 *   3. everything else (origin, launch, exclusions, transit, requirements, fleet) stays.
 *   jq --slurpfile g gaps.json '$g[0] as $g
 *       | .areas = {type: "FeatureCollection", features: $g.features}
 *       | .objects = [.objects[]
 *           | if has("areas") then .areas = [.areas[] as $a | ($g.sources[$a] // [])[]] else . end
 *           | select((has("areas") | not) or (.areas | length > 0))]' \
 *     mission.json > gaps-mission.json && build/shoal plan gaps-mission.json
 * With no features there is nothing to replan (a mission needs at least one area);
 * with no object left the mission has nothing to look for: gap_splice refuses both.
 *
 * Ownership: the json_t results are new references the caller json_decref's; the
 * inputs are not modified. Working memory (about 5 bytes per map cell plus 0.5 MB) is
 * allocated and freed within the call. */
#ifndef SHOAL_ENGINE_GAPS_H
#define SHOAL_ENGINE_GAPS_H

#include <jansson.h>

#include "mission.h"
#include "sensors.h"
#include "shl.h"

#define GAP_MAX_CELLS (1L << 25) /* cells per map: 33.5 M, e.g. 5.8 km square at 1 m */
#define GAP_MIN_CELL_M 0.1       /* positions go out at 1e-7° (about 1 cm): cells stay well above */
#define GAP_MAX_CELL_M 1000.0

/** The unseen parts of the areas of m as a FeatureCollection of new areas (format
 *  above). maps[k] is the coverage grid of m->areas[k] (sns_map_init over its polygon),
 *  for k < n_maps ≤ m->n_areas; areas from n_maps on are left out. Components with less
 *  than min_area_m2 (≥ 0) of unseen cells are dropped. NULL on failure with e set:
 *  SHL_EINVAL naming the field ("n_maps", "min_area_m2", "maps[2].cell_m",
 *  "maps[0].cells[1234]", …), SHL_ERANGE for a map over GAP_MAX_CELLS, SHL_ENOMEM. */
json_t *gap_geojson(const msn_mission *m, const sns_map *maps, int n_maps, double min_area_m2, shl_err *e);

/** A new mission document: `mission` (a parsed document object) with its areas
 *  replaced by the features of `gaps` (a gap_geojson result) and its objects' area
 *  lists renamed through gaps' "sources" (steps 1–3 above). NULL on failure with e set:
 *  SHL_EINVAL when gaps has no features ("gaps.features"), lacks "sources"
 *  ("gaps.sources"), the mission is not an object or no object remains ("objects");
 *  SHL_ENOMEM. The result still goes through msn_parse like any document. */
json_t *gap_splice(const json_t *mission, const json_t *gaps, shl_err *e);

#endif
