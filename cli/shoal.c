/* SPDX-License-Identifier: MIT
 * shoal.c — the `shoal` command-line tool: a thin user of engine/. It reads vehicle
 * files, parses flags, runs the engine and writes CSV and JSON; every check of user
 * input ends in a one-line error and exit code 2, so scripts can tell bad input from a
 * failed run (1).
 *
 *   shoal sim --vehicle NAME (--rpm N | --throttle U) [options]   manoeuvring run
 *   shoal vehicles                                                list vehicle files
 *   shoal vehicle NAME                                            a vehicle's model data */
#include <dirent.h>
#include <errno.h>
#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <pthread.h>
#include <time.h>
#include <unistd.h>

#include "../engine/env.h"
#include "../engine/fuzzy.h"
#include "../engine/scenario.h"
#include "../engine/sim.h"
#include "../engine/vehicle.h"
#include "../engine/vfile.h"
#include "../engine/mission.h"
#include "../engine/plan.h"
#include "../engine/group.h"
#include "../engine/export.h"
#include "../engine/import.h"
#include "../engine/gaps.h"
#include "identify.h"
#include "mcmpi.h"
#include "../engine/report.h"
#include "../engine/rehearse.h"
#include "../runtime/batch.h"
#include "../runtime/runner.h"
#include "../runtime/vdir.h"

#define D2R (M_PI / 180.0)
#define EXIT_USAGE 2

#define DIR_MAX (PATH_MAX + 64)

static void die_usage(const char *fmt, ...) __attribute__((format(printf, 1, 2), noreturn));

static void die_usage(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "shoal: ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\n");
    va_end(ap);
    exit(EXIT_USAGE);
}

static double parse_num(const char *flag, const char *s, double lo, double hi)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(v) || v < lo || v > hi) {
        fprintf(stderr, "shoal: %s: expected a number in %g..%g, got \"%s\"\n", flag, lo, hi, s);
        exit(EXIT_USAGE);
    }
    return v;
}

/* "A,B" or "A/B" → two numbers */
static void parse_pair(const char *flag, const char *s, char sep, double *a, double *b,
                       double lo1, double hi1, double lo2, double hi2)
{
    const char *p = strchr(s, sep);
    if (!p || strlen(s) > 64) {
        fprintf(stderr, "shoal: %s: expected two numbers separated by '%c', got \"%s\"\n", flag,
                sep, s);
        exit(EXIT_USAGE);
    }
    char first[80];
    snprintf(first, sizeof first, "%.*s", (int)(p - s), s);
    *a = parse_num(flag, first, lo1, hi1);
    *b = parse_num(flag, p + 1, lo2, hi2);
}

/* Directory of the shipped vehicle files: $SHOAL_VEHICLE_DIR, else ../engine/vehicles
 * beside the executable (build/shoal in a checkout). */
static void vehicle_dir(char *out, size_t n)
{
    const char *from_env = getenv("SHOAL_VEHICLE_DIR");
    if (from_env && *from_env) {
        snprintf(out, n, "%s", from_env);
        return;
    }
    char exe[PATH_MAX];
    ssize_t len = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n < sizeof exe + 32) {
        snprintf(out, n, "engine/vehicles");
        return;
    }
    if (len <= 0) {
        snprintf(out, n, "engine/vehicles");
        return;
    }
    exe[len] = '\0';
    char *slash = strrchr(exe, '/');
    if (slash)
        *slash = '\0';
    snprintf(out, n, "%s/../engine/vehicles", exe);
}

static char *read_file(const char *path, size_t limit, size_t *len)
{
    shl_err e;
    char *t = vdir_read(path, limit, len, &e);
    if (!t && e.code == SHL_ERANGE)
        errno = EFBIG;
    return t;
}

/* NAME as a directory and a file name: a path when it has a '/' or ends in .json, else
 * a shipped vehicle. vdir checks the name, so it cannot leave its directory. */
static void vehicle_where(const char *name, char *dir, size_t dn, char *base, size_t bn)
{
    size_t l = strlen(name);
    if (strchr(name, '/') || (l > 5 && strcmp(name + l - 5, ".json") == 0)) {
        const char *slash = strrchr(name, '/');
        snprintf(dir, dn, "%.*s", slash ? (int)(slash - name) : 1, slash ? name : ".");
        const char *file = slash ? slash + 1 : name;
        size_t fl = strlen(file);
        snprintf(base, bn, "%.*s", (int)(fl > 5 && !strcmp(file + fl - 5, ".json") ? fl - 5 : fl), file);
        return;
    }
    vehicle_dir(dir, dn);
    snprintf(base, bn, "%s", name);
}

static void load_vehicle_ap(const char *name, veh_model *m, vfile_info *info, ctl_autopilot_def *ap)
{
    char dir[DIR_MAX], base[VDIR_MAX_NAME + 8];
    vehicle_where(name, dir, sizeof dir, base, sizeof base);
    shl_err e;
    shl_err_clear(&e);
    if (vdir_load_vehicle(dir, base, m, info, ap, &e) != SHL_OK) {
        if (!strcmp(e.field, "vehicle"))
            fprintf(stderr, "shoal: --vehicle: %s%s\n", e.msg,
                    e.code == SHL_ENOTFOUND ? " (`shoal vehicles` lists them)" : "");
        else
            fprintf(stderr, "shoal: %s/%s.json: %s%s%s\n", dir, base, e.field, e.field[0] ? ": " : "", e.msg);
        exit(EXIT_USAGE);
    }
}

static void load_vehicle(const char *name, veh_model *m, vfile_info *info)
{
    load_vehicle_ap(name, m, info, NULL);
}

static void load_model(const char *name, veh_model *m, char *path, size_t path_len)
{
    load_vehicle_ap(name, m, NULL, NULL);
    char dir[DIR_MAX], base[VDIR_MAX_NAME + 8];
    vehicle_where(name, dir, sizeof dir, base, sizeof base);
    snprintf(path, path_len, "%s/%s.json", dir, base);
}

/* "D:S:T,D:S:T,…" → current layers, depths increasing */
static void parse_profile(const char *flag, const char *s, env_def *ed)
{
    if (strlen(s) > 1024)
        die_usage("%s: profile too long", flag);
    char buf[1100];
    snprintf(buf, sizeof buf, "%s", s);
    ed->n_layers = 0;
    char *save = NULL;
    for (char *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (ed->n_layers == ENV_MAX_LAYERS)
            die_usage("%s: at most %d layers", flag, ENV_MAX_LAYERS);
        char *c1 = strchr(tok, ':'), *c2 = c1 ? strchr(c1 + 1, ':') : NULL;
        if (!c1 || !c2)
            die_usage("%s: layer \"%s\" is not DEPTH:SPEED:TOWARD_DEG", flag, tok);
        *c1 = *c2 = '\0';
        env_layer *l = &ed->layers[ed->n_layers];
        l->depth_m = parse_num(flag, tok, 0, 11000);
        l->speed_mps = parse_num(flag, c1 + 1, 0, 10);
        l->toward_rad = parse_num(flag, c2 + 1, -360, 360) * D2R;
        if (ed->n_layers > 0 && !(l->depth_m > ed->layers[ed->n_layers - 1].depth_m))
            die_usage("%s: layer depths must increase", flag);
        ed->n_layers++;
    }
    if (ed->n_layers == 0)
        die_usage("%s: no layers given", flag);
}

/* The vehicle's autopilot section (exit 2 when it has none). */
static void load_autopilot(const char *name, veh_model *m, ctl_autopilot_def *ap)
{
    load_vehicle_ap(name, m, NULL, ap);
}

/* A rule file of engine/fuzzy (beside engine/vehicles). */
static void load_rules(const char *name, fz_system *s)
{
    char dir[DIR_MAX], rules[DIR_MAX + 16];
    vehicle_dir(dir, sizeof dir);
    snprintf(rules, sizeof rules, "%s/../fuzzy", dir);
    shl_err e;
    shl_err_clear(&e);
    if (vdir_load_rules(rules, name, s, &e) != SHL_OK) {
        fprintf(stderr, "shoal: %s/%s.fz: %s%s%s\n", rules, name, e.field, e.field[0] ? ": " : "", e.msg);
        exit(EXIT_USAGE);
    }
}

