/* SPDX-License-Identifier: MIT
 * group.c — group execution (see group.h): setting up a run (objects, coverage maps,
 * each vehicle at the launch point), the run loop that steps the group, events, names,
 * telemetry frames and the run's figures. Around it: the routes and the leader's plan
 * changes (documentation, lost vehicles) in group_route.c, operator commands in
 * group_cmd.c, the acoustic net with the RHAB buoy, the radio to the operator post,
 * battery and faults in group_link.c, one vehicle's step (6-DOF model, autopilot,
 * guidance, navigation estimate, side-scan and camera, threat) in group_step.c; what
 * they share is in group_int.h. */
#include "group_int.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rng.h"

#define MAX_MAP_BYTES (512L << 20) /* all coverage maps together */
#define RECOVERY_SPACING_M 25        /* recovery stations this far apart */

static const char *const EVENT_NAMES[GRP_EV_COUNT] = {
    "detection", "documented", "comm_loss", "comm_restore", "threat", "surface", "dive", "lane_done",
    "area_done", "fault", "replan", "collision", "floor_contact", "command", "recovered", "finished",
    "keepout", "keepout_exit", "thrust_short", "gnss_fix"};
static const char *const MODE_NAMES[] = {"survey", "hold", "return", "adrift", "avoid", "done", "deck", "teleop"};
static const char *const FAULT_NAMES[] = {"thruster", "comms", "nav", "battery"};
static const char *const CMD_NAMES[] = {"abort", "hold", "resume", "return", "gains", "teleop", "auto", "waypoints"};

const char *grp_event_name(grp_event_kind k) { return k >= 0 && k < GRP_EV_COUNT ? EVENT_NAMES[k] : "?"; }
const char *grp_mode_name(grp_mode m) { return m >= 0 && m <= GRP_MODE_TELEOP ? MODE_NAMES[m] : "?"; }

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
    d.false_per_km2 = PLN_FALSE_ALARMS_PER_KM2; /* what the planner budgets documentation for */
    d.nav = nav_def_default();
    d.nav.seed = seed;
    d.acoustic_fix_s = NAV_USBL_FIX_S;
    d.acoustic = com_def_acoustic();
    d.acoustic.slot_s = COM_SLOT_S;
    d.radio = com_def_radio();
    d.comm_timeout_s = 120;
    d.threat = thr_def_default();
    /* below the camera's 3 m documentation altitude, which is flown on purpose */
    d.threat.floor_clearance_m = 1.0;
    d.comms_fault_s = 900;
    d.launch_interval_s = 60;
    return d;
}

static const char *const SITUATION_NAMES[] = {"none", "lane", "formation turn", "transit", "documentation",
                                                "return", "launch", "avoidance", "other"};

const char *grp_situation_name(grp_situation s)
{
    return s >= GRP_SIT_NONE && s <= GRP_SIT_OTHER ? SITUATION_NAMES[s] : "?";
}

void grpi_trouble(grp_sim *g, const char *fmt, ...)
{
    if (g->trouble[0])
        return; /* the first cause, not its consequences */
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(g->trouble, sizeof g->trouble, fmt, ap);
    va_end(ap);
}

void grpi_emit(grp_sim *g, grp_event_kind kind, int k, int other, double value, const char *fmt, ...)
{
    if (kind >= 0 && kind < GRP_EV_COUNT)
        g->sum.events[kind]++;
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
    g->bmap_buf = malloc((size_t)(total > 0 ? total : 1));
    if (!g->map_buf || !g->bmap_buf)
        return shl_fail(e, SHL_ENOMEM, "group", "out of memory for the coverage maps");
    long off = 0;
    for (int a = 0; a < m->n_areas; a++) {
        sns_map_init(&g->map[a], &m->areas[a].poly, cell[a], g->map_buf + off);
        sns_map_init(&g->bmap[a], &m->areas[a].poly, cell[a], g->bmap_buf + off);
        off += sns_map_bytes(&m->areas[a].poly, cell[a]);
    }
    /* the lane spacing's margin of the tightest area */
    double margin = INFINITY;
    for (int i = 0; i < p->n_areas; i++)
        if (p->areas[i].line_spacing_m > 0)
            margin = fmin(margin, 0.5 * (p->sweep_width_m - p->areas[i].line_spacing_m));
    g->sum.coverage_margin_m = isfinite(margin) ? fmax(margin, 0) : NAN;
    return SHL_OK;
}

void grp_destroy(grp_sim *g)
{
    if (!g)
        return;
    free(g->plan);
    free(g->plan_spare);
    free(g->wp_pool);
    free(g->tmp_wp);
    free(g->lg_pool);
    free(g->tmp_lg);
    free(g->map_buf);
    free(g->bmap_buf);
    free(g->ko);
    free(g);
}

