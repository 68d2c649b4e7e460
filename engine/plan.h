/* SPDX-License-Identifier: MIT
 * plan.h — the global planner (level G, seed 000 MM-4-5) and the group's share of the
 * local planner (level L, MM-4-6): from a validated mission set to per-vehicle legs.
 *
 *  1. Lane spacing from the requirement: the sweep width W of the hardest object
 *     (det_sweep_width × detectability) and the coverage factor the POD law needs
 *     for the required pod (det_spacing); the expected pod per area follows from the
 *     spacing actually flown.
 *  2. The vehicle's turning radius at cruise from the engine (a steady turn at 70 % of
 *     full rudder, sim.h), so turns are feasible for it.
 *  3. Area order minimising transit: exact over all orders up to PLN_EXACT_AREAS areas,
 *     nearest-neighbour plus 2-opt beyond; transits routed around exclusion zones by the
 *     shortest path on the visibility graph of their (slightly inflated) vertices.
 *  4. Each area's coverage (coverage.h), shared among the vehicles as a formation sweep
 *     (line abreast / echelon: sweep j of the group flies lanes jn … jn + n − 1, the
 *     slots mirrored on every other sweep and each outer turn run out PLN_TURN_NEST_M
 *     farther, so that the group's turns nest) or a partition into contiguous lane
 *     groups of the least makespan; the cost of both is reported. A fleet larger than
 *     PLN_FORMATION_MAX flies as sub-groups, each sweeping its own block of lanes. A
 *     column flies every lane with every vehicle, in line astern: n independent looks,
 *     so the spacing is set for the per-look pod 1 − (1 − pod)^(1/n). Echelon is swept
 *     as line abreast; its along-track stagger is the formation keeper's business.
 *     A partition whose members get beyond the modem's range of the leader and of
 *     their relay (commsplan.h) is re-formed: planned again in tiles (bands across
 *     the lanes and windows along them, the group working one tile at a time, the
 *     leader's run in the middle), the largest tile that brings everyone within reach
 *     taken if its energy and time stay within the limits or within what the first
 *     plan needed; otherwise the first plan stands, warned, with the tiled one's
 *     figures in comms.offer_*.
 *  5. Time from lengths and the speed over ground (crabbing into the area's current),
 *     energy from the vehicle model: propulsion power T·U/η at the cruise speed through
 *     the water (T the drag there, η = PLN_PROP_EFFICIENCY) plus hotel and payload.
 *  6. When contacts are to be documented, a budget for it: per expected contact the
 *     camera pattern of pln_insert_document, plus the tour between the contacts of an
 *     area, taken as 0.7124 √(n A) (Beardwood–Halton–Hammersley for n random points in
 *     an area A), shared evenly among the vehicles.
 *  7. Feasibility against endurance less the reserve and against the maximum duration;
 *     when infeasible, by how much, and the nearest feasible changes (drop areas by
 *     priority, lower pod, more vehicles).
 *  8. Keep-outs (keepout.h) are hard constraints: lanes end short of every hole and
 *     exclusion by its clearance (and by the turn's reach beyond a lane's end), a turn
 *     that would swing into one becomes a routed connection, transits go round them
 *     all, and a self-check measures every leg of every vehicle against every zone:
 *     anything left within a clearance makes the plan infeasible, with a warning
 *     naming vehicle, leg, zone and metres. The same check follows every replan.
 *  9. The navigation budget (navplan.h) along the legs as timed. Where no surfacing is
 *     allowed (requirements.surfacing false) and the buoy's fixes are too few to keep
 *     an area's predicted error within its overlap, the lanes are laid closer by the
 *     excess on each side and planned again (areas[].nav_margin_m, warned).
 *
 * Ownership: pln_plan is large; the caller allocates it (heap) and it points nowhere.
 * pln_plan_mission allocates one coverage work buffer for the length of the call (and
 * a second plan while it re-forms or widens). */
#ifndef SHOAL_ENGINE_PLAN_H
#define SHOAL_ENGINE_PLAN_H

