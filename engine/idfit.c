/* SPDX-License-Identifier: MIT
 * idfit.c — identification at the edge (see idfit.h): a trial log's columns handed to
 * ident.c, and what was found as the JSON summary `shoal identify` prints and
 * POST /api/identify answers. Where a vehicle file gives the parts of the linear
 * sub-model the trial does not measure (the yaw inertia for the Nomoto fit, the pitch
 * inertia, righting moment and stern-plane moment for the relay test), the
 * coefficients of the 6-DOF model are derived from the fit at the trial's speed, so
 * they can be set in a vehicle file. */
#include "idfit.h"

#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geo.h"
#include "ident.h"

idf_params idf_params_default(void)
{
    return (idf_params){.settle = 20, .stern_moment = NAN, .speed = NAN, .rho = 1025, .length = NAN,
                        .diameter = NAN, .mass = NAN, .from = -INFINITY, .to = INFINITY};
}

static void found_add(idf_found *f, const char *key, double value)
{
    if (f->n < 8 && isfinite(value)) {
        f->key[f->n] = key;
        f->value[f->n++] = value;
    }
}


static const veh_coef_def *coef(const veh_model *m, const char *name)
{
    int i = veh_coef_index(&m->def, name);
    return i < 0 ? NULL : &m->def.coefs[i];
}

/* One fit's working state: its options, log and model in; the summary's series and
 * the refusal out (usage: a problem with the options, not with the log). */
typedef struct fit {
    const idf_params *o;
    const char *log; /* the log's name, for messages */
    const tlog *l;
    const veh_model *m;
    json_t *series; /* {"name": [..], …}, every array of the same length */
    size_t every;   /* keep every k-th sample of the series (the API thins them) */
    int usage;
    shl_err e;
} fit;

static json_t *fail(fit *c, const shl_err *e)
{
    c->e = *e;
    return NULL;
}

