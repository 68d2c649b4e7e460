/* SPDX-License-Identifier: MIT
 * rehearse.c — a rehearsal's figures (see rehearse.h): the per-seed result record and
 * the batch summary. The summary is computed from the records in seed order only, so
 * `shoal montecarlo` on one host, the same under mpirun, shoald's worker threads and an
 * imported batch all print the same figures for the same seeds. */
#include "rehearse.h"
#include "report.h"

#include <stdio.h>

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

static json_t *num_or_null(double v) { return isfinite(v) ? json_real(v) : json_null(); }

/* The integer and real fields of a seed's record, in the order written. */
typedef struct field {
    const char *key;
    size_t off;
    char type; /* 'i' int, 'l' long, 'd' double */
    int optional; /* absent from records written before it (issue 22's surfacings): 0 */
} field;

#define F(k, t) {#k, offsetof(grp_summary, k), t, 0}
#define FO(k, t) {#k, offsetof(grp_summary, k), t, 1}
static const field FIELDS[] = {
    F(finished, 'i'),           F(duration_s, 'd'),         F(coverage_fraction, 'd'),
    F(pod_achieved, 'd'),       F(pod_expected, 'd'),       F(nav_error_planned_m, 'd'),
    F(objects_placed, 'i'),
    F(contacts_detected, 'i'),  F(contacts_documented, 'i'), F(false_alarms, 'i'),
    F(min_separation_m, 'd'),   F(collisions, 'i'),         F(floor_contacts, 'i'),
    F(keepout_entries, 'i'),    F(keepout_s, 'd'),          F(nav_error_rms_m, 'd'),
    F(nav_error_max_m, 'd'),    F(messages_sent, 'l'),      F(messages_delivered, 'l'),
    F(messages_lost, 'l'),      F(vehicles_recovered, 'i'), F(vehicles_adrift, 'i'),
    F(lanes_total, 'i'),        F(lanes_done, 'i'),         F(vehicle_hours, 'd'),
    F(min_separation_t_s, 'd'), F(coverage_believed, 'd'),  F(coverage_margin_m, 'd'),
    F(nav_beyond_margin, 'i'),  F(gaps, 'i'),               F(gap_m2, 'd'),
    FO(gnss_surfacings, 'i'),   FO(gnss_surfacings_planned, 'i'), FO(gnss_surfacing_s, 'd'),
    FO(picture_age_s, 'd'),     FO(picture_age_planned_s, 'd'), FO(loss_planned, 'd'),
    FO(contacts_declined, 'i'),  FO(documentation_s, 'd'), FO(documentation_planned_s, 'd'),
    FO(lead_picture_age_s, 'd'), FO(relayed, 'l'),
};
#undef F
#undef FO
#define N_FIELDS (sizeof FIELDS / sizeof FIELDS[0])

json_t *reh_seed_json(uint64_t seed, const grp_summary *s)
{
    json_t *j = json_object();
    json_t *en = json_array();
    if (!j || !en) {
        json_decref(j);
        json_decref(en);
        return NULL;
    }
    json_object_set_new(j, "seed", json_integer((json_int_t)seed));
    const char *base = (const char *)s;
    for (size_t i = 0; i < N_FIELDS; i++) {
        const void *p = base + FIELDS[i].off;
        json_t *v = FIELDS[i].type == 'i'   ? json_integer(*(const int *)p)
                    : FIELDS[i].type == 'l' ? json_integer(*(const long *)p)
                                            : num_or_null(*(const double *)p);
        json_object_set_new(j, FIELDS[i].key, v);
    }
    for (int k = 0; k < s->n_vehicles && k < PLN_MAX_VEHICLES; k++)
        json_array_append_new(en, num_or_null(s->energy_wh[k]));
    json_object_set_new(j, "energy_wh", en);
    /* the closest approach's pair (1-based) and what each was doing, the outcome line,
     * and the events by kind (the kinds that happened) */
    json_object_set_new(j, "min_separation_vehicles",
                        json_pack("[i,i]", s->min_separation_pair[0] + 1, s->min_separation_pair[1] + 1));
    json_object_set_new(j, "min_separation_situations",
                        json_pack("[s,s]", grp_situation_name(s->min_separation_situation[0]),
                                  grp_situation_name(s->min_separation_situation[1])));
    json_object_set_new(j, "outcome", json_string(s->outcome));
    json_object_set_new(j, "events", rep_events_json(s->events));
    /* the post's picture age by phase, achieved and planned (null where none) */
    json_t *ph = json_array();
    for (int q = 0; q < s->n_phases && q < PLN_MAX_PHASES; q++)
        json_array_append_new(ph, json_pack("[o,o]", num_or_null(s->phase_picture_age_s[q]),
                                            num_or_null(s->phase_picture_age_planned_s[q])));
    json_object_set_new(j, "picture_age_by_phase", ph);
    return j;
}