static json_t *num_or_null(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static void csv_sample(void *user, const sim_sample *s)
{
    FILE *f = user;
    fprintf(f, "%.4f", s->t_s);
    for (int i = 0; i < 6; i++)
        fprintf(f, ",%.9g", s->eta[i]);
    for (int i = 0; i < 6; i++)
        fprintf(f, ",%.9g", s->nu[i]);
    fprintf(f, ",%.6g,%.9g,%.9g\n", s->rpm, s->delta_r, s->delta_s);
}

static void usage_sim(FILE *f)
{
    fprintf(f,
            "usage: shoal sim --vehicle NAME (--rpm N | --throttle U) [options]\n"
            "  Starts from rest, runs straight until --execute-at, then applies the rudder\n"
            "  (or a zig-zag) and holds it: the ITTC turning-circle and zig-zag tests.\n"
            "  --vehicle NAME        a file of engine/vehicles (remus100, remus100-pvs, scanner)\n"
            "                        or a path to a vehicle .json file\n"
            "  --rpm N               propeller speed set point, rpm\n"
            "  --throttle U          motor signal in [-1, 1]\n"
            "  --rudder-deg D        rudder angle from the execute time (+ = turn to starboard)\n"
            "  --stern-deg S         stern-plane angle from the execute time (+ = nose down)\n"
            "  --autopilot depth[,heading]  the vehicle file's autopilot holds the start depth\n"
            "                        with the stern plane (the whole run) and the start heading\n"
            "                        with the rudder until the execute time: how an open-loop\n"
            "                        unstable vehicle such as remus100 is manoeuvred\n"
            "  --zigzag A/B          A deg rudder, reversed at each B deg change of heading\n"
            "  --execute-at T        execute time, s (default 100)\n"
            "  --duration T          length of the run, s (default: execute time + 300)\n"
            "  --dt DT               RK4 step, s (default 0.02)\n"
            "  --depth Z             initial depth, m (default 20)\n"
            "  --floor Z             sea-floor depth, m (default: none)\n"
            "  --current SPEED,TOWARD_DEG   uniform current, m/s and direction it flows toward\n"
            "  --current-profile D:SPEED:TOWARD_DEG,...   current layered in depth (m),\n"
            "                        interpolated between layers, held beyond them\n"
            "  --waves HS,TP         JONSWAP sea: significant height m, peak period s\n"
            "  --wind U10,FETCH_KM   JONSWAP sea grown by wind at 10 m over a fetch (seed 001)\n"
            "  --waves-toward DEG    direction the waves travel toward (default 0)\n"
            "  --rho KG_M3           water density (default: the vehicle file's)\n"
            "  --seed K              seed of the wave components' frequencies and phases (default 1)\n"
            "  --csv FILE            write t,x,y,z,phi,theta,psi,u,v,w,p,q,r,rpm,delta_r,delta_s\n"
            "                        (SI, radians; '-' for stdout)\n"
            "  --csv-every K         write every K-th step (default 1)\n"
            "  --summary             print the run's figures as one JSON object\n");
}

static int cmd_sim(int argc, char **argv)
{
    const char *vehicle = NULL, *csv = NULL;
    int have_rpm = 0, have_thr = 0, have_rudder = 0, have_zz = 0, want_summary = 0;
    int have_duration = 0, have_stern = 0;
    sim_def d = sim_def_default();
    env_def ed = env_def_default();
    ed.seed = 1;
    int have_rho = 0;
    for (int i = 2; i < argc; i++) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
#define NEED_VAL()                                                                            \
    do {                                                                                      \
        if (!v)                                                                               \
            die_usage("%s needs a value", a);                                                 \
        i++;                                                                                  \
    } while (0)
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage_sim(stdout);
            return 0;
        } else if (!strcmp(a, "--vehicle")) {
            NEED_VAL();
            vehicle = v;
        } else if (!strcmp(a, "--rpm")) {
            NEED_VAL();
            d.rpm = parse_num(a, v, -20000, 20000);
            d.mode = VEH_CMD_RPM;
            have_rpm = 1;
        } else if (!strcmp(a, "--throttle")) {
            NEED_VAL();
            d.throttle = parse_num(a, v, -1, 1);
            d.mode = VEH_CMD_MOTOR;
            have_thr = 1;
        } else if (!strcmp(a, "--rudder-deg")) {
            NEED_VAL();
            d.rudder_rad = parse_num(a, v, -90, 90) * D2R;
            have_rudder = 1;
        } else if (!strcmp(a, "--stern-deg")) {
            NEED_VAL();
            d.stern_rad = parse_num(a, v, -90, 90) * D2R;
            have_stern = 1;
        } else if (!strcmp(a, "--autopilot")) {
            NEED_VAL();
            if (strlen(v) > 32)
                die_usage("%s", "sim: --autopilot takes depth, heading or depth,heading");
            char buf[40];
            snprintf(buf, sizeof buf, "%s", v);
            for (char *sv = NULL, *tok = strtok_r(buf, ",", &sv); tok; tok = strtok_r(NULL, ",", &sv)) {
                if (!strcmp(tok, "depth"))
                    d.hold_depth = 1;
                else if (!strcmp(tok, "heading"))
                    d.hold_heading = 1;
                else
                    die_usage("sim: --autopilot: \"%s\" is not depth or heading", tok);
            }
            if (!d.hold_depth && !d.hold_heading)
                die_usage("%s", "sim: --autopilot takes depth, heading or depth,heading");
        } else if (!strcmp(a, "--execute-at")) {
            NEED_VAL();
            d.execute_s = parse_num(a, v, 0, 1e6);
        } else if (!strcmp(a, "--duration")) {
            NEED_VAL();
            d.duration_s = parse_num(a, v, 1e-3, 1e6);
            have_duration = 1;
        } else if (!strcmp(a, "--dt")) {
            NEED_VAL();
            d.dt_s = parse_num(a, v, 1e-4, 1);
        } else if (!strcmp(a, "--depth")) {
            NEED_VAL();
            d.depth_m = parse_num(a, v, 0, 11000);
        } else if (!strcmp(a, "--floor")) {
            NEED_VAL();
            ed.floor_m = parse_num(a, v, 0.1, 11000);
        } else if (!strcmp(a, "--current")) {
            NEED_VAL();
            double sp, to;
            parse_pair(a, v, ',', &sp, &to, 0, 10, -360, 360);
            ed.n_layers = 1;
            ed.layers[0].depth_m = 0;
            ed.layers[0].speed_mps = sp;
            ed.layers[0].toward_rad = to * D2R;
        } else if (!strcmp(a, "--current-profile")) {
            NEED_VAL();
            parse_profile(a, v, &ed);
        } else if (!strcmp(a, "--wind")) {
            NEED_VAL();
            double u10, fetch_km;
            parse_pair(a, v, ',', &u10, &fetch_km, 0.1, 50, 0.1, 2000);
            env_jonswap_from_wind(u10, fetch_km * 1000, &ed.wave_hs_m, &ed.wave_tp_s);
        } else if (!strcmp(a, "--waves-toward")) {
            NEED_VAL();
            ed.wave_toward_rad = parse_num(a, v, -360, 360) * D2R;
        } else if (!strcmp(a, "--waves")) {
            NEED_VAL();
            parse_pair(a, v, ',', &ed.wave_hs_m, &ed.wave_tp_s, 0, 20, 1, 30);
        } else if (!strcmp(a, "--seed")) {
            NEED_VAL();
            ed.seed = (uint64_t)parse_num(a, v, 0, 9007199254740992.0);
        } else if (!strcmp(a, "--csv")) {
            NEED_VAL();
            csv = v;
        } else if (!strcmp(a, "--csv-every")) {
            NEED_VAL();
            d.sample_every = (int)parse_num(a, v, 1, 1e6);
        } else if (!strcmp(a, "--summary")) {
            want_summary = 1;
        } else if (!strcmp(a, "--zigzag")) {
            NEED_VAL();
            double A, B;
            parse_pair(a, v, '/', &A, &B, 0.1, 90, 0.1, 180);
            d.zigzag = 1;
            d.zz_rudder_rad = A * D2R;
            d.zz_switch_rad = B * D2R;
            have_zz = 1;
        } else if (!strcmp(a, "--rho")) {
            NEED_VAL();
            ed.rho_kgm3 = parse_num(a, v, 900, 1100);
            have_rho = 1;
        } else {
            die_usage("sim: unknown option \"%s\" (shoal sim --help lists them)", a);
        }
#undef NEED_VAL
    }
    if (!vehicle)
        die_usage("%s", "sim: --vehicle NAME is required");
    if (have_rpm && have_thr)
        die_usage("%s", "sim: --rpm and --throttle conflict; give one");
    if (!have_rpm && !have_thr)
        die_usage("%s", "sim: give --rpm N or --throttle U");
    if (have_zz && have_rudder)
        die_usage("%s", "sim: --zigzag and --rudder-deg conflict; give one");
    if (have_stern && d.hold_depth)
        die_usage("%s", "sim: --stern-deg and --autopilot depth conflict; the autopilot flies the stern plane");
    if (!have_duration)
        d.duration_s = d.execute_s + 300;
    if (d.execute_s >= d.duration_s)
        die_usage("%s", "sim: --execute-at must be before the end of the run (--duration)");

    static veh_model model; /* large (foil tables): keep it off the stack */
    vfile_info info;
    static ctl_autopilot_def sim_ap;
    if (d.hold_depth || d.hold_heading) {
        load_vehicle_ap(vehicle, &model, &info, &sim_ap);
        d.ap = &sim_ap;
    } else {
        load_vehicle(vehicle, &model, &info);
    }
    if (!have_rho)
        ed.rho_kgm3 = model.def.rho_kgm3;
    if (d.depth_m > 0 && ed.floor_m > 0 && d.depth_m >= ed.floor_m)
        die_usage("%s", "sim: --depth must be above --floor");

    env en;
    shl_err e;
    shl_err_clear(&e);
    if (env_init(&en, &ed, d.dt_s, &e)) {
        fprintf(stderr, "shoal: sim: %s: %s\n", e.field, e.msg);
        return EXIT_USAGE;
    }
    FILE *out = NULL;
    if (csv) {
        out = strcmp(csv, "-") == 0 ? stdout : fopen(csv, "w");
        if (!out) {
            fprintf(stderr, "shoal: sim: cannot write %s: %s\n", csv, strerror(errno));
            return EXIT_USAGE;
        }
        fprintf(out, "t,x,y,z,phi,theta,psi,u,v,w,p,q,r,rpm,delta_r,delta_s\n");
    }
    sim_summary S;
    if (sim_run(&model, &en, &d, out ? csv_sample : NULL, out, &S, &e)) {
        fprintf(stderr, "shoal: sim: %s: %s\n", e.field, e.msg);
        if (out && out != stdout)
            fclose(out);
        return EXIT_USAGE;
    }
    if (out && out != stdout && fclose(out) != 0) {
        fprintf(stderr, "shoal: sim: writing %s failed: %s\n", csv, strerror(errno));
        return 1;
    }
    if (S.rpm_reached == 0) {
        const veh_prop_def *pp = &model.def.prop;
        if (d.rpm > pp->max_rpm)
            fprintf(stderr, "shoal: sim: warning: --rpm %.0f is beyond %s's max_rpm %.0f; the shaft held %.0f rpm\n",
                    d.rpm, model.def.name, pp->max_rpm, S.steady_rpm);
        else
            fprintf(stderr, "shoal: sim: warning: --rpm %.0f not reached: the motor at full signal "
                            "(%.2f N m) holds the shaft at %.0f rpm against the propeller's torque\n",
                    d.rpm, pp->motor_gain_Nm, S.steady_rpm);
    }
    if (want_summary) {
        json_t *j = json_object();
        json_object_set_new(j, "vehicle", json_string(model.def.name));
        json_object_set_new(j, "approach_speed_mps", num_or_null(S.approach_speed_mps));
        json_object_set_new(j, "steady_speed_mps", num_or_null(S.steady_speed_mps));
        json_object_set_new(j, "steady_yaw_rate_dps", num_or_null(S.steady_yaw_rate_dps));
        json_object_set_new(j, "steady_roll_deg", num_or_null(S.steady_roll_deg));
        json_object_set_new(j, "steady_pitch_deg", num_or_null(S.steady_pitch_deg));
        json_object_set_new(j, "turning_diameter_m", num_or_null(S.turning_diameter_m));
        json_object_set_new(j, "advance_m", num_or_null(S.advance_m));
        json_object_set_new(j, "transfer_m", num_or_null(S.transfer_m));
        json_object_set_new(j, "tactical_diameter_m", num_or_null(S.tactical_diameter_m));
        json_object_set_new(j, "speed_loss_ratio", num_or_null(S.speed_loss_ratio));
        json_object_set_new(j, "first_overshoot_deg", num_or_null(S.first_overshoot_deg));
        json_object_set_new(j, "second_overshoot_deg", num_or_null(S.second_overshoot_deg));
        json_object_set_new(j, "initial_turning_time_s", num_or_null(S.initial_turning_time_s));
        json_object_set_new(j, "final_depth_m", num_or_null(S.final_depth_m));
        json_object_set_new(j, "steady_window_from_s", num_or_null(S.steady_window_s));
        json_object_set_new(j, "bottom_contacts", json_integer(S.bottom_contacts));
        json_object_set_new(j, "surfacings", json_integer(S.surfacings));
        json_object_set_new(j, "steady_rpm", num_or_null(S.steady_rpm));
        json_object_set_new(j, "rpm_reached", S.rpm_reached < 0 ? json_null() : json_boolean(S.rpm_reached));
        char *txt = json_dumps(j, JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(6));
        printf("%s\n", txt);
        free(txt);
        json_decref(j);
    } else if (!out || out != stdout) {
        printf("%s: approach %.3f m/s, steady %.3f m/s, yaw rate %.3f deg/s, roll %.2f deg",
               model.def.name, S.approach_speed_mps, S.steady_speed_mps, S.steady_yaw_rate_dps,
               S.steady_roll_deg);
        if (isfinite(S.turning_diameter_m))
            printf(", turning diameter %.2f m", S.turning_diameter_m);
        if (isfinite(S.first_overshoot_deg))
            printf(", overshoots %.2f/%.2f deg", S.first_overshoot_deg, S.second_overshoot_deg);
        printf("\n");
    }
    return 0;
}

