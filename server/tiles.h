/* SPDX-License-Identifier: MIT
 * tiles.h — raster charts from a local MBTiles file (an SQLite database of map tiles,
 * MBTiles 1.3: tables `metadata(name, value)` and `tiles(zoom_level, tile_column,
 * tile_row, tile_data)` with TMS rows, y counted from the south) served by shoald at
 * /tiles/{z}/{x}/{y} in the XYZ scheme web maps use — the way crews at sea carry
 * charts without a network.
 *
 * Threads: one read-only connection opened in serialized mode, so any thread may call
 * tile_get. Ownership: tile_open allocates, tile_close frees; tile_get's data is
 * malloc'd for the caller. */
#ifndef SHOAL_SERVER_TILES_H
#define SHOAL_SERVER_TILES_H

#include <stddef.h>

#include "../engine/shl.h"

#define TILE_MAX_ZOOM 24
#define TILE_MAX_BYTES (4u << 20)

typedef struct tile_set tile_set;

/** Opens path read-only and reads its format ("png", "jpg", "webp" or "pbf"). NULL
 *  with e set (SHL_ENOTFOUND "tiles", SHL_EINVAL "tiles" when it is not MBTiles). */
tile_set *tile_open(const char *path, shl_err *e);

/** The tile z/x/y (XYZ: y from the north), its bytes and content type. SHL_EINVAL for
 *  coordinates out of range, SHL_ENOTFOUND when the file has no such tile. */
shl_code tile_get(tile_set *t, int z, int x, int y, char **data, size_t *len, const char **type, shl_err *e);

void tile_close(tile_set *t);

#endif
