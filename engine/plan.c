/* SPDX-License-Identifier: MIT
 * plan.c — global and group planning (see plan.h for the method). */
#include "plan.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "detect.h"
#include "env.h"
#include "sim.h"
#include "commsplan.h"
#include "navplan.h"
#include "sonar.h"

#define ZONE_MARGIN_M 5.0 /* transits route this far beyond a keep-out's clearance and a turn */

const char *pln_leg_kind_name(pln_leg_kind k)
{
    static const char *const n[] = {"transit", "lane", "turn", "document"};
    return (k >= PLN_TRANSIT && k <= PLN_DOCUMENT) ? n[k] : "?";
}

double pln_cruise_power(const veh_model *vm, double U, double hotel_w, double payload_w)
{
    /* drag in straight, level flight at U through still water: what the propeller
     * must supply; the shaft power is that times U over the propulsive efficiency */
    env_def ed = env_def_default();
    ed.rho_kgm3 = vm->def.rho_kgm3;
    env en;
    env_init(&en, &ed, 0.02, NULL);
    veh_state s = veh_state_at_rest(50, 0);
    s.nu[0] = U;
    veh_loads L;
    veh_eval(vm, &en, &s, &L, NULL);
    double drag = -(L.hull[0] + L.fins[0]);
    if (drag < 0)
        drag = 0;
    return drag * U / PLN_PROP_EFFICIENCY + hotel_w + payload_w;
}

double pln_turn_radius(const veh_model *vm, double U)
{
    /* find the rpm for U from a straight run (speed ∝ rpm for quadratic drag), then
     * the steady circle at 70 % rudder */
    env_def ed = env_def_default();
    ed.rho_kgm3 = vm->def.rho_kgm3;
    env en;
    sim_def d = sim_def_default();
    d.rpm = vm->def.prop.max_rpm * 0.5;
    d.duration_s = 120;
    d.execute_s = 100;
    sim_summary S;
    env_init(&en, &ed, d.dt_s, NULL);
    if (sim_run(vm, &en, &d, NULL, NULL, &S, NULL) || !(S.approach_speed_mps > 0.05))
        return 0;
    d.rpm = d.rpm * U / S.approach_speed_mps;
    if (d.rpm > vm->def.prop.max_rpm)
        d.rpm = vm->def.prop.max_rpm;
    d.rudder_rad = 0.7 * vm->def.drive[VEH_RUDDER].max_rad;
    d.duration_s = 300;
    env_init(&en, &ed, d.dt_s, NULL);
    if (sim_run(vm, &en, &d, NULL, NULL, &S, NULL) || !isfinite(S.turning_diameter_m))
        return 0;
    return 0.5 * S.turning_diameter_m;
}

/* ---- routing around keep-outs ------------------------------------------------------ */

#define MAX_NODES 512

/* A transit may not come within a keep-out's clearance, except that it cannot do
 * better than where it starts or ends: a launch point inside a clearance ring may
 * leave it, on the way out only. */
static int route_clear(const ko_set *ko, ply_pt a, ply_pt b)
{
    double L = hypot(b.x - a.x, b.y - a.y);
    if (L < 1e-9)
        return 1;
    ply_pt u = {(b.x - a.x) / L, (b.y - a.y) / L};
    for (int k = 0; k < ko->n; k++) {
        double c = ko->z[k].clearance_m;
        double da = ko_zone_distance(ko, k, a.x, a.y), db = ko_zone_distance(ko, k, b.x, b.y);
        double extra = fmin(0, fmin(da, db) - c) - 1e-6;
        if (fmin(da, db) <= 0)
            extra = -c - 1e-6; /* starting inside: at least do not cross it */
        ko_iv iv[4];
        if (ko_line_zone(ko, k, a, u, 0, L, extra, iv, 4) > 0)
            return 0;
    }
    return 1;
}

/* Pushes the vertices of zone k's ring its clearance plus margin outward into node[]
 * (mitred, so that the segments between them run at least that far off its edges),
 * skipping any that land within another keep-out. The margin is the turning radius
 * plus ZONE_MARGIN_M: guidance cuts a route's corners by up to about a turning radius,
 * towards the zone it bends round. */
static int obstacle_nodes(const ko_set *ko, int k, double margin, ply_pt *node, int n)
{
    const ply_polygon *p = ko->z[k].poly;
    int r = ko->z[k].ring;
    const ply_pt *q = p->pts + p->ring_start[r];
    int cnt = ply_ring_size(p, r);
    double D = ko->z[k].clearance_m + margin;
    double side = ply_ring_area(p, r) > 0 ? 1 : -1; /* +1: outward is to the right */
    for (int i = 0; i < cnt && n < MAX_NODES; i++) {
        ply_pt u = q[(i + cnt - 1) % cnt], v = q[i], w = q[(i + 1) % cnt];
        double e1x = v.x - u.x, e1y = v.y - u.y, l1 = hypot(e1x, e1y);
        double e2x = w.x - v.x, e2y = w.y - v.y, l2 = hypot(e2x, e2y);
        double mx = side * (e1y / l1 + e2y / l2), my = side * (-e1x / l1 - e2x / l2), ml = hypot(mx, my);
        if (ml < 1e-9)
            continue;
        double kk = fmin(2.0 / (ml * ml), 4.0);
        ply_pt o = {v.x + D * kk * mx, v.y + D * kk * my};
        if (ko_point_zone(ko, o.x, o.y, 0) < 0)
            node[n++] = o;
    }
    return n;
}

/* Shortest path from a to b clear of the keep-outs, on the visibility graph of their
 * vertices pushed outward (obstacle_nodes). Writes up to max points (a … b) into pts
 * and returns the count; −2 when there is no way round. */
static int route(const ko_set *ko, double margin, ply_pt a, ply_pt b, ply_pt *pts, int max, double *len)
{
    if (route_clear(ko, a, b)) {
        pts[0] = a;
        pts[1] = b;
        *len = hypot(b.x - a.x, b.y - a.y);
        return 2;
    }
    ply_pt node[MAX_NODES];
    int n = 0;
    node[n++] = a;
    node[n++] = b;
    for (int k = 0; k < ko->n; k++)
        n = obstacle_nodes(ko, k, margin, node, n);
    /* Dijkstra over the complete visibility graph, edges tested lazily */
    double dist[MAX_NODES];
    int prev[MAX_NODES], done[MAX_NODES];
    for (int i = 0; i < n; i++) {
        dist[i] = INFINITY;
        prev[i] = -1;
        done[i] = 0;
    }
    dist[0] = 0;
    for (;;) {
        int u = -1;
        for (int i = 0; i < n; i++)
            if (!done[i] && (u < 0 || dist[i] < dist[u]))
                u = i;
        if (u < 0 || !isfinite(dist[u]) || u == 1)
            break;
        done[u] = 1;
        for (int v = 0; v < n; v++) {
            if (done[v])
                continue;
            double dd = hypot(node[v].x - node[u].x, node[v].y - node[u].y);
            if (dist[u] + dd < dist[v] && route_clear(ko, node[u], node[v])) {
                dist[v] = dist[u] + dd;
                prev[v] = u;
            }
        }
    }
    if (!isfinite(dist[1])) { /* no way around: fly straight and say so upstream */
        pts[0] = a;
        pts[1] = b;
        *len = hypot(b.x - a.x, b.y - a.y);
        return -2;
    }
    int chain[MAX_NODES], c = 0;
    for (int v = 1; v >= 0 && c < MAX_NODES; v = prev[v])
        chain[c++] = v;
    int k = 0;
    for (int i = c - 1; i >= 0 && k < max; i--)
        pts[k++] = node[chain[i]];
    *len = dist[1];
    return k;
}

int pln_route(const pln_plan *p, const ko_set *ko, ply_pt a, ply_pt b, ply_pt *pts, int max, double *len)
{
    return route(ko, p->turn_radius_m + ZONE_MARGIN_M, a, b, pts, max, len);
}

/* ---- documentation ------------------------------------------------------------------ */

#define DOC_HALF_M 10.0 /* the contact position box is ±10 m (a ±2σ navigation error) */
#define DOC_ALT_M 3.0   /* camera altitude */

/* Lane spacing of the documentation pattern: one camera footprint less 20 % overlap. */
static double doc_spacing(const msn_mission *m)
{
    double fov[2] = {m->req.camera_fov_deg[0] > 0 ? m->req.camera_fov_deg[0] : 60,
                     m->req.camera_fov_deg[1] > 0 ? m->req.camera_fov_deg[1] : 45};
    double across, along;
    det_camera_footprint(DOC_ALT_M, fov, &across, &along);
    return across * 0.8;
}

/* Length of one pattern: its lanes across the box and the links between their ends. */
static double doc_pattern_length(const msn_mission *m)
{
    double sp = doc_spacing(m);
    if (!(sp > 0.2))
        return 0;
    int lanes = (int)ceil(2 * DOC_HALF_M / sp) + 1;
    double step = 2 * DOC_HALF_M / (lanes - 1);
    return lanes * 2 * DOC_HALF_M + (lanes - 1) * step + 2 * DOC_HALF_M; /* + in and out */
}

/* ---- the plan ----------------------------------------------------------------------- */

static ply_pt centroid(const ply_polygon *p)
{
    double x = 0, y = 0;
    int n = ply_ring_size(p, 0);
    for (int i = 0; i < n; i++) {
        x += p->pts[i].x;
        y += p->pts[i].y;
    }
    ply_pt c = {x / n, y / n};
    return c;
}

static double tour_length(const ply_pt *c, const int *order, int n, ply_pt start)
{
    double L = 0;
    ply_pt at = start;
    for (int i = 0; i < n; i++) {
        L += hypot(c[order[i]].x - at.x, c[order[i]].y - at.y);
        at = c[order[i]];
    }
    return L + hypot(start.x - at.x, start.y - at.y);
}

static int next_permutation(int *a, int n)
{
    int i = n - 2;
    while (i >= 0 && a[i] >= a[i + 1])
        i--;
    if (i < 0)
        return 0;
    int j = n - 1;
    while (a[j] <= a[i])
        j--;
    int t = a[i];
    a[i] = a[j];
    a[j] = t;
    for (int l = i + 1, r = n - 1; l < r; l++, r--) {
        t = a[l];
        a[l] = a[r];
        a[r] = t;
    }
    return 1;
}

/* Orders the areas: every permutation up to PLN_EXACT_AREAS, else nearest neighbour
 * improved by 2-opt. */
