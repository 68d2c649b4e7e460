/* SPDX-License-Identifier: MIT
 * test_relay.c — relayed telemetry: the classic GGA/RMC vectors and HDT/VTG/DPT/DBT
 * sentences (checksums computed independently) merge into one fix per epoch with the
 * units converted (knots, km/h, feet, fathoms) and hemispheres signed; dates carry on
 * over midnight; "no fix" is kept but flagged; unknown sentences are counted; a bad
 * checksum, truncated sentence, malformed or non-decimal field, overlong line, garbage
 * or NUL byte or too many lines rejects the whole batch naming line and field; the JSON
 * form reads good frames and names the field of every bad one; a record's JSON carries
 * only what is present. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../server/relay.h"
#include "../test_util.h"

#define KN (1852.0 / 3600.0)
#define T_19940323_123519 764426119.0 /* calendar.timegm((1994, 3, 23, 12, 35, 19)) */

/* The classic epoch (gpsd's "NMEA Revealed" vectors) with a heading and a VTG. */
static const char *const classic[] = {
    "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47",
    "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A",
    "$GPHDT,086.2,T*39",
    "$GPVTG,084.4,T,087.5,M,022.4,N,041.5,K,A*25",
};

/* An input and the field its error must name. */
typedef struct text_field {
    const char *text;
    const char *field;
} text_field;

typedef shl_code (*parser)(const char *text, size_t len, rly_batch *out, shl_err *e);

/* text (NUL-terminated) must parse; the batch is the caller's to free. */
static rly_batch parses(parser p, const char *text)
{
    rly_batch b;
    shl_err e;
    shl_code rc = p(text, strlen(text), &b, &e);
    ck_assert_msg(rc == SHL_OK, "%.80s\n-> %s: %s", text, e.field, e.msg);
    return b;
}

/* text[0 .. len) must fail with code, naming field, and leave the batch empty. */
static void fails_len(parser p, const char *text, size_t len, shl_code code, const char *field)
{
    rly_batch b;
    shl_err e;
    shl_err_clear(&e);
    shl_code rc = p(text, len, &b, &e);
    ck_assert_msg(rc == code, "%.80s\n-> %s (%s: %s), expected %s", text, shl_code_name(rc), e.field, e.msg,
                  shl_code_name(code));
    ck_assert_msg(strcmp(e.field, field) == 0, "%.80s\n-> field \"%s\" (%s), expected \"%s\"", text, e.field, e.msg,
                  field);
    ck_assert_msg(e.msg[0] != '\0', "no message for %s", field);
    ck_assert_ptr_null(b.fix);
    ck_assert_int_eq(b.n, 0);
}

static void fails(parser p, const char *text, shl_code code, const char *field)
{
    fails_len(p, text, strlen(text), code, field);
}

/* Lines joined with sep (and a final one). */
static char *join(const char *const *lines, size_t n, const char *sep)
{
    size_t len = 1;
    for (size_t i = 0; i < n; i++)
        len += strlen(lines[i]) + strlen(sep);
    char *s = malloc(len), *p = s;
    for (size_t i = 0; i < n; i++)
        p += sprintf(p, "%s%s", lines[i], sep);
    return s;
}

/* Appends "$body*HH\n" at p (checksum computed here, for generated lines); returns the
 * bytes written. */
static size_t put_sentence(char *p, const char *body)
{
    unsigned sum = 0;
    for (const char *c = body; *c; c++)
        sum ^= (unsigned char)*c;
    return (size_t)sprintf(p, "$%s*%02X\n", body, sum);
}

