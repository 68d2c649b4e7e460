/* SPDX-License-Identifier: MIT
 * bench_main.c — `make bench`: vehicle-steps per second of each shipped vehicle file,
 * RK4 at dt 0.02 s with the rudder over and a current on (issue 24's target is
 * ≥ 2,000,000 per second on one core, issue 1's was 1,000,000), then the fuzzy
 * regulator, planning and group runs. Timing lives here, never in the tests. */
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../engine/env.h"
#include "../engine/fuzzy.h"
#include "../engine/group.h"
#include "../engine/mission.h"
#include "../engine/plan.h"
#include "../engine/vehicle.h"
#include "../engine/vfile.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* CPU time of this thread: on a machine shared with other jobs (and without hardware
 * counters, as in a VM) it barely depends on the load, where wall time does. Both are
 * printed; the targets are judged on the best wall figure of a round. */
static double cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static veh_model model;

static int bench_vehicle(const char *dir, const char *file, double *rate, double *cpu_rate)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, file);
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    char *buf = malloc(VFILE_MAX_BYTES + 1);
    size_t n = fread(buf, 1, VFILE_MAX_BYTES + 1, f);
    fclose(f);
    veh_def def;
    shl_err e;
    if (vfile_parse(buf, n, &def, NULL, &e) || veh_model_init(&model, &def, &e)) {
        fprintf(stderr, "bench: %s: %s: %s\n", path, e.field, e.msg);
        free(buf);
        return -1;
    }
    free(buf);
    env_def ed = env_def_default();
    ed.rho_kgm3 = def.rho_kgm3;
    ed.n_layers = 1;
    ed.layers[0].speed_mps = 0.5;
    ed.layers[0].toward_rad = 1.0;
    env en;
    env_init(&en, &ed, 0.02, NULL);
    veh_cmd c;
    memset(&c, 0, sizeof c);
    c.mode = VEH_CMD_RPM;
    c.rpm = 1200;
    c.delta_rad[VEH_RUDDER] = 0.15;
    /* Many short runs from a state in the turn, so the measured work is the same every
     * round and the vehicle never leaves its operating envelope. */
    veh_state start = veh_state_at_rest(30, 0);
    for (int k = 0; k < 5000; k++)
        veh_step(&model, &en, &c, 0.02, &start);
    const long steps = 200000;
    double best = 0, best_cpu = 0, sink = 0;
    for (int round = 0; round < 5; round++) {
        veh_state s = start;
        double t0 = now_s(), c0 = cpu_s();
        for (long k = 0; k < steps; k++) {
            if (k % 10000 == 0)
                s = start;
            veh_step(&model, &en, &c, 0.02, &s);
        }
        double r = steps / (now_s() - t0), rc = steps / (cpu_s() - c0);
        sink += s.nu[0];
        best = r > best ? r : best;
        best_cpu = rc > best_cpu ? rc : best_cpu;
    }
    *rate = best;
    *cpu_rate = best_cpu;
    return sink != sink; /* keeps the loop from being optimised away */
}

