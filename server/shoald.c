/* SPDX-License-Identifier: MIT
 * shoald.c — the Shoal server: configuration (flags over environment over a config
 * file over defaults), start-up of the store, the websocket hub, the run pool and the
 * HTTP server, a demo mission on first start, and an orderly stop on SIGINT/SIGTERM
 * (waited for in a signal thread: a handler could not wake the libraries' polls); and
 * the `shoald token` tool that makes, lists and revokes access tokens (auth.h).
 *
 * Access at start-up: while the store holds no live token shoald listens on loopback
 * only (it refuses another --bind) and says so loudly; once a token exists every
 * request needs one, and any address may be bound. */
#include <arpa/inet.h>
#include <errno.h>
#include <jansson.h>
#include <limits.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../engine/mission.h"
#include "api.h"
#include "auth.h"
#include "../db/backup.h"
#include "../db/db.h"
#include "http.h"
#include "listen.h"
#include "hub.h"
#include "rehearsals.h"
#include "runs.h"
#include "../runtime/vdir.h"

typedef struct config {
    int port, ws_port, workers, rate_limit, ws_per_token;
    int head_timeout, min_body_rate, per_ip;
    int reh_threads, reh_nice, reh_queue, mpi_ranks;
    char mpi_hostfile[PATH_MAX], shoal_bin[PATH_MAX];
    char cors_origin[256];
    char bind[64], db[PATH_MAX], web_root[PATH_MAX], migrations[PATH_MAX], vehicles[PATH_MAX], rules[PATH_MAX];
    char demo[PATH_MAX], log_level[16], ws_url[256], tiles[PATH_MAX];
    char trusted_proxy[1024], access_log[PATH_MAX];
    /* the vehicle listeners (listen.h) */
    char mavlink_udp[128], nmea_udp[128], nmea_tcp[128], nmea_relay[48], listen_allow[1024];
    char mavlink_key[80], mavlink_names[2048], water_density[32], atm_pressure[32];
    int listen_rate;
} config;

typedef struct option {
    const char *flag, *env, *key, *help;
    char type; /* 'i' integer, 's' string */
    size_t off, size;
} option;

#define OPT_S(f, e, k, h, field) {f, e, k, h, 's', offsetof(config, field), sizeof(((config *)0)->field)}
#define OPT_I(f, e, k, h, field) {f, e, k, h, 'i', offsetof(config, field), sizeof(int)}

