/* SPDX-License-Identifier: MIT
 * fuzzy.c — Mamdani inference and the rule-file parser (see fuzzy.h; grammar in
 * engine/fuzzy/README.md). The output terms are sampled once at parse time, so an
 * evaluation is a handful of membership evaluations, one min per rule antecedent and
 * vectorisable max/min passes over FZ_SAMPLES points. */
#include "fuzzy.h"

#include <ctype.h>
#include <stdarg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

double fz_membership(const fz_term *t, double x)
{
    const double *p = t->p;
    switch (t->shape) {
    case FZ_TRIANGLE:
        if (x < p[0] || x > p[2])
            return 0;
        if (x < p[1])
            return p[1] > p[0] ? (x - p[0]) / (p[1] - p[0]) : 1;
        if (x > p[1])
            return p[2] > p[1] ? (p[2] - x) / (p[2] - p[1]) : 1;
        return 1;
    case FZ_TRAPEZOID:
        if (x < p[0] || x > p[3])
            return 0;
        if (x < p[1])
            return p[1] > p[0] ? (x - p[0]) / (p[1] - p[0]) : 1;
        if (x > p[2])
            return p[3] > p[2] ? (p[3] - x) / (p[3] - p[2]) : 1;
        return 1;
    case FZ_GAUSSIAN: {
        double z = (x - p[0]) / p[1];
        return exp(-0.5 * z * z);
    }
    }
    return 0;
}

double fz_term_centre(const fz_term *t)
{
    switch (t->shape) {
    case FZ_TRIANGLE:
        return t->p[1];
    case FZ_TRAPEZOID:
        return 0.5 * (t->p[1] + t->p[2]);
    case FZ_GAUSSIAN:
        return t->p[0];
    }
    return 0;
}

