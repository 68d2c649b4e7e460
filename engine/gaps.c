/* SPDX-License-Identifier: MIT
 * gaps.c — unseen cells of coverage maps → gap areas, and splicing them into a mission
 * document (see gaps.h for the format, the limits and the recipe).
 *
 * Per map: a working copy of the unseen cells has its corner-only contacts closed
 * (fix_pinches), then each 4-connected component (cut at tiles, so no polygon can
 * exceed MSN_MAX_AREA_M2) is drawn on its own small padded grid, its holes found by
 * flooding the outside from the padding, and its boundary traced along cell edges. A
 * grid without corner-only contacts gives every boundary vertex exactly one outgoing
 * edge, so tracing needs no choices and yields simple rings that do not touch. The best
 * MSN_MAX_AREAS components are kept as they come (a bounded sorted list), so memory
 * does not grow with the number of gaps. */
#include "gaps.h"

#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "export.h"

#define R2D (180.0 / M_PI)
#define KEEP MSN_MAX_AREAS

/* States of a working grid cell. */
enum { OUT = 0, IN = 1, DONE = 2, OUTSIDE = 3, HOLE = 4 };

/* Two in-cells meeting only at a corner (a 2×2 block in a checkerboard) would make the
 * traced boundary touch itself there (or a hole touch the shell). Adding one of the
 * block's other two cells removes the contact and only grows the gap, which keeps it
 * conservative; an added cell can form a new block, so the scan repeats until none is
 * left (it ends: cells are only ever added). The cell taken is one with pref ≠ 0
 * (inside the area) when the other is not. Returns how many cells were added. */
static long fix_pinches(uint8_t *u, const uint8_t *pref, int nx, int ny)
{
    long added = 0;
    for (int changed = 1; changed;) {
        changed = 0;
        for (int i = 0; i + 1 < nx; i++)
            for (int j = 0; j + 1 < ny; j++) {
                long a = (long)i * ny + j, b = a + ny, c = a + 1, d = b + 1; /* (i,j) (i+1,j) (i,j+1) (i+1,j+1) */
                long p, q;
                if (u[a] && u[d] && !u[b] && !u[c])
                    p = b, q = c;
                else if (!u[a] && !u[d] && u[b] && u[c])
                    p = a, q = d;
                else
                    continue;
                u[(pref && !pref[p] && pref[q]) ? q : p] = IN;
                added++;
                changed = 1;
            }
    }
    return added;
}

/* 4-connected flood from cell `seed` over cells equal to `from`, setting them to `to`,
 * without crossing the borders of tile × tile blocks. The cells reached are left in
 * q[0 .. return value) (q holds nx·ny), their bounding box in bb (i0, j0, i1, j1) when
 * bb is not NULL. */
static int flood(uint8_t *u, int nx, int ny, int tile, int seed, uint8_t from, uint8_t to, int *q, int bb[4])
{
    int n = 0, head = 0, ti = seed / ny / tile, tj = seed % ny / tile;
    u[seed] = to;
    q[n++] = seed;
    if (bb) {
        bb[0] = bb[2] = seed / ny;
        bb[1] = bb[3] = seed % ny;
    }
    while (head < n) {
        int c = q[head++], i = c / ny, j = c % ny;
        if (bb) {
            bb[0] = i < bb[0] ? i : bb[0];
            bb[1] = j < bb[1] ? j : bb[1];
            bb[2] = i > bb[2] ? i : bb[2];
            bb[3] = j > bb[3] ? j : bb[3];
        }
        const int ni[4] = {i - 1, i + 1, i, i}, nj[4] = {j, j, j - 1, j + 1};
        for (int k = 0; k < 4; k++) {
            if (ni[k] < 0 || nj[k] < 0 || ni[k] >= nx || nj[k] >= ny || ni[k] / tile != ti || nj[k] / tile != tj)
                continue;
            int d = ni[k] * ny + nj[k];
            if (u[d] == from) {
                u[d] = to;
                q[n++] = d;
            }
        }
    }
    return n;
}

typedef struct hole {
    int seed, size;
} hole;

