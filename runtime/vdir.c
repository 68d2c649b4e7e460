/* SPDX-License-Identifier: MIT
 * vdir.c — vehicle and rule files by name (see vdir.h). */
#include "vdir.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int vdir_valid_name(const char *name)
{
    size_t l = name ? strlen(name) : 0;
    if (l == 0 || l > VDIR_MAX_NAME || name[0] == '.')
        return 0;
    for (const char *p = name; *p; p++)
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') || *p == '-' ||
              *p == '_' || *p == '.'))
            return 0;
    return 1;
}

char *vdir_read(const char *path, size_t limit, size_t *len, shl_err *e)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        shl_fail(e, SHL_ENOTFOUND, "file", "cannot read %s: %s", path, strerror(errno));
        return NULL;
    }
    char *buf = malloc(limit + 1);
    size_t n = buf ? fread(buf, 1, limit + 1, f) : 0;
    fclose(f);
    if (!buf) {
        shl_fail(e, SHL_ENOMEM, "file", "out of memory reading %s", path);
        return NULL;
    }
    if (n > limit) {
        free(buf);
        shl_fail(e, SHL_ERANGE, "file", "%s is larger than %zu bytes", path, limit);
        return NULL;
    }
    buf[n] = '\0';
    *len = n;
    return buf;
}

shl_code vdir_load_vehicle(const char *dir, const char *name, veh_model *m, vfile_info *info, ctl_autopilot_def *ap,
                           shl_err *e)
{
    if (!vdir_valid_name(name))
        return shl_fail(e, SHL_EINVAL, "vehicle", "\"%.64s\" is not a vehicle name (letters, digits, '-', '_', '.')",
                        name ? name : "");
    char path[4200];
    snprintf(path, sizeof path, "%s/%s.json", dir, name);
    size_t len = 0;
    shl_err fe;
    char *text = vdir_read(path, VFILE_MAX_BYTES, &len, &fe);
    if (!text)
        return shl_fail(e, fe.code == SHL_ENOTFOUND ? SHL_ENOTFOUND : fe.code, "vehicle", "unknown vehicle \"%s\"", name);
    veh_def def;
    vfile_info tmp;
    shl_code rc = vfile_parse(text, len, &def, info ? info : &tmp, e);
    if (!rc)
        rc = veh_model_init(m, &def, e);
    if (!rc && ap)
        rc = vfile_parse_autopilot(text, len, &m->def, ap, e);
    free(text);
    return rc;
}

static int cmp_names(const void *a, const void *b) { return strcmp(a, b); }

int vdir_list(const char *dir, char (*names)[VDIR_MAX_NAME + 1], int max)
{
    DIR *dp = opendir(dir);
    if (!dp)
        return 0;
    int n = 0;
    struct dirent *de;
    while ((de = readdir(dp)) && n < max) {
        size_t l = strlen(de->d_name);
        if (l > 5 && l - 5 <= VDIR_MAX_NAME && !strcmp(de->d_name + l - 5, ".json")) {
            snprintf(names[n], VDIR_MAX_NAME + 1, "%.*s", (int)(l - 5), de->d_name);
            if (vdir_valid_name(names[n]))
                n++;
        }
    }
    closedir(dp);
    qsort(names, (size_t)n, sizeof names[0], cmp_names);
    return n;
}

shl_code vdir_load_rules(const char *dir, const char *name, fz_system *s, shl_err *e)
{
    if (!vdir_valid_name(name))
        return shl_fail(e, SHL_EINVAL, "rules", "\"%.64s\" is not a rule file name", name ? name : "");
    char path[4200];
    snprintf(path, sizeof path, "%s/%s.fz", dir, name);
    size_t len = 0;
    char *text = vdir_read(path, FZ_MAX_BYTES, &len, e);
    if (!text)
        return e ? e->code : SHL_ENOTFOUND;
    shl_code rc = fz_parse(text, len, s, e);
    free(text);
    return rc;
}
