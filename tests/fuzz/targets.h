/* SPDX-License-Identifier: MIT
 * targets.h — the fuzz targets of Shoal's input parsers (issue 9, "Hostile input"): one
 * function per parser that takes arbitrary bytes, runs them through the parser as the
 * server or the CLI would, and frees whatever the parser gave back. libFuzzer drives
 * them through fuzz_main.c (`make fuzz`); the Check suite "fuzz" (tests/fuzz/test_fuzz.c)
 * replays the kept corpora and crash reproducers of tests/fuzz/ through the same
 * functions under ASan+UBSan in `make test`.
 *
 * Each returns 0 (libFuzzer's convention); a fault shows up as a sanitizer report or a
 * leak, never as a return value. Working storage too big for the stack (the mission,
 * the rule system) is allocated once and kept for the life of the process. */
#ifndef SHOAL_TESTS_FUZZ_TARGETS_H
#define SHOAL_TESTS_FUZZ_TARGETS_H

#include <stddef.h>
#include <stdint.h>

int fuzz_mission(const uint8_t *data, size_t size);    /* msn_parse: the mission document */
int fuzz_geojson(const uint8_t *data, size_t size);    /* GeoJSON areas: shoal plan --areas, gap_splice, msn_parse */
int fuzz_nmea(const uint8_t *data, size_t size);       /* rly_parse_nmea, raw and with checksums fixed up */
int fuzz_relay_json(const uint8_t *data, size_t size); /* rly_parse_json */
int fuzz_vfile(const uint8_t *data, size_t size);      /* vfile_parse, veh_model_init, vfile_parse_autopilot */
int fuzz_fuzzy(const uint8_t *data, size_t size);      /* fz_parse, then fz_eval */
int fuzz_tlog(const uint8_t *data, size_t size);       /* tlog_parse, then the yaw and surge fits */
int fuzz_mavlink(const uint8_t *data, size_t size);    /* mav_decode frame by frame, unpacked, re-encoded */

/** One target by name, for the replay. */
typedef struct fuzz_target {
    const char *name;
    int (*run)(const uint8_t *data, size_t size);
} fuzz_target;

extern const fuzz_target fuzz_targets[];
extern const int fuzz_n_targets;

#endif
