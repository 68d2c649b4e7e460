/* SPDX-License-Identifier: MIT
 * test_util.c — helpers of test_util.h. */
#include "test_util.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

char *tu_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (buf) {
        buf[n] = '\0';
        if (len)
            *len = (size_t)n;
    }
    return buf;
}

void tu_load_def(const char *name, veh_def *def, vfile_info *info)
{
    const char *dir = getenv("SHOAL_VEHICLE_DIR");
    char path[512];
    snprintf(path, sizeof path, "%s/%s.json", dir ? dir : "engine/vehicles", name);
    size_t len = 0;
    char *text = tu_read_file(path, &len);
    ck_assert_msg(text != NULL, "cannot read %s", path);
    shl_err e;
    shl_err_clear(&e);
    shl_code rc = vfile_parse(text, len, def, info, &e);
    free(text);
    ck_assert_msg(rc == SHL_OK, "%s: %s: %s", path, e.field, e.msg);
}

veh_model *tu_load_model(const char *name)
{
    veh_def def;
    tu_load_def(name, &def, NULL);
    veh_model *m = malloc(sizeof *m);
    ck_assert_ptr_nonnull(m);
    shl_err e;
    shl_err_clear(&e);
    shl_code rc = veh_model_init(m, &def, &e);
    ck_assert_msg(rc == SHL_OK, "%s: %s: %s", name, e.field, e.msg);
    return m;
}

fz_system *tu_load_rules(const char *name)
{
    char path[256];
    snprintf(path, sizeof path, "engine/fuzzy/%s.fz", name);
    size_t len = 0;
    char *text = tu_read_file(path, &len);
    ck_assert_msg(text != NULL, "cannot read %s", path);
    fz_system *s = malloc(sizeof *s);
    ck_assert_ptr_nonnull(s);
    shl_err e;
    shl_code rc = fz_parse(text, len, s, &e);
    free(text);
    ck_assert_msg(rc == SHL_OK, "%s: %s: %s", path, e.field, e.msg);
    return s;
}

void tu_load_autopilot(const char *name, const veh_model *m, ctl_autopilot_def *ap)
{
    const char *dir = getenv("SHOAL_VEHICLE_DIR");
    char path[512];
    snprintf(path, sizeof path, "%s/%s.json", dir ? dir : "engine/vehicles", name);
    size_t len = 0;
    char *text = tu_read_file(path, &len);
    ck_assert_msg(text != NULL, "cannot read %s", path);
    shl_err e;
    shl_code rc = vfile_parse_autopilot(text, len, &m->def, ap, &e);
    free(text);
    ck_assert_msg(rc == SHL_OK, "%s: %s: %s", name, e.field, e.msg);
}

static char *slurp_fd(FILE *f)
{
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap);
    int c;
    while (buf && (c = fgetc(f)) != EOF) {
        if (n + 1 >= cap) {
            cap *= 2;
            char *nb = realloc(buf, cap);
            if (!nb) {
                free(buf);
                return NULL;
            }
            buf = nb;
        }
        buf[n++] = (char)c;
    }
    if (buf)
        buf[n] = '\0';
    return buf;
}

int tu_run_shoal(const char *args, char **out, char **err)
{
    const char *bin = getenv("SHOAL_BIN");
    char errpath[] = "/tmp/shoal_test_errXXXXXX";
    int efd = mkstemp(errpath);
    if (efd < 0)
        return -1;
    close(efd);
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "%s %s 2>%s", bin ? bin : "build/shoal", args, errpath);
    FILE *p = popen(cmd, "r");
    if (!p) {
        unlink(errpath);
        return -1;
    }
    char *o = slurp_fd(p);
    int st = pclose(p);
    if (out)
        *out = o;
    else
        free(o);
    if (err)
        *err = tu_read_file(errpath, NULL);
    unlink(errpath);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* ---- a real shoald ---------------------------------------------------------------- */

double tu_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int tu_free_port(void)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in sa = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    ck_assert_int_eq(bind(fd, (struct sockaddr *)&sa, sizeof sa), 0);
    socklen_t l = sizeof sa;
    getsockname(fd, (struct sockaddr *)&sa, &l);
    close(fd);
    return ntohs(sa.sin_port);
}

