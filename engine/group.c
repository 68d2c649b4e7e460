/* SPDX-License-Identifier: MIT
 * group.c — group execution (see group.h): per vehicle the 6-DOF model, autopilot,
 * guidance over a sliding window of its route, navigation estimate, side-scan and
 * camera; the acoustic net with the RHAB buoy and the radio to the operator post; the
 * leader's plan changes (documentation, lost vehicles, operator commands); faults,
 * events, telemetry frames and the run's figures. */
#include "group.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "guidance.h"
#include "rng.h"

#define MAX_MAP_BYTES (512L << 20) /* all coverage maps together */
#define SLIDE_AT (GDN_MAX_WP - 64)   /* window index at which the window moves on */
#define RECOVERY_SPACING_M 25        /* recovery stations this far apart */
#define NB_MAX_AGE_S 60              /* older news of a neighbour is not extrapolated */
#define RUN_IN_PER_M 8               /* run-in before a lane: 8 m along per m of descent (7°) */
#define RUN_IN_MIN_M 30
#define RUN_IN_MAX_M 300
#define RUN_IN_CLEARANCE_M 6         /* above the transit's sea floor while descending to a lane */
#define SHELF_M 150                  /* an area's edge slopes to the transit depth over this */
#define MAX_CONTACTS 1024            /* distinct contacts the leader keeps */
#define SAME_CONTACT_M 25            /* reports closer than this are one contact */
#define CAMERA_MAX_ALT_M 6           /* the camera sees the floor from below this */
#define THREAT_PERIOD_S 1.0
#define PLAN_REPEATS_CMD 3           /* a relayed group command goes out this many cycles */
#define RELAY_ROUNDS 2               /* the post and the buoy send each command twice */
#define CMD_BOX 8                    /* commands an outbox holds */
#define CMD_QUEUE_SPARE 4            /* transmit-queue places commands leave to the rest */
#define WP_MAX_RANGE_M 1e5           /* a waypoint within this of the mission origin (beyond a
                                      * vehicle's endurance) */
#define WP_MAX_DEPTH_M 1000

enum { MSG_STATUS = 1, MSG_PLAN, MSG_CONTACT, MSG_CMD, MSG_FIX, MSG_RELAY };

/* Wire formats: floats, because a 1 kbit/s modem is the bottleneck (seed 000 eq. 2.38
 * charges every byte). */
typedef struct st_msg {
    float x, y, z, vn, ve, tau;
    int16_t rev, cmd_seq;
    uint8_t fault, mode;
} st_msg;
typedef struct plan_msg {
    int16_t rev;
} plan_msg;
typedef struct contact_msg {
    float x, y, tau;
} contact_msg;
/* An operator command in fragments of one modem packet each: a header, then the
 * payload — gains as 11 floats (NAN: unchanged), teleop as 3, waypoints as
 * WP_PER_PART points of float north, float east and uint16 depth in decimetres. */
#define CMD_HEAD 6
#define CMD_BODY (COM_MAX_PAYLOAD - CMD_HEAD)
#define WP_BYTES 10
#define WP_PER_PART (CMD_BODY / WP_BYTES)
#define CMD_MAX_PARTS ((GRP_CMD_MAX_WAYPOINTS + WP_PER_PART - 1) / WP_PER_PART)
typedef struct cmd_msg {
    int16_t seq;
    uint8_t kind;
    int8_t vehicle; /* −1: the group */
    uint8_t part, parts;
    uint8_t body[CMD_BODY];
} cmd_msg;
_Static_assert(sizeof(cmd_msg) <= COM_MAX_PAYLOAD, "a command fragment is one modem packet");

/* A whole command, as a node assembles it from fragments or sends it on. */
typedef struct cmd_entry {
    int seq, parts;
    uint32_t got; /* fragments in hand */
    uint8_t bytes[CMD_MAX_PARTS];
    cmd_msg frag[CMD_MAX_PARTS];
    int dst, next_part, rounds; /* outgoing: to whom, the fragment to queue next, rounds left */
    double not_before;          /* the next round's earliest start */
} cmd_entry;

/* Commands waiting to go out from one node, oldest first: the order they were sent in
 * is the order they act in. */
typedef struct cmd_box {
    int n;
    cmd_entry c[CMD_BOX];
} cmd_box;
typedef struct fix_msg {
    float sigma;
} fix_msg;
typedef struct relay_msg { /* a status as the buoy forwards it to the post */
    st_msg st;
    float t_tx;
    int8_t vehicle;
} relay_msg;

enum { FAULT_THRUSTER = 1, FAULT_BATTERY = 2, FAULT_NAV = 4, FAULT_COMMS = 8 };

/* A route waypoint: where, at what plan time, on which of the vehicle's legs. */
typedef struct rwp {
    double x, y, z, t;
    int lg;       /* index into the vehicle's leg table */
    int lane_end; /* reaching it completes a lane */
} rwp;

/* The vehicle's legs, kept to align a changed plan with the one being flown. */
typedef struct rleg {
    double x0, y0, x1, y1;
    pln_leg_kind kind;
    int area;
    int first_wp, n_wp; /* its waypoints in the route */
    int orphan;         /* handed over from a lost vehicle */
    int done;
} rleg;

typedef struct gveh {
    veh_state s;
    ctl_autopilot a;
    gdn_state gs;
    gdn_def gd;
    env en;
    nav_state ns;
    thr_state ts;
    veh_cmd cmd;
    rwp *wp;
    int n_wp, cap_wp, base; /* base: route index of gd.wp[0] */
    rleg *lg;
    int n_lg, cap_lg;
    const msn_hydrology *water;
    double end_dx, end_dy;  /* recovery station offset */
    grp_mode mode, mode_before_hold, mode_before_avoid, mode_before_teleop;
    ctl_autopilot_def ap;   /* its own gains: the operator may change them */
    double tele_rudder, tele_stern, tele_rpm;
    double sp_heading, sp_depth, sp_speed; /* the autopilot's set points, NAN when it is off */
    double swath_m;
    int own_route;          /* flying the operator's waypoints: off the plan for good */
    int own_seq;            /* the latest command to this vehicle alone it acted on */
    cmd_entry rx;           /* a command arriving in fragments */
    int faults;             /* FAULT_* */
    double comms_until;
    double energy_wh, battery_wh;
    double tau;
    double lead_tau, lead_t, lead_heard;
    int lead_fault;
    int comm_ok;
    int plan_rev, cmd_seq;
    double nb_t[PLN_MAX_VEHICLES], nb_pos[PLN_MAX_VEHICLES][3], nb_vel[PLN_MAX_VEHICLES][3];
    double next_status, next_threat;
    double launch_t;
    int surfaced, on_floor;
    int hold_idx;
    double speed_cmd;
} gveh;

struct grp_sim {
    const msn_mission *m;
    const veh_model *vm;
    const ctl_autopilot_def *ap;
    grp_def d;
    pln_plan *plan;
    int plan_rev, rev_for[PLN_MAX_VEHICLES];
    int formation;
    int nv;
    gveh v[PLN_MAX_VEHICLES];
    rwp *wp_pool, *tmp_wp;
    rleg *lg_pool, *tmp_lg;
    int cap_wp, cap_lg;
    int sidescan;
    sns_sonar sonar;
    sns_map map[MSN_MAX_AREAS];
    uint8_t *map_buf;
    char found[SNS_MAX_OBJECTS], documented[SNS_MAX_OBJECTS];
    com_net ac, ra;
    double rhab_x, rhab_y, fix_sent[PLN_MAX_VEHICLES];
    /* the leader's picture */
    int rep_rev[PLN_MAX_VEHICLES], rep_cmd[PLN_MAX_VEHICLES];
    double rep_tau[PLN_MAX_VEHICLES], rep_t[PLN_MAX_VEHICLES], heard_any;
    int handled[PLN_MAX_VEHICLES];
    int n_contacts;
    double cx[MAX_CONTACTS], cy[MAX_CONTACTS];
    int lead_seq[PLN_MAX_VEHICLES + 1]; /* the latest command to each vehicle, and to the group */
    cmd_box lead_box;
    /* the buoy's relay */
    cmd_entry buoy_rx;
    int buoy_seq[PLN_MAX_VEHICLES + 1]; /* the latest command relayed to each addressee */
    cmd_box buoy_box;
    /* the post's picture */
    double post_pos[PLN_MAX_VEHICLES][3], post_t[PLN_MAX_VEHICLES];
    int post_cmd_seq;
    cmd_box post_box;
    /* clock and figures */
    double t, t_max, next_frame;
    int next_fault;
    int ended;
    char close[PLN_MAX_VEHICLES][PLN_MAX_VEHICLES];
    double xte_sq, nav_sq, contact_sq;
    long xte_n, nav_n, contact_n;
    int area_lanes[MSN_MAX_AREAS], area_done[MSN_MAX_AREAS];
    grp_summary sum;
    grp_frame frame;
    int event_class; /* for the next event emitted: see grp_event.object_class */
};

static const char *const EVENT_NAMES[GRP_EV_COUNT] = {
    "detection", "documented", "comm_loss", "comm_restore", "threat", "surface", "dive", "lane_done",
    "area_done", "fault", "replan", "collision", "floor_contact", "command", "recovered", "finished"};
static const char *const MODE_NAMES[] = {"survey", "hold", "return", "adrift", "avoid", "done", "deck", "teleop"};
static const char *const FAULT_NAMES[] = {"thruster", "comms", "nav", "battery"};
static const char *const CMD_NAMES[] = {"abort", "hold", "resume", "return", "gains", "teleop", "auto", "waypoints"};

const char *grp_event_name(grp_event_kind k) { return k >= 0 && k < GRP_EV_COUNT ? EVENT_NAMES[k] : "?"; }
const char *grp_mode_name(grp_mode m) { return m >= 0 && m <= GRP_MODE_TELEOP ? MODE_NAMES[m] : "?"; }

/* Under tele-operation, or in an emergency that interrupted it. */
static int manual(const gveh *v)
{
    return v->mode == GRP_MODE_TELEOP || (v->mode == GRP_MODE_AVOID && v->mode_before_avoid == GRP_MODE_TELEOP);
}

/* In the water: launched and not yet recovered. */
static int in_water(grp_mode m) { return m != GRP_MODE_DONE && m != GRP_MODE_DECK; }
const char *grp_fault_name(grp_fault_kind k) { return k >= 0 && k <= GRP_FAULT_BATTERY ? FAULT_NAMES[k] : "?"; }

const char *grp_command_name(grp_command_kind k) { return k >= 0 && k <= GRP_CMD_WAYPOINTS ? CMD_NAMES[k] : "?"; }

int grp_command_from_name(const char *name)
{
    for (int i = 0; i <= GRP_CMD_WAYPOINTS; i++)
        if (!strcmp(name, CMD_NAMES[i]))
            return i;
    return -1;
}

int grp_fault_from_name(const char *name)
{
    for (int i = 0; i <= GRP_FAULT_BATTERY; i++)
        if (!strcmp(name, FAULT_NAMES[i]))
            return i;
    return -1;
}

grp_def grp_def_default(uint64_t seed)
{
    grp_def d;
    memset(&d, 0, sizeof d);
    d.seed = seed;
    d.dt_s = 0.02;
    d.max_time_factor = 1.5;
    d.false_per_km2 = 0.5;
    d.nav = nav_def_default();
    d.nav.seed = seed;
    d.acoustic_fix_s = 120;
    d.acoustic = com_def_acoustic();
    d.acoustic.slot_s = 4;
    d.radio = com_def_radio();
    d.comm_timeout_s = 120;
    d.threat = thr_def_default();
    /* below the camera's 3 m documentation altitude, which is flown on purpose */
    d.threat.floor_clearance_m = 1.0;
    d.comms_fault_s = 900;
    d.launch_interval_s = 60;
    return d;
}

static void emit(grp_sim *g, grp_event_kind kind, int k, int other, double value, const char *fmt, ...)
    __attribute__((format(printf, 6, 7)));

