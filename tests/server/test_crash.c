/* SPDX-License-Identifier: MIT
 * test_crash.c — the store's promises under abuse, against the real shoald: killed
 * with SIGKILL in the middle of a burst of writes and in the middle of a run, then
 * restarted on the same file; run on a small tmpfs filled to the brim; backed up with
 * `shoald backup` while it takes writes, and the copy served by a second shoald. Every
 * time the file itself is opened here with SQLite and must pass PRAGMA integrity_check
 * and hold every write the API acknowledged, byte for byte. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../test_util.h"

#define WRITERS 4
#define MAX_ACKS 20000

/* ---- acknowledged writes ------------------------------------------------------------- */

typedef struct ack {
    int64_t id, revision;
    char *doc; /* exactly the body that was sent */
} ack;

/* A burst: WRITERS threads storing missions and revising them as fast as shoald
 * answers, each write that got its 2xx recorded. */
typedef struct burst {
    const tu_server *s;
    const char *base; /* the mission file the documents are made from */
    atomic_int stop;
    pthread_mutex_t mu;
    ack acks[MAX_ACKS];
    int n, missions, revisions;
    double t0; /* when the writers started */
    pthread_t th[WRITERS];
} burst;

typedef struct writer {
    burst *b;
    int index;
} writer;

/* base with its mission name (its first "name") replaced by name; malloc'd. */
static char *make_doc(const char *base, const char *name)
{
    const char *v = strstr(base, "\"name\": \"");
    ck_assert_ptr_nonnull(v);
    v += strlen("\"name\": \"");
    const char *end = strchr(v, '"');
    size_t n = strlen(base) + strlen(name) + 1;
    char *doc = malloc(n);
    snprintf(doc, n, "%.*s%s%s", (int)(v - base), base, name, end);
    return doc;
}

/* Records a write; takes doc. */
static void record(burst *b, int64_t id, int64_t revision, char *doc)
{
    pthread_mutex_lock(&b->mu);
    if (b->n < MAX_ACKS) {
        b->acks[b->n++] = (ack){id, revision, doc};
        doc = NULL;
        if (revision == 1)
            b->missions++;
        else
            b->revisions++;
    }
    pthread_mutex_unlock(&b->mu);
    free(doc);
}

static int acked(burst *b)
{
    pthread_mutex_lock(&b->mu);
    int n = b->n;
    pthread_mutex_unlock(&b->mu);
    return n;
}

/* One write: POST (id 0) or PUT of revision rev+1 over rev. The new revision (and the
 * id in *id) when shoald answered 2xx with its JSON, else 0; *status its status. */
static int64_t write_one(burst *b, int64_t *id, int64_t rev, const char *doc, int *status)
{
    char url[64], hdr[64] = "", *out = NULL;
    if (*id)
        snprintf(url, sizeof url, "/api/missions/%lld", (long long)*id);
    snprintf(hdr, sizeof hdr, *id ? "If-Match: %lld\r\n" : "", (long long)rev);
    *status = tu_http(b->s, *id ? "PUT" : "POST", *id ? url : "/api/missions", "application/json", doc, strlen(doc),
                      hdr, &out);
    json_t *j = *status / 100 == 2 && out ? json_loads(out, 0, NULL) : NULL;
    free(out);
    int64_t got = j ? json_integer_value(json_object_get(j, "revision")) : 0;
    if (got && !*id)
        *id = json_integer_value(json_object_get(j, "id"));
    json_decref(j);
    return got;
}

/* A writer's loop: a mission, two revisions of it, the next mission, … */
static void *writer_main(void *arg)
{
    writer *w = arg;
    burst *b = w->b;
    for (int k = 0; !atomic_load(&b->stop); k++) {
        int64_t id = 0, rev = 0;
        for (int r = 1; r <= 3 && !atomic_load(&b->stop); r++) {
            char name[64];
            snprintf(name, sizeof name, "crash writer %d mission %d revision %d", w->index, k, r);
            char *doc = make_doc(b->base, name);
            int status;
            int64_t got = write_one(b, &id, rev, doc, &status);
            if (got) {
                record(b, id, got, doc);
                rev = got;
            } else {
                free(doc);
                if (!id)
                    break; /* the mission never got stored: start the next */
            }
        }
    }
    return NULL;
}

