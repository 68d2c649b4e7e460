/* SPDX-License-Identifier: MIT
 * db.c — the SQLite store of shoald (see db.h for the contract). This file owns the
 * connections, the migrations, the statements, the batch queue and its flusher thread.
 *
 * Locks, always taken in this order: wmu (the read-write connection and everything a
 * write transaction touches, including drop_err) → qmu (the batch queue) → smu (the
 * figures). Readers take a connection from the pool (pmu) and hold no other lock while
 * they read. The queue has its own lock so producers never wait behind a commit's
 * fsync; a flush takes the whole queue under qmu and commits it under wmu, so a
 * db_flush that gets wmu knows every row queued before it is either committed or in
 * the queue it is about to take.
 *
 * Statements are prepared on first use per connection (SQLITE_PREPARE_PERSISTENT) and
 * kept until db_close; every use ends in finish(), which resets them at once because
 * an un-reset SELECT keeps its read transaction open and starves checkpoints. */
#include "db.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#define N_READERS 4
#define MAX_MIGRATION_BYTES (1L << 20)
#define MAX_MIGRATIONS 9999
#define RETRY_S 0.25 /* the flusher's pause after a failed commit */
#define JSON_OUT (JSON_COMPACT | JSON_REAL_PRECISION(12))
#define NOW "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')"

/* ---- statements ------------------------------------------------------------------ */

enum {
    Q_BEGIN, Q_RBEGIN, Q_COMMIT, Q_ROLLBACK,
    Q_MISSION_INSERT, Q_REVISION_INSERT, Q_MISSION_REVISION, Q_MISSION_UPDATE, Q_MISSION_GET,
    Q_REVISION_GET, Q_REVISION_EXISTS, Q_REVISION_COUNT, Q_REVISION_PAGE, Q_MISSION_EXISTS, Q_MISSION_ACTIVE_RUN, Q_MISSION_DELETE,
    Q_MISSION_COUNT, Q_MISSION_PAGE,
    Q_PLAN_INSERT, Q_PLAN_GET, Q_PLAN_EXISTS, Q_PLAN_COUNT, Q_PLAN_PAGE,
    Q_RUN_INSERT, Q_RUN_STATE, Q_RUN_SET, Q_RUN_GAPS_SET, Q_RUN_GAPS_GET, Q_RUN_GET, Q_RUN_EXISTS, Q_RUN_COUNT, Q_RUN_PAGE, Q_RUNS_INTERRUPT,
    Q_EVENT_INSERT, Q_TELEMETRY_INSERT, Q_RELAY_ENSURE, Q_CONTACT_INSERT,
    Q_EVENTS, Q_TELEMETRY_ALL, Q_TELEMETRY_VEHICLE, Q_CONTACTS, Q_RELAY_TELEMETRY,
    Q_RELAY_TOUCH, Q_RELAY_EXISTS, Q_RELAY_LIST,
    Q_TOKEN_INSERT, Q_TOKEN_LIST, Q_TOKEN_REVOKE, Q_TOKEN_LIVE, Q_TOKEN_PREFIX,
    Q_SV_CREATE, Q_SV_MAX, Q_SV_NAME, Q_SV_INSERT,
    Q_REH_INSERT, Q_REH_STATE, Q_REH_SET, Q_REH_GET, Q_REH_EXISTS, Q_REH_COUNT, Q_REH_PAGE, Q_REH_RUN_INSERT,
    Q_REH_RUNS, Q_REH_DELETE, Q_REHS_INTERRUPT,
    Q_COUNT
};

/* Page queries bind ?1 key (unused by the unkeyed lists), ?2 limit, ?3 offset, so one
 * caller (read_json) serves them all. Column names are the JSON keys. */
static const char *const SQL[Q_COUNT] = {
    [Q_BEGIN] = "BEGIN IMMEDIATE",
    [Q_RBEGIN] = "BEGIN",
    [Q_COMMIT] = "COMMIT",
    [Q_ROLLBACK] = "ROLLBACK",
    [Q_MISSION_INSERT] = "INSERT INTO missions(name, revision, created_at, updated_at) VALUES(?1, 1, " NOW ", " NOW ")",
    /* a NULL document copies the previous revision's, inside the database */
    [Q_REVISION_INSERT] = "INSERT INTO mission_revisions(mission_id, revision, document, created_at) VALUES(?1, ?2, "
                          "COALESCE(?3, (SELECT document FROM mission_revisions "
                          "WHERE mission_id = ?1 AND revision = ?2 - 1)), "
                          NOW ")",
    [Q_MISSION_REVISION] = "SELECT revision FROM missions WHERE id = ?1",
    [Q_MISSION_UPDATE] = "UPDATE missions SET name = COALESCE(?2, name), revision = ?3, updated_at = " NOW
                         " WHERE id = ?1",
    [Q_MISSION_GET] = "SELECT m.id, m.name, m.revision, m.created_at, m.updated_at, r.document FROM missions m "
                      "JOIN mission_revisions r ON r.mission_id = m.id AND r.revision = m.revision WHERE m.id = ?1",
    [Q_REVISION_GET] = "SELECT document FROM mission_revisions WHERE mission_id = ?1 AND revision = ?2",
    [Q_REVISION_EXISTS] = "SELECT 1 FROM mission_revisions WHERE mission_id = ?1 AND revision = ?2",
    [Q_REVISION_COUNT] = "SELECT count(*) FROM mission_revisions WHERE mission_id = ?1",
    /* the name as that revision had it: the operator tells revisions apart by it */
    [Q_REVISION_PAGE] = "SELECT revision, created_at, json_extract(document, '$.name') AS name FROM mission_revisions "
                        "WHERE mission_id = ?1 ORDER BY revision DESC LIMIT ?2 OFFSET ?3",
    [Q_MISSION_EXISTS] = "SELECT 1 FROM missions WHERE id = ?1",
    [Q_MISSION_ACTIVE_RUN] = "SELECT r.id, r.state FROM runs r JOIN plans p ON p.id = r.plan_id "
                             "WHERE p.mission_id = ?1 "
                             "AND r.state IN ('queued', 'running', 'paused') LIMIT 1",
    [Q_MISSION_DELETE] = "DELETE FROM missions WHERE id = ?1",
    [Q_MISSION_COUNT] = "SELECT count(*) FROM missions",
    [Q_MISSION_PAGE] = "SELECT id, name, revision, created_at, updated_at FROM missions "
                       "ORDER BY id DESC LIMIT ?2 OFFSET ?3",
    [Q_PLAN_INSERT] = "INSERT INTO plans(mission_id, mission_revision, created_at, summary, plan) "
                      "VALUES(?1, ?2, " NOW ", ?3, ?4)",
    [Q_PLAN_GET] = "SELECT id, mission_id, mission_revision, created_at, summary, plan FROM plans WHERE id = ?1",
    [Q_PLAN_EXISTS] = "SELECT 1 FROM plans WHERE id = ?1",
    [Q_PLAN_COUNT] = "SELECT count(*) FROM plans WHERE mission_id = ?1",
    [Q_PLAN_PAGE] = "SELECT id, mission_id, mission_revision, created_at, summary FROM plans WHERE mission_id = ?1 "
                    "ORDER BY id DESC LIMIT ?2 OFFSET ?3",
    [Q_RUN_INSERT] = "INSERT INTO runs(plan_id, seed, time_scale, rate_hz, faults, state, created_at) "
                     "VALUES(?1, ?2, ?3, ?4, ?5, 'queued', " NOW ")",
    [Q_RUN_STATE] = "SELECT state FROM runs WHERE id = ?1",
    [Q_RUN_SET] = "UPDATE runs SET state = ?2, summary = COALESCE(?3, summary), error = COALESCE(?4, error), "
                  "started_at = CASE WHEN ?2 = 'running' THEN COALESCE(started_at, " NOW ") ELSE started_at END, "
                  "ended_at = CASE WHEN ?2 IN ('stopped', 'finished', 'failed', 'interrupted') THEN " NOW
                  " ELSE ended_at END WHERE id = ?1",
    [Q_RUN_GAPS_SET] = "UPDATE runs SET gaps = ?2 WHERE id = ?1",
    [Q_RUN_GAPS_GET] = "SELECT gaps FROM runs WHERE id = ?1",
    [Q_RUN_GET] = "SELECT r.id, r.plan_id, p.mission_id, r.seed, r.time_scale, r.rate_hz, r.faults, r.state, "
                  "r.created_at, r.started_at, r.ended_at, r.summary, r.error FROM runs r "
                  "JOIN plans p ON p.id = r.plan_id WHERE r.id = ?1",
    [Q_RUN_EXISTS] = "SELECT 1 FROM runs WHERE id = ?1",
    [Q_RUN_COUNT] = "SELECT count(*) FROM runs",
    [Q_RUN_PAGE] = "SELECT r.id, r.plan_id, p.mission_id, r.seed, r.time_scale, r.rate_hz, r.state, r.created_at, "
                   "r.started_at, r.ended_at, r.error FROM runs r JOIN plans p ON p.id = r.plan_id "
                   "ORDER BY r.id DESC LIMIT ?2 OFFSET ?3",
    [Q_RUNS_INTERRUPT] = "UPDATE runs SET state = 'interrupted', ended_at = " NOW ", "
                         "error = COALESCE(error, 'the server restarted during the run') "
                         "WHERE state IN ('running', 'paused')",
    [Q_EVENT_INSERT] = "INSERT INTO events(run_id, seq, t_s, kind, vehicle, body) VALUES(?1, ?2, ?3, ?4, ?5, ?6)",
    [Q_TELEMETRY_INSERT] = "INSERT INTO telemetry(run_id, relay, t_s, vehicle, body) VALUES(?1, ?2, ?3, ?4, ?5)",
    [Q_RELAY_ENSURE] = "INSERT INTO relays(name, created_at, last_seen_at, frames) VALUES(?1, " NOW ", " NOW ", 0) "
                       "ON CONFLICT(name) DO NOTHING",
    [Q_CONTACT_INSERT] = "INSERT INTO contacts(run_id, t_s, vehicle, lon, lat, object, documented) "
                         "VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7)",
    [Q_EVENTS] = "SELECT seq, t_s, kind, vehicle, body FROM events WHERE run_id = ?1 AND seq > ?2 "
                 "ORDER BY seq LIMIT ?3",
    [Q_TELEMETRY_ALL] = "SELECT t_s, vehicle, body FROM telemetry WHERE run_id = ?1 AND t_s >= ?2 AND t_s < ?3 "
                        "ORDER BY t_s, vehicle, id LIMIT ?4",
    [Q_TELEMETRY_VEHICLE] = "SELECT t_s, vehicle, body FROM telemetry WHERE run_id = ?1 AND t_s >= ?2 AND t_s < ?3 "
                            "AND vehicle = ?5 ORDER BY t_s, id LIMIT ?4",
    [Q_CONTACTS] = "SELECT t_s, vehicle, lon, lat, object, documented FROM contacts WHERE run_id = ?1 AND t_s >= ?2 "
                   "AND t_s < ?3 ORDER BY t_s, id LIMIT ?4",
    [Q_RELAY_TELEMETRY] = "SELECT t_s, vehicle, body FROM telemetry WHERE relay = ?1 AND t_s >= ?2 AND t_s < ?3 "
                          "ORDER BY t_s, id LIMIT ?4",
    [Q_RELAY_TOUCH] = "INSERT INTO relays(name, created_at, last_seen_at, frames) VALUES(?1, " NOW ", " NOW ", ?2) "
                      "ON CONFLICT(name) DO UPDATE SET last_seen_at = excluded.last_seen_at, "
                      "frames = frames + excluded.frames",
    [Q_RELAY_EXISTS] = "SELECT 1 FROM relays WHERE name = ?1",
    [Q_RELAY_LIST] = "SELECT name, created_at, last_seen_at, frames FROM relays ORDER BY name LIMIT 1000",
    [Q_TOKEN_INSERT] = "INSERT INTO tokens(name, role, prefix, hash, created_at) VALUES(?1, ?2, ?3, ?4, " NOW ")",
    [Q_TOKEN_LIST] = "SELECT id, name, role, prefix, created_at, revoked_at FROM tokens ORDER BY id LIMIT 1000",
    /* by name, or by id when the text is one: CAST keeps a name like "7x" from matching id 7 */
    [Q_TOKEN_REVOKE] = "UPDATE tokens SET revoked_at = " NOW " WHERE revoked_at IS NULL "
                       "AND (name = ?1 OR CAST(id AS TEXT) = ?1)",
    [Q_TOKEN_LIVE] = "SELECT count(*) FROM tokens WHERE revoked_at IS NULL",
    [Q_TOKEN_PREFIX] = "SELECT id, role, name, hash FROM tokens WHERE revoked_at IS NULL AND prefix = ?1 "
                       "ORDER BY id LIMIT 4",
    /* schema_version is the one table this file creates: migrations are recorded in it */
    [Q_SV_CREATE] = "CREATE TABLE IF NOT EXISTS schema_version (version INTEGER PRIMARY KEY, name TEXT NOT NULL, "
                    "applied_at TEXT NOT NULL)",
    [Q_SV_MAX] = "SELECT coalesce(max(version), 0) FROM schema_version",
    [Q_SV_NAME] = "SELECT name FROM schema_version WHERE version = ?1",
    [Q_SV_INSERT] = "INSERT INTO schema_version(version, name, applied_at) VALUES(?1, ?2, " NOW ")",
    [Q_REH_INSERT] = "INSERT INTO rehearsals(plan_id, runs, first_seed, faults, where_run, state, created_at) "
                     "VALUES(?1, ?2, ?3, ?4, ?5, 'queued', " NOW ")",
    [Q_REH_STATE] = "SELECT state FROM rehearsals WHERE id = ?1",
    [Q_REH_SET] = "UPDATE rehearsals SET state = ?2, summary = COALESCE(?3, summary), error = COALESCE(?4, error), "
                  "started_at = CASE WHEN ?2 = 'running' THEN COALESCE(started_at, " NOW ") ELSE started_at END, "
                  "ended_at = CASE WHEN ?2 IN ('stopped', 'finished', 'failed', 'interrupted') THEN " NOW
                  " ELSE ended_at END WHERE id = ?1",
    [Q_REH_GET] = "SELECT h.id, h.plan_id, p.mission_id, h.runs, h.first_seed, h.faults, h.where_run, h.state, "
                  "h.created_at, h.started_at, h.ended_at, h.summary, h.error, "
                  "(SELECT count(*) FROM rehearsal_runs WHERE rehearsal_id = h.id) FROM rehearsals h "
                  "JOIN plans p ON p.id = h.plan_id WHERE h.id = ?1",
    [Q_REH_EXISTS] = "SELECT 1 FROM rehearsals WHERE id = ?1",
    [Q_REH_COUNT] = "SELECT count(*) FROM rehearsals WHERE plan_id = ?1",
    [Q_REH_PAGE] = "SELECT h.id, h.plan_id, h.runs, h.first_seed, h.where_run, h.state, h.created_at, h.started_at, "
                   "h.ended_at, h.error, (SELECT count(*) FROM rehearsal_runs WHERE rehearsal_id = h.id) AS done "
                   "FROM rehearsals h WHERE h.plan_id = ?1 ORDER BY h.id DESC LIMIT ?2 OFFSET ?3",
    [Q_REH_RUN_INSERT] = "INSERT INTO rehearsal_runs(rehearsal_id, seed, result) VALUES(?1, ?2, ?3)",
    /* the stored text itself, joined: a result read back is the same bits (no re-dump) */
    [Q_REH_RUNS] = "SELECT '[' || coalesce(group_concat(result, ','), '') || ']' FROM (SELECT result FROM "
                   "rehearsal_runs WHERE rehearsal_id = ?1 ORDER BY seed LIMIT ?2 OFFSET ?3)",
    [Q_REH_DELETE] = "DELETE FROM rehearsals WHERE id = ?1",
    [Q_REHS_INTERRUPT] = "UPDATE rehearsals SET state = 'interrupted', ended_at = " NOW ", "
                         "error = COALESCE(error, 'the server restarted before the rehearsal ended') "
                         "WHERE state IN ('queued', 'running')",
};

