/* SPDX-License-Identifier: MIT
 * mission.h — the mission set M of one search operation (seed 000 eq. 2.36): the
 * hydrology of each working area A_w and of the transit to it A_wt, the search objects
 * Z_w and the requirements R_w for detecting and documenting them, plus the fleet. Read
 * from the JSON mission document (GeoJSON areas in lon/lat at the edge), converted to
 * the local NED plane of the mission origin, and validated: every problem is reported
 * with the field it is in (e.g. "areas.features[0].geometry: ring 0 self-intersects at
 * vertex 2"), all of them, not just the first.
 *
 * Limits (documented for operators): at most MSN_MAX_AREAS areas and
 * MSN_MAX_EXCLUSIONS exclusion zones, PLY_MAX_POINTS vertices and PLY_MAX_RINGS rings
 * per polygon, MSN_MAX_AREA_M2 per area, documents up to MSN_MAX_BYTES. Every vertex
 * and the launch point must lie within MSN_MAX_RANGE_M of the origin: the planners work
 * on the flat tangent plane there, which distorts more with distance.
 *
 * Ownership: msn_mission is large (about 1 MB with its polygons): the caller allocates
 * it (heap), msn_parse fills it, nothing inside points elsewhere. */
#ifndef SHOAL_ENGINE_MISSION_H
#define SHOAL_ENGINE_MISSION_H

#include <stddef.h>

#include "env.h"
#include "geo.h"
#include "poly.h"
#include "shl.h"

#define MSN_MAX_AREAS 32
#define MSN_MAX_EXCLUSIONS 32
#define MSN_MAX_OBJECTS 16
#define MSN_MAX_TRUTH 64   /* ground-truth positions per object class */
#define MSN_MAX_SSP 32
#define MSN_MAX_ERRORS 32
#define MSN_MAX_AREA_M2 1.0e9 /* 1000 km² per area */
#define MSN_MAX_BYTES (4u << 20)
#define MSN_MAX_RANGE_M 200e3 /* 200 km from the origin */
#define MSN_NAME 64

/** Water at one place: depth, current (uniform or layered), sound speed (or profile),
 *  sea state, bottom type. */
typedef struct msn_hydrology {
    double depth_m;          /* water depth; > 0 */
    int n_layers;            /* current: 1 from "current", more from "current_profile" */
    env_layer current[ENV_MAX_LAYERS];
    double sound_speed_mps;  /* 1500 when not given */
    int n_ssp;               /* optional "sound_speed_profile" */
    double ssp_depth_m[MSN_MAX_SSP], ssp_speed_mps[MSN_MAX_SSP];
    int sea_state;           /* Douglas 0..9 */
    char bottom[24];         /* "mud", "sand", "gravel", "rock", "mixed", … */
    /* for the sonar's absorption (sonar.h); NAN when not given */
    double temperature_c, salinity_psu;
} msn_hydrology;

typedef struct msn_area {
    char name[MSN_NAME];
    int priority;            /* 1 = highest */
    msn_hydrology hydrology;
    ply_polygon poly;        /* NED metres, normalised */
    double area_m2;
} msn_area;

typedef struct msn_object {
    char cls[32];
    double size_m[3];        /* length, width, height */
    int expected_count;
    int n_areas;             /* 0 = every area */
    int area[MSN_MAX_AREAS]; /* indices into msn_mission.areas */
    double detectability;    /* multiplies the sensor's sweep width; 1 when not given */
    /* ground truth for simulation (hidden from the planner): where the objects really
     * are; when given, a run places exactly these instead of expected_count at random */
    int n_truth;
    double truth_x[MSN_MAX_TRUTH], truth_y[MSN_MAX_TRUTH]; /* NED m */
} msn_object;

typedef enum msn_sensor { MSN_SIDESCAN = 0, MSN_CAMERA, MSN_MAGNETOMETER } msn_sensor;
typedef enum msn_pod_law { MSN_LAW_EXPONENTIAL = 0, MSN_LAW_INVERSE_CUBE, MSN_LAW_DEFINITE } msn_pod_law;

