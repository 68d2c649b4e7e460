/* SPDX-License-Identifier: MIT
 * runs.c — the server's pool of simulated runs (see runs.h): building a run from its
 * stored plan, the frame and event callbacks that feed the websocket hub and the
 * store, and the monitor thread that finishes runs and starts queued ones. */
#include "runs.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../engine/plan.h"
#include "../engine/export.h"
#include "../engine/gaps.h"
#include "../engine/report.h"
#include "../runtime/runner.h"
#include "../runtime/vdir.h"

#define FRAME_BUF 32768
#define R2D (180.0 / M_PI)

typedef struct rrun {
    int used, active;
    int64_t id;
    uint64_t seed;
    double time_scale, rate_hz;
    msn_mission *m;
    pln_plan *p;
    veh_model *vm;
    ctl_autopilot_def ap;
    run_ctl *ctl;
    const grp_sim *g; /* the run's simulation, owned by ctl: its coverage maps at the end */
    struct rm *owner;
    char topic[HUB_TOPIC];
    double last_wire, next_store, last_status;
    int64_t seq;
    run_state last_state;
    char *buf;
} rrun;

struct rm {
    db *d;
    hub *h;
    char vehicle_dir[4096];
    fz_system *threat;
    int max_active;
    pthread_mutex_t lock;
    rrun runs[RM_MAX_RUNS];
    pthread_t monitor;
    int stop;
};

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double finite_or(double v, double alt) { return isfinite(v) ? v : alt; }

/* ,"key":v with that many decimals, or null when v is not finite. */
static int opt_num(char *out, size_t n, const char *key, double v, int decimals)
{
    return isfinite(v) ? snprintf(out, n, ",\"%s\":%.*f", key, decimals, v) : snprintf(out, n, ",\"%s\":null", key);
}

/* One vehicle of a frame as JSON (numbers only, so no escaping is needed). */
static int vehicle_json(const msn_mission *m, const grp_frame *fr, int k, char *out, size_t n)
{
    const grp_vehicle_frame *v = &fr->v[k];
    double lon, lat, elon, elat, plon = 0, plat = 0;
    exp_lonlat(m, v->x, v->y, &lon, &lat);
    exp_lonlat(m, v->est_x, v->est_y, &elon, &elat);
    int post = isfinite(v->post_age_s);
    if (post)
        exp_lonlat(m, v->post_x, v->post_y, &plon, &plat);
    int w = snprintf(out, n,
                     "{\"id\":%d,\"lon\":%.7f,\"lat\":%.7f,\"depth_m\":%.2f,\"est_lon\":%.7f,\"est_lat\":%.7f,"
                     "\"est_depth_m\":%.2f,\"altitude_m\":%.2f,\"roll_deg\":%.2f,\"pitch_deg\":%.2f,\"heading_deg\":%.2f,"
                     "\"u_mps\":%.3f,\"v_mps\":%.3f,\"w_mps\":%.3f,\"sog_mps\":%.3f,\"rpm\":%.0f,\"rudder_deg\":%.2f,"
                     "\"stern_deg\":%.2f,\"battery_wh\":%.1f,\"energy_wh\":%.1f,\"mode\":\"%s\",\"comm_ok\":%s,"
                     "\"leader_age_s\":%.1f,\"threat\":\"%s\",\"threat_value\":%.3f,\"tau_s\":%.1f",
                     k + 1, lon, lat, v->z, elon, elat, v->est_z, finite_or(v->altitude_m, -1), v->roll * R2D,
                     v->pitch * R2D, fmod(v->yaw * R2D + 720, 360), v->u, v->v, v->w, v->speed_over_ground, v->rpm,
                     v->rudder_rad * R2D, v->stern_rad * R2D, v->battery_wh, v->energy_wh, grp_mode_name(v->mode),
                     v->comm_ok ? "true" : "false", finite_or(v->leader_age_s, -1), thr_level_name(v->threat),
                     v->threat_value, v->tau_s);
    if (w < 0 || (size_t)w >= n)
        return -1;
    int w2 = post ? snprintf(out + w, n - (size_t)w, ",\"post\":{\"lon\":%.7f,\"lat\":%.7f,\"depth_m\":%.2f,\"age_s\":%.1f}",
                             plon, plat, v->post_z, v->post_age_s)
                  : snprintf(out + w, n - (size_t)w, ",\"post\":null");
    if (w2 < 0 || (size_t)(w + w2) >= n)
        return -1;
    w += w2;
    /* the panel's set points and the side-scan's swath as it paints */
    double sp[3] = {isfinite(v->heading_sp) ? fmod(v->heading_sp * R2D + 720, 360) : NAN, v->depth_sp, v->speed_sp};
    static const char *const sp_key[3] = {"heading_sp_deg", "depth_sp_m", "speed_sp_mps"};
    for (int i = 0; i < 3; i++) {
        w2 = opt_num(out + w, n - (size_t)w, sp_key[i], sp[i], i == 2 ? 3 : 2);
        if (w2 < 0 || (size_t)(w + w2) >= n)
            return -1;
        w += w2;
    }
    /* the group's coverage so far, in every vehicle's row: the store keeps rows, not
     * frames, and a replay builds the coverage up from them */
    w2 = snprintf(out + w, n - (size_t)w, ",\"swath_m\":%.1f,\"coverage_fraction\":%.5f,\"neighbours_m\":[", v->swath_m,
                  fr->coverage_fraction);
    w += w2;
    for (int j = 0; j < fr->n && (size_t)w + 16 < n; j++)
        w += snprintf(out + w, n - (size_t)w, "%s%.1f", j ? "," : "", isfinite(v->neighbour_m[j]) ? v->neighbour_m[j] : -1.0);
    if ((size_t)w + 3 >= n)
        return -1;
    w += snprintf(out + w, n - (size_t)w, "]}");
    return w;
}

