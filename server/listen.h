/* SPDX-License-Identifier: MIT
 * listen.h — shoald's listeners for real vehicles (issue 20): MAVLink over UDP in,
 * NMEA 0183 over UDP in and over a TCP connection shoald makes out, and the MAVLink
 * mission protocol out (plans and fences uploaded to a vehicle). One thread polls every
 * socket; what it hears is stored and streamed exactly as HTTP relays are
 * (lsn_store_batch, which POST /api/relays/{name}/telemetry uses too).
 *
 * Sources: a datagram from an address outside the allow list (IPv4 CIDR blocks), over
 * the per-address rate (token bucket of `rate` datagrams a second, bursts of twice
 * that) or over LSN_MAX_DATAGRAM bytes is dropped and counted; so is a malformed one (a
 * frame that fails mav_decode, NMEA that rly_parse_nmea refuses). Nothing of it stalls
 * the thread: sockets are non-blocking and every loop is bounded.
 *
 * MAVLink → relay records. Each system id is a vehicle and its own relay, named
 * "mavlink-SYSID" or as `names` maps it ("1=bluerov,2=auv-2"). The listener keeps the
 * vehicle's latest state and stores one record (the whole state, as a relay fix) each
 * time a GLOBAL_POSITION_INT arrives (or a GPS_RAW_INT with a 3-D fix, from a vehicle
 * that sends no GLOBAL_POSITION_INT); the other messages update the state:
 *   HEARTBEAT            type → mav_type, base_mode's armed bit → armed, custom_mode →
 *                        mode (ArduSub's name when the autopilot is ArduPilot, else the
 *                        number); a change of mode or armed is an event
 *   GLOBAL_POSITION_INT  lat, lon (degE7), hdg (cdeg; 65535 unknown) → heading_deg,
 *                        √(vx²+vy²) (cm/s) → speed_mps, course from vx, vy
 *   GPS_RAW_INT          fix_type → quality, satellites_visible, eph/100 → hdop (and
 *                        lat/lon as above)
 *   ATTITUDE             roll, pitch (rad) → roll_deg, pitch_deg; yaw → heading_deg when
 *                        no GLOBAL_POSITION_INT heading is known
 *   VFR_HUD              groundspeed → speed_mps, heading → heading_deg
 *   SCALED_PRESSURE2     (the external, water-pressure sensor on ArduSub) and
 *   SCALED_PRESSURE      (only while no SCALED_PRESSURE2 has come): depth_m =
 *                        (press_abs·100 − atm_pa) / (density·g), g = 9.80665 m/s²
 *   SYS_STATUS           voltage_battery (mV) → battery_v, battery_remaining → battery_pct
 *   BATTERY_STATUS       battery 0: voltages[0] (mV; UINT16_MAX unknown) → battery_v,
 *                        battery_remaining → battery_pct
 *   DISTANCE_SENSOR      orientation 25 (MAV_SENSOR_ROTATION_PITCH_270, looking down):
 *                        current_distance (cm) → altitude_m
 *   STATUSTEXT           an event with its severity and text
 * Signing: with a key every frame must be signed with it (unsigned, v1 and badly signed
 * frames are dropped and counted), and a signed frame whose timestamp is not newer than
 * the last one of its (system, link) is a replay, dropped.
 *
 * Mission upload (mavlink.io/en/services/mission.html, "Upload a Mission to the
 * Vehicle"): MISSION_COUNT; the vehicle asks MISSION_REQUEST_INT (or the older
 * MISSION_REQUEST) seq by seq and gets MISSION_ITEM_INT; its MISSION_ACK ends the
 * transfer: MAV_MISSION_ACCEPTED or a refusal with its MAV_MISSION_RESULT. Our side
 * re-sends its last message when the vehicle says nothing for LSN_MISSION_TIMEOUT_S
 * (1.5 s, the protocol's default) and gives up after LSN_MISSION_RETRIES (5) retries.
 * The mission (MAV_MISSION_TYPE_MISSION) goes first, then, when there are keep-outs, the
 * fence (MAV_MISSION_TYPE_FENCE). One upload at a time.
 *
 * Threads: lsn_start starts the thread; lsn_upload and lsn_metrics may be called from
 * any thread. Ownership: lsn_start allocates, lsn_stop stops and frees; the db and hub
 * are borrowed and must outlive the listener. */
#ifndef SHOAL_SERVER_LISTEN_H
#define SHOAL_SERVER_LISTEN_H

#include <jansson.h>
#include <stddef.h>

