/* symfall_pcg64.h -- numpy's PCG64 bit generator and SeedSequence, bit for bit (hand-written).
 *
 * PCG64 is the 128-bit linear congruential generator with the XSL-RR output function, exactly as
 * numpy.random.PCG64: each draw first advances state <- state * MULT + inc (mod 2^128), then
 * outputs rotr64(hi(state) ^ lo(state), state >> 122).  A double in [0, 1) is
 * (next_uint64() >> 11) * 2^-53, as numpy.random.Generator.random().
 *
 * symfall_pcg64_seed(seed, j, rng) reproduces
 *     numpy.random.PCG64(numpy.random.SeedSequence(seed, spawn_key=(j,)))
 * for 0 <= seed < 2^64: symfall's rule for the stream of trajectory j (see symfall.simulate).
 *
 * C99; uses unsigned __int128 where the compiler has it, portable 64-bit arithmetic otherwise.
 */
#ifndef SYMFALL_PCG64_H
#define SYMFALL_PCG64_H

#include <stdint.h>

typedef struct {
    uint64_t state_hi, state_lo; /* the 128-bit LCG state */
    uint64_t inc_hi, inc_lo;     /* the 128-bit increment (odd) */
} symfall_pcg64;

#define SYMFALL_PCG_MULT_HI UINT64_C(0x2360ED051FC65DA4)
#define SYMFALL_PCG_MULT_LO UINT64_C(0x4385DF649FCCF645)

#if defined(__SIZEOF_INT128__)
__extension__ typedef unsigned __int128 symfall_u128;

static inline void symfall_pcg64_step(symfall_pcg64 *r)
{
    const symfall_u128 mult = ((symfall_u128)SYMFALL_PCG_MULT_HI << 64) | SYMFALL_PCG_MULT_LO;
    symfall_u128 s = ((symfall_u128)r->state_hi << 64) | r->state_lo;
    const symfall_u128 inc = ((symfall_u128)r->inc_hi << 64) | r->inc_lo;
    s = s * mult + inc;
    r->state_hi = (uint64_t)(s >> 64);
    r->state_lo = (uint64_t)s;
}
#else
/* 64 x 64 -> 128 bit product from 32-bit halves. */
static inline void symfall_umul64(uint64_t a, uint64_t b, uint64_t *hi, uint64_t *lo)
{
    const uint64_t a0 = a & 0xFFFFFFFFu, a1 = a >> 32, b0 = b & 0xFFFFFFFFu, b1 = b >> 32;
    const uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    const uint64_t mid = (p00 >> 32) + (p01 & 0xFFFFFFFFu) + (p10 & 0xFFFFFFFFu);
    *lo = (mid << 32) | (p00 & 0xFFFFFFFFu);
    *hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
}

static inline void symfall_pcg64_step(symfall_pcg64 *r)
{
    uint64_t hi, lo;
    symfall_umul64(r->state_lo, SYMFALL_PCG_MULT_LO, &hi, &lo);
    hi += r->state_hi * SYMFALL_PCG_MULT_LO + r->state_lo * SYMFALL_PCG_MULT_HI;
    lo += r->inc_lo;
    hi += r->inc_hi + (lo < r->inc_lo);
    r->state_hi = hi;
    r->state_lo = lo;
}
#endif

/* Next 64 random bits (advance, then XSL-RR output of the new state). */
static inline uint64_t symfall_pcg64_next64(symfall_pcg64 *r)
{
    uint64_t x;
    unsigned rot;
    symfall_pcg64_step(r);
    x = r->state_hi ^ r->state_lo;
    rot = (unsigned)(r->state_hi >> 58);
    return (x >> rot) | (x << ((64u - rot) & 63u));
}

/* A double uniform on [0, 1): numpy's Generator.random(). */
static inline double symfall_pcg64_double(symfall_pcg64 *r)
{
    return (double)(symfall_pcg64_next64(r) >> 11) * 0x1.0p-53;
}

