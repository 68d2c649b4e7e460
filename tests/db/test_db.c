/* SPDX-License-Identifier: MIT
 * test_db.c — the SQLite store on real files in a mkdtemp directory: migrations applied
 * once and recorded, a newer schema and malformed, gapped or failing migrations refused
 * (a failing one rolled back); missions with revisions and if_revision conflicts; the
 * delete cascade and its refusal while a run is active; plans and runs with their state
 * machine; runs left running marked interrupted on reopen; 10,000 batched events and
 * telemetry rows present, ordered and queried by range and vehicle after db_flush and
 * after reopen, the background flush, dropped rows; relays; four writer threads on two
 * handles of one file with no busy errors; every error names its field. */
#include <dirent.h>
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "../../db/db.h"
#include "../test_util.h"

#define DOC "{\"areas\": [], \"fleet\": {\"vehicles\": 2}}"
#define DOC2 "{\"areas\": [], \"fleet\": {\"vehicles\": 3}}"

/* ---- fixture: a temporary directory with the database file ---------------------------- */

typedef struct fx {
    char dir[64];
    char path[128];
    db *d;
} fx;

/* Removes path and, when it is a directory, everything below it. */
static void rm_tree(const char *path)
{
    DIR *dh = opendir(path);
    struct dirent *de;
    while (dh && (de = readdir(dh))) {
        if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0)
            continue;
        char sub[512];
        snprintf(sub, sizeof sub, "%s/%s", path, de->d_name);
        rm_tree(sub);
    }
    if (dh)
        closedir(dh);
    remove(path);
}

static void fx_init(fx *f)
{
    snprintf(f->dir, sizeof f->dir, "/tmp/shoal-db-XXXXXX");
    ck_assert_ptr_nonnull(mkdtemp(f->dir));
    snprintf(f->path, sizeof f->path, "%s/shoal.db", f->dir);
    f->d = NULL;
}

static void fx_open(fx *f, const char *migrations)
{
    shl_err e;
    shl_err_clear(&e);
    f->d = db_open(f->path, migrations, &e);
    ck_assert_msg(f->d != NULL, "db_open: %s: %s", e.field, e.msg);
}

static void fx_close(fx *f)
{
    db_close(f->d);
    f->d = NULL;
}

static void fx_free(fx *f)
{
    fx_close(f);
    rm_tree(f->dir);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void write_file(const char *dir, const char *name, const char *text)
{
    char path[256];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
}

/* A fresh migrations directory under f->dir holding a copy of migrations/0001_init.sql. */
#define SHIPPED 4 /* migrations/NNNN_*.sql */

static void migrations_copy(const fx *f, const char *sub, char *out, size_t cap)
{
    snprintf(out, cap, "%s/%s", f->dir, sub);
    ck_assert_int_eq(mkdir(out, 0700), 0);
    /* the shipped ones (SHIPPED of them), so a test's own come after them */
    const char *const shipped[SHIPPED] = {"0001_init.sql", "0002_tokens.sql", "0003_run_gaps.sql", "0004_rehearsals.sql"};
    for (int i = 0; i < SHIPPED; i++) {
        char src[64];
        snprintf(src, sizeof src, "migrations/%s", shipped[i]);
        char *text = tu_read_file(src, NULL);
        ck_assert_ptr_nonnull(text);
        write_file(out, shipped[i], text);
        free(text);
    }
}

/* The first column of sql's first row, read with a connection of the test's own. */
static int64_t scalar(const char *path, const char *sql)
{
    sqlite3 *h = NULL;
    ck_assert_int_eq(sqlite3_open_v2(path, &h, SQLITE_OPEN_READONLY, NULL), SQLITE_OK);
    sqlite3_stmt *st = NULL;
    ck_assert_msg(sqlite3_prepare_v2(h, sql, -1, &st, NULL) == SQLITE_OK, "%s: %s", sql, sqlite3_errmsg(h));
    ck_assert_int_eq(sqlite3_step(st), SQLITE_ROW);
    int64_t v = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(h);
    return v;
}

static void expect_err(shl_code got, const shl_err *e, shl_code want, const char *field, const char *what)
{
    ck_assert_msg(got == want, "%s: got %s (%s: %s), want %s", what, shl_code_name(got), e->field, e->msg,
                  shl_code_name(want));
    ck_assert_msg(strcmp(e->field, field) == 0, "%s: field \"%s\" (%s), want \"%s\"", what, e->field, e->msg, field);
    ck_assert_msg(e->msg[0] != '\0', "%s: no message", what);
}

/* db_open must fail naming field. */
static void expect_open_fails(const char *path, const char *migrations, shl_code want, const char *field,
                              const char *in_msg)
{
    shl_err e;
    shl_err_clear(&e);
    db *d = db_open(path, migrations, &e);
    ck_assert_msg(d == NULL, "db_open(%s, %s) succeeded", path, migrations);
    expect_err(want, &e, want, field, migrations);
    ck_assert_msg(!in_msg || strstr(e.msg, in_msg), "message \"%s\" lacks \"%s\"", e.msg, in_msg);
}

/* Parses a JSON text result and frees it. */
static json_t *take_json(char *text)
{
    ck_assert_ptr_nonnull(text);
    json_error_t je;
    json_t *j = json_loads(text, 0, &je);
    ck_assert_msg(j != NULL, "bad JSON %s: %s", text, je.text);
    free(text);
    return j;
}

static int64_t item_int(const json_t *arr, size_t i, const char *key)
{
    return json_integer_value(json_object_get(json_array_get(arr, i), key));
}

static double item_real(const json_t *arr, size_t i, const char *key)
{
    return json_number_value(json_object_get(json_array_get(arr, i), key));
}

/* A mission with one plan and one run of it, moved through running to state. */
static int64_t make_run(db *d, const char *state, int64_t *mission)
{
    shl_err e;
    int64_t m, p, r;
    ck_assert_int_eq(db_mission_create(d, "box", DOC, &m, &e), SHL_OK);
    ck_assert_int_eq(db_plan_create(d, m, 0, "{\"vehicles\": 2}", "{\"legs\": []}", &p, &e), SHL_OK);
    ck_assert_int_eq(db_run_create(d, p, 7, 1.0, 10.0, NULL, &r, &e), SHL_OK);
    if (strcmp(state, "queued") != 0) {
        ck_assert_int_eq(db_run_set_state(d, r, "running", NULL, NULL, &e), SHL_OK);
        if (strcmp(state, "running") != 0)
            ck_assert_msg(db_run_set_state(d, r, state, NULL, NULL, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    }
    if (mission)
        *mission = m;
    return r;
}

/* A fixture opened on the shipped migrations with one running run (its id). */
static int64_t fx_with_run(fx *f)
{
    fx_init(f);
    fx_open(f, "migrations");
    return make_run(f->d, "running", NULL);
}

/* ---- migrations ------------------------------------------------------------------------- */

START_TEST(migrations_applied_once_and_recorded)
{
    fx f;
    fx_init(&f);
    fx_open(&f, "migrations");
    ck_assert_int_eq(db_runs_interrupted_at_open(f.d), 0);
    fx_close(&f);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM schema_version"), SHIPPED);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM schema_version WHERE version = 1 AND name = 'init' "
                                    "AND applied_at LIKE '____-__-__T__:__:__.___Z'"),
                     1);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name IN "
                                    "('missions', 'mission_revisions', 'plans', 'runs', 'events', 'telemetry', "
                                    "'contacts', 'relays')"),
                     8);
    int64_t applied = scalar(f.path, "SELECT unixepoch(applied_at) * 1000 + CAST(substr(applied_at, 21, 3) AS INTEGER) "
                                     "FROM schema_version WHERE version = 1");
    /* reopening applies nothing again */
    fx_open(&f, "migrations");
    fx_close(&f);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM schema_version"), SHIPPED);
    ck_assert_int_eq(scalar(f.path, "SELECT unixepoch(applied_at) * 1000 + CAST(substr(applied_at, 21, 3) AS INTEGER) "
                                    "FROM schema_version WHERE version = 1"),
                     applied);
    /* a later migration is applied on the next open, after the ones already there */
    char mig[128];
    migrations_copy(&f, "m2", mig, sizeof mig);
    write_file(mig, "0005_extra.sql", "CREATE TABLE extra (a INTEGER);");
    write_file(mig, "README.md", "not a migration: ignored");
    fx_open(&f, mig);
    fx_close(&f);
    ck_assert_int_eq(scalar(f.path, "SELECT max(version) FROM schema_version"), SHIPPED + 1);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM schema_version"), SHIPPED + 1);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM sqlite_master WHERE name = 'extra'"), 1);
    /* the recipe's settings that live in the file */
    ck_assert_int_eq(scalar(f.path, "SELECT journal_mode = 'wal' FROM pragma_journal_mode"), 1);
    fx_free(&f);
}
END_TEST