static void scn_csv_sample(void *user, const scn_sample *s)
{
    FILE *f = user;
    fprintf(f, "%.4f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", s->t_s, s->setpoint, s->value,
            s->rudder_rad * 180 / M_PI, s->stern_rad * 180 / M_PI, s->heading_rad * 180 / M_PI,
            s->depth_m, s->pitch_rad * 180 / M_PI, s->speed_mps);
}

static void pair_csv_sample(void *user, const scn_pair_sample *s)
{
    fprintf(user, "%.4f,%.6f,%.6f,%.6f,%s\n", s->t_s, s->distance_m, s->set_distance_m,
            s->control_deg, agt_mode_name(s->mode));
}

/* What the sine run says against seed 000's 0.5 m control accuracy, and why it misses
 * it when it does: the figures come from scn_run_pair. */
static void pair_miss_note(const scn_pair_summary *S, const scn_pair_def *pd, char *buf, size_t n)
{
    const char *ctl = pd->agent.controller == AGT_FUZZY ? "the fuzzy distance regulator (Table 2.1)"
                                                         : "the PD distance regulator (no integral)";
    if (!isfinite(S->miss_m)) {
        snprintf(buf, n, "no figure: the run is shorter than one period after the disturbance");
    } else if (S->miss_m <= 0) {
        snprintf(buf, n, "within the seed's 0.5 m after the first period (largest error %.2f m)",
                 S->max_error_after_first_period_m);
    } else {
        char need[64];
        if (isfinite(S->needed_error_m))
            snprintf(need, sizeof need, "only at an error of %.2f m", S->needed_error_m);
        else
            snprintf(need, sizeof need, "at no error up to 10 m");
        snprintf(buf, n,
                 "misses the seed's 0.5 m by %.2f m (largest error %.2f m after the first period, "
                 "%.0f %% of the time within 0.5 m): to follow the neighbour's sideways speed the "
                 "agent must hold a %.1f deg course deviation, which %s gives %s",
                 S->miss_m, S->max_error_after_first_period_m, 100 * S->within_band_frac,
                 S->needed_deviation_deg, ctl, need);
    }
}

static int run_pair_scenario(const char *name, const veh_model *m, const ctl_autopilot_def *ap,
                             const scn_rules *rules, env *en, const scn_pair_def *pd, FILE *out,
                             int want_summary)
{
    scn_pair_summary S;
    shl_err e;
    shl_code rc = scn_run_pair(m, ap, rules, en, pd, out ? pair_csv_sample : NULL, out, &S, &e);
    if (out && out != stdout)
        fclose(out);
    if (rc) {
        fprintf(stderr, "shoal: scenario: %s: %s\n", e.field, e.msg);
        return EXIT_USAGE;
    }
    const char *ctl = pd->agent.controller == AGT_FUZZY ? "fuzzy" : "pd";
    if (want_summary) {
        json_t *j = json_object();
        json_object_set_new(j, "scenario", json_string(name));
        json_object_set_new(j, "vehicle", json_string(m->def.name));
        json_object_set_new(j, "controller", json_string(ctl));
        json_object_set_new(j, "rms_distance_error_m", num_or_null(S.rms_distance_error_m));
        json_object_set_new(j, "max_overshoot_ratio", num_or_null(S.max_overshoot_ratio));
        json_object_set_new(j, "min_separation_m", num_or_null(S.min_separation_m));
        json_object_set_new(j, "settling_time_s", num_or_null(S.settling_time_s));
        json_object_set_new(j, "max_error_after_settling_m", num_or_null(S.max_error_after_settling_m));
        json_object_set_new(j, "settling_band_m", num_or_null(S.band_m));
        if (pd->kind == SCN_SINE) {
            json_object_set_new(j, "seed_accuracy_m", json_real(0.5));
            json_object_set_new(j, "max_error_after_first_period_m", num_or_null(S.max_error_after_first_period_m));
            json_object_set_new(j, "within_band_frac", num_or_null(S.within_band_frac));
            json_object_set_new(j, "miss_m", num_or_null(S.miss_m));
            json_object_set_new(j, "needed_deviation_deg", num_or_null(S.needed_deviation_deg));
            json_object_set_new(j, "needed_error_m", num_or_null(S.needed_error_m));
            char note[400];
            pair_miss_note(&S, pd, note, sizeof note);
            json_object_set_new(j, "note", json_string(note));
        }
        json_object_set_new(j, "rudder_sign_changes_per_min", num_or_null(S.rudder_sign_changes_per_min));
        json_object_set_new(j, "rudder_reversals_per_min", num_or_null(S.rudder_reversals_per_min));
        json_object_set_new(j, "rudder_mean_rate_dps", num_or_null(S.rudder_mean_rate_dps));
        json_object_set_new(j, "rudder_saturated_frac", num_or_null(S.rudder_saturated_frac));
        if (pd->agent.controller == AGT_FUZZY)
            json_object_set_new(j, "course_inputs", json_string(AGT_COURSE_READING));
        char *txt = json_dumps(j, JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(6));
        printf("%s\n", txt);
        free(txt);
        json_decref(j);
    } else if (!out || out != stdout) {
        printf("%s %s (%s): rms error %.3f m, overshoot %.1f %%, min separation %.2f m, settling %.1f s\n",
               name, m->def.name, ctl, S.rms_distance_error_m, 100 * S.max_overshoot_ratio,
               S.min_separation_m, S.settling_time_s);
    }
    return 0;
}

static void formation_csv_sample(void *user, const scn_formation_sample *s)
{
    fprintf(user, "%.3f,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%s,%d\n", s->t_s, s->vehicle, s->x, s->y,
            s->z, s->psi * 180 / M_PI, s->speed_mps, s->offset_error_m, s->threat,
            thr_level_name(s->level), s->emergency);
}

static int run_formation_scenario(const veh_model *m, const ctl_autopilot_def *ap,
                                  const scn_rules *rules, env *en, const scn_formation_def *fd,
                                  FILE *out, int want_summary)
{
    scn_formation_summary S;
    shl_err e;
    shl_code rc = scn_run_formation(m, ap, rules, en, fd, out ? formation_csv_sample : NULL, out, &S, &e);
    if (out && out != stdout)
        fclose(out);
    if (rc) {
        fprintf(stderr, "shoal: scenario: %s: %s\n", e.field, e.msg);
        return EXIT_USAGE;
    }
    const char *ctl = fd->follower.controller == AGT_FUZZY ? "fuzzy" : "pd";
    if (want_summary) {
        json_t *j = json_object();
        json_object_set_new(j, "scenario", json_string("formation"));
        json_object_set_new(j, "vehicle", json_string(m->def.name));
        json_object_set_new(j, "controller", json_string(ctl));
        json_object_set_new(j, "rms_offset_error_m", num_or_null(S.rms_offset_error_m));
        json_object_set_new(j, "max_offset_error_m", num_or_null(S.max_offset_error_m));
        json_object_set_new(j, "min_separation_m", num_or_null(S.min_separation_m));
        json_object_set_new(j, "safety_radius_m", num_or_null(fd->threat.safety_radius_m));
        json_object_set_new(j, "max_threat", num_or_null(S.max_threat));
        json_object_set_new(j, "threat_events", json_integer(S.threat_events));
        json_object_set_new(j, "emergency_s", num_or_null(S.emergency_steps * fd->dt_s));
        char *txt = json_dumps(j, JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(6));
        printf("%s\n", txt);
        free(txt);
        json_decref(j);
    } else if (!out || out != stdout) {
        printf("formation %s (%s): rms offset error %.3f m, max %.2f m, min separation %.2f m\n",
               m->def.name, ctl, S.rms_offset_error_m, S.max_offset_error_m, S.min_separation_m);
    }
    return 0;
}