static void emit(grp_sim *g, grp_event_kind kind, int k, int other, double value, const char *fmt, ...)
{
    if (!g->d.on_event)
        return;
    grp_event ev;
    memset(&ev, 0, sizeof ev);
    ev.t_s = g->t;
    ev.kind = kind;
    ev.vehicle = k;
    ev.other = other;
    ev.value = value;
    ev.object_class = g->event_class;
    g->event_class = -1;
    if (k >= 0) {
        ev.x_m = g->v[k].ns.x;
        ev.y_m = g->v[k].ns.y;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(ev.text, sizeof ev.text, fmt, ap);
    va_end(ap);
    g->d.on_event(g->d.ctx, &ev);
}

/* ---- routes ------------------------------------------------------------------ */

/* Vehicle k's legs of plan p as a route and a leg table, dropping a leg's first point
 * where it repeats the previous leg's last; plan time is spread along each leg by
 * length. SHL_ERANGE when the buffers are too small. */
static shl_code flatten(const pln_plan *p, int k, double transit_floor_m, rwp *wp, int cap_wp, int *n_wp, rleg *lg,
                        int cap_lg, int *n_lg, shl_err *e)
{
    const pln_vehicle *v = &p->vehicles[k];
    int n = 0, nl = 0;
    if (v->n_legs > cap_lg)
        return shl_fail(e, SHL_ERANGE, "plan", "vehicle %d has more than %d legs", k + 1, cap_lg);
    for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++) {
        const pln_leg *l = &p->legs[i];
        rleg *r = &lg[nl];
        memset(r, 0, sizeof *r);
        r->x0 = p->px[l->first];
        r->y0 = p->py[l->first];
        r->x1 = p->px[l->first + l->n - 1];
        r->y1 = p->py[l->first + l->n - 1];
        r->kind = l->kind;
        r->area = l->area;
        r->first_wp = n;
        double len = 0, total = 0;
        for (int j = 1; j < l->n; j++)
            total += hypot(p->px[l->first + j] - p->px[l->first + j - 1], p->py[l->first + j] - p->py[l->first + j - 1]);
        for (int j = 0; j < l->n; j++) {
            int q = l->first + j;
            if (j > 0)
                len += hypot(p->px[q] - p->px[q - 1], p->py[q] - p->py[q - 1]);
            if (n > 0 && hypot(p->px[q] - wp[n - 1].x, p->py[q] - wp[n - 1].y) < 10 * GDN_MIN_LEG_M) {
                /* it ends the leg before, whose properties it keeps — but a vehicle
                 * arriving to survey should be at the survey depth when the lane
                 * starts, not dive along the lane with the sonar out of its altitude
                 * band: a run-in point on the transit, after which it descends (as far
                 * as the transit's water allows) */
                if (l->kind != PLN_TRANSIT && lg[wp[n - 1].lg].kind == PLN_TRANSIT && n >= 2 && n < cap_wp) {
                    rwp *end = &wp[n - 1];
                    const rwp *before = &wp[n - 2];
                    double z = transit_floor_m > 0 ? fmin(p->pz[q], transit_floor_m - RUN_IN_CLEARANCE_M) : p->pz[q];
                    double seg = hypot(end->x - before->x, end->y - before->y);
                    double run = fmin(fmax(RUN_IN_PER_M * fabs(z - end->z), RUN_IN_MIN_M), RUN_IN_MAX_M);
                    if (z > end->z && seg > 2 * run) {
                        rwp at_lane = *end;
                        double f = run / seg;
                        end->x += (before->x - end->x) * f;
                        end->y += (before->y - end->y) * f;
                        end->t += (before->t - end->t) * f;
                        at_lane.z = z;
                        wp[n++] = at_lane;     /* still the transit's: the leg into it descends */
                        lg[at_lane.lg].n_wp++;
                        r->first_wp = n;       /* the lane's own points follow */
                    } else if (z > end->z) {
                        end->z = z; /* a short leg: descend along all of it */
                    }
                }
                continue;
            }
            if (n == cap_wp)
                return shl_fail(e, SHL_ERANGE, "plan", "vehicle %d's route has more than %d points", k + 1, cap_wp);
            /* a leg in the transit water stays clear of its floor, whatever the
             * plan says (its depth is the transit's; a lane's area is deeper) */
            double z = p->pz[q];
            if (l->area < 0 && transit_floor_m > 0)
                z = fmin(z, transit_floor_m - RUN_IN_CLEARANCE_M);
            wp[n] = (rwp){p->px[q], p->py[q], z,
                          l->t_start_s + (total > 0 ? len / total : 1) * (l->t_end_s - l->t_start_s), nl,
                          l->kind == PLN_LANE && j == l->n - 1};
            n++;
        }
        r->n_wp = n - r->first_wp;
        nl++;
    }
    *n_wp = n;
    *n_lg = nl;
    return SHL_OK;
}

/* The sea floor under (x, y): an area's depth inside it; outside, the transit water's,
 * sloping to the nearest area's depth within SHELF_M of its edge, so that the floor
 * has no cliff where the hydrology changes (the missions give one depth per area). */
static double floor_at(const msn_mission *m, double x, double y)
{
    double best_d = SHELF_M, floor = m->transit.depth_m;
    for (int a = 0; a < m->n_areas; a++) {
        const ply_polygon *p = &m->areas[a].poly;
        if (ply_contains(p, x, y))
            return m->areas[a].hydrology.depth_m;
        double d = fabs(ply_boundary_distance(p, x, y));
        if (d < best_d) {
            best_d = d;
            floor = m->transit.depth_m + (1 - d / SHELF_M) * (m->areas[a].hydrology.depth_m - m->transit.depth_m);
        }
    }
    return floor;
}

static void set_water(grp_sim *g, gveh *v, const msn_hydrology *h)
{
    if (v->water == h)
        return;
    v->water = h;
    env_def ed = env_def_default();
    ed.floor_m = h->depth_m;
    ed.n_layers = h->n_layers;
    memcpy(ed.layers, h->current, sizeof ed.layers);
    shl_err e;
    /* the mission's hydrology was validated when parsed */
    (void)env_init(&v->en, &ed, g->d.dt_s, &e);
    v->en.def.floor_m = floor_at(g->m, v->s.eta[0], v->s.eta[1]);
}

static const msn_hydrology *water_of(const grp_sim *g, const gveh *v, int idx)
{
    int a = v->lg[v->wp[idx < v->n_wp ? idx : v->n_wp - 1].lg].area;
    return a >= 0 && a < g->m->n_areas ? &g->m->areas[a].hydrology : &g->m->transit;
}

/* Loads the guidance window at route index b; the leg into wp[b] starts from wp[b − 1]
 * when there is one, so a vehicle put back on a lane rejoins the lane's line. */
static void load_window(grp_sim *g, gveh *v, int b)
{
    if (b < 1)
        b = 1;
    if (b > v->n_wp - 1)
        b = v->n_wp - 1;
    int from = b - 1;
    v->base = from;
    gdn_def *gd = &v->gd;
    gd->n = v->n_wp - from < GDN_MAX_WP ? v->n_wp - from : GDN_MAX_WP;
    for (int i = 0; i < gd->n; i++) {
        gdn_waypoint *w = &gd->wp[i];
        const rwp *r = &v->wp[from + i];
        int last = from + i == v->n_wp - 1;
        memset(w, 0, sizeof *w);
        w->x_m = r->x + (last ? v->end_dx : 0);
        w->y_m = r->y + (last ? v->end_dy : 0);
        w->vert = GDN_DEPTH;
        w->depth_m = r->z;
        w->speed_mps = g->m->fleet.cruise_speed_mps;
        w->action = r->lane_end ? GDN_LANE : GDN_PASS;
    }
    gdn_init(&v->gs);
    v->gs.leg = 1;
    v->gs.started = 1;
    v->gs.origin_x_m = gd->wp[0].x_m;
    v->gs.origin_y_m = gd->wp[0].y_m;
}

/* The route index the vehicle is heading for. */
static int route_at(const gveh *v) { return v->base + v->gs.leg; }

/* Plan progress: plan time at the vehicle's place between the waypoints it flies. */
static double progress(const gveh *v)
{
    int i = route_at(v);
    if (i <= 0 || i >= v->n_wp)
        return v->wp[i <= 0 ? 0 : v->n_wp - 1].t;
    const rwp *a = &v->wp[i - 1], *b = &v->wp[i];
    double len = hypot(b->x - a->x, b->y - a->y);
    double f = len > 0 ? 1 - v->gs.along_remaining_m / len : 1;
    f = f < 0 ? 0 : f > 1 ? 1 : f;
    return a->t + f * (b->t - a->t);
}

static int same_leg(const rleg *a, const rleg *b)
{
    return a->kind == b->kind && hypot(a->x0 - b->x0, a->y0 - b->y0) < 0.5 && hypot(a->x1 - b->x1, a->y1 - b->y1) < 0.5;
}

/* Vehicle k takes its legs from the leader's current plan: the new legs are aligned
 * with the old in order (a plan change inserts legs, or drops the tail), flags carry
 * over, and the vehicle keeps its place on the leg it was flying — or, when that leg
 * is gone, goes on with the first new leg after the last one kept. */
static shl_code adopt(grp_sim *g, int k, int orphan_new_lanes, shl_err *e)
{
    gveh *v = &g->v[k];
    int n_wp, n_lg;
    shl_code rc = flatten(g->plan, k, g->m->transit.depth_m, g->tmp_wp, v->cap_wp, &n_wp, g->tmp_lg, v->cap_lg, &n_lg, e);
    if (rc)
        return rc;
    if (n_wp < 2)
        return shl_fail(e, SHL_EINVAL, "plan", "vehicle %d has fewer than two waypoints after the change", k + 1);
    int at = route_at(v);
    if (at >= v->n_wp)
        at = v->n_wp - 1;
    int cur = v->wp[at].lg, into = at - v->lg[cur].first_wp;
    int new_at = -1, i = 0, last_kept_new = -1;
    for (int j = 0; j < n_lg; j++) {
        rleg *nl = &g->tmp_lg[j];
        int match = -1;
        for (int la = i; la < v->n_lg && la < i + 8 && match < 0; la++)
            if (same_leg(&v->lg[la], nl))
                match = la;
        if (match >= 0) {
            nl->orphan = v->lg[match].orphan;
            nl->done = v->lg[match].done;
            if (match <= cur)
                last_kept_new = j;
            if (match == cur)
                new_at = nl->first_wp + (into < nl->n_wp ? into : nl->n_wp - 1);
            i = match + 1;
        } else {
            nl->orphan = orphan_new_lanes && nl->kind == PLN_LANE;
        }
    }
    if (new_at < 0) {
        int j = last_kept_new + 1 < n_lg ? last_kept_new + 1 : n_lg - 1;
        new_at = g->tmp_lg[j].first_wp;
    }
    memcpy(v->wp, g->tmp_wp, sizeof(rwp) * (size_t)n_wp);
    memcpy(v->lg, g->tmp_lg, sizeof(rleg) * (size_t)n_lg);
    v->n_wp = n_wp;
    v->n_lg = n_lg;
    if (v->mode == GRP_MODE_SURVEY || v->mode == GRP_MODE_AVOID)
        load_window(g, v, new_at);
    else
        v->hold_idx = new_at;
    return SHL_OK;
}

/* A straight route home: from where the vehicle believes it is to its recovery station
 * (exclusion zones are not avoided on this leg). */
static void route_home(grp_sim *g, int k)
{
    gveh *v = &g->v[k];
    const rwp *end = &v->wp[v->n_wp - 1];
    rwp home = *end;
    rleg *l = &v->lg[0];
    memset(l, 0, sizeof *l);
    l->kind = PLN_TRANSIT;
    l->area = -1;
    l->x0 = v->ns.x;
    l->y0 = v->ns.y;
    l->x1 = home.x;
    l->y1 = home.y;
    l->n_wp = 2;
    v->wp[0] = (rwp){v->ns.x, v->ns.y, g->m->transit.depth_m > 0 ? fmin(home.z, v->s.eta[2]) : home.z, g->t, 0, 0};
    home.lg = 0;
    home.lane_end = 0;
    v->wp[1] = home;
    v->n_wp = 2;
    v->n_lg = 1;
    v->mode = GRP_MODE_RETURN;
    load_window(g, v, 1);
}

/* The area (x, y) lies in; −1 outside them all. */
static int area_at(const msn_mission *m, double x, double y)
{
    for (int a = 0; a < m->n_areas; a++)
        if (ply_contains(&m->areas[a].poly, x, y))
            return a;
    return -1;
}

/* The operator's waypoints as vehicle k's route from where it believes it is, then
 * straight home, a leg each; a leg into an area's waypoint belongs to that area, so
 * the side-scan paints its map on the way. It leaves the plan for good. */
static void fly_waypoints(grp_sim *g, int k, const grp_command_arg *a)
{
    gveh *v = &g->v[k];
    const rwp home = v->wp[v->n_wp - 1];
    int n = a->n_waypoints;
    double t = g->t;
    v->wp[0] = (rwp){v->ns.x, v->ns.y, v->s.eta[2], t, 0, 0};
    for (int i = 0; i <= n; i++) {
        const grp_waypoint *w = i < n ? &a->waypoints[i] : NULL;
        rwp *r = &v->wp[i + 1];
        const rwp *p = &v->wp[i];
        *r = w ? (rwp){w->x_m, w->y_m, w->depth_m, 0, 0, 0} : home;
        t += hypot(r->x - p->x, r->y - p->y) / g->m->fleet.cruise_speed_mps;
        r->t = t;
        r->lg = i;
        r->lane_end = 0;
        rleg *l = &v->lg[i];
        memset(l, 0, sizeof *l);
        l->kind = PLN_TRANSIT;
        l->area = w ? area_at(g->m, w->x_m, w->y_m) : -1;
        l->x0 = p->x;
        l->y0 = p->y;
        l->x1 = r->x;
        l->y1 = r->y;
        l->first_wp = i + 1;
        l->n_wp = 1;
    }
    v->n_wp = n + 2;
    v->n_lg = n + 1;
    v->own_route = 1;
    if (v->mode != GRP_MODE_DECK)
        v->mode = GRP_MODE_SURVEY;
    load_window(g, v, 1);
}

/* ---- setup --------------------------------------------------------------------- */