START_TEST(newer_schema_refused)
{
    fx f;
    fx_init(&f);
    char mig[128];
    migrations_copy(&f, "m2", mig, sizeof mig);
    write_file(mig, "0005_extra.sql", "CREATE TABLE extra (a INTEGER);");
    fx_open(&f, mig);
    fx_close(&f);
    expect_open_fails(f.path, "migrations", SHL_ESTATE, "schema_version", "newer");
    /* the same number under another name is not the same migration */
    char other[128];
    migrations_copy(&f, "m3", other, sizeof other);
    write_file(other, "0005_other.sql", "CREATE TABLE other (a INTEGER);");
    expect_open_fails(f.path, other, SHL_ESTATE, "0005_other.sql", "0005_extra.sql");
    fx_free(&f);
}
END_TEST

START_TEST(bad_migrations_refused_and_rolled_back)
{
    fx f;
    fx_init(&f);
    fx_open(&f, "migrations");
    int64_t m;
    shl_err e;
    ck_assert_int_eq(db_mission_create(f.d, "kept", DOC, &m, &e), SHL_OK);
    fx_close(&f);

    /* SQL that fails half-way: nothing of it stays */
    char bad[128];
    migrations_copy(&f, "bad", bad, sizeof bad);
    write_file(bad, "0005_bad.sql",
               "CREATE TABLE half (a INTEGER);\nINSERT INTO half VALUES (1);\nDELETE FROM missions;\n"
               "CREATE TABLE oops (;");
    expect_open_fails(f.path, bad, SHL_EINVAL, "0005_bad.sql", "syntax error");
    ck_assert_int_eq(scalar(f.path, "SELECT max(version) FROM schema_version"), SHIPPED);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM sqlite_master WHERE name = 'half'"), 0);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM missions"), 1);
    /* a migration that commits on its own is refused too */
    char commits[128];
    migrations_copy(&f, "commits", commits, sizeof commits);
    write_file(commits, "0005_commits.sql", "COMMIT; CREATE TABLE loose (a INTEGER);");
    expect_open_fails(f.path, commits, SHL_EINVAL, "0005_commits.sql", NULL);
    ck_assert_int_eq(scalar(f.path, "SELECT max(version) FROM schema_version"), SHIPPED);

    /* names and numbering */
    char gap[128], dup[128], name[128], zero[128];
    migrations_copy(&f, "gap", gap, sizeof gap);
    write_file(gap, "0006_skips.sql", "SELECT 1;");
    expect_open_fails(f.path, gap, SHL_EINVAL, "0006_skips.sql", "gap");
    migrations_copy(&f, "dup", dup, sizeof dup);
    write_file(dup, "0001_again.sql", "SELECT 1;");
    expect_open_fails(f.path, dup, SHL_EINVAL, "0001_init.sql", "second");
    migrations_copy(&f, "name", name, sizeof name);
    write_file(name, "02_short.sql", "SELECT 1;");
    expect_open_fails(f.path, name, SHL_EINVAL, "02_short.sql", "NNNN_name.sql");
    migrations_copy(&f, "zero", zero, sizeof zero);
    write_file(zero, "0000_zero.sql", "SELECT 1;");
    expect_open_fails(f.path, zero, SHL_EINVAL, "0000_zero.sql", NULL);
    char nosuch[160];
    snprintf(nosuch, sizeof nosuch, "%s/nosuch", f.dir);
    expect_open_fails(f.path, nosuch, SHL_ENOTFOUND, "migrations_dir", NULL);

    /* the database is as it was */
    fx_open(&f, "migrations");
    db_mission got;
    ck_assert_int_eq(db_mission_get(f.d, m, &got, &e), SHL_OK);
    ck_assert_str_eq(got.name, "kept");
    db_mission_free(&got);
    fx_free(&f);
}
END_TEST

/* ---- missions, plans, runs --------------------------------------------------------------- */

START_TEST(missions_with_revisions)
{
    fx f;
    fx_init(&f);
    fx_open(&f, "migrations");
    shl_err e;
    int64_t a, b, rev;
    ck_assert_int_eq(db_mission_create(f.d, "alpha", DOC, &a, &e), SHL_OK);
    ck_assert_int_eq(db_mission_create(f.d, "bravo", DOC, &b, &e), SHL_OK);
    ck_assert(b > a);
    db_mission m;
    ck_assert_int_eq(db_mission_get(f.d, a, &m, &e), SHL_OK);
    ck_assert_int_eq(m.id, a);
    ck_assert_int_eq(m.revision, 1);
    ck_assert_str_eq(m.name, "alpha");
    ck_assert_str_eq(m.document, DOC);
    ck_assert_int_eq((int)strlen(m.created_at), 24);
    ck_assert_str_eq(m.created_at, m.updated_at);
    db_mission_free(&m);

    /* a new document at the expected revision, then a rename at any */
    ck_assert_int_eq(db_mission_update(f.d, a, NULL, DOC2, 1, &rev, &e), SHL_OK);
    ck_assert_int_eq(rev, 2);
    ck_assert_int_eq(db_mission_update(f.d, a, "alpha-2", NULL, 0, &rev, &e), SHL_OK);
    ck_assert_int_eq(rev, 3);
    /* a stale if_revision changes nothing */
    expect_err(db_mission_update(f.d, a, "lost", DOC, 2, &rev, &e), &e, SHL_ESTATE, "revision", "stale update");
    ck_assert_ptr_nonnull(strstr(e.msg, "revision 3"));
    ck_assert_int_eq(db_mission_get(f.d, a, &m, &e), SHL_OK);
    ck_assert_int_eq(m.revision, 3);
    ck_assert_str_eq(m.name, "alpha-2");
    ck_assert_str_eq(m.document, DOC2); /* the rename kept revision 2's document */
    ck_assert(strcmp(m.updated_at, m.created_at) >= 0);
    db_mission_free(&m);
    char *doc;
    ck_assert_int_eq(db_mission_revision(f.d, a, 1, &doc, &e), SHL_OK);
    ck_assert_str_eq(doc, DOC);
    free(doc);
    ck_assert_int_eq(db_mission_revision(f.d, a, 3, &doc, &e), SHL_OK);
    ck_assert_str_eq(doc, DOC2);
    free(doc);
    expect_err(db_mission_revision(f.d, a, 4, &doc, &e), &e, SHL_ENOTFOUND, "revision", "revision 4");
    expect_err(db_mission_revision(f.d, 999, 1, &doc, &e), &e, SHL_ENOTFOUND, "id", "mission 999");

    /* the list: newest first, paged, with the total */
    char *text;
    int64_t total = 0;
    ck_assert_int_eq(db_mission_list(f.d, 0, 10, &text, &total, &e), SHL_OK);
    json_t *list = take_json(text);
    ck_assert_int_eq(total, 2);
    ck_assert_int_eq(json_array_size(list), 2);
    ck_assert_int_eq(item_int(list, 0, "id"), b);
    ck_assert_int_eq(item_int(list, 1, "id"), a);
    ck_assert_int_eq(item_int(list, 1, "revision"), 3);
    ck_assert_str_eq(json_string_value(json_object_get(json_array_get(list, 1), "name")), "alpha-2");
    ck_assert_int_eq(json_object_size(json_array_get(list, 0)), 5);
    json_decref(list);
    ck_assert_int_eq(db_mission_list(f.d, 1, 0 /* clamped to 1 */, &text, &total, &e), SHL_OK);
    list = take_json(text);
    ck_assert_int_eq(json_array_size(list), 1);
    ck_assert_int_eq(item_int(list, 0, "id"), a);
    json_decref(list);
    ck_assert_int_eq(db_mission_list(f.d, 5, 1000000, &text, NULL, &e), SHL_OK);
    ck_assert_str_eq(text, "[]");
    free(text);

    ck_assert_int_eq(db_mission_delete(f.d, b, &e), SHL_OK);
    expect_err(db_mission_get(f.d, b, &m, &e), &e, SHL_ENOTFOUND, "id", "deleted mission");
    expect_err(db_mission_delete(f.d, b, &e), &e, SHL_ENOTFOUND, "id", "deleted twice");
    /* ids are not reused */
    int64_t c;
    ck_assert_int_eq(db_mission_create(f.d, "charlie", DOC, &c, &e), SHL_OK);
    ck_assert(c > b);
    fx_free(&f);
}
END_TEST

