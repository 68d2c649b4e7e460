/* SPDX-License-Identifier: MIT
 * mavlink.c — the MAVLink v1/v2 codec of mavlink.h: one table of the messages shoald
 * knows (id, CRC_EXTRA, full and base payload length, from common.xml/minimal.xml),
 * framing and checking, signing with auth.c's SHA-256, and the payloads read and written
 * field by field at the offsets the wire order gives (fields sorted by type size, largest
 * first, extensions after; mavlink.io serialization guide). Byte access is explicit
 * little-endian, so the code does not depend on the host's order or alignment. */
#include "mavlink.h"

#include <string.h>

#include "auth.h"

typedef struct msg_info {
    uint32_t id;
    uint8_t crc_extra, len, min_len;
} msg_info;

/* CRC_EXTRA and lengths computed from the definitions (mavlink.h); the tests compare
 * each CRC_EXTRA with mavlink-mappings'. */
static const msg_info MESSAGES[] = {
    {MAV_MSG_HEARTBEAT, 50, 9, 9},
    {MAV_MSG_SYS_STATUS, 124, 43, 31},
    {MAV_MSG_GPS_RAW_INT, 24, 52, 30},
    {MAV_MSG_SCALED_PRESSURE, 115, 16, 14},
    {MAV_MSG_ATTITUDE, 39, 28, 28},
    {MAV_MSG_GLOBAL_POSITION_INT, 104, 28, 28},
    {MAV_MSG_MISSION_REQUEST, 230, 5, 4},
    {MAV_MSG_MISSION_COUNT, 221, 9, 4},
    {MAV_MSG_MISSION_CLEAR_ALL, 232, 3, 2},
    {MAV_MSG_MISSION_ACK, 153, 8, 3},
    {MAV_MSG_MISSION_REQUEST_INT, 196, 5, 4},
    {MAV_MSG_MISSION_ITEM_INT, 38, 38, 37},
    {MAV_MSG_VFR_HUD, 20, 20, 20},
    {MAV_MSG_DISTANCE_SENSOR, 85, 39, 14},
    {MAV_MSG_SCALED_PRESSURE2, 195, 16, 14},
    {MAV_MSG_BATTERY_STATUS, 154, 54, 36},
    {MAV_MSG_STATUSTEXT, 83, 54, 51},
};
#define N_MESSAGES (sizeof MESSAGES / sizeof MESSAGES[0])

static const msg_info *find(uint32_t id)
{
    for (size_t i = 0; i < N_MESSAGES; i++)
        if (MESSAGES[i].id == id)
            return &MESSAGES[i];
    return NULL;
}

int mav_message_info(uint32_t msgid, uint8_t *crc_extra, uint8_t *len, uint8_t *min_len)
{
    const msg_info *m = find(msgid);
    if (!m)
        return 0;
    if (crc_extra)
        *crc_extra = m->crc_extra;
    if (len)
        *len = m->len;
    if (min_len)
        *min_len = m->min_len;
    return 1;
}

const char *mav_status_name(mav_status s)
{
    static const char *const names[] = {"ok", "truncated", "magic", "flags", "unknown_message", "crc", "length",
                                        "unsigned", "signature"};
    return (unsigned)s < sizeof names / sizeof names[0] ? names[s] : "other";
}

/* X.25 / MCRF4XX, byte-wise as the serialization guide gives it. */
uint16_t mav_crc(uint16_t crc, const void *data, size_t n)
{
    const uint8_t *p = data;
    for (size_t i = 0; i < n; i++) {
        uint8_t t = (uint8_t)(p[i] ^ (crc & 0xff));
        t ^= (uint8_t)(t << 4);
        crc = (uint16_t)((crc >> 8) ^ ((uint16_t)t << 8) ^ ((uint16_t)t << 3) ^ (t >> 4));
    }
    return crc;
}