static void usage_scenario(FILE *f)
{
    fprintf(f,
            "usage: shoal scenario NAME [--vehicle NAME] [--controller fuzzy|pd] [--csv FILE] [--summary]\n"
            "  heading-step   a 30 deg heading step at cruise (seed 001 7.2)\n"
            "  depth-step     a 2.25 m depth step at cruise (seed 001 7.3, Fig. 11)\n"
            "  adhesion       a neighbour closes in by 5 m; restore the set distance (seed 000 Fig. 2.12)\n"
            "  cohesion       the neighbour moves 6 m away; close in again (Fig. 2.13)\n"
            "  sine           the neighbour follows a sine, 10 m amplitude, 120 s period (Fig. 2.14)\n"
            "  formation      a leader and two followers through a 90 deg turn\n"
            "  --formation F      formation: line-abreast (default), column, echelon\n"
            "  --spacing M        formation spacing (default 15 m)\n"
            "  --turn-deg D       formation: the leader's turn (default 90)\n"
            "  --vehicle NAME     default remus100\n"
            "  --controller C     pd: the classical autopilot of the vehicle file;\n"
            "                     fuzzy: seed 000's course regulator (heading) or depth.fz (depth)\n"
            "  --rpm N            cruise rpm (default 1500)\n"
            "  --step X           step size: degrees for heading-step, metres for depth-step\n"
            "  --duration T       seconds (default 240; the step comes at 60 s)\n"
            "  --lead S           yaw-rate lead T_d of the fuzzy course regulator (default 2 s)\n"
            "  --set-distance M   agent scenarios: set distance to the neighbour (default 10 m)\n"
            "  --speed V          agent scenarios: group speed (default 1.5 m/s)\n"
            "  --seed K           agent scenarios: seed of the distance-sensor noise\n"
            "  --pd-gains KP,KD   agent scenarios, pd: deg per m and deg per m/s (default 20,80)\n"
            "  --csv FILE         steps: t,setpoint,value,rudder_deg,stern_deg,heading_deg,depth_m,pitch_deg,speed_mps\n"
            "                     (setpoint and value in rad for heading-step, m for depth-step);\n"
            "                     agent scenarios: t,distance_m,set_distance_m,control_deg,mode\n"
            "  --summary          the scenario's figures as one JSON object\n");
}

static int cmd_scenario(int argc, char **argv)
{
    if (argc < 3 || !strcmp(argv[2], "--help") || !strcmp(argv[2], "-h")) {
        usage_scenario(argc < 3 ? stderr : stdout);
        return argc < 3 ? EXIT_USAGE : 0;
    }
    const char *name = argv[2], *vehicle = "remus100", *csv = NULL;
    scn_kind kind = SCN_HEADING_STEP;
    scn_pair_kind pkind = SCN_ADHESION;
    int pair = 0;
    if (!strcmp(name, "heading-step"))
        kind = SCN_HEADING_STEP;
    else if (!strcmp(name, "depth-step"))
        kind = SCN_DEPTH_STEP;
    else if (!strcmp(name, "adhesion"))
        pair = 1, pkind = SCN_ADHESION;
    else if (!strcmp(name, "cohesion"))
        pair = 1, pkind = SCN_COHESION;
    else if (!strcmp(name, "sine"))
        pair = 1, pkind = SCN_SINE;
    else if (!strcmp(name, "formation"))
        pair = 2;
    else
        die_usage("scenario: unknown scenario \"%s\" (heading-step, depth-step, adhesion, cohesion, sine, formation)", name);
    scn_formation_def fd = scn_formation_def_default();
    scn_def d = scn_def_default(kind);
    scn_pair_def pd = scn_pair_def_default(pkind);
    int want_summary = 0;
    for (int i = 3; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--summary")) {
            want_summary = 1;
            continue;
        }
        if (!v)
            die_usage("%s needs a value", a);
        i++;
        if (!strcmp(a, "--vehicle"))
            vehicle = v;
        else if (!strcmp(a, "--controller")) {
            if (!strcmp(v, "fuzzy"))
                d.controller = SCN_FUZZY, pd.agent.controller = AGT_FUZZY, fd.follower.controller = AGT_FUZZY;
            else if (!strcmp(v, "pd"))
                d.controller = SCN_PD, pd.agent.controller = AGT_PD, fd.follower.controller = AGT_PD;
            else
                die_usage("--controller: \"%s\" is not fuzzy or pd", v);
        } else if (!strcmp(a, "--seed"))
            pd.agent.seed = (uint64_t)parse_num(a, v, 0, 9007199254740992.0);
        else if (!strcmp(a, "--set-distance"))
            pd.agent.set_distance_m = parse_num(a, v, 2, 500);
        else if (!strcmp(a, "--speed"))
            pd.speed_mps = parse_num(a, v, 0.2, 5);
        else if (!strcmp(a, "--pd-gains")) {
            double kp, kd;
            parse_pair(a, v, ',', &kp, &kd, 0, 100, 0, 500);
            pd.agent.pd_kp = kp * D2R;
            pd.agent.pd_kd = kd * D2R;
        }
        else if (!strcmp(a, "--csv"))
            csv = v;
        else if (!strcmp(a, "--formation")) {
            int k = frm_kind_from_name(v);
            if (k < 0)
                die_usage("--formation: \"%s\" is not column, line-abreast or echelon", v);
            fd.kind = (frm_kind)k;
        } else if (!strcmp(a, "--spacing"))
            fd.spacing_m = parse_num(a, v, 6, 500);
        else if (!strcmp(a, "--turn-deg"))
            fd.turn_deg = parse_num(a, v, -360, 360);
        else if (!strcmp(a, "--rpm"))
            d.rpm = parse_num(a, v, 0, 20000);
        else if (!strcmp(a, "--duration"))
            d.duration_s = pd.duration_s = fd.duration_s = parse_num(a, v, 100, 1e5);
        else if (!strcmp(a, "--lead"))
            d.course_lead_s = parse_num(a, v, 0, 30);
        else if (!strcmp(a, "--step"))
            d.step = kind == SCN_HEADING_STEP ? parse_num(a, v, -180, 180) * D2R : parse_num(a, v, -100, 100);
        else
            die_usage("scenario: unknown option \"%s\"", a);
    }
    static veh_model model;
    static fz_system course, depth;
    vfile_info info;
    load_vehicle(vehicle, &model, &info);
    ctl_autopilot_def ap;
    load_autopilot(vehicle, &model, &ap);
    static fz_system distance, threat;
    load_rules("course", &course);
    load_rules("depth", &depth);
    load_rules("distance", &distance);
    load_rules("threat", &threat);
    scn_rules rules = {&course, &depth, &distance, &threat};
    env_def ed = env_def_default();
    ed.rho_kgm3 = model.def.rho_kgm3;
    env en;
    shl_err e;
    env_init(&en, &ed, d.dt_s, &e);
    FILE *out = NULL;
    if (csv) {
        out = strcmp(csv, "-") == 0 ? stdout : fopen(csv, "w");
        if (!out)
            die_usage("scenario: cannot write %s", csv);
        if (pair == 2)
            fprintf(out, "t,vehicle,x,y,z,psi_deg,speed_mps,offset_error_m,threat,threat_level,emergency\n");
        else if (pair)
            fprintf(out, "t,distance_m,set_distance_m,control_deg,mode\n");
        else
            fprintf(out, "t,setpoint,value,rudder_deg,stern_deg,heading_deg,depth_m,pitch_deg,speed_mps\n");
    }
    if (pair == 2)
        return run_formation_scenario(&model, &ap, &rules, &en, &fd, out, want_summary);
    if (pair)
        return run_pair_scenario(name, &model, &ap, &rules, &en, &pd, out, want_summary);
    scn_step_summary S;
    shl_code rc = scn_run_step(&model, &ap, &rules, &en, &d, out ? scn_csv_sample : NULL, out, &S, &e);
    if (out && out != stdout)
        fclose(out);
    if (rc) {
        fprintf(stderr, "shoal: scenario: %s: %s\n", e.field, e.msg);
        return EXIT_USAGE;
    }
    int deg = kind == SCN_HEADING_STEP;
    if (want_summary) {
        json_t *j = json_object();
        json_object_set_new(j, "scenario", json_string(name));
        json_object_set_new(j, "vehicle", json_string(model.def.name));
        json_object_set_new(j, "controller", json_string(d.controller == SCN_FUZZY ? "fuzzy" : "pd"));
        json_object_set_new(j, "rise_time_s", num_or_null(S.rise_time_s));
        json_object_set_new(j, "overshoot_ratio", num_or_null(S.overshoot_ratio));
        json_object_set_new(j, "settling_time_s", num_or_null(S.settling_time_s));
        json_object_set_new(j, deg ? "steady_error_deg" : "steady_error_m",
                            num_or_null(deg ? S.steady_error * 180 / M_PI : S.steady_error));
        json_object_set_new(j, "steady_error", num_or_null(S.steady_error));
        json_object_set_new(j, "max_rudder_deg", num_or_null(S.max_rudder_rad * 180 / M_PI));
        json_object_set_new(j, "max_stern_deg", num_or_null(S.max_stern_rad * 180 / M_PI));
        if (deg)
            json_object_set_new(j, "max_depth_excursion_m", num_or_null(S.max_depth_excursion_m));
        char *txt = json_dumps(j, JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(6));
        printf("%s\n", txt);
        free(txt);
        json_decref(j);
    } else if (!out || out != stdout) {
        printf("%s %s (%s): rise %.2f s, overshoot %.1f %%, settling %.1f s\n", name,
               model.def.name, d.controller == SCN_FUZZY ? "fuzzy" : "pd", S.rise_time_s,
               100 * S.overshoot_ratio, S.settling_time_s);
    }
    return 0;
}