/* Columns whose text is JSON (emitted as JSON, not as a string) or 0/1 (a boolean). */
static const char *const JSON_COLUMNS[] = {"body", "summary", "faults", "result"};
static const char *const BOOL_COLUMNS[] = {"documented"};

static const char *const STATES[] = {"queued", "running", "paused", "stopped", "finished", "failed", "interrupted"};
enum { S_QUEUED, S_RUNNING, S_PAUSED, S_STOPPED, S_FINISHED, S_FAILED, S_INTERRUPTED, N_STATES };
#define BIT(s) (1u << (s))
#define ENDS (BIT(S_STOPPED) | BIT(S_FAILED) | BIT(S_INTERRUPTED))
/* The states each state may move to (db.h); a final state moves nowhere. */
static const unsigned NEXT[N_STATES] = {
    [S_QUEUED] = BIT(S_QUEUED) | BIT(S_RUNNING) | ENDS,
    [S_RUNNING] = BIT(S_RUNNING) | BIT(S_PAUSED) | BIT(S_FINISHED) | ENDS,
    [S_PAUSED] = BIT(S_PAUSED) | BIT(S_RUNNING) | ENDS,
};

static const double BUCKET_LE[DB_COMMIT_BUCKETS] = {0.001, 0.005, 0.01, 0.05, 0.1, 0.5, 1, INFINITY};

typedef struct conn {
    sqlite3 *h;
    sqlite3_stmt *st[Q_COUNT];
} conn;

/* One queued row with its strings in buf. */
enum { R_EVENT, R_TELEMETRY, R_CONTACT };
typedef struct row {
    struct row *next;
    double queued_at; /* monotonic s */
    size_t bytes;
    int type, vehicle, documented;
    int64_t run_id, seq;
    double t_s, lon, lat;
    const char *text; /* event kind, relay name or contact object; NULL when none */
    const char *body; /* JSON or NULL */
    char buf[];
} row;

struct db {
    char *path;
    conn w;                        /* the read-write connection, under wmu */
    pthread_mutex_t wmu;
    shl_err drop_err;              /* the first row dropped since the last db_flush (code SHL_OK: none) */
    conn r[N_READERS];             /* read-only pool */
    int free_r[N_READERS], n_free; /* indexes into r, under pmu */
    pthread_mutex_t pmu;
    pthread_cond_t pcv;
    row *head, *tail;              /* the batch queue, under qmu */
    size_t qn, qbytes;
    size_t qflight;                /* rows taken by a flush that has not ended */
    int stop;
    double retry_at;               /* the flusher waits until then after a failure */
    pthread_mutex_t qmu;
    pthread_cond_t qcv;            /* rows arrived, or stop */
    pthread_t flusher;
    int flusher_started;
    double tx_t0;                  /* when the present write transaction began */
    db_stats_t stats;              /* under smu; rows_queued and wal_bytes filled by db_stats */
    pthread_mutex_t smu;
    int interrupted;
    int beside;                    /* a tool's handle beside a running server: no run marking */
};

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- statement helpers ----------------------------------------------------------- */

/* Every SQLite failure is about the storage, so its field is "db" (db.h). A full disk
 * is SQLITE_FULL when a write into the database or its WAL came up short, but an
 * I/O error when the ENOSPC hit elsewhere (growing the -shm index, a truncate):
 * both are the same news for the operator, so both are SHL_ERANGE. */
static shl_code sql_fail(const conn *c, int rc, shl_err *e)
{
    int p = rc & 0xff, os = c && c->h ? sqlite3_system_errno(c->h) : 0;
    const char *msg = c && c->h ? sqlite3_errmsg(c->h) : sqlite3_errstr(rc);
    if (p == SQLITE_FULL || (p == SQLITE_IOERR && (os == ENOSPC || os == EDQUOT)))
        return shl_fail(e, SHL_ERANGE, "db", "the disk holding the database is full: nothing was written "
                        "(free space beside the database file; sqlite: %s)", msg);
    shl_code code = p == SQLITE_NOMEM ? SHL_ENOMEM : SHL_ESTATE;
    return shl_fail(e, code, "db", "sqlite: %s (%s)", msg, sqlite3_errstr(rc));
}

static void finish(sqlite3_stmt *st)
{
    if (st) {
        sqlite3_reset(st);
        sqlite3_clear_bindings(st);
    }
}

/* *st := statement q of c, prepared on first use and bound from fmt: 'i' int64_t, 'n'
 * int, 'd' double, 't' text (NULL binds NULL). Arguments past the statement's
 * parameter count are skipped, so an existence check can take the same arguments as
 * the query it guards; ap itself is left unread for the next statement. Texts are
 * bound SQLITE_STATIC: the caller's strings outlive the step. */
static shl_code bind_va(conn *c, int q, sqlite3_stmt **st, shl_err *e, const char *fmt, va_list ap)
{
    int rc = SQLITE_OK;
    *st = NULL;
    if (!c->st[q])
        rc = sqlite3_prepare_v3(c->h, SQL[q], -1, SQLITE_PREPARE_PERSISTENT, &c->st[q], NULL);
    if (rc != SQLITE_OK)
        return sql_fail(c, rc, e);
    sqlite3_stmt *s = c->st[q];
    int np = sqlite3_bind_parameter_count(s);
    va_list cp;
    va_copy(cp, ap);
    for (int i = 1; rc == SQLITE_OK && fmt && fmt[i - 1]; i++) {
        char t = fmt[i - 1];
        int64_t vi = t == 'i' ? va_arg(cp, int64_t) : t == 'n' ? va_arg(cp, int) : 0;
        double vd = t == 'd' ? va_arg(cp, double) : 0;
        const char *vt = t == 't' ? va_arg(cp, const char *) : NULL;
        if (i > np)
            continue;
        rc = t == 'd' ? sqlite3_bind_double(s, i, vd)
             : t == 't' ? (vt ? sqlite3_bind_text(s, i, vt, -1, SQLITE_STATIC) : sqlite3_bind_null(s, i))
                        : sqlite3_bind_int64(s, i, vi);
    }
    va_end(cp);
    if (rc != SQLITE_OK) {
        finish(s);
        return sql_fail(c, rc, e);
    }
    *st = s;
    return SHL_OK;
}

static shl_code bind(conn *c, int q, sqlite3_stmt **st, shl_err *e, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    shl_code rc = bind_va(c, q, st, e, fmt, ap);
    va_end(ap);
    return rc;
}

/* Runs statement q to its end. *src (may be NULL) gets SQLite's code, for callers
 * that tell a constraint from a storage failure. */
static shl_code exec_q(conn *c, int q, int *src, shl_err *e, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    sqlite3_stmt *st;
    shl_code out = bind_va(c, q, &st, e, fmt, ap);
    va_end(ap);
    int rc = SQLITE_MISUSE;
    if (out == SHL_OK) {
        while ((rc = sqlite3_step(st)) == SQLITE_ROW)
            ;
        out = rc == SQLITE_DONE ? SHL_OK : sql_fail(c, rc, e);
        finish(st);
    }
    if (src)
        *src = rc;
    return out;
}

/* The first column of statement q's first row as an integer (v may be NULL): *found 1
 * and *v set, or *found 0. */
static shl_code lookup_va(conn *c, int q, int64_t *v, int *found, shl_err *e, const char *fmt, va_list ap)
{
    sqlite3_stmt *st;
    shl_code out = bind_va(c, q, &st, e, fmt, ap);
    *found = 0;
    if (out != SHL_OK)
        return out;
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        *found = 1;
        if (v)
            *v = sqlite3_column_int64(st, 0);
    } else if (rc != SQLITE_DONE) {
        out = sql_fail(c, rc, e);
    }
    finish(st);
    return out;
}

static shl_code lookup(conn *c, int q, int64_t *v, int *found, shl_err *e, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    shl_code rc = lookup_va(c, q, v, found, e, fmt, ap);
    va_end(ap);
    return rc;
}

static shl_code not_found(shl_err *e, const char *field, int64_t id)
{
    return shl_fail(e, SHL_ENOTFOUND, field, "no row with %s %lld", field, (long long)id);
}

/* Steps a bound single-row query: SHL_OK with the row ready, else finished and
 * SHL_ENOTFOUND naming field or the storage failure. */
static shl_code step_one(conn *c, sqlite3_stmt *st, const char *field, int64_t id, shl_err *e)
{
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW)
        return SHL_OK;
    finish(st);
    return rc == SQLITE_DONE ? not_found(e, field, id) : sql_fail(c, rc, e);
}