/* The 48-bit signature of frame bytes [0 .. n) (header to crc) with link id and stamp. */
static void signature(const uint8_t key[32], const uint8_t *frame, size_t n, uint8_t link, uint64_t ts, uint8_t out[6])
{
    uint8_t buf[32 + MAV_MAX_FRAME];
    memcpy(buf, key, 32);
    memcpy(buf + 32, frame, n);
    size_t k = 32 + n;
    buf[k++] = link;
    for (int i = 0; i < 6; i++)
        buf[k++] = (uint8_t)(ts >> (8 * i));
    uint8_t h[32];
    auth_sha256(buf, k, h);
    memcpy(out, h, 6);
}

mav_status mav_decode(const uint8_t *b, size_t n, const uint8_t *key, mav_frame *f, size_t *used)
{
    *used = n;
    if (n < 1)
        return MAV_E_SHORT;
    if (b[0] != MAV_MAGIC_V1 && b[0] != MAV_MAGIC_V2) {
        *used = 1;
        return MAV_E_MAGIC;
    }
    memset(f, 0, sizeof *f);
    size_t hdr, total;
    uint8_t len = n > 1 ? b[1] : 0;
    if (b[0] == MAV_MAGIC_V1) {
        hdr = 6;
        total = hdr + len + 2;
        if (n < total)
            return MAV_E_SHORT;
        f->version = 1;
        f->seq = b[2], f->sysid = b[3], f->compid = b[4], f->msgid = b[5];
    } else {
        hdr = 10;
        if (n < hdr)
            return MAV_E_SHORT;
        total = hdr + len + 2 + ((b[2] & MAV_IFLAG_SIGNED) ? MAV_SIGNATURE_LEN : 0);
        if (n < total)
            return MAV_E_SHORT;
        f->version = 2;
        f->seq = b[4], f->sysid = b[5], f->compid = b[6];
        f->msgid = (uint32_t)b[7] | (uint32_t)b[8] << 8 | (uint32_t)b[9] << 16;
        f->is_signed = (b[2] & MAV_IFLAG_SIGNED) != 0;
    }
    *used = total;
    if (b[0] == MAV_MAGIC_V2 && (b[2] & ~MAV_IFLAG_SIGNED))
        return MAV_E_FLAGS;
    const msg_info *m = find(f->msgid);
    if (!m)
        return MAV_E_UNKNOWN;
    uint16_t crc = mav_crc(0xFFFF, b + 1, hdr - 1 + len);
    crc = mav_crc(crc, &m->crc_extra, 1);
    uint16_t got = (uint16_t)(b[hdr + len] | b[hdr + len + 1] << 8);
    if (crc != got)
        return MAV_E_CRC;
    /* v1 carries the base fields whole; v2 may truncate, never exceed */
    if (len > m->len || (f->version == 1 && len != m->min_len) || (f->version == 2 && len == 0))
        return MAV_E_LENGTH;
    if (key) {
        if (!f->is_signed)
            return MAV_E_UNSIGNED;
        const uint8_t *s = b + hdr + len + 2;
        uint8_t want[6];
        uint64_t ts = 0;
        for (int i = 0; i < 6; i++)
            ts |= (uint64_t)s[1 + i] << (8 * i);
        signature(key, b, hdr + len + 2, s[0], ts, want);
        if (memcmp(want, s + 7, 6) != 0)
            return MAV_E_SIGNATURE;
    }
    if (f->is_signed) {
        const uint8_t *s = b + hdr + len + 2;
        f->link_id = s[0];
        for (int i = 0; i < 6; i++)
            f->timestamp |= (uint64_t)s[1 + i] << (8 * i);
    }
    f->len = len;
    memcpy(f->payload, b + hdr, len); /* the rest stays zero: the truncated tail */
    return MAV_OK;
}