static double clampd(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

void fz_eval(const fz_system *s, const double *in, double *out)
{
    double mu[FZ_MAX_INPUTS][FZ_MAX_TERMS];
    for (int i = 0; i < s->n_inputs; i++) {
        const fz_var *v = &s->in[i];
        double x = clampd(in[i], v->lo, v->hi);
        for (int t = 0; t < v->n_terms; t++)
            mu[i][t] = fz_membership(&v->terms[t], x);
    }
    double fire[FZ_MAX_OUTPUTS][FZ_MAX_TERMS];
    memset(fire, 0, sizeof fire);
    for (int r = 0; r < s->n_rules; r++) {
        const fz_rule *ru = &s->rules[r];
        double w = ru->weight;
        for (int i = 0; i < s->n_inputs; i++)
            if (ru->term[i] >= 0 && mu[i][ru->term[i]] < w)
                w = mu[i][ru->term[i]];
        if (w > fire[ru->out][ru->out_term])
            fire[ru->out][ru->out_term] = w;
    }
    /* Aggregation and centroid over the samples where a fired term's membership is
     * not zero. Elsewhere agg is ±0 and adds nothing: num and den start at +0, and a
     * sum that starts at +0 is never −0 (x + (−x) is +0), so adding ±0 · x[k] (x[k]
     * finite) or ±0 leaves them as they are — the same sums, bit for bit, as over
     * every sample. */
    for (int o = 0; o < s->n_outputs; o++) {
        double agg[FZ_SAMPLES] = {0};
        int lo = FZ_SAMPLES, hi = 0;
        for (int t = 0; t < s->out[o].n_terms; t++) {
            double f = fire[o][t];
            if (f <= 0)
                continue;
            const double *m = s->mu[o][t];
            int k0 = s->k0[o][t], k1 = s->k1[o][t];
            lo = k0 < lo ? k0 : lo;
            hi = k1 > hi ? k1 : hi;
            for (int k = k0; k < k1; k++) {
                double c = m[k] < f ? m[k] : f;
                agg[k] = agg[k] > c ? agg[k] : c;
            }
        }
        double num = 0, den = 0;
        const double *x = s->x[o];
        for (int k = lo; k < hi; k++) {
            num += agg[k] * x[k];
            den += agg[k];
        }
        out[o] = den > 0 ? num / den : 0.5 * (s->out[o].lo + s->out[o].hi);
    }
}

double fz_term_centroid(const fz_system *s, int o, int t)
{
    double num = 0, den = 0;
    for (int k = 0; k < FZ_SAMPLES; k++) {
        num += s->mu[o][t][k] * s->x[o][k];
        den += s->mu[o][t][k];
    }
    return den > 0 ? num / den : NAN;
}

int fz_find_var(const fz_system *s, const char *name)
{
    for (int i = 0; i < s->n_inputs; i++)
        if (!strcmp(s->in[i].name, name))
            return i;
    for (int i = 0; i < s->n_outputs; i++)
        if (!strcmp(s->out[i].name, name))
            return s->n_inputs + i;
    return -1;
}

static fz_var *var_at(fz_system *s, int v)
{
    return v < s->n_inputs ? &s->in[v] : &s->out[v - s->n_inputs];
}

int fz_find_term(const fz_system *s, int v, const char *name)
{
    const fz_var *var = v < s->n_inputs ? &s->in[v] : &s->out[v - s->n_inputs];
    for (int t = 0; t < var->n_terms; t++)
        if (!strcmp(var->terms[t].name, name))
            return t;
    return -1;
}

/* ---- parser ---------------------------------------------------------------------- */

#define MAX_TOK 24

typedef struct parser {
    fz_system *s;
    shl_err *e;
    int line;
    fz_var *last; /* variable that `term` lines attach to */
    int declared_rules;
    /* table block */
    int in_table, trow, tcol, tout, n_cols, cols[FZ_MAX_TERMS];
} parser;

static shl_code perr(parser *p, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static shl_code perr(parser *p, const char *fmt, ...)
{
    char where[32];
    snprintf(where, sizeof where, "line %d", p->line);
    char msg[200];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return shl_fail(p->e, SHL_EINVAL, where, "%s", msg);
}

static int split(char *line, char **tok, int max)
{
    int n = 0;
    for (char *c = line; *c;) {
        while (*c && isspace((unsigned char)*c))
            c++;
        if (!*c || *c == '#')
            break;
        if (n == max)
            return -1;
        tok[n++] = c;
        while (*c && !isspace((unsigned char)*c))
            c++;
        if (*c)
            *c++ = '\0';
    }
    return n;
}

static int parse_double(const char *t, double *out)
{
    char *end;
    double v = strtod(t, &end);
    if (end == t || *end || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

static int valid_name(const char *t)
{
    size_t n = strlen(t);
    if (n == 0 || n >= FZ_NAME || !(isalpha((unsigned char)t[0]) || t[0] == '_'))
        return 0;
    for (size_t i = 0; i < n; i++)
        if (!(isalnum((unsigned char)t[i]) || t[i] == '_'))
            return 0;
    return 1;
}

static shl_code add_rule(parser *p, const int *terms, int out, int out_term, double w)
{
    fz_system *s = p->s;
    if (s->n_rules == FZ_MAX_RULES)
        return perr(p, "more than the maximum number of rules");
    fz_rule *r = &s->rules[s->n_rules++];
    for (int i = 0; i < FZ_MAX_INPUTS; i++)
        r->term[i] = i < s->n_inputs ? terms[i] : -1;
    r->out = out;
    r->out_term = out_term;
    r->weight = w;
    return SHL_OK;
}

static shl_code parse_var(parser *p, char **tok, int n, int is_input)
{
    fz_system *s = p->s;
    if (s->n_rules || p->declared_rules)
        return perr(p, "variables must be declared before the rules");
    double lo, hi;
    if (n != 4 || !valid_name(tok[1]) || parse_double(tok[2], &lo) || parse_double(tok[3], &hi))
        return perr(p, "expected \"%s NAME LO HI\"", tok[0]);
    if (!(hi > lo))
        return perr(p, "universe of %s must have HI > LO", tok[1]);
    if (fz_find_var(s, tok[1]) >= 0)
        return perr(p, "variable %s declared twice", tok[1]);
    fz_var *v;
    if (is_input) {
        if (s->n_outputs)
            return perr(p, "declare inputs before outputs");
        if (s->n_inputs == FZ_MAX_INPUTS)
            return perr(p, "too many inputs");
        v = &s->in[s->n_inputs++];
    } else {
        if (s->n_outputs == FZ_MAX_OUTPUTS)
            return perr(p, "too many outputs");
        v = &s->out[s->n_outputs++];
    }
    memset(v, 0, sizeof *v);
    snprintf(v->name, sizeof v->name, "%s", tok[1]);
    v->lo = lo;
    v->hi = hi;
    p->last = v;
    return SHL_OK;
}

static shl_code parse_term(parser *p, char **tok, int n)
{
    if (!p->last)
        return perr(p, "term before any input or output");
    if (n < 3 || !valid_name(tok[1]))
        return perr(p, "expected \"term NAME SHAPE PARAMS…\"");
    fz_var *v = p->last;
    if (v->n_terms == FZ_MAX_TERMS)
        return perr(p, "too many terms for %s", v->name);
    for (int t = 0; t < v->n_terms; t++)
        if (!strcmp(v->terms[t].name, tok[1]))
            return perr(p, "term %s declared twice for %s", tok[1], v->name);
    fz_term term;
    memset(&term, 0, sizeof term);
    snprintf(term.name, sizeof term.name, "%s", tok[1]);
    int np;
    if (!strcmp(tok[2], "triangle")) {
        term.shape = FZ_TRIANGLE;
        np = 3;
    } else if (!strcmp(tok[2], "trapezoid")) {
        term.shape = FZ_TRAPEZOID;
        np = 4;
    } else if (!strcmp(tok[2], "gaussian")) {
        term.shape = FZ_GAUSSIAN;
        np = 2;
    } else {
        return perr(p, "unknown shape \"%s\" (triangle, trapezoid, gaussian)", tok[2]);
    }
    if (n != 3 + np)
        return perr(p, "shape %s takes %s parameters", tok[2],
                    np == 3 ? "3" : (np == 4 ? "4" : "2"));
    for (int i = 0; i < np; i++)
        if (parse_double(tok[3 + i], &term.p[i]))
            return perr(p, "parameter \"%s\" is not a number", tok[3 + i]);
    if (term.shape == FZ_GAUSSIAN) {
        if (!(term.p[1] > 0))
            return perr(p, "gaussian sigma must be > 0");
    } else {
        for (int i = 1; i < np; i++)
            if (term.p[i] < term.p[i - 1])
                return perr(p, "parameters of %s must not decrease", tok[1]);
        if (term.p[np - 1] == term.p[0])
            return perr(p, "term %s has zero width", tok[1]);
    }
    v->terms[v->n_terms++] = term;
    return SHL_OK;
}

/* rule A is T [and B is U …] then OUT is V [weight W] */
static shl_code parse_rule(parser *p, char **tok, int n)
{
    fz_system *s = p->s;
    int terms[FZ_MAX_INPUTS];
    for (int i = 0; i < FZ_MAX_INPUTS; i++)
        terms[i] = -1;
    int k = 1;
    for (;;) {
        if (k + 2 >= n || strcmp(tok[k + 1], "is"))
            return perr(p, "expected \"rule VAR is TERM [and VAR is TERM]… then OUT is TERM\"");
        int v = fz_find_var(s, tok[k]);
        if (v < 0 || v >= s->n_inputs)
            return perr(p, "\"%s\" is not an input", tok[k]);
        int t = fz_find_term(s, v, tok[k + 2]);
        if (t < 0)
            return perr(p, "input %s has no term \"%s\"", tok[k], tok[k + 2]);
        if (terms[v] >= 0)
            return perr(p, "input %s used twice in one rule", tok[k]);
        terms[v] = t;
        k += 3;
        if (k < n && !strcmp(tok[k], "and")) {
            k++;
            continue;
        }
        break;
    }
    if (k + 3 >= n || strcmp(tok[k], "then") || strcmp(tok[k + 2], "is"))
        return perr(p, "expected \"then OUT is TERM\"");
    int o = fz_find_var(s, tok[k + 1]);
    if (o < s->n_inputs)
        return perr(p, "\"%s\" is not an output", tok[k + 1]);
    int ot = fz_find_term(s, o, tok[k + 3]);
    if (ot < 0)
        return perr(p, "output %s has no term \"%s\"", tok[k + 1], tok[k + 3]);
    double w = 1;
    k += 4;
    if (k < n) {
        if (k + 2 != n || strcmp(tok[k], "weight") || parse_double(tok[k + 1], &w) || w < 0 || w > 1)
            return perr(p, "trailing text; only \"weight W\" (0..1) may follow");
    }
    return add_rule(p, terms, o - s->n_inputs, ot, w);
}

/* table ROWVAR COLVAR -> OUT, then "columns T…", then "row T OUTTERM…" lines, "end" */
static shl_code parse_table_line(parser *p, char **tok, int n)
{
    fz_system *s = p->s;
    if (!strcmp(tok[0], "end")) {
        if (p->n_cols == 0)
            return perr(p, "table without columns");
        p->in_table = 0;
        return SHL_OK;
    }
    if (!strcmp(tok[0], "columns")) {
        if (p->n_cols)
            return perr(p, "columns given twice");
        if (n - 1 > FZ_MAX_TERMS || n < 2)
            return perr(p, "columns: 1..9 terms of %s", s->in[p->tcol].name);
        for (int i = 1; i < n; i++) {
            int t = fz_find_term(s, p->tcol, tok[i]);
            if (t < 0)
                return perr(p, "input %s has no term \"%s\"", s->in[p->tcol].name, tok[i]);
            p->cols[i - 1] = t;
        }
        p->n_cols = n - 1;
        return SHL_OK;
    }
    if (!strcmp(tok[0], "row")) {
        if (!p->n_cols)
            return perr(p, "\"columns\" must come before the rows");
        if (n != 2 + p->n_cols)
            return perr(p, "row needs a term of %s and one output term per column", s->in[p->trow].name);
        int rt = fz_find_term(s, p->trow, tok[1]);
        if (rt < 0)
            return perr(p, "input %s has no term \"%s\"", s->in[p->trow].name, tok[1]);
        for (int c = 0; c < p->n_cols; c++) {
            int ot = fz_find_term(s, s->n_inputs + p->tout, tok[2 + c]);
            if (ot < 0)
                return perr(p, "output %s has no term \"%s\"", s->out[p->tout].name, tok[2 + c]);
            int terms[FZ_MAX_INPUTS];
            for (int i = 0; i < FZ_MAX_INPUTS; i++)
                terms[i] = -1;
            terms[p->trow] = rt;
            terms[p->tcol] = p->cols[c];
            shl_code rc = add_rule(p, terms, p->tout, ot, 1.0);
            if (rc)
                return rc;
        }
        return SHL_OK;
    }
    return perr(p, "inside a table only \"columns\", \"row\" and \"end\" are allowed, not \"%s\"", tok[0]);
}

static shl_code parse_line(parser *p, char *line)
{
    char *tok[48];
    int n = split(line, tok, 48);
    if (n < 0)
        return perr(p, "too many words on one line");
    if (n == 0)
        return SHL_OK;
    fz_system *s = p->s;
    if (p->in_table)
        return parse_table_line(p, tok, n);
    if (!strcmp(tok[0], "system")) {
        if (n != 2 || !valid_name(tok[1]))
            return perr(p, "expected \"system NAME\"");
        snprintf(s->name, sizeof s->name, "%s", tok[1]);
        return SHL_OK;
    }
    if (!strcmp(tok[0], "input"))
        return parse_var(p, tok, n, 1);
    if (!strcmp(tok[0], "output"))
        return parse_var(p, tok, n, 0);
    if (!strcmp(tok[0], "term"))
        return parse_term(p, tok, n);
    if (!strcmp(tok[0], "rule")) {
        p->declared_rules = 1;
        return parse_rule(p, tok, n);
    }
    if (!strcmp(tok[0], "table")) {
        p->declared_rules = 1;
        if (n != 5 || strcmp(tok[3], "->"))
            return perr(p, "expected \"table ROWINPUT COLINPUT -> OUTPUT\"");
        int r = fz_find_var(s, tok[1]), c = fz_find_var(s, tok[2]), o = fz_find_var(s, tok[4]);
        if (r < 0 || r >= s->n_inputs || c < 0 || c >= s->n_inputs || r == c)
            return perr(p, "%s and %s must be two different inputs", tok[1], tok[2]);
        if (o < s->n_inputs)
            return perr(p, "\"%s\" is not an output", tok[4]);
        p->in_table = 1;
        p->trow = r;
        p->tcol = c;
        p->tout = o - s->n_inputs;
        p->n_cols = 0;
        return SHL_OK;
    }
    return perr(p, "unknown statement \"%s\"", tok[0]);
}

shl_code fz_parse(const char *text, size_t len, fz_system *s, shl_err *e)
{
    memset(s, 0, sizeof *s);
    if (len > FZ_MAX_BYTES)
        return shl_fail(e, SHL_EINVAL, "", "rule file larger than %u bytes", FZ_MAX_BYTES);
    parser p;
    memset(&p, 0, sizeof p);
    p.s = s;
    p.e = e;
    size_t i = 0;
    while (i < len) {
        size_t j = i;
        while (j < len && text[j] != '\n')
            j++;
        p.line++;
        char buf[512];
        size_t n = j - i;
        if (n >= sizeof buf)
            return perr(&p, "line longer than 511 characters");
        memcpy(buf, text + i, n);
        buf[n] = '\0';
        for (size_t k = 0; k < n; k++) {
            unsigned char ch = (unsigned char)buf[k];
            if (ch < 32 && ch != '\t' && ch != '\r')
                return perr(&p, "control character 0x%02x in the rule file", ch);
        }
        shl_code rc = parse_line(&p, buf);
        if (rc)
            return rc;
        i = j + 1;
    }
    p.line++;
    if (p.in_table)
        return perr(&p, "table not closed with \"end\"");
    if (!s->n_inputs || !s->n_outputs)
        return shl_fail(e, SHL_EINVAL, "", "a rule file needs at least one input and one output");
    for (int v = 0; v < s->n_inputs + s->n_outputs; v++)
        if (var_at(s, v)->n_terms == 0)
            return shl_fail(e, SHL_EINVAL, "", "variable %s has no terms", var_at(s, v)->name);
    if (!s->n_rules)
        return shl_fail(e, SHL_EINVAL, "", "a rule file needs at least one rule");
    for (int o = 0; o < s->n_outputs; o++) {
        const fz_var *v = &s->out[o];
        for (int k = 0; k < FZ_SAMPLES; k++) {
            double x = v->lo + (v->hi - v->lo) * k / (FZ_SAMPLES - 1);
            s->x[o][k] = x;
            for (int t = 0; t < v->n_terms; t++)
                s->mu[o][t][k] = fz_membership(&v->terms[t], x);
        }
        for (int t = 0; t < v->n_terms; t++) {
            int k0 = FZ_SAMPLES, k1 = 0;
            for (int k = 0; k < FZ_SAMPLES; k++)
                if (s->mu[o][t][k] != 0) {
                    k0 = k < k0 ? k : k0;
                    k1 = k + 1;
                }
            s->k0[o][t] = k0 < k1 ? k0 : 0;
            s->k1[o][t] = k1;
        }
    }
    return SHL_OK;
}