START_TEST(classic_epoch_merges_into_one_fix)
{
    char *text = join(classic, 4, "\r\n");
    rly_batch b = parses(rly_parse_nmea, text);
    ck_assert_int_eq(b.n, 1);
    ck_assert_int_eq(b.sentences, 4);
    ck_assert_int_eq(b.skipped, 0);
    const rly_fix *f = &b.fix[0];
    ck_assert(f->valid);
    ck_assert_uint_eq(f->has, RLY_HAS_TIME | RLY_HAS_TOD | RLY_HAS_POS | RLY_HAS_HEADING | RLY_HAS_COURSE |
                                  RLY_HAS_SPEED | RLY_HAS_HEIGHT | RLY_HAS_QUALITY | RLY_HAS_SATS | RLY_HAS_HDOP);
    ck_assert_str_eq(f->vehicle, "");
    ck_assert_double_eq_tol(f->t_s, T_19940323_123519, 1e-6); /* RMC's date + the epoch's time */
    ck_assert_double_eq_tol(f->tod_s, 12 * 3600 + 35 * 60 + 19, 1e-9);
    ck_assert_double_eq_tol(f->lat_deg, 48 + 7.038 / 60, 1e-12);
    ck_assert_double_eq_tol(f->lon_deg, 11 + 31.0 / 60, 1e-12);
    ck_assert_int_eq(f->quality, 1);
    ck_assert_int_eq(f->satellites, 8);
    ck_assert_double_eq_tol(f->hdop, 0.9, 1e-12);
    ck_assert_double_eq_tol(f->height_msl_m, 545.4, 1e-12);
    ck_assert_double_eq_tol(f->heading_deg, 86.2, 1e-12);
    ck_assert_double_eq_tol(f->course_deg, 84.4, 1e-12); /* RMC's and VTG's agree */
    ck_assert_double_eq_tol(f->speed_mps, 22.4 * KN, 1e-12);
    ck_assert(isnan(f->depth_m) && isnan(f->altitude_m));
    rly_batch_free(&b);
    ck_assert_ptr_null(b.fix);
    free(text);

    /* the next second, GGA only (LF endings): a second fix, dated by the RMC before it */
    const char *two[] = {classic[0], classic[1], classic[2], classic[3],
                         "$GPGGA,123520,4807.040,N,01131.002,E,1,08,0.9,545.5,M,46.9,M,,*41"};
    text = join(two, 5, "\n");
    b = parses(rly_parse_nmea, text);
    ck_assert_int_eq(b.n, 2);
    ck_assert_double_eq_tol(b.fix[1].t_s, T_19940323_123519 + 1, 1e-6);
    ck_assert_double_eq_tol(b.fix[1].lat_deg, 48 + 7.040 / 60, 1e-12);
    ck_assert(!(b.fix[1].has & (RLY_HAS_HEADING | RLY_HAS_SPEED))); /* nothing leaks from the epoch before */
    rly_batch_free(&b);
    free(text);
}
END_TEST

START_TEST(hemispheres_talkers_and_newer_fields)
{
    const char *lines[] = {
        /* gpsd's GN examples: W longitude; GGA without the DGPS fields, RMC with a mode */
        "$GNRMC,001031.00,A,4404.13993,N,12118.86023,W,0.146,,100117,,,A*7b", /* lower-case hex */
        "$GNGGA,001043.00,4404.14036,N,12118.85961,W,1,12,0.98,1113.0,M,-21.3,M*47",
        /* S latitude, DGPS, an II heading */
        "$GPGGA,000001,3351.000,S,15112.000,E,2,10,1.1,12.0,M,,M,,*73",
        "$IIHDT,274.07,T*14",
    };
    char *text = join(lines, 4, "\r\n");
    rly_batch b = parses(rly_parse_nmea, text);
    ck_assert_int_eq(b.n, 3);
    ck_assert_double_eq_tol(b.fix[0].t_s, 1484007031.0, 1e-6); /* 2017-01-10T00:10:31Z */
    ck_assert_double_eq_tol(b.fix[0].lat_deg, 44 + 4.13993 / 60, 1e-12);
    ck_assert_double_eq_tol(b.fix[0].lon_deg, -(121 + 18.86023 / 60), 1e-12);
    ck_assert_double_eq_tol(b.fix[0].speed_mps, 0.146 * KN, 1e-12);
    ck_assert(!(b.fix[0].has & RLY_HAS_COURSE)); /* empty field: no data */
    ck_assert_double_eq_tol(b.fix[1].lon_deg, -(121 + 18.85961 / 60), 1e-12);
    ck_assert_double_eq_tol(b.fix[1].t_s, 1484007043.0, 1e-6); /* dated by the RMC before it */
    ck_assert_int_eq(b.fix[1].satellites, 12);
    ck_assert_double_eq_tol(b.fix[1].height_msl_m, 1113.0, 1e-12);
    ck_assert_double_eq_tol(b.fix[2].lat_deg, -(33 + 51.0 / 60), 1e-12);
    ck_assert_double_eq_tol(b.fix[2].lon_deg, 151 + 12.0 / 60, 1e-12);
    ck_assert_int_eq(b.fix[2].quality, 2);
    ck_assert_double_eq_tol(b.fix[2].heading_deg, 274.07, 1e-12);
    /* 00:00:01 after 00:10:43 on 2017-01-10 is not past midnight: the clock fell by less than 12 h */
    ck_assert_double_eq_tol(b.fix[2].t_s, 1484006401.0, 1e-6);
    rly_batch_free(&b);
    free(text);
}
END_TEST

