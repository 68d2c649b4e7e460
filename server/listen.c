/* SPDX-License-Identifier: MIT
 * listen.c — the listeners of listen.h: one thread polls the MAVLink and NMEA UDP
 * sockets, the outgoing NMEA TCP connection and a wake pipe; MAVLink frames update a
 * per-system state that is stored and streamed as a relay record on each position; NMEA
 * goes through relay.c's parser (one parser for HTTP, UDP and TCP); and a mission upload
 * is a small state machine on the same thread, so the socket has one owner and the
 * protocol's timers are the poll's timeout. The HTTP thread only queues an upload and
 * waits (bounded) on a condition variable for its outcome. */
#define _GNU_SOURCE /* recvmmsg */
#include "listen.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdarg.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "auth.h"

#define MAX_ALLOW 32
#define GRAVITY 9.80665            /* standard gravity, m/s² (CGPM 1901) */
#define OUR_SYSID 255              /* a ground station's conventional system id */
#define OUR_COMPID 190             /* MAV_COMP_ID_MISSIONPLANNER */
#define TCP_BUF 8192
#define ROUND_MAX 512              /* datagrams read from one socket per poll round */
#define TOUCH_EVERY_S 1.0          /* db_relay_touch is durable: about once a second */
#define MAV_SENSOR_ROTATION_PITCH_270 25 /* a rangefinder looking down */
#define BATCH 32                   /* datagrams one recvmmsg takes */
#define FIX_TEXT 768               /* bytes of a MAVLink record's JSON, with room to spare */
#define STREAM_EVERY_S 0.05        /* a vehicle's records reach the websocket at most 20 times a second */

typedef struct allow_net {
    uint32_t net, mask;
} allow_net;

typedef struct veh {
    char name[RLY_RELAY_NAME_MAX + 1];
    char topic[HUB_TOPIC];
    rly_fix fix;                 /* the latest state */
    int have_gpi, have_press2, have_gpi_hdg, have_hb;
    uint8_t autopilot;
    uint32_t mode;
    int armed;
    struct sockaddr_in addr;     /* where it was last heard from: uploads go there */
    uint64_t last_ts[256];       /* the newest signature timestamp of each link */
    int untouched;               /* stored since the last db_relay_touch */
    double touched;
    double streamed;             /* when its last record went to the websocket */
    int pending;                 /* a newer record than that waits in msg */
    size_t msg_len;
    char msg[FIX_TEXT + 128];
} veh;

enum { ST_MAV_OK, ST_MAV_DROP, ST_NMEA_OK, ST_NMEA_DROP, N_SRC };

/* counters: written by the thread, read by /metrics */
typedef struct counters {
    _Atomic uint64_t datagrams[3];  /* mavlink-udp, nmea-udp, nmea-tcp (reads) */
    _Atomic uint64_t dropped[3][4]; /* reasons: malformed, oversize, rate, source */
    _Atomic uint64_t frames[MAV_E_SIGNATURE + 2]; /* by mav_status, + replay */
    _Atomic uint64_t stored[3];
    _Atomic uint64_t tcp_connects, uploads_ok, uploads_failed;
} counters;

enum { L_MAV, L_NUDP, L_NTCP };
enum { R_MALFORMED, R_OVERSIZE, R_RATE, R_SOURCE };
static const char *const LISTENER[] = {"mavlink-udp", "nmea-udp", "nmea-tcp"};
static const char *const REASON[] = {"malformed", "oversize", "rate", "source"};

typedef enum job_state { JOB_NONE, JOB_RUNNING, JOB_ACCEPTED, JOB_FAILED } job_state;

typedef struct job {
    int id, sysid, compid;
    mav_mission_item_int *items[2];
    int n[2];
    int phase;        /* index into items: 0 mission, 1 fence */
    int requested;    /* a request came in this phase (else our COUNT is what to resend) */
    int last_item;    /* the last item sent, −1 none */
    int sent;         /* items sent in all phases */
    int retries, tries; /* all retries; retries of the current step */
    double deadline;
    job_state state;
    int result;       /* MAV_MISSION_RESULT of the last ACK, −1 none */
    char message[200];
} job;