#include <stdint.h>

#include "coverage.h"
#include "keepout.h"
#include "mission.h"
#include "vehicle.h"

#define PLN_MAX_VEHICLES 16
#define PLN_MAX_LEGS 8192
#define PLN_MAX_POINTS 131072 /* path points of all legs */
#define PLN_TURN_POINTS 48     /* samples of one turn (15° of arc apart) */
#define PLN_EXACT_AREAS 8
#define PLN_FORMATION_MAX 4 /* vehicles in one formation: within acoustic-modem range of its leader */
#define PLN_PROP_EFFICIENCY 0.5
#define PLN_MAX_WARNINGS 16
#define PLN_POD_SAMPLES 4096 /* points per area for the pod as laid */
#define PLN_TURN_NEST_M 12    /* a formation's turns: each outer turn runs out this much farther */
#define PLN_WIDEN_ROUNDS 4     /* plans laid again widening the overlap for the navigation error */
#define PLN_WIDEN_TOL_M 0.25    /* an error within this of the overlap counts as absorbed */
#define PLN_WIDEN_MIN_SHARE 0.5 /* lanes no closer than this share of the spacing first laid */
#define PLN_UNREACHED_MAX 0.001 /* of an area outside its keep-outs, what no lane may leave unreached */

typedef enum pln_leg_kind { PLN_TRANSIT = 0, PLN_LANE, PLN_TURN, PLN_DOCUMENT } pln_leg_kind;

typedef struct pln_leg {
    pln_leg_kind kind;
    int vehicle;
    int area;            /* −1 for transits */
    int first, n;        /* path points in pln_plan.px/py/pz */
    double length_m;
    double t_start_s, t_end_s;
} pln_leg;

typedef struct pln_vehicle {
    int id;
    int leader;          /* 1 for the leader */
    int first_leg, n_legs; /* into pln_plan.legs */
    double coverage_m, transit_m, turn_m, document_m;
    int turns;
    double duration_s, energy_wh;
} pln_vehicle;

/* Side-scan false alarms expected per km² of swath swept (what grp_def_default draws):
 * each one is a contact to document, as a real object is. */
#define PLN_FALSE_ALARMS_PER_KM2 0.5

typedef struct pln_area_summary {
    int area;            /* mission index, in the order flown */
    double sweep_angle_rad, line_spacing_m, coverage_factor;
    /* pod_expected is the lanes as laid: the lateral-range curve summed over every lane
     * near each point of the area, averaged over the area (pln_laid_pod), so the edge
     * strips, which fewer swaths reach, count; pod_interior is the figure between
     * parallel lanes far from the edges, which the spacing was chosen by */
    double pod_expected, pod_interior;
    int lanes, cells;
    double coverage_m;       /* Σ lane lengths */
    double path_m;           /* one vehicle flying it all: lanes, turns, links between cells */
    double lower_bound_m;    /* A/d + the turns the lane count forces */
    double formation_makespan_m, partition_makespan_m; /* the two ways of sharing it */
    double keepout_m2;       /* of the area, within a keep-out's clearance: not to be flown */
    double unreached_m2;     /* of the rest, outside every lane's strip (half a spacing each side) */
    int unreached_short;     /* unreached_m2 over PLN_UNREACHED_MAX of the rest: requirements not met */
    double pod_shortfall;    /* required pod − pod as laid, when positive (0: met) */
    int n_objects;           /* object classes expected here */
    int object[MSN_MAX_OBJECTS];        /* their indices in the mission */
    double object_pod[MSN_MAX_OBJECTS]; /* pod of each, as laid */
    double object_pod_interior[MSN_MAX_OBJECTS];
    /* side-scan: what the water allows here (sonar.h) — the effective range per side and
     * what limits it; planned with when requirements.range_from_water, else reported */
    double sonar_range_m, sonar_acoustic_m, sonar_geometric_m, sonar_absorption_db_km;
    int sonar_limit;         /* son_limit; −1 for other sensors */
    double range_planned_m;  /* the range the spacing and pod were planned with */
    /* where no surfacing is allowed and the buoy's fixes are scarce: the overlap widened
     * by this on each side for the predicted navigation error (lanes 2× this closer;
     * pln_plan_mission); 0 when not */
    double nav_margin_m;
} pln_area_summary;

