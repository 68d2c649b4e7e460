/* SPDX-License-Identifier: MIT
 * idfit.h — identification at the edge (issue 8), shared by `shoal identify` and
 * POST /api/identify: a trial log (tlog.h) through the engine's identification
 * (ident.h) into the JSON summary both print, and the coefficients a vehicle file
 * could take from it. Text and structures only: reading logs and writing vehicle files
 * is the caller's.
 *
 *   yaw       rudder steps → Nomoto K, T (seed 001 §5.2.1)
 *   pitch     relay feedback → M_q (§5.2.2, eqs. 47–48)
 *   surge     tow test → X_u, X_|u|u (§5.2.3, eq. 49)
 *   geometry  added masses of the equivalent ellipsoid (§3.1.2; no log)
 *   validate  a logged trial replayed through a vehicle model
 *
 * Ownership: json_t results (the summary, idf_out.series) are new references the caller
 * json_decref's; idf_found's keys point at static strings. */
#ifndef SHOAL_ENGINE_IDFIT_H
#define SHOAL_ENGINE_IDFIT_H

#include <jansson.h>
#include <stddef.h>

#include "shl.h"
#include "tlog.h"
#include "vehicle.h"

typedef enum idf_kind_t { IDF_YAW = 0, IDF_PITCH, IDF_SURGE, IDF_GEOMETRY, IDF_VALIDATE } idf_kind_t;

/** The options of a fit, as the CLI's flags (NAN / NULL / ±INFINITY: not given). */
typedef struct idf_params {
    const char *columns, *output, *greybox;
    double speed, max_delay, settle, stern_moment, current_n, current_e;
    double length, diameter, mass, rho, from, to;
    int no_bias;
} idf_params;

/** What a fit found that a vehicle file could take: up to 8 keys of one section. */
typedef struct idf_found {
    int n;
    const char *key[8];
    double value[8];
    const char *section; /* "coefficients" or "added_mass.terms" */
    const char *origin;  /* "identified" or "derived" */
    char source[200];    /* the trial and the fit, for the file's "source" */
} idf_found;

/** A fit's outputs beside its summary. */
typedef struct idf_out {
    json_t *series; /* {"name": [..], …}: the logged and fitted columns; caller decrefs */
    idf_found found;
    int usage;      /* on failure: 1 when an option was at fault (e.field names it), 0 the log */
} idf_out;

idf_params idf_params_default(void);

/** "yaw", "pitch", "surge", "geometry", "validate" → IDF_*; −1 for anything else. */
int idf_kind(const char *name);

/** Keeps the rows of l with from ≤ t ≤ to, in place (both infinite: all). 0 with e set
 *  when l has no t column or no row is left. */
int idf_window(tlog *l, double from, double to, shl_err *e);

/** One fit of kind on log l (unused for IDF_GEOMETRY) named log_name in messages, with
 *  vehicle m (NULL: none), keeping every every-th sample in out->series. The summary, or
 *  NULL with e set (and out->usage). */
json_t *idf_fit_log(int kind, const idf_params *p, const char *log_name, const tlog *l, const veh_model *m,
                    size_t every, idf_out *out, shl_err *e);

/** For the API: one fit of kind on the CSV text (ignored for geometry) — the summary
 *  idf_fit_log gives plus "series" thinned to at most max_points samples. NULL with e
 *  set: the field names the option ("kind", "vehicle", "speed", …) or the log's column
 *  or row. The caller frees the result. */
json_t *idf_fit(const char *kind, const idf_params *p, const char *csv, size_t len, const veh_model *m,
                size_t max_points, shl_err *e);

#endif