static void order_areas(const msn_mission *m, int *order)
{
    int n = m->n_areas;
    ply_pt c[MSN_MAX_AREAS];
    for (int i = 0; i < n; i++) {
        c[i] = centroid(&m->areas[i].poly);
        order[i] = i;
    }
    ply_pt start = {m->launch_x, m->launch_y};
    if (n <= PLN_EXACT_AREAS) {
        int perm[MSN_MAX_AREAS];
        memcpy(perm, order, sizeof(int) * (size_t)n);
        double best = tour_length(c, perm, n, start);
        while (next_permutation(perm, n)) {
            double L = tour_length(c, perm, n, start);
            if (L < best - 1e-9) {
                best = L;
                memcpy(order, perm, sizeof(int) * (size_t)n);
            }
        }
        return;
    }
    int used[MSN_MAX_AREAS] = {0};
    ply_pt at = start;
    for (int k = 0; k < n; k++) {
        int best = -1;
        for (int i = 0; i < n; i++)
            if (!used[i] && (best < 0 || hypot(c[i].x - at.x, c[i].y - at.y) < hypot(c[best].x - at.x, c[best].y - at.y)))
                best = i;
        used[best] = 1;
        order[k] = best;
        at = c[best];
    }
    for (int improved = 1; improved;) {
        improved = 0;
        for (int i = 0; i < n - 1; i++)
            for (int j = i + 1; j < n; j++) {
                double before = tour_length(c, order, n, start);
                for (int l = i, r = j; l < r; l++, r--) {
                    int t = order[l];
                    order[l] = order[r];
                    order[r] = t;
                }
                if (tour_length(c, order, n, start) < before - 1e-9)
                    improved = 1;
                else
                    for (int l = i, r = j; l < r; l++, r--) {
                        int t = order[l];
                        order[l] = order[r];
                        order[r] = t;
                    }
            }
    }
}

/* Speed over ground flying direction `heading` at U through water in a current
 * (speed, toward): crabbing keeps the track; infeasible (0) when the cross-current
 * reaches U. */
static double ground_speed(double U, double heading, const msn_hydrology *h)
{
    if (h->n_layers < 1)
        return U;
    double cs = h->current[0].speed_mps, to = h->current[0].toward_rad;
    double par = cs * cos(to - heading), perp = cs * sin(to - heading);
    if (fabs(perp) >= U)
        return 0;
    double v = par + sqrt(U * U - perp * perp);
    return v > 0.05 ? v : 0.05;
}

typedef struct builder {
    pln_plan *p;
    const msn_mission *m;
    shl_err *e;
    int failed;
    const ko_set *ko; /* what no leg may enter */
    double margin;    /* routes keep this far beyond a clearance (obstacle_nodes) */
} builder;

/* Between areas the vehicles cross the transit water at 10 m, or half its depth; a
 * transit over water deeper than the DVL reaches from there goes deeper where it can
 * (transit_depth_for_lock). */
#define PLN_TRANSIT_DEPTH(m) fmin(10.0, 0.5 * (m)->transit.depth_m)

static void warn(pln_plan *p, const char *msg)
{
    if (p->n_warnings < PLN_MAX_WARNINGS)
        snprintf(p->warnings[p->n_warnings++], sizeof p->warnings[0], "%s", msg);
}

/* Appends a leg with the points given; times are filled later. */
static int add_leg(builder *b, pln_leg_kind kind, int area, const ply_pt *pts, int n, double depth,
                   double length)
{
    pln_plan *p = b->p;
    if (p->n_legs == PLN_MAX_LEGS || p->n_points + n > PLN_MAX_POINTS) {
        if (!b->failed)
            shl_fail(b->e, SHL_ERANGE, "plan", "more than %d legs or %d path points", PLN_MAX_LEGS, PLN_MAX_POINTS);
        b->failed = 1;
        return -1;
    }
    pln_leg *l = &p->legs[p->n_legs++];
    l->kind = kind;
    l->area = area;
    l->first = p->n_points;
    l->n = n;
    l->length_m = length;
    for (int i = 0; i < n; i++) {
        p->px[p->n_points] = pts[i].x;
        p->py[p->n_points] = pts[i].y;
        p->pz[p->n_points] = depth;
        p->n_points++;
    }
    return p->n_legs - 1;
}

double pln_water_at(const msn_mission *m, double x, double y)
{
    for (int a = 0; a < m->n_areas; a++)
        if (ply_contains(&m->areas[a].poly, x, y))
            return m->areas[a].hydrology.depth_m;
    return m->transit.depth_m;
}

/* A transit's depth over water deeper than the DVL reaches from the transit depth: deep
 * enough to keep bottom lock over the deepest water the path crosses (the DVL's range
 * less LOCK_MARGIN_M above it), where the shallowest water on it leaves
 * TRANSIT_FLOOR_M under that; else the depth it had. Issue 22: three-areas' transit
 * crossed south-ground's 47 m at 10 m, dead-reckoning without the DVL, and its
 * navigation error passed the budget where no fix is planned. */
#define LOCK_MARGIN_M 3.0
#define TRANSIT_FLOOR_M 10.0
static double transit_depth_for_lock(const msn_mission *m, const ply_pt *pts, int n, double depth)
{
    double deep = 0, shallow = INFINITY;
    for (int i = 0; i + 1 < n; i++) {
        double L = hypot(pts[i + 1].x - pts[i].x, pts[i + 1].y - pts[i].y);
        int steps = (int)ceil(L / 20) + 1;
        for (int j = 0; j <= steps; j++) {
            double f = (double)j / steps;
            double w = pln_water_at(m, pts[i].x + f * (pts[i + 1].x - pts[i].x), pts[i].y + f * (pts[i + 1].y - pts[i].y));
            deep = fmax(deep, w);
            shallow = fmin(shallow, w);
        }
    }
    double need = deep - nav_def_default().dvl_range_m + LOCK_MARGIN_M;
    return need > depth && need <= shallow - TRANSIT_FLOOR_M ? need : depth;
}

/* A leg of kind from one point to another, routed round the keep-outs; the index of
 * the leg added, or −1. A documentation link is one too (kind PLN_DOCUMENT). */
static int add_routed(builder *b, pln_leg_kind kind, int area, ply_pt from, ply_pt to, double depth)
{
    ply_pt pts[64];
    double len;
    int n = route(b->ko, b->margin, from, to, pts, 64, &len);
    if (n < 0) {
        warn(b->p, "a leg could not be routed around the keep-outs and crosses one (the self-check names it)");
        n = 2;
    }
    if (kind == PLN_TRANSIT)
        depth = transit_depth_for_lock(b->m, pts, n, depth);
    return add_leg(b, kind, area, pts, n, depth, len);
}

static void add_transit(builder *b, ply_pt from, ply_pt to, double depth)
{
    add_routed(b, PLN_TRANSIT, -1, from, to, depth);
}

/* 1 when every segment of pts stays extra beyond the keep-outs' clearances. */
static int path_clear(const ko_set *ko, const ply_pt *pts, int n, double extra)
{
    for (int i = 0; i + 1 < n; i++)
        if (!ko_segment_clear(ko, pts[i], pts[i + 1], extra))
            return 0;
    return 1;
}

/* A turn from the end of one lane (flown along ha) to the start of the next (along
 * hb): the Dubins path for the turning radius, sampled every 15° of arc so that the
 * guidance flies the turn the plan costed. */
static void add_turn(builder *b, int area, ply_pt a, double ha, ply_pt c, double hb, double r, double depth,
                     double ext)
{
    /* ext: run on past the lane's end (and in before the next lane) this much, so that
     * a group's turns side by side are nested instead of sharing one crossing line */
    ply_pt a2 = {a.x + ext * cos(ha), a.y + ext * sin(ha)}, c2 = {c.x - ext * cos(hb), c.y - ext * sin(hb)};
    cov_dubins db;
    double len = cov_dubins_path(a2, ha, c2, hb, r, &db) + 2 * ext;
    ply_pt pts[PLN_TURN_POINTS + 2];
    int n = 0;
    if (ext > 0)
        pts[n++] = a;
    n += cov_dubins_sample(&db, M_PI / 12, pts + n, PLN_TURN_POINTS);
    if (ext > 0)
        pts[n++] = c;
    if (!path_clear(b->ko, pts, n, r)) {
        /* the turn would swing into a keep-out, or within a turning radius of one (the
         * overshoot flying it): a routed connection instead (a transit within the
         * area, flown by waypoint guidance), costed at its length */
        double rl;
        ply_pt rp[64];
        int rn = route(b->ko, b->margin, a, c, rp, 64, &rl);
        if (rn >= 2) {
            add_leg(b, PLN_TRANSIT, area, rp, rn, depth, rl);
            return;
        }
    }
    add_leg(b, PLN_TURN, area, pts, n, depth, len);
}

static double lane_heading(ply_pt a, ply_pt b)
{
    return atan2(b.y - a.y, b.x - a.x);
}

/* Groups the legs by vehicle (stable) and sets each vehicle's first_leg / n_legs. */
static shl_code group_legs(pln_plan *out, shl_err *e)
{
    pln_leg *tmp = malloc(sizeof(pln_leg) * (size_t)(out->n_legs ? out->n_legs : 1));
    if (!tmp)
        return shl_fail(e, SHL_ENOMEM, "plan", "out of memory");
    int w = 0;
    for (int k = 0; k < out->n_vehicles; k++) {
        out->vehicles[k].first_leg = w;
        for (int i = 0; i < out->n_legs; i++)
            if (out->legs[i].vehicle == k)
                tmp[w++] = out->legs[i];
        out->vehicles[k].n_legs = w - out->vehicles[k].first_leg;
    }
    memcpy(out->legs, tmp, sizeof(pln_leg) * (size_t)w);
    out->n_legs = w;
    free(tmp);
    return SHL_OK;
}

/* Times every leg from the speed over ground (crabbing into the current of the area
 * or of the transit), and totals lengths, durations and energy per vehicle. Legs that
 * end before a vehicle's `keep_until_s` keep their times (replanning). */
static void retime(const msn_mission *m, pln_plan *out)
{
    double U = m->fleet.cruise_speed_mps;
    out->duration_s = out->coverage_length_m = out->transit_length_m = 0;
    out->turns = 0;
    out->energy_wh_max = 0;
    out->cross_infeasible = 0;
    for (int k = 0; k < out->n_vehicles; k++) {
        pln_vehicle *v = &out->vehicles[k];
        v->coverage_m = v->transit_m = v->turn_m = v->document_m = 0;
        v->turns = 0;
        double clock = 0;
        for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++) {
            pln_leg *l = &out->legs[i];
            const msn_hydrology *h = l->area >= 0 ? &m->areas[l->area].hydrology : &m->transit;
            double vg = U;
            if (l->n >= 2) {
                int a0 = l->first, a1 = l->first + l->n - 1;
                double hd = atan2(out->py[a1] - out->py[a0], out->px[a1] - out->px[a0]);
                vg = ground_speed(U, hd, h);
                if (vg == 0) {
                    out->cross_infeasible = 1;
                    vg = 0.05;
                }
            }
            l->t_start_s = clock;
            clock += l->length_m / vg;
            l->t_end_s = clock;
            switch (l->kind) {
            case PLN_LANE: v->coverage_m += l->length_m; break;
            case PLN_TURN: v->turn_m += l->length_m; v->turns++; break;
            case PLN_TRANSIT: v->transit_m += l->length_m; break;
            case PLN_DOCUMENT: v->document_m += l->length_m; break;
            }
        }
        int alive = 0;
        for (int q = 0; q < out->n_vehicles; q++)
            alive += !out->lost[q];
        if (!out->lost[k] && alive > 0 && !(out->documentation_n > 0)) {
            clock += out->documentation_s / alive; /* a formation's budget, shared evenly */
        } else if (!out->lost[k] && alive > 0) {
            /* the budget, until real legs exist: the contacts fall on the vehicles at
             * random (Poisson, λ = n / alive each), and the plan's duration is the
             * unluckiest one's — λ + E[max of `alive` standard normals]·√λ (the
             * normal approximation; Tippett's 1925 table of expected maxima) */
            static const double emax[] = {0, 0, 0.5642, 0.8463, 1.0294, 1.1630, 1.2672, 1.3522, 1.4236};
            double lam = out->documentation_n / alive;
            double c = alive < 9 ? emax[alive] : sqrt(2 * log(alive));
            clock += (lam + c * sqrt(lam)) * out->documentation_s / out->documentation_n;
        }
        v->duration_s = clock;
        v->energy_wh = out->cruise_power_w * clock / 3600.0;
        out->duration_s = fmax(out->duration_s, clock);
        out->coverage_length_m += v->coverage_m;
        out->transit_length_m += v->transit_m;
        out->turns += v->turns;
        out->energy_wh_max = fmax(out->energy_wh_max, v->energy_wh);
    }
}