static const option OPTIONS[] = {
    OPT_I("--port", "SHOAL_PORT", "port", "HTTP port (REST API and static files)", port),
    OPT_I("--ws-port", "SHOAL_WS_PORT", "ws_port", "telemetry websocket port", ws_port),
    OPT_S("--bind", "SHOAL_BIND", "bind", "address to listen on", bind),
    OPT_S("--db", "SHOAL_DB", "db", "SQLite database file", db),
    OPT_S("--web-root", "SHOAL_WEB_ROOT", "web_root", "directory of the static browser UI", web_root),
    OPT_S("--migrations", "SHOAL_MIGRATIONS", "migrations", "directory of the schema migrations", migrations),
    OPT_S("--vehicles", "SHOAL_VEHICLE_DIR", "vehicles", "directory of the vehicle files", vehicles),
    OPT_S("--rules", "SHOAL_RULES_DIR", "rules", "directory of the fuzzy rule files", rules),
    OPT_I("--workers", "SHOAL_WORKERS", "workers", "runs flying at once (the rest queue)", workers),
    OPT_I("--rehearsal-threads", "SHOAL_REHEARSAL_THREADS", "rehearsal_threads", "threads a rehearsal flies its seeds on (0: every core but one)", reh_threads),
    OPT_I("--rehearsal-nice", "SHOAL_REHEARSAL_NICE", "rehearsal_nice", "how far the rehearsal threads' priority is lowered below the live runs' (0..19)", reh_nice),
    OPT_I("--rehearsal-queue", "SHOAL_REHEARSAL_QUEUE", "rehearsal_queue", "rehearsals that may wait behind the flying one", reh_queue),
    OPT_S("--mpi-hostfile", "SHOAL_MPI_HOSTFILE", "mpi_hostfile", "fly rehearsals with mpirun on the hosts of this OpenMPI hostfile (\"\": on shoald's threads)", mpi_hostfile),
    OPT_I("--mpi-ranks", "SHOAL_MPI_RANKS", "mpi_ranks", "mpirun -n for rehearsals (with --mpi-hostfile)", mpi_ranks),
    OPT_S("--shoal-bin", "SHOAL_BIN", "shoal_bin", "the shoal tool mpirun starts on every host (\"\": the one beside shoald)", shoal_bin),
    OPT_S("--demo", "SHOAL_DEMO", "demo", "mission loaded into an empty database (\"\": none)", demo),
    OPT_S("--log-level", "SHOAL_LOG_LEVEL", "log_level", "error, warn, info or debug", log_level),
    OPT_S("--ws-url", "SHOAL_WS_URL", "ws_url", "websocket URL the browser is told (behind a proxy, e.g. /ws)", ws_url),
    OPT_S("--tiles", "SHOAL_TILES", "tiles", "an MBTiles chart served at /tiles/{z}/{x}/{y}", tiles),
    OPT_S("--cors-origin", "SHOAL_CORS_ORIGIN", "cors_origin", "an origin allowed to call the API from its pages (\"*\": any; \"\": none)", cors_origin),
    OPT_I("--rate-limit", "SHOAL_RATE_LIMIT", "rate_limit", "API requests a second per client, bursts of twice that (0: no limit)", rate_limit),
    OPT_S("--trusted-proxy", "SHOAL_TRUSTED_PROXY", "trusted_proxy", "CIDR[,…] of proxies whose X-Forwarded-For / X-Real-IP name the client (nginx on this machine: 127.0.0.1/32,::1/128)", trusted_proxy),
    OPT_S("--access-log", "SHOAL_ACCESS_LOG", "access_log", "a file for the access log, one line a request (reopened on SIGHUP); without: stderr at log level info and above", access_log),
    OPT_I("--head-timeout", "SHOAL_HEAD_TIMEOUT", "head_timeout", "seconds a request head may take, from the connection or the last answer (0: 10)", head_timeout),
    OPT_I("--min-body-rate", "SHOAL_MIN_BODY_RATE", "min_body_rate", "bytes a second a request body must average after head_timeout (0: 1024)", min_body_rate),
    OPT_I("--max-conns-per-ip", "SHOAL_MAX_CONNS_PER_IP", "max_conns_per_ip", "connections one address may hold, trusted proxies aside (0: 64)", per_ip),
    OPT_I("--ws-per-token", "SHOAL_WS_PER_TOKEN", "ws_per_token", "websocket watchers one token may hold at once", ws_per_token),
    OPT_S("--mavlink-udp", "SHOAL_MAVLINK_UDP", "mavlink_udp", "HOST:PORT to hear MAVLink vehicles on (UDP; 14550 by convention; \"\": off)", mavlink_udp),
    OPT_S("--nmea-udp", "SHOAL_NMEA_UDP", "nmea_udp", "HOST:PORT to hear NMEA 0183 on (UDP; \"\": off)", nmea_udp),
    OPT_S("--nmea-tcp", "SHOAL_NMEA_TCP", "nmea_tcp", "HOST:PORT of an NMEA 0183 TCP source shoald connects to, reconnecting with back-off (\"\": off)", nmea_tcp),
    OPT_S("--nmea-relay", "SHOAL_NMEA_RELAY", "nmea_relay", "the relay NMEA from UDP and TCP is stored under (default nmea)", nmea_relay),
    OPT_S("--listen-allow", "SHOAL_LISTEN_ALLOW", "listen_allow", "IPv4 CIDR[,…] the UDP listeners take datagrams from (\"\": any)", listen_allow),
    OPT_I("--listen-rate", "SHOAL_LISTEN_RATE", "listen_rate", "UDP datagrams a second per source address, bursts of twice that (0: no limit)", listen_rate),
    OPT_S("--mavlink-key", "SHOAL_MAVLINK_KEY", "mavlink_key", "MAVLink 2 signing key, 64 hex digits: unsigned frames are then refused and uploads signed", mavlink_key),
    OPT_S("--mavlink-names", "SHOAL_MAVLINK_NAMES", "mavlink_names", "SYSID=NAME[,…]: relay names of MAVLink systems (default mavlink-SYSID)", mavlink_names),
    OPT_S("--water-density", "SHOAL_WATER_DENSITY", "water_density", "kg/m³ for depth from pressure (default 1025; fresh water 997)", water_density),
    OPT_S("--atm-pressure", "SHOAL_ATM_PRESSURE", "atm_pressure", "atmospheric pressure at the surface, Pa, for depth from pressure (default 101325)", atm_pressure),
};
#define N_OPTIONS (sizeof OPTIONS / sizeof OPTIONS[0])