#define PLN_MAX_SURFACINGS 256 /* holes-20km2 needs 89; beyond, counted but not listed or flown */

/* A GNSS surfacing the navigation budget needs (navplan.h): where and when, and what
 * it costs in time and energy. */
typedef enum pln_surface_reason { PLN_SURFACE_FIX = 0, PLN_SURFACE_RADIO } pln_surface_reason;

typedef struct pln_surfacing {
    int vehicle;
    double t_s, x, y, depth_m;
    double cost_s, cost_wh;
    int reason; /* pln_surface_reason: the budget's GNSS fix, or (no buoy) the leader's report by radio */
} pln_surfacing;

/* The plan's navigation-error budget and its prediction (navplan.h); errors at 2σ. */
typedef struct pln_nav {
    double budget_m;            /* requirements.max_position_error_m, or the default share of the spacing */
    double predicted_rms_m;     /* rms of the horizontal error, time-averaged over every vehicle (√2 × the per-axis σ) */
    double predicted_max_m;     /* 2σ of one axis (the cross-track error the budget bounds): the largest along any vehicle's legs */
    double vehicle_max_m[PLN_MAX_VEHICLES];
    double area_max_m[MSN_MAX_AREAS]; /* the same over the legs in each area (0: none flown) */
    double usbl_share;          /* of vehicle-time within the buoy's modem range */
    int within_budget;
    int n_surfacings;
    pln_surfacing surfacing[PLN_MAX_SURFACINGS];
    double surfacing_s, surfacing_wh; /* their cost, all vehicles (not in duration_s) */
} pln_nav;

#define PLN_MAX_WINDOWS 32
#define PLN_RELAY_BINS 2048     /* 60 s stretches: 34 h of relays by the stretch (commsplan.h) */
#define PLN_MAX_PHASES (MSN_MAX_AREAS + 2)

/* The comms-aware group plan (commsplan.h): the acoustic TDMA schedule, the modem's
 * reach against the group's spread, the leader's windows to the post, the operator's
 * picture age by phase, and the message loss expected. */
typedef struct pln_phase {
    int area;                   /* −1: transit out (first) or return (last) */
    int is_return;
    double vehicle_s;           /* vehicle-seconds in it */
    double picture_age_s;       /* expected age of the post's picture of a vehicle, mean */
} pln_phase;