/* Feasibility against the energy budget (endurance less the reserve) and the maximum
 * duration; when infeasible, the shortfall and the nearest changes that would fit,
 * estimated by how the work scales (coverage ∝ C(pod), makespan ∝ 1/vehicles). */
/* The self-check: every leg of every vehicle against every keep-out. A vehicle's
 * first point (the launch, or where a replan takes it from) and its last (recovery)
 * may lie within a clearance; the legs leaving or reaching them are held only to
 * getting no closer than that point. */
static void check_keepouts(const ko_set *ko, pln_plan *p)
{
    p->keepout_m = p->keepout_inside_m = 0;
    p->keepout_legs = 0;
    double worst = 0, worst_in = 0;
    int wl = -1, wz = -1;
    for (int v = 0; v < p->n_vehicles; v++) {
        const pln_vehicle *pv = &p->vehicles[v];
        if (pv->n_legs == 0)
            continue;
        const pln_leg *l0 = &p->legs[pv->first_leg], *l1 = &p->legs[pv->first_leg + pv->n_legs - 1];
        ply_pt ends[2] = {{p->px[l0->first], p->py[l0->first]},
                          {p->px[l1->first + l1->n - 1], p->py[l1->first + l1->n - 1]}};
        for (int i = pv->first_leg; i < pv->first_leg + pv->n_legs; i++) {
            const pln_leg *l = &p->legs[i];
            double leg_m = 0, leg_in = 0, leg_worst = 0;
            int leg_z = -1;
            for (int k = 0; k < ko->n; k++) {
                double c = ko->z[k].clearance_m, extra = -KO_TOLERANCE_M;
                for (int q = 0; q < 2; q++) {
                    double d = ko_zone_distance(ko, k, ends[q].x, ends[q].y);
                    if (d < c && (i == pv->first_leg || i == pv->first_leg + pv->n_legs - 1))
                        extra = fmin(extra, fmax(d, 0) - c - KO_TOLERANCE_M);
                }
                double zm = 0, zin = 0;
                for (int j = 0; j + 1 < l->n; j++) {
                    ply_pt a = {p->px[l->first + j], p->py[l->first + j]};
                    ply_pt b = {p->px[l->first + j + 1], p->py[l->first + j + 1]};
                    double in = ko_segment_inside_zone(ko, k, a, b, extra);
                    if (in > 0) {
                        zm += in;
                        zin += ko_segment_inside_zone(ko, k, a, b, -c);
                    }
                }
                leg_m += zm;
                leg_in += zin;
                if (zm > leg_worst) {
                    leg_worst = zm;
                    leg_z = k;
                }
            }
            if (leg_m > 0) {
                p->keepout_legs++;
                p->keepout_m += leg_m;
                p->keepout_inside_m += leg_in;
                if (leg_worst > worst) {
                    worst = leg_worst;
                    worst_in = leg_in;
                    wl = i;
                    wz = leg_z;
                }
            }
        }
    }
    if (wl >= 0) {
        const pln_leg *l = &p->legs[wl];
        char w[160];
        snprintf(w, sizeof w, "keep-out: vehicle %d, leg %d (%s) runs %.1f m within %.0f m of %.48s (%.1f m inside)",
                 l->vehicle + 1, wl - p->vehicles[l->vehicle].first_leg + 1, pln_leg_kind_name(l->kind), worst,
                 ko->z[wz].clearance_m, ko->z[wz].name, worst_in);
        warn(p, w);
        if (p->keepout_legs > 1) {
            snprintf(w, sizeof w, "keep-out: %d legs in all run %.0f m within a clearance (%.0f m inside a zone)",
                     p->keepout_legs, p->keepout_m, p->keepout_inside_m);
            warn(p, w);
        }
    }
}

static void assess(const msn_mission *m, pln_plan *out)
{
    const msn_requirements *rq = &m->req;
    const msn_fleet *fl = &m->fleet;
    int nv = 0;
    for (int k = 0; k < out->n_vehicles; k++)
        nv += !out->lost[k];
    /* feasibility and the nearest fixes */
    out->energy_budget_wh = fl->endurance_wh * (1 - rq->energy_reserve);
    double max_s = rq->max_duration_h > 0 ? rq->max_duration_h * 3600 : INFINITY;
    out->shortfall_wh = fmax(0, out->energy_wh_max - out->energy_budget_wh);
    out->shortfall_s = isfinite(max_s) ? fmax(0, out->duration_s - max_s) : 0;
    out->feasible = out->shortfall_wh == 0 && out->shortfall_s == 0 && !out->cross_infeasible && out->keepout_m == 0 &&
                    out->unsearchable == 0;
    out->meets_requirements = out->feasible;
    for (int i = 0; i < out->n_areas; i++)
        if (out->areas[i].pod_shortfall > 0 || out->areas[i].unreached_short)
            out->meets_requirements = 0;
    if (out->shortfall_wh > 0 || out->shortfall_s > 0 || out->cross_infeasible) {
        /* the work that scales with the coverage: lanes and turns per area */
        double need = fmax(out->energy_wh_max / out->energy_budget_wh,
                           isfinite(max_s) ? out->duration_s / max_s : 0);
        /* more vehicles: the makespan falls about as 1/n */
        out->fix_vehicles = 0;
        for (int n2 = nv + 1; n2 <= PLN_MAX_VEHICLES; n2++)
            if (need * nv / n2 <= 1) {
                out->fix_vehicles = n2;
                break;
            }
        /* lower pod: the coverage length scales with C(pod), transits do not */
        double cov_frac = (out->coverage_length_m + 0) / fmax(1, out->coverage_length_m + out->transit_length_m);
        double C0 = det_coverage_for_pod(rq->law, rq->pod);
        double lo = 0, hi = rq->pod;
        out->fix_pod = 0;
        for (int it = 0; it < 60; it++) {
            double mid = 0.5 * (lo + hi);
            double scale = det_coverage_for_pod(rq->law, mid) / C0;
            double est = need * (1 - cov_frac + cov_frac * scale);
            if (est <= 1) {
                lo = mid;
                out->fix_pod = mid;
            } else {
                hi = mid;
            }
        }
        /* drop areas, lowest priority (highest number) first, by their share of work */
        double total = 0, share[MSN_MAX_AREAS] = {0};
        for (int i = 0; i < out->n_areas; i++) {
            share[out->areas[i].area] = out->areas[i].coverage_m;
            total += out->areas[i].coverage_m;
        }
        int dropped[MSN_MAX_AREAS] = {0};
        double left = total;
        out->fix_drop_areas = 0;
        for (int d2 = 0; d2 < m->n_areas - 1; d2++) {
            int worst = -1;
            for (int i = 0; i < m->n_areas; i++)
                if (!dropped[i] && (worst < 0 || m->areas[i].priority > m->areas[worst].priority))
                    worst = i;
            dropped[worst] = 1;
            left -= share[worst];
            if (need * (1 - cov_frac + cov_frac * left / fmax(total, 1)) <= 1) {
                out->fix_drop_areas = d2 + 1;
                break;
            }
        }
        char msg[160];
        if (out->shortfall_wh > 0) {
            snprintf(msg, sizeof msg, "energy: the busiest vehicle needs %.0f Wh, %.0f Wh more than the %.0f Wh budget (reserve kept)",
                     out->energy_wh_max, out->shortfall_wh, out->energy_budget_wh);
            warn(out, msg);
        }
        if (out->shortfall_s > 0) {
            snprintf(msg, sizeof msg, "duration: %.1f h, %.1f h over the %.1f h limit", out->duration_s / 3600,
                     out->shortfall_s / 3600, max_s / 3600);
            warn(out, msg);
        }
    }
}

/* How far a turn between antiparallel lanes w apart reaches beyond their ends. */
static double turn_reach_m(double w, double r)
{
    cov_dubins db;
    cov_dubins_path((ply_pt){0, 0}, 0, (ply_pt){0, w}, M_PI, r, &db);
    ply_pt pts[PLN_TURN_POINTS * 2];
    int n = cov_dubins_sample(&db, M_PI / 36, pts, PLN_TURN_POINTS * 2);
    double reach = 0;
    for (int i = 0; i < n; i++)
        reach = fmax(reach, pts[i].x);
    return reach;
}

static double halton(unsigned i, unsigned b);

/* The part of area a within a keep-out's clearance, m², and in *unreached_m2 the part
 * outside them that no lane's strip (half the line spacing either side) covers
 * (PLN_POD_SAMPLES Halton points of its bounding box). */
static double keepout_area(const msn_mission *m, const pln_plan *pl, const ko_set *ko, int a, double half,
                           double *unreached_m2)
{
    const ply_polygon *p = &m->areas[a].poly;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (int i = 0; i < ply_ring_size(p, 0); i++) {
        x0 = fmin(x0, p->pts[i].x);
        x1 = fmax(x1, p->pts[i].x);
        y0 = fmin(y0, p->pts[i].y);
        y1 = fmax(y1, p->pts[i].y);
    }
    /* over the shell: the area's own holes are keep-outs themselves */
    const ply_pt *q = p->pts;
    int n = ply_ring_size(p, 0), in_shell = 0, kept = 0, missed = 0;
    for (unsigned i = 1; i <= PLN_POD_SAMPLES; i++) {
        double x = x0 + (x1 - x0) * halton(i, 2), y = y0 + (y1 - y0) * halton(i, 3);
        int in = 0;
        for (int u = 0, w = n - 1; u < n; w = u++)
            if ((q[u].y > y) != (q[w].y > y) && x < q[w].x + (y - q[w].y) * (q[u].x - q[w].x) / (q[u].y - q[w].y))
                in = !in;
        if (!in)
            continue;
        in_shell++;
        if (ko_point_zone(ko, x, y, 0) >= 0) {
            kept++;
            continue;
        }
        int hit = 0;
        for (int li = 0; li < pl->n_legs && !hit; li++) {
            const pln_leg *l = &pl->legs[li];
            if (l->kind != PLN_LANE || l->area != a)
                continue;
            double ax = pl->px[l->first], ay = pl->py[l->first];
            double ex = pl->px[l->first + 1] - ax, ey = pl->py[l->first + 1] - ay, l2 = ex * ex + ey * ey;
            double t = l2 > 0 ? ((x - ax) * ex + (y - ay) * ey) / l2 : 0;
            t = t < 0 ? 0 : t > 1 ? 1 : t;
            hit = hypot(x - ax - t * ex, y - ay - t * ey) <= half;
        }
        missed += !hit;
    }
    double shell_m2 = fabs(ply_ring_area(p, 0));
    *unreached_m2 = in_shell ? shell_m2 * missed / in_shell : 0;
    return in_shell ? shell_m2 * kept / in_shell : 0;
}