static int log_rank(const char *l)
{
    return !strcmp(l, "error") ? 0 : !strcmp(l, "warn") ? 1 : !strcmp(l, "info") ? 2 : !strcmp(l, "debug") ? 3 : -1;
}

static config cfg;

static void logf_(int rank, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void logf_(int rank, const char *fmt, ...)
{
    if (rank > log_rank(cfg.log_level))
        return;
    static const char *const names[] = {"error", "warn", "info", "debug"};
    time_t t = time(NULL);
    struct tm tm;
    gmtime_r(&t, &tm);
    char ts[32];
    strftime(ts, sizeof ts, "%Y-%m-%dT%H:%M:%SZ", &tm);
    fprintf(stderr, "%s shoald %s: ", ts, names[rank]);
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static void usage(FILE *f)
{
    fprintf(f, "usage: shoald [options]\n"
               "  Serves the Shoal REST API, the browser UI and the telemetry websocket. Every option\n"
               "  can also come from its environment variable or from a config file (--config FILE or\n"
               "  $SHOAL_CONFIG; lines `key = value`, # comments); flags win over the environment, which\n"
               "  wins over the file.\n\n");
    for (size_t i = 0; i < N_OPTIONS; i++)
        fprintf(f, "  %-18s %-22s %-16s %s\n", OPTIONS[i].flag, OPTIONS[i].env, OPTIONS[i].key, OPTIONS[i].help);
    fprintf(f, "  %-18s %-22s %-16s %s\n", "--config", "SHOAL_CONFIG", "", "config file");
}

static int set_option(const option *o, const char *value, const char *from)
{
    char *dst = (char *)&cfg + o->off;
    if (o->type == 's') {
        if (strlen(value) >= o->size) {
            fprintf(stderr, "shoald: %s (%s): value too long\n", o->flag, from);
            return -1;
        }
        memcpy(dst, value, strlen(value) + 1);
        return 0;
    }
    char *end;
    errno = 0;
    long v = strtol(value, &end, 10);
    if (errno || end == value || *end || v < 0 || v > 65535) {
        fprintf(stderr, "shoald: %s (%s): expected an integer 0..65535, got \"%s\"\n", o->flag, from, value);
        return -1;
    }
    *(int *)dst = (int)v;
    return 0;
}

static int read_config_file(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "shoald: cannot read config file %s: %s\n", path, strerror(errno));
        return -1;
    }
    char line[PATH_MAX + 64];
    int n = 0, rc = 0;
    while (fgets(line, sizeof line, f) && rc == 0) {
        n++;
        char *s = line + strspn(line, " \t");
        if (*s == '#' || *s == '\n' || !*s)
            continue;
        char *eq = strchr(s, '=');
        if (!eq) {
            fprintf(stderr, "shoald: %s:%d: expected key = value\n", path, n);
            rc = -1;
            break;
        }
        char *k = s, *v = eq + 1;
        *eq = '\0';
        for (char *t = eq - 1; t >= k && (*t == ' ' || *t == '\t'); t--)
            *t = '\0';
        v += strspn(v, " \t");
        v[strcspn(v, "\r\n")] = '\0';
        for (char *t = v + strlen(v) - 1; t >= v && (*t == ' ' || *t == '\t'); t--)
            *t = '\0';
        const option *o = NULL;
        for (size_t i = 0; i < N_OPTIONS && !o; i++)
            if (!strcmp(OPTIONS[i].key, k))
                o = &OPTIONS[i];
        if (!o) {
            fprintf(stderr, "shoald: %s:%d: unknown key \"%s\"\n", path, n, k);
            rc = -1;
        } else {
            char from[PATH_MAX + 16];
            snprintf(from, sizeof from, "%s:%d", path, n);
            rc = set_option(o, v, from);
        }
    }
    fclose(f);
    return rc;
}

