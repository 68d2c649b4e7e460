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
 * The vehicle files themselves are loaded by the caller's function, so the CLI's rules
 * for names and paths apply here too. */
#ifndef SHOAL_SERVER_IDENTIFY_H
#define SHOAL_SERVER_IDENTIFY_H

#include "../engine/vehicle.h"

/** Loads vehicle NAME (a shipped name or a path) into m, or exits with a message. */
typedef void (*idy_load_fn)(const char *name, veh_model *m);

/** argv[1] is "identify"; returns the process exit status (0, 1 on a refused log, 2 on
 *  bad usage). */
int idy_main(int argc, char **argv, idy_load_fn load);

#endif
