/* SPDX-License-Identifier: MIT
 * group_route.c — a vehicle's route (see group_int.h): the plan's legs flattened into
 * waypoints with run-ins before the lanes, the sea floor and water along them, the
 * guidance window that slides over the route, a changed plan adopted in flight, the
 * way home and the operator's waypoints; and the leader's plan changes: documenting a
 * contact, handing a lost vehicle's lanes to the others. */
#include "group_int.h"
#include "navplan.h"

#include <math.h>
#include <string.h>

#define RUN_IN_PER_M 8               /* run-in before a lane: 8 m along per m of descent (7°) */
#define RUN_IN_MIN_M 30
#define RUN_IN_MAX_M 300
#define RUN_IN_CLEARANCE_M 6         /* above the transit's sea floor while descending to a lane */
#define SHELF_M 150                  /* an area's edge slopes to the transit depth over this */
#define SAME_CONTACT_M 25            /* reports closer than this are one contact */
#define FIX_CIRCLE_M 40              /* a GNSS surfacing's circle: gentler than the 12 m default */

/* ---- routes ------------------------------------------------------------------ */

/* Makes room for `count` points before route index i, in the leg of wp[i] (the leg
 * into wp[i] is that leg's: a leg's first point repeating the last one's is dropped);
 * the leg table follows. 0 when the route is full. */
static int open_route(rwp *wp, int cap_wp, int *n_wp, rleg *lg, int n_lg, int i, int count)
{
    if (*n_wp + count > cap_wp)
        return 0;
    int L = wp[i].lg;
    memmove(&wp[i + count], &wp[i], sizeof *wp * (size_t)(*n_wp - i));
    *n_wp += count;
    for (int j = L + 1; j < n_lg; j++)
        lg[j].first_wp += count;
    lg[L].n_wp += count;
    return 1;
}

/* The plan's GNSS surfacings for vehicle k (p->nav, navplan.h) put into its route at
 * their plan times: a GDN_SURFACE point where the plan has the vehicle then (guidance
 * climbs circling it, holds at the surface, then goes on diving). On a lane the dive
 * would leave the stretch after the point unseen (the sonar is out of its altitude
 * band), so the route backs up npl_backup_m along the lane, diving, and passes the
 * point again at survey depth. Points inserted carry the plan time of the surfacing,
 * so plan progress stands still while the vehicle is away. */
static shl_code insert_surfacings(const pln_plan *p, int k, rwp *wp, int cap_wp, int *n_wp, rleg *lg, int n_lg,
                                  shl_err *e)
{
    /* an infeasible plan's vehicles cannot afford its schedule's energy: holes-20km2,
     * 72 Wh over its budget, sent a vehicle home short of battery from where the
     * straight way home then crossed a keep-out hole, and it spent its charge at the
     * hole's edge (the way home now goes round keep-outs; the energy is still short) */
    int nf = !p->feasible ? 0 : p->nav.n_surfacings < PLN_MAX_SURFACINGS ? p->nav.n_surfacings : PLN_MAX_SURFACINGS;
    for (int f = 0; f < nf; f++) {
        const pln_surfacing *s = &p->nav.surfacing[f];
        if (s->vehicle != k)
            continue;
        int i = 1;
        while (i < *n_wp && wp[i].t <= s->t_s)
            i++;
        if (i >= *n_wp - 1)
            continue; /* at the end of the route: the recovery is at the surface */
        rwp *a = &wp[i - 1], *b = &wp[i];
        double len = hypot(b->x - a->x, b->y - a->y);
        double u = b->t > a->t ? (s->t_s - a->t) / (b->t - a->t) : 0;
        u = fmin(fmax(u, 0), 1);
        int j = i; /* where the surfacing point is */
        if (len < 2 || u * len < 1 || (1 - u) * len < 1) {
            /* at a waypoint: surface there */
            j = u * len < 1 ? i - 1 : i;
            if (j == 0 || wp[j].surface)
                continue;
            wp[j].surface = 1;
        } else {
            if (!open_route(wp, cap_wp, n_wp, lg, n_lg, i, 1))
                goto full;
            rwp at = wp[i + 1];
            at.x = wp[i - 1].x + u * (at.x - wp[i - 1].x);
            at.y = wp[i - 1].y + u * (at.y - wp[i - 1].y);
            at.t = s->t_s;
            at.lane_end = 0;
            at.surface = 1;
            wp[i] = at;
        }
        /* on a lane that goes on past the point, back up along it and come through the
         * point again at depth */
        if (j + 1 >= *n_wp || wp[j].lane_end || lg[wp[j + 1].lg].kind != PLN_LANE)
            continue;
        double fx = wp[j + 1].x - wp[j].x, fy = wp[j + 1].y - wp[j].y, fl = hypot(fx, fy);
        if (fl < 1)
            continue;
        if (!open_route(wp, cap_wp, n_wp, lg, n_lg, j + 1, 2))
            goto full;
        double back = npl_backup_m(wp[j + 3].z);
        rwp bk = wp[j + 3];
        bk.x = wp[j].x - back * fx / fl;
        bk.y = wp[j].y - back * fy / fl;
        bk.t = wp[j].t;
        bk.lane_end = bk.surface = 0;
        wp[j + 1] = bk;
        bk.x = wp[j].x;
        bk.y = wp[j].y;
        wp[j + 2] = bk;
    }
    return SHL_OK;
full:
    return shl_fail(e, SHL_ERANGE, "plan", "vehicle %d's route has more than %d points with its surfacings", k + 1,
                    cap_wp);
}