static int write_text(const char *path, const char *text, const char *tail)
{
    FILE *f = strcmp(path, "-") == 0 ? stdout : fopen(path, "w");
    if (!f) {
        fprintf(stderr, "shoal: cannot write %s: %s\n", path, strerror(errno));
        return 1;
    }
    fputs(text, f);
    if (tail)
        fputs(tail, f);
    if (f != stdout && fclose(f) != 0) {
        fprintf(stderr, "shoal: writing %s failed: %s\n", path, strerror(errno));
        return 1;
    }
    return 0;
}

static int write_json_as(const char *path, json_t *j, size_t flags)
{
    char *txt = j ? json_dumps(j, flags) : NULL;
    json_decref(j);
    if (!txt) {
        fprintf(stderr, "shoal: out of memory writing %s\n", path);
        return 1;
    }
    int rc = write_text(path, txt, "\n");
    free(txt);
    return rc;
}

/* Figures for people: ten significant digits. */
static int write_json(const char *path, json_t *j)
{
    return write_json_as(path, j, JSON_INDENT(1) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10));
}

#define PLAN_FILE_MAX (MSN_MAX_BYTES + (size_t)PLN_MAX_POINTS * 160)

/* The file's text (at most PLAN_FILE_MAX bytes, malloc'd), or NULL after saying why. */
static char *read_plan_file(const char *cmd, const char *path, size_t *len)
{
    char *text = read_file(path, PLAN_FILE_MAX, len);
    if (!text)
        fprintf(stderr, "shoal: %s: cannot read %s%s\n", cmd, path, errno == EFBIG ? " (too large)" : "");
    return text;
}

/* As load_mission_and_plan, from the file's text (borrowed; path names it). */
static int mission_and_plan_of(const char *cmd, const char *path, const char *text, size_t len,
                               const char *areas_path, msn_mission *m, veh_model *vm, ctl_autopilot_def *ap,
                               pln_plan *p, json_t **doc)
{
    json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES, NULL);
    json_t *mission = root ? json_object_get(root, "mission") : NULL;
    const char *prefix = mission ? "mission." : "";
    double file_duration = NAN;
    if (mission) {
        json_t *sum = json_object_get(root, "summary");
        json_t *dur = sum ? json_object_get(sum, "duration_s") : NULL;
        if (json_is_number(dur))
            file_duration = json_number_value(dur);
        json_incref(mission);
    } else if (root && json_object_get(root, "vehicles")) {
        fprintf(stderr, "shoal: %s: %s is a plan without its mission (plans written by `shoal plan` carry one)\n", cmd,
                path);
        json_decref(root);
        return EXIT_USAGE;
    } else if (root && len <= MSN_MAX_BYTES) {
        mission = json_incref(root);
    }
    json_decref(root);
    if (mission && areas_path) {
        size_t glen = 0;
        char *gtext = read_file(areas_path, MSN_MAX_BYTES, &glen);
        json_t *gaps = gtext ? json_loadb(gtext, glen, JSON_REJECT_DUPLICATES, NULL) : NULL;
        free(gtext);
        shl_err e;
        shl_err_clear(&e);
        json_t *spliced = gaps ? gap_splice(mission, gaps, &e) : NULL;
        json_decref(gaps);
        if (!spliced) {
            fprintf(stderr, "shoal: %s: --areas %s: %s%s%s\n", cmd, areas_path, gaps ? e.field : "",
                    gaps && e.field[0] ? ": " : "", gaps ? e.msg : "cannot read it as JSON");
            json_decref(mission);
            return EXIT_USAGE;
        }
        json_decref(mission);
        mission = spliced;
        file_duration = NAN; /* another area set, another plan */
    }
    /* the parser reads text: give it the (spliced) mission, or the raw bytes when they
     * are not JSON so its errors say where */
    char *dumped = mission ? json_dumps(mission, JSON_COMPACT) : NULL;
    const char *mtext = mission ? dumped : text;
    size_t mlen = mission ? (dumped ? strlen(dumped) : 0) : len;
    if (!mtext || mlen > MSN_MAX_BYTES) {
        fprintf(stderr, "shoal: %s: %s: %slarger than %u bytes\n", cmd, path, prefix, (unsigned)MSN_MAX_BYTES);
        free(dumped);
        json_decref(mission);
        return EXIT_USAGE;
    }
    msn_errors errs;
    int bad = msn_parse(mtext, mlen, m, &errs) != SHL_OK;
    if (bad) {
        for (int i = 0; i < errs.n; i++)
            fprintf(stderr, "%s%s%s%s\n", prefix, errs.err[i].field, errs.err[i].field[0] ? ": " : "", errs.err[i].msg);
        if (errs.truncated)
            fprintf(stderr, "(more problems not shown)\n");
    }
    free(dumped);
    if (doc && !bad)
        *doc = json_incref(mission);
    json_decref(mission);
    if (bad)
        return EXIT_USAGE;
    vfile_info info;
    load_vehicle(m->fleet.vehicle, vm, &info);
    if (ap)
        load_autopilot(m->fleet.vehicle, vm, ap);
    shl_err e;
    shl_err_clear(&e);
    if (pln_plan_mission(m, vm, p, &e) != SHL_OK) {
        fprintf(stderr, "%s: %s\n", e.field, e.msg);
        if (doc) {
            json_decref(*doc);
            *doc = NULL;
        }
        return EXIT_USAGE;
    }
    if (isfinite(file_duration) && fabs(file_duration - p->duration_s) > 1)
        fprintf(stderr, "shoal: %s: note: %s was planned to %.0f s, this build plans %.0f s; flying this build's plan\n",
                cmd, path, file_duration, p->duration_s);
    return 0;
}

/* Reads a mission document, or a plan JSON carrying its mission (`shoal plan` output),
 * with its areas replaced by a gap set (`shoal run --gaps`) when areas_path is given;
 * loads its vehicle (and autopilot when ap is given) and plans it. The planner is
 * deterministic, so a plan file's legs are rebuilt exactly; a mismatch with the file's
 * summary is reported. Returns 0, or the exit code after printing the problems; *doc
 * gets the mission document (as planned) when asked for. */
static int load_mission_and_plan(const char *cmd, const char *path, const char *areas_path, msn_mission *m,
                                 veh_model *vm, ctl_autopilot_def *ap, pln_plan *p, json_t **doc)
{
    size_t len = 0;
    char *text = read_plan_file(cmd, path, &len);
    if (!text)
        return EXIT_USAGE;
    int rc = mission_and_plan_of(cmd, path, text, len, areas_path, m, vm, ap, p, doc);
    free(text);
    return rc;
}

static void usage_plan(FILE *f)
{
    fprintf(f, "usage: shoal plan MISSION.json [--areas GAPS.geojson] [--out PLAN.json] [--geojson F] [--kml F] [--csv F]\n"
               "                  [--geojson-layer all|polygons|lines] [--qgc PREFIX [--qgc-generic] [--qgc-area-fence]]\n"
               "  Validates the mission set and runs the global and local planners. Without --out the\n"
               "  plan JSON goes to stdout. --qgc writes PREFIX-N.plan (QGroundControl, ArduSub; N = 1..\n"
               "  vehicles, 1 the leader); --qgc-generic for a generic MAVLink autopilot, --qgc-area-fence\n"
               "  adds the areas as inclusion fences. --geojson-layer polygons|lines keeps one geometry\n"
               "  type (for ogr2ogr to a Shapefile or GeoPackage layer).\n"
               "  An invalid mission exits with code 2 and one line per problem on stderr. --areas\n"
               "  replaces the mission's areas by a gap set (`shoal run --gaps`): the repair plan.\n");
}

static int cmd_plan(int argc, char **argv)
{
    if (argc < 3 || !strcmp(argv[2], "--help") || !strcmp(argv[2], "-h")) {
        usage_plan(argc < 3 ? stderr : stdout);
        return argc < 3 ? EXIT_USAGE : 0;
    }
    const char *mission_path = argv[2], *out = "-", *geojson = NULL, *kml = NULL, *csv = NULL, *qgc = NULL;
    const char *areas = NULL;
    exp_qgc_opts qo = {0};
    int layer = EXP_LAYER_ALL;
    for (int i = 3; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--qgc-generic")) {
            qo.generic = 1;
            continue;
        }
        if (!strcmp(a, "--qgc-area-fence")) {
            qo.area_fence = 1;
            continue;
        }
        if (!v)
            die_usage("plan: %s needs a value", a);
        i++;
        if (!strcmp(a, "--geojson-layer")) {
            if ((layer = exp_layer_parse(v)) < 0)
                die_usage("plan: --geojson-layer \"%s\" is not all, polygons or lines", v);
        } else if (!strcmp(a, "--out"))
            out = v;
        else if (!strcmp(a, "--geojson"))
            geojson = v;
        else if (!strcmp(a, "--kml"))
            kml = v;
        else if (!strcmp(a, "--csv"))
            csv = v;
        else if (!strcmp(a, "--qgc"))
            qgc = v;
        else if (!strcmp(a, "--areas"))
            areas = v;
        else
            die_usage("plan: unknown option \"%s\" (shoal plan --help)", a);
    }
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    static veh_model vm;
    json_t *doc = NULL;
    if (!m || !p) {
        fprintf(stderr, "shoal: plan: out of memory\n");
        return 1;
    }
    int prc = load_mission_and_plan("plan", mission_path, areas, m, &vm, NULL, p, &doc);
    if (prc) {
        free(m);
        free(p);
        return prc;
    }
    json_t *pj = exp_plan_json(m, p);
    /* the mission rides along, so that `shoal run PLAN.json` is self-contained */
    if (pj && doc)
        json_object_set_new(pj, "mission", doc);
    else
        json_decref(doc);
    int rc = write_json(out, pj);
    if (!rc && geojson)
        rc = write_json(geojson, exp_plan_geojson(m, p, (exp_layer)layer));
    if (!rc && kml) {
        char *t = exp_plan_kml(m, p);
        rc = t ? write_text(kml, t, NULL) : 1;
        free(t);
    }
    if (!rc && csv) {
        char *t = exp_plan_csv(m, p);
        rc = t ? write_text(csv, t, NULL) : 1;
        free(t);
    }
    for (int k = 0; !rc && qgc && k < p->n_vehicles; k++) {
        char path[DIR_MAX];
        snprintf(path, sizeof path, "%s-%d.plan", qgc, k + 1); /* vehicles 1..N, as every export */
        rc = write_json(path, exp_plan_qgc(m, p, k, &qo));
    }
    free(m);
    free(p);
    return rc;
}

