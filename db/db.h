/* SPDX-License-Identifier: MIT
 * db.h — the SQLite store of shoald: missions and their revisions, plans, runs, the
 * run's events, telemetry and contacts, and relayed telemetry. This module owns the
 * database file, its schema migrations and every connection to it; it does not parse
 * mission or plan documents (it checks only that they are JSON) and does no HTTP.
 *
 * Threads. Any thread may call any function on one db at the same time as others:
 * writes go through one read-write connection behind a mutex, reads through a small
 * pool of read-only connections (WAL lets them run beside a write), and the batched
 * hot-path rows wait in an in-memory queue that a background thread commits.
 *
 * Durability. Every write is its own BEGIN IMMEDIATE transaction committed with
 * synchronous=FULL before the call returns SHL_OK, so a mission, plan or run write the
 * API acknowledges survives a crash or power loss. Batched rows (db_batch_*) are
 * durable only once db_flush returns SHL_OK, or once the background flush (at
 * DB_FLUSH_ROWS queued rows or DB_FLUSH_MS after the oldest) has committed them; until
 * then they are invisible to the queries. Any failure rolls its transaction back:
 * bad input never changes stored data.
 *
 * Schema: migrations_dir/NNNN_name.sql (four digits from 0001, no gaps, name of
 * [A-Za-z0-9_-]), applied at db_open in numeric order, each in its own transaction and
 * recorded in schema_version (version, name, applied_at); other files are ignored. A
 * migration must not contain BEGIN/COMMIT. migrations/0001_init.sql describes the
 * tables. Timestamps are ISO 8601 UTC text with milliseconds, "2024-12-13T20:11:05.123Z"
 * (they sort as text); simulated times t_s are seconds (REAL) since the run's start.
 *
 * Deleting a mission cascades: its revisions, plans, their runs and the runs' events,
 * telemetry and contacts go with it, in one transaction. It is refused (SHL_ESTATE,
 * field "id") while one of its runs is queued, running or paused.
 *
 * Limits: names (missions, relays, event kinds, contact objects) 1..DB_MAX_NAME bytes
 * of UTF-8 without control characters; documents, plans and summaries at most
 * DB_MAX_DOC bytes, event/telemetry bodies and faults at most DB_MAX_BODY, run errors
 * at most DB_MAX_ERROR (SHL_ERANGE beyond). Every `limit` parameter is clamped to
 * 1..DB_MAX_LIMIT; offsets must be ≥ 0.
 *
 * Errors: every function that can fail returns an shl_code and fills the caller's
 * shl_err (may be NULL) naming the argument at fault ("name", "document", "id",
 * "revision", "state", …): SHL_EINVAL for a bad argument, SHL_ERANGE for one over a
 * limit, SHL_ENOTFOUND with the id's argument name for a missing row, SHL_ESTATE for a
 * conflict (revision mismatch, illegal run state change, active runs). A failure of
 * the storage itself names the field "db": SHL_ESTATE (busy, I/O error, corrupt
 * file), SHL_ERANGE (disk full, SQLITE_FULL or ENOSPC; nothing was written) or
 * SHL_ENOMEM — the server answers a full disk with 507 and the others with 503.
 *
 * Ownership: db_open allocates the db, db_close frees it (once no other thread is
 * inside a db_ call). Every char * result (JSON texts, documents) and the strings
 * inside db_mission / db_plan / db_run are malloc'd for the caller: free() them, or
 * the structs' *_free functions, which free the strings and not the struct (a *_get
 * that fails leaves nothing to free in it). JSON texts are compact, from json_dumps
 * with jansson's default allocator (malloc). String arguments are only read during
 * the call. */
#ifndef SHOAL_DB_DB_H
#define SHOAL_DB_DB_H

#include <stdint.h>

#include "../engine/shl.h"