START_TEST(delete_cascades_and_waits_for_runs)
{
    fx f;
    fx_init(&f);
    fx_open(&f, "migrations");
    shl_err e;
    int64_t m, rev;
    int64_t r = make_run(f.d, "queued", &m);
    ck_assert_int_eq(db_mission_update(f.d, m, NULL, DOC2, 0, &rev, &e), SHL_OK);
    db_run run;
    ck_assert_int_eq(db_run_get(f.d, r, &run, &e), SHL_OK);
    int64_t p = run.plan_id;
    db_run_free(&run);
    int64_t p2;
    ck_assert_int_eq(db_plan_create(f.d, m, 2, "{}", "{}", &p2, &e), SHL_OK);
    for (int i = 0; i < 50; i++) {
        ck_assert_int_eq(db_batch_event(f.d, r, i, i, "tick", 0, NULL, &e), SHL_OK);
        ck_assert_int_eq(db_batch_telemetry(f.d, r, NULL, i, i % 2, "{\"x\": 1}", &e), SHL_OK);
        ck_assert_int_eq(db_batch_contact(f.d, r, i, 1, 10.5, 59.25, "mine", i % 2, &e), SHL_OK);
    }
    ck_assert_int_eq(db_flush(f.d, &e), SHL_OK);
    /* refused while the run is queued; nothing goes */
    expect_err(db_mission_delete(f.d, m, &e), &e, SHL_ESTATE, "id", "active run");
    ck_assert_ptr_nonnull(strstr(e.msg, "run"));
    ck_assert_int_eq(db_run_set_state(f.d, r, "stopped", NULL, NULL, &e), SHL_OK);
    /* rows still queued when the mission goes are committed first, then cascade */
    ck_assert_int_eq(db_batch_event(f.d, r, 50, 50, "tick", 0, NULL, &e), SHL_OK);
    ck_assert_int_eq(db_mission_delete(f.d, m, &e), SHL_OK);
    ck_assert_int_eq(db_flush(f.d, &e), SHL_OK);
    db_plan plan;
    expect_err(db_plan_get(f.d, p, &plan, &e), &e, SHL_ENOTFOUND, "id", "plan of a deleted mission");
    expect_err(db_plan_get(f.d, p2, &plan, &e), &e, SHL_ENOTFOUND, "id", "plan of revision 2");
    expect_err(db_run_get(f.d, r, &run, &e), &e, SHL_ENOTFOUND, "id", "run of a deleted mission");
    char *text;
    expect_err(db_events_json(f.d, r, -1, 10, &text, &e), &e, SHL_ENOTFOUND, "run_id", "events of a deleted run");
    fx_close(&f);
    const char *tables[] = {"missions", "mission_revisions", "plans", "runs", "events", "telemetry", "contacts"};
    for (size_t i = 0; i < sizeof tables / sizeof *tables; i++) {
        char sql[96];
        snprintf(sql, sizeof sql, "SELECT count(*) FROM %s", tables[i]);
        ck_assert_msg(scalar(f.path, sql) == 0, "%s not empty", tables[i]);
    }
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM pragma_foreign_key_check"), 0);
    fx_free(&f);
}
END_TEST

START_TEST(plans_and_runs)
{
    fx f;
    fx_init(&f);
    fx_open(&f, "migrations");
    shl_err e;
    int64_t m, p1, p2, rev;
    ck_assert_int_eq(db_mission_create(f.d, "box", DOC, &m, &e), SHL_OK);
    ck_assert_int_eq(db_plan_create(f.d, m, 1, "{\"pod\": 0.9}", "{\"legs\": [1, 2]}", &p1, &e), SHL_OK);
    ck_assert_int_eq(db_mission_update(f.d, m, NULL, DOC2, 1, &rev, &e), SHL_OK);
    ck_assert_int_eq(db_plan_create(f.d, m, 0, "{\"pod\": 0.95}", "{\"legs\": [3]}", &p2, &e), SHL_OK);
    db_plan p;
    ck_assert_int_eq(db_plan_get(f.d, p2, &p, &e), SHL_OK);
    ck_assert_int_eq(p.mission_id, m);
    ck_assert_int_eq(p.mission_revision, 2);
    ck_assert_str_eq(p.summary, "{\"pod\": 0.95}");
    ck_assert_str_eq(p.plan, "{\"legs\": [3]}");
    db_plan_free(&p);
    char *text;
    int64_t total;
    ck_assert_int_eq(db_plan_list_for_mission(f.d, m, 0, 10, &text, &total, &e), SHL_OK);
    json_t *list = take_json(text);
    ck_assert_int_eq(total, 2);
    ck_assert_int_eq(item_int(list, 0, "id"), p2);
    ck_assert_int_eq(item_int(list, 1, "mission_revision"), 1);
    ck_assert(fabs(json_real_value(json_object_get(json_object_get(json_array_get(list, 1), "summary"), "pod")) - 0.9) <
              1e-12);
    json_decref(list);

    int64_t r;
    ck_assert_int_eq(db_run_create(f.d, p1, UINT64_C(9007199254740993), 0, 5, "[{\"lose\": 1, \"at_s\": 60}]", &r, &e),
                     SHL_OK);
    db_run run;
    ck_assert_int_eq(db_run_get(f.d, r, &run, &e), SHL_OK);
    ck_assert_str_eq(run.state, "queued");
    ck_assert(run.seed == UINT64_C(9007199254740993));
    ck_assert_int_eq(run.mission_id, m);
    ck_assert(run.time_scale == 0 && run.rate_hz == 5);
    ck_assert_str_eq(run.faults, "[{\"lose\": 1, \"at_s\": 60}]");
    ck_assert_str_eq(run.started_at, "");
    ck_assert_ptr_null(run.summary);
    db_run_free(&run);

    ck_assert_int_eq(db_run_set_state(f.d, r, "running", NULL, NULL, &e), SHL_OK);
    ck_assert_int_eq(db_run_get(f.d, r, &run, &e), SHL_OK);
    char started[DB_TS];
    snprintf(started, sizeof started, "%s", run.started_at);
    ck_assert_int_eq((int)strlen(started), 24);
    ck_assert_str_eq(run.ended_at, "");
    db_run_free(&run);
    ck_assert_int_eq(db_run_set_state(f.d, r, "paused", "{\"t_s\": 10}", NULL, &e), SHL_OK);
    usleep(2000);
    ck_assert_int_eq(db_run_set_state(f.d, r, "running", NULL, NULL, &e), SHL_OK);
    ck_assert_int_eq(db_run_set_state(f.d, r, "running", "{\"t_s\": 20}", NULL, &e), SHL_OK);
    ck_assert_int_eq(db_run_set_state(f.d, r, "finished", "{\"t_s\": 30, \"found\": 2}", NULL, &e), SHL_OK);
    ck_assert_int_eq(db_run_get(f.d, r, &run, &e), SHL_OK);
    ck_assert_str_eq(run.state, "finished");
    ck_assert_str_eq(run.started_at, started); /* the first entry into running */
    ck_assert_int_eq((int)strlen(run.ended_at), 24);
    ck_assert_str_eq(run.summary, "{\"t_s\": 30, \"found\": 2}");
    db_run_free(&run);
    expect_err(db_run_set_state(f.d, r, "running", NULL, NULL, &e), &e, SHL_ESTATE, "state", "finished → running");
    expect_err(db_run_set_state(f.d, r, "finished", NULL, NULL, &e), &e, SHL_ESTATE, "state", "finished → finished");

    int64_t r2;
    ck_assert_int_eq(db_run_create(f.d, p2, 1, 10, 1, NULL, &r2, &e), SHL_OK);
    expect_err(db_run_set_state(f.d, r2, "finished", NULL, NULL, &e), &e, SHL_ESTATE, "state", "queued → finished");
    expect_err(db_run_set_state(f.d, r2, "paused", NULL, NULL, &e), &e, SHL_ESTATE, "state", "queued → paused");
    ck_assert_int_eq(db_run_set_state(f.d, r2, "failed", NULL, "vehicle 2 lost", &e), SHL_OK);
    ck_assert_int_eq(db_run_list(f.d, 0, 10, &text, &total, &e), SHL_OK);
    list = take_json(text);
    ck_assert_int_eq(total, 2);
    ck_assert_int_eq(item_int(list, 0, "id"), r2);
    ck_assert_str_eq(json_string_value(json_object_get(json_array_get(list, 0), "state")), "failed");
    ck_assert_str_eq(json_string_value(json_object_get(json_array_get(list, 0), "error")), "vehicle 2 lost");
    ck_assert(json_is_null(json_object_get(json_array_get(list, 0), "started_at")));
    ck_assert_int_eq(item_int(list, 1, "seed"), INT64_C(9007199254740993));
    ck_assert(item_real(list, 1, "rate_hz") == 5);
    json_decref(list);
    fx_free(&f);
}
END_TEST

