/* SPDX-License-Identifier: MIT
 * rehearsals.c — shoald's rehearsal jobs (see rehearsals.h). One job thread takes the
 * queue in order. On the server's threads a job is runtime/batch's pool over the plan
 * made from its stored row, each seed's result stored and its progress published as
 * it ends; under MPI the job is `shoal montecarlo --json-runs` started by mpirun in a
 * process group of its own (so a stop ends every rank), its per-seed file read back
 * when it exits 0. Either way the summary is engine/rehearse's over the stored seeds,
 * so it is the one `shoal montecarlo` prints for the same seeds. */
#define _GNU_SOURCE
#include "rehearsals.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../engine/fuzzy.h"
#include "../engine/plan.h"
#include "../engine/report.h"
#include "../engine/rehearse.h"
#include "../runtime/batch.h"
#include "../runtime/vdir.h"
#include "runs.h"

#define MAX_QUEUE 64
#define PROGRESS_EVERY_S 0.5 /* progress messages at most this often (and at the end) */
#define STOP_GRACE_S 5.0     /* SIGTERM to mpirun, then SIGKILL */
#define OUT_MAX (64L << 20)  /* bytes of --json-runs output read back */

struct rj {
    db *d;
    hub *h;
    int threads, nice, max_queued, mpi_ranks;
    char hostfile[PATH_MAX], shoal_bin[PATH_MAX], vehicle_dir[PATH_MAX];
    fz_system threat;
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t wake;
    int64_t queue[MAX_QUEUE];
    int n_queue;
    int quit;
    /* the flying job */
    int64_t cur;
    int stop;            /* read by the pool (atomically) */
    int done, runs;
    double t0, last_pub;
    pid_t child;         /* mpirun's process group, 0 when none */
};

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

const char *rj_where(const rj *o) { return o->hostfile[0] ? "mpi" : "threads"; }

/* {"type":"rehearsal",…} to the job's watchers; a status, so a late subscriber gets
 * the latest. Lock held. */
static void publish(rj *o, int64_t id, const char *state, int done, int runs, double eta_s)
{
    char topic[HUB_TOPIC], msg[320];
    snprintf(topic, sizeof topic, "rehearsal:%lld", (long long)id);
    int n = isfinite(eta_s)
                ? snprintf(msg, sizeof msg,
                           "{\"type\":\"rehearsal\",\"rehearsal\":%lld,\"state\":\"%s\",\"done\":%d,\"runs\":%d,"
                           "\"where\":\"%s\",\"eta_s\":%.1f}",
                           (long long)id, state, done, runs, rj_where(o), eta_s)
                : snprintf(msg, sizeof msg,
                           "{\"type\":\"rehearsal\",\"rehearsal\":%lld,\"state\":\"%s\",\"done\":%d,\"runs\":%d,"
                           "\"where\":\"%s\",\"eta_s\":null}",
                           (long long)id, state, done, runs, rj_where(o));
    hub_publish(o->h, topic, msg, (size_t)n, 0, 1);
}

static double eta(const rj *o)
{
    double el = wall_now() - o->t0;
    return o->done > 0 ? el / o->done * (o->runs - o->done) : NAN;
}

/* A seed's result into the store, as it ends (pool thread, one at a time). */
typedef struct seed_ctx {
    rj *o;
    int64_t id;
    uint64_t first_seed;
    int store_failed;
    shl_err why;
} seed_ctx;

static void on_seed(void *ctx, int i, const grp_summary *s)
{
    seed_ctx *c = ctx;
    rj *o = c->o;
    json_t *j = reh_seed_json(c->first_seed + (uint64_t)i, s);
    char *text = j ? json_dumps(j, JSON_COMPACT | JSON_PRESERVE_ORDER) : NULL;
    json_decref(j);
    shl_err e;
    shl_err_clear(&e);
    if (!text || db_rehearsal_add_run(o->d, c->id, c->first_seed + (uint64_t)i, text, &e) != SHL_OK) {
        if (!c->store_failed) {
            c->store_failed = 1;
            c->why = e;
            if (!text)
                shl_fail(&c->why, SHL_ENOMEM, "result", "out of memory");
        }
        __atomic_store_n(&o->stop, 1, __ATOMIC_RELAXED); /* a batch the store loses is no batch */
    }
    free(text);
    pthread_mutex_lock(&o->lock);
    o->done++;
    double now = wall_now();
    if (now - o->last_pub >= PROGRESS_EVERY_S || o->done == o->runs) {
        o->last_pub = now;
        publish(o, c->id, "running", o->done, o->runs, eta(o));
    }
    pthread_mutex_unlock(&o->lock);
}