#define DB_MAX_NAME 96           /* bytes */
#define DB_MAX_DOC (4L << 20)    /* bytes: mission documents, plans, plan and run summaries */
#define DB_MAX_BODY (64L << 10)  /* bytes: event and telemetry bodies, run faults */
#define DB_MAX_ERROR 4096        /* bytes: a run's error text */
#define DB_MAX_LIMIT 1000        /* rows per query; limits are clamped to 1..DB_MAX_LIMIT */
#define DB_FLUSH_ROWS 1000       /* the background flush commits once this many rows wait … */
#define DB_FLUSH_MS 250          /* … or the oldest has waited this long */
#define DB_QUEUE_ROWS 8192       /* rows queued at most; a db_batch_* call beyond flushes itself */
#define DB_QUEUE_BYTES (16L << 20) /* bytes queued at most, likewise */
#define DB_COMMIT_BUCKETS 8      /* latency histogram: 0.001 0.005 0.01 0.05 0.1 0.5 1 +Inf s */
#define DB_TS 32                 /* room for a timestamp and its NUL */

typedef struct db db;

/** Opens (creating if need be) the database file at path, applies the pending
 *  migrations of migrations_dir and marks the runs left 'running' or 'paused' by a
 *  previous process as 'interrupted' (with ended_at and, when it had none, an error).
 *  NULL on failure with e set: SHL_EINVAL "path" (NULL, empty or ":memory:": the read
 *  pool needs a file), SHL_ENOTFOUND "migrations_dir", SHL_EINVAL naming the migration
 *  file (a malformed name, a duplicate number, a gap in the numbering, SQL that fails:
 *  that migration is rolled back and the ones before it stay applied), SHL_ESTATE
 *  "schema_version" when the database is newer than the files, SHL_ESTATE naming the
 *  file when an applied version was recorded under another name, SHL_ESTATE "path"
 *  when the file cannot be opened, SHL_ESTATE/ERANGE/ENOMEM "db" when SQLite fails. */
db *db_open(const char *path, const char *migrations_dir, shl_err *e);

/** db_open for a tool working beside a server that may be running on the same file
 *  (`shoald token`): it migrates, but leaves the runs' states alone. */
db *db_open_beside(const char *path, const char *migrations_dir, shl_err *e);

/** Commits what is queued (best effort: call db_flush first to see errors), stops the
 *  background flush, finalizes every statement, checkpoints the WAL (TRUNCATE) and
 *  closes. NULL is allowed. */
void db_close(db *d);

/** How many runs db_open marked 'interrupted'. */
int db_runs_interrupted_at_open(db *d);

/* ---- missions ------------------------------------------------------------------ */

typedef struct db_mission {
    int64_t id;
    int64_t revision;                  /* the current one, from 1 */
    char name[DB_MAX_NAME + 1];
    char created_at[DB_TS], updated_at[DB_TS];
    char *document;                    /* the current revision's JSON text */
} db_mission;

/** A new mission at revision 1. document is a JSON object. */
shl_code db_mission_create(db *d, const char *name, const char *document, int64_t *id, shl_err *e);

shl_code db_mission_get(db *d, int64_t id, db_mission *out, shl_err *e);

/** Frees m's strings (not m); NULL is allowed. */
void db_mission_free(db_mission *m);

/** A new revision: name and/or document replaced (NULL keeps the present one; not both
 *  NULL). if_revision 0 accepts any present revision; otherwise a present revision
 *  other than if_revision is SHL_ESTATE "revision" and nothing changes. *new_revision
 *  (may be NULL) gets the revision created. */
shl_code db_mission_update(db *d, int64_t id, const char *name, const char *document, int64_t if_revision,
                           int64_t *new_revision, shl_err *e);

/** The document of one revision (1 .. present): SHL_ENOTFOUND "id" or "revision". */
shl_code db_mission_revision(db *d, int64_t id, int64_t revision, char **document, shl_err *e);

/** A page of a mission's revisions, newest first, as a JSON array of
 *  {"revision","created_at","name"} (the name in that revision's document); *total (may
 *  be NULL) gets how many it has. SHL_ENOTFOUND "id" for no such mission. */
shl_code db_mission_revision_list(db *d, int64_t id, int64_t offset, int limit, char **json, int64_t *total,
                                  shl_err *e);

/** Deletes the mission and everything under it (see the top of this file); queued
 *  batch rows are committed first. */
shl_code db_mission_delete(db *d, int64_t id, shl_err *e);

/** A page of missions, newest (highest id) first, as a JSON array of
 *  {"id","name","revision","created_at","updated_at"}; *total (may be NULL) gets the
 *  number of missions. */
shl_code db_mission_list(db *d, int64_t offset, int limit, char **json, int64_t *total, shl_err *e);