struct lsn {
    db *d;
    hub *h;
    int mav_fd, nudp_fd, tcp_fd, wake[2];
    int mav_port, nudp_port;
    struct sockaddr_in tcp_addr;
    int tcp_on, tcp_connecting;
    double tcp_next, tcp_backoff;
    char tcp_buf[TCP_BUF];
    size_t tcp_len;
    char nmea_relay[RLY_RELAY_NAME_MAX + 1];
    allow_net allow[MAX_ALLOW];
    int n_allow;
    auth_limiter *limiter;
    int have_key;
    uint8_t key[32];
    uint64_t out_ts;
    uint8_t out_seq;
    char names[256][RLY_RELAY_NAME_MAX + 1];
    double density, atm_pa;
    veh *v[256];
    counters c;
    struct mmsghdr mm[BATCH];
    struct iovec iov[BATCH];
    struct sockaddr_in from[BATCH];
    uint8_t rx[BATCH][LSN_MAX_DATAGRAM + 1];
    pthread_t thread;
    int running;
    pthread_mutex_t mu; /* guards job, next_job and stop */
    pthread_cond_t cv;
    job job;
    int next_job, stop, job_new;
};

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double wall(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* ---- storing, shared with POST /api/relays/{name}/telemetry ---------------------------- */

static int store_fix(db *d, hub *h, const char *relay, const char *topic, rly_fix *f, shl_err *e)
{
    if (!(f->has & RLY_HAS_VEHICLE)) {
        snprintf(f->vehicle, sizeof f->vehicle, "%.32s", relay);
        f->has |= RLY_HAS_VEHICLE;
    }
    double t = f->t_s;
    if (!(f->has & RLY_HAS_TIME)) {
        /* a time of day alone: the day whose such time is nearest to now */
        double now = floor(wall());
        double day0 = floor(now / 86400) * 86400;
        t = day0 + f->tod_s;
        if (t > now + 43200)
            t -= 86400;
        else if (t < now - 43200)
            t += 86400;
    }
    json_t *fj = rly_fix_json(f);
    char *ft = fj ? json_dumps(fj, JSON_COMPACT | JSON_REAL_PRECISION(15)) : NULL;
    json_decref(fj);
    if (!ft)
        return 0;
    int ok = db_batch_telemetry(d, 0, relay, t, 0, ft, e) == SHL_OK;
    size_t n = strlen(ft) + 128;
    char *msg = malloc(n);
    if (msg) {
        int w = snprintf(msg, n, "{\"type\":\"frame\",\"relay\":\"%s\",\"t_s\":%.3f,\"vehicles\":[%s]}", relay, t, ft);
        hub_publish(h, topic, msg, (size_t)w, 1, 0);
        free(msg);
    }
    free(ft);
    return ok;
}

shl_code lsn_store_batch(db *d, hub *h, const char *relay, rly_batch *b, int *stored, shl_err *e)
{
    char topic[HUB_TOPIC];
    snprintf(topic, sizeof topic, "relay:%.40s", relay);
    int n = 0;
    for (int i = 0; i < b->n; i++)
        n += store_fix(d, h, relay, topic, &b->fix[i], e);
    if (stored)
        *stored = n;
    return db_relay_touch(d, relay, n, e);
}

/* ---- configuration ---------------------------------------------------------------------- */

static shl_code parse_addr(const char *s, const char *field, struct sockaddr_in *a, shl_err *e)
{
    char host[256];
    const char *colon = strrchr(s, ':');
    if (!colon || colon == s || (size_t)(colon - s) >= sizeof host || !colon[1])
        return shl_fail(e, SHL_EINVAL, field, "expected HOST:PORT, got \"%.64s\"", s);
    memcpy(host, s, (size_t)(colon - s));
    host[colon - s] = '\0';
    char *end;
    long port = strtol(colon + 1, &end, 10);
    if (*end || port < 0 || port > 65535)
        return shl_fail(e, SHL_EINVAL, field, "port \"%.16s\" is not 0..65535", colon + 1);
    struct addrinfo hints = {.ai_family = AF_INET}, *res = NULL;
    if (getaddrinfo(host, NULL, &hints, &res) != 0 || !res)
        return shl_fail(e, SHL_EINVAL, field, "cannot resolve \"%.64s\" (IPv4)", host);
    memcpy(a, res->ai_addr, sizeof *a);
    freeaddrinfo(res);
    a->sin_port = htons((uint16_t)port);
    return SHL_OK;
}

static int nonblock(int fd)
{
    int fl = fcntl(fd, F_GETFL);
    return fl < 0 ? -1 : fcntl(fd, F_SETFL, fl | O_NONBLOCK);
}

static shl_code bind_udp(const char *spec, const char *field, int *fd, int *port, shl_err *e)
{
    struct sockaddr_in a;
    shl_code rc = parse_addr(spec, field, &a, e);
    if (rc)
        return rc;
    *fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (*fd < 0)
        return shl_fail(e, SHL_ESTATE, field, "socket: %s", strerror(errno));
    int big = 4 << 20; /* room for bursts: the kernel caps it at rmem_max */
    setsockopt(*fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
    if (bind(*fd, (struct sockaddr *)&a, sizeof a) != 0 || nonblock(*fd) != 0)
        return shl_fail(e, SHL_ESTATE, field, "cannot bind %.64s: %s", spec, strerror(errno));
    socklen_t sl = sizeof a;
    getsockname(*fd, (struct sockaddr *)&a, &sl);
    *port = ntohs(a.sin_port);
    return SHL_OK;
}

static shl_code parse_allow(lsn *l, const char *s, shl_err *e)
{
    while (s && *s) {
        size_t n = strcspn(s, ",");
        char buf[64];
        if (n == 0 || n >= sizeof buf || l->n_allow == MAX_ALLOW)
            return shl_fail(e, SHL_EINVAL, "listen_allow", "expected up to %d IPv4 CIDR blocks A.B.C.D/N, comma-separated", MAX_ALLOW);
        memcpy(buf, s, n);
        buf[n] = '\0';
        char *slash = strchr(buf, '/');
        long bits = 32;
        if (slash) {
            *slash = '\0';
            char *end;
            bits = strtol(slash + 1, &end, 10);
            if (*end || bits < 0 || bits > 32)
                return shl_fail(e, SHL_EINVAL, "listen_allow", "\"%s\": prefix length 0..32", buf);
        }
        struct in_addr a;
        if (inet_pton(AF_INET, buf, &a) != 1)
            return shl_fail(e, SHL_EINVAL, "listen_allow", "\"%s\" is not an IPv4 address", buf);
        uint32_t mask = bits ? 0xFFFFFFFFu << (32 - bits) : 0;
        l->allow[l->n_allow].mask = mask;
        l->allow[l->n_allow++].net = ntohl(a.s_addr) & mask;
        s += n + (s[n] == ',');
    }
    return SHL_OK;
}

static shl_code parse_names(lsn *l, const char *s, shl_err *e)
{
    while (s && *s) {
        size_t n = strcspn(s, ",");
        char buf[80];
        if (n >= sizeof buf)
            return shl_fail(e, SHL_EINVAL, "mavlink_names", "an entry is too long");
        memcpy(buf, s, n);
        buf[n] = '\0';
        char *eq = strchr(buf, '='), *end;
        long id = eq ? strtol(buf, &end, 10) : -1;
        if (!eq || end != eq || id < 1 || id > 255 || !rly_valid_name(eq + 1, RLY_NAME_MAX))
            return shl_fail(e, SHL_EINVAL, "mavlink_names", "\"%s\": expected SYSID=NAME, SYSID 1..255, NAME 1..32 of [A-Za-z0-9._-]", buf);
        snprintf(l->names[id], sizeof l->names[id], "%s", eq + 1);
        s += n + (s[n] == ',');
    }
    return SHL_OK;
}

static int hexval(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
}

static void close_fd(int *fd)
{
    if (*fd >= 0)
        close(*fd);
    *fd = -1;
}

static void *run(void *arg);

static void free_lsn(lsn *l)
{
    close_fd(&l->mav_fd);
    close_fd(&l->nudp_fd);
    close_fd(&l->tcp_fd);
    close_fd(&l->wake[0]);
    close_fd(&l->wake[1]);
    auth_limiter_free(l->limiter);
    for (int i = 0; i < 256; i++)
        free(l->v[i]);
    free(l->job.items[0]);
    free(l->job.items[1]);
    pthread_mutex_destroy(&l->mu);
    pthread_cond_destroy(&l->cv);
    free(l);
}

lsn *lsn_start(const lsn_config *c, db *d, hub *h, shl_err *e)
{
    lsn *l = calloc(1, sizeof *l);
    if (!l) {
        shl_fail(e, SHL_ENOMEM, "", "no memory for the listeners");
        return NULL;
    }
    l->d = d, l->h = h;
    l->mav_fd = l->nudp_fd = l->tcp_fd = l->wake[0] = l->wake[1] = -1;
    pthread_mutex_init(&l->mu, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&l->cv, &ca);
    pthread_condattr_destroy(&ca);
    l->density = c->density > 0 ? c->density : 1025.0;
    l->atm_pa = c->atm_pa > 0 ? c->atm_pa : 101325.0;
    snprintf(l->nmea_relay, sizeof l->nmea_relay, "%s", c->nmea_relay && *c->nmea_relay ? c->nmea_relay : "nmea");
    shl_code rc = SHL_OK;
    if (!rly_valid_name(l->nmea_relay, RLY_RELAY_NAME_MAX))
        rc = shl_fail(e, SHL_EINVAL, "nmea_relay", "a relay name is 1..40 of letters, digits, '-', '_', '.'");
    if (!rc && c->key_hex && *c->key_hex) {
        if (strlen(c->key_hex) != 64)
            rc = shl_fail(e, SHL_EINVAL, "mavlink_key", "the signing key is 64 hex digits (32 bytes), got %zu characters", strlen(c->key_hex));
        for (int i = 0; !rc && i < 32; i++) {
            int hi = hexval(c->key_hex[2 * i]), lo = hexval(c->key_hex[2 * i + 1]);
            if (hi < 0 || lo < 0)
                rc = shl_fail(e, SHL_EINVAL, "mavlink_key", "not a hex digit at %d", 2 * i + (hi >= 0));
            l->key[i] = (uint8_t)(hi << 4 | lo);
        }
        l->have_key = !rc;
    }
    if (!rc)
        rc = parse_allow(l, c->allow, e);
    if (!rc)
        rc = parse_names(l, c->names, e);
    if (!rc && c->rate > 0 && !(l->limiter = auth_limiter_new(c->rate, 2 * c->rate, e)))
        rc = SHL_ENOMEM;
    if (!rc && c->mavlink_udp && *c->mavlink_udp)
        rc = bind_udp(c->mavlink_udp, "mavlink_udp", &l->mav_fd, &l->mav_port, e);
    if (!rc && c->nmea_udp && *c->nmea_udp)
        rc = bind_udp(c->nmea_udp, "nmea_udp", &l->nudp_fd, &l->nudp_port, e);
    if (!rc && c->nmea_tcp && *c->nmea_tcp) {
        rc = parse_addr(c->nmea_tcp, "nmea_tcp", &l->tcp_addr, e);
        l->tcp_on = !rc;
        l->tcp_backoff = 0.5;
    }
    if (!rc && (pipe(l->wake) != 0 || nonblock(l->wake[0]) != 0 || nonblock(l->wake[1]) != 0))
        rc = shl_fail(e, SHL_ESTATE, "", "pipe: %s", strerror(errno));
    if (!rc && pthread_create(&l->thread, NULL, run, l) != 0)
        rc = shl_fail(e, SHL_ESTATE, "", "cannot start the listener thread");
    if (rc) {
        free_lsn(l);
        return NULL;
    }
    l->running = 1;
    return l;
}

int lsn_mavlink_port(const lsn *l) { return l ? l->mav_port : 0; }
int lsn_nmea_udp_port(const lsn *l) { return l ? l->nudp_port : 0; }

static void wake(lsn *l)
{
    char b = 1;
    ssize_t w = write(l->wake[1], &b, 1);
    (void)w; /* a full pipe already wakes the thread */
}

void lsn_stop(lsn *l)
{
    if (!l)
        return;
    pthread_mutex_lock(&l->mu);
    l->stop = 1;
    pthread_mutex_unlock(&l->mu);
    wake(l);
    if (l->running)
        pthread_join(l->thread, NULL);
    shl_err e;
    for (int i = 0; i < 256; i++)
        if (l->v[i] && l->v[i]->untouched)
            (void)db_relay_touch(l->d, l->v[i]->name, l->v[i]->untouched, &e);
    free_lsn(l);
}

/* ---- sources ------------------------------------------------------------------------------- */

/* 0 to take the datagram; else the drop reason, counted. */
static int judge_source(lsn *l, int which, const struct sockaddr_in *from, size_t n, double now)
{
    int reason = -1;
    if (n > LSN_MAX_DATAGRAM)
        reason = R_OVERSIZE;
    if (reason < 0 && l->n_allow) {
        uint32_t a = ntohl(from->sin_addr.s_addr);
        int ok = 0;
        for (int i = 0; i < l->n_allow && !ok; i++)
            ok = (a & l->allow[i].mask) == l->allow[i].net;
        if (!ok)
            reason = R_SOURCE;
    }
    if (reason < 0 && l->limiter) {
        char key[24];
        double retry;
        inet_ntop(AF_INET, &from->sin_addr, key, sizeof key);
        if (!auth_limiter_take(l->limiter, key, now, &retry))
            reason = R_RATE;
    }
    if (reason >= 0)
        atomic_fetch_add(&l->c.dropped[which][reason], 1);
    return reason >= 0;
}

/* ---- MAVLink → state → relay records --------------------------------------------------- */

static veh *vehicle(lsn *l, uint8_t sysid)
{
    if (l->v[sysid])
        return l->v[sysid];
    veh *v = calloc(1, sizeof *v);
    if (!v)
        return NULL;
    if (l->names[sysid][0])
        snprintf(v->name, sizeof v->name, "%s", l->names[sysid]);
    else
        snprintf(v->name, sizeof v->name, "mavlink-%u", sysid);
    snprintf(v->topic, sizeof v->topic, "relay:%s", v->name);
    rly_fix_clear(&v->fix);
    snprintf(v->fix.vehicle, sizeof v->fix.vehicle, "%.32s", v->name);
    v->fix.has = RLY_HAS_VEHICLE;
    v->armed = -1;
    v->touched = v->streamed = -INFINITY; /* the first record is listed and streamed at once */
    pthread_mutex_lock(&l->mu); /* lsn_upload looks systems up from another thread */
    l->v[sysid] = v;
    pthread_mutex_unlock(&l->mu);
    return v;
}

static void publish_event(lsn *l, const veh *v, json_t *ev)
{
    json_object_set_new(ev, "type", json_string("event"));
    json_object_set_new(ev, "relay", json_string(v->name));
    json_object_set_new(ev, "t_s", json_real(wall()));
    char *s = json_dumps(ev, JSON_COMPACT | JSON_REAL_PRECISION(15));
    if (s)
        hub_publish(l->h, v->topic, s, strlen(s), 0, 0);
    free(s);
    json_decref(ev);
}

/* v's digits, fixed-point with dec decimals (dec ≤ 7, |v| < 1e11): the hot path's JSON
 * numbers without printf, which formatting 50,000 records a second would be most of. */
static char *put_fixed(char *p, double v, int dec)
{
    static const uint64_t P10[] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000};
    if (v < 0)
        *p++ = '-', v = -v;
    uint64_t u = (uint64_t)llround(v * (double)P10[dec]), ip = u / P10[dec], fp = u % P10[dec];
    char tmp[24];
    int n = 0;
    do
        tmp[n++] = (char)('0' + ip % 10);
    while ((ip /= 10) && n < 20);
    while (n)
        *p++ = tmp[--n];
    if (dec) {
        *p++ = '.';
        for (int i = dec - 1; i >= 0; i--, fp /= 10)
            p[i] = (char)('0' + fp % 10);
        p += dec;
    }
    return p;
}

static char *put_str(char *p, const char *s)
{
    size_t n = strlen(s);
    memcpy(p, s, n);
    return p + n;
}

/* The record as rly_fix_json writes it (same keys), formatted directly; names and modes
 * here are [A-Za-z0-9._-] only, so nothing needs escaping. Returns its length. */
static size_t fix_text(const rly_fix *f, char *out)
{
    static const struct {
        const char *key;
        unsigned bit;
        size_t off;
        int dec;
    } F[] = {
        {",\"lat\":", RLY_HAS_POS, offsetof(rly_fix, lat_deg), 7},
        {",\"lon\":", RLY_HAS_POS, offsetof(rly_fix, lon_deg), 7},
        {",\"depth_m\":", RLY_HAS_DEPTH, offsetof(rly_fix, depth_m), 3},
        {",\"altitude_m\":", RLY_HAS_ALTITUDE, offsetof(rly_fix, altitude_m), 2},
        {",\"heading_deg\":", RLY_HAS_HEADING, offsetof(rly_fix, heading_deg), 2},
        {",\"course_deg\":", RLY_HAS_COURSE, offsetof(rly_fix, course_deg), 2},
        {",\"speed_mps\":", RLY_HAS_SPEED, offsetof(rly_fix, speed_mps), 3},
        {",\"hdop\":", RLY_HAS_HDOP, offsetof(rly_fix, hdop), 2},
        {",\"roll_deg\":", RLY_HAS_ROLL, offsetof(rly_fix, roll_deg), 3},
        {",\"pitch_deg\":", RLY_HAS_PITCH, offsetof(rly_fix, pitch_deg), 3},
        {",\"battery_v\":", RLY_HAS_BATTERY_V, offsetof(rly_fix, battery_v), 3},
        {",\"battery_pct\":", RLY_HAS_BATTERY_PCT, offsetof(rly_fix, battery_pct), 0},
    };
    char *p = out;
    p = put_str(p, "{\"vehicle\":\"");
    p = put_str(p, f->vehicle);
    p = put_str(p, "\",\"t_s\":");
    p = put_fixed(p, f->t_s, 3);
    for (size_t i = 0; i < sizeof F / sizeof F[0]; i++) {
        double v = *(const double *)((const char *)f + F[i].off);
        if ((f->has & F[i].bit) && isfinite(v)) {
            p = put_str(p, F[i].key);
            p = put_fixed(p, v, F[i].dec);
        }
    }
    if (f->has & RLY_HAS_QUALITY)
        p = put_fixed(put_str(p, ",\"quality\":"), f->quality, 0);
    if (f->has & RLY_HAS_SATS)
        p = put_fixed(put_str(p, ",\"satellites\":"), f->satellites, 0);
    if (f->has & RLY_HAS_MODE)
        p = put_str(put_str(put_str(p, ",\"mode\":\""), f->mode), "\"");
    if (f->has & RLY_HAS_ARMED)
        p = put_str(p, f->armed ? ",\"armed\":true" : ",\"armed\":false");
    p = put_str(p, f->valid ? ",\"valid\":true}" : ",\"valid\":false}");
    *p = '\0';
    return (size_t)(p - out);
}

static void stream(lsn *l, veh *v, double now)
{
    hub_publish(l->h, v->topic, v->msg, v->msg_len, 1, 0);
    v->pending = 0;
    v->streamed = now;
}

/* One record of v's state: stored every time, streamed at most every STREAM_EVERY_S (the
 * newest waits and goes when that has passed: the post never misses the last state). */
static void emit(lsn *l, veh *v, double now)
{
    shl_err e;
    v->fix.t_s = wall();
    v->fix.tod_s = fmod(v->fix.t_s, 86400);
    v->fix.has |= RLY_HAS_TIME | RLY_HAS_TOD | RLY_HAS_VEHICLE;
    char text[FIX_TEXT];
    size_t n = fix_text(&v->fix, text);
    if (db_batch_telemetry(l->d, 0, v->name, v->fix.t_s, 0, text, &e) == SHL_OK) {
        v->untouched++;
        atomic_fetch_add(&l->c.stored[L_MAV], 1);
    }
    char *p = v->msg;
    p = put_str(p, "{\"type\":\"frame\",\"relay\":\"");
    p = put_str(p, v->name);
    p = put_str(p, "\",\"t_s\":");
    p = put_fixed(p, v->fix.t_s, 3);
    p = put_str(p, ",\"vehicles\":[");
    memcpy(p, text, n);
    p += n;
    p = put_str(p, "]}");
    v->msg_len = (size_t)(p - v->msg);
    v->pending = 1;
    if (now - v->streamed >= STREAM_EVERY_S)
        stream(l, v, now);
    if (now - v->touched >= TOUCH_EVERY_S) {
        (void)db_relay_touch(l->d, v->name, v->untouched, &e);
        v->untouched = 0;
        v->touched = now;
    }
}

static void set_real(rly_fix *f, unsigned bit, double *field, double value)
{
    if (!isfinite(value))
        return;
    *field = value;
    f->has |= bit;
}

static double wrap360(double d)
{
    d = fmod(d, 360);
    return d < 0 ? d + 360 : d >= 360 ? 0 : d;
}

static void mode_text(veh *v)
{
    const char *name = v->autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA ? mav_ardusub_mode_name(v->mode) : NULL;
    if (name)
        snprintf(v->fix.mode, sizeof v->fix.mode, "%s", name);
    else
        snprintf(v->fix.mode, sizeof v->fix.mode, "%u", (unsigned)v->mode);
    v->fix.has |= RLY_HAS_MODE;
}

static void upload_on_frame(lsn *l, const mav_frame *f);

static void on_frame(lsn *l, const mav_frame *f, const struct sockaddr_in *from, double now)
{
    veh *v = vehicle(l, f->sysid);
    if (!v)
        return;
    if (f->is_signed && l->have_key) {
        if (f->timestamp <= v->last_ts[f->link_id]) {
            atomic_fetch_add(&l->c.frames[MAV_E_SIGNATURE + 1], 1); /* a replay */
            return;
        }
        v->last_ts[f->link_id] = f->timestamp;
    }
    atomic_fetch_add(&l->c.frames[MAV_OK], 1);
    if (v->addr.sin_port != from->sin_port || v->addr.sin_addr.s_addr != from->sin_addr.s_addr) {
        pthread_mutex_lock(&l->mu); /* lsn_upload reads it */
        v->addr = *from;
        pthread_mutex_unlock(&l->mu);
    }
    rly_fix *x = &v->fix;
    switch (f->msgid) {
    case MAV_MSG_HEARTBEAT: {
        mav_heartbeat m;
        mav_unpack_heartbeat(f, &m);
        if (m.type == MAV_TYPE_GCS)
            break; /* another ground station, not a vehicle */
        int armed = (m.base_mode & MAV_MODE_FLAG_SAFETY_ARMED) != 0;
        int changed = v->have_hb && (armed != v->armed || m.custom_mode != v->mode);
        int first = !v->have_hb;
        v->have_hb = 1;
        v->autopilot = m.autopilot;
        v->mode = m.custom_mode;
        v->armed = armed;
        x->armed = armed;
        x->has |= RLY_HAS_ARMED;
        mode_text(v);
        if (changed || first)
            publish_event(l, v, json_pack("{s:s,s:s,s:b,s:i}", "kind", "mode", "mode", x->mode, "armed", armed,
                                          "mav_type", m.type));
        break;
    }
    case MAV_MSG_GLOBAL_POSITION_INT: {
        mav_global_position_int m;
        mav_unpack_global_position_int(f, &m);
        v->have_gpi = 1;
        if (m.lat >= -900000000 && m.lat <= 900000000 && m.lon >= -1800000000 && m.lon <= 1800000000) {
            x->lat_deg = m.lat * 1e-7;
            x->lon_deg = m.lon * 1e-7;
            x->has |= RLY_HAS_POS;
        }
        if (m.hdg != UINT16_MAX && m.hdg < 36000) {
            set_real(x, RLY_HAS_HEADING, &x->heading_deg, m.hdg / 100.0);
            v->have_gpi_hdg = 1;
        }
        double sp = hypot(m.vx, m.vy) / 100.0;
        set_real(x, RLY_HAS_SPEED, &x->speed_mps, sp);
        if (sp > 0.05)
            set_real(x, RLY_HAS_COURSE, &x->course_deg, wrap360(atan2(m.vy, m.vx) * 180 / M_PI));
        emit(l, v, now);
        break;
    }
    case MAV_MSG_GPS_RAW_INT: {
        mav_gps_raw_int m;
        mav_unpack_gps_raw_int(f, &m);
        x->quality = m.fix_type >= 2 ? 1 : 0; /* GPS_FIX_TYPE: 2 2-D, 3 3-D, 4 DGPS, 5-6 RTK */
        if (m.fix_type == 4)
            x->quality = 2;
        else if (m.fix_type >= 5)
            x->quality = m.fix_type == 6 ? 4 : 5;
        x->has |= RLY_HAS_QUALITY;
        if (m.satellites_visible != UINT8_MAX) {
            x->satellites = m.satellites_visible > 99 ? 99 : m.satellites_visible;
            x->has |= RLY_HAS_SATS;
        }
        if (m.eph != UINT16_MAX)
            set_real(x, RLY_HAS_HDOP, &x->hdop, fmin(m.eph / 100.0, 100));
        if (!v->have_gpi && m.fix_type >= 3) {
            x->lat_deg = m.lat * 1e-7;
            x->lon_deg = m.lon * 1e-7;
            x->has |= RLY_HAS_POS;
            emit(l, v, now);
        }
        break;
    }
    case MAV_MSG_ATTITUDE: {
        mav_attitude m;
        mav_unpack_attitude(f, &m);
        set_real(x, RLY_HAS_ROLL, &x->roll_deg, m.roll * 180 / M_PI);
        set_real(x, RLY_HAS_PITCH, &x->pitch_deg, m.pitch * 180 / M_PI);
        if (!v->have_gpi_hdg)
            set_real(x, RLY_HAS_HEADING, &x->heading_deg, wrap360(m.yaw * 180 / M_PI));
        break;
    }
    case MAV_MSG_VFR_HUD: {
        mav_vfr_hud m;
        mav_unpack_vfr_hud(f, &m);
        if (m.groundspeed >= 0 && m.groundspeed < 100)
            set_real(x, RLY_HAS_SPEED, &x->speed_mps, m.groundspeed);
        if (!v->have_gpi_hdg && m.heading >= 0 && m.heading < 360)
            set_real(x, RLY_HAS_HEADING, &x->heading_deg, m.heading);
        break;
    }
    case MAV_MSG_SCALED_PRESSURE2:
    case MAV_MSG_SCALED_PRESSURE: {
        if (f->msgid == MAV_MSG_SCALED_PRESSURE2)
            v->have_press2 = 1;
        else if (v->have_press2)
            break;
        mav_scaled_pressure m;
        mav_unpack_scaled_pressure(f, &m);
        double depth = (m.press_abs * 100.0 - l->atm_pa) / (l->density * GRAVITY);
        if (depth >= -10 && depth <= 11000)
            set_real(x, RLY_HAS_DEPTH, &x->depth_m, depth);
        break;
    }
    case MAV_MSG_SYS_STATUS: {
        mav_sys_status m;
        mav_unpack_sys_status(f, &m);
        if (m.voltage_battery != UINT16_MAX)
            set_real(x, RLY_HAS_BATTERY_V, &x->battery_v, m.voltage_battery / 1000.0);
        if (m.battery_remaining >= 0 && m.battery_remaining <= 100)
            set_real(x, RLY_HAS_BATTERY_PCT, &x->battery_pct, m.battery_remaining);
        break;
    }
    case MAV_MSG_BATTERY_STATUS: {
        mav_battery_status m;
        mav_unpack_battery_status(f, &m);
        if (m.id != 0)
            break;
        if (m.voltages[0] != UINT16_MAX)
            set_real(x, RLY_HAS_BATTERY_V, &x->battery_v, m.voltages[0] / 1000.0);
        if (m.battery_remaining >= 0 && m.battery_remaining <= 100)
            set_real(x, RLY_HAS_BATTERY_PCT, &x->battery_pct, m.battery_remaining);
        break;
    }
    case MAV_MSG_DISTANCE_SENSOR: {
        mav_distance_sensor m;
        mav_unpack_distance_sensor(f, &m);
        if (m.orientation == MAV_SENSOR_ROTATION_PITCH_270 && m.current_distance != UINT16_MAX &&
            m.current_distance >= m.min_distance && m.current_distance <= m.max_distance)
            set_real(x, RLY_HAS_ALTITUDE, &x->altitude_m, m.current_distance / 100.0);
        break;
    }
    case MAV_MSG_STATUSTEXT: {
        mav_statustext m;
        mav_unpack_statustext(f, &m);
        /* printable ASCII only: the text goes to a browser as JSON */
        for (char *p = m.text; *p; p++)
            if ((unsigned char)*p < 0x20 || (unsigned char)*p > 0x7e)
                *p = '?';
        publish_event(l, v, json_pack("{s:s,s:i,s:s}", "kind", "statustext", "severity", m.severity, "text", m.text));
        break;
    }
    default:
        upload_on_frame(l, f);
    }
}

static void read_mavlink(lsn *l, double now)
{
    for (int round = 0; round < ROUND_MAX / BATCH; round++) {
        for (int i = 0; i < BATCH; i++) {
            l->iov[i] = (struct iovec){l->rx[i], sizeof l->rx[i]};
            l->mm[i].msg_hdr = (struct msghdr){.msg_name = &l->from[i], .msg_namelen = sizeof l->from[i],
                                                .msg_iov = &l->iov[i], .msg_iovlen = 1};
        }
        int got = recvmmsg(l->mav_fd, l->mm, BATCH, MSG_DONTWAIT, NULL);
        if (got <= 0)
            return;
        for (int i = 0; i < got; i++) {
            size_t n = l->mm[i].msg_len;
            if (l->mm[i].msg_hdr.msg_flags & MSG_TRUNC)
                n = LSN_MAX_DATAGRAM + 1; /* longer than the buffer: oversize */
            atomic_fetch_add(&l->c.datagrams[L_MAV], 1);
            if (judge_source(l, L_MAV, &l->from[i], n, now))
                continue;
            const uint8_t *buf = l->rx[i];
            size_t at = 0, used;
            int bad = 0;
            while (at < n) {
                mav_frame f;
                mav_status s = mav_decode(buf + at, n - at, l->have_key ? l->key : NULL, &f, &used);
                at += used;
                if (s == MAV_E_MAGIC) {
                    bad = 1; /* garbage before a frame: skip to the next magic */
                    continue;
                }
                if (s == MAV_OK)
                    on_frame(l, &f, &l->from[i], now);
                else
                    atomic_fetch_add(&l->c.frames[s], 1), bad = 1;
            }
            if (bad)
                atomic_fetch_add(&l->c.dropped[L_MAV][R_MALFORMED], 1);
        }
        if (got < BATCH)
            return;
    }
}

/* ---- NMEA ------------------------------------------------------------------------------- */

static void take_nmea(lsn *l, int which, const char *text, size_t n)
{
    rly_batch b = {0};
    shl_err e;
    if (rly_parse_nmea(text, n, &b, &e) != SHL_OK) {
        atomic_fetch_add(&l->c.dropped[which][R_MALFORMED], 1);
        return;
    }
    int stored = 0;
    (void)lsn_store_batch(l->d, l->h, l->nmea_relay, &b, &stored, &e);
    atomic_fetch_add(&l->c.stored[which], (uint64_t)stored);
    rly_batch_free(&b);
}

static void read_nmea_udp(lsn *l, double now)
{
    char buf[LSN_MAX_DATAGRAM + 1];
    for (int k = 0; k < ROUND_MAX; k++) {
        struct sockaddr_in from;
        socklen_t fl = sizeof from;
        ssize_t n = recvfrom(l->nudp_fd, buf, sizeof buf, MSG_TRUNC, (struct sockaddr *)&from, &fl);
        if (n < 0)
            return;
        atomic_fetch_add(&l->c.datagrams[L_NUDP], 1);
        if (!judge_source(l, L_NUDP, &from, (size_t)n, now))
            take_nmea(l, L_NUDP, buf, (size_t)n);
    }
}

static void tcp_drop(lsn *l, double now)
{
    close_fd(&l->tcp_fd);
    l->tcp_connecting = 0;
    l->tcp_len = 0;
    l->tcp_next = now + l->tcp_backoff;
    l->tcp_backoff = fmin(l->tcp_backoff * 2, LSN_TCP_BACKOFF_MAX_S);
}

static void tcp_try(lsn *l, double now)
{
    if (!l->tcp_on || l->tcp_fd >= 0 || now < l->tcp_next)
        return;
    l->tcp_fd = socket(AF_INET, SOCK_STREAM, 0);
    if (l->tcp_fd < 0 || nonblock(l->tcp_fd) != 0)
        return tcp_drop(l, now);
    if (connect(l->tcp_fd, (struct sockaddr *)&l->tcp_addr, sizeof l->tcp_addr) == 0) {
        atomic_fetch_add(&l->c.tcp_connects, 1);
        l->tcp_backoff = 0.5;
    } else if (errno == EINPROGRESS) {
        l->tcp_connecting = 1;
    } else {
        tcp_drop(l, now);
    }
}

static void read_nmea_tcp(lsn *l, short revents, double now)
{
    if (l->tcp_connecting) {
        int err = 0;
        socklen_t el = sizeof err;
        if (getsockopt(l->tcp_fd, SOL_SOCKET, SO_ERROR, &err, &el) != 0 || err)
            return tcp_drop(l, now);
        l->tcp_connecting = 0;
        l->tcp_backoff = 0.5;
        atomic_fetch_add(&l->c.tcp_connects, 1);
        return;
    }
    if (!(revents & (POLLIN | POLLHUP | POLLERR)))
        return;
    ssize_t n = read(l->tcp_fd, l->tcp_buf + l->tcp_len, sizeof l->tcp_buf - l->tcp_len);
    if (n <= 0) {
        if (n < 0 && (errno == EAGAIN || errno == EINTR))
            return;
        return tcp_drop(l, now);
    }
    atomic_fetch_add(&l->c.datagrams[L_NTCP], 1);
    l->tcp_len += (size_t)n;
    /* whole lines go to the parser; the tail waits for its end */
    size_t end = l->tcp_len;
    while (end > 0 && l->tcp_buf[end - 1] != '\n')
        end--;
    if (end > 0) {
        take_nmea(l, L_NTCP, l->tcp_buf, end);
        memmove(l->tcp_buf, l->tcp_buf + end, l->tcp_len - end);
        l->tcp_len -= end;
    } else if (l->tcp_len == sizeof l->tcp_buf) {
        atomic_fetch_add(&l->c.dropped[L_NTCP][R_OVERSIZE], 1); /* no line end in 8 KiB */
        l->tcp_len = 0;
    }
}

/* ---- mission upload ----------------------------------------------------------------------- */

static void send_frame(lsn *l, const struct sockaddr_in *to, uint32_t msgid, const uint8_t *payload, size_t len)
{
    uint8_t out[MAV_MAX_FRAME];
    mav_signer s;
    if (l->have_key) {
        memcpy(s.key, l->key, 32);
        s.link_id = 0;
        uint64_t ts = (uint64_t)((wall() - MAV_SIGN_EPOCH_UNIX) * 1e5);
        l->out_ts = ts > l->out_ts ? ts : l->out_ts + 1;
        s.timestamp = l->out_ts;
    }
    size_t n = mav_encode(out, l->out_seq++, OUR_SYSID, OUR_COMPID, msgid, payload, len, l->have_key ? &s : NULL);
    if (n && l->mav_fd >= 0)
        (void)sendto(l->mav_fd, out, n, 0, (const struct sockaddr *)to, sizeof *to);
}

static const char *phase_name(int p) { return p ? "fence" : "mission"; }

static json_t *job_json(const job *j, const char *vehicle)
{
    static const char *const st[] = {"none", "running", "accepted", "failed"};
    json_t *o = json_pack("{s:i,s:s,s:s,s:s,s:i,s:i,s:i,s:s}", "upload", j->id, "vehicle", vehicle, "state",
                          st[j->state], "phase", phase_name(j->phase), "sent", j->sent, "total", j->n[0] + j->n[1],
                          "retries", j->retries, "message", j->message);
    if (o && j->result >= 0) {
        json_object_set_new(o, "result", json_string(mav_mission_result_name((unsigned)j->result)));
        json_object_set_new(o, "result_code", json_integer(j->result));
    }
    return o;
}

/* Called with l->mu held: publishes the job's state as an event and wakes waiters. */
static void job_changed(lsn *l)
{
    veh *v = l->v[l->job.sysid];
    if (v) {
        json_t *ev = job_json(&l->job, v->name);
        if (ev) {
            json_object_set_new(ev, "kind", json_string("upload"));
            publish_event(l, v, ev);
        }
    }
    pthread_cond_broadcast(&l->cv);
}

static void job_send_count(lsn *l, job *j, veh *v)
{
    uint8_t p[MAV_MAX_PAYLOAD];
    mav_mission_count c = {(uint16_t)j->n[j->phase], (uint8_t)j->sysid, (uint8_t)j->compid, (uint8_t)j->phase};
    send_frame(l, &v->addr, MAV_MSG_MISSION_COUNT, p, mav_pack_mission_count(p, &c));
}

static void job_send_item(lsn *l, job *j, veh *v, int seq)
{
    uint8_t p[MAV_MAX_PAYLOAD];
    mav_mission_item_int it = j->items[j->phase][seq];
    it.seq = (uint16_t)seq;
    it.target_system = (uint8_t)j->sysid;
    it.target_component = (uint8_t)j->compid;
    it.mission_type = (uint8_t)j->phase;
    send_frame(l, &v->addr, MAV_MSG_MISSION_ITEM_INT, p, mav_pack_mission_item_int(p, &it));
}

static void job_finish(lsn *l, job *j, job_state st, const char *fmt, ...) __attribute__((format(printf, 4, 5)));

static void job_finish(lsn *l, job *j, job_state st, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(j->message, sizeof j->message, fmt, ap);
    va_end(ap);
    j->state = st;
    atomic_fetch_add(st == JOB_ACCEPTED ? &l->c.uploads_ok : &l->c.uploads_failed, 1);
}

/* a new phase: its COUNT out, the timer set */
static void job_begin_phase(lsn *l, job *j, veh *v, double now)
{
    j->requested = 0;
    j->last_item = -1;
    j->tries = 0;
    j->deadline = now + LSN_MISSION_TIMEOUT_S;
    job_send_count(l, j, v);
}

static void upload_on_frame(lsn *l, const mav_frame *f)
{
    if (f->msgid != MAV_MSG_MISSION_REQUEST_INT && f->msgid != MAV_MSG_MISSION_REQUEST && f->msgid != MAV_MSG_MISSION_ACK)
        return;
    pthread_mutex_lock(&l->mu);
    job *j = &l->job;
    veh *v = l->v[f->sysid];
    if (j->state != JOB_RUNNING || f->sysid != j->sysid || !v) {
        pthread_mutex_unlock(&l->mu);
        return;
    }
    double now = mono();
    if (f->msgid == MAV_MSG_MISSION_ACK) {
        mav_mission_ack a;
        mav_unpack_mission_ack(f, &a);
        if (a.mission_type != j->phase || (a.target_system && a.target_system != OUR_SYSID)) {
            pthread_mutex_unlock(&l->mu);
            return;
        }
        j->result = a.type;
        if (a.type != MAV_MISSION_ACCEPTED) {
            job_finish(l, j, JOB_FAILED, "the vehicle refused the %s: %s", phase_name(j->phase),
                       mav_mission_result_name(a.type));
        } else if (j->phase == 0 && j->n[1] > 0) {
            j->phase = 1;
            job_begin_phase(l, j, v, now);
        } else {
            job_finish(l, j, JOB_ACCEPTED, "the vehicle accepted the mission (%d items)%s", j->n[0],
                       j->n[1] ? " and the fence" : "");
        }
        job_changed(l);
    } else {
        mav_mission_request r;
        mav_unpack_mission_request(f, &r);
        if (r.mission_type == j->phase && (!r.target_system || r.target_system == OUR_SYSID) && r.seq < j->n[j->phase]) {
            int fresh = r.seq > j->last_item;
            j->requested = 1;
            job_send_item(l, j, v, r.seq);
            if (fresh) {
                j->sent++;
                j->last_item = r.seq;
                j->tries = 0;
            }
            j->deadline = now + LSN_MISSION_TIMEOUT_S;
            if (fresh && (r.seq % 10 == 0 || r.seq + 1 == j->n[j->phase]))
                job_changed(l); /* progress, every tenth item and the last */
        }
    }
    pthread_mutex_unlock(&l->mu);
}

/* The thread's part: start a queued job, resend on a timeout. Returns the next deadline. */
static double upload_tick(lsn *l, double now)
{
    pthread_mutex_lock(&l->mu);
    job *j = &l->job;
    veh *v = l->v[j->sysid];
    double next = INFINITY;
    if (j->state == JOB_RUNNING && v) {
        if (l->job_new) {
            l->job_new = 0;
            j->phase = j->n[0] > 0 || j->n[1] == 0 ? 0 : 1;
            job_begin_phase(l, j, v, now);
            job_changed(l);
        } else if (now >= j->deadline) {
            if (j->tries >= LSN_MISSION_RETRIES) {
                job_finish(l, j, JOB_FAILED, "no answer from the vehicle in %d tries of %.1f s (%s, %s)",
                           LSN_MISSION_RETRIES + 1, LSN_MISSION_TIMEOUT_S, phase_name(j->phase),
                           j->requested ? "after an item" : "after the count");
                job_changed(l);
            } else {
                j->tries++;
                j->retries++;
                if (j->requested && j->last_item >= 0)
                    job_send_item(l, j, v, j->last_item);
                else
                    job_send_count(l, j, v);
                j->deadline = now + LSN_MISSION_TIMEOUT_S;
                job_changed(l);
            }
        }
        if (j->state == JOB_RUNNING)
            next = j->deadline;
    }
    pthread_mutex_unlock(&l->mu);
    return next;
}

shl_code lsn_upload(lsn *l, int sysid, int compid, const mav_mission_item_int *mission, int n_mission,
                    const mav_mission_item_int *fence, int n_fence, double wait_s, json_t **answer, shl_err *e)
{
    *answer = NULL;
    if (!l || l->mav_fd < 0)
        return shl_fail(e, SHL_ESTATE, "target", "shoald has no MAVLink listener (--mavlink-udp)");
    if (sysid < 1 || sysid > 255 || compid < 0 || compid > 255)
        return shl_fail(e, SHL_EINVAL, "target", "sysid 1..255 and compid 0..255");
    if (n_mission > LSN_MAX_ITEMS || n_fence > LSN_MAX_ITEMS)
        return shl_fail(e, SHL_ERANGE, "vehicle", "more than %d items", LSN_MAX_ITEMS);
    pthread_mutex_lock(&l->mu);
    job *j = &l->job;
    shl_code rc = SHL_OK;
    veh *v = l->v[sysid];
    if (j->state == JOB_RUNNING)
        rc = shl_fail(e, SHL_ESTATE, "target", "an upload (%d, to %s) is under way", j->id,
                      l->v[j->sysid] ? l->v[j->sysid]->name : "?");
    else if (!v || !v->addr.sin_port)
        rc = shl_fail(e, SHL_ESTATE, "target", "system %d was never heard from on the MAVLink listener", sysid);
    mav_mission_item_int *a = NULL, *b = NULL;
    if (!rc) {
        a = malloc(sizeof *a * (size_t)(n_mission + 1));
        b = malloc(sizeof *b * (size_t)(n_fence + 1));
        if (!a || !b)
            rc = shl_fail(e, SHL_ENOMEM, "", "no memory for the items");
    }
    if (rc) {
        free(a);
        free(b);
        pthread_mutex_unlock(&l->mu);
        return rc;
    }
    if (n_mission)
        memcpy(a, mission, sizeof *a * (size_t)n_mission);
    if (n_fence)
        memcpy(b, fence, sizeof *b * (size_t)n_fence);
    free(j->items[0]);
    free(j->items[1]);
    int id = ++l->next_job;
    memset(j, 0, sizeof *j);
    j->id = id;
    j->sysid = sysid, j->compid = compid;
    j->items[0] = a, j->items[1] = b;
    j->n[0] = n_mission, j->n[1] = n_fence;
    j->state = JOB_RUNNING;
    j->result = -1;
    j->last_item = -1;
    snprintf(j->message, sizeof j->message, "sending");
    l->job_new = 1;
    wake(l);
    struct timespec until;
    clock_gettime(CLOCK_MONOTONIC, &until);
    double w = wait_s > 0 ? wait_s : 0;
    until.tv_sec += (time_t)w;
    until.tv_nsec += (long)((w - floor(w)) * 1e9);
    if (until.tv_nsec >= 1000000000L)
        until.tv_sec++, until.tv_nsec -= 1000000000L;
    while (j->id == id && j->state == JOB_RUNNING && !l->stop)
        if (pthread_cond_timedwait(&l->cv, &l->mu, &until) == ETIMEDOUT)
            break;
    *answer = job_json(j, v->name);
    pthread_mutex_unlock(&l->mu);
    return *answer ? SHL_OK : shl_fail(e, SHL_ENOMEM, "", "out of memory");
}

/* ---- QGC .plan → mission items ---------------------------------------------------------- */

static float num_or_nan(const json_t *v)
{
    return json_is_number(v) ? (float)json_number_value(v) : NAN;
}

shl_code lsn_items_from_qgc(const json_t *plan, mav_mission_item_int **mission, int *n_mission,
                            mav_mission_item_int **fence, int *n_fence, shl_err *e)
{
    *mission = *fence = NULL;
    *n_mission = *n_fence = 0;
    const json_t *ms = json_object_get(plan, "mission");
    const json_t *items = json_object_get(ms, "items");
    const json_t *polys = json_object_get(json_object_get(plan, "geoFence"), "polygons");
    if (!json_is_array(items))
        return shl_fail(e, SHL_EINVAL, "mission.items", "not an array");
    int home = json_integer_value(json_object_get(ms, "firmwareType")) == 3; /* ArduPilot */
    size_t nm = json_array_size(items) + (size_t)home, nf = 0;
    size_t i;
    const json_t *p;
    json_array_foreach(polys, i, p)
        nf += json_array_size(json_object_get(p, "polygon"));
    if (nm > LSN_MAX_ITEMS || nf > LSN_MAX_ITEMS)
        return shl_fail(e, SHL_ERANGE, nm > LSN_MAX_ITEMS ? "mission.items" : "geoFence.polygons",
                        "%zu items; at most %d in one upload", nm > LSN_MAX_ITEMS ? nm : nf, LSN_MAX_ITEMS);
    mav_mission_item_int *a = calloc(nm + 1, sizeof *a), *b = calloc(nf + 1, sizeof *b);
    if (!a || !b) {
        free(a);
        free(b);
        return shl_fail(e, SHL_ENOMEM, "", "no memory for the items");
    }
    size_t k = 0;
    if (home) {
        const json_t *hp = json_object_get(ms, "plannedHomePosition");
        a[k].command = MAV_CMD_NAV_WAYPOINT;
        a[k].frame = MAV_FRAME_GLOBAL;
        a[k].x = (int32_t)lround(json_number_value(json_array_get(hp, 0)) * 1e7);
        a[k].y = (int32_t)lround(json_number_value(json_array_get(hp, 1)) * 1e7);
        a[k].z = (float)json_number_value(json_array_get(hp, 2));
        a[k].autocontinue = 1;
        a[k].param4 = NAN;
        k++;
    }
    const json_t *it;
    json_array_foreach(items, i, it) {
        const json_t *prm = json_object_get(it, "params");
        if (!json_is_integer(json_object_get(it, "command")) || !json_is_array(prm) || json_array_size(prm) != 7) {
            free(a);
            free(b);
            return shl_fail(e, SHL_EINVAL, "mission.items", "item %zu: no command or not 7 params", i);
        }
        mav_mission_item_int *m = &a[k++];
        m->command = (uint16_t)json_integer_value(json_object_get(it, "command"));
        m->frame = (uint8_t)json_integer_value(json_object_get(it, "frame"));
        m->param1 = num_or_nan(json_array_get(prm, 0));
        m->param2 = num_or_nan(json_array_get(prm, 1));
        m->param3 = num_or_nan(json_array_get(prm, 2));
        m->param4 = num_or_nan(json_array_get(prm, 3));
        m->x = (int32_t)lround(json_number_value(json_array_get(prm, 4)) * 1e7);
        m->y = (int32_t)lround(json_number_value(json_array_get(prm, 5)) * 1e7);
        m->z = (float)json_number_value(json_array_get(prm, 6));
        m->autocontinue = json_is_false(json_object_get(it, "autoContinue")) ? 0 : 1;
    }
    size_t q = 0;
    json_array_foreach(polys, i, p) {
        const json_t *ring = json_object_get(p, "polygon");
        int incl = json_is_true(json_object_get(p, "inclusion"));
        size_t j;
        const json_t *pt;
        json_array_foreach(ring, j, pt) {
            mav_mission_item_int *m = &b[q++];
            m->command = incl ? MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION : MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION;
            m->frame = MAV_FRAME_GLOBAL;
            m->param1 = (float)json_array_size(ring); /* the polygon's vertex count */
            m->x = (int32_t)lround(json_number_value(json_array_get(pt, 0)) * 1e7);
            m->y = (int32_t)lround(json_number_value(json_array_get(pt, 1)) * 1e7);
            m->autocontinue = 1;
        }
    }
    *mission = a, *n_mission = (int)k;
    *fence = b, *n_fence = (int)q;
    return SHL_OK;
}

/* ---- the thread -------------------------------------------------------------------------- */

static void *run(void *arg)
{
    lsn *l = arg;
    for (;;) {
        pthread_mutex_lock(&l->mu);
        int stop = l->stop;
        pthread_mutex_unlock(&l->mu);
        if (stop)
            break;
        double now = mono();
        tcp_try(l, now);
        double next = upload_tick(l, now);
        struct pollfd pf[4];
        int n = 0, i_mav = -1, i_nudp = -1, i_tcp = -1;
        pf[n++] = (struct pollfd){l->wake[0], POLLIN, 0};
        if (l->mav_fd >= 0)
            i_mav = n, pf[n++] = (struct pollfd){l->mav_fd, POLLIN, 0};
        if (l->nudp_fd >= 0)
            i_nudp = n, pf[n++] = (struct pollfd){l->nudp_fd, POLLIN, 0};
        if (l->tcp_fd >= 0)
            i_tcp = n, pf[n++] = (struct pollfd){l->tcp_fd, (short)(l->tcp_connecting ? POLLOUT : POLLIN), 0};
        if (l->tcp_on && l->tcp_fd < 0 && l->tcp_next < next)
            next = l->tcp_next;
        for (int s = 0; s < 256; s++)
            if (l->v[s] && l->v[s]->pending && l->v[s]->streamed + STREAM_EVERY_S < next)
                next = l->v[s]->streamed + STREAM_EVERY_S;
        double wait = fmin(next - now, 0.5); /* touch and stop checks at least twice a second */
        int ms = wait <= 0 ? 0 : (int)ceil(wait * 1000);
        if (poll(pf, (nfds_t)n, ms) < 0 && errno != EINTR)
            break;
        now = mono();
        if (pf[0].revents) {
            char b[64];
            while (read(l->wake[0], b, sizeof b) > 0) {
            }
        }
        if (i_mav >= 0 && pf[i_mav].revents)
            read_mavlink(l, now);
        if (i_nudp >= 0 && pf[i_nudp].revents)
            read_nmea_udp(l, now);
        if (i_tcp >= 0 && pf[i_tcp].revents)
            read_nmea_tcp(l, pf[i_tcp].revents, now);
        shl_err e;
        for (int s = 0; s < 256; s++) {
            veh *v = l->v[s];
            if (v && v->pending && now - v->streamed >= STREAM_EVERY_S)
                stream(l, v, now);
            if (v && v->untouched && now - v->touched >= TOUCH_EVERY_S) {
                (void)db_relay_touch(l->d, v->name, v->untouched, &e);
                v->untouched = 0;
                v->touched = now;
            }
        }
    }
    pthread_mutex_lock(&l->mu);
    if (l->job.state == JOB_RUNNING) {
        job_finish(l, &l->job, JOB_FAILED, "shoald is stopping");
        pthread_cond_broadcast(&l->cv);
    }
    pthread_mutex_unlock(&l->mu);
    return NULL;
}

/* ---- metrics ------------------------------------------------------------------------------- */

static void appendf(char **buf, size_t *len, size_t *cap, const char *fmt, ...) __attribute__((format(printf, 4, 5)));

static void appendf(char **buf, size_t *len, size_t *cap, const char *fmt, ...)
{
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        size_t room = *cap - *len;
        int w = vsnprintf(*buf ? *buf + *len : NULL, *buf ? room : 0, fmt, ap);
        va_end(ap);
        if (w < 0)
            return;
        if (*buf && (size_t)w < room) {
            *len += (size_t)w;
            return;
        }
        size_t nc = (*cap ? *cap * 2 : 4096) + (size_t)w;
        char *nb = realloc(*buf, nc);
        if (!nb)
            return;
        *buf = nb, *cap = nc;
    }
}

