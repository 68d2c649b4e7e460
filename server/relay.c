/* SPDX-License-Identifier: MIT
 * relay.c — relayed telemetry: NMEA 0183 lines and the JSON frame form parsed into
 * rly_fix records, and a record's JSON (see relay.h for the record, the mapping of each
 * sentence, the epochs and the limits).
 *
 * NMEA runs line by line: framing (length, bytes, `$`, checksum, address) is checked
 * first, so a sentence's fields are only read once its bytes are known to be what the
 * talker sent. A known sentence is split into its fields and read into a fresh partial
 * record; the partial is merged into the epoch being assembled, which is emitted when a
 * different time arrives. Any error frees what was gathered: a batch is all or nothing.
 * Numbers never go through strtod (see plain_decimal). JSON goes through jansson after
 * a byte scan caps its nesting, then each frame is read key by key against one table of
 * the record's real fields — the same table that writes a record out and merges two. */
#include "relay.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define KNOT_MPS (1852.0 / 3600.0) /* the international knot */
#define KMH_MPS (1 / 3.6)
#define FOOT_M 0.3048
#define FATHOM_M 1.8288            /* 6 ft */
#define MAX_SPEED_MPS 100.0        /* about 194 kn: far above any vessel that relays */
#define MAX_DEPTH_M 11000.0        /* the deepest sea, as mission.c and guidance.c */
#define MIN_DEPTH_M (-10.0)        /* a pressure depth reads a little negative at the surface */
#define MAX_OFFSET_M 100.0         /* DPT transducer offset */
#define MIN_HEIGHT_M (-1000.0)     /* GGA antenna height above MSL */
#define MAX_HEIGHT_M 50000.0
#define MAX_HDOP 100.0             /* 99.99 is what receivers send for "none" */
#define FAA_MODES "ADEFMNPRS"      /* NMEA 2.3+ mode letters; N is "not valid" */
#define DAY_S 86400.0

/* ---- the record's fields -------------------------------------------------------- */

/* The real-valued fields of rly_fix: one table serves reading JSON (the in_json ones,
 * with their ranges), writing JSON, merging and deriving `has`. lat and lon share
 * RLY_HAS_POS. */
typedef struct real_field {
    const char *key;
    unsigned bit;
    size_t off;
    double lo, hi;
    bool in_json;
} real_field;

static const real_field reals[] = {
    {"lat", RLY_HAS_POS, offsetof(rly_fix, lat_deg), -90, 90, true},
    {"lon", RLY_HAS_POS, offsetof(rly_fix, lon_deg), -180, 180, true},
    {"depth_m", RLY_HAS_DEPTH, offsetof(rly_fix, depth_m), MIN_DEPTH_M, MAX_DEPTH_M, true},
    {"altitude_m", RLY_HAS_ALTITUDE, offsetof(rly_fix, altitude_m), 0, MAX_DEPTH_M, true},
    {"heading_deg", RLY_HAS_HEADING, offsetof(rly_fix, heading_deg), 0, 360, true},
    {"course_deg", RLY_HAS_COURSE, offsetof(rly_fix, course_deg), 0, 360, true},
    {"speed_mps", RLY_HAS_SPEED, offsetof(rly_fix, speed_mps), 0, MAX_SPEED_MPS, true},
    {"height_msl_m", RLY_HAS_HEIGHT, offsetof(rly_fix, height_msl_m), MIN_HEIGHT_M, MAX_HEIGHT_M, false},
    {"hdop", RLY_HAS_HDOP, offsetof(rly_fix, hdop), 0, MAX_HDOP, false},
    {"roll_deg", RLY_HAS_ROLL, offsetof(rly_fix, roll_deg), -180, 180, false},
    {"pitch_deg", RLY_HAS_PITCH, offsetof(rly_fix, pitch_deg), -180, 180, false},
    {"battery_v", RLY_HAS_BATTERY_V, offsetof(rly_fix, battery_v), 0, 1000, false},
    {"battery_pct", RLY_HAS_BATTERY_PCT, offsetof(rly_fix, battery_pct), 0, 100, false},
};
#define N_REALS (sizeof reals / sizeof reals[0])

static double *real_at(rly_fix *f, const real_field *r)
{
    return (double *)((char *)f + r->off);
}

static double real_of(const rly_fix *f, const real_field *r)
{
    return *(const double *)((const char *)f + r->off);
}

void rly_fix_clear(rly_fix *f)
{
    memset(f, 0, sizeof *f);
    f->valid = true;
    f->t_s = f->tod_s = NAN;
    for (size_t i = 0; i < N_REALS; i++)
        *real_at(f, &reals[i]) = NAN;
    f->quality = f->satellites = -1;
}

/* Sets the `has` bits of every field that holds a value, and writes 360° as 0° so
 * angles stay in [0, 360). Parsers fill values only; this keeps bits and values from
 * disagreeing. */
static void settle(rly_fix *f)
{
    if (f->heading_deg == 360)
        f->heading_deg = 0;
    if (f->course_deg == 360)
        f->course_deg = 0;
    for (size_t i = 0; i < N_REALS; i++)
        if (!isnan(real_of(f, &reals[i])))
            f->has |= reals[i].bit;
    if (!isnan(f->t_s))
        f->has |= RLY_HAS_TIME | RLY_HAS_TOD;
    if (!isnan(f->tod_s))
        f->has |= RLY_HAS_TOD;
    if (f->quality >= 0)
        f->has |= RLY_HAS_QUALITY;
    if (f->satellites >= 0)
        f->has |= RLY_HAS_SATS;
}