size_t mav_encode(uint8_t out[MAV_MAX_FRAME], uint8_t seq, uint8_t sysid, uint8_t compid, uint32_t msgid,
                  const uint8_t *payload, size_t len, const mav_signer *s)
{
    const msg_info *m = find(msgid);
    if (!m || len > m->len)
        return 0;
    while (len > 1 && payload[len - 1] == 0)
        len--;
    out[0] = MAV_MAGIC_V2;
    out[1] = (uint8_t)len;
    out[2] = s ? MAV_IFLAG_SIGNED : 0;
    out[3] = 0;
    out[4] = seq, out[5] = sysid, out[6] = compid;
    out[7] = (uint8_t)msgid, out[8] = (uint8_t)(msgid >> 8), out[9] = (uint8_t)(msgid >> 16);
    if (len)
        memcpy(out + 10, payload, len);
    else
        out[10] = 0, len = 1, out[1] = 1; /* at least one byte, even of a zero payload */
    uint16_t crc = mav_crc(0xFFFF, out + 1, 9 + len);
    crc = mav_crc(crc, &m->crc_extra, 1);
    out[10 + len] = (uint8_t)crc, out[11 + len] = (uint8_t)(crc >> 8);
    size_t n = 12 + len;
    if (!s)
        return n;
    uint8_t *sg = out + n;
    sg[0] = s->link_id;
    for (int i = 0; i < 6; i++)
        sg[1 + i] = (uint8_t)(s->timestamp >> (8 * i));
    signature(s->key, out, n, s->link_id, s->timestamp, sg + 7);
    return n + MAV_SIGNATURE_LEN;
}

size_t mav_encode_v1(uint8_t out[MAV_MAX_FRAME], uint8_t seq, uint8_t sysid, uint8_t compid, uint32_t msgid,
                     const uint8_t *payload, size_t len)
{
    const msg_info *m = find(msgid);
    if (!m || msgid > 255 || len > m->min_len)
        return 0;
    out[0] = MAV_MAGIC_V1;
    out[1] = m->min_len;
    out[2] = seq, out[3] = sysid, out[4] = compid, out[5] = (uint8_t)msgid;
    memset(out + 6, 0, m->min_len);
    memcpy(out + 6, payload, len);
    uint16_t crc = mav_crc(0xFFFF, out + 1, 5 + (size_t)m->min_len);
    crc = mav_crc(crc, &m->crc_extra, 1);
    out[6 + m->min_len] = (uint8_t)crc, out[7 + m->min_len] = (uint8_t)(crc >> 8);
    return 8 + (size_t)m->min_len;
}

/* ---- little-endian fields ------------------------------------------------------------ */

static uint16_t u16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }
static uint32_t u32(const uint8_t *p) { return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24; }
static uint64_t u64(const uint8_t *p) { return (uint64_t)u32(p) | (uint64_t)u32(p + 4) << 32; }
static int16_t i16(const uint8_t *p) { return (int16_t)u16(p); }
static int32_t i32(const uint8_t *p) { return (int32_t)u32(p); }
static float f32(const uint8_t *p)
{
    uint32_t v = u32(p);
    float f;
    memcpy(&f, &v, 4); /* IEEE 754 binary32 on the wire, as C11 Annex F floats are */
    return f;
}
static void put16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8); }
static void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}
static void putf(uint8_t *p, float f)
{
    uint32_t v;
    memcpy(&v, &f, 4);
    put32(p, v);
}

void mav_unpack_heartbeat(const mav_frame *f, mav_heartbeat *m)
{
    const uint8_t *p = f->payload;
    m->custom_mode = u32(p);
    m->type = p[4], m->autopilot = p[5], m->base_mode = p[6], m->system_status = p[7], m->mavlink_version = p[8];
}

void mav_unpack_sys_status(const mav_frame *f, mav_sys_status *m)
{
    const uint8_t *p = f->payload;
    m->load = u16(p + 12), m->voltage_battery = u16(p + 14), m->current_battery = i16(p + 16);
    m->drop_rate_comm = u16(p + 18), m->battery_remaining = (int8_t)p[30];
}

void mav_unpack_gps_raw_int(const mav_frame *f, mav_gps_raw_int *m)
{
    const uint8_t *p = f->payload;
    m->time_usec = u64(p), m->lat = i32(p + 8), m->lon = i32(p + 12), m->alt = i32(p + 16);
    m->eph = u16(p + 20), m->epv = u16(p + 22), m->vel = u16(p + 24), m->cog = u16(p + 26);
    m->fix_type = p[28], m->satellites_visible = p[29];
}