/* Beside the executable: build/shoald in a checkout → the checkout's directories. */
static void default_paths(void)
{
    char exe[PATH_MAX] = ".";
    ssize_t len = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (len > 0) {
        exe[len] = '\0';
        char *slash = strrchr(exe, '/');
        if (slash)
            *slash = '\0';
    }
    char base[PATH_MAX];
    snprintf(base, sizeof base, "%.*s/..", (int)(sizeof base - 8), exe);
    cfg.port = 8080;
    cfg.ws_port = 8081;
    cfg.workers = 2;
    cfg.reh_nice = 10;
    cfg.reh_queue = 8;
    cfg.mpi_ranks = 2;
    cfg.rate_limit = 200;
    cfg.ws_per_token = 64;
    cfg.listen_rate = 200;
    snprintf(cfg.bind, sizeof cfg.bind, "127.0.0.1");
    snprintf(cfg.db, sizeof cfg.db, "shoal.db");
    snprintf(cfg.web_root, sizeof cfg.web_root, "%.*s/web", PATH_MAX - 8, base);
    snprintf(cfg.migrations, sizeof cfg.migrations, "%.*s/migrations", PATH_MAX - 16, base);
    snprintf(cfg.vehicles, sizeof cfg.vehicles, "%.*s/engine/vehicles", PATH_MAX - 24, base);
    snprintf(cfg.rules, sizeof cfg.rules, "%.*s/engine/fuzzy", PATH_MAX - 24, base);
    snprintf(cfg.demo, sizeof cfg.demo, "%.*s/examples/missions/three-areas.json", PATH_MAX - 48, base);
    snprintf(cfg.log_level, sizeof cfg.log_level, "info");
}

static int configure(int argc, char **argv)
{
    default_paths();
    const char *file = getenv("SHOAL_CONFIG");
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--config") && i + 1 < argc)
            file = argv[i + 1];
    if (file && *file && read_config_file(file))
        return -1;
    for (size_t i = 0; i < N_OPTIONS; i++) {
        const char *v = getenv(OPTIONS[i].env);
        if (v && *v && set_option(&OPTIONS[i], v, OPTIONS[i].env))
            return -1;
    }
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            usage(stdout);
            exit(0);
        }
        if (!strcmp(argv[i], "--config")) {
            i++;
            continue;
        }
        const option *o = NULL;
        for (size_t k = 0; k < N_OPTIONS && !o; k++)
            if (!strcmp(OPTIONS[k].flag, argv[i]))
                o = &OPTIONS[k];
        if (!o) {
            fprintf(stderr, "shoald: unknown option \"%s\" (shoald --help)\n", argv[i]);
            return -1;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "shoald: %s needs a value\n", argv[i]);
            return -1;
        }
        if (set_option(o, argv[++i], o->flag))
            return -1;
    }
    if (cfg.port < 1 || cfg.ws_port < 1 || cfg.port == cfg.ws_port) {
        fprintf(stderr, "shoald: --port and --ws-port must be two different ports 1..65535\n");
        return -1;
    }
    if (cfg.workers < 1 || cfg.workers > 64) {
        fprintf(stderr, "shoald: --workers must be 1..64\n");
        return -1;
    }
    if (cfg.ws_per_token < 1 || cfg.ws_per_token > HUB_MAX_CLIENTS) {
        fprintf(stderr, "shoald: --ws-per-token must be 1..%d\n", HUB_MAX_CLIENTS);
        return -1;
    }
    for (int k = 0; k < 2; k++) {
        const char *v = k ? cfg.atm_pressure : cfg.water_density;
        double lo = k ? 50000 : 900, hi = k ? 120000 : 1100;
        char *end;
        double x = *v ? strtod(v, &end) : lo;
        if (*v && (*end || !(x >= lo && x <= hi))) {
            fprintf(stderr, "shoald: %s must be a number in [%g, %g]\n", k ? "--atm-pressure" : "--water-density", lo, hi);
            return -1;
        }
    }
    if (log_rank(cfg.log_level) < 0) {
        fprintf(stderr, "shoald: --log-level must be error, warn, info or debug\n");
        return -1;
    }
    return 0;
}

