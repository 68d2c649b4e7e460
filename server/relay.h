/* SPDX-License-Identifier: MIT
 * relay.h — relayed telemetry (POST /api/relays/{name}/telemetry) parsed into one
 * internal record, rly_fix (SERVER-NOTES §0 item 7). This module owns the two input
 * adapters — NMEA 0183 sentences and a small JSON form — and the record's JSON as the
 * server stores and streams it. It does no I/O, keeps no state between calls and knows
 * nothing of HTTP: the caller maps shl_code to a status (EINVAL and ERANGE are 400s).
 *
 * The record. rly_fix is an edge format, so unlike engine/ it keeps positions and angles
 * in degrees, as every relay sends them: lat/lon in WGS-84 degrees (north and east
 * positive), heading and course in degrees true [0, 360). Everything else is SI: metres,
 * metres per second, seconds. Each field is present when its RLY_HAS_* bit is set in
 * `has`; an absent double field holds NAN and an absent int field −1, so either test
 * works. Time is UTC, in one of two strengths:
 *   - RLY_HAS_TIME: t_s, POSIX seconds since 1970-01-01T00:00:00Z (leap seconds not
 *     counted, as time_t), and then tod_s = the seconds of that day as well;
 *   - RLY_HAS_TOD alone: only the UTC seconds of day tod_s are known (an NMEA epoch with
 *     no date anywhere before it in the batch); the caller dates it, e.g. by its own
 *     receive time. A leap second (NMEA ss = 60, ISO :60) gives tod_s in [86400, 86401)
 *     and a t_s equal to the next midnight's.
 * `valid` is false when the source said the data is not a fix: RMC status V, FAA mode
 * N on RMC or VTG, GGA quality 0. Such a fix is kept (its time and whatever fields it
 * carries) so the server can show "no fix", but must not be drawn as a position.
 *
 * NMEA 0183 (rly_parse_nmea). Lines end in LF or CRLF; blank lines are skipped. Each
 * line is `$` + address + `,` fields + `*hh`: the checksum (XOR of the bytes between `$`
 * and `*`, two hex digits, either case) is required and verified — a line without one
 * is refused, because over a relay nothing else tells a cut or corrupted line from a
 * good one. The address is any two letters (GP, GN, GL, II, IN, SD, …) plus the type;
 * GGA, RMC, HDT, VTG, DPT and DBT are read. Other types, proprietary `$P…` sentences
 * and `!` (AIS) lines are checked for framing and checksum, then skipped and counted in
 * `skipped` — not errors. Fields a type defines after the ones read here (RMC's nav
 * status, VTG's mode in old talkers, …) may be present or not; extra trailing fields
 * are ignored, as NMEA grows sentences only at the end. Empty fields mean no data.
 *   Numbers are plain decimals ([-]digits[.digits], at most 15 digits), converted
 *   without strtod: "nan", "inf", "1e3", "0x1p4", "+1" and spaces are malformed, so no
 *   NaN or infinity can enter a record.
 *   GGA  time, lat, lon, quality (0..8), satellites (0..99), hdop (0..100), antenna
 *        height above mean sea level → height_msl_m (unit must be M). This is not the
 *        altitude above the bottom.
 *   RMC  time, status (A valid, V not), lat, lon, speed over ground knots → speed_mps
 *        (× 1852/3600), course over ground → course_deg, date ddmmyy → t_s (yy 80..99
 *        is 19yy, 00..79 is 20yy), optional FAA mode.
 *   HDT  heading true (reference must be T) → heading_deg.
 *   VTG  course true → course_deg, speed: knots if given, else km/h (÷ 3.6). Both the
 *        form with unit letters (`T,M,N,K`) and the old one without are read, told apart
 *        by field 2 being "T".
 *   DPT  depth below the transducer (m) and offset (m; + to the waterline, − to the
 *        keel). On an AUV the transducer looks down from the hull, so the range to the
 *        bottom is the vehicle's altitude above the bottom: altitude_m = depth +
 *        min(offset, 0). A keel offset makes it the clearance of the vehicle's lowest
 *        point (what altitude keeping guards; floored at 0 — on the bottom); a waterline
 *        offset is ignored, since adding it gives the water depth under a surface hull,
 *        not the altitude of a submerged vehicle. Max range (3.0+) is ignored.
 *   DBT  depth below the transducer in feet (f), metres (M) or fathoms (F): metres when
 *        given, else feet × 0.3048, else fathoms × 1.8288 → altitude_m, as DPT with no
 *        offset.
 *   No NMEA sentence here gives the vehicle's own depth (depth_m) or a name: vehicle
 *   is empty (RLY_HAS_VEHICLE clear) and the caller names the fixes, e.g. by the relay.
 *   Epochs: consecutive sentences with the same UTC time of day (GGA, RMC) merge into
 *   one fix; untimed sentences (HDT, VTG, DPT, DBT) join the fix being assembled, and a
 *   fix that has no time yet takes the time of the first timed sentence that arrives. A
 *   fix is emitted when a timed sentence brings a different time, and at the end. Within
 *   an epoch the later sentence wins a field both carry; valid is the AND of all.
 *   Dates: an RMC date dates its epoch; later epochs of the batch without an RMC of
 *   their own take the last date seen, moved on one day when the time of day falls by
 *   more than 12 h (midnight passed). Epochs before the first date stay RLY_HAS_TOD.
 *   Errors: one malformed line rejects the whole batch (nothing partial is ever
 *   returned, so a bad request stores nothing), with the field naming the line and what
 *   is wrong: "line 3: checksum", "line 3: GGA latitude", "line 7: RMC", "line 2".
 *   Limits: a line of at most RLY_NMEA_MAX_LINE bytes without its line ending (the
 *   standard says 82 with `$` and CRLF; longer talkers exist, so up to 128 is accepted),
 *   only printable ASCII (a NUL, control or 8-bit byte is an error naming its column),
 *   at most RLY_MAX_LINES lines and RLY_MAX_BYTES bytes (SHL_ERANGE).
 *
 * JSON (rly_parse_json). Either one frame object or {"frames": [frame, …]} (1 to
 * RLY_MAX_FIXES frames, nothing else beside "frames"). A frame:
 *   {"vehicle": "auv-1",              optional; 1..RLY_NAME_MAX of [A-Za-z0-9._-]
 *    "t": "2024-05-01T12:00:00.25Z",  required: ISO 8601 UTC (Z or +00:00; fraction
 *                                     optional) or POSIX seconds (a number)
 *    "lat": 48.1173, "lon": 11.5167,  optional, together; degrees WGS-84
 *    "depth_m": 12.5,                 optional, positive down, −10..11000
 *    "altitude_m": 3.2,               optional, above the bottom, 0..11000
 *    "heading_deg": 84.4,             optional, true, 0..360 (360 is stored as 0)
 *    "speed_mps": 1.5,                optional, over ground, 0..100
 *    "course_deg": 80.0}              optional, over ground, true, 0..360
 * Any other key is refused, naming it ("frames[2].speed"); so is a value of the wrong
 * type or out of range, a duplicate key (JSON_REJECT_DUPLICATES), nesting deeper than
 * RLY_JSON_MAX_DEPTH (checked before jansson builds anything) and a body over
 * RLY_MAX_BYTES. t must fall in [RLY_MIN_T_S, RLY_MAX_T_S). Fields are named by their
 * JSON path: "t", "frames[0].lat". JSON frames are always valid and always dated.
 *
 * Ownership: rly_batch is caller-owned storage whose `fix` array the parsers malloc
 * (growing, at most RLY_MAX_FIXES records of about 150 bytes); rly_batch_free releases
 * it. A parser overwrites *out without freeing it, so free a previous result first. On
 * failure *out is left empty ({0}, no memory held), so rly_batch_free is always safe.
 * rly_fix_json returns a new reference the caller json_decref's. Thread-safe: no state. */