/* Every stored seed of rehearsal id, in seed order, into out[0..runs-1]; SHL_EINVAL
 * when a seed is missing or out of place. */
static shl_code stored_results(rj *o, int64_t id, uint64_t first_seed, int runs, grp_summary *out, shl_err *e)
{
    char *text = NULL;
    shl_code rc = db_rehearsal_runs(o->d, id, 0, 0, &text, e);
    json_t *arr = rc ? NULL : json_loads(text, 0, NULL);
    free(text);
    if (!rc && (!json_is_array(arr) || (int)json_array_size(arr) != runs))
        rc = shl_fail(e, SHL_EINVAL, "runs", "%d of %d seeds stored", arr ? (int)json_array_size(arr) : 0, runs);
    for (int i = 0; !rc && i < runs; i++) {
        uint64_t seed;
        rc = reh_seed_parse(json_array_get(arr, (size_t)i), &seed, &out[i], e);
        if (!rc && seed != first_seed + (uint64_t)i)
            rc = shl_fail(e, SHL_EINVAL, "seed", "seed %llu stored where %llu belongs", (unsigned long long)seed,
                          (unsigned long long)(first_seed + (uint64_t)i));
    }
    json_decref(arr);
    return rc;
}

/* ---- under mpirun ------------------------------------------------------------------- */

static shl_code write_file(const char *path, const char *text, shl_err *e)
{
    FILE *f = fopen(path, "w");
    size_t n = strlen(text);
    int ok = f && fwrite(text, 1, n, f) == n;
    if (f && fclose(f) != 0)
        ok = 0;
    return ok ? SHL_OK : shl_fail(e, SHL_EINVAL, "mpi", "cannot write %s: %s", path, strerror(errno));
}

static char *read_file(const char *path, long max, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    char *buf = malloc((size_t)max + 1);
    size_t n = buf ? fread(buf, 1, (size_t)max + 1, f) : 0;
    fclose(f);
    if (!buf || n > (size_t)max) {
        free(buf);
        return NULL;
    }
    buf[n] = '\0';
    if (len)
        *len = n;
    return buf;
}

/* The first line of mpirun's or the ranks' complaints that says something (its
 * banners are rows of dashes), for the job's error. */
static void first_line(const char *path, char *out, size_t n)
{
    char *t = read_file(path, 1 << 20, NULL);
    out[0] = '\0';
    for (char *line = t, *next; line && *line && !out[0]; line = next) {
        next = strchr(line, '\n');
        if (next)
            *next++ = '\0';
        while (*line == ' ' || *line == '\t')
            line++;
        if (*line && *line != '-')
            snprintf(out, n, "%s", line);
    }
    free(t);
}

static void remove_dir(const char *dir)
{
    static const char *const names[] = {"plan.json", "runs.json", "stdout", "stderr"};
    char p[PATH_MAX + 16];
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        snprintf(p, sizeof p, "%s/%s", dir, names[i]);
        unlink(p);
    }
    rmdir(dir);
}

/* mpirun … shoal montecarlo PLAN --runs N --seed S [--faults F] --json-runs OUT, to its
 * end or a stop; then its seeds into the store. */
