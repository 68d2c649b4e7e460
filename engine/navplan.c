/* SPDX-License-Identifier: MIT
 * navplan.c — the navigation-error budget along the planned legs (see navplan.h).
 *
 * Each vehicle is walked along its legs in NPL_STEP_S steps. Its 1σ error grows as the
 * navigation filter's does (nav.c: σ += sv dt, sv = hypot(DVL bias, speed × heading
 * bias), and the current's uncertainty when the bottom is beyond the DVL's lock); a
 * USBL fix from the buoy — over the leader's planned position — comes as often as the
 * fix interval allows, on the first status the buoy hears once it is up, as long as the
 * fix gets through at that slant range (comms.h: loss rising with the square of range),
 * and takes σ to the filter's
 * σ σ_f / √(σ² + σ_f²) with σ_f = acoustic σ + 0.5 % of the slant range (as the buoy
 * reports it, group_link.c). Out of the buoy's reach, when 2σ would pass the budget, a
 * GNSS surfacing is scheduled there, costed as the run flies it (npl_surfacing_s, at
 * cruise power); its NPL_SURFACE_S · NPL_GNSS_RATE_HZ independent fixes of σ_g each
 * (nav_fix at the surface, one a second) fuse as one of σ_g / √N.
 *
 * The filter's σ decides the fixes and the budget (it is what the vehicle acts on).
 * The rms the runs are compared with is the error's own: per axis (across and along
 * the track) its mean square E[e²] and E[e·b] for a drift rate b that holds between
 * fixes — across, the DVL's bias and speed × the heading bias; along, the DVL's bias
 * alone — each fix taking e to (1 − K) e + K n with the filter's gain K. The filter
 * alone, which treats the drift as fresh each step, read 31 % under coastal's
 * 50-seed rms and 12 % under convex's (issue 22). The schedule is laid on the plan's own
 * timing; the rms is then the mean over draws of where the documentations fall
 * (npl_docs), the schedule flown in each at its plan times. Without the buoy there are
 * no USBL fixes, and the leader also surfaces every report interval to reach the post.
 * The drift is held fixed in the track's axes between fixes; a body-fixed bias on
 * reciprocal lanes mostly cancels, so without any USBL the prediction reads about three
 * times the runs' error (convex without the buoy: 11.9 m against 3.9 m). */
#include "navplan.h"

#include "guidance.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

double npl_backup_m(double depth_m)
{
    return fmin(fmax(NPL_BACK_PER_M * depth_m, NPL_BACK_MIN_M), NPL_BACK_MAX_M);
}

double npl_surfacing_s(double depth_m, double U, int on_lane)
{
    double climb = fmax(0, depth_m) / GDN_ASCENT_RATE_MPS;
    /* back and on again, and the two turns of the route's 12 m circle (group.c's
     * 3 m acceptance × 4) */
    double back = on_lane ? (2 * npl_backup_m(depth_m) + 2 * M_PI * 12) / U : 0;
    return climb + NPL_SURFACE_S + back;
}

/* Vehicle k's planned position at time t (its first point before, its last after), the
 * area and the kind of the leg it is on. */
void npl_position_at(const pln_plan *p, int k, double t, double *x, double *y, double *z, int *area, int *kind)
{
    int cursor = 0;
    npl_position_from(p, k, t, &cursor, x, y, z, area, kind);
}

