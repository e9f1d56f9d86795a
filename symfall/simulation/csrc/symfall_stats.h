/* symfall_stats.h -- the pattern statistics of a velocity trajectory in one streaming C pass.
 *
 * The same numbers as symfall.patterns.accumulators.RunAccumulator (the Python reference), fed
 * with the trajectory in blocks of at most SYMFALL_STATS_BLOCK samples (cache-sized), with the
 * state carried across blocks and calls, so that a trajectory can be fed in chunks as it is
 * simulated and never kept.  Memory O(max_lag + bins + windows) plus one block of scratch.
 *
 * Per trajectory (one symfall_stats, reset by the caller between trajectories):
 *   moments      (count, mean, M2) of the trajectory and of each window: per block two-pass
 *                (mean, then the sum of squared deviations), merged by Chan's formulas;
 *   lags         for k = 0 .. max_lag: sum y_n y_{n+k}, sum y_n, sum y_{n+k} and the number of
 *                pairs, y = v - ref, over the pairs whose later element is in the block (the
 *                last max_lag values of y carried to the next block);
 *   threshold    samples above it (v > threshold), and excursions (maximal runs above it; the
 *                "above" state of the previous sample carried), per trajectory and per window;
 *   histogram    counts[j] = #{edges[j] <= v < edges[j+1]} (the last bin closed), values outside
 *                ignored: numpy.histogram(v, bins=edges) exactly (on a uniform grid most bins
 *                come from the bin width alone: symfall_stats_hist);
 *   tails        with the histogram: the samples below edges[0] and above edges[bins], and
 *                the sums of their distances to those edges (the W1 integral beyond a fixed
 *                grid, exactly, so that the grid need not cover the trajectory's range), taken
 *                where the histogram's vector loop hands a sample outside the grid to the
 *                scalar one (symfall_stats_hist_one);
 *   range        the smallest and largest value;
 *   bursts       (SYMFALL_STATS_BURSTS) the bursts robust to tracking noise, exactly as
 *                symfall.patterns.bursts.burst_runs defines them: each sample first read as the
 *                data were (y = v + the reading noise: none; white noise of sd sigma; or white
 *                position noise of sd sigma differenced centrally, (m_{n+1} - m_{n-1})/(2 dt)),
 *                its normals by the polar method from the noise's own PCG64 stream; then the
 *                hysteresis state about threshold +- band and the minimum dwell, as a state
 *                machine whose open runs are carried across blocks and calls (one scalar pass:
 *                a change of state is accepted once the new raw state has held min_dwell
 *                samples, and dated back to its first sample).
 * Each part is its own tight loop over the block (vectorised where the compiler has vector
 * extensions; the lag products four-lane with AVX2 where the processor has it, the same sums).
 * Sums inside a block use four independent partial sums; the block's sums are added to the
 * totals with Neumaier's compensation, so the result does not depend on how the trajectory was
 * cut into calls beyond a few ulps.  Velocities in the trajectory's unit, time in steps.
 * Hand-written, C99.
 */
#ifndef SYMFALL_STATS_H
#define SYMFALL_STATS_H

#include <math.h>
#include <stdint.h>
#include "symfall_pcg64.h"

/* Two doubles per operation (SSE2, NEON) where the compiler has vector extensions (GCC, clang);
 * plain C otherwise.  Each partial sum is a fixed set of the block's samples, so with vector
 * extensions the results do not depend on the compiler or the processor. */
#if defined(__GNUC__) || defined(__clang__)
#define SYMFALL_STATS_VEC 1
typedef double symfall_v2d __attribute__((vector_size(16), aligned(8)));
typedef int64_t symfall_v2i __attribute__((vector_size(16), aligned(8)));
/* Lane-wise a < b ? a : b and a > b ? a : b (b where a is NaN): one instruction each on
 * x86-64 (MINPD and MAXPD have exactly these semantics), a mask and a blend elsewhere. */
#if defined(__SSE2__)
#include <emmintrin.h>
#define symfall_vmin(a, b) ((symfall_v2d)_mm_min_pd((__m128d)(a), (__m128d)(b)))
#define symfall_vmax(a, b) ((symfall_v2d)_mm_max_pd((__m128d)(a), (__m128d)(b)))
#else
static inline symfall_v2d symfall_vmin(symfall_v2d a, symfall_v2d b)
{
    const symfall_v2i m = a < b;
    return (symfall_v2d)(((symfall_v2i)a & m) | ((symfall_v2i)b & ~m));
}
static inline symfall_v2d symfall_vmax(symfall_v2d a, symfall_v2d b)
{
    const symfall_v2i m = a > b;
    return (symfall_v2d)(((symfall_v2i)a & m) | ((symfall_v2i)b & ~m));
}
#endif
#endif

/* Samples per inner block (32 KiB of doubles: the block and its shifted copy stay in L1/L2). */
#define SYMFALL_STATS_BLOCK 4096

/* What a feed computes (flags). */
#define SYMFALL_STATS_MOMENTS 1 /* moments, lags and the window moments */
#define SYMFALL_STATS_ABOVE 2   /* samples above the threshold and excursions, per window too */
#define SYMFALL_STATS_HIST 4    /* the histogram on the given edges */
#define SYMFALL_STATS_REF_FIRST 8 /* ref := the first sample fed (then the flag is cleared) */
#define SYMFALL_STATS_TAILS 16  /* with the histogram: the tails beyond its edges */
#define SYMFALL_STATS_BURSTS 32 /* the bursts robust to tracking noise (about the threshold) */

/* The reading noise of SYMFALL_STATS_BURSTS (noise_kind). */
#define SYMFALL_NOISE_NONE 0     /* y = v */
#define SYMFALL_NOISE_VELOCITY 1 /* y_n = v_n + sigma z_n */
#define SYMFALL_NOISE_POSITION 2 /* y_n = v_n + sigma (z_{n+1} - z_{n-1}) scale, scale 1/(2 dt) */

/* The state of one trajectory's accumulator; the arrays belong to the caller.  Field order and
 * types are mirrored by symfall/patterns/cstats.py (ctypes): every field is 8 bytes. */
