/* SPDX-License-Identifier: MIT
 * group_int.h — private to engine/group*.c, not part of the engine's interface (that
 * is group.h): the run's state (struct grp_sim, one gveh per vehicle, their routes),
 * the wire formats and constants more than one of those files uses, and the functions
 * that cross between them, prefixed grpi_. group.c owns setup, the run loop and the
 * figures; group_route.c the routes and the leader's plan changes; group_cmd.c the
 * operator commands; group_link.c the messages, links, battery and faults;
 * group_step.c one vehicle's step. */
#ifndef SHOAL_GROUP_INT_H
#define SHOAL_GROUP_INT_H

#include "group.h"
#include "commsplan.h"
#include "guidance.h"
#include "keepout.h"

#define MAX_CONTACTS 1024            /* distinct contacts the leader keeps */
#define THREAT_PERIOD_S 1.0
#define RELAY_ROUNDS 2               /* the post and the buoy send each command twice */
#define CMD_BOX 8                    /* commands an outbox holds */

enum { MSG_STATUS = 1, MSG_PLAN, MSG_CONTACT, MSG_CMD, MSG_FIX, MSG_RELAY, MSG_HOP };

/* Wire formats: floats, because a 1 kbit/s modem is the bottleneck (seed 000 eq. 2.38
 * charges every byte). */