/* Column i as a malloc'd string, NULL for SQL NULL; *rc SHL_ENOMEM when a copy fails. */
static char *dup_col(sqlite3_stmt *st, int i, shl_code *rc)
{
    const unsigned char *t = sqlite3_column_text(st, i);
    if (!t)
        return NULL;
    char *s = strdup((const char *)t);
    if (!s)
        *rc = SHL_ENOMEM;
    return s;
}

static void copy_col(sqlite3_stmt *st, int i, char *out, size_t cap)
{
    const unsigned char *t = sqlite3_column_text(st, i);
    snprintf(out, cap, "%s", t ? (const char *)t : "");
}

static int in_list(const char *name, const char *const *list, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (strcmp(name, list[i]) == 0)
            return 1;
    return 0;
}

/* Column i of a stepped row as a new JSON value (NULL when out of memory or when a
 * stored JSON text does not parse). */
static json_t *col_json(sqlite3_stmt *st, int i)
{
    const char *k = sqlite3_column_name(st, i);
    switch (sqlite3_column_type(st, i)) {
    case SQLITE_INTEGER:
        return in_list(k, BOOL_COLUMNS, sizeof BOOL_COLUMNS / sizeof *BOOL_COLUMNS)
                   ? json_boolean(sqlite3_column_int64(st, i))
                   : json_integer(sqlite3_column_int64(st, i));
    case SQLITE_FLOAT: return json_real(sqlite3_column_double(st, i));
    case SQLITE_NULL: return json_null();
    default: {
        const char *t = (const char *)sqlite3_column_text(st, i);
        return in_list(k, JSON_COLUMNS, sizeof JSON_COLUMNS / sizeof *JSON_COLUMNS)
                   ? json_loads(t ? t : "null", JSON_DECODE_ANY, NULL)
                   : json_string(t ? t : "");
    }
    }
}

/* Appends every row of st (bound, not yet stepped) to arr as an object keyed by column
 * name; finishes st. */
static shl_code rows_to_json(conn *c, sqlite3_stmt *st, json_t *arr, shl_err *e)
{
    int rc = SQLITE_DONE, nc = sqlite3_column_count(st);
    shl_code out = SHL_OK;
    while (out == SHL_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        json_t *o = json_object();
        for (int i = 0; o && i < nc; i++)
            if (json_object_set_new(o, sqlite3_column_name(st, i), col_json(st, i)) != 0) {
                json_decref(o);
                o = NULL;
            }
        if (!o || json_array_append_new(arr, o) != 0)
            out = shl_fail(e, SHL_ENOMEM, "db", "cannot build a JSON row (out of memory, or a stored text is bad)");
    }
    if (out == SHL_OK && rc != SQLITE_DONE)
        out = sql_fail(c, rc, e);
    finish(st);
    return out;
}

/* ---- connections ------------------------------------------------------------------ */

/* The recipe of SERVER-NOTES §2.1 for any connection. */
static shl_code conn_open(conn *c, const char *path, int readonly, shl_err *e)
{
    memset(c, 0, sizeof *c);
    int flags = (readonly ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) | SQLITE_OPEN_NOMUTEX;
    int rc = sqlite3_open_v2(path, &c->h, flags, NULL);
    if (rc != SQLITE_OK)
        return shl_fail(e, SHL_ESTATE, "path", "cannot open %s: %s", path,
                        c->h ? sqlite3_errmsg(c->h) : sqlite3_errstr(rc));
    sqlite3_extended_result_codes(c->h, 1);
    sqlite3_busy_timeout(c->h, 5000);
    sqlite3_db_config(c->h, SQLITE_DBCONFIG_DEFENSIVE, 1, (int *)NULL);
    /* WAL with synchronous=FULL: every COMMIT fsyncs the WAL before it returns, so a
     * write the API acknowledged survives both a killed process (its frames were in
     * the kernel's page cache, which NORMAL would already guarantee) and a power loss
     * (they are on the disk; NORMAL syncs only at checkpoints and could lose the last
     * commits). The price is one fsync per write transaction; the hot-path rows pay it
     * once per batch. */
    const char *pragmas = readonly ? "PRAGMA trusted_schema = OFF; PRAGMA query_only = ON;"
                                   : "PRAGMA trusted_schema = OFF; PRAGMA foreign_keys = ON; "
                                     "PRAGMA synchronous = FULL; PRAGMA journal_size_limit = 67108864;";
    rc = sqlite3_exec(c->h, pragmas, NULL, NULL, NULL);
    if (rc != SQLITE_OK)
        return sql_fail(c, rc, e);
    if (readonly)
        return SHL_OK;
    /* journal_mode answers with the mode it got: anything but wal means no WAL here */
    sqlite3_stmt *st = NULL;
    rc = sqlite3_prepare_v2(c->h, "PRAGMA journal_mode = WAL", -1, &st, NULL);
    if (rc == SQLITE_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        const char *mode = (const char *)sqlite3_column_text(st, 0);
        rc = mode && strcmp(mode, "wal") == 0 ? SQLITE_OK : SQLITE_CANTOPEN;
    }
    sqlite3_finalize(st);
    return rc == SQLITE_OK ? SHL_OK : sql_fail(c, rc, e);
}

static void conn_close(conn *c)
{
    for (int q = 0; q < Q_COUNT; q++)
        sqlite3_finalize(c->st[q]);
    if (c->h) {
        if (sqlite3_db_readonly(c->h, "main") == 0)
            sqlite3_wal_checkpoint_v2(c->h, NULL, SQLITE_CHECKPOINT_TRUNCATE, NULL, NULL);
        sqlite3_close(c->h);
    }
    memset(c, 0, sizeof *c);
}

static conn *reader_get(db *d)
{
    pthread_mutex_lock(&d->pmu);
    while (d->n_free == 0)
        pthread_cond_wait(&d->pcv, &d->pmu);
    conn *c = &d->r[d->free_r[--d->n_free]];
    pthread_mutex_unlock(&d->pmu);
    return c;
}

/* Ends whatever read transaction the caller left open and returns c to the pool. */
static void reader_put(db *d, conn *c)
{
    if (!sqlite3_get_autocommit(c->h))
        exec_q(c, Q_COMMIT, NULL, NULL, NULL);
    pthread_mutex_lock(&d->pmu);
    d->free_r[d->n_free++] = (int)(c - d->r);
    pthread_cond_signal(&d->pcv);
    pthread_mutex_unlock(&d->pmu);
}

/* ---- write transactions ------------------------------------------------------------ */

static void count_write(db *d, double dt, int committed)
{
    pthread_mutex_lock(&d->smu);
    if (committed) {
        d->stats.writes++;
        d->stats.commit_seconds_sum += dt;
        for (int i = 0; i < DB_COMMIT_BUCKETS; i++)
            if (dt <= BUCKET_LE[i])
                d->stats.commit_buckets[i]++;
    } else {
        d->stats.write_failures++;
    }
    pthread_mutex_unlock(&d->smu);
}

/* Begins a write transaction on the writer (wmu held). */
static shl_code tx_open(db *d, shl_err *e)
{
    d->tx_t0 = now_s();
    return exec_q(&d->w, Q_BEGIN, NULL, e, NULL);
}

/* Commits when rc is SHL_OK, else rolls back (keeping rc and e); counts it. wmu held. */
static shl_code tx_close(db *d, shl_code rc, shl_err *e)
{
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_COMMIT, NULL, e, NULL);
    if (rc != SHL_OK && !sqlite3_get_autocommit(d->w.h))
        exec_q(&d->w, Q_ROLLBACK, NULL, NULL, NULL);
    count_write(d, now_s() - d->tx_t0, rc == SHL_OK);
    return rc;
}

/* A public write's start: takes wmu and begins; on failure wmu is released again. */
static shl_code tx_begin(db *d, shl_err *e)
{
    pthread_mutex_lock(&d->wmu);
    shl_code rc = tx_open(d, e);
    if (rc != SHL_OK) {
        tx_close(d, rc, e);
        pthread_mutex_unlock(&d->wmu);
    }
    return rc;
}

/* A public write's end (after a successful tx_begin): commits or rolls back, releases wmu. */
static shl_code tx_end(db *d, shl_code rc, shl_err *e)
{
    rc = tx_close(d, rc, e);
    pthread_mutex_unlock(&d->wmu);
    return rc;
}

/* ---- input checks ------------------------------------------------------------------ */

static int utf8_ok(const char *s, size_t n)
{
    json_t *j = json_stringn(s, n); /* jansson refuses invalid UTF-8 */
    json_decref(j);
    return j != NULL;
}

static shl_code check_name(const char *s, const char *field, shl_err *e)
{
    if (!s || !*s)
        return shl_fail(e, SHL_EINVAL, field, "%s is required", field);
    size_t n = strnlen(s, DB_MAX_NAME + 1);
    if (n > DB_MAX_NAME)
        return shl_fail(e, SHL_ERANGE, field, "%s is longer than %d bytes", field, DB_MAX_NAME);
    for (size_t i = 0; i < n; i++)
        if ((unsigned char)s[i] < 0x20 || s[i] == 0x7f)
            return shl_fail(e, SHL_EINVAL, field, "%s has a control character at byte %zu", field, i);
    if (!utf8_ok(s, n))
        return shl_fail(e, SHL_EINVAL, field, "%s is not valid UTF-8", field);
    return SHL_OK;
}

/* JSON text of at most max bytes (an object when object is set); NULL passes when
 * optional is set. */
static shl_code check_json(const char *s, long max, int object, int optional, const char *field, shl_err *e)
{
    if (!s)
        return optional ? SHL_OK : shl_fail(e, SHL_EINVAL, field, "%s is required", field);
    size_t n = strnlen(s, (size_t)max + 1);
    if (n > (size_t)max)
        return shl_fail(e, SHL_ERANGE, field, "%s is longer than %ld bytes", field, max);
    json_error_t je;
    json_t *j = json_loadb(s, n, JSON_DECODE_ANY | JSON_REJECT_DUPLICATES, &je);
    int ok = j && (!object || json_is_object(j));
    json_decref(j);
    if (!j)
        return shl_fail(e, SHL_EINVAL, field, "%s is not JSON: %s at line %d column %d", field, je.text, je.line,
                        je.column);
    return ok ? SHL_OK : shl_fail(e, SHL_EINVAL, field, "%s must be a JSON object", field);
}

static shl_code check_text(const char *s, size_t max, const char *field, shl_err *e)
{
    if (!s)
        return SHL_OK;
    size_t n = strnlen(s, max + 1);
    if (n > max)
        return shl_fail(e, SHL_ERANGE, field, "%s is longer than %zu bytes", field, max);
    return utf8_ok(s, n) ? SHL_OK : shl_fail(e, SHL_EINVAL, field, "%s is not valid UTF-8", field);
}

static shl_code check_id(int64_t id, const char *field, shl_err *e)
{
    return id > 0 ? SHL_OK : shl_fail(e, SHL_EINVAL, field, "%s must be > 0, got %lld", field, (long long)id);
}

static shl_code check_out(const void *p, const char *field, shl_err *e)
{
    return p ? SHL_OK : shl_fail(e, SHL_EINVAL, field, "%s must not be NULL", field);
}

static shl_code check_db(const db *d, shl_err *e)
{
    return d ? SHL_OK : shl_fail(e, SHL_EINVAL, "db", "no database");
}

static int clamp_limit(int limit)
{
    return limit < 1 ? 1 : limit > DB_MAX_LIMIT ? DB_MAX_LIMIT : limit;
}

/* ---- migrations ---------------------------------------------------------------------- */

typedef struct migration {
    int version;
    char file[256]; /* NNNN_name.sql */
    char name[256]; /* name */
} migration;

static int by_version(const void *a, const void *b)
{
    const migration *x = a, *y = b;
    return (x->version > y->version) - (x->version < y->version);
}

/* Reads NNNN_name.sql → version and name; 0 when the file name is malformed. */
static int parse_migration_name(const char *file, migration *m)
{
    size_t n = strlen(file);
    if (n < 10 || n >= sizeof m->file || strcmp(file + n - 4, ".sql") != 0 || file[4] != '_')
        return 0;
    for (int i = 0; i < 4; i++)
        if (!isdigit((unsigned char)file[i]))
            return 0;
    for (size_t i = 5; i < n - 4; i++)
        if (!isalnum((unsigned char)file[i]) && file[i] != '_' && file[i] != '-')
            return 0;
    m->version = atoi(file) /* four digits: no overflow */;
    snprintf(m->file, sizeof m->file, "%s", file);
    snprintf(m->name, sizeof m->name, "%.*s", (int)(n - 9), file + 5);
    return m->version > 0;
}