/* ---- re-forming a partition within the modem's range (issue 22) -------------------- */

/* Which block of a tile's partition vehicle k flies: the leader takes the middle one,
 * so that the farthest block is half the tile away from it, not all of it. */
static int tile_block(int k, int nv)
{
    int mid = nv / 2;
    return k == 0 ? mid : k - 1 < mid ? k - 1 : k;
}

/* Lane l clipped to the along-track window [u0, u1] (u along heading θ), kept
 * in its own direction; 0 when less than a metre of it is inside. */
static int clip_lane(const cov_lane *l, double ux, double uy, double u0, double u1, cov_lane *out)
{
    double ua = l->a.x * ux + l->a.y * uy, ub = l->b.x * ux + l->b.y * uy;
    double lo = fmax(fmin(ua, ub), u0), hi = fmin(fmax(ua, ub), u1);
    if (hi - lo < 1.0 || fabs(ub - ua) < 1e-9)
        return 0;
    double fa = ((ua < ub ? lo : hi) - ua) / (ub - ua), fb = ((ua < ub ? hi : lo) - ua) / (ub - ua);
    *out = *l;
    out->a = (ply_pt){l->a.x + fa * (l->b.x - l->a.x), l->a.y + fa * (l->b.y - l->a.y)};
    out->b = (ply_pt){l->a.x + fb * (l->b.x - l->a.x), l->a.y + fb * (l->b.y - l->a.y)};
    return 1;
}

/* A lane's place across (v) and along (u) the lanes, for sorting into bands. */
typedef struct lane_key {
    double v, u;
    int i;
} lane_key;

static int lane_key_cmp(const void *pa, const void *pb)
{
    const lane_key *a = pa, *b = pb;
    if (a->v != b->v)
        return a->v < b->v ? -1 : 1;
    return (a->u > b->u) - (a->u < b->u);
}

/* One piece of vehicle k's work: lane L, joined to where it is by a turn, a transit or
 * nothing (running on). */
static void fly_piece(builder *b, int k, int ai, cov_lane L, double depth, double depth_transit, double spacing,
                      double r, ply_pt *pos, double *hdg, int *started, double *work)
{
    double gap = hypot(L.a.x - pos[k].x, L.a.y - pos[k].y);
    work[k] += gap + hypot(L.b.x - L.a.x, L.b.y - L.a.y);
    if (started[k] && gap < 1e-6) {
        /* running on from the last window, or along a contour: no connector */
    } else if (!started[k] || gap > 3 * spacing + 4 * r) {
        add_transit(b, pos[k], L.a, started[k] ? depth : depth_transit);
        b->p->legs[b->p->n_legs - 1].vehicle = k;
        b->p->legs[b->p->n_legs - 1].area = started[k] ? ai : -1;
    } else {
        add_turn(b, ai, pos[k], hdg[k], L.a, lane_heading(L.a, L.b), r, depth, 0);
        b->p->legs[b->p->n_legs - 1].vehicle = k;
    }
    ply_pt seg[2] = {L.a, L.b};
    if (add_leg(b, PLN_LANE, ai, seg, 2, depth, hypot(L.b.x - L.a.x, L.b.y - L.a.y)) >= 0)
        b->p->legs[b->p->n_legs - 1].vehicle = k;
    pos[k] = L.b;
    hdg[k] = lane_heading(L.a, L.b);
    started[k] = 1;
}

/* A partition re-formed into tiles: the area's scan lanes, whatever their cell, are
 * sorted across the sweep into bands at most tile_m wide, and each band is cut into
 * windows at most tile_m along the lanes. A band's lanes are shared once among all
 * the vehicles, in contiguous runs of the least makespan (cov_split_costs), the
 * leader's in the middle, each run made odd where it can be; then the group works the
 * band one window after another from the end nearer the leader, every vehicle flying
 * its run across the window and back in alternate directions, the first and the last
 * lane in the band's direction of travel, so that (with an odd run) it leaves each
 * window where its next begins and runs on into it. A hole's contour pass is flown
 * whole, in the window holding its middle, by the vehicle whose run lies nearest it.
 * The group works one window at a time, its members within about a window of the
 * leader instead of an area's lanes apart, at the price of a turn at every cut and a
 * transit between bands (both in the plan's time and energy). tp is the caller's work
 * buffer; 0 when the sort's memory cannot be had (the caller plans without tiles). */
static int fly_tiles(builder *b, const cov_plan *cp, cov_plan *tp, double tile_m, int ai, double depth,
                     double depth_transit, double spacing, double r, ply_pt *pos, double *hdg)
{
    int nv = b->p->n_vehicles, nl = cp->n_lanes;
    double ux = cos(cp->theta), uy = sin(cp->theta);
    lane_key *key = malloc((size_t)(nl > 0 ? nl : 1) * sizeof *key);
    lane_key *ring = malloc((size_t)(nl > 0 ? nl : 1) * sizeof *ring); /* contours: i first lane, count in u's place */
    int *ring_n = malloc((size_t)(nl > 0 ? nl : 1) * sizeof *ring_n);
    if (!key || !ring || !ring_n) {
        free(key);
        free(ring);
        free(ring_n);
        return 0;
    }
    int ns = 0, nr = 0;
    for (int i = 0; i < nl; i++) {
        const cov_lane *l = &cp->lanes[i];
        double mx = 0.5 * (l->a.x + l->b.x), my = 0.5 * (l->a.y + l->b.y);
        if (l->line >= 0) {
            key[ns++] = (lane_key){-mx * uy + my * ux, mx * ux + my * uy, i};
        } else if (nr > 0 && ring[nr - 1].i + ring_n[nr - 1] == i && cp->lanes[ring[nr - 1].i].cell == l->cell) {
            int n = ++ring_n[nr - 1];
            ring[nr - 1].v += (-mx * uy + my * ux - ring[nr - 1].v) / n;
            ring[nr - 1].u += (mx * ux + my * uy - ring[nr - 1].u) / n;
        } else {
            ring[nr] = (lane_key){-mx * uy + my * ux, mx * ux + my * uy, i};
            ring_n[nr++] = 1;
        }
    }
    qsort(key, (size_t)ns, sizeof *key, lane_key_cmp);
    int started[PLN_MAX_VEHICLES] = {0};
    double work[PLN_MAX_VEHICLES] = {0}; /* m flown and joined so far in this area */
    for (int s0 = 0; s0 < ns && !b->failed;) {
        int s1 = s0;
        double umin = INFINITY, umax = -INFINITY;
        for (; s1 < ns && key[s1].v - key[s0].v <= tile_m; s1++) {
            const cov_lane *l = &cp->lanes[key[s1].i];
            double ua = l->a.x * ux + l->a.y * uy, ub = l->b.x * ux + l->b.y * uy;
            umin = fmin(umin, fmin(ua, ub));
            umax = fmax(umax, fmax(ua, ub));
        }
        double vlo = s0 > 0 ? 0.5 * (key[s0 - 1].v + key[s0].v) : -INFINITY;
        double vhi = s1 < ns ? 0.5 * (key[s1 - 1].v + key[s1].v) : INFINITY;
        int nw = (int)ceil((umax - umin) / tile_m);
        if (nw < 1)
            nw = 1;
        double wl = (umax - umin) / nw;
        /* the band's direction of travel along u: from the end nearer the leader */
        double ul = pos[0].x * ux + pos[0].y * uy;
        double dir = fabs(ul - umin) <= fabs(ul - umax) ? 1 : -1;
        for (int w = 0; w < nw && !b->failed; w++) {
            int ww = dir > 0 ? w : nw - 1 - w;
            double u0 = umin + ww * wl, u1 = umin + (ww + 1) * wl;
            /* the window's pieces, across the band in order, shared in runs */
            memcpy(tp, cp, offsetof(cov_plan, lanes));
            tp->n_lanes = 0;
            for (int j = s0; j < s1; j++)
                tp->n_lanes += clip_lane(&cp->lanes[key[j].i], ux, uy, u0, u1, &tp->lanes[tp->n_lanes]);
            cov_split fo, pa;
            cov_split_costs(tp, nv, tp->spacing_m, r, NULL, &fo, &pa);
            for (int k = 0; k + 1 < nv; k++)
                if (pa.n_lanes[k] > 0 && pa.n_lanes[k] % 2 == 0 && pa.n_lanes[k + 1] > 1) {
                    pa.n_lanes[k]++;
                    pa.n_lanes[k + 1]--;
                    pa.first_lane[k + 1]++;
                }
            for (int k = 0; k < nv && !b->failed; k++) {
                int bk = tile_block(k, nv), n = pa.n_lanes[bk];
                if (n == 0)
                    continue;
                const cov_lane *fa = &tp->lanes[pa.first_lane[bk]], *la = fa + n - 1;
                /* from the run's end lane nearer */
                int forward = fabs((fa->a.x - pos[k].x) * uy - (fa->a.y - pos[k].y) * ux) <=
                              fabs((la->a.x - pos[k].x) * uy - (la->a.y - pos[k].y) * ux);
                for (int j = 0; j < n && !b->failed; j++) {
                    cov_lane L = forward ? fa[j] : la[-j];
                    double want = j % 2 ? -dir : dir;
                    if (((L.b.x - L.a.x) * ux + (L.b.y - L.a.y) * uy) * want < 0) {
                        ply_pt t = L.a;
                        L.a = L.b;
                        L.b = t;
                    }
                    fly_piece(b, k, ai, L, depth, depth_transit, spacing, r, pos, hdg, started, work);
                }
            }
            /* the contours whose middle is in this window */
            for (int q = 0; q < nr && !b->failed; q++) {
                int wq = (int)floor((ring[q].u - umin) / wl);
                wq = wq < 0 ? 0 : wq >= nw ? nw - 1 : wq;
                if (ring[q].v < vlo || ring[q].v >= vhi || wq != ww)
                    continue;
                /* to the vehicle that would be done with it soonest: the least work so
                 * far plus the way there (the rings are long; the runs are balanced) */
                int who = 0;
                double best = INFINITY;
                ply_pt ra = cp->lanes[ring[q].i].a;
                for (int k = 0; k < nv; k++) {
                    double c = work[k] + hypot(ra.x - pos[k].x, ra.y - pos[k].y);
                    if (c < best) {
                        best = c;
                        who = k;
                    }
                }
                for (int j = 0; j < ring_n[q] && !b->failed; j++)
                    fly_piece(b, who, ai, cp->lanes[ring[q].i + j], depth, depth_transit, spacing, r, pos, hdg, started, work);
            }
        }
        s0 = s1;
    }
    free(key);
    free(ring);
    free(ring_n);
    return 1;
}