START_TEST(units_knots_kmh_feet_fathoms_and_transducer)
{
    static const struct {
        const char *line;
        unsigned bit;
        double expect;
    } cases[] = {
        {"$GPVTG,084.4,T,087.5,M,022.4,N,041.5,K,A*25", RLY_HAS_SPEED, 22.4 * KN}, /* knots win over km/h */
        {"$GPVTG,090.0,T,,M,,N,18.0,K,A*13", RLY_HAS_SPEED, 5.0},                   /* km/h only */
        {"$GPVTG,045.0,044.0,,036.0*78", RLY_HAS_SPEED, 10.0},                      /* old form, km/h */
        {"$GPVTG,045.0,044.0,,036.0*78", RLY_HAS_COURSE, 45.0},
        {"$SDDBT,7.8,f,2.4,M,1.3,F*0D", RLY_HAS_ALTITUDE, 2.4},  /* metres win */
        {"$SDDBT,32.8,f,,M,,F*3F", RLY_HAS_ALTITUDE, 32.8 * 0.3048},
        {"$SDDBT,,f,,M,5.0,F*03", RLY_HAS_ALTITUDE, 5.0 * 1.8288},
        {"$INDPT,2.3,0.0*46", RLY_HAS_ALTITUDE, 2.3},
        {"$SDDPT,5.2,-0.3*7E", RLY_HAS_ALTITUDE, 4.9}, /* keel offset: clearance of the lowest point */
        {"$SDDPT,5.2,1.5*54", RLY_HAS_ALTITUDE, 5.2},  /* waterline offset: ignored on an AUV */
        {"$SDDPT,0.2,-0.5*7D", RLY_HAS_ALTITUDE, 0.0}, /* keel below the bottom: on it */
        {"$GPHDT,360.0,T*30", RLY_HAS_HEADING, 0.0},   /* 360 is 0 */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        rly_batch b = parses(rly_parse_nmea, cases[i].line);
        ck_assert_int_eq(b.n, 1);
        ck_assert_msg(b.fix[0].has & cases[i].bit, "%s", cases[i].line);
        double got = cases[i].bit == RLY_HAS_SPEED      ? b.fix[0].speed_mps
                     : cases[i].bit == RLY_HAS_COURSE   ? b.fix[0].course_deg
                     : cases[i].bit == RLY_HAS_HEADING  ? b.fix[0].heading_deg
                                                        : b.fix[0].altitude_m;
        ck_assert_msg(fabs(got - cases[i].expect) < 1e-9, "%s: %.12g, expected %.12g", cases[i].line, got,
                      cases[i].expect);
        ck_assert(!(b.fix[0].has & (RLY_HAS_TOD | RLY_HAS_DEPTH))); /* untimed; never the vehicle's depth */
        rly_batch_free(&b);
    }
}
END_TEST