static int larger_hole(const void *a, const void *b)
{
    const hole *x = a, *y = b;
    return x->size != y->size ? (x->size < y->size) - (x->size > y->size) : (x->seed > y->seed) - (x->seed < y->seed);
}

/* Marks the region around the shape OUTSIDE (flooded from the padding) and every
 * enclosed region HOLE; beyond PLY_MAX_RINGS − 1 holes the smallest are filled (IN),
 * which only grows the gap. Returns the number filled, or −1 out of memory. */
static int settle_holes(uint8_t *g, int w, int h, int *q)
{
    flood(g, w, h, INT_MAX, 0, OUT, OUTSIDE, q, NULL);
    hole *hs = NULL;
    int n = 0, cap = 0;
    for (int c = 0; c < w * h; c++) {
        if (g[c] != OUT)
            continue;
        if (n == cap) {
            cap = cap ? 2 * cap : 64;
            hole *t = realloc(hs, sizeof *hs * (size_t)cap);
            if (!t) {
                free(hs);
                return -1;
            }
            hs = t;
        }
        hs[n].seed = c;
        hs[n].size = flood(g, w, h, INT_MAX, c, OUT, HOLE, q, NULL);
        n++;
    }
    int filled = 0;
    if (n > PLY_MAX_RINGS - 1) {
        qsort(hs, (size_t)n, sizeof *hs, larger_hole);
        for (int k = PLY_MAX_RINGS - 1; k < n; k++, filled++)
            flood(g, w, h, INT_MAX, hs[k].seed, HOLE, IN, q, NULL);
    }
    free(hs);
    return filled;
}

/* Where a padded grid's vertex (I, J) lies in the map's NED plane. */
typedef struct placement {
    double x0, y0, cell; /* the map's origin and cell */
    int i0, j0, f;       /* the component's first map cell and the coarsening factor */
} placement;

static ply_pt vertex_at(const placement *pl, int I, int J)
{
    return (ply_pt){pl->x0 + (pl->i0 + (double)(I - 1) * pl->f) * pl->cell,
                    pl->y0 + (pl->j0 + (double)(J - 1) * pl->f) * pl->cell};
}

/* Traces the boundary of the IN cells of the padded w × h grid g into poly, along cell
 * edges with the inside on the left (shell counter-clockwise, holes clockwise), corners
 * only. v is a scratch of (w+1)(h+1) bytes holding each vertex's one outgoing edge.
 * SHL_ERANGE when the rings would exceed PLY_MAX_POINTS (the caller coarsens);
 * SHL_ESTATE if a vertex had two outgoing edges (a pinch left: a bug). */
static shl_code trace(const uint8_t *g, int w, int h, uint8_t *v, const placement *pl, ply_polygon *poly,
                      shl_err *e)
{
    static const int di[4] = {1, 0, -1, 0}, dj[4] = {0, 1, 0, -1};
    const int vh = h + 1;
    memset(v, 0, (size_t)(w + 1) * (size_t)vh);
    for (int I = 1; I + 1 < w; I++)
        for (int J = 1; J + 1 < h; J++) {
            if (g[I * h + J] != IN)
                continue;
            /* edge k of the cell starts at these vertices when the neighbour across it is out */
            const int nb[4] = {I * h + J - 1, (I + 1) * h + J, I * h + J + 1, (I - 1) * h + J};
            const int from[4] = {I * vh + J, (I + 1) * vh + J, (I + 1) * vh + J + 1, I * vh + J + 1};
            for (int k = 0; k < 4; k++) {
                if (g[nb[k]] == IN)
                    continue;
                if (v[from[k]])
                    return shl_fail(e, SHL_ESTATE, "maps", "gap tracing met a vertex twice (a pinch was left)");
                v[from[k]] = (uint8_t)(1 + k);
            }
        }
    ply_clear(poly);
    ply_pt pts[PLY_MAX_POINTS];
    int total = 0;
    /* In row-major order the first unvisited vertex of a ring is its lowest corner, so
     * each ring starts on a corner, and the first ring found is the shell. */
    for (int s = 0; s < (w + 1) * vh; s++) {
        if (!v[s] || (v[s] & 0x80))
            continue;
        if (poly->n_rings == PLY_MAX_RINGS)
            return shl_fail(e, SHL_ESTATE, "maps", "gap polygon has more rings than its holes were capped to");
        int n = 0, u = s, d = -1;
        do {
            int k = (v[u] & 0x7f) - 1;
            v[u] |= 0x80;
            if (k != d) {
                if (total + n == PLY_MAX_POINTS)
                    return SHL_ERANGE;
                pts[n++] = vertex_at(pl, u / vh, u % vh);
                d = k;
            }
            u += di[k] * vh + dj[k];
        } while (u != s);
        shl_code rc = ply_add_ring(poly, pts, n, e);
        if (rc != SHL_OK)
            return rc;
        total += n;
    }
    return SHL_OK;
}

