/* SPDX-License-Identifier: MIT
 * identify.c — `shoal identify` (see identify.h): reads a trial log, hands its columns
 * to engine/ident.c and prints what was found as JSON. Where a vehicle file gives the
 * parts of the linear sub-model the trial does not measure (the yaw inertia for the
 * Nomoto fit, the pitch inertia, righting moment and stern-plane moment for the relay
 * test), the coefficients of the 6-DOF model are derived from the fit at the trial's
 * speed, so they can be set in a vehicle file. */
#include "identify.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../engine/geo.h"
#include "../engine/ident.h"
#include "tlog.h"
#include "vdir.h"

#define EXIT_USAGE 2

typedef struct opts {
    const char *what, *log, *columns, *vehicle, *fit_csv, *output, *out, *name;
    char vehicle_path[4200];
    double speed, max_delay, settle, stern_moment, current_n, current_e;
    double length, diameter, mass, rho, from, to;
    int no_bias;
} opts;

static int usage(FILE *f)
{
    fprintf(f,
            "usage: shoal identify yaw|pitch|surge|validate LOG.csv [options]\n"
            "       shoal identify geometry (--vehicle V | --length L --diameter D --mass M) [--rho R]\n"
            "  The log is a CSV with a header row, columns as `shoal sim --csv` writes them:\n"
            "    yaw       t, delta_r and r (or psi)        → K, T, delay, fit %%\n"
            "    pitch     t, delta_s and theta (or z)      → limit cycle, M_q (needs --vehicle, --speed)\n"
            "    surge     u and force (tow test)           → X_u, X_|u|u\n"
            "    validate  t, rpm, delta_r, delta_s, x, y (or lat, lon), psi, u, z → track error (needs --vehicle)\n"
            "  --columns NAME=COL,…   map the log's columns (COL a header name or a 1-based number)\n"
            "  --from T, --to T       use the rows with T_from <= t <= T_to only (e.g. from the first step)\n"
            "  --vehicle V            a shipped vehicle name or a vehicle file\n"
            "  --speed U              the trial's speed through the water, m/s (yaw: derive N_ur, N_uudr)\n"
            "  --max-delay S          yaw: search an input delay up to S s (0)\n"
            "  --no-bias              yaw: no constant yaw-rate bias\n"
            "  --output pitch|depth   pitch: what the relay test logged (theta if the log has it)\n"
            "  --settle S             pitch: skip the first S s of the limit cycle (20)\n"
            "  --stern-moment B       pitch: stern-plane moment per rad at the trial speed, N m/rad\n"
            "                         (default: the vehicle file's M_uuds u²)\n"
            "  --current N,E          validate: the estimated current, m/s north and east (0,0)\n"
            "  --fit-csv FILE         the fitted or replayed series beside the logged ones, for plots\n"
            "  --out FILE.json        a copy of the --vehicle file with the coefficients found set in it\n"
            "                         (those it has: surge X_u, X_u|u|; geometry the added masses),\n"
            "                         each marked with its origin; yaw and pitch print theirs only\n"
            "  --name NAME            the new vehicle's name (default: the base's + \"-identified\")\n");
    return f == stderr ? EXIT_USAGE : 0;
}

