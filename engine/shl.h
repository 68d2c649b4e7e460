/* SPDX-License-Identifier: MIT
 * shl.h — the project base shared by every module: error codes and the caller-given
 * error struct that carries a message a user can act on, naming the offending field.
 * No allocation, no globals. */
#ifndef SHOAL_ENGINE_SHL_H
#define SHOAL_ENGINE_SHL_H

#include <stddef.h>

typedef enum shl_code {
    SHL_OK = 0,
    SHL_EINVAL,    /* bad input: a field is missing, out of range or malformed */
    SHL_ENOTFOUND, /* a named thing (vehicle, file) does not exist */
    SHL_ERANGE,    /* a capacity or limit would be exceeded */
    SHL_ESTATE,    /* the object is not in a state that allows the call */
    SHL_ENOMEM     /* an allocation failed */
} shl_code;

/** Filled by a failing call: `code`, the dotted path of the field at fault (empty when
 *  the error is not about one field) and a one-line message. Caller-owned; any call
 *  that takes one may overwrite it. Pass NULL to ignore details. */
typedef struct shl_err {
    shl_code code;
    char field[96];
    char msg[256];
} shl_err;

/** Records an error in `e` (when not NULL) and returns `code`, so a caller can write
 *  `return shl_fail(e, SHL_EINVAL, "hull.mass_kg", "must be > 0, got %g", m);`.
 *  `field` may be NULL. */
shl_code shl_fail(shl_err *e, shl_code code, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/** Clears `e` to SHL_OK with empty strings; NULL is allowed. */
void shl_err_clear(shl_err *e);

/** Stable upper-case name of a code ("EINVAL"), for JSON error bodies and logs. */
const char *shl_code_name(shl_code code);

/** qsort's comparison of two doubles, ascending (NaN compares equal to everything). */
int shl_cmp_double(const void *a, const void *b);

#endif