/* The plan, with the partition's lanes worked in tiles of tile_m (0: as one). */
static shl_code plan_with(const msn_mission *m, const veh_model *vm, pln_plan *out, double tile_m, const double *nav_margin,
                          shl_err *e)
{
    memset(out, 0, offsetof(pln_plan, legs));
    const msn_requirements *rq = &m->req;
    const msn_fleet *fl = &m->fleet;
    int nv = fl->count;
    if (nv < 1 || nv > PLN_MAX_VEHICLES)
        return shl_fail(e, SHL_EINVAL, "fleet.count", "1..%d vehicles", PLN_MAX_VEHICLES);
    if (m->n_areas < 1)
        return shl_fail(e, SHL_EINVAL, "areas", "no areas to search");
    double U = fl->cruise_speed_mps;

    /* spacing from the hardest object */
    double W = det_sweep_width(rq, NULL);
    for (int i = 0; i < m->n_objects; i++)
        W = fmin(W, det_sweep_width(rq, &m->objects[i]));
    if (!(W > 0))
        return shl_fail(e, SHL_EINVAL, "requirements.range_m", "the sensor's sweep width is zero: check range and nadir gap");
    /* A column flies every lane with every vehicle, one behind the other: n independent
     * looks, so each look needs only pod_1 = 1 − (1 − pod)^(1/n) and the lanes can be
     * that much wider apart. Other formations share the lanes out. */
    int column = fl->formation == MSN_COLUMN && nv > 1;
    int looks = column ? nv : 1;
    msn_requirements rq_look = *rq;
    if (column)
        rq_look.pod = 1 - pow(1 - rq->pod, 1.0 / looks);
    /* a side-scan's spacing and pod come from its lateral range curve, swath ends and
     * nadir gap included (det_pod_sidescan), so the runs can deliver what is promised;
     * other sensors use the laws' closed forms */
    int sidescan = rq->sensor == MSN_SIDESCAN;
    double spacing;
    if (sidescan) {
        spacing = det_spacing_sidescan(&rq_look, 1.0);
        for (int i = 0; i < m->n_objects; i++)
            spacing = fmin(spacing, det_spacing_sidescan(&rq_look, m->objects[i].detectability));
    } else {
        spacing = det_spacing(&rq_look, W);
    }
    out->sweep_width_m = W;
    out->spacing_m = spacing;
    out->p_all_found = 1;
    double r = pln_turn_radius(vm, U);
    if (!(r > 0)) {
        r = 2 * vm->def.length_m;
        warn(out, "the vehicle's turning radius could not be simulated; assumed two hull lengths");
    }
    out->turn_radius_m = r;
    out->cruise_power_w = pln_cruise_power(vm, U, fl->hotel_w, fl->payload_w);
    double depth_transit = PLN_TRANSIT_DEPTH(m);

    int order[MSN_MAX_AREAS];
    order_areas(m, order);

    builder b = {out, m, e, 0, NULL, r + ZONE_MARGIN_M};
    ply_pt pos[PLN_MAX_VEHICLES];
    double hdg[PLN_MAX_VEHICLES] = {0}; /* heading of the lane last flown */
    ply_pt launch = {m->launch_x, m->launch_y};
    out->n_vehicles = nv;
    for (int k = 0; k < nv; k++) {
        pos[k] = launch;
        out->vehicles[k].id = k;
        out->vehicles[k].leader = k == 0;
    }
    cov_plan *cp = malloc(sizeof *cp);
    cov_plan *tp = tile_m > 0 ? malloc(sizeof *tp) : NULL;
    ko_set *ko = malloc(sizeof *ko);
    if (!cp || !ko || (tile_m > 0 && !tp)) {
        free(cp);
        free(tp);
        free(ko);
        return shl_fail(e, SHL_ENOMEM, "plan", "out of memory for the coverage plan");
    }
    shl_code krc = ko_build(m, NAN, vm->def.length_m, ko, e);
    if (krc) {
        free(cp);
        free(tp);
        free(ko);
        return krc;
    }
    b.ko = ko;
    out->clearance_m = ko->clearance_m;
    /* how far beyond a lane's end its turn reaches, and a turning radius more for the
     * vehicle's overshoot flying it (measured: up to about 5 m for a REMUS 100 turning
     * on a 35 m spacing): lanes end that much short of a keep-out (a formation's outer
     * turns run out farther still) */
    int nest = fl->formation != MSN_PARTITION && fl->formation != MSN_COLUMN && nv > 1
                   ? (nv < PLN_FORMATION_MAX ? nv : PLN_FORMATION_MAX) - 1 : 0;
    double turn_reach = fmax(turn_reach_m(spacing, r), r) + PLN_TURN_NEST_M * nest + r + 1.0;
    son_def sonar = son_def_default();
    for (int oi = 0; oi < m->n_areas && !b.failed; oi++) {
        int ai = order[oi];
        const msn_area *ar = &m->areas[ai];
        double depth = ar->hydrology.depth_m - rq->altitude_m; /* fly at the survey altitude */
        if (depth < 1)
            depth = 1;
        /* what the water lets the side-scan see here (sonar.h): reported, and planned
         * with when the mission asks and it is less than the setting */
        son_perf sp_w;
        int have_w = sidescan && son_performance(&sonar, &ar->hydrology, rq->altitude_m, rq->range_m, &sp_w, e) == SHL_OK;
        shl_err_clear(e);
        msn_requirements rq_area = *rq;
        double spacing_area = spacing;
        if (have_w && rq->range_from_water && sp_w.range_m < rq->range_m) {
            rq_area.range_m = sp_w.range_m;
            if (rq_area.nadir_gap_m >= 2 * rq_area.range_m)
                rq_area.nadir_gap_m = rq_area.range_m;
            msn_requirements rl = rq_look;
            rl.range_m = rq_area.range_m;
            rl.nadir_gap_m = rq_area.nadir_gap_m;
            spacing_area = det_spacing_sidescan(&rl, 1.0);
            for (int i = 0; i < m->n_objects; i++)
                spacing_area = fmin(spacing_area, det_spacing_sidescan(&rl, m->objects[i].detectability));
            spacing_area = fmin(spacing_area, spacing);
        }
        /* lanes 2e closer where the navigation error would open gaps (plan_nav) */
        double widen = nav_margin ? nav_margin[ai] : 0;
        if (widen > 0)
            spacing_area = fmax(DET_MIN_SPACING_M, spacing_area - 2 * widen);
        cov_def cd;
        memset(&cd, 0, sizeof cd);
        cd.spacing_m = spacing_area;
        cd.turn_radius_m = r;
        cd.start_x = pos[0].x;
        cd.start_y = pos[0].y;
        cd.keepout = ko;
        cd.keepout_end_m = turn_reach;
        shl_code rc = cov_plan_area(&ar->poly, &cd, cp, e);
        if (rc) {
            char f[64];
            snprintf(f, sizeof f, "areas.features[%d]", ai);
            snprintf(e->field, sizeof e->field, "%s", f);
            free(cp);
            free(tp);
            free(ko);
            return rc;
        }
        if (cp->n_lanes == 0) {
            char w[160];
            snprintf(w, sizeof w, "%.60s: nothing to search outside the keep-outs and their %.0f m clearance", ar->name,
                     ko->clearance_m);
            warn(out, w);
            out->unsearchable++;
        }
        double sp = cp->spacing_m; /* what is flown: the lanes spread evenly, ≤ spacing */
        cov_split fo, pa;
        cov_split_costs(cp, nv, sp, r, &launch, &fo, &pa);
        pln_area_summary *as = &out->areas[out->n_areas++];
        as->area = ai;
        as->sweep_angle_rad = cp->theta;
        as->line_spacing_m = sp;
        as->coverage_factor = W / sp;
        as->sonar_limit = have_w ? (int)sp_w.limit : -1;
        as->sonar_range_m = have_w ? sp_w.range_m : NAN;
        as->sonar_acoustic_m = have_w ? sp_w.acoustic_range_m : NAN;
        as->sonar_geometric_m = have_w ? sp_w.geometric_range_m : NAN;
        as->sonar_absorption_db_km = have_w ? sp_w.absorption_db_km : NAN;
        as->range_planned_m = rq_area.range_m;
        as->nav_margin_m = widen;
        if (have_w && rq->range_from_water && sp_w.range_m < rq->range_m) {
            char w[160];
            snprintf(w, sizeof w, "%.40s: the water lets the side-scan see %.0f of its %.0f m (%s): planned with it",
                     ar->name, sp_w.range_m, rq->range_m, son_limit_name(sp_w.limit));
            warn(out, w);
        }
        double one = sidescan ? det_pod_sidescan(rq->law, rq_area.range_m, rq_area.nadir_gap_m, sp, 1.0)
                              : det_pod(rq->law, W / sp);
        as->pod_interior = 1 - pow(1 - one, looks);
        as->lanes = cp->n_lanes;
        as->cells = cp->n_cells;
        as->coverage_m = cp->lane_length_m;
        as->path_m = cp->path_length_m;
        as->lower_bound_m = cp->lower_bound_m;
        as->formation_makespan_m = fo.makespan_m;
        as->partition_makespan_m = pa.makespan_m;
        /* each object class expected here, at the spacing flown: its own sweep width */
        for (int o = 0; o < m->n_objects; o++) {
            const msn_object *ob = &m->objects[o];
            int here = ob->n_areas == 0;
            for (int q = 0; q < ob->n_areas; q++)
                here |= ob->area[q] == ai;
            if (!here)
                continue;
            double one_o = sidescan ? det_pod_sidescan(rq->law, rq_area.range_m, rq_area.nadir_gap_m, sp, ob->detectability)
                                    : det_pod(rq->law, det_sweep_width(rq, ob) / sp);
            double pod = 1 - pow(1 - one_o, looks);
            as->object[as->n_objects] = o;
            as->object_pod_interior[as->n_objects++] = pod;
        }
        if (tp && fl->formation == MSN_PARTITION && nv > 1 &&
            fly_tiles(&b, cp, tp, tile_m, ai, depth, depth_transit, spacing, r, pos, hdg))
            continue;
        int formation = fl->formation != MSN_PARTITION && !column && nv > 1;
        /* a fleet larger than one formation flies as sub-groups of at most
         * PLN_FORMATION_MAX: the lanes are first partitioned among the sub-groups,
         * then each sub-group sweeps its block in formation */
        int groups = formation ? (nv + PLN_FORMATION_MAX - 1) / PLN_FORMATION_MAX : 1;
        cov_split gpa, gfo;
        if (groups > 1)
            cov_split_costs(cp, groups, sp, r, &launch, &gfo, &gpa);
        for (int k = 0; k < nv && !b.failed; k++) {
            /* the lanes of vehicle k, in the order it flies them */
            int first = 0, count = 0, stride = 1, block_first = 0, block_n = cp->n_lanes;
            int g = 0, gsize = nv, kk = k;
            if (groups > 1) {
                g = k * groups / nv; /* sub-group of vehicle k */
                int g0 = (g * nv + groups - 1) / groups, g1 = ((g + 1) * nv + groups - 1) / groups;
                gsize = g1 - g0;
                kk = k - g0;
                block_first = gpa.first_lane[g];
                block_n = gpa.n_lanes[g];
                out->vehicles[k].leader = kk == 0; /* each sub-group has its leader */
            }
            if (nv == 1 || column) {
                count = cp->n_lanes; /* a column: everyone flies every lane */
            } else if (formation) {
                first = block_first;
                stride = gsize;
                count = kk < block_n ? (block_n + gsize - 1) / gsize : 0; /* the group's sweeps */
            } else {
                first = pa.first_lane[k];
                count = pa.n_lanes[k];
            }
            int prev_li = -1; /* the lane this vehicle flew last in this area */
            for (int j = 0; j < count && !b.failed; j++) {
                int li = first + j * stride;
                if (formation) {
                    /* the abreast group reverses at each end of its sweep, so its slots
                     * mirror: the vehicle outside on one sweep is outside in the turn
                     * and on the next, and with the outer turns run out farther the
                     * group's turns nest instead of crossing */
                    int gj = block_n - j * gsize < gsize ? block_n - j * gsize : gsize;
                    int slot = j % 2 ? gj - 1 - kk : kk;
                    if (slot < 0 || slot >= gj)
                        continue;
                    li = block_first + j * gsize + slot;
                }
                cov_lane L = cp->lanes[li];
                if (formation) {
                    /* abreast: the whole group flies one way, and the groups alternate
                     * (group g along the first lane's heading when g is even) */
                    const cov_lane *l0 = &cp->lanes[block_first];
                    double dg = lane_heading(l0->a, l0->b) + (j % 2 ? M_PI : 0);
                    double dl = lane_heading(L.a, L.b);
                    if (cos(dg - dl) < 0) {
                        ply_pt tmp = L.a;
                        L.a = L.b;
                        L.b = tmp;
                    }
                }
                /* a new cell, or a long way to the next lane: a routed transit (which
                 * goes round holes and zones); otherwise a turn */
                int started = prev_li >= 0;
                int new_cell = started && cp->lanes[prev_li].cell != L.cell;
                double gap = hypot(L.a.x - pos[k].x, L.a.y - pos[k].y);
                if (started && gap < 1e-6) {
                    /* contiguous (a hole contour): no connector */
                } else if (!started || new_cell || gap > 3 * spacing * stride + 4 * r) {
                    add_transit(&b, pos[k], L.a, started ? depth : depth_transit);
                    b.p->legs[b.p->n_legs - 1].vehicle = k;
                    b.p->legs[b.p->n_legs - 1].area = started ? ai : -1;
                } else {
                    /* in formation the group turns together: the turn across more
                     * lanes runs out farther, PLN_TURN_NEST_M per lane pair, so the
                     * crossings are nested (no vehicle crosses another's path) */
                    double ext = 0;
                    if (formation && prev_li >= 0) {
                        int crossed = abs(li - prev_li);
                        ext = PLN_TURN_NEST_M * ((crossed - 1) / 2);
                    }
                    add_turn(&b, ai, pos[k], hdg[k], L.a, lane_heading(L.a, L.b), r, depth, ext);
                    b.p->legs[b.p->n_legs - 1].vehicle = k;
                }
                ply_pt seg[2] = {L.a, L.b};
                double len = hypot(L.b.x - L.a.x, L.b.y - L.a.y);
                if (add_leg(&b, PLN_LANE, ai, seg, 2, depth, len) >= 0)
                    b.p->legs[b.p->n_legs - 1].vehicle = k;
                pos[k] = L.b;
                hdg[k] = lane_heading(L.a, L.b);
                prev_li = li;
            }
        }
    }
    free(cp);
    free(tp);
    if (b.failed) {
        free(ko);
        return SHL_ERANGE;
    }
    if (out->unsearchable == m->n_areas) {
        shl_fail(e, SHL_EINVAL, m->req.clearance_m >= 0 ? "requirements.clearance_m" : "exclusions",
                 "no area is left to search outside the keep-outs and their %.0f m clearance (%d zones): "
                 "a smaller clearance, or exclusions that leave part of an area",
                 ko->clearance_m, ko->n);
        free(ko);
        return SHL_EINVAL;
    }
    /* what the lanes as laid deliver, edges included */
    for (int i = 0; i < out->n_areas; i++) {
        pln_area_summary *as = &out->areas[i];
        double laid = pln_laid_pod(m, out, as->area, 1.0);
        as->pod_expected = isfinite(laid) ? laid : as->pod_interior;
        for (int q = 0; q < as->n_objects; q++) {
            double dq = m->objects[as->object[q]].detectability;
            double lo = dq == 1.0 ? laid : pln_laid_pod(m, out, as->area, dq);
            as->object_pod[q] = isfinite(lo) ? lo : as->object_pod_interior[q];
        }
        as->pod_shortfall = fmax(0, rq->pod - as->pod_expected);
        as->keepout_m2 = keepout_area(m, out, ko, as->area, 0.5 * as->line_spacing_m + 0.5, &as->unreached_m2);
        if (as->pod_shortfall > 0) {
            char w[160];
            snprintf(w, sizeof w, "%s: pod %.3f as laid, below the %.3f required (%.3f between lanes)%s",
                     m->areas[as->area].name, as->pod_expected, rq->pod, as->pod_interior,
                     as->keepout_m2 > 0 ? "; keep-outs take part of the area" : ": the edge strips see fewer swaths");
            warn(out, w);
        }
        /* what the strips leave of the part the keep-outs allow, when more than the
         * PLN_UNREACHED_MAX a survey can shrug off: said, and the requirements not met */
        double allowed = m->areas[as->area].area_m2 - as->keepout_m2;
        if (allowed > 0 && as->unreached_m2 > PLN_UNREACHED_MAX * allowed) {
            char w[160];
            snprintf(w, sizeof w, "%.60s: %.0f m² (%.2f %%) outside the keep-outs is reached by no lane", m->areas[as->area].name,
                     as->unreached_m2, 100 * as->unreached_m2 / allowed);
            warn(out, w);
            as->unreached_short = 1;
        }
    }
    /* an object class counted once, at the weakest pod among the areas it may be in
     * (conservative: where it lies is not known); independent objects multiply */
    for (int o = 0; o < m->n_objects; o++) {
        double pod = INFINITY;
        for (int i = 0; i < out->n_areas; i++)
            for (int q = 0; q < out->areas[i].n_objects; q++)
                if (out->areas[i].object[q] == o)
                    pod = fmin(pod, out->areas[i].object_pod[q]);
        if (!isfinite(pod))
            continue;
        out->p_all_found *= pow(pod, m->objects[o].expected_count);
        out->expected_detections += pod * m->objects[o].expected_count;
    }
    for (int k = 0; k < nv; k++) {
        add_transit(&b, pos[k], launch, depth_transit); /* back to the recovery point */
        if (!b.failed)
            b.p->legs[b.p->n_legs - 1].vehicle = k;
    }
    if (b.failed) {
        free(ko);
        return SHL_ERANGE;
    }

    if (rq->document_contacts) {
        out->doc_pattern_m = doc_pattern_length(m);
        for (int i = 0; i < out->n_areas; i++) {
            const pln_area_summary *as = &out->areas[i];
            double n = 0;
            for (int q = 0; q < as->n_objects; q++)
                n += as->object_pod[q] * m->objects[as->object[q]].expected_count;
            if (m->fleet.formation != MSN_PARTITION && nv > 1) {
                /* a formation: the rehearsals achieve the pattern each plus the tour
                 * between them (issue 23: three-areas within 2 % over seeds 5-7), the
                 * others holding their place on the leader's progress meanwhile */
                out->documentation_m += n * out->doc_pattern_m + 0.7124 * sqrt(n * m->areas[as->area].area_m2);
                continue;
            }
            if (sidescan)
                n += PLN_FALSE_ALARMS_PER_KM2 * as->coverage_m * (2 * rq->range_m - rq->nadir_gap_m) * 1e-6;
            double lane = as->lanes > 0 ? as->coverage_m / as->lanes : 0;
            out->documentation_m += n * (out->doc_pattern_m + lane);
            out->documentation_n += n;
        }
        out->documentation_s = out->documentation_m / U;
    }
    if (group_legs(out, e)) {
        free(ko);
        return SHL_ENOMEM;
    }
    retime(m, out);
    if (out->cross_infeasible)
        warn(out, "a current across some legs reaches the cruise speed: the vehicles cannot hold those tracks");
    check_keepouts(ko, out);
    free(ko);
    assess(m, out);
    /* the navigation budget along the legs as timed (navplan.h) */
    nav_def nd = nav_def_default();
    com_def ac = com_def_acoustic(), ra = com_def_radio();
    npl_predict(m, out, &nd, &ac, &ra, NAV_USBL_FIX_S);
    /* the links along the same legs (commsplan.h) */
    cpl_plan(m, out, &ac, &ra);
    if (out->comms.beyond_range) {
        const pln_comms *c = &out->comms;
        char w[160];
        snprintf(w, sizeof w, "comms: vehicle %d gets %.0f m from the leader at %.0f s, beyond the modem's %.0f m (%s), "
                              "%.0f s out of reach with the relays",
                 c->lead_spread_vehicle + 1, c->lead_spread_m, c->lead_spread_t_s, c->range_m,
                 c->water_limits ? "the water" : "its setting", c->unreached_total_s);
        warn(out, w);
    }
    if (out->comms.slot_min_s > COM_SLOT_S) {
        char w[160];
        snprintf(w, sizeof w, "comms: a %.1f s TDMA slot is needed, longer than the group's %.1f s", out->comms.slot_min_s,
                 COM_SLOT_S);
        warn(out, w);
    }
    if (!out->nav.within_budget) {
        char w[160];
        snprintf(w, sizeof w, "navigation: the predicted error reaches %.1f m (2σ) against the %.1f m budget where no fix "
                              "is planned (%s)", out->nav.predicted_max_m, out->nav.budget_m,
                 m->req.surfacing ? "bottom lock lost on a transit" : "no surfacing allowed");
        warn(out, w);
    }
    if (out->nav.n_surfacings > PLN_MAX_SURFACINGS) {
        char w[160];
        snprintf(w, sizeof w, "navigation: %d GNSS surfacings needed; the runs fly the first %d", out->nav.n_surfacings,
                 PLN_MAX_SURFACINGS);
        warn(out, w);
    }
    return SHL_OK;
}