/* Copies into `to` every field `from` has (the later sentence of an epoch wins). */
static void merge(rly_fix *to, const rly_fix *from)
{
    for (size_t i = 0; i < N_REALS; i++)
        if (from->has & reals[i].bit)
            *real_at(to, &reals[i]) = real_of(from, &reals[i]);
    if (from->has & RLY_HAS_TOD)
        to->tod_s = from->tod_s;
    if (from->has & RLY_HAS_TIME)
        to->t_s = from->t_s;
    if (from->has & RLY_HAS_QUALITY)
        to->quality = from->quality;
    if (from->has & RLY_HAS_SATS)
        to->satellites = from->satellites;
    to->has |= from->has;
    to->valid = to->valid && from->valid;
}

/* ---- calendar --------------------------------------------------------------------- */

/* Days from 1970-01-01 to y-m-d (proleptic Gregorian, H. Hinnant's days_from_civil), or
 * −1 when it is not a date of 1970..9999. Our own arithmetic rather than timegm: no
 * time zone, no libc extension. */
static long civil_day(int y, int m, int d)
{
    static const int mdays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    if (y < 1970 || y > 9999 || m < 1 || m > 12 || d < 1)
        return -1;
    int leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    if (d > mdays[m - 1] + (m == 2 && leap))
        return -1;
    long yy = y - (m <= 2);
    long era = yy / 400, yoe = yy - era * 400;
    long doy = (153L * (m > 2 ? m - 3 : m + 9) + 2) / 5 + d - 1;
    long doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    return era * 146097 + doe - 719468;
}

/* The two decimal digits at s as 0..99, or −1 (stops at a NUL, so short strings are
 * safe to probe left to right). */
static int two_digits(const char *s)
{
    if (s[0] < '0' || s[0] > '9' || s[1] < '0' || s[1] > '9')
        return -1;
    return (s[0] - '0') * 10 + (s[1] - '0');
}

/* A plain decimal: [-]digits[.digits] with a digit somewhere and at most 15 digits, so
 * the mantissa is exact in a double and one division by an exact power of ten rounds
 * it correctly. NMEA numbers are nothing else; refusing the rest by construction keeps
 * out what strtod would take ("nan", "inf", "1e9", "0x1p3", " 1", "+1") and makes the
 * result independent of the locale. */
static bool plain_decimal(const char *s, double *v)
{
    static const double p10[16] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                   1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
    bool neg = *s == '-';
    int64_t m = 0;
    int digits = 0, frac = -1; /* frac: digits after the point, −1 before it */
    for (s += neg; *s; s++) {
        if (*s == '.' && frac < 0) {
            frac = 0;
            continue;
        }
        if (*s < '0' || *s > '9' || ++digits > 15)
            return false;
        m = m * 10 + (*s - '0');
        frac += frac >= 0;
    }
    if (digits == 0)
        return false;
    double x = (double)m / p10[frac > 0 ? frac : 0];
    *v = neg ? -x : x;
    return true;
}

/* ISO 8601 UTC "YYYY-MM-DDTHH:MM:SS[.f…]Z" (or +00:00) as POSIX seconds. */
static bool iso_utc(const char *s, double *t)
{
    if (strlen(s) < 20 || s[4] != '-' || s[7] != '-' || s[10] != 'T' || s[13] != ':' || s[16] != ':')
        return false;
    int c = two_digits(s), yy = two_digits(s + 2), mo = two_digits(s + 5), d = two_digits(s + 8);
    int h = two_digits(s + 11), mi = two_digits(s + 14), sec = two_digits(s + 17);
    if (c < 0 || yy < 0 || mo < 0 || d < 0 || h < 0 || mi < 0 || sec < 0 || h > 23 || mi > 59 || sec > 60)
        return false;
    long day = civil_day(c * 100 + yy, mo, d);
    const char *p = s + 19;
    double frac = 0;
    if (*p == '.') {
        size_t k = strspn(p + 1, "0123456789");
        char buf[16] = "0.";
        if (k < 1 || k > 9)
            return false;
        memcpy(buf + 2, p + 1, k);
        plain_decimal(buf, &frac); /* "0." + up to 9 digits: always a plain decimal */
        p += 1 + k;
    }
    if (day < 0 || (strcmp(p, "Z") != 0 && strcmp(p, "+00:00") != 0))
        return false;
    *t = day * DAY_S + h * 3600.0 + mi * 60.0 + sec + frac;
    return true;
}

/* ---- the batch -------------------------------------------------------------------- */

void rly_batch_free(rly_batch *b)
{
    if (b) {
        free(b->fix);
        memset(b, 0, sizeof *b);
    }
}