static shl_code fly_mpi(rj *o, int64_t id, const db_rehearsal *rh, const char *plan_json, shl_err *e)
{
    char dir[] = "/tmp/shoald-rehearsal-XXXXXX";
    if (!mkdtemp(dir))
        return shl_fail(e, SHL_EINVAL, "mpi", "cannot make a work folder in /tmp: %s", strerror(errno));
    char plan[PATH_MAX], out[PATH_MAX], so[PATH_MAX], se[PATH_MAX];
    snprintf(plan, sizeof plan, "%s/plan.json", dir);
    snprintf(out, sizeof out, "%s/runs.json", dir);
    snprintf(so, sizeof so, "%s/stdout", dir);
    snprintf(se, sizeof se, "%s/stderr", dir);
    shl_code rc = write_file(plan, plan_json, e);
    if (rc) {
        remove_dir(dir);
        return rc;
    }
    char n_ranks[16], n_runs[16], seed[32], venv[PATH_MAX + 32];
    snprintf(n_ranks, sizeof n_ranks, "%d", o->mpi_ranks);
    snprintf(n_runs, sizeof n_runs, "%d", rh->runs);
    snprintf(seed, sizeof seed, "%llu", (unsigned long long)rh->first_seed);
    snprintf(venv, sizeof venv, "SHOAL_VEHICLE_DIR=%s", o->vehicle_dir);
    const char *argv[24];
    int k = 0;
    argv[k++] = "mpirun";
    argv[k++] = "--hostfile";
    argv[k++] = o->hostfile;
    argv[k++] = "-n";
    argv[k++] = n_ranks;
    argv[k++] = "-x";
    argv[k++] = "SHOAL_VEHICLE_DIR";
    argv[k++] = o->shoal_bin;
    argv[k++] = "montecarlo";
    argv[k++] = plan;
    argv[k++] = "--runs";
    argv[k++] = n_runs;
    argv[k++] = "--seed";
    argv[k++] = seed;
    if (rh->faults && rh->faults[0]) {
        argv[k++] = "--faults";
        argv[k++] = rh->faults;
    }
    argv[k++] = "--json-runs";
    argv[k++] = out;
    argv[k] = NULL;
    /* posix_spawn, not fork: shoald has threads, and a forked child may only call
     * async-signal-safe functions before exec. Its own process group, so a stop reaches
     * every rank; the environment with SHOAL_VEHICLE_DIR (passed on by -x). */
    extern char **environ;
    size_t ne = 0;
    while (environ[ne])
        ne++;
    char **envp = calloc(ne + 2, sizeof *envp);
    posix_spawn_file_actions_t fa;
    posix_spawnattr_t at;
    posix_spawn_file_actions_init(&fa);
    posix_spawnattr_init(&at);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 1, so, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    posix_spawn_file_actions_addopen(&fa, 2, se, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    posix_spawnattr_setpgroup(&at, 0);
    posix_spawnattr_setflags(&at, POSIX_SPAWN_SETPGROUP);
    pid_t pid = 0;
    int serr = ENOMEM;
    if (envp) {
        size_t k2 = 0;
        for (size_t i = 0; i < ne; i++)
            if (strncmp(environ[i], "SHOAL_VEHICLE_DIR=", 18))
                envp[k2++] = environ[i];
        envp[k2++] = venv;
        envp[k2] = NULL;
        serr = posix_spawnp(&pid, "mpirun", &fa, &at, (char *const *)argv, envp);
    }
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&at);
    free(envp);
    if (serr != 0) {
        remove_dir(dir);
        return shl_fail(e, SHL_EINVAL, "mpi", "cannot start mpirun: %s", strerror(serr));
    }
    pthread_mutex_lock(&o->lock);
    o->child = pid;
    pthread_mutex_unlock(&o->lock);
    int status = 0;
    double term_at = 0;
    for (;;) {
        pid_t w = waitpid(pid, &status, WNOHANG);
        if (w == pid || (w < 0 && errno != EINTR))
            break;
        if (__atomic_load_n(&o->stop, __ATOMIC_RELAXED)) {
            double now = wall_now();
            if (!term_at) {
                term_at = now;
                kill(-pid, SIGTERM);
            } else if (now - term_at > STOP_GRACE_S) {
                kill(-pid, SIGKILL);
            }
        }
        struct timespec ts = {0, 50 * 1000000L};
        nanosleep(&ts, NULL);
    }
    pthread_mutex_lock(&o->lock);
    o->child = 0;
    pthread_mutex_unlock(&o->lock);
    if (term_at) {
        remove_dir(dir);
        return shl_fail(e, SHL_ESTATE, "stop", "stopped: mpirun ended");
    }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        char why[200];
        first_line(se, why, sizeof why);
        remove_dir(dir);
        return shl_fail(e, SHL_EINVAL, "mpi", "mpirun %s %d%s%s",
                        WIFEXITED(status) ? "exited with status" : "was killed by signal",
                        WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status), why[0] ? ": " : "", why);
    }
    size_t len = 0;
    char *text = read_file(out, OUT_MAX, &len);
    json_t *root = text ? json_loadb(text, len, 0, NULL) : NULL;
    free(text);
    remove_dir(dir);
    json_t *list = json_object_get(root, "runs");
    if (!json_is_array(list) || (int)json_array_size(list) != rh->runs)
        rc = shl_fail(e, SHL_EINVAL, "mpi", "shoal montecarlo wrote %s", list ? "another number of seeds" : "no seeds");
    for (int i = 0; !rc && i < rh->runs; i++) {
        char *one = json_dumps(json_array_get(list, (size_t)i), JSON_COMPACT | JSON_PRESERVE_ORDER);
        uint64_t s = rh->first_seed + (uint64_t)i;
        rc = one ? db_rehearsal_add_run(o->d, id, s, one, e) : shl_fail(e, SHL_ENOMEM, "result", "out of memory");
        free(one);
    }
    json_decref(root);
    if (!rc) {
        pthread_mutex_lock(&o->lock);
        o->done = rh->runs;
        pthread_mutex_unlock(&o->lock);
    }
    return rc;
}