static json_t *fail_usage(fit *c, const char *field, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

static json_t *fail_usage(fit *c, const char *field, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    c->usage = 1;
    c->e.code = SHL_EINVAL;
    snprintf(c->e.field, sizeof c->e.field, "%s", field);
    vsnprintf(c->e.msg, sizeof c->e.msg, fmt, ap);
    va_end(ap);
    return NULL;
}

static void add_series(fit *c, const char *name, const double *v, size_t n)
{
    json_t *a = json_array();
    for (size_t i = 0; i < n; i += c->every)
        json_array_append_new(a, json_real(isfinite(v[i]) ? v[i] : 0));
    json_object_set_new(c->series, name, a);
}

/* seed 001 §5.2.1: r/δ = K/(Ts+1) is the yaw row of the linear model with the sway
 * coupling folded in, (I_z − N_ṙ) ṙ = N_r r + N_δ δ: T = (I_z − N_ṙ)/(−N_r) and
 * K = N_δ/(−N_r). The 6-DOF files scale them with speed (N_ur u, N_uudr u²), so the
 * fit gives effective values at the trial's speed. */
static void yaw_coefficients(json_t *j, const idn_yaw_fit *f, const veh_model *m, double u)
{
    double inertia = m->M[35]; /* I_z − N_ṙ about CO */
    double N_r = -inertia / f->T, N_d = f->K * inertia / f->T;
    json_t *c = json_pack("{s:f,s:f,s:f,s:f,s:f}", "Iz_minus_N_rdot", inertia, "N_r", N_r, "N_delta", N_d, "N_ur",
                          N_r / u, "N_uudr", N_d / (u * u));
    const veh_coef_def *nur = coef(m, "N_ur"), *nud = coef(m, "N_uudr");
    if (nur)
        json_object_set_new(c, "vehicle_N_ur", json_real(nur->value));
    if (nud)
        json_object_set_new(c, "vehicle_N_uudr", json_real(nud->value));
    json_object_set_new(j, "derived", c);
}

static int build_trial(fit *c, idn_trial *trial, double **buf_out);

/* --greybox: the file's own coefficients fitted so its 6-DOF replay follows r */
static int yaw_greybox(fit *c, json_t *j, const double *r, idf_found *fd)
{
    const idf_params *o = c->o;
    char list[128], *save = NULL;
    const char *names[IDN_GB_MAX];
    int k = 0;
    snprintf(list, sizeof list, "%s", o->greybox);
    for (char *tok = strtok_r(list, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (k == IDN_GB_MAX) {
            fail_usage(c, "greybox", "at most %d coefficients", IDN_GB_MAX);
            return 0;
        }
        names[k++] = tok;
    }
    if (!c->m || !k) {
        fail_usage(c, c->m ? "greybox" : "vehicle", "a grey-box fit needs the vehicle file and coefficient names");
        return 0;
    }
    idn_trial tr;
    double *buf = NULL;
    if (!build_trial(c, &tr, &buf))
        return 0;
    veh_model *scratch = malloc(sizeof *scratch);
    idn_greybox_fit g;
    shl_err e;
    int ok = scratch && idn_fit_greybox(c->m, &tr, o->current_n, o->current_e, names, k, r, scratch, &g, &e) == SHL_OK;
    if (!ok && scratch && !strcmp(e.field, "names"))
        snprintf(e.field, sizeof e.field, "greybox"); /* the option that named them */
    if (!ok)
        fail(c, scratch ? &e : &(shl_err){.code = SHL_ENOMEM, .field = "log", .msg = "out of memory"});
    free(scratch);
    free(buf);
    if (!ok)
        return 0;
    json_t *v = json_object(), *st = json_object();
    for (int i = 0; i < g.n; i++) {
        json_object_set_new(v, g.name[i], json_real(g.value[i]));
        json_object_set_new(st, g.name[i], json_real(g.start[i]));
    }
    json_object_set_new(j, "greybox", json_pack("{s:o,s:o,s:f,s:f,s:f,s:i}", "values", v, "file_values", st,
                                                "rms_start_radps", g.rms_start, "rms_radps", g.rms, "fit_percent",
                                                g.fit_percent, "replays", g.evaluations));
    *fd = (idf_found){.section = "coefficients", .origin = "identified"};
    snprintf(fd->source, sizeof fd->source, "shoal identify yaw --greybox %.60s: 6-DOF replay of the yaw rate, "
             "rms %.4f -> %.4f rad/s", c->log, g.rms_start, g.rms);
    /* the keys as the summary holds them: they live as long as j, past this call */
    for (int i = 0; i < g.n; i++)
        found_add(fd, json_object_iter_key(json_object_iter_at(v, g.name[i])), g.value[i]);
    return 1;
}

static json_t *fit_yaw(fit *c, idf_found *fd)
{
    const idf_params *o = c->o;
    const tlog *l = c->l;
    shl_err e;
    const double *t, *dr, *r = tlog_column(l, "r"), *psi = tlog_column(l, "psi");
    if (tlog_require(l, "t", "a yaw fit needs t and delta_r", &t, &e) ||
        tlog_require(l, "delta_r", "a yaw fit needs t and delta_r", &dr, &e))
        return fail(c, &e);
    if (!r && !psi)
        return fail(c, &(shl_err){.code = SHL_EINVAL, .field = "r",
                                  .msg = "the log has neither r nor psi; map one with --columns r=COL"});
    idn_yaw_opts yo = idn_yaw_opts_default();
    yo.max_delay_s = o->max_delay;
    yo.fit_bias = !o->no_bias;
    idn_yaw_fit f;
    size_t n = (size_t)l->n_rows;
    if (idn_fit_yaw(t, dr, r, r ? NULL : psi, n, &yo, &f, &e) != SHL_OK)
        return fail(c, &e);
    double *yhat = malloc(n * sizeof *yhat);
    if (!yhat || idn_yaw_simulate(&f, t, dr, n, yhat, &e) != SHL_OK) {
        free(yhat);
        return fail(c, yhat ? &e : &(shl_err){.code = SHL_ENOMEM, .field = "log", .msg = "out of memory"});
    }
    json_t *j = json_pack("{s:s,s:f,s:f,s:f,s:f,s:f,s:f,s:I,s:i,s:b}", "model", "r/delta = K/(T s + 1), delayed",
                          "K", f.K, "T", f.T, "delay_s", f.tau, "bias_radps", f.bias, "fit_percent", f.fit_percent,
                          "rms_radps", f.rms, "samples", (json_int_t)f.n_used, "rudder_steps", f.n_steps,
                          "from_heading", f.from_heading);
    if (c->m && isfinite(o->speed) && o->speed > 0)
        yaw_coefficients(j, &f, c->m, o->speed);
    if (o->greybox && (!r || !yaw_greybox(c, j, r, fd))) {
        if (!r)
            fail_usage(c, "greybox", "a grey-box fit needs the logged r");
        free(yhat);
        json_decref(j);
        return NULL;
    }
    add_series(c, "t", t, n);
    add_series(c, "delta_r", dr, n);
    add_series(c, "r", r ? r : yhat, n); /* without a logged r, the fit's own twice */
    add_series(c, "r_fit", yhat, n);
    free(yhat);
    return j;
}

static json_t *fit_pitch(fit *c)
{
    const idf_params *o = c->o;
    const tlog *l = c->l;
    const veh_model *m = c->m;
    shl_err e;
    const double *t, *ds, *y;
    if (tlog_require(l, "t", "a relay test needs t and delta_s", &t, &e) ||
        tlog_require(l, "delta_s", "a relay test needs t and delta_s", &ds, &e))
        return fail(c, &e);
    if (o->output && strcmp(o->output, "depth") && strcmp(o->output, "pitch"))
        return fail_usage(c, "output", "\"%s\" is not pitch or depth", o->output);
    int depth = o->output ? !strcmp(o->output, "depth") : !tlog_column(l, "theta");
    if (tlog_require(l, depth ? "z" : "theta", "the relay test's output", &y, &e))
        return fail(c, &e);
    if (!m || !(o->speed > 0))
        return fail_usage(c, m ? "speed" : "vehicle", "the relay test needs the vehicle (inertia, righting moment) "
                                                      "and the trial's speed");
    /* seed 001 eq. 34: θ/δs = b / (J s² + D s + k) */
    const veh_coef_def *mds = coef(m, "M_uuds");
    double b = isfinite(o->stern_moment) ? o->stern_moment : mds ? fabs(mds->value) * o->speed * o->speed : NAN;
    if (!isfinite(b))
        return fail_usage(c, "stern_moment", "the vehicle file has no M_uuds: give the stern-plane moment per rad "
                                             "at the trial speed (N m/rad)");
    idn_pitch_model pm = {.J = m->M[28], .k = m->def.r_g_m[2] * m->W - m->def.r_b_m[2] * m->B, .b = b, .u = o->speed};
    idn_relay_fit f;
    size_t n = (size_t)l->n_rows;
    if (idn_fit_relay(t, ds, y, n, depth ? IDN_RELAY_DEPTH : IDN_RELAY_PITCH, o->settle, &pm, &f, &e) != SHL_OK)
        return fail(c, &e);
    json_t *j = json_pack("{s:s,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:i,s:f,s:f}", "output", depth ? "z" : "theta",
                          "relay_d_rad", f.d, "period_s", f.period_s, "omega_u", f.omega_u, "amplitude", f.a, "N_a",
                          f.N_a, "M_q", f.M_q, "M_uq", f.M_q / o->speed, "J", pm.J, "k", pm.k, "b", pm.b, "cycles",
                          f.n_cycles, "period_spread", f.period_spread, "amplitude_spread", f.amp_spread);
    const veh_coef_def *muq = coef(m, "M_uq");
    if (muq)
        json_object_set_new(j, "vehicle_M_uq", json_real(muq->value));
    add_series(c, "t", t, n);
    add_series(c, "delta_s", ds, n);
    add_series(c, depth ? "z" : "theta", y, n);
    return j;
}

static json_t *fit_surge(fit *c, idf_found *fd)
{
    const tlog *l = c->l;
    shl_err e;
    const double *u, *F;
    if (tlog_require(l, "u", "a tow test needs u and force", &u, &e) ||
        tlog_require(l, "force", "a tow test needs u and force", &F, &e))
        return fail(c, &e);
    idn_surge_fit f;
    size_t n = (size_t)l->n_rows;
    if (idn_fit_surge(u, F, n, &f, &e) != SHL_OK)
        return fail(c, &e);
    json_t *j = json_pack("{s:s,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:i,s:I}", "model", "F = c0 + c1 u + c2 u|u|", "c0", f.c0,
                          "c1", f.c1, "c2", f.c2, "X_u", f.X_u, "X_u|u|", f.X_uu, "r2", f.r2, "rms_N", f.rms, "speeds",
                          f.n_speeds, "samples", (json_int_t)f.n_used);
    *fd = (idf_found){.section = "coefficients", .origin = "identified"};
    snprintf(fd->source, sizeof fd->source, "shoal identify surge %.60s: tow test at %d speeds, R² %.4f", c->log,
             f.n_speeds, f.r2);
    found_add(fd, "X_u", f.X_u);
    found_add(fd, "X_u|u|", f.X_uu);
    add_series(c, "u", u, n);
    add_series(c, "force", F, n);
    double *fit_f = malloc(n * sizeof *fit_f);
    if (fit_f) {
        for (size_t i = 0; i < n; i++)
            fit_f[i] = f.c0 + f.c1 * u[i] + f.c2 * u[i] * fabs(u[i]);
        add_series(c, "force_fit", fit_f, n);
    }
    free(fit_f);
    return j;
}

static json_t *fit_geometry(fit *c, idf_found *fd)
{
    const idf_params *o = c->o;
    const veh_model *m = c->m;
    double L = isfinite(o->length) ? o->length : m ? m->def.length_m : NAN;
    double D = isfinite(o->diameter) ? o->diameter : m ? m->def.diameter_m : NAN;
    double M = isfinite(o->mass) ? o->mass : m ? m->def.mass_kg : NAN;
    if (!isfinite(L) || !isfinite(D) || !isfinite(M))
        return fail_usage(c, isfinite(L) ? isfinite(D) ? "mass" : "diameter" : "length",
                          "geometry needs a vehicle, or the length, diameter and mass");
    idn_geometry g;
    shl_err e;
    if (idn_geometry_from_hull(L, D, M, o->rho, &g, &e) != SHL_OK)
        return fail(c, &e);
    *fd = (idf_found){.section = "added_mass.terms", .origin = "derived"};
    snprintf(fd->source, sizeof fd->source, "shoal identify geometry: prolate ellipsoid of a %.3g m x %.3g m hull, "
             "Lamb's k-factors (seed 001 3.1.2)", L, D);
    found_add(fd, "X_udot", g.X_udot);
    found_add(fd, "Y_vdot", g.Y_vdot);
    found_add(fd, "Z_wdot", g.Z_wdot);
    found_add(fd, "M_qdot", g.M_qdot);
    found_add(fd, "N_rdot", g.N_rdot);
    return json_pack("{s:f,s:f,s:f,s:f,s:f,s:f,s:{s:f,s:f,s:f,s:f,s:f,s:f},s:[f,f,f],s:f}", "a_m", g.a, "b_m", g.b,
                     "eccentricity", g.ecc, "k1", g.k1, "k2", g.k2, "k_prime", g.kprime, "added_mass", "X_udot",
                     g.X_udot, "Y_vdot", g.Y_vdot, "Z_wdot", g.Z_wdot, "K_pdot", g.K_pdot, "M_qdot", g.M_qdot,
                     "N_rdot", g.N_rdot, "inertia_kgm2", g.Ixx, g.Iyy, g.Izz, "displaced_kg", g.displaced_kg);
}

/* The logged trial for a replay: inputs, the track (x, y, or lat, lon about the first
 * fix) and the initial state as far as the log has it. *buf (the caller frees it) holds
 * the converted track and room for the replay: 4n doubles, the replay in its first 2n. */
static int build_trial(fit *c, idn_trial *trial, double **buf_out)
{
    const tlog *l = c->l;
    shl_err e;
    const char *why = "a replay needs t, rpm, delta_r, delta_s and the track (x, y or lat, lon)";
    const double *t, *rpm, *dr, *ds, *x = tlog_column(l, "x"), *y = tlog_column(l, "y");
    if (tlog_require(l, "t", why, &t, &e) || tlog_require(l, "rpm", why, &rpm, &e) ||
        tlog_require(l, "delta_r", why, &dr, &e) || tlog_require(l, "delta_s", why, &ds, &e))
        return fail(c, &e) != NULL;
    size_t n = (size_t)l->n_rows;
    const double *lat = NULL, *lon = NULL;
    if ((!x || !y) &&
        (tlog_require(l, "lat", why, &lat, &e) || tlog_require(l, "lon", why, &lon, &e)))
        return fail(c, &e) != NULL;
    /* scratch: the GPS track in NED about its first fix (when lat, lon), the replay */
    double *buf = malloc(4 * n * sizeof *buf);
    if (!buf)
        return fail(c, &(shl_err){.code = SHL_ENOMEM, .field = "log", .msg = "out of memory"}) != NULL;
    geo_frame org;
    if (lat && geo_frame_init(&org, lat[0] * M_PI / 180, lon[0] * M_PI / 180, 0, &e) != SHL_OK) {
        free(buf);
        return fail(c, &e) != NULL;
    }
    if (lat) {
        for (size_t i = 0; i < n; i++) {
            double ned[3];
            geo_to_ned(&org, lat[i] * M_PI / 180, lon[i] * M_PI / 180, 0, ned);
            buf[2 * n + i] = ned[0];
            buf[3 * n + i] = ned[1];
        }
        x = buf + 2 * n;
        y = buf + 3 * n;
    }
    /* the initial state: what the log has of it (sim logs have it all) */
    static const char *const init[] = {"z", "psi", "u", "phi", "theta", "v", "w", "p", "q", "r"};
    double s0[10];
    for (int k = 0; k < 10; k++) {
        const double *col = tlog_column(l, init[k]);
        s0[k] = col && isfinite(col[0]) ? col[0] : 0;
    }
    idn_trial tr = {.t = t, .rpm = rpm, .delta_r = dr, .delta_s = ds, .x = x, .y = y, .n = n, .x0 = x[0], .y0 = y[0],
                    .z0 = s0[0], .psi0 = s0[1], .u0 = s0[2], .phi0 = s0[3], .theta0 = s0[4], .v0 = s0[5],
                    .w0 = s0[6], .p0 = s0[7], .q0 = s0[8], .r0 = s0[9]};
    *trial = tr;
    *buf_out = buf;
    return 1;
}

static json_t *fit_validate(fit *c)
{
    const idf_params *o = c->o;
    const veh_model *m = c->m;
    if (!m)
        return fail_usage(c, "vehicle", "validate needs the vehicle model to replay the trial through");
    shl_err e;
    idn_trial tr;
    double *buf = NULL;
    if (!build_trial(c, &tr, &buf))
        return NULL;
    size_t n = tr.n;
    const double *t = tr.t, *x = tr.x, *y = tr.y;
    idn_validation v;
    json_t *j = NULL;
    if (idn_validate(m, &tr, o->current_n, o->current_e, 0, buf, buf + n, &v, &e) != SHL_OK)
        fail(c, &e);
    else {
        j = json_pack("{s:s,s:f,s:f,s:f,s:f,s:I,s:[f,f]}", "vehicle", m->def.name, "mean_error_m", v.mean_err_m,
                      "std_error_m", v.std_err_m, "max_error_m", v.max_err_m, "final_error_m", v.final_err_m,
                      "samples", (json_int_t)v.n_used, "current_mps", o->current_n, o->current_e);
        add_series(c, "t", t, n);
        add_series(c, "x", x, n);
        add_series(c, "y", y, n);
        add_series(c, "x_model", buf, n);
        add_series(c, "y_model", buf + n, n);
    }
    free(buf);
    return j;
}

int idf_kind(const char *what)
{
    static const char *const kinds[] = {"yaw", "pitch", "surge", "geometry", "validate"};
    for (int k = 0; k < 5; k++)
        if (!strcmp(what, kinds[k]))
            return k;
    return -1;
}

json_t *idf_fit_log(int kind, const idf_params *p, const char *log_name, const tlog *l, const veh_model *m,
                    size_t every, idf_out *out, shl_err *e)
{
    fit c = {.o = p, .log = log_name, .l = l, .m = m, .every = every ? every : 1};
    memset(out, 0, sizeof *out);
    c.series = json_object();
    idf_found *fd = &out->found;
    json_t *j = kind == IDF_YAW        ? fit_yaw(&c, fd)
                : kind == IDF_PITCH    ? fit_pitch(&c)
                : kind == IDF_SURGE    ? fit_surge(&c, fd)
                : kind == IDF_GEOMETRY ? fit_geometry(&c, fd)
                : kind == IDF_VALIDATE ? fit_validate(&c)
                                       : fail_usage(&c, "kind", "%d is not a kind of fit", kind);
    if (!j) {
        json_decref(c.series);
        out->usage = c.usage;
        *e = c.e;
        return NULL;
    }
    out->series = c.series;
    return j;
}

int idf_window(tlog *l, double from, double to, shl_err *e)
{
    if (!isfinite(from) && !isfinite(to))
        return 1;
    const double *t;
    if (tlog_require(l, "t", "--from and --to select rows by t", &t, e))
        return 0;
    int k = 0;
    for (int i = 0; i < l->n_rows; i++)
        if (t[i] >= from && t[i] <= to) {
            for (int c = 0; c < l->n_cols; c++)
                l->col[c][k] = l->col[c][i];
            k++;
        }
    l->n_rows = k;
    if (k == 0)
        return !shl_fail(e, SHL_EINVAL, "t", "no row has %g <= t <= %g", from, to);
    return 1;
}

json_t *idf_fit(const char *kind_name, const idf_params *p, const char *csv, size_t len, const veh_model *m,
                size_t max_points, shl_err *e)
{
    int kind = idf_kind(kind_name);
    if (kind < 0) {
        shl_fail(e, SHL_EINVAL, "kind", "\"%.20s\" is not yaw, pitch, surge, geometry or validate", kind_name);
        return NULL;
    }
    tlog l;
    memset(&l, 0, sizeof l);
    if (kind != IDF_GEOMETRY && (tlog_parse(csv, len, p->columns, &l, e) != SHL_OK || !idf_window(&l, p->from, p->to, e))) {
        tlog_free(&l);
        return NULL;
    }
    size_t n = kind == IDF_GEOMETRY ? 1 : (size_t)l.n_rows;
    idf_out out;
    json_t *j = idf_fit_log(kind, p, "the uploaded log", &l, m,
                            max_points && n > max_points ? (n + max_points - 1) / max_points : 1, &out, e);
    tlog_free(&l);
    if (j)
        json_object_set_new(j, "series", out.series);
    return j;
}