typedef struct shape {
    ply_polygon poly; /* NED */
    double grid_m;    /* the cell it was drawn on */
    int holes_filled;
} shape;

/* The component in cells[0 .. n) (map cell indices, bounding box bb) as a polygon:
 * drawn at the map's cell, or 2, 4, 8 … times coarser until its vertices fit. */
static shl_code draw(const sns_map *mp, const int *cells, int n, const int bb[4], shape *out, shl_err *e)
{
    const int bw = bb[2] - bb[0] + 1, bh = bb[3] - bb[1] + 1;
    for (int f = 1;; f *= 2) {
        const int w = (bw + f - 1) / f + 2, h = (bh + f - 1) / f + 2;
        uint8_t *g = calloc((size_t)w * (size_t)h, 1), *v = malloc((size_t)(w + 1) * (size_t)(h + 1));
        int *q = malloc(sizeof *q * (size_t)w * (size_t)h);
        shl_code rc = SHL_ENOMEM;
        if (g && v && q) {
            for (int k = 0; k < n; k++)
                g[((cells[k] / mp->ny - bb[0]) / f + 1) * h + (cells[k] % mp->ny - bb[1]) / f + 1] = IN;
            /* the map-wide pass left no pinch at f = 1; coarsening can make new ones */
            if (f > 1)
                fix_pinches(g, NULL, w, h);
            out->holes_filled = settle_holes(g, w, h, q);
            if (out->holes_filled >= 0) {
                placement pl = {mp->x0, mp->y0, mp->cell_m, bb[0], bb[1], f};
                rc = trace(g, w, h, v, &pl, &out->poly, e);
                out->grid_m = f * mp->cell_m;
            }
        }
        free(g);
        free(v);
        free(q);
        if (rc == SHL_ENOMEM)
            return shl_fail(e, SHL_ENOMEM, "maps", "out of memory tracing a gap");
        if (rc != SHL_ERANGE)
            return rc;
        /* too many vertices: coarser. A single coarse cell has 4, so this ends there. */
        if (w == 3 && h == 3)
            return shl_fail(e, SHL_ESTATE, "maps", "a one-cell gap had too many vertices: a bug");
    }
}

/* A component found, and where its polygon is kept. */
typedef struct cand {
    int map, seed, slot;
    long unseen;      /* its cells still unseen (the map's 1s) */
    double unseen_m2;
    int priority;
} cand;

/* Keeping order when the features are capped: the source area's priority, then the
 * larger unseen area, then map and position (deterministic). */
static int ahead(const cand *a, const cand *b)
{
    if (a->priority != b->priority)
        return a->priority < b->priority;
    if (a->unseen_m2 != b->unseen_m2)
        return a->unseen_m2 > b->unseen_m2;
    return a->map != b->map ? a->map < b->map : a->seed < b->seed;
}

/* Output order: by source area, the largest gap first. */
static int output_order(const void *pa, const void *pb)
{
    const cand *a = pa, *b = pb;
    if (a->map != b->map)
        return a->map < b->map ? -1 : 1;
    if (a->unseen != b->unseen)
        return a->unseen > b->unseen ? -1 : 1;
    return (a->seed > b->seed) - (a->seed < b->seed);
}

typedef struct keep {
    cand c[KEEP + 1];   /* sorted by ahead(), best first */
    int n;
    shape *pool;        /* KEEP + 1 shapes */
    int free_slot[KEEP + 1], n_free;
    long small_n, over_n;
    double small_m2, over_m2;
} keep;

