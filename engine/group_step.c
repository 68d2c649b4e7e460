/* SPDX-License-Identifier: MIT
 * group_step.c — one vehicle, one step (see group.h): guidance along its route and its
 * place in the formation, the threat identifier and the emergency, the autopilot or
 * the operator's tele-operation, the 6-DOF model and the energy it draws, the
 * navigation estimate, the side-scan and the camera, lanes and areas done. */
#include "group_int.h"

#include <math.h>
#include <string.h>

#define SLIDE_AT (GDN_MAX_WP - 64)   /* window index at which the window moves on */
#define NB_MAX_AGE_S 60              /* older news of a neighbour is not extrapolated */
#define CAMERA_MAX_ALT_M 6           /* the camera sees the floor from below this */
#define BELIEF_EVERY 10              /* steps between paintings of the believed map */
#define FLS_RANGE_M 40               /* the obstacle-avoidance sonar sees a vehicle within this */
#define FLS_HALF_ANGLE (M_PI / 3)    /* … of the bow (±60°) */
#define FLS_NEAR_M 8                 /* … and all round this close (the hull's own echo) */

/* ---- one vehicle, one step ---------------------------------------------------------- */

/* Under tele-operation, or in an emergency that interrupted it. */
static int manual(const gveh *v)
{
    return v->mode == GRP_MODE_TELEOP || (v->mode == GRP_MODE_AVOID && v->mode_before_avoid == GRP_MODE_TELEOP);
}

/* Plan progress: plan time at the vehicle's place between the waypoints it flies. The
 * segment's length is kept while its ends are the same, bit for bit (one hypot per
 * segment, not per step). */
static double progress(gveh *v)
{
    int i = grpi_route_at(v);
    if (i <= 0 || i >= v->n_wp)
        return v->wp[i <= 0 ? 0 : v->n_wp - 1].t;
    const rwp *a = &v->wp[i - 1], *b = &v->wp[i];
    double ends[4] = {a->x, a->y, b->x, b->y};
    if (!v->prog_known || memcmp(ends, v->prog_ends, sizeof ends)) {
        v->prog_len_m = hypot(b->x - a->x, b->y - a->y);
        memcpy(v->prog_ends, ends, sizeof ends);
        v->prog_known = 1;
    }
    double len = v->prog_len_m;
    double f = len > 0 ? 1 - v->gs.along_remaining_m / len : 1;
    f = f < 0 ? 0 : f > 1 ? 1 : f;
    return a->t + f * (b->t - a->t);
}

static void vehicle_done(grp_sim *g, int k)
{
    gveh *v = &g->v[k];
    v->mode = GRP_MODE_DONE;
    grpi_emit(g, GRP_EV_RECOVERED, k, 0, v->energy_wh, "vehicle %d recovered after %.1f km, %.0f Wh", k + 1,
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
        grpi_emit(g, GRP_EV_LANE_DONE, k, l->area, 0, "lane in %s done", g->m->areas[l->area].name);
        if (++g->area_done[l->area] == g->area_lanes[l->area])
            grpi_emit(g, GRP_EV_AREA_DONE, k, l->area, 0, "area %s swept", g->m->areas[l->area].name);
    }
}