void npl_position_from(const pln_plan *p, int k, double t, int *cursor, double *x, double *y, double *z, int *area,
                       int *kind)
{
    const pln_vehicle *v = &p->vehicles[k];
    *area = -1;
    *kind = PLN_TRANSIT;
    for (int i = *cursor > 0 && *cursor < v->n_legs ? *cursor : 0; i < v->n_legs; i++) {
        const pln_leg *l = &p->legs[v->first_leg + i];
        int last = i == v->n_legs - 1;
        if (t > l->t_end_s && !last)
            continue;
        *cursor = i;
        double f = l->t_end_s > l->t_start_s ? (t - l->t_start_s) / (l->t_end_s - l->t_start_s) : 1;
        f = fmin(1, fmax(0, f));
        /* along the path by length */
        double total = 0;
        for (int j = 1; j < l->n; j++)
            total += hypot(p->px[l->first + j] - p->px[l->first + j - 1], p->py[l->first + j] - p->py[l->first + j - 1]);
        double want = f * total, run = 0;
        int a = l->first;
        *x = p->px[a], *y = p->py[a], *z = p->pz[a];
        for (int j = 1; j < l->n; j++) {
            int b = l->first + j;
            double seg = hypot(p->px[b] - p->px[b - 1], p->py[b] - p->py[b - 1]);
            if (run + seg >= want && seg > 0) {
                double u = (want - run) / seg;
                *x = p->px[b - 1] + u * (p->px[b] - p->px[b - 1]);
                *y = p->py[b - 1] + u * (p->py[b] - p->py[b - 1]);
                *z = p->pz[b - 1] + u * (p->pz[b] - p->pz[b - 1]);
                break;
            }
            run += seg;
            *x = p->px[b], *y = p->py[b], *z = p->pz[b];
        }
        *area = l->area;
        *kind = l->kind;
        return;
    }
    *x = *y = *z = 0;
}

/* The water under (x, y): the leg's area's, else that of an area the point is over (a
 * transit may cross one: three-areas' runs lost bottom lock at 10 m over south-ground's
 * 47 m, which the transit's 35 m hid from the prediction), else the transit's. */
static double water_at(const msn_mission *m, double x, double y, int area)
{
    return area >= 0 ? m->areas[area].hydrology.depth_m : pln_water_at(m, x, y);
}

static double fused(double s, double sf) { return s * sf / sqrt(s * s + sf * sf); }

/* A fix of noise sf with the filter's gain K = σ² / (σ² + sf²) (nav_fix) on the error's
 * moments: e ← (1 − K) e + K n. */
static void fix_moments(double ee[2], double eb[2], double sigma, double sf)
{
    double K = sigma * sigma / (sigma * sigma + sf * sf);
    for (int a = 0; a < 2; a++) {
        ee[a] = (1 - K) * (1 - K) * ee[a] + K * K * sf * sf;
        eb[a] *= 1 - K;
    }
}

/* ---- documentations drawn ------------------------------------------------------------ */

void npl_docs_none(const pln_plan *p, npl_docs *s)
{
    memset(s, 0, sizeof *s);
    for (int k = 0; k < p->n_vehicles; k++)
        s->end[k] = p->vehicles[k].duration_s;
}

static int draw_poisson(rng *r, double lam)
{
    /* Knuth's product of uniforms: λ is a few tens at most here */
    double lim = exp(-lam), prod = rng_uniform(r);
    int n = 0;
    while (prod > lim && n < NPL_MAX_DOCS) {
        prod *= rng_uniform(r);
        n++;
    }
    return n;
}

void npl_docs_draw(const pln_plan *p, rng *r, npl_docs *s)
{
    memset(s, 0, sizeof *s);
    s->dur = p->documentation_n > 0 ? p->documentation_s / p->documentation_n : 0;
    int alive = 0;
    for (int k = 0; k < p->n_vehicles; k++)
        alive += !p->lost[k];
    for (int k = 0; k < p->n_vehicles; k++) {
        const pln_vehicle *v = &p->vehicles[k];
        double in_areas = 0, legs_end = 0;
        for (int i = 0; i < v->n_legs; i++) {
            const pln_leg *l = &p->legs[v->first_leg + i];
            legs_end = fmax(legs_end, l->t_end_s);
            if (l->area >= 0)
                in_areas += l->t_end_s - l->t_start_s;
        }
        int n = s->dur > 0 && !p->lost[k] && alive > 0 && in_areas > 0 ? draw_poisson(r, p->documentation_n / alive) : 0;
        for (int j = 0; j < n; j++) {
            /* a uniform point of the time in the areas, found along the legs */
            double want = rng_uniform(r) * in_areas, run = 0;
            s->at[k][j] = legs_end;
            for (int i = 0; i < v->n_legs; i++) {
                const pln_leg *l = &p->legs[v->first_leg + i];
                if (l->area < 0)
                    continue;
                double len = l->t_end_s - l->t_start_s;
                if (run + len >= want) {
                    s->at[k][j] = l->t_start_s + (want - run);
                    break;
                }
                run += len;
            }
        }
        qsort(s->at[k], (size_t)n, sizeof(double), shl_cmp_double);
        for (int j = 0; j < n; j++)
            s->hold[k][j] = s->dur;
        s->n[k] = n;
        s->end[k] = legs_end + n * s->dur;
    }
}