static int bad_usage(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

static int bad_usage(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "shoal: identify: ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, " (shoal identify --help)\n");
    va_end(ap);
    return EXIT_USAGE;
}

static int number(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

static int parse_opts(int argc, char **argv, opts *o)
{
    *o = (opts){.settle = 20, .stern_moment = NAN, .speed = NAN, .rho = 1025, .length = NAN, .diameter = NAN,
                .mass = NAN, .from = -INFINITY, .to = INFINITY};
    if (argc < 3)
        return usage(stderr);
    o->what = argv[2];
    int i = 3;
    if (strcmp(o->what, "geometry") != 0) {
        if (argc < 4 || argv[3][0] == '-')
            return bad_usage("%s needs the log: shoal identify %s LOG.csv", o->what, o->what);
        o->log = argv[3];
        i = 4;
    }
    for (; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        double *num = !strcmp(a, "--speed")          ? &o->speed
                      : !strcmp(a, "--max-delay")    ? &o->max_delay
                      : !strcmp(a, "--settle")       ? &o->settle
                      : !strcmp(a, "--stern-moment") ? &o->stern_moment
                      : !strcmp(a, "--length")       ? &o->length
                      : !strcmp(a, "--diameter")     ? &o->diameter
                      : !strcmp(a, "--mass")         ? &o->mass
                      : !strcmp(a, "--rho")          ? &o->rho
                      : !strcmp(a, "--from")         ? &o->from
                      : !strcmp(a, "--to")           ? &o->to
                                                     : NULL;
        const char **str = !strcmp(a, "--columns")   ? &o->columns
                           : !strcmp(a, "--vehicle") ? &o->vehicle
                           : !strcmp(a, "--fit-csv") ? &o->fit_csv
                           : !strcmp(a, "--output")  ? &o->output
                           : !strcmp(a, "--out")     ? &o->out
                           : !strcmp(a, "--name")    ? &o->name
                                                     : NULL;
        if (!strcmp(a, "--no-bias")) {
            o->no_bias = 1;
            continue;
        }
        if (!strcmp(a, "--current")) {
            if (!v || sscanf(v, "%lf,%lf", &o->current_n, &o->current_e) != 2)
                return bad_usage("%s needs N,E in m/s (e.g. 0.2,-0.1)", a);
            i++;
            continue;
        }
        if (!num && !str)
            return bad_usage("unknown option \"%s\"", a);
        if (!v)
            return bad_usage("%s needs a value", a);
        if (num && !number(v, num))
            return bad_usage("%s needs a number", a);
        if (str)
            *str = v;
        i++;
    }
    return -1;
}

static void print_json(json_t *j)
{
    char *t = json_dumps(j, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(6));
    if (t)
        printf("%s\n", t);
    free(t);
    json_decref(j);
}

static int refused(const char *what, const shl_err *e)
{
    fprintf(stderr, "shoal: identify %s: %s%s%s\n", what, e->field, e->field[0] ? ": " : "", e->msg);
    return 1;
}

/* The series beside each other, one row per sample: names[k] heads cols[k]. */
static int write_series(const char *path, int k, const char *const *names, const double *const *cols, size_t n)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "shoal: identify: cannot write %s: %s\n", path, strerror(errno));
        return 0;
    }
    for (int c = 0; c < k; c++)
        fprintf(f, "%s%s", c ? "," : "", names[c]);
    fputc('\n', f);
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < k; c++)
            fprintf(f, "%.6g%s", cols[c][i], c + 1 < k ? "," : "\n");
    return fclose(f) == 0;
}

/* ---- the vehicle file out ------------------------------------------------------- */

typedef struct found {
    int n;
    const char *key[8];
    double value[8];
    const char *section; /* "coefficients" or "added_mass.terms" */
    const char *origin;  /* "identified" or "derived" */
    char source[200];
} found;

static void found_add(found *f, const char *key, double value)
{
    if (f->n < 8 && isfinite(value)) {
        f->key[f->n] = key;
        f->value[f->n++] = value;
    }
}

/* A copy of the base vehicle file with f's values set where the file has those keys;
 * the summary j learns what was written and what the file had no place for. */
