/* SPDX-License-Identifier: MIT
 * mavlink.h — the MAVLink frame codec shoald speaks with real vehicles (issue 20): framing
 * of v1 and v2 frames, the checksum, v2 message signing, and the payloads of the few
 * messages shoald reads and sends. Pure: no I/O, no state between calls, no allocation;
 * the sockets are listen.h's.
 *
 * Sources (the published protocol, not another implementation's code):
 *  - framing and checksum: mavlink.io/en/guide/serialization.html — v1 frame
 *    0xFE len seq sysid compid msgid payload crc; v2 frame 0xFD len incompat compat seq
 *    sysid compid msgid(3 bytes, LE) payload crc [signature 13 bytes]; the checksum is
 *    CRC-16/MCRF4XX (X.25: poly 0x1021 reflected, init 0xFFFF, no final XOR) over every
 *    byte after the magic through the payload, then the message's CRC_EXTRA; v2 senders
 *    drop trailing zero bytes of the payload and receivers fill them back with zeros;
 *    fields are little-endian, ordered by type size (largest first), extensions after.
 *  - signing: mavlink.io/en/guide/message_signing.html — incompat flag 0x01; 13 bytes
 *    link id (1), timestamp (6, LE, units of 10 µs since 2015-01-01T00:00:00Z) and
 *    signature = the first 6 bytes of SHA-256(secret key (32) ‖ header (10, with the
 *    magic) ‖ payload ‖ crc (2) ‖ link id ‖ timestamp).
 *  - messages: message_definitions/v1.0/common.xml and minimal.xml of the mavlink/mavlink
 *    repository; CRC_EXTRA computed from those definitions (the name and each base
 *    field's type and name, as serialization.html says) and checked in the tests against
 *    the npm package mavlink-mappings, an independent generation.
 *
 * Receiving: mav_decode reads one frame at the start of a buffer and says how many bytes
 * it took, so a datagram holding several frames is read in a loop. A frame of a message
 * not in the table cannot have its checksum verified (CRC_EXTRA unknown) and is reported
 * as MAV_E_UNKNOWN, as the protocol prescribes (drop it). Replay protection of signed
 * frames (a timestamp not newer than the link's last) needs state: the caller's.
 *
 * Ownership: every buffer is the caller's. Thread-safe. */
#ifndef SHOAL_SERVER_MAVLINK_H
#define SHOAL_SERVER_MAVLINK_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define MAV_MAGIC_V1 0xFE
#define MAV_MAGIC_V2 0xFD
#define MAV_MAX_PAYLOAD 255
#define MAV_SIGNATURE_LEN 13
#define MAV_MAX_FRAME (10 + MAV_MAX_PAYLOAD + 2 + MAV_SIGNATURE_LEN) /* 280 bytes */
#define MAV_IFLAG_SIGNED 0x01
#define MAV_SIGN_EPOCH_UNIX 1420070400.0 /* 2015-01-01T00:00:00Z */

/* Message ids (common.xml). */
enum {
    MAV_MSG_HEARTBEAT = 0,
    MAV_MSG_SYS_STATUS = 1,
    MAV_MSG_GPS_RAW_INT = 24,
    MAV_MSG_SCALED_PRESSURE = 29,
    MAV_MSG_ATTITUDE = 30,
    MAV_MSG_GLOBAL_POSITION_INT = 33,
    MAV_MSG_MISSION_REQUEST = 40,
    MAV_MSG_MISSION_COUNT = 44,
    MAV_MSG_MISSION_CLEAR_ALL = 45,
    MAV_MSG_MISSION_ACK = 47,
    MAV_MSG_MISSION_REQUEST_INT = 51,
    MAV_MSG_MISSION_ITEM_INT = 73,
    MAV_MSG_VFR_HUD = 74,
    MAV_MSG_DISTANCE_SENSOR = 132,
    MAV_MSG_SCALED_PRESSURE2 = 137,
    MAV_MSG_BATTERY_STATUS = 147,
    MAV_MSG_STATUSTEXT = 253
};

/* Enumerations used here (common.xml). */
enum {
    MAV_MISSION_TYPE_MISSION = 0,
    MAV_MISSION_TYPE_FENCE = 1,
    MAV_MISSION_ACCEPTED = 0,
    MAV_FRAME_GLOBAL = 0,
    MAV_FRAME_GLOBAL_RELATIVE_ALT = 3,
    MAV_FRAME_GLOBAL_INT = 5,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6,
    MAV_CMD_NAV_WAYPOINT = 16,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002,
    MAV_MODE_FLAG_SAFETY_ARMED = 0x80,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 0x01,
    MAV_AUTOPILOT_ARDUPILOTMEGA = 3,
    MAV_TYPE_GCS = 6,
    MAV_TYPE_SUBMARINE = 12
};