/* Appends f, growing b->fix (capacity in *cap) by doubling up to RLY_MAX_FIXES. */
static shl_code push_fix(rly_batch *b, int *cap, const rly_fix *f, shl_err *e)
{
    if (b->n >= RLY_MAX_FIXES)
        return shl_fail(e, SHL_ERANGE, "", "more than %d fixes in one batch", RLY_MAX_FIXES);
    if (b->n == *cap) {
        int ncap = *cap ? 2 * *cap : 16;
        ncap = ncap > RLY_MAX_FIXES ? RLY_MAX_FIXES : ncap;
        rly_fix *p = realloc(b->fix, (size_t)ncap * sizeof *p);
        if (!p)
            return shl_fail(e, SHL_ENOMEM, "", "no memory for %d fixes", ncap);
        b->fix = p;
        *cap = ncap;
    }
    b->fix[b->n++] = *f;
    return SHL_OK;
}

/* ---- NMEA: errors and fields -------------------------------------------------------- */

/* Fails with field "line N" or "line N: what". */
__attribute__((format(printf, 5, 0))) static shl_code vline_fail(shl_err *e, shl_code code, int line,
                                                                   const char *what, const char *fmt, va_list ap)
{
    char field[sizeof e->field], msg[sizeof e->msg];
    if (what)
        snprintf(field, sizeof field, "line %d: %.60s", line, what);
    else
        snprintf(field, sizeof field, "line %d", line);
    vsnprintf(msg, sizeof msg, fmt, ap);
    return shl_fail(e, code, field, "%s", msg);
}

__attribute__((format(printf, 5, 6))) static shl_code line_fail(shl_err *e, shl_code code, int line, const char *what,
                                                                  const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    shl_code rc = vline_fail(e, code, line, what, fmt, ap);
    va_end(ap);
    return rc;
}

/* One known sentence split into NUL-terminated fields (after the address). */
typedef struct sentence {
    int line;
    char type[4];
    int nf;
    const char *f[RLY_NMEA_MAX_LINE];
    char buf[RLY_NMEA_MAX_LINE + 1];
    shl_err *e;
} sentence;

/* Fails with field "line N: TYPE what" (what NULL: "line N: TYPE"). */
__attribute__((format(printf, 3, 4))) static shl_code bad(const sentence *s, const char *what, const char *fmt, ...)
{
    char name[48];
    if (what)
        snprintf(name, sizeof name, "%s %.40s", s->type, what);
    else
        snprintf(name, sizeof name, "%s", s->type);
    va_list ap;
    va_start(ap, fmt);
    shl_code rc = vline_fail(s->e, SHL_EINVAL, s->line, name, fmt, ap);
    va_end(ap);
    return rc;
}

static const char *fld(const sentence *s, int i)
{
    return i < s->nf ? s->f[i] : "";
}

/* Field i as a number in [lo, hi] into *v; an empty field leaves NAN. */
static shl_code num(const sentence *s, int i, const char *what, double lo, double hi, double *v)
{
    const char *t = fld(s, i);
    double x;
    *v = NAN;
    if (!*t)
        return SHL_OK;
    if (!plain_decimal(t, &x))
        return bad(s, what, "\"%s\" is not a plain decimal number", t);
    if (!(x >= lo && x <= hi))
        return bad(s, what, "%s is out of range [%g, %g]", t, lo, hi);
    *v = x;
    return SHL_OK;
}

/* Field i as a whole number in [lo, hi] into *v; an empty field leaves −1. */
static shl_code whole(const sentence *s, int i, const char *what, int lo, int hi, int *v)
{
    const char *t = fld(s, i);
    double x;
    *v = -1;
    if (*t && t[strspn(t, "0123456789")] != '\0')
        return bad(s, what, "\"%s\" is not a whole number", t);
    shl_code rc = num(s, i, what, lo, hi, &x);
    if (rc == SHL_OK && !isnan(x))
        *v = (int)x;
    return rc;
}

/* Field i as one letter of `allowed` into *c (0 when empty; empty is an error when
 * `required`). */
static shl_code letter(const sentence *s, int i, const char *what, const char *allowed, bool required, char *c)
{
    const char *t = fld(s, i);
    *c = 0;
    if (!*t)
        return required ? bad(s, what, "missing (one of the letters %s)", allowed) : SHL_OK;
    if (t[1] || !strchr(allowed, t[0]))
        return bad(s, what, "\"%s\" is not one of the letters %s", t, allowed);
    *c = t[0];
    return SHL_OK;
}

/* hhmmss[.s…] of field i as UTC seconds of day into *tod (NAN when empty). */
static shl_code time_of_day(const sentence *s, int i, double *tod)
{
    const char *t = fld(s, i);
    double sec;
    *tod = NAN;
    if (!*t)
        return SHL_OK;
    int h = two_digits(t), m = h < 0 ? -1 : two_digits(t + 2);
    if (m < 0 || two_digits(t + 4) < 0 || (t[6] && t[6] != '.') || !plain_decimal(t + 4, &sec))
        return bad(s, "time", "\"%s\" is not hhmmss[.ss]", t);
    if (h > 23 || m > 59 || sec >= 61) /* 60.x: a leap second */
        return bad(s, "time", "\"%s\" is not a time of day", t);
    *tod = h * 3600.0 + m * 60.0 + sec;
    return SHL_OK;
}

/* ddmmyy of field i as days since 1970-01-01 into *day (−1 when empty). Two-digit
 * years pivot at 80: GNSS dates start in 1980. */