typedef struct st_msg {
    float x, y, z, vn, ve, tau;
    int16_t rev, cmd_seq;
    uint8_t fault, mode;
} st_msg;
_Static_assert(sizeof(st_msg) == CPL_STATUS_BYTES, "the plan's TDMA counts a status as it is sent");
typedef struct plan_msg {
    int16_t rev;
    int8_t vehicle; /* for whom: the addressee itself, or the member it relays for */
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
typedef struct relay_msg { /* a status as the buoy forwards it to the post, or a member relays it (MSG_HOP) */
    st_msg st;
    float t_tx;
    int8_t vehicle;
} relay_msg;
_Static_assert(sizeof(relay_msg) == CPL_RELAY_BYTES, "the plan counts a relay as it is sent");

enum { FAULT_THRUSTER = 1, FAULT_BATTERY = 2, FAULT_NAV = 4, FAULT_COMMS = 8 };

/* A route waypoint: where, at what plan time, on which of the vehicle's legs. */
typedef struct rwp {
    double x, y, z, t;
    int lg;       /* index into the vehicle's leg table */
    int lane_end; /* reaching it completes a lane */
    int surface;  /* a GNSS surfacing of the plan's fix schedule (navplan.h) */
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

/* A place's floor as grpi_floor_at gave it, and how far from there the answer cannot
 * change (grpi_floor_memo_at); zeroed: none. */
typedef struct floor_memo {
    const msn_mission *m;
    double x, y, floor_m, safe_m;
} floor_memo;

typedef struct gveh {
    veh_state s;
    sns_mark_memo swath_memo, belief_memo; /* its last full markings of map and bmap */
    /* the route segment progress() last measured, its ends and length (prog_known 0:
     * none yet) */
    int prog_known;
    double prog_ends[4], prog_len_m;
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
    int thrust_short;          /* reported state of veh_thrust_short (group_step.c) */
    double thrust_flip_t;      /* since when the raw state has differed from it; < 0 none */
    double floor_min_m;     /* shallowest floor under it and ahead (GRP_FLOOR_LOOKAHEAD_S),
                             * refreshed each second with en.def.floor_m; ≤ 0: none */
    floor_memo floor_memo[4]; /* grpi_update_floor's places: under it, then ahead */
    int bingo;              /* gone home short of battery: said once */
    int keepout; /* the keep-out zone it is in, −1 */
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
    sns_map bmap[MSN_MAX_AREAS]; /* the same swaths painted at the navigation estimate */
    uint8_t *bmap_buf;
    char found[SNS_MAX_OBJECTS], documented[SNS_MAX_OBJECTS];
    com_net ac, ra;
    double rhab_x, rhab_y, fix_sent[PLN_MAX_VEHICLES];
    /* without the buoy (fleet.buoy false): the leader's radio is the radio's node 0, up
     * only at the surface, and it reports the group once a surfacing */
    int no_buoy, reported;
    /* the relays (the plan's comms.relay): the latest status of each member its relay
     * has sent on */
    double hop_t[PLN_MAX_VEHICLES];
    /* the leader's picture */
    int rep_rev[PLN_MAX_VEHICLES], rep_cmd[PLN_MAX_VEHICLES];
    double rep_tau[PLN_MAX_VEHICLES], rep_t[PLN_MAX_VEHICLES], heard_any;
    int handled[PLN_MAX_VEHICLES];
    int n_contacts;
    double cx[MAX_CONTACTS], cy[MAX_CONTACTS];
    pln_plan *plan_spare;  /* the plan before a documentation is tried (GRP_DOC_SLACK) */
    double doc_limit_s;    /* the latest planned finish a documentation may give a vehicle */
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
    double picture_age_sum;     /* s, over picture_age_n vehicle-seconds (watch_picture) */
    long picture_age_n;
    double phase_age_sum[PLN_MAX_PHASES]; /* the same by phase of the mission (pln_comms.phase) */
    long phase_age_n[PLN_MAX_PHASES];
    double lead_age_sum;        /* the leader's picture of the members, likewise */
    long lead_age_n;
    int ph_lg[PLN_MAX_VEHICLES], ph_ret[PLN_MAX_VEHICLES]; /* the leg each one's phase was found on, and if past its last area */
    long xte_n, nav_n, contact_n;
    int area_lanes[MSN_MAX_AREAS], area_done[MSN_MAX_AREAS];
    ko_set *ko; /* the plan's keep-outs, watched on the true positions */
    grp_summary sum;
    grp_frame frame;
    int event_class; /* for the next event emitted: see grp_event.object_class */
    char trouble[GRP_OUTCOME_LEN]; /* the first thing that kept the run from its plan */
};

/* In the water: launched and not yet recovered. */
static inline int grpi_in_water(grp_mode m) { return m != GRP_MODE_DONE && m != GRP_MODE_DECK; }

/* The route index the vehicle is heading for. */
static inline int grpi_route_at(const gveh *v) { return v->base + v->gs.leg; }

/* group.c */
void grpi_emit(grp_sim *g, grp_event_kind kind, int k, int other, double value, const char *fmt, ...)
    __attribute__((format(printf, 6, 7)));

/* Notes the first trouble of the run (kept for the summary's outcome line). */
void grpi_trouble(grp_sim *g, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* group_route.c */
shl_code grpi_flatten(const pln_plan *p, int k, double transit_floor_m, rwp *wp, int cap_wp, int *n_wp, rleg *lg,
                      int cap_lg, int *n_lg, shl_err *e);
double grpi_floor_at(const msn_mission *m, double x, double y);
double grpi_floor_memo_at(const msn_mission *m, floor_memo *fm, double x, double y);
void grpi_set_water(grp_sim *g, gveh *v, const msn_hydrology *h);
const msn_hydrology *grpi_water_of(const grp_sim *g, const gveh *v, int idx);
void grpi_load_window(grp_sim *g, gveh *v, int b);
shl_code grpi_adopt(grp_sim *g, int k, int orphan_new_lanes, shl_err *e);
void grpi_route_home(grp_sim *g, int k);
void grpi_fly_waypoints(grp_sim *g, int k, const grp_command_arg *a);
shl_code grpi_lose_vehicle(grp_sim *g, int j, const char *why, shl_err *e);
shl_code grpi_document_contact(grp_sim *g, int k, double x, double y, double tau, shl_err *e);

/* group_cmd.c */
int grpi_addressee(const grp_sim *g, const cmd_msg *m);
const cmd_entry *grpi_receive_cmd(cmd_entry *rx, cmd_entry *one, const com_msg *msg);
int grpi_box_put(cmd_box *b, const cmd_entry *c, int dst, int rounds, double t);
void grpi_box_pump(grp_sim *g, cmd_box *b, com_net *net, int src, double spacing, int acks);
/* Whether the post's radio reaches the group's end now: the buoy always; without it the
 * leader's radio at the surface. */
int grpi_post_reaches(const grp_sim *g);
void grpi_leader_command(grp_sim *g, const cmd_entry *c, shl_err *e, shl_code *rc);
void grpi_vehicle_command(grp_sim *g, int k, const cmd_entry *c, shl_err *e, shl_code *rc);

/* group_link.c */
void grpi_queue_msg(grp_sim *g, com_net *c, int src, int dst, int type, const void *pl, int bytes);
void grpi_step_links(grp_sim *g, shl_err *e, shl_code *rc);
void grpi_check_battery(grp_sim *g, int k, shl_err *e, shl_code *rc);
void grpi_inject(grp_sim *g, const grp_fault *f, shl_err *e, shl_code *rc);

/* group_step.c */
void grpi_step_vehicle(grp_sim *g, int k);
void grpi_update_floor(grp_sim *g, gveh *v);

#endif
