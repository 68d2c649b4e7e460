/* SPDX-License-Identifier: MIT
 * export.h — a plan at the edges: the plan JSON of the API and CLI, and the interchange
 * formats operators load elsewhere — GeoJSON (RFC 7946), KML 2.2, CSV of waypoints and a
 * QGroundControl .plan mission per vehicle. Positions go out as WGS84 lon/lat and depth
 * (the mission's NED frame converted back), angles in degrees.
 *
 * Ownership: json_t results are new references the caller json_decref's; strings are
 * malloc'd and the caller frees them. NULL on allocation failure. */
#ifndef SHOAL_ENGINE_EXPORT_H
#define SHOAL_ENGINE_EXPORT_H

#include <jansson.h>

#include "mission.h"
#include "plan.h"

/** A point of the mission's NED frame (x north, y east, m) as WGS84 lon/lat degrees. */
void exp_lonlat(const msn_mission *m, double x, double y, double *lon, double *lat);

/** The inverse: WGS84 lon/lat degrees (at the surface) to the mission's NED frame, m. */
void exp_ned(const msn_mission *m, double lon, double lat, double *x, double *y);

/** {"vehicles": […legs…], "summary": {…}} as the planner issue specifies. */
json_t *exp_plan_json(const msn_mission *m, const pln_plan *p);

/** A FeatureCollection: the areas, exclusions and every leg as a LineString with its
 *  vehicle, kind and times. */
json_t *exp_plan_geojson(const msn_mission *m, const pln_plan *p);

/** A GeoJSON Polygon geometry of p (NED in m's frame, normalised): closed rings of
 *  [lon, lat] in degrees rounded to 1e-7° (about 1 cm), shell first, wound by RFC 7946's
 *  right-hand rule (shell counter-clockwise), as mission documents take them. */
json_t *exp_polygon_geometry(const msn_mission *m, const ply_polygon *p);

/** KML 2.2 document with a folder per vehicle. */
char *exp_plan_kml(const msn_mission *m, const pln_plan *p);

/** CSV: vehicle,leg,kind,area,point,lon,lat,depth_m,t_start_s,t_end_s. */
char *exp_plan_csv(const msn_mission *m, const pln_plan *p);

/** QGroundControl .plan (JSON, fileType "Plan", version 1) for one vehicle: its path
 *  points as NAV_WAYPOINT items (MAV_CMD 16) with altitude −depth relative to the
 *  surface (MAV_FRAME_GLOBAL, 0). */
json_t *exp_plan_qgc(const msn_mission *m, const pln_plan *p, int vehicle);

#endif