/* The *.sql files of dir, checked and sorted; *out malloc'd (caller frees). */
static shl_code scan_migrations(const char *dir, migration **out, int *n_out, shl_err *e)
{
    DIR *dh = opendir(dir);
    if (!dh)
        return shl_fail(e, SHL_ENOTFOUND, "migrations_dir", "cannot open %s: %s", dir, strerror(errno));
    migration *ms = NULL;
    int n = 0, cap = 0;
    shl_code rc = SHL_OK;
    struct dirent *de;
    while (rc == SHL_OK && (de = readdir(dh))) {
        size_t len = strlen(de->d_name);
        if (de->d_name[0] == '.' || len < 4 || strcmp(de->d_name + len - 4, ".sql") != 0)
            continue;
        if (n == cap) {
            cap = cap ? 2 * cap : 16;
            migration *t = cap > MAX_MIGRATIONS ? NULL : realloc(ms, sizeof *ms * (size_t)cap);
            if (!t) {
                rc = shl_fail(e, SHL_ENOMEM, "migrations_dir", "too many migrations in %s", dir);
                break;
            }
            ms = t;
        }
        if (!parse_migration_name(de->d_name, &ms[n]))
            rc = shl_fail(e, SHL_EINVAL, de->d_name,
                          "%s/%s: a migration's name must be NNNN_name.sql (from 0001; name of A-Z a-z 0-9 _ -)", dir,
                          de->d_name);
        n++;
    }
    closedir(dh);
    if (rc == SHL_OK && n == 0)
        rc = shl_fail(e, SHL_EINVAL, "migrations_dir", "%s has no NNNN_name.sql migrations", dir);
    if (rc == SHL_OK) {
        qsort(ms, (size_t)n, sizeof *ms, by_version);
        for (int i = 0; rc == SHL_OK && i < n; i++)
            if (ms[i].version != i + 1)
                rc = shl_fail(e, SHL_EINVAL, ms[i].file, "%s/%s: %s; expected %04d next", dir, ms[i].file,
                              ms[i].version == i ? "a second migration with this number" : "a gap in the numbering",
                              i + 1);
    }
    if (rc != SHL_OK) {
        free(ms);
        return rc;
    }
    *out = ms;
    *n_out = n;
    return SHL_OK;
}

/* *sql := the text of migration m (malloc'd; caller frees). */
static shl_code read_migration(const char *dir, const migration *m, char **sql, shl_err *e)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, m->file);
    FILE *f = fopen(path, "rb");
    if (!f)
        return shl_fail(e, SHL_ENOTFOUND, m->file, "cannot open %s: %s", path, strerror(errno));
    char *buf = malloc(MAX_MIGRATION_BYTES + 1);
    size_t n = buf ? fread(buf, 1, MAX_MIGRATION_BYTES + 1, f) : 0;
    int bad = ferror(f);
    fclose(f);
    if (!buf || bad || n > MAX_MIGRATION_BYTES) {
        free(buf);
        return shl_fail(e, buf ? SHL_ERANGE : SHL_ENOMEM, m->file, "cannot read %s (at most %ld bytes)", path,
                        MAX_MIGRATION_BYTES);
    }
    buf[n] = '\0';
    *sql = buf;
    return SHL_OK;
}

/* Whether migration m is recorded already (another process may have applied it since
 * the version was read), and under the same name. */
static shl_code recorded(db *d, const migration *m, int *applied, shl_err *e)
{
    sqlite3_stmt *st;
    shl_code out = bind(&d->w, Q_SV_NAME, &st, e, "n", m->version);
    *applied = 0;
    if (out != SHL_OK)
        return out;
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        const char *name = (const char *)sqlite3_column_text(st, 0);
        *applied = 1;
        if (!name || strcmp(name, m->name) != 0)
            out = shl_fail(e, SHL_ESTATE, m->file, "schema version %d was applied as %04d_%s.sql, not as %s",
                           m->version, m->version, name ? name : "", m->file);
    } else if (rc != SQLITE_DONE) {
        out = sql_fail(&d->w, rc, e);
    }
    finish(st);
    return out;
}

/* Runs the text of migration m inside the open transaction, which it must not end. */
static shl_code run_migration(db *d, const char *dir, const migration *m, shl_err *e)
{
    char *sql = NULL, *msg = NULL;
    shl_code rc = read_migration(dir, m, &sql, e);
    int src = rc == SHL_OK ? sqlite3_exec(d->w.h, sql, NULL, NULL, &msg) : SQLITE_OK;
    if (src != SQLITE_OK)
        rc = shl_fail(e, SHL_EINVAL, m->file, "%s/%s: %s", dir, m->file, msg ? msg : sqlite3_errstr(src));
    else if (rc == SHL_OK && sqlite3_get_autocommit(d->w.h))
        rc = shl_fail(e, SHL_EINVAL, m->file, "%s/%s ends the transaction it runs in (no BEGIN/COMMIT in migrations)",
                      dir, m->file);
    sqlite3_free(msg);
    free(sql);
    return rc;
}

/* Applies migration m in its own transaction unless it is recorded already. */
static shl_code migrate_one(db *d, const char *dir, const migration *m, shl_err *e)
{
    int applied = 0;
    shl_code rc = tx_open(d, e);
    if (rc == SHL_OK)
        rc = recorded(d, m, &applied, e);
    if (rc == SHL_OK && !applied && (rc = run_migration(d, dir, m, e)) == SHL_OK)
        rc = exec_q(&d->w, Q_SV_INSERT, NULL, e, "nt", m->version, m->name);
    return tx_close(d, rc, e);
}

static shl_code migrate(db *d, const char *dir, shl_err *e)
{
    migration *ms = NULL;
    int n = 0, found;
    int64_t have = 0;
    shl_code rc = scan_migrations(dir, &ms, &n, e);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_SV_CREATE, NULL, e, NULL);
    if (rc == SHL_OK)
        rc = lookup(&d->w, Q_SV_MAX, &have, &found, e, NULL);
    if (rc == SHL_OK && have > n)
        rc = shl_fail(e, SHL_ESTATE, "schema_version",
                      "the database %s is at schema version %lld, newer than the %d migrations in %s: "
                      "it was written by a newer shoald",
                      d->path, (long long)have, n, dir);
    for (int i = 0; rc == SHL_OK && i < n; i++)
        rc = migrate_one(d, dir, &ms[i], e);
    free(ms);
    return rc;
}

/* ---- the batch queue ------------------------------------------------------------------ */

/* A row with the fields every type has and copies of text and body (either NULL). */
static row *row_new(int type, int64_t run_id, double t_s, int vehicle, const char *text, const char *body,
                    shl_err *e)
{
    size_t lt = text ? strlen(text) + 1 : 0, lb = body ? strlen(body) + 1 : 0;
    row *r = malloc(sizeof *r + lt + lb);
    if (!r) {
        shl_fail(e, SHL_ENOMEM, "db", "out of memory queueing a row");
        return NULL;
    }
    *r = (row){.type = type, .run_id = run_id, .t_s = t_s, .vehicle = vehicle, .bytes = sizeof *r + lt + lb};
    if (text)
        r->text = memcpy(r->buf, text, lt);
    if (body)
        r->body = memcpy(r->buf + lt, body, lb);
    return r;
}

static void rows_free(row *r)
{
    while (r) {
        row *next = r->next;
        free(r);
        r = next;
    }
}

static shl_code insert_row(db *d, const row *r, int *src, shl_err *e)
{
    conn *c = &d->w;
    const char *none = NULL;
    switch (r->type) {
    case R_EVENT:
        return exec_q(c, Q_EVENT_INSERT, src, e, "iidtnt", r->run_id, r->seq, r->t_s, r->text, r->vehicle, r->body);
    case R_TELEMETRY: {
        /* a relay's first row creates it, so a relay needs no separate registration */
        shl_code rc = r->text ? exec_q(c, Q_RELAY_ENSURE, src, e, "t", r->text) : SHL_OK;
        if (rc != SHL_OK)
            return rc;
        return r->run_id ? exec_q(c, Q_TELEMETRY_INSERT, src, e, "itdnt", r->run_id, none, r->t_s, r->vehicle, r->body)
                         : exec_q(c, Q_TELEMETRY_INSERT, src, e, "ttdnt", none, r->text, r->t_s, r->vehicle, r->body);
    }
    default:
        return exec_q(c, Q_CONTACT_INSERT, src, e, "idnddtn", r->run_id, r->t_s, r->vehicle, r->lon, r->lat, r->text,
                      r->documented);
    }
}

/* Keeps why the first row since the last db_flush was refused (wmu held). */
static void note_drop(db *d, const row *r, int src, const shl_err *why)
{
    static const char *const what[] = {"event", "telemetry row", "contact"};
    if (d->drop_err.code != SHL_OK)
        return;
    int dup = src == SQLITE_CONSTRAINT_PRIMARYKEY || src == SQLITE_CONSTRAINT_UNIQUE;
    shl_fail(&d->drop_err, SHL_EINVAL, dup ? "seq" : "run_id", "%s of run %lld (seq %lld, t_s %g) dropped: %s",
             what[r->type], (long long)r->run_id, (long long)r->seq, r->t_s, why->msg);
}

/* Commits the whole queue in one transaction (wmu held). A row the database refuses
 * (a constraint) is dropped alone; on any other failure the transaction rolls back and
 * the rows go back to the front of the queue, in order, for a retry. */
static shl_code flush_locked(db *d, shl_err *e)
{
    pthread_mutex_lock(&d->qmu);
    row *head = d->head, *tail = d->tail;
    size_t n = d->qn, bytes = d->qbytes;
    d->head = d->tail = NULL;
    d->qn = d->qbytes = 0;
    d->qflight = n;
    pthread_mutex_unlock(&d->qmu);
    if (!head)
        return SHL_OK;
    uint64_t dropped = 0;
    shl_code rc = tx_open(d, e);
    for (row *r = head; rc == SHL_OK && r; r = r->next) {
        shl_err why;
        int src = SQLITE_OK;
        rc = insert_row(d, r, &src, &why);
        if (rc != SHL_OK && (src & 0xff) == SQLITE_CONSTRAINT) {
            note_drop(d, r, src, &why);
            dropped++;
            rc = SHL_OK;
        } else if (rc != SHL_OK && e) {
            *e = why;
        }
    }
    rc = tx_close(d, rc, e);
    pthread_mutex_lock(&d->qmu);
    d->qflight = 0;
    if (rc != SHL_OK) {
        tail->next = d->head;
        d->head = head;
        if (!d->tail)
            d->tail = tail;
        d->qn += n;
        d->qbytes += bytes;
    }
    pthread_mutex_unlock(&d->qmu);
    if (rc != SHL_OK)
        return rc;
    rows_free(head);
    pthread_mutex_lock(&d->smu);
    d->stats.rows_flushed += n - dropped;
    d->stats.rows_dropped += dropped;
    d->stats.flushes++;
    pthread_mutex_unlock(&d->smu);
    return SHL_OK;
}

static shl_code flush_now(db *d, shl_err *e)
{
    pthread_mutex_lock(&d->wmu);
    shl_code rc = flush_locked(d, e);
    pthread_mutex_unlock(&d->wmu);
    return rc;
}

/* Queues r (taking it; NULL when row_new failed); a full queue is committed first, on
 * this thread. */
static shl_code enqueue(db *d, row *r, shl_err *e)
{
    if (!r)
        return SHL_ENOMEM;
    pthread_mutex_lock(&d->qmu);
    while (d->qn > 0 && (d->qn >= DB_QUEUE_ROWS || d->qbytes + r->bytes > (size_t)DB_QUEUE_BYTES)) {
        pthread_mutex_unlock(&d->qmu);
        shl_code rc = flush_now(d, e);
        if (rc != SHL_OK) {
            free(r);
            return rc;
        }
        pthread_mutex_lock(&d->qmu);
    }
    r->queued_at = now_s();
    if (d->tail)
        d->tail->next = r;
    else
        d->head = r;
    d->tail = r;
    d->qn++;
    d->qbytes += r->bytes;
    /* the flusher sleeps without a deadline while the queue is empty */
    if (d->qn == 1 || d->qn == DB_FLUSH_ROWS)
        pthread_cond_signal(&d->qcv);
    pthread_mutex_unlock(&d->qmu);
    return SHL_OK;
}

