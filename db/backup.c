/* SPDX-License-Identifier: MIT
 * backup.c — `shoald backup` (see backup.h): one sqlite3_backup pass from a read-only
 * connection on the live database into OUT.tmp, the copy's checks, then the rename. */
#include "backup.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define BUSY_MS 5000 /* how long a locked source or target is waited for */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* An SQLite failure (h holds its message) with the file `path` on side `field` ("db"
 * the source, "out" the copy). */
static shl_code sql_fail(sqlite3 *h, int rc, const char *field, const char *path, shl_err *e)
{
    int p = rc & 0xff, os = h ? sqlite3_system_errno(h) : 0;
    const char *msg = h && sqlite3_errcode(h) != SQLITE_OK ? sqlite3_errmsg(h) : sqlite3_errstr(rc);
    if (p == SQLITE_FULL || (p == SQLITE_IOERR && (os == ENOSPC || os == EDQUOT)))
        return shl_fail(e, SHL_ERANGE, field, "%s: the disk is full (sqlite: %s)", path, msg);
    return shl_fail(e, p == SQLITE_NOMEM ? SHL_ENOMEM : SHL_ESTATE, field, "%s: sqlite: %s", path, msg);
}

/* The first column of the one-row query q on h into buf ("" when NULL). */
static int query_text(sqlite3 *h, const char *q, char *buf, size_t n)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(h, q, -1, &st, NULL);
    if (rc == SQLITE_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        const char *t = (const char *)sqlite3_column_text(st, 0);
        snprintf(buf, n, "%s", t ? t : "");
        rc = SQLITE_OK;
    }
    sqlite3_finalize(st);
    return rc;
}

static void unlink_tmp(const char *tmp)
{
    static const char *const ext[] = {"", "-journal", "-wal", "-shm"};
    char p[PATH_MAX + 16];
    for (size_t i = 0; i < sizeof ext / sizeof *ext; i++) {
        snprintf(p, sizeof p, "%s%s", tmp, ext[i]);
        unlink(p);
    }
}