static void on_frame(void *ctx, const grp_frame *fr)
{
    rrun *r = ctx;
    /* paced, the frames come at rate_hz of wall time already; unpaced, they come in
     * bursts and the wall clock thins them */
    double now = wall_now();
    int wire = r->rate_hz > 0 && (r->time_scale > 0 || now - r->last_wire >= 1.0 / r->rate_hz);
    int store = fr->t_s >= r->next_store;
    if (!wire && !store)
        return;
    /* the frame once; the store takes its vehicles out of it, one row each */
    double rlon, rlat;
    exp_lonlat(r->m, fr->rhab_x, fr->rhab_y, &rlon, &rlat);
    struct timespec wall;
    clock_gettime(CLOCK_REALTIME, &wall);
    /* sent_ms: when the frame left the run (UTC ms), so watchers can see their delay */
    int w = snprintf(r->buf, FRAME_BUF,
                     "{\"type\":\"frame\",\"run\":%lld,\"t_s\":%.2f,\"sent_ms\":%lld,\"coverage_fraction\":%.5f,"
                     "\"rhab\":{\"lon\":%.7f,\"lat\":%.7f},\"vehicles\":[",
                     (long long)r->id, fr->t_s, (long long)wall.tv_sec * 1000 + wall.tv_nsec / 1000000,
                     fr->coverage_fraction, rlon, rlat);
    int start[PLN_MAX_VEHICLES], end[PLN_MAX_VEHICLES];
    for (int k = 0; k < fr->n && w > 0; k++) {
        if (k)
            r->buf[w++] = ',';
        int v = vehicle_json(r->m, fr, k, r->buf + w, FRAME_BUF - (size_t)w - 4);
        start[k] = w;
        w = v < 0 ? -1 : w + v;
        end[k] = w;
    }
    if (w < 0)
        return;
    if (store) {
        r->next_store = (floor(fr->t_s / RM_STORE_EVERY_S) + 1) * RM_STORE_EVERY_S; /* on a 10 s grid */
        for (int k = 0; k < fr->n; k++) {
            char keep = r->buf[end[k]];
            r->buf[end[k]] = '\0';
            (void)db_batch_telemetry(r->owner->d, r->id, NULL, fr->t_s, k + 1, r->buf + start[k], NULL);
            r->buf[end[k]] = keep;
        }
    }
    if (!wire)
        return;
    r->last_wire = now;
    w += snprintf(r->buf + w, FRAME_BUF - (size_t)w, "]}");
    hub_publish(r->owner->h, r->topic, r->buf, (size_t)w, 1, 0);
}

