/* SPDX-License-Identifier: MIT
 * backup.h — online backup of shoald's database: a consistent copy of the live file,
 * made with SQLite's backup API while shoald keeps serving (in WAL mode a reader does
 * not block the writer, nor the writer it), checked and put in place atomically.
 * `shoald backup [--db FILE] OUT.db` is bk_main.
 *
 * The copy is one self-contained file (rollback journal mode, no -wal beside it) of
 * the database as it was at one commit: every write acknowledged before bk_run began
 * is in it. It is written to OUT.tmp, checked with PRAGMA integrity_check, synced and
 * renamed over OUT, so OUT is always either the previous backup or the new one whole.
 * To restore, stop shoald, remove FILE-wal and FILE-shm and put the copy at FILE (or
 * start shoald with --db on the copy): shoald turns WAL on again at start. */
#ifndef SHOAL_SERVER_BACKUP_H
#define SHOAL_SERVER_BACKUP_H

#include <stdint.h>

#include "../engine/shl.h"

typedef struct bk_stats {
    int64_t pages, bytes; /* of the copy */
    int64_t schema;       /* the copy's schema version (its last migration) */
    double seconds;       /* the whole call, check and rename included */
} bk_stats;

/** Copies the database at db_path into out_path (via out_path.tmp, removed on
 *  failure). st may be NULL. Errors: SHL_EINVAL "db"/"out" for a bad path or out_path
 *  naming the database itself, SHL_ENOTFOUND "db" when there is no such file,
 *  SHL_ESTATE "db" when it cannot be read or is not Shoal's, SHL_ERANGE "out" when
 *  the disk of out_path is full, SHL_ESTATE "out" when the copy cannot be written or
 *  fails its integrity check. */
shl_code bk_run(const char *db_path, const char *out_path, bk_stats *st, shl_err *e);

/** The command: argv[0] is "backup", then [--db FILE] OUT (FILE defaults to $SHOAL_DB,
 *  else shoal.db). Prints one line on success to stdout, the error to stderr; returns
 *  the exit status (0 done, 1 failed, 2 bad usage). */
int bk_main(int argc, char **argv);

#endif