typedef struct {
    int64_t flags, max_lag, windows, bins;
    double threshold, ref;
    int64_t n;                /* samples fed so far (the position in the trajectory) */
    double mean, m2;          /* moments of the trajectory */
    double lo, hi;            /* its range */
    int64_t above, excursions, prev_above;
    int64_t carry_n;          /* values of y carried (<= max_lag) */
    double *lag;              /* 2 (max_lag + 1): sum and compensation, per lag */
    double *head;             /* 2 (max_lag + 1) */
    double *tail;             /* 2 (max_lag + 1) */
    int64_t *pairs;           /* max_lag + 1 */
    double *ext;              /* scratch: max_lag + SYMFALL_STATS_BLOCK (carry, then the block) */
    const int64_t *win_edges; /* windows + 1: window j holds samples [edges[j], edges[j+1]) */
    int64_t *win_n;           /* windows */
    double *win_mean, *win_m2;
    int64_t *win_above;
    const double *hist_edges; /* bins + 1, increasing */
    int64_t *hist_counts;     /* SYMFALL_STATS_HIST_COPIES (bins + 1) (symfall_stats_hist) */
    double hist_inv_width;    /* bins / (edges[bins] - edges[0]), for the first guess of a bin */
    int64_t bad;              /* position of the first non-finite sample fed, or -1 */
    int64_t hist_uniform;     /* symfall_stats_uniform of the edges; -1: not yet known */
    int64_t under_n, over_n;  /* samples below edges[0], above edges[bins] (SYMFALL_STATS_TAILS) */
    double under[2], over[2]; /* sums of edges[0] - v and v - edges[bins] (sum, compensation) */
    /* SYMFALL_STATS_BURSTS: the settings (set by the caller), then the state (zero at start) */
    double burst_band;        /* h >= 0 [velocity units] */
    int64_t burst_min_dwell;  /* d >= 1 [samples] */
    int64_t noise_kind;       /* SYMFALL_NOISE_* */
    double noise_sigma;       /* sigma: velocity units (VELOCITY) or length (POSITION) */
    double noise_scale;       /* POSITION: 1 / (2 dt) [1/s] */
    uint64_t noise_rng[4];    /* the noise's PCG64 state (state_hi, state_lo, inc_hi, inc_lo) */
    int64_t bursts;           /* accepted burst runs closed so far */
    int64_t burst_steps;      /* the samples in them */
    int64_t burst_raw;        /* the raw (hysteresis) state of the last sample */
    int64_t burst_raw_len;    /* the length of its run so far */
    int64_t burst_acc;        /* the accepted state */
    int64_t burst_acc_len;    /* the accepted run's samples before the raw run */
    double noise_z[2];        /* POSITION: z_{n-1}, z_n (the last two position normals) */
    double noise_spare;       /* the polar method's second normal, when noise_has_spare */
    int64_t noise_has_spare;
} symfall_stats;

/* total += x with Neumaier's compensation (sum in t[0], compensation in t[1]). */
static inline void symfall_stats_add(double *t, double x)
{
    const double s = t[0] + x;
    if (fabs(t[0]) >= fabs(x)) {
        t[1] += (t[0] - s) + x;
    } else {
        t[1] += (x - s) + t[0];
    }
    t[0] = s;
}

/* Chan's merge of (nb, mb, m2b) into (n, mean, m2), as symfall.patterns.accumulators.Moments. */
static inline void symfall_stats_merge(int64_t *n, double *mean, double *m2, int64_t nb,
                                       double mb, double m2b)
{
    int64_t t;
    double delta;
    if (nb == 0) {
        return;
    }
    if (*n == 0) {
        *n = nb;
        *mean = mb;
        *m2 = m2b;
        return;
    }
    t = *n + nb;
    delta = mb - *mean;
    *mean += delta * (double)nb / (double)t;
    *m2 += m2b + delta * delta * (double)(*n) * (double)nb / (double)t;
    *n = t;
}

/* sum of x[0..n) with four partial sums. */
static inline double symfall_stats_sum(const double *x, int64_t n)
{
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int64_t i = 0;
#ifdef SYMFALL_STATS_VEC
    {
        /* the same four partial sums, as the lanes of two vectors */
        symfall_v2d a = {0.0, 0.0}, b = a;
        for (; i + 4 <= n; i += 4) {
            a += *(const symfall_v2d *)(x + i);
            b += *(const symfall_v2d *)(x + i + 2);
        }
        s0 = a[0];
        s1 = a[1];
        s2 = b[0];
        s3 = b[1];
    }
#endif
    for (; i + 4 <= n; i += 4) {
        s0 += x[i];
        s1 += x[i + 1];
        s2 += x[i + 2];
        s3 += x[i + 3];
    }
    for (; i < n; ++i) {
        s0 += x[i];
    }
    return (s0 + s1) + (s2 + s3);
}

/* sum of (x - m)^2 over x[0..n), four partial sums. */
static inline double symfall_stats_ss(const double *x, int64_t n, double m)
{
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0, d0, d1, d2, d3;
    int64_t i = 0;
#ifdef SYMFALL_STATS_VEC
    {
        /* the same four partial sums, as the lanes of two vectors */
        const symfall_v2d mm = {m, m};
        symfall_v2d a = {0.0, 0.0}, b = a;
        for (; i + 4 <= n; i += 4) {
            const symfall_v2d u = *(const symfall_v2d *)(x + i) - mm;
            const symfall_v2d v = *(const symfall_v2d *)(x + i + 2) - mm;
            a += u * u;
            b += v * v;
        }
        s0 = a[0];
        s1 = a[1];
        s2 = b[0];
        s3 = b[1];
    }
#endif
    for (; i + 4 <= n; i += 4) {
        d0 = x[i] - m;
        d1 = x[i + 1] - m;
        d2 = x[i + 2] - m;
        d3 = x[i + 3] - m;
        s0 += d0 * d0;
        s1 += d1 * d1;
        s2 += d2 * d2;
        s3 += d3 * d3;
    }
    for (; i < n; ++i) {
        d0 = x[i] - m;
        s0 += d0 * d0;
    }
    return (s0 + s1) + (s2 + s3);
}

/* sum of a[i] * b[i] over [0, n), eight partial sums. */
static inline double symfall_stats_dot(const double *a, const double *b, int64_t n)
{
    int64_t i = 0;
#ifdef SYMFALL_STATS_VEC
    symfall_v2d s0 = {0.0, 0.0}, s1 = s0, s2 = s0, s3 = s0;
    for (; i + 8 <= n; i += 8) {
        s0 += *(const symfall_v2d *)(a + i) * *(const symfall_v2d *)(b + i);
        s1 += *(const symfall_v2d *)(a + i + 2) * *(const symfall_v2d *)(b + i + 2);
        s2 += *(const symfall_v2d *)(a + i + 4) * *(const symfall_v2d *)(b + i + 4);
        s3 += *(const symfall_v2d *)(a + i + 6) * *(const symfall_v2d *)(b + i + 6);
    }
    s0 = (s0 + s1) + (s2 + s3);
    {
        double t = s0[0] + s0[1];
        for (; i < n; ++i) {
            t += a[i] * b[i];
        }
        return t;
    }
#else
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    for (; i + 4 <= n; i += 4) {
        s0 += a[i] * b[i];
        s1 += a[i + 1] * b[i + 1];
        s2 += a[i + 2] * b[i + 2];
        s3 += a[i + 3] * b[i + 3];
    }
    for (; i < n; ++i) {
        s0 += a[i] * b[i];
    }
    return (s0 + s1) + (s2 + s3);
#endif
}