static void on_event(void *ctx, const grp_event *ev)
{
    rrun *r = ctx;
    double lon, lat;
    exp_lonlat(r->m, ev->x_m, ev->y_m, &lon, &lat);
    r->seq++;
    json_t *body = json_pack("{s:s,s:I,s:I,s:f,s:s,s:i,s:i,s:f,s:f,s:f,s:s}", "type", "event", "run", (json_int_t)r->id,
                             "seq", (json_int_t)r->seq, "t_s", ev->t_s, "kind", grp_event_name(ev->kind), "vehicle",
                             ev->vehicle >= 0 ? ev->vehicle + 1 : 0, "other", ev->other, "lon", lon, "lat", lat, "value",
                             isfinite(ev->value) ? ev->value : 0.0, "text", ev->text);
    char *t = body ? json_dumps(body, JSON_COMPACT | JSON_REAL_PRECISION(10)) : NULL;
    json_decref(body);
    if (!t)
        return;
    (void)db_batch_event(r->owner->d, r->id, r->seq, ev->t_s, grp_event_name(ev->kind),
                         ev->vehicle >= 0 ? ev->vehicle + 1 : 0, t, NULL);
    /* contacts as the vehicles reported them; whether one was a real object is the
     * simulation's knowledge, kept as the object's class (or "false alarm") */
    if (ev->kind == GRP_EV_DETECTION || ev->kind == GRP_EV_DOCUMENTED) {
        const char *what = ev->object_class >= 0 && ev->object_class < r->m->n_objects
                               ? r->m->objects[ev->object_class].cls
                               : "false alarm";
        (void)db_batch_contact(r->owner->d, r->id, ev->t_s, ev->vehicle + 1, lon, lat, what,
                               ev->kind == GRP_EV_DOCUMENTED, NULL);
    }
    hub_publish(r->owner->h, r->topic, t, strlen(t), 0, 0);
    free(t);
}

static void publish_status(rm *o, rrun *r, const char *state, double t_s)
{
    char buf[256];
    int n = snprintf(buf, sizeof buf, "{\"type\":\"status\",\"run\":%lld,\"state\":\"%s\",\"t_s\":%.2f,\"planned_s\":%.1f}",
                     (long long)r->id, state, t_s, r->p ? r->p->duration_s : 0.0);
    hub_publish(o->h, r->topic, buf, (size_t)n, 0, 1);
}

static void release(rrun *r)
{
    if (r->ctl)
        run_free(r->ctl);
    free(r->m);
    free(r->p);
    free(r->vm);
    free(r->buf);
    memset(r, 0, sizeof *r);
}