START_TEST(runs_left_running_are_interrupted)
{
    fx f;
    fx_init(&f);
    fx_open(&f, "migrations");
    int64_t running = make_run(f.d, "running", NULL);
    int64_t paused = make_run(f.d, "paused", NULL);
    int64_t queued = make_run(f.d, "queued", NULL);
    int64_t finished = make_run(f.d, "finished", NULL);
    shl_err e;
    ck_assert_int_eq(db_run_set_state(f.d, running, "running", NULL, "left as it was", &e), SHL_OK);
    fx_close(&f);
    fx_open(&f, "migrations");
    ck_assert_int_eq(db_runs_interrupted_at_open(f.d), 2);
    db_run r;
    const int64_t ids[] = {running, paused, queued, finished};
    const char *want[] = {"interrupted", "interrupted", "queued", "finished"};
    for (int i = 0; i < 4; i++) {
        ck_assert_int_eq(db_run_get(f.d, ids[i], &r, &e), SHL_OK);
        ck_assert_str_eq(r.state, want[i]);
        if (i < 2) {
            ck_assert_int_eq((int)strlen(r.ended_at), 24);
            ck_assert_int_eq((int)strlen(r.started_at), 24);
            ck_assert_str_eq(r.error, i == 0 ? "left as it was" : "the server restarted during the run");
        }
        db_run_free(&r);
    }
    expect_err(db_run_set_state(f.d, running, "running", NULL, NULL, &e), &e, SHL_ESTATE, "state", "interrupted");
    fx_close(&f);
    fx_open(&f, "migrations");
    ck_assert_int_eq(db_runs_interrupted_at_open(f.d), 0);
    fx_free(&f);
}
END_TEST

/* ---- batched rows ------------------------------------------------------------------------ */

#define N_ROWS 10000

/* Events 1..N_ROWS come back in order, page by page. */
static void check_events(db *d, int64_t run)
{
    shl_err e;
    int64_t after = -1, n = 0;
    for (;;) {
        char *text;
        ck_assert_int_eq(db_events_json(d, run, after, 1000, &text, &e), SHL_OK);
        json_t *page = take_json(text);
        size_t k = json_array_size(page);
        for (size_t i = 0; i < k; i++) {
            int64_t seq = item_int(page, i, "seq");
            ck_assert_int_eq(seq, n + 1);
            ck_assert(item_real(page, i, "t_s") == 0.25 * (double)seq);
            ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(json_array_get(page, i), "body"), "n")),
                             seq);
            n++;
            after = seq;
        }
        json_decref(page);
        if (k == 0)
            break;
        ck_assert_int_eq(k, 1000);
    }
    ck_assert_int_eq(n, N_ROWS);
}

/* Telemetry row i is vehicle i % 4 at t_s 0.25 i. */
static void check_telemetry(db *d, int64_t run)
{
    shl_err e;
    char *text;
    /* one vehicle over [250, 500): i in [1000, 2000) with i % 4 == 2 */
    ck_assert_int_eq(db_telemetry_json(d, run, 250, 500, 2, 1000, &text, &e), SHL_OK);
    json_t *page = take_json(text);
    ck_assert_int_eq(json_array_size(page), 250);
    for (size_t i = 0; i < 250; i++) {
        ck_assert_int_eq(item_int(page, i, "vehicle"), 2);
        ck_assert(item_real(page, i, "t_s") == 0.25 * (double)(1002 + 4 * i));
    }
    json_decref(page);
    /* every vehicle from 0, cut at the limit, in time order */
    ck_assert_int_eq(db_telemetry_json(d, run, 0, INFINITY, -1, 5000, &text, &e), SHL_OK);
    page = take_json(text);
    ck_assert_int_eq(json_array_size(page), DB_MAX_LIMIT);
    for (size_t i = 0; i < DB_MAX_LIMIT; i++) {
        ck_assert(item_real(page, i, "t_s") == 0.25 * (double)i);
        ck_assert_int_eq(item_int(page, i, "vehicle"), (int64_t)(i % 4));
    }
    ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(json_array_get(page, 7), "body"), "i")), 7);
    json_decref(page);
    /* the end of the run */
    ck_assert_int_eq(db_telemetry_json(d, run, 0.25 * (N_ROWS - 3), INFINITY, -1, 10, &text, &e), SHL_OK);
    page = take_json(text);
    ck_assert_int_eq(json_array_size(page), 3);
    json_decref(page);
}

/* A run's gaps (migration 0003): none until stored, stored and read back as they were,
 * a telemetry page written from the stored texts the same JSON as stored. */