/* Offers one component (cells q[0 .. n), bounding box bb) for keeping. */
static shl_code offer(keep *k, const msn_mission *m, const sns_map *mp, int map, const int *q, int n,
                      const int bb[4], double min_area_m2, shl_err *e)
{
    cand c = {map, q[0], -1, 0, 0, m->areas[map].priority};
    for (int i = 0; i < n; i++)
        c.unseen += mp->cells[q[i]] == 1;
    c.unseen_m2 = (double)c.unseen * mp->cell_m * mp->cell_m;
    if (c.unseen_m2 < min_area_m2) {
        k->small_n++;
        k->small_m2 += c.unseen_m2;
        return SHL_OK;
    }
    if (k->n == KEEP && !ahead(&c, &k->c[KEEP - 1])) {
        k->over_n++;
        k->over_m2 += c.unseen_m2;
        return SHL_OK;
    }
    c.slot = k->free_slot[--k->n_free];
    shl_code rc = draw(mp, q, n, bb, &k->pool[c.slot], e);
    if (rc != SHL_OK)
        return rc;
    int at = k->n++;
    while (at > 0 && ahead(&c, &k->c[at - 1])) {
        k->c[at] = k->c[at - 1];
        at--;
    }
    k->c[at] = c;
    if (k->n > KEEP) {
        const cand *last = &k->c[--k->n];
        k->over_n++;
        k->over_m2 += last->unseen_m2;
        k->free_slot[k->n_free++] = last->slot;
    }
    return SHL_OK;
}

static shl_code check_map(const sns_map *mp, int k, shl_err *e)
{
    char f[96];
    if (!mp->cells) {
        snprintf(f, sizeof f, "maps[%d].cells", k);
        return shl_fail(e, SHL_EINVAL, f, "no cell buffer");
    }
    if (mp->nx < 1 || mp->ny < 1) {
        snprintf(f, sizeof f, "maps[%d].%s", k, mp->nx < 1 ? "nx" : "ny");
        return shl_fail(e, SHL_EINVAL, f, "must be at least 1, got %d", mp->nx < 1 ? mp->nx : mp->ny);
    }
    if ((long)mp->nx * mp->ny > GAP_MAX_CELLS) {
        snprintf(f, sizeof f, "maps[%d]", k);
        return shl_fail(e, SHL_ERANGE, f, "%d × %d cells; at most %ld: use a coarser grid", mp->nx, mp->ny,
                        GAP_MAX_CELLS);
    }
    if (!(mp->cell_m >= GAP_MIN_CELL_M && mp->cell_m <= GAP_MAX_CELL_M)) {
        snprintf(f, sizeof f, "maps[%d].cell_m", k);
        return shl_fail(e, SHL_EINVAL, f, "must be in [%g, %g] m, got %g", GAP_MIN_CELL_M, GAP_MAX_CELL_M,
                        mp->cell_m);
    }
    if (!isfinite(mp->x0) || !isfinite(mp->y0)) {
        snprintf(f, sizeof f, "maps[%d].%s", k, isfinite(mp->x0) ? "y0" : "x0");
        return shl_fail(e, SHL_EINVAL, f, "must be a finite coordinate");
    }
    for (long c = 0; c < (long)mp->nx * mp->ny; c++)
        if (mp->cells[c] > 2) {
            snprintf(f, sizeof f, "maps[%d].cells[%ld]", k, c);
            return shl_fail(e, SHL_EINVAL, f, "must be 0 (outside), 1 (unseen) or 2 (seen), got %d", mp->cells[c]);
        }
    return SHL_OK;
}