static shl_code date(const sentence *s, int i, long *day)
{
    const char *t = fld(s, i);
    *day = -1;
    if (!*t)
        return SHL_OK;
    int d = two_digits(t), m = d < 0 ? -1 : two_digits(t + 2), y = m < 0 ? -1 : two_digits(t + 4);
    if (y < 0 || t[6])
        return bad(s, "date", "\"%s\" is not ddmmyy", t);
    *day = civil_day(y < 80 ? 2000 + y : 1900 + y, m, d);
    if (*day < 0)
        return bad(s, "date", "\"%s\" is not a calendar date", t);
    return SHL_OK;
}

/* (d)ddmm.mmm at field i with its hemisphere at i + 1, as signed degrees (NAN when the
 * value is empty; a lone hemisphere letter then says nothing and is ignored). */
static shl_code coordinate(const sentence *s, int i, bool lat, double *deg)
{
    const char *what = lat ? "latitude" : "longitude", *hwhat = lat ? "latitude hemisphere" : "longitude hemisphere";
    double v, limit = lat ? 90 : 180;
    char h;
    shl_code rc = num(s, i, what, 0, HUGE_VAL, &v); /* the degrees are checked below */
    *deg = NAN;
    if (rc != SHL_OK || isnan(v))
        return rc;
    if ((rc = letter(s, i + 1, hwhat, lat ? "NS" : "EW", true, &h)) != SHL_OK)
        return rc;
    double d = floor(v / 100), m = v - 100 * d;
    if (m >= 60)
        return bad(s, what, "\"%s\": minutes must be below 60", fld(s, i));
    d += m / 60;
    if (d > limit)
        return bad(s, what, "\"%s\" is beyond %g degrees", fld(s, i), limit);
    *deg = (h == 'S' || h == 'W') ? -d : d;
    return SHL_OK;
}

/* Latitude and longitude at fields i .. i + 3, both or neither. */
static shl_code position(const sentence *s, int i, rly_fix *f)
{
    shl_code rc = coordinate(s, i, true, &f->lat_deg);
    if (rc == SHL_OK)
        rc = coordinate(s, i + 2, false, &f->lon_deg);
    if (rc == SHL_OK && isnan(f->lat_deg) != isnan(f->lon_deg))
        return bad(s, isnan(f->lat_deg) ? "latitude" : "longitude", "missing while the %s is given",
                   isnan(f->lat_deg) ? "longitude" : "latitude");
    return rc;
}

/* An FAA mode letter at field i; N (not valid) clears f->valid. */
static shl_code faa_mode(const sentence *s, int i, rly_fix *f)
{
    char mode;
    shl_code rc = letter(s, i, "mode", FAA_MODES, false, &mode);
    if (mode == 'N')
        f->valid = false;
    return rc;
}

/* ---- NMEA: the sentences (field numbers count from 0 after the address) ------------- */

typedef shl_code (*sentence_fn)(const sentence *s, rly_fix *f, long *day);

/* GGA time,lat,N,lon,E,quality,sats,hdop,alt,M,sep,M,age,station */
static shl_code parse_gga(const sentence *s, rly_fix *f, long *day)
{
    (void)day;
    shl_code rc;
    char unit;
    if ((rc = time_of_day(s, 0, &f->tod_s)) || (rc = position(s, 1, f)) ||
        (rc = whole(s, 5, "quality", 0, 8, &f->quality)) || (rc = whole(s, 6, "satellites", 0, 99, &f->satellites)) ||
        (rc = num(s, 7, "hdop", 0, MAX_HDOP, &f->hdop)) ||
        (rc = num(s, 8, "altitude", MIN_HEIGHT_M, MAX_HEIGHT_M, &f->height_msl_m)) ||
        (rc = letter(s, 9, "altitude unit", "M", !isnan(f->height_msl_m), &unit)))
        return rc;
    if (f->quality == 0)
        f->valid = false;
    return SHL_OK;
}

/* RMC time,status,lat,N,lon,E,sog_kn,cog,ddmmyy,magvar,E,mode,navstatus */
static shl_code parse_rmc(const sentence *s, rly_fix *f, long *day)
{
    shl_code rc;
    char status;
    double kn;
    if ((rc = time_of_day(s, 0, &f->tod_s)) || (rc = letter(s, 1, "status", "AV", true, &status)) ||
        (rc = position(s, 2, f)) || (rc = num(s, 6, "speed", 0, MAX_SPEED_MPS / KNOT_MPS, &kn)) ||
        (rc = num(s, 7, "course", 0, 360, &f->course_deg)) || (rc = date(s, 8, day)) || (rc = faa_mode(s, 11, f)))
        return rc;
    f->speed_mps = kn * KNOT_MPS;
    if (status == 'V')
        f->valid = false;
    return SHL_OK;
}

/* HDT heading,T */
static shl_code parse_hdt(const sentence *s, rly_fix *f, long *day)
{
    (void)day;
    char ref;
    shl_code rc = num(s, 0, "heading", 0, 360, &f->heading_deg);
    if (rc == SHL_OK)
        rc = letter(s, 1, "reference", "T", !isnan(f->heading_deg), &ref);
    return rc;
}

/* VTG cog_true,T,cog_mag,M,sog_kn,N,sog_kmh,K[,mode], or the old cog_true,cog_mag,
 * sog_kn,sog_kmh. Knots win when both speeds are given: the km/h figure is the same
 * reading converted by the talker. */