/* Vehicle k's legs of plan p as a route and a leg table, dropping a leg's first point
 * where it repeats the previous leg's last; plan time is spread along each leg by
 * length. SHL_ERANGE when the buffers are too small. */
shl_code grpi_flatten(const pln_plan *p, int k, double transit_floor_m, rwp *wp, int cap_wp, int *n_wp, rleg *lg,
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
                          l->kind == PLN_LANE && j == l->n - 1, 0};
            n++;
        }
        r->n_wp = n - r->first_wp;
        nl++;
    }
    *n_wp = n;
    *n_lg = nl;
    return insert_surfacings(p, k, wp, cap_wp, n_wp, lg, nl, e);
}

/* The sea floor under (x, y): an area's depth inside it; outside, the transit water's,
 * sloping to the nearest area's depth within SHELF_M of its edge, so that the floor
 * has no cliff where the hydrology changes (the missions give one depth per area). */
double grpi_floor_at(const msn_mission *m, double x, double y)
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

/* grpi_floor_at, remembering the answer with the distance fm->safe_m the place can move
 * before the answer can change; within it (less FLOOR_MEMO_TOL_M) the remembered floor
 * is returned. Inside an area the answer is that area's depth while the place stays
 * inside it and outside the areas before it: safe is the least of their boundary
 * distances. Outside all of them it is the transit depth while no area comes within
 * SHELF_M: safe is the least boundary distance less SHELF_M, or 0 when one is within
 * SHELF_M (then the distance itself sets the floor and is computed every time). The
 * tolerance covers the rounding of the distances and of the point-in-ring test, both
 * of the order of 1e-12 of the coordinates (micrometres at 1e4 m), so within it no
 * test that decides the answer can come out otherwise. */
#define FLOOR_MEMO_TOL_M 1e-3

double grpi_floor_memo_at(const msn_mission *m, floor_memo *fm, double x, double y)
{
    if (fm->m == m) {
        double dx = x - fm->x, dy = y - fm->y;
        if (sqrt(dx * dx + dy * dy) * (1 + 1e-9) + FLOOR_MEMO_TOL_M < fm->safe_m)
            return fm->floor_m;
    }
    double best_d = SHELF_M, floor = m->transit.depth_m, safe = INFINITY;
    int inside = 0;
    for (int a = 0; a < m->n_areas && !inside; a++) {
        const ply_polygon *p = &m->areas[a].poly;
        double d = fabs(ply_boundary_distance(p, x, y));
        if (ply_contains(p, x, y)) {
            floor = m->areas[a].hydrology.depth_m;
            inside = 1;
        } else if (d < best_d) {
            best_d = d;
            floor = m->transit.depth_m + (1 - d / SHELF_M) * (m->areas[a].hydrology.depth_m - m->transit.depth_m);
        }
        safe = fmin(safe, inside ? d : d - SHELF_M);
    }
    if (!inside && best_d < SHELF_M)
        safe = 0;
    fm->m = m;
    fm->x = x;
    fm->y = y;
    fm->floor_m = floor;
    fm->safe_m = safe;
    return floor;
}

