/* SPDX-License-Identifier: MIT
 * tlog.h — trial logs at the edge (issue 8): a CSV with a header row read into named
 * columns of doubles, for the identification of a vehicle model from its trials. The
 * column names are those `shoal sim --csv` writes (t, x, y, z, phi, theta, psi, u, v, w,
 * p, q, r, rpm, delta_r, delta_s; plus lon, lat or force where a trial has them), so
 * every engine run is also a test log; a log with other names is mapped with
 * "NAME=COL,…" (COL is the log's header name, or a 1-based column number).
 *
 * Cells are numbers; an empty cell or NA/NaN is NAN, which the identification then
 * refuses by column and row. Separators: comma, semicolon or tab (whichever the header
 * uses); lines end in LF or CRLF; lines starting with '#' are comments.
 *
 * Ownership: tlog_parse fills a caller-given tlog and allocates its columns;
 * tlog_free releases them. */
#ifndef SHOAL_ENGINE_TLOG_H
#define SHOAL_ENGINE_TLOG_H

#include <stddef.h>

#include "shl.h"

#define TLOG_MAX_COLUMNS 64
#define TLOG_MAX_NAME 31
#define TLOG_MAX_ROWS 2000000
#define TLOG_MAX_BYTES (256u << 20)

typedef struct tlog {
    int n_cols, n_rows;
    char name[TLOG_MAX_COLUMNS][TLOG_MAX_NAME + 1]; /* after mapping */
    double *col[TLOG_MAX_COLUMNS];                  /* n_rows values each */
} tlog;

/** Parses text (len bytes) into out, renaming columns per map ("NAME=COL,…" or NULL).
 *  SHL_EINVAL with field "header", "row N" (1-based data row, with the column named in
 *  the message), "columns" (a bad map) or "log" (empty, too big); SHL_ENOMEM. On error
 *  out holds nothing to free. */
shl_code tlog_parse(const char *text, size_t len, const char *map, tlog *out, shl_err *e);

/** The column called name, or NULL. */
const double *tlog_column(const tlog *l, const char *name);

/** Like tlog_column, but a missing column is SHL_EINVAL naming it and what the log has,
 *  for `why` (e.g. "a yaw fit needs t, delta_r and r or psi"). */
shl_code tlog_require(const tlog *l, const char *name, const char *why, const double **out, shl_err *e);

void tlog_free(tlog *l);

#endif