static shl_code parse_vtg(const sentence *s, rly_fix *f, long *day)
{
    (void)day;
    bool lettered = strcmp(fld(s, 1), "T") == 0;
    int kn_at = lettered ? 4 : 2, kmh_at = lettered ? 6 : 3;
    shl_code rc;
    char unit;
    double kn, kmh;
    if (lettered && s->nf < 8)
        return bad(s, NULL, "has %d fields; the form with unit letters has 8", s->nf);
    if ((rc = num(s, 0, "course", 0, 360, &f->course_deg)) ||
        (rc = num(s, kn_at, "speed knots", 0, MAX_SPEED_MPS / KNOT_MPS, &kn)) ||
        (rc = num(s, kmh_at, "speed km/h", 0, MAX_SPEED_MPS / KMH_MPS, &kmh)))
        return rc;
    if (lettered && ((rc = letter(s, 5, "speed knots unit", "N", !isnan(kn), &unit)) ||
                     (rc = letter(s, 7, "speed km/h unit", "K", !isnan(kmh), &unit)) || (rc = faa_mode(s, 8, f))))
        return rc;
    f->speed_mps = !isnan(kn) ? kn * KNOT_MPS : kmh * KMH_MPS;
    return SHL_OK;
}

/* DPT depth_below_transducer_m,offset_m[,max_range]: altitude as relay.h explains. A
 * missing offset counts as 0 (NAN fails the comparison). */
static shl_code parse_dpt(const sentence *s, rly_fix *f, long *day)
{
    (void)day;
    double depth, offset;
    shl_code rc = num(s, 0, "depth", 0, MAX_DEPTH_M, &depth);
    if (rc == SHL_OK)
        rc = num(s, 1, "offset", -MAX_OFFSET_M, MAX_OFFSET_M, &offset);
    if (rc == SHL_OK && !isnan(depth))
        f->altitude_m = fmax(0, depth + (offset < 0 ? offset : 0));
    return rc;
}

/* DBT feet,f,metres,M,fathoms,F: the metres when given, else feet, else fathoms. */
static shl_code parse_dbt(const sentence *s, rly_fix *f, long *day)
{
    (void)day;
    shl_code rc;
    char unit;
    double ft, m, fm;
    if ((rc = num(s, 0, "depth feet", 0, MAX_DEPTH_M / FOOT_M, &ft)) ||
        (rc = letter(s, 1, "depth feet unit", "f", !isnan(ft), &unit)) ||
        (rc = num(s, 2, "depth metres", 0, MAX_DEPTH_M, &m)) ||
        (rc = letter(s, 3, "depth metres unit", "M", !isnan(m), &unit)) ||
        (rc = num(s, 4, "depth fathoms", 0, MAX_DEPTH_M / FATHOM_M, &fm)) ||
        (rc = letter(s, 5, "depth fathoms unit", "F", !isnan(fm), &unit)))
        return rc;
    f->altitude_m = !isnan(m) ? m : !isnan(ft) ? ft * FOOT_M : fm * FATHOM_M;
    return SHL_OK;
}

/* The sentences read, with the fewest fields each must have: the ones read (fields
 * after them are optional; an old VTG has 4, the lettered form is checked for 8). */
static const struct {
    char type[4];
    int min_fields;
    sentence_fn parse;
} kinds[] = {
    {"GGA", 10, parse_gga}, {"RMC", 9, parse_rmc}, {"HDT", 2, parse_hdt},
    {"VTG", 4, parse_vtg},  {"DPT", 2, parse_dpt}, {"DBT", 6, parse_dbt},
};

/* ---- NMEA: lines, epochs, the batch ------------------------------------------------- */

typedef struct nmea_run {
    rly_batch *out;
    int cap;
    shl_err *e;
    bool open;      /* cur holds an epoch being assembled */
    rly_fix cur;
    long cur_day;   /* date of cur from its own RMC, −1 none */
    long last_day;  /* last date used in the batch, −1 none */
    double last_tod;
} nmea_run;

/* Dates and appends the epoch being assembled (nothing when it holds no field). */
static shl_code emit(nmea_run *r)
{
    rly_fix *f = &r->cur;
    if (!r->open)
        return SHL_OK;
    r->open = false;
    if ((f->has & RLY_HAS_TOD) && (r->cur_day >= 0 || r->last_day >= 0)) {
        long day = r->cur_day;
        if (day < 0) /* carried on from an earlier RMC; midnight passed if the clock fell by > 12 h */
            day = r->last_day + (f->tod_s < r->last_tod - DAY_S / 2);
        f->t_s = day * DAY_S + f->tod_s;
        f->has |= RLY_HAS_TIME;
        r->last_day = day;
        r->last_tod = f->tod_s;
    }
    return f->has ? push_fix(r->out, &r->cap, f, r->e) : SHL_OK;
}

/* Merges one sentence's partial record into the epoch, first emitting the epoch when
 * the partial brings a different time. */
static shl_code absorb(nmea_run *r, const rly_fix *part, long day)
{
    if (r->open && (part->has & RLY_HAS_TOD) && (r->cur.has & RLY_HAS_TOD) && fabs(r->cur.tod_s - part->tod_s) > 1e-6) {
        shl_code rc = emit(r);
        if (rc != SHL_OK)
            return rc;
    }
    if (!r->open) {
        rly_fix_clear(&r->cur);
        r->cur_day = -1;
        r->open = true;
    }
    merge(&r->cur, part);
    if (day >= 0)
        r->cur_day = day;
    return SHL_OK;
}