/* The list of acknowledged writes to s, no writers yet. */
static burst *burst_new(const tu_server *s)
{
    burst *b = calloc(1, sizeof *b);
    ck_assert_ptr_nonnull(b);
    b->s = s;
    b->base = tu_file_text("examples/missions/convex.json");
    pthread_mutex_init(&b->mu, NULL);
    return b;
}

static burst *burst_start(const tu_server *s)
{
    burst *b = burst_new(s);
    b->t0 = tu_now_s();
    static writer ws[WRITERS];
    for (int i = 0; i < WRITERS; i++) {
        ws[i] = (writer){b, i};
        ck_assert_int_eq(pthread_create(&b->th[i], NULL, writer_main, &ws[i]), 0);
    }
    return b;
}

/* Waits until at least n writes are acknowledged (fails after 30 s). */
static void burst_wait(burst *b, int n)
{
    double t0 = tu_now_s();
    while (acked(b) < n) {
        ck_assert_msg(tu_now_s() - t0 < 30, "only %d writes acknowledged in 30 s", acked(b));
        usleep(10000);
    }
}

static void burst_stop(burst *b)
{
    atomic_store(&b->stop, 1);
    for (int i = 0; i < WRITERS; i++)
        pthread_join(b->th[i], NULL);
}

static void burst_free(burst *b)
{
    for (int i = 0; i < b->n; i++)
        free(b->acks[i].doc);
    free((char *)b->base);
    pthread_mutex_destroy(&b->mu);
    free(b);
}

/* ---- the file itself ------------------------------------------------------------------- */

static sqlite3 *open_ro(const char *path)
{
    sqlite3 *h = NULL;
    ck_assert_msg(sqlite3_open_v2(path, &h, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK, "open %s: %s", path,
                  sqlite3_errmsg(h));
    sqlite3_busy_timeout(h, 5000);
    return h;
}

static int64_t count(sqlite3 *h, const char *sql, int64_t arg)
{
    sqlite3_stmt *st = NULL;
    ck_assert_msg(sqlite3_prepare_v2(h, sql, -1, &st, NULL) == SQLITE_OK, "%s: %s", sql, sqlite3_errmsg(h));
    if (sqlite3_bind_parameter_count(st) > 0)
        sqlite3_bind_int64(st, 1, arg);
    ck_assert_int_eq(sqlite3_step(st), SQLITE_ROW);
    int64_t n = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    return n;
}

/* PRAGMA integrity_check on the file (shoald may be serving it: WAL lets a reader in). */
static void check_integrity(const char *path)
{
    sqlite3 *h = open_ro(path);
    sqlite3_stmt *st = NULL;
    ck_assert_int_eq(sqlite3_prepare_v2(h, "PRAGMA integrity_check", -1, &st, NULL), SQLITE_OK);
    ck_assert_int_eq(sqlite3_step(st), SQLITE_ROW);
    const char *v = (const char *)sqlite3_column_text(st, 0);
    ck_assert_msg(v && !strcmp(v, "ok"), "%s: integrity_check: %s", path, v ? v : "(null)");
    ck_assert_int_eq(sqlite3_step(st), SQLITE_DONE);
    sqlite3_finalize(st);
    sqlite3_close(h);
}

/* Every acknowledged write of b[0..n) is in the file with its exact document. */
static void check_acks(const char *path, const burst *b, int n)
{
    sqlite3 *h = open_ro(path);
    sqlite3_stmt *st = NULL;
    ck_assert_int_eq(sqlite3_prepare_v2(h, "SELECT document FROM mission_revisions WHERE mission_id = ?1 AND revision = ?2",
                                        -1, &st, NULL),
                     SQLITE_OK);
    for (int i = 0; i < n; i++) {
        sqlite3_bind_int64(st, 1, b->acks[i].id);
        sqlite3_bind_int64(st, 2, b->acks[i].revision);
        ck_assert_msg(sqlite3_step(st) == SQLITE_ROW, "acknowledged mission %lld revision %lld is gone",
                      (long long)b->acks[i].id, (long long)b->acks[i].revision);
        const char *doc = (const char *)sqlite3_column_text(st, 0);
        ck_assert_msg(doc && !strcmp(doc, b->acks[i].doc), "mission %lld revision %lld changed",
                      (long long)b->acks[i].id, (long long)b->acks[i].revision);
        sqlite3_reset(st);
    }
    sqlite3_finalize(st);
    sqlite3_close(h);
}

static void db_path(const tu_server *s, char *buf, size_t n) { snprintf(buf, n, "%s/shoal.db", s->dir); }

/* Restarts shoald on its file; the seconds until it answered. */
static double restart(tu_server *s, const char *extra)
{
    double t0 = tu_now_s();
    tu_start(s, 0, extra);
    return tu_now_s() - t0;
}

/* ---- killed ---------------------------------------------------------------------------- */

START_TEST(kill_during_a_burst_of_writes)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    burst *b = burst_start(&s);
    burst_wait(b, 30);
    usleep(2000000); /* well into the burst, at no particular write */
    tu_stop(&s, SIGKILL);
    double burst_s = tu_now_s() - b->t0;
    burst_stop(b);
    double took = restart(&s, "--demo ''");
    char path[128];
    db_path(&s, path, sizeof path);
    check_integrity(path);
    check_acks(path, b, b->n);
    /* and through the API: every acknowledged mission at its revision or later */
    for (int i = 0; i < b->n; i++) {
        char url[64];
        snprintf(url, sizeof url, "/api/missions/%lld", (long long)b->acks[i].id);
        json_t *m = tu_http_json(&s, "GET", url, NULL, 200);
        ck_assert(json_integer_value(json_object_get(m, "revision")) >= b->acks[i].revision);
        json_decref(m);
    }
    sqlite3 *h = open_ro(path);
    int64_t stored = count(h, "SELECT count(*) FROM mission_revisions", 0);
    sqlite3_close(h);
    fprintf(stderr,
            "crash burst: %d writes acknowledged in %.1f s before the kill (%d missions, %d revisions; %d writers), "
            "all %d found with their exact documents after the restart; %lld revisions stored (%lld committed, "
            "never answered); restart %.2f s\n",
            b->n, burst_s, b->missions, b->revisions, WRITERS, b->n, (long long)stored, (long long)(stored - b->n), took);
    /* the server takes writes again */
    json_decref(tu_http_json(&s, "POST", "/api/missions", b->acks[0].doc, 201));
    burst_free(b);
    tu_stop(&s, SIGTERM);
    check_integrity(path);
    tu_cleanup(&s);
}
END_TEST

