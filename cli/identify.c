/* SPDX-License-Identifier: MIT
 * identify.c — `shoal identify` (see identify.h): the command line around
 * engine/idfit.c — options, the trial log read from its file, the summary printed, the
 * fitted series written as CSV and the identified coefficients written into a copy of
 * the vehicle file. */
#include "identify.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../engine/idfit.h"
#include "../engine/tlog.h"
#include "../runtime/vdir.h"

#define EXIT_USAGE 2

typedef struct opts {
    idf_params p;
    const char *what, *log, *vehicle, *fit_csv, *out, *name;
    char vehicle_path[4200];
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
            "  --greybox N_ur,N_uudr  yaw: also fit these coefficients of the --vehicle file so its\n"
            "                         6-DOF replay follows the logged r (needs the validate columns);\n"
            "                         with --out they are written\n"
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
    *o = (opts){.p = idf_params_default()};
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
        double *num = !strcmp(a, "--speed")          ? &o->p.speed
                      : !strcmp(a, "--max-delay")    ? &o->p.max_delay
                      : !strcmp(a, "--settle")       ? &o->p.settle
                      : !strcmp(a, "--stern-moment") ? &o->p.stern_moment
                      : !strcmp(a, "--length")       ? &o->p.length
                      : !strcmp(a, "--diameter")     ? &o->p.diameter
                      : !strcmp(a, "--mass")         ? &o->p.mass
                      : !strcmp(a, "--rho")          ? &o->p.rho
                      : !strcmp(a, "--from")         ? &o->p.from
                      : !strcmp(a, "--to")           ? &o->p.to
                                                     : NULL;
        const char **str = !strcmp(a, "--columns")   ? &o->p.columns
                           : !strcmp(a, "--vehicle") ? &o->vehicle
                           : !strcmp(a, "--fit-csv") ? &o->fit_csv
                           : !strcmp(a, "--output")  ? &o->p.output
                           : !strcmp(a, "--out")     ? &o->out
                           : !strcmp(a, "--name")    ? &o->name
                           : !strcmp(a, "--greybox") ? &o->p.greybox
                                                     : NULL;
        if (!strcmp(a, "--no-bias")) {
            o->p.no_bias = 1;
            continue;
        }
        if (!strcmp(a, "--current")) {
            if (!v || sscanf(v, "%lf,%lf", &o->p.current_n, &o->p.current_e) != 2)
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


/* ---- the vehicle file out ------------------------------------------------------- */

/* A copy of the base vehicle file with f's values set where the file has those keys;
 * the summary j learns what was written and what the file had no place for. */
static int write_vehicle(const opts *o, const idf_found *f, json_t *j)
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

/* The series as CSV, the columns in the order they were added. */
static int write_series(const char *path, json_t *series)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "shoal: identify: cannot write %s: %s\n", path, strerror(errno));
        return 0;
    }
    const char *key;
    json_t *v;
    size_t n = 0;
    int k = 0;
    json_object_foreach(series, key, v) {
        fprintf(f, "%s%s", k++ ? "," : "", key);
        n = json_array_size(v);
    }
    fputc('\n', f);
    for (size_t i = 0; i < n; i++) {
        k = 0;
        json_object_foreach(series, key, v)
            fprintf(f, "%s%.6g", k++ ? "," : "", json_number_value(json_array_get(v, i)));
        fputc('\n', f);
    }
    return fclose(f) == 0;
}


int idy_main(int argc, char **argv, idy_load_fn load)
{
    if (argc >= 3 && (!strcmp(argv[2], "--help") || !strcmp(argv[2], "help")))
        return usage(stdout);
    opts o;
    int rc = parse_opts(argc, argv, &o);
    if (rc >= 0)
        return rc;
    int kind = idf_kind(o.what);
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
    if (o.out && ((kind == IDF_YAW && !o.p.greybox) || kind == IDF_PITCH))
        return bad_usage("%s: --out is not offered: the fit's effective coefficients fold in couplings that a 6-DOF "
                         "vehicle file models on its own (the summary's \"derived\" has the values; for yaw, "
                         "--greybox fits the file's own)", o.what);
    const veh_model *mp = o.vehicle ? &m : NULL;
    shl_err e;
    tlog l;
    memset(&l, 0, sizeof l);
    if (kind != IDF_GEOMETRY) {
        size_t len;
        char *text = vdir_read(o.log, TLOG_MAX_BYTES, &len, &e);
        if (!text) {
            fprintf(stderr, "shoal: identify: %s: %s\n", o.log, e.msg);
            return 1;
        }
        rc = tlog_parse(text, len, o.p.columns, &l, &e);
        free(text);
        if (rc != SHL_OK) {
            fprintf(stderr, "shoal: identify: %s: %s: %s\n", o.log, e.field, e.msg);
            return 1;
        }
        if (!idf_window(&l, o.p.from, o.p.to, &e)) {
            tlog_free(&l);
            return refused(o.what, &e);
        }
    }
    idf_out out;
    json_t *j = idf_fit_log(kind, &o.p, o.log, &l, mp, 1, &out, &e);
    tlog_free(&l);
    if (!j) {
        if (out.usage) {
            for (char *q = e.field; *q; q++)
                *q = *q == '_' ? '-' : *q; /* the option's spelling */
            return bad_usage("%s: %s (--%s)", o.what, e.msg, e.field);
        }
        return refused(o.what, &e);
    }
    rc = 0;
    if (o.fit_csv && json_object_size(out.series) && !write_series(o.fit_csv, out.series))
        rc = 1;
    if (!rc && o.out && !write_vehicle(&o, &out.found, j))
        rc = 1;
    json_decref(out.series);
    if (rc) {
        json_decref(j);
        return rc;
    }
    print_json(j);
    return 0;
}