#include "../db/db.h"
#include "hub.h"
#include "mavlink.h"
#include "relay.h"

#define LSN_MAX_DATAGRAM 2048      /* bytes: a MAVLink datagram holds a few frames, NMEA a few lines */
#define LSN_MISSION_TIMEOUT_S 1.5
#define LSN_MISSION_RETRIES 5
#define LSN_MAX_ITEMS 4096         /* mission items (or fence vertices) in one upload */
#define LSN_TCP_BACKOFF_MAX_S 30.0 /* the reconnect wait doubles from 0.5 s up to this */

typedef struct lsn_config {
    const char *mavlink_udp;  /* "HOST:PORT" to bind, or NULL/"" for none (port 0: any free one) */
    const char *nmea_udp;     /* likewise */
    const char *nmea_tcp;     /* "HOST:PORT" to connect to, or NULL/"" */
    const char *nmea_relay;   /* the relay NMEA fixes are stored under (NULL: "nmea") */
    const char *allow;        /* "CIDR[,…]" of sources (IPv4), NULL/"": any */
    double rate;              /* datagrams a second per source address; 0: no limit */
    const char *key_hex;      /* the MAVLink 2 signing key, 64 hex digits; NULL/"": none */
    const char *names;        /* "SYSID=NAME[,…]", NULL/"": every vehicle "mavlink-SYSID" */
    double density;           /* water density, kg/m³ (0: 1025, sea water) */
    double atm_pa;            /* atmospheric pressure at the surface, Pa (0: 101325) */
} lsn_config;

typedef struct lsn lsn;

/** Binds and connects what c asks for and starts the thread. NULL with e naming the
 *  option (e.g. "mavlink_udp") when an address, key or list is bad or a bind fails. A
 *  config with no listener at all still starts (uploads then answer "no MAVLink"). */
lsn *lsn_start(const lsn_config *c, db *d, hub *h, shl_err *e);

/** The bound port of the MAVLink (or NMEA) UDP listener, 0 when it is not on. */
int lsn_mavlink_port(const lsn *l);
int lsn_nmea_udp_port(const lsn *l);

/** Appends the Prometheus text of the listeners' counters to *buf (realloc'd; *len and
 *  *cap as http_metrics_text). */
void lsn_metrics(lsn *l, char **buf, size_t *len, size_t *cap);

void lsn_stop(lsn *l);

/** Stores and streams b's fixes as relay `relay`'s (fixes without a vehicle named after
 *  the relay; a time of day alone dated by the clock), then counts them on the relay.
 *  *stored gets the number stored. SHL_OK, or the store's error. */
shl_code lsn_store_batch(db *d, hub *h, const char *relay, rly_batch *b, int *stored, shl_err *e);

/** The MISSION_ITEM_INTs of a QGroundControl .plan as exp_plan_qgc makes it — one source
 *  for the file and the upload: with home (ArduPilot firmware, firmwareType 3) the
 *  planned home position is item 0, as ArduPilot keeps it; then mission.items in order
 *  (command, frame, params 1–4, lat/lon as degE7, altitude); and every geoFence polygon
 *  as MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION/EXCLUSION vertices (param1 the count,
 *  MAV_FRAME_GLOBAL). *mission and *fence are malloc'd (the caller frees). SHL_EINVAL
 *  naming the JSON path for a shape it cannot read, SHL_ERANGE over LSN_MAX_ITEMS. */
shl_code lsn_items_from_qgc(const json_t *plan, mav_mission_item_int **mission, int *n_mission,
                            mav_mission_item_int **fence, int *n_fence, shl_err *e);

/** Uploads the items to system sysid, component compid (as last heard from; the items'
 *  targets and seqs are set here) and waits up to wait_s for the outcome. *answer (a new
 *  object) says how it stands: {"upload", "vehicle" (the relay name), "state": "running",
 *  "accepted" or "failed", "phase", "sent", "total", "retries", "result" (the vehicle's
 *  MAV_MISSION_RESULT name, when it answered), "message"}. The same, as the transfer goes,
 *  is published as {"type":"event","kind":"upload",…} on the vehicle's relay topic.
 *  SHL_ESTATE (e names "target") when there is no MAVLink listener, the system was never
 *  heard from, or an upload runs; SHL_ENOMEM. The items are copied. */
shl_code lsn_upload(lsn *l, int sysid, int compid, const mav_mission_item_int *mission, int n_mission,
                    const mav_mission_item_int *fence, int n_fence, double wait_s, json_t **answer, shl_err *e);

#endif