shl_code rm_load_plan(db *d, const char *vehicle_dir, int64_t plan_id, msn_mission *m, pln_plan *p, veh_model *vm,
                      ctl_autopilot_def *ap, char **plan_json, shl_err *e)
{
    if (plan_json)
        *plan_json = NULL;
    db_plan plan;
    memset(&plan, 0, sizeof plan);
    shl_code rc = db_plan_get(d, plan_id, &plan, e);
    json_t *pj = rc ? NULL : json_loads(plan.plan, 0, NULL);
    json_t *mj = pj ? json_object_get(pj, "mission") : NULL;
    char *mtext = mj ? json_dumps(mj, JSON_COMPACT) : NULL;
    json_decref(pj);
    if (!rc && !mtext)
        rc = shl_fail(e, mj ? SHL_ENOMEM : SHL_EINVAL, "plan", mj ? "out of memory" : "the plan carries no mission");
    if (!rc && plan_json) {
        *plan_json = plan.plan; /* handed over */
        plan.plan = NULL;
    }
    db_plan_free(&plan);
    msn_errors errs;
    if (!rc && msn_parse(mtext, strlen(mtext), m, &errs) != SHL_OK)
        rc = shl_fail(e, SHL_EINVAL, "plan.mission", "%s: %s", errs.err[0].field, errs.err[0].msg);
    free(mtext);
    if (!rc)
        rc = vdir_load_vehicle(vehicle_dir, m->fleet.vehicle, vm, NULL, ap, e);
    if (!rc)
        rc = pln_plan_mission(m, vm, p, e);
    if (rc && plan_json) {
        free(*plan_json);
        *plan_json = NULL;
    }
    return rc;
}

/* Builds run r (its id set) from the store and starts it flying. */
static shl_code activate(rm *o, rrun *r, shl_err *e)
{
    db_run run;
    shl_code rc = db_run_get(o->d, r->id, &run, e);
    if (rc)
        return rc;
    r->seed = run.seed;
    r->time_scale = run.time_scale;
    r->rate_hz = run.rate_hz;
    r->m = malloc(sizeof *r->m);
    r->p = malloc(sizeof *r->p);
    r->vm = malloc(sizeof *r->vm);
    r->buf = malloc(FRAME_BUF);
    if (!r->m || !r->p || !r->vm || !r->buf)
        rc = shl_fail(e, SHL_ENOMEM, "plan", "out of memory");
    if (!rc)
        rc = rm_load_plan(o->d, o->vehicle_dir, run.plan_id, r->m, r->p, r->vm, &r->ap, NULL, e);
    grp_def d = grp_def_default(r->seed);
    d.threat_rules = o->threat;
    if (!rc && run.faults && run.faults[0]) {
        /* the column holds the CLI's text as a JSON string (api.c); a row from before
         * that holds the text itself */
        json_t *fj = json_loads(run.faults, JSON_DECODE_ANY, NULL);
        rc = rep_parse_faults(json_is_string(fj) ? json_string_value(fj) : run.faults, r->p->n_vehicles, &d, e);
        json_decref(fj);
    }
    db_run_free(&run);
    if (rc)
        return rc;
    /* frames for the wire at rate_hz per wall second: per simulated second that is
     * rate / pace, at least one a simulated second for storage */
    double hz = r->time_scale > 0 ? r->rate_hz / r->time_scale : 1;
    d.frame_hz = fmin(1 / d.dt_s, fmax(hz, 1 / RM_STORE_EVERY_S));
    d.on_frame = on_frame;
    d.on_event = on_event;
    d.ctx = r;
    grp_sim *g = grp_create(r->m, r->p, r->vm, &r->ap, &d, e);
    if (!g)
        return e->code ? e->code : SHL_EINVAL;
    r->owner = o;
    snprintf(r->topic, sizeof r->topic, "run:%lld", (long long)r->id);
    r->ctl = run_start(g, r->time_scale, e);
    if (!r->ctl) {
        grp_destroy(g);
        return e->code ? e->code : SHL_ENOMEM;
    }
    r->g = g;
    r->active = 1;
    r->last_state = RUN_RUNNING;
    (void)db_run_set_state(o->d, r->id, "running", NULL, NULL, NULL);
    publish_status(o, r, "running", 0);
    return SHL_OK;
}

static void fail_run(rm *o, rrun *r, const shl_err *why)
{
    char msg[400];
    snprintf(msg, sizeof msg, "%s%s%s", why->field, why->field[0] ? ": " : "", why->msg);
    (void)db_run_set_state(o->d, r->id, "failed", NULL, msg, NULL);
    publish_status(o, r, "failed", 0);
    release(r);
}