/* All the components of one map, offered for keeping. */
static shl_code scan_map(keep *k, const msn_mission *m, const sns_map *mp, int map, double min_area_m2,
                         shl_err *e)
{
    const int cells = mp->nx * mp->ny;
    /* tiles of a quarter of the area limit: coarsening grows a polygon by well under
     * that, so none exceeds MSN_MAX_AREA_M2 */
    int tile = (int)floor(sqrt(MSN_MAX_AREA_M2 / 4) / mp->cell_m);
    tile = tile < 1 ? 1 : tile;
    uint8_t *u = malloc((size_t)cells);
    int *q = malloc(sizeof *q * (size_t)cells);
    if (!u || !q) {
        free(u);
        free(q);
        return shl_fail(e, SHL_ENOMEM, "maps", "out of memory for a %d × %d map", mp->nx, mp->ny);
    }
    for (int c = 0; c < cells; c++)
        u[c] = mp->cells[c] == 1 ? IN : OUT;
    fix_pinches(u, mp->cells, mp->nx, mp->ny);
    shl_code rc = SHL_OK;
    for (int c = 0; c < cells && rc == SHL_OK; c++) {
        if (u[c] != IN)
            continue;
        int bb[4], n = flood(u, mp->nx, mp->ny, tile, c, IN, DONE, q, bb);
        rc = offer(k, m, mp, map, q, n, bb, min_area_m2, e);
    }
    free(u);
    free(q);
    return rc;
}

/* Numbers as the mission document reads them, without the last-digit noise of the
 * degree ↔ radian round trip (300° must not come back as 299.99999999999994). */
static json_t *num(double v)
{
    return json_real(round(v * 1e9) / 1e9);
}

/* A hydrology in the document schema of mission.c, so the gap area has the water of
 * its source area: the sound speed is written out even when it was the profile's mean,
 * which reads back to the same value. */
static json_t *hydrology_json(const msn_hydrology *h)
{
    json_t *o = json_object();
    json_object_set_new(o, "depth_m", num(h->depth_m));
    if (h->n_layers == 1 && h->current[0].depth_m == 0) {
        json_t *c = json_object();
        json_object_set_new(c, "speed_mps", num(h->current[0].speed_mps));
        json_object_set_new(c, "toward_deg", num(h->current[0].toward_rad * R2D));
        json_object_set_new(o, "current", c);
    } else if (h->n_layers > 0) {
        json_t *a = json_array();
        for (int i = 0; i < h->n_layers; i++) {
            json_t *r = json_object();
            json_object_set_new(r, "depth_m", num(h->current[i].depth_m));
            json_object_set_new(r, "speed_mps", num(h->current[i].speed_mps));
            json_object_set_new(r, "toward_deg", num(h->current[i].toward_rad * R2D));
            json_array_append_new(a, r);
        }
        json_object_set_new(o, "current_profile", a);
    }
    json_object_set_new(o, "sound_speed_mps", num(h->sound_speed_mps));
    if (h->n_ssp > 0) {
        json_t *a = json_array();
        for (int i = 0; i < h->n_ssp; i++) {
            json_t *r = json_object();
            json_object_set_new(r, "depth_m", num(h->ssp_depth_m[i]));
            json_object_set_new(r, "speed_mps", num(h->ssp_speed_mps[i]));
            json_array_append_new(a, r);
        }
        json_object_set_new(o, "sound_speed_profile", a);
    }
    json_object_set_new(o, "sea_state", json_integer(h->sea_state));
    if (h->bottom[0])
        json_object_set_new(o, "bottom", json_string(h->bottom));
    if (isfinite(h->temperature_c))
        json_object_set_new(o, "temperature_c", num(h->temperature_c));
    if (isfinite(h->salinity_psu))
        json_object_set_new(o, "salinity_psu", num(h->salinity_psu));
    return o;
}

/* "<area>-gap-<k>", the area's name cut to fit MSN_NAME at a UTF-8 character boundary
 * (jansson refuses broken UTF-8), and unique among the n names given so far: a cut can
 * make two long names meet, then a counter tells them apart. */
static void gap_name(char *out, const char *area, int k, char (*given)[MSN_NAME], int n)
{
    for (int t = 1;; t++) {
        char suffix[32];
        if (t == 1)
            snprintf(suffix, sizeof suffix, "-gap-%d", k);
        else
            snprintf(suffix, sizeof suffix, "-gap-%d-%d", k, t);
        size_t room = MSN_NAME - 1 - strlen(suffix), len = strlen(area);
        if (len > room) {
            len = room;
            while (len > 0 && ((unsigned char)area[len] & 0xC0) == 0x80)
                len--;
        }
        memcpy(out, area, len);
        snprintf(out + len, MSN_NAME - len, "%s", suffix);
        int dup = 0;
        for (int i = 0; i < n && !dup; i++)
            dup = strcmp(given[i], out) == 0;
        if (!dup)
            return;
    }
}