START_TEST(run_gaps_stored_and_read)
{
    fx f;
    int64_t run = fx_with_run(&f);
    shl_err e;
    char *g = (char *)1;
    ck_assert_int_eq(db_run_gaps(f.d, run, &g, &e), SHL_OK);
    ck_assert_ptr_null(g);
    const char *gaps = "{\"type\":\"FeatureCollection\",\"features\":[],\"sources\":{}}";
    ck_assert_int_eq(db_run_set_gaps(f.d, run, gaps, &e), SHL_OK);
    ck_assert_int_eq(db_run_gaps(f.d, run, &g, &e), SHL_OK);
    ck_assert_str_eq(g, gaps);
    free(g);
    ck_assert_int_eq(db_run_set_gaps(f.d, run + 99, gaps, &e), SHL_ENOTFOUND);
    ck_assert_str_eq(e.field, "id");
    ck_assert_int_eq(db_run_set_gaps(f.d, run, "[1]", &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "gaps");
    ck_assert_int_eq(db_run_gaps(f.d, run + 99, &g, &e), SHL_ENOTFOUND);
    /* telemetry: the body as stored, the row's numbers as jansson writes them */
    ck_assert_int_eq(db_batch_telemetry(f.d, run, NULL, 10.0, 2, "{\"lat\":59.5000000,\"mode\":\"survey\"}", &e), SHL_OK);
    ck_assert_int_eq(db_batch_telemetry(f.d, run, NULL, 10.25, 1, "{\"lat\":59.1}", &e), SHL_OK);
    ck_assert_int_eq(db_flush(f.d, &e), SHL_OK);
    char *json;
    ck_assert_int_eq(db_telemetry_json(f.d, run, 0, INFINITY, -1, 10, &json, &e), SHL_OK);
    ck_assert_str_eq(json, "[{\"t_s\":10.0,\"vehicle\":2,\"body\":{\"lat\":59.5000000,\"mode\":\"survey\"}},"
                           "{\"t_s\":10.25,\"vehicle\":1,\"body\":{\"lat\":59.1}}]");
    free(json);
    ck_assert_int_eq(db_telemetry_json(f.d, run, 11, INFINITY, 1, 10, &json, &e), SHL_OK);
    ck_assert_str_eq(json, "[]");
    free(json);
    fx_free(&f);
}
END_TEST

START_TEST(batched_rows_all_present)
{
    fx f;
    int64_t run = fx_with_run(&f);
    shl_err e;
    /* no ck_assert in the timed loops: Check writes each one's location to a file */
    int failed = 0;
    shl_code rc = SHL_OK;
    double t0 = now_s();
    for (int i = 1; i <= N_ROWS; i++) {
        char body[64];
        snprintf(body, sizeof body, "{\"n\": %d}", i);
        if ((rc = db_batch_event(f.d, run, i, 0.25 * i, "waypoint", i % 4, body, &e)) != SHL_OK)
            break;
    }
    for (int i = 0; rc == SHL_OK && i < N_ROWS; i++) {
        char body[128];
        snprintf(body, sizeof body, "{\"i\": %d, \"lat\": 59.%06d, \"lon\": 10.%06d, \"depth_m\": 8.5}", i, i, i);
        rc = db_batch_telemetry(f.d, run, NULL, 0.25 * i, i % 4, body, &e);
    }
    double t1 = now_s();
    if (rc == SHL_OK)
        failed = db_flush(f.d, &e) != SHL_OK;
    double t2 = now_s();
    ck_assert_msg(rc == SHL_OK && !failed, "%s: %s", e.field, e.msg);
    db_stats_t s;
    db_stats(f.d, &s);
    ck_assert_int_eq(s.rows_queued, 0);
    ck_assert_int_eq(s.rows_flushed, 2 * N_ROWS);
    ck_assert_int_eq(s.rows_dropped, 0);
    printf("db: %d batched rows queued in %.3f s, durable after db_flush at %.3f s: %.0f rows/s "
           "(%llu batch transactions, mean commit %.2f ms)\n",
           2 * N_ROWS, t1 - t0, t2 - t0, 2 * N_ROWS / (t2 - t0), (unsigned long long)s.flushes,
           1e3 * s.commit_seconds_sum / (double)s.writes);
    /* no transaction per row: at most one per DB_FLUSH_ROWS rows, plus the partial ones */
    ck_assert(s.flushes <= 2 * N_ROWS / 100);
    check_events(f.d, run);
    check_telemetry(f.d, run);
    fx_close(&f);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM events"), N_ROWS);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM telemetry"), N_ROWS);
    fx_open(&f, "migrations");
    check_events(f.d, run);
    check_telemetry(f.d, run);
    fx_free(&f);
}
END_TEST

START_TEST(batched_rows_flushed_in_background_and_at_close)
{
    fx f;
    int64_t run = fx_with_run(&f);
    shl_err e;
    for (int i = 0; i < 10; i++)
        ck_assert_int_eq(db_batch_event(f.d, run, i, i, "tick", -1, NULL, &e), SHL_OK);
    /* the flusher commits them within DB_FLUSH_MS; wait for it (up to 10 s), no flush call */
    size_t n = 0;
    for (int k = 0; k < 1000 && n < 10; k++) {
        char *text;
        ck_assert_int_eq(db_events_json(f.d, run, -1, 100, &text, &e), SHL_OK);
        json_t *page = take_json(text);
        n = json_array_size(page);
        json_decref(page);
        if (n < 10)
            usleep(10000);
    }
    ck_assert_int_eq(n, 10);
    /* rows still queued at close are committed by db_close */
    for (int i = 10; i < 20; i++)
        ck_assert_int_eq(db_batch_contact(f.d, run, i, 1, -70.33003, 43.825089, i % 2 ? "mine" : NULL, i % 2, &e),
                         SHL_OK);
    fx_close(&f);
    fx_open(&f, "migrations");
    char *text;
    ck_assert_int_eq(db_contacts_json(f.d, run, 0, INFINITY, 100, &text, &e), SHL_OK);
    json_t *page = take_json(text);
    ck_assert_int_eq(json_array_size(page), 10);
    json_t *c1 = json_array_get(page, 1);
    ck_assert(json_is_true(json_object_get(c1, "documented")));
    ck_assert_str_eq(json_string_value(json_object_get(c1, "object")), "mine");
    ck_assert(fabs(json_real_value(json_object_get(c1, "lat")) - 43.825089) < 1e-9);
    ck_assert(json_is_null(json_object_get(json_array_get(page, 0), "object")));
    json_decref(page);
    fx_free(&f);
}
END_TEST

START_TEST(refused_rows_dropped_alone)
{
    fx f;
    int64_t run = fx_with_run(&f);
    shl_err e;
    ck_assert_int_eq(db_batch_event(f.d, run, 1, 1, "a", 0, NULL, &e), SHL_OK);
    ck_assert_int_eq(db_batch_event(f.d, run, 1, 2, "again", 0, NULL, &e), SHL_OK); /* seq taken */
    ck_assert_int_eq(db_batch_event(f.d, 999, 1, 2, "no run", 0, NULL, &e), SHL_OK);
    ck_assert_int_eq(db_batch_event(f.d, run, 2, 3, "b", 0, NULL, &e), SHL_OK);
    expect_err(db_flush(f.d, &e), &e, SHL_EINVAL, "seq", "duplicate seq");
    ck_assert_int_eq(db_flush(f.d, &e), SHL_OK); /* reported once */
    char *text;
    ck_assert_int_eq(db_events_json(f.d, run, -1, 10, &text, &e), SHL_OK);
    json_t *page = take_json(text);
    ck_assert_int_eq(json_array_size(page), 2);
    ck_assert_str_eq(json_string_value(json_object_get(json_array_get(page, 0), "kind")), "a");
    ck_assert_str_eq(json_string_value(json_object_get(json_array_get(page, 1), "kind")), "b");
    json_decref(page);
    db_stats_t s;
    db_stats(f.d, &s);
    ck_assert_int_eq(s.rows_dropped, 2);
    ck_assert_int_eq(s.rows_flushed, 2);
    ck_assert_int_eq(db_batch_telemetry(f.d, 999, NULL, 0, 0, NULL, &e), SHL_OK);
    expect_err(db_flush(f.d, &e), &e, SHL_EINVAL, "run_id", "telemetry of no run");
    fx_free(&f);
}
END_TEST

/* Another process holding the write lock past busy_timeout: the write fails naming
 * "db", the queued rows stay queued, and all of them land once the lock is gone. */