/* An empty database gets the demo mission, so a first start has something to show. */
static void load_demo(db *d)
{
    if (!cfg.demo[0])
        return;
    char *json = NULL;
    int64_t total = 0;
    shl_err e;
    if (db_mission_list(d, 0, 1, &json, &total, &e) != SHL_OK || total > 0) {
        free(json);
        return;
    }
    free(json);
    size_t len = 0;
    char *text = vdir_read(cfg.demo, MSN_MAX_BYTES, &len, &e);
    msn_mission *m = malloc(sizeof *m);
    msn_errors errs;
    int64_t id;
    if (text && m && msn_parse(text, len, m, &errs) == SHL_OK && db_mission_create(d, m->name, text, &id, &e) == SHL_OK)
        logf_(2, "loaded the demo mission \"%s\" as mission %lld", m->name, (long long)id);
    else
        logf_(1, "could not load the demo mission %s", cfg.demo);
    free(m);
    free(text);
}

static int is_loopback(const char *addr)
{
    struct in_addr a;
    return inet_pton(AF_INET, addr, &a) == 1 && (ntohl(a.s_addr) >> 24) == 127;
}

/* ---- shoald token ------------------------------------------------------------------- */

static void token_usage(FILE *f)
{
    fprintf(f, "usage: shoald token create --role operator|viewer --name NAME [shoald options]\n"
               "       shoald token list [--json] [shoald options]\n"
               "       shoald token revoke NAME|ID [shoald options]\n"
               "  Access tokens of the database shoald would open (--db, $SHOAL_DB or the config\n"
               "  file); works while shoald runs. A new token is printed once: only its hash is kept.\n");
}

static int token_fail(const char *verb, const shl_err *e)
{
    fprintf(stderr, "shoald: token %s: %s%s%s\n", verb, e->field, e->field[0] ? ": " : "", e->msg);
    return 1;
}