typedef struct pln_comms {
    double bitrate_bps, sound_speed_mps, processing_s;
    double modem_range_m;       /* the modem's setting (com_def_acoustic) */
    double water_range_m;       /* what the water allows: sonar equation, worst area */
    int water_limits;           /* water_range_m < modem_range_m */
    double range_m;             /* the smaller: what the plan counts on */
    int max_bytes;              /* the largest message one slot carries */
    double slot_min_s;          /* 8·bytes/bitrate + range/c + processing + guard (eq. 2.37's I and ΔT) */
    double slot_s, cycle_s;     /* as flown: COM_SLOT_S unless the minimum is longer; × (vehicles + buoy) */
    int n_slots;
    double worst_range_m, worst_t_s; /* the widest any member gets from another, and when */
    int worst_pair[2];
    int beyond_range;           /* some member beyond the range of the leader and of its relay */
    /* the leader's reach: the widest any member gets from the leader (that is what the
     * leader's picture, its plan changes and the buoy over it need), and for a member
     * beyond it at times the one member that relays for it (a sub-group of two hops) */
    double lead_spread_m, lead_spread_t_s;
    int lead_spread_vehicle;
    int relay[PLN_MAX_VEHICLES];           /* the main relay; −1: none needed, or none that helps */
    /* the relay of each CPL_RELAY_BIN_S stretch of the plan while the member is beyond
     * the leader (−1: the main one; cpl_relay_at) */
    int8_t relay_at[PLN_MAX_VEHICLES][PLN_RELAY_BINS];
    double beyond_s[PLN_MAX_VEHICLES];     /* its time beyond the leader's range */
    double unreached_s[PLN_MAX_VEHICLES];  /* of that, beyond its relay's too, or the relay beyond the leader's */
    double relay_spread_m[PLN_MAX_VEHICLES]; /* the widest it gets from its relay while beyond the leader */
    int n_relayed;                         /* members with a relay */
    double unreached_total_s;              /* Σ unreached_s: 0 when everything fits */
    /* re-forming (plan.c, a partition spread beyond the range): the tile size tried
     * (0: none), whether it was taken (only within the limits, or within what the plan
     * as first laid needed), the figures of the plan as first laid and of the tiled one */
    int reformed;
    double reform_tile_m, before_spread_m, before_unreached_s, before_duration_s;
    double offer_spread_m, offer_unreached_s, offer_duration_s, offer_energy_wh;
    int n_windows;              /* the leader's buoy within radio range of the post */
    double window[PLN_MAX_WINDOWS][2];
    double window_share;        /* of the leader's time */
    int n_phases;
    pln_phase phase[PLN_MAX_PHASES];
    double picture_age_s;       /* mean over all vehicles and the whole plan */
    double loss_expected;       /* of messages per addressed receiver, both links */
} pln_comms;

typedef struct pln_plan {
    int n_vehicles;
    pln_vehicle vehicles[PLN_MAX_VEHICLES];
    int n_legs;
    int n_areas;
    pln_area_summary areas[MSN_MAX_AREAS];
    /* feasible: the plan can be flown as laid — within energy, duration and currents,
     * and with no leg inside a keep-out. meets_requirements: besides, every area's pod
     * as laid reaches the required pod (areas[].pod_shortfall says by how much not)
     * and the lanes' strips leave at most PLN_UNREACHED_MAX of what the keep-outs allow
     * unreached (areas[].unreached_m2).
     * The two are separate because a plan that falls short of the pod may still be the
     * best that can be flown; the summary, the API and the post show both. */
    int feasible;
    int meets_requirements;
    /* keep-outs (keepout.h): the clearance planned with, and the self-check of every
     * leg against every zone: metres within a clearance less KO_TOLERANCE_M, of those
     * metres inside a zone itself, and the legs concerned (any makes it infeasible) */
    double clearance_m;
    double keepout_m, keepout_inside_m;
    int keepout_legs;
    int unsearchable;    /* areas the keep-outs leave nothing of (infeasible: said by name) */
    int n_warnings;
    char warnings[PLN_MAX_WARNINGS][160];
    double duration_s;   /* makespan */
    double coverage_length_m, transit_length_m;
    int turns;
    double energy_wh_max, energy_budget_wh;
    double sweep_width_m, turn_radius_m, cruise_power_w;
    double p_all_found;          /* Π pod^count over every expected object, all areas */
    double expected_detections;  /* Σ pod · count */
    /* documentation budget (requirements.document_contacts), added to each vehicle's
     * time and energy (the unluckiest vehicle's share: see retime) until
     * pln_insert_document puts real legs in. The budget (issue 23, measured against the rehearsals): every
     * contact the leader is told of gets a pattern — the objects expected to be found
     * and the side-scan's false alarms at PLN_FALSE_ALARMS_PER_KM2 of the swath swept —
     * and each takes its pattern plus the way back along the lane to the contact and on
     * to where the vehicle left off (about one mean lane length of its area) */
    double documentation_m, documentation_s;
    double documentation_n;      /* contacts expected to be documented */
    double doc_pattern_m;        /* length of one contact's pattern */
    /* when infeasible: by how much, and the nearest feasible changes */
    double shortfall_wh, shortfall_s;
    int fix_drop_areas;  /* lowest-priority areas to drop (0: dropping does not help) */
    double fix_pod;      /* a pod that fits (0: none in (0, pod)) */
    int fix_vehicles;    /* vehicles that would do (0: none up to PLN_MAX_VEHICLES) */
    int cross_infeasible; /* some leg's cross-current reaches the cruise speed */
    double spacing_m;
    pln_nav nav;
    pln_comms comms;
    int lost[PLN_MAX_VEHICLES]; /* vehicles taken out by pln_replan_lost */
    int n_points;
    pln_leg legs[PLN_MAX_LEGS];
    double px[PLN_MAX_POINTS], py[PLN_MAX_POINTS], pz[PLN_MAX_POINTS]; /* NED, z = depth */
} pln_plan;

