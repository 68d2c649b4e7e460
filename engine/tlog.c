/* SPDX-License-Identifier: MIT
 * tlog.c — trial-log CSV into named columns (see tlog.h). Two passes over the text:
 * one to count the rows (so each column is allocated once, at its final size), one to
 * convert the cells. Every refusal names where: the header, a row by its 1-based number
 * among the data rows with the column's name, or the column map. */
#include "tlog.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The next line of text from *p (end exclusive, without CR LF); 0 at the end. */
static int next_line(const char **p, const char *end, const char **b, const char **e)
{
    if (*p >= end)
        return 0;
    const char *s = *p, *nl = memchr(s, '\n', (size_t)(end - s));
    const char *q = nl ? nl : end;
    *p = nl ? nl + 1 : end;
    if (q > s && q[-1] == '\r')
        q--;
    *b = s;
    *e = q;
    return 1;
}

static int skip_line(const char *b, const char *e)
{
    while (b < e && isspace((unsigned char)*b))
        b++;
    return b == e || *b == '#';
}

/* One cell [b, e) trimmed and unquoted into out (at most cap − 1 bytes); 0 if too long. */
static int cell_text(const char *b, const char *e, char *out, size_t cap)
{
    while (b < e && isspace((unsigned char)*b))
        b++;
    while (e > b && isspace((unsigned char)e[-1]))
        e--;
    if (e - b >= 2 && *b == '"' && e[-1] == '"')
        b++, e--;
    if ((size_t)(e - b) >= cap)
        return 0;
    memcpy(out, b, (size_t)(e - b));
    out[e - b] = '\0';
    return 1;
}

static char pick_separator(const char *b, const char *e)
{
    int n[3] = {0, 0, 0};
    static const char seps[3] = {',', ';', '\t'};
    for (const char *c = b; c < e; c++)
        for (int i = 0; i < 3; i++)
            n[i] += *c == seps[i];
    int best = 0;
    for (int i = 1; i < 3; i++)
        if (n[i] > n[best])
            best = i;
    return seps[best];
}

static int find(const tlog *l, const char *name)
{
    for (int i = 0; i < l->n_cols; i++)
        if (l->name[i][0] && !strcmp(l->name[i], name))
            return i;
    return -1;
}

static int valid_name(const char *s)
{
    if (!*s || strlen(s) > TLOG_MAX_NAME)
        return 0;
    for (; *s; s++)
        if (!isalnum((unsigned char)*s) && *s != '_')
            return 0;
    return 1;
}

/* "NAME=COL,…": column COL (a header name or a 1-based number) is called NAME; another
 * column already called NAME is hidden, since the operator said which one they mean. */
static shl_code apply_map(tlog *l, const char *map, shl_err *e)
{
    char buf[1024];
    if (strlen(map) >= sizeof buf)
        return shl_fail(e, SHL_EINVAL, "columns", "the column map is longer than %zu characters", sizeof buf - 1);
    strcpy(buf, map);
    char orig[TLOG_MAX_COLUMNS][TLOG_MAX_NAME + 1];
    memcpy(orig, l->name, sizeof orig);
    char *save = NULL;
    for (char *item = strtok_r(buf, ",", &save); item; item = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(item, '=');
        if (!eq)
            return shl_fail(e, SHL_EINVAL, "columns", "\"%.60s\" is not NAME=COL (e.g. r=yaw_rate or r=7)", item);
        *eq = '\0';
        char name[TLOG_MAX_NAME + 1], col[64];
        if (!cell_text(item, eq, name, sizeof name) || !valid_name(name))
            return shl_fail(e, SHL_EINVAL, "columns", "\"%.40s\" is not a column name (letters, digits, _)", item);
        if (!cell_text(eq + 1, eq + 1 + strlen(eq + 1), col, sizeof col) || !col[0])
            return shl_fail(e, SHL_EINVAL, "columns", "%s= needs a column of the log after it", name);
        int idx = -1;
        char *end;
        long k = strtol(col, &end, 10);
        if (!*end && k >= 1 && k <= l->n_cols)
            idx = (int)k - 1;
        for (int i = 0; idx < 0 && i < l->n_cols; i++)
            if (!strcmp(orig[i], col))
                idx = i;
        if (idx < 0)
            return shl_fail(e, SHL_EINVAL, "columns", "%s=%s: the log has no column %s (it has %d)", name, col, col,
                            l->n_cols);
        int other = find(l, name);
        if (other >= 0 && other != idx)
            l->name[other][0] = '\0';
        snprintf(l->name[idx], sizeof l->name[idx], "%s", name);
    }
    return SHL_OK;
}