static int hex_digit(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : c >= 'A' && c <= 'F' ? c - 'A' + 10 : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
}

/* One non-blank line l[0 .. n) (line ending removed). */
static shl_code nmea_line(nmea_run *r, const char *l, size_t n, int line)
{
    shl_err *e = r->e;
    if (n > RLY_NMEA_MAX_LINE)
        return line_fail(e, SHL_ERANGE, line, NULL, "is %zu bytes; at most %d are taken (NMEA 0183 says 80 before CRLF)",
                         n, RLY_NMEA_MAX_LINE);
    for (size_t i = 0; i < n; i++)
        if ((unsigned char)l[i] < 0x20 || (unsigned char)l[i] > 0x7e)
            return line_fail(e, SHL_EINVAL, line, NULL, "byte 0x%02x at column %zu is not printable ASCII",
                             (unsigned char)l[i], i + 1);
    if (l[0] != '$' && l[0] != '!')
        return line_fail(e, SHL_EINVAL, line, NULL, "a sentence starts with '$', got '%c'", l[0]);

    /* checksum: the only '*', two hex digits, then the end of the line */
    const char *star = memchr(l, '*', n);
    if (!star)
        return line_fail(e, SHL_EINVAL, line, "checksum", "missing: a sentence ends in *hh");
    size_t k = (size_t)(star - l);
    int hi = n == k + 3 ? hex_digit(star[1]) : -1, lo = n == k + 3 ? hex_digit(star[2]) : -1;
    if (hi < 0 || lo < 0)
        return line_fail(e, SHL_EINVAL, line, "checksum", "\"%.*s\" is not * and two hex digits ending the line",
                         (int)(n - k), star);
    unsigned sum = 0;
    for (size_t i = 1; i < k; i++)
        sum ^= (unsigned char)l[i];
    if (sum != (unsigned)(hi * 16 + lo))
        return line_fail(e, SHL_EINVAL, line, "checksum", "is %02X but the sentence's bytes give %02X",
                         (unsigned)(hi * 16 + lo), sum);
    r->out->sentences++;

    /* address: talker (two letters) + type (three), a proprietary $P…, or '!' (AIS) */
    const char *addr = l + 1, *comma = memchr(l, ',', k);
    size_t alen = (size_t)((comma ? comma : star) - addr);
    if (l[0] == '!' || addr[0] == 'P') { /* no talker starts with P: it marks proprietary sentences */
        r->out->skipped++;
        return SHL_OK;
    }
    bool upper = alen == 5;
    for (size_t i = 0; upper && i < alen; i++)
        upper = addr[i] >= 'A' && addr[i] <= 'Z';
    if (!upper)
        return line_fail(e, SHL_EINVAL, line, "address", "\"%.*s\" is not a talker and sentence type such as GPGGA",
                         (int)alen, addr);
    size_t kind = 0;
    while (kind < sizeof kinds / sizeof kinds[0] && memcmp(kinds[kind].type, addr + 2, 3) != 0)
        kind++;
    if (kind == sizeof kinds / sizeof kinds[0]) {
        r->out->skipped++;
        return SHL_OK;
    }

    /* fields: the bytes between the address's comma and '*', split at the commas */
    sentence s = {.line = line, .e = e};
    memcpy(s.type, kinds[kind].type, sizeof s.type);
    if (comma) {
        size_t blen = (size_t)(star - comma - 1);
        memcpy(s.buf, comma + 1, blen);
        s.buf[blen] = '\0';
        s.f[s.nf++] = s.buf;
        for (char *p = s.buf; *p; p++)
            if (*p == ',') {
                *p = '\0';
                s.f[s.nf++] = p + 1;
            }
    }
    if (s.nf < kinds[kind].min_fields)
        return bad(&s, NULL, "has %d fields; at least %d are needed (truncated?)", s.nf, kinds[kind].min_fields);

    rly_fix part;
    long day = -1;
    rly_fix_clear(&part);
    shl_code rc = kinds[kind].parse(&s, &part, &day);
    if (rc != SHL_OK)
        return rc;
    settle(&part);
    return absorb(r, &part, day);
}

shl_code rly_parse_nmea(const char *text, size_t len, rly_batch *out, shl_err *e)
{
    if (!out)
        return shl_fail(e, SHL_EINVAL, "", "no batch given");
    memset(out, 0, sizeof *out);
    if (!text && len)
        return shl_fail(e, SHL_EINVAL, "", "no text given");
    if (len > RLY_MAX_BYTES)
        return shl_fail(e, SHL_ERANGE, "", "body is %zu bytes; at most %u", len, (unsigned)RLY_MAX_BYTES);
    nmea_run r = {.out = out, .e = e, .cur_day = -1, .last_day = -1};
    shl_code rc = SHL_OK;
    int line = 0;
    for (size_t pos = 0; pos < len && rc == SHL_OK; line++) {
        const char *nl = memchr(text + pos, '\n', len - pos);
        size_t end = nl ? (size_t)(nl - text) : len, n = end - pos;
        if (n > 0 && text[end - 1] == '\r')
            n--;
        if (line >= RLY_MAX_LINES)
            rc = shl_fail(e, SHL_ERANGE, "", "more than %d lines in one batch", RLY_MAX_LINES);
        else if (n > 0)
            rc = nmea_line(&r, text + pos, n, line + 1);
        pos = end + 1;
    }
    if (rc == SHL_OK)
        rc = emit(&r);
    if (rc == SHL_OK && out->sentences == 0)
        rc = shl_fail(e, SHL_EINVAL, "", "no NMEA sentence in the body");
    if (rc != SHL_OK)
        rly_batch_free(out);
    return rc;
}