static shl_code place_objects(const msn_mission *m, rng *r, sns_object *obj, int *n, shl_err *e)
{
    *n = 0;
    for (int o = 0; o < m->n_objects; o++) {
        const msn_object *ob = &m->objects[o];
        if (ob->n_truth > 0) {
            /* ground truth given: exactly there */
            for (int c = 0; c < ob->n_truth; c++) {
                if (*n == SNS_MAX_OBJECTS)
                    return shl_fail(e, SHL_ERANGE, "objects", "more than %d objects placed", SNS_MAX_OBJECTS);
                double depth = m->transit.depth_m;
                for (int a = 0; a < m->n_areas; a++)
                    if (ply_contains(&m->areas[a].poly, ob->truth_x[c], ob->truth_y[c]))
                        depth = m->areas[a].hydrology.depth_m;
                obj[(*n)++] = (sns_object){ob->truth_x[c], ob->truth_y[c], depth, o, ob->detectability};
            }
            continue;
        }
        for (int c = 0; c < ob->expected_count; c++) {
            if (*n == SNS_MAX_OBJECTS)
                return shl_fail(e, SHL_ERANGE, "objects", "more than %d objects expected", SNS_MAX_OBJECTS);
            int na = ob->n_areas ? ob->n_areas : m->n_areas;
            int pick = (int)(rng_uniform(r) * na);
            pick = pick < na ? pick : na - 1;
            int a = ob->n_areas ? ob->area[pick] : pick;
            const ply_polygon *poly = &m->areas[a].poly;
            double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
            for (int i = 0; i < poly->ring_start[1]; i++) { /* the shell */
                x0 = fmin(x0, poly->pts[i].x), x1 = fmax(x1, poly->pts[i].x);
                y0 = fmin(y0, poly->pts[i].y), y1 = fmax(y1, poly->pts[i].y);
            }
            double x, y;
            int tries = 0;
            do {
                x = x0 + (x1 - x0) * rng_uniform(r);
                y = y0 + (y1 - y0) * rng_uniform(r);
            } while (!ply_contains(poly, x, y) && ++tries < 100000);
            obj[*n] = (sns_object){x, y, m->areas[a].hydrology.depth_m, o, ob->detectability};
            (*n)++;
        }
    }
    return SHL_OK;
}

static shl_code check_def(const grp_def *d, int nv, shl_err *e)
{
    if (!(d->dt_s > 0 && d->dt_s <= 0.1))
        return shl_fail(e, SHL_EINVAL, "dt_s", "the step must be in (0, 0.1] s");
    if (!(d->max_time_factor >= 1 && d->max_time_factor <= 100))
        return shl_fail(e, SHL_EINVAL, "max_time_factor", "must be in [1, 100]");
    if (!(d->false_per_km2 >= 0 && d->false_per_km2 <= 1e4))
        return shl_fail(e, SHL_EINVAL, "false_per_km2", "must be in [0, 10000] per km²");
    if (!(d->acoustic_fix_s >= 0 && d->acoustic_fix_s <= 1e6))
        return shl_fail(e, SHL_EINVAL, "acoustic_fix_s", "must be in [0, 1e6] s (0: no fixes)");
    if (!(d->map_cell_m >= 0 && d->map_cell_m <= 1000))
        return shl_fail(e, SHL_EINVAL, "map_cell_m", "must be in [0, 1000] m (0: from the spacing)");
    if (!(d->comm_timeout_s > 0 && d->comm_timeout_s <= 1e5))
        return shl_fail(e, SHL_EINVAL, "comm_timeout_s", "must be in (0, 1e5] s");
    if (!(d->comms_fault_s >= 0 && d->comms_fault_s <= 1e6))
        return shl_fail(e, SHL_EINVAL, "comms_fault_s", "must be in [0, 1e6] s");
    if (!(d->frame_hz >= 0 && d->frame_hz <= 1 / d->dt_s))
        return shl_fail(e, SHL_EINVAL, "frame_hz", "must be in [0, 1/dt] frames per simulated second");
    if (!(d->launch_interval_s >= 0 && d->launch_interval_s <= 3600))
        return shl_fail(e, SHL_EINVAL, "launch_interval_s", "must be in [0, 3600] s");
    if (d->n_faults < 0 || d->n_faults > GRP_MAX_FAULTS)
        return shl_fail(e, SHL_EINVAL, "faults", "at most %d faults", GRP_MAX_FAULTS);
    for (int i = 0; i < d->n_faults; i++) {
        const grp_fault *f = &d->faults[i];
        if (f->kind < GRP_FAULT_THRUSTER || f->kind > GRP_FAULT_BATTERY)
            return shl_fail(e, SHL_EINVAL, "faults", "fault %d: unknown kind", i + 1);
        if (f->vehicle < 0 || f->vehicle >= nv)
            return shl_fail(e, SHL_EINVAL, "faults", "fault %d: vehicle %d is not in the plan (1..%d)", i + 1,
                            f->vehicle + 1, nv);
        if (!(f->t_s >= 0 && f->t_s <= 1e7))
            return shl_fail(e, SHL_EINVAL, "faults", "fault %d: time must be in [0, 1e7] s", i + 1);
        if (i > 0 && f->t_s < d->faults[i - 1].t_s)
            return shl_fail(e, SHL_EINVAL, "faults", "faults must be in time order");
    }
    return SHL_OK;
}

static shl_code setup_maps(grp_sim *g, const pln_plan *p, shl_err *e)
{
    const msn_mission *m = g->m;
    double cell[MSN_MAX_AREAS];
    long total = 0;
    for (int a = 0; a < m->n_areas; a++) {
        cell[a] = g->d.map_cell_m;
        for (int i = 0; i < p->n_areas && !(cell[a] > 0); i++)
            if (p->areas[i].area == a)
                cell[a] = 0.25 * p->areas[i].line_spacing_m;
        if (!(cell[a] > 0.25))
            cell[a] = 0.25 * (p->spacing_m > 1 ? p->spacing_m : 1);
        long b = sns_map_bytes(&m->areas[a].poly, cell[a]);
        if (b <= 0 || b > MAX_MAP_BYTES || total + b > MAX_MAP_BYTES)
            return shl_fail(e, SHL_ERANGE, "map_cell_m", "the coverage maps would take more than %ld MB: use a coarser grid",
                            MAX_MAP_BYTES >> 20);
        total += b;
    }
    g->map_buf = malloc((size_t)(total > 0 ? total : 1));
    if (!g->map_buf)
        return shl_fail(e, SHL_ENOMEM, "group", "out of memory for the coverage maps");
    long off = 0;
    for (int a = 0; a < m->n_areas; a++) {
        sns_map_init(&g->map[a], &m->areas[a].poly, cell[a], g->map_buf + off);
        off += sns_map_bytes(&m->areas[a].poly, cell[a]);
    }
    return SHL_OK;
}

void grp_destroy(grp_sim *g)
{
    if (!g)
        return;
    free(g->plan);
    free(g->wp_pool);
    free(g->tmp_wp);
    free(g->lg_pool);
    free(g->tmp_lg);
    free(g->map_buf);
    free(g);
}

static shl_code init_vehicle(grp_sim *g, int k, shl_err *e)
{
    gveh *v = &g->v[k];
    int nv = g->nv;
    shl_code rc = flatten(g->plan, k, g->m->transit.depth_m, v->wp, v->cap_wp, &v->n_wp, v->lg, v->cap_lg, &v->n_lg, e);
    if (rc)
        return rc;
    if (v->n_wp < 2)
        return shl_fail(e, SHL_EINVAL, "plan", "vehicle %d has fewer than two waypoints", k + 1);
    const rwp *w0 = &v->wp[0], *w1 = &v->wp[1];
    double psi = atan2(w1->y - w0->y, w1->x - w0->x);
    /* launched one after the other from the launch point, as from one boat */
    v->s = veh_state_at_rest(w0->z > 1 ? w0->z : 1, psi);
    v->s.eta[0] = w0->x;
    v->s.eta[1] = w0->y;
    /* recovered side by side: two vehicles back at once must not meet */
    double side = RECOVERY_SPACING_M * (k - 0.5 * (nv - 1));
    const rwp *wa = &v->wp[v->n_wp - 2], *wb = &v->wp[v->n_wp - 1];
    double psi_end = atan2(wb->y - wa->y, wb->x - wa->x);
    v->end_dx = -side * sin(psi_end);
    v->end_dy = side * cos(psi_end);
    ctl_autopilot_init(&v->a);
    v->ap = *g->ap;
    v->sp_heading = v->sp_depth = v->sp_speed = NAN;
    gdn_def *gd = &v->gd;
    memset(gd, 0, sizeof *gd);
    gd->accept_radius_m = 3;
    gd->lookahead_m = 10;
    gd->ilos_gain = 0.25 * g->m->fleet.cruise_speed_mps;
    gd->max_yint = 60;
    gd->surface_depth_m = 0.35;
    load_window(g, v, 1);
    /* from the start position, not from the first waypoint */
    v->gs.leg = 0;
    v->gs.started = 0;
    nav_def nd = g->d.nav;
    nd.seed = g->d.nav.seed * 0x9e3779b97f4a7c15ULL + (uint64_t)k + 1;
    if ((rc = nav_init(&v->ns, &nd, v->s.eta[0], v->s.eta[1], v->s.eta[2], e)))
        return rc;
    v->water = NULL;
    set_water(g, v, water_of(g, v, 1));
    thr_init(&v->ts);
    v->mode = GRP_MODE_DECK;
    v->launch_t = k * g->d.launch_interval_s;
    v->battery_wh = g->m->fleet.endurance_wh;
    v->comm_ok = 1;
    v->lead_heard = 0;
    v->lead_t = -INFINITY;
    for (int j = 0; j < PLN_MAX_VEHICLES; j++)
        v->nb_t[j] = -INFINITY;
    /* statuses go out in each node's slot: queue them just before */
    v->next_status = 0;
    v->next_threat = THREAT_PERIOD_S * k / (nv + 1.0);
    v->surfaced = v->s.eta[2] < 1;
    v->speed_cmd = g->m->fleet.cruise_speed_mps;
    return SHL_OK;
}

grp_sim *grp_create(const msn_mission *m, const pln_plan *p, const veh_model *vm, const ctl_autopilot_def *ap,
                    const grp_def *d, shl_err *e)
{
    int nv = p->n_vehicles;
    if (nv < 1 || nv > SNS_MAX_VEHICLES || nv + 1 > COM_MAX_NODES) {
        shl_fail(e, SHL_ERANGE, "vehicles", "a run flies 1 to %d vehicles, the plan has %d", SNS_MAX_VEHICLES, nv);
        return NULL;
    }
    if (check_def(d, nv, e))
        return NULL;
    grp_sim *g = calloc(1, sizeof *g);
    if (!g) {
        shl_fail(e, SHL_ENOMEM, "group", "out of memory");
        return NULL;
    }
    g->m = m;
    g->event_class = -1;
    g->vm = vm;
    g->ap = ap;
    g->d = *d;
    g->nv = nv;
    g->plan = malloc(sizeof *g->plan);
    /* a vehicle's route can grow by a lost vehicle's share or documentation patterns */
    g->cap_wp = p->n_points + 8192 < PLN_MAX_POINTS ? p->n_points + 8192 : PLN_MAX_POINTS;
    g->cap_lg = p->n_legs + 1024 < PLN_MAX_LEGS ? p->n_legs + 1024 : PLN_MAX_LEGS;
    g->wp_pool = malloc(sizeof(rwp) * (size_t)g->cap_wp * (size_t)nv);
    g->tmp_wp = malloc(sizeof(rwp) * (size_t)g->cap_wp);
    g->lg_pool = malloc(sizeof(rleg) * (size_t)g->cap_lg * (size_t)nv);
    g->tmp_lg = malloc(sizeof(rleg) * (size_t)g->cap_lg);
    if (!g->plan || !g->wp_pool || !g->tmp_wp || !g->lg_pool || !g->tmp_lg) {
        grp_destroy(g);
        shl_fail(e, SHL_ENOMEM, "group", "out of memory for the routes");
        return NULL;
    }
    memcpy(g->plan, p, sizeof *p);
    g->formation = m->fleet.formation != MSN_PARTITION && nv > 1;
    rng r;
    rng_seed(&r, d->seed, 0x67727075ULL);
    sns_object obj[SNS_MAX_OBJECTS];
    int n_obj = 0;
    g->sidescan = m->req.sensor == MSN_SIDESCAN;
    com_def ac = d->acoustic, ra = d->radio;
    ac.seed = d->seed * 31 + 1;
    ra.seed = d->seed * 31 + 2;
    ac.n_slots = nv + 1;
    shl_code rc;
    if ((rc = place_objects(m, &r, obj, &n_obj, e)) ||
        (rc = sns_sonar_init(&g->sonar, &m->req, obj, n_obj, g->sidescan ? d->false_per_km2 : 0, d->seed, e)) ||
        (rc = setup_maps(g, p, e)) || (rc = com_init(&g->ac, &ac, nv + 1, e)) || (rc = com_init(&g->ra, &ra, 2, e))) {
        grp_destroy(g);
        return NULL;
    }
    for (int k = 0; k < nv; k++) {
        gveh *v = &g->v[k];
        v->wp = g->wp_pool + (size_t)g->cap_wp * (size_t)k;
        v->lg = g->lg_pool + (size_t)g->cap_lg * (size_t)k;
        v->cap_wp = g->cap_wp;
        v->cap_lg = g->cap_lg;
        if (init_vehicle(g, k, e)) {
            grp_destroy(g);
            return NULL;
        }
        for (int i = 0; i < v->n_lg; i++)
            if (v->lg[i].kind == PLN_LANE) {
                g->sum.lanes_total++;
                if (v->lg[i].area >= 0 && v->lg[i].area < MSN_MAX_AREAS)
                    g->area_lanes[v->lg[i].area]++;
            }
        g->post_t[k] = -INFINITY;
        g->rep_t[k] = -INFINITY;
    }
    g->rhab_x = m->launch_x;
    g->rhab_y = m->launch_y;
    for (int k = 0; k < nv; k++)
        g->fix_sent[k] = -INFINITY;
    g->t_max = d->max_time_factor * p->duration_s + 600;
    g->sum.min_separation_m = INFINITY;
    g->sum.objects_placed = n_obj;
    g->sum.n_vehicles = nv;
    double expect = 0, count = 0;
    for (int i = 0; i < p->n_areas; i++) {
        const pln_area_summary *as = &p->areas[i];
        for (int j = 0; j < as->n_objects; j++) {
            const msn_object *ob = &m->objects[as->object[j]];
            /* an object class spread over several areas is counted there by share */
            double share = ob->n_areas ? 1.0 / ob->n_areas : 1.0 / (m->n_areas > 0 ? m->n_areas : 1);
            expect += as->object_pod[j] * ob->expected_count * share;
            count += ob->expected_count * share;
        }
    }
    g->sum.pod_expected = count > 0 ? expect / count : NAN;
    return g;
}

