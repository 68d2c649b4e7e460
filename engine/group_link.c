/* SPDX-License-Identifier: MIT
 * group_link.c — the messages of a run (see group.h): statuses and plan changes queued
 * in each node's slot, the acoustic net and the radio stepped, what each node does with
 * what it hears (the buoy's fixes and relay, the leader's picture, the post's), the
 * battery's bingo, and the injected faults. */
#include "group_int.h"

#include "commsplan.h"

#include <math.h>
#include <string.h>

/* ---- messages -------------------------------------------------------------------- */

void grpi_queue_msg(grp_sim *g, com_net *c, int src, int dst, int type, const void *pl, int bytes)
{
    shl_err e;
    /* a full queue drops the message and counts it; the protocol repeats what matters */
    (void)com_send(c, src, dst, type, pl, bytes, g->t, &e);
}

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

/* Whether two positions are farther apart than the modem's range the plan counts on. */
static int beyond_range(const grp_sim *g, double ax, double ay, double az, double bx, double by, double bz)
{
    return sqrt(pow(ax - bx, 2) + pow(ay - by, 2) + pow(az - bz, 2)) > g->plan->comms.range_m;
}

/* Whether the leader's last word of member j puts it beyond the modem's range of the
 * leader's own estimate (what the leader knows). */
static int beyond_leader(const grp_sim *g, int j)
{
    const gveh *l = &g->v[0];
    const double *p = l->nb_pos[j];
    return isfinite(l->nb_t[j]) && beyond_range(g, p[0], p[1], p[2], l->ns.x, l->ns.y, l->ns.z);
}

static void queue_traffic(grp_sim *g)
{
    int nv = g->nv;
    double cycle = g->ac.def.slot_s * g->ac.def.n_slots;
    for (int k = 0; k < nv; k++) {
        gveh *v = &g->v[k];
        if (g->t < v->next_status || !grpi_in_water(v->mode))
            continue;
        /* once a cycle, just before the node's slot opens */
        double slot_start = floor(g->t / cycle) * cycle + k * g->ac.def.slot_s;
        if (slot_start < g->t)
            slot_start += cycle;
        v->next_status = slot_start + 0.5 * g->ac.def.slot_s;
        st_msg s = status_of(v);
        grpi_queue_msg(g, &g->ac, k, COM_BROADCAST, MSG_STATUS, &s, sizeof s);
        if (k != 0 || g->handled[0])
            continue;
        /* the leader repeats plan changes until each vehicle's status shows them; to a
         * member it last heard of beyond the modem's range, through its relay too */
        for (int j = 1; j < nv; j++)
            if (g->rev_for[j] > g->rep_rev[j] && !g->handled[j] && g->ac.q_len[0] < COM_QUEUE - 2) {
                plan_msg pm = {(int16_t)g->rev_for[j], (int8_t)j};
                grpi_queue_msg(g, &g->ac, 0, j, MSG_PLAN, &pm, sizeof pm);
                int i = cpl_relay_at(&g->plan->comms, j, g->t);
                if (i > 0 && i < nv && !g->handled[i] && beyond_leader(g, j) && g->ac.q_len[0] < COM_QUEUE - 2)
                    grpi_queue_msg(g, &g->ac, 0, i, MSG_PLAN, &pm, sizeof pm);
            }
    }
}

static int nv_rhab(const grp_sim *g) { return g->nv; }

/* What node k makes of member j's status s, sent at t_tx: directly (hop 0) or through
 * j's relay. A relayed status older than what k holds is news to no one. */
