/* SPDX-License-Identifier: MIT
 * test_mavlink.c — mavlink.h on its own: the checksum's published check value, frames
 * made by the independent implementation (node-mavlink, the files of
 * tests/fuzz/corpus/mavlink/ that tests/mavlink/vehicle.mjs wrote) read field by field
 * and made again byte for byte, signing (node-mavlink's signature verified; a wrong
 * key, a missing signature, a flipped bit refused), v2 truncation, v1, and every
 * truncated prefix reported as such. The listener around it is tested through shoald
 * by tests/e2e/mavlink.test.mjs. */
#include <string.h>

#include "../../server/mavlink.h"
#include "../test_util.h"

static uint8_t *corpus(const char *name, size_t *n)
{
    char path[256];
    snprintf(path, sizeof path, "tests/fuzz/corpus/mavlink/%s", name);
    uint8_t *b = (uint8_t *)tu_read_file(path, n);
    ck_assert_msg(b != NULL, "%s: run from the source tree", path);
    return b;
}

START_TEST(crc_check_value)
{
    /* CRC-16/MCRF4XX of "123456789" is 0x6F91 (the catalogue's check value) */
    ck_assert_uint_eq(mav_crc(0xFFFF, "123456789", 9), 0x6F91);
}
END_TEST

START_TEST(heartbeat_as_node_mavlink_makes_it)
{
    size_t n;
    uint8_t *b = corpus("v2-heartbeat", &n);
    mav_frame f;
    size_t used;
    ck_assert_int_eq(mav_decode(b, n, NULL, &f, &used), MAV_OK);
    ck_assert_uint_eq(used, n);
    ck_assert_int_eq(f.version, 2);
    ck_assert_uint_eq(f.sysid, 7);
    ck_assert_uint_eq(f.compid, 1);
    mav_heartbeat h;
    mav_unpack_heartbeat(&f, &h);
    ck_assert_uint_eq(h.custom_mode, 3);
    ck_assert_uint_eq(h.type, MAV_TYPE_SUBMARINE);
    ck_assert_uint_eq(h.autopilot, MAV_AUTOPILOT_ARDUPILOTMEGA);
    ck_assert_uint_eq(h.base_mode, 0x81);
    ck_assert_uint_eq(h.system_status, 4);
    ck_assert_uint_eq(h.mavlink_version, 3);
    uint8_t p[MAV_MAX_PAYLOAD], out[MAV_MAX_FRAME];
    size_t len = mav_pack_heartbeat(p, &h);
    size_t m = mav_encode(out, f.seq, 7, 1, MAV_MSG_HEARTBEAT, p, len, NULL);
    ck_assert_uint_eq(m, n);
    ck_assert_int_eq(memcmp(out, b, n), 0);
    /* every cut short is "truncated", never read */
    for (size_t k = 0; k < n; k++)
        ck_assert_int_eq(mav_decode(b, k, NULL, &f, &used), MAV_E_SHORT);
    b[n - 3] ^= 0x01; /* a payload bit */
    ck_assert_int_eq(mav_decode(b, n, NULL, &f, &used), MAV_E_CRC);
    free(b);
}
END_TEST

