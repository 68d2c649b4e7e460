/* SPDX-License-Identifier: MIT
 * commsplan.c — the comms-aware group plan (see commsplan.h): the TDMA slot from the
 * message sizes, the bitrate and the worst propagation delay, the modem's range from
 * the water, the group's spread against it and the relays by the stretch, the leader's
 * radio windows to the post (the buoy's, or without it the leader's surfacings), the
 * picture age by phase and the loss expected, all along the legs as timed and, with
 * contacts to document, over draws of where the documentations fall (navplan.h). */
#include "commsplan.h"

#include <math.h>
#include <string.h>

#include "navplan.h"
#include "sonar.h"

/* Transmission loss over r m in water h_m deep at a dB/km: spherical spreading to the
 * depth, cylindrical beyond (Urick §5.8), and absorption. */
static double transmission_loss_db(double r, double h_m, double a_db_km)
{
    double h = fmax(h_m, 1);
    double spread = r <= h ? 20 * log10(fmax(r, 1)) : 20 * log10(h) + 10 * log10(r / h);
    return spread + a_db_km * r / 1000;
}

double cpl_water_range_m(const msn_hydrology *h)
{
    double t = isfinite(h->temperature_c) ? h->temperature_c : 10;
    double s = isfinite(h->salinity_psu) ? h->salinity_psu : 35;
    double a = son_absorption_fg(CPL_MODEM_KHZ, t, s, 0.5 * h->depth_m, 8);
    double nl = son_noise_spectrum_db(h->sea_state, CPL_MODEM_KHZ) + 10 * log10(CPL_MODEM_BAND_HZ);
    double allowed = CPL_MODEM_SL_DB - nl - CPL_MODEM_DT_DB;
    double lo = 1, hi = 100000;
    if (transmission_loss_db(hi, h->depth_m, a) <= allowed)
        return hi;
    if (transmission_loss_db(lo, h->depth_m, a) > allowed)
        return 0;
    for (int i = 0; i < 60; i++) {
        double mid = 0.5 * (lo + hi);
        if (transmission_loss_db(mid, h->depth_m, a) <= allowed)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

static double loss_at(const pln_comms *c, const com_def *d, double r)
{
    return r > c->range_m ? 1 : com_loss_probability(d, r);
}

static double dist3(const double *a, const double *b)
{
    return sqrt(pow(a[0] - b[0], 2) + pow(a[1] - b[1], 2) + pow(a[2] - b[2], 2));
}

/* Whether vehicle k is in the water at plan time t (before its recovery). */
static int afloat(const pln_plan *p, int k, double t) { return t <= p->vehicles[k].duration_s; }

/* A stretch of the plan ended: the relay of each member in it, the one that covered
 * most of its time beyond the leader there (the main relay on a tie or with none). */
static void close_stretch(pln_comms *c, int nv, double (*bin_cover)[PLN_MAX_VEHICLES], int bin)
{
    if (bin < 0 || bin >= PLN_RELAY_BINS)
        return;
    for (int k = 1; k < nv; k++) {
        int best = c->relay[k];
        for (int i = 1; i < nv; i++)
            if (bin_cover[k][i] > (best >= 0 ? bin_cover[k][best] : 0))
                best = i;
        c->relay_at[k][bin] = (int8_t)(best >= 0 && bin_cover[k][best] > 0 ? best : c->relay[k]);
    }
}

/* The leader's reach along the legs: the widest member-to-leader distance; for each
 * member beyond it at times its relay, the member most often within range of both
 * (statuses go up and plan changes down through it), and for each CPL_RELAY_BIN_S of
 * the plan the member that covers most of that stretch, kept to the main relay on a tie
 * (holes-20km2's members are beyond the leader 111,130 s: one relay each covers 49,140 s
 * of it, the relay of each stretch 70,730 s); then the time each member is beyond the
 * leader and beyond its relay of the time too. */
static void plan_relays(pln_plan *p, double horizon)
{
    pln_comms *c = &p->comms;
    int nv = p->n_vehicles;
    double cover[PLN_MAX_VEHICLES][PLN_MAX_VEHICLES], bin_cover[PLN_MAX_VEHICLES][PLN_MAX_VEHICLES];
    memset(cover, 0, sizeof cover);
    memset(bin_cover, 0, sizeof bin_cover);
    memset(c->relay_at, -1, sizeof c->relay_at);
    for (int k = 0; k < nv; k++)
        c->relay[k] = -1;
    int bin = 0;
    for (int pass = 0; pass < 3; pass++) {
        int cursor[PLN_MAX_VEHICLES] = {0};
        for (double t = 0; t < horizon; t += CPL_STEP_S) {
            double pos[PLN_MAX_VEHICLES][3];
            int area, kind;
            if (!afloat(p, 0, t))
                continue;
            for (int k = 0; k < nv; k++)
                npl_position_from(p, k, t, &cursor[k], &pos[k][0], &pos[k][1], &pos[k][2], &area, &kind);
            int tb = (int)(t / CPL_RELAY_BIN_S);
            if (pass == 1 && tb != bin) {
                close_stretch(c, nv, bin_cover, bin);
                memset(bin_cover, 0, sizeof bin_cover);
                bin = tb;
            }
            for (int k = 1; k < nv; k++) {
                if (!afloat(p, k, t))
                    continue;
                double d0 = dist3(pos[k], pos[0]);
                if (pass == 0 && d0 > c->lead_spread_m) {
                    c->lead_spread_m = d0;
                    c->lead_spread_t_s = t;
                    c->lead_spread_vehicle = k;
                }
                if (d0 <= c->range_m)
                    continue;
                if (pass < 2) {
                    if (pass == 0)
                        c->beyond_s[k] += CPL_STEP_S;
                    for (int i = 1; i < nv; i++)
                        if (i != k && afloat(p, i, t) && dist3(pos[k], pos[i]) <= c->range_m &&
                            dist3(pos[i], pos[0]) <= c->range_m)
                            *(pass == 0 ? &cover[k][i] : &bin_cover[k][i]) += CPL_STEP_S;
                    continue;
                }
                int i = cpl_relay_at(c, k, t);
                int via = i >= 0 && afloat(p, i, t);
                if (via)
                    c->relay_spread_m[k] = fmax(c->relay_spread_m[k], dist3(pos[k], pos[i]));
                if (!via || dist3(pos[k], pos[i]) > c->range_m || dist3(pos[i], pos[0]) > c->range_m)
                    c->unreached_s[k] += CPL_STEP_S;
            }
        }
        if (pass == 1)
            close_stretch(c, nv, bin_cover, bin);
        if (pass > 0)
            continue;
        /* the main relay of each member, the one that covers most of its time out of
         * reach (a relay does not itself need one: it is within the leader's range when
         * it helps) */
        for (int k = 1; k < nv; k++) {
            double best = 0;
            for (int i = 1; i < nv; i++)
                if (cover[k][i] > best) {
                    best = cover[k][i];
                    c->relay[k] = i;
                }
            c->n_relayed += c->relay[k] >= 0;
        }
    }
    for (int k = 1; k < nv; k++)
        c->unreached_total_s += c->unreached_s[k];
}

int cpl_relay_at(const pln_comms *c, int k, double t)
{
    if (k < 1 || k >= PLN_MAX_VEHICLES || c->relay[k] < 0)
        return -1; /* none, or struck out */
    int b = t >= 0 ? (int)(t / CPL_RELAY_BIN_S) : 0;
    return b < PLN_RELAY_BINS && c->relay_at[k][b] >= 0 ? c->relay_at[k][b] : c->relay[k];
}

/* ---- the group along the legs ------------------------------------------------------ */

/* what a pass along the legs sets besides its tally */
enum { CPL_SPREAD = 1, CPL_WINDOWS = 2 };

typedef struct tally {
    double sent, lost, age_sum, age_t;
    double ph_s[PLN_MAX_PHASES], ph_age[PLN_MAX_PHASES];
} tally;

static void tally_add(tally *acc, const tally *t, double w)
{
    acc->sent += w * t->sent;
    acc->lost += w * t->lost;
    acc->age_sum += w * t->age_sum;
    acc->age_t += w * t->age_t;
    for (int i = 0; i < PLN_MAX_PHASES; i++) {
        acc->ph_s[i] += w * t->ph_s[i];
        acc->ph_age[i] += w * t->ph_age[i];
    }
}

/* The group flown on schedule s up to the horizon: the messages sent and lost and the
 * picture's age into *out. CPL_SPREAD also sets the group's widest spread, CPL_WINDOWS
 * the leader's windows to the post. */
static void fly(const msn_mission *m, pln_plan *p, const com_def *ac, const com_def *ra, const npl_docs *s,
                const double *last_area, double horizon, int sets, tally *out)
{
    pln_comms *c = &p->comms;
    int nv = p->n_vehicles;
    memset(out, 0, sizeof *out);
    double age[PLN_MAX_VEHICLES];
    int cursor[PLN_MAX_VEHICLES];
    for (int k = 0; k < nv; k++) {
        age[k] = NAN;
        cursor[k] = 0;
    }
    double lead_in = 0, lead_t = 0;
    int in_window = 0;
    double radio_delay = 8.0 * CPL_RELAY_BYTES / ra->bitrate_bps + ra->processing_s;
    /* without the buoy: the post hears the group at the leader's surfacings (its report,
     * navplan.h), each vehicle as the leader last heard it; post_t is when that was */
    int buoy = m->fleet.buoy, next_up = 0;
    double post_t[PLN_MAX_VEHICLES], up_until = -INFINITY;
    for (int k = 0; k < nv; k++)
        post_t[k] = NAN;
    for (double t = 0; t < horizon; t += CPL_STEP_S) {
        double pos[PLN_MAX_VEHICLES][3], tau[PLN_MAX_VEHICLES];
        int area[PLN_MAX_VEHICLES], afl[PLN_MAX_VEHICLES], kind;
        for (int k = 0; k < nv; k++) {
            tau[k] = npl_docs_plan_time(s, k, t);
            afl[k] = t <= s->end[k];
            npl_position_from(p, k, tau[k], &cursor[k], &pos[k][0], &pos[k][1], &pos[k][2], &area[k], &kind);
        }
        /* the group's spread */
        for (int a = 0; a < nv && (sets & CPL_SPREAD); a++)
            for (int b = a + 1; b < nv; b++) {
                if (!afl[a] || !afl[b])
                    continue;
                double r = dist3(pos[a], pos[b]);
                if (r > c->worst_range_m) {
                    c->worst_range_m = r;
                    c->worst_t_s = t;
                    c->worst_pair[0] = a;
                    c->worst_pair[1] = b;
                }
            }
        /* the leader's buoy and the post */
        /* (the buoy stays where the leader ended, and relays on) */
        double d_post = hypot(pos[0][0] - m->launch_x, pos[0][1] - m->launch_y);
        int radio = d_post <= ra->max_range_m, report = 0;
        if (!buoy) {
            /* the leader's next surfacing, met at its plan time */
            const pln_nav *n = &p->nav;
            while (next_up < n->n_surfacings && next_up < PLN_MAX_SURFACINGS && n->surfacing[next_up].vehicle != 0)
                next_up++;
            if (p->feasible && next_up < n->n_surfacings && next_up < PLN_MAX_SURFACINGS && tau[0] >= n->surfacing[next_up].t_s) {
                up_until = t + NPL_SURFACE_S;
                report = radio;
                next_up++;
            }
            radio = radio && t < up_until;
        }
        double p_ra = radio ? com_loss_probability(ra, d_post) : 1;
        if ((sets & CPL_WINDOWS) && afl[0]) {
            lead_t += CPL_STEP_S;
            lead_in += radio * CPL_STEP_S;
            if (radio && !in_window && c->n_windows < PLN_MAX_WINDOWS)
                c->window[c->n_windows++][0] = t;
            if (radio && c->n_windows > 0)
                c->window[c->n_windows - 1][1] = fmin(t + CPL_STEP_S, s->end[0]);
            in_window = radio;
        }
        for (int k = 0; k < nv; k++) {
            if (!afl[k])
                continue;
            /* statuses this step to the other vehicles and the buoy (over the leader) */
            double n_st = CPL_STEP_S / c->cycle_s;
            for (int j = 0; j < nv; j++) {
                if (j == k || !afl[j])
                    continue;
                out->sent += n_st;
                out->lost += n_st * loss_at(c, ac, dist3(pos[k], pos[j]));
            }
            double slant = sqrt(pow(pos[k][0] - pos[0][0], 2) + pow(pos[k][1] - pos[0][1], 2) + pos[k][2] * pos[k][2]);
            double p_ac = loss_at(c, ac, slant);
            if (buoy) {
                out->sent += n_st;
                out->lost += n_st * p_ac;
                /* the relays of those that reached the buoy */
                out->sent += n_st * (1 - p_ac);
                out->lost += n_st * (1 - p_ac) * p_ra;
            } else if (report) {
                /* the leader's report: one relay of each vehicle by radio */
                out->sent += 1;
                out->lost += p_ra;
            }
            /* the post's picture of vehicle k (without the buoy: the leader's, from the
             * leader's statuses, q counting the acoustic hop alone) */
            double q = buoy ? (1 - p_ac) * (1 - p_ra) : k == 0 ? 1 : 1 - p_ac;
            double delay = 8.0 * CPL_STATUS_BYTES / c->bitrate_bps + slant / c->sound_speed_mps + c->processing_s +
                           (buoy ? radio_delay : 0);
            int i = cpl_relay_at(c, k, t);
            if (k > 0 && i >= 0 && afl[i] && dist3(pos[k], pos[0]) > c->range_m) {
                /* beyond the leader: its relay hears the status and broadcasts it on in
                 * its own slot (half a cycle later on average), to the leader, the
                 * others and the buoy, which sends it to the post */
                double p1 = loss_at(c, ac, dist3(pos[k], pos[i]));
                double n_rel = n_st * (1 - p1);
                for (int j = 0; j < nv; j++)
                    if (j != i && afl[j]) {
                        out->sent += n_rel;
                        out->lost += n_rel * loss_at(c, ac, dist3(pos[i], pos[j]));
                    }
                double slant_i = sqrt(pow(pos[i][0] - pos[0][0], 2) + pow(pos[i][1] - pos[0][1], 2) + pos[i][2] * pos[i][2]);
                double p2 = loss_at(c, ac, slant_i);
                if (buoy) {
                    out->sent += n_rel + n_rel * (1 - p2);
                    out->lost += n_rel * p2 + n_rel * (1 - p2) * p_ra;
                }
                /* to the post through the buoy; without it, to the leader (heard above) */
                double q_via = (1 - p1) * (1 - p2) * (buoy ? 1 - p_ra : 1);
                if (q_via > q) {
                    delay = 8.0 * (CPL_STATUS_BYTES + CPL_RELAY_BYTES) / c->bitrate_bps +
                            (dist3(pos[k], pos[i]) + slant_i) / c->sound_speed_mps + 2 * c->processing_s +
                            (buoy ? radio_delay : 0) + 0.5 * c->cycle_s;
                    q = 1 - (1 - q) * (1 - q_via);
                }
            }
            if (q > 0.01)
                age[k] = k == 0 && !buoy ? 0 : delay + 0.5 * c->cycle_s + c->cycle_s * (1 - q) / q;
            else if (isfinite(age[k]))
                age[k] += CPL_STEP_S;
            /* the age the post's picture of k has now: without the buoy, what the leader
             * knew of k at its last report (its own status then fresh), aged since */
            double seen = age[k];
            if (!buoy) {
                if (report && isfinite(age[k]))
                    post_t[k] = t - age[k] - radio_delay;
                seen = t - post_t[k];
            }
            if (!isfinite(seen))
                continue;
            int ph = area[k] >= 0 ? area[k] + 1 : tau[k] >= last_area[k] && isfinite(last_area[k]) ? c->n_phases - 1 : 0;
            out->ph_s[ph] += CPL_STEP_S;
            out->ph_age[ph] += seen * CPL_STEP_S;
            out->age_sum += seen * CPL_STEP_S;
            out->age_t += CPL_STEP_S;
        }
    }
    if (sets & CPL_WINDOWS)
        c->window_share = lead_t > 0 ? lead_in / lead_t : 0;
}

void cpl_plan(const msn_mission *m, pln_plan *p, const com_def *ac, const com_def *ra)
{
    pln_comms *c = &p->comms;
    memset(c, 0, sizeof *c);
    int nv = p->n_vehicles;
    c->bitrate_bps = ac->bitrate_bps;
    c->processing_s = ac->processing_s;
    c->modem_range_m = ac->max_range_m;
    /* the water: the slowest sound and the shortest reach over the areas and the transit */
    c->sound_speed_mps = m->transit.sound_speed_mps;
    c->water_range_m = cpl_water_range_m(&m->transit);
    for (int a = 0; a < m->n_areas; a++) {
        c->sound_speed_mps = fmin(c->sound_speed_mps, m->areas[a].hydrology.sound_speed_mps);
        c->water_range_m = fmin(c->water_range_m, cpl_water_range_m(&m->areas[a].hydrology));
    }
    if (!(c->sound_speed_mps > 0))
        c->sound_speed_mps = ac->sound_speed_mps;
    c->water_limits = c->water_range_m < c->modem_range_m;
    c->range_m = fmin(c->water_range_m, c->modem_range_m);
    /* the slot: the largest message a node sends in it (a command fragment fills a
     * modem packet) arriving at the modem's farthest reach before the next slot */
    c->max_bytes = COM_MAX_PAYLOAD;
    c->slot_min_s = 8.0 * c->max_bytes / c->bitrate_bps + c->range_m / c->sound_speed_mps + c->processing_s + CPL_GUARD_S;
    c->slot_s = fmax(COM_SLOT_S, c->slot_min_s);
    c->n_slots = nv + 1;
    c->cycle_s = c->slot_s * c->n_slots;
    /* along the legs */
    double last_area[PLN_MAX_VEHICLES];
    double horizon = 0;
    for (int k = 0; k < nv; k++) {
        const pln_vehicle *v = &p->vehicles[k];
        last_area[k] = -INFINITY;
        for (int i = 0; i < v->n_legs; i++) {
            const pln_leg *l = &p->legs[v->first_leg + i];
            if (l->area >= 0) {
                last_area[k] = fmax(last_area[k], l->t_end_s);
            }
        }
        horizon = fmax(horizon, v->duration_s);
    }
    plan_relays(p, horizon);
    c->n_phases = m->n_areas + 2;
    for (int i = 0; i < c->n_phases; i++) {
        c->phase[i].area = i == 0 || i == c->n_phases - 1 ? -1 : i - 1;
        c->phase[i].is_return = i == c->n_phases - 1;
    }
    /* the windows, the spread and the picture as timed; with contacts to document, the
     * loss and the picture are the mean over NPL_DOC_RUNS draws of where they fall
     * (navplan.h): coastal's runs lost 5.4 % in seed 1 against the 3.5 % the plan's
     * timing gave */
    npl_docs sc;
    npl_docs_none(p, &sc);
    tally nom;
    /* without the buoy the surfacings, with the time they take (not in the legs'
     * timing), are the post's windows; with it the legs' timing stands (a surfacing's
     * hold put comms-strip's homing member out of reach for 25 min, 14.8 → 93.7 s of
     * picture age on the return, where the run read 10.1 s over the whole) */
    int timed = !m->fleet.buoy && p->nav.n_surfacings > 0 && p->feasible;
    fly(m, p, ac, ra, &sc, last_area, horizon, CPL_SPREAD | (timed ? 0 : CPL_WINDOWS), &nom);
    tally mean = nom;
    if (timed) {
        npl_docs_add_surfacings(p, &sc);
        fly(m, p, ac, ra, &sc, last_area, npl_docs_horizon(p, &sc), CPL_WINDOWS, &mean);
    }
    if (p->documentation_n > 0 && p->documentation_s > 0) {
        memset(&mean, 0, sizeof mean);
        rng r;
        rng_seed(&r, NPL_DOC_SEED, 0);
        for (int run = 0; run < NPL_DOC_RUNS; run++) {
            npl_docs_draw(p, &r, &sc);
            if (timed)
                npl_docs_add_surfacings(p, &sc);
            tally one;
            fly(m, p, ac, ra, &sc, last_area, npl_docs_horizon(p, &sc), 0, &one);
            tally_add(&mean, &one, 1.0 / NPL_DOC_RUNS);
        }
    }
    for (int i = 0; i < c->n_phases; i++) {
        c->phase[i].vehicle_s = mean.ph_s[i];
        c->phase[i].picture_age_s = mean.ph_s[i] > 0 ? mean.ph_age[i] / mean.ph_s[i] : 0;
    }
    c->picture_age_s = mean.age_t > 0 ? mean.age_sum / mean.age_t : NAN;
    c->loss_expected = mean.sent > 0 ? mean.lost / mean.sent : 0;
    c->beyond_range = c->unreached_total_s > 0;
}
