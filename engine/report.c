/* SPDX-License-Identifier: MIT
 * report.c — a group run at the edges (see report.h): the summary JSON and the
 * fault specification, shared by `shoal run` and shoald. */
#include "report.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static json_t *num_or_null(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static json_t *per_vehicle(const double *v, int n)
{
    json_t *a = json_array();
    for (int k = 0; k < n; k++)
        json_array_append_new(a, num_or_null(v[k]));
    return a;
}

json_t *rep_events_json(const long events[GRP_EV_COUNT])
{
    json_t *ev = json_object();
    for (int k = 0; k < GRP_EV_COUNT; k++)
        if (events[k])
            json_object_set_new(ev, grp_event_name((grp_event_kind)k), json_integer(events[k]));
    return ev;
}

json_t *rep_summary_json(const msn_mission *m, const pln_plan *p, const grp_summary *s, double wall_s, uint64_t seed)
{
    json_t *j = json_object();
    json_object_set_new(j, "seed", json_integer((json_int_t)seed));
    json_object_set_new(j, "duration_s", json_real(s->duration_s));
    json_object_set_new(j, "planned_duration_s", json_real(p->duration_s));
    json_object_set_new(j, "finished", json_boolean(s->finished));
    json_object_set_new(j, "vehicles_recovered", json_integer(s->vehicles_recovered));
    json_object_set_new(j, "vehicles_adrift", json_integer(s->vehicles_adrift));
    json_object_set_new(j, "coverage_fraction", json_real(s->coverage_fraction));
    json_t *ac = json_object();
    for (int a = 0; a < m->n_areas; a++)
        json_object_set_new(ac, m->areas[a].name, json_real(s->area_coverage[a]));
    json_object_set_new(j, "area_coverage", ac);
    json_object_set_new(j, "objects_placed", json_integer(s->objects_placed));
    json_object_set_new(j, "contacts_detected", json_integer(s->contacts_detected));
    json_object_set_new(j, "contacts_documented", json_integer(s->contacts_documented));
    json_object_set_new(j, "contacts_declined", json_integer(s->contacts_declined));
    json_object_set_new(j, "documentation_s", json_real(s->documentation_s));
    json_object_set_new(j, "documentation_planned_s", json_real(s->documentation_planned_s));
    json_object_set_new(j, "false_alarms", json_integer(s->false_alarms));
    json_object_set_new(j, "pod_achieved", num_or_null(s->pod_achieved));
    json_object_set_new(j, "pod_expected", num_or_null(s->pod_expected));
    json_object_set_new(j, "min_separation_m", num_or_null(s->min_separation_m));
    json_object_set_new(j, "collisions", json_integer(s->collisions));
    json_object_set_new(j, "floor_contacts", json_integer(s->floor_contacts));
    json_object_set_new(j, "keepout_entries", json_integer(s->keepout_entries));
    json_object_set_new(j, "keepout_s", json_real(s->keepout_s));
    json_object_set_new(j, "energy_wh", per_vehicle(s->energy_wh, s->n_vehicles));
    double planned[PLN_MAX_VEHICLES];
    for (int k = 0; k < p->n_vehicles; k++)
        planned[k] = p->vehicles[k].energy_wh;
    json_object_set_new(j, "planned_energy_wh", per_vehicle(planned, p->n_vehicles));
    json_object_set_new(j, "distance_m", per_vehicle(s->distance_m, s->n_vehicles));
    json_object_set_new(j, "fallback_s", per_vehicle(s->fallback_s, s->n_vehicles));
    json_object_set_new(j, "nav_error_rms_m", num_or_null(s->nav_error_rms_m));
    json_object_set_new(j, "nav_error_max_m", num_or_null(s->nav_error_max_m));
    json_object_set_new(j, "contact_error_rms_m", num_or_null(s->contact_error_rms_m));
    json_object_set_new(j, "lane_xte_rms_m", num_or_null(s->lane_xte_rms_m));
    json_object_set_new(j, "lane_xte_max_m", num_or_null(s->lane_xte_max_m));
    json_object_set_new(j, "messages_sent", json_integer(s->messages_sent));
    json_object_set_new(j, "messages_delivered", json_integer(s->messages_delivered));
    json_object_set_new(j, "messages_lost", json_integer(s->messages_lost));
    json_object_set_new(j, "messages_transmitted", json_integer(s->messages_transmitted));
    json_object_set_new(j, "messages_lost_by_cause",
                        json_pack("{s:I, s:I, s:I, s:I}", "range", (json_int_t)s->messages_lost_range, "noise",
                                  (json_int_t)s->messages_lost_noise, "collision",
                                  (json_int_t)s->messages_lost_collision, "not_listening",
                                  (json_int_t)s->messages_lost_not_listening));
    json_object_set_new(j, "messages_unaddressed", json_integer(s->messages_unaddressed));
    json_object_set_new(j, "usbl_fixes", json_integer(s->fixes));
    json_object_set_new(j, "gnss_surfacings", json_integer(s->gnss_surfacings));
    json_object_set_new(j, "gnss_surfacings_planned", json_integer(s->gnss_surfacings_planned));
    json_object_set_new(j, "gnss_surfacing_s", num_or_null(s->gnss_surfacing_s));
    json_object_set_new(j, "picture_age_s", num_or_null(s->picture_age_s));
    json_object_set_new(j, "picture_age_planned_s", num_or_null(s->picture_age_planned_s));
    json_object_set_new(j, "loss_planned", num_or_null(s->loss_planned));
    json_object_set_new(j, "lead_picture_age_s", num_or_null(s->lead_picture_age_s));
    json_object_set_new(j, "statuses_relayed", json_integer(s->relayed));
    /* the post's picture by phase, named as the plan's comms.picture_age_by_phase */
    json_t *ph = json_array();
    for (int i = 0; i < s->n_phases && i < PLN_MAX_PHASES; i++) {
        if (!isfinite(s->phase_picture_age_s[i]) && !isfinite(s->phase_picture_age_planned_s[i]))
            continue;
        int a = p->comms.phase[i].area;
        const char *name = a >= 0 && a < m->n_areas ? m->areas[a].name : p->comms.phase[i].is_return ? "return" : "transit";
        json_array_append_new(ph, json_pack("{s:s,s:s,s:o,s:o}", "phase", a >= 0 ? "survey" : name, "name", name,
                                            "picture_age_s", num_or_null(s->phase_picture_age_s[i]),
                                            "planned_s", num_or_null(s->phase_picture_age_planned_s[i])));
    }
    json_object_set_new(j, "picture_age_by_phase", ph);
    json_object_set_new(j, "faults", json_integer(s->faults));
    json_object_set_new(j, "replans", json_integer(s->replans));
    json_object_set_new(j, "lanes_total", json_integer(s->lanes_total));
    json_object_set_new(j, "lanes_done", json_integer(s->lanes_done));
    json_object_set_new(j, "lanes_orphaned", json_integer(s->lanes_orphaned));
    json_object_set_new(j, "lanes_recovered", json_integer(s->lanes_recovered));
    json_object_set_new(j, "steps", json_integer(s->steps));
    /* issue 23: the outcome line, the closest approach, coverage as believed, events */
    json_object_set_new(j, "outcome", s->outcome[0] ? json_string(s->outcome) : json_null());
    json_t *ca = json_object();
    int far = !isfinite(s->min_separation_m);
    json_object_set_new(ca, "m", num_or_null(s->min_separation_m));
    json_object_set_new(ca, "t_s", far ? json_null() : json_real(s->min_separation_t_s));
    json_object_set_new(ca, "vehicles", far ? json_null()
                                            : json_pack("[i,i]", s->min_separation_pair[0] + 1,
                                                        s->min_separation_pair[1] + 1));
    json_object_set_new(ca, "situation", far ? json_null()
                                             : json_pack("[s,s]", grp_situation_name(s->min_separation_situation[0]),
                                                         grp_situation_name(s->min_separation_situation[1])));
    json_object_set_new(j, "closest_approach", ca);
    json_object_set_new(j, "coverage_believed", json_real(s->coverage_believed));
    json_object_set_new(j, "coverage_margin_m", num_or_null(s->coverage_margin_m));
    json_object_set_new(j, "nav_beyond_margin", json_boolean(s->nav_beyond_margin));
    json_object_set_new(j, "gaps", json_integer(s->gaps));
    json_object_set_new(j, "gap_m2", json_real(s->gap_m2));
    json_object_set_new(j, "vehicle_hours", json_real(s->vehicle_hours));
    json_object_set_new(j, "events", rep_events_json(s->events));
    json_object_set_new(j, "real_time_factor", wall_s > 0 ? json_real(s->duration_s / wall_s) : json_null());
    return j;
}