static struct timespec at(double t)
{
    struct timespec ts;
    ts.tv_sec = (time_t)t;
    ts.tv_nsec = (long)((t - (double)ts.tv_sec) * 1e9);
    return ts;
}

/* The background flush: commits once DB_FLUSH_ROWS wait or the oldest has waited
 * DB_FLUSH_MS; after a failure it waits RETRY_S before trying again. */
static void *flusher_main(void *arg)
{
    db *d = arg;
    pthread_mutex_lock(&d->qmu);
    while (!d->stop) {
        if (!d->head) {
            pthread_cond_wait(&d->qcv, &d->qmu);
            continue;
        }
        double due = d->qn >= DB_FLUSH_ROWS ? 0 : d->head->queued_at + DB_FLUSH_MS / 1000.0;
        if (d->retry_at > due)
            due = d->retry_at;
        if (now_s() < due) {
            struct timespec ts = at(due);
            pthread_cond_timedwait(&d->qcv, &d->qmu, &ts);
            continue;
        }
        pthread_mutex_unlock(&d->qmu);
        shl_code rc = flush_now(d, NULL);
        pthread_mutex_lock(&d->qmu);
        d->retry_at = rc == SHL_OK ? 0 : now_s() + RETRY_S;
    }
    pthread_mutex_unlock(&d->qmu);
    return NULL;
}

/* ---- open and close -------------------------------------------------------------------- */

/* Frees d whatever db_open got to; the queue is committed when the writer is open. */
static void teardown(db *d)
{
    if (d->flusher_started) {
        pthread_mutex_lock(&d->qmu);
        d->stop = 1;
        pthread_cond_signal(&d->qcv);
        pthread_mutex_unlock(&d->qmu);
        pthread_join(d->flusher, NULL);
    }
    if (d->w.h && d->head)
        flush_now(d, NULL);
    rows_free(d->head);
    for (int i = 0; i < N_READERS; i++)
        conn_close(&d->r[i]);
    conn_close(&d->w); /* last: its close checkpoints the WAL */
    pthread_cond_destroy(&d->qcv);
    pthread_cond_destroy(&d->pcv);
    pthread_mutex_destroy(&d->qmu);
    pthread_mutex_destroy(&d->pmu);
    pthread_mutex_destroy(&d->wmu);
    pthread_mutex_destroy(&d->smu);
    free(d->path);
    free(d);
}

/* Opens the connections, migrates and marks interrupted runs (db_open's work). */
static shl_code start(db *d, const char *migrations_dir, shl_err *e)
{
    shl_code rc = conn_open(&d->w, d->path, 0, e);
    if (rc == SHL_OK)
        rc = migrate(d, migrations_dir, e);
    if (rc == SHL_OK && !d->beside && (rc = tx_open(d, e)) == SHL_OK) {
        rc = exec_q(&d->w, Q_RUNS_INTERRUPT, NULL, e, NULL);
        d->interrupted = rc == SHL_OK ? sqlite3_changes(d->w.h) : 0;
        if (rc == SHL_OK)
            rc = exec_q(&d->w, Q_REHS_INTERRUPT, NULL, e, NULL);
        rc = tx_close(d, rc, e);
    }
    for (int i = 0; rc == SHL_OK && i < N_READERS; i++) {
        rc = conn_open(&d->r[i], d->path, 1, e);
        d->free_r[d->n_free++] = i;
    }
    if (rc == SHL_OK && pthread_create(&d->flusher, NULL, flusher_main, d) != 0)
        rc = shl_fail(e, SHL_ENOMEM, "db", "cannot start the flusher thread");
    d->flusher_started = rc == SHL_OK;
    return rc;
}

static db *open_db(const char *path, const char *migrations_dir, int beside, shl_err *e)
{
    if (!path || !*path || strcmp(path, ":memory:") == 0) {
        shl_fail(e, SHL_EINVAL, "path", "a database file path is required (not \":memory:\")");
        return NULL;
    }
    if (!migrations_dir || !*migrations_dir) {
        shl_fail(e, SHL_EINVAL, "migrations_dir", "a migrations directory is required");
        return NULL;
    }
    db *d = calloc(1, sizeof *d);
    char *p = strdup(path);
    if (!d || !p) {
        free(d);
        free(p);
        shl_fail(e, SHL_ENOMEM, "db", "out of memory opening %s", path);
        return NULL;
    }
    d->path = p;
    d->beside = beside;
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC); /* the flusher's deadlines come from now_s() */
    pthread_cond_init(&d->qcv, &ca);
    pthread_condattr_destroy(&ca);
    pthread_cond_init(&d->pcv, NULL);
    pthread_mutex_init(&d->qmu, NULL);
    pthread_mutex_init(&d->pmu, NULL);
    pthread_mutex_init(&d->wmu, NULL);
    pthread_mutex_init(&d->smu, NULL);
    if (start(d, migrations_dir, e) != SHL_OK) {
        teardown(d);
        return NULL;
    }
    return d;
}

db *db_open(const char *path, const char *migrations_dir, shl_err *e)
{
    return open_db(path, migrations_dir, 0, e);
}

db *db_open_beside(const char *path, const char *migrations_dir, shl_err *e)
{
    return open_db(path, migrations_dir, 1, e);
}

void db_close(db *d)
{
    if (d)
        teardown(d);
}

int db_runs_interrupted_at_open(db *d)
{
    return d ? d->interrupted : 0;
}

/* ---- reads ------------------------------------------------------------------------- */

/* Fills out from a stepped row of st; SHL_ENOMEM when a copy fails (out then holds
 * nothing to free). */
typedef shl_code (*fill_fn)(sqlite3_stmt *st, void *out);

/* The row of query q (bound to id) on a reader, copied by fill into out (size bytes,
 * zeroed first, so the caller's *_free is safe on any failure); SHL_ENOTFOUND "id". */
static shl_code get_row(db *d, int q, int64_t id, fill_fn fill, void *out, size_t size, shl_err *e)
{
    shl_code rc;
    if (out)
        memset(out, 0, size);
    if ((rc = check_db(d, e)) || (rc = check_out(out, "out", e)) || (rc = check_id(id, "id", e)))
        return rc;
    conn *c = reader_get(d);
    sqlite3_stmt *st;
    if ((rc = bind(c, q, &st, e, "i", id)) == SHL_OK && (rc = step_one(c, st, "id", id, e)) == SHL_OK) {
        rc = fill(st, out);
        finish(st);
        if (rc != SHL_OK)
            shl_fail(e, rc, "db", "out of memory copying row %lld", (long long)id);
    }
    reader_put(d, c);
    return rc;
}

/* SHL_ENOTFOUND for the key of a read_json call: its first argument, by fmt[0]. */
static shl_code key_not_found(shl_err *e, const char *field, const char *fmt, va_list ap)
{
    va_list cp;
    va_copy(cp, ap);
    shl_code rc = fmt[0] == 't'
                      ? shl_fail(e, SHL_ENOTFOUND, field, "no %s named \"%s\"", field, va_arg(cp, const char *))
                      : not_found(e, field, va_arg(cp, int64_t));
    va_end(cp);
    return rc;
}

/* Under one read snapshot: the key row of q_exists must exist (SHL_ENOTFOUND field,
 * when q_exists ≥ 0), *total gets q_count's count (when q_count ≥ 0 and total), and
 * q_rows' rows become a JSON array in *json. Every statement is bound to the same
 * arguments (fmt as bind_va; the key first). */
static shl_code read_json(db *d, int q_exists, const char *field, int q_count, int64_t *total, int q_rows, char **json,
                          shl_err *e, const char *fmt, ...)
{
    *json = NULL;
    json_t *arr = json_array();
    if (!arr)
        return shl_fail(e, SHL_ENOMEM, "db", "out of memory");
    conn *c = reader_get(d);
    sqlite3_stmt *st;
    int found = 1;
    va_list ap;
    va_start(ap, fmt);
    shl_code rc = exec_q(c, Q_RBEGIN, NULL, e, NULL);
    if (rc == SHL_OK && q_exists >= 0 && (rc = lookup_va(c, q_exists, NULL, &found, e, fmt, ap)) == SHL_OK && !found)
        rc = key_not_found(e, field, fmt, ap);
    if (rc == SHL_OK && q_count >= 0 && total)
        rc = lookup_va(c, q_count, total, &found, e, fmt, ap);
    if (rc == SHL_OK && (rc = bind_va(c, q_rows, &st, e, fmt, ap)) == SHL_OK)
        rc = rows_to_json(c, st, arr, e);
    va_end(ap);
    reader_put(d, c);
    if (rc == SHL_OK && !(*json = json_dumps(arr, JSON_OUT)))
        rc = shl_fail(e, SHL_ENOMEM, "db", "out of memory");
    json_decref(arr);
    return rc;
}

/* ---- telemetry pages written from the stored texts ---------------------------------- */

typedef struct rawbuf {
    char *s;
    size_t n, cap;
} rawbuf;

static int raw_put(rawbuf *b, const char *t, size_t n)
{
    if (b->n + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 1 << 16;
        while (cap < b->n + n + 1)
            cap *= 2;
        char *g = realloc(b->s, cap);
        if (!g)
            return -1;
        b->s = g;
        b->cap = cap;
    }
    memcpy(b->s + b->n, t, n);
    b->n += n;
    b->s[b->n] = '\0';
    return 0;
}

/* Column i as JSON text the way rows_to_json's jansson writes it (JSON_OUT: reals to 12
 * digits, with ".0" when they read as integers), the JSON columns as they are stored. */
static int raw_col(rawbuf *b, sqlite3_stmt *st, int i)
{
    char num[40];
    int n;
    switch (sqlite3_column_type(st, i)) {
    case SQLITE_INTEGER:
        n = snprintf(num, sizeof num, "%lld", (long long)sqlite3_column_int64(st, i));
        return raw_put(b, num, (size_t)n);
    case SQLITE_FLOAT:
        n = snprintf(num, sizeof num, "%.12g", sqlite3_column_double(st, i));
        if (n > 0 && !strpbrk(num, ".eEn"))
            n += snprintf(num + n, sizeof num - (size_t)n, ".0");
        return raw_put(b, num, (size_t)n);
    case SQLITE_NULL: return raw_put(b, "null", 4);
    default: {
        const char *t = (const char *)sqlite3_column_text(st, i);
        if (in_list(sqlite3_column_name(st, i), JSON_COLUMNS, sizeof JSON_COLUMNS / sizeof *JSON_COLUMNS))
            /* checked as JSON when it was stored (db_batch_telemetry) */
            return t ? raw_put(b, t, strlen(t)) : raw_put(b, "null", 4);
        json_t *j = json_string(t ? t : "");
        char *q = j ? json_dumps(j, JSON_ENCODE_ANY) : NULL;
        json_decref(j);
        int r = q ? raw_put(b, q, strlen(q)) : -1;
        free(q);
        return r;
    }
    }
}

/* As read_json for telemetry, but the page is written straight from the stored texts:
 * a row's body goes out as it is instead of being parsed and dumped again. A page of
 * 1,000 six-vehicle rows is ~700 KB, and the round trip through jansson was most of its
 * time (a long replay fetches forty of them). The same JSON as read_json makes, but for
 * the numbers inside a body, which keep the digits they were stored with. */