static int situation_of(const char *name)
{
    for (int k = 0; k <= GRP_SIT_OTHER; k++)
        if (name && !strcmp(name, grp_situation_name((grp_situation)k)))
            return k;
    return -1;
}

shl_code reh_seed_parse(const json_t *j, uint64_t *seed, grp_summary *out, shl_err *e)
{
    memset(out, 0, sizeof *out);
    if (!json_is_object(j))
        return shl_fail(e, SHL_EINVAL, "result", "must be an object");
    json_t *sv = json_object_get(j, "seed");
    if (!json_is_integer(sv) || json_integer_value(sv) < 0)
        return shl_fail(e, SHL_EINVAL, "seed", "must be an integer ≥ 0");
    *seed = (uint64_t)json_integer_value(sv);
    char *base = (char *)out;
    for (size_t i = 0; i < N_FIELDS; i++) {
        json_t *v = json_object_get(j, FIELDS[i].key);
        void *p = base + FIELDS[i].off;
        if (!v && FIELDS[i].optional)
            continue;
        if (FIELDS[i].type == 'd') {
            if (!json_is_number(v) && !json_is_null(v))
                return shl_fail(e, SHL_EINVAL, FIELDS[i].key, "must be a number or null");
            *(double *)p = json_is_null(v) ? NAN : json_number_value(v);
        } else {
            if (!json_is_integer(v) || json_integer_value(v) < 0 || json_integer_value(v) > 2000000000000LL)
                return shl_fail(e, SHL_EINVAL, FIELDS[i].key, "must be an integer ≥ 0");
            if (FIELDS[i].type == 'i' && json_integer_value(v) > 2000000000)
                return shl_fail(e, SHL_EINVAL, FIELDS[i].key, "must be at most 2000000000");
            if (FIELDS[i].type == 'i')
                *(int *)p = (int)json_integer_value(v);
            else
                *(long *)p = (long)json_integer_value(v);
        }
    }
    if (out->finished > 1)
        return shl_fail(e, SHL_EINVAL, "finished", "must be 0 or 1");
    json_t *en = json_object_get(j, "energy_wh");
    if (!json_is_array(en) || json_array_size(en) < 1 || json_array_size(en) > PLN_MAX_VEHICLES)
        return shl_fail(e, SHL_EINVAL, "energy_wh", "must be a list of 1..%d numbers (one per vehicle)",
                        PLN_MAX_VEHICLES);
    out->n_vehicles = (int)json_array_size(en);
    for (int k = 0; k < out->n_vehicles; k++) {
        json_t *v = json_array_get(en, (size_t)k);
        if (!json_is_number(v) && !json_is_null(v))
            return shl_fail(e, SHL_EINVAL, "energy_wh", "item %d must be a number or null", k + 1);
        out->energy_wh[k] = json_is_null(v) ? NAN : json_number_value(v);
    }
    json_t *pair = json_object_get(j, "min_separation_vehicles"), *sit = json_object_get(j, "min_separation_situations");
    for (int q = 0; q < 2; q++) {
        json_t *pv = json_array_get(pair, (size_t)q);
        int sk = situation_of(json_string_value(json_array_get(sit, (size_t)q)));
        if (!json_is_integer(pv) || json_integer_value(pv) < 0 || json_integer_value(pv) > PLN_MAX_VEHICLES)
            return shl_fail(e, SHL_EINVAL, "min_separation_vehicles", "must be two vehicle numbers");
        if (sk < 0)
            return shl_fail(e, SHL_EINVAL, "min_separation_situations", "must be two situations (lane, transit, …)");
        out->min_separation_pair[q] = (int)json_integer_value(pv) - 1;
        out->min_separation_situation[q] = (grp_situation)sk;
    }
    const char *oc = json_string_value(json_object_get(j, "outcome"));
    if (!oc || strlen(oc) >= sizeof out->outcome)
        return shl_fail(e, SHL_EINVAL, "outcome", "must be a line of at most %d characters", GRP_OUTCOME_LEN - 1);
    snprintf(out->outcome, sizeof out->outcome, "%s", oc);
    json_t *ph = json_object_get(j, "picture_age_by_phase"); /* absent before issue 22's phases */
    if (ph && (!json_is_array(ph) || json_array_size(ph) > PLN_MAX_PHASES))
        return shl_fail(e, SHL_EINVAL, "picture_age_by_phase", "must be a list of at most %d [achieved, planned] pairs",
                        PLN_MAX_PHASES);
    out->n_phases = (int)json_array_size(ph);
    for (int q = 0; q < out->n_phases; q++) {
        json_t *pr = json_array_get(ph, (size_t)q), *a = json_array_get(pr, 0), *b = json_array_get(pr, 1);
        if (json_array_size(pr) != 2 || !(json_is_number(a) || json_is_null(a)) || !(json_is_number(b) || json_is_null(b)))
            return shl_fail(e, SHL_EINVAL, "picture_age_by_phase", "item %d must be [achieved, planned], numbers or null",
                            q + 1);
        out->phase_picture_age_s[q] = json_is_null(a) ? NAN : json_number_value(a);
        out->phase_picture_age_planned_s[q] = json_is_null(b) ? NAN : json_number_value(b);
    }
    json_t *ev = json_object_get(j, "events");
    if (!json_is_object(ev))
        return shl_fail(e, SHL_EINVAL, "events", "must be an object of counts by kind");
    const char *key;
    json_t *val;
    json_object_foreach(ev, key, val)
    {
        int kind = -1;
        for (int k = 0; k < GRP_EV_COUNT && kind < 0; k++)
            if (!strcmp(key, grp_event_name((grp_event_kind)k)))
                kind = k;
        if (kind < 0 || !json_is_integer(val) || json_integer_value(val) < 0)
            return shl_fail(e, SHL_EINVAL, "events", "\"%.40s\": not an event kind with a count", key);
        out->events[kind] = (long)json_integer_value(val);
    }
    return SHL_OK;
}

