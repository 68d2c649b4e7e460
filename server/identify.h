/* SPDX-License-Identifier: MIT
 * identify.h — `shoal identify` (issue 8): trial logs (tlog.h) through the engine's
 * identification (engine/ident.h), a JSON summary on stdout.
 *
 *   shoal identify yaw LOG.csv      rudder steps → Nomoto K, T (seed 001 §5.2.1)
 *   shoal identify pitch LOG.csv    relay feedback → M_q (§5.2.2, eqs. 47–48)
 *   shoal identify surge LOG.csv    tow test → X_u, X_|u|u (§5.2.3, eq. 49)
 *   shoal identify geometry         added masses of the equivalent ellipsoid (§3.1.2)
 *   shoal identify validate LOG.csv a logged trial replayed through a vehicle model
 *
 * With --out, the identified coefficients go into a copy of the --vehicle file, each
 * marked "identified" (or "derived" for the ellipsoid's added masses) with the trial
 * and the fit as its source; the copy is parsed back before it is written.
 *
 * The vehicle files themselves are loaded by the caller's function, so the CLI's rules
 * for names and paths apply here too. */
#ifndef SHOAL_SERVER_IDENTIFY_H
#define SHOAL_SERVER_IDENTIFY_H

#include <jansson.h>
#include <stddef.h>

#include "../engine/shl.h"
#include "../engine/vehicle.h"

/** Loads vehicle NAME (a shipped name or a path) into m and puts its file's path in
 *  path (path_len bytes), or exits with a message. */
typedef void (*idy_load_fn)(const char *name, veh_model *m, char *path, size_t path_len);

/** argv[1] is "identify"; returns the process exit status (0, 1 on a refused log, 2 on
 *  bad usage). */
int idy_main(int argc, char **argv, idy_load_fn load);

/** The options of a fit, as the CLI's flags (NAN / NULL / ±INFINITY: not given). */
typedef struct idy_params {
    const char *columns, *output, *greybox;
    double speed, max_delay, settle, stern_moment, current_n, current_e;
    double length, diameter, mass, rho, from, to;
    int no_bias;
} idy_params;

idy_params idy_params_default(void);

/** One fit of kind ("yaw", "pitch", "surge", "geometry", "validate") on the CSV text
 *  (ignored for geometry) with vehicle m (NULL: none), for the API: the summary the CLI
 *  prints, plus "series" — the logged and fitted columns, thinned to at most
 *  max_points samples. NULL with e set: the field names the option ("kind", "vehicle",
 *  "speed", …) or the log's column or row. The caller frees the result. */
json_t *idy_fit(const char *kind, const idy_params *p, const char *csv, size_t len, const veh_model *m,
                size_t max_points, shl_err *e);

#endif