/* ---- JSON ----------------------------------------------------------------------------- */

/* Refuses nesting deeper than RLY_JSON_MAX_DEPTH before jansson recurses into it and
 * allocates the values. Only brackets outside strings count; invalid JSON is left for
 * jansson to name. */
static shl_code check_depth(const char *t, size_t len, shl_err *e)
{
    int depth = 0;
    bool in_string = false;
    for (size_t i = 0; i < len; i++) {
        if (in_string) {
            if (t[i] == '\\')
                i++;
            else if (t[i] == '"')
                in_string = false;
        } else if (t[i] == '"') {
            in_string = true;
        } else if (t[i] == '[' || t[i] == '{') {
            if (++depth > RLY_JSON_MAX_DEPTH)
                return shl_fail(e, SHL_EINVAL, "", "nested deeper than %d levels (at byte %zu)", RLY_JSON_MAX_DEPTH, i);
        } else if (t[i] == ']' || t[i] == '}') {
            depth--;
        }
    }
    return SHL_OK;
}

/* For messages: what a value is. (mission.c has the same words in a static switch; a
 * shared JSON helper would serve both.) */
static const char *type_name(const json_t *v)
{
    static const char *const names[] = {[JSON_OBJECT] = "an object", [JSON_ARRAY] = "an array",
                                        [JSON_STRING] = "a string",  [JSON_INTEGER] = "a number",
                                        [JSON_REAL] = "a number",    [JSON_TRUE] = "a boolean",
                                        [JSON_FALSE] = "a boolean",  [JSON_NULL] = "null"};
    return names[json_typeof(v)];
}

/* The JSON path of key inside the frame at `at` ("" for a lone frame). */
static void json_path(char *buf, size_t size, const char *at, const char *key)
{
    if (*at)
        snprintf(buf, size, "%.40s.%.40s", at, key);
    else
        snprintf(buf, size, "%.80s", key);
}