/* cp, sp: cos and sin of the true heading s->eta[5], computed once for the step. */
static void sense(grp_sim *g, int k, double ds, double alt, double cp, double sp)
{
    gveh *v = &g->v[k];
    const veh_state *s = &v->s;
    int idx = grpi_route_at(v);
    const rleg *l = &v->lg[v->wp[idx < v->n_wp ? idx : v->n_wp - 1].lg];
    v->swath_m = 0;
    if (g->sidescan && alt >= g->sonar.alt_min_m && alt <= g->sonar.alt_max_m && v->mode != GRP_MODE_RETURN) {
        if (l->area >= 0 && l->kind != PLN_DOCUMENT) {
            sns_map_mark_memo(&g->map[l->area], &v->swath_memo, s->eta[0], s->eta[1], cp, sp,
                              0.5 * g->m->req.nadir_gap_m, g->m->req.range_m);
            /* where the operator believes it saw: the same swath at the estimate (every
             * BELIEF_EVERY steps: a few cm apart, far below a cell) */
            if (g->sum.steps % BELIEF_EVERY == 0) {
                double pb = s->eta[5] + v->ns.psi_err;
                sns_map_mark_memo(&g->bmap[l->area], &v->belief_memo, v->ns.x, v->ns.y, cos(pb), sin(pb),
                                  0.5 * g->m->req.nadir_gap_m, g->m->req.range_m);
            }
            v->swath_m = g->m->req.range_m;
        }
        sns_contact c[8];
        int nc = sns_sonar_step_cs(&g->sonar, k, s->eta[0], s->eta[1], cp, sp, alt, ds, v->ns.x - s->eta[0],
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
            grpi_emit(g, GRP_EV_DETECTION, k, c[i].object, err, "contact at (%.0f, %.0f)", c[i].x_est, c[i].y_est);
            if (g->m->req.document_contacts && !g->d.comms_off) {
                contact_msg cm = {(float)c[i].x_est, (float)c[i].y_est, (float)v->tau};
                if (k == 0) {
                    shl_err e;
                    (void)grpi_document_contact(g, 0, c[i].x_est, c[i].y_est, v->tau, &e);
                } else {
                    grpi_queue_msg(g, &g->ac, k, 0, MSG_CONTACT, &cm, sizeof cm);
                }
            }
        }
    }
    if (l->kind == PLN_DOCUMENT)
        g->sum.documentation_s += g->d.dt_s;
    /* the camera over a documentation pattern */
    if (l->kind == PLN_DOCUMENT && alt > 0 && alt < CAMERA_MAX_ALT_M) {
        double ha = alt * tan(0.5 * g->m->req.camera_fov_deg[1] * M_PI / 180);
        double hc = alt * tan(0.5 * g->m->req.camera_fov_deg[0] * M_PI / 180);
        for (int i = 0; i < g->sonar.n_objects; i++) {
            if (!g->found[i] || g->documented[i])
                continue;
            double dx = g->sonar.obj[i].x - s->eta[0], dy = g->sonar.obj[i].y - s->eta[1];
            double along = cp * dx + sp * dy, across = -sp * dx + cp * dy;
            if (fabs(along) <= ha && fabs(across) <= hc) {
                g->documented[i] = 1;
                g->sum.contacts_documented++;
                g->event_class = g->sonar.obj[i].cls;
                grpi_emit(g, GRP_EV_DOCUMENTED, k, i, alt, "object documented from %.1f m", alt);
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
    int idx = grpi_route_at(v);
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

/* The obstacle-avoidance sonar: a neighbour within FLS_RANGE_M and FLS_HALF_ANGLE of the
 * bow is seen where it is relative to the vehicle (placed in the vehicle's own
 * estimated frame, as the reported ones are), moving as it moves. Without it the
 * identifier knew neighbours only from their acoustic statuses — up to a cycle (12 s
 * for two vehicles) old and extrapolated straight while they turn, tens of metres off
 * at the distances that matter (issue 23: two vehicles documenting and surveying at
 * one depth met at 1.8 m with the identifier reading 9 m as "medium"). */
static int seen_ahead(const grp_sim *g, const gveh *v, int j, double pos[3], double vel[3])
{
    const gveh *o = &g->v[j];
    if (!grpi_in_water(o->mode))
        return 0;
    double r[3] = {o->s.eta[0] - v->s.eta[0], o->s.eta[1] - v->s.eta[1], o->s.eta[2] - v->s.eta[2]};
    double d = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    if (!(d <= FLS_RANGE_M))
        return 0;
    double bearing = ctl_wrap(atan2(r[1], r[0]) - v->s.eta[5]);
    if (fabs(bearing) > FLS_HALF_ANGLE && d > FLS_NEAR_M)
        return 0;
    double po = o->s.eta[5], u = o->s.nu[0];
    pos[0] = v->ns.x + r[0];
    pos[1] = v->ns.y + r[1];
    pos[2] = v->ns.z + r[2];
    vel[0] = u * cos(po);
    vel[1] = u * sin(po);
    vel[2] = 0;
    return 1;
}

/* The floor emergency hands a vehicle back to its operator only GRP_MIN_ALTITUDE_M
 * above the floor, the altitude the autopilot itself keeps: handed back lower, while
 * still pitched up and the threat falling off, the operator's hard dive comes from an
 * altitude the planes cannot arrest it within once the fins have swung (a cycle that
 * wins lower each time until it touches). */
static int low(const gveh *v)
{
    double alt = v->en.def.floor_m - v->s.eta[2];
    return v->en.def.floor_m > 0 && alt < GRP_MIN_ALTITUDE_M;
}

/* The level below which the emergency hands the vehicle back: from the floor, below
 * high; from a neighbour, below medium — the route it goes back to may lead through the
 * neighbour again (a formation turn flown on estimates a few metres apart: issue 23,
 * three-areas seed 23, two vehicles in and out of avoidance for 60 s until 1.80 m). */
static thr_level exit_level(const gveh *v)
{
    const thr_object *w = v->ts.worst >= 0 ? &v->ts.obj[v->ts.worst] : NULL;
    return w && w->source == THR_NEIGHBOUR ? THR_MEDIUM : THR_HIGH;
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
            if (j == k)
                continue;
            if (seen_ahead(g, v, j, nb[n], nbv[n])) {
                n++;
                continue;
            }
            if (!(age <= NB_MAX_AGE_S))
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
                grpi_emit(g, GRP_EV_THREAT, k, v->ts.level, v->ts.level_value, "threat %s", thr_level_name(v->ts.level));
            else if (w->source == THR_FLOOR)
                grpi_emit(g, GRP_EV_THREAT, k, v->ts.level, v->ts.level_value, "threat %s: the sea floor %.1f m below",
                          thr_level_name(v->ts.level), w->distance_m);
            else
                grpi_emit(g, GRP_EV_THREAT, k, v->ts.level, v->ts.level_value, "threat %s: a vehicle %.1f m away, closing at %.2f m/s",
                          thr_level_name(v->ts.level), w->distance_m, w->closing_mps);
        }
        if ((v->mode == GRP_MODE_SURVEY || v->mode == GRP_MODE_RETURN || v->mode == GRP_MODE_TELEOP) &&
            v->ts.level == THR_CRITICAL) {
            v->mode_before_avoid = v->mode;
            v->mode = GRP_MODE_AVOID;
        } else if (v->mode == GRP_MODE_AVOID && v->ts.level < exit_level(v) && !(manual(v) && low(v))) {
            v->mode = v->mode_before_avoid;
            grpi_load_window(g, v, grpi_route_at(v));
        }
    }
    if (v->mode == GRP_MODE_AVOID)
        thr_emergency(&v->ts, me, 0.6 * g->m->fleet.cruise_speed_mps, 2.0, sp);
}

/* The sea floor the vehicle goes by, once a second: under it (what its altimeter
 * reads: the floor model at the true position) and, from the chart at its estimated
 * position, along its heading for GRP_FLOOR_LOOKAHEAD_S at cruise — the shallowest of
 * them bounds its depth set point (floor_guard). */
void grpi_update_floor(grp_sim *g, gveh *v)
{
    double here = grpi_floor_memo_at(g->m, &v->floor_memo[0], v->s.eta[0], v->s.eta[1]);
    v->en.def.floor_m = here;
    double shallowest = here;
    double psi = v->s.eta[5] + v->ns.psi_err, reach = g->m->fleet.cruise_speed_mps * GRP_FLOOR_LOOKAHEAD_S;
    for (int i = 1; i <= 3; i++) {
        double d = reach * i / 3;
        double f = grpi_floor_memo_at(g->m, &v->floor_memo[i], v->ns.x + d * cos(psi), v->ns.y + d * sin(psi));
        if (f > 0 && (shallowest <= 0 || f < shallowest))
            shallowest = f;
    }
    v->floor_min_m = shallowest;
}

/* The depth autopilot over the floor: no set point closer than GRP_MIN_ALTITUDE_M to
 * the shallowest floor here and ahead. The route's depths come from the plan's flat
 * water depths (an area's, the transit's), while the floor between an area and the
 * transit water slopes (grpi_floor_at): a documentation pattern or a leg off the
 * areas planned at the transit depth less its clearance can lie below that slope. */
static void floor_guard(const gveh *v, ctl_setpoint *sp)
{
    if (!(v->floor_min_m > 0))
        return;
    if (sp->vertical == CTL_ALTITUDE) {
        if (!(sp->altitude_m >= GRP_MIN_ALTITUDE_M))
            sp->altitude_m = GRP_MIN_ALTITUDE_M;
        return;
    }
    double deepest = fmax(v->floor_min_m - GRP_MIN_ALTITUDE_M, 0.5 * v->floor_min_m);
    if (!(sp->depth_m <= deepest))
        sp->depth_m = deepest;
}

/* A scheduled GNSS surfacing (a GDN_SURFACE point of the route: group_route.c): its
 * time counted while guidance works it, and one gnss_fix event as the vehicle leaves
 * it — the fixes themselves are the ones any vehicle at the surface takes, one a
 * second (grpi_step_vehicle). */
static void watch_surfacing(grp_sim *g, int k, int phase_before)
{
    gveh *v = &g->v[k];
    if (v->gs.phase == GDN_SURFACING)
        g->sum.gnss_surfacing_s += g->d.dt_s;
    if (phase_before != GDN_SURFACING || v->gs.phase == GDN_SURFACING)
        return;
    g->sum.gnss_surfacings++;
    double sigma = sqrt(v->ns.P);
    grpi_emit(g, GRP_EV_GNSS_FIX, k, 0, sigma, "vehicle %d: GNSS fix at the surface, position to %.1f m (1σ)", k + 1,
              sigma);
}

/* Guidance along the route: the set point, or 0 when the vehicle has just finished. */
static int guide(grp_sim *g, int k, ctl_setpoint *sp)
{
    gveh *v = &g->v[k];
    int before = grpi_route_at(v), done_before = v->gs.legs_done, phase_before = v->gs.phase;
    gdn_step(&v->gd, &v->gs, v->ns.x, v->ns.y, v->s.eta[5] + v->ns.psi_err, v->ns.z, g->d.dt_s, sp);
    if (v->mode != GRP_MODE_HOLD && v->gs.legs_done > done_before)
        reached(g, k, before);
    watch_surfacing(g, k, phase_before);
    if (v->gs.phase == GDN_SURFACING && sp->vertical == CTL_DEPTH)
        sp->depth_m = fmax(sp->depth_m, GRP_FIX_DEPTH_M);
    if (v->mode != GRP_MODE_HOLD && v->gs.phase == GDN_DONE && v->base + v->gd.n == v->n_wp) {
        vehicle_done(g, k);
        return 0;
    }
    if (v->mode != GRP_MODE_HOLD && v->gs.leg >= SLIDE_AT && v->base + v->gd.n < v->n_wp &&
        v->gs.phase != GDN_SURFACING) /* a reload would start the surfacing over */
        grpi_load_window(g, v, grpi_route_at(v));
    if (v->mode != GRP_MODE_HOLD)
        grpi_set_water(g, v, grpi_water_of(g, v, grpi_route_at(v)));
    v->tau = v->mode == GRP_MODE_SURVEY ? progress(v) : v->tau;
    set_speed(g, v, k, sp);
    return 1;
}

/* A state change, with hysteresis: in when the true position comes within the
 * zone's clearance less KO_GUIDANCE_M, out GRP_KEEPOUT_EXIT_M beyond that. */
/* A requested rpm (from the speed loop) that the shaft cannot give is news once, not
 * every step: the raw veh_thrust_short state must hold for THRUST_HOLD_S before the
 * reported state changes, either way (a spin-up after a speed step is no event). */
#define THRUST_HOLD_S 10.0

static void watch_thrust(grp_sim *g, gveh *v, int k)
{
    int raw = v->mode != GRP_MODE_ADRIFT && veh_thrust_short(g->vm, &v->cmd, &v->s);
    double t = v->s.t_s;
    if (raw == v->thrust_short) {
        v->thrust_flip_t = -1;
        return;
    }
    if (v->thrust_flip_t < 0)
        v->thrust_flip_t = t;
    if (t - v->thrust_flip_t < THRUST_HOLD_S)
        return;
    v->thrust_short = raw;
    v->thrust_flip_t = -1;
    double rpm = fabs(v->s.omega_radps) * 60 / (2 * M_PI);
    if (raw)
        grpi_emit(g, GRP_EV_THRUST_SHORT, k, 1, rpm, "vehicle %d: %.0f rpm asked, the shaft gives %.0f rpm",
                  k + 1, fabs(v->cmd.rpm), rpm);
    else
        grpi_emit(g, GRP_EV_THRUST_SHORT, k, 0, rpm, "vehicle %d: the shaft follows its rpm again", k + 1);
}

static void watch_keepouts(grp_sim *g, gveh *v, int k)
{
    double x = v->s.eta[0], y = v->s.eta[1];
    if (v->keepout >= 0) {
        const ko_zone *z = &g->ko->z[v->keepout];
        g->sum.keepout_s += g->d.dt_s;
        if (ko_zone_distance(g->ko, v->keepout, x, y) >= z->clearance_m - KO_GUIDANCE_M + GRP_KEEPOUT_EXIT_M) {
            grpi_emit(g, GRP_EV_KEEPOUT_EXIT, k, v->keepout, v->s.eta[2], "vehicle %d left %.60s", k + 1, z->name);
            v->keepout = -1;
        }
        return;
    }
    int zk = ko_point_zone(g->ko, x, y, -KO_GUIDANCE_M);
    if (zk >= 0) {
        v->keepout = zk;
        g->sum.keepout_entries++;
        grpi_emit(g, GRP_EV_KEEPOUT, k, zk, v->s.eta[2], "vehicle %d inside %.60s at %.0f m depth", k + 1,
                  g->ko->z[zk].name, v->s.eta[2]);
    }
}

void grpi_step_vehicle(grp_sim *g, int k)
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
        if (!manual(v))
            floor_guard(v, &sp);
        if (v->keepout >= 0) {
            /* inside a keep-out: straight out, whatever the route says (the route is
             * clear of it; drift, a current or an avoidance put the vehicle here) */
            double ux, uy;
            ko_zone_away(g->ko, v->keepout, v->s.eta[0], v->s.eta[1], &ux, &uy);
            sp.heading_rad = atan2(uy, ux);
        }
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
    double dx = v->s.eta[0] - x0, dy = v->s.eta[1] - y0, ds = sqrt(dx * dx + dy * dy); /* a step's metres */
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
        grpi_emit(g, GRP_EV_FAULT, k, GRP_FAULT_BATTERY, 0, "vehicle %d: battery empty, adrift", k + 1);
        grpi_trouble(g, "vehicle %d ran its battery flat at %.0f s", k + 1, g->t);
    }
    /* the heading's cos and sin, once for the step: the water velocity over the ground,
     * the DVL's body axes, the swath and the sonar's abeam test all take them */
    double alt = v->en.def.floor_m - v->s.eta[2], psi = v->s.eta[5], cpsi = cos(psi), spsi = sin(psi);
    double wn = cpsi * nu_r[0] - spsi * nu_r[1], we = spsi * nu_r[0] + cpsi * nu_r[1];
    nav_predict_cs(&g->d.nav, &v->ns, (v->s.eta[0] - x0) / dt, (v->s.eta[1] - y0) / dt, wn, we, psi, cpsi, spsi,
                   (v->faults & FAULT_NAV) ? INFINITY : alt, v->s.eta[2], dt);
    int at_surface = v->s.eta[2] < GDN_SURFACE_DEPTH_M;
    if (at_surface && v->ns.t - v->ns.last_fix_t >= 1)
        nav_fix(&g->d.nav, &v->ns, v->s.eta[0], v->s.eta[1], g->d.nav.gnss_sigma_m);
    double ne = nav_error(&v->ns, v->s.eta[0], v->s.eta[1]);
    g->nav_sq += ne * ne;
    g->nav_n++;
    g->sum.nav_error_max_m = fmax(g->sum.nav_error_max_m, ne);
    int surfaced = v->surfaced ? v->s.eta[2] < GRP_DIVE_M : v->s.eta[2] < GRP_SURFACE_M;
    if (surfaced != v->surfaced) {
        v->surfaced = surfaced;
        grpi_emit(g, surfaced ? GRP_EV_SURFACE : GRP_EV_DIVE, k, 0, v->s.eta[2], surfaced ? "at the surface" : "dived");
    }
    /* a vehicle adrift resting on the floor is not news every time the floor under it
     * changes */
    int touching = (v->s.events & VEH_EV_BOTTOM) != 0 && v->mode != GRP_MODE_ADRIFT;
    if (touching && !v->on_floor) { /* one contact per touch-down, not per step on it */
        g->sum.floor_contacts++;
        grpi_emit(g, GRP_EV_FLOOR_CONTACT, k, 0, v->s.eta[2], "touched the sea floor at %.1f m", v->s.eta[2]);
        grpi_trouble(g, "vehicle %d touched the sea floor at %.1f m at %.0f s", k + 1, v->s.eta[2], g->t);
        v->on_floor = 1;
    } else if (v->on_floor && !touching && alt - g->vm->radius_m > GRP_FLOOR_CLEAR_M) {
        v->on_floor = 0; /* clear of it again: the next touch is a new contact */
    }
    watch_keepouts(g, v, k);
    watch_thrust(g, v, k);
    if (v->mode != GRP_MODE_ADRIFT)
        sense(g, k, ds, alt, cpsi, spsi);
    if (v->mode == GRP_MODE_SURVEY && v->gd.wp[v->gs.leg].action == GDN_LANE && v->gs.phase == GDN_TRANSIT) {
        g->xte_sq += v->gs.cross_track_m * v->gs.cross_track_m;
        g->xte_n++;
        g->sum.lane_xte_max_m = fmax(g->sum.lane_xte_max_m, fabs(v->gs.cross_track_m));
    }
}