void npl_docs_add_surfacings(const pln_plan *p, npl_docs *s)
{
    /* as the run flies them: an infeasible plan's vehicles cannot afford the schedule's
     * energy, and fly none (group_route.c) */
    for (int i = 0; i < p->nav.n_surfacings && i < PLN_MAX_SURFACINGS && p->feasible; i++) {
        const pln_surfacing *f = &p->nav.surfacing[i];
        int k = f->vehicle, n = s->n[k];
        if (k < 0 || k >= p->n_vehicles || n == NPL_MAX_DOCS)
            continue;
        /* into the vehicle's events in plan-time order */
        int j = n;
        while (j > 0 && s->at[k][j - 1] > f->t_s) {
            s->at[k][j] = s->at[k][j - 1];
            s->hold[k][j] = s->hold[k][j - 1];
            j--;
        }
        s->at[k][j] = f->t_s;
        s->hold[k][j] = f->cost_s;
        s->n[k] = n + 1;
        s->end[k] += f->cost_s;
    }
}

double npl_docs_horizon(const pln_plan *p, const npl_docs *s)
{
    double h = 0;
    for (int k = 0; k < p->n_vehicles; k++)
        h = fmax(h, s->end[k]);
    return h;
}

double npl_docs_plan_time(const npl_docs *s, int k, double t)
{
    double behind = 0;
    for (int i = 0; i < s->n[k]; i++) {
        double start = s->at[k][i] + behind;
        if (t < start)
            break;
        if (t < start + s->hold[k][i])
            return s->at[k][i];
        behind += s->hold[k][i];
    }
    return t - behind;
}

/* ---- the prediction ---------------------------------------------------------------- */

typedef struct npl_ctx {
    const msn_mission *m;
    pln_plan *p;
    const nav_def *nd;
    const com_def *ac, *ra;
    double fix_interval_s, U;
    double sv_lock, sv_free, sa_lock, sa_free, gnss_f;
} npl_ctx;

typedef struct npl_sums {
    double var, t, in_range;
} npl_sums;

/* Vehicle k's error along its legs on the clocks of d. On the plan's own timing (replay
 * 0) the GNSS surfacings the budget needs are scheduled into p->nav; a replay flies
 * those, each when the vehicle reaches its plan time, as the run does, and adds to the
 * sums only. */