/* The parts of the areas the run's swaths did not see (gaps.h), stored beside the run
 * for the post to draw and replan (GET /api/runs/{id}/gaps). The run's thread has
 * ended, so its maps no longer change. A failure is only logged in the run's absence
 * of gaps: the run's figures matter more. */
#define RM_GAPS_MIN_M2 200.0 /* as `shoal run --gaps` by default: smaller patches are noise */
static void store_gaps(rm *o, rrun *r)
{
    sns_map maps[MSN_MAX_AREAS];
    for (int a = 0; a < r->m->n_areas; a++)
        maps[a] = *grp_map(r->g, a);
    shl_err e;
    shl_err_clear(&e);
    json_t *j = gap_geojson(r->m, maps, r->m->n_areas, RM_GAPS_MIN_M2, &e);
    char *text = j ? json_dumps(j, JSON_COMPACT | JSON_REAL_PRECISION(10)) : NULL;
    json_decref(j);
    if (text)
        (void)db_run_set_gaps(o->d, r->id, text, NULL);
    free(text);
}

/* A run that ended: its figures stored and published. */
static void finish(rm *o, rrun *r, run_state st)
{
    grp_summary s;
    run_snapshot(r->ctl, NULL, &s);
    const char *state = st == RUN_FINISHED ? "finished" : st == RUN_STOPPED ? "stopped" : "failed";
    shl_err why;
    shl_err_clear(&why);
    if (st == RUN_FAILED)
        run_error(r->ctl, &why);
    json_t *sj = rep_summary_json(r->m, r->p, &s, run_wall_s(r->ctl), r->seed);
    char *text = sj ? json_dumps(sj, JSON_COMPACT | JSON_REAL_PRECISION(10)) : NULL;
    json_decref(sj);
    /* before the final state: a client that sees the run end finds its gaps */
    if (st != RUN_FAILED)
        store_gaps(o, r);
    (void)db_flush(o->d, NULL);
    (void)db_run_set_state(o->d, r->id, state, text, st == RUN_FAILED ? why.msg : NULL, NULL);
    publish_status(o, r, state, s.duration_s);
    if (text) {
        size_t n = strlen(text) + 96;
        char *msg = malloc(n);
        if (msg) {
            int w = snprintf(msg, n, "{\"type\":\"summary\",\"run\":%lld,\"summary\":%s}", (long long)r->id, text);
            hub_publish(o->h, r->topic, msg, (size_t)w, 0, 0);
            free(msg);
        }
    }
    free(text);
    release(r);
}

static void *monitor(void *arg)
{
    rm *o = arg;
    for (;;) {
        struct timespec ts = {0, 50 * 1000000L};
        nanosleep(&ts, NULL);
        pthread_mutex_lock(&o->lock);
        if (o->stop) {
            pthread_mutex_unlock(&o->lock);
            return NULL;
        }
        int active = 0;
        double now = wall_now();
        for (int i = 0; i < RM_MAX_RUNS; i++) {
            rrun *r = &o->runs[i];
            if (!r->used || !r->active)
                continue;
            run_state st = run_get_state(r->ctl);
            if (st == RUN_FINISHED || st == RUN_STOPPED || st == RUN_FAILED) {
                finish(o, r, st);
                continue;
            }
            active++;
            if (st != r->last_state || now - r->last_status >= 1.0) {
                if (st != r->last_state)
                    (void)db_run_set_state(o->d, r->id, st == RUN_PAUSED ? "paused" : "running", NULL, NULL, NULL);
                r->last_state = st;
                r->last_status = now;
                publish_status(o, r, run_state_name(st), run_sim_time(r->ctl));
            }
        }
        /* queued runs in order of their ids, while there is room */
        while (active < o->max_active) {
            rrun *next = NULL;
            for (int i = 0; i < RM_MAX_RUNS; i++) {
                rrun *r = &o->runs[i];
                if (r->used && !r->active && (!next || r->id < next->id))
                    next = r;
            }
            if (!next)
                break;
            shl_err e;
            shl_err_clear(&e);
            if (activate(o, next, &e) != SHL_OK)
                fail_run(o, next, &e);
            else
                active++;
        }
        pthread_mutex_unlock(&o->lock);
    }
}