static int cmp(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

static fz_system fzs;

/* Evaluations per second of the distance regulator (seed 000 Table 2.1) over a sweep of
 * inputs that keeps 1–4 rules firing, as in flight. Target ≥ 2,000,000/s. */
static int bench_fuzzy(void)
{
    FILE *f = fopen("engine/fuzzy/distance.fz", "rb");
    if (!f) {
        fprintf(stderr, "bench: cannot open engine/fuzzy/distance.fz\n");
        return -1;
    }
    char buf[FZ_MAX_BYTES + 1];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    shl_err e;
    if (fz_parse(buf, n, &fzs, &e)) {
        fprintf(stderr, "bench: distance.fz: %s: %s\n", e.field, e.msg);
        return -1;
    }
    const long evals = 2000000;
    double best = 0, sink = 0;
    for (int round = 0; round < 5; round++) {
        double t0 = now_s();
        for (long k = 0; k < evals; k++) {
            double in[2] = {-3.0 + 6.0 * (double)(k % 1000) / 1000.0,
                            -0.8 + 1.6 * (double)(k % 737) / 737.0}, out;
            fz_eval(&fzs, in, &out);
            sink += out;
        }
        double r = evals / (now_s() - t0);
        if (r > best)
            best = r;
    }
    printf("\nfuzzy distance regulator (Table 2.1, 20 rules, COG over %d points)\n", FZ_SAMPLES);
    printf("%-16s %14.0f %10.1f  %s\n", "evaluations/s", best, 1e9 / best,
           best >= 2e6 ? "met (target 2e6/s)" : "MISSED (target 2e6/s)");
    return sink != sink;
}

/* Planning the 20 km² example (200+ vertices, holes, 6 vehicles): parse, turning
 * radius and power from the vehicle model, coverage, split, legs. Target < 200 ms. */
static int bench_plan(void)
{
    const char *path = "examples/missions/holes-20km2.json";
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "bench: cannot open %s\n", path);
        return -1;
    }
    static char text[MSN_MAX_BYTES];
    size_t n = fread(text, 1, sizeof text, f);
    fclose(f);
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    msn_errors errs;
    shl_err e;
    int rc = -1;
    double best = INFINITY, t_parse = 0;
    for (int round = 0; round < 5; round++) {
        double t0 = now_s();
        if (msn_parse(text, n, m, &errs) != SHL_OK) {
            fprintf(stderr, "bench: %s: %s\n", errs.err[0].field, errs.err[0].msg);
            goto out;
        }
        double t1 = now_s();
        if (pln_plan_mission(m, &model, p, &e) != SHL_OK) {
            fprintf(stderr, "bench: plan: %s\n", e.msg);
            goto out;
        }
        double t2 = now_s();
        if (t2 - t0 < best) {
            best = t2 - t0;
            t_parse = t1 - t0;
        }
    }
    printf("\nplanning %s (%d vertices, %d vehicles, %d lanes, %d legs)\n", path,
           m->areas[0].poly.ring_start[m->areas[0].poly.n_rings], m->fleet.count, p->areas[0].lanes, p->n_legs);
    printf("%-16s %14.1f ms (parse %.1f ms)  %s\n", "wall time", best * 1e3, t_parse * 1e3,
           best < 0.2 ? "met (target 200 ms)" : "MISSED (target 200 ms)");
    rc = 0;
out:
    free(m);
    free(p);
    return rc;
}

/* Group execution of the example plans, full physics for every vehicle, one core: the
 * real-time factor (simulated / wall time) for 1, 2, 6 and 12 vehicles. Issue 5's target:
 * ≥ 2000× for 6 vehicles. */
static fz_system threat_rules;

static int load_threat_rules(void)
{
    static char buf[FZ_MAX_BYTES + 1];
    FILE *f = fopen("engine/fuzzy/threat.fz", "rb");
    size_t n = f ? fread(buf, 1, FZ_MAX_BYTES, f) : 0;
    if (f)
        fclose(f);
    shl_err e;
    if (!f || fz_parse(buf, n, &threat_rules, &e) != SHL_OK) {
        fprintf(stderr, "bench: cannot load engine/fuzzy/threat.fz\n");
        return -1;
    }
    return 0;
}

/* Group execution with everything on (comms, buoy, threat identifier, documentation
 * replans): the target is a 6-vehicle mission at ≥ 2,000× real time. */
static int bench_group(const char *vtext, size_t vlen)
{
    static const char *const names[] = {"convex", "three-areas", "holes-20km2", "holes-20km2"};
    static const int fleet[] = {0, 0, 0, 12}; /* 0: as the mission says */
    static char text[MSN_MAX_BYTES];
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    ctl_autopilot_def ap;
    shl_err e;
    int rc = -1;
    if (load_threat_rules() < 0)
        goto out;
    if (vfile_parse_autopilot(vtext, vlen, &model.def, &ap, &e) != SHL_OK) {
        fprintf(stderr, "bench: autopilot: %s\n", e.msg);
        goto out;
    }
    printf("\ngroup execution (6-DOF, autopilot, guidance on the estimate, acoustic net + buoy + radio, threat\n"
           "identifier, side-scan, documentation replans; seed 1; one core)\n");
    printf("%-16s %8s %12s %10s %12s %10s %10s  %s\n", "mission", "vehicles", "simulated", "wall", "x real time",
           "cpu", "x per cpu", "messages");
    for (int i = 0; i < 4; i++) {
        char path[128];
        snprintf(path, sizeof path, "examples/missions/%s.json", names[i]);
        FILE *f = fopen(path, "rb");
        size_t n = f ? fread(text, 1, sizeof text, f) : 0;
        if (f)
            fclose(f);
        msn_errors errs;
        int parsed = f && msn_parse(text, n, m, &errs) == SHL_OK;
        if (parsed && fleet[i])
            m->fleet.count = fleet[i];
        if (!parsed || pln_plan_mission(m, &model, p, &e) != SHL_OK) {
            fprintf(stderr, "bench: cannot plan %s\n", path);
            goto out;
        }
        grp_def d = grp_def_default(1);
        d.threat_rules = &threat_rules;
        grp_summary s;
        double t0 = now_s(), c0 = cpu_s();
        if (grp_run(m, p, &model, &ap, &d, &s, &e) != SHL_OK) {
            fprintf(stderr, "bench: run %s: %s\n", names[i], e.msg);
            goto out;
        }
        double wall = now_s() - t0, cpu = cpu_s() - c0;
        /* issue 24's targets: six vehicles at ≥ 5,000x real time on one core, twelve at
         * ≥ 2,500x (issue 5 asked 2,000x of six) */
        double target = p->n_vehicles == 6 ? 5000 : p->n_vehicles == 12 ? 2500 : 0;
        char verdict[48] = "";
        if (target > 0)
            snprintf(verdict, sizeof verdict, "  %s (target %.0fx)", s.duration_s / wall >= target ? "met" : "MISSED",
                     target);
        printf("%-16s %8d %10.1f h %8.2f s %12.0f %8.2f s %10.0f  %ld sent, %ld lost%s\n", names[i], p->n_vehicles,
               s.duration_s / 3600, wall, s.duration_s / wall, cpu, s.duration_s / cpu, s.messages_sent,
               s.messages_lost, verdict);
    }
    rc = 0;
out:
    free(m);
    free(p);
    return rc;
}

