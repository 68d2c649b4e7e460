/* SPDX-License-Identifier: MIT
 * identify.h — `shoal identify` (issue 8): trial logs read from their files through
 * engine/idfit.h (the fits both programs share), a JSON summary on stdout.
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
#ifndef SHOAL_CLI_IDENTIFY_H
#define SHOAL_CLI_IDENTIFY_H

#include <stddef.h>

#include "../engine/shl.h"
#include "../engine/vehicle.h"

/** Loads vehicle NAME (a shipped name or a path) into m and puts its file's path in
 *  path (path_len bytes), or exits with a message. */
typedef void (*idy_load_fn)(const char *name, veh_model *m, char *path, size_t path_len);

/** argv[1] is "identify"; returns the process exit status (0, 1 on a refused log, 2 on
 *  bad usage). */
int idy_main(int argc, char **argv, idy_load_fn load);

#endif
