/* SPDX-License-Identifier: MIT
 * runexp.h — a flown (or simulated) run at the edges: its stored tracks as GeoJSON
 * (RFC 7946), KML 2.2 and GPX 1.1, its telemetry as CSV, and its contacts as GeoJSON and
 * CSV, for the operator to load in GIS tools, Google Earth or a GPS. This module owns
 * the formats only: it takes the rows the store hands out (db.h: telemetry rows
 * {"t_s","vehicle","body"} whose body is a vehicle of a frame as server/runs.c writes
 * it, contacts {"t_s","vehicle","lon","lat","object","documented"}) and reads no files.
 *
 * The conventions are export.h's, so a run and its plan load side by side:
 *  - vehicles are numbered 1..N (1 the leader) in properties, names and columns;
 *  - the vertical: GeoJSON z is elevation (−depth: negative below the surface, RFC 7946
 *    §3.1.1), KML altitudes are absolute and negative, GPX <ele> is −depth (elevation
 *    above the sea surface as WGS84 height is not known here), and the CSVs carry
 *    depth_m positive down, as the frames do;
 *  - positions are WGS84 lon/lat degrees with 7 decimals (about 1 cm).
 * A vehicle's track is its positions in time order, one per stored row (the store keeps
 * a row every 10 simulated s); rows still on deck before launch are left out, and a
 * track of fewer than two positions is left out of the line formats (it has no line).
 * Tracks are not cut at the antimeridian (a run spans kilometres, not the date line).
 *
 * Limits: at most RXP_MAX_ROWS rows (SHL_ERANGE "rows"); vehicles 1..RXP_MAX_VEHICLES.
 *
 * Ownership: json_t results are new references the caller json_decref's; strings are
 * malloc'd and the caller frees them. NULL on failure with e set (SHL_EINVAL naming the
 * row and field, "rows[12].body.lon"; SHL_ERANGE; SHL_ENOMEM). Inputs are not changed. */
#ifndef SHOAL_ENGINE_RUNEXP_H
#define SHOAL_ENGINE_RUNEXP_H

#include <jansson.h>
#include <stdint.h>

#include "shl.h"

#define RXP_MAX_ROWS 2000000L /* an 18.5 h run of 6 vehicles stores about 40 000 */
#define RXP_MAX_VEHICLES 16

/** What names the run in the files: its id, a title (the mission's name; may be NULL)
 *  and when its simulated time 0 was, as Unix seconds (< 0: not known — GPX then has
 *  no <time>, KML no TimeSpan). */
typedef struct rxp_run {
    int64_t id;
    const char *title;
    double start_unix_s;
} rxp_run;

/** A FeatureCollection with one Feature per vehicle: a LineString of [lon, lat, −depth]
 *  with properties kind "track", run, vehicle, points, t_start_s, t_end_s. */
json_t *rxp_tracks_geojson(const json_t *rows, const rxp_run *r, shl_err *e);

/** KML 2.2: a Document with one styled Placemark per vehicle ("Vehicle N"), a LineString
 *  with altitudeMode absolute and a TimeSpan when the start is known. */
char *rxp_tracks_kml(const json_t *rows, const rxp_run *r, shl_err *e);

/** GPX 1.1: one <trk> per vehicle ("Vehicle N", <number>N</number>), one <trkseg> of
 *  <trkpt lat lon> with <ele> −depth and <time> when the start is known. */
char *rxp_tracks_gpx(const json_t *rows, const rxp_run *r, shl_err *e);

/** CSV with a header, one line a row in the store's order (t_s, then vehicle):
 *  t_s,vehicle,mode,lon,lat,depth_m,altitude_m,heading_deg,pitch_deg,roll_deg,u_mps,
 *  sog_mps,rpm,rudder_deg,stern_deg,battery_wh,energy_wh,threat,threat_value,comm_ok,
 *  leader_age_s,swath_m,tau_s,est_lon,est_lat,est_depth_m — a value the row lacks is
 *  empty. */
char *rxp_telemetry_csv(const json_t *rows, shl_err *e);

/** A FeatureCollection of Points [lon, lat], one a contact, with properties kind
 *  "contact", run, t_s, vehicle, object (the class, "false alarm" for one that was
 *  not a real object), documented (boolean). */
json_t *rxp_contacts_geojson(const json_t *rows, const rxp_run *r, shl_err *e);

/** CSV: t_s,vehicle,lon,lat,object,documented (documented 0/1; object quoted as
 *  RFC 4180 wants when it holds a comma, quote or line break). */
char *rxp_contacts_csv(const json_t *rows, shl_err *e);

#endif
