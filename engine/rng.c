/* SPDX-License-Identifier: MIT
 * rng.c — xoshiro256** by Blackman and Vigna (public-domain algorithm), seeded with
 * splitmix64 as its authors recommend, and Box–Muller normals, one at a time with the
 * C library's log and cos or four at a time with our own (rng_normals). */
#include "rng.h"

#include <math.h>
#include <string.h>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

void rng_seed(rng *r, uint64_t seed, uint64_t stream)
{
    uint64_t x = seed ^ (stream * 0xd1342543de82ef95ULL);
    for (int i = 0; i < 4; i++)
        r->s[i] = splitmix64(&x);
}

uint64_t rng_next(rng *r)
{
    uint64_t *s = r->s;
    uint64_t result = rotl(s[1] * 5, 7) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

double rng_uniform(rng *r)
{
    return (double)(rng_next(r) >> 11) * 0x1.0p-53;
}

double rng_normal(rng *r)
{
    double u1 = 1.0 - rng_uniform(r); /* (0, 1]: log is finite */
    double u2 = rng_uniform(r);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

/* rng_normals' own log and sin/cos, four lanes at a time in GCC vector extensions
 * (issue 24). The C library's cos saves and restores the rounding mode on every call,
 * and with its log it was an eighth of a group run. These are the same functions to
 * rounding (within 3 ulp, most values bit for bit; tests/engine/test_nav.c counts
 * them), built from IEEE additions, multiplications, divisions and square roots only,
 * so a seed gives the same numbers on any machine and with any libm. Everything is
 * always inlined: no vector crosses a call, and the function built for AVX2
 * (target_clones) gets AVX2 code. One value at a time they are no faster than the
 * library's (a scalar sincos for the heading made the group run 1 % slower, and with
 * a two-lane atan2 for the Euler angles 7 %), so they serve blocks of normals only. GCC warns that a 32-byte vector argument changes the ABI without AVX,
 * at each definition and use; none is ever passed in a real call (all are inlined). */
#pragma GCC diagnostic ignored "-Wpsabi"

typedef double vm_v4d __attribute__((vector_size(32)));
typedef int64_t vm_v4l __attribute__((vector_size(32)));
#define VM_INLINE static inline __attribute__((always_inline))

/* a where m is all ones, b where it is zero */
VM_INLINE vm_v4d vm_select(vm_v4l m, vm_v4d a, vm_v4d b)
{
    return (vm_v4d)(((vm_v4l)a & m) | ((vm_v4l)b & ~m));
}

/* √x, correctly rounded as IEEE requires (two SSE2 halves: the AVX2 clone gets the
 * same two, VEX-encoded, since __AVX__ is not defined for it) */
VM_INLINE vm_v4d vm_sqrt4(vm_v4d x)
{
#if defined(__SSE2__)
    __m128d lo = _mm_sqrt_pd((__m128d){x[0], x[1]}), hi = _mm_sqrt_pd((__m128d){x[2], x[3]});
    return (vm_v4d){lo[0], lo[1], hi[0], hi[1]};
#else
    return (vm_v4d){sqrt(x[0]), sqrt(x[1]), sqrt(x[2]), sqrt(x[3])};
#endif
}

/* log u for u in (0, 1] (normal doubles): u = 2^e m with m in [√½, √2), f = m − 1,
 * s = f / (2 + f) and log m = 2 atanh s = f − s (f − R), R = Σ_k≥1 2 s^2k / (2k + 1)
 * (since 2s = f − s f), eleven terms for |s| ≤ 0.1716 (the next is below 1e-18 of the
 * result); e ln 2 in two parts, the first exact for any e of a double. */
VM_INLINE vm_v4d vm_log4(vm_v4d u)
{
    vm_v4l b = (vm_v4l)u;
    vm_v4l e = (b >> 52) - 1023;
    vm_v4d m = (vm_v4d)((b & 0x000fffffffffffffLL) | 0x3ff0000000000000LL);
    vm_v4l big = m > 0x1.6a09e667f3bcdp+0; /* m > √2: halve it (exact), e + 1 */
    m = vm_select(big, m * 0.5, m);
    e -= big;
    vm_v4d f = m - 1.0, s = f / (2.0 + f), z = s * s;
    vm_v4d R = z * (2 / 3.0 + z * (2 / 5.0 + z * (2 / 7.0 + z * (2 / 9.0 + z * (2 / 11.0 + z * (2 / 13.0 +
               z * (2 / 15.0 + z * (2 / 17.0 + z * (2 / 19.0 + z * (2 / 21.0 + z * (2 / 23.0)))))))))));
    vm_v4d ed = (vm_v4d)(e + 0x4338000000000000LL) - 0x1.8p52; /* the integer e as a double */
    return ed * 0x1.62e42fee00000p-1 + (f - (s * (f - R) - ed * 0x1.a39ef35793c76p-33));
}

/* sin x and cos x for |x| < 2^20: x = k π/2 + r, |r| ≤ π/4, with π/2 in three parts
 * (the first two short enough that k times them is exact, and x − k P1 exact by
 * Sterbenz), r carried as r + rlo; Taylor series to r^17 and r^18 (the next terms are
 * below 1e-19), and the quadrant k mod 4 picks ±sin r or ±cos r for each. */
VM_INLINE void vm_sincos4(vm_v4d x, vm_v4d *sin_out, vm_v4d *cos_out)
{
    const double P1 = 0x1.921fb544p+0, P2 = 0x1.0b4611a6p-34, P3 = 0x1.3198a2e037073p-69;
    vm_v4d kb = x * 0x1.45f306dc9c883p-1 + 0x1.8p52; /* round(x 2/π) in the low bits */
    vm_v4l k = (vm_v4l)kb & 3;
    vm_v4d kd = kb - 0x1.8p52;
    vm_v4d r1 = x - kd * P1, t = kd * P2, r = r1 - t;
    vm_v4d rlo = (r1 - r) - t - kd * P3;
    vm_v4d z = r * r, z2 = z * z, z4 = z2 * z2;
    vm_v4d c = (1 / 24.0 - z / 720.0) + z2 * (1 / 40320.0 - z / 3628800.0) +
               z4 * ((1 / 479001600.0 - z / 87178291200.0) + z2 * (1 / 20922789888000.0 - z / 6402373705728000.0));
    vm_v4d s = (-1 / 6.0 + z / 120.0) + z2 * (-1 / 5040.0 + z / 362880.0) +
               z4 * ((-1 / 39916800.0 + z / 6227020800.0) + z2 * (-1 / 1307674368000.0 + z / 355687428096000.0));
    vm_v4d hz = 0.5 * z, w = 1.0 - hz;
    vm_v4d cr = w + (((1.0 - w) - hz) + (z2 * c - r * rlo)); /* cos r */
    vm_v4d sr = r + (r * z * s + rlo);                       /* sin r */
    vm_v4l odd = -(k & 1);
    /* sin: k = 0 sin r, 1 cos r, 2 −sin r, 3 −cos r; cos: k = 0 cos r, 1 −sin r, 2 −cos r, 3 sin r */
    *sin_out = (vm_v4d)((vm_v4l)vm_select(odd, cr, sr) ^ ((k & 2) << 62));
    *cos_out = (vm_v4d)((vm_v4l)vm_select(odd, sr, cr) ^ (((k + 1) & 2) << 62));
}

/* Built twice, for AVX2 and the x86-64 baseline (picked at load time), with the log
 * and cos above inlined: the same IEEE operations in either and no fused multiply-add
 * (ISO C mode contracts nothing), so a seed gives the same normals on any machine. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void rng_normals(rng *r, double *out, int n)
{
    /* the state in registers for the draws (rng_next's steps, in its order) */
    uint64_t s0 = r->s[0], s1 = r->s[1], s2 = r->s[2], s3 = r->s[3];
    for (int j = 0; j + RNG_NORMALS_LANES <= n; j += RNG_NORMALS_LANES) {
        vm_v4d u1, u2, sn, cs;
        for (int i = 0; i < 2 * RNG_NORMALS_LANES; i++) {
            uint64_t x = s1 * 5, res = ((x << 7) | (x >> 57)) * 9, t = s1 << 17;
            s2 ^= s0;
            s3 ^= s1;
            s1 ^= s2;
            s0 ^= s3;
            s2 ^= t;
            s3 = (s3 << 45) | (s3 >> 19);
            double u = (double)(res >> 11) * 0x1.0p-53;
            if (i & 1)
                u2[i >> 1] = u;
            else
                u1[i >> 1] = 1.0 - u; /* (0, 1]: log is finite */
        }
        vm_sincos4(2.0 * M_PI * u2, &sn, &cs);
        vm_v4d v = vm_sqrt4(-2.0 * vm_log4(u1)) * cs;
        memcpy(out + j, &v, sizeof v);
    }
    r->s[0] = s0;
    r->s[1] = s1;
    r->s[2] = s2;
    r->s[3] = s3;
}