START_TEST(kill_during_a_run)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    int64_t plan = tu_mission_and_plan(&s, "tests/data/mc-box.json", NULL);
    /* paced at 50× with 20 frames a second: telemetry and events stream into the store */
    int64_t run = tu_start_run(&s, plan, "{\"seed\": 7, \"time_scale\": 50, \"rate_hz\": 20}");
    tu_wait_state(&s, run, "running", 20);
    char path[128];
    db_path(&s, path, sizeof path);
    /* frames flow: the simulated clock moves and rows land in the file */
    double t0 = tu_now_s(), t_s = 0;
    int64_t tel = 0, ev = 0;
    while (tu_now_s() - t0 < 20 && (t_s < 60 || tel == 0 || ev == 0)) {
        usleep(100000);
        json_t *r = tu_run_state(&s, run);
        t_s = json_number_value(json_object_get(r, "t_s"));
        json_decref(r);
        sqlite3 *h = open_ro(path);
        tel = count(h, "SELECT count(*) FROM telemetry WHERE run_id = ?1", run);
        ev = count(h, "SELECT count(*) FROM events WHERE run_id = ?1", run);
        sqlite3_close(h);
    }
    ck_assert_msg(t_s >= 60 && tel > 0 && ev > 0, "no progress: t_s %g, %lld telemetry rows, %lld events", t_s,
                  (long long)tel, (long long)ev);
    tu_stop(&s, SIGKILL);
    double took = restart(&s, "--demo ''");
    check_integrity(path);
    json_t *r = tu_run_state(&s, run);
    ck_assert_str_eq(json_string_value(json_object_get(r, "state")), "interrupted");
    ck_assert_ptr_nonnull(json_string_value(json_object_get(r, "error")));
    json_decref(r);
    /* what the file held before the kill is all still there */
    sqlite3 *h = open_ro(path);
    int64_t tel2 = count(h, "SELECT count(*) FROM telemetry WHERE run_id = ?1", run),
            ev2 = count(h, "SELECT count(*) FROM events WHERE run_id = ?1", run);
    sqlite3_close(h);
    ck_assert(tel2 >= tel && ev2 >= ev);
    fprintf(stderr,
            "crash run: killed at t = %.0f s simulated with telemetry rows %lld, events %lld stored; after the "
            "restart (%.2f s) %lld and %lld, run interrupted\n",
            t_s, (long long)tel, (long long)ev, took, (long long)tel2, (long long)ev2);
    /* usable: a new run of the same plan flies */
    int64_t again = tu_start_run(&s, plan, "{\"seed\": 8, \"time_scale\": 50}");
    tu_wait_state(&s, again, "running", 20);
    char url[64];
    snprintf(url, sizeof url, "/api/runs/%lld/stop", (long long)again);
    json_decref(tu_http_json(&s, "POST", url, NULL, 200));
    tu_wait_state(&s, again, "stopped", 20);
    tu_stop(&s, SIGTERM);
    check_integrity(path);
    tu_cleanup(&s);
}
END_TEST