static int cmd_token(int argc, char **argv)
{
    const char *verb = argc > 2 ? argv[2] : NULL;
    if (!verb || !strcmp(verb, "--help") || !strcmp(verb, "-h")) {
        token_usage(verb ? stdout : stderr);
        return verb ? 0 : 2;
    }
    if (strcmp(verb, "create") && strcmp(verb, "list") && strcmp(verb, "revoke")) {
        fprintf(stderr, "shoald: token: unknown command \"%s\" (create, list or revoke)\n", verb);
        return 2;
    }
    /* the token's own arguments out, shoald's options (--db …) on to configure() */
    const char *role = NULL, *name = NULL, *which = NULL;
    int json = 0, n = 1;
    char **rest = calloc((size_t)argc + 1, sizeof *rest);
    if (!rest)
        return 1;
    rest[0] = argv[0];
    for (int i = 3; i < argc; i++) {
        if (!strcmp(argv[i], "--role") && i + 1 < argc)
            role = argv[++i];
        else if (!strcmp(argv[i], "--name") && i + 1 < argc)
            name = argv[++i];
        else if (!strcmp(argv[i], "--json"))
            json = 1;
        else if (argv[i][0] != '-' && !which && !strcmp(verb, "revoke"))
            which = argv[i];
        else
            rest[n++] = argv[i];
    }
    int rc = configure(n, rest);
    free(rest);
    if (rc)
        return 2;
    if (!strcmp(verb, "create") && (!name || auth_role_parse(role) == AUTH_NONE)) {
        fprintf(stderr, "shoald: token create: %s\n",
                !name ? "--name NAME is required (who or what holds the token)" : "--role must be operator or viewer");
        return 2;
    }
    if (!strcmp(verb, "revoke") && !which) {
        fprintf(stderr, "shoald: token revoke: which token? give its name or id (shoald token list)\n");
        return 2;
    }
    shl_err e;
    shl_err_clear(&e);
    db *d = db_open_beside(cfg.db, cfg.migrations, &e);
    if (!d)
        return token_fail(verb, &e);
    rc = 0;
    if (!strcmp(verb, "create")) {
        char tok[AUTH_TOKEN_LEN + 1], prefix[AUTH_PREFIX_LEN + 1], hash[AUTH_HASH_HEX + 1];
        int64_t id = 0;
        if (auth_token_new(tok, prefix, hash, &e) || db_token_create(d, name, role, prefix, hash, &id, &e)) {
            rc = token_fail(verb, &e);
        } else {
            printf("%s\n", tok);
            fprintf(stderr, "shoald: token %lld \"%s\" (%s) made; it is shown only now: keep it safe\n", (long long)id,
                    name, role);
        }
    } else if (!strcmp(verb, "revoke")) {
        if (db_token_revoke(d, which, &e))
            rc = token_fail(verb, &e);
        else
            fprintf(stderr, "shoald: token \"%s\" revoked\n", which);
    } else {
        char *list = NULL;
        json_t *arr = NULL;
        if (db_token_list(d, &list, &e)) {
            rc = token_fail(verb, &e);
        } else if (json) {
            printf("%s\n", list);
        } else if ((arr = json_loads(list, 0, NULL))) {
            printf("%-5s %-24s %-9s %-9s %-25s %s\n", "id", "name", "role", "prefix", "created", "revoked");
            size_t i;
            json_t *t;
            json_array_foreach(arr, i, t) {
                const char *rv = json_string_value(json_object_get(t, "revoked_at"));
                printf("%-5lld %-24s %-9s %-9s %-25s %s\n", (long long)json_integer_value(json_object_get(t, "id")),
                       json_string_value(json_object_get(t, "name")), json_string_value(json_object_get(t, "role")),
                       json_string_value(json_object_get(t, "prefix")),
                       json_string_value(json_object_get(t, "created_at")), rv ? rv : "-");
            }
        }
        json_decref(arr);
        free(list);
    }
    db_close(d);
    return rc;
}

/* The websocket handshake's token, judged as the API judges a request's. */
static int ws_auth(void *ctx, const char *token, int64_t *key)
{
    db_token who;
    memset(&who, 0, sizeof who);
    shl_err e;
    auth_role r = api_authenticate(ctx, token, &who, &e);
    *key = who.id;
    return r != AUTH_NONE;
}

/* Which watchers' keys still stand: a token not revoked; no token (key 0) while the
 * store still serves without one. One look at the tokens for the lot. */
static void ws_alive(void *ctx, const int64_t *keys, int n, unsigned char *alive)
{
    api *a = ctx;
    shl_err e;
    char *list = NULL;
    if (db_token_list(a->d, &list, &e) != SHL_OK)
        return; /* the store failed: nobody is closed for that */
    json_t *arr = json_loads(list, 0, NULL);
    free(list);
    int64_t live = 0;
    size_t i;
    json_t *t;
    json_array_foreach(arr, i, t)
        live += json_is_null(json_object_get(t, "revoked_at")) || !json_object_get(t, "revoked_at");
    for (int k = 0; k < n; k++) {
        if (keys[k] == 0) {
            alive[k] = live == 0 && a->open_ok;
            continue;
        }
        alive[k] = 0;
        json_array_foreach(arr, i, t)
            if (json_integer_value(json_object_get(t, "id")) == keys[k] && !json_string_value(json_object_get(t, "revoked_at")))
                alive[k] = 1;
    }
    json_decref(arr);
}

