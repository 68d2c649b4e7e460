/* SPDX-License-Identifier: MIT
 * test_fuzz.c — the fuzzing's regressions: every file of tests/fuzz/corpus/NAME/ (the
 * kept seeds and what fuzzing added) and tests/fuzz/crashes/NAME/ (each crash, leak or
 * timeout `make fuzz` ever found) through the target fuzz_NAME of tests/fuzz/targets.c,
 * under this binary's ASan and UBSan, so a parser fix that comes undone fails here.
 * One case per target; each input is copied into a buffer of exactly its size, as
 * libFuzzer gives it, so a read one byte past the end is caught. When an input brings
 * the process down (a sanitizer report, or a target's broken promise, which aborts),
 * the path of that input is written to stderr after the report. */
#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/common_interface_defs.h>
#endif

#include "targets.h"
#include "../test_util.h"

static char replaying[600]; /* "test_fuzz: replaying PATH\n" of the input being run */

static void say_which(void)
{
    ssize_t w = write(STDERR_FILENO, replaying, strlen(replaying));
    (void)w;
}

static void on_abort(int sig)
{
    say_which();
    signal(sig, SIG_DFL);
    raise(sig);
}

/* Runs every regular file of dir through t; returns how many. A missing crashes/NAME/
 * is fine (nothing found yet); a missing corpus is not (want_some). */
static int replay_dir(const fuzz_target *t, const char *dir, int want_some)
{
    DIR *dp = opendir(dir);
    if (!dp) {
        ck_assert_msg(!want_some, "%s: cannot open (run from the source tree)", dir);
        return 0;
    }
    int n = 0;
    struct dirent *de;
    while ((de = readdir(dp))) {
        if (de->d_name[0] == '.')
            continue;
        char path[512];
        snprintf(path, sizeof path, "%s/%s", dir, de->d_name);
        size_t len = 0;
        char *text = tu_read_file(path, &len);
        if (!text)
            continue; /* a directory */
        unsigned char *exact = malloc(len ? len : 1);
        ck_assert_ptr_nonnull(exact);
        memcpy(exact, text, len);
        free(text);
        snprintf(replaying, sizeof replaying, "test_fuzz: replaying %s\n", path);
        t->run(exact, len);
        free(exact);
        n++;
    }
    closedir(dp);
    ck_assert_msg(!want_some || n > 0, "%s: no inputs", dir);
    return n;
}

START_TEST(replays_corpus_and_crashes)
{
    const fuzz_target *t = &fuzz_targets[_i];
    signal(SIGABRT, on_abort);
#if defined(__SANITIZE_ADDRESS__)
    __sanitizer_set_death_callback(say_which);
#endif
    char dir[256];
    snprintf(dir, sizeof dir, "tests/fuzz/corpus/%s", t->name);
    replay_dir(t, dir, 1);
    snprintf(dir, sizeof dir, "tests/fuzz/crashes/%s", t->name);
    replay_dir(t, dir, 0);
}
END_TEST

Suite *suite_fuzz(void)
{
    Suite *s = suite_create("fuzz");
    TCase *tc = tcase_create("replay");
    tcase_set_timeout(tc, 60);
    tcase_add_loop_test(tc, replays_corpus_and_crashes, 0, fuzz_n_targets);
    suite_add_tcase(s, tc);
    return s;
}