void lsn_metrics(lsn *l, char **buf, size_t *len, size_t *cap)
{
    if (!l)
        return;
    appendf(buf, len, cap, "# HELP shoal_listen_datagrams_total Datagrams (TCP: reads) received by the vehicle listeners.\n"
                           "# TYPE shoal_listen_datagrams_total counter\n");
    for (int i = 0; i < 3; i++)
        appendf(buf, len, cap, "shoal_listen_datagrams_total{listener=\"%s\"} %llu\n", LISTENER[i],
                (unsigned long long)atomic_load(&l->c.datagrams[i]));
    appendf(buf, len, cap, "# HELP shoal_listen_dropped_total Datagrams dropped by the vehicle listeners, by reason.\n"
                           "# TYPE shoal_listen_dropped_total counter\n");
    for (int i = 0; i < 3; i++)
        for (int r = 0; r < 4; r++)
            appendf(buf, len, cap, "shoal_listen_dropped_total{listener=\"%s\",reason=\"%s\"} %llu\n", LISTENER[i],
                    REASON[r], (unsigned long long)atomic_load(&l->c.dropped[i][r]));
    appendf(buf, len, cap, "# HELP shoal_listen_fixes_stored_total Relay records stored from the vehicle listeners.\n"
                           "# TYPE shoal_listen_fixes_stored_total counter\n");
    for (int i = 0; i < 3; i++)
        appendf(buf, len, cap, "shoal_listen_fixes_stored_total{listener=\"%s\"} %llu\n", LISTENER[i],
                (unsigned long long)atomic_load(&l->c.stored[i]));
    appendf(buf, len, cap, "# HELP shoal_mavlink_frames_total MAVLink frames read, by outcome.\n"
                           "# TYPE shoal_mavlink_frames_total counter\n");
    for (int s = 0; s <= MAV_E_SIGNATURE + 1; s++) {
        if (s == MAV_E_MAGIC)
            continue; /* bytes skipped, not frames */
        appendf(buf, len, cap, "shoal_mavlink_frames_total{status=\"%s\"} %llu\n",
                s == MAV_E_SIGNATURE + 1 ? "replay" : mav_status_name((mav_status)s),
                (unsigned long long)atomic_load(&l->c.frames[s]));
    }
    appendf(buf, len, cap,
            "# HELP shoal_nmea_tcp_connects_total Connections made to the NMEA TCP source.\n"
            "# TYPE shoal_nmea_tcp_connects_total counter\nshoal_nmea_tcp_connects_total %llu\n"
            "# HELP shoal_mission_uploads_total Mission uploads to vehicles, by outcome.\n"
            "# TYPE shoal_mission_uploads_total counter\n"
            "shoal_mission_uploads_total{outcome=\"accepted\"} %llu\nshoal_mission_uploads_total{outcome=\"failed\"} %llu\n",
            (unsigned long long)atomic_load(&l->c.tcp_connects), (unsigned long long)atomic_load(&l->c.uploads_ok),
            (unsigned long long)atomic_load(&l->c.uploads_failed));
}
