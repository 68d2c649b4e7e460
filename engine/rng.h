/* SPDX-License-Identifier: MIT
 * rng.h — the engine's deterministic pseudo-random streams (xoshiro256**, seeded
 * through splitmix64). Every noise source owns one stream, so a run is bit-identical
 * for a given seed whatever else happens. No globals. */
#ifndef SHOAL_ENGINE_RNG_H
#define SHOAL_ENGINE_RNG_H

#include <stdint.h>

typedef struct rng {
    uint64_t s[4];
} rng;

/** Seeds a stream; distinct (seed, stream) pairs give independent sequences. */
void rng_seed(rng *r, uint64_t seed, uint64_t stream);

/** Next 64 random bits. */
uint64_t rng_next(rng *r);

/** Uniform in [0, 1). */
double rng_uniform(rng *r);

/** Standard normal N(0, 1) (Box–Muller; two uniforms per call, no cached state). */
double rng_normal(rng *r);

/** n standard normals (n a multiple of RNG_NORMALS_LANES) into the caller's out[],
 * drawn from the stream exactly as n calls of rng_normal draw them (the same two
 * uniforms each, in the same order) and by the same Box–Muller, but with the engine's
 * own vector log and cos in place of the C library's: each value equals
 * rng_normal's to rounding (within 3 ulp; 93 % of them bit for bit). The navigation
 * filter draws five normals a vehicle step, and libm's cos alone was 7 % of a group
 * run (issue 24). */
#define RNG_NORMALS_LANES 4
void rng_normals(rng *r, double *out, int n);

#endif