void grpi_set_water(grp_sim *g, gveh *v, const msn_hydrology *h)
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
    v->en.def.floor_m = grpi_floor_at(g->m, v->s.eta[0], v->s.eta[1]);
}

const msn_hydrology *grpi_water_of(const grp_sim *g, const gveh *v, int idx)
{
    int a = v->lg[v->wp[idx < v->n_wp ? idx : v->n_wp - 1].lg].area;
    return a >= 0 && a < g->m->n_areas ? &g->m->areas[a].hydrology : &g->m->transit;
}

/* Loads the guidance window at route index b; the leg into wp[b] starts from wp[b − 1]
 * when there is one, so a vehicle put back on a lane rejoins the lane's line. */
void grpi_load_window(grp_sim *g, gveh *v, int b)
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
        w->action = r->surface ? GDN_SURFACE : r->lane_end ? GDN_LANE : GDN_PASS;
        w->hold_s = r->surface ? NPL_SURFACE_S : 0;
        w->loiter_radius_m = r->surface ? FIX_CIRCLE_M : 0;
    }
    gdn_init(&v->gs);
    v->gs.leg = 1;
    v->gs.started = 1;
    v->gs.origin_x_m = gd->wp[0].x_m;
    v->gs.origin_y_m = gd->wp[0].y_m;
}

static int same_leg(const rleg *a, const rleg *b)
{
    return a->kind == b->kind && hypot(a->x0 - b->x0, a->y0 - b->y0) < 0.5 && hypot(a->x1 - b->x1, a->y1 - b->y1) < 0.5;
}

/* Vehicle k takes its legs from the leader's current plan: the new legs are aligned
 * with the old in order (a plan change inserts legs, or drops the tail), flags carry
 * over, and the vehicle keeps its place on the leg it was flying — or, when that leg
 * is gone, goes on with the first new leg after the last one kept. */
shl_code grpi_adopt(grp_sim *g, int k, int orphan_new_lanes, shl_err *e)
{
    gveh *v = &g->v[k];
    int n_wp, n_lg;
    shl_code rc = grpi_flatten(g->plan, k, g->m->transit.depth_m, g->tmp_wp, v->cap_wp, &n_wp, g->tmp_lg, v->cap_lg, &n_lg, e);
    if (rc)
        return rc;
    if (n_wp < 2)
        return shl_fail(e, SHL_EINVAL, "plan", "vehicle %d has fewer than two waypoints after the change", k + 1);
    int at = grpi_route_at(v);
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
        grpi_load_window(g, v, new_at);
    else
        v->hold_idx = new_at;
    return SHL_OK;
}

/* The way home: from where the vehicle believes it is to its recovery station, round
 * the keep-outs as the planner routes its transits (pln_route), one leg. */
