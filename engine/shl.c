/* SPDX-License-Identifier: MIT
 * shl.c — error reporting helpers of the project base, and the one qsort comparison the
 * modules share (see shl.h). */
#include "shl.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

shl_code shl_fail(shl_err *e, shl_code code, const char *field, const char *fmt, ...)
{
    if (e) {
        e->code = code;
        snprintf(e->field, sizeof e->field, "%s", field ? field : "");
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(e->msg, sizeof e->msg, fmt, ap);
        va_end(ap);
    }
    return code;
}

void shl_err_clear(shl_err *e)
{
    if (e) {
        e->code = SHL_OK;
        e->field[0] = '\0';
        e->msg[0] = '\0';
    }
}

const char *shl_code_name(shl_code code)
{
    switch (code) {
    case SHL_OK: return "OK";
    case SHL_EINVAL: return "EINVAL";
    case SHL_ENOTFOUND: return "ENOTFOUND";
    case SHL_ERANGE: return "ERANGE";
    case SHL_ESTATE: return "ESTATE";
    case SHL_ENOMEM: return "ENOMEM";
    }
    return "EUNKNOWN";
}

int shl_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}