static shl_code init_vehicle(grp_sim *g, int k, shl_err *e)
{
    gveh *v = &g->v[k];
    int nv = g->nv;
    shl_code rc = grpi_flatten(g->plan, k, g->m->transit.depth_m, v->wp, v->cap_wp, &v->n_wp, v->lg, v->cap_lg, &v->n_lg, e);
    if (rc)
        return rc;
    if (v->n_wp < 2)
        return shl_fail(e, SHL_EINVAL, "plan", "vehicle %d has fewer than two waypoints", k + 1);
    for (int i = 0; i < v->n_wp; i++)
        g->sum.gnss_surfacings_planned += v->wp[i].surface;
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
    grpi_load_window(g, v, 1);
    /* from the start position, not from the first waypoint */
    v->gs.leg = 0;
    v->gs.started = 0;
    nav_def nd = g->d.nav;
    nd.seed = g->d.nav.seed * 0x9e3779b97f4a7c15ULL + (uint64_t)k + 1;
    if ((rc = nav_init(&v->ns, &nd, v->s.eta[0], v->s.eta[1], v->s.eta[2], e)))
        return rc;
    v->water = NULL;
    grpi_set_water(g, v, grpi_water_of(g, v, 1));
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
    v->keepout = -1;
    v->thrust_flip_t = -1;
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
    /* the floor is rated once a THREAT_PERIOD_S on a sink the operator's hard dive keeps
     * growing, so the rated sink is up to a period old and the emergency acts up to a
     * period after the rating (two periods); then the stern plane swings from the
     * operator's stop to the other before it pulls up (the fin reversal) */
    if (!(g->d.threat.floor_lead_s > 0))
        g->d.threat.floor_lead_s = 2 * THREAT_PERIOD_S + veh_drive_reversal_s(vm, VEH_STERN);
    /* a neighbour is rated on the same period from statuses and the sonar's view, and
     * avoided by turning and by moving off its depth: the slower of rudder and stern */
    if (!(g->d.threat.neighbour_lead_s > 0))
        g->d.threat.neighbour_lead_s =
            2 * THREAT_PERIOD_S + fmax(veh_drive_reversal_s(vm, VEH_RUDDER), veh_drive_reversal_s(vm, VEH_STERN));
    g->nv = nv;
    g->plan = malloc(sizeof *g->plan);
    /* a vehicle's route can grow by a lost vehicle's share or documentation patterns */
    g->cap_wp = p->n_points + 8192 < PLN_MAX_POINTS ? p->n_points + 8192 : PLN_MAX_POINTS;
    g->cap_lg = p->n_legs + 1024 < PLN_MAX_LEGS ? p->n_legs + 1024 : PLN_MAX_LEGS;
    g->wp_pool = malloc(sizeof(rwp) * (size_t)g->cap_wp * (size_t)nv);
    g->tmp_wp = malloc(sizeof(rwp) * (size_t)g->cap_wp);
    g->lg_pool = malloc(sizeof(rleg) * (size_t)g->cap_lg * (size_t)nv);
    g->tmp_lg = malloc(sizeof(rleg) * (size_t)g->cap_lg);
    g->ko = malloc(sizeof *g->ko);
    g->plan_spare = m->req.document_contacts ? malloc(sizeof *g->plan_spare) : NULL;
    if (!g->plan || !g->wp_pool || !g->tmp_wp || !g->lg_pool || !g->tmp_lg || !g->ko ||
        (m->req.document_contacts && !g->plan_spare)) {
        grp_destroy(g);
        shl_fail(e, SHL_ENOMEM, "group", "out of memory for the routes");
        return NULL;
    }
    memcpy(g->plan, p, sizeof *p);
    if (ko_build(m, p->clearance_m, vm->def.length_m, g->ko, e)) {
        grp_destroy(g);
        return NULL;
    }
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
    g->no_buoy = !m->fleet.buoy;
    if (g->no_buoy)
        com_set_absent(&g->ac, nv, 1); /* no buoy: its node is out of the acoustic net */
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
        g->hop_t[k] = -INFINITY;
        g->ph_lg[k] = -1;
    }
    g->rhab_x = m->launch_x;
    g->rhab_y = m->launch_y;
    for (int k = 0; k < nv; k++)
        g->fix_sent[k] = -INFINITY;
    /* the fix schedule's surfacings are not in the plan's duration (plan.h) */
    g->t_max = d->max_time_factor * (p->duration_s + p->nav.surfacing_s) + 600;
    g->doc_limit_s = (1 + GRP_DOC_SLACK) * p->duration_s;
    if (m->req.max_duration_h > 0)
        g->doc_limit_s = fmin(g->doc_limit_s, m->req.max_duration_h * 3600);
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
    g->sum.nav_error_planned_m = p->nav.predicted_rms_m;
    return g;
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
        int flying = grpi_in_water(v->mode);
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
            if (!grpi_in_water(v->mode) || !grpi_in_water(g->v[j].mode)) {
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
        if (!grpi_in_water(v->mode))
            continue;
        double heard = k == 0 ? (g->nv > 1 ? g->heard_any : g->t) : v->lead_heard;
        int ok = !g->d.comms_off && g->t - heard <= g->d.comm_timeout_s;
        if (g->d.comms_off && g->nv == 1)
            ok = 1;
        if (ok != v->comm_ok) {
            v->comm_ok = ok;
            grpi_emit(g, ok ? GRP_EV_COMM_RESTORE : GRP_EV_COMM_LOSS, k, 0, g->t - heard,
                      ok ? "link to the %s restored" : "no news of the %s for %.0f s: flying its last orders",
                      k == 0 ? "group" : "leader", g->t - heard);
        }
        if (!ok && k != 0 && g->formation && v->mode == GRP_MODE_SURVEY)
            g->sum.fallback_s[k] += g->d.dt_s;
    }
}