static void take_status(grp_sim *g, int k, int j, const st_msg *sp, double t_tx, int hop, shl_err *e, shl_code *rc)
{
    st_msg s = *sp;
    if (k == nv_rhab(g)) {
        relay_msg r = {s, (float)t_tx, (int8_t)j};
        grpi_queue_msg(g, &g->ra, 0, 1, MSG_RELAY, &r, sizeof r);
        return;
    }
    gveh *v = &g->v[k];
    if (hop && !(t_tx > v->nb_t[j]))
        return;
    v->nb_t[j] = t_tx;
    v->nb_pos[j][0] = s.x;
    v->nb_pos[j][1] = s.y;
    v->nb_pos[j][2] = s.z;
    v->nb_vel[j][0] = s.vn;
    v->nb_vel[j][1] = s.ve;
    v->nb_vel[j][2] = 0;
    if (j == 0) {
        v->lead_tau = s.tau;
        v->lead_t = t_tx;
        v->lead_heard = g->t;
        v->lead_fault = s.fault & (FAULT_THRUSTER | FAULT_BATTERY);
    }
    if (k == 0) {
        g->heard_any = g->t;
        g->rep_rev[j] = s.rev;
        g->rep_cmd[j] = s.cmd_seq;
        g->rep_tau[j] = s.tau;
        g->rep_t[j] = t_tx;
        if ((s.fault & (FAULT_THRUSTER | FAULT_BATTERY)) && !g->handled[j] && !*rc)
            *rc = grpi_lose_vehicle(g, j, s.fault & FAULT_THRUSTER ? "lost its thruster" : "is short of battery", e);
    }
    /* a relay sends on, in its own slot, the status of the member it relays for while
     * that member is, by the positions it holds, beyond the leader's modem range */
    if (!hop && k > 0 && j > 0 && cpl_relay_at(&g->plan->comms, j, g->t) == k && t_tx > g->hop_t[j] && isfinite(v->nb_t[0]) &&
        beyond_range(g, s.x, s.y, s.z, v->nb_pos[0][0], v->nb_pos[0][1], v->nb_pos[0][2])) {
        relay_msg r = {s, (float)t_tx, (int8_t)j};
        grpi_queue_msg(g, &g->ac, k, COM_BROADCAST, MSG_HOP, &r, sizeof r);
        g->hop_t[j] = t_tx;
        g->sum.relayed++;
    }
}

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
            grpi_queue_msg(g, &g->ac, k, j, MSG_FIX, &f, sizeof f);
            g->fix_sent[j] = g->t;
        }
    }
    take_status(g, k, j, &s, msg->t_tx, 0, e, rc);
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
            case MSG_HOP: {
                relay_msg r;
                memcpy(&r, msg.payload, sizeof r);
                if (r.vehicle >= 0 && r.vehicle < g->nv && r.vehicle != k)
                    take_status(g, k, r.vehicle, &r.st, r.t_tx, 1, e, rc);
                break;
            }
            case MSG_PLAN: {
                plan_msg pm;
                memcpy(&pm, msg.payload, sizeof pm);
                if (v && pm.vehicle != k) {
                    /* for the member this one relays for: sent on in its slot */
                    if (pm.vehicle > 0 && pm.vehicle < g->nv)
                        grpi_queue_msg(g, &g->ac, k, pm.vehicle, MSG_PLAN, &pm, sizeof pm);
                    break;
                }
                if (v && !v->own_route && pm.rev > v->plan_rev && !*rc) {
                    *rc = grpi_adopt(g, k, 1, e);
                    v->plan_rev = g->plan_rev;
                }
                break;
            }
            case MSG_CONTACT:
                if (k == 0 && !*rc) {
                    contact_msg c;
                    memcpy(&c, msg.payload, sizeof c);
                    *rc = grpi_document_contact(g, msg.src, c.x, c.y, c.tau + (g->t - msg.t_tx), e);
                }
                break;
            case MSG_CMD: {
                cmd_entry one;
                const cmd_entry *c = v && (k == 0) == (msg.src == g->nv) ? grpi_receive_cmd(&v->rx, &one, &msg) : NULL;
                if (c && k == 0)
                    grpi_leader_command(g, c, e, rc);
                else if (c)
                    grpi_vehicle_command(g, k, c, e, rc);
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
        const cmd_entry *c = msg.type == MSG_CMD ? grpi_receive_cmd(&g->buoy_rx, &one, &msg) : NULL;
        int *last = c ? &g->buoy_seq[grpi_addressee(g, &c->frag[0])] : NULL;
        if (c && c->seq > *last) {
            *last = c->seq;
            if (g->no_buoy) { /* the leader's own radio heard it: the leader takes it */
                if (!g->handled[0] && !*rc)
                    grpi_leader_command(g, c, e, rc);
            } else {
                (void)grpi_box_put(&g->buoy_box, c, 0, RELAY_ROUNDS, g->t);
            }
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

int grpi_post_reaches(const grp_sim *g)
{
    const gveh *l = &g->v[0];
    return !g->no_buoy || (grpi_in_water(l->mode) && l->s.eta[2] < 1);
}

/* Without the buoy: once each time the leader is up, its report to the post by radio,
 * every vehicle as the leader last heard it (itself as it is). */
static void report_by_radio(grp_sim *g)
{
    gveh *l = &g->v[0];
    if (!grpi_post_reaches(g)) {
        if (l->s.eta[2] > 2)
            g->reported = 0; /* dived: the next time up is a new report */
        return;
    }
    if (g->reported || g->handled[0])
        return;
    g->reported = 1;
    relay_msg own = {status_of(l), (float)g->t, 0};
    grpi_queue_msg(g, &g->ra, 0, 1, MSG_RELAY, &own, sizeof own);
    for (int j = 1; j < g->nv; j++) {
        if (!isfinite(l->nb_t[j]))
            continue;
        /* what the leader holds of it, not the vehicle's own state */
        relay_msg r;
        memset(&r, 0, sizeof r);
        r.st.x = (float)l->nb_pos[j][0];
        r.st.y = (float)l->nb_pos[j][1];
        r.st.z = (float)l->nb_pos[j][2];
        r.st.vn = (float)l->nb_vel[j][0];
        r.st.ve = (float)l->nb_vel[j][1];
        r.t_tx = (float)l->nb_t[j];
        r.vehicle = (int8_t)j;
        grpi_queue_msg(g, &g->ra, 0, 1, MSG_RELAY, &r, sizeof r);
    }
}

void grpi_step_links(grp_sim *g, shl_err *e, shl_code *rc)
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
        int silent = g->t < v->comms_until, absent = !grpi_in_water(v->mode);
        if (silent != g->ac.blackout[k])
            com_set_blackout(&g->ac, k, silent);
        if (absent != g->ac.absent[k])
            com_set_absent(&g->ac, k, absent);
    }
    pos[nv][0] = g->rhab_x;
    pos[nv][1] = g->rhab_y;
    pos[nv][2] = 0;
    surf[nv] = 1;
    queue_traffic(g);
    /* commands: the post's on the radio at once, the buoy's and the leader's in their
     * slots — the leader's once a cycle, so that the addressee's acknowledgement can
     * come back before it repeats one */
    /* without the buoy the post holds its commands until the leader is up */
    if (grpi_post_reaches(g))
        grpi_box_pump(g, &g->post_box, &g->ra, 1, 0, 0);
    grpi_box_pump(g, &g->buoy_box, &g->ac, nv, 0, 0);
    grpi_box_pump(g, &g->lead_box, &g->ac, 0, g->ac.def.slot_s * g->ac.def.n_slots, 1);
    com_step(&g->ac, g->t, (const double(*)[3])pos, surf);
    if (g->no_buoy)
        report_by_radio(g);
    double rpos[2][3] = {{g->rhab_x, g->rhab_y, 0}, {g->m->launch_x, g->m->launch_y, 0}};
    int rsurf[2] = {1, 1};
    if (g->no_buoy) {
        memcpy(rpos[0], g->v[0].s.eta, sizeof rpos[0]);
        rsurf[0] = grpi_post_reaches(g);
    }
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
void grpi_check_battery(grp_sim *g, int k, shl_err *e, shl_code *rc)
{
    gveh *v = &g->v[k];
    /* once: a vehicle already going home for its battery (an avoidance on the way puts
     * it back in AVOID for a while) is not news again every second */
    if (v->bingo || (v->mode != GRP_MODE_SURVEY && v->mode != GRP_MODE_HOLD && v->mode != GRP_MODE_AVOID &&
                     v->mode != GRP_MODE_TELEOP))
        return;
    double reserve = g->m->req.energy_reserve * g->m->fleet.endurance_wh;
    if (v->battery_wh > reserve + energy_home_wh(g, v))
        return;
    v->bingo = 1;
    v->faults |= FAULT_BATTERY;
    grpi_trouble(g, "vehicle %d went home short of battery (%.0f Wh) at %.0f s", k + 1, v->battery_wh, g->t);
    grpi_emit(g, GRP_EV_FAULT, k, GRP_FAULT_BATTERY, v->battery_wh, "vehicle %d: battery at %.0f Wh, the reserve and the way home: returning",
              k + 1, v->battery_wh);
    grpi_route_home(g, k);
    if (k == 0 && !*rc)
        *rc = grpi_lose_vehicle(g, 0, "is short of battery", e);
}

/* ---- faults ------------------------------------------------------------------- */

void grpi_inject(grp_sim *g, const grp_fault *f, shl_err *e, shl_code *rc)
{
    gveh *v = &g->v[f->vehicle];
    int k = f->vehicle;
    g->sum.faults++;
    if (v->mode == GRP_MODE_DONE) {
        grpi_emit(g, GRP_EV_FAULT, k, f->kind, 0, "%s fault on vehicle %d after its recovery: no effect", grp_fault_name(f->kind),
                  k + 1);
        return;
    }
    switch (f->kind) {
    case GRP_FAULT_THRUSTER:
        v->faults |= FAULT_THRUSTER;
        v->mode = GRP_MODE_ADRIFT;
        grpi_trouble(g, "vehicle %d lost its thruster at %.0f s", k + 1, g->t);
        grpi_emit(g, GRP_EV_FAULT, k, f->kind, 0, "vehicle %d: thruster failed, adrift", k + 1);
        break;
    case GRP_FAULT_BATTERY: {
        v->faults |= FAULT_BATTERY;
        v->bingo = 1;
        grpi_trouble(g, "vehicle %d's battery fell short at %.0f s", k + 1, g->t);
        double keep = energy_home_wh(g, v) + g->m->req.energy_reserve * g->m->fleet.endurance_wh;
        if (keep < v->battery_wh)
            v->battery_wh = keep;
        grpi_emit(g, GRP_EV_FAULT, k, f->kind, v->battery_wh, "vehicle %d: battery down to %.0f Wh, returning", k + 1,
                  v->battery_wh);
        grpi_route_home(g, k);
        break;
    }
    case GRP_FAULT_COMMS:
        v->faults |= FAULT_COMMS;
        v->comms_until = g->t + g->d.comms_fault_s;
        grpi_emit(g, GRP_EV_FAULT, k, f->kind, g->d.comms_fault_s, "vehicle %d: modem silent for %.0f s", k + 1,
                  g->d.comms_fault_s);
        break;
    case GRP_FAULT_NAV:
        v->faults |= FAULT_NAV;
        grpi_emit(g, GRP_EV_FAULT, k, f->kind, 0, "vehicle %d: DVL lost bottom lock, dead reckoning on water-track", k + 1);
        break;
    }
    /* the leader knows its own fault at once; the others' it hears */
    if (k == 0 && (f->kind == GRP_FAULT_THRUSTER || f->kind == GRP_FAULT_BATTERY) && !*rc)
        *rc = grpi_lose_vehicle(g, 0, f->kind == GRP_FAULT_THRUSTER ? "lost its thruster" : "is short of battery", e);
    if (g->d.comms_off && k != 0 && (f->kind == GRP_FAULT_THRUSTER || f->kind == GRP_FAULT_BATTERY))
        grpi_emit(g, GRP_EV_REPLAN, k, -1, 0, "no link to tell the leader: vehicle %d's lanes stay unflown", k + 1);
}