START_TEST(untimed_sentences_join_the_epoch_and_dates_pass_midnight)
{
    const char *lines[] = {
        "$SDDPT,5.2,-0.3*7E", /* before any time: takes the first one that comes */
        "$GPGGA,235959,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*4B",
        "$GPRMC,235959,A,4807.038,N,01131.000,E,022.4,084.4,311299,003.1,W*68",
        "$GPGGA,000000,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*4A",
        "$GPHDT,086.2,T*39", /* after 00:00:00: belongs to it */
    };
    char *text = join(lines, 5, "\n");
    rly_batch b = parses(rly_parse_nmea, text);
    ck_assert_int_eq(b.n, 2);
    ck_assert_double_eq_tol(b.fix[0].t_s, 946684799.0, 1e-6); /* 1999-12-31T23:59:59Z */
    ck_assert_double_eq_tol(b.fix[0].altitude_m, 4.9, 1e-12);
    ck_assert(!(b.fix[0].has & RLY_HAS_HEADING));
    ck_assert_double_eq_tol(b.fix[1].t_s, 946684800.0, 1e-6); /* the next day, from the carried date */
    ck_assert_double_eq_tol(b.fix[1].heading_deg, 86.2, 1e-12);
    ck_assert(!(b.fix[1].has & RLY_HAS_ALTITUDE));
    rly_batch_free(&b);
    free(text);

    /* no date anywhere: only the seconds of day, and said so */
    b = parses(rly_parse_nmea, classic[0]);
    ck_assert_uint_eq(b.fix[0].has & (RLY_HAS_TIME | RLY_HAS_TOD), RLY_HAS_TOD);
    ck_assert(isnan(b.fix[0].t_s));
    ck_assert_double_eq_tol(b.fix[0].tod_s, 45319.0, 1e-9);
    rly_batch_free(&b);
}
END_TEST

START_TEST(no_fix_is_kept_but_flagged)
{
    static const char *const lines[] = {
        "$GPRMC,123600,V,,,,,,,230394,,,N*5A",                          /* status V, mode N */
        "$GPGGA,123519,4807.038,N,01131.000,E,0,00,99.99,,M,,M,,*7C", /* quality 0 */
    };
    for (int i = 0; i < 2; i++) {
        rly_batch b = parses(rly_parse_nmea, lines[i]);
        ck_assert_int_eq(b.n, 1);
        ck_assert(!b.fix[0].valid);
        ck_assert(b.fix[0].has & RLY_HAS_TOD);
        json_t *j = rly_fix_json(&b.fix[0]);
        ck_assert(json_is_false(json_object_get(j, "valid")));
        json_decref(j);
        rly_batch_free(&b);
    }
    /* one invalid sentence makes the merged epoch invalid */
    const char *epoch[] = {"$GPGGA,123519,4807.038,N,01131.000,E,0,00,99.99,,M,,M,,*7C", classic[1]};
    char *text = join(epoch, 2, "\n");
    rly_batch b = parses(rly_parse_nmea, text);
    ck_assert_int_eq(b.n, 1);
    ck_assert(!b.fix[0].valid);
    ck_assert(b.fix[0].has & RLY_HAS_TIME);
    rly_batch_free(&b);
    free(text);
}
END_TEST

START_TEST(unknown_sentences_are_counted_not_errors)
{
    const char *lines[] = {
        "$GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00*74",
        "",
        "$PGRME,15.0,M,45.0,M,25.0,M*1C",
        "!AIVDM,1,1,,B,177KQJ5000G?tO`K>RA1wUbN0TKH,0*5C",
        classic[0],
        "",
    };
    char *text = join(lines, 6, "\r\n");
    rly_batch b = parses(rly_parse_nmea, text);
    ck_assert_int_eq(b.n, 1);
    ck_assert_int_eq(b.sentences, 4);
    ck_assert_int_eq(b.skipped, 3);
    rly_batch_free(&b);
    free(text);
    /* only unknown ones: no fix, and no error */
    b = parses(rly_parse_nmea, lines[0]);
    ck_assert_int_eq(b.n, 0);
    ck_assert_int_eq(b.skipped, 1);
    rly_batch_free(&b);
    /* even a skipped sentence's checksum is checked */
    fails(rly_parse_nmea, "$PGRME,15.0,M,45.0,M,25.0,M*1D", SHL_EINVAL, "line 1: checksum");
}
END_TEST

