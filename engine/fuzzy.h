/* SPDX-License-Identifier: MIT
 * fuzzy.h — a reusable Mamdani fuzzy inference engine (seed 000 §2.4.2): linguistic
 * variables with triangular, trapezoidal and gaussian terms; rules combining input
 * terms with min (AND); max aggregation of the clipped consequents; centre-of-gravity
 * defuzzification over the output universe, the seed's method.
 *
 * Rule bases live in data files (engine/fuzzy/NAME.fz, grammar in engine/fuzzy/README.md),
 * parsed from a caller-given buffer; a syntax error names the line. The engine is unit
 * agnostic: a file's universes are in whatever units it documents, and the caller
 * converts at its edge.
 *
 * Ownership: fz_system is a plain struct in caller storage (about 60 kB with its
 * precomputed output samples), filled by fz_parse and read-only afterwards; fz_eval
 * neither allocates nor writes to it, so one system may serve many vehicles. */
#ifndef SHOAL_ENGINE_FUZZY_H
#define SHOAL_ENGINE_FUZZY_H

#include <stddef.h>

#include "shl.h"

#define FZ_MAX_INPUTS 4
#define FZ_MAX_OUTPUTS 2
#define FZ_MAX_TERMS 9
#define FZ_MAX_RULES 96
#define FZ_NAME 24
#define FZ_SAMPLES 101 /* points of the output universe the centroid is taken over */
#define FZ_MAX_BYTES (64u * 1024u)

typedef enum fz_shape { FZ_TRIANGLE = 0, FZ_TRAPEZOID, FZ_GAUSSIAN } fz_shape;

/** A term: triangle (a, b, c) with peak b; trapezoid (a, b, c, d) with plateau b..c;
 *  gaussian (mean, sigma). a = b (or c = d) makes a shoulder open to that side. */
typedef struct fz_term {
    char name[FZ_NAME];
    fz_shape shape;
    double p[4];
} fz_term;

typedef struct fz_var {
    char name[FZ_NAME];
    double lo, hi; /* universe; inputs are clamped to it */
    int n_terms;
    fz_term terms[FZ_MAX_TERMS];
} fz_var;

/** IF in_1 is term[0] AND … THEN out is out_term. term −1 = "any" (input not used). */
typedef struct fz_rule {
    int term[FZ_MAX_INPUTS];
    int out;
    int out_term;
    double weight; /* 0..1, multiplies the firing strength */
} fz_rule;

typedef struct fz_system {
    char name[FZ_NAME];
    int n_inputs, n_outputs, n_rules;
    fz_var in[FZ_MAX_INPUTS], out[FZ_MAX_OUTPUTS];
    fz_rule rules[FZ_MAX_RULES];
    /* precomputed: output universe samples and each output term's membership there */
    double x[FZ_MAX_OUTPUTS][FZ_SAMPLES];
    double mu[FZ_MAX_OUTPUTS][FZ_MAX_TERMS][FZ_SAMPLES];
    /* the samples where each output term's membership is not zero: k0 ≤ k < k1 */
    int k0[FZ_MAX_OUTPUTS][FZ_MAX_TERMS], k1[FZ_MAX_OUTPUTS][FZ_MAX_TERMS];
} fz_system;

/** Parses a rule file of len bytes into *s. On error returns SHL_EINVAL with e->field
 *  "line N" and a message saying what is wrong there. */
shl_code fz_parse(const char *text, size_t len, fz_system *s, shl_err *e);

/** Evaluates s for inputs in[0..n_inputs−1], writing out[0..n_outputs−1]. Inputs outside
 *  a universe are clamped to it. When no rule fires for an output, that output is the
 *  middle of its universe. */
void fz_eval(const fz_system *s, const double *in, double *out);

/** Membership of x in term t, in [0, 1]. */
double fz_membership(const fz_term *t, double x);

/** Index of a variable (inputs first, then outputs as n_inputs + k) or −1. */
int fz_find_var(const fz_system *s, const char *name);

/** Index of a term of variable v (as fz_find_var numbers it), or −1. */
int fz_find_term(const fz_system *s, int v, const char *name);

/** A representative point of a term: the peak, the middle of the plateau or the mean. */
double fz_term_centre(const fz_term *t);

/** Centroid of a term's own shape over the universe [lo, hi] (sampled like fz_eval). */
double fz_term_centroid(const fz_system *s, int out, int term);

#endif