double pln_area_swath_m(const msn_mission *m, const pln_plan *p, int i)
{
    const pln_area_summary *a = &p->areas[i];
    double R = a->range_planned_m > 0 ? a->range_planned_m : m->req.range_m;
    return m->req.sensor == MSN_SIDESCAN ? 2 * R - m->req.nadir_gap_m : p->sweep_width_m;
}

/* plan_with, and where no surfacing is allowed (requirements.surfacing false) and the
 * buoy's fixes leave an area's predicted error (2σ across the track, navplan.h) past
 * the budget — where a surfacing would otherwise be scheduled — and past what its
 * lanes' overlap absorbs, (W − S)/2, the lanes laid closer by the excess on each side
 * (PLANNING-NOTES §3's 2e) and planned again: the longer survey drifts a little more,
 * so until the overlap holds, PLN_WIDEN_ROUNDS at most. */
static shl_code plan_nav(const msn_mission *m, const veh_model *vm, pln_plan *out, double tile_m, shl_err *e)
{
    shl_code rc = plan_with(m, vm, out, tile_m, NULL, e);
    if (rc || m->req.surfacing)
        return rc;
    double margin[MSN_MAX_AREAS] = {0}, first_spacing[MSN_MAX_AREAS] = {0}, first_s = out->duration_s;
    for (int i = 0; i < out->n_areas; i++)
        first_spacing[out->areas[i].area] = out->areas[i].line_spacing_m;
    /* scarce: the fixes the buoy gives leave the error past the budget, where a GNSS
     * surfacing would have been scheduled */
    int scarce[MSN_MAX_AREAS] = {0};
    for (int i = 0; i < out->n_areas; i++)
        scarce[out->areas[i].area] = out->nav.area_max_m[out->areas[i].area] > out->nav.budget_m;
    pln_plan *trial = NULL;
    int widened = 0, short_of = 0;
    for (int round = 0; round < PLN_WIDEN_ROUNDS; round++) {
        int more = 0;
        for (int i = 0; i < out->n_areas; i++) {
            const pln_area_summary *a = &out->areas[i];
            if (!scarce[a->area])
                continue;
            double W = pln_area_swath_m(m, out, i);
            double excess = out->nav.area_max_m[a->area] - 0.5 * (W - a->line_spacing_m);
            /* at most down to PLN_WIDEN_MIN_SHARE of the spacing: an error nearer half the
             * swath wants fixes, not lanes (the survey would double and still leave gaps),
             * so an area the first round cannot hold is left as laid, with the warning */
            double cap = 0.5 * (1 - PLN_WIDEN_MIN_SHARE) * first_spacing[a->area];
            if (excess > PLN_WIDEN_TOL_M && margin[a->area] < cap - PLN_WIDEN_TOL_M &&
                (round > 0 || excess <= cap)) {
                margin[a->area] = fmin(cap, margin[a->area] + excess);
                more = 1;
            }
        }
        if (!more)
            break;
        if (!trial && !(trial = malloc(sizeof *trial)))
            break; /* the plan as laid stands, with the budget's warning */
        shl_err te = {0};
        if (plan_with(m, vm, trial, tile_m, margin, &te) != SHL_OK)
            break;
        memcpy(out, trial, sizeof *out);
        widened = 1;
    }
    free(trial);
    for (int i = 0; i < out->n_areas; i++) {
        const pln_area_summary *a = &out->areas[i];
        if (!scarce[a->area])
            continue;
        double err = out->nav.area_max_m[a->area], absorbs = 0.5 * (pln_area_swath_m(m, out, i) - a->line_spacing_m);
        int holds = err <= absorbs + PLN_WIDEN_TOL_M;
        short_of += !holds;
        char w[160];
        if (a->nav_margin_m > 0)
            snprintf(w, sizeof w, "%.40s: no surfacing and few fixes: lanes %.1f m apart (was %.1f) for a %.1f m error%s",
                     m->areas[a->area].name, a->line_spacing_m, first_spacing[a->area], err,
                     holds ? "" : ", still past the overlap");
        else if (!holds)
            snprintf(w, sizeof w, "%.40s: no surfacing and few fixes: a %.1f m error passes the %.1f m the overlap "
                                  "absorbs, too far for closer lanes: gaps likely", m->areas[a->area].name, err, absorbs);
        else
            continue;
        warn(out, w);
    }
    if (widened) {
        char w[160];
        snprintf(w, sizeof w, "navigation: the overlap widened for the predicted error: %+.0f s%s",
                 out->duration_s - first_s, short_of ? "; the error still passes it somewhere" : "");
        warn(out, w);
    }
    return SHL_OK;
}

