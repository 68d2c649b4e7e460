/* SPDX-License-Identifier: MIT
 * export.h — a plan at the edges: the plan JSON of the API and CLI, and the interchange
 * formats operators load elsewhere — GeoJSON (RFC 7946), KML 2.2, CSV of waypoints and a
 * QGroundControl .plan mission per vehicle (and a stored zip to carry one per vehicle).
 * Positions go out as WGS84 lon/lat (the mission's NED frame converted back), angles in
 * degrees.
 *
 * One convention in every format (README "Exports"):
 *  - vehicles are numbered 1..N (the plan's index k is vehicle k + 1) in properties,
 *    placemark names and file names; the leader is vehicle 1;
 *  - the vertical: GeoJSON z is elevation (negative below the sea surface, RFC 7946
 *    §3.1.1), KML altitudes are absolute and negative, the CSV has a depth_m column
 *    (positive down), the .plan altitudes are negative relative to the launch at the
 *    surface, as ArduSub flies them; the plan JSON's paths carry depth (positive down),
 *    as the planner works.
 *
 * Ownership: json_t results are new references the caller json_decref's; strings and
 * byte buffers are malloc'd and the caller frees them. NULL on allocation failure. */
#ifndef SHOAL_ENGINE_EXPORT_H
#define SHOAL_ENGINE_EXPORT_H

#include <jansson.h>
#include <stddef.h>
#include <stdint.h>

#include "mission.h"
#include "plan.h"

/** How far the waypoints of a .plan may take the vehicle from the planned turn: every
 *  planned turn point is within this of the straight legs between the waypoints kept. */
#define EXP_QGC_TOL_M 1.0

/** A point of the mission's NED frame (x north, y east, m) as WGS84 lon/lat degrees. */
void exp_lonlat(const msn_mission *m, double x, double y, double *lon, double *lat);

/** The inverse: WGS84 lon/lat degrees (at the surface) to the mission's NED frame, m. */
void exp_ned(const msn_mission *m, double lon, double lat, double *x, double *y);

/** {"vehicles": […legs…], "summary": {…}} as the planner issue specifies; each vehicle
 *  has its index "id" (0-based, as the post reads it) and its number "vehicle" (1-based,
 *  as every export names it). */
json_t *exp_plan_json(const msn_mission *m, const pln_plan *p);

/** Which features a GeoJSON export holds: everything, or one geometry type so that a
 *  Shapefile or a GeoPackage layer can be written from it directly. */
typedef enum exp_layer {
    EXP_LAYER_ALL = 0, /* areas, exclusions (Polygon) and legs (LineString/MultiLineString) */
    EXP_LAYER_POLYGONS, /* the areas and exclusions only */
    EXP_LAYER_LINES     /* the legs only, every one a MultiLineString */
} exp_layer;

/** Parses "all", "polygons" or "lines"; −1 for anything else. */
int exp_layer_parse(const char *s);

/** A FeatureCollection: the areas, exclusions and every leg, each with the properties
 *  kind, vehicle, area and name (null where they do not apply; exclusions also reason),
 *  legs cut at the antimeridian (RFC 7946 §3.1.9). */
json_t *exp_plan_geojson(const msn_mission *m, const pln_plan *p, exp_layer layer);

/** A GeoJSON Polygon geometry of p (NED in m's frame, normalised): closed rings of
 *  [lon, lat] in degrees rounded to 1e-7° (about 1 cm), shell first, wound by RFC 7946's
 *  right-hand rule (shell counter-clockwise), as mission documents take them. */
json_t *exp_polygon_geometry(const msn_mission *m, const ply_polygon *p);

/** KML 2.2: folders for the areas (holes as inner boundaries), the exclusions and each
 *  vehicle (lanes, turns, transits, documentation in sub-folders), styled, every
 *  placemark named after the mission's names. */
char *exp_plan_kml(const msn_mission *m, const pln_plan *p);

/** CSV: vehicle,leg,kind,area,point,lon,lat,depth_m,t_start_s,t_end_s (vehicle 1..N). */
char *exp_plan_csv(const msn_mission *m, const pln_plan *p);

/** Options of a QGroundControl .plan. */
typedef struct exp_qgc_opts {
    int generic;    /* firmwareType 0 (generic MAVLink) instead of 3 (ArduPilot: ArduSub) */
    int area_fence; /* each area as an inclusion fence (its holes as exclusions) */
    double tol_m;   /* turn simplification tolerance; 0: EXP_QGC_TOL_M */
} exp_qgc_opts;

/** QGroundControl .plan (plan version 1, mission version 2) for the vehicle of index k
 *  (0-based; the file calls it vehicle k + 1): NAV_WAYPOINT items in
 *  MAV_FRAME_GLOBAL_RELATIVE_ALT with the altitude −depth below the launch at the
 *  surface, each with Altitude, AltitudeMode (1, relative), AMSLAltAboveTerrain (null)
 *  and params[7], doJumpId 1, 2, …; a change of depth at one position is an item of its
 *  own; turns cut to the fewest waypoints that keep every planned turn point within
 *  tol_m; no two consecutive items alike. The mission's exclusions are geoFence
 *  polygons with inclusion false; o may be NULL (defaults). NULL for a bad k. */
json_t *exp_plan_qgc(const msn_mission *m, const pln_plan *p, int k, const exp_qgc_opts *o);

/** Adds polygon p (NED in m's frame) to a .plan's geoFence: its shell with `inclusion`,
 *  and, for an inclusion, its holes as exclusions. The hook for further keep-outs. */
void exp_qgc_fence_add(json_t *plan, const msn_mission *m, const ply_polygon *p, int inclusion);

/** The waypoints kept of path points (x, y, z) i0..i1 (inclusive): idx[0] = i0, …,
 *  idx[n−1] = i1, the fewest such that every point between two kept ones lies within
 *  tol of the straight segment joining them (3-D, m). Returns n, or −1 on allocation
 *  failure. idx has room for i1 − i0 + 1 entries. */
int exp_simplify(const double *x, const double *y, const double *z, int i0, int i1, double tol, int *idx);

/** CRC-32 (ISO-HDLC, as zip and PNG use) of n bytes. */
uint32_t exp_crc32(const void *data, size_t n);

/** A zip archive of n files stored without compression (method 0), in order: names and
 *  their bytes. *out_len gets the archive's size. NULL on allocation failure or when a
 *  name or file exceeds the classic zip's limits (64 KiB names, 4 GiB files). */
unsigned char *exp_zip(int n, const char *const *names, const char *const *data, const size_t *len,
                       size_t *out_len);

#endif