/* ---- the leader's plan changes --------------------------------------------------- */

static shl_code lose_vehicle(grp_sim *g, int j, const char *why, shl_err *e)
{
    if (g->handled[j] || g->plan->lost[j])
        return SHL_OK;
    g->handled[j] = 1;
    int alive = 0;
    for (int k = 0; k < g->nv; k++)
        alive += k != j && !g->plan->lost[k] && !g->handled[k];
    int orphaned = 0;
    const gveh *v = &g->v[j];
    for (int i = 0; i < v->n_lg; i++)
        orphaned += v->lg[i].kind == PLN_LANE && !v->lg[i].done;
    g->sum.lanes_orphaned += orphaned;
    if (!orphaned)
        return SHL_OK; /* nothing of its work is left to hand over */
    if (!alive) {
        emit(g, GRP_EV_REPLAN, j, 0, orphaned, "vehicle %d %s: no vehicle left to take over %d lanes", j + 1, why,
             orphaned);
        return SHL_OK;
    }
    /* the vehicle's own progress, as it last reported, aged to now */
    double tau = j == 0 ? g->v[0].tau : g->rep_tau[j] + (isfinite(g->rep_t[j]) ? g->t - g->rep_t[j] : 0);
    shl_code rc = pln_replan_lost(g->m, g->plan, j, tau, e);
    if (rc)
        return rc;
    g->plan_rev++;
    g->sum.replans++;
    for (int k = 0; k < g->nv; k++)
        if (k != j && !g->handled[k])
            g->rev_for[k] = g->plan_rev;
    /* the others now have more to fly: the run's limit follows the new plan */
    g->t_max = fmax(g->t_max, g->d.max_time_factor * g->plan->duration_s + 600);
    if (g->plan->feasible)
        emit(g, GRP_EV_REPLAN, j, g->plan_rev, orphaned, "vehicle %d %s: %d lanes replanned onto %d vehicles", j + 1,
             why, orphaned, alive);
    else
        emit(g, GRP_EV_REPLAN, j, g->plan_rev, orphaned,
             "vehicle %d %s: %d lanes replanned onto %d vehicles, beyond their budget by %.0f Wh / %.0f s", j + 1, why,
             orphaned, alive, g->plan->shortfall_wh, g->plan->shortfall_s);
    /* the leader changes its own route at once */
    if (j != 0 && !g->handled[0]) {
        if ((rc = adopt(g, 0, 1, e)))
            return rc;
        g->v[0].plan_rev = g->plan_rev;
    }
    return SHL_OK;
}

static shl_code document_contact(grp_sim *g, int k, double x, double y, double tau, shl_err *e)
{
    for (int i = 0; i < g->n_contacts; i++)
        if (hypot(g->cx[i] - x, g->cy[i] - y) < SAME_CONTACT_M)
            return SHL_OK; /* seen before: one documentation is enough */
    if (g->n_contacts == MAX_CONTACTS || g->handled[k] || g->plan->lost[k])
        return SHL_OK;
    g->cx[g->n_contacts] = x;
    g->cy[g->n_contacts++] = y;
    shl_err e2;
    if (pln_insert_document(g->m, g->plan, k, x, y, tau, &e2) != SHL_OK) {
        emit(g, GRP_EV_REPLAN, k, -1, 0, "contact at (%.0f, %.0f) not documented: %s", x, y, e2.msg);
        return SHL_OK;
    }
    g->plan_rev++;
    g->rev_for[k] = g->plan_rev;
    emit(g, GRP_EV_REPLAN, k, g->plan_rev, 0, "documentation of the contact at (%.0f, %.0f) added", x, y);
    if (k == 0) {
        shl_code rc = adopt(g, 0, 0, e);
        g->v[0].plan_rev = g->plan_rev;
        return rc;
    }
    return SHL_OK;
}

/* ---- commands ------------------------------------------------------------------ */

static void queue_msg(grp_sim *g, com_net *c, int src, int dst, int type, const void *pl, int bytes)
{
    shl_err e;
    /* a full queue drops the message and counts it; the protocol repeats what matters */
    (void)com_send(c, src, dst, type, pl, bytes, g->t, &e);
}

/* RETURN and the kinds after it are for one vehicle; the rest for the group. */
static int for_one(int kind) { return kind >= GRP_CMD_RETURN; }

/* Where a command's order is kept: the vehicle it is for, or nv for the group. */
static int addressee(const grp_sim *g, const cmd_msg *m)
{
    return for_one(m->kind) && m->vehicle >= 0 && m->vehicle < g->nv ? m->vehicle : g->nv;
}

/* The gains of grp_gains beside the autopilot's, with their bounds: loop l, term j. */
static const char *const LOOP_NAMES[4] = {"heading", "pitch", "depth", "speed"};
static const char *const TERM_NAMES[3] = {"kp", "ki", "kd"};
static const double GAIN_MAX[4] = {1e4, 1e4, 100, 1e5};

static const double *gains_loop(const grp_gains *n, int l)
{
    return l == 0 ? n->heading : l == 1 ? n->pitch : l == 2 ? n->depth : n->speed;
}

/* The autopilot's gain of loop l, term j (NULL: the speed loop has no kd), and the
 * integrator it multiplies when j is the integral term. */
static double *ap_gain(ctl_autopilot_def *ap, ctl_autopilot *st, int l, int j, double **integ)
{
    double *k[4][3] = {{&ap->heading.kp, &ap->heading.ki, &ap->heading.kd},
                       {&ap->pitch.kp, &ap->pitch.ki, &ap->pitch.kd},
                       {&ap->depth_kp, &ap->depth_ki, &ap->depth_rate_kd},
                       {&ap->speed_kp, &ap->speed_ki, NULL}};
    double *in[4] = {&st->heading.integ, &st->pitch.integ, &st->depth_int, &st->speed_int};
    *integ = j == 1 ? in[l] : NULL;
    return k[l][j];
}

static void put_f32(uint8_t *b, int *n, double v)
{
    float f = (float)v;
    memcpy(b + *n, &f, sizeof f);
    *n += (int)sizeof f;
}

static double get_f32(const uint8_t *b, int *n)
{
    float f;
    memcpy(&f, b + *n, sizeof f);
    *n += (int)sizeof f;
    return f;
}

/* A float's worth of digits: a gain sent as 0.002 is flown as 0.002, not as the
 * float nearest it. */
static double float_digits(double x)
{
    if (!isfinite(x) || x == 0)
        return x;
    double p = pow(10, 6 - floor(log10(fabs(x))));
    return round(x * p) / p;
}

/* Command a as the packets that carry it. */
static void encode(const grp_command_arg *a, int seq, cmd_entry *c)
{
    memset(c, 0, sizeof *c);
    c->seq = seq;
    c->parts = a->kind == GRP_CMD_WAYPOINTS ? (a->n_waypoints + WP_PER_PART - 1) / WP_PER_PART : 1;
    for (int p = 0; p < c->parts; p++) {
        cmd_msg *m = &c->frag[p];
        m->seq = (int16_t)seq;
        m->kind = (uint8_t)a->kind;
        m->vehicle = (int8_t)(for_one(a->kind) ? a->vehicle : -1);
        m->part = (uint8_t)p;
        m->parts = (uint8_t)c->parts;
        int n = 0;
        if (a->kind == GRP_CMD_GAINS) {
            for (int l = 0; l < 4; l++)
                for (int j = 0; j < (l == 3 ? 2 : 3); j++)
                    put_f32(m->body, &n, gains_loop(&a->gains, l)[j]);
        } else if (a->kind == GRP_CMD_TELEOP) {
            put_f32(m->body, &n, a->rudder_rad);
            put_f32(m->body, &n, a->stern_rad);
            put_f32(m->body, &n, a->rpm);
        } else if (a->kind == GRP_CMD_WAYPOINTS) {
            for (int i = p * WP_PER_PART; i < a->n_waypoints && i < (p + 1) * WP_PER_PART; i++) {
                put_f32(m->body, &n, a->waypoints[i].x_m);
                put_f32(m->body, &n, a->waypoints[i].y_m);
                uint16_t dm = (uint16_t)lround(a->waypoints[i].depth_m * 10);
                memcpy(m->body + n, &dm, sizeof dm);
                n += (int)sizeof dm;
            }
        }
        c->bytes[p] = (uint8_t)(CMD_HEAD + n);
    }
    c->got = (1u << c->parts) - 1;
}

static void decode(const cmd_entry *c, grp_command_arg *a)
{
    const cmd_msg *m0 = &c->frag[0];
    memset(a, 0, sizeof *a);
    a->kind = (grp_command_kind)m0->kind;
    a->vehicle = m0->vehicle;
    int n = 0;
    if (a->kind == GRP_CMD_GAINS) {
        a->gains = grp_gains_unchanged();
        double *to[4] = {a->gains.heading, a->gains.pitch, a->gains.depth, a->gains.speed};
        for (int l = 0; l < 4; l++)
            for (int j = 0; j < (l == 3 ? 2 : 3); j++)
                to[l][j] = float_digits(get_f32(m0->body, &n));
    } else if (a->kind == GRP_CMD_TELEOP) {
        a->rudder_rad = get_f32(m0->body, &n);
        a->stern_rad = get_f32(m0->body, &n);
        a->rpm = get_f32(m0->body, &n);
    } else if (a->kind == GRP_CMD_WAYPOINTS) {
        for (int p = 0; p < c->parts; p++) {
            const cmd_msg *m = &c->frag[p];
            for (n = 0; n + WP_BYTES <= c->bytes[p] - CMD_HEAD && a->n_waypoints < GRP_CMD_MAX_WAYPOINTS; a->n_waypoints++) {
                grp_waypoint *w = &a->waypoints[a->n_waypoints];
                w->x_m = get_f32(m->body, &n);
                w->y_m = get_f32(m->body, &n);
                uint16_t dm;
                memcpy(&dm, m->body + n, sizeof dm);
                n += (int)sizeof dm;
                w->depth_m = dm / 10.0;
            }
        }
    }
}

/* A packet of a command into rx; the whole command when it is complete, else NULL. A
 * command of one packet needs no assembling (one holds it); a fragment of another
 * command than the one in rx starts rx afresh. */
static const cmd_entry *receive_cmd(cmd_entry *rx, cmd_entry *one, const com_msg *msg)
{
    cmd_msg f;
    memcpy(&f, msg->payload, sizeof f);
    if (f.parts < 1 || f.parts > CMD_MAX_PARTS || f.part >= f.parts)
        return NULL;
    cmd_entry *c = f.parts == 1 ? one : rx;
    if (f.parts == 1 || f.seq != c->seq || f.parts != c->parts) {
        c->seq = f.seq;
        c->parts = f.parts;
        c->got = 0;
    }
    c->frag[f.part] = f;
    c->bytes[f.part] = (uint8_t)msg->bytes;
    c->got |= 1u << f.part;
    return c->got == (1u << c->parts) - 1 ? c : NULL;
}

/* Command c into outbox b, to go `rounds` times to dst; 0 when the outbox is full. */
static int box_put(cmd_box *b, const cmd_entry *c, int dst, int rounds, double t)
{
    if (b->n == CMD_BOX)
        return 0;
    cmd_entry *o = &b->c[b->n++];
    *o = *c;
    o->dst = dst;
    o->rounds = rounds;
    o->next_part = 0;
    o->not_before = t;
    return 1;
}

/* Queues what outbox b has for node src of net, oldest first, while the node's queue
 * keeps CMD_QUEUE_SPARE places for statuses, plan changes and fixes; a round waits
 * `spacing` s after the one before. With acks, a command to one vehicle goes no more
 * once that vehicle's status shows it. */
static void box_pump(grp_sim *g, cmd_box *b, com_net *net, int src, double spacing, int acks)
{
    for (int i = 0; i < b->n;) {
        cmd_entry *c = &b->c[i];
        int gone = acks && c->dst >= 0 && g->rep_cmd[c->dst] >= c->seq;
        if (!gone && g->t >= c->not_before) {
            while (c->next_part < c->parts && net->q_len[src] < COM_QUEUE - CMD_QUEUE_SPARE) {
                queue_msg(g, net, src, c->dst, MSG_CMD, &c->frag[c->next_part], c->bytes[c->next_part]);
                c->next_part++;
            }
            if (c->next_part < c->parts)
                return; /* the queue is full: the rest waits, in order */
            c->next_part = 0;
            c->not_before = g->t + spacing;
            gone = --c->rounds <= 0;
            if (!gone && spacing <= 0)
                continue; /* its repeat straight after it, before the next command */
        }
        if (gone) {
            memmove(c, c + 1, sizeof *c * (size_t)(b->n - i - 1));
            b->n--;
        } else {
            i++;
        }
    }
}