void mav_unpack_scaled_pressure(const mav_frame *f, mav_scaled_pressure *m)
{
    const uint8_t *p = f->payload;
    m->time_boot_ms = u32(p), m->press_abs = f32(p + 4), m->press_diff = f32(p + 8), m->temperature = i16(p + 12);
}

void mav_unpack_attitude(const mav_frame *f, mav_attitude *m)
{
    const uint8_t *p = f->payload;
    m->time_boot_ms = u32(p), m->roll = f32(p + 4), m->pitch = f32(p + 8), m->yaw = f32(p + 12);
    m->rollspeed = f32(p + 16), m->pitchspeed = f32(p + 20), m->yawspeed = f32(p + 24);
}

void mav_unpack_global_position_int(const mav_frame *f, mav_global_position_int *m)
{
    const uint8_t *p = f->payload;
    m->time_boot_ms = u32(p), m->lat = i32(p + 4), m->lon = i32(p + 8), m->alt = i32(p + 12);
    m->relative_alt = i32(p + 16), m->vx = i16(p + 20), m->vy = i16(p + 22), m->vz = i16(p + 24), m->hdg = u16(p + 26);
}

void mav_unpack_vfr_hud(const mav_frame *f, mav_vfr_hud *m)
{
    const uint8_t *p = f->payload;
    m->airspeed = f32(p), m->groundspeed = f32(p + 4), m->alt = f32(p + 8), m->climb = f32(p + 12);
    m->heading = i16(p + 16), m->throttle = u16(p + 18);
}

void mav_unpack_distance_sensor(const mav_frame *f, mav_distance_sensor *m)
{
    const uint8_t *p = f->payload;
    m->time_boot_ms = u32(p), m->min_distance = u16(p + 4), m->max_distance = u16(p + 6);
    m->current_distance = u16(p + 8), m->type = p[10], m->id = p[11], m->orientation = p[12], m->covariance = p[13];
}

void mav_unpack_battery_status(const mav_frame *f, mav_battery_status *m)
{
    const uint8_t *p = f->payload;
    m->current_consumed = i32(p), m->energy_consumed = i32(p + 4), m->temperature = i16(p + 8);
    for (int i = 0; i < 10; i++)
        m->voltages[i] = u16(p + 10 + 2 * i);
    m->current_battery = i16(p + 30), m->id = p[32], m->battery_function = p[33], m->type = p[34];
    m->battery_remaining = (int8_t)p[35];
}

void mav_unpack_statustext(const mav_frame *f, mav_statustext *m)
{
    m->severity = f->payload[0];
    memcpy(m->text, f->payload + 1, 50);
    m->text[50] = '\0';
}

void mav_unpack_mission_count(const mav_frame *f, mav_mission_count *m)
{
    const uint8_t *p = f->payload;
    m->count = u16(p), m->target_system = p[2], m->target_component = p[3], m->mission_type = p[4];
}

void mav_unpack_mission_request(const mav_frame *f, mav_mission_request *m)
{
    const uint8_t *p = f->payload;
    m->seq = u16(p), m->target_system = p[2], m->target_component = p[3], m->mission_type = p[4];
}

void mav_unpack_mission_item_int(const mav_frame *f, mav_mission_item_int *m)
{
    const uint8_t *p = f->payload;
    m->param1 = f32(p), m->param2 = f32(p + 4), m->param3 = f32(p + 8), m->param4 = f32(p + 12);
    m->x = i32(p + 16), m->y = i32(p + 20), m->z = f32(p + 24), m->seq = u16(p + 28), m->command = u16(p + 30);
    m->target_system = p[32], m->target_component = p[33], m->frame = p[34], m->current = p[35];
    m->autocontinue = p[36], m->mission_type = p[37];
}

