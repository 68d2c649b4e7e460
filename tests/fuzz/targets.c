/* SPDX-License-Identifier: MIT
 * targets.c — the fuzz targets (see targets.h). Each one feeds the bytes to a parser the
 * way its real caller does (the server's handler, the CLI's loader), then checks the
 * promises of the parser's header that a sanitizer cannot see — an error always says
 * what is wrong, a failed parse holds no memory, a parsed record carries no NaN — and
 * aborts when one is broken, so libFuzzer keeps the input like any other crash.
 *
 * Two targets shape their input before the parser sees it, because a parser's first
 * check would otherwise stop nearly every mutation: NMEA lines are parsed once as given
 * and once with every checksum recomputed (a random byte almost never keeps the XOR
 * right), and a GeoJSON input is placed into a fixed valid mission so that only its
 * geometry decides the verdict. */
#include "targets.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/fuzzy.h"
#include "../../engine/ident.h"
#include "../../engine/mission.h"
#include "../../engine/vfile.h"
#include "../../engine/gaps.h"
#include "../../server/mavlink.h"
#include "../../server/relay.h"
#include "../../engine/tlog.h"

/* A broken promise: report it and abort, which libFuzzer and Check both see as a crash. */
#define REQUIRE(cond)                                                                            \
    do {                                                                                         \
        if (!(cond)) {                                                                           \
            fprintf(stderr, "%s:%d: broken promise: %s\n", __FILE__, __LINE__, #cond);           \
            abort();                                                                             \
        }                                                                                        \
    } while (0)

/* shl_err after a refusal: a code, a message, both strings terminated. */
static void require_error(const shl_err *e, shl_code rc)
{
    REQUIRE(e->code == rc);
    REQUIRE(memchr(e->field, '\0', sizeof e->field) != NULL);
    REQUIRE(memchr(e->msg, '\0', sizeof e->msg) != NULL);
    REQUIRE(e->msg[0] != '\0');
}

/* ---- the mission document and its GeoJSON --------------------------------------------- */

/* about 1 MB (mission.h): once per process, not once per input */
static msn_mission *mission_storage(void)
{
    static msn_mission *m;
    if (!m)
        m = malloc(sizeof *m);
    REQUIRE(m != NULL);
    return m;
}

static void parse_mission(const char *text, size_t len)
{
    msn_mission *m = mission_storage();
    msn_errors errs;
    shl_code rc = msn_parse(text, len, m, &errs);
    if (rc == SHL_OK) {
        REQUIRE(errs.n == 0);
        REQUIRE(m->n_areas >= 1 && m->n_areas <= MSN_MAX_AREAS);
        REQUIRE(m->n_objects >= 1 && m->n_objects <= MSN_MAX_OBJECTS);
        for (int i = 0; i < m->n_areas; i++)
            REQUIRE(msn_find_area(m, m->areas[i].name) == i);
    } else {
        REQUIRE(rc == SHL_EINVAL);
        REQUIRE(errs.n >= 1 && errs.n <= MSN_MAX_ERRORS);
        for (int i = 0; i < errs.n; i++)
            require_error(&errs.err[i], SHL_EINVAL);
    }
}

int fuzz_mission(const uint8_t *data, size_t size)
{
    parse_mission((const char *)data, size);
    return 0;
}

/* examples/missions/convex.json without its areas: the input supplies them */
static const char base_mission[] =
    "{\"name\": \"fuzz\", \"origin\": {\"lat\": 36.94, \"lon\": -122.01},"
    " \"launch\": {\"lat\": 36.9535, \"lon\": -122.004},"
    " \"transit_hydrology\": {\"depth_m\": 20, \"current\": {\"speed_mps\": 0.25, \"toward_deg\": 300}},"
    " \"objects\": [{\"class\": \"cylinder\", \"size_m\": [1.5, 0.5, 0.5], \"expected_count\": 2}],"
    " \"requirements\": {\"sensor\": \"sidescan\", \"range_m\": 50, \"altitude_m\": 5, \"pod\": 0.9,"
    "  \"overlap\": 0.1, \"document_contacts\": true, \"energy_reserve\": 0.2},"
    " \"fleet\": {\"vehicle\": \"remus100\", \"count\": 1, \"formation\": \"line-abreast\","
    "  \"cruise_speed_mps\": 1.5, \"endurance_wh\": 1000}}";

static json_t *feature_collection(json_t *features)
{
    return json_pack("{s:s, s:o}", "type", "FeatureCollection", "features", features);
}

/* The first [lon, lat] in j, depth first: where the input's geometry is. */
static int first_position(const json_t *j, double *lon, double *lat)
{
    if (json_is_array(j) && json_array_size(j) >= 2 && json_is_number(json_array_get(j, 0)) &&
        json_is_number(json_array_get(j, 1))) {
        *lon = json_number_value(json_array_get(j, 0));
        *lat = json_number_value(json_array_get(j, 1));
        return 1;
    }
    size_t i;
    const char *k;
    json_t *v;
    if (json_is_array(j)) {
        json_array_foreach(j, i, v) {
            if (first_position(v, lon, lat))
                return 1;
        }
    }
    if (json_is_object(j)) {
        json_object_foreach((json_t *)j, k, v) {
            if (strcmp(k, "bbox") && first_position(v, lon, lat))
                return 1;
        }
    }
    return 0;
}

/* The mission around one input: a gap_geojson result (it has "sources") is spliced in
 * as `shoal plan --areas` does; a FeatureCollection becomes the areas as they are; a
 * Feature is the one area; a bare geometry is both the one area (with fixed
 * properties) and the one exclusion zone. NULL when gap_splice refuses (e is set). */
static json_t *mission_around(json_t *in, shl_err *e)
{
    json_error_t je;
    json_t *doc = json_loads(base_mission, JSON_REJECT_DUPLICATES, &je);
    REQUIRE(doc != NULL);
    /* origin and launch at the input's first position (when it is one), as an operator
     * puts them near the work site: the geometry, not its distance, is under test */
    double lon, lat;
    if (first_position(in, &lon, &lat) && lon >= -180 && lon <= 180 && lat >= -90 && lat <= 90) {
        json_object_set_new(doc, "origin", json_pack("{s:f, s:f}", "lat", lat, "lon", lon));
        json_object_set_new(doc, "launch", json_pack("{s:f, s:f}", "lat", lat, "lon", lon));
    }
    const char *type = json_string_value(json_object_get(in, "type"));
    if (json_object_get(in, "sources")) {
        /* an object limited to the area the gaps came from, so the renaming is exercised */
        json_array_append_new(json_object_get(doc, "objects"),
                              json_pack("{s:s, s:[f,f,f], s:i, s:[s]}", "class", "mine", "size_m", 1.0, 1.0, 0.5,
                                        "expected_count", 1, "areas", "shelf-box"));
        json_t *out = gap_splice(doc, in, e);
        json_decref(doc);
        return out;
    }
    if (type && !strcmp(type, "Feature")) {
        json_object_set_new(doc, "areas", feature_collection(json_pack("[O]", in)));
    } else if (type && strcmp(type, "FeatureCollection")) {
        json_t *area = json_pack("{s:s, s:{s:s, s:{s:f}}, s:O}", "type", "Feature", "properties", "name", "fuzz",
                                 "hydrology", "depth_m", 30.0, "geometry", in);
        json_t *zone = json_pack("{s:s, s:n, s:O}", "type", "Feature", "properties", "geometry", in);
        json_object_set_new(doc, "areas", feature_collection(json_pack("[o]", area)));
        json_object_set_new(doc, "exclusions", feature_collection(json_pack("[o]", zone)));
    } else {
        json_object_set(doc, "areas", in);
    }
    return doc;
}

int fuzz_geojson(const uint8_t *data, size_t size)
{
    if (size > MSN_MAX_BYTES)
        return 0; /* shoal plan reads at most that much */
    json_t *in = json_loadb((const char *)data, size, JSON_REJECT_DUPLICATES, NULL);
    if (!in)
        return 0; /* not JSON: jansson's business, and the mission target feeds it raw bytes */
    shl_err e;
    shl_err_clear(&e);
    json_t *doc = json_is_object(in) ? mission_around(in, &e) : NULL;
    json_decref(in);
    if (!doc) {
        if (e.code != SHL_OK)
            REQUIRE(e.code == SHL_EINVAL && e.msg[0]);
        return 0;
    }
    char *text = json_dumps(doc, JSON_COMPACT);
    json_decref(doc);
    REQUIRE(text != NULL);
    parse_mission(text, strlen(text));
    free(text);
    return 0;
}

/* ---- relayed telemetry ------------------------------------------------------------------ */

/* The promises of relay.h about a parsed batch and its records. */
static void check_batch(shl_code rc, const rly_batch *b, const shl_err *e)
{
    if (rc != SHL_OK) {
        REQUIRE(rc == SHL_EINVAL || rc == SHL_ERANGE || rc == SHL_ENOMEM);
        require_error(e, rc);
        REQUIRE(b->fix == NULL && b->n == 0); /* nothing partial */
        return;
    }
    REQUIRE(b->n >= 0 && b->n <= RLY_MAX_FIXES);
    for (int i = 0; i < b->n; i++) {
        const rly_fix *f = &b->fix[i];
        if (f->has & RLY_HAS_POS)
            REQUIRE(f->lat_deg >= -90 && f->lat_deg <= 90 && f->lon_deg >= -180 && f->lon_deg <= 180);
        if (f->has & RLY_HAS_HEADING)
            REQUIRE(f->heading_deg >= 0 && f->heading_deg < 360);
        if (f->has & RLY_HAS_COURSE)
            REQUIRE(f->course_deg >= 0 && f->course_deg < 360);
        if (f->has & RLY_HAS_TIME)
            REQUIRE((f->has & RLY_HAS_TOD) && isfinite(f->t_s));
        if (f->has & RLY_HAS_TOD)
            REQUIRE(f->tod_s >= 0 && f->tod_s < 86401);
        const double present[] = {f->has & RLY_HAS_DEPTH ? f->depth_m : 0, f->has & RLY_HAS_ALTITUDE ? f->altitude_m : 0,
                                  f->has & RLY_HAS_SPEED ? f->speed_mps : 0,
                                  f->has & RLY_HAS_HEIGHT ? f->height_msl_m : 0, f->has & RLY_HAS_HDOP ? f->hdop : 0};
        for (size_t k = 0; k < sizeof present / sizeof present[0]; k++)
            REQUIRE(isfinite(present[k]));
        json_t *j = rly_fix_json(f);
        REQUIRE(j != NULL); /* the parsers only give ASCII names */
        char *s = json_dumps(j, JSON_COMPACT | JSON_REAL_PRECISION(13));
        REQUIRE(s != NULL);
        free(s);
        json_decref(j);
    }
}

static void parse_nmea(const char *text, size_t len)
{
    rly_batch b;
    shl_err e;
    shl_err_clear(&e);
    shl_code rc = rly_parse_nmea(text, len, &b, &e);
    check_batch(rc, &b, &e);
    rly_batch_free(&b);
}

/* Rewrites the two characters after each line's '*' to the XOR of the bytes between
 * its '$' or '!' and that '*'; returns how many it changed. */
static int fix_checksums(char *t, size_t len)
{
    static const char hex[] = "0123456789ABCDEF";
    int changed = 0;
    size_t i = 0;
    while (i < len) {
        size_t j = i;
        while (j < len && t[j] != '\n')
            j++;
        if (t[i] == '$' || t[i] == '!') {
            unsigned sum = 0;
            size_t k = i + 1;
            while (k < j && t[k] != '*')
                sum ^= (unsigned char)t[k++];
            if (k + 2 < j) { /* a '*' with two characters after it on this line */
                char hi = hex[(sum >> 4) & 15], lo = hex[sum & 15];
                changed += t[k + 1] != hi || t[k + 2] != lo;
                t[k + 1] = hi;
                t[k + 2] = lo;
            }
        }
        i = j + 1;
    }
    return changed;
}

int fuzz_nmea(const uint8_t *data, size_t size)
{
    parse_nmea((const char *)data, size);
    char *fixed = malloc(size ? size : 1);
    REQUIRE(fixed != NULL);
    if (size)
        memcpy(fixed, data, size);
    if (fix_checksums(fixed, size))
        parse_nmea(fixed, size);
    free(fixed);
    return 0;
}

int fuzz_relay_json(const uint8_t *data, size_t size)
{
    rly_batch b;
    shl_err e;
    shl_err_clear(&e);
    shl_code rc = rly_parse_json((const char *)data, size, &b, &e);
    check_batch(rc, &b, &e);
    if (rc == SHL_OK)
        for (int i = 0; i < b.n; i++)
            REQUIRE(b.fix[i].valid && (b.fix[i].has & RLY_HAS_TIME)); /* JSON frames are dated */
    rly_batch_free(&b);
    return 0;
}

/* ---- vehicle files --------------------------------------------------------------------- */

int fuzz_vfile(const uint8_t *data, size_t size)
{
    /* as vdir_load_vehicle: the file, the model it makes, its autopilot section */
    static veh_model *m;
    if (!m)
        m = malloc(sizeof *m);
    REQUIRE(m != NULL);
    const char *text = (const char *)data;
    veh_def def;
    vfile_info info;
    shl_err e;
    shl_err_clear(&e);
    shl_code rc = vfile_parse(text, size, &def, &info, &e);
    if (rc == SHL_OK)
        rc = veh_model_init(m, &def, &e);
    if (rc == SHL_OK) {
        REQUIRE(info.n_marked <= info.n_params);
        ctl_autopilot_def ap;
        rc = vfile_parse_autopilot(text, size, &m->def, &ap, &e);
        if (rc == SHL_ENOTFOUND)
            rc = SHL_OK;
    }
    if (rc != SHL_OK)
        require_error(&e, rc);
    return 0;
}

/* ---- fuzzy rule files ------------------------------------------------------------------ */

int fuzz_fuzzy(const uint8_t *data, size_t size)
{
    static fz_system *s; /* about 60 kB (fuzzy.h) */
    if (!s)
        s = malloc(sizeof *s);
    REQUIRE(s != NULL);
    shl_err e;
    shl_err_clear(&e);
    shl_code rc = fz_parse((const char *)data, size, s, &e);
    if (rc != SHL_OK) {
        require_error(&e, rc);
        return 0;
    }
    REQUIRE(s->n_inputs >= 1 && s->n_inputs <= FZ_MAX_INPUTS);
    REQUIRE(s->n_outputs >= 1 && s->n_outputs <= FZ_MAX_OUTPUTS);
    /* each input at the low end, the middle and the high end of its universe, and
     * beyond both (clamped): every output finite and inside its universe */
    static const double at[] = {-0.5, 0.0, 0.5, 1.0, 1.5};
    for (size_t k = 0; k < sizeof at / sizeof at[0]; k++) {
        double in[FZ_MAX_INPUTS], out[FZ_MAX_OUTPUTS];
        for (int i = 0; i < s->n_inputs; i++)
            in[i] = s->in[i].lo + at[k] * (s->in[i].hi - s->in[i].lo);
        fz_eval(s, in, out);
        for (int o = 0; o < s->n_outputs; o++)
            REQUIRE(isfinite(out[o]) && out[o] >= s->out[o].lo - 1e-9 * fabs(s->out[o].lo) - 1e-9 &&
                    out[o] <= s->out[o].hi + 1e-9 * fabs(s->out[o].hi) + 1e-9);
    }
    return 0;
}

/* ---- trial logs --------------------------------------------------------------------------- */

/* The bad logs the identification refuses reach it through tlog_parse: a log that
 * parses goes on to the yaw fit (t, delta_r and r or psi) and the tow-test fit (u,
 * force) when it has their columns, as `shoal identify` and POST /api/identify do. */
static void fit_log(const tlog *l)
{
    const double *t = tlog_column(l, "t"), *dr = tlog_column(l, "delta_r");
    const double *r = tlog_column(l, "r"), *psi = tlog_column(l, "psi");
    const double *u = tlog_column(l, "u"), *F = tlog_column(l, "force");
    size_t n = (size_t)l->n_rows;
    shl_err e;
    if (t && dr && (r || psi)) {
        idn_yaw_opts o = idn_yaw_opts_default();
        idn_yaw_fit f;
        shl_err_clear(&e);
        shl_code rc = idn_fit_yaw(t, dr, r, r ? NULL : psi, n, &o, &f, &e);
        if (rc == SHL_OK)
            REQUIRE(isfinite(f.K) && isfinite(f.T));
        else
            require_error(&e, rc);
    }
    if (u && F) {
        idn_surge_fit f;
        shl_err_clear(&e);
        shl_code rc = idn_fit_surge(u, F, n, &f, &e);
        if (rc == SHL_OK)
            REQUIRE(isfinite(f.X_u) && isfinite(f.X_uu));
        else
            require_error(&e, rc);
    }
}

int fuzz_tlog(const uint8_t *data, size_t size)
{
    /* "@MAP\n" first: the column map (--columns, ?columns=), then the log */
    const char *text = (const char *)data;
    char map[256];
    const char *mp = NULL;
    if (size && text[0] == '@') {
        const char *nl = memchr(text, '\n', size);
        size_t n = nl ? (size_t)(nl - text) : size;
        size_t m = n - 1 < sizeof map - 1 ? n - 1 : sizeof map - 1;
        memcpy(map, text + 1, m);
        map[m] = '\0';
        mp = map;
        size_t skip = nl ? n + 1 : n;
        text += skip;
        size -= skip;
    }
    tlog l;
    shl_err e;
    shl_err_clear(&e);
    shl_code rc = tlog_parse(text, size, mp, &l, &e);
    if (rc != SHL_OK) {
        require_error(&e, rc); /* and l holds nothing to free: a leak here is a finding */
        return 0;
    }
    REQUIRE(l.n_cols >= 1 && l.n_cols <= TLOG_MAX_COLUMNS && l.n_rows >= 0);
    for (int c = 0; c < l.n_cols; c++) {
        REQUIRE(memchr(l.name[c], '\0', sizeof l.name[c]) != NULL);
        REQUIRE(l.n_rows == 0 || l.col[c] != NULL);
        /* a column the map shadowed is hidden (no name); the others are found by name */
        REQUIRE(!l.name[c][0] || tlog_column(&l, l.name[c]) == l.col[c]);
    }
    fit_log(&l);
    tlog_free(&l);
    return 0;
}

/* The MAVLink decoder as the UDP listener runs it: frame after frame over the datagram,
 * with no key and with one; every frame it takes is unpacked as its message, and a v2
 * frame re-encoded from its payload decodes to the same payload (truncation undone). */
static void mavlink_pass(const uint8_t *data, size_t size, const uint8_t *key)
{
    size_t at = 0, used;
    int guard = 0;
    while (at < size) {
        mav_frame f;
        mav_status s = mav_decode(data + at, size - at, key, &f, &used);
        REQUIRE(used >= 1 && used <= size - at);
        REQUIRE(++guard <= (int)size);
        at += used;
        if (s != MAV_OK)
            continue;
        uint8_t crc, len, min;
        REQUIRE(mav_message_info(f.msgid, &crc, &len, &min) && f.len <= len);
        union {
            mav_heartbeat hb; mav_sys_status ss; mav_gps_raw_int gps; mav_scaled_pressure sp; mav_attitude att;
            mav_global_position_int gpi; mav_vfr_hud hud; mav_distance_sensor ds; mav_battery_status bs;
            mav_statustext st; mav_mission_count mc; mav_mission_request mr; mav_mission_item_int mi; mav_mission_ack ma;
        } u;
        switch (f.msgid) {
        case MAV_MSG_HEARTBEAT: mav_unpack_heartbeat(&f, &u.hb); break;
        case MAV_MSG_SYS_STATUS: mav_unpack_sys_status(&f, &u.ss); break;
        case MAV_MSG_GPS_RAW_INT: mav_unpack_gps_raw_int(&f, &u.gps); break;
        case MAV_MSG_SCALED_PRESSURE: case MAV_MSG_SCALED_PRESSURE2: mav_unpack_scaled_pressure(&f, &u.sp); break;
        case MAV_MSG_ATTITUDE: mav_unpack_attitude(&f, &u.att); break;
        case MAV_MSG_GLOBAL_POSITION_INT: mav_unpack_global_position_int(&f, &u.gpi); break;
        case MAV_MSG_VFR_HUD: mav_unpack_vfr_hud(&f, &u.hud); break;
        case MAV_MSG_DISTANCE_SENSOR: mav_unpack_distance_sensor(&f, &u.ds); break;
        case MAV_MSG_BATTERY_STATUS: mav_unpack_battery_status(&f, &u.bs); break;
        case MAV_MSG_STATUSTEXT: mav_unpack_statustext(&f, &u.st); REQUIRE(strlen(u.st.text) <= 50); break;
        case MAV_MSG_MISSION_COUNT: mav_unpack_mission_count(&f, &u.mc); break;
        case MAV_MSG_MISSION_REQUEST: case MAV_MSG_MISSION_REQUEST_INT: mav_unpack_mission_request(&f, &u.mr); break;
        case MAV_MSG_MISSION_ITEM_INT: mav_unpack_mission_item_int(&f, &u.mi); break;
        case MAV_MSG_MISSION_ACK: mav_unpack_mission_ack(&f, &u.ma); break;
        default: break;
        }
        uint8_t out[MAV_MAX_FRAME];
        size_t n = mav_encode(out, f.seq, f.sysid, f.compid, f.msgid, f.payload, len, NULL);
        REQUIRE(n > 0);
        mav_frame g;
        REQUIRE(mav_decode(out, n, NULL, &g, &used) == MAV_OK && used == n);
        REQUIRE(g.msgid == f.msgid && !memcmp(g.payload, f.payload, len));
    }
}

/* Rewrites the checksum of every frame-shaped run of bytes whose message is known, so
 * that mutations get past the CRC to the lengths, flags, signatures and payloads (as
 * fuzz_nmea fixes up NMEA checksums). Returns how many it fixed. */
static int fix_mavlink_crcs(uint8_t *b, size_t n)
{
    int fixed = 0;
    size_t at = 0;
    while (at + 8 <= n) {
        int v2 = b[at] == MAV_MAGIC_V2;
        if (!v2 && b[at] != MAV_MAGIC_V1) {
            at++;
            continue;
        }
        size_t hdr = v2 ? 10 : 6, len = b[at + 1];
        uint32_t id = v2 ? (uint32_t)b[at + 7] | (uint32_t)b[at + 8] << 8 | (uint32_t)b[at + 9] << 16 : b[at + 5];
        uint8_t extra;
        if (at + hdr + len + 2 > n || !mav_message_info(id, &extra, NULL, NULL)) {
            at++;
            continue;
        }
        uint16_t crc = mav_crc(mav_crc(0xFFFF, b + at + 1, hdr - 1 + len), &extra, 1);
        b[at + hdr + len] = (uint8_t)crc;
        b[at + hdr + len + 1] = (uint8_t)(crc >> 8);
        fixed++;
        at += hdr + len + 2 + (v2 && (b[at + 2] & MAV_IFLAG_SIGNED) ? MAV_SIGNATURE_LEN : 0);
    }
    return fixed;
}

int fuzz_mavlink(const uint8_t *data, size_t size)
{
    static const uint8_t key[32] = {7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7,
                                    7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7};
    mavlink_pass(data, size, NULL);
    mavlink_pass(data, size, key);
    uint8_t *fixed = malloc(size ? size : 1);
    REQUIRE(fixed != NULL);
    if (size)
        memcpy(fixed, data, size);
    if (fix_mavlink_crcs(fixed, size))
        mavlink_pass(fixed, size, NULL);
    free(fixed);
    return 0;
}

const fuzz_target fuzz_targets[] = {
    {"mission", fuzz_mission}, {"geojson", fuzz_geojson}, {"nmea", fuzz_nmea},
    {"relay_json", fuzz_relay_json}, {"vfile", fuzz_vfile}, {"fuzzy", fuzz_fuzzy},
    {"tlog", fuzz_tlog}, {"mavlink", fuzz_mavlink},
};
const int fuzz_n_targets = (int)(sizeof fuzz_targets / sizeof fuzz_targets[0]);