/* ---- `shoald backup` --------------------------------------------------------------------------- */

/* `$SHOALD_BIN backup ARGS`, stdout and stderr into *out (malloc'd): the exit status. */
static int run_backup(const char *args, char **out)
{
    const char *bin = getenv("SHOALD_BIN");
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "%s backup %s 2>&1", bin ? bin : "build/shoald", args);
    FILE *p = popen(cmd, "r");
    ck_assert_ptr_nonnull(p);
    char buf[4096];
    size_t n = fread(buf, 1, sizeof buf - 1, p);
    buf[n] = '\0';
    int st = pclose(p);
    *out = strdup(buf);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* ---- a full disk ------------------------------------------------------------------------ */

#define FULL_FS_BYTES (8L << 20)
#define FULL_LEFT_BYTES (128L << 10) /* what the filler leaves free */

/* The tmpfs, mounted by the parent process before the case and unmounted after it
 * whatever the case did (Check runs unchecked fixtures outside the test's fork). */
static char full_dir[64];
static int full_mounted;
static char full_why[160];

static void full_setup(void)
{
    snprintf(full_dir, sizeof full_dir, "/tmp/shoal-full-XXXXXX");
    if (!mkdtemp(full_dir)) {
        snprintf(full_why, sizeof full_why, "mkdtemp: %s", strerror(errno));
        return;
    }
    char opt[32];
    snprintf(opt, sizeof opt, "size=%ld", FULL_FS_BYTES);
    if (mount("tmpfs", full_dir, "tmpfs", MS_NOSUID | MS_NODEV, opt) == 0)
        full_mounted = 1;
    else
        snprintf(full_why, sizeof full_why, "cannot mount a tmpfs (%s; the case needs root or CAP_SYS_ADMIN)",
                 strerror(errno));
}

static void full_teardown(void)
{
    if (full_mounted && umount2(full_dir, MNT_DETACH) != 0)
        fprintf(stderr, "crash: umount %s: %s\n", full_dir, strerror(errno));
    full_mounted = 0;
    if (full_dir[0])
        rmdir(full_dir);
}

/* A filler file taking all but `left` bytes of the filesystem at dir. */
static void fill(const char *path, const char *dir, long left)
{
    struct statvfs v;
    ck_assert_int_eq(statvfs(dir, &v), 0);
    long avail = (long)(v.f_bavail * v.f_frsize), want = avail - left;
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    ck_assert(fd >= 0);
    static char chunk[1 << 16];
    memset(chunk, 0x5a, sizeof chunk);
    for (long done = 0; done < want;) {
        size_t n = (size_t)(want - done < (long)sizeof chunk ? want - done : (long)sizeof chunk);
        ssize_t w = write(fd, chunk, n);
        ck_assert_msg(w > 0, "filler: %s", strerror(errno));
        done += w;
    }
    close(fd);
}

/* An answer of a write on the full disk: 2xx, or 507 with a JSON error on field "db". */
static int full_answer(int status, const char *body)
{
    if (status / 100 == 2)
        return 1;
    ck_assert_msg(status == 507, "on a full disk: status %d: %.300s", status, body ? body : "");
    json_t *j = json_loads(body, 0, NULL);
    ck_assert_msg(j != NULL, "507 body not JSON: %.200s", body);
    json_t *err = json_object_get(j, "error");
    ck_assert_str_eq(json_string_value(json_object_get(err, "field")), "db");
    ck_assert_str_eq(json_string_value(json_object_get(err, "code")), "ERANGE");
    ck_assert(strstr(json_string_value(json_object_get(err, "message")), "full"));
    json_decref(j);
    return 0;
}