/* One sweep over a block: y = x - ref into y, the range merged into (lo, hi), and the sums of x
 * and y; returns 0, or 1 when the sum of x is not finite (a value is not finite, or the sum
 * overflowed: the caller looks). */
static inline int symfall_stats_first(const double *x, int64_t n, double ref, double *y,
                                      double *lo, double *hi, double *sx, double *sy)
{
    int64_t i = 0;
    double a = *lo, b = *hi, tx, ty;
#ifdef SYMFALL_STATS_VEC
    /* independent chains: two lanes each of the sums, the smallest and the largest */
    symfall_v2d va0 = {a, a}, vb0 = {b, b}, va1 = va0, vb1 = vb0, x0 = {0.0, 0.0}, x1 = x0,
                y0 = x0, y1 = x0;
    const symfall_v2d r = {ref, ref};
    for (; i + 4 <= n; i += 4) {
        const symfall_v2d u = *(const symfall_v2d *)(x + i), v = *(const symfall_v2d *)(x + i + 2);
        const symfall_v2d yu = u - r, yv = v - r;
        *(symfall_v2d *)(y + i) = yu;
        *(symfall_v2d *)(y + i + 2) = yv;
        x0 += u;
        x1 += v;
        y0 += yu;
        y1 += yv;
        va0 = symfall_vmin(u, va0);
        va1 = symfall_vmin(v, va1);
        vb0 = symfall_vmax(u, vb0);
        vb1 = symfall_vmax(v, vb1);
    }
    x0 += x1;
    y0 += y1;
    va0 = symfall_vmin(va1, va0);
    vb0 = symfall_vmax(vb1, vb0);
    tx = x0[0] + x0[1];
    ty = y0[0] + y0[1];
    a = va0[0] < va0[1] ? va0[0] : va0[1];
    a = a < *lo ? a : *lo;
    b = vb0[0] > vb0[1] ? vb0[0] : vb0[1];
    b = b > *hi ? b : *hi;
#else
    tx = ty = 0.0;
#endif
    for (; i < n; ++i) {
        const double v = x[i];
        y[i] = v - ref;
        tx += v;
        ty += y[i];
        a = v < a ? v : a;
        b = v > b ? v : b;
    }
    *lo = a;
    *hi = b;
    *sx = tx;
    *sy = ty;
    return !isfinite(tx); /* a NaN or an infinity among x makes the sum NaN or infinite */
}

/* The bin of v in [e0, eb] on edges[0..bins] (numpy.histogram's: edges[j] <= v < edges[j+1], the
 * last bin closed): the guess from the bin width is within a bin of the truth, the edges decide
 * (bins >= 1). */
static inline int64_t symfall_stats_bin(double v, const double *edges, int64_t bins,
                                        double e0, double inv_width)
{
    const double g = (v - e0) * inv_width;
    int64_t j = g < (double)(bins - 1) ? (int64_t)g : bins - 1;
    j -= v < edges[j];          /* v >= edges[0]: j stays >= 0 */
    j += v >= edges[j + 1];     /* j + 1 <= bins */
    j = j < bins - 1 ? j : bins - 1;
    if (v < edges[j] || (j < bins - 1 && v >= edges[j + 1])) { /* a guess off by more */
        while (j > 0 && v < edges[j]) {
            --j;
        }
        while (j < bins - 1 && v >= edges[j + 1]) {
            ++j;
        }
    }
    return j;
}

/* The histogram of x[0..n) on edges[0..bins] added to counts (SYMFALL_STATS_HIST_COPIES copies
 * of bins + 1 slots: sample i counts in copy i % 4, four independent chains of increments; the
 * caller adds the copies' first bins slots; the last slot of a copy takes the vector loop's
 * samples outside the grid).  Values outside [edges[0], edges[bins]] are not counted.
 *
 * On a uniform grid (symfall_stats_uniform: every edge within 2^-20 of a bin of
 * e0 + j (eb - e0) / bins, and the bins wide against the values' ulp, so that the guess
 * g = (v - e0) / width is within 2^-21 of a bin of the exact position) a guess whose fraction
 * is more than SYMFALL_STATS_HIST_MARGIN = 2^-16 from an integer is the bin itself: those
 * samples (all but about 2^-15 of them) need no comparison with the edges
 * (symfall_stats_hist_uniform, in vectors); the others are placed by the edges
 * (symfall_stats_bin), as is every sample of a grid that is not uniform. */
#define SYMFALL_STATS_HIST_COPIES 4
#define SYMFALL_STATS_HIST_MARGIN 0x1.0p-16

/* 1 when edges[0..bins] is a uniform grid in the sense above (and bins < 2^30), else 0. */
static inline int symfall_stats_uniform(const double *edges, int64_t bins)
{
    const double e0 = edges[0], eb = edges[bins], w = (eb - e0) / (double)bins;
    int64_t j;
    if (!(w > (fabs(e0) + fabs(eb)) * 0x1.0p-30) || bins >= ((int64_t)1 << 30)) {
        return 0;
    }
    for (j = 1; j < bins; ++j) {
        if (!(fabs(edges[j] - (e0 + (double)j * w)) <= w * 0x1.0p-20)) {
            return 0;
        }
    }
    return 1;
}

/* The tails of a histogram's samples beyond [e0, eb] (SYMFALL_STATS_TAILS): counts and the sums
 * of the distances to e0 and eb, for one call (the caller adds them to its totals). */
typedef struct {
    int64_t under_n, over_n;
    double under, over;
} symfall_stats_tails_acc;

/* One sample that the vector loop did not place: in [e0, eb] its bin, from the guess when the
 * guess's fraction is safely inside a bin (as in the vector loop), else from the edges; beyond,
 * its tail (when t is not NULL; a NaN is neither). */