static shl_code read_rows_raw(db *d, int q_exists, const char *field, int q_rows, char **json, shl_err *e,
                              const char *fmt, ...)
{
    *json = NULL;
    conn *c = reader_get(d);
    sqlite3_stmt *st;
    int found = 1;
    rawbuf b = {0};
    va_list ap;
    va_start(ap, fmt);
    shl_code rc = exec_q(c, Q_RBEGIN, NULL, e, NULL);
    if (rc == SHL_OK && q_exists >= 0 && (rc = lookup_va(c, q_exists, NULL, &found, e, fmt, ap)) == SHL_OK && !found)
        rc = key_not_found(e, field, fmt, ap);
    if (rc == SHL_OK && (rc = bind_va(c, q_rows, &st, e, fmt, ap)) == SHL_OK) {
        int sr, nc = sqlite3_column_count(st), oom = raw_put(&b, "[", 1), rows = 0;
        while (!oom && (sr = sqlite3_step(st)) == SQLITE_ROW) {
            oom |= rows ? raw_put(&b, ",{", 2) : raw_put(&b, "{", 1);
            rows++;
            for (int i = 0; i < nc && !oom; i++) {
                const char *k = sqlite3_column_name(st, i);
                char key[48];
                int kn = snprintf(key, sizeof key, "%s\"%s\":", i ? "," : "", k);
                oom |= raw_put(&b, key, (size_t)kn) || raw_col(&b, st, i);
            }
            oom |= raw_put(&b, "}", 1);
        }
        if (oom)
            rc = shl_fail(e, SHL_ENOMEM, "db", "out of memory");
        else if (sr != SQLITE_DONE)
            rc = sql_fail(c, sr, e);
        finish(st);
        if (rc == SHL_OK && raw_put(&b, "]", 1))
            rc = shl_fail(e, SHL_ENOMEM, "db", "out of memory");
    }
    va_end(ap);
    reader_put(d, c);
    if (rc == SHL_OK)
        *json = b.s;
    else
        free(b.s);
    return rc;
}

/* The checks every JSON-returning call makes; offset ≥ 0. */
static shl_code check_page(const db *d, int64_t offset, char **json, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_out(json, "json", e)))
        return rc;
    return offset >= 0 ? SHL_OK
                       : shl_fail(e, SHL_EINVAL, "offset", "offset must be ≥ 0, got %lld", (long long)offset);
}

/* ---- missions -------------------------------------------------------------------------- */

shl_code db_mission_create(db *d, const char *name, const char *document, int64_t *id, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_out(id, "id", e)) || (rc = check_name(name, "name", e)) ||
        (rc = check_json(document, DB_MAX_DOC, 1, 0, "document", e)) || (rc = tx_begin(d, e)))
        return rc;
    rc = exec_q(&d->w, Q_MISSION_INSERT, NULL, e, "t", name);
    int64_t mid = sqlite3_last_insert_rowid(d->w.h);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_REVISION_INSERT, NULL, e, "iit", mid, (int64_t)1, document);
    if ((rc = tx_end(d, rc, e)) == SHL_OK)
        *id = mid;
    return rc;
}

static shl_code fill_mission(sqlite3_stmt *st, void *out)
{
    db_mission *m = out;
    shl_code rc = SHL_OK;
    m->id = sqlite3_column_int64(st, 0);
    copy_col(st, 1, m->name, sizeof m->name);
    m->revision = sqlite3_column_int64(st, 2);
    copy_col(st, 3, m->created_at, sizeof m->created_at);
    copy_col(st, 4, m->updated_at, sizeof m->updated_at);
    m->document = dup_col(st, 5, &rc);
    if (rc != SHL_OK)
        db_mission_free(m);
    return rc;
}

shl_code db_mission_get(db *d, int64_t id, db_mission *out, shl_err *e)
{
    return get_row(d, Q_MISSION_GET, id, fill_mission, out, sizeof *out, e);
}

void db_mission_free(db_mission *m)
{
    if (m) {
        free(m->document);
        m->document = NULL;
    }
}

shl_code db_mission_update(db *d, int64_t id, const char *name, const char *document, int64_t if_revision,
                           int64_t *new_revision, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_id(id, "id", e)) || (name && (rc = check_name(name, "name", e))) ||
        (rc = check_json(document, DB_MAX_DOC, 1, 1, "document", e)))
        return rc;
    if (!name && !document)
        return shl_fail(e, SHL_EINVAL, "document", "nothing to update: name and document are both NULL");
    if (if_revision < 0)
        return shl_fail(e, SHL_EINVAL, "if_revision", "if_revision must be ≥ 0, got %lld", (long long)if_revision);
    if ((rc = tx_begin(d, e)))
        return rc;
    int64_t cur = 0;
    int found;
    rc = lookup(&d->w, Q_MISSION_REVISION, &cur, &found, e, "i", id);
    if (rc == SHL_OK && !found)
        rc = not_found(e, "id", id);
    if (rc == SHL_OK && if_revision && if_revision != cur)
        rc = shl_fail(e, SHL_ESTATE, "revision", "mission %lld is at revision %lld, not %lld", (long long)id,
                      (long long)cur, (long long)if_revision);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_REVISION_INSERT, NULL, e, "iit", id, cur + 1, document);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_MISSION_UPDATE, NULL, e, "iti", id, name, cur + 1);
    if ((rc = tx_end(d, rc, e)) == SHL_OK && new_revision)
        *new_revision = cur + 1;
    return rc;
}

shl_code db_mission_revision(db *d, int64_t id, int64_t revision, char **document, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_out(document, "document", e)) || (rc = check_id(id, "id", e)) ||
        (rc = check_id(revision, "revision", e)))
        return rc;
    *document = NULL;
    conn *c = reader_get(d);
    sqlite3_stmt *st;
    int found = 0;
    if ((rc = exec_q(c, Q_RBEGIN, NULL, e, NULL)) == SHL_OK &&
        (rc = bind(c, Q_REVISION_GET, &st, e, "ii", id, revision)) == SHL_OK) {
        int src = sqlite3_step(st);
        if (src == SQLITE_ROW && !(*document = dup_col(st, 0, &rc)))
            rc = shl_fail(e, SHL_ENOMEM, "db", "out of memory copying a document");
        else if (src != SQLITE_ROW && src != SQLITE_DONE)
            rc = sql_fail(c, src, e);
        finish(st);
        /* no such revision: tell a missing mission from a missing revision */
        if (rc == SHL_OK && src == SQLITE_DONE &&
            (rc = lookup(c, Q_MISSION_EXISTS, NULL, &found, e, "i", id)) == SHL_OK)
            rc = found ? not_found(e, "revision", revision) : not_found(e, "id", id);
    }
    reader_put(d, c);
    return rc;
}

shl_code db_mission_delete(db *d, int64_t id, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_id(id, "id", e)))
        return rc;
    pthread_mutex_lock(&d->wmu);
    /* rows queued for its runs would otherwise be refused once the runs are gone */
    if ((rc = flush_locked(d, e)) != SHL_OK) {
        pthread_mutex_unlock(&d->wmu);
        return rc;
    }
    int64_t run = 0;
    int found = 0;
    rc = tx_open(d, e);
    if (rc == SHL_OK)
        rc = lookup(&d->w, Q_MISSION_EXISTS, NULL, &found, e, "i", id);
    if (rc == SHL_OK && !found)
        rc = not_found(e, "id", id);
    if (rc == SHL_OK)
        rc = lookup(&d->w, Q_MISSION_ACTIVE_RUN, &run, &found, e, "i", id);
    if (rc == SHL_OK && found)
        rc = shl_fail(e, SHL_ESTATE, "id", "mission %lld has run %lld queued, running or paused: stop it first",
                      (long long)id, (long long)run);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_MISSION_DELETE, NULL, e, "i", id);
    return tx_end(d, rc, e);
}

shl_code db_mission_list(db *d, int64_t offset, int limit, char **json, int64_t *total, shl_err *e)
{
    shl_code rc = check_page(d, offset, json, e);
    return rc ? rc
              : read_json(d, -1, NULL, Q_MISSION_COUNT, total, Q_MISSION_PAGE, json, e, "ini", (int64_t)0,
                          clamp_limit(limit), offset);
}

shl_code db_mission_revision_list(db *d, int64_t id, int64_t offset, int limit, char **json, int64_t *total,
                                  shl_err *e)
{
    shl_code rc;
    if ((rc = check_page(d, offset, json, e)) || (rc = check_id(id, "id", e)))
        return rc;
    return read_json(d, Q_MISSION_EXISTS, "id", Q_REVISION_COUNT, total, Q_REVISION_PAGE, json, e, "ini", id,
                     clamp_limit(limit), offset);
}

/* ---- plans ---------------------------------------------------------------------------- */

/* *revision := the mission's present revision when it is 0; else that revision must
 * exist. SHL_ENOTFOUND "mission_id" or "revision". wmu held, in a transaction. */
static shl_code plan_revision(db *d, int64_t mission_id, int64_t *revision, shl_err *e)
{
    int found = 0, mission = 0;
    shl_code rc;
    if (*revision == 0) {
        rc = lookup(&d->w, Q_MISSION_REVISION, revision, &mission, e, "i", mission_id);
        found = mission;
    } else if ((rc = lookup(&d->w, Q_REVISION_EXISTS, NULL, &found, e, "ii", mission_id, *revision)) == SHL_OK &&
               !found) {
        rc = lookup(&d->w, Q_MISSION_EXISTS, NULL, &mission, e, "i", mission_id);
    }
    if (rc == SHL_OK && !found)
        rc = mission ? not_found(e, "revision", *revision) : not_found(e, "mission_id", mission_id);
    return rc;
}

shl_code db_plan_create(db *d, int64_t mission_id, int64_t revision, const char *summary_json,
                        const char *plan_json, int64_t *id, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_out(id, "id", e)) || (rc = check_id(mission_id, "mission_id", e)))
        return rc;
    if (revision < 0)
        return shl_fail(e, SHL_EINVAL, "revision", "revision must be ≥ 0 (0: the present one), got %lld",
                        (long long)revision);
    if ((rc = check_json(summary_json, DB_MAX_DOC, 1, 0, "summary", e)) ||
        (rc = check_json(plan_json, DB_MAX_DOC, 1, 0, "plan", e)) || (rc = tx_begin(d, e)))
        return rc;
    rc = plan_revision(d, mission_id, &revision, e);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_PLAN_INSERT, NULL, e, "iitt", mission_id, revision, summary_json, plan_json);
    int64_t pid = sqlite3_last_insert_rowid(d->w.h);
    if ((rc = tx_end(d, rc, e)) == SHL_OK)
        *id = pid;
    return rc;
}

static shl_code fill_plan(sqlite3_stmt *st, void *out)
{
    db_plan *p = out;
    shl_code rc = SHL_OK;
    p->id = sqlite3_column_int64(st, 0);
    p->mission_id = sqlite3_column_int64(st, 1);
    p->mission_revision = sqlite3_column_int64(st, 2);
    copy_col(st, 3, p->created_at, sizeof p->created_at);
    p->summary = dup_col(st, 4, &rc);
    p->plan = dup_col(st, 5, &rc);
    if (rc != SHL_OK)
        db_plan_free(p);
    return rc;
}

shl_code db_plan_get(db *d, int64_t id, db_plan *out, shl_err *e)
{
    return get_row(d, Q_PLAN_GET, id, fill_plan, out, sizeof *out, e);
}

void db_plan_free(db_plan *p)
{
    if (p) {
        free(p->summary);
        free(p->plan);
        p->summary = p->plan = NULL;
    }
}

shl_code db_plan_list_for_mission(db *d, int64_t mission_id, int64_t offset, int limit, char **json,
                                  int64_t *total, shl_err *e)
{
    shl_code rc;
    if ((rc = check_page(d, offset, json, e)) || (rc = check_id(mission_id, "mission_id", e)))
        return rc;
    return read_json(d, Q_MISSION_EXISTS, "mission_id", Q_PLAN_COUNT, total, Q_PLAN_PAGE, json, e, "ini", mission_id,
                     clamp_limit(limit), offset);
}

/* ---- runs ------------------------------------------------------------------------------ */

static int state_index(const char *s)
{
    for (int i = 0; s && i < N_STATES; i++)
        if (strcmp(s, STATES[i]) == 0)
            return i;
    return -1;
}

/* The checks of db_run_create's numbers. */
static shl_code check_run_args(uint64_t seed, double time_scale, double rate_hz, shl_err *e)
{
    if (seed > (uint64_t)INT64_MAX)
        return shl_fail(e, SHL_EINVAL, "seed", "seed must be ≤ 2^63 - 1, got %llu", (unsigned long long)seed);
    if (!(time_scale >= 0 && time_scale <= 1e6))
        return shl_fail(e, SHL_EINVAL, "time_scale", "time_scale must be in [0, 1e6], got %g", time_scale);
    if (!(rate_hz > 0 && rate_hz <= 1000))
        return shl_fail(e, SHL_EINVAL, "rate_hz", "rate_hz must be in (0, 1000], got %g", rate_hz);
    return SHL_OK;
}