static json_t *dropped_json(long n, double m2)
{
    json_t *o = json_object();
    json_object_set_new(o, "count", json_integer(n));
    json_object_set_new(o, "unseen_m2", json_real(round(m2 * 100) / 100));
    return o;
}

/* The FeatureCollection of the kept components (format in gaps.h). */
static json_t *collection(const msn_mission *m, int n_maps, keep *k, double min_area_m2, shl_err *e)
{
    qsort(k->c, (size_t)k->n, sizeof k->c[0], output_order);
    json_t *fc = json_object(), *fs = json_array(), *src = json_object(), *gs = json_array();
    if (!fc || !fs || !src || !gs) {
        json_decref(fc);
        json_decref(fs);
        json_decref(src);
        json_decref(gs);
        shl_fail(e, SHL_ENOMEM, NULL, "out of memory for the gap collection");
        return NULL;
    }
    for (int a = 0; a < n_maps; a++)
        json_object_set_new(src, m->areas[a].name, json_array());
    char names[KEEP][MSN_NAME];
    for (int i = 0, nth = 0; i < k->n; i++) {
        const cand *c = &k->c[i];
        const msn_area *a = &m->areas[c->map];
        const shape *s = &k->pool[c->slot];
        nth = (i > 0 && k->c[i - 1].map == c->map) ? nth + 1 : 1;
        gap_name(names[i], a->name, nth, names, i);
        char field[96];
        snprintf(field, sizeof field, "maps[%d]", c->map);
        shl_err pe;
        if (ply_check(&s->poly, field, &pe) != SHL_OK) {
            json_decref(fc);
            json_decref(fs);
            json_decref(src);
            json_decref(gs);
            shl_fail(e, SHL_ESTATE, field, "gap polygon %s failed its own check (%s): a bug", names[i], pe.msg);
            return NULL;
        }
        json_t *f = json_object(), *pr = json_object();
        json_object_set_new(pr, "name", json_string(names[i]));
        json_object_set_new(pr, "priority", json_integer(a->priority));
        json_object_set_new(pr, "hydrology", hydrology_json(&a->hydrology));
        json_object_set_new(f, "type", json_string("Feature"));
        json_object_set_new(f, "properties", pr);
        json_object_set_new(f, "geometry", exp_polygon_geometry(m, &s->poly));
        json_array_append_new(fs, f);
        json_array_append_new(json_object_get(src, a->name), json_string(names[i]));
        json_t *g = json_object();
        json_object_set_new(g, "name", json_string(names[i]));
        json_object_set_new(g, "area", json_string(a->name));
        json_object_set_new(g, "unseen_m2", json_real(round(c->unseen_m2 * 100) / 100));
        json_object_set_new(g, "polygon_m2", json_real(round(ply_area(&s->poly) * 100) / 100));
        json_object_set_new(g, "grid_m", json_real(s->grid_m));
        json_object_set_new(g, "holes_filled", json_integer(s->holes_filled));
        json_array_append_new(gs, g);
    }
    json_t *dr = json_object();
    json_object_set_new(dr, "below_min_area", dropped_json(k->small_n, k->small_m2));
    json_object_set_new(dr, "over_limit", dropped_json(k->over_n, k->over_m2));
    json_object_set_new(fc, "type", json_string("FeatureCollection"));
    json_object_set_new(fc, "features", fs);
    json_object_set_new(fc, "sources", src);
    json_object_set_new(fc, "gaps", gs);
    json_object_set_new(fc, "dropped", dr);
    json_object_set_new(fc, "min_area_m2", json_real(min_area_m2));
    json_object_set_new(fc, "truncated", json_boolean(k->over_n > 0));
    return fc;
}