grp_gains grp_gains_unchanged(void)
{
    grp_gains n;
    for (int j = 0; j < 3; j++)
        n.heading[j] = n.pitch[j] = n.depth[j] = n.speed[j] = NAN;
    return n;
}

static shl_code check_gains(const grp_gains *n, shl_err *e)
{
    int given = 0;
    for (int l = 0; l < 4; l++)
        for (int j = 0; j < 3; j++) {
            double v = gains_loop(n, l)[j];
            if (isnan(v))
                continue;
            char f[40];
            snprintf(f, sizeof f, "gains.%s.%s", LOOP_NAMES[l], TERM_NAMES[j]);
            if (l == 3 && j == 2)
                return shl_fail(e, SHL_EINVAL, f, "the speed loop has no derivative term");
            if (!(v >= 0 && v <= GAIN_MAX[l]))
                return shl_fail(e, SHL_EINVAL, f, "must be in [0, %g], got %g", GAIN_MAX[l], v);
            given++;
        }
    return given ? SHL_OK : shl_fail(e, SHL_EINVAL, "gains", "no gain given");
}

static shl_code check_teleop(const grp_sim *g, const grp_command_arg *a, shl_err *e)
{
    const veh_def *d = &g->vm->def;
    double lim[3] = {d->drive[VEH_RUDDER].max_rad, d->drive[VEH_STERN].max_rad, d->prop.max_rpm};
    double val[3] = {a->rudder_rad, a->stern_rad, a->rpm};
    static const char *const name[3] = {"teleop.rudder_rad", "teleop.stern_rad", "teleop.rpm"};
    for (int i = 0; i < 2; i++)
        if (!(fabs(val[i]) <= lim[i]))
            return shl_fail(e, SHL_EINVAL, name[i], "must be within ±%.4g rad (%.1f°), the drive's limit", lim[i],
                            lim[i] * 180 / M_PI);
    if (!(fabs(val[2]) <= lim[2]))
        return shl_fail(e, SHL_EINVAL, name[2], "must be within ±%.0f rpm, the shaft's limit, got %g", lim[2], val[2]);
    return SHL_OK;
}

static shl_code check_waypoints(const grp_sim *g, const grp_command_arg *a, shl_err *e)
{
    if (a->n_waypoints < 1 || a->n_waypoints > GRP_CMD_MAX_WAYPOINTS)
        return shl_fail(e, SHL_EINVAL, "waypoints", "1 to %d waypoints, got %d", GRP_CMD_MAX_WAYPOINTS, a->n_waypoints);
    for (int i = 0; i < a->n_waypoints; i++) {
        const grp_waypoint *w = &a->waypoints[i];
        char f[40];
        const char *bad = !(fabs(w->x_m) <= WP_MAX_RANGE_M) ? "x_m" : !(fabs(w->y_m) <= WP_MAX_RANGE_M) ? "y_m" : NULL;
        if (bad) {
            snprintf(f, sizeof f, "waypoints[%d].%s", i, bad);
            return shl_fail(e, SHL_EINVAL, f, "must be within %.0f km of the mission origin", WP_MAX_RANGE_M / 1000);
        }
        double floor = floor_at(g->m, w->x_m, w->y_m);
        double deepest = floor > 0 ? fmin(WP_MAX_DEPTH_M, floor - GRP_WAYPOINT_CLEARANCE_M) : WP_MAX_DEPTH_M;
        if (!(w->depth_m >= 0 && w->depth_m <= deepest && w->depth_m < WP_MAX_DEPTH_M)) {
            snprintf(f, sizeof f, "waypoints[%d].depth_m", i);
            return shl_fail(e, SHL_EINVAL, f, "must be in [0, %.1f] m there (sea floor %.1f m, %.0f m clear of it), got %g",
                            fmax(deepest, 0), floor, GRP_WAYPOINT_CLEARANCE_M, w->depth_m);
        }
    }
    return SHL_OK;
}

static shl_code check_command(const grp_sim *g, const grp_command_arg *a, shl_err *e)
{
    if (a->kind < GRP_CMD_ABORT || a->kind > GRP_CMD_WAYPOINTS)
        return shl_fail(e, SHL_EINVAL, "command", "unknown command");
    if (!for_one(a->kind))
        return SHL_OK;
    if (a->vehicle < 0 || a->vehicle >= g->nv)
        return shl_fail(e, SHL_EINVAL, "vehicle", "vehicle %d is not in the run (1..%d)", a->vehicle + 1, g->nv);
    switch (a->kind) {
    case GRP_CMD_GAINS: return check_gains(&a->gains, e);
    case GRP_CMD_TELEOP: return check_teleop(g, a, e);
    case GRP_CMD_WAYPOINTS: return check_waypoints(g, a, e);
    default: return SHL_OK;
    }
}

/* Bumpless: an integral's contribution ki·∫e stays what it was when ki changes (a
 * loop without one starts from nothing), so new gains do not kick the fins. */
static void set_gains(gveh *v, const grp_gains *n)
{
    for (int l = 0; l < 4; l++)
        for (int j = 0; j < 3; j++) {
            double nv = gains_loop(n, l)[j], *integ;
            double *k = ap_gain(&v->ap, &v->a, l, j, &integ);
            if (!k || isnan(nv))
                continue;
            if (integ)
                *integ = *k > 0 && nv > 0 ? *integ * *k / nv : 0;
            *k = nv;
        }
}

/* Circles where the vehicle is; its plan waits at hold_idx. */
static void hold_here(grp_sim *g, gveh *v)
{
    v->mode = GRP_MODE_HOLD;
    gdn_def *gd = &v->gd;
    gd->n = 1;
    memset(&gd->wp[0], 0, sizeof gd->wp[0]);
    gd->wp[0].x_m = v->ns.x;
    gd->wp[0].y_m = v->ns.y;
    gd->wp[0].depth_m = v->s.eta[2] > 1 ? v->s.eta[2] : 1;
    gd->wp[0].speed_mps = g->m->fleet.cruise_speed_mps;
    gd->wp[0].action = GDN_LOITER;
    gd->wp[0].loiter_radius_m = fmax(20, 2 * g->plan->turn_radius_m);
    gd->wp[0].hold_s = 1e7;
    gdn_init(&v->gs);
}

/* An emergency under way is flown first; the operator has the vehicle after it. */
static void start_teleop(gveh *v, const grp_command_arg *a)
{
    grp_mode base = v->mode == GRP_MODE_AVOID ? v->mode_before_avoid : v->mode;
    if (base != GRP_MODE_TELEOP)
        v->mode_before_teleop = base;
    if (v->mode == GRP_MODE_AVOID)
        v->mode_before_avoid = GRP_MODE_TELEOP;
    else
        v->mode = GRP_MODE_TELEOP;
    v->tele_rudder = a->rudder_rad;
    v->tele_stern = a->stern_rad;
    v->tele_rpm = a->rpm;
}

/* Back to what it did before, from where the operator left it: the plan's leg it was
 * on (ILOS brings it back to the line), a hold here, or straight home. */
static void end_teleop(grp_sim *g, int k)
{
    gveh *v = &g->v[k];
    if ((v->mode == GRP_MODE_AVOID ? v->mode_before_avoid : v->mode) != GRP_MODE_TELEOP)
        return;
    if (v->mode_before_teleop == GRP_MODE_RETURN) {
        route_home(g, k);
    } else if (v->mode_before_teleop == GRP_MODE_HOLD) {
        hold_here(g, v);
    } else {
        v->mode = GRP_MODE_SURVEY;
        load_window(g, v, route_at(v));
    }
}

static void apply_command(grp_sim *g, int k, const grp_command_arg *a, shl_err *e, shl_code *rc)
{
    gveh *v = &g->v[k];
    int mine = for_one(a->kind) && a->vehicle == k;
    if (v->mode == GRP_MODE_DONE || v->mode == GRP_MODE_ADRIFT)
        return;
    if (mine && a->kind == GRP_CMD_GAINS) {
        set_gains(v, &a->gains);
        emit(g, GRP_EV_COMMAND, k, a->kind, 0, "vehicle %d: new autopilot gains", k + 1);
        return;
    }
    if (mine && a->kind == GRP_CMD_WAYPOINTS) {
        if (k == 0 && !*rc)
            *rc = lose_vehicle(g, 0, "sent to the operator's waypoints", e);
        fly_waypoints(g, k, a);
        emit(g, GRP_EV_COMMAND, k, a->kind, a->n_waypoints, "vehicle %d: flying %d operator waypoints, then home", k + 1,
             a->n_waypoints);
        return;
    }
    if (v->mode == GRP_MODE_DECK) {
        if (a->kind == GRP_CMD_ABORT || (a->kind == GRP_CMD_RETURN && mine))
            v->mode = GRP_MODE_DONE; /* never launched */
        return;
    }
    switch (a->kind) {
    case GRP_CMD_ABORT:
        if (v->mode != GRP_MODE_RETURN)
            route_home(g, k);
        break;
    case GRP_CMD_HOLD:
        if (v->mode == GRP_MODE_SURVEY || v->mode == GRP_MODE_AVOID) {
            v->hold_idx = route_at(v);
            v->mode_before_hold = v->mode;
            hold_here(g, v);
        }
        break;
    case GRP_CMD_RESUME:
        if (v->mode == GRP_MODE_HOLD) {
            v->mode = GRP_MODE_SURVEY;
            load_window(g, v, v->hold_idx);
        }
        break;
    case GRP_CMD_RETURN:
        if (mine && v->mode != GRP_MODE_RETURN) {
            if (k == 0 && !*rc)
                *rc = lose_vehicle(g, 0, "called home by the operator", e);
            route_home(g, k);
        }
        break;
    case GRP_CMD_TELEOP:
        if (mine) {
            start_teleop(v, a);
            emit(g, GRP_EV_COMMAND, k, a->kind, a->rpm, "vehicle %d under tele-operation", k + 1);
        }
        break;
    case GRP_CMD_AUTO:
        if (mine) {
            end_teleop(g, k);
            emit(g, GRP_EV_COMMAND, k, a->kind, 0, "vehicle %d back on its autopilot (%s)", k + 1, grp_mode_name(v->mode));
        }
        break;
    default:
        break;
    }
}

shl_code grp_command_args(grp_sim *g, const grp_command_arg *a, shl_err *e)
{
    shl_code rc = check_command(g, a, e);
    if (rc)
        return rc;
    if (g->d.comms_off)
        return shl_fail(e, SHL_ESTATE, "command", "the run has no communication links");
    cmd_entry c;
    encode(a, g->post_cmd_seq + 1, &c);
    if (!box_put(&g->post_box, &c, 0, RELAY_ROUNDS, g->t))
        return shl_fail(e, SHL_ERANGE, "command", "the post's outbox is full (%d commands still going out)", CMD_BOX);
    g->post_cmd_seq++;
    box_pump(g, &g->post_box, &g->ra, 1, 0, 0);
    return SHL_OK;
}

shl_code grp_command(grp_sim *g, grp_command_kind kind, int vehicle, shl_err *e)
{
    if (kind == GRP_CMD_GAINS || kind == GRP_CMD_TELEOP || kind == GRP_CMD_WAYPOINTS)
        return shl_fail(e, SHL_EINVAL, "command", "\"%s\" carries a payload: send it with grp_command_args",
                        grp_command_name(kind));
    grp_command_arg a;
    memset(&a, 0, sizeof a);
    a.kind = kind;
    a.vehicle = vehicle;
    return grp_command_args(g, &a, e);
}

shl_code grp_vehicle_gains(const grp_sim *g, int k, ctl_autopilot_def *out, shl_err *e)
{
    if (k < 0 || k >= g->nv)
        return shl_fail(e, SHL_EINVAL, "vehicle", "vehicle %d is not in the run (1..%d)", k + 1, g->nv);
    *out = g->v[k].ap;
    return SHL_OK;
}

/* The leader has a whole operator command from the buoy: it acts on it, or relays it,
 * or both. */
static void leader_command(grp_sim *g, const cmd_entry *c, shl_err *e, shl_code *rc)
{
    grp_command_arg a;
    decode(c, &a);
    int one = for_one(a.kind);
    if (one && (a.vehicle < 0 || a.vehicle >= g->nv))
        return;
    int *last = &g->lead_seq[addressee(g, &c->frag[0])];
    if (c->seq <= *last)
        return; /* a repeat, or overtaken by a newer one to the same addressee */
    *last = c->seq;
    if (one)
        emit(g, GRP_EV_COMMAND, 0, a.kind, a.vehicle, "operator command \"%s\" for vehicle %d reached the leader",
             grp_command_name(a.kind), a.vehicle + 1);
    else
        emit(g, GRP_EV_COMMAND, 0, a.kind, a.vehicle, "operator command \"%s\" reached the leader", grp_command_name(a.kind));
    if ((a.kind == GRP_CMD_RETURN || a.kind == GRP_CMD_WAYPOINTS) && a.vehicle > 0 && !*rc)
        *rc = lose_vehicle(g, a.vehicle,
                           a.kind == GRP_CMD_RETURN ? "called home by the operator" : "sent to the operator's waypoints", e);
    if (!one || a.vehicle == 0) {
        g->v[0].cmd_seq = g->lead_seq[g->nv];
        g->v[0].own_seq = g->lead_seq[0];
        apply_command(g, 0, &a, e, rc);
    }
    if (!one || a.vehicle != 0)
        (void)box_put(&g->lead_box, c, one ? a.vehicle : COM_BROADCAST, one ? GRP_CMD_ROUNDS : PLAN_REPEATS_CMD, g->t);
}