/* ---- plans --------------------------------------------------------------------- */

typedef struct db_plan {
    int64_t id, mission_id, mission_revision;
    char created_at[DB_TS];
    char *summary;                     /* JSON object text */
    char *plan;                        /* the whole plan document, JSON object text */
} db_plan;

/** A plan of a mission's revision (0: its present revision). SHL_ENOTFOUND
 *  "mission_id" or "revision"; summary_json and plan_json are JSON objects. */
shl_code db_plan_create(db *d, int64_t mission_id, int64_t revision, const char *summary_json,
                        const char *plan_json, int64_t *id, shl_err *e);

shl_code db_plan_get(db *d, int64_t id, db_plan *out, shl_err *e);

void db_plan_free(db_plan *p);

/** A page of a mission's plans, newest first, as a JSON array of {"id","mission_id",
 *  "mission_revision","created_at","summary"} (the summary as JSON, not text);
 *  SHL_ENOTFOUND "mission_id". */
shl_code db_plan_list_for_mission(db *d, int64_t mission_id, int64_t offset, int limit, char **json,
                                  int64_t *total, shl_err *e);

/* ---- runs ---------------------------------------------------------------------- */

/* States: queued → running ⇄ paused; queued, running or paused → stopped, failed or
 * interrupted; running → finished. stopped, finished, failed and interrupted are final.
 * Setting a run's present, non-final state again is allowed (to update the summary). */

typedef struct db_run {
    int64_t id, plan_id, mission_id;
    uint64_t seed;
    double time_scale, rate_hz;
    char state[16];
    char created_at[DB_TS], started_at[DB_TS], ended_at[DB_TS]; /* "" while not set */
    char *faults;                      /* JSON text or NULL */
    char *summary;                     /* JSON object text or NULL */
    char *error;                       /* text or NULL */
} db_run;

/** A 'queued' run of a plan: seed ≤ INT64_MAX (JSON integers are signed), time_scale
 *  in [0, 1e6] (0: as fast as it goes), rate_hz in (0, 1000], faults NULL or JSON.
 *  SHL_ENOTFOUND "plan_id". */
shl_code db_run_create(db *d, int64_t plan_id, uint64_t seed, double time_scale, double rate_hz,
                       const char *faults, int64_t *id, shl_err *e);

/** Moves a run to state (see above; SHL_EINVAL "state" for an unknown one, SHL_ESTATE
 *  "state" for a change the states above do not allow). summary_json (a JSON object)
 *  and error replace the stored ones when not NULL. started_at is set on the first
 *  entry into running, ended_at on entering a final state. Call db_flush before a
 *  final state, so the run's queued rows are visible when a client sees it end. */
shl_code db_run_set_state(db *d, int64_t id, const char *state, const char *summary_json, const char *error,
                          shl_err *e);

/** Stores the gaps of run id (gaps_json a JSON object: engine/gaps.h's FeatureCollection,
 *  at most DB_MAX_DOC bytes), replacing any stored. SHL_ENOTFOUND "id". */
shl_code db_run_set_gaps(db *d, int64_t id, const char *gaps_json, shl_err *e);

/** The stored gaps of run id: *json a malloc'd JSON text for the caller to free, or NULL
 *  when none are stored (the run has not ended, or failed). SHL_ENOTFOUND "id". */
shl_code db_run_gaps(db *d, int64_t id, char **json, shl_err *e);

shl_code db_run_get(db *d, int64_t id, db_run *out, shl_err *e);

void db_run_free(db_run *r);

/** A page of runs, newest first, as a JSON array of {"id","plan_id","mission_id","seed",
 *  "time_scale","rate_hz","state","created_at","started_at","ended_at","error"} (null
 *  where not set). */
shl_code db_run_list(db *d, int64_t offset, int limit, char **json, int64_t *total, shl_err *e);

/* ---- rehearsals (issue 25) ---------------------------------------------------------- */

/* A Monte Carlo batch of one plan: its seeds' results are rows of their own, stored as
 * each ends. States as runs' without paused: queued → running → finished; queued or
 * running → stopped, failed or interrupted (db_open marks queued and running ones
 * interrupted: their stored seeds stay). */

#define DB_MAX_REHEARSAL_RUNS 10000