/* Which parts to run: none named = all; else any of "vehicles", "fuzzy", "plan",
 * "group" (for profiling one part: perf record -g build/bench_shoal vehicles). */
static int wanted(int argc, char **argv, const char *part)
{
    if (argc < 2)
        return 1;
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], part))
            return 1;
    return 0;
}

int main(int argc, char **argv)
{
    const char *dir = getenv("SHOAL_VEHICLE_DIR");
    if (!dir)
        dir = "engine/vehicles";
    int fails = 0;
    if (wanted(argc, argv, "vehicles")) {
        DIR *dp = opendir(dir);
        if (!dp) {
            fprintf(stderr, "bench: cannot open %s\n", dir);
            return 1;
        }
        char *names[64];
        int n = 0;
        struct dirent *de;
        while ((de = readdir(dp)) && n < 64) {
            size_t l = strlen(de->d_name);
            if (l > 5 && !strcmp(de->d_name + l - 5, ".json"))
                names[n++] = strdup(de->d_name);
        }
        closedir(dp);
        qsort(names, n, sizeof names[0], cmp);
        printf("vehicle-steps per second (RK4, dt 0.02 s, rudder 8.6 deg, current 0.5 m/s, one core, best of 5 x 200k;\n"
               "wall, and per second of this thread's CPU time)\n");
        printf("%-16s %14s %10s %14s %10s  %s\n", "vehicle", "steps/s", "ns/step", "steps/cpu-s", "cpu ns", "target 2e6/s");
        for (int i = 0; i < n; i++) {
            double rate = 0, cpu_rate = 0;
            if (bench_vehicle(dir, names[i], &rate, &cpu_rate) < 0) {
                fails++;
                free(names[i]);
                continue;
            }
            names[i][strlen(names[i]) - 5] = '\0';
            printf("%-16s %14.0f %10.1f %14.0f %10.1f  %s\n", names[i], rate, 1e9 / rate, cpu_rate, 1e9 / cpu_rate,
                   rate >= 2e6 ? "met" : "MISSED");
            free(names[i]);
        }
    }
    if (wanted(argc, argv, "fuzzy") && bench_fuzzy() < 0)
        fails++;
    /* the plan needs the remus100 model in `model` */
    if (wanted(argc, argv, "plan") || wanted(argc, argv, "group")) {
        FILE *f = fopen("engine/vehicles/remus100.json", "rb");
        char *buf = malloc(VFILE_MAX_BYTES + 1);
        size_t len = f ? fread(buf, 1, VFILE_MAX_BYTES, f) : 0;
        if (f)
            fclose(f);
        veh_def def;
        shl_err e;
        if (!f || vfile_parse(buf, len, &def, NULL, &e) || veh_model_init(&model, &def, &e) ||
            (wanted(argc, argv, "plan") && bench_plan() < 0) || (wanted(argc, argv, "group") && bench_group(buf, len) < 0))
            fails++;
        free(buf);
    }
    return fails ? 1 : 0;
}