START_TEST(storage_failure_keeps_rows_queued)
{
    fx f;
    int64_t run = fx_with_run(&f), m;
    shl_err e;
    sqlite3 *h = NULL;
    ck_assert_int_eq(sqlite3_open(f.path, &h), SQLITE_OK);
    ck_assert_int_eq(sqlite3_exec(h, "BEGIN IMMEDIATE", NULL, NULL, NULL), SQLITE_OK);
    expect_err(db_mission_create(f.d, "blocked", DOC, &m, &e), &e, SHL_ESTATE, "db", "write under a foreign lock");
    ck_assert_ptr_nonnull(strstr(e.msg, "locked"));
    for (int i = 0; i < 100; i++)
        ck_assert_int_eq(db_batch_event(f.d, run, i, i, "tick", 0, NULL, &e), SHL_OK);
    expect_err(db_flush(f.d, &e), &e, SHL_ESTATE, "db", "flush under a foreign lock");
    db_stats_t s;
    db_stats(f.d, &s);
    ck_assert_int_eq(s.rows_queued, 100);
    ck_assert(s.write_failures >= 2);
    ck_assert_int_eq(sqlite3_exec(h, "ROLLBACK", NULL, NULL, NULL), SQLITE_OK);
    sqlite3_close(h);
    ck_assert_int_eq(db_flush(f.d, &e), SHL_OK);
    char *text;
    ck_assert_int_eq(db_events_json(f.d, run, -1, 1000, &text, &e), SHL_OK);
    json_t *page = take_json(text);
    ck_assert_int_eq(json_array_size(page), 100);
    for (size_t i = 0; i < 100; i++)
        ck_assert_int_eq(item_int(page, i, "seq"), (int64_t)i);
    json_decref(page);
    db_stats(f.d, &s);
    ck_assert_int_eq(s.rows_dropped, 0);
    ck_assert_int_eq(s.rows_queued, 0);
    fx_free(&f);
}
END_TEST

START_TEST(relays)
{
    fx f;
    fx_init(&f);
    fx_open(&f, "migrations");
    shl_err e;
    ck_assert_int_eq(db_relay_touch(f.d, "buoy-1", 3, &e), SHL_OK);
    ck_assert_int_eq(db_relay_touch(f.d, "buoy-1", 4, &e), SHL_OK);
    for (int i = 0; i < 100; i++) {
        ck_assert_int_eq(db_batch_telemetry(f.d, 0, "buoy-1", i, i % 2, "{\"src\": \"nmea\"}", &e), SHL_OK);
        ck_assert_int_eq(db_batch_telemetry(f.d, 0, "buoy-2", i, 0, NULL, &e), SHL_OK); /* created by its rows */
    }
    ck_assert_int_eq(db_flush(f.d, &e), SHL_OK);
    char *text;
    ck_assert_int_eq(db_relay_list(f.d, &text, &e), SHL_OK);
    json_t *list = take_json(text);
    ck_assert_int_eq(json_array_size(list), 2);
    ck_assert_str_eq(json_string_value(json_object_get(json_array_get(list, 0), "name")), "buoy-1");
    ck_assert_int_eq(item_int(list, 0, "frames"), 7);
    ck_assert_int_eq(item_int(list, 1, "frames"), 0);
    json_decref(list);
    ck_assert_int_eq(db_relay_telemetry_json(f.d, "buoy-1", 10, 20, 1000, &text, &e), SHL_OK);
    list = take_json(text);
    ck_assert_int_eq(json_array_size(list), 10);
    ck_assert(item_real(list, 0, "t_s") == 10);
    json_t *body = json_object_get(json_array_get(list, 3), "body");
    ck_assert_str_eq(json_string_value(json_object_get(body, "src")), "nmea");
    json_decref(list);
    expect_err(db_relay_telemetry_json(f.d, "buoy-3", 0, 1, 10, &text, &e), &e, SHL_ENOTFOUND, "relay", "no relay");
    fx_free(&f);
}
END_TEST

/* ---- threads --------------------------------------------------------------------------- */

#define N_THREADS 4
#define THREAD_ROWS 2000

typedef struct worker {
    db *d;
    int k;
    int failures;
    shl_err first;
    int64_t run;
} worker;

static void note(worker *w, shl_code rc, const shl_err *e)
{
    if (rc != SHL_OK && w->failures++ == 0)
        w->first = *e;
}

/* A run's life as shoald's threads would write it: mission edits, a plan, the run's
 * rows through the batch, state changes, and reads between. */
static void *work(void *arg)
{
    worker *w = arg;
    shl_err e;
    int64_t m, p, rev = 1;
    char name[32];
    snprintf(name, sizeof name, "thread-%d", w->k);
    note(w, db_mission_create(w->d, name, DOC, &m, &e), &e);
    for (int i = 0; i < 20; i++)
        note(w, db_mission_update(w->d, m, NULL, i % 2 ? DOC : DOC2, rev, &rev, &e), &e);
    note(w, db_plan_create(w->d, m, 0, "{}", "{\"legs\": []}", &p, &e), &e);
    note(w, db_run_create(w->d, p, (uint64_t)w->k, 0, 10, NULL, &w->run, &e), &e);
    note(w, db_run_set_state(w->d, w->run, "running", NULL, NULL, &e), &e);
    for (int i = 0; i < THREAD_ROWS; i++) {
        note(w, db_batch_event(w->d, w->run, i, i * 0.1, "tick", w->k, "{\"ok\": true}", &e), &e);
        note(w, db_batch_telemetry(w->d, w->run, NULL, i * 0.1, w->k, "{\"x\": 1.5}", &e), &e);
        if (i % 500 == 0) {
            char *text = NULL;
            note(w, db_mission_list(w->d, 0, 20, &text, NULL, &e), &e);
            free(text);
            note(w, db_relay_touch(w->d, name, 1, &e), &e);
        }
    }
    note(w, db_flush(w->d, &e), &e);
    note(w, db_run_set_state(w->d, w->run, "finished", "{\"done\": true}", NULL, &e), &e);
    return NULL;
}

START_TEST(concurrent_writers_see_no_busy)
{
    fx f;
    fx_init(&f);
    fx_open(&f, "migrations");
    /* a second handle on the same file: its writes contend through SQLite's lock */
    shl_err e;
    db *other = db_open(f.path, "migrations", &e);
    ck_assert_msg(other != NULL, "%s: %s", e.field, e.msg);
    worker w[N_THREADS];
    pthread_t th[N_THREADS];
    double t0 = now_s();
    for (int k = 0; k < N_THREADS; k++) {
        w[k] = (worker){.d = k % 2 ? other : f.d, .k = k};
        ck_assert_int_eq(pthread_create(&th[k], NULL, work, &w[k]), 0);
    }
    for (int k = 0; k < N_THREADS; k++)
        pthread_join(th[k], NULL);
    double dt = now_s() - t0;
    for (int k = 0; k < N_THREADS; k++)
        ck_assert_msg(w[k].failures == 0, "thread %d: %d failures, first %s %s: %s", k, w[k].failures,
                      shl_code_name(w[k].first.code), w[k].first.field, w[k].first.msg);
    db_stats_t s1, s2;
    db_stats(f.d, &s1);
    db_stats(other, &s2);
    printf("db: %d threads on 2 handles: %d batched rows and %llu write transactions in %.3f s (%.0f rows/s)\n",
           N_THREADS, N_THREADS * 2 * THREAD_ROWS, (unsigned long long)(s1.writes + s2.writes), dt,
           N_THREADS * 2 * THREAD_ROWS / dt);
    db_close(other);
    for (int k = 0; k < N_THREADS; k++) {
        char *text;
        ck_assert_int_eq(db_telemetry_json(f.d, w[k].run, 0, INFINITY, w[k].k, 1000, &text, &e), SHL_OK);
        json_t *page = take_json(text);
        ck_assert_int_eq(json_array_size(page), 1000);
        json_decref(page);
        db_run r;
        ck_assert_int_eq(db_run_get(f.d, w[k].run, &r, &e), SHL_OK);
        ck_assert_str_eq(r.state, "finished");
        db_run_free(&r);
    }
    fx_close(&f);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM events"), N_THREADS * THREAD_ROWS);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM telemetry"), N_THREADS * THREAD_ROWS);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM mission_revisions"), N_THREADS * 21);
    ck_assert_int_eq(scalar(f.path, "SELECT sum(frames) FROM relays"), N_THREADS * THREAD_ROWS / 500);
    fx_free(&f);
}
END_TEST