/* A plan's figure beside what n runs achieved (NaNs left out): the mean, spread and
 * standard error, the relative difference, z and whether |z| ≤ 1.96. */
static json_t *planned_vs_achieved(double planned, const double *v, int n, const char *unit)
{
    double sum = 0, sq = 0;
    int k = 0;
    for (int i = 0; i < n; i++)
        if (isfinite(v[i])) {
            sum += v[i];
            sq += v[i] * v[i];
            k++;
        }
    double mean = k ? sum / k : NAN, sd = k > 1 ? sqrt(fmax(0, (sq - k * mean * mean) / (k - 1))) : NAN;
    double sem = k > 1 ? sd / sqrt(k) : NAN, z = sem > 0 ? (mean - planned) / sem : NAN;
    json_t *j = json_pack("{s:o,s:o,s:o,s:o,s:o,s:o,s:s}", "planned", num_or_null(planned), "achieved_mean",
                          num_or_null(mean), "achieved_sd", num_or_null(sd), "standard_error", num_or_null(sem),
                          "relative_difference", num_or_null(planned > 0 ? mean / planned - 1 : NAN), "z",
                          num_or_null(z), "unit", unit);
    json_object_set_new(j, "within_statistical_error", isfinite(z) ? json_boolean(fabs(z) <= 1.96) : json_null());
    return j;
}

static double max_energy(const grp_summary *s)
{
    double mx = 0;
    for (int k = 0; k < s->n_vehicles; k++)
        mx = fmax(mx, s->energy_wh[k]);
    return mx;
}

