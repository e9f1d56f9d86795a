/* symfall_mixture.h -- sampling the two-part velocity mixture, bit for bit as symfall.mixtures.sampling.
 *
 * The stream contract of Superposition.sample(n, rng): each sample takes three doubles
 * (u0, u1, u2) from the stream, in order; it comes from the first part if u0 < weight, else from
 * the second; then, on that part's (a, b) (and mode for the triangular family):
 *   uniform     a + (b - a) * u1
 *   triangular  a + sqrt(u1 * (b - a) * (mode - a))        if u1 < (mode - a) / (b - a)
 *               b - sqrt((1 - u1) * (b - a) * (b - mode))  otherwise
 *   wigner      0.5 * (a + b) + 0.5 * (b - a) * sqrt(u1) * cos(2 * pi * u2)
 * The regime-switching noise (beyond the paper: symfall.mixtures.chain) uses the same three doubles
 * and no more: the part of a draw is the first iff u0 < thr, where thr is w for the first draw of a
 * trajectory and, for every later draw, next_threshold[part of the previous draw] =
 * (w + (1 - w) * kappa, w - w * kappa); with kappa = 0 (the paper's iid noise) thr is always w.
 * The explicit-duration (semi-Markov) chain (symfall.mixtures.semi_markov) uses the same three
 * doubles too: its state z = s * L + age - 1 (part s, age capped at L) is carried in the same
 * double *thr (an exact integer >= 0, or -1 before a trajectory's first draw); the first draw's
 * z is the first k with u0 < start[k] (else the last), every later one z + 1 (or z at age L) iff
 * u0 < cont[z], else the other part's first age; the part is z >= L.  The tables are doubles
 * computed once by symfall (the mixture vector's tail), so only comparisons are made here.
 * The operations are written in the same order as numpy evaluates them (left to right), so the
 * values agree to the last bit except where libm's cos and numpy's differ (at most an ulp).
 * Hand-written, C99.
 */
#ifndef SYMFALL_MIXTURE_H
#define SYMFALL_MIXTURE_H

#include <math.h>
#include <stdint.h>
#include "symfall_pcg64.h"

enum { SYMFALL_UNIFORM = 0, SYMFALL_TRIANGULAR = 1, SYMFALL_WIGNER = 2 };

/* One part, with the constants the transforms use precomputed (same values numpy computes). */
typedef struct {
    double a, b, mode;
    double b_a;      /* b - a */
    double mode_a;   /* mode - a */
    double b_mode;   /* b - mode */
    double split;    /* (mode - a) / (b - a) */
    double centre;   /* 0.5 * (a + b) */
    double half;     /* 0.5 * (b - a) */
} symfall_part;

typedef struct {
    int family;      /* SYMFALL_UNIFORM, SYMFALL_TRIANGULAR or SYMFALL_WIGNER */
    double weight;   /* w: probability of the first (low-velocity) part */
    double mean;     /* E V: the noise is eta = V - mean */
    /* the next draw's threshold on u0 after a draw from part [0] / [1]:
     * (w + (1 - w) * kappa, w - w * kappa), both w for kappa = 0 */
    double next_threshold[2];
    /* the semi-Markov chain: n_states = 2L (0: the two-threshold chain above), its continuation
     * thresholds cont[n_states] and cumulative stationary law start[n_states] */
    int64_t n_states, ages;
    const double *cont, *start;
    symfall_part part[2];
} symfall_mixture;

static inline void symfall_part_init(symfall_part *p, double a, double b, double mode)
{
    p->a = a;
    p->b = b;
    p->mode = mode;
    p->b_a = b - a;
    p->mode_a = mode - a;
    p->b_mode = b - mode;
    p->split = p->mode_a / p->b_a;
    p->centre = 0.5 * (a + b);
    p->half = 0.5 * (b - a);
}

/* params: weight, a1, b1, mode1, a2, b2, mode2, mean, kappa, K, then (K > 0, the semi-Markov
 * chain's 2L states) cont[K] and start[K] (mode ignored unless triangular; kappa the two-state
 * chain's persistence, 0 for the paper's iid noise and for the semi-Markov chain).  The tables
 * are read in place: params must outlive the mixture.
 * Returns 0, or -1 for an unknown family, a threshold outside [0, 1], kappa >= 1, or K that is
 * not an even count of at most 2^17 (the two-state chain's K is 0). */