/* ---- errors -------------------------------------------------------------------------- */

START_TEST(every_error_names_its_field)
{
    fx f;
    fx_init(&f);
    char missing[160];
    snprintf(missing, sizeof missing, "%s/no/such/dir/shoal.db", f.dir);
    expect_open_fails(NULL, "migrations", SHL_EINVAL, "path", NULL);
    expect_open_fails(":memory:", "migrations", SHL_EINVAL, "path", NULL);
    expect_open_fails(missing, "migrations", SHL_ESTATE, "path", NULL);
    expect_open_fails(f.path, NULL, SHL_EINVAL, "migrations_dir", NULL);
    fx_open(&f, "migrations");
    db *d = f.d;
    shl_err e;
    int64_t id, m, rev;
    int64_t run = make_run(d, "running", &m);
    db_run r0;
    ck_assert_int_eq(db_run_get(d, run, &r0, &e), SHL_OK);
    int64_t plan = r0.plan_id;
    db_run_free(&r0);

    char longname[DB_MAX_NAME + 2];
    memset(longname, 'n', sizeof longname - 1);
    longname[sizeof longname - 1] = '\0';
    size_t big_n = (size_t)DB_MAX_DOC + 16;
    char *big = malloc(big_n + 1);
    ck_assert_ptr_nonnull(big);
    memset(big, ' ', big_n);
    big[0] = '{';
    big[big_n - 1] = '}';
    big[big_n] = '\0';

    expect_err(db_mission_create(d, "", DOC, &id, &e), &e, SHL_EINVAL, "name", "empty name");
    expect_err(db_mission_create(d, NULL, DOC, &id, &e), &e, SHL_EINVAL, "name", "no name");
    expect_err(db_mission_create(d, longname, DOC, &id, &e), &e, SHL_ERANGE, "name", "long name");
    expect_err(db_mission_create(d, "tab\there", DOC, &id, &e), &e, SHL_EINVAL, "name", "control character");
    expect_err(db_mission_create(d, "bad \xff utf-8", DOC, &id, &e), &e, SHL_EINVAL, "name", "bad UTF-8");
    expect_err(db_mission_create(d, "x", "not json", &id, &e), &e, SHL_EINVAL, "document", "not JSON");
    expect_err(db_mission_create(d, "x", "[1]", &id, &e), &e, SHL_EINVAL, "document", "not an object");
    expect_err(db_mission_create(d, "x", "{\"a\": 1, \"a\": 2}", &id, &e), &e, SHL_EINVAL, "document", "dup keys");
    expect_err(db_mission_create(d, "x", NULL, &id, &e), &e, SHL_EINVAL, "document", "no document");
    expect_err(db_mission_create(d, "x", big, &id, &e), &e, SHL_ERANGE, "document", "4 MiB document");
    expect_err(db_mission_create(d, "x", DOC, NULL, &e), &e, SHL_EINVAL, "id", "no id out");
    expect_err(db_mission_create(NULL, "x", DOC, &id, &e), &e, SHL_EINVAL, "db", "no db");
    db_mission dm;
    expect_err(db_mission_get(d, 0, &dm, &e), &e, SHL_EINVAL, "id", "id 0");
    expect_err(db_mission_get(d, 999, &dm, &e), &e, SHL_ENOTFOUND, "id", "id 999");
    expect_err(db_mission_get(d, m, NULL, &e), &e, SHL_EINVAL, "out", "no out");
    expect_err(db_mission_update(d, 999, "y", NULL, 0, &rev, &e), &e, SHL_ENOTFOUND, "id", "update 999");
    expect_err(db_mission_update(d, m, "y", NULL, 5, &rev, &e), &e, SHL_ESTATE, "revision", "update stale");
    expect_err(db_mission_update(d, m, "y", NULL, -1, &rev, &e), &e, SHL_EINVAL, "if_revision", "if_revision -1");
    expect_err(db_mission_update(d, m, NULL, NULL, 0, &rev, &e), &e, SHL_EINVAL, "document", "nothing");
    expect_err(db_mission_update(d, m, longname, NULL, 0, &rev, &e), &e, SHL_ERANGE, "name", "update long name");
    expect_err(db_mission_update(d, m, NULL, big, 0, &rev, &e), &e, SHL_ERANGE, "document", "update big");
    char *text = NULL;
    expect_err(db_mission_revision(d, m, 0, &text, &e), &e, SHL_EINVAL, "revision", "revision 0");
    expect_err(db_mission_revision(d, m, 1, NULL, &e), &e, SHL_EINVAL, "document", "no document out");
    expect_err(db_mission_delete(d, -4, &e), &e, SHL_EINVAL, "id", "delete -4");
    expect_err(db_mission_list(d, -1, 10, &text, NULL, &e), &e, SHL_EINVAL, "offset", "offset -1");
    expect_err(db_mission_list(d, 0, 10, NULL, NULL, &e), &e, SHL_EINVAL, "json", "no json out");

    expect_err(db_plan_create(d, 999, 0, "{}", "{}", &id, &e), &e, SHL_ENOTFOUND, "mission_id", "plan of 999");
    expect_err(db_plan_create(d, 999, 1, "{}", "{}", &id, &e), &e, SHL_ENOTFOUND, "mission_id", "plan of 999 r1");
    expect_err(db_plan_create(d, m, 9, "{}", "{}", &id, &e), &e, SHL_ENOTFOUND, "revision", "plan of r9");
    expect_err(db_plan_create(d, m, -1, "{}", "{}", &id, &e), &e, SHL_EINVAL, "revision", "plan of r-1");
    expect_err(db_plan_create(d, m, 0, "{", "{}", &id, &e), &e, SHL_EINVAL, "summary", "bad summary");
    expect_err(db_plan_create(d, m, 0, "{}", "3", &id, &e), &e, SHL_EINVAL, "plan", "bad plan");
    expect_err(db_plan_create(d, m, 0, "{}", big, &id, &e), &e, SHL_ERANGE, "plan", "big plan");
    db_plan dp;
    expect_err(db_plan_get(d, 999, &dp, &e), &e, SHL_ENOTFOUND, "id", "plan 999");
    expect_err(db_plan_list_for_mission(d, 999, 0, 10, &text, NULL, &e), &e, SHL_ENOTFOUND, "mission_id",
               "plans of 999");

    expect_err(db_run_create(d, 999, 1, 1, 1, NULL, &id, &e), &e, SHL_ENOTFOUND, "plan_id", "run of 999");
    expect_err(db_run_create(d, plan, UINT64_MAX, 1, 1, NULL, &id, &e), &e, SHL_EINVAL, "seed", "seed");
    expect_err(db_run_create(d, plan, 1, -1, 1, NULL, &id, &e), &e, SHL_EINVAL, "time_scale", "time_scale -1");
    expect_err(db_run_create(d, plan, 1, NAN, 1, NULL, &id, &e), &e, SHL_EINVAL, "time_scale", "time_scale NaN");
    expect_err(db_run_create(d, plan, 1, 1, 0, NULL, &id, &e), &e, SHL_EINVAL, "rate_hz", "rate_hz 0");
    expect_err(db_run_create(d, plan, 1, 1, 1, "{", &id, &e), &e, SHL_EINVAL, "faults", "bad faults");
    expect_err(db_run_set_state(d, run, "bogus", NULL, NULL, &e), &e, SHL_EINVAL, "state", "bogus state");
    expect_err(db_run_set_state(d, run, NULL, NULL, NULL, &e), &e, SHL_EINVAL, "state", "no state");
    expect_err(db_run_set_state(d, 999, "running", NULL, NULL, &e), &e, SHL_ENOTFOUND, "id", "run 999");
    expect_err(db_run_set_state(d, run, "paused", "[", NULL, &e), &e, SHL_EINVAL, "summary", "bad summary");
    expect_err(db_run_set_state(d, run, "failed", NULL, "\xc3", &e), &e, SHL_EINVAL, "error", "bad error");
    db_run dr;
    expect_err(db_run_get(d, 999, &dr, &e), &e, SHL_ENOTFOUND, "id", "get run 999");
    expect_err(db_run_list(d, -5, 10, &text, NULL, &e), &e, SHL_EINVAL, "offset", "runs offset");

    expect_err(db_batch_event(d, 0, 1, 0, "k", 0, NULL, &e), &e, SHL_EINVAL, "run_id", "event run 0");
    expect_err(db_batch_event(d, run, -1, 0, "k", 0, NULL, &e), &e, SHL_EINVAL, "seq", "seq -1");
    expect_err(db_batch_event(d, run, 1, NAN, "k", 0, NULL, &e), &e, SHL_EINVAL, "t_s", "t_s NaN");
    expect_err(db_batch_event(d, run, 1, 0, "", 0, NULL, &e), &e, SHL_EINVAL, "kind", "no kind");
    expect_err(db_batch_event(d, run, 1, 0, "k", -2, NULL, &e), &e, SHL_EINVAL, "vehicle", "vehicle -2");
    expect_err(db_batch_event(d, run, 1, 0, "k", 0, "[]", &e), &e, SHL_EINVAL, "body", "body array");
    expect_err(db_batch_telemetry(d, run, "relay", 0, 0, NULL, &e), &e, SHL_EINVAL, "run_id", "run and relay");
    expect_err(db_batch_telemetry(d, 0, NULL, 0, 0, NULL, &e), &e, SHL_EINVAL, "run_id", "neither");
    expect_err(db_batch_telemetry(d, 0, longname, 0, 0, NULL, &e), &e, SHL_ERANGE, "relay", "long relay");
    expect_err(db_batch_telemetry(d, run, NULL, INFINITY, 0, NULL, &e), &e, SHL_EINVAL, "t_s", "t_s inf");
    expect_err(db_batch_contact(d, run, 0, 0, 200, 0, NULL, 0, &e), &e, SHL_EINVAL, "lon", "lon 200");
    expect_err(db_batch_contact(d, run, 0, 0, 0, -91, NULL, 0, &e), &e, SHL_EINVAL, "lat", "lat -91");
    expect_err(db_batch_contact(d, run, 0, 0, 0, 0, "", 0, &e), &e, SHL_EINVAL, "object", "empty object");
    expect_err(db_batch_contact(d, run, 0, 0, 0, 0, NULL, 2, &e), &e, SHL_EINVAL, "documented", "documented 2");
    expect_err(db_flush(NULL, &e), &e, SHL_EINVAL, "db", "flush no db");

    expect_err(db_events_json(d, 999, 0, 10, &text, &e), &e, SHL_ENOTFOUND, "run_id", "events of 999");
    expect_err(db_telemetry_json(d, 999, 0, 1, -1, 10, &text, &e), &e, SHL_ENOTFOUND, "run_id", "telemetry of 999");
    expect_err(db_telemetry_json(d, run, 5, 1, -1, 10, &text, &e), &e, SHL_EINVAL, "to", "to < from");
    expect_err(db_telemetry_json(d, run, NAN, 1, -1, 10, &text, &e), &e, SHL_EINVAL, "from", "from NaN");
    expect_err(db_telemetry_json(d, run, 0, 1, -3, 10, &text, &e), &e, SHL_EINVAL, "vehicle", "vehicle -3");
    expect_err(db_contacts_json(d, 999, 0, 1, 10, &text, &e), &e, SHL_ENOTFOUND, "run_id", "contacts of 999");
    expect_err(db_relay_telemetry_json(d, "", 0, 1, 10, &text, &e), &e, SHL_EINVAL, "relay", "relay empty");
    expect_err(db_relay_touch(d, "r", -1, &e), &e, SHL_EINVAL, "frames_added", "frames -1");
    expect_err(db_relay_touch(d, longname, 1, &e), &e, SHL_ERANGE, "name", "relay long name");
    expect_err(db_relay_list(d, NULL, &e), &e, SHL_EINVAL, "json", "relays no out");
    /* a NULL error struct is allowed */
    ck_assert_int_eq(db_mission_get(d, 999, &dm, NULL), SHL_ENOTFOUND);
    ck_assert_int_eq(db_batch_event(d, 0, 1, 0, "k", 0, NULL, NULL), SHL_EINVAL);

    /* none of it changed anything */
    ck_assert_int_eq(db_flush(d, &e), SHL_OK);
    fx_close(&f);
    free(big);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM missions"), 1);
    ck_assert_int_eq(scalar(f.path, "SELECT revision FROM missions"), 1);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM mission_revisions"), 1);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM plans"), 1);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM runs"), 1);
    ck_assert_int_eq(scalar(f.path, "SELECT count(*) FROM runs WHERE state = 'running' AND summary IS NULL "
                                    "AND error IS NULL"),
                     1);
    ck_assert_int_eq(scalar(f.path, "SELECT (SELECT count(*) FROM events) + (SELECT count(*) FROM telemetry) + "
                                    "(SELECT count(*) FROM contacts) + (SELECT count(*) FROM relays)"),
                     0);
    fx_free(&f);
}
END_TEST

