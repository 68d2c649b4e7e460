/* SPDX-License-Identifier: MIT
 * group_cmd.c — operator commands (see group.h, grp_command_args): their checks, their
 * encoding into modem packets and assembly from them, the outboxes of the post, the
 * buoy and the leader that send them on, and what a vehicle does on one (gains,
 * hold, resume, return, tele-operation, waypoints). */
#include "group_int.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define PLAN_REPEATS_CMD 3           /* a relayed group command goes out this many cycles */
#define CMD_QUEUE_SPARE 4            /* transmit-queue places commands leave to the rest */
#define WP_MAX_RANGE_M 1e5           /* a waypoint within this of the mission origin (beyond a
                                      * vehicle's endurance) */
#define WP_MAX_DEPTH_M 1000

/* ---- commands ------------------------------------------------------------------ */

/* RETURN and the kinds after it are for one vehicle; the rest for the group. */
static int for_one(int kind) { return kind >= GRP_CMD_RETURN; }

/* Where a command's order is kept: the vehicle it is for, or nv for the group. */
int grpi_addressee(const grp_sim *g, const cmd_msg *m)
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
const cmd_entry *grpi_receive_cmd(cmd_entry *rx, cmd_entry *one, const com_msg *msg)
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
int grpi_box_put(cmd_box *b, const cmd_entry *c, int dst, int rounds, double t)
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
void grpi_box_pump(grp_sim *g, cmd_box *b, com_net *net, int src, double spacing, int acks)
{
    for (int i = 0; i < b->n;) {
        cmd_entry *c = &b->c[i];
        int gone = acks && c->dst >= 0 && g->rep_cmd[c->dst] >= c->seq;
        if (!gone && g->t >= c->not_before) {
            while (c->next_part < c->parts && net->q_len[src] < COM_QUEUE - CMD_QUEUE_SPARE) {
                grpi_queue_msg(g, net, src, c->dst, MSG_CMD, &c->frag[c->next_part], c->bytes[c->next_part]);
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
        double floor = grpi_floor_at(g->m, w->x_m, w->y_m);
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
 * on (ILOS brings it back to the line), a hold here, or home round the keep-outs. */
static void end_teleop(grp_sim *g, int k)
{
    gveh *v = &g->v[k];
    if ((v->mode == GRP_MODE_AVOID ? v->mode_before_avoid : v->mode) != GRP_MODE_TELEOP)
        return;
    if (v->mode_before_teleop == GRP_MODE_RETURN) {
        grpi_route_home(g, k);
    } else if (v->mode_before_teleop == GRP_MODE_HOLD) {
        hold_here(g, v);
    } else {
        v->mode = GRP_MODE_SURVEY;
        grpi_load_window(g, v, grpi_route_at(v));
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
        grpi_emit(g, GRP_EV_COMMAND, k, a->kind, 0, "vehicle %d: new autopilot gains", k + 1);
        return;
    }
    if (mine && a->kind == GRP_CMD_WAYPOINTS) {
        if (k == 0 && !*rc)
            *rc = grpi_lose_vehicle(g, 0, "sent to the operator's waypoints", e);
        grpi_fly_waypoints(g, k, a);
        grpi_emit(g, GRP_EV_COMMAND, k, a->kind, a->n_waypoints, "vehicle %d: flying %d operator waypoints, then home", k + 1,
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
            grpi_route_home(g, k);
        break;
    case GRP_CMD_HOLD:
        if (v->mode == GRP_MODE_SURVEY || v->mode == GRP_MODE_AVOID) {
            v->hold_idx = grpi_route_at(v);
            v->mode_before_hold = v->mode;
            hold_here(g, v);
        }
        break;
    case GRP_CMD_RESUME:
        if (v->mode == GRP_MODE_HOLD) {
            v->mode = GRP_MODE_SURVEY;
            grpi_load_window(g, v, v->hold_idx);
        }
        break;
    case GRP_CMD_RETURN:
        if (mine && v->mode != GRP_MODE_RETURN) {
            if (k == 0 && !*rc)
                *rc = grpi_lose_vehicle(g, 0, "called home by the operator", e);
            grpi_route_home(g, k);
        }
        break;
    case GRP_CMD_TELEOP:
        if (mine) {
            start_teleop(v, a);
            grpi_emit(g, GRP_EV_COMMAND, k, a->kind, a->rpm, "vehicle %d under tele-operation", k + 1);
        }
        break;
    case GRP_CMD_AUTO:
        if (mine) {
            end_teleop(g, k);
            grpi_emit(g, GRP_EV_COMMAND, k, a->kind, 0, "vehicle %d back on its autopilot (%s)", k + 1, grp_mode_name(v->mode));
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
    if (!grpi_box_put(&g->post_box, &c, 0, RELAY_ROUNDS, g->t))
        return shl_fail(e, SHL_ERANGE, "command", "the post's outbox is full (%d commands still going out)", CMD_BOX);
    g->post_cmd_seq++;
    if (grpi_post_reaches(g))
        grpi_box_pump(g, &g->post_box, &g->ra, 1, 0, 0);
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
void grpi_leader_command(grp_sim *g, const cmd_entry *c, shl_err *e, shl_code *rc)
{
    grp_command_arg a;
    decode(c, &a);
    int one = for_one(a.kind);
    if (one && (a.vehicle < 0 || a.vehicle >= g->nv))
        return;
    int *last = &g->lead_seq[grpi_addressee(g, &c->frag[0])];
    if (c->seq <= *last)
        return; /* a repeat, or overtaken by a newer one to the same addressee */
    *last = c->seq;
    if (one)
        grpi_emit(g, GRP_EV_COMMAND, 0, a.kind, a.vehicle, "operator command \"%s\" for vehicle %d reached the leader",
                  grp_command_name(a.kind), a.vehicle + 1);
    else
        grpi_emit(g, GRP_EV_COMMAND, 0, a.kind, a.vehicle, "operator command \"%s\" reached the leader", grp_command_name(a.kind));
    if ((a.kind == GRP_CMD_RETURN || a.kind == GRP_CMD_WAYPOINTS) && a.vehicle > 0 && !*rc)
        *rc = grpi_lose_vehicle(g, a.vehicle,
                                a.kind == GRP_CMD_RETURN ? "called home by the operator" : "sent to the operator's waypoints", e);
    if (!one || a.vehicle == 0) {
        g->v[0].cmd_seq = g->lead_seq[g->nv];
        g->v[0].own_seq = g->lead_seq[0];
        apply_command(g, 0, &a, e, rc);
    }
    if (!one || a.vehicle != 0)
        (void)grpi_box_put(&g->lead_box, c, one ? a.vehicle : COM_BROADCAST, one ? GRP_CMD_ROUNDS : PLAN_REPEATS_CMD, g->t);
}

/* Follower k has a whole command from the leader. */
void grpi_vehicle_command(grp_sim *g, int k, const cmd_entry *c, shl_err *e, shl_code *rc)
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

