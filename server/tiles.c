/* SPDX-License-Identifier: MIT
 * tiles.c — MBTiles reading (see tiles.h). */
#include "tiles.h"

#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct tile_set {
    sqlite3 *db;
    sqlite3_stmt *get;
    const char *type;
};

tile_set *tile_open(const char *path, shl_err *e)
{
    tile_set *t = calloc(1, sizeof *t);
    if (!t) {
        shl_fail(e, SHL_ENOMEM, "tiles", "out of memory");
        return NULL;
    }
    if (sqlite3_open_v2(path, &t->db, SQLITE_OPEN_READONLY | SQLITE_OPEN_FULLMUTEX, NULL) != SQLITE_OK) {
        shl_fail(e, SHL_ENOTFOUND, "tiles", "cannot open %s: %s", path, sqlite3_errmsg(t->db));
        tile_close(t);
        return NULL;
    }
    sqlite3_busy_timeout(t->db, 2000);
    t->type = "image/png";
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(t->db, "SELECT value FROM metadata WHERE name = 'format'", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW) {
        const char *f = (const char *)sqlite3_column_text(st, 0);
        if (f && !strcmp(f, "jpg"))
            t->type = "image/jpeg";
        else if (f && !strcmp(f, "webp"))
            t->type = "image/webp";
        else if (f && !strcmp(f, "pbf"))
            t->type = "application/x-protobuf";
    }
    sqlite3_finalize(st);
    if (sqlite3_prepare_v2(t->db,
                           "SELECT tile_data FROM tiles WHERE zoom_level = ?1 AND tile_column = ?2 AND tile_row = ?3",
                           -1, &t->get, NULL) != SQLITE_OK) {
        shl_fail(e, SHL_EINVAL, "tiles", "%s is not an MBTiles file (%s)", path, sqlite3_errmsg(t->db));
        tile_close(t);
        return NULL;
    }
    return t;
}

shl_code tile_get(tile_set *t, int z, int x, int y, char **data, size_t *len, const char **type, shl_err *e)
{
    if (z < 0 || z > TILE_MAX_ZOOM || x < 0 || y < 0 || x >= (1 << z) || y >= (1 << z))
        return shl_fail(e, SHL_EINVAL, "tile", "no tile %d/%d/%d: zoom 0..%d, x and y 0..2^zoom − 1", z, x, y,
                        TILE_MAX_ZOOM);
    sqlite3_mutex_enter(sqlite3_db_mutex(t->db)); /* the statement is shared */
    sqlite3_bind_int(t->get, 1, z);
    sqlite3_bind_int(t->get, 2, x);
    sqlite3_bind_int(t->get, 3, (1 << z) - 1 - y); /* XYZ → TMS */
    shl_code rc;
    if (sqlite3_step(t->get) == SQLITE_ROW) {
        int n = sqlite3_column_bytes(t->get, 0);
        const void *b = sqlite3_column_blob(t->get, 0);
        *data = n > 0 && (size_t)n <= TILE_MAX_BYTES ? malloc((size_t)n) : NULL;
        if (*data) {
            memcpy(*data, b, (size_t)n);
            *len = (size_t)n;
            *type = t->type;
            rc = SHL_OK;
        } else {
            rc = shl_fail(e, n > 0 ? SHL_ERANGE : SHL_ENOTFOUND, "tile", "tile %d/%d/%d is empty or too large", z, x, y);
        }
    } else {
        rc = shl_fail(e, SHL_ENOTFOUND, "tile", "no tile %d/%d/%d in the chart", z, x, y);
    }
    sqlite3_reset(t->get);
    sqlite3_clear_bindings(t->get);
    sqlite3_mutex_leave(sqlite3_db_mutex(t->db));
    return rc;
}

void tile_close(tile_set *t)
{
    if (!t)
        return;
    sqlite3_finalize(t->get);
    sqlite3_close(t->db);
    free(t);
}