static void predict_vehicle(const npl_ctx *c, int k, const npl_docs *d, int replay, npl_sums *out)
{
    const msn_mission *m = c->m;
    pln_plan *p = c->p;
    const nav_def *nd = c->nd;
    pln_nav *n = &p->nav;
    double sigma = nd->gnss_sigma_m; /* the filter's σ from the launch fix (nav.c's P) */
    /* the error's own second moments per axis (across, along): E[e²], E[e·b] with the
     * drift rate b constant between fixes, so that a fix's gain — the filter's,
     * K = P / (P + σ_f²) — acts on the error as it is (coherent drift), not as the
     * filter believes it is */
    double ee[2] = {sigma * sigma, sigma * sigma}, eb[2] = {0, 0};
    double credit = 0, worst = 2 * sigma, reported = 0;
    int cur = 0, lcur = 0, next_fix = 0;
    for (double t = 0; t < d->end[k]; t += NPL_STEP_S) {
        double x, y, z, lx, ly, lz;
        int area, la, kind, lkind;
        double tau = npl_docs_plan_time(d, k, t);
        npl_position_from(p, k, tau, &cur, &x, &y, &z, &area, &kind);
        npl_position_from(p, 0, npl_docs_plan_time(d, 0, t), &lcur, &lx, &ly, &lz, &la, &lkind);
        /* the water actually under the point (water_at) decides the lock; but no
         * surfacing is scheduled where only that loses it (a transit over deeper
         * water than its own): one there buys little while the lock stays lost after
         * the dive, and three-areas' runs flew worse with them (5.6 m rms against
         * 3.9 m; not yet traced) — the prediction counts the drift, and the budget
         * says when it is passed */
        double water = area >= 0 ? m->areas[area].hydrology.depth_m : m->transit.depth_m;
        int lock = water - z <= nd->dvl_range_m;
        int lock_true = water_at(m, x, y, area) - z <= nd->dvl_range_m;
        double grow = (lock_true ? c->sv_lock : c->sv_free) * NPL_STEP_S;
        double bb[2] = {lock_true ? c->sv_lock * c->sv_lock : c->sv_free * c->sv_free,
                        lock_true ? c->sa_lock * c->sa_lock : c->sa_free * c->sa_free};
        /* the buoy over the leader (for the leader itself: straight above it) */
        double slant = sqrt((x - lx) * (x - lx) + (y - ly) * (y - ly) + z * z);
        int reach = m->fleet.buoy && c->fix_interval_s > 0 && slant < c->ac->max_range_m;
        /* in reach but starved of fixes (a long slant, lossy), or out of reach: a step
         * that would pass the budget is spent surfacing for a GNSS fix instead */
        int surface, reason = PLN_SURFACE_FIX;
        if (replay) {
            while (next_fix < n->n_surfacings && next_fix < PLN_MAX_SURFACINGS && n->surfacing[next_fix].vehicle != k)
                next_fix++;
            surface = p->feasible && next_fix < n->n_surfacings && next_fix < PLN_MAX_SURFACINGS &&
                      tau >= n->surfacing[next_fix].t_s;
            next_fix += surface;
        } else {
            surface = m->req.surfacing && 2 * (sigma + grow) > n->budget_m && z > 1 && !(lock && !lock_true);
            /* without the buoy the leader reports to the post from the surface, by radio,
             * every report interval while within the radio's reach of it */
            if (!surface && k == 0 && !m->fleet.buoy && m->req.surfacing && t - reported >= m->fleet.report_interval_s && z > 1 &&
                hypot(x - m->launch_x, y - m->launch_y) <= c->ra->max_range_m) {
                surface = 1;
                reason = PLN_SURFACE_RADIO;
            }
        }
        if (!surface) {
            sigma += grow;
            for (int a = 0; a < 2; a++) {
                ee[a] += 2 * eb[a] * NPL_STEP_S + bb[a] * NPL_STEP_S * NPL_STEP_S;
                eb[a] += bb[a] * NPL_STEP_S;
            }
        }
        if (reach && !surface) {
            out->in_range += NPL_STEP_S;
            double ok = 1 - com_loss_probability(c->ac, slant);
            /* as the buoy sends them (group_link.c): on the first status it hears
             * once the interval is up — a cycle later for each one lost — and the
             * fix itself then gets through or not */
            double cycle = COM_SLOT_S * (p->n_vehicles + 1);
            credit += NPL_STEP_S * ok / (c->fix_interval_s + cycle * (1 - ok) / fmax(ok, 1e-3));
            if (credit >= 1) {
                credit -= 1;
                double sf = nd->acoustic_sigma_m + 0.005 * slant;
                fix_moments(ee, eb, sigma, sf);
                sigma = fused(sigma, sf);
            }
        } else if (surface) {
            reported = t;
            if (!replay) {
                double cost = npl_surfacing_s(z, c->U, kind == PLN_LANE);
                if (n->n_surfacings < PLN_MAX_SURFACINGS)
                    n->surfacing[n->n_surfacings] =
                        (pln_surfacing){k, t, x, y, z, cost, p->cruise_power_w * cost / 3600, reason};
                n->n_surfacings++;
                n->surfacing_s += cost;
                n->surfacing_wh += p->cruise_power_w * cost / 3600;
            }
            fix_moments(ee, eb, sigma, c->gnss_f);
            sigma = fused(sigma, c->gnss_f);
        }
        worst = fmax(worst, 2 * sigma);
        if (!replay && area >= 0 && area < MSN_MAX_AREAS)
            n->area_max_m[area] = fmax(n->area_max_m[area], 2 * sigma);
        out->var += (ee[0] + ee[1]) * NPL_STEP_S;
        out->t += NPL_STEP_S;
    }
    if (!replay) {
        n->vehicle_max_m[k] = worst;
        n->predicted_max_m = fmax(n->predicted_max_m, worst);
    }
}