START_TEST(global_position_truncated_and_back)
{
    size_t n;
    uint8_t *b = corpus("v2-global_position_int", &n);
    mav_frame f;
    size_t used;
    ck_assert_int_eq(mav_decode(b, n, NULL, &f, &used), MAV_OK);
    mav_global_position_int g;
    mav_unpack_global_position_int(&f, &g);
    ck_assert_int_eq(g.lat, 471234567);
    ck_assert_int_eq(g.lon, 87654321);
    ck_assert_int_eq(g.relative_alt, -10000);
    ck_assert_int_eq(g.vy, 120);
    ck_assert_uint_eq(g.hdg, 9000);
    /* a zero tail is not sent (v2) and comes back as zeros */
    g.hdg = 0, g.vz = 0, g.vy = 0;
    uint8_t p[MAV_MAX_PAYLOAD], out[MAV_MAX_FRAME];
    size_t m = mav_encode(out, 0, 1, 1, MAV_MSG_GLOBAL_POSITION_INT, p, mav_pack_global_position_int(p, &g), NULL);
    ck_assert_uint_eq(out[1], 20);
    ck_assert_int_eq(mav_decode(out, m, NULL, &f, &used), MAV_OK);
    mav_global_position_int h;
    mav_unpack_global_position_int(&f, &h);
    ck_assert_int_eq(h.lat, g.lat);
    ck_assert_uint_eq(h.hdg, 0);
    /* v1 carries it whole */
    m = mav_encode_v1(out, 0, 1, 1, MAV_MSG_GLOBAL_POSITION_INT, p, 28);
    ck_assert_uint_eq(m, 8 + 28);
    ck_assert_int_eq(mav_decode(out, m, NULL, &f, &used), MAV_OK);
    ck_assert_int_eq(f.version, 1);
    /* an id not in the table cannot be checked */
    out[5] = 200;
    ck_assert_int_eq(mav_decode(out, m, NULL, &f, &used), MAV_E_UNKNOWN);
    free(b);
}
END_TEST

START_TEST(signing_both_ways)
{
    uint8_t key[32], other[32];
    memset(key, 7, sizeof key); /* the key vehicle.mjs signed the corpus frame with */
    memset(other, 8, sizeof other);
    size_t n, used;
    uint8_t *b = corpus("v2-signed-global_position_int", &n);
    mav_frame f;
    ck_assert_int_eq(mav_decode(b, n, key, &f, &used), MAV_OK);
    ck_assert(f.is_signed);
    ck_assert_uint_eq(f.link_id, 1);
    ck_assert_int_eq(mav_decode(b, n, other, &f, &used), MAV_E_SIGNATURE);
    ck_assert_int_eq(mav_decode(b, n, NULL, &f, &used), MAV_OK); /* no key: not checked */
    free(b);
    b = corpus("v2-global_position_int", &n);
    ck_assert_int_eq(mav_decode(b, n, key, &f, &used), MAV_E_UNSIGNED);
    free(b);
    b = corpus("v1-heartbeat", &n);
    ck_assert_int_eq(mav_decode(b, n, key, &f, &used), MAV_E_UNSIGNED);
    free(b);
    /* our own signed frame */
    mav_signer s = {.link_id = 2, .timestamp = 123456789};
    memcpy(s.key, key, 32);
    mav_mission_count c = {5, 1, 1, MAV_MISSION_TYPE_FENCE};
    uint8_t p[MAV_MAX_PAYLOAD], out[MAV_MAX_FRAME];
    size_t m = mav_encode(out, 9, 255, 190, MAV_MSG_MISSION_COUNT, p, mav_pack_mission_count(p, &c), &s);
    ck_assert_int_eq(mav_decode(out, m, key, &f, &used), MAV_OK);
    ck_assert_uint_eq(f.timestamp, 123456789);
    mav_mission_count d;
    mav_unpack_mission_count(&f, &d);
    ck_assert_uint_eq(d.count, 5);
    ck_assert_uint_eq(d.mission_type, MAV_MISSION_TYPE_FENCE);
    out[m - 1] ^= 0x80;
    ck_assert_int_eq(mav_decode(out, m, key, &f, &used), MAV_E_SIGNATURE);
}
END_TEST

Suite *suite_mavlink(void)
{
    Suite *s = suite_create("mavlink");
    TCase *tc = tcase_create("codec");
    tcase_add_test(tc, crc_check_value);
    tcase_add_test(tc, heartbeat_as_node_mavlink_makes_it);
    tcase_add_test(tc, global_position_truncated_and_back);
    tcase_add_test(tc, signing_both_ways);
    suite_add_tcase(s, tc);
    return s;
}