/* ---- a job -------------------------------------------------------------------------- */

static void end_job(rj *o, int64_t id, const char *state, const char *summary, const char *error)
{
    shl_err e;
    shl_err_clear(&e);
    (void)db_rehearsal_set_state(o->d, id, state, summary, error, &e);
    pthread_mutex_lock(&o->lock);
    publish(o, id, state, o->done, o->runs, 0);
    o->cur = 0;
    pthread_mutex_unlock(&o->lock);
}

static void fly(rj *o, int64_t id)
{
    db_rehearsal rh;
    shl_err e;
    shl_err_clear(&e);
    if (db_rehearsal_get(o->d, id, &rh, &e) != SHL_OK)
        return;
    if (strcmp(rh.state, "queued")) { /* stopped while it waited */
        db_rehearsal_free(&rh);
        return;
    }
    pthread_mutex_lock(&o->lock);
    o->done = 0;
    o->runs = rh.runs;
    o->t0 = o->last_pub = wall_now();
    int stopped_early = o->stop;
    pthread_mutex_unlock(&o->lock);
    if (stopped_early) {
        end_job(o, id, "stopped", NULL, "stopped before it started");
        db_rehearsal_free(&rh);
        return;
    }
    (void)db_rehearsal_set_state(o->d, id, "running", NULL, NULL, &e);
    pthread_mutex_lock(&o->lock);
    publish(o, id, "running", 0, rh.runs, NAN);
    pthread_mutex_unlock(&o->lock);

    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    veh_model *vm = malloc(sizeof *vm);
    grp_summary *out = calloc((size_t)rh.runs, sizeof *out);
    ctl_autopilot_def ap;
    char *plan_json = NULL;
    shl_code rc = m && p && vm && out ? SHL_OK : shl_fail(&e, SHL_ENOMEM, "rehearsal", "out of memory");
    if (!rc)
        rc = rm_load_plan(o->d, o->vehicle_dir, rh.plan_id, m, p, vm, &ap, &plan_json, &e);
    bat_job j = {.m = m, .p = p, .vm = vm, .ap = &ap, .runs = rh.runs, .out = out, .threads = o->threads,
                 .nice = o->nice, .stop = &o->stop};
    j.base = grp_def_default(rh.first_seed);
    j.base.threat_rules = &o->threat;
    if (!rc && rh.faults && rh.faults[0])
        rc = rep_parse_faults(rh.faults, p->n_vehicles, &j.base, &e);
    double t0 = wall_now();
    int ranks = 1, threads = o->threads;
    if (!rc && o->hostfile[0]) {
        rc = fly_mpi(o, id, &rh, plan_json, &e);
        ranks = o->mpi_ranks;
        threads = 0; /* each rank chose its own */
    } else if (!rc) {
        seed_ctx c = {.o = o, .id = id, .first_seed = rh.first_seed};
        j.on_seed = on_seed;
        j.ctx = &c;
        rc = bat_run(&j, NULL, &e);
        if (c.store_failed) {
            e = c.why;
            rc = e.code ? e.code : SHL_EINVAL;
        }
    }
    double wall = wall_now() - t0;
    int quitting;
    pthread_mutex_lock(&o->lock);
    quitting = o->quit;
    pthread_mutex_unlock(&o->lock);
    if (rc == SHL_ESTATE && !strcmp(e.field, "stop")) {
        end_job(o, id, quitting ? "interrupted" : "stopped", NULL,
                quitting ? "the server stopped during the rehearsal" : NULL);
    } else if (rc) {
        char msg[400];
        snprintf(msg, sizeof msg, "%s%s%s", e.field, e.field[0] ? ": " : "", e.msg);
        end_job(o, id, "failed", NULL, msg);
    } else {
        /* the summary from the store, so it is the one an import of the same seeds gives */
        json_t *sum = NULL;
        if (stored_results(o, id, rh.first_seed, rh.runs, out, &e) == SHL_OK)
            sum = reh_summary_json(m->name, p, rh.runs, rh.first_seed, out, ranks, threads, wall);
        char *text = sum ? json_dumps(sum, JSON_COMPACT | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10)) : NULL;
        json_decref(sum);
        if (text)
            end_job(o, id, "finished", text, NULL);
        else
            end_job(o, id, "failed", NULL, e.msg[0] ? e.msg : "out of memory building the summary");
        free(text);
    }
    free(plan_json);
    free(out);
    free(vm);
    free(p);
    free(m);
    db_rehearsal_free(&rh);
}