/* Follower k has a whole command from the leader. */
static void vehicle_command(grp_sim *g, int k, const cmd_entry *c, shl_err *e, shl_code *rc)
{
    gveh *v = &g->v[k];
    grp_command_arg a;
    decode(c, &a);
    int one = for_one(a.kind);
    int *last = one ? &v->own_seq : &v->cmd_seq;
    if ((one && a.vehicle != k) || c->seq <= *last)
        return;
    *last = c->seq;
    apply_command(g, k, &a, e, rc);
}

/* ---- messages -------------------------------------------------------------------- */

static st_msg status_of(const gveh *v)
{
    st_msg s;
    memset(&s, 0, sizeof s);
    double psi = v->s.eta[5] + v->ns.psi_err, u = v->s.nu[0];
    s.x = (float)v->ns.x;
    s.y = (float)v->ns.y;
    s.z = (float)v->ns.z;
    s.vn = (float)(u * cos(psi));
    s.ve = (float)(u * sin(psi));
    s.tau = (float)v->tau;
    s.rev = (int16_t)v->plan_rev;
    s.cmd_seq = (int16_t)v->own_seq; /* the leader's acknowledgement */
    s.fault = (uint8_t)v->faults;
    s.mode = (uint8_t)v->mode;
    return s;
}

static void queue_traffic(grp_sim *g)
{
    int nv = g->nv;
    double cycle = g->ac.def.slot_s * g->ac.def.n_slots;
    for (int k = 0; k < nv; k++) {
        gveh *v = &g->v[k];
        if (g->t < v->next_status || !in_water(v->mode))
            continue;
        /* once a cycle, just before the node's slot opens */
        double slot_start = floor(g->t / cycle) * cycle + k * g->ac.def.slot_s;
        if (slot_start < g->t)
            slot_start += cycle;
        v->next_status = slot_start + 0.5 * g->ac.def.slot_s;
        st_msg s = status_of(v);
        queue_msg(g, &g->ac, k, COM_BROADCAST, MSG_STATUS, &s, sizeof s);
        if (k != 0 || g->handled[0])
            continue;
        /* the leader repeats plan changes until each vehicle's status shows them */
        for (int j = 1; j < nv; j++)
            if (g->rev_for[j] > g->rep_rev[j] && !g->handled[j] && g->ac.q_len[0] < COM_QUEUE - 2) {
                plan_msg pm = {(int16_t)g->rev_for[j]};
                queue_msg(g, &g->ac, 0, j, MSG_PLAN, &pm, sizeof pm);
            }
    }
}

static int nv_rhab(const grp_sim *g) { return g->nv; }

static void on_status(grp_sim *g, int k, const com_msg *msg, shl_err *e, shl_code *rc)
{
    st_msg s;
    memcpy(&s, msg->payload, sizeof s);
    int j = msg->src;
    if (k == nv_rhab(g)) {
        /* the buoy: USBL on the ping, relay to the post */
        if (g->d.acoustic_fix_s > 0 && g->t - g->fix_sent[j] >= g->d.acoustic_fix_s) {
            const gveh *v = &g->v[j];
            double slant = sqrt(pow(v->s.eta[0] - g->rhab_x, 2) + pow(v->s.eta[1] - g->rhab_y, 2) + pow(v->s.eta[2], 2));
            fix_msg f = {(float)(g->d.nav.acoustic_sigma_m + 0.005 * slant)};
            queue_msg(g, &g->ac, k, j, MSG_FIX, &f, sizeof f);
            g->fix_sent[j] = g->t;
        }
        relay_msg r = {s, (float)msg->t_tx, (int8_t)j};
        queue_msg(g, &g->ra, 0, 1, MSG_RELAY, &r, sizeof r);
        return;
    }
    gveh *v = &g->v[k];
    v->nb_t[j] = msg->t_tx;
    v->nb_pos[j][0] = s.x;
    v->nb_pos[j][1] = s.y;
    v->nb_pos[j][2] = s.z;
    v->nb_vel[j][0] = s.vn;
    v->nb_vel[j][1] = s.ve;
    v->nb_vel[j][2] = 0;
    if (j == 0) {
        v->lead_tau = s.tau;
        v->lead_t = msg->t_tx;
        v->lead_heard = g->t;
        v->lead_fault = s.fault & (FAULT_THRUSTER | FAULT_BATTERY);
    }
    if (k == 0) {
        g->heard_any = g->t;
        g->rep_rev[j] = s.rev;
        g->rep_cmd[j] = s.cmd_seq;
        g->rep_tau[j] = s.tau;
        g->rep_t[j] = msg->t_tx;
        if ((s.fault & (FAULT_THRUSTER | FAULT_BATTERY)) && !g->handled[j] && !*rc)
            *rc = lose_vehicle(g, j, s.fault & FAULT_THRUSTER ? "lost its thruster" : "is short of battery", e);
    }
}

static void deliver(grp_sim *g, shl_err *e, shl_code *rc)
{
    com_msg msg;
    for (int k = 0; k <= g->nv; k++)
        while (com_receive(&g->ac, k, &msg)) {
            gveh *v = k < g->nv ? &g->v[k] : NULL;
            switch (msg.type) {
            case MSG_STATUS:
                on_status(g, k, &msg, e, rc);
                break;
            case MSG_PLAN: {
                plan_msg pm;
                memcpy(&pm, msg.payload, sizeof pm);
                if (v && !v->own_route && pm.rev > v->plan_rev && !*rc) {
                    *rc = adopt(g, k, 1, e);
                    v->plan_rev = g->plan_rev;
                }
                break;
            }
            case MSG_CONTACT:
                if (k == 0 && !*rc) {
                    contact_msg c;
                    memcpy(&c, msg.payload, sizeof c);
                    *rc = document_contact(g, msg.src, c.x, c.y, c.tau + (g->t - msg.t_tx), e);
                }
                break;
            case MSG_CMD: {
                cmd_entry one;
                const cmd_entry *c = v && (k == 0) == (msg.src == g->nv) ? receive_cmd(&v->rx, &one, &msg) : NULL;
                if (c && k == 0)
                    leader_command(g, c, e, rc);
                else if (c)
                    vehicle_command(g, k, c, e, rc);
                break;
            }
            case MSG_FIX:
                if (v) {
                    fix_msg f;
                    memcpy(&f, msg.payload, sizeof f);
                    /* the buoy measured the position when the ping left; the vehicle
                     * carries it forward by its own dead reckoning since, whose error
                     * over those seconds is negligible beside σ */
                    nav_fix(&g->d.nav, &v->ns, v->s.eta[0], v->s.eta[1], f.sigma);
                    g->sum.fixes++;
                }
                break;
            }
        }
    while (com_receive(&g->ra, 0, &msg)) { /* the buoy hears the post, and relays whole commands */
        cmd_entry one;
        const cmd_entry *c = msg.type == MSG_CMD ? receive_cmd(&g->buoy_rx, &one, &msg) : NULL;
        int *last = c ? &g->buoy_seq[addressee(g, &c->frag[0])] : NULL;
        if (c && c->seq > *last) {
            *last = c->seq;
            (void)box_put(&g->buoy_box, c, 0, RELAY_ROUNDS, g->t);
        }
    }
    while (com_receive(&g->ra, 1, &msg)) /* the post hears the buoy */
        if (msg.type == MSG_RELAY) {
            relay_msg r;
            memcpy(&r, msg.payload, sizeof r);
            int j = r.vehicle;
            if (j >= 0 && j < g->nv && r.t_tx >= g->post_t[j]) {
                g->post_pos[j][0] = r.st.x;
                g->post_pos[j][1] = r.st.y;
                g->post_pos[j][2] = r.st.z;
                g->post_t[j] = r.t_tx;
            }
        }
}

static void step_links(grp_sim *g, shl_err *e, shl_code *rc)
{
    if (g->d.comms_off)
        return;
    int nv = g->nv;
    double pos[COM_MAX_NODES][3];
    int surf[COM_MAX_NODES];
    for (int k = 0; k < nv; k++) {
        gveh *v = &g->v[k];
        memcpy(pos[k], v->s.eta, sizeof pos[k]);
        surf[k] = v->s.eta[2] < 1;
        int silent = g->t < v->comms_until || !in_water(v->mode);
        if (silent != g->ac.blackout[k])
            com_set_blackout(&g->ac, k, silent);
    }
    pos[nv][0] = g->rhab_x;
    pos[nv][1] = g->rhab_y;
    pos[nv][2] = 0;
    surf[nv] = 1;
    queue_traffic(g);
    /* commands: the post's on the radio at once, the buoy's and the leader's in their
     * slots — the leader's once a cycle, so that the addressee's acknowledgement can
     * come back before it repeats one */
    box_pump(g, &g->post_box, &g->ra, 1, 0, 0);
    box_pump(g, &g->buoy_box, &g->ac, nv, 0, 0);
    box_pump(g, &g->lead_box, &g->ac, 0, g->ac.def.slot_s * g->ac.def.n_slots, 1);
    com_step(&g->ac, g->t, (const double(*)[3])pos, surf);
    double rpos[2][3] = {{g->rhab_x, g->rhab_y, 0}, {g->m->launch_x, g->m->launch_y, 0}};
    int rsurf[2] = {1, 1};
    com_step(&g->ra, g->t, (const double(*)[3])rpos, rsurf);
    deliver(g, e, rc);
}

/* Energy to get home from here at cruise, with a 20 % margin for currents and turns. */
static double energy_home_wh(const grp_sim *g, const gveh *v)
{
    const rwp *home = &v->wp[v->n_wp - 1];
    double dist = hypot(home->x + v->end_dx - v->ns.x, home->y + v->end_dy - v->ns.y);
    return 1.2 * dist / g->m->fleet.cruise_speed_mps * g->plan->cruise_power_w / 3600;
}

/* Bingo: a vehicle whose charge is down to the way home plus the reserve goes home,
 * whatever is left of its work (and says so in its status, so the leader replans it). */
static void check_battery(grp_sim *g, int k, shl_err *e, shl_code *rc)
{
    gveh *v = &g->v[k];
    if (v->mode != GRP_MODE_SURVEY && v->mode != GRP_MODE_HOLD && v->mode != GRP_MODE_AVOID &&
        v->mode != GRP_MODE_TELEOP)
        return;
    double reserve = g->m->req.energy_reserve * g->m->fleet.endurance_wh;
    if (v->battery_wh > reserve + energy_home_wh(g, v))
        return;
    v->faults |= FAULT_BATTERY;
    emit(g, GRP_EV_FAULT, k, GRP_FAULT_BATTERY, v->battery_wh, "vehicle %d: battery at %.0f Wh, the reserve and the way home: returning",
         k + 1, v->battery_wh);
    route_home(g, k);
    if (k == 0 && !*rc)
        *rc = lose_vehicle(g, 0, "is short of battery", e);
}

/* ---- faults ------------------------------------------------------------------- */

static void inject(grp_sim *g, const grp_fault *f, shl_err *e, shl_code *rc)
{
    gveh *v = &g->v[f->vehicle];
    int k = f->vehicle;
    g->sum.faults++;
    if (v->mode == GRP_MODE_DONE) {
        emit(g, GRP_EV_FAULT, k, f->kind, 0, "%s fault on vehicle %d after its recovery: no effect", grp_fault_name(f->kind),
             k + 1);
        return;
    }
    switch (f->kind) {
    case GRP_FAULT_THRUSTER:
        v->faults |= FAULT_THRUSTER;
        v->mode = GRP_MODE_ADRIFT;
        emit(g, GRP_EV_FAULT, k, f->kind, 0, "vehicle %d: thruster failed, adrift", k + 1);
        break;
    case GRP_FAULT_BATTERY: {
        v->faults |= FAULT_BATTERY;
        double keep = energy_home_wh(g, v) + g->m->req.energy_reserve * g->m->fleet.endurance_wh;
        if (keep < v->battery_wh)
            v->battery_wh = keep;
        emit(g, GRP_EV_FAULT, k, f->kind, v->battery_wh, "vehicle %d: battery down to %.0f Wh, returning", k + 1,
             v->battery_wh);
        route_home(g, k);
        break;
    }
    case GRP_FAULT_COMMS:
        v->faults |= FAULT_COMMS;
        v->comms_until = g->t + g->d.comms_fault_s;
        emit(g, GRP_EV_FAULT, k, f->kind, g->d.comms_fault_s, "vehicle %d: modem silent for %.0f s", k + 1,
             g->d.comms_fault_s);
        break;
    case GRP_FAULT_NAV:
        v->faults |= FAULT_NAV;
        emit(g, GRP_EV_FAULT, k, f->kind, 0, "vehicle %d: DVL lost bottom lock, dead reckoning on water-track", k + 1);
        break;
    }
    /* the leader knows its own fault at once; the others' it hears */
    if (k == 0 && (f->kind == GRP_FAULT_THRUSTER || f->kind == GRP_FAULT_BATTERY) && !*rc)
        *rc = lose_vehicle(g, 0, f->kind == GRP_FAULT_THRUSTER ? "lost its thruster" : "is short of battery", e);
    if (g->d.comms_off && k != 0 && (f->kind == GRP_FAULT_THRUSTER || f->kind == GRP_FAULT_BATTERY))
        emit(g, GRP_EV_REPLAN, k, -1, 0, "no link to tell the leader: vehicle %d's lanes stay unflown", k + 1);
}