static int connect_to(int port)
{
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    struct sockaddr_in sa = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port),
                             .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    if (connect(fd, (struct sockaddr *)&sa, sizeof sa) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

int tu_http_ex(const tu_server *s, const char *method, const char *path, const char *type, const char *body,
               size_t len, const char *extra_headers, char **head_out, char **out)
{
    int fd = connect_to(s->port);
    if (fd < 0)
        return -1;
    char head[1024];
    int n = snprintf(head, sizeof head,
                     "%s %s HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n%s%s%sContent-Length: %zu\r\n%s\r\n",
                     method, path, type ? "Content-Type: " : "", type ? type : "", type ? "\r\n" : "", len,
                     extra_headers ? extra_headers : "");
    /* send, not write: a server killed mid-request must not SIGPIPE the test */
    if (send(fd, head, (size_t)n, MSG_NOSIGNAL) != n) {
        close(fd);
        return -1;
    }
    for (size_t off = 0; off < len;) {
        ssize_t w = send(fd, body + off, len - off, MSG_NOSIGNAL);
        if (w <= 0)
            break; /* the server may answer 413 and close early */
        off += (size_t)w;
    }
    size_t cap = 65536, got = 0;
    char *buf = malloc(cap);
    for (;;) {
        if (got + 4096 > cap)
            buf = realloc(buf, cap *= 2);
        ssize_t r = read(fd, buf + got, cap - got - 1);
        if (r <= 0)
            break;
        got += (size_t)r;
    }
    close(fd);
    buf[got] = '\0';
    int status = 0;
    sscanf(buf, "HTTP/1.1 %d", &status);
    char *b = strstr(buf, "\r\n\r\n");
    if (out)
        *out = strdup(b ? b + 4 : "");
    if (head_out)
        *head_out = strndup(buf, b ? (size_t)(b - buf) : got);
    free(buf);
    return status;
}

int tu_http(const tu_server *s, const char *method, const char *path, const char *type, const char *body, size_t len,
            const char *extra_headers, char **out)
{
    return tu_http_ex(s, method, path, type, body, len, extra_headers, NULL, out);
}

double tu_slack(void)
{
    const char *v = getenv("SHOAL_TEST_SLACK");
    double k = v ? atof(v) : 1;
    return k >= 1 ? k : 1;
}

json_t *tu_http_json(const tu_server *s, const char *method, const char *path, const char *body, int want)
{
    char *out = NULL;
    int st = tu_http(s, method, path, body ? "application/json" : NULL, body, body ? strlen(body) : 0, NULL, &out);
    ck_assert_msg(st == want, "%s %s: %d, want %d: %.300s", method, path, st, want, out);
    json_t *j = json_loads(out, 0, NULL);
    ck_assert_msg(j != NULL, "%s %s: not JSON: %.200s", method, path, out);
    free(out);
    return j;
}

void tu_server_init(tu_server *s)
{
    snprintf(s->dir, sizeof s->dir, "/tmp/shoald-test-XXXXXX");
    ck_assert_ptr_nonnull(mkdtemp(s->dir));
    s->port = tu_free_port();
    s->ws_port = tu_free_port();
    while (s->ws_port == s->port)
        s->ws_port = tu_free_port();
}

void tu_start(tu_server *s, int fresh, const char *extra)
{
    if (fresh)
        tu_server_init(s);
    const char *bin = getenv("SHOALD_BIN");
    /* The suites' own client is not the abuser the per-client limiter is for, and a
     * faster machine sends faster: a test that hammered the API tripped it there and
     * failed every time. So shoald runs unlimited unless a test asks for a limit
     * (the limiter's own tests name --rate-limit). */
    const char *limit = extra && strstr(extra, "--rate-limit") ? "" : "--rate-limit 0 ";
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "exec %s --port %d --ws-port %d --db %s/shoal.db --log-level warn %s%s",
             bin ? bin : "build/shoald", s->port, s->ws_port, s->dir, limit, extra ? extra : "");
    s->pid = fork();
    ck_assert(s->pid >= 0);
    if (s->pid == 0) {
        int null = open("/dev/null", 1);
        dup2(null, 1);
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    double t0 = tu_now_s();
    for (;;) {
        char *out = NULL;
        if (tu_http(s, "GET", "/api/health", NULL, NULL, 0, NULL, &out) == 200) {
            free(out);
            break;
        }
        free(out);
        int status;
        ck_assert_msg(waitpid(s->pid, &status, WNOHANG) == 0, "shoald exited at start (%s)", cmd);
        ck_assert_msg(tu_now_s() - t0 < 20 * tu_slack(), "shoald did not answer within %.0f s", 20 * tu_slack());
        usleep(50000);
    }
}

void tu_stop(tu_server *s, int sig)
{
    kill(s->pid, sig);
    int status;
    waitpid(s->pid, &status, 0);
    if (sig == SIGTERM)
        ck_assert_msg(WIFEXITED(status) && WEXITSTATUS(status) == 0, "shoald did not stop cleanly (%d)", status);
}

void tu_cleanup(tu_server *s)
{
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", s->dir);
    ck_assert_int_eq(system(cmd), 0);
}

int tu_capture(const char *cmd, char *out, size_t n)
{
    FILE *p = popen(cmd, "r");
    if (!p)
        return -1;
    size_t got = 0;
    char sink[4096];
    for (size_t r; (r = fread(got + 1 < n ? out + got : sink, 1, got + 1 < n ? n - 1 - got : sizeof sink, p)) > 0;)
        got += got + 1 < n ? r : 0;
    if (n)
        out[got] = '\0';
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

void tu_write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    ck_assert_msg(f != NULL, "cannot write %s", path);
    ck_assert(fputs(text, f) >= 0);
    ck_assert_int_eq(fclose(f), 0);
}

char *tu_file_text(const char *path)
{
    size_t len;
    char *t = tu_read_file(path, &len);
    ck_assert_msg(t != NULL, "cannot read %s", path);
    return t;
}

int64_t tu_mission_and_plan(const tu_server *s, const char *path, int64_t *mission)
{
    char *doc = tu_file_text(path);
    json_t *m = tu_http_json(s, "POST", "/api/missions", doc, 201);
    free(doc);
    int64_t mid = json_integer_value(json_object_get(m, "id"));
    json_decref(m);
    char url[128];
    snprintf(url, sizeof url, "/api/missions/%lld/plans", (long long)mid);
    json_t *p = tu_http_json(s, "POST", url, NULL, 201);
    ck_assert(json_is_true(json_object_get(json_object_get(p, "summary"), "feasible")));
    int64_t pid = json_integer_value(json_object_get(p, "id"));
    json_decref(p);
    if (mission)
        *mission = mid;
    return pid;
}

int64_t tu_start_run(const tu_server *s, int64_t plan, const char *params)
{
    char url[128];
    snprintf(url, sizeof url, "/api/plans/%lld/runs", (long long)plan);
    json_t *r = tu_http_json(s, "POST", url, params, 201);
    int64_t id = json_integer_value(json_object_get(r, "id"));
    ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(r, "ws"), "port")), s->ws_port);
    json_decref(r);
    return id;
}