typedef struct db_rehearsal {
    int64_t id, plan_id, mission_id;
    int runs, done;                    /* seeds asked for; seeds stored */
    uint64_t first_seed;
    char where[8];                     /* threads, mpi or import */
    char state[16];
    char created_at[DB_TS], started_at[DB_TS], ended_at[DB_TS];
    char *faults;                      /* the CLI's fault text or NULL */
    char *summary;                     /* JSON object text or NULL */
    char *error;
} db_rehearsal;

/** A 'queued' rehearsal of runs (1..DB_MAX_REHEARSAL_RUNS) seeds from first_seed;
 *  where: "threads", "mpi" or "import". SHL_ENOTFOUND "plan_id". */
shl_code db_rehearsal_create(db *d, int64_t plan_id, int runs, uint64_t first_seed, const char *faults,
                             const char *where, int64_t *id, shl_err *e);
/** As db_run_set_state, for a rehearsal. */
shl_code db_rehearsal_set_state(db *d, int64_t id, const char *state, const char *summary_json, const char *error,
                                shl_err *e);
/** One seed's result (a JSON object); the store's refusal (a failure naming the
 *  constraint) when that seed is already stored. SHL_ENOTFOUND "id". */
shl_code db_rehearsal_add_run(db *d, int64_t id, uint64_t seed, const char *result_json, shl_err *e);
shl_code db_rehearsal_get(db *d, int64_t id, db_rehearsal *out, shl_err *e);
void db_rehearsal_free(db_rehearsal *r);
/** A page of a plan's rehearsals, newest first ({"id","plan_id","runs","first_seed",
 *  "where_run","state","created_at","started_at","ended_at","error","done"}). */
shl_code db_rehearsal_list_for_plan(db *d, int64_t plan_id, int64_t offset, int limit, char **json, int64_t *total,
                                    shl_err *e);
/** The stored seeds' results in seed order, as a JSON array of the result objects
 *  exactly as stored (limit < 1: all of them); the caller frees *json. SHL_ENOTFOUND
 *  "id". */
shl_code db_rehearsal_runs(db *d, int64_t id, int64_t offset, int limit, char **json, shl_err *e);
/** Deletes a rehearsal that is not queued or running (SHL_ESTATE "state"). */
shl_code db_rehearsal_delete(db *d, int64_t id, shl_err *e);

/* ---- batched rows of the run hot path ------------------------------------------- */

/* Each call validates and copies its row into the queue and returns at once (unless
 * the queue is full: it then commits the queue itself first). The row's run (or
 * relay) is not looked up here: a row the database refuses when committed (a run that
 * does not exist, an event seq already stored) is dropped alone, counted in
 * db_stats_t.rows_dropped and reported by the next db_flush. While the storage fails,
 * a call that finds the queue full returns that failure and does not queue its row.
 * body_json is a JSON object or NULL; vehicle ≥ -1 (-1: not about one vehicle). */

shl_code db_batch_event(db *d, int64_t run_id, int64_t seq, double t_s, const char *kind, int vehicle,
                        const char *body_json, shl_err *e);

/** A telemetry row of a run (run_id > 0, relay NULL) or of a relay (run_id 0, relay a
 *  name; the relay is created when it is new). */
shl_code db_batch_telemetry(db *d, int64_t run_id, const char *relay, double t_s, int vehicle,
                            const char *body_json, shl_err *e);

/** A contact: where (WGS84 degrees) vehicle saw something, object its name or NULL,
 *  documented 0 or 1. */
shl_code db_batch_contact(db *d, int64_t run_id, double t_s, int vehicle, double lon_deg, double lat_deg,
                          const char *object, int documented, shl_err *e);

/** Commits everything queued before the call; SHL_OK once it is durable. SHL_EINVAL
 *  (field "seq", "run_id", …) when rows were dropped since the last db_flush (the
 *  others are committed); on a storage failure the rows stay queued for a retry. */
shl_code db_flush(db *d, shl_err *e);

/* ---- queries (committed rows only) ---------------------------------------------- */

/** Events of a run with seq > after_seq (-1 for all), by seq: a JSON array of
 *  {"seq","t_s","kind","vehicle","body"}. SHL_ENOTFOUND "run_id". */
shl_code db_events_json(db *d, int64_t run_id, int64_t after_seq, int limit, char **json, shl_err *e);