/* shoal import-areas FILE: areas from another tool's GeoJSON or KML (import.h) as the
 * area FeatureCollection of a mission document, what was left out on stderr. */
static void usage_import(FILE *f)
{
    fputs("usage: shoal import-areas FILE.geojson|FILE.kml [--out AREAS.json]\n"
          "  Reads search areas from GeoJSON (a FeatureCollection, Feature or geometry; Polygons,\n"
          "  MultiPolygons split into NAME-1, NAME-2 …; a crs member must be CRS84/EPSG:4326) or KML\n"
          "  (Placemarks with a Polygon or a MultiGeometry of Polygons) and writes\n"
          "  {\"areas\": FeatureCollection, \"skipped\": […]} — add each area's hydrology for a\n"
          "  mission. Each feature left out is named on stderr with the reason; exit 2 when none is\n"
          "  usable.\n",
          f);
}

static int cmd_import_areas(int argc, char **argv)
{
    int help = argc >= 3 && (!strcmp(argv[2], "--help") || !strcmp(argv[2], "-h"));
    if (argc < 3 || help) {
        usage_import(help ? stdout : stderr);
        return help ? 0 : EXIT_USAGE;
    }
    const char *in = argv[2], *out = "-";
    for (int i = 3; i < argc; i++) {
        if (!strcmp(argv[i], "--out") && i + 1 < argc)
            out = argv[++i];
        else
            die_usage("import-areas: unknown option \"%s\" (shoal import-areas --help)", argv[i]);
    }
    size_t len = 0;
    char *text = read_file(in, IMP_MAX_BYTES, &len);
    if (!text) {
        fprintf(stderr, "shoal: import-areas: cannot read %s%s\n", in, errno == EFBIG ? " (larger than 4 MiB)" : "");
        return EXIT_USAGE;
    }
    shl_err e;
    json_t *r = imp_areas(text, len, &e);
    free(text);
    if (!r) {
        fprintf(stderr, "shoal: import-areas: %s: %s%s%s\n", in, e.field[0] ? e.field : "", e.field[0] ? ": " : "", e.msg);
        return e.code == SHL_ENOMEM ? 1 : EXIT_USAGE;
    }
    json_t *sk = json_object_get(r, "skipped");
    for (size_t i = 0; i < json_array_size(sk); i++) {
        json_t *s = json_array_get(sk, i);
        const char *name = json_string_value(json_object_get(s, "name"));
        fprintf(stderr, "shoal: import-areas: %s%s%s%s: %s\n", json_string_value(json_object_get(s, "feature")),
                name ? " (\"" : "", name ? name : "", name ? "\")" : "", json_string_value(json_object_get(s, "reason")));
    }
    size_t n = json_array_size(json_object_get(json_object_get(r, "areas"), "features"));
    if (n == 0) {
        fprintf(stderr, "shoal: import-areas: %s: no usable area\n", in);
        json_decref(r);
        return EXIT_USAGE;
    }
    return write_json(out, r);
}

/* The parts of the areas the run's swaths did not see, as a new area set (gaps.h). */
static int write_gaps(const char *path, const msn_mission *m, const grp_sim *g, double min_m2)
{
    sns_map maps[MSN_MAX_AREAS];
    for (int a = 0; a < m->n_areas; a++)
        maps[a] = *grp_map(g, a);
    shl_err e;
    shl_err_clear(&e);
    json_t *j = gap_geojson(m, maps, m->n_areas, min_m2, &e);
    if (!j) {
        fprintf(stderr, "shoal: run: --gaps: %s%s%s\n", e.field, e.field[0] ? ": " : "", e.msg);
        return 1;
    }
    return write_json(path, j);
}

/* ---- shoal run / shoal montecarlo ------------------------------------------------ */

static void usage_run(FILE *f)
{
    fprintf(f,
            "usage: shoal run PLAN.json --seed S [--summary] [--csv FILE] [--events FILE.jsonl] [--rate HZ]\n"
            "                 [--faults SPEC] [--pace K] [--dt S] [--comms-off] [--no-threat] [--model-aided]\n"
            "                 [--gaps FILE.geojson [--gaps-min-m2 A]]\n"
            "  Flies the plan (a `shoal plan` output, or a mission document, which is planned first) with\n"
            "  the whole group: 6-DOF vehicles, autopilots, guidance on navigation estimates, acoustic\n"
            "  and radio links, side-scan and camera, faults. --summary prints the summary JSON on\n"
            "  stdout; --csv writes telemetry (one row per vehicle and frame) at --rate frames per\n"
            "  simulated second (default 1); --events writes one JSON event per line. SPEC is a\n"
            "  comma-separated list of KIND:VEHICLE@T_S, KIND thruster|comms|nav|battery, VEHICLE\n"
            "  1-based (1 is the leader), e.g. thruster:2@1800,comms:1@600. --pace K runs at K times\n"
            "  real time (default: as fast as it goes). --model-aided bridges lost DVL bottom lock\n"
            "  with the vehicle model's speed and the current learned from fixes. --gaps writes the\n"
            "  parts of the areas the swaths did not see (patches under A m², default 200, left\n"
            "  out) as GeoJSON whose features are mission areas: `shoal plan MISSION --areas\n"
            "  FILE` plans the repair. The summary's \"outcome\" says in one line why a run did not\n"
            "  finish what the plan promised (null when it did); \"coverage_fraction\" is painted at\n"
            "  the true swaths, \"coverage_believed\" at the navigation estimate, with the gaps.\n");
}

typedef struct run_out {
    FILE *csv, *events;
    const msn_mission *m;
} run_out;

static void on_frame(void *ctx, const grp_frame *fr)
{
    run_out *o = ctx;
    if (!o->csv)
        return;
    for (int k = 0; k < fr->n; k++) {
        const grp_vehicle_frame *v = &fr->v[k];
        double lon, lat, elon, elat;
        exp_lonlat(o->m, v->x, v->y, &lon, &lat);
        exp_lonlat(o->m, v->est_x, v->est_y, &elon, &elat);
        double nearest = INFINITY;
        for (int j = 0; j < fr->n; j++)
            if (j != k && v->neighbour_m[j] < nearest)
                nearest = v->neighbour_m[j];
        fprintf(o->csv,
                "%.2f,%d,%.8f,%.8f,%.3f,%.8f,%.8f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.1f,%.2f,%.2f,%.2f,%.2f,%s,%d,%.1f,%s,%.3f,%.1f,",
                fr->t_s, k + 1, lon, lat, v->z, elon, elat, v->est_z, isfinite(v->altitude_m) ? v->altitude_m : -1, v->roll / D2R, v->pitch / D2R,
                fmod(v->yaw / D2R + 720, 360), v->u, v->v, v->w, v->speed_over_ground, v->rpm, v->rudder_rad / D2R,
                v->stern_rad / D2R, v->battery_wh, v->energy_wh, grp_mode_name(v->mode), v->comm_ok,
                isfinite(v->leader_age_s) ? v->leader_age_s : -1, thr_level_name(v->threat), v->threat_value,
                isfinite(nearest) ? nearest : -1);
        /* set-points: empty where the autopilot is not flying the vehicle */
        double sp[3] = {isfinite(v->heading_sp) ? fmod(v->heading_sp / D2R + 720, 360) : NAN, v->depth_sp, v->speed_sp};
        for (int i = 0; i < 3; i++)
            fprintf(o->csv, isfinite(sp[i]) ? "%.2f," : ",", sp[i]);
        fprintf(o->csv, "%.1f\n", v->swath_m);
    }
}

static void on_event(void *ctx, const grp_event *ev)
{
    run_out *o = ctx;
    if (!o->events)
        return;
    double lon, lat;
    exp_lonlat(o->m, ev->x_m, ev->y_m, &lon, &lat);
    json_t *j = json_pack("{s:f,s:s,s:i,s:i,s:f,s:f,s:f,s:s}", "t_s", ev->t_s, "kind", grp_event_name(ev->kind),
                          "vehicle", ev->vehicle >= 0 ? ev->vehicle + 1 : 0, "other", ev->other, "lon", lon, "lat", lat,
                          "value", isfinite(ev->value) ? ev->value : 0.0, "text", ev->text);
    char *t = j ? json_dumps(j, JSON_COMPACT | JSON_REAL_PRECISION(10)) : NULL;
    if (t)
        fprintf(o->events, "%s\n", t);
    free(t);
    json_decref(j);
}

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

typedef struct run_opts {
    uint64_t seed;
    double dt, rate, pace;
    int comms_off, no_threat, summary, model_aided;
    const char *csv, *events, *faults, *gaps;
    double gaps_min_m2;
} run_opts;