/* mean, p5, p95, min, max of n values (NaNs left out; v is reordered) */
static json_t *distribution(double *v, int n)
{
    int k = 0;
    double sum = 0;
    for (int i = 0; i < n; i++)
        if (isfinite(v[i])) {
            v[k++] = v[i];
            sum += v[i];
        }
    if (!k)
        return json_null();
    qsort(v, (size_t)k, sizeof *v, shl_cmp_double);
    int i5 = (int)floor(0.05 * (k - 1) + 0.5), i95 = (int)floor(0.95 * (k - 1) + 0.5);
    return json_pack("{s:f,s:f,s:f,s:f,s:f}", "mean", sum / k, "p5", v[i5], "p95", v[i95], "min", v[0], "max", v[k - 1]);
}

/* One line for a run that did not hold up: what became of it and its closest approach. */
static json_t *problem(uint64_t seed, const grp_summary *s)
{
    char line[400];
    int n = snprintf(line, sizeof line, "%s", s->outcome[0] ? s->outcome : "finished");
    if (s->collisions && isfinite(s->min_separation_m) && n < (int)sizeof line)
        snprintf(line + n, sizeof line - (size_t)n,
                 "; %d collision%s, closest %.2f m between vehicles %d and %d at %.0f s (%s, %s)", s->collisions,
                 s->collisions > 1 ? "s" : "", s->min_separation_m, s->min_separation_pair[0] + 1,
                 s->min_separation_pair[1] + 1, s->min_separation_t_s, grp_situation_name(s->min_separation_situation[0]),
                 grp_situation_name(s->min_separation_situation[1]));
    return json_pack("{s:I,s:b,s:i,s:i,s:s}", "seed", (json_int_t)seed, "finished", s->finished, "collisions",
                     s->collisions, "floor_contacts", s->floor_contacts, "why", line);
}