void npl_predict(const msn_mission *m, pln_plan *p, const nav_def *nd, const com_def *ac, const com_def *ra,
                 double fix_interval_s)
{
    pln_nav *n = &p->nav;
    memset(n, 0, sizeof *n);
    const msn_requirements *rq = &m->req;
    /* by default the error at which neighbouring lanes' swaths stop overlapping, (W − S)/2
     * in the tightest area, and never below NPL_BUDGET_SHARE of its spacing */
    double budget = INFINITY;
    for (int i = 0; i < p->n_areas; i++) {
        const pln_area_summary *a = &p->areas[i];
        if (!(a->line_spacing_m > 0))
            continue;
        double W = pln_area_swath_m(m, p, i);
        budget = fmin(budget, fmax(NPL_BUDGET_SHARE * a->line_spacing_m, 0.5 * (W - a->line_spacing_m)));
    }
    if (!isfinite(budget))
        budget = NPL_BUDGET_SHARE * p->spacing_m;
    n->budget_m = isfinite(rq->max_position_error_m) ? rq->max_position_error_m : budget;
    npl_ctx c = {m, p, nd, ac, ra, fix_interval_s, m->fleet.cruise_speed_mps, 0, 0, 0, 0, 0};
    c.sv_lock = hypot(nd->dvl_bias_sigma_mps, c.U * nd->heading_bias_sigma_rad);
    c.sv_free = hypot(c.sv_lock, nd->model_aided ? 0.05 : 0.3); /* as nav.c grows P */
    /* along the track only the DVL's bias (and the current) drift: the heading bias
     * moves the estimate across the track */
    c.sa_lock = nd->dvl_bias_sigma_mps;
    c.sa_free = hypot(c.sa_lock, nd->model_aided ? 0.05 : 0.3);
    c.gnss_f = nd->gnss_sigma_m / sqrt(fmax(1, NPL_SURFACE_S * NPL_GNSS_RATE_HZ));
    npl_docs d;
    npl_docs_none(p, &d);
    npl_sums nom = {0, 0, 0};
    for (int k = 0; k < p->n_vehicles; k++)
        predict_vehicle(&c, k, &d, 0, &nom);
    /* the rms the runs measure: with contacts to document, over NPL_DOC_RUNS draws of
     * where the documentations fall (the members' slant to the buoy over the leader
     * grows as they fall out of step: coastal's runs read 12 % over the plan's timing) */
    npl_sums sum = nom;
    if (p->documentation_n > 0) {
        memset(&sum, 0, sizeof sum);
        rng r;
        rng_seed(&r, NPL_DOC_SEED, 1);
        for (int run = 0; run < NPL_DOC_RUNS; run++) {
            npl_docs_draw(p, &r, &d);
            npl_docs_add_surfacings(p, &d);
            for (int k = 0; k < p->n_vehicles; k++)
                predict_vehicle(&c, k, &d, 1, &sum);
        }
    }
    /* the runs measure the horizontal error's magnitude: its mean square is the sum of
     * the two axes' variances (the budget, a cross-track distance, is one axis) */
    n->predicted_rms_m = sum.t > 0 ? sqrt(sum.var / sum.t) : 0;
    n->usbl_share = sum.t > 0 ? sum.in_range / sum.t : 0;
    n->within_budget = n->predicted_max_m <= n->budget_m;
}