START_TEST(full_disk_gives_507_and_no_damage)
{
    if (!full_mounted) {
        fprintf(stderr, "crash: full-disk case SKIPPED: %s\n", full_why);
        return;
    }
    tu_server s;
    char extra[192], path[128], filler[128];
    snprintf(path, sizeof path, "%s/shoal.db", full_dir);
    snprintf(filler, sizeof filler, "%s/filler", full_dir);
    snprintf(extra, sizeof extra, "--demo '' --db %s", path);
    tu_start(&s, 1, extra);
    burst *b = burst_new(&s); /* the writes are this thread's own */
    fill(filler, full_dir, FULL_LEFT_BYTES);
    int ok = 0, full = 0, first_full = -1;
    int64_t last_id = 0;
    /* missions until the answers have been 507 five times running */
    for (int k = 0, run = 0; k < 2000 && run < 5; k++) {
        char name[64], *out = NULL;
        snprintf(name, sizeof name, "full disk mission %d", k);
        char *doc = make_doc(b->base, name);
        int status = tu_http(&s, "POST", "/api/missions", "application/json", doc, strlen(doc), NULL, &out);
        if (full_answer(status, out)) {
            json_t *j = json_loads(out, 0, NULL);
            last_id = json_integer_value(json_object_get(j, "id"));
            json_decref(j);
            record(b, last_id, 1, doc);
            ok++;
            run = 0;
        } else {
            free(doc);
            full++;
            run++;
            if (first_full < 0)
                first_full = k;
        }
        free(out);
    }
    ck_assert_msg(full >= 5, "the disk never filled (%d writes stored)", ok);
    /* a revision is refused the same way; reads go on */
    char url[64], *out = NULL;
    snprintf(url, sizeof url, "/api/missions/%lld", (long long)last_id);
    char *doc = make_doc(b->base, "full disk revision");
    int status = tu_http(&s, "PUT", url, "application/json", doc, strlen(doc), "If-Match: 1\r\n", &out);
    if (full_answer(status, out))
        record(b, last_id, 2, doc);
    else
        free(doc);
    free(out);
    json_decref(tu_http_json(&s, "GET", "/api/health", NULL, 200));
    json_decref(tu_http_json(&s, "GET", url, NULL, 200));
    /* killed and restarted on the still full disk: it comes up and serves the same */
    tu_stop(&s, SIGKILL);
    double took = restart(&s, extra);
    json_t *list = tu_http_json(&s, "GET", "/api/missions", NULL, 200);
    ck_assert_int_eq(json_integer_value(json_object_get(list, "total")), ok);
    json_decref(list);
    doc = make_doc(b->base, "full disk after the restart");
    status = tu_http(&s, "POST", "/api/missions", "application/json", doc, strlen(doc), NULL, &out);
    ck_assert_int_eq(full_answer(status, out), 0);
    json_t *j = json_loads(out, 0, NULL);
    char msg[256];
    snprintf(msg, sizeof msg, "%s", json_string_value(json_object_get(json_object_get(j, "error"), "message")));
    json_decref(j);
    free(out);
    free(doc);
    /* a backup onto the full disk fails cleanly and leaves nothing behind */
    char args[400], copy[160];
    snprintf(copy, sizeof copy, "%s/backup.db", full_dir);
    snprintf(args, sizeof args, "--db %s %s", path, copy);
    ck_assert_int_eq(run_backup(args, &out), 1);
    ck_assert_msg(strstr(out, "out:") && strstr(out, "full"), "%s", out);
    free(out);
    ck_assert_int_ne(access(copy, F_OK), 0);
    snprintf(copy, sizeof copy, "%s/backup.db.tmp", full_dir);
    ck_assert_int_ne(access(copy, F_OK), 0);
    /* space again: writes succeed at once */
    ck_assert_int_eq(unlink(filler), 0);
    for (int k = 0; k < 3; k++) {
        char name[64];
        snprintf(name, sizeof name, "after the full disk %d", k);
        doc = make_doc(b->base, name);
        j = tu_http_json(&s, "POST", "/api/missions", doc, 201);
        record(b, json_integer_value(json_object_get(j, "id")), 1, doc);
        json_decref(j);
    }
    tu_stop(&s, SIGTERM);
    check_integrity(path);
    check_acks(path, b, b->n);
    fprintf(stderr,
            "crash full disk: %ld KiB left free, %d missions stored, then %d answers 507 (the first at write %d), "
            "reads answered; killed and restarted on the full disk in %.2f s, still 507 (\"%s\"); after freeing "
            "space 3 of 3 stored, integrity ok, %d acknowledged writes all present\n",
            FULL_LEFT_BYTES >> 10, ok, full, first_full + 1, took, msg, b->n);
    burst_free(b);
    tu_cleanup(&s);
}
END_TEST