static inline void symfall_stats_hist_one(double v, const double *edges, int64_t bins,
                                          double e0, double eb, double inv_width, int uniform,
                                          int64_t *counts, symfall_stats_tails_acc *t)
{
    if (v >= e0 && v <= eb) {
        const double g = (v - e0) * inv_width;
        const int64_t j = g < (double)bins ? (int64_t)g : bins;
        const double f = g - (double)j;
        if (uniform && j < bins && f > SYMFALL_STATS_HIST_MARGIN &&
            f < 1.0 - SYMFALL_STATS_HIST_MARGIN) {
            counts[j] += 1;
        } else {
            counts[symfall_stats_bin(v, edges, bins, e0, inv_width)] += 1;
        }
    } else if (t != NULL) {
        if (v < e0) {
            t->under_n += 1;
            t->under += e0 - v;
        } else if (v > eb) {
            t->over_n += 1;
            t->over += v - eb;
        }
    }
}

#if defined(SYMFALL_STATS_VEC) && defined(__SSE2__)
/* The histogram on a uniform grid (bins < 2^30), four samples at a time: the guesses from the
 * bin width, and where all four fractions are more than the margin from an integer the
 * guesses are the bins, counted in copies 0 .. 3; else (rare: a sample near an edge, or outside
 * [e0, eb], or NaN) the four are placed by symfall_stats_bin.  A guess below 0 has a fraction
 * <= 0, one of bins or more an integer part >= bins, one past the int32 range the integer
 * part -2^31 (CVTTPD2DQ) and a fraction >= 1, a NaN no fraction: all take the slow way. */
static inline void symfall_stats_hist_uniform(const double *x, int64_t n, const double *edges,
                                              int64_t bins, double inv_width, int64_t *counts,
                                              symfall_stats_tails_acc *t)
{
    const double e0 = edges[0], eb = edges[bins];
    const __m128d E0 = _mm_set1_pd(e0), EB = _mm_set1_pd(eb),
                  INV = _mm_set1_pd(inv_width), LOW = _mm_set1_pd(SYMFALL_STATS_HIST_MARGIN),
                  HIGH = _mm_set1_pd(1.0 - SYMFALL_STATS_HIST_MARGIN);
    const __m128i LAST = _mm_set1_epi32((int32_t)(bins - 1)), DUMP = _mm_set1_epi32((int32_t)bins);
    const int64_t stride = bins + 1; /* each copy: the bins, then a slot for samples outside */
    int64_t *c0 = counts, *c1 = counts + stride, *c2 = counts + 2 * stride, *c3 = counts + 3 * stride;
    double lo_sum = 0.0, hi_sum = 0.0;
    int64_t i = 0, c, nu = 0, no = 0;
    for (; i + 4 <= n; i += 4) {
        const __m128d xa = _mm_loadu_pd(x + i), xb = _mm_loadu_pd(x + i + 2);
        const __m128d g = _mm_mul_pd(_mm_sub_pd(xa, E0), INV);
        const __m128d h = _mm_mul_pd(_mm_sub_pd(xb, E0), INV);
        const __m128i k = _mm_cvttpd_epi32(g), l = _mm_cvttpd_epi32(h); /* int32, low half */
        const __m128d f = _mm_sub_pd(g, _mm_cvtepi32_pd(k)), q = _mm_sub_pd(h, _mm_cvtepi32_pd(l));
        /* inside [e0, eb] (NaN is not), and inside but not (LOW < fraction < HIGH) */
        const __m128d ina = _mm_and_pd(_mm_cmpge_pd(xa, E0), _mm_cmple_pd(xa, EB));
        const __m128d inb = _mm_and_pd(_mm_cmpge_pd(xb, E0), _mm_cmple_pd(xb, EB));
        const __m128d off = _mm_and_pd(ina, _mm_or_pd(_mm_cmpngt_pd(f, LOW), _mm_cmpnlt_pd(f, HIGH)));
        const __m128d offq = _mm_and_pd(inb, _mm_or_pd(_mm_cmpngt_pd(q, LOW), _mm_cmpnlt_pd(q, HIGH)));
        const __m128i in32 = _mm_castps_si128(_mm_shuffle_ps(_mm_castpd_ps(ina),
                                                             _mm_castpd_ps(inb), 0x88));
        const __m128i j0 = _mm_unpacklo_epi64(k, l);
        const __m128i bad = _mm_or_si128(
            _mm_castps_si128(_mm_shuffle_ps(_mm_castpd_ps(off), _mm_castpd_ps(offq), 0x88)),
            _mm_and_si128(in32, _mm_cmpgt_epi32(j0, LAST)));
        if (t != NULL && _mm_movemask_epi8(in32) != 0xFFFF) { /* a sample outside: its tail */
            for (c = 0; c < 4; ++c) {
                const double v = x[i + c];
                if (v < e0) {
                    nu += 1;
                    lo_sum += e0 - v;
                } else if (v > eb) {
                    no += 1;
                    hi_sum += v - eb;
                }
            }
        }
        if (_mm_movemask_epi8(bad) == 0) { /* outside lanes count in the copies' last slot */
            const __m128i j = _mm_or_si128(_mm_and_si128(in32, j0), _mm_andnot_si128(in32, DUMP));
            c0[_mm_cvtsi128_si32(j)] += 1;
            c1[_mm_cvtsi128_si32(_mm_shuffle_epi32(j, 1))] += 1;
            c2[_mm_cvtsi128_si32(_mm_shuffle_epi32(j, 2))] += 1;
            c3[_mm_cvtsi128_si32(_mm_shuffle_epi32(j, 3))] += 1;
            continue;
        }
        for (c = 0; c < 4; ++c) { /* (the tails are counted above) */
            symfall_stats_hist_one(x[i + c], edges, bins, e0, eb, inv_width, 1,
                                   counts + c * stride, NULL);
        }
    }
    if (t != NULL) {
        t->under += lo_sum;
        t->over += hi_sum;
        t->under_n += nu;
        t->over_n += no;
    }
    for (; i < n; ++i) {
        symfall_stats_hist_one(x[i], edges, bins, e0, eb, inv_width, 1, counts, t);
    }
}
#endif