static int write_vehicle(const opts *o, const found *f, json_t *j)
{
    json_error_t je;
    json_t *root = json_load_file(o->vehicle_path, JSON_PRESERVE_ORDER, &je);
    if (!root) {
        fprintf(stderr, "shoal: identify: %s: %s\n", o->vehicle_path, je.text);
        return 0;
    }
    json_t *sec = !strcmp(f->section, "coefficients") ? json_object_get(root, "coefficients")
                                                       : json_object_get(json_object_get(root, "added_mass"), "terms");
    json_t *written = json_array(), *skipped = json_array();
    for (int i = 0; i < f->n; i++) {
        if (!json_is_object(sec) || !json_object_get(sec, f->key[i])) {
            /* a term the file does not have (a fin-based model, or no linear term) would
             * act on top of what already models it: left out, and said */
            json_array_append_new(skipped, json_string(f->key[i]));
            continue;
        }
        json_object_set_new(sec, f->key[i],
                            json_pack("{s:f,s:s,s:s}", "value", f->value[i], "origin", f->origin, "source", f->source));
        json_array_append_new(written, json_string(f->key[i]));
    }
    const char *base = json_string_value(json_object_get(root, "name"));
    char name[64];
    snprintf(name, sizeof name, "%s", o->name ? o->name : "");
    if (!o->name)
        snprintf(name, sizeof name, "%.50s-identified", base ? base : "vehicle");
    json_object_set_new(root, "name", json_string(name));
    char desc[400];
    const char *was = json_string_value(json_object_get(root, "description"));
    snprintf(desc, sizeof desc, "%.200s; %.180s", was ? was : "", f->source);
    json_object_set_new(root, "description", json_string(desc));
    char *text = json_dumps(root, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(8));
    json_decref(root);
    /* what is written must load: parse it back as a vehicle before it goes out */
    static veh_def def;
    vfile_info info;
    shl_err e;
    int ok = text && vfile_parse(text, strlen(text), &def, &info, &e) == SHL_OK;
    if (text && !ok)
        fprintf(stderr, "shoal: identify: the new vehicle file would not load: %s: %s\n", e.field, e.msg);
    FILE *fp = ok ? fopen(o->out, "w") : NULL;
    if (ok && (!fp || fputs(text, fp) < 0 || fputc('\n', fp) < 0)) {
        fprintf(stderr, "shoal: identify: cannot write %s: %s\n", o->out, strerror(errno));
        ok = 0;
    }
    if (fp && fclose(fp) != 0)
        ok = 0;
    free(text);
    json_object_set_new(j, "vehicle_file", json_pack("{s:s,s:s,s:o,s:o}", "path", o->out, "name", name, "written",
                                                     written, "not_in_base", skipped));
    return ok;
}