void mav_unpack_mission_ack(const mav_frame *f, mav_mission_ack *m)
{
    const uint8_t *p = f->payload;
    m->target_system = p[0], m->target_component = p[1], m->type = p[2], m->mission_type = p[3];
}

size_t mav_pack_heartbeat(uint8_t *p, const mav_heartbeat *m)
{
    put32(p, m->custom_mode);
    p[4] = m->type, p[5] = m->autopilot, p[6] = m->base_mode, p[7] = m->system_status, p[8] = m->mavlink_version;
    return 9;
}

size_t mav_pack_global_position_int(uint8_t *p, const mav_global_position_int *m)
{
    put32(p, m->time_boot_ms), put32(p + 4, (uint32_t)m->lat), put32(p + 8, (uint32_t)m->lon);
    put32(p + 12, (uint32_t)m->alt), put32(p + 16, (uint32_t)m->relative_alt);
    put16(p + 20, (uint16_t)m->vx), put16(p + 22, (uint16_t)m->vy), put16(p + 24, (uint16_t)m->vz), put16(p + 26, m->hdg);
    return 28;
}

size_t mav_pack_mission_count(uint8_t *p, const mav_mission_count *m)
{
    memset(p, 0, 9);
    put16(p, m->count);
    p[2] = m->target_system, p[3] = m->target_component, p[4] = m->mission_type;
    return 9;
}

size_t mav_pack_mission_request(uint8_t *p, const mav_mission_request *m)
{
    put16(p, m->seq);
    p[2] = m->target_system, p[3] = m->target_component, p[4] = m->mission_type;
    return 5;
}

size_t mav_pack_mission_item_int(uint8_t *p, const mav_mission_item_int *m)
{
    putf(p, m->param1), putf(p + 4, m->param2), putf(p + 8, m->param3), putf(p + 12, m->param4);
    put32(p + 16, (uint32_t)m->x), put32(p + 20, (uint32_t)m->y), putf(p + 24, m->z);
    put16(p + 28, m->seq), put16(p + 30, m->command);
    p[32] = m->target_system, p[33] = m->target_component, p[34] = m->frame, p[35] = m->current;
    p[36] = m->autocontinue, p[37] = m->mission_type;
    return 38;
}

size_t mav_pack_mission_ack(uint8_t *p, const mav_mission_ack *m)
{
    memset(p, 0, 8);
    p[0] = m->target_system, p[1] = m->target_component, p[2] = m->type, p[3] = m->mission_type;
    return 8;
}

const char *mav_mission_result_name(unsigned type)
{
    static const char *const names[] = {
        "MAV_MISSION_ACCEPTED", "MAV_MISSION_ERROR", "MAV_MISSION_UNSUPPORTED_FRAME", "MAV_MISSION_UNSUPPORTED",
        "MAV_MISSION_NO_SPACE", "MAV_MISSION_INVALID", "MAV_MISSION_INVALID_PARAM1", "MAV_MISSION_INVALID_PARAM2",
        "MAV_MISSION_INVALID_PARAM3", "MAV_MISSION_INVALID_PARAM4", "MAV_MISSION_INVALID_PARAM5_X",
        "MAV_MISSION_INVALID_PARAM6_Y", "MAV_MISSION_INVALID_PARAM7", "MAV_MISSION_INVALID_SEQUENCE",
        "MAV_MISSION_DENIED", "MAV_MISSION_OPERATION_CANCELLED"};
    return type < sizeof names / sizeof names[0] ? names[type] : "unknown";
}

const char *mav_ardusub_mode_name(uint32_t mode)
{
    switch (mode) {
    case 0: return "STABILIZE";
    case 1: return "ACRO";
    case 2: return "ALT_HOLD";
    case 3: return "AUTO";
    case 4: return "GUIDED";
    case 7: return "CIRCLE";
    case 9: return "SURFACE";
    case 16: return "POSHOLD";
    case 19: return "MANUAL";
    case 20: return "MOTOR_DETECT";
    case 21: return "SURFTRAK";
    default: return NULL;
    }
}