static inline void symfall_stats_hist(const double *x, int64_t n, const double *edges,
                                      int64_t bins, double inv_width, int uniform,
                                      int64_t *counts, symfall_stats_tails_acc *t)
{
    const double e0 = edges[0], eb = edges[bins];
    int64_t i = 0;
#if defined(SYMFALL_STATS_VEC) && defined(__SSE2__)
    if (uniform) {
        symfall_stats_hist_uniform(x, n, edges, bins, inv_width, counts, t);
        return;
    }
#else
    if (uniform) { /* the guess is within one bin: two comparisons settle it, no branches */
        const double top = (double)(bins - 1);
        int64_t c;
        for (; i + 4 <= n; i += 4) {
            for (c = 0; c < 4; ++c) {
                const double v = x[i + c];
                double g = (v - e0) * inv_width;
                int64_t j;
                g = g >= 0.0 ? g : 0.0; /* also NaN */
                g = g < top ? g : top;
                j = (int64_t)g;
                j -= v < edges[j];
                j += v >= edges[j + 1];
                j = j < bins - 1 ? j : bins - 1;
                j = j > 0 ? j : 0;
                counts[c * (bins + 1) + j] += (v >= e0) & (v <= eb);
                if (t != NULL && !((v >= e0) & (v <= eb))) {
                    symfall_stats_hist_one(v, edges, bins, e0, eb, inv_width, 0, counts, t);
                }
            }
        }
    }
#endif
    for (; i < n; ++i) {
        symfall_stats_hist_one(x[i], edges, bins, e0, eb, inv_width, 0, counts, t);
    }
}

/* The entry points (defined once, in symfall_kernel.c, which defines SYMFALL_STATS_DEFINE). */
int symfall_stats_feed(symfall_stats *s, const double *x, int64_t n);
int64_t symfall_stats_range(const double *x, int64_t n, double *lo, double *hi);
void symfall_stats_histogram(const double *x, int64_t n, const double *edges, int64_t bins,
                             int64_t *counts);
/* One trajectory simulated in blocks and fed to s, keeping none (symfall_run_stats.c). */
int symfall_run_stats(int discretisation, const double params[5], int family,
                      const double *mixture, int random_init, double v_state[3], int64_t burn_in,
                      int64_t n, uint64_t state[4], double *scratch, double *keep,
                      symfall_stats *s);

#ifdef SYMFALL_STATS_DEFINE
/* The threshold part of one block inside one window: samples above, excursion starts (a start
 * is a sample above whose predecessor is not; written without a loop-carried state so that the
 * compiler vectorises it). */
static inline void symfall_stats_above(symfall_stats *s, const double *x, int64_t n, int64_t w)
{
    const double thr = s->threshold;
    int64_t i, up, starts, flips;
    double fu = 0.0, ff = 0.0; /* exact: at most SYMFALL_STATS_BLOCK */
    i = 1;
#ifdef SYMFALL_STATS_VEC
    {
        /* counts of "above" and of changes of state (x[i] above != x[i-1] above), two lanes */
        const symfall_v2d t = {thr, thr}, one = {1.0, 1.0};
        symfall_v2d cu = {0.0, 0.0}, cf = cu;
        for (; i + 2 <= n; i += 2) {
            const symfall_v2i now = *(const symfall_v2d *)(x + i) > t;
            const symfall_v2i before = *(const symfall_v2d *)(x + i - 1) > t;
            cu += (symfall_v2d)((symfall_v2i)one & now);
            cf += (symfall_v2d)((symfall_v2i)one & (now ^ before));
        }
        fu = cu[0] + cu[1];
        ff = cf[0] + cf[1];
    }
#endif
    for (; i < n; ++i) {
        fu += x[i] > thr ? 1.0 : 0.0;
        ff += (x[i] > thr) != (x[i - 1] > thr) ? 1.0 : 0.0;
    }
    fu += x[0] > thr ? 1.0 : 0.0;
    up = (int64_t)fu;
    flips = (int64_t)ff + ((x[0] > thr) != (s->prev_above != 0));
    starts = (flips + (int64_t)(x[n - 1] > thr) - s->prev_above) / 2;
    s->above += up;
    s->excursions += starts;
    s->prev_above = x[n - 1] > thr;
    s->win_above[w] += up;
}

#ifdef SYMFALL_STATS_VEC
/* The lag products sum_i ext[i - k] ext[i], k = 0 .. 10, over i in [c, total) (c >= 10), each
 * as four partial sums (i - c = 0, 1, 2, 3 mod 4, each in the order of i) added as
 * (p0 + p1) + (p2 + p3), then the last (total - c) mod 4 products in order: the same numbers
 * from the two-lane code (SSE2, NEON) and the four-lane one (AVX2, where the processor has it),
 * so the results do not depend on the machine.  Each y_i is loaded once for several lags. */
#define SYMFALL_STATS_LAG4(k) \
    a##k += *(const symfall_v2d *)(ext + i - (k)) * y0; \
    b##k += *(const symfall_v2d *)(ext + i + 2 - (k)) * y1
#define SYMFALL_STATS_LAG4_OUT(k) out[k] = (a##k[0] + a##k[1]) + (b##k[0] + b##k[1])
#if defined(__GNUC__) && !defined(__clang__)
/* GCC's predictive commoning (-O3) would carry the loads of one iteration into the next, run
 * out of registers and spill the accumulators: each y_i is loaded again instead (from L1). */
#define SYMFALL_STATS_NO_COMMONING __attribute__((optimize("no-predictive-commoning")))
#else
#define SYMFALL_STATS_NO_COMMONING
#endif

