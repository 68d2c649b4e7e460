/* SPDX-License-Identifier: MIT
 * navplan.c — the navigation-error budget along the planned legs (see navplan.h).
 *
 * Each vehicle is walked along its legs in NPL_STEP_S steps. Its 1σ error grows as the
 * navigation filter's does (nav.c: σ += sv dt, sv = hypot(DVL bias, speed × heading
 * bias), and the current's uncertainty when the bottom is beyond the DVL's lock); a
 * USBL fix from the buoy — over the leader's planned position — comes as often as the
 * fix interval allows and both the status ping and the fix get through at that slant
 * range (comms.h: loss rising with the square of range), and takes σ to the filter's
 * σ σ_f / √(σ² + σ_f²) with σ_f = acoustic σ + 0.5 % of the slant range (as the buoy
 * reports it, group_link.c). Out of the buoy's reach, when 2σ would pass the budget, a
 * GNSS surfacing is scheduled there, costed as the run flies it (npl_surfacing_s, at
 * cruise power); its NPL_SURFACE_S · NPL_GNSS_RATE_HZ independent fixes of σ_g each
 * (nav_fix at the surface, one a second) fuse as one of σ_g / √N. */
#include "navplan.h"

#include "guidance.h"

#include <math.h>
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
    const pln_vehicle *v = &p->vehicles[k];
    *area = -1;
    *kind = PLN_TRANSIT;
    for (int i = 0; i < v->n_legs; i++) {
        const pln_leg *l = &p->legs[v->first_leg + i];
        int last = i == v->n_legs - 1;
        if (t > l->t_end_s && !last)
            continue;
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

static double fused(double s, double sf) { return s * sf / sqrt(s * s + sf * sf); }

void npl_predict(const msn_mission *m, pln_plan *p, const nav_def *nd, const com_def *ac, double fix_interval_s)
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
        double R = a->range_planned_m > 0 ? a->range_planned_m : rq->range_m;
        double W = rq->sensor == MSN_SIDESCAN ? 2 * R - rq->nadir_gap_m : p->sweep_width_m;
        budget = fmin(budget, fmax(NPL_BUDGET_SHARE * a->line_spacing_m, 0.5 * (W - a->line_spacing_m)));
    }
    if (!isfinite(budget))
        budget = NPL_BUDGET_SHARE * p->spacing_m;
    n->budget_m = isfinite(rq->max_position_error_m) ? rq->max_position_error_m : budget;
    double U = m->fleet.cruise_speed_mps;
    double sv_lock = hypot(nd->dvl_bias_sigma_mps, U * nd->heading_bias_sigma_rad);
    double sv_free = hypot(sv_lock, nd->model_aided ? 0.05 : 0.3); /* as nav.c grows P */
    /* along the track only the DVL's bias (and the current) drift: the heading bias
     * moves the estimate across the track */
    double sa_lock = nd->dvl_bias_sigma_mps, sa_free = hypot(sa_lock, nd->model_aided ? 0.05 : 0.3);
    double sum_var = 0, sum_t = 0, in_range_t = 0;
    for (int k = 0; k < p->n_vehicles; k++) {
        const pln_vehicle *v = &p->vehicles[k];
        double sigma = nd->gnss_sigma_m, sigma_a = sigma; /* the launch fix; across and along the track */
        double credit = 0, worst = 2 * sigma;
        for (double t = 0; t < v->duration_s; t += NPL_STEP_S) {
            double x, y, z, lx, ly, lz;
            int area, la, kind, lkind;
            npl_position_at(p, k, t, &x, &y, &z, &area, &kind);
            npl_position_at(p, 0, t, &lx, &ly, &lz, &la, &lkind);
            double water = area >= 0 ? m->areas[area].hydrology.depth_m : m->transit.depth_m;
            int lock = water - z <= nd->dvl_range_m;
            double grow = (lock ? sv_lock : sv_free) * NPL_STEP_S, grow_a = (lock ? sa_lock : sa_free) * NPL_STEP_S;
            /* the buoy over the leader (for the leader itself: straight above it) */
            double slant = sqrt((x - lx) * (x - lx) + (y - ly) * (y - ly) + z * z);
            int reach = fix_interval_s > 0 && slant < ac->max_range_m;
            /* in reach but starved of fixes (a long slant, lossy), or out of reach: a step
             * that would pass the budget is spent surfacing for a GNSS fix instead */
            int surface = 2 * (sigma + grow) > n->budget_m && z > 1;
            if (!surface) {
                sigma += grow;
                sigma_a += grow_a;
            }
            if (reach && !surface) {
                in_range_t += NPL_STEP_S;
                double ok = 1 - com_loss_probability(ac, slant);
                credit += NPL_STEP_S * ok * ok / fix_interval_s;
                if (credit >= 1) {
                    credit -= 1;
                    sigma = fused(sigma, nd->acoustic_sigma_m + 0.005 * slant);
                    sigma_a = fused(sigma_a, nd->acoustic_sigma_m + 0.005 * slant);
                }
            } else if (surface) {
                double cost = npl_surfacing_s(z, U, kind == PLN_LANE);
                if (n->n_surfacings < PLN_MAX_SURFACINGS)
                    n->surfacing[n->n_surfacings] = (pln_surfacing){k, t, x, y, z, cost, p->cruise_power_w * cost / 3600};
                n->n_surfacings++;
                n->surfacing_s += cost;
                n->surfacing_wh += p->cruise_power_w * cost / 3600;
                sigma = fused(sigma, nd->gnss_sigma_m / sqrt(fmax(1, NPL_SURFACE_S * NPL_GNSS_RATE_HZ)));
                sigma_a = fused(sigma_a, nd->gnss_sigma_m / sqrt(fmax(1, NPL_SURFACE_S * NPL_GNSS_RATE_HZ)));
            }
            worst = fmax(worst, 2 * sigma);
            sum_var += (sigma * sigma + sigma_a * sigma_a) * NPL_STEP_S;
            sum_t += NPL_STEP_S;
        }
        n->vehicle_max_m[k] = worst;
        n->predicted_max_m = fmax(n->predicted_max_m, worst);
    }
    /* the runs measure the horizontal error's magnitude: its mean square is the sum of
     * the two axes' variances (the budget, a cross-track distance, is one axis) */
    n->predicted_rms_m = sum_t > 0 ? sqrt(sum_var / sum_t) : 0;
    n->usbl_share = sum_t > 0 ? in_range_t / sum_t : 0;
    n->within_budget = n->predicted_max_m <= n->budget_m;
}