/* ---- online backup while writing, and a restore ------------------------------------------------ */

START_TEST(backup_while_writing_and_restore)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    burst *b = burst_start(&s);
    burst_wait(b, 40);
    int before = acked(b); /* all of these were committed before the backup began */
    char path[128], copy[160], args[400], *out = NULL;
    db_path(&s, path, sizeof path);
    snprintf(copy, sizeof copy, "%s/backup.db", s.dir);
    snprintf(args, sizeof args, "--db %s %s", path, copy);
    double t0 = tu_now_s();
    int rc = run_backup(args, &out);
    double took = tu_now_s() - t0;
    int during = acked(b) - before;
    burst_stop(b);
    ck_assert_msg(rc == 0, "shoald backup: %d: %s", rc, out);
    ck_assert_msg(strstr(out, "integrity ok"), "%s", out);
    free(out);
    struct stat st;
    ck_assert_int_eq(stat(copy, &st), 0);
    char tmp[200];
    snprintf(tmp, sizeof tmp, "%s.tmp", copy);
    ck_assert_int_ne(access(tmp, F_OK), 0);
    snprintf(tmp, sizeof tmp, "%s-wal", copy);
    ck_assert_int_ne(access(tmp, F_OK), 0); /* one self-contained file */
    check_integrity(copy);
    /* restore: the copy put in place of a second server's database */
    tu_server r;
    tu_server_init(&r);
    char restored[128], cmd[400];
    db_path(&r, restored, sizeof restored);
    snprintf(cmd, sizeof cmd, "cp %s %s", copy, restored);
    ck_assert_int_eq(system(cmd), 0);
    tu_start(&r, 0, "--demo ''");
    check_acks(restored, b, before);
    json_t *list = tu_http_json(&r, "GET", "/api/missions", NULL, 200);
    int64_t total = json_integer_value(json_object_get(list, "total"));
    json_decref(list);
    json_decref(tu_http_json(&r, "POST", "/api/missions", b->acks[0].doc, 201));
    fprintf(stderr,
            "crash backup: %lld bytes copied in %.2f s (the command, start to exit) while %d more writes were "
            "acknowledged; the restored copy holds all %d writes acknowledged before it began (%lld missions)\n",
            (long long)st.st_size, took, during, before, (long long)total);
    tu_stop(&r, SIGTERM);
    tu_cleanup(&r);
    /* refusals: no such database, the database itself as the target, no target */
    snprintf(args, sizeof args, "--db %s/nosuch.db %s", s.dir, copy);
    ck_assert_int_eq(run_backup(args, &out), 1);
    ck_assert_msg(strstr(out, "db:") && strstr(out, "nosuch.db"), "%s", out);
    free(out);
    snprintf(args, sizeof args, "--db %s %s", path, path);
    ck_assert_int_eq(run_backup(args, &out), 1);
    ck_assert_msg(strstr(out, "the database itself"), "%s", out);
    free(out);
    ck_assert_int_eq(run_backup("--db x", &out), 2);
    ck_assert_msg(strstr(out, "usage"), "%s", out);
    free(out);
    burst_free(b);
    tu_stop(&s, SIGTERM);
    check_integrity(path);
    tu_cleanup(&s);
}
END_TEST

Suite *suite_crash(void)
{
    Suite *s = suite_create("crash");
    TCase *kill_tc = tcase_create("kill");
    tcase_set_timeout(kill_tc, 120);
    tcase_add_test(kill_tc, kill_during_a_burst_of_writes);
    tcase_add_test(kill_tc, kill_during_a_run);
    suite_add_tcase(s, kill_tc);
    TCase *full_tc = tcase_create("full");
    tcase_set_timeout(full_tc, 120);
    tcase_add_unchecked_fixture(full_tc, full_setup, full_teardown);
    tcase_add_test(full_tc, full_disk_gives_507_and_no_damage);
    suite_add_tcase(s, full_tc);
    TCase *backup_tc = tcase_create("backup");
    tcase_set_timeout(backup_tc, 120);
    tcase_add_test(backup_tc, backup_while_writing_and_restore);
    suite_add_tcase(s, backup_tc);
    return s;
}