/* Two sweeps (lags 0-5, then 6-10) of two-lane vectors: a_k holds p0 and p1, b_k p2 and p3. */
SYMFALL_STATS_NO_COMMONING
static void symfall_stats_lags11_v2(const double *ext, int64_t c, int64_t total, double *out)
{
    const symfall_v2d zero = {0.0, 0.0};
    int64_t i;
    {
        symfall_v2d a0 = zero, a1 = zero, a2 = zero, a3 = zero, a4 = zero, a5 = zero;
        symfall_v2d b0 = zero, b1 = zero, b2 = zero, b3 = zero, b4 = zero, b5 = zero;
        for (i = c; i + 4 <= total; i += 4) {
            const symfall_v2d y0 = *(const symfall_v2d *)(ext + i);
            const symfall_v2d y1 = *(const symfall_v2d *)(ext + i + 2);
            SYMFALL_STATS_LAG4(0);
            SYMFALL_STATS_LAG4(1);
            SYMFALL_STATS_LAG4(2);
            SYMFALL_STATS_LAG4(3);
            SYMFALL_STATS_LAG4(4);
            SYMFALL_STATS_LAG4(5);
        }
        SYMFALL_STATS_LAG4_OUT(0);
        SYMFALL_STATS_LAG4_OUT(1);
        SYMFALL_STATS_LAG4_OUT(2);
        SYMFALL_STATS_LAG4_OUT(3);
        SYMFALL_STATS_LAG4_OUT(4);
        SYMFALL_STATS_LAG4_OUT(5);
    }
    {
        symfall_v2d a6 = zero, a7 = zero, a8 = zero, a9 = zero, a10 = zero;
        symfall_v2d b6 = zero, b7 = zero, b8 = zero, b9 = zero, b10 = zero;
        for (i = c; i + 4 <= total; i += 4) {
            const symfall_v2d y0 = *(const symfall_v2d *)(ext + i);
            const symfall_v2d y1 = *(const symfall_v2d *)(ext + i + 2);
            SYMFALL_STATS_LAG4(6);
            SYMFALL_STATS_LAG4(7);
            SYMFALL_STATS_LAG4(8);
            SYMFALL_STATS_LAG4(9);
            SYMFALL_STATS_LAG4(10);
        }
        SYMFALL_STATS_LAG4_OUT(6);
        SYMFALL_STATS_LAG4_OUT(7);
        SYMFALL_STATS_LAG4_OUT(8);
        SYMFALL_STATS_LAG4_OUT(9);
        SYMFALL_STATS_LAG4_OUT(10);
    }
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define SYMFALL_STATS_AVX2 1
typedef double symfall_v4d __attribute__((vector_size(32), aligned(8)));
#define SYMFALL_STATS_LAG4W(k) a##k += *(const symfall_v4d *)(ext + i - (k)) * y
#define SYMFALL_STATS_LAG4W_OUT(k) out[k] = (a##k[0] + a##k[1]) + (a##k[2] + a##k[3])
/* One sweep of four-lane vectors: a_k holds p0 .. p3 (the same sums as the two-lane code). */
SYMFALL_STATS_NO_COMMONING __attribute__((target("avx2")))
static void symfall_stats_lags11_v4(const double *ext, int64_t c, int64_t total, double *out)
{
    const symfall_v4d zero = {0.0, 0.0, 0.0, 0.0};
    symfall_v4d a0 = zero, a1 = zero, a2 = zero, a3 = zero, a4 = zero, a5 = zero, a6 = zero,
                a7 = zero, a8 = zero, a9 = zero, a10 = zero;
    int64_t i;
    for (i = c; i + 4 <= total; i += 4) {
        const symfall_v4d y = *(const symfall_v4d *)(ext + i);
        SYMFALL_STATS_LAG4W(0);
        SYMFALL_STATS_LAG4W(1);
        SYMFALL_STATS_LAG4W(2);
        SYMFALL_STATS_LAG4W(3);
        SYMFALL_STATS_LAG4W(4);
        SYMFALL_STATS_LAG4W(5);
        SYMFALL_STATS_LAG4W(6);
        SYMFALL_STATS_LAG4W(7);
        SYMFALL_STATS_LAG4W(8);
        SYMFALL_STATS_LAG4W(9);
        SYMFALL_STATS_LAG4W(10);
    }
    SYMFALL_STATS_LAG4W_OUT(0);
    SYMFALL_STATS_LAG4W_OUT(1);
    SYMFALL_STATS_LAG4W_OUT(2);
    SYMFALL_STATS_LAG4W_OUT(3);
    SYMFALL_STATS_LAG4W_OUT(4);
    SYMFALL_STATS_LAG4W_OUT(5);
    SYMFALL_STATS_LAG4W_OUT(6);
    SYMFALL_STATS_LAG4W_OUT(7);
    SYMFALL_STATS_LAG4W_OUT(8);
    SYMFALL_STATS_LAG4W_OUT(9);
    SYMFALL_STATS_LAG4W_OUT(10);
}
#endif

static void symfall_stats_lags11(const double *ext, int64_t c, int64_t total, double *out)
{
    int64_t i;
    int k;
#ifdef SYMFALL_STATS_AVX2
    if (__builtin_cpu_supports("avx2")) { /* a read of the flags the loader filled in */
        symfall_stats_lags11_v4(ext, c, total, out);
    } else {
        symfall_stats_lags11_v2(ext, c, total, out);
    }
#else
    symfall_stats_lags11_v2(ext, c, total, out);
#endif
    for (i = c + (total - c) / 4 * 4; i < total; ++i) {
        for (k = 0; k <= 10; ++k) {
            out[k] += ext[i - k] * ext[i];
        }
    }
}
#endif

/* The lag products of the block y (already in ext after the carry), then the new carry. */
static void symfall_stats_lags(symfall_stats *s, int64_t n, double block_sum)
{
    double *ext = s->ext;
    const int64_t c = s->carry_n, total = c + n, L = s->max_lag + 1;
    int64_t k, i, keep;
    double dots[11];
    const int fused = L == 11 && c == 10;
#ifdef SYMFALL_STATS_VEC
    if (fused) {
        symfall_stats_lags11(ext, c, total, dots);
    }
#endif
    for (k = 0; k < L; ++k) {
        const int64_t lo = c > k ? c : k; /* index in ext of the first later element */
        double head, tail;
        if (lo >= total) {
            continue;
        }
#ifdef SYMFALL_STATS_VEC
        symfall_stats_add(s->lag + 2 * k, fused ? dots[k]
                          : symfall_stats_dot(ext + lo - k, ext + lo, total - lo));
#else
        symfall_stats_add(s->lag + 2 * k, symfall_stats_dot(ext + lo - k, ext + lo, total - lo));
        (void)fused;
        (void)dots;
#endif
        if (lo == c) {
            /* later: the whole block; earlier: the last k of the carry, the block less its
             * last k values */
            tail = block_sum;
            head = block_sum;
            for (i = 0; i < k; ++i) {
                head += ext[c - k + i] - ext[total - k + i];
            }
        } else {
            tail = symfall_stats_sum(ext + lo, total - lo);
            head = symfall_stats_sum(ext + lo - k, total - lo);
        }
        symfall_stats_add(s->head + 2 * k, head);
        symfall_stats_add(s->tail + 2 * k, tail);
        s->pairs[k] += total - lo;
    }
    keep = total < s->max_lag ? total : s->max_lag;
    for (i = 0; i < keep; ++i) {
        ext[i] = ext[total - keep + i];
    }
    s->carry_n = keep;
}

/* One block of at most SYMFALL_STATS_BLOCK samples, all in window w. */
static void symfall_stats_block(symfall_stats *s, const double *x, int64_t n, int64_t w)
{
    if (s->flags & SYMFALL_STATS_MOMENTS) {
        double *y = s->ext + s->carry_n;
        double mb, m2b, sx, sy;
        if (symfall_stats_first(x, n, s->ref, y, &s->lo, &s->hi, &sx, &sy) && s->bad < 0) {
            int64_t i;
            for (i = 0; i < n && isfinite(x[i]); ++i) {
            }
            s->bad = i < n ? s->n + i : -1; /* none: the sum overflowed */
        }
        mb = sx / (double)n;
        m2b = symfall_stats_ss(x, n, mb);
        symfall_stats_merge(&s->n, &s->mean, &s->m2, n, mb, m2b);
        symfall_stats_merge(&s->win_n[w], &s->win_mean[w], &s->win_m2[w], n, mb, m2b);
        symfall_stats_lags(s, n, sy);
    } else {
        s->n += n;
    }
    if (s->flags & SYMFALL_STATS_ABOVE) {
        symfall_stats_above(s, x, n, w);
    }
    if (s->flags & SYMFALL_STATS_HIST) {
        symfall_stats_tails_acc t = {0, 0, 0.0, 0.0};
        const int tails = (s->flags & SYMFALL_STATS_TAILS) != 0;
        if (s->hist_uniform < 0) {
            s->hist_uniform = symfall_stats_uniform(s->hist_edges, s->bins);
        }
        symfall_stats_hist(x, n, s->hist_edges, s->bins, s->hist_inv_width,
                           (int)s->hist_uniform, s->hist_counts, tails ? &t : NULL);
        if (tails) {
            s->under_n += t.under_n;
            s->over_n += t.over_n;
            symfall_stats_add(s->under, t.under);
            symfall_stats_add(s->over, t.over);
        }
    }
}

/* One normal of the reading noise, drawn by Marsaglia's polar method on pairs of doubles of
 * numpy's Generator.random() (x = 2u - 1, y = 2u' - 1, rejected unless 0 < q = x^2 + y^2 < 1;
 * then x f and y f, f = sqrt(-2 ln q / q)) and evaluated lazily: the stream is read in order
 * at once, the logarithm taken only when a decision needs the value.  b2 bounds its square
 * from above without the logarithm (-ln q <= (1 - q)/q, so (c f)^2 <= 2 c^2 (1 - q)/q^2; a
 * relative slack of 1e-6 covers the rounding); once known, b2 is its square. */
typedef struct {
    double c, q, b2, z;
    int known;
} symfall_normal;

static inline double symfall_normal_value(symfall_normal *n)
{
    if (!n->known) {
        n->z = n->c * sqrt(-2.0 * log(n->q) / n->q);
        n->b2 = n->z * n->z;
        n->known = 1;
    }
    return n->z;
}

static inline symfall_normal symfall_normal_known(double z)
{
    symfall_normal n;
    n.c = z;
    n.q = 0.5;
    n.z = z;
    n.b2 = z * z;
    n.known = 1;
    return n;
}

/* The next normal of the stream r (the pair's second kept in *spare). */
static inline symfall_normal symfall_normal_draw(symfall_pcg64 *r, symfall_normal *spare,
                                                 int *has_spare)
{
    symfall_normal a;
    double x, y, q, w;
    if (*has_spare) {
        *has_spare = 0;
        return *spare;
    }
    do {
        x = 2.0 * symfall_pcg64_double(r) - 1.0;
        y = 2.0 * symfall_pcg64_double(r) - 1.0;
        q = x * x + y * y;
    } while (q >= 1.0 || q == 0.0);
    w = 2.000002 * (1.0 - q) / (q * q);
    a.c = x;
    a.q = q;
    a.b2 = x * x * w;
    a.known = 0;
    spare->c = y;
    spare->q = q;
    spare->b2 = y * y * w;
    spare->known = 0;
    *has_spare = 1;
    return a;
}

/* A raw run that differs from the accepted state and has held dwell samples is accepted,
 * dated from its start: the accepted run before it closes (a burst when it was one). */
#define SYMFALL_BURST_ACCEPT() \
    do { \
        if (raw != acc && raw_len >= dwell) { \
            if (acc) { \
                ++s->bursts; \
                s->burst_steps += acc_len; \
            } \
            acc = raw; \
            acc_len = 0; \
        } \
    } while (0)

/* The robust bursts of the next n samples (SYMFALL_STATS_BURSTS; the header's definition).
 * A sample whose distance to both edges of the band exceeds the bound of its noise is decided
 * on v itself (the noise cannot carry it across either edge); the others on y exactly. */
static void symfall_stats_bursts(symfall_stats *s, const double *x, int64_t n)
{
    const double u = s->threshold, up = u + s->burst_band, down = u - s->burst_band;
    const double sigma = s->noise_sigma, scale = s->noise_scale;
    const double g2 = s->noise_kind == SYMFALL_NOISE_POSITION ? sigma * sigma * scale * scale
                                                              : sigma * sigma;
    const int64_t dwell = s->burst_min_dwell, kind = s->noise_kind;
    const int64_t first = s->n == 0; /* (the block loop advances s->n after this pass) */
    int64_t i, raw = s->burst_raw, raw_len = s->burst_raw_len, acc = s->burst_acc;
    int64_t acc_len = s->burst_acc_len;
    int has_spare = (int)s->noise_has_spare;
    symfall_normal spare = symfall_normal_known(s->noise_spare), za, zb, zc;
    symfall_pcg64 r;
    r.state_hi = s->noise_rng[0];
    r.state_lo = s->noise_rng[1];
    r.inc_hi = s->noise_rng[2];
    r.inc_lo = s->noise_rng[3];
    za = symfall_normal_known(s->noise_z[0]);
    zb = symfall_normal_known(s->noise_z[1]);
    if (kind == SYMFALL_NOISE_NONE) {
        /* no reading noise: scan each raw run to the sample that ends it (in state 1 one at or
         * below down, in state 0 one above up; a NaN keeps the state, as sample by sample),
         * then take the change; a run is accepted once it has held dwell samples: the same
         * counts as the loop below, without a branch a sample */
        i = 0;
        if (first && n > 0) {
            raw = acc = x[0] > u;
            raw_len = 1;
            acc_len = 0;
            i = 1;
        }
        while (i < n) {
            int64_t j = i;
            if (raw) {
                while (j < n && !(x[j] <= down)) {
                    ++j;
                }
            } else {
                while (j < n && !(x[j] > up)) {
                    ++j;
                }
            }
            raw_len += j - i;
            SYMFALL_BURST_ACCEPT();
            if (j == n) {
                break;
            }
            acc_len += raw_len; /* x[j] ends the raw run: it belongs to the accepted run */
            raw = !raw;
            raw_len = 1;
            SYMFALL_BURST_ACCEPT();
            i = j + 1;
        }
    }
    for (i = 0; kind != SYMFALL_NOISE_NONE && i < n; ++i) {
        const double v = x[i];
        double y = v, e2 = 0.0;
        int64_t now;
        if (kind == SYMFALL_NOISE_VELOCITY) {
            zc = symfall_normal_draw(&r, &spare, &has_spare);
            e2 = g2 * zc.b2;
        } else if (kind == SYMFALL_NOISE_POSITION) {
            if (first && i == 0) { /* z_{-1}, z_0 at the trajectory's first sample */
                za = symfall_normal_draw(&r, &spare, &has_spare);
                zb = symfall_normal_draw(&r, &spare, &has_spare);
            }
            zc = symfall_normal_draw(&r, &spare, &has_spare);
            e2 = g2 * 2.0 * (za.b2 + zc.b2);
        }
        if (first && i == 0) { /* the first sample: its side of the threshold, accepted */
            if (kind == SYMFALL_NOISE_VELOCITY) {
                y = v + sigma * symfall_normal_value(&zc);
            } else if (kind == SYMFALL_NOISE_POSITION) {
                y = v + sigma * (symfall_normal_value(&zc) - symfall_normal_value(&za)) * scale;
            }
            raw = acc = y > u;
            raw_len = 1;
            acc_len = 0;
        } else {
            const double mu = v - up, md = v - down;
            if (kind != SYMFALL_NOISE_NONE && !(mu * mu > e2 && md * md > e2)) {
                if (kind == SYMFALL_NOISE_VELOCITY) {
                    y = v + sigma * symfall_normal_value(&zc);
                } else {
                    y = v + sigma * (symfall_normal_value(&zc) - symfall_normal_value(&za))
                            * scale;
                }
            } /* else: the noise cannot move y across up or down: decided on v */
            now = y > up ? 1 : (y <= down ? 0 : raw);
            if (now == raw) {
                ++raw_len;
            } else { /* the raw run ends: it belongs to the accepted run (held or too short) */
                acc_len += raw_len;
                raw = now;
                raw_len = 1;
            }
            SYMFALL_BURST_ACCEPT();
        }
        if (kind == SYMFALL_NOISE_POSITION) {
            za = zb;
            zb = zc;
        }
    }
    s->burst_raw = raw;
    s->burst_raw_len = raw_len;
    s->burst_acc = acc;
    s->burst_acc_len = acc_len;
    s->noise_rng[0] = r.state_hi;
    s->noise_rng[1] = r.state_lo;
    if (kind == SYMFALL_NOISE_POSITION && n > 0) { /* carried as values */
        s->noise_z[0] = symfall_normal_value(&za);
        s->noise_z[1] = symfall_normal_value(&zb);
    }
    s->noise_has_spare = has_spare;
    if (has_spare) {
        s->noise_spare = symfall_normal_value(&spare);
    }
}

/* Feed the next n samples of the trajectory; they are cut at the window edges and into blocks.
 * Returns 0, or -1 when the samples run past the last window edge. */
int symfall_stats_feed(symfall_stats *s, const double *x, int64_t n)
{
    int64_t w = 0;
    if (n > 0 && (s->flags & SYMFALL_STATS_REF_FIRST)) {
        s->ref = x[0];
        s->flags &= ~(int64_t)SYMFALL_STATS_REF_FIRST;
    }
    if (n > 0 && (s->flags & SYMFALL_STATS_BURSTS)) {
        if (s->n + n > (s->windows > 0 ? s->win_edges[s->windows] : 0)) {
            return -1;
        }
        symfall_stats_bursts(s, x, n);
    }
    while (n > 0) {
        int64_t take, end;
        while (w < s->windows && s->win_edges[w + 1] <= s->n) {
            ++w;
        }
        if (w >= s->windows) {
            return -1;
        }
        end = s->win_edges[w + 1] - s->n; /* samples left in this window */
        take = n < end ? n : end;
        /* blocks end at multiples of SYMFALL_STATS_BLOCK of the trajectory (and at the window
         * edges), however the calls cut it */
        end = SYMFALL_STATS_BLOCK - s->n % SYMFALL_STATS_BLOCK;
        take = take < end ? take : end;
        symfall_stats_block(s, x, take, w);
        x += take;
        n -= take;
    }
    return 0;
}

/* The range of x[0..n) merged into (*lo, *hi); returns the index of the first non-finite value,
 * or -1 when all are finite. */
int64_t symfall_stats_range(const double *x, int64_t n, double *lo, double *hi)
{
    double a = *lo, b = *hi, z = 0.0;
    int64_t i = 0;
#ifdef SYMFALL_STATS_VEC
    symfall_v2d va0 = {a, a}, vb0 = {b, b}, va1 = va0, vb1 = vb0, z0 = {0.0, 0.0}, z1 = z0;
    const symfall_v2d zero = {0.0, 0.0};
    for (; i + 4 <= n; i += 4) {
        const symfall_v2d u = *(const symfall_v2d *)(x + i), v = *(const symfall_v2d *)(x + i + 2);
        z0 += u * zero; /* NaN once a value is NaN or infinite */
        z1 += v * zero;
        va0 = symfall_vmin(u, va0);
        va1 = symfall_vmin(v, va1);
        vb0 = symfall_vmax(u, vb0);
        vb1 = symfall_vmax(v, vb1);
    }
    z0 += z1;
    z = z0[0] + z0[1];
    va0 = symfall_vmin(va1, va0);
    vb0 = symfall_vmax(vb1, vb0);
    a = va0[0] < va0[1] ? va0[0] : va0[1];
    a = a < *lo ? a : *lo;
    b = vb0[0] > vb0[1] ? vb0[0] : vb0[1];
    b = b > *hi ? b : *hi;
#endif
    for (; i < n; ++i) {
        a = x[i] < a ? x[i] : a;
        b = x[i] > b ? x[i] : b;
        z += x[i] * 0.0;
    }
    *lo = a;
    *hi = b;
    if (z == 0.0) {
        return -1;
    }
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            return i;
        }
    }
    return -1;
}

/* numpy.histogram(x, bins=edges)[0] of x[0..n) added to counts (SYMFALL_STATS_HIST_COPIES copies
 * of bins + 1: add the copies' first bins slots). */
void symfall_stats_histogram(const double *x, int64_t n, const double *edges, int64_t bins,
                             int64_t *counts)
{
    const double span = edges[bins] - edges[0];
    symfall_stats_hist(x, n, edges, bins, span > 0 ? (double)bins / span : 0.0,
                       symfall_stats_uniform(edges, bins), counts, NULL);
}

#endif /* SYMFALL_STATS_DEFINE */

#endif /* SYMFALL_STATS_H */