static const veh_coef_def *coef(const veh_model *m, const char *name)
{
    for (int i = 0; i < m->def.n_coefs; i++)
        if (!strcmp(m->def.coefs[i].name, name))
            return &m->def.coefs[i];
    return NULL;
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

static int do_yaw(const opts *o, const tlog *l, const veh_model *m)
{
    shl_err e;
    const double *t, *dr, *r = tlog_column(l, "r"), *psi = tlog_column(l, "psi");
    if (tlog_require(l, "t", "a yaw fit needs t and delta_r", &t, &e) ||
        tlog_require(l, "delta_r", "a yaw fit needs t and delta_r", &dr, &e))
        return refused("yaw", &e);
    if (!r && !psi)
        return refused("yaw", &(shl_err){.code = SHL_EINVAL, .field = "r", .msg = "the log has neither r nor psi; "
                                                                                  "map one with --columns r=COL"});
    idn_yaw_opts yo = idn_yaw_opts_default();
    yo.max_delay_s = o->max_delay;
    yo.fit_bias = !o->no_bias;
    idn_yaw_fit f;
    size_t n = (size_t)l->n_rows;
    if (idn_fit_yaw(t, dr, r, r ? NULL : psi, n, &yo, &f, &e) != SHL_OK)
        return refused("yaw", &e);
    json_t *j = json_pack("{s:s,s:f,s:f,s:f,s:f,s:f,s:f,s:I,s:i,s:b}", "model", "r/delta = K/(T s + 1), delayed",
                          "K", f.K, "T", f.T, "delay_s", f.tau, "bias_radps", f.bias, "fit_percent", f.fit_percent,
                          "rms_radps", f.rms, "samples", (json_int_t)f.n_used, "rudder_steps", f.n_steps,
                          "from_heading", f.from_heading);
    if (m && isfinite(o->speed) && o->speed > 0)
        yaw_coefficients(j, &f, m, o->speed);
    if (o->fit_csv) {
        double *yhat = malloc(n * sizeof *yhat);
        const double *rr = r ? r : yhat; /* without a logged r the fit's own is written twice */
        if (!yhat || idn_yaw_simulate(&f, t, dr, n, yhat, &e) != SHL_OK) {
            free(yhat);
            json_decref(j);
            return refused("yaw", &e);
        }
        const char *names[] = {"t", "delta_r", "r", "r_fit"};
        const double *cols[] = {t, dr, rr, yhat};
        int ok = write_series(o->fit_csv, 4, names, cols, n);
        free(yhat);
        if (!ok) {
            json_decref(j);
            return 1;
        }
    }
    print_json(j);
    return 0;
}

static int do_pitch(const opts *o, const tlog *l, const veh_model *m)
{
    shl_err e;
    const double *t, *ds, *y;
    if (tlog_require(l, "t", "a relay test needs t and delta_s", &t, &e) ||
        tlog_require(l, "delta_s", "a relay test needs t and delta_s", &ds, &e))
        return refused("pitch", &e);
    int depth = o->output ? !strcmp(o->output, "depth") : !tlog_column(l, "theta");
    if (o->output && strcmp(o->output, "depth") && strcmp(o->output, "pitch"))
        return bad_usage("--output: \"%s\" is not pitch or depth", o->output);
    if (tlog_require(l, depth ? "z" : "theta", "the relay test's output", &y, &e))
        return refused("pitch", &e);
    if (!m || !(o->speed > 0))
        return bad_usage("%s: the relay test needs --vehicle (inertia, righting moment) and --speed", "pitch");
    /* seed 001 eq. 34: θ/δs = b / (J s² + D s + k) */
    const veh_coef_def *mds = coef(m, "M_uuds");
    double b = isfinite(o->stern_moment) ? o->stern_moment : mds ? fabs(mds->value) * o->speed * o->speed : NAN;
    if (!isfinite(b))
        return bad_usage("%s: the vehicle file has no M_uuds; give --stern-moment B (N m/rad)", "pitch");
    idn_pitch_model pm = {.J = m->M[28], .k = m->def.r_g_m[2] * m->W - m->def.r_b_m[2] * m->B, .b = b, .u = o->speed};
    idn_relay_fit f;
    if (idn_fit_relay(t, ds, y, (size_t)l->n_rows, depth ? IDN_RELAY_DEPTH : IDN_RELAY_PITCH, o->settle, &pm, &f,
                      &e) != SHL_OK)
        return refused("pitch", &e);
    json_t *j = json_pack("{s:s,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:i,s:f,s:f}", "output", depth ? "z" : "theta",
                          "relay_d_rad", f.d, "period_s", f.period_s, "omega_u", f.omega_u, "amplitude", f.a, "N_a",
                          f.N_a, "M_q", f.M_q, "M_uq", f.M_q / o->speed, "J", pm.J, "k", pm.k, "b", pm.b, "cycles",
                          f.n_cycles, "period_spread", f.period_spread, "amplitude_spread", f.amp_spread);
    const veh_coef_def *muq = coef(m, "M_uq");
    if (muq)
        json_object_set_new(j, "vehicle_M_uq", json_real(muq->value));
    print_json(j);
    return 0;
}

static int do_surge(const opts *o, const tlog *l)
{
    shl_err e;
    const double *u, *F;
    if (tlog_require(l, "u", "a tow test needs u and force", &u, &e) ||
        tlog_require(l, "force", "a tow test needs u and force", &F, &e))
        return refused("surge", &e);
    idn_surge_fit f;
    if (idn_fit_surge(u, F, (size_t)l->n_rows, &f, &e) != SHL_OK)
        return refused("surge", &e);
    json_t *j = json_pack("{s:s,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:i,s:I}", "model", "F = c0 + c1 u + c2 u|u|", "c0", f.c0,
                          "c1", f.c1, "c2", f.c2, "X_u", f.X_u, "X_u|u|", f.X_uu, "r2", f.r2, "rms_N", f.rms, "speeds",
                          f.n_speeds, "samples", (json_int_t)f.n_used);
    found fd = {.section = "coefficients", .origin = "identified"};
    snprintf(fd.source, sizeof fd.source, "shoal identify surge %.60s: tow test at %d speeds, R² %.4f", o->log,
             f.n_speeds, f.r2);
    found_add(&fd, "X_u", f.X_u);
    found_add(&fd, "X_u|u|", f.X_uu);
    if (o->out && !write_vehicle(o, &fd, j)) {
        json_decref(j);
        return 1;
    }
    print_json(j);
    return 0;
}

static int do_geometry(const opts *o, const veh_model *m)
{
    double L = isfinite(o->length) ? o->length : m ? m->def.length_m : NAN;
    double D = isfinite(o->diameter) ? o->diameter : m ? m->def.diameter_m : NAN;
    double M = isfinite(o->mass) ? o->mass : m ? m->def.mass_kg : NAN;
    if (!isfinite(L) || !isfinite(D) || !isfinite(M))
        return bad_usage("%s needs --vehicle, or --length, --diameter and --mass", "geometry");
    idn_geometry g;
    shl_err e;
    if (idn_geometry_from_hull(L, D, M, o->rho, &g, &e) != SHL_OK)
        return refused("geometry", &e);
    json_t *j = json_pack("{s:f,s:f,s:f,s:f,s:f,s:f,s:{s:f,s:f,s:f,s:f,s:f,s:f},s:[f,f,f],s:f}", "a_m", g.a, "b_m", g.b,
                          "eccentricity", g.ecc, "k1", g.k1, "k2", g.k2, "k_prime", g.kprime, "added_mass", "X_udot",
                          g.X_udot, "Y_vdot", g.Y_vdot, "Z_wdot", g.Z_wdot, "K_pdot", g.K_pdot, "M_qdot", g.M_qdot,
                          "N_rdot", g.N_rdot, "inertia_kgm2", g.Ixx, g.Iyy, g.Izz, "displaced_kg", g.displaced_kg);
    found fd = {.section = "added_mass.terms", .origin = "derived"};
    snprintf(fd.source, sizeof fd.source, "shoal identify geometry: prolate ellipsoid of a %.3g m x %.3g m hull, Lamb's "
             "k-factors (seed 001 3.1.2)", L, D);
    found_add(&fd, "X_udot", g.X_udot);
    found_add(&fd, "Y_vdot", g.Y_vdot);
    found_add(&fd, "Z_wdot", g.Z_wdot);
    found_add(&fd, "M_qdot", g.M_qdot);
    found_add(&fd, "N_rdot", g.N_rdot);
    if (o->out && !m) {
        json_decref(j);
        return bad_usage("%s: --out needs --vehicle, the file the added masses go into", "geometry");
    }
    if (o->out && !write_vehicle(o, &fd, j)) {
        json_decref(j);
        return 1;
    }
    print_json(j);
    return 0;
}

static int do_validate(const opts *o, const tlog *l, const veh_model *m)
{
    if (!m)
        return bad_usage("%s needs --vehicle: the model to replay the trial through", "validate");
    shl_err e;
    const char *why = "a replay needs t, rpm, delta_r, delta_s and the track (x, y or lat, lon)";
    const double *t, *rpm, *dr, *ds, *x = tlog_column(l, "x"), *y = tlog_column(l, "y");
    if (tlog_require(l, "t", why, &t, &e) || tlog_require(l, "rpm", why, &rpm, &e) ||
        tlog_require(l, "delta_r", why, &dr, &e) || tlog_require(l, "delta_s", why, &ds, &e))
        return refused("validate", &e);
    size_t n = (size_t)l->n_rows;
    double *xy = NULL;
    if (!x || !y) {
        /* a GPS track: NED about its first fix */
        const double *lat, *lon;
        if (tlog_require(l, "lat", why, &lat, &e) || tlog_require(l, "lon", why, &lon, &e))
            return refused("validate", &e);
        if (!(xy = malloc(2 * n * sizeof *xy)))
            return refused("validate", &(shl_err){.code = SHL_ENOMEM, .field = "log", .msg = "out of memory"});
        geo_frame org;
        if (geo_frame_init(&org, lat[0] * M_PI / 180, lon[0] * M_PI / 180, 0, &e) != SHL_OK) {
            free(xy);
            return refused("validate", &e);
        }
        for (size_t i = 0; i < n; i++) {
            double ned[3];
            geo_to_ned(&org, lat[i] * M_PI / 180, lon[i] * M_PI / 180, 0, ned);
            xy[i] = ned[0];
            xy[n + i] = ned[1];
        }
        x = xy;
        y = xy + n;
    }
    const double *psi = tlog_column(l, "psi"), *u = tlog_column(l, "u"), *z = tlog_column(l, "z");
    idn_trial tr = {.t = t, .rpm = rpm, .delta_r = dr, .delta_s = ds, .x = x, .y = y, .n = n, .x0 = x[0], .y0 = y[0],
                    .z0 = z ? z[0] : 0, .psi0 = psi ? psi[0] : 0, .u0 = u ? u[0] : 0};
    double *hat = malloc(2 * n * sizeof *hat);
    idn_validation v;
    int rc = 0;
    if (!hat)
        rc = refused("validate", &(shl_err){.code = SHL_ENOMEM, .field = "log", .msg = "out of memory"});
    else if (idn_validate(m, &tr, o->current_n, o->current_e, 0, hat, hat + n, &v, &e) != SHL_OK)
        rc = refused("validate", &e);
    else {
        if (o->fit_csv) {
            const char *names[] = {"t", "x", "y", "x_model", "y_model"};
            const double *cols[] = {t, x, y, hat, hat + n};
            rc = write_series(o->fit_csv, 5, names, cols, n) ? 0 : 1;
        }
        if (!rc)
            print_json(json_pack("{s:s,s:f,s:f,s:f,s:f,s:I,s:[f,f]}", "vehicle", m->def.name, "mean_error_m",
                                 v.mean_err_m, "std_error_m", v.std_err_m, "max_error_m", v.max_err_m,
                                 "final_error_m", v.final_err_m, "samples", (json_int_t)v.n_used, "current_mps",
                                 o->current_n, o->current_e));
    }
    free(hat);
    free(xy);
    return rc;
}

/* Keeps the rows with from ≤ t ≤ to, in place. */
static int window(tlog *l, double from, double to, shl_err *e)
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

int idy_main(int argc, char **argv, idy_load_fn load)
{
    if (argc >= 3 && (!strcmp(argv[2], "--help") || !strcmp(argv[2], "help")))
        return usage(stdout);
    opts o;
    int rc = parse_opts(argc, argv, &o);
    if (rc >= 0)
        return rc;
    static const char *const kinds[] = {"yaw", "pitch", "surge", "geometry", "validate"};
    int kind = -1;
    for (int k = 0; k < 5; k++)
        if (!strcmp(o.what, kinds[k]))
            kind = k;
    if (kind < 0)
        return bad_usage("\"%s\" is not yaw, pitch, surge, geometry or validate", o.what);
    static veh_model m;
    if (o.vehicle)
        load(o.vehicle, &m, o.vehicle_path, sizeof o.vehicle_path);
    if (o.out && !o.vehicle)
        return bad_usage("--out %s needs --vehicle: the file the coefficients go into", o.out);
    /* Measured: the Nomoto values in remus100's file turn its own zig-zag replay from
     * 0.14 m to 66 m mean error, because the file models sway, which the first-order
     * fit has folded into N_r and N_δ; the relay test's M_q is likewise the simplified
     * pitch model's (eq. 34), not the file's M_uq, which shares the work with M_uw and
     * the heave terms. A grey-box fit of the 6-DOF coefficients is what belongs in a
     * file; until it exists, these two print their values and write nothing. */
    if (o.out && (kind == 0 || kind == 1))
        return bad_usage("%s: --out is not offered: the fit's effective coefficients fold in couplings that a 6-DOF "
                         "vehicle file models on its own (the summary's \"derived\" has the values)", o.what);
    const veh_model *mp = o.vehicle ? &m : NULL;
    if (kind == 3)
        return do_geometry(&o, mp);
    shl_err e;
    size_t len;
    char *text = vdir_read(o.log, TLOG_MAX_BYTES, &len, &e);
    if (!text) {
        fprintf(stderr, "shoal: identify: %s: %s\n", o.log, e.msg);
        return 1;
    }
    tlog l;
    rc = tlog_parse(text, len, o.columns, &l, &e);
    free(text);
    if (rc != SHL_OK) {
        fprintf(stderr, "shoal: identify: %s: %s: %s\n", o.log, e.field, e.msg);
        return 1;
    }
    if (!window(&l, o.from, o.to, &e)) {
        tlog_free(&l);
        return refused(o.what, &e);
    }
    rc = kind == 0 ? do_yaw(&o, &l, mp) : kind == 1 ? do_pitch(&o, &l, mp) : kind == 2 ? do_surge(&o, &l) : do_validate(&o, &l, mp);
    tlog_free(&l);
    return rc;
}