/* ---- draws ahead ----------------------------------------------------------------------------
 * The LCG jumps: k draws after state s the state is M^k s + inc (M^(k-1) + ... + 1).  With those
 * constants precomputed for k = 1, 2, 3 (symfall_pcg64_ahead, from the increment only), a loop
 * that takes three draws a sample carries t, the state of the sample's first draw, computes the
 * second draw's state M t + inc (and the third's, M^2 t + c2, only where it is used), and moves
 * on with t <- M^3 t + c3: the serial chain of the generator is one 128-bit multiply-add per
 * sample instead of three, and a draw whose value is not used costs nothing.  The values are
 * those of successive symfall_pcg64_next64 calls, bit for bit. */
#if defined(__GNUC__) || defined(__clang__)
#define SYMFALL_INLINE static inline __attribute__((always_inline))
#else
#define SYMFALL_INLINE static inline
#endif

typedef struct {
    uint64_t hi, lo;
} symfall_w128;

/* x * m + c (mod 2^128) */
SYMFALL_INLINE symfall_w128 symfall_w128_muladd(symfall_w128 x, symfall_w128 m, symfall_w128 c)
{
    symfall_w128 out;
#if defined(__SIZEOF_INT128__)
    const symfall_u128 r = (((symfall_u128)x.hi << 64) | x.lo) * (((symfall_u128)m.hi << 64) | m.lo)
                           + (((symfall_u128)c.hi << 64) | c.lo);
    out.hi = (uint64_t)(r >> 64);
    out.lo = (uint64_t)r;
#else
    uint64_t hi, lo;
    symfall_umul64(x.lo, m.lo, &hi, &lo);
    hi += x.hi * m.lo + x.lo * m.hi;
    lo += c.lo;
    hi += c.hi + (lo < c.lo);
    out.hi = hi;
    out.lo = lo;
#endif
    return out;
}

/* XSL-RR output of a state, as a double in [0, 1) (numpy's Generator.random()). */
SYMFALL_INLINE double symfall_pcg64_output_double(symfall_w128 s)
{
    const uint64_t x = s.hi ^ s.lo;
    const unsigned rot = (unsigned)(s.hi >> 58);
    return (double)(((x >> rot) | (x << ((64u - rot) & 63u))) >> 11) * 0x1.0p-53;
}

typedef struct {
    symfall_w128 m1, c1, m2, c2, m3, c3; /* state k draws later = m_k * state + c_k */
} symfall_pcg64_ahead;

static inline void symfall_pcg64_ahead_init(const symfall_pcg64 *r, symfall_pcg64_ahead *a)
{
    const symfall_w128 zero = {0, 0};
    a->m1.hi = SYMFALL_PCG_MULT_HI;
    a->m1.lo = SYMFALL_PCG_MULT_LO;
    a->c1.hi = r->inc_hi;
    a->c1.lo = r->inc_lo;
    a->m2 = symfall_w128_muladd(a->m1, a->m1, zero);
    a->c2 = symfall_w128_muladd(a->c1, a->m1, a->c1);
    a->m3 = symfall_w128_muladd(a->m2, a->m1, zero);
    a->c3 = symfall_w128_muladd(a->c2, a->m1, a->c1);
}

/* The state k draws after the generator's current state (k = 1, 2, 3). */
SYMFALL_INLINE symfall_w128 symfall_pcg64_peek(const symfall_pcg64 *r, const symfall_pcg64_ahead *a,
                                               int k)
{
    symfall_w128 x;
    x.hi = r->state_hi;
    x.lo = r->state_lo;
    return symfall_w128_muladd(x, k == 1 ? a->m1 : k == 2 ? a->m2 : a->m3,
                               k == 1 ? a->c1 : k == 2 ? a->c2 : a->c3);
}