rm *rm_create(db *d, hub *h, const char *vehicle_dir, const char *rules_dir, int max_active, shl_err *e)
{
    if (max_active < 1 || max_active > 64) {
        shl_fail(e, SHL_EINVAL, "workers", "must be 1..64, got %d", max_active);
        return NULL;
    }
    rm *o = calloc(1, sizeof *o);
    fz_system *rules = malloc(sizeof *rules);
    if (!o || !rules) {
        free(o);
        free(rules);
        shl_fail(e, SHL_ENOMEM, "runs", "out of memory");
        return NULL;
    }
    if (vdir_load_rules(rules_dir, "threat", rules, e) != SHL_OK) {
        free(o);
        free(rules);
        return NULL;
    }
    o->d = d;
    o->h = h;
    o->threat = rules;
    o->max_active = max_active;
    snprintf(o->vehicle_dir, sizeof o->vehicle_dir, "%s", vehicle_dir);
    pthread_mutex_init(&o->lock, NULL);
    if (pthread_create(&o->monitor, NULL, monitor, o) != 0) {
        pthread_mutex_destroy(&o->lock);
        free(rules);
        free(o);
        shl_fail(e, SHL_ENOMEM, "runs", "cannot start the run monitor");
        return NULL;
    }
    return o;
}

static rrun *find(rm *o, int64_t id)
{
    for (int i = 0; i < RM_MAX_RUNS; i++)
        if (o->runs[i].used && o->runs[i].id == id)
            return &o->runs[i];
    return NULL;
}

shl_code rm_start(rm *o, int64_t id, shl_err *e)
{
    pthread_mutex_lock(&o->lock);
    rrun *slot = NULL;
    for (int i = 0; i < RM_MAX_RUNS && !slot; i++)
        if (!o->runs[i].used)
            slot = &o->runs[i];
    if (!slot || find(o, id)) {
        pthread_mutex_unlock(&o->lock);
        return slot ? shl_fail(e, SHL_ESTATE, "id", "run %lld is already flying", (long long)id)
                     : shl_fail(e, SHL_ERANGE, "runs", "%d runs are flying or waiting: try again later", RM_MAX_RUNS);
    }
    slot->used = 1;
    slot->id = id; /* the monitor activates it when there is room */
    pthread_mutex_unlock(&o->lock);
    return SHL_OK;
}

shl_code rm_control(rm *o, int64_t id, const char *action, shl_err *e)
{
    int pause = !strcmp(action, "pause"), resume = !strcmp(action, "resume"), stop = !strcmp(action, "stop");
    if (!pause && !resume && !stop)
        return shl_fail(e, SHL_EINVAL, "action", "\"%.20s\" is not pause, resume or stop", action);
    pthread_mutex_lock(&o->lock);
    rrun *r = find(o, id);
    shl_code rc = SHL_OK;
    if (!r) {
        rc = shl_fail(e, SHL_ESTATE, "id", "run %lld is not flying", (long long)id);
    } else if (!r->active) {
        if (stop) { /* still queued: it never flies */
            (void)db_run_set_state(o->d, id, "stopped", NULL, NULL, NULL);
            memset(r, 0, sizeof *r);
        } else {
            rc = shl_fail(e, SHL_ESTATE, "id", "run %lld is queued, not flying yet", (long long)id);
        }
    } else if (run_get_state(r->ctl) >= RUN_STOPPED) {
        rc = shl_fail(e, SHL_ESTATE, "id", "run %lld has ended", (long long)id);
    } else if (pause) {
        run_pause(r->ctl);
    } else if (resume) {
        run_resume(r->ctl);
    } else {
        run_stop(r->ctl);
    }
    pthread_mutex_unlock(&o->lock);
    return rc;
}

/* The flying run id, with the pool's lock held (the caller unlocks); NULL with e set
 * when it is not flying. */