int rly_valid_name(const char *s, size_t max)
{
    size_t n = s ? strlen(s) : 0;
    return n >= 1 && n <= max &&
           s[strspn(s, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-")] == '\0';
}

static shl_code frame_vehicle(const json_t *v, const char *path, rly_fix *f, shl_err *e)
{
    const char *s = json_string_value(v);
    if (!s)
        return shl_fail(e, SHL_EINVAL, path, "must be a string, got %s", type_name(v));
    size_t n = strlen(s);
    if (n != json_string_length(v) || !rly_valid_name(s, RLY_NAME_MAX))
        return shl_fail(e, SHL_EINVAL, path, "must be 1..%d letters, digits, '.', '_' or '-'", RLY_NAME_MAX);
    memcpy(f->vehicle, s, n + 1);
    f->has |= RLY_HAS_VEHICLE;
    return SHL_OK;
}

static shl_code frame_time(const json_t *v, const char *path, rly_fix *f, shl_err *e)
{
    double t;
    if (json_is_string(v)) {
        if (!iso_utc(json_string_value(v), &t))
            return shl_fail(e, SHL_EINVAL, path, "\"%.40s\" is not ISO 8601 UTC such as 2024-05-01T12:00:00.25Z",
                            json_string_value(v));
    } else if (json_is_number(v)) {
        t = json_number_value(v);
    } else {
        return shl_fail(e, SHL_EINVAL, path, "must be an ISO 8601 UTC string or POSIX seconds, got %s", type_name(v));
    }
    if (!(t >= RLY_MIN_T_S && t < RLY_MAX_T_S))
        return shl_fail(e, SHL_EINVAL, path, "%.17g s is outside 1980-01-01 .. 2100-01-01 UTC", t);
    f->t_s = t;
    f->tod_s = fmod(t, DAY_S);
    return SHL_OK;
}

/* One frame object into *f; at is its path ("" or "frames[i]"). */
static shl_code parse_frame(json_t *o, const char *at, rly_fix *f, shl_err *e)
{
    char path[96];
    const char *key;
    json_t *v;
    rly_fix_clear(f);
    if (!json_is_object(o))
        return shl_fail(e, SHL_EINVAL, at, "a frame is an object, got %s", type_name(o));
    json_object_foreach(o, key, v) {
        shl_code rc = SHL_OK;
        json_path(path, sizeof path, at, key);
        if (strcmp(key, "vehicle") == 0) {
            rc = frame_vehicle(v, path, f, e);
        } else if (strcmp(key, "t") == 0) {
            rc = frame_time(v, path, f, e);
        } else {
            size_t i = 0;
            while (i < N_REALS && !(reals[i].in_json && strcmp(reals[i].key, key) == 0))
                i++;
            if (i == N_REALS)
                return shl_fail(e, SHL_EINVAL, path, "unknown key; a frame takes vehicle, t, lat, lon, depth_m, "
                                                     "altitude_m, heading_deg, speed_mps, course_deg");
            const real_field *r = &reals[i];
            double x = json_number_value(v);
            if (!json_is_number(v))
                rc = shl_fail(e, SHL_EINVAL, path, "must be a number, got %s", type_name(v));
            else if (!(x >= r->lo && x <= r->hi))
                rc = shl_fail(e, SHL_EINVAL, path, "%g is out of range [%g, %g]", x, r->lo, r->hi);
            else
                *real_at(f, r) = x;
        }
        if (rc != SHL_OK)
            return rc;
    }
    if (isnan(f->t_s)) {
        json_path(path, sizeof path, at, "t");
        return shl_fail(e, SHL_EINVAL, path, "missing: every frame needs its UTC time");
    }
    if (isnan(f->lat_deg) != isnan(f->lon_deg)) {
        json_path(path, sizeof path, at, isnan(f->lat_deg) ? "lat" : "lon");
        return shl_fail(e, SHL_EINVAL, path, "missing: a position takes both lat and lon");
    }
    settle(f);
    return SHL_OK;
}

/* The frames of a parsed document into out (which holds nothing yet). */
static shl_code parse_frames(json_t *root, rly_batch *out, shl_err *e)
{
    if (!json_is_object(root))
        return shl_fail(e, SHL_EINVAL, "", "the body is a frame object or {\"frames\": [...]}, got %s",
                        type_name(root));
    json_t *frames = json_object_get(root, "frames");
    size_t n = frames ? json_array_size(frames) : 1;
    if (frames) {
        const char *key;
        json_t *v;
        json_object_foreach(root, key, v) {
            if (strcmp(key, "frames") != 0)
                return shl_fail(e, SHL_EINVAL, key, "unknown key beside \"frames\" (each frame carries its own fields)");
        }
        if (!json_is_array(frames))
            return shl_fail(e, SHL_EINVAL, "frames", "must be an array of frame objects, got %s", type_name(frames));
        if (n == 0)
            return shl_fail(e, SHL_EINVAL, "frames", "empty: give at least one frame");
        if (n > RLY_MAX_FIXES)
            return shl_fail(e, SHL_ERANGE, "frames", "%zu frames; at most %d in one batch", n, RLY_MAX_FIXES);
    }
    out->fix = malloc(n * sizeof *out->fix);
    if (!out->fix)
        return shl_fail(e, SHL_ENOMEM, "", "no memory for %zu fixes", n);
    for (size_t i = 0; i < n; i++) {
        char at[32] = "";
        if (frames)
            snprintf(at, sizeof at, "frames[%zu]", i);
        shl_code rc = parse_frame(frames ? json_array_get(frames, i) : root, at, &out->fix[i], e);
        if (rc != SHL_OK)
            return rc;
        out->n = out->sentences = (int)i + 1;
    }
    return SHL_OK;
}

shl_code rly_parse_json(const char *text, size_t len, rly_batch *out, shl_err *e)
{
    if (!out)
        return shl_fail(e, SHL_EINVAL, "", "no batch given");
    memset(out, 0, sizeof *out);
    if (!text || len == 0)
        return shl_fail(e, SHL_EINVAL, "", "empty body");
    if (len > RLY_MAX_BYTES)
        return shl_fail(e, SHL_ERANGE, "", "body is %zu bytes; at most %u", len, (unsigned)RLY_MAX_BYTES);
    shl_code rc = check_depth(text, len, e);
    if (rc != SHL_OK)
        return rc;
    json_error_t je;
    json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES, &je);
    if (!root)
        return shl_fail(e, SHL_EINVAL, "", "not valid JSON at line %d column %d: %s", je.line, je.column, je.text);
    rc = parse_frames(root, out, e);
    json_decref(root);
    if (rc != SHL_OK)
        rly_batch_free(out);
    return rc;
}

/* ---- the record as JSON ---------------------------------------------------------------- */

json_t *rly_fix_json(const rly_fix *f)
{
    json_t *o = f ? json_object() : NULL;
    if (!o)
        return NULL;
    int failed = 0; /* a _new setter fails on a NULL value (no memory, a name not UTF-8) */
    if (f->has & RLY_HAS_VEHICLE)
        failed |= json_object_set_new(o, "vehicle", json_string(f->vehicle));
    if (f->has & RLY_HAS_TIME)
        failed |= json_object_set_new(o, "t_s", json_real(f->t_s));
    else if (f->has & RLY_HAS_TOD)
        failed |= json_object_set_new(o, "tod_s", json_real(f->tod_s));
    for (size_t i = 0; i < N_REALS; i++)
        if ((f->has & reals[i].bit) && isfinite(real_of(f, &reals[i])))
            failed |= json_object_set_new(o, reals[i].key, json_real(real_of(f, &reals[i])));
    if (f->has & RLY_HAS_QUALITY)
        failed |= json_object_set_new(o, "quality", json_integer(f->quality));
    if (f->has & RLY_HAS_SATS)
        failed |= json_object_set_new(o, "satellites", json_integer(f->satellites));
    if (f->has & RLY_HAS_MODE)
        failed |= json_object_set_new(o, "mode", json_string(f->mode));
    if (f->has & RLY_HAS_ARMED)
        failed |= json_object_set_new(o, "armed", json_boolean(f->armed));
    failed |= json_object_set_new(o, "valid", json_boolean(f->valid));
    if (failed) {
        json_decref(o);
        return NULL;
    }
    return o;
}