shl_code db_run_create(db *d, int64_t plan_id, uint64_t seed, double time_scale, double rate_hz,
                       const char *faults, int64_t *id, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_out(id, "id", e)) || (rc = check_id(plan_id, "plan_id", e)) ||
        (rc = check_run_args(seed, time_scale, rate_hz, e)) ||
        (rc = check_json(faults, DB_MAX_BODY, 0, 1, "faults", e)) || (rc = tx_begin(d, e)))
        return rc;
    int found;
    rc = lookup(&d->w, Q_PLAN_EXISTS, NULL, &found, e, "i", plan_id);
    if (rc == SHL_OK && !found)
        rc = not_found(e, "plan_id", plan_id);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_RUN_INSERT, NULL, e, "iiddt", plan_id, (int64_t)seed, time_scale, rate_hz, faults);
    int64_t rid = sqlite3_last_insert_rowid(d->w.h);
    if ((rc = tx_end(d, rc, e)) == SHL_OK)
        *id = rid;
    return rc;
}

/* Whether run (or rehearsal, per q_state) id may move to state index to (NEXT); wmu
 * held, in a transaction. */
static shl_code check_transition(db *d, int q_state, int64_t id, int to, shl_err *e)
{
    sqlite3_stmt *st;
    shl_code rc;
    if ((rc = bind(&d->w, q_state, &st, e, "i", id)) || (rc = step_one(&d->w, st, "id", id, e)))
        return rc;
    int from = state_index((const char *)sqlite3_column_text(st, 0));
    finish(st);
    if (from < 0 || !(NEXT[from] & BIT(to)))
        return shl_fail(e, SHL_ESTATE, "state", "%s %lld is %s: it cannot become %s",
                        q_state == Q_RUN_STATE ? "run" : "rehearsal", (long long)id,
                        from < 0 ? "in an unknown state" : STATES[from], STATES[to]);
    return SHL_OK;
}

/* A run's or a rehearsal's state change (q_state reads the present one, q_set writes),
 * checked against NEXT in one transaction. */
static shl_code set_state(db *d, int q_state, int q_set, int64_t id, const char *state, const char *summary_json,
                          const char *error, shl_err *e)
{
    int to = state_index(state);
    int rehearsal = q_state == Q_REH_STATE;
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_id(id, "id", e)))
        return rc;
    if (to < 0 || (rehearsal && to == S_PAUSED))
        return shl_fail(e, SHL_EINVAL, "state", "unknown %s state \"%s\" (queued, running, %sstopped, finished, failed, interrupted)",
                        rehearsal ? "rehearsal" : "run", state ? state : "(null)", rehearsal ? "" : "paused, ");
    if ((rc = check_json(summary_json, DB_MAX_DOC, 1, 1, "summary", e)) ||
        (rc = check_text(error, DB_MAX_ERROR, "error", e)) || (rc = tx_begin(d, e)))
        return rc;
    rc = check_transition(d, q_state, id, to, e);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, q_set, NULL, e, "ittt", id, STATES[to], summary_json, error);
    return tx_end(d, rc, e);
}

shl_code db_run_set_state(db *d, int64_t id, const char *state, const char *summary_json, const char *error,
                          shl_err *e)
{
    return set_state(d, Q_RUN_STATE, Q_RUN_SET, id, state, summary_json, error, e);
}

shl_code db_run_set_gaps(db *d, int64_t id, const char *gaps_json, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_id(id, "id", e)) ||
        (rc = check_json(gaps_json, DB_MAX_DOC, 1, 0, "gaps", e)) || (rc = tx_begin(d, e)))
        return rc;
    sqlite3_stmt *st;
    /* the run must exist: an UPDATE of no row is not an error to SQLite */
    if ((rc = bind(&d->w, Q_RUN_STATE, &st, e, "i", id)) == SHL_OK && (rc = step_one(&d->w, st, "id", id, e)) == SHL_OK)
        finish(st);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_RUN_GAPS_SET, NULL, e, "it", id, gaps_json);
    return tx_end(d, rc, e);
}

typedef struct gaps_out {
    char *json;
} gaps_out;

static shl_code fill_gaps(sqlite3_stmt *st, void *out)
{
    shl_code rc = SHL_OK;
    ((gaps_out *)out)->json = dup_col(st, 0, &rc);
    return rc;
}

shl_code db_run_gaps(db *d, int64_t id, char **json, shl_err *e)
{
    gaps_out g;
    if (json)
        *json = NULL;
    shl_code rc = get_row(d, Q_RUN_GAPS_GET, id, fill_gaps, &g, sizeof g, e);
    if (rc == SHL_OK && json)
        *json = g.json;
    else if (rc == SHL_OK)
        free(g.json);
    return rc;
}

static shl_code fill_run(sqlite3_stmt *st, void *out)
{
    db_run *r = out;
    shl_code rc = SHL_OK;
    r->id = sqlite3_column_int64(st, 0);
    r->plan_id = sqlite3_column_int64(st, 1);
    r->mission_id = sqlite3_column_int64(st, 2);
    r->seed = (uint64_t)sqlite3_column_int64(st, 3);
    r->time_scale = sqlite3_column_double(st, 4);
    r->rate_hz = sqlite3_column_double(st, 5);
    r->faults = dup_col(st, 6, &rc);
    copy_col(st, 7, r->state, sizeof r->state);
    copy_col(st, 8, r->created_at, sizeof r->created_at);
    copy_col(st, 9, r->started_at, sizeof r->started_at);
    copy_col(st, 10, r->ended_at, sizeof r->ended_at);
    r->summary = dup_col(st, 11, &rc);
    r->error = dup_col(st, 12, &rc);
    if (rc != SHL_OK)
        db_run_free(r);
    return rc;
}

shl_code db_run_get(db *d, int64_t id, db_run *out, shl_err *e)
{
    return get_row(d, Q_RUN_GET, id, fill_run, out, sizeof *out, e);
}

void db_run_free(db_run *r)
{
    if (r) {
        free(r->faults);
        free(r->summary);
        free(r->error);
        r->faults = r->summary = r->error = NULL;
    }
}

shl_code db_run_list(db *d, int64_t offset, int limit, char **json, int64_t *total, shl_err *e)
{
    shl_code rc = check_page(d, offset, json, e);
    return rc ? rc
              : read_json(d, -1, NULL, Q_RUN_COUNT, total, Q_RUN_PAGE, json, e, "ini", (int64_t)0, clamp_limit(limit),
                          offset);
}

/* ---- rehearsals -------------------------------------------------------------------------- */

shl_code db_rehearsal_create(db *d, int64_t plan_id, int runs, uint64_t first_seed, const char *faults,
                             const char *where, int64_t *id, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_out(id, "id", e)) || (rc = check_id(plan_id, "plan_id", e)) ||
        (rc = check_text(faults, DB_MAX_BODY, "faults", e)))
        return rc;
    if (runs < 1 || runs > DB_MAX_REHEARSAL_RUNS)
        return shl_fail(e, SHL_ERANGE, "runs", "must be 1..%d, got %d", DB_MAX_REHEARSAL_RUNS, runs);
    if (first_seed > (uint64_t)INT64_MAX - (uint64_t)runs)
        return shl_fail(e, SHL_ERANGE, "first_seed", "must leave room for %d seeds below 2^63", runs);
    if (!where || (strcmp(where, "threads") && strcmp(where, "mpi") && strcmp(where, "import")))
        return shl_fail(e, SHL_EINVAL, "where", "must be threads, mpi or import");
    if ((rc = tx_begin(d, e)))
        return rc;
    int found;
    rc = lookup(&d->w, Q_PLAN_EXISTS, NULL, &found, e, "i", plan_id);
    if (rc == SHL_OK && !found)
        rc = not_found(e, "plan_id", plan_id);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_REH_INSERT, NULL, e, "iiitt", plan_id, (int64_t)runs, (int64_t)first_seed, faults, where);
    int64_t rid = sqlite3_last_insert_rowid(d->w.h);
    if ((rc = tx_end(d, rc, e)) == SHL_OK)
        *id = rid;
    return rc;
}

shl_code db_rehearsal_set_state(db *d, int64_t id, const char *state, const char *summary_json, const char *error,
                                shl_err *e)
{
    return set_state(d, Q_REH_STATE, Q_REH_SET, id, state, summary_json, error, e);
}

shl_code db_rehearsal_add_run(db *d, int64_t id, uint64_t seed, const char *result_json, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_id(id, "id", e)) ||
        (rc = check_json(result_json, DB_MAX_BODY, 1, 0, "result", e)))
        return rc;
    if (seed > (uint64_t)INT64_MAX)
        return shl_fail(e, SHL_ERANGE, "seed", "must be below 2^63");
    if ((rc = tx_begin(d, e)))
        return rc;
    int found;
    rc = lookup(&d->w, Q_REH_EXISTS, NULL, &found, e, "i", id);
    if (rc == SHL_OK && !found)
        rc = not_found(e, "id", id);
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_REH_RUN_INSERT, NULL, e, "iit", id, (int64_t)seed, result_json);
    return tx_end(d, rc, e);
}

static shl_code fill_rehearsal(sqlite3_stmt *st, void *out)
{
    db_rehearsal *r = out;
    shl_code rc = SHL_OK;
    r->id = sqlite3_column_int64(st, 0);
    r->plan_id = sqlite3_column_int64(st, 1);
    r->mission_id = sqlite3_column_int64(st, 2);
    r->runs = sqlite3_column_int(st, 3);
    r->first_seed = (uint64_t)sqlite3_column_int64(st, 4);
    r->faults = dup_col(st, 5, &rc);
    copy_col(st, 6, r->where, sizeof r->where);
    copy_col(st, 7, r->state, sizeof r->state);
    copy_col(st, 8, r->created_at, sizeof r->created_at);
    copy_col(st, 9, r->started_at, sizeof r->started_at);
    copy_col(st, 10, r->ended_at, sizeof r->ended_at);
    r->summary = dup_col(st, 11, &rc);
    r->error = dup_col(st, 12, &rc);
    r->done = sqlite3_column_int(st, 13);
    if (rc != SHL_OK)
        db_rehearsal_free(r);
    return rc;
}

shl_code db_rehearsal_get(db *d, int64_t id, db_rehearsal *out, shl_err *e)
{
    return get_row(d, Q_REH_GET, id, fill_rehearsal, out, sizeof *out, e);
}

void db_rehearsal_free(db_rehearsal *r)
{
    if (r) {
        free(r->faults);
        free(r->summary);
        free(r->error);
        r->faults = r->summary = r->error = NULL;
    }
}

shl_code db_rehearsal_list_for_plan(db *d, int64_t plan_id, int64_t offset, int limit, char **json, int64_t *total,
                                    shl_err *e)
{
    shl_code rc = check_page(d, offset, json, e);
    return rc ? rc
              : read_json(d, Q_PLAN_EXISTS, "plan_id", Q_REH_COUNT, total, Q_REH_PAGE, json, e, "iii", plan_id,
                          clamp_limit(limit), offset);
}

shl_code db_rehearsal_runs(db *d, int64_t id, int64_t offset, int limit, char **json, shl_err *e)
{
    shl_code rc = check_page(d, offset, json, e);
    if (rc)
        return rc;
    *json = NULL;
    if (limit < 1 || limit > DB_MAX_REHEARSAL_RUNS)
        limit = DB_MAX_REHEARSAL_RUNS;
    conn *c = reader_get(d);
    int found = 0;
    sqlite3_stmt *st;
    rc = exec_q(c, Q_RBEGIN, NULL, e, NULL);
    if (rc == SHL_OK && (rc = lookup(c, Q_REH_EXISTS, NULL, &found, e, "i", id)) == SHL_OK && !found)
        rc = not_found(e, "id", id);
    if (rc == SHL_OK && (rc = bind(c, Q_REH_RUNS, &st, e, "iii", id, (int64_t)limit, offset)) == SHL_OK &&
        (rc = step_one(c, st, "id", id, e)) == SHL_OK) {
        *json = dup_col(st, 0, &rc);
        finish(st);
        if (rc == SHL_OK && !*json)
            rc = SHL_ENOMEM;
        if (rc != SHL_OK)
            shl_fail(e, rc, "db", "out of memory");
    }
    reader_put(d, c);
    return rc;
}