/* ---- one vehicle, one step ---------------------------------------------------------- */

static void vehicle_done(grp_sim *g, int k)
{
    gveh *v = &g->v[k];
    v->mode = GRP_MODE_DONE;
    emit(g, GRP_EV_RECOVERED, k, 0, v->energy_wh, "vehicle %d recovered after %.1f km, %.0f Wh", k + 1,
         g->sum.distance_m[k] / 1000, v->energy_wh);
}

static void reached(grp_sim *g, int k, int idx)
{
    gveh *v = &g->v[k];
    if (v->own_route && idx == v->n_wp - 2 && v->mode == GRP_MODE_SURVEY)
        v->mode = GRP_MODE_RETURN; /* the operator's last waypoint: now home */
    if (idx < 0 || idx >= v->n_wp || !v->wp[idx].lane_end || v->mode == GRP_MODE_RETURN)
        return;
    rleg *l = &v->lg[v->wp[idx].lg];
    if (l->done)
        return;
    l->done = 1;
    g->sum.lanes_done++;
    g->sum.lanes_recovered += l->orphan;
    if (l->area >= 0 && l->area < MSN_MAX_AREAS) {
        emit(g, GRP_EV_LANE_DONE, k, l->area, 0, "lane in %s done", g->m->areas[l->area].name);
        if (++g->area_done[l->area] == g->area_lanes[l->area])
            emit(g, GRP_EV_AREA_DONE, k, l->area, 0, "area %s swept", g->m->areas[l->area].name);
    }
}

static void sense(grp_sim *g, int k, double ds, double alt)
{
    gveh *v = &g->v[k];
    const veh_state *s = &v->s;
    int idx = route_at(v);
    const rleg *l = &v->lg[v->wp[idx < v->n_wp ? idx : v->n_wp - 1].lg];
    v->swath_m = 0;
    if (g->sidescan && alt >= g->sonar.alt_min_m && alt <= g->sonar.alt_max_m && v->mode != GRP_MODE_RETURN) {
        if (l->area >= 0 && l->kind != PLN_DOCUMENT) {
            sns_map_mark(&g->map[l->area], s->eta[0], s->eta[1], s->eta[5], 0.5 * g->m->req.nadir_gap_m,
                         g->m->req.range_m);
            v->swath_m = g->m->req.range_m;
        }
        sns_contact c[8];
        int nc = sns_sonar_step(&g->sonar, k, s->eta[0], s->eta[1], s->eta[5], alt, ds, v->ns.x - s->eta[0],
                                v->ns.y - s->eta[1], g->t, c, 8);
        for (int i = 0; i < nc; i++) {
            double err = 0;
            if (c[i].object >= 0) {
                const sns_object *o = &g->sonar.obj[c[i].object];
                err = hypot(c[i].x_est - o->x, c[i].y_est - o->y);
                g->contact_sq += err * err;
                g->contact_n++;
                g->found[c[i].object] = 1;
            } else {
                g->sum.false_alarms++;
            }
            g->event_class = c[i].object >= 0 ? g->sonar.obj[c[i].object].cls : -1;
            emit(g, GRP_EV_DETECTION, k, c[i].object, err, "contact at (%.0f, %.0f)", c[i].x_est, c[i].y_est);
            if (g->m->req.document_contacts && !g->d.comms_off) {
                contact_msg cm = {(float)c[i].x_est, (float)c[i].y_est, (float)v->tau};
                if (k == 0) {
                    shl_err e;
                    (void)document_contact(g, 0, c[i].x_est, c[i].y_est, v->tau, &e);
                } else {
                    queue_msg(g, &g->ac, k, 0, MSG_CONTACT, &cm, sizeof cm);
                }
            }
        }
    }
    /* the camera over a documentation pattern */
    if (l->kind == PLN_DOCUMENT && alt > 0 && alt < CAMERA_MAX_ALT_M) {
        double ha = alt * tan(0.5 * g->m->req.camera_fov_deg[1] * M_PI / 180);
        double hc = alt * tan(0.5 * g->m->req.camera_fov_deg[0] * M_PI / 180);
        double cp = cos(s->eta[5]), sp = sin(s->eta[5]);
        for (int i = 0; i < g->sonar.n_objects; i++) {
            if (!g->found[i] || g->documented[i])
                continue;
            double dx = g->sonar.obj[i].x - s->eta[0], dy = g->sonar.obj[i].y - s->eta[1];
            double along = cp * dx + sp * dy, across = -sp * dx + cp * dy;
            if (fabs(along) <= ha && fabs(across) <= hc) {
                g->documented[i] = 1;
                g->sum.contacts_documented++;
                g->event_class = g->sonar.obj[i].cls;
                emit(g, GRP_EV_DOCUMENTED, k, i, alt, "object documented from %.1f m", alt);
            }
        }
    }
}

static void set_speed(grp_sim *g, gveh *v, int k, ctl_setpoint *sp)
{
    double cruise = g->m->fleet.cruise_speed_mps;
    v->speed_cmd = cruise;
    if (k == 0 || !g->formation || v->mode != GRP_MODE_SURVEY || !v->comm_ok || v->lead_fault || !isfinite(v->lead_t))
        return;
    int idx = route_at(v);
    pln_leg_kind kind = v->lg[v->wp[idx < v->n_wp ? idx : v->n_wp - 1].lg].kind;
    if (kind != PLN_LANE && kind != PLN_TURN)
        return;
    /* keep place along the lane: the leader's plan progress, aged by the delay */
    double lag = v->lead_tau + (g->t - v->lead_t) - v->tau;
    double f = 0.02 * lag;
    f = f < -0.3 ? -0.3 : f > 0.25 ? 0.25 : f;
    v->speed_cmd = cruise * (1 + f);
    sp->speed_mps = v->speed_cmd;
}

static void threat_step(grp_sim *g, gveh *v, int k, const ctl_measure *me, ctl_setpoint *sp)
{
    if (!g->d.threat_rules)
        return;
    if (g->t >= v->next_threat) {
        v->next_threat += THREAT_PERIOD_S;
        double nb[PLN_MAX_VEHICLES][3], nbv[PLN_MAX_VEHICLES][3];
        int n = 0;
        for (int j = 0; j < g->nv; j++) {
            double age = g->t - v->nb_t[j];
            if (j == k || !(age <= NB_MAX_AGE_S))
                continue;
            for (int c = 0; c < 3; c++) {
                nb[n][c] = v->nb_pos[j][c] + v->nb_vel[j][c] * age;
                nbv[n][c] = v->nb_vel[j][c];
            }
            n++;
        }
        double psi = v->s.eta[5] + v->ns.psi_err, u = v->s.nu[0];
        /* the autopilot's dives are gentle, the operator's need not be: a vehicle off
         * its route is rated against the floor with its sink rate, which brings the
         * emergency forward by the reaction time */
        double pos[3] = {v->ns.x, v->ns.y, v->ns.z}, vel[3] = {u * cos(psi), u * sin(psi), manual(v) ? me->w_down : 0};
        thr_update(&g->d.threat, &v->ts, g->d.threat_rules, pos, vel, n, (const double(*)[3])nb,
                   (const double(*)[3])nbv, v->en.def.floor_m, 0, NULL);
        if (v->ts.changed) {
            const thr_object *w = v->ts.worst >= 0 ? &v->ts.obj[v->ts.worst] : NULL;
            if (!w)
                emit(g, GRP_EV_THREAT, k, v->ts.level, v->ts.level_value, "threat %s", thr_level_name(v->ts.level));
            else if (w->source == THR_FLOOR)
                emit(g, GRP_EV_THREAT, k, v->ts.level, v->ts.level_value, "threat %s: the sea floor %.1f m below",
                     thr_level_name(v->ts.level), w->distance_m);
            else
                emit(g, GRP_EV_THREAT, k, v->ts.level, v->ts.level_value, "threat %s: a vehicle %.1f m away, closing at %.2f m/s",
                     thr_level_name(v->ts.level), w->distance_m, w->closing_mps);
        }
        if ((v->mode == GRP_MODE_SURVEY || v->mode == GRP_MODE_RETURN || v->mode == GRP_MODE_TELEOP) &&
            v->ts.level == THR_CRITICAL) {
            v->mode_before_avoid = v->mode;
            v->mode = GRP_MODE_AVOID;
        } else if (v->mode == GRP_MODE_AVOID && v->ts.level < THR_HIGH) {
            v->mode = v->mode_before_avoid;
            load_window(g, v, route_at(v));
        }
    }
    if (v->mode == GRP_MODE_AVOID)
        thr_emergency(&v->ts, me, 0.6 * g->m->fleet.cruise_speed_mps, 2.0, sp);
}

/* Guidance along the route: the set point, or 0 when the vehicle has just finished. */
static int guide(grp_sim *g, int k, ctl_setpoint *sp)
{
    gveh *v = &g->v[k];
    int before = route_at(v), done_before = v->gs.legs_done;
    gdn_step(&v->gd, &v->gs, v->ns.x, v->ns.y, v->s.eta[5] + v->ns.psi_err, v->ns.z, g->d.dt_s, sp);
    if (v->mode != GRP_MODE_HOLD && v->gs.legs_done > done_before)
        reached(g, k, before);
    if (v->mode != GRP_MODE_HOLD && v->gs.phase == GDN_DONE && v->base + v->gd.n == v->n_wp) {
        vehicle_done(g, k);
        return 0;
    }
    if (v->mode != GRP_MODE_HOLD && v->gs.leg >= SLIDE_AT && v->base + v->gd.n < v->n_wp)
        load_window(g, v, route_at(v));
    if (v->mode != GRP_MODE_HOLD)
        set_water(g, v, water_of(g, v, route_at(v)));
    v->tau = v->mode == GRP_MODE_SURVEY ? progress(v) : v->tau;
    set_speed(g, v, k, sp);
    return 1;
}

static void step_vehicle(grp_sim *g, int k)
{
    gveh *v = &g->v[k];
    const double dt = g->d.dt_s;
    veh_loads L;
    double nu_r[6];
    veh_water_relative(&v->en, &v->s, nu_r);
    v->sp_heading = v->sp_depth = v->sp_speed = NAN;
    if (v->mode != GRP_MODE_ADRIFT) {
        ctl_measure me = ctl_measure_from_state(&v->s, nu_r, v->en.def.floor_m);
        me.psi = ctl_wrap(me.psi + v->ns.psi_err); /* the compass, as guidance sees it */
        ctl_setpoint sp;
        if (manual(v)) {
            /* off its route: should the emergency take over, it does so on the heading
             * the operator left the vehicle on, at cruise (the planes need the speed) */
            memset(&sp, 0, sizeof sp);
            sp.heading_rad = me.psi;
            sp.depth_m = me.z;
            sp.speed = CTL_SPEED;
            sp.speed_mps = g->m->fleet.cruise_speed_mps;
        } else if (!guide(g, k, &sp)) {
            return;
        }
        threat_step(g, v, k, &me, &sp);
        if (v->mode == GRP_MODE_TELEOP) {
            memset(&v->cmd, 0, sizeof v->cmd);
            v->cmd.mode = VEH_CMD_RPM;
            v->cmd.rpm = v->tele_rpm;
            v->cmd.delta_rad[VEH_RUDDER] = v->tele_rudder;
            v->cmd.delta_rad[VEH_STERN] = v->tele_stern;
        } else {
            ctl_autopilot_step(&v->ap, &v->a, &me, &sp, dt, &v->cmd);
            v->sp_heading = sp.heading_rad;
            v->sp_depth = v->a.depth_cmd_m;
            v->sp_speed = sp.speed == CTL_SPEED ? sp.speed_mps : NAN;
        }
    } else {
        memset(&v->cmd, 0, sizeof v->cmd);
        v->cmd.mode = VEH_CMD_RPM;
        v->swath_m = 0;
    }
    double x0 = v->s.eta[0], y0 = v->s.eta[1];
    veh_step_loads(g->vm, &v->en, &v->cmd, dt, &v->s, &L);
    env_step(&v->en);
    double ds = hypot(v->s.eta[0] - x0, v->s.eta[1] - y0);
    g->sum.distance_m[k] += ds;
    /* propulsive power T·u_r over the planner's efficiency, so the run and the plan
     * count energy alike (the model's shaft torque carries the roll-fitted K_prop and
     * would put 85 W on a REMUS shaft) */
    double e_wh = (fmax(0, L.thrust_N * L.nu_r[0]) / PLN_PROP_EFFICIENCY + g->m->fleet.hotel_w +
                   g->m->fleet.payload_w) * dt / 3600;
    v->energy_wh += e_wh;
    v->battery_wh -= e_wh;
    if (v->battery_wh <= 0 && v->mode != GRP_MODE_ADRIFT) {
        v->battery_wh = 0;
        v->mode = GRP_MODE_ADRIFT;
            emit(g, GRP_EV_FAULT, k, GRP_FAULT_BATTERY, 0, "vehicle %d: battery empty, adrift", k + 1);
    }
    double alt = v->en.def.floor_m - v->s.eta[2], psi = v->s.eta[5];
    double wn = cos(psi) * nu_r[0] - sin(psi) * nu_r[1], we = sin(psi) * nu_r[0] + cos(psi) * nu_r[1];
    nav_predict(&g->d.nav, &v->ns, (v->s.eta[0] - x0) / dt, (v->s.eta[1] - y0) / dt, wn, we, psi,
                (v->faults & FAULT_NAV) ? INFINITY : alt, v->s.eta[2], dt);
    int at_surface = v->s.eta[2] < GDN_SURFACE_DEPTH_M;
    if (at_surface && v->ns.t - v->ns.last_fix_t >= 1)
        nav_fix(&g->d.nav, &v->ns, v->s.eta[0], v->s.eta[1], g->d.nav.gnss_sigma_m);
    double ne = nav_error(&v->ns, v->s.eta[0], v->s.eta[1]);
    g->nav_sq += ne * ne;
    g->nav_n++;
    g->sum.nav_error_max_m = fmax(g->sum.nav_error_max_m, ne);
    int surfaced = v->s.eta[2] < 1;
    if (surfaced != v->surfaced) {
        v->surfaced = surfaced;
        emit(g, surfaced ? GRP_EV_SURFACE : GRP_EV_DIVE, k, 0, v->s.eta[2], surfaced ? "at the surface" : "dived");
    }
    /* a vehicle adrift resting on the floor is not news every time the floor under it
     * changes */
    int on_floor = (v->s.events & VEH_EV_BOTTOM) != 0 && v->mode != GRP_MODE_ADRIFT;
    if (on_floor && !v->on_floor) { /* one contact per touch-down, not per step on it */
        g->sum.floor_contacts++;
        emit(g, GRP_EV_FLOOR_CONTACT, k, 0, v->s.eta[2], "touched the sea floor at %.1f m", v->s.eta[2]);
    }
    v->on_floor = on_floor;
    if (v->mode != GRP_MODE_ADRIFT)
        sense(g, k, ds, alt);
    if (v->mode == GRP_MODE_SURVEY && v->gd.wp[v->gs.leg].action == GDN_LANE && v->gs.phase == GDN_TRANSIT) {
        g->xte_sq += v->gs.cross_track_m * v->gs.cross_track_m;
        g->xte_n++;
        g->sum.lane_xte_max_m = fmax(g->sum.lane_xte_max_m, fabs(v->gs.cross_track_m));
    }
}

