/* SPDX-License-Identifier: MIT
 * qgc_check.h — a checker of QGroundControl's plan-file rules, written for the suites
 * from QGC's documented format and its loader's key checks (../shared/SERVER-NOTES.md
 * §4.8), not from its code: what a .plan must hold for QGC to open it, and what Shoal
 * promises beyond (depth-change items, no duplicates). */
#ifndef SHOAL_TESTS_QGC_CHECK_H
#define SHOAL_TESTS_QGC_CHECK_H

#include <jansson.h>
#include <stddef.h>

/** What qgc_check counted in a file that passed. */
typedef struct qgc_counts {
    int items;           /* mission items */
    int depth_changes;   /* items at the previous item's lat/lon with another altitude */
    int fences_excl;     /* geoFence polygons with inclusion false */
    int fences_incl;     /* … with inclusion true */
    double min_alt, max_alt;
} qgc_counts;

/** 0 when plan follows the rules; else −1 with the first broken rule in why (naming
 *  the key, e.g. "mission.items[3].AMSLAltAboveTerrain: missing"). c may be NULL. */
int qgc_check(const json_t *plan, qgc_counts *c, char *why, size_t n);

#endif