static const char *run_value(int argc, char **argv, int *i)
{
    if (*i + 1 >= argc)
        die_usage("run: %s needs a value", argv[*i]);
    return argv[++*i];
}

static int cmd_run(int argc, char **argv)
{
    if (argc < 3 || !strcmp(argv[2], "--help") || !strcmp(argv[2], "-h")) {
        usage_run(argc < 3 ? stderr : stdout);
        return argc < 3 ? EXIT_USAGE : 0;
    }
    const char *path = argv[2];
    run_opts o = {.seed = 1, .dt = 0.02, .rate = 1, .gaps_min_m2 = 200};
    int have_seed = 0;
    for (int i = 3; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--seed")) {
            o.seed = (uint64_t)parse_num("--seed", run_value(argc, argv, &i), 0, 9007199254740991.0);
            have_seed = 1;
        } else if (!strcmp(a, "--summary"))
            o.summary = 1;
        else if (!strcmp(a, "--comms-off"))
            o.comms_off = 1;
        else if (!strcmp(a, "--no-threat"))
            o.no_threat = 1;
        else if (!strcmp(a, "--model-aided"))
            o.model_aided = 1;
        else if (!strcmp(a, "--csv"))
            o.csv = run_value(argc, argv, &i);
        else if (!strcmp(a, "--events"))
            o.events = run_value(argc, argv, &i);
        else if (!strcmp(a, "--faults"))
            o.faults = run_value(argc, argv, &i);
        else if (!strcmp(a, "--gaps"))
            o.gaps = run_value(argc, argv, &i);
        else if (!strcmp(a, "--gaps-min-m2"))
            o.gaps_min_m2 = parse_num("--gaps-min-m2", run_value(argc, argv, &i), 0, 1e9);
        else if (!strcmp(a, "--rate"))
            o.rate = parse_num("--rate", run_value(argc, argv, &i), 0.001, 50);
        else if (!strcmp(a, "--pace"))
            o.pace = parse_num("--pace", run_value(argc, argv, &i), 0, 1e6);
        else if (!strcmp(a, "--dt"))
            o.dt = parse_num("--dt", run_value(argc, argv, &i), 0.001, 0.1);
        else
            die_usage("run: unknown option \"%s\" (shoal run --help)", a);
    }
    if (!have_seed)
        die_usage("%s", "run: --seed S is required (runs are reproducible per seed)");
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    static veh_model vm;
    static fz_system threat;
    ctl_autopilot_def ap;
    if (!m || !p) {
        fprintf(stderr, "shoal: run: out of memory\n");
        return 1;
    }
    int rc = load_mission_and_plan("run", path, NULL, m, &vm, &ap, p, NULL);
    if (rc) {
        free(m);
        free(p);
        return rc;
    }
    grp_def d = grp_def_default(o.seed);
    d.dt_s = o.dt;
    d.comms_off = o.comms_off;
    d.nav.model_aided = o.model_aided;
    if (!o.no_threat) {
        load_rules("threat", &threat);
        d.threat_rules = &threat;
    }
    shl_err fe;
    if (o.faults && rep_parse_faults(o.faults, p->n_vehicles, &d, &fe))
        die_usage("--faults: %s", fe.msg);
    run_out out = {NULL, NULL, m};
    if (o.csv && !(out.csv = fopen(o.csv, "w")))
        die_usage("run: cannot write %s: %s", o.csv, strerror(errno));
    if (o.events && !(out.events = fopen(o.events, "w")))
        die_usage("run: cannot write %s: %s", o.events, strerror(errno));
    if (out.csv)
        fprintf(out.csv, "t_s,vehicle,lon,lat,depth_m,est_lon,est_lat,est_depth_m,altitude_m,roll_deg,pitch_deg,yaw_deg,u_mps,v_mps,"
                         "w_mps,sog_mps,rpm,rudder_deg,stern_deg,battery_wh,energy_wh,mode,comm_ok,leader_age_s,threat,"
                         "threat_value,nearest_m,heading_sp_deg,depth_sp_m,speed_sp_mps,swath_m\n");
    d.frame_hz = out.csv ? o.rate : 0;
    d.on_frame = on_frame;
    d.on_event = on_event;
    d.ctx = &out;
    shl_err e;
    shl_err_clear(&e);
    grp_sim *g = grp_create(m, p, &vm, &ap, &d, &e);
    if (!g) {
        fprintf(stderr, "shoal: run: %s%s%s\n", e.field, e.field[0] ? ": " : "", e.msg);
        return EXIT_USAGE;
    }
    run_ctl *run = run_start(g, o.pace, &e);
    if (!run) {
        fprintf(stderr, "shoal: run: %s\n", e.msg);
        grp_destroy(g);
        return 1;
    }
    double t0 = wall_now();
    int bar = isatty(STDERR_FILENO);
    run_state st;
    while ((st = run_get_state(run)) == RUN_RUNNING) {
        struct timespec ts = {0, 200000000L};
        nanosleep(&ts, NULL);
        double now = wall_now(), t = run_sim_time(run);
        if (bar && now - t0 > 1) {
            int w = (int)(fmin(1, t / p->duration_s) * 40);
            fprintf(stderr, "\r[%-40.*s] %5.1f h simulated, %.0fx real time ", w,
                    "########################################", t / 3600, t / (now - t0));
        }
    }
    double wall = run_wall_s(run);
    if (bar && wall_now() - t0 > 1)
        fprintf(stderr, "\n");
    if (st == RUN_FAILED) {
        run_error(run, &e);
        fprintf(stderr, "shoal: run: %s%s%s\n", e.field, e.field[0] ? ": " : "", e.msg);
        run_free(run);
        return 1;
    }
    grp_summary s;
    run_snapshot(run, NULL, &s);
    rc = 0;
    if (o.gaps)
        rc = write_gaps(o.gaps, m, g, o.gaps_min_m2);
    run_free(run);
    if (out.csv && fclose(out.csv))
        rc = 1;
    if (out.events && fclose(out.events))
        rc = 1;
    json_t *sj = rep_summary_json(m, p, &s, wall, o.seed);
    if (o.summary)
        rc |= write_json("-", sj);
    else {
        json_decref(sj);
        printf("%s: %s in %.2f h (plan %.2f h), coverage %.4f, %d of %d objects found, %d documented, %d false alarms, "
               "min separation %.1f m, %d collisions, nav error rms %.1f m, %.0fx real time\n",
               m->name, s.finished ? "finished" : "cut off", s.duration_s / 3600, p->duration_s / 3600, s.coverage_fraction,
               s.contacts_detected, s.objects_placed, s.contacts_documented, s.false_alarms, s.min_separation_m,
               s.collisions, s.nav_error_rms_m, wall > 0 ? s.duration_s / wall : 0);
    }
    free(m);
    free(p);
    return rc;
}

static void usage_montecarlo(FILE *f)
{
    fprintf(f, "usage: shoal montecarlo PLAN.json --runs N [--threads T] [--seed S] [--faults SPEC] [--comms-off]\n"
               "                        [--json-runs FILE]\n"
               "  Flies the plan N times with seeds S, S+1, … (default 1) on T threads (default: every\n"
               "  core it may use) and prints, as JSON, the mean, p5 and p95 of the run's figures, and\n"
               "  the pod the runs measured (objects found over objects placed, with its binomial\n"
               "  standard error) beside the planner's pod_expected. Under mpirun -n K the seeds are\n"
               "  split into K blocks, each rank flies its block on T threads of its own (default:\n"
               "  its share of its host's cores), and rank 0 prints the same summary (only \"ranks\",\n"
               "  \"threads\" and the timings differ); rank 0 reads PLAN.json and sends it on.\n"
               "  Beside the figures: floor contacts, the mean duration and energy against the plan's\n"
               "  (duration_vs_plan, energy_vs_plan), events per vehicle-hour per kind (the mean and\n"
               "  the worst run), the closest approach (seed, vehicles, what each was doing) and\n"
               "  problem_runs: every seed that did not finish what the plan promised, collided or\n"
               "  touched the floor, with its one-line reason (replay it with shoal run --seed S).\n"
               "  The plan's figures beside the runs' (planned, achieved mean and spread, standard\n"
               "  error, z, within_statistical_error at |z| <= 1.96): nav_error_planned_vs_achieved,\n"
               "  message_loss_planned_vs_achieved and picture_age_planned_vs_achieved (the post's\n"
               "  picture of each vehicle, commsplan.h), and picture_age_by_phase_planned_vs_achieved\n"
               "  (the transit out, each area's survey with its number in the mission, the return).\n"
               "  --json-runs FILE writes every seed's result (the records shoald stores for a\n"
               "  rehearsal; POST /api/plans/{id}/rehearsals/import takes the file back).\n");
}

typedef struct mc_opts {
    const char *path, *faults, *json_runs;
    int runs, threads, comms_off;
    uint64_t seed;
} mc_opts;

/* The plan from its text, the threat rules and the batch's run definition in j->base. */
static int mc_load(const mc_opts *o, const char *text, size_t len, msn_mission *m, veh_model *vm,
                   ctl_autopilot_def *ap, pln_plan *p, fz_system *threat, bat_job *j)
{
    int rc = mission_and_plan_of("montecarlo", o->path, text, len, NULL, m, vm, ap, p, NULL);
    if (rc)
        return rc;
    load_rules("threat", threat);
    j->base = grp_def_default(o->seed);
    j->base.threat_rules = threat;
    j->base.comms_off = o->comms_off;
    shl_err fe;
    if (o->faults && rep_parse_faults(o->faults, p->n_vehicles, &j->base, &fe)) {
        fprintf(stderr, "shoal: --faults: %s\n", fe.msg);
        return EXIT_USAGE;
    }
    return 0;
}

/* --json-runs: every seed's result in seed order, what shoald stores for a rehearsal
 * and takes back through POST /api/plans/{id}/rehearsals/import. */