void grpi_route_home(grp_sim *g, int k)
{
    gveh *v = &g->v[k];
    rwp home = v->wp[v->n_wp - 1];
    ply_pt pts[64];
    double len;
    int n = pln_route(g->plan, g->ko, (ply_pt){v->ns.x, v->ns.y}, (ply_pt){home.x, home.y}, pts, 64, &len);
    if (n < 2)
        n = 2; /* no way round: straight, as the planner's own transit would be */
    rleg *l = &v->lg[0];
    memset(l, 0, sizeof *l);
    l->kind = PLN_TRANSIT;
    l->area = -1;
    l->x0 = v->ns.x;
    l->y0 = v->ns.y;
    l->x1 = home.x;
    l->y1 = home.y;
    l->n_wp = n;
    double z = g->m->transit.depth_m > 0 ? fmin(home.z, v->s.eta[2]) : home.z, t = g->t;
    v->wp[0] = (rwp){v->ns.x, v->ns.y, z, t, 0, 0, 0};
    for (int i = 1; i + 1 < n; i++) {
        t += hypot(pts[i].x - pts[i - 1].x, pts[i].y - pts[i - 1].y) / g->m->fleet.cruise_speed_mps;
        v->wp[i] = (rwp){pts[i].x, pts[i].y, z, t, 0, 0, 0};
    }
    home.lg = 0;
    home.lane_end = 0;
    v->wp[n - 1] = home;
    v->n_wp = n;
    v->n_lg = 1;
    v->mode = GRP_MODE_RETURN;
    grpi_load_window(g, v, 1);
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
void grpi_fly_waypoints(grp_sim *g, int k, const grp_command_arg *a)
{
    gveh *v = &g->v[k];
    const rwp home = v->wp[v->n_wp - 1];
    int n = a->n_waypoints;
    double t = g->t;
    v->wp[0] = (rwp){v->ns.x, v->ns.y, v->s.eta[2], t, 0, 0, 0};
    for (int i = 0; i <= n; i++) {
        const grp_waypoint *w = i < n ? &a->waypoints[i] : NULL;
        rwp *r = &v->wp[i + 1];
        const rwp *p = &v->wp[i];
        *r = w ? (rwp){w->x_m, w->y_m, w->depth_m, 0, 0, 0, 0} : home;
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
    grpi_load_window(g, v, 1);
}

/* ---- the leader's plan changes --------------------------------------------------- */

/* Vehicle j's progress in its plan as the leader knows it: the leader's own, a
 * follower's as it last reported, aged to now. */
static double progress_of(const grp_sim *g, int j)
{
    return j == 0 ? g->v[0].tau : g->rep_tau[j] + (isfinite(g->rep_t[j]) ? g->t - g->rep_t[j] : 0);
}

/* Whether vehicle j has a lane left after progress tau: one on its way home is not sent
 * out again for another's contact. */
static int surveying(const pln_plan *p, int j, double tau)
{
    const pln_vehicle *v = &p->vehicles[j];
    for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++)
        if (p->legs[i].kind == PLN_LANE && p->legs[i].t_end_s > tau)
            return 1;
    return 0;
}

/* The documentation of (x, y) inserted into vehicle k's plan at progress tau, kept when
 * k's planned finish and energy stay within GRP_DOC_SLACK's budget: 1 kept, 0 undone
 * (the plan as it was), −1 the planner could not (its message in e2). */
static int try_document(grp_sim *g, int k, double x, double y, double tau, double *finish, shl_err *e2)
{
    memcpy(g->plan_spare, g->plan, sizeof *g->plan);
    if (pln_insert_document(g->m, g->plan, k, x, y, tau, e2) != SHL_OK) {
        memcpy(g->plan, g->plan_spare, sizeof *g->plan);
        return -1;
    }
    /* what the vehicle is now committed to: its legs, without the budget the plan still
     * holds for contacts to come (plan.c), the energy with it */
    const pln_vehicle *pv = &g->plan->vehicles[k];
    *finish = g->plan->legs[pv->first_leg + pv->n_legs - 1].t_end_s;
    if (*finish <= g->doc_limit_s && pv->energy_wh <= g->plan->energy_budget_wh)
        return 1;
    memcpy(g->plan, g->plan_spare, sizeof *g->plan);
    return 0;
}

shl_code grpi_lose_vehicle(grp_sim *g, int j, const char *why, shl_err *e)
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
        grpi_emit(g, GRP_EV_REPLAN, j, 0, orphaned, "vehicle %d %s: no vehicle left to take over %d lanes", j + 1, why,
                  orphaned);
        return SHL_OK;
    }
    shl_code rc = pln_replan_lost(g->m, g->plan, j, progress_of(g, j), e);
    if (rc)
        return rc;
    g->plan_rev++;
    g->sum.replans++;
    for (int k = 0; k < g->nv; k++)
        if (k != j && !g->handled[k])
            g->rev_for[k] = g->plan_rev;
    /* the others now have more to fly: the run's limit follows the new plan */
    g->t_max = fmax(g->t_max, g->d.max_time_factor * (g->plan->duration_s + g->plan->nav.surfacing_s) + 600);
    if (g->plan->feasible)
        grpi_emit(g, GRP_EV_REPLAN, j, g->plan_rev, orphaned, "vehicle %d %s: %d lanes replanned onto %d vehicles", j + 1,
                  why, orphaned, alive);
    else
        grpi_emit(g, GRP_EV_REPLAN, j, g->plan_rev, orphaned,
                  "vehicle %d %s: %d lanes replanned onto %d vehicles, beyond their budget by %.0f Wh / %.0f s", j + 1, why,
                  orphaned, alive, g->plan->shortfall_wh, g->plan->shortfall_s);
    /* the leader changes its own route at once */
    if (j != 0 && !g->handled[0]) {
        if ((rc = grpi_adopt(g, 0, 1, e)))
            return rc;
        g->v[0].plan_rev = g->plan_rev;
    }
    return SHL_OK;
}