/* ---- the group, one step ----------------------------------------------------------- */

static void fill_frame(const grp_sim *g, grp_frame *f)
{
    memset(f, 0, sizeof *f);
    f->t_s = g->t;
    f->n = g->nv;
    f->rhab_x = g->rhab_x;
    f->rhab_y = g->rhab_y;
    double seen = 0, total = 0;
    for (int a = 0; a < g->m->n_areas; a++) {
        seen += sns_map_fraction(&g->map[a]) * g->m->areas[a].area_m2;
        total += g->m->areas[a].area_m2;
    }
    f->coverage_fraction = total > 0 ? seen / total : 0;
    for (int k = 0; k < g->nv; k++) {
        const gveh *v = &g->v[k];
        grp_vehicle_frame *o = &f->v[k];
        o->x = v->s.eta[0];
        o->y = v->s.eta[1];
        o->z = v->s.eta[2];
        o->est_x = v->ns.x;
        o->est_y = v->ns.y;
        o->est_z = v->ns.z;
        o->altitude_m = v->en.def.floor_m > 0 ? v->en.def.floor_m - v->s.eta[2] : NAN;
        o->roll = v->s.eta[3];
        o->pitch = v->s.eta[4];
        o->yaw = v->s.eta[5];
        o->u = v->s.nu[0];
        o->v = v->s.nu[1];
        o->w = v->s.nu[2];
        o->rpm = v->s.omega_radps * 60 / (2 * M_PI);
        o->rudder_rad = v->s.delta[0];
        o->stern_rad = v->s.delta[1];
        o->battery_wh = v->battery_wh;
        o->energy_wh = v->energy_wh;
        o->mode = v->mode;
        o->comm_ok = v->comm_ok;
        o->leader_age_s = k == 0 ? 0 : isfinite(v->lead_t) ? g->t - v->lead_t : INFINITY;
        o->threat = v->ts.level;
        o->threat_value = v->ts.level_value;
        o->tau_s = v->tau;
        o->post_x = g->post_pos[k][0];
        o->post_y = g->post_pos[k][1];
        o->post_z = g->post_pos[k][2];
        o->post_age_s = isfinite(g->post_t[k]) ? g->t - g->post_t[k] : INFINITY;
        int flying = in_water(v->mode);
        o->heading_sp = flying ? v->sp_heading : NAN;
        o->depth_sp = flying ? v->sp_depth : NAN;
        o->speed_sp = flying ? v->sp_speed : NAN;
        o->swath_m = flying ? v->swath_m : 0;
        double sx = 0, sy = 0;
        double R[9];
        veh_rotation(v->s.eta[3], v->s.eta[4], v->s.eta[5], R);
        sx = R[0] * v->s.nu[0] + R[1] * v->s.nu[1] + R[2] * v->s.nu[2];
        sy = R[3] * v->s.nu[0] + R[4] * v->s.nu[1] + R[5] * v->s.nu[2];
        o->speed_over_ground = hypot(sx, sy);
        for (int j = 0; j < g->nv; j++) {
            const double *a = v->s.eta, *b = g->v[j].s.eta;
            if (!in_water(v->mode) || !in_water(g->v[j].mode)) {
                o->neighbour_m[j] = INFINITY; /* on deck or recovered */
                continue;
            }
            o->neighbour_m[j] = (float)sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                            (a[2] - b[2]) * (a[2] - b[2]));
        }
    }
}

static void step_comm_state(grp_sim *g)
{
    for (int k = 0; k < g->nv; k++) {
        gveh *v = &g->v[k];
        if (!in_water(v->mode))
            continue;
        double heard = k == 0 ? (g->nv > 1 ? g->heard_any : g->t) : v->lead_heard;
        int ok = !g->d.comms_off && g->t - heard <= g->d.comm_timeout_s;
        if (g->d.comms_off && g->nv == 1)
            ok = 1;
        if (ok != v->comm_ok) {
            v->comm_ok = ok;
            emit(g, ok ? GRP_EV_COMM_RESTORE : GRP_EV_COMM_LOSS, k, 0, g->t - heard,
                 ok ? "link to the %s restored" : "no news of the %s for %.0f s: flying its last orders",
                 k == 0 ? "group" : "leader", g->t - heard);
        }
        if (!ok && k != 0 && g->formation && v->mode == GRP_MODE_SURVEY)
            g->sum.fallback_s[k] += g->d.dt_s;
    }
}

static void check_separation(grp_sim *g)
{
    int nv = g->nv;
    for (int i = 0; i < nv; i++)
        for (int j = i + 1; j < nv; j++) {
            if (!in_water(g->v[i].mode) || !in_water(g->v[j].mode))
                continue;
            const double *a = g->v[i].s.eta, *b = g->v[j].s.eta;
            double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
            double dd = sqrt(dx * dx + dy * dy + dz * dz);
            if (dd < g->sum.min_separation_m)
                g->sum.min_separation_m = dd;
            if (dd < GRP_COLLISION_M && !g->close[i][j]) {
                g->close[i][j] = 1; /* one collision per pair that met */
                g->sum.collisions++;
                emit(g, GRP_EV_COLLISION, i, j, dd, "vehicles %d and %d within %.1f m", i + 1, j + 1, dd);
            }
        }
}

static void move_buoy(grp_sim *g)
{
    /* the buoy keeps station over the leader (the vehicle still working if the leader
     * is out), at a surface craft's 2 m/s */
    int k = 0;
    while (k < g->nv - 1 && (g->v[k].mode == GRP_MODE_DONE || g->v[k].mode == GRP_MODE_ADRIFT))
        k++;
    double dx = g->v[k].s.eta[0] - g->rhab_x, dy = g->v[k].s.eta[1] - g->rhab_y, d = hypot(dx, dy);
    double step = 2.0 * g->d.dt_s;
    if (d > step) {
        g->rhab_x += dx / d * step;
        g->rhab_y += dy / d * step;
    }
}

int grp_advance(grp_sim *g, double t_s, shl_err *e)
{
    shl_code rc = SHL_OK;
    while (!g->ended && g->t < t_s) {
        while (g->next_fault < g->d.n_faults && g->d.faults[g->next_fault].t_s <= g->t)
            inject(g, &g->d.faults[g->next_fault++], e, &rc);
        int second = g->sum.steps % (long)(1 / g->d.dt_s + 0.5) == 0;
        for (int k = 0; k < g->nv; k++) {
            gveh *v = &g->v[k];
            if (second) {
                check_battery(g, k, e, &rc);
                v->en.def.floor_m = floor_at(g->m, v->s.eta[0], v->s.eta[1]);
            }
            if (v->mode == GRP_MODE_DECK && g->t >= v->launch_t) {
                v->mode = GRP_MODE_SURVEY;
                v->lead_heard = g->t; /* its orders are fresh */
            }
            if (in_water(v->mode))
                step_vehicle(g, k);
        }
        move_buoy(g);
        step_links(g, e, &rc);
        step_comm_state(g);
        check_separation(g);
        if (rc)
            return -1;
        g->t += g->d.dt_s;
        g->sum.steps++;
        if (g->d.on_frame && g->d.frame_hz > 0 && g->t >= g->next_frame) {
            g->next_frame += 1 / g->d.frame_hz;
            fill_frame(g, &g->frame);
            g->d.on_frame(g->d.ctx, &g->frame);
        }
        int out = 0;
        for (int k = 0; k < g->nv; k++)
            out += g->v[k].mode == GRP_MODE_DONE || g->v[k].mode == GRP_MODE_ADRIFT;
        if (out == g->nv || g->t >= g->t_max) {
            g->ended = 1;
            emit(g, GRP_EV_FINISHED, -1, out == g->nv, g->t,
                 out == g->nv ? "run complete" : "time limit reached with vehicles still out");
        }
    }
    return g->ended ? 0 : 1;
}

double grp_time(const grp_sim *g) { return g->t; }
double grp_time_limit(const grp_sim *g) { return g->t_max; }
const pln_plan *grp_plan(const grp_sim *g) { return g->plan; }
const sns_map *grp_map(const grp_sim *g, int a) { return a >= 0 && a < g->m->n_areas ? &g->map[a] : NULL; }
void grp_frame_now(const grp_sim *g, grp_frame *out) { fill_frame(g, out); }

void grp_summarize(const grp_sim *g, grp_summary *out)
{
    *out = g->sum;
    out->duration_s = g->t;
    int done = 0, adrift = 0;
    for (int k = 0; k < g->nv; k++) {
        done += g->v[k].mode == GRP_MODE_DONE;
        adrift += g->v[k].mode == GRP_MODE_ADRIFT;
        out->energy_wh[k] = g->v[k].energy_wh;
    }
    out->vehicles_recovered = done;
    out->vehicles_adrift = adrift;
    out->finished = g->ended && done + adrift == g->nv;
    double seen = 0, total = 0;
    for (int a = 0; a < g->m->n_areas; a++) {
        out->area_coverage[a] = sns_map_fraction(&g->map[a]);
        seen += out->area_coverage[a] * g->m->areas[a].area_m2;
        total += g->m->areas[a].area_m2;
    }
    out->coverage_fraction = total > 0 ? seen / total : 0;
    out->contacts_detected = 0;
    for (int i = 0; i < out->objects_placed; i++)
        out->contacts_detected += g->found[i];
    out->pod_achieved = out->objects_placed ? (double)out->contacts_detected / out->objects_placed : NAN;
    out->lane_xte_rms_m = g->xte_n ? sqrt(g->xte_sq / g->xte_n) : NAN;
    out->nav_error_rms_m = g->nav_n ? sqrt(g->nav_sq / g->nav_n) : NAN;
    out->contact_error_rms_m = g->contact_n ? sqrt(g->contact_sq / g->contact_n) : NAN;
    const com_stats *a = &g->ac.stats, *r = &g->ra.stats;
    out->messages_transmitted = a->sent + r->sent;
    out->messages_delivered = a->delivered + r->delivered;
    out->messages_lost = a->lost_range + a->lost_noise + a->lost_duplex + a->lost_blackout + r->lost_range +
                         r->lost_noise + r->lost_duplex + r->lost_blackout;
    out->messages_sent = out->messages_delivered + out->messages_lost;
}

shl_code grp_run(const msn_mission *m, const pln_plan *p, const veh_model *vm, const ctl_autopilot_def *ap,
                 const grp_def *d, grp_summary *out, shl_err *e)
{
    grp_sim *g = grp_create(m, p, vm, ap, d, e);
    if (!g)
        return e->code ? e->code : SHL_EINVAL;
    int r;
    while ((r = grp_advance(g, g->t + 3600, e)) == 1)
        ;
    if (r < 0) {
        grp_destroy(g);
        return e->code ? e->code : SHL_EINVAL;
    }
    grp_summarize(g, out);
    grp_destroy(g);
    return SHL_OK;
}

/* A fault now (issue 18: injected from the post into a flying run): the same effects
 * as one of d->faults reached at this time. */
shl_code grp_inject_fault(grp_sim *g, grp_fault_kind kind, int vehicle, shl_err *e)
{
    if ((int)kind < 0 || kind > GRP_FAULT_BATTERY)
        return shl_fail(e, SHL_EINVAL, "kind", "unknown fault (thruster, comms, nav, battery)");
    if (vehicle < 0 || vehicle >= g->nv)
        return shl_fail(e, SHL_EINVAL, "vehicle", "must be 1..%d (1 is the leader)", g->nv);
    if (g->ended)
        return shl_fail(e, SHL_ESTATE, "run", "the run has ended");
    grp_fault f = {kind, vehicle, g->t};
    shl_code rc = SHL_OK;
    inject(g, &f, e, &rc);
    return rc;
}