/* ---- numpy.random.SeedSequence (pool size 4, 32-bit words) ------------------------------- */
#define SYMFALL_SS_INIT_A UINT32_C(0x43b0d7e5)
#define SYMFALL_SS_MULT_A UINT32_C(0x931e8875)
#define SYMFALL_SS_INIT_B UINT32_C(0x8b51f9dd)
#define SYMFALL_SS_MULT_B UINT32_C(0x58f38ded)
#define SYMFALL_SS_MIX_L UINT32_C(0xca01f9dd)
#define SYMFALL_SS_MIX_R UINT32_C(0x4973f715)

static inline uint32_t symfall_ss_hashmix(uint32_t value, uint32_t *hash_const)
{
    value ^= *hash_const;
    *hash_const *= SYMFALL_SS_MULT_A;
    value *= *hash_const;
    value ^= value >> 16;
    return value;
}

static inline uint32_t symfall_ss_mix(uint32_t x, uint32_t y)
{
    uint32_t result = SYMFALL_SS_MIX_L * x - SYMFALL_SS_MIX_R * y;
    result ^= result >> 16;
    return result;
}

/* numpy's _int_to_uint32_array: little-endian 32-bit words, [0] for zero. */
static inline int symfall_ss_words(uint64_t n, uint32_t *w)
{
    int len = 0;
    if (n == 0) {
        w[len++] = 0;
    }
    while (n > 0) {
        w[len++] = (uint32_t)(n & 0xFFFFFFFFu);
        n >>= 32;
    }
    return len;
}

/* PCG64(SeedSequence(seed, spawn_key=(j,))). */
static inline void symfall_pcg64_seed(uint64_t seed, uint64_t j, symfall_pcg64 *r)
{
    uint32_t entropy[6] = {0, 0, 0, 0, 0, 0}, spawn[2], pool[4], words[8];
    uint32_t hash_const = SYMFALL_SS_INIT_A;
    uint64_t val[4];
    int n_run, n_spawn, n, i, s, d;

    n_run = symfall_ss_words(seed, entropy);
    if (n_run < 4) {
        n_run = 4; /* a spawn key pads the run entropy to the pool size with zeros */
    }
    n_spawn = symfall_ss_words(j, spawn);
    for (i = 0; i < n_spawn; ++i) {
        entropy[n_run + i] = spawn[i];
    }
    n = n_run + n_spawn;
    for (i = 0; i < 4; ++i) {
        pool[i] = symfall_ss_hashmix(i < n ? entropy[i] : 0u, &hash_const);
    }
    for (s = 0; s < 4; ++s) {
        for (d = 0; d < 4; ++d) {
            if (s != d) {
                pool[d] = symfall_ss_mix(pool[d], symfall_ss_hashmix(pool[s], &hash_const));
            }
        }
    }
    for (s = 4; s < n; ++s) {
        for (d = 0; d < 4; ++d) {
            pool[d] = symfall_ss_mix(pool[d], symfall_ss_hashmix(entropy[s], &hash_const));
        }
    }
    /* generate_state(4, uint64): 8 words, then little-endian pairs */
    hash_const = SYMFALL_SS_INIT_B;
    for (i = 0; i < 8; ++i) {
        uint32_t v = pool[i % 4] ^ hash_const;
        hash_const *= SYMFALL_SS_MULT_B;
        v *= hash_const;
        v ^= v >> 16;
        words[i] = v;
    }
    for (i = 0; i < 4; ++i) {
        val[i] = (uint64_t)words[2 * i] | ((uint64_t)words[2 * i + 1] << 32);
    }
    /* pcg64_set_seed: initstate = (val0, val1), initseq = (val2, val3) as (high, low) */
    r->state_hi = 0;
    r->state_lo = 0;
    r->inc_hi = (val[2] << 1) | (val[3] >> 63);
    r->inc_lo = (val[3] << 1) | 1u;
    symfall_pcg64_step(r);
    r->state_lo += val[1];
    r->state_hi += val[0] + (r->state_lo < val[1]);
    symfall_pcg64_step(r);
}

#endif /* SYMFALL_PCG64_H */