int main(int argc, char **argv)
{
    if (argc > 1 && !strcmp(argv[1], "token"))
        return cmd_token(argc, argv);
    if (argc > 1 && !strcmp(argv[1], "backup")) /* shoald backup [--db FILE] OUT.db */
        return bk_main(argc - 1, argv + 1);
    if (configure(argc, argv))
        return 2;
    /* SIGPIPE from a watcher gone away must not kill the server; the others wait for
     * the signal thread (blocked before any library starts a thread) */
    signal(SIGPIPE, SIG_IGN);
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &set, NULL);
    shl_err e;
    shl_err_clear(&e);
    db *d = db_open(cfg.db, cfg.migrations, &e);
    if (!d) {
        logf_(0, "database %s: %s%s%s", cfg.db, e.field, e.field[0] ? ": " : "", e.msg);
        return 1;
    }
    int interrupted = db_runs_interrupted_at_open(d);
    if (interrupted)
        logf_(1, "%d run(s) were flying when the server last stopped: marked interrupted", interrupted);
    load_demo(d);
    int64_t live = 0;
    if (db_token_live(d, &live, &e) != SHL_OK) {
        logf_(0, "database %s: %s", cfg.db, e.msg);
        db_close(d);
        return 1;
    }
    if (live == 0 && !is_loopback(cfg.bind)) {
        logf_(0, "--bind %s: the database holds no access token, so shoald serves on loopback only. Make one "
                 "first: shoald token create --role operator --name NAME --db %s",
              cfg.bind, cfg.db);
        db_close(d);
        return 2;
    }
    if (live == 0)
        logf_(1, "NO ACCESS TOKENS: serving without authentication, on loopback (%s) only. Anyone on this machine "
                 "can read and change everything. Make a token to require one: shoald token create --role "
                 "operator --name NAME",
              cfg.bind);
    else
        logf_(2, "%lld live access token(s): every request needs one", (long long)live);
    static api a;
    a.open_ok = is_loopback(cfg.bind);
    a.ws_per_token = cfg.ws_per_token;
    a.rate_limit = cfg.rate_limit;
    if (cfg.rate_limit > 0 && !(a.limiter = auth_limiter_new(cfg.rate_limit, 2.0 * cfg.rate_limit, &e))) {
        logf_(0, "%s: %s", e.field, e.msg);
        db_close(d);
        return 1;
    }
    a.d = d;
    a.answers = cache_new(); /* NULL (no memory): every GET is rendered afresh */
    const char *iface = strcmp(cfg.bind, "0.0.0.0") ? cfg.bind : NULL;
    hub *h = hub_start(iface, cfg.ws_port, ws_auth, ws_alive, &a, cfg.ws_per_token, &e);
    if (!h) {
        logf_(0, "%s: %s", e.field, e.msg);
        db_close(d);
        return 1;
    }
    rm *runs = rm_create(d, h, cfg.vehicles, cfg.rules, cfg.workers, &e);
    if (!runs) {
        logf_(0, "%s: %s", e.field, e.msg);
        hub_stop(h);
        db_close(d);
        return 1;
    }
    rj_opts ro = {.threads = cfg.reh_threads, .nice = cfg.reh_nice, .max_queued = cfg.reh_queue,
                  .mpi_hostfile = cfg.mpi_hostfile, .mpi_ranks = cfg.mpi_ranks, .shoal_bin = cfg.shoal_bin,
                  .vehicle_dir = cfg.vehicles, .rules_dir = cfg.rules};
    rj *rehearsals = rj_create(d, h, &ro, &e);
    if (!rehearsals) {
        logf_(0, "%s: %s", e.field, e.msg);
        rm_destroy(runs);
        hub_stop(h);
        db_close(d);
        return 1;
    }
    a.rehearsals = rehearsals;
    a.runs = runs;
    a.h = h;
    a.ws_port = hub_port(h);
    snprintf(a.ws_url, sizeof a.ws_url, "%s", cfg.ws_url);
    snprintf(a.vehicle_dir, sizeof a.vehicle_dir, "%s", cfg.vehicles);
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    a.started = ts.tv_sec + 1e-9 * ts.tv_nsec;
    struct timespec wall;
    clock_gettime(CLOCK_REALTIME, &wall);
    a.started_unix = wall.tv_sec + 1e-9 * wall.tv_nsec;
    if (cfg.tiles[0] && !(a.tiles = tile_open(cfg.tiles, &e))) {
        logf_(0, "%s: %s", e.field, e.msg);
        rj_destroy(rehearsals);
        rm_destroy(runs);
        hub_stop(h);
        db_close(d);
        return 1;
    }
    lsn_config lc = {.mavlink_udp = cfg.mavlink_udp, .nmea_udp = cfg.nmea_udp, .nmea_tcp = cfg.nmea_tcp,
                     .nmea_relay = cfg.nmea_relay, .allow = cfg.listen_allow, .rate = cfg.listen_rate,
                     .key_hex = cfg.mavlink_key, .names = cfg.mavlink_names,
                     .density = cfg.water_density[0] ? strtod(cfg.water_density, NULL) : 0,
                     .atm_pa = cfg.atm_pressure[0] ? strtod(cfg.atm_pressure, NULL) : 0};
    if (!(a.listen = lsn_start(&lc, d, h, &e))) {
        logf_(0, "%s: %s", e.field, e.msg);
        rj_destroy(rehearsals);
        rm_destroy(runs);
        hub_stop(h);
        tile_close(a.tiles);
        db_close(d);
        return 1;
    }
    if (lsn_mavlink_port(a.listen))
        logf_(2, "MAVLink on udp %s (port %d)%s", cfg.mavlink_udp, lsn_mavlink_port(a.listen),
              cfg.mavlink_key[0] ? ", signed frames only" : "");
    if (lsn_nmea_udp_port(a.listen))
        logf_(2, "NMEA on udp %s (port %d)", cfg.nmea_udp, lsn_nmea_udp_port(a.listen));
    http_config hc = {.iface = iface, .port = cfg.port, .threads = 2, .web_root = cfg.web_root,
                      .cors_origin = cfg.cors_origin, .trusted_proxies = cfg.trusted_proxy,
                      .head_timeout_s = (unsigned)cfg.head_timeout, .min_body_rate = (unsigned)cfg.min_body_rate,
                      .per_ip_connections = (unsigned)cfg.per_ip, .access_log = cfg.access_log,
                      .access_log_stderr = log_rank(cfg.log_level) >= 2};
    http_server *hs = http_start(&hc, api_handle, &a, &e);
    if (!hs) {
        logf_(0, "%s: %s", e.field, e.msg);
        lsn_stop(a.listen);
        rj_destroy(rehearsals);
        rm_destroy(runs);
        hub_stop(h);
        tile_close(a.tiles);
        db_close(d);
        return 1;
    }
    a.http = hs;
    logf_(2, "serving http://%s:%d/ (API under /api, websocket ws://%s:%d/, database %s)", cfg.bind, cfg.port,
          cfg.bind, a.ws_port, cfg.db);
    printf("shoald: http://%s:%d/\n", cfg.bind, cfg.port);
    fflush(stdout);
    int sig = 0;
    for (;;) {
        sigwait(&set, &sig);
        if (sig != SIGHUP)
            break;
        /* logrotate has moved the access log: a new file from here on */
        if (http_access_log_reopen(hs))
            logf_(1, "SIGHUP: cannot reopen the access log %s: %s", cfg.access_log, strerror(errno));
        else if (cfg.access_log[0])
            logf_(2, "SIGHUP: access log %s reopened", cfg.access_log);
    }
    logf_(2, "signal %d: stopping", sig);
    http_stop(hs);
    lsn_stop(a.listen); /* after HTTP: an upload's handler may wait on it */
    rj_destroy(rehearsals);
    rm_destroy(runs);
    hub_stop(h);
    tile_close(a.tiles);
    auth_limiter_free(a.limiter);
    cache_free(a.answers);
    db_close(d);
    return 0;
}