/* How much of the leader's reach a plan misses: member-seconds beyond the leader and
 * its relay, then the widest member-to-leader distance. */
static int reaches_better(const pln_comms *a, const pln_comms *b)
{
    if (a->unreached_total_s != b->unreached_total_s)
        return a->unreached_total_s < b->unreached_total_s;
    return a->lead_spread_m < b->lead_spread_m;
}

static double energy_max(const pln_plan *p)
{
    double e = 0;
    for (int k = 0; k < p->n_vehicles; k++)
        e = fmax(e, p->vehicles[k].energy_wh);
    return e;
}

shl_code pln_plan_mission(const msn_mission *m, const veh_model *vm, pln_plan *out, shl_err *e)
{
    shl_code rc = plan_nav(m, vm, out, 0, e);
    if (rc || m->fleet.formation != MSN_PARTITION || out->n_vehicles < 2 || !out->comms.beyond_range)
        return rc;
    /* a partition whose members get out of the leader's reach, even through a relay:
     * re-formed to work in tiles, the largest (fewest cuts) that brings every member
     * within reach, else the one that leaves the least out of it */
    pln_plan *trial = malloc(sizeof *trial), *best = malloc(sizeof *best);
    if (!trial || !best) {
        free(trial);
        free(best);
        return SHL_OK; /* the plan as first laid stands, with its warning */
    }
    double range = out->comms.range_m, best_tile = 0;
    static const double share[] = {2.0, 1.5, 1.0, 0.75, 0.5};
    for (size_t i = 0; i < sizeof share / sizeof share[0]; i++) {
        shl_err te = {0};
        if (plan_nav(m, vm, trial, share[i] * range, &te) != SHL_OK)
            continue;
        if (!reaches_better(&trial->comms, best_tile > 0 ? &best->comms : &out->comms))
            continue;
        memcpy(best, trial, sizeof *best);
        best_tile = share[i] * range;
        if (!best->comms.beyond_range)
            break;
    }
    free(trial);
    if (best_tile > 0) {
        /* taken only if it keeps within the limits, or within what the plan as first
         * laid already needed: the reach is not bought with a plan that cannot be flown */
        double e0 = energy_max(out), e1 = energy_max(best);
        double t_lim = m->req.max_duration_h * 3600;
        int fits = e1 <= fmax(out->energy_budget_wh, e0) && (!(t_lim > 0) || best->duration_s <= fmax(t_lim, out->duration_s));
        pln_comms before = out->comms;
        double before_s = out->duration_s;
        char w[160];
        if (fits) {
            memcpy(out, best, sizeof *out);
            snprintf(w, sizeof w, "comms: re-formed to work in %.0f m tiles: widest %.0f m from the leader (was %.0f m), "
                                  "%d relayed, %+.0f s", best_tile, out->comms.lead_spread_m, before.lead_spread_m,
                     out->comms.n_relayed, out->duration_s - before_s);
        } else {
            snprintf(w, sizeof w, "comms: working in %.0f m tiles would bring it to %.0f m and %.0f s out of reach, but "
                                  "needs %.0f Wh and %.1f h: not re-formed", best_tile, best->comms.lead_spread_m,
                     best->comms.unreached_total_s, e1, best->duration_s / 3600);
        }
        pln_comms *c = &out->comms;
        c->reformed = fits;
        c->reform_tile_m = best_tile;
        c->before_spread_m = before.lead_spread_m;
        c->before_unreached_s = before.unreached_total_s;
        c->before_duration_s = before_s;
        c->offer_spread_m = best->comms.lead_spread_m;
        c->offer_unreached_s = best->comms.unreached_total_s;
        c->offer_duration_s = best->duration_s;
        c->offer_energy_wh = e1;
        warn(out, w);
    }
    free(best);
    return SHL_OK;
}

/* ---- replanning ------------------------------------------------------------------- */

/* Copies vehicle k's legs [from, to) of `src` into the plan being rebuilt. */
static void copy_legs(builder *b, const pln_plan *src, int from, int to)
{
    for (int i = from; i < to && !b->failed; i++) {
        const pln_leg *l = &src->legs[i];
        ply_pt pts[64];
        int n = l->n < 64 ? l->n : 64;
        for (int j = 0; j < n; j++) {
            pts[j].x = src->px[l->first + j];
            pts[j].y = src->py[l->first + j];
        }
        int at = add_leg(b, l->kind, l->area, pts, n, src->pz[l->first], l->length_m);
        if (at >= 0)
            b->p->legs[at].vehicle = l->vehicle;
    }
}

static ply_pt leg_end(const pln_plan *p, const pln_leg *l)
{
    ply_pt q = {p->px[l->first + l->n - 1], p->py[l->first + l->n - 1]};
    return q;
}

/* Replanning rebuilds the legs from a snapshot of the plan: rebuild_begin takes the
 * snapshot and empties the legs, rebuild_end restores it on failure or regroups and
 * retimes the new legs. */
static pln_plan *rebuild_begin(pln_plan *plan, shl_err *e)
{
    pln_plan *src = malloc(sizeof *src);
    if (!src) {
        shl_fail(e, SHL_ENOMEM, "plan", "out of memory");
        return NULL;
    }
    memcpy(src, plan, sizeof *src);
    plan->n_legs = plan->n_points = 0;
    return src;
}

static shl_code rebuild_end(const msn_mission *m, pln_plan *plan, pln_plan *src, builder *b, shl_err *e)
{
    if (b->failed) {
        memcpy(plan, src, sizeof *src);
        free(src);
        free((void *)b->ko);
        b->ko = NULL;
        return SHL_ERANGE;
    }
    free(src);
    shl_code rc = group_legs(plan, e) ? SHL_ENOMEM : SHL_OK;
    if (rc == SHL_OK)
        retime(m, plan);
    if (rc != SHL_OK) {
        free((void *)b->ko);
        b->ko = NULL;
    }
    return rc;
}

/* A replan is held to the keep-outs the plan was made with (its clearance). */
static shl_code replan_keepouts(builder *b, const pln_plan *plan)
{
    ko_set *ko = malloc(sizeof *ko);
    if (!ko)
        return shl_fail(b->e, SHL_ENOMEM, "plan", "out of memory");
    shl_code rc = ko_build(b->m, plan->clearance_m, NAN, ko, b->e);
    if (rc) {
        free(ko);
        return rc;
    }
    b->ko = ko;
    return SHL_OK;
}

/* After a replan: the self-check on the new legs, and the keep-outs freed. */
static void replan_done(builder *b)
{
    check_keepouts(b->ko, b->p);
    free((void *)b->ko);
    b->ko = NULL;
}

/* The radical inverse of i in base b: the Halton sequence's coordinate. */
static double halton(unsigned i, unsigned b)
{
    double f = 1, r = 0;
    while (i > 0) {
        f /= b;
        r += f * (i % b);
        i /= b;
    }
    return r;
}