shl_code rep_parse_faults(const char *spec, int nv, grp_def *d, shl_err *e)
{
    if (strlen(spec) > REP_MAX_FAULT_SPEC)
        return shl_fail(e, SHL_ERANGE, "faults", "specification longer than %d characters", REP_MAX_FAULT_SPEC);
    char buf[REP_MAX_FAULT_SPEC + 1];
    snprintf(buf, sizeof buf, "%s", spec);
    char *save = NULL;
    d->n_faults = 0;
    int i = 0;
    for (char *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save), i++) {
        if (d->n_faults == GRP_MAX_FAULTS)
            return shl_fail(e, SHL_ERANGE, "faults", "at most %d faults", GRP_MAX_FAULTS);
        char *colon = strchr(tok, ':'), *at = colon ? strchr(colon, '@') : NULL;
        if (!colon || !at)
            return shl_fail(e, SHL_EINVAL, "faults", "fault %d \"%.40s\" is not KIND:VEHICLE@T_S (e.g. thruster:2@1800)",
                            i + 1, tok);
        *colon = *at = '\0';
        int kind = grp_fault_from_name(tok);
        if (kind < 0)
            return shl_fail(e, SHL_EINVAL, "faults", "unknown fault \"%.40s\" (thruster, comms, nav, battery)", tok);
        char *end;
        long veh = strtol(colon + 1, &end, 10);
        if (end == colon + 1 || *end || veh < 1 || veh > nv)
            return shl_fail(e, SHL_EINVAL, "faults", "fault %d: vehicle must be 1..%d (1 is the leader), got \"%.20s\"",
                            i + 1, nv, colon + 1);
        double t = strtod(at + 1, &end);
        if (end == at + 1 || *end || !isfinite(t) || t < 0 || t > 1e7)
            return shl_fail(e, SHL_EINVAL, "faults", "fault %d: time must be seconds in [0, 1e7], got \"%.20s\"", i + 1,
                            at + 1);
        grp_fault *f = &d->faults[d->n_faults++];
        f->kind = (grp_fault_kind)kind;
        f->vehicle = (int)veh - 1;
        f->t_s = t;
    }
    /* in time order, stable */
    for (int a = 1; a < d->n_faults; a++)
        for (int b = a; b > 0 && d->faults[b].t_s < d->faults[b - 1].t_s; b--) {
            grp_fault t = d->faults[b];
            d->faults[b] = d->faults[b - 1];
            d->faults[b - 1] = t;
        }
    return SHL_OK;
}