static void *job_thread(void *arg)
{
    rj *o = arg;
    pthread_mutex_lock(&o->lock);
    for (;;) {
        while (!o->quit && o->n_queue == 0)
            pthread_cond_wait(&o->wake, &o->lock);
        if (o->quit)
            break;
        int64_t id = o->queue[0];
        memmove(o->queue, o->queue + 1, (size_t)(--o->n_queue) * sizeof o->queue[0]);
        /* flying from here on for rj_stop and rj_live, so no stop falls between */
        o->stop = 0;
        o->cur = id;
        o->done = o->runs = 0;
        pthread_mutex_unlock(&o->lock);
        fly(o, id);
        pthread_mutex_lock(&o->lock);
        o->cur = 0;
    }
    pthread_mutex_unlock(&o->lock);
    return NULL;
}

/* ---- the API ------------------------------------------------------------------------ */

rj *rj_create(db *d, hub *h, const rj_opts *opt, shl_err *e)
{
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    int threads = opt->threads ? opt->threads : (int)(cores > 1 ? cores - 1 : 1);
    if (threads < 1 || threads > 64) {
        shl_fail(e, SHL_EINVAL, "rehearsal_threads", "must be 1..64, got %d", threads);
        return NULL;
    }
    if (opt->nice < 0 || opt->nice > 19) {
        shl_fail(e, SHL_EINVAL, "rehearsal_nice", "must be 0..19, got %d", opt->nice);
        return NULL;
    }
    if (opt->max_queued < 1 || opt->max_queued > MAX_QUEUE) {
        shl_fail(e, SHL_EINVAL, "rehearsal_queue", "must be 1..%d, got %d", MAX_QUEUE, opt->max_queued);
        return NULL;
    }
    int mpi = opt->mpi_hostfile && opt->mpi_hostfile[0];
    if (mpi && access(opt->mpi_hostfile, R_OK) != 0) {
        shl_fail(e, SHL_EINVAL, "mpi_hostfile", "cannot read %s: %s", opt->mpi_hostfile, strerror(errno));
        return NULL;
    }
    if (mpi && (opt->mpi_ranks < 1 || opt->mpi_ranks > 1024)) {
        shl_fail(e, SHL_EINVAL, "mpi_ranks", "must be 1..1024 with --mpi-hostfile, got %d", opt->mpi_ranks);
        return NULL;
    }
    rj *o = calloc(1, sizeof *o);
    if (!o) {
        shl_fail(e, SHL_ENOMEM, "rehearsals", "out of memory");
        return NULL;
    }
    o->d = d;
    o->h = h;
    o->threads = threads;
    o->nice = opt->nice;
    o->max_queued = opt->max_queued;
    o->mpi_ranks = opt->mpi_ranks;
    snprintf(o->hostfile, sizeof o->hostfile, "%s", mpi ? opt->mpi_hostfile : "");
    snprintf(o->vehicle_dir, sizeof o->vehicle_dir, "%s", opt->vehicle_dir);
    if (opt->shoal_bin && opt->shoal_bin[0]) {
        snprintf(o->shoal_bin, sizeof o->shoal_bin, "%s", opt->shoal_bin);
    } else {
        /* beside shoald (build/ holds both; so does an install's bin/) */
        char exe[PATH_MAX];
        ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
        exe[n > 0 ? n : 0] = '\0';
        char *slash = strrchr(exe, '/');
        if (slash)
            slash[1] = '\0';
        snprintf(o->shoal_bin, sizeof o->shoal_bin, "%.*sshoal", PATH_MAX - 8, slash ? exe : "./");
    }
    if (mpi && access(o->shoal_bin, X_OK) != 0) {
        shl_fail(e, SHL_EINVAL, "shoal_bin", "cannot run %s (mpirun starts it on every host): %s", o->shoal_bin,
                 strerror(errno));
        free(o);
        return NULL;
    }
    if (vdir_load_rules(opt->rules_dir, "threat", &o->threat, e) != SHL_OK) {
        free(o);
        return NULL;
    }
    pthread_mutex_init(&o->lock, NULL);
    pthread_cond_init(&o->wake, NULL);
    if (pthread_create(&o->thread, NULL, job_thread, o) != 0) {
        pthread_cond_destroy(&o->wake);
        pthread_mutex_destroy(&o->lock);
        free(o);
        shl_fail(e, SHL_ENOMEM, "rehearsals", "cannot start the rehearsal thread");
        return NULL;
    }
    return o;
}