START_TEST(framing_errors_name_the_line)
{
    static const text_field cases[] = {
        {"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*48", "line 1: checksum"}, /* bad */
        {"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,", "line 1: checksum"},    /* missing */
        {"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*4", "line 1: checksum"},  /* one digit */
        {"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47 ", "line 1: checksum"}, /* trailing */
        {"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*G7", "line 1: checksum"},
        {"$GPHDT,274.07,T*03\nGPHDT,274.07,T*03", "line 2"},                       /* no '$' */
        {"\n\n$GP1GA,1*3D", "line 3: address"},                                    /* digit in the type */
        {"$gphdt,274.07,T*23", "line 1: address"},                                 /* lower case */
        {"$GPGGA,123519,4807.038,N*27", "line 1: GGA"},                            /* truncated, fields */
        {"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\n$GPGGA,123519,4807.0", "line 2: checksum"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        fails(rly_parse_nmea, cases[i].text, SHL_EINVAL, cases[i].field);
}
END_TEST

START_TEST(malformed_fields_name_line_and_field)
{
    static const text_field cases[] = {
        {"$GPGGA,123519,48x7.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*0F", "GGA latitude"},
        {"$GPGGA,123519,4867.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*41", "GGA latitude"},  /* 67 minutes */
        {"$GPGGA,123519,9100.000,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*4F", "GGA latitude"},  /* 91° */
        {"$GPGGA,123519,4807.038,X,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*51", "GGA latitude hemisphere"},
        {"$GPGGA,123519,4807.038,N,,E,1,08,0.9,545.4,M,46.9,M,,*6B", "GGA longitude"}, /* lat without lon */
        {"$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,300294,003.1,W*69", "RMC date"}, /* 30 February */
        {"$GPRMC,256000,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*66", "RMC time"},
        {"$GPRMC,123519,,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*2B", "RMC status"},
        {"$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W,X*1E", "RMC mode"},
        {"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,F,46.9,M,,*4C", "GGA altitude unit"},
        {"$GPGGA,123519,4807.038,N,01131.000,E,1,8.5,0.9,545.4,M,46.9,M,,*6C", "GGA satellites"},
        {"$GPVTG,084.4,T,087.5,M,022.4*4F", "VTG"}, /* the lettered form cut short */
        {"$SDDBT,7.8,M,2.4,M,1.3,F*26", "DBT depth feet unit"},
        /* NMEA numbers are plain decimals: nothing strtod would also take */
        {"$GPHDT,nan,T*7A", "HDT heading"},
        {"$GPHDT,inf,T*7A", "HDT heading"},
        {"$GPHDT,0x1p4,T*26", "HDT heading"},
        {"$GPHDT,1e2,T*7D", "HDT heading"},
        {"$GPHDT,+86.0,T*20", "HDT heading"},
        {"$GPHDT, 86.0,T*2B", "HDT heading"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        /* two good lines first: the error names line 3, and nothing of lines 1–2 comes back */
        const char *lines[] = {classic[0], classic[1], cases[i].text};
        char *text = join(lines, 3, "\r\n"), field[96];
        snprintf(field, sizeof field, "line 3: %s", cases[i].field);
        fails(rly_parse_nmea, text, SHL_EINVAL, field);
        free(text);
    }
    /* the message says what is wrong */
    shl_err e;
    rly_batch b;
    ck_assert_int_eq(rly_parse_nmea("$GPHDT,nan,T*7A", 15, &b, &e), SHL_EINVAL);
    ck_assert_msg(strstr(e.msg, "\"nan\"") != NULL, "%s", e.msg);
}
END_TEST

START_TEST(line_byte_and_batch_limits)
{
    /* a line of 128 bytes is taken, 129 is not (a proprietary sentence padded out) */
    char body[160], line[200];
    for (int n = 128; n <= 129; n++) {
        memset(body, 'A', sizeof body);
        memcpy(body, "PXXXX,", 6);
        body[n - 4] = '\0'; /* '$' + body + "*HH" = n bytes */
        size_t len = put_sentence(line, body);
        ck_assert_int_eq(len, (size_t)n + 1);
        if (n == 128) {
            rly_batch b = parses(rly_parse_nmea, line);
            ck_assert_int_eq(b.skipped, 1);
            rly_batch_free(&b);
        } else {
            fails(rly_parse_nmea, line, SHL_ERANGE, "line 1");
        }
    }
    /* garbage, 8-bit bytes, a NUL inside a sentence, a lone CR */
    fails(rly_parse_nmea, "$GPHDT,274.07,T*03\n\xff\xfegarbage\n", SHL_EINVAL, "line 2");
    static const char nul[] = "$GPHDT,27\0004.07,T*03\n";
    fails_len(rly_parse_nmea, nul, sizeof nul - 1, SHL_EINVAL, "line 1");
    fails(rly_parse_nmea, "$GPHDT,274.07,T*03\r$GPHDT,274.07,T*03\n", SHL_EINVAL, "line 1");
    /* empty */
    fails(rly_parse_nmea, "", SHL_EINVAL, "");
    fails(rly_parse_nmea, "\r\n\n", SHL_EINVAL, "");

    /* 10,000 lines, each its own epoch: 10,000 fixes; one line more is refused */
    char *text = malloc(10001 * 80), *p = text;
    for (int i = 0; i < 10000; i++) {
        snprintf(body, sizeof body, "GPGGA,%02d%02d%02d,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,", i / 3600,
                 i / 60 % 60, i % 60);
        p += put_sentence(p, body);
    }
    rly_batch b = parses(rly_parse_nmea, text);
    ck_assert_int_eq(b.n, RLY_MAX_FIXES);
    ck_assert_double_eq_tol(b.fix[9999].tod_s, 9999, 1e-9);
    rly_batch_free(&b);
    p += put_sentence(p, "GPHDT,274.07,T");
    fails(rly_parse_nmea, text, SHL_ERANGE, "");
    free(text);

    /* and bytes: over RLY_MAX_BYTES is refused before any is read */
    size_t big = RLY_MAX_BYTES + 1;
    char *blank = malloc(big);
    memset(blank, '\n', big);
    fails_len(rly_parse_nmea, blank, big, SHL_ERANGE, "");
    fails_len(rly_parse_json, blank, big, SHL_ERANGE, "");
    free(blank);
}
END_TEST

START_TEST(json_frames_are_read)
{
    rly_batch b = parses(rly_parse_json, "{\"vehicle\": \"auv-1\", \"t\": 1714564800.25, \"lat\": 48.1173, "
                                         "\"lon\": -11.5, \"depth_m\": 12.5, \"altitude_m\": 3.2, "
                                         "\"heading_deg\": 360, \"speed_mps\": 1.5, \"course_deg\": 80}");
    ck_assert_int_eq(b.n, 1);
    const rly_fix *f = &b.fix[0];
    ck_assert(f->valid);
    ck_assert_uint_eq(f->has, RLY_HAS_VEHICLE | RLY_HAS_TIME | RLY_HAS_TOD | RLY_HAS_POS | RLY_HAS_DEPTH |
                                  RLY_HAS_ALTITUDE | RLY_HAS_HEADING | RLY_HAS_SPEED | RLY_HAS_COURSE);
    ck_assert_str_eq(f->vehicle, "auv-1");
    ck_assert_double_eq_tol(f->t_s, 1714564800.25, 1e-9);
    ck_assert_double_eq_tol(f->tod_s, 43200.25, 1e-9);
    ck_assert_double_eq_tol(f->lon_deg, -11.5, 1e-12);
    ck_assert_double_eq_tol(f->depth_m, 12.5, 1e-12);
    ck_assert_double_eq_tol(f->heading_deg, 0, 1e-12);
    ck_assert_int_eq(f->quality, -1);
    rly_batch_free(&b);

    b = parses(rly_parse_json, "{\"frames\": [{\"t\": \"1994-03-23T12:35:19Z\", \"depth_m\": -0.2},"
                               " {\"t\": \"1994-03-23T12:35:19.125+00:00\", \"vehicle\": \"b\"},"
                               " {\"t\": 764426120}]}");
    ck_assert_int_eq(b.n, 3);
    ck_assert_int_eq(b.sentences, 3);
    ck_assert_double_eq_tol(b.fix[0].t_s, T_19940323_123519, 1e-9);
    ck_assert_double_eq_tol(b.fix[0].depth_m, -0.2, 1e-12);
    ck_assert(!(b.fix[0].has & (RLY_HAS_VEHICLE | RLY_HAS_POS)));
    ck_assert_double_eq_tol(b.fix[1].t_s, T_19940323_123519 + 0.125, 1e-9);
    ck_assert_str_eq(b.fix[1].vehicle, "b");
    ck_assert_double_eq_tol(b.fix[2].t_s, T_19940323_123519 + 1, 1e-9);
    rly_batch_free(&b);
    b = parses(rly_parse_json, "{\"t\": \"2000-02-29T23:59:60Z\"}"); /* a leap day, a leap second */
    ck_assert_double_eq_tol(b.fix[0].t_s, 951868800.0, 1e-9);
    rly_batch_free(&b);
}
END_TEST

START_TEST(json_bad_input_names_the_field)
{
    static const struct {
        const char *text;
        shl_code code;
        const char *field;
    } cases[] = {
        {"{\"t\": 1714564800, \"speed\": 1}", SHL_EINVAL, "speed"},
        {"{\"frames\": [{\"t\": 1714564800}, {\"t\": 1714564800, \"speed\": 1}]}", SHL_EINVAL, "frames[1].speed"},
        {"{\"t\": 1714564800, \"lat\": 91, \"lon\": 0}", SHL_EINVAL, "lat"},
        {"{\"t\": 1714564800, \"lat\": 1, \"lon\": -180.5}", SHL_EINVAL, "lon"},
        {"{\"t\": 1714564800, \"lat\": 1}", SHL_EINVAL, "lon"},
        {"{\"frames\": [{\"t\": 1714564800, \"lon\": 1}]}", SHL_EINVAL, "frames[0].lat"},
        {"{\"t\": 1714564800, \"depth_m\": \"12\"}", SHL_EINVAL, "depth_m"},
        {"{\"t\": 1714564800, \"depth_m\": 11001}", SHL_EINVAL, "depth_m"},
        {"{\"t\": 1714564800, \"altitude_m\": -1}", SHL_EINVAL, "altitude_m"},
        {"{\"t\": 1714564800, \"heading_deg\": 361}", SHL_EINVAL, "heading_deg"},
        {"{\"t\": 1714564800, \"course_deg\": -1}", SHL_EINVAL, "course_deg"},
        {"{\"t\": 1714564800, \"speed_mps\": 101}", SHL_EINVAL, "speed_mps"},
        {"{\"t\": 1714564800, \"speed_mps\": true}", SHL_EINVAL, "speed_mps"},
        {"{\"lat\": 1, \"lon\": 1}", SHL_EINVAL, "t"},
        {"{\"frames\": [{\"t\": 1714564800}, {}]}", SHL_EINVAL, "frames[1].t"},
        {"{\"t\": 0}", SHL_EINVAL, "t"},
        {"{\"t\": 5e9}", SHL_EINVAL, "t"},
        {"{\"t\": \"2024-05-01T12:00:00+02:00\"}", SHL_EINVAL, "t"}, /* UTC only */
        {"{\"t\": \"2024-05-01T12:00:00\"}", SHL_EINVAL, "t"},
        {"{\"t\": \"2023-02-29T12:00:00Z\"}", SHL_EINVAL, "t"},
        {"{\"t\": \"2024-05-01 12:00:00Z\"}", SHL_EINVAL, "t"},
        {"{\"t\": \"2024-05-01T12:00:00.Z\"}", SHL_EINVAL, "t"},
        {"{\"t\": [1714564800]}", SHL_EINVAL, "t"},
        {"{\"t\": 1714564800, \"vehicle\": \"auv 1\"}", SHL_EINVAL, "vehicle"},
        {"{\"t\": 1714564800, \"vehicle\": \"\"}", SHL_EINVAL, "vehicle"},
        {"{\"t\": 1714564800, \"vehicle\": \"a-name-longer-than-thirty-two-bytes\"}", SHL_EINVAL, "vehicle"},
        {"{\"t\": 1714564800, \"vehicle\": 7}", SHL_EINVAL, "vehicle"},
        {"{\"frames\": [{\"t\": 1714564800}], \"vehicle\": \"a\"}", SHL_EINVAL, "vehicle"},
        {"{\"frames\": {\"t\": 1714564800}}", SHL_EINVAL, "frames"},
        {"{\"frames\": []}", SHL_EINVAL, "frames"},
        {"{\"frames\": [7]}", SHL_EINVAL, "frames[0]"},
        {"[{\"t\": 1714564800}]", SHL_EINVAL, ""},
        {"{\"t\": 1714564800, \"t\": 1714564801}", SHL_EINVAL, ""}, /* duplicate key */
        {"{\"t\": 1714564800, \"lat\": NaN, \"lon\": 0}", SHL_EINVAL, ""},
        {"{\"t\": 1714564800} trailing", SHL_EINVAL, ""},
        {"{\"t\": 1714564800, \"x\": [[[[[[[[[1]]]]]]]]]}", SHL_EINVAL, ""}, /* deeper than 8 */
        {"", SHL_EINVAL, ""},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        fails(rly_parse_json, cases[i].text, cases[i].code, cases[i].field);
    /* the depth cap looks past brackets inside strings: this one fails on t, not on depth */
    fails(rly_parse_json, "{\"t\": \"[[[[[[[[[\\\"{{{{{{{{{\"}", SHL_EINVAL, "t");
}
END_TEST

START_TEST(fix_json_carries_only_what_is_present)
{
    char *text = join(classic, 4, "\n");
    rly_batch b = parses(rly_parse_nmea, text);
    free(text);
    json_t *j = rly_fix_json(&b.fix[0]);
    ck_assert_ptr_nonnull(j);
    static const char *const keys[] = {"t_s",        "lat",          "lon",  "heading_deg", "course_deg",
                                       "speed_mps",  "height_msl_m", "hdop", "quality",     "satellites",
                                       "valid"};
    ck_assert_int_eq(json_object_size(j), sizeof keys / sizeof keys[0]);
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        ck_assert_msg(json_object_get(j, keys[i]) != NULL, "no %s", keys[i]);
    ck_assert_double_eq_tol(json_real_value(json_object_get(j, "t_s")), T_19940323_123519, 1e-6);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "satellites")), 8);
    ck_assert(json_is_true(json_object_get(j, "valid")));
    /* 13 significant digits keep t_s to the millisecond */
    char *dump = json_dumps(j, JSON_COMPACT | JSON_REAL_PRECISION(13));
    ck_assert_msg(strstr(dump, "\"t_s\":764426119.0") != NULL, "%s", dump);
    printf("relay: %s\n", dump);
    free(dump);
    json_decref(j);
    rly_batch_free(&b);

    /* only the time of day known: tod_s instead of t_s */
    b = parses(rly_parse_nmea, "$GPHDT,274.07,T*03\n$GPGGA,123519,,,,,0,00,,,M,,M,,*6B\n");
    j = rly_fix_json(&b.fix[0]);
    ck_assert_int_eq(json_object_size(j), 5); /* tod_s, heading_deg, quality, satellites, valid */
    ck_assert_double_eq_tol(json_real_value(json_object_get(j, "tod_s")), 45319, 1e-9);
    ck_assert_ptr_null(json_object_get(j, "t_s"));
    ck_assert_ptr_null(json_object_get(j, "lat"));
    json_decref(j);
    rly_batch_free(&b);

    /* a JSON frame back out: the same fields under the record's names */
    b = parses(rly_parse_json, "{\"vehicle\": \"auv-1\", \"t\": 1714564800, \"depth_m\": 12.5}");
    j = rly_fix_json(&b.fix[0]);
    ck_assert_int_eq(json_object_size(j), 4);
    ck_assert_str_eq(json_string_value(json_object_get(j, "vehicle")), "auv-1");
    ck_assert_double_eq_tol(json_real_value(json_object_get(j, "depth_m")), 12.5, 1e-12);
    json_decref(j);
    rly_batch_free(&b);

    rly_fix none;
    rly_fix_clear(&none);
    j = rly_fix_json(&none);
    ck_assert_int_eq(json_object_size(j), 1); /* "valid" alone */
    json_decref(j);
    ck_assert_ptr_null(rly_fix_json(NULL));
    rly_batch_free(NULL);
}
END_TEST

Suite *suite_relay(void)
{
    Suite *s = suite_create("relay");
    TCase *tc = tcase_create("relayed telemetry");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, classic_epoch_merges_into_one_fix);
    tcase_add_test(tc, hemispheres_talkers_and_newer_fields);
    tcase_add_test(tc, units_knots_kmh_feet_fathoms_and_transducer);
    tcase_add_test(tc, untimed_sentences_join_the_epoch_and_dates_pass_midnight);
    tcase_add_test(tc, no_fix_is_kept_but_flagged);
    tcase_add_test(tc, unknown_sentences_are_counted_not_errors);
    tcase_add_test(tc, framing_errors_name_the_line);
    tcase_add_test(tc, malformed_fields_name_line_and_field);
    tcase_add_test(tc, line_byte_and_batch_limits);
    tcase_add_test(tc, json_frames_are_read);
    tcase_add_test(tc, json_bad_input_names_the_field);
    tcase_add_test(tc, fix_json_carries_only_what_is_present);
    suite_add_tcase(s, tc);
    return s;
}