static rrun *flying(rm *o, int64_t id, shl_err *e)
{
    pthread_mutex_lock(&o->lock);
    rrun *r = find(o, id);
    if (r && r->active)
        return r;
    shl_fail(e, SHL_ESTATE, "id", "run %lld is not flying", (long long)id);
    return NULL;
}

shl_code rm_command(rm *o, int64_t id, grp_command_arg *a, const double (*lonlat)[2], shl_err *e)
{
    rrun *r = flying(o, id, e);
    shl_code rc = r ? SHL_OK : e->code;
    for (int i = 0; r && lonlat && i < a->n_waypoints && i < GRP_CMD_MAX_WAYPOINTS; i++)
        exp_ned(r->m, lonlat[i][0], lonlat[i][1], &a->waypoints[i].x_m, &a->waypoints[i].y_m);
    if (r)
        rc = run_command_args(r->ctl, a, e);
    pthread_mutex_unlock(&o->lock);
    return rc;
}

shl_code rm_fault(rm *o, int64_t id, grp_fault_kind kind, int vehicle, shl_err *e)
{
    rrun *r = flying(o, id, e);
    shl_code rc = r ? run_fault(r->ctl, kind, vehicle, e) : e->code;
    pthread_mutex_unlock(&o->lock);
    return rc;
}

shl_code rm_gains(rm *o, int64_t id, int k, ctl_autopilot_def *out, shl_err *e)
{
    rrun *r = flying(o, id, e);
    shl_code rc = r ? run_gains(r->ctl, k, out, e) : e->code;
    pthread_mutex_unlock(&o->lock);
    return rc;
}

json_t *rm_live(rm *o, int64_t id, int with_summary)
{
    pthread_mutex_lock(&o->lock);
    rrun *r = find(o, id);
    json_t *j = NULL;
    if (r && r->active) {
        /* A run whose thread has ended but whose figures the monitor has not stored yet
         * (up to one monitor tick) is still "running" to readers: "finished" must come
         * with its summary, or a poller that sees the state change reads a null one. */
        run_state st = run_get_state(r->ctl);
        int ended = st == RUN_FINISHED || st == RUN_STOPPED || st == RUN_FAILED;
        j = json_pack("{s:s,s:f,s:f}", "state", ended ? "running" : run_state_name(st), "t_s", run_sim_time(r->ctl),
                      "planned_s", r->p->duration_s);
        if (with_summary) {
            grp_summary s;
            run_snapshot(r->ctl, NULL, &s);
            json_object_set_new(j, "summary", rep_summary_json(r->m, r->p, &s, run_wall_s(r->ctl), r->seed));
        }
    } else if (r) {
        j = json_pack("{s:s}", "state", "queued");
    }
    pthread_mutex_unlock(&o->lock);
    return j;
}

void rm_counts(rm *o, int *active, int *queued)
{
    pthread_mutex_lock(&o->lock);
    *active = *queued = 0;
    for (int i = 0; i < RM_MAX_RUNS; i++)
        if (o->runs[i].used)
            (*(o->runs[i].active ? active : queued))++;
    pthread_mutex_unlock(&o->lock);
}

void rm_destroy(rm *o)
{
    if (!o)
        return;
    pthread_mutex_lock(&o->lock);
    o->stop = 1;
    pthread_mutex_unlock(&o->lock);
    pthread_join(o->monitor, NULL);
    for (int i = 0; i < RM_MAX_RUNS; i++) {
        rrun *r = &o->runs[i];
        if (!r->used)
            continue;
        if (r->active) {
            run_stop(r->ctl);
            run_wait(r->ctl);
        }
        /* the server is going away mid-run: as after a crash, the run can be flown
         * again from its seed */
        (void)db_run_set_state(o->d, r->id, "interrupted", NULL, "the server stopped during the run", NULL);
        release(r);
    }
    (void)db_flush(o->d, NULL);
    pthread_mutex_destroy(&o->lock);
    free(o->threat);
    free(o);
}