static shl_code parse_header(tlog *l, const char *b, const char *end, char sep, shl_err *e)
{
    for (const char *c = b;;) {
        const char *s = memchr(c, sep, (size_t)(end - c));
        const char *ce = s ? s : end;
        if (l->n_cols == TLOG_MAX_COLUMNS)
            return shl_fail(e, SHL_EINVAL, "header", "more than %d columns", TLOG_MAX_COLUMNS);
        char *name = l->name[l->n_cols];
        if (!cell_text(c, ce, name, TLOG_MAX_NAME + 1))
            return shl_fail(e, SHL_EINVAL, "header", "column %d's name is longer than %d characters", l->n_cols + 1,
                            TLOG_MAX_NAME);
        if (!name[0])
            return shl_fail(e, SHL_EINVAL, "header", "column %d has no name", l->n_cols + 1);
        if (find(l, name) >= 0)
            return shl_fail(e, SHL_EINVAL, "header", "column %s appears twice", name);
        l->n_cols++;
        if (!s)
            return SHL_OK;
        c = s + 1;
    }
}

static int parse_cell(const char *b, const char *end, double *out)
{
    char text[64];
    if (!cell_text(b, end, text, sizeof text))
        return 0;
    if (!text[0] || !strcmp(text, "NA") || !strcmp(text, "NaN") || !strcmp(text, "nan")) {
        *out = NAN;
        return 1;
    }
    char *stop;
    errno = 0;
    double v = strtod(text, &stop);
    if (*stop || errno == ERANGE)
        return 0;
    *out = v;
    return 1;
}

static shl_code parse_rows(tlog *l, const char *p, const char *end, char sep, shl_err *e)
{
    const char *b, *le;
    int row = 0;
    while (next_line(&p, end, &b, &le)) {
        if (skip_line(b, le))
            continue;
        row++;
        int k = 0;
        for (const char *c = b;; k++) {
            const char *s = memchr(c, sep, (size_t)(le - c));
            const char *ce = s ? s : le;
            /* the cell is [c, ce): the text need not be NUL-terminated, so its length bounds the quote */
            if (k < l->n_cols && !parse_cell(c, ce, &l->col[k][l->n_rows]))
                return shl_fail(e, SHL_EINVAL, "row", "row %d, column %s: \"%.*s\" is not a number", row,
                                l->name[k][0] ? l->name[k] : "(hidden)", (int)(ce - c < 20 ? ce - c : 20), c);
            if (!s)
                break;
            c = s + 1;
        }
        if (k + 1 != l->n_cols)
            return shl_fail(e, SHL_EINVAL, "row", "row %d has %d cells; the header has %d columns", row, k + 1,
                            l->n_cols);
        l->n_rows++;
    }
    return l->n_rows ? SHL_OK : shl_fail(e, SHL_EINVAL, "log", "the log has a header but no rows");
}

shl_code tlog_parse(const char *text, size_t len, const char *map, tlog *out, shl_err *e)
{
    memset(out, 0, sizeof *out);
    if (!text || !len)
        return shl_fail(e, SHL_EINVAL, "log", "the log is empty");
    if (len > TLOG_MAX_BYTES)
        return shl_fail(e, SHL_EINVAL, "log", "the log is larger than %u MiB", TLOG_MAX_BYTES >> 20);
    const char *p = text, *end = text + len, *b, *le;
    do {
        if (!next_line(&p, end, &b, &le))
            return shl_fail(e, SHL_EINVAL, "header", "no header row: the first line names the columns (t,delta_r,r,…)");
    } while (skip_line(b, le));
    char sep = pick_separator(b, le);
    shl_code rc = parse_header(out, b, le, sep, e);
    if (rc == SHL_OK && map && *map)
        rc = apply_map(out, map, e);
    size_t rows = 0;
    for (const char *c = p; c < end; c++)
        rows += *c == '\n';
    rows++;
    if (rc == SHL_OK && rows > TLOG_MAX_ROWS)
        rc = shl_fail(e, SHL_EINVAL, "log", "more than %d rows", TLOG_MAX_ROWS);
    for (int i = 0; rc == SHL_OK && i < out->n_cols; i++)
        if (!(out->col[i] = malloc(rows * sizeof(double))))
            rc = shl_fail(e, SHL_ENOMEM, "log", "out of memory for %zu rows", rows);
    if (rc == SHL_OK)
        rc = parse_rows(out, p, end, sep, e);
    if (rc != SHL_OK)
        tlog_free(out);
    return rc;
}

const double *tlog_column(const tlog *l, const char *name)
{
    int i = find(l, name);
    return i < 0 ? NULL : l->col[i];
}

shl_code tlog_require(const tlog *l, const char *name, const char *why, const double **out, shl_err *e)
{
    if ((*out = tlog_column(l, name)))
        return SHL_OK;
    char have[256] = "";
    size_t w = 0;
    for (int i = 0; i < l->n_cols && w + 40 < sizeof have; i++)
        if (l->name[i][0])
            w += (size_t)snprintf(have + w, sizeof have - w, "%s%s", w ? ", " : "", l->name[i]);
    return shl_fail(e, SHL_EINVAL, name, "the log has no column %s (%s; it has %s); map one with --columns %s=COL", name,
                    why, have[0] ? have : "none", name);
}

void tlog_free(tlog *l)
{
    for (int i = 0; i < TLOG_MAX_COLUMNS; i++)
        free(l->col[i]);
    memset(l, 0, sizeof *l);
}