/** Telemetry of a run with from ≤ t_s < to (to may be INFINITY), of one vehicle or of
 *  all (vehicle -1), by t_s then vehicle: a JSON array of {"t_s","vehicle","body"}. */
shl_code db_telemetry_json(db *d, int64_t run_id, double from, double to, int vehicle, int limit, char **json,
                           shl_err *e);

/** Contacts of a run with from ≤ t_s < to, by t_s: a JSON array of
 *  {"t_s","vehicle","lon","lat","object","documented"} (documented a boolean). */
shl_code db_contacts_json(db *d, int64_t run_id, double from, double to, int limit, char **json, shl_err *e);

/** Telemetry of a relay with from ≤ t_s < to: as db_telemetry_json. SHL_ENOTFOUND
 *  "relay". */
shl_code db_relay_telemetry_json(db *d, const char *relay, double from, double to, int limit, char **json,
                                 shl_err *e);

/* ---- relays -------------------------------------------------------------------- */

/** Records that relay name was heard from (created when new) and adds frames_added
 *  (≥ 0) to its frame count. A durable write: call it every second or so, not per frame. */
shl_code db_relay_touch(db *d, const char *name, int frames_added, shl_err *e);

/** The relays by name: a JSON array of {"name","created_at","last_seen_at","frames"}
 *  (at most DB_MAX_LIMIT). */
shl_code db_relay_list(db *d, char **json, shl_err *e);

/* ---- access tokens (auth.h makes and hashes them) -------------------------------- */

#define DB_TOKEN_CANDIDATES 4 /* live tokens sharing a lookup prefix that one check compares */

/** Stores a live token: name (as mission names), role "operator" or "viewer", its
 *  prefix and SHA-256 hex (auth_token_new). SHL_ESTATE "name" when a live token has the
 *  name already. */
shl_code db_token_create(db *d, const char *name, const char *role, const char *prefix, const char *hash_hex,
                         int64_t *id, shl_err *e);

/** Every token, live and revoked, oldest first: a JSON array of {"id","name","role",
 *  "prefix","created_at","revoked_at"} (at most DB_MAX_LIMIT). */
shl_code db_token_list(db *d, char **json, shl_err *e);

/** Revokes the live token named name_or_id (a name, or an id in decimal).
 *  SHL_ENOTFOUND "name" when there is none. */
shl_code db_token_revoke(db *d, const char *name_or_id, shl_err *e);

typedef struct db_token {
    int64_t id;
    char role[16];
    char name[DB_MAX_NAME + 1];
    char hash[72];
} db_token;

/** Under one read snapshot: *live gets the number of live tokens, and out[0..*n) the
 *  live tokens whose prefix is `prefix` (NULL: none looked up), at most
 *  DB_TOKEN_CANDIDATES. */
shl_code db_token_find(db *d, const char *prefix, db_token out[DB_TOKEN_CANDIDATES], int *n, int64_t *live,
                       shl_err *e);

/** How many live tokens there are (db_token_find without a lookup). */
shl_code db_token_live(db *d, int64_t *live, shl_err *e);

/* ---- figures for /metrics ------------------------------------------------------- */

typedef struct db_stats_t {
    uint64_t writes;                   /* write transactions committed (one per batch flush) */
    uint64_t write_failures;           /* write transactions rolled back (conflicts too) */
    double commit_seconds_sum;         /* BEGIN IMMEDIATE to COMMIT, committed transactions */
    double bucket_le[DB_COMMIT_BUCKETS];           /* upper bounds, s; the last is +INFINITY */
    uint64_t commit_buckets[DB_COMMIT_BUCKETS];    /* cumulative: committed in ≤ bucket_le[i] */
    uint64_t rows_queued;              /* not committed yet (queued or being committed) */
    uint64_t rows_flushed;             /* committed since db_open */
    uint64_t rows_dropped;             /* refused at commit since db_open */
    uint64_t flushes;                  /* batch transactions committed */
    int64_t wal_bytes;                 /* size of the -wal file now; -1 when unknown */
} db_stats_t;

/** A copy of the figures (the histogram as Prometheus wants it: cumulative buckets,
 *  commit_buckets[last] == writes). */
void db_stats(db *d, db_stats_t *out);

#endif