shl_code rj_start(rj *o, int64_t id, shl_err *e)
{
    pthread_mutex_lock(&o->lock);
    shl_code rc = SHL_OK;
    if (o->n_queue >= o->max_queued)
        rc = shl_fail(e, SHL_ERANGE, "rehearsals", "%d rehearsals are waiting already: try again when one has ended",
                      o->n_queue);
    else
        o->queue[o->n_queue++] = id;
    if (!rc) {
        publish(o, id, "queued", 0, 0, NAN);
        pthread_cond_signal(&o->wake);
    }
    pthread_mutex_unlock(&o->lock);
    return rc;
}

shl_code rj_stop(rj *o, int64_t id, shl_err *e)
{
    pthread_mutex_lock(&o->lock);
    if (o->cur == id) {
        __atomic_store_n(&o->stop, 1, __ATOMIC_RELAXED);
        pthread_mutex_unlock(&o->lock);
        return SHL_OK;
    }
    int at = -1;
    for (int i = 0; i < o->n_queue; i++)
        if (o->queue[i] == id)
            at = i;
    if (at < 0) {
        pthread_mutex_unlock(&o->lock);
        return shl_fail(e, SHL_ESTATE, "id", "rehearsal %lld is neither queued nor flying", (long long)id);
    }
    memmove(o->queue + at, o->queue + at + 1, (size_t)(o->n_queue - at - 1) * sizeof o->queue[0]);
    o->n_queue--;
    pthread_mutex_unlock(&o->lock);
    shl_err se;
    shl_err_clear(&se);
    (void)db_rehearsal_set_state(o->d, id, "stopped", NULL, "stopped before it started", &se);
    pthread_mutex_lock(&o->lock);
    publish(o, id, "stopped", 0, 0, NAN);
    pthread_mutex_unlock(&o->lock);
    return SHL_OK;
}

json_t *rj_live(rj *o, int64_t id)
{
    json_t *j = NULL;
    pthread_mutex_lock(&o->lock);
    if (o->cur == id) {
        double t = eta(o);
        j = json_pack("{s:s,s:i,s:i,s:s,s:o}", "state", "running", "done", o->done, "runs", o->runs, "where",
                      rj_where(o), "eta_s", isfinite(t) ? json_real(t) : json_null());
    } else {
        for (int i = 0; i < o->n_queue && !j; i++)
            if (o->queue[i] == id)
                j = json_pack("{s:s,s:i,s:s}", "state", "queued", "ahead", i + (o->cur ? 1 : 0), "where",
                              rj_where(o));
    }
    pthread_mutex_unlock(&o->lock);
    return j;
}

void rj_counts(rj *o, int *flying, int *queued)
{
    pthread_mutex_lock(&o->lock);
    *flying = o->cur != 0;
    *queued = o->n_queue;
    pthread_mutex_unlock(&o->lock);
}

void rj_destroy(rj *o)
{
    if (!o)
        return;
    pthread_mutex_lock(&o->lock);
    o->quit = 1;
    __atomic_store_n(&o->stop, 1, __ATOMIC_RELAXED);
    pthread_cond_signal(&o->wake);
    pthread_mutex_unlock(&o->lock);
    pthread_join(o->thread, NULL);
    pthread_cond_destroy(&o->wake);
    pthread_mutex_destroy(&o->lock);
    free(o);
}