/* Syncs the directory holding path, so that the rename itself is on the disk. */
static void sync_dir(const char *path)
{
    char dir[PATH_MAX];
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else
        slash[slash == dir] = '\0'; /* "/x" → "/" */
    int fd = open(dir, O_RDONLY | O_DIRECTORY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
}

/* The pass itself: src into the fresh file tmp, then the copy's checks. */
static shl_code copy_into(sqlite3 *src, const char *src_path, const char *tmp, bk_stats *st, shl_err *e)
{
    sqlite3 *dst = NULL;
    int rc = sqlite3_open_v2(tmp, &dst, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, NULL);
    if (rc != SQLITE_OK) {
        shl_code out = sql_fail(dst, rc, "out", tmp, e);
        sqlite3_close(dst);
        return out;
    }
    sqlite3_busy_timeout(dst, BUSY_MS);
    /* All pages in one step: one read transaction on the source, so the copy is the
     * database at one commit. Stepping in slices would let shoald's commits restart it,
     * and a busy server could keep it from ever finishing. */
    sqlite3_backup *b = sqlite3_backup_init(dst, "main", src, "main");
    if (!b) {
        shl_code out = sql_fail(dst, sqlite3_errcode(dst), "out", tmp, e);
        sqlite3_close(dst);
        return out;
    }
    double t0 = now_s();
    while ((rc = sqlite3_backup_step(b, -1)) == SQLITE_BUSY || rc == SQLITE_LOCKED) {
        if (now_s() - t0 > BUSY_MS / 1000.0)
            break;
        sqlite3_sleep(20);
    }
    st->pages = sqlite3_backup_pagecount(b);
    sqlite3_backup_finish(b);
    shl_code out = SHL_OK;
    if (rc != SQLITE_DONE) {
        /* the copy's file is only opened here, so a place that cannot be written shows
         * now; anything else is the source's trouble (not SQLite, a bad page, …). The
         * message is the target connection's either way: the backup leaves it there. */
        int p = rc & 0xff, os = sqlite3_system_errno(dst);
        int mine = p == SQLITE_FULL || p == SQLITE_CANTOPEN || p == SQLITE_READONLY ||
                   (p == SQLITE_IOERR && (os == ENOSPC || os == EDQUOT));
        out = sql_fail(dst, rc, mine ? "out" : "db", mine ? tmp : src_path, e);
    }
    /* the copy keeps the source's WAL flag in its header: made a single file again */
    char v[256] = "";
    if (out == SHL_OK && (rc = query_text(dst, "PRAGMA journal_mode = DELETE", v, sizeof v)) != SQLITE_OK)
        out = sql_fail(dst, rc, "out", tmp, e);
    if (out == SHL_OK && (rc = query_text(dst, "PRAGMA integrity_check", v, sizeof v)) != SQLITE_OK)
        out = sql_fail(dst, rc, "out", tmp, e);
    if (out == SHL_OK && strcmp(v, "ok") != 0)
        out = shl_fail(e, SHL_ESTATE, "out", "the copy fails its integrity check: %s", v);
    if (out == SHL_OK && (rc = query_text(dst, "SELECT max(version) FROM schema_version", v, sizeof v)) != SQLITE_OK)
        out = shl_fail(e, SHL_ESTATE, "db", "%s is not a Shoal database (%s)", src_path, sqlite3_errmsg(dst));
    if (out == SHL_OK)
        st->schema = strtoll(v, NULL, 10);
    if (sqlite3_close(dst) != SQLITE_OK && out == SHL_OK)
        out = shl_fail(e, SHL_ESTATE, "out", "cannot close the copy");
    return out;
}

shl_code bk_run(const char *db_path, const char *out_path, bk_stats *st, shl_err *e)
{
    bk_stats local;
    if (!st)
        st = &local;
    memset(st, 0, sizeof *st);
    double t0 = now_s();
    if (!db_path || !*db_path || strlen(db_path) >= PATH_MAX)
        return shl_fail(e, SHL_EINVAL, "db", "the database path is missing or longer than %d bytes", PATH_MAX - 1);
    if (!out_path || !*out_path || strlen(out_path) >= PATH_MAX - 16)
        return shl_fail(e, SHL_EINVAL, "out", "the backup path is missing or longer than %d bytes", PATH_MAX - 17);
    struct stat sd, so;
    if (stat(db_path, &sd) != 0)
        return shl_fail(e, SHL_ENOTFOUND, "db", "%s: %s", db_path, strerror(errno));
    if (!S_ISREG(sd.st_mode))
        return shl_fail(e, SHL_EINVAL, "db", "%s is not a regular file", db_path);
    if (stat(out_path, &so) == 0 && so.st_dev == sd.st_dev && so.st_ino == sd.st_ino)
        return shl_fail(e, SHL_EINVAL, "out", "%s is the database itself", out_path);
    char tmp[PATH_MAX];
    snprintf(tmp, sizeof tmp, "%s.tmp", out_path);
    unlink_tmp(tmp); /* what an earlier, failed backup left */
    /* read-only, and it changes nothing: shoald's writer is never held up by it */
    sqlite3 *src = NULL;
    int rc = sqlite3_open_v2(db_path, &src, SQLITE_OPEN_READONLY, NULL);
    shl_code out = rc == SQLITE_OK ? SHL_OK : sql_fail(src, rc, "db", db_path, e);
    if (out == SHL_OK) {
        sqlite3_busy_timeout(src, BUSY_MS);
        out = copy_into(src, db_path, tmp, st, e);
    }
    sqlite3_close(src);
    if (out == SHL_OK && rename(tmp, out_path) != 0)
        out = shl_fail(e, SHL_ESTATE, "out", "cannot rename %s to %s: %s", tmp, out_path, strerror(errno));
    if (out != SHL_OK) {
        unlink_tmp(tmp);
        return out;
    }
    sync_dir(out_path);
    if (stat(out_path, &so) == 0)
        st->bytes = (int64_t)so.st_size;
    st->seconds = now_s() - t0;
    return SHL_OK;
}

static int usage(FILE *f)
{
    fprintf(f, "usage: shoald backup [--db FILE] OUT.db\n"
               "  An online copy of shoald's database (FILE: --db, else $SHOAL_DB, else shoal.db), safe\n"
               "  while shoald runs: written to OUT.db.tmp, checked (PRAGMA integrity_check) and renamed\n"
               "  over OUT.db. To restore: stop shoald, remove FILE-wal and FILE-shm, copy OUT.db to FILE.\n");
    return f == stdout ? 0 : 2;
}

int bk_main(int argc, char **argv)
{
    const char *db_path = getenv("SHOAL_DB"), *out_path = NULL;
    if (!db_path || !*db_path)
        db_path = "shoal.db";
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h"))
            return usage(stdout);
        if (!strcmp(argv[i], "--db") && i + 1 < argc)
            db_path = argv[++i];
        else if (argv[i][0] == '-' || out_path)
            return usage(stderr);
        else
            out_path = argv[i];
    }
    if (!out_path)
        return usage(stderr);
    bk_stats st;
    shl_err e;
    shl_err_clear(&e);
    if (bk_run(db_path, out_path, &st, &e) != SHL_OK) {
        fprintf(stderr, "shoald backup: %s: %s\n", e.field, e.msg);
        return 1;
    }
    printf("shoald backup: %s -> %s: %lld pages, %lld bytes, schema %lld, integrity ok, %.3f s\n", db_path, out_path,
           (long long)st.pages, (long long)st.bytes, (long long)st.schema, st.seconds);
    return 0;
}