#ifndef SHOAL_SERVER_RELAY_H
#define SHOAL_SERVER_RELAY_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "../engine/shl.h"

#define RLY_NAME_MAX 32            /* bytes of a vehicle name, without the NUL */
#define RLY_MAX_FIXES 10000        /* fixes per batch: one per line at the most */
#define RLY_MAX_LINES 10000        /* NMEA lines per batch, blank ones included */
#define RLY_NMEA_MAX_LINE 128      /* bytes of a line without its LF / CRLF */
#define RLY_MAX_BYTES (2u << 20)   /* body bytes the parsers take: 2 MiB (HTTP may cap lower) */
#define RLY_JSON_MAX_DEPTH 8       /* nesting of arrays and objects; the form itself needs 3 */
#define RLY_MIN_T_S 315532800.0    /* 1980-01-01T00:00:00Z: before GNSS dates */
#define RLY_MAX_T_S 4102444800.0   /* 2100-01-01T00:00:00Z */

/* Bits of rly_fix.has: which fields hold data. */
enum {
    RLY_HAS_VEHICLE = 1u << 0,
    RLY_HAS_TIME = 1u << 1,     /* t_s (and tod_s) */
    RLY_HAS_TOD = 1u << 2,      /* tod_s; set whenever RLY_HAS_TIME is */
    RLY_HAS_POS = 1u << 3,      /* lat_deg and lon_deg, always together */
    RLY_HAS_DEPTH = 1u << 4,
    RLY_HAS_ALTITUDE = 1u << 5,
    RLY_HAS_HEADING = 1u << 6,
    RLY_HAS_COURSE = 1u << 7,
    RLY_HAS_SPEED = 1u << 8,
    RLY_HAS_HEIGHT = 1u << 9,   /* height_msl_m */
    RLY_HAS_QUALITY = 1u << 10,
    RLY_HAS_SATS = 1u << 11,
    RLY_HAS_HDOP = 1u << 12,
    /* the MAVLink listener's (listen.h); neither parser sets these */
    RLY_HAS_ROLL = 1u << 13,
    RLY_HAS_PITCH = 1u << 14,
    RLY_HAS_BATTERY_V = 1u << 15,
    RLY_HAS_BATTERY_PCT = 1u << 16,
    RLY_HAS_MODE = 1u << 17,    /* mode */
    RLY_HAS_ARMED = 1u << 18    /* armed */
};