shl_code db_rehearsal_delete(db *d, int64_t id, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_id(id, "id", e)) || (rc = tx_begin(d, e)))
        return rc;
    sqlite3_stmt *st;
    if ((rc = bind(&d->w, Q_REH_STATE, &st, e, "i", id)) == SHL_OK && (rc = step_one(&d->w, st, "id", id, e)) == SHL_OK) {
        int from = state_index((const char *)sqlite3_column_text(st, 0));
        finish(st);
        if (from == S_QUEUED || from == S_RUNNING)
            rc = shl_fail(e, SHL_ESTATE, "state", "rehearsal %lld is %s: stop it first", (long long)id, STATES[from]);
    }
    if (rc == SHL_OK)
        rc = exec_q(&d->w, Q_REH_DELETE, NULL, e, "i", id);
    return tx_end(d, rc, e);
}

/* ---- batched rows ------------------------------------------------------------------------ */

/* What every batched row is checked for; need_run: run_id must be > 0. */
static shl_code check_row(const db *d, int need_run, int64_t run_id, double t_s, int vehicle, const char *body,
                          shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (need_run && (rc = check_id(run_id, "run_id", e))))
        return rc;
    if (!isfinite(t_s))
        return shl_fail(e, SHL_EINVAL, "t_s", "t_s must be a finite number of seconds");
    if (vehicle < -1)
        return shl_fail(e, SHL_EINVAL, "vehicle", "vehicle must be ≥ -1, got %d", vehicle);
    return check_json(body, DB_MAX_BODY, 1, 1, "body", e);
}

shl_code db_batch_event(db *d, int64_t run_id, int64_t seq, double t_s, const char *kind, int vehicle,
                        const char *body_json, shl_err *e)
{
    shl_code rc;
    if ((rc = check_row(d, 1, run_id, t_s, vehicle, body_json, e)) || (rc = check_name(kind, "kind", e)))
        return rc;
    if (seq < 0)
        return shl_fail(e, SHL_EINVAL, "seq", "seq must be ≥ 0, got %lld", (long long)seq);
    row *r = row_new(R_EVENT, run_id, t_s, vehicle, kind, body_json, e);
    if (r)
        r->seq = seq;
    return enqueue(d, r, e);
}

shl_code db_batch_telemetry(db *d, int64_t run_id, const char *relay, double t_s, int vehicle,
                            const char *body_json, shl_err *e)
{
    shl_code rc;
    if ((rc = check_row(d, !relay, run_id, t_s, vehicle, body_json, e)) ||
        (relay && (rc = check_name(relay, "relay", e))))
        return rc;
    if (relay && run_id != 0)
        return shl_fail(e, SHL_EINVAL, "run_id", "run_id must be 0 for a relay's telemetry, got %lld",
                        (long long)run_id);
    return enqueue(d, row_new(R_TELEMETRY, run_id, t_s, vehicle, relay, body_json, e), e);
}

shl_code db_batch_contact(db *d, int64_t run_id, double t_s, int vehicle, double lon_deg, double lat_deg,
                          const char *object, int documented, shl_err *e)
{
    shl_code rc;
    if ((rc = check_row(d, 1, run_id, t_s, vehicle, NULL, e)) || (object && (rc = check_name(object, "object", e))))
        return rc;
    if (!(lon_deg >= -180 && lon_deg <= 180))
        return shl_fail(e, SHL_EINVAL, "lon", "lon must be in [-180, 180] degrees, got %g", lon_deg);
    if (!(lat_deg >= -90 && lat_deg <= 90))
        return shl_fail(e, SHL_EINVAL, "lat", "lat must be in [-90, 90] degrees, got %g", lat_deg);
    if (documented != 0 && documented != 1)
        return shl_fail(e, SHL_EINVAL, "documented", "documented must be 0 or 1, got %d", documented);
    row *r = row_new(R_CONTACT, run_id, t_s, vehicle, object, NULL, e);
    if (r) {
        r->lon = lon_deg;
        r->lat = lat_deg;
        r->documented = documented;
    }
    return enqueue(d, r, e);
}

shl_code db_flush(db *d, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)))
        return rc;
    pthread_mutex_lock(&d->wmu);
    rc = flush_locked(d, e);
    if (rc == SHL_OK && d->drop_err.code != SHL_OK) {
        rc = d->drop_err.code;
        if (e)
            *e = d->drop_err;
        shl_err_clear(&d->drop_err);
    }
    pthread_mutex_unlock(&d->wmu);
    return rc;
}

/* ---- queries --------------------------------------------------------------------------- */

/* The checks of a time-window query (need_run: of a run): from ≤ t < to, no NaN. */
static shl_code check_window(const db *d, int need_run, int64_t run_id, double from, double to, char **json,
                             shl_err *e)
{
    shl_code rc;
    if ((rc = check_page(d, 0, json, e)) || (need_run && (rc = check_id(run_id, "run_id", e))))
        return rc;
    if (isnan(from))
        return shl_fail(e, SHL_EINVAL, "from", "from is not a number");
    if (isnan(to) || to < from)
        return shl_fail(e, SHL_EINVAL, "to", "to must be ≥ from (%g)", from);
    return SHL_OK;
}

shl_code db_events_json(db *d, int64_t run_id, int64_t after_seq, int limit, char **json, shl_err *e)
{
    shl_code rc;
    if ((rc = check_page(d, 0, json, e)) || (rc = check_id(run_id, "run_id", e)))
        return rc;
    return read_json(d, Q_RUN_EXISTS, "run_id", -1, NULL, Q_EVENTS, json, e, "iin", run_id, after_seq,
                     clamp_limit(limit));
}

shl_code db_telemetry_json(db *d, int64_t run_id, double from, double to, int vehicle, int limit, char **json,
                           shl_err *e)
{
    shl_code rc;
    if ((rc = check_window(d, 1, run_id, from, to, json, e)))
        return rc;
    if (vehicle < -1)
        return shl_fail(e, SHL_EINVAL, "vehicle", "vehicle must be ≥ 0, or -1 for all, got %d", vehicle);
    return read_rows_raw(d, Q_RUN_EXISTS, "run_id", vehicle < 0 ? Q_TELEMETRY_ALL : Q_TELEMETRY_VEHICLE, json, e, "iddnn",
                         run_id, from, to, clamp_limit(limit), vehicle);
}

shl_code db_contacts_json(db *d, int64_t run_id, double from, double to, int limit, char **json, shl_err *e)
{
    shl_code rc = check_window(d, 1, run_id, from, to, json, e);
    return rc ? rc
              : read_json(d, Q_RUN_EXISTS, "run_id", -1, NULL, Q_CONTACTS, json, e, "iddn", run_id, from, to,
                          clamp_limit(limit));
}

shl_code db_relay_telemetry_json(db *d, const char *relay, double from, double to, int limit, char **json,
                                 shl_err *e)
{
    shl_code rc;
    if ((rc = check_window(d, 0, 0, from, to, json, e)) || (rc = check_name(relay, "relay", e)))
        return rc;
    return read_json(d, Q_RELAY_EXISTS, "relay", -1, NULL, Q_RELAY_TELEMETRY, json, e, "tddn", relay, from, to,
                     clamp_limit(limit));
}

/* ---- relays ---------------------------------------------------------------------------- */

shl_code db_relay_touch(db *d, const char *name, int frames_added, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_name(name, "name", e)))
        return rc;
    if (frames_added < 0)
        return shl_fail(e, SHL_EINVAL, "frames_added", "frames_added must be ≥ 0, got %d", frames_added);
    if ((rc = tx_begin(d, e)))
        return rc;
    return tx_end(d, exec_q(&d->w, Q_RELAY_TOUCH, NULL, e, "tn", name, frames_added), e);
}

shl_code db_relay_list(db *d, char **json, shl_err *e)
{
    shl_code rc = check_page(d, 0, json, e);
    return rc ? rc : read_json(d, -1, NULL, -1, NULL, Q_RELAY_LIST, json, e, NULL);
}

/* ---- access tokens ----------------------------------------------------------------------- */

shl_code db_token_create(db *d, const char *name, const char *role, const char *prefix, const char *hash_hex,
                         int64_t *id, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_out(id, "id", e)) || (rc = check_name(name, "name", e)))
        return rc;
    if (!role || (strcmp(role, "operator") && strcmp(role, "viewer")))
        return shl_fail(e, SHL_EINVAL, "role", "must be operator or viewer");
    if (!prefix || !hash_hex || strlen(prefix) > 16 || strlen(hash_hex) != 64)
        return shl_fail(e, SHL_EINVAL, "hash", "a token's prefix and SHA-256 hex are needed");
    if ((rc = tx_begin(d, e)))
        return rc;
    int src = SQLITE_OK;
    rc = exec_q(&d->w, Q_TOKEN_INSERT, &src, e, "tttt", name, role, prefix, hash_hex);
    if (rc != SHL_OK && (src & 0xff) == SQLITE_CONSTRAINT)
        rc = shl_fail(e, SHL_ESTATE, "name", "a live token is named \"%s\" already: revoke it or pick another name",
                      name);
    int64_t tid = sqlite3_last_insert_rowid(d->w.h);
    if ((rc = tx_end(d, rc, e)) == SHL_OK)
        *id = tid;
    return rc;
}

shl_code db_token_list(db *d, char **json, shl_err *e)
{
    shl_code rc = check_page(d, 0, json, e);
    return rc ? rc : read_json(d, -1, NULL, -1, NULL, Q_TOKEN_LIST, json, e, NULL);
}

shl_code db_token_revoke(db *d, const char *name_or_id, shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_name(name_or_id, "name", e)) || (rc = tx_begin(d, e)))
        return rc;
    rc = exec_q(&d->w, Q_TOKEN_REVOKE, NULL, e, "t", name_or_id);
    if (rc == SHL_OK && sqlite3_changes(d->w.h) == 0)
        rc = shl_fail(e, SHL_ENOTFOUND, "name", "no live token is named (or has the id) \"%s\"", name_or_id);
    return tx_end(d, rc, e);
}

shl_code db_token_find(db *d, const char *prefix, db_token out[DB_TOKEN_CANDIDATES], int *n, int64_t *live,
                       shl_err *e)
{
    shl_code rc;
    if ((rc = check_db(d, e)) || (rc = check_out(n, "n", e)) || (rc = check_out(live, "live", e)))
        return rc;
    *n = 0;
    *live = 0;
    conn *c = reader_get(d);
    int found = 0;
    rc = exec_q(c, Q_RBEGIN, NULL, e, NULL);
    if (rc == SHL_OK)
        rc = lookup(c, Q_TOKEN_LIVE, live, &found, e, NULL);
    sqlite3_stmt *st;
    if (rc == SHL_OK && prefix && (rc = bind(c, Q_TOKEN_PREFIX, &st, e, "t", prefix)) == SHL_OK) {
        int s = SQLITE_DONE;
        while (*n < DB_TOKEN_CANDIDATES && (s = sqlite3_step(st)) == SQLITE_ROW) {
            db_token *t = &out[(*n)++];
            t->id = sqlite3_column_int64(st, 0);
            snprintf(t->role, sizeof t->role, "%s", (const char *)sqlite3_column_text(st, 1));
            snprintf(t->name, sizeof t->name, "%s", (const char *)sqlite3_column_text(st, 2));
            snprintf(t->hash, sizeof t->hash, "%s", (const char *)sqlite3_column_text(st, 3));
        }
        /* a storage failure mid-lookup must not pass for "no such token" */
        if (s != SQLITE_ROW && s != SQLITE_DONE)
            rc = sql_fail(c, s, e);
        finish(st);
    }
    reader_put(d, c);
    return rc;
}

shl_code db_token_live(db *d, int64_t *live, shl_err *e)
{
    db_token none[DB_TOKEN_CANDIDATES];
    int n = 0;
    return db_token_find(d, NULL, none, &n, live, e);
}

/* ---- figures ---------------------------------------------------------------------------- */

void db_stats(db *d, db_stats_t *out)
{
    if (!out)
        return;
    memset(out, 0, sizeof *out);
    out->wal_bytes = -1;
    if (!d)
        return;
    pthread_mutex_lock(&d->qmu);
    uint64_t queued = d->qn + d->qflight;
    pthread_mutex_unlock(&d->qmu);
    pthread_mutex_lock(&d->smu);
    *out = d->stats;
    pthread_mutex_unlock(&d->smu);
    memcpy(out->bucket_le, BUCKET_LE, sizeof BUCKET_LE);
    out->rows_queued = queued;
    char wal[4096];
    struct stat sb;
    snprintf(wal, sizeof wal, "%s-wal", d->path);
    out->wal_bytes = stat(wal, &sb) == 0 ? (int64_t)sb.st_size : -1;
}