START_TEST(commit_latency_histogram)
{
    fx f;
    fx_init(&f);
    fx_open(&f, "migrations");
    shl_err e;
    make_run(f.d, "running", NULL);
    int64_t m;
    expect_err(db_mission_create(f.d, "x", "{", &m, &e), &e, SHL_EINVAL, "document", "bad document");
    db_stats_t s;
    db_stats(f.d, &s);
    /* open's own transaction (migrations, interrupted runs) and make_run's four */
    ck_assert(s.writes >= 5);
    ck_assert(s.bucket_le[0] == 0.001 && s.bucket_le[6] == 1 && isinf(s.bucket_le[DB_COMMIT_BUCKETS - 1]));
    for (int i = 1; i < DB_COMMIT_BUCKETS; i++)
        ck_assert(s.commit_buckets[i] >= s.commit_buckets[i - 1]);
    ck_assert_int_eq(s.commit_buckets[DB_COMMIT_BUCKETS - 1], s.writes);
    ck_assert(s.commit_seconds_sum > 0);
    ck_assert(s.wal_bytes >= 0);
    printf("db: %llu write transactions, mean %.2f ms, %llu within 5 ms, WAL %lld bytes\n",
           (unsigned long long)s.writes, 1e3 * s.commit_seconds_sum / (double)s.writes,
           (unsigned long long)s.commit_buckets[1], (long long)s.wal_bytes);
    fx_free(&f);
}
END_TEST

Suite *suite_db(void)
{
    Suite *s = suite_create("db");
    TCase *tc = tcase_create("db");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, migrations_applied_once_and_recorded);
    tcase_add_test(tc, newer_schema_refused);
    tcase_add_test(tc, bad_migrations_refused_and_rolled_back);
    tcase_add_test(tc, missions_with_revisions);
    tcase_add_test(tc, delete_cascades_and_waits_for_runs);
    tcase_add_test(tc, plans_and_runs);
    tcase_add_test(tc, runs_left_running_are_interrupted);
    tcase_add_test(tc, run_gaps_stored_and_read);
    tcase_add_test(tc, batched_rows_all_present);
    tcase_add_test(tc, batched_rows_flushed_in_background_and_at_close);
    tcase_add_test(tc, refused_rows_dropped_alone);
    tcase_add_test(tc, storage_failure_keeps_rows_queued);
    tcase_add_test(tc, relays);
    tcase_add_test(tc, concurrent_writers_see_no_busy);
    tcase_add_test(tc, every_error_names_its_field);
    tcase_add_test(tc, commit_latency_histogram);
    suite_add_tcase(s, tc);
    return s;
}