typedef struct msn_requirements {
    msn_sensor sensor;
    double range_m;          /* sonar range per side, camera or magnetometer detection range */
    double altitude_m;       /* survey altitude above the bottom */
    double pod;              /* required probability of detection per object, (0, 1) */
    double overlap;          /* fraction of the swath adjacent lanes share, [0, 1) */
    int document_contacts;   /* re-visit each contact with a camera */
    double max_duration_h;   /* 0 = no limit */
    double energy_reserve;   /* fraction of the battery kept in reserve, [0, 1) */
    msn_pod_law law;         /* "pod_law", default exponential (conservative) */
    double nadir_gap_m;      /* side-scan; default 2 × altitude */
    double margin_m;         /* cross-track navigation margin e; default 0 */
    double camera_fov_deg[2]; /* across, along; default 60 × 45 */
    /* keep-outs (area holes, exclusions) are inflated by this much for every leg; NAN
     * when not given: the planner derives it from the vehicle (plan.h) */
    double clearance_m;
    /* side-scan: plan each area's spacing and pod from the range the water allows there
     * (sonar.h) when below range_m; 0: report that range only (the default for now) */
    int range_from_water;
    /* the navigation error (2σ) the plan keeps each vehicle's estimate within (navplan.h);
     * NAN when not given: where neighbouring swaths stop overlapping (navplan.h) */
    double max_position_error_m;
    /* whether the vehicles may surface mid-mission for a GNSS fix (navplan.h); false under
     * ice, in a shipping lane or for a covert survey: then where the buoy's fixes are
     * scarce the lanes' overlap widens by the predicted error instead (plan.h). Default
     * true */
    int surfacing;
} msn_requirements;

/* An exclusion zone's properties: a wreck, a cable, a no-go box — or land (reason
 * "land"): every one is a keep-out no leg may enter. */
typedef struct msn_exclusion {
    char name[MSN_NAME];     /* "" when not given */
    char reason[256];
    double clearance_m;      /* NAN: the requirements' clearance */
} msn_exclusion;

typedef enum msn_formation {
    MSN_LINE_ABREAST = 0, MSN_ECHELON, MSN_COLUMN, MSN_PARTITION
} msn_formation;

typedef struct msn_fleet {
    char vehicle[64];        /* a vehicle file name */
    int count;               /* 1..16 */
    msn_formation formation;
    double cruise_speed_mps;
    double endurance_wh;     /* battery energy per vehicle */
    double hotel_w;          /* hotel load, default 15 W */
    double payload_w;        /* sensor load, default 20 W */
    /* the RHAB relay buoy over the leader (default true); without it there are no USBL
     * fixes and the leader reaches the post only at the surface, by radio: it surfaces
     * every report_interval_s within the radio's range of the post to report the group
     * and take the post's commands (navplan.h, commsplan.h) */
    int buoy;
    double report_interval_s; /* default 1800 s, 120..86400 */
} msn_fleet;

typedef struct msn_mission {
    char name[96];
    double origin_lat_deg, origin_lon_deg;
    double launch_lat_deg, launch_lon_deg;
    geo_frame frame;         /* NED at the origin */
    double launch_x, launch_y;
    int n_areas;
    msn_area areas[MSN_MAX_AREAS];
    int n_exclusions;
    ply_polygon exclusions[MSN_MAX_EXCLUSIONS];
    msn_exclusion exclusion_info[MSN_MAX_EXCLUSIONS]; /* their properties */
    msn_hydrology transit;
    int n_objects;
    msn_object objects[MSN_MAX_OBJECTS];
    msn_requirements req;
    msn_fleet fleet;
} msn_mission;

/** All the problems found in a document, each naming its field. */
typedef struct msn_errors {
    int n;
    shl_err err[MSN_MAX_ERRORS];
    int truncated; /* how many more problems did not fit (0: the list is complete) */
} msn_errors;

/** Parses and validates a mission document of len bytes into *m (caller-allocated).
 *  Returns SHL_OK, or SHL_EINVAL with every problem in errs (at least one); on failure
 *  *m is zeroed. errs may be NULL when only the verdict matters. */
shl_code msn_parse(const char *text, size_t len, msn_mission *m, msn_errors *errs);

/** Index of the area named `name`, or −1. */
int msn_find_area(const msn_mission *m, const char *name);

#endif