#define RLY_MODE_MAX 23            /* bytes of a flight mode's name */

/** One telemetry record (see the top of this file for units and time). */
typedef struct rly_fix {
    unsigned has;                     /* RLY_HAS_* */
    bool valid;                       /* false: the source said "no fix" */
    char vehicle[RLY_NAME_MAX + 1];   /* "" when absent */
    double t_s;                       /* UTC POSIX seconds */
    double tod_s;                     /* UTC seconds of day, [0, 86401) */
    double lat_deg, lon_deg;          /* WGS-84 degrees, north / east positive */
    double depth_m;                   /* vehicle depth below the surface, positive down */
    double altitude_m;                /* above the bottom */
    double heading_deg;               /* true, [0, 360) */
    double course_deg;                /* course over ground, true, [0, 360) */
    double speed_mps;                 /* speed over ground */
    double height_msl_m;              /* GNSS antenna above mean sea level (GGA) */
    int quality;                      /* GGA fix quality 0..8 (0 none, 1 GPS, 2 DGPS, 4 RTK, …) */
    int satellites;                   /* in use, 0..99 */
    double hdop;
    double roll_deg, pitch_deg;       /* attitude, degrees (MAVLink ATTITUDE) */
    double battery_v;                 /* battery voltage, V */
    double battery_pct;               /* battery remaining, 0..100 */
    char mode[RLY_MODE_MAX + 1];      /* flight mode ("AUTO", "MANUAL", or its number) */
    bool armed;
} rly_fix;

/** A parsed request: fix[0 .. n) in input order (malloc'd, see Ownership above). */
typedef struct rly_batch {
    rly_fix *fix;
    int n;
    int sentences; /* NMEA: non-blank lines read; JSON: frames */
    int skipped;   /* NMEA: sentences of types not read here (not errors) */
} rly_batch;

#define RLY_RELAY_NAME_MAX 40      /* bytes of a relay's name (its URL segment and topic) */

/** 1 when s is 1..max of [A-Za-z0-9._-]: a vehicle (max RLY_NAME_MAX) or relay
 *  (RLY_RELAY_NAME_MAX) name, safe in a URL, a topic and the store. */
int rly_valid_name(const char *s, size_t max);

/** Fills *f with "nothing known": has 0, valid, NANs and −1s, empty vehicle. */
void rly_fix_clear(rly_fix *f);

/** Parses text[0 .. len) (need not be NUL-terminated) as NMEA 0183 lines into *out.
 *  SHL_OK with out->n ≥ 0 fixes (0 when every sentence was skipped); SHL_EINVAL for
 *  an empty body or a malformed line, SHL_ERANGE for a limit, SHL_ENOMEM; e names the
 *  line and field. On failure *out is empty. */
shl_code rly_parse_nmea(const char *text, size_t len, rly_batch *out, shl_err *e);

/** Parses text[0 .. len) as the JSON form above into *out (one fix per frame). Codes
 *  and the failure state as rly_parse_nmea; e names the JSON path. */
shl_code rly_parse_json(const char *text, size_t len, rly_batch *out, shl_err *e);

/** Frees b->fix and empties *b; NULL and an empty batch are fine. */
void rly_batch_free(rly_batch *b);

/** The record as stored and streamed, a new object with the present fields only:
 *  {"vehicle", "t_s" (or "tod_s" when only that is known), "lat", "lon", "depth_m",
 *   "altitude_m", "heading_deg", "course_deg", "speed_mps", "height_msl_m", "quality",
 *   "satellites", "hdop", "roll_deg", "pitch_deg", "battery_v", "battery_pct", "mode",
 *   "armed", "valid"} — "valid" always. t_s needs 13 significant digits
 *  for milliseconds: dump with JSON_REAL_PRECISION(13) or more (10 would round it to
 *  seconds). NULL when f is NULL, on allocation failure, or for a vehicle name that is
 *  not UTF-8 (the parsers only give ASCII). */
json_t *rly_fix_json(const rly_fix *f);

#endif