/** Plans mission m for vehicle model vm. SHL_EINVAL / SHL_ERANGE name the cause (e.g. a
 *  spacing that needs too many lanes). */
shl_code pln_plan_mission(const msn_mission *m, const veh_model *vm, pln_plan *out, shl_err *e);

/** The swath width W of plan p's area summary i, m: a side-scan's 2R − nadir gap at the
 *  range it was planned with, else the sensor's sweep width. */
double pln_area_swath_m(const msn_mission *m, const pln_plan *p, int i);

/** Power at cruise through the water for the vehicle model, W (propulsion at
 *  PLN_PROP_EFFICIENCY plus hotel and payload). */
double pln_cruise_power(const veh_model *vm, double speed_mps, double hotel_w, double payload_w);

/** Steady turning radius at cruise at 70 % of full rudder, from a simulated turn. */
double pln_turn_radius(const veh_model *vm, double speed_mps);

const char *pln_leg_kind_name(pln_leg_kind k);

/** The pod of an object of the given detectability over area a (a mission index) for
 *  the lanes of plan p as laid: at PLN_POD_SAMPLES quasi-random points of the area
 *  (a Halton sequence: deterministic, no aliasing with the lanes), 1 − Π over the lane
 *  legs of that area abeam of the point of (1 − p(x)), p the lateral-range curve of
 *  the requirements at the object's range (detect.h), averaged. NAN when the area has
 *  no lanes. */
double pln_laid_pod(const msn_mission *m, const pln_plan *p, int a, double detectability);

/** Replans after vehicle `lost` stops at t_now (s from the start): its lanes not yet
 *  finished go, in its order, to whichever remaining vehicle reaches each soonest,
 *  before that vehicle's return; times, energy and feasibility are recomputed and a
 *  warning records the change. The group simulation calls this. On error the plan is
 *  unchanged. */
shl_code pln_replan_lost(const msn_mission *m, pln_plan *plan, int lost, double t_now, shl_err *e);

/** Inserts a camera documentation of a contact at (x, y) into `vehicle`'s plan after the
 *  leg it is flying at t_now: out to the contact, a lawnmower over its ±10 m position
 *  box at 3 m altitude with lanes one camera footprint less 20 % apart, and back to
 *  where it left off (legs of kind PLN_DOCUMENT). On error the plan is unchanged. */
shl_code pln_insert_document(const msn_mission *m, pln_plan *plan, int vehicle, double x, double y,
                             double t_now, shl_err *e);

/** The water's depth under (x, y) as the plan knows it, m: the first area of m it lies
 *  in, else the transit water's. */
double pln_water_at(const msn_mission *m, double x, double y);

/** The shortest way from a to b clear of keep-outs ko (built as for plan p: ko_build with
 *  p->clearance_m), as the planner routes its transits: round the zones' vertices
 *  pushed out by their clearance, p's turning radius and a margin. Writes up to max
 *  points (a … b; max ≥ 2) into the caller's pts, the length into *len, and returns the
 *  count; −2 when there is no way round (pts then holds a and b). */
int pln_route(const pln_plan *p, const ko_set *ko, ply_pt a, ply_pt b, ply_pt *pts, int max, double *len);

#endif