/* What vehicle k is doing now, for the closest approach's line. */
static grp_situation situation_of(const grp_sim *g, int k)
{
    const gveh *v = &g->v[k];
    if (v->mode == GRP_MODE_AVOID)
        return GRP_SIT_AVOID;
    if (v->mode == GRP_MODE_RETURN)
        return GRP_SIT_RETURN;
    if (v->mode != GRP_MODE_SURVEY)
        return GRP_SIT_OTHER;
    int idx = grpi_route_at(v);
    const rleg *l = &v->lg[v->wp[idx < v->n_wp ? idx : v->n_wp - 1].lg];
    if (l->kind == PLN_LANE)
        return GRP_SIT_LANE;
    if (l->kind == PLN_TURN)
        return GRP_SIT_TURN;
    if (l->kind == PLN_DOCUMENT)
        return GRP_SIT_DOCUMENT;
    return g->t - v->launch_t < 600 ? GRP_SIT_LAUNCH : GRP_SIT_TRANSIT;
}

static void check_separation(grp_sim *g)
{
    int nv = g->nv;
    for (int i = 0; i < nv; i++)
        for (int j = i + 1; j < nv; j++) {
            if (!grpi_in_water(g->v[i].mode) || !grpi_in_water(g->v[j].mode))
                continue;
            const double *a = g->v[i].s.eta, *b = g->v[j].s.eta;
            double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
            double d2 = dx * dx + dy * dy + dz * dz;
            /* both tests below ask dd < T: a d2 above T² by 1e-9 (a million times the
             * rounding of the squares and of sqrt) has dd ≥ T, and its sqrt is skipped */
            double T = fmax(g->sum.min_separation_m, GRP_COLLISION_M);
            if (d2 >= T * T * (1 + 1e-9))
                continue;
            double dd = sqrt(d2);
            if (dd < g->sum.min_separation_m) {
                g->sum.min_separation_m = dd;
                g->sum.min_separation_t_s = g->t;
                g->sum.min_separation_pair[0] = i;
                g->sum.min_separation_pair[1] = j;
                g->sum.min_separation_situation[0] = situation_of(g, i);
                g->sum.min_separation_situation[1] = situation_of(g, j);
            }
            if (dd < GRP_COLLISION_M && !g->close[i][j]) {
                g->close[i][j] = 1; /* one collision per pair that met */
                g->sum.collisions++;
                grpi_emit(g, GRP_EV_COLLISION, i, j, dd, "vehicles %d and %d within %.1f m", i + 1, j + 1, dd);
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

/* The age of the post's picture of each vehicle in the water that it has heard from,
 * once a second: what the plan's comms.picture_age_s predicts (commsplan.h). */
/* The phase of the mission vehicle k is in, numbered as the plan's comms.phase: the
 * area of the leg it flies, else the return once no area's leg is left ahead of it,
 * else the transit (out, or between areas). */
static int phase_of(grp_sim *g, int k)
{
    const gveh *v = &g->v[k];
    int n_ph = g->plan->comms.n_phases, at = grpi_route_at(v);
    if (n_ph < 2)
        return -1;
    if (at >= v->n_wp)
        return n_ph - 1;
    int lg = v->wp[at].lg;
    if (lg < 0 || lg >= v->n_lg)
        return -1;
    if (v->lg[lg].area >= 0)
        return v->lg[lg].area + 1 < n_ph - 1 ? v->lg[lg].area + 1 : -1;
    if (lg != g->ph_lg[k]) { /* once a leg: whether an area's leg lies ahead */
        g->ph_lg[k] = lg;
        g->ph_ret[k] = 1;
        for (int i = lg + 1; i < v->n_lg && g->ph_ret[k]; i++)
            g->ph_ret[k] = v->lg[i].area < 0;
    }
    return g->ph_ret[k] ? n_ph - 1 : 0;
}

static void watch_picture(grp_sim *g)
{
    for (int k = 0; k < g->nv; k++) {
        if (!grpi_in_water(g->v[k].mode))
            continue;
        if (k > 0 && grpi_in_water(g->v[0].mode) && isfinite(g->rep_t[k])) {
            g->lead_age_sum += g->t - g->rep_t[k];
            g->lead_age_n++;
        }
        if (!isfinite(g->post_t[k]))
            continue;
        g->picture_age_sum += g->t - g->post_t[k];
        g->picture_age_n++;
        int ph = phase_of(g, k);
        if (ph >= 0 && ph < PLN_MAX_PHASES) {
            g->phase_age_sum[ph] += g->t - g->post_t[k];
            g->phase_age_n[ph]++;
        }
    }
}

int grp_advance(grp_sim *g, double t_s, shl_err *e)
{
    shl_code rc = SHL_OK;
    while (!g->ended && g->t < t_s) {
        while (g->next_fault < g->d.n_faults && g->d.faults[g->next_fault].t_s <= g->t)
            grpi_inject(g, &g->d.faults[g->next_fault++], e, &rc);
        int second = g->sum.steps % (long)(1 / g->d.dt_s + 0.5) == 0;
        for (int k = 0; k < g->nv; k++) {
            gveh *v = &g->v[k];
            if (second) {
                grpi_check_battery(g, k, e, &rc);
                grpi_update_floor(g, v);
            }
            if (v->mode == GRP_MODE_DECK && g->t >= v->launch_t) {
                v->mode = GRP_MODE_SURVEY;
                v->lead_heard = g->t; /* its orders are fresh */
            }
            if (grpi_in_water(v->mode)) {
                grpi_step_vehicle(g, k);
                g->sum.vehicle_hours += g->d.dt_s / 3600;
            }
        }
        if (!g->no_buoy)
            move_buoy(g);
        grpi_step_links(g, e, &rc);
        step_comm_state(g);
        if (second)
            watch_picture(g);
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
            /* the last frame shows how the run ended (the last vehicle home), not the
             * frame before it */
            if (g->d.on_frame && g->d.frame_hz > 0 && g->frame.t_s < g->t) {
                fill_frame(g, &g->frame);
                g->d.on_frame(g->d.ctx, &g->frame);
            }
            grpi_emit(g, GRP_EV_FINISHED, -1, out == g->nv, g->t,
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

/* Unseen patches (4-connected unseen cells) of at least GRP_GAP_MIN_M2 on map m: adds
 * their count and area. Allocates its scratch (called once, at the end of a run). */
static void count_gaps(const sns_map *m, int *n, double *m2)
{
    long cells = (long)m->nx * m->ny;
    if (cells <= 0)
        return;
    uint8_t *seen = calloc((size_t)cells, 1);
    long *stack = malloc(sizeof *stack * (size_t)cells);
    if (!seen || !stack) {
        free(seen);
        free(stack);
        return;
    }
    double cell_m2 = m->cell_m * m->cell_m;
    for (long c0 = 0; c0 < cells; c0++) {
        if (m->cells[c0] != 1 || seen[c0])
            continue;
        long top = 0, size = 0;
        stack[top++] = c0;
        seen[c0] = 1;
        while (top) {
            long c = stack[--top];
            size++;
            int i = (int)(c % m->nx), j = (int)(c / m->nx);
            long nb[4] = {i > 0 ? c - 1 : -1, i < m->nx - 1 ? c + 1 : -1, j > 0 ? c - m->nx : -1,
                          j < m->ny - 1 ? c + m->nx : -1};
            for (int q = 0; q < 4; q++)
                if (nb[q] >= 0 && m->cells[nb[q]] == 1 && !seen[nb[q]]) {
                    seen[nb[q]] = 1;
                    stack[top++] = nb[q];
                }
        }
        if (size * cell_m2 >= GRP_GAP_MIN_M2) {
            (*n)++;
            *m2 += size * cell_m2;
        }
    }
    free(seen);
    free(stack);
}

/* The outcome line: why the run did not finish what the plan promised. */
static void outcome_line(const grp_sim *g, grp_summary *out)
{
    out->outcome[0] = '\0';
    int short_lanes = out->lanes_done < out->lanes_total;
    if (out->finished && !short_lanes && !out->collisions)
        return;
    char still[96] = "";
    int len = 0;
    for (int k = 0; k < g->nv && len < (int)sizeof still - 24; k++)
        if (grpi_in_water(g->v[k].mode))
            len += snprintf(still + len, sizeof still - (size_t)len, "%s%d (%s)", len ? ", " : "", k + 1,
                            grp_mode_name(g->v[k].mode));
    char what[GRP_OUTCOME_LEN];
    if (!g->ended)
        snprintf(what, sizeof what, "under way at %.0f s", g->t);
    else if (!out->finished)
        snprintf(what, sizeof what, "time limit %.0f s reached with vehicle%s %s still out", g->t,
                 strchr(still, ',') ? "s" : "", still);
    else
        snprintf(what, sizeof what, "run over at %.0f s, %d of %d lanes flown", g->t, out->lanes_done,
                 out->lanes_total);
    if (g->trouble[0])
        snprintf(out->outcome, sizeof out->outcome, "%.80s; %.76s", g->trouble, what);
    else
        snprintf(out->outcome, sizeof out->outcome, "%s", what);
}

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
    out->documentation_planned_s = 0;
    for (int i = 0; i < g->plan->n_legs; i++)
        if (g->plan->legs[i].kind == PLN_DOCUMENT)
            out->documentation_planned_s += g->plan->legs[i].t_end_s - g->plan->legs[i].t_start_s;
    double believed = 0;
    out->gaps = 0;
    out->gap_m2 = 0;
    for (int a = 0; a < g->m->n_areas; a++) {
        believed += sns_map_fraction(&g->bmap[a]) * g->m->areas[a].area_m2;
        if (g->ended)
            count_gaps(&g->map[a], &out->gaps, &out->gap_m2);
    }
    out->coverage_believed = total > 0 ? believed / total : 0;
    out->nav_beyond_margin = out->nav_error_max_m > out->coverage_margin_m;
    out->contacts_detected = 0;
    for (int i = 0; i < out->objects_placed; i++)
        out->contacts_detected += g->found[i];
    out->pod_achieved = out->objects_placed ? (double)out->contacts_detected / out->objects_placed : NAN;
    out->lane_xte_rms_m = g->xte_n ? sqrt(g->xte_sq / g->xte_n) : NAN;
    out->nav_error_rms_m = g->nav_n ? sqrt(g->nav_sq / g->nav_n) : NAN;
    out->picture_age_s = g->picture_age_n ? g->picture_age_sum / g->picture_age_n : NAN;
    out->picture_age_planned_s = g->plan->comms.picture_age_s;
    out->lead_picture_age_s = g->lead_age_n ? g->lead_age_sum / g->lead_age_n : NAN;
    out->n_phases = g->plan->comms.n_phases;
    for (int i = 0; i < out->n_phases && i < PLN_MAX_PHASES; i++) {
        out->phase_picture_age_s[i] = g->phase_age_n[i] ? g->phase_age_sum[i] / g->phase_age_n[i] : NAN;
        out->phase_picture_age_planned_s[i] =
            g->plan->comms.phase[i].vehicle_s > 0 ? g->plan->comms.phase[i].picture_age_s : NAN;
    }
    out->loss_planned = g->plan->comms.loss_expected;
    out->contact_error_rms_m = g->contact_n ? sqrt(g->contact_sq / g->contact_n) : NAN;
    const com_stats *a = &g->ac.stats, *r = &g->ra.stats;
    out->messages_transmitted = a->sent + r->sent;
    out->messages_delivered = a->delivered + r->delivered;
    out->messages_lost_range = a->lost_range + r->lost_range;
    out->messages_lost_noise = a->lost_noise + r->lost_noise;
    out->messages_lost_collision = a->lost_duplex + r->lost_duplex;
    out->messages_lost_not_listening = a->lost_blackout + r->lost_blackout;
    out->messages_unaddressed = a->unaddressed + r->unaddressed;
    out->messages_lost = out->messages_lost_range + out->messages_lost_noise + out->messages_lost_collision +
                         out->messages_lost_not_listening;
    out->messages_sent = out->messages_delivered + out->messages_lost;
    outcome_line(g, out);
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
    grpi_inject(g, &f, e, &rc);
    return rc;
}