typedef enum mav_status {
    MAV_OK = 0,
    MAV_E_SHORT,    /* the buffer ends inside the frame (truncated) */
    MAV_E_MAGIC,    /* the first byte is no magic: skip one byte (used = 1) and look again */
    MAV_E_FLAGS,    /* a v2 incompatibility flag other than signing: cannot be read */
    MAV_E_UNKNOWN,  /* a message id not in the table: its checksum cannot be checked */
    MAV_E_CRC,      /* checksum mismatch */
    MAV_E_LENGTH,   /* a payload longer than its message (or a v1 one shorter) */
    MAV_E_UNSIGNED, /* a key is required and the frame is not signed (or is v1) */
    MAV_E_SIGNATURE /* the signature does not match the key */
} mav_status;

/** A name for a status ("crc", "truncated", …), for metrics labels and logs. */
const char *mav_status_name(mav_status s);

/** One decoded frame. payload holds the message's full length: bytes a v2 sender
 *  truncated are zeros, as the receiver must restore them. */
typedef struct mav_frame {
    int version; /* 1 or 2 */
    uint8_t seq, sysid, compid;
    uint32_t msgid;
    uint8_t len;  /* payload bytes on the wire */
    uint8_t payload[MAV_MAX_PAYLOAD];
    bool is_signed;
    uint8_t link_id;
    uint64_t timestamp; /* signed frames: 10 µs units since MAV_SIGN_EPOCH_UNIX */
} mav_frame;

/** CRC-16/MCRF4XX of n bytes continued from crc (start with 0xFFFF). */
uint16_t mav_crc(uint16_t crc, const void *data, size_t n);

/** The CRC_EXTRA of message id, and its full payload length (base fields and
 *  extensions) and base length (v1's); 0 when the message is not in the table. */
int mav_message_info(uint32_t msgid, uint8_t *crc_extra, uint8_t *len, uint8_t *min_len);

/** Reads one frame at buf[0 .. n). *used gets the bytes it spans (on MAV_E_MAGIC 1; on
 *  MAV_E_SHORT n; otherwise the whole frame, so the caller goes on after it). key: the
 *  32-byte secret when signing is required (then unsigned and v1 frames are refused),
 *  NULL to accept any frame (a signature is then not checked). */
mav_status mav_decode(const uint8_t *buf, size_t n, const uint8_t *key, mav_frame *f, size_t *used);

/** Signing of an outgoing frame: the key, the link and the timestamp (10 µs units since
 *  MAV_SIGN_EPOCH_UNIX; the caller keeps it increasing). */
typedef struct mav_signer {
    uint8_t key[32];
    uint8_t link_id;
    uint64_t timestamp;
} mav_signer;

/** A v2 frame of msgid with payload[0 .. len) (len up to the message's length; trailing
 *  zeros are dropped, at least one byte kept) into out, signed when s is not NULL.
 *  Returns its size, 0 for a message not in the table or a len over its length. */
size_t mav_encode(uint8_t out[MAV_MAX_FRAME], uint8_t seq, uint8_t sysid, uint8_t compid, uint32_t msgid,
                  const uint8_t *payload, size_t len, const mav_signer *s);

/** The same as a v1 frame (no signing, no truncation; msgid < 256). */
size_t mav_encode_v1(uint8_t out[MAV_MAX_FRAME], uint8_t seq, uint8_t sysid, uint8_t compid, uint32_t msgid,
                     const uint8_t *payload, size_t len);

/* ---- payloads ----------------------------------------------------------------------- */
/* Each unpack reads a mav_frame's payload (full length); each pack writes the payload of
 * its message into p (at least MAV_MAX_PAYLOAD bytes) and returns its full length. Units
 * as common.xml: degE7, mm, cm/s, cdeg, rad, hPa, mV, cA, cm, %. */

typedef struct mav_heartbeat {
    uint32_t custom_mode;
    uint8_t type, autopilot, base_mode, system_status, mavlink_version;
} mav_heartbeat;

typedef struct mav_sys_status {
    uint16_t load, voltage_battery, drop_rate_comm;
    int16_t current_battery;
    int8_t battery_remaining;
} mav_sys_status;

typedef struct mav_gps_raw_int {
    uint64_t time_usec;
    int32_t lat, lon, alt;
    uint16_t eph, epv, vel, cog;
    uint8_t fix_type, satellites_visible;
} mav_gps_raw_int;