json_t *reh_summary_json(const char *mission, const pln_plan *p, int runs, uint64_t first_seed, const grp_summary *out,
                         int ranks, int threads, double wall)
{
    double *vals = calloc((size_t)(runs > 0 ? runs : 1), sizeof *vals);
    json_t *r = json_object(), *problems = json_array();
    if (!vals || !r || !problems) {
        free(vals);
        json_decref(r);
        json_decref(problems);
        return NULL;
    }
    long placed = 0, found = 0, collisions = 0, finished = 0, keepouts = 0, keepout_runs = 0;
    double sim = 0;
    for (int i = 0; i < runs; i++) {
        placed += out[i].objects_placed;
        found += out[i].contacts_detected;
        collisions += out[i].collisions;
        keepouts += out[i].keepout_entries;
        keepout_runs += out[i].keepout_entries > 0;
        finished += out[i].finished;
        sim += out[i].duration_s;
    }
    json_object_set_new(r, "mission", json_string(mission ? mission : ""));
    json_object_set_new(r, "runs", json_integer(runs));
    json_object_set_new(r, "ranks", json_integer(ranks));
    json_object_set_new(r, "threads", json_integer(threads));
    json_object_set_new(r, "first_seed", json_integer((json_int_t)first_seed));
    json_object_set_new(r, "finished", json_integer(finished));
    json_object_set_new(r, "collisions", json_integer(collisions));
    json_object_set_new(r, "keepout_entries", json_integer(keepouts));
    json_object_set_new(r, "runs_with_keepout_entries", json_integer(keepout_runs));
    double pod = placed ? (double)found / placed : NAN;
    double se = placed ? sqrt(pod * (1 - pod) / placed) : NAN;
    double expected = runs > 0 ? out[0].pod_expected : NAN;
    json_object_set_new(r, "objects_placed", json_integer(placed));
    json_object_set_new(r, "objects_found", json_integer(found));
    json_object_set_new(r, "pod_measured", num_or_null(pod));
    json_object_set_new(r, "pod_standard_error", num_or_null(se));
    json_object_set_new(r, "pod_expected", num_or_null(expected));
    json_object_set_new(r, "pod_z", num_or_null(se > 0 ? (pod - expected) / se : NAN));
#define DIST(name, expr)                                                                                               \
    do {                                                                                                              \
        for (int i = 0; i < runs; i++)                                                                               \
            vals[i] = (expr);                                                                                        \
        json_object_set_new(r, name, distribution(vals, runs));                                                      \
    } while (0)
    DIST("duration_s", out[i].duration_s);
    DIST("coverage_fraction", out[i].coverage_fraction);
    DIST("pod_achieved", out[i].pod_achieved);
    DIST("contacts_detected", out[i].contacts_detected);
    DIST("contacts_documented", out[i].contacts_documented);
    DIST("contacts_declined", out[i].contacts_declined);
    DIST("keepout_s", out[i].keepout_s);
    DIST("false_alarms", out[i].false_alarms);
    DIST("min_separation_m", out[i].min_separation_m);
    DIST("nav_error_rms_m", out[i].nav_error_rms_m);
    DIST("nav_error_max_m", out[i].nav_error_max_m);
    DIST("messages_lost_share", out[i].messages_sent ? (double)out[i].messages_lost / out[i].messages_sent : NAN);
    DIST("energy_wh_max", max_energy(&out[i]));
    /* issue 23: what holds up over the seeds — floor contacts, time and energy against
     * the plan, events per vehicle-hour by kind, the closest approach, the problem runs */
    long floor = 0, floor_runs = 0;
    double vh = 0, planned_wh = 0;
    long ev[GRP_EV_COUNT] = {0};
    double ev_max[GRP_EV_COUNT] = {0};
    for (int k = 0; p && k < p->n_vehicles; k++)
        planned_wh = fmax(planned_wh, p->vehicles[k].energy_wh);
    int closest = -1;
    for (int i = 0; i < runs; i++) {
        const grp_summary *s = &out[i];
        floor += s->floor_contacts;
        floor_runs += s->floor_contacts > 0;
        vh += s->vehicle_hours;
        for (int k = 0; k < GRP_EV_COUNT; k++) {
            ev[k] += s->events[k];
            if (s->vehicle_hours > 0)
                ev_max[k] = fmax(ev_max[k], s->events[k] / s->vehicle_hours);
        }
        if (isfinite(s->min_separation_m) && (closest < 0 || s->min_separation_m < out[closest].min_separation_m))
            closest = i;
        if ((!s->finished || s->outcome[0] || s->collisions || s->floor_contacts) &&
            json_array_size(problems) < REH_MAX_LISTED)
            json_array_append_new(problems, problem(first_seed + (uint64_t)i, s));
    }
    json_object_set_new(r, "floor_contacts", json_integer(floor));
    json_object_set_new(r, "runs_with_floor_contacts", json_integer(floor_runs));
    json_object_set_new(r, "plan_feasible", p ? json_boolean(p->feasible) : json_null());
    json_object_set_new(r, "planned_duration_s", p ? json_real(p->duration_s) : json_null());
    json_object_set_new(r, "planned_energy_wh_max", p ? json_real(planned_wh) : json_null());
    double dsum = 0, esum = 0;
    for (int i = 0; i < runs; i++) {
        dsum += out[i].duration_s;
        esum += max_energy(&out[i]);
    }
    json_object_set_new(r, "duration_vs_plan",
                        num_or_null(p && runs && p->duration_s > 0 ? dsum / runs / p->duration_s - 1 : NAN));
    json_object_set_new(r, "energy_vs_plan", num_or_null(runs && planned_wh > 0 ? esum / runs / planned_wh - 1 : NAN));
    DIST("coverage_believed", out[i].coverage_believed);
    DIST("gaps", out[i].gaps);
    DIST("gap_m2", out[i].gap_m2);
    json_object_set_new(r, "coverage_margin_m", num_or_null(runs ? out[0].coverage_margin_m : NAN));
    long beyond = 0;
    for (int i = 0; i < runs; i++)
        beyond += out[i].nav_beyond_margin;
    json_object_set_new(r, "runs_nav_beyond_margin", json_integer(beyond));
    json_object_set_new(r, "vehicle_hours", json_real(vh));
    json_t *epv = json_object();
    for (int k = 0; k < GRP_EV_COUNT; k++)
        if (ev[k])
            json_object_set_new(epv, grp_event_name((grp_event_kind)k),
                                json_pack("{s:f,s:f}", "mean", vh > 0 ? ev[k] / vh : 0.0, "max_run", ev_max[k]));
    json_object_set_new(r, "events_per_vehicle_hour", epv);
    if (closest >= 0) {
        const grp_summary *s = &out[closest];
        json_object_set_new(r, "closest_approach",
                            json_pack("{s:I,s:f,s:f,s:[i,i],s:[s,s]}", "seed", (json_int_t)(first_seed + (uint64_t)closest),
                                      "m", s->min_separation_m, "t_s", s->min_separation_t_s, "vehicles",
                                      s->min_separation_pair[0] + 1, s->min_separation_pair[1] + 1, "situation",
                                      grp_situation_name(s->min_separation_situation[0]),
                                      grp_situation_name(s->min_separation_situation[1])));
    } else {
        json_object_set_new(r, "closest_approach", json_null());
    }
    json_object_set_new(r, "problem_runs", problems);
#undef DIST
    /* the plan's navigation prediction against what the runs achieved (navplan.h):
     * the difference and its standard error over the seeds */
    {
        double sum = 0, sq = 0;
        int k = 0;
        for (int i = 0; i < runs; i++)
            if (isfinite(out[i].nav_error_rms_m)) {
                sum += out[i].nav_error_rms_m;
                sq += out[i].nav_error_rms_m * out[i].nav_error_rms_m;
                k++;
            }
        double planned = runs > 0 ? out[0].nav_error_planned_m : NAN;
        double mean = k ? sum / k : NAN, sd = k > 1 ? sqrt(fmax(0, (sq - k * mean * mean) / (k - 1))) : NAN;
        double sem = k > 1 ? sd / sqrt(k) : NAN, z = sem > 0 ? (mean - planned) / sem : NAN;
        json_t *nav = json_pack("{s:o,s:o,s:o,s:o,s:o,s:o}", "planned_rms_m", num_or_null(planned), "achieved_mean_m",
                                num_or_null(mean), "achieved_sd_m", num_or_null(sd), "standard_error_m",
                                num_or_null(sem), "relative_difference", num_or_null(planned > 0 ? mean / planned - 1 : NAN),
                                "z", num_or_null(z));
        json_object_set_new(nav, "within_statistical_error",
                            isfinite(z) ? json_boolean(fabs(z) <= 1.96) : json_null());
        json_object_set_new(r, "nav_error_planned_vs_achieved", nav);
    }
    /* issue 22, part 4: the comms plan's message loss and picture age (commsplan.h) */
    {
        size_t nr = (size_t)(runs > 0 ? runs : 1);
        double *lv = calloc(nr, sizeof *lv), *av = calloc(nr, sizeof *av);
        for (int i = 0; lv && av && i < runs; i++) {
            lv[i] = out[i].messages_sent ? (double)out[i].messages_lost / out[i].messages_sent : NAN;
            av[i] = out[i].picture_age_s;
        }
        if (lv && av) {
            json_object_set_new(r, "message_loss_planned_vs_achieved",
                                planned_vs_achieved(runs > 0 ? out[0].loss_planned : NAN, lv, runs, "share"));
            json_object_set_new(r, "picture_age_planned_vs_achieved",
                                planned_vs_achieved(runs > 0 ? out[0].picture_age_planned_s : NAN, av, runs, "s"));
            /* the same by phase: the transit out, each area's survey in the order
             * flown, the return (the plan's comms.phase; area is the mission's, from 1) */
            json_t *ph = json_array();
            for (int q = 0; runs > 0 && q < out[0].n_phases && q < PLN_MAX_PHASES; q++) {
                int seen = 0;
                for (int i = 0; i < runs; i++) {
                    av[i] = out[i].phase_picture_age_s[q];
                    seen |= isfinite(av[i]);
                }
                double planned = out[0].phase_picture_age_planned_s[q];
                if (!seen && !isfinite(planned))
                    continue;
                json_t *e = planned_vs_achieved(planned, av, runs, "s");
                int a = p && q < p->comms.n_phases ? p->comms.phase[q].area : -1;
                int ret = p && q < p->comms.n_phases && p->comms.phase[q].is_return;
                json_object_set_new(e, "phase", json_string(a >= 0 ? "survey" : ret ? "return" : "transit"));
                json_object_set_new(e, "area", a >= 0 ? json_integer(a + 1) : json_null());
                json_array_append_new(ph, e);
            }
            json_object_set_new(r, "picture_age_by_phase_planned_vs_achieved", ph);
        }
        free(lv);
        free(av);
    }
    json_object_set_new(r, "wall_s", json_real(wall));
    json_object_set_new(r, "real_time_factor", json_real(wall > 0 ? sim / wall : 0));
    free(vals);
    return r;
}