double pln_laid_pod(const msn_mission *m, const pln_plan *p, int a, double detectability)
{
    const msn_requirements *rq = &m->req;
    const ply_polygon *poly = &m->areas[a].poly;
    int sidescan = rq->sensor == MSN_SIDESCAN;
    double R, g;
    if (sidescan) {
        /* the range the area was planned with (the water's, when the mission asks) */
        double Rset = rq->range_m, gset = rq->nadir_gap_m;
        for (int i = 0; i < p->n_areas; i++)
            if (p->areas[i].area == a && p->areas[i].range_planned_m > 0 && p->areas[i].range_planned_m < Rset) {
                Rset = p->areas[i].range_planned_m;
                gset = gset >= 2 * Rset ? Rset : gset;
            }
        R = det_sidescan_range(Rset, gset, detectability);
        g = gset;
    } else {
        msn_object o;
        memset(&o, 0, sizeof o);
        o.detectability = detectability;
        R = 0.5 * det_sweep_width(rq, &o);
        g = 0;
    }
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (int i = 0; i < poly->ring_start[1]; i++) {
        x0 = fmin(x0, poly->pts[i].x), x1 = fmax(x1, poly->pts[i].x);
        y0 = fmin(y0, poly->pts[i].y), y1 = fmax(y1, poly->pts[i].y);
    }
    /* the area's lanes as origin, unit direction and length */
    int lanes = 0;
    for (int i = 0; i < p->n_legs; i++)
        lanes += p->legs[i].kind == PLN_LANE && p->legs[i].area == a;
    if (!lanes)
        return NAN;
    double *ln = malloc(sizeof(double) * 5 * (size_t)lanes);
    if (!ln)
        return NAN;
    int nl = 0;
    for (int l = 0; l < p->n_legs; l++) {
        const pln_leg *lg = &p->legs[l];
        if (lg->kind != PLN_LANE || lg->area != a)
            continue;
        int q0 = lg->first, q1 = lg->first + lg->n - 1;
        double ux = p->px[q1] - p->px[q0], uy = p->py[q1] - p->py[q0], len = hypot(ux, uy);
        if (!(len > 0))
            continue;
        double *o = ln + 5 * nl++;
        o[0] = p->px[q0];
        o[1] = p->py[q0];
        o[2] = ux / len;
        o[3] = uy / len;
        o[4] = len;
    }
    double sum = 0;
    int n = 0;
    for (unsigned i = 1; n < PLN_POD_SAMPLES && i < 64u * PLN_POD_SAMPLES; i++) {
        double x = x0 + (x1 - x0) * halton(i, 2), y = y0 + (y1 - y0) * halton(i, 3);
        if (!ply_contains(poly, x, y))
            continue;
        double miss = 1;
        for (int l = 0; l < nl; l++) {
            const double *o = ln + 5 * l;
            double dx = x - o[0], dy = y - o[1];
            double across = fabs(dx * o[3] - dy * o[2]);
            if (across > R)
                continue;
            double along = dx * o[2] + dy * o[3];
            if (along < 0 || along > o[4])
                continue; /* a side-scan sees only abeam */
            miss *= 1 - det_lateral_range(rq->law, R, g, across);
        }
        sum += 1 - miss;
        n++;
    }
    free(ln);
    return n ? sum / n : NAN;
}

shl_code pln_replan_lost(const msn_mission *m, pln_plan *plan, int lost, double t_now, shl_err *e)
{
    if (lost < 0 || lost >= plan->n_vehicles || plan->lost[lost])
        return shl_fail(e, SHL_EINVAL, "vehicle", "no vehicle %d still in the plan", lost);
    int alive = 0;
    for (int k = 0; k < plan->n_vehicles; k++)
        alive += k != lost && !plan->lost[k];
    if (!alive)
        return shl_fail(e, SHL_ESTATE, "vehicle", "no vehicle left to take over the work");
    pln_plan *src = rebuild_begin(plan, e);
    if (!src)
        return SHL_ENOMEM;
    builder b = {plan, m, e, 0, NULL, plan->turn_radius_m + ZONE_MARGIN_M};
    if (replan_keepouts(&b, plan) != SHL_OK) {
        memcpy(plan, src, sizeof *src);
        free(src);
        return SHL_ENOMEM;
    }
    /* the lost vehicle's remaining lanes, in its order */
    int todo[PLN_MAX_LEGS], nt = 0;
    const pln_vehicle *lv = &src->vehicles[lost];
    for (int i = lv->first_leg; i < lv->first_leg + lv->n_legs; i++)
        if (src->legs[i].kind == PLN_LANE && src->legs[i].t_end_s > t_now)
            todo[nt++] = i;
    /* the survivors keep what they have up to their last lane; the orphaned lanes go,
     * in order, to whoever would reach them soonest; then each returns to the launch */
    double busy[PLN_MAX_VEHICLES];
    ply_pt pos[PLN_MAX_VEHICLES];
    int last_work[PLN_MAX_VEHICLES], at_area[PLN_MAX_VEHICLES];
    double depth_transit = PLN_TRANSIT_DEPTH(m);
    for (int k = 0; k < src->n_vehicles; k++) {
        const pln_vehicle *v = &src->vehicles[k];
        last_work[k] = v->first_leg + v->n_legs - 1; /* the final return transit */
        at_area[k] = last_work[k] > v->first_leg ? src->legs[last_work[k] - 1].area : -1;
        if (k == lost) {
            /* keep what it finished before now, then it is gone; the lane it was on is
             * handed over whole */
            int upto = v->first_leg;
            while (upto < v->first_leg + v->n_legs && src->legs[upto].t_end_s <= t_now)
                upto++;
            copy_legs(&b, src, v->first_leg, upto);
            continue;
        }
        if (src->lost[k]) {
            copy_legs(&b, src, v->first_leg, v->first_leg + v->n_legs);
            continue;
        }
        copy_legs(&b, src, v->first_leg, last_work[k]);
        busy[k] = src->legs[last_work[k]].t_start_s;
        pos[k] = last_work[k] > v->first_leg ? leg_end(src, &src->legs[last_work[k] - 1]) : (ply_pt){m->launch_x, m->launch_y};
    }
    double U = m->fleet.cruise_speed_mps;
    for (int t = 0; t < nt && !b.failed; t++) {
        const pln_leg *l = &src->legs[todo[t]];
        ply_pt a = {src->px[l->first], src->py[l->first]}, z = leg_end(src, l);
        int best = -1;
        double best_t = INFINITY;
        for (int k = 0; k < src->n_vehicles; k++) {
            if (k == lost || src->lost[k])
                continue;
            double arrive = busy[k] + hypot(a.x - pos[k].x, a.y - pos[k].y) / U;
            if (arrive < best_t) {
                best_t = arrive;
                best = k;
            }
        }
        /* inside the lane's own area at its survey depth; from elsewhere across the
         * transit water at the transit depth, as the planner flies between areas */
        int same = at_area[best] == l->area;
        add_transit(&b, pos[best], a, same ? src->pz[l->first] : depth_transit);
        if (!b.failed) {
            plan->legs[plan->n_legs - 1].vehicle = best;
            plan->legs[plan->n_legs - 1].area = same ? l->area : -1;
        }
        at_area[best] = l->area;
        ply_pt seg[2] = {a, z};
        int at = add_leg(&b, PLN_LANE, l->area, seg, 2, src->pz[l->first], l->length_m);
        if (at >= 0)
            plan->legs[at].vehicle = best;
        busy[best] = best_t + l->length_m / U;
        pos[best] = z;
    }
    for (int k = 0; k < src->n_vehicles && !b.failed; k++) {
        if (k == lost || src->lost[k])
            continue;
        add_transit(&b, pos[k], (ply_pt){m->launch_x, m->launch_y}, depth_transit);
        if (!b.failed)
            plan->legs[plan->n_legs - 1].vehicle = k;
    }
    shl_code rc = rebuild_end(m, plan, src, &b, e);
    if (rc)
        return rc;
    plan->lost[lost] = 1;
    plan->n_warnings = 0;
    char msg[160];
    snprintf(msg, sizeof msg, "vehicle %d lost at %.0f s: %d lanes handed to the others", lost, t_now, nt);
    warn(plan, msg);
    replan_done(&b);
    assess(m, plan);
    return SHL_OK;
}

shl_code pln_insert_document(const msn_mission *m, pln_plan *plan, int vehicle, double x, double y,
                             double t_now, shl_err *e)
{
    if (vehicle < 0 || vehicle >= plan->n_vehicles || plan->lost[vehicle])
        return shl_fail(e, SHL_EINVAL, "vehicle", "no vehicle %d in the plan", vehicle);
    if (!isfinite(x) || !isfinite(y))
        return shl_fail(e, SHL_EINVAL, "contact", "contact position must be finite");
    /* the pattern: a small lawnmower over the contact's position box at camera
     * altitude, lanes one footprint (less 20 % side overlap) apart */
    const double half = DOC_HALF_M, alt = DOC_ALT_M;
    double sp = doc_spacing(m);
    if (!(sp > 0.2))
        return shl_fail(e, SHL_EINVAL, "requirements.camera_fov_deg", "camera footprint too small to document");
    int area = -1;
    for (int i = 0; i < m->n_areas && area < 0; i++)
        if (ply_contains(&m->areas[i].poly, x, y))
            area = i;
    double depth = (area >= 0 ? m->areas[area].hydrology.depth_m : m->transit.depth_m) - alt;
    if (depth < 1)
        depth = 1;
    pln_plan *src = rebuild_begin(plan, e);
    if (!src)
        return SHL_ENOMEM;
    builder b = {plan, m, e, 0, NULL, plan->turn_radius_m + ZONE_MARGIN_M};
    if (replan_keepouts(&b, plan) != SHL_OK) {
        memcpy(plan, src, sizeof *src);
        free(src);
        return SHL_ENOMEM;
    }
    int clipped = 0;
    for (int k = 0; k < src->n_vehicles; k++) {
        const pln_vehicle *v = &src->vehicles[k];
        if (k != vehicle) {
            copy_legs(&b, src, v->first_leg, v->first_leg + v->n_legs);
            continue;
        }
        /* after the leg under way at t_now: out to the contact, the pattern, back */
        int split = v->first_leg;
        while (split < v->first_leg + v->n_legs - 1 && src->legs[split].t_end_s <= t_now)
            split++;
        copy_legs(&b, src, v->first_leg, split + 1);
        ply_pt resume = leg_end(src, &src->legs[split]);
        int lanes = (int)ceil(2 * half / sp) + 1;
        ply_pt from = resume;
        int flown = 0;
        for (int j = 0; j < lanes && !b.failed; j++) {
            double yy = y - half + j * (2 * half / (lanes - 1));
            ply_pt a = {x - half, yy}, z = {x + half, yy};
            if (j % 2) {
                ply_pt t2 = a;
                a = z;
                z = t2;
            }
            /* a lane of the pattern within a keep-out's clearance is not flown: the
             * camera sees what it can from outside */
            if (!ko_segment_clear(b.ko, a, z, -KO_TOLERANCE_M))
                continue;
            int at = add_routed(&b, PLN_DOCUMENT, area, from, a, depth);
            if (at >= 0)
                plan->legs[at].vehicle = k;
            ply_pt seg[2] = {a, z};
            at = add_leg(&b, PLN_DOCUMENT, area, seg, 2, depth, 2 * half);
            if (at >= 0)
                plan->legs[at].vehicle = k;
            from = z;
            flown++;
        }
        int at = flown ? add_routed(&b, PLN_DOCUMENT, area, from, resume, depth) : -1;
        if (at >= 0)
            plan->legs[at].vehicle = k;
        clipped = !flown;
        copy_legs(&b, src, split + 1, v->first_leg + v->n_legs);
    }
    shl_code rc = rebuild_end(m, plan, src, &b, e);
    if (rc)
        return rc;
    if (clipped) {
        char w[160];
        snprintf(w, sizeof w, "the contact at (%.0f, %.0f) lies within a keep-out's clearance: not documented", x, y);
        warn(plan, w);
    }
    replan_done(&b);
    assess(m, plan);
    return SHL_OK;
}