typedef struct mav_scaled_pressure {
    uint32_t time_boot_ms;
    float press_abs, press_diff; /* hPa */
    int16_t temperature;         /* cdegC */
} mav_scaled_pressure;

typedef struct mav_attitude {
    uint32_t time_boot_ms;
    float roll, pitch, yaw, rollspeed, pitchspeed, yawspeed;
} mav_attitude;

typedef struct mav_global_position_int {
    uint32_t time_boot_ms;
    int32_t lat, lon, alt, relative_alt;
    int16_t vx, vy, vz;
    uint16_t hdg;
} mav_global_position_int;

typedef struct mav_vfr_hud {
    float airspeed, groundspeed, alt, climb;
    int16_t heading;
    uint16_t throttle;
} mav_vfr_hud;

typedef struct mav_distance_sensor {
    uint32_t time_boot_ms;
    uint16_t min_distance, max_distance, current_distance; /* cm */
    uint8_t type, id, orientation, covariance;
} mav_distance_sensor;

typedef struct mav_battery_status {
    int32_t current_consumed, energy_consumed;
    int16_t temperature, current_battery;
    uint16_t voltages[10];
    uint8_t id, battery_function, type;
    int8_t battery_remaining;
} mav_battery_status;

typedef struct mav_statustext {
    uint8_t severity;
    char text[51]; /* NUL-terminated here; 50 bytes on the wire, NUL-padded */
} mav_statustext;

typedef struct mav_mission_count {
    uint16_t count;
    uint8_t target_system, target_component, mission_type;
} mav_mission_count;

typedef struct mav_mission_request { /* MISSION_REQUEST_INT and the older MISSION_REQUEST */
    uint16_t seq;
    uint8_t target_system, target_component, mission_type;
} mav_mission_request;

typedef struct mav_mission_item_int {
    float param1, param2, param3, param4;
    int32_t x, y; /* degE7 in the global frames */
    float z;
    uint16_t seq, command;
    uint8_t target_system, target_component, frame, current, autocontinue, mission_type;
} mav_mission_item_int;

typedef struct mav_mission_ack {
    uint8_t target_system, target_component, type, mission_type;
} mav_mission_ack;

void mav_unpack_heartbeat(const mav_frame *f, mav_heartbeat *m);
void mav_unpack_sys_status(const mav_frame *f, mav_sys_status *m);
void mav_unpack_gps_raw_int(const mav_frame *f, mav_gps_raw_int *m);
void mav_unpack_scaled_pressure(const mav_frame *f, mav_scaled_pressure *m); /* and SCALED_PRESSURE2 */
void mav_unpack_attitude(const mav_frame *f, mav_attitude *m);
void mav_unpack_global_position_int(const mav_frame *f, mav_global_position_int *m);
void mav_unpack_vfr_hud(const mav_frame *f, mav_vfr_hud *m);
void mav_unpack_distance_sensor(const mav_frame *f, mav_distance_sensor *m);
void mav_unpack_battery_status(const mav_frame *f, mav_battery_status *m);
void mav_unpack_statustext(const mav_frame *f, mav_statustext *m);
void mav_unpack_mission_count(const mav_frame *f, mav_mission_count *m);
void mav_unpack_mission_request(const mav_frame *f, mav_mission_request *m);
void mav_unpack_mission_item_int(const mav_frame *f, mav_mission_item_int *m);
void mav_unpack_mission_ack(const mav_frame *f, mav_mission_ack *m);

size_t mav_pack_heartbeat(uint8_t *p, const mav_heartbeat *m);
size_t mav_pack_global_position_int(uint8_t *p, const mav_global_position_int *m);
size_t mav_pack_mission_count(uint8_t *p, const mav_mission_count *m);
size_t mav_pack_mission_request(uint8_t *p, const mav_mission_request *m);
size_t mav_pack_mission_item_int(uint8_t *p, const mav_mission_item_int *m);
size_t mav_pack_mission_ack(uint8_t *p, const mav_mission_ack *m);

/** The MAV_MISSION_RESULT name of a MISSION_ACK type ("MAV_MISSION_DENIED", …;
 *  "MAV_MISSION_RESULT_<n>" style "unknown" for others). */
const char *mav_mission_result_name(unsigned type);

/** ArduSub's flight mode name of a HEARTBEAT custom_mode (ArduSub's mode numbers:
 *  STABILIZE 0, ACRO 1, ALT_HOLD 2, AUTO 3, GUIDED 4, CIRCLE 7, SURFACE 9, POSHOLD 16,
 *  MANUAL 19, MOTOR_DETECT 20, SURFTRAK 21), or NULL for another number. */
const char *mav_ardusub_mode_name(uint32_t custom_mode);

#endif
