/* SPDX-License-Identifier: MIT
 * vdir.h — the shipped data directories at the edge: vehicle files (engine/vehicles)
 * and fuzzy rule files (engine/fuzzy) read by name, with names restricted so that they
 * cannot leave their directory. Used by shoald (and meant for the CLI too).
 *
 * Ownership: plain caller storage; vdir_read returns malloc'd text the caller frees. */
#ifndef SHOAL_RUNTIME_VDIR_H
#define SHOAL_RUNTIME_VDIR_H

#include <stddef.h>

#include "../engine/control.h"
#include "../engine/fuzzy.h"
#include "../engine/shl.h"
#include "../engine/vehicle.h"
#include "../engine/vfile.h"

#define VDIR_MAX_NAME 63
#define VDIR_MAX_VEHICLES 64

/** 1 when name is a vehicle or rule name: 1..63 of [A-Za-z0-9._-], not starting '.'. */
int vdir_valid_name(const char *name);

/** A file's text (at most limit bytes); NULL with e set (SHL_ENOTFOUND, SHL_ERANGE). */
char *vdir_read(const char *path, size_t limit, size_t *len, shl_err *e);

/** Loads vehicle `name` of dir into m (and its autopilot into ap unless NULL, and the
 *  description into info unless NULL). SHL_EINVAL "vehicle" for a bad name,
 *  SHL_ENOTFOUND "vehicle", or the file's own field error. */
shl_code vdir_load_vehicle(const char *dir, const char *name, veh_model *m, vfile_info *info, ctl_autopilot_def *ap,
                           shl_err *e);

/** The vehicle names of dir, sorted; returns how many (≤ max). */
int vdir_list(const char *dir, char (*names)[VDIR_MAX_NAME + 1], int max);

/** Parses rule file `name`.fz of dir into s. */
shl_code vdir_load_rules(const char *dir, const char *name, fz_system *s, shl_err *e);

#endif