static json_t *mc_runs_json(const msn_mission *m, const mc_opts *o, const grp_summary *out)
{
    json_t *list = json_array();
    for (int i = 0; list && i < o->runs; i++)
        if (json_array_append_new(list, reh_seed_json(o->seed + (uint64_t)i, &out[i]))) {
            json_decref(list);
            list = NULL;
        }
    return list ? json_pack("{s:s,s:I,s:s?,s:o}", "mission", m->name, "first_seed", (json_int_t)o->seed, "faults",
                            o->faults, "runs", list)
                : NULL;
}

/* This rank's share of the batch (all of it without mpirun). Rank 0 reads and plans
 * first, so a bad file is reported once; the others plan from its bytes and must get
 * the same plan. Every step that can fail on some ranks only ends in an agreed status,
 * so no rank waits for one that has given up. */
static int mc_batch(const mcm_world *w, const mc_opts *o)
{
    int first, count;
    mcm_share(w, o->runs, &first, &count);
    int threads = o->threads > count ? (count > 0 ? count : 1) : o->threads;
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    static veh_model vm;
    static fz_system threat;
    ctl_autopilot_def ap;
    bat_job *j = calloc(1, sizeof *j);
    /* rank 0 flies the first block straight into the whole batch's array */
    grp_summary *out = calloc((size_t)(w->rank == 0 ? o->runs : count > 0 ? count : 1), sizeof *out);
    char *text = NULL;
    size_t len = 0;
    int rc = !m || !p || !j || !out;
    if (rc)
        fprintf(stderr, "shoal: montecarlo: out of memory\n");
    if ((rc = mcm_agree(w, rc)))
        goto done;
    if (w->rank == 0) {
        text = read_plan_file("montecarlo", o->path, &len);
        if (text && (rc = mc_load(o, text, len, m, &vm, &ap, p, &threat, j))) {
            free(text);
            text = NULL;
        }
    }
    shl_err e;
    shl_err_clear(&e);
    shl_code sc = mcm_bcast(w, &text, &len, PLAN_FILE_MAX, &e);
    if (sc == SHL_ENOMEM) {
        fprintf(stderr, "shoal: montecarlo: rank %d: %s\n", w->rank, e.msg);
        mcm_abort(w, 1);
    }
    if (sc != SHL_OK) {
        rc = rc ? rc : EXIT_USAGE; /* rank 0 has said why */
        goto done;
    }
    if (w->rank != 0)
        rc = mc_load(o, text, len, m, &vm, &ap, p, &threat, j);
    if ((rc = mcm_agree(w, rc)))
        goto done;
    /* hosts with another build or other vehicle files would fly another plan */
    double planned = mcm_root_value(w, p->duration_s);
    rc = planned != p->duration_s;
    if (rc) {
        char host[256] = "?";
        gethostname(host, sizeof host - 1);
        fprintf(stderr,
                "shoal: montecarlo: rank %d on %s plans %.3f s where rank 0 plans %.3f s: every host needs the same "
                "build and vehicle files\n",
                w->rank, host, p->duration_s, planned);
    }
    if ((rc = mcm_agree(w, rc ? EXIT_USAGE : 0)))
        goto done;
    j->m = m;
    j->p = p;
    j->vm = &vm;
    j->ap = &ap;
    j->first = first;
    j->runs = count;
    j->out = out;
    j->threads = threads;
    double t0 = wall_now();
    shl_err why;
    shl_err_clear(&why);
    int failed = bat_run(j, NULL, &why) != SHL_OK;
    if (failed)
        fprintf(stderr, "shoal: montecarlo: %s\n", why.msg);
    if ((rc = mcm_agree(w, failed)))
        goto done;
    if (mcm_gather(w, out, sizeof *out, out, o->runs, &e) != SHL_OK) {
        fprintf(stderr, "shoal: montecarlo: rank %d: %s\n", w->rank, e.msg);
        mcm_abort(w, 1);
    }
    double wall = wall_now() - t0;
    if (w->rank == 0 && o->json_runs)
        rc = write_json_as(o->json_runs, mc_runs_json(m, o, out), JSON_PRESERVE_ORDER); /* every bit: re-read exactly */
    if (w->rank == 0 && !rc) {
        json_t *sum = reh_summary_json(m->name, p, o->runs, o->seed, out, w->size, threads, wall);
        if (!sum)
            fprintf(stderr, "shoal: montecarlo: out of memory\n");
        rc = sum ? write_json("-", sum) : 1;
    }
done:
    free(text);
    free(out);
    free(j);
    free(m);
    free(p);
    return rc;
}

static int cmd_montecarlo(int argc, char **argv)
{
    if (argc < 3 || !strcmp(argv[2], "--help") || !strcmp(argv[2], "-h")) {
        usage_montecarlo(argc < 3 ? stderr : stdout);
        return argc < 3 ? EXIT_USAGE : 0;
    }
    mc_opts o = {.path = argv[2], .seed = 1}; /* threads 0: mcm_cores */
    for (int i = 3; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--runs"))
            o.runs = (int)parse_num("--runs", run_value(argc, argv, &i), 1, 100000);
        else if (!strcmp(a, "--threads"))
            o.threads = (int)parse_num("--threads", run_value(argc, argv, &i), 1, 256);
        else if (!strcmp(a, "--seed"))
            o.seed = (uint64_t)parse_num("--seed", run_value(argc, argv, &i), 0, 9007199254740991.0);
        else if (!strcmp(a, "--faults"))
            o.faults = run_value(argc, argv, &i);
        else if (!strcmp(a, "--comms-off"))
            o.comms_off = 1;
        else if (!strcmp(a, "--json-runs"))
            o.json_runs = run_value(argc, argv, &i);
        else
            die_usage("montecarlo: unknown option \"%s\" (shoal montecarlo --help)", a);
    }
    if (!o.runs)
        die_usage("%s", "montecarlo: --runs N is required");
    /* MPI only now: a bad command line ends every rank alike before it, and a plain
     * shoal never starts it */
    mcm_world w;
    shl_err e;
    shl_err_clear(&e);
    if (mcm_init(&w, &e) != SHL_OK) {
        fprintf(stderr, "shoal: montecarlo: %s\n", e.msg);
        return EXIT_USAGE;
    }
    if (!o.threads)
        o.threads = mcm_cores(&w);
    int rc = mc_batch(&w, &o);
    mcm_finalize(&w);
    return rc;
}

static int cmd_vehicles(void)
{
    char dir[DIR_MAX];
    vehicle_dir(dir, sizeof dir);
    static char names[VDIR_MAX_VEHICLES][VDIR_MAX_NAME + 1];
    int n = vdir_list(dir, names, VDIR_MAX_VEHICLES);
    if (n == 0) {
        fprintf(stderr, "shoal: no vehicle files in %s\n", dir);
        return 1;
    }
    for (int i = 0; i < n; i++) {
        static veh_model m;
        vfile_info info;
        load_vehicle(names[i], &m, &info);
        printf("%-16s %s\n", names[i], info.description);
    }
    return 0;
}

static int cmd_vehicle(const char *name)
{
    static veh_model m;
    vfile_info info;
    load_vehicle(name, &m, &info);
    json_t *j = json_object();
    json_object_set_new(j, "name", json_string(m.def.name));
    json_object_set_new(j, "description", json_string(info.description));
    json_object_set_new(j, "length_m", json_real(m.def.length_m));
    json_object_set_new(j, "diameter_m", json_real(m.def.diameter_m));
    json_object_set_new(j, "mass_kg", json_real(m.def.mass_kg));
    json_object_set_new(j, "weight_N", json_real(m.W));
    json_object_set_new(j, "buoyancy_N", json_real(m.B));
    json_t *M = json_array();
    for (int i = 0; i < 36; i++)
        json_array_append_new(M, json_real(m.M[i]));
    json_object_set_new(j, "M", M);
    json_object_set_new(j, "parameters", json_integer(info.n_params));
    json_object_set_new(j, "parameters_marked", json_integer(info.n_marked));
    char *txt = json_dumps(j, JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(8));
    printf("%s\n", txt);
    free(txt);
    json_decref(j);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "help")) {
        fprintf(argc < 2 ? stderr : stdout,
                "usage: shoal COMMAND [options]\n"
                "  sim        manoeuvring run of one vehicle (shoal sim --help)\n"
                "  scenario   the seeds' control experiments (shoal scenario --help)\n"
                "  plan       plan a search mission (shoal plan --help)\n"
                "  import-areas  search areas from GeoJSON or KML (shoal import-areas --help)\n"
                "  run        fly a plan with the whole group (shoal run --help)\n"
                "  montecarlo the run's figures over many seeds (shoal montecarlo --help)\n"
                "  identify   a vehicle model from trial logs (shoal identify --help)\n"
                "  vehicles   list the vehicle files\n"
                "  vehicle N  mass matrix and parameter counts of vehicle N\n");
        return argc < 2 ? EXIT_USAGE : 0;
    }
    if (!strcmp(argv[1], "sim"))
        return cmd_sim(argc, argv);
    if (!strcmp(argv[1], "vehicles"))
        return cmd_vehicles();
    if (!strcmp(argv[1], "scenario"))
        return cmd_scenario(argc, argv);
    if (!strcmp(argv[1], "plan"))
        return cmd_plan(argc, argv);
    if (!strcmp(argv[1], "import-areas"))
        return cmd_import_areas(argc, argv);
    if (!strcmp(argv[1], "run"))
        return cmd_run(argc, argv);
    if (!strcmp(argv[1], "montecarlo"))
        return cmd_montecarlo(argc, argv);
    if (!strcmp(argv[1], "identify"))
        return idy_main(argc, argv, load_model);
    if (!strcmp(argv[1], "vehicle")) {
        if (argc != 3)
            die_usage("%s", "vehicle: give one vehicle name");
        return cmd_vehicle(argv[2]);
    }
    die_usage("unknown command \"%s\" (shoal --help)", argv[1]);
    return EXIT_USAGE;
}