json_t *tu_run_state(const tu_server *s, int64_t id)
{
    char url[64];
    snprintf(url, sizeof url, "/api/runs/%lld", (long long)id);
    return tu_http_json(s, "GET", url, NULL, 200);
}

void tu_wait_state(const tu_server *s, int64_t id, const char *state, double timeout_s)
{
    timeout_s *= tu_slack();
    double t0 = tu_now_s();
    for (;;) {
        json_t *r = tu_run_state(s, id);
        int done = !strcmp(json_string_value(json_object_get(r, "state")), state);
        json_decref(r);
        if (done)
            return;
        ck_assert_msg(tu_now_s() - t0 < timeout_s, "run %lld not %s within %.0f s", (long long)id, state, timeout_s);
        usleep(100000);
    }
}

void tu_make_token(const tu_server *s, const char *role, const char *name, char out[64])
{
    const char *bin = getenv("SHOALD_BIN");
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "%s token create --role %s --name %s --db %s/shoal.db 2>/dev/null",
             bin ? bin : "build/shoald", role, name, s->dir);
    FILE *p = popen(cmd, "r");
    ck_assert_ptr_nonnull(p);
    ck_assert_ptr_nonnull(fgets(out, 64, p));
    ck_assert_int_eq(pclose(p), 0);
    out[strcspn(out, "\n")] = '\0';
    ck_assert_msg(strlen(out) == 54 && !strncmp(out, "shoal_", 6), "not a token: %s", out);
}