static inline int symfall_mixture_init(symfall_mixture *m, int family, const double *params)
{
    if (family != SYMFALL_UNIFORM && family != SYMFALL_TRIANGULAR && family != SYMFALL_WIGNER) {
        return -1;
    }
    m->family = family;
    m->weight = params[0];
    symfall_part_init(&m->part[0], params[1], params[2], params[3]);
    symfall_part_init(&m->part[1], params[4], params[5], params[6]);
    m->mean = params[7];
    m->next_threshold[0] = m->weight + (1.0 - m->weight) * params[8];
    m->next_threshold[1] = m->weight - m->weight * params[8];
    if (!(params[8] < 1.0) || !(m->next_threshold[0] >= 0.0 && m->next_threshold[0] <= 1.0)
        || !(m->next_threshold[1] >= 0.0 && m->next_threshold[1] <= 1.0)) {
        return -1;
    }
    if (!(params[9] >= 0.0 && params[9] <= 131072.0) || params[9] != (double)(int64_t)params[9]
        || ((int64_t)params[9]) % 2 != 0 || (params[9] > 0.0 && params[8] != 0.0)) {
        return -1;
    }
    m->n_states = (int64_t)params[9];
    m->ages = m->n_states / 2;
    m->cont = params + 10;
    m->start = params + 10 + m->n_states;
    return 0;
}

/* The chain state before a trajectory's first draw: w (the two-state chain's first threshold) or
 * -1 (the semi-Markov chain's start). */
static inline double symfall_chain_start(const symfall_mixture *m)
{
    return m->n_states > 0 ? -1.0 : m->weight;
}

/* The semi-Markov chain's part of a draw (0 low, 1 high) from its u0; *z the previous draw's
 * state (-1 at the start) becomes this draw's. */
static inline int symfall_semi_markov_part(const symfall_mixture *m, double u0, double *z)
{
    int64_t k = (int64_t)*z;
    if (*z < 0.0) {
        k = 0;
        while (k < m->n_states - 1 && !(u0 < m->start[k])) {
            ++k;
        }
    } else if (u0 < m->cont[k]) {
        if (k != m->ages - 1 && k != m->n_states - 1) { /* age L stays L */
            ++k;
        }
    } else {
        k = k < m->ages ? m->ages : 0;
    }
    *z = (double)k;
    return k >= m->ages;
}

/* The part of a draw (0 low, 1 high) from its u0 and the chain state *thr, updated. */
static inline int symfall_draw_part(const symfall_mixture *m, double u0, double *thr)
{
    int high;
    if (m->n_states > 0) {
        return symfall_semi_markov_part(m, u0, thr);
    }
    high = !(u0 < *thr);
    *thr = m->next_threshold[high];
    return high;
}

/* One draw V of the mixture (three doubles of the stream); *thr is the threshold of this draw's
 * u0 (m->weight for a trajectory's first draw) and becomes the next draw's. */
static inline double symfall_mixture_sample(const symfall_mixture *m, symfall_pcg64 *rng,
                                            double *thr)
{
    const double u0 = symfall_pcg64_double(rng);
    const double u1 = symfall_pcg64_double(rng);
    const double u2 = symfall_pcg64_double(rng);
    const int high = symfall_draw_part(m, u0, thr);
    const symfall_part *p = &m->part[high];
    switch (m->family) {
    case SYMFALL_TRIANGULAR:
        if (u1 < p->split) {
            return p->a + sqrt(u1 * p->b_a * p->mode_a);
        }
        return p->b - sqrt((1.0 - u1) * p->b_a * p->b_mode);
    case SYMFALL_WIGNER:
        /* 0x1.921fb54442d18p+2 is 2 * pi rounded to double, as numpy's 2 * np.pi */
        return p->centre + p->half * sqrt(u1) * cos(0x1.921fb54442d18p+2 * u2);
    default:
        return p->a + p->b_a * u1;
    }
}

/* The same draw as symfall_mixture_sample, bit for bit, from t, the state of its first draw (the
 * second and third draws' states are M t + inc and M^2 t + c2, symfall_pcg64_ahead), the family
 * given as an argument: called with a constant family, the compiler specialises the loop around
 * it, and the third double, which only the Wigner transform uses, is not formed for the others.
 * The caller advances t by three draws (t <- M^3 t + c3).  *thr as for symfall_mixture_sample. */
SYMFALL_INLINE double symfall_mixture_sample_at(const symfall_mixture *m, int family,
                                                symfall_w128 t, const symfall_pcg64_ahead *ahead,
                                                double *thr)
{
    const double u0 = symfall_pcg64_output_double(t);
    const double u1 = symfall_pcg64_output_double(symfall_w128_muladd(t, ahead->m1, ahead->c1));
    const int high = symfall_draw_part(m, u0, thr);
    const symfall_part *p = &m->part[high];
    switch (family) {
    case SYMFALL_TRIANGULAR:
        if (u1 < p->split) {
            return p->a + sqrt(u1 * p->b_a * p->mode_a);
        }
        return p->b - sqrt((1.0 - u1) * p->b_a * p->b_mode);
    case SYMFALL_WIGNER:
        return p->centre + p->half * sqrt(u1) * cos(0x1.921fb54442d18p+2 * symfall_pcg64_output_double(
                                                        symfall_w128_muladd(t, ahead->m2, ahead->c2)));
    default:
        return p->a + p->b_a * u1;
    }
}

#endif /* SYMFALL_MIXTURE_H */