json_t *gap_geojson(const msn_mission *m, const sns_map *maps, int n_maps, double min_area_m2, shl_err *e)
{
    if (!m) {
        shl_fail(e, SHL_EINVAL, "mission", "no mission given");
        return NULL;
    }
    if (n_maps < 0 || n_maps > m->n_areas) {
        shl_fail(e, SHL_EINVAL, "n_maps", "must be in 0..%d (one map per area), got %d", m->n_areas, n_maps);
        return NULL;
    }
    if (n_maps > 0 && !maps) {
        shl_fail(e, SHL_EINVAL, "maps", "no maps given for %d areas", n_maps);
        return NULL;
    }
    if (!(isfinite(min_area_m2) && min_area_m2 >= 0)) {
        shl_fail(e, SHL_EINVAL, "min_area_m2", "must be a finite area ≥ 0 m², got %g", min_area_m2);
        return NULL;
    }
    for (int a = 0; a < n_maps; a++)
        if (check_map(&maps[a], a, e) != SHL_OK)
            return NULL;
    keep *k = calloc(1, sizeof *k);
    shape *pool = k ? malloc(sizeof *pool * (KEEP + 1)) : NULL;
    if (!pool) {
        free(k);
        shl_fail(e, SHL_ENOMEM, NULL, "out of memory for the gap polygons");
        return NULL;
    }
    k->pool = pool;
    for (int s = 0; s <= KEEP; s++)
        k->free_slot[k->n_free++] = s;
    shl_code rc = SHL_OK;
    for (int a = 0; a < n_maps && rc == SHL_OK; a++)
        rc = scan_map(k, m, &maps[a], a, min_area_m2, e);
    json_t *fc = rc == SHL_OK ? collection(m, n_maps, k, min_area_m2, e) : NULL;
    free(pool);
    free(k);
    return fc;
}

json_t *gap_splice(const json_t *mission, const json_t *gaps, shl_err *e)
{
    if (!json_is_object(mission)) {
        shl_fail(e, SHL_EINVAL, "mission", "must be a mission document (a JSON object)");
        return NULL;
    }
    const json_t *feats = json_object_get(gaps, "features"), *src = json_object_get(gaps, "sources");
    if (!json_is_array(feats) || json_array_size(feats) == 0) {
        shl_fail(e, SHL_EINVAL, "gaps.features", "no gap features: nothing to replan");
        return NULL;
    }
    if (!json_is_object(src)) {
        shl_fail(e, SHL_EINVAL, "gaps.sources", "missing: a gap_geojson result maps each area to its gap names");
        return NULL;
    }
    json_t *out = json_deep_copy(mission), *areas = json_object(), *fcopy = json_deep_copy(feats);
    if (!out || !areas || !fcopy) {
        json_decref(out);
        json_decref(areas);
        json_decref(fcopy);
        shl_fail(e, SHL_ENOMEM, NULL, "out of memory splicing the gaps");
        return NULL;
    }
    json_object_set_new(areas, "type", json_string("FeatureCollection"));
    json_object_set_new(areas, "features", fcopy);
    json_object_set_new(out, "areas", areas);
    json_t *objs = json_object_get(out, "objects");
    if (!json_is_array(objs))
        return out; /* msn_parse says what is wrong with it */
    json_t *kept = json_array();
    size_t i;
    json_t *o;
    json_array_foreach(objs, i, o) {
        json_t *names = json_object_get(o, "areas");
        if (json_is_array(names)) {
            json_t *renamed = json_array();
            size_t j;
            json_t *nm;
            json_array_foreach(names, j, nm) {
                if (!json_is_string(nm)) {
                    json_array_append(renamed, nm); /* left for msn_parse to report */
                    continue;
                }
                json_t *g = json_object_get(src, json_string_value(nm));
                if (json_is_array(g))
                    json_array_extend(renamed, g);
            }
            if (json_array_size(renamed) == 0) {
                json_decref(renamed); /* none of its areas has gaps: not expected in them */
                continue;
            }
            json_object_set_new(o, "areas", renamed);
        }
        json_array_append(kept, o);
    }
    if (json_array_size(kept) == 0 && json_array_size(objs) > 0) {
        json_decref(kept);
        json_decref(out);
        shl_fail(e, SHL_EINVAL, "objects", "no object is expected in any area with gaps: nothing to look for");
        return NULL;
    }
    json_object_set_new(out, "objects", kept);
    return out;
}