shl_code grpi_document_contact(grp_sim *g, int k, double x, double y, double tau, shl_err *e)
{
    if (area_at(g->m, x, y) < 0)
        return SHL_OK; /* seen on a transit: not what the plan searches (GRP_DOC_SLACK) */
    for (int i = 0; i < g->n_contacts; i++)
        if (hypot(g->cx[i] - x, g->cy[i] - y) < SAME_CONTACT_M)
            return SHL_OK; /* seen before: one documentation is enough */
    if (g->n_contacts == MAX_CONTACTS || g->handled[k] || g->plan->lost[k])
        return SHL_OK;
    g->cx[g->n_contacts] = x;
    g->cy[g->n_contacts++] = y;
    shl_err e2;
    double finish = INFINITY, own = INFINITY;
    int r = try_document(g, k, x, y, tau, &own, &e2);
    if (r < 0) {
        grpi_emit(g, GRP_EV_REPLAN, k, -1, 0, "contact at (%.0f, %.0f) not documented: %s", x, y, e2.msg);
        return SHL_OK;
    }
    int by = k;
    if (!r) {
        /* past the finder's budget: the vehicle that finishes soonest with it, within its
         * own (each tried from where the leader knows it is; one plan change) */
        int best = -1;
        double best_finish = INFINITY;
        for (int j = 0; j < g->nv; j++) {
            if (j == k || g->handled[j] || g->plan->lost[j] || !surveying(g->plan, j, progress_of(g, j)))
                continue;
            if (try_document(g, j, x, y, progress_of(g, j), &finish, &e2) == 1) {
                memcpy(g->plan, g->plan_spare, sizeof *g->plan);
                if (finish < best_finish) {
                    best_finish = finish;
                    best = j;
                }
            }
        }
        if (best < 0 || try_document(g, best, x, y, progress_of(g, best), &finish, &e2) != 1) {
            g->sum.contacts_declined++;
            grpi_emit(g, GRP_EV_REPLAN, k, -1, 0,
                      "contact at (%.0f, %.0f) not documented: vehicle %d would finish at %.0f s, past the %.0f s "
                      "the plan allows, and no other has the time and energy",
                      x, y, k + 1, own, g->doc_limit_s);
            return SHL_OK;
        }
        by = best;
    }
    g->plan_rev++;
    g->rev_for[by] = g->plan_rev;
    if (by == k)
        grpi_emit(g, GRP_EV_REPLAN, k, g->plan_rev, 0, "documentation of the contact at (%.0f, %.0f) added", x, y);
    else
        grpi_emit(g, GRP_EV_REPLAN, by, g->plan_rev, 0,
                  "documentation of the contact at (%.0f, %.0f) seen by vehicle %d added: it would finish past the "
                  "plan's allowance", x, y, k + 1);
    if (by == 0) {
        shl_code rc = grpi_adopt(g, 0, 0, e);
        g->v[0].plan_rev = g->plan_rev;
        return rc;
    }
    return SHL_OK;
}

