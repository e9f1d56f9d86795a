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
 *                ignored: numpy.histogram(v, bins=edges) exactly;
 *   range        the smallest and largest value.
 * Sums inside a block use four independent partial sums; the block's sums are added to the
 * totals with Neumaier's compensation, so the result does not depend on how the trajectory was
 * cut into calls beyond a few ulps.  Velocities in the trajectory's unit, time in steps.
 * Hand-written, C99.
 */
#ifndef SYMFALL_STATS_H
#define SYMFALL_STATS_H

#include <math.h>
#include <stdint.h>

/* Two doubles per operation (SSE2, NEON) where the compiler has vector extensions (GCC, clang);
 * plain C otherwise.  Either way each partial sum is a fixed set of the block's samples, so the
 * results do not depend on the compiler. */
#if defined(__GNUC__) || defined(__clang__)
#define SYMFALL_STATS_VEC 1
typedef double symfall_v2d __attribute__((vector_size(16), aligned(8)));
typedef int64_t symfall_v2i __attribute__((vector_size(16), aligned(8)));
#endif

/* Samples per inner block (32 KiB of doubles: the block and its shifted copy stay in L1/L2). */
#define SYMFALL_STATS_BLOCK 4096

/* What a feed computes (flags). */
#define SYMFALL_STATS_MOMENTS 1 /* moments, lags and the window moments */
#define SYMFALL_STATS_ABOVE 2   /* samples above the threshold and excursions, per window too */
#define SYMFALL_STATS_HIST 4    /* the histogram on the given edges */
#define SYMFALL_STATS_REF_FIRST 8 /* ref := the first sample fed (then the flag is cleared) */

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
    int64_t *hist_counts;     /* SYMFALL_STATS_HIST_COPIES bins (symfall_stats_hist) */
    double hist_inv_width;    /* bins / (edges[bins] - edges[0]), for the first guess of a bin */
    int64_t bad;              /* position of the first non-finite sample fed, or -1 */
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
 * and y; returns 0, or 1 when a value is not finite. */
static inline int symfall_stats_first(const double *x, int64_t n, double ref, double *y,
                                      double *lo, double *hi, double *sx, double *sy)
{
    int64_t i = 0;
    double a = *lo, b = *hi, tx, ty, z;
#ifdef SYMFALL_STATS_VEC
    symfall_v2d va = {a, a}, vb = {b, b}, x0 = {0.0, 0.0}, x1 = x0, y0 = x0, y1 = x0, z0 = x0;
    const symfall_v2d r = {ref, ref}, zero = {0.0, 0.0};
    for (; i + 4 <= n; i += 4) {
        const symfall_v2d u = *(const symfall_v2d *)(x + i), v = *(const symfall_v2d *)(x + i + 2);
        const symfall_v2d yu = u - r, yv = v - r;
        symfall_v2i m;
        *(symfall_v2d *)(y + i) = yu;
        *(symfall_v2d *)(y + i + 2) = yv;
        x0 += u;
        x1 += v;
        y0 += yu;
        y1 += yv;
        z0 += u * zero + v * zero; /* NaN once a value is NaN or infinite */
        m = u < va;
        va = (symfall_v2d)(((symfall_v2i)u & m) | ((symfall_v2i)va & ~m));
        m = v < va;
        va = (symfall_v2d)(((symfall_v2i)v & m) | ((symfall_v2i)va & ~m));
        m = u > vb;
        vb = (symfall_v2d)(((symfall_v2i)u & m) | ((symfall_v2i)vb & ~m));
        m = v > vb;
        vb = (symfall_v2d)(((symfall_v2i)v & m) | ((symfall_v2i)vb & ~m));
    }
    x0 += x1;
    y0 += y1;
    tx = x0[0] + x0[1];
    ty = y0[0] + y0[1];
    z = z0[0] + z0[1];
    a = va[0] < va[1] ? va[0] : va[1];
    a = a < *lo ? a : *lo;
    b = vb[0] > vb[1] ? vb[0] : vb[1];
    b = b > *hi ? b : *hi;
#else
    tx = ty = z = 0.0;
#endif
    for (; i < n; ++i) {
        const double v = x[i];
        y[i] = v - ref;
        tx += v;
        ty += y[i];
        z += v * 0.0;
        a = v < a ? v : a;
        b = v > b ? v : b;
    }
    *lo = a;
    *hi = b;
    *sx = tx;
    *sy = ty;
    return z != 0.0 || z != z;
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

/* The histogram of x[0..n) on edges[0..bins] added to counts (SYMFALL_STATS_HIST_COPIES bins:
 * sample i counts in copy i % 4, four independent chains of increments; the caller adds the
 * copies).  Values outside [edges[0], edges[bins]] are not counted.  When the bins are wide
 * against the values' ulp (every grid but a degenerate one), the guess from the bin width is
 * within one bin of the truth and two comparisons with the edges settle it, without branches;
 * otherwise symfall_stats_bin searches. */
#define SYMFALL_STATS_HIST_COPIES 4
static inline void symfall_stats_hist(const double *x, int64_t n, const double *edges,
                                      int64_t bins, double inv_width, int64_t *counts)
{
    const double e0 = edges[0], eb = edges[bins], top = (double)(bins - 1);
    const int wide = (eb - e0) / (double)bins > (fabs(e0) + fabs(eb)) * 0x1.0p-30;
    int64_t i = 0, c;
    if (wide) {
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
                counts[c * bins + j] += (v >= e0) & (v <= eb);
            }
        }
    }
    for (; i < n; ++i) {
        if (x[i] >= e0 && x[i] <= eb) {
            counts[symfall_stats_bin(x[i], edges, bins, e0, inv_width)] += 1;
        }
    }
}

/* The entry points (defined once, in symfall_kernel.c, which defines SYMFALL_STATS_DEFINE). */
int symfall_stats_feed(symfall_stats *s, const double *x, int64_t n);
int64_t symfall_stats_range(const double *x, int64_t n, double *lo, double *hi);
void symfall_stats_histogram(const double *x, int64_t n, const double *edges, int64_t bins,
                             int64_t *counts);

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
/* The lag products sum_i ext[i - k] ext[i], k = 0 .. 10, over i in [c, total) (c >= 10): one
 * sweep with eleven accumulators of two lanes (i even / odd from c), so each y_i is loaded once
 * for all lags. */
static void symfall_stats_lags11(const double *ext, int64_t c, int64_t total, double *out)
{
    symfall_v2d a0 = {0.0, 0.0}, a1 = a0, a2 = a0, a3 = a0, a4 = a0, a5 = a0, a6 = a0, a7 = a0,
                a8 = a0, a9 = a0, a10 = a0;
    int64_t i = c;
    for (; i + 2 <= total; i += 2) {
        const symfall_v2d y = *(const symfall_v2d *)(ext + i);
        a0 += *(const symfall_v2d *)(ext + i) * y;
        a1 += *(const symfall_v2d *)(ext + i - 1) * y;
        a2 += *(const symfall_v2d *)(ext + i - 2) * y;
        a3 += *(const symfall_v2d *)(ext + i - 3) * y;
        a4 += *(const symfall_v2d *)(ext + i - 4) * y;
        a5 += *(const symfall_v2d *)(ext + i - 5) * y;
        a6 += *(const symfall_v2d *)(ext + i - 6) * y;
        a7 += *(const symfall_v2d *)(ext + i - 7) * y;
        a8 += *(const symfall_v2d *)(ext + i - 8) * y;
        a9 += *(const symfall_v2d *)(ext + i - 9) * y;
        a10 += *(const symfall_v2d *)(ext + i - 10) * y;
    }
    out[0] = a0[0] + a0[1];
    out[1] = a1[0] + a1[1];
    out[2] = a2[0] + a2[1];
    out[3] = a3[0] + a3[1];
    out[4] = a4[0] + a4[1];
    out[5] = a5[0] + a5[1];
    out[6] = a6[0] + a6[1];
    out[7] = a7[0] + a7[1];
    out[8] = a8[0] + a8[1];
    out[9] = a9[0] + a9[1];
    out[10] = a10[0] + a10[1];
    if (i < total) {
        int k;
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
            s->bad = s->n + i;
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
        symfall_stats_hist(x, n, s->hist_edges, s->bins, s->hist_inv_width, s->hist_counts);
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
    symfall_v2d va = {a, a}, vb = {b, b}, z0 = {0.0, 0.0}, z1 = z0;
    const symfall_v2d zero = {0.0, 0.0};
    for (; i + 4 <= n; i += 4) {
        const symfall_v2d u = *(const symfall_v2d *)(x + i), v = *(const symfall_v2d *)(x + i + 2);
        symfall_v2i m;
        z0 += u * zero; /* NaN once a value is NaN or infinite */
        z1 += v * zero;
        m = u < va;
        va = (symfall_v2d)(((symfall_v2i)u & m) | ((symfall_v2i)va & ~m));
        m = v < va;
        va = (symfall_v2d)(((symfall_v2i)v & m) | ((symfall_v2i)va & ~m));
        m = u > vb;
        vb = (symfall_v2d)(((symfall_v2i)u & m) | ((symfall_v2i)vb & ~m));
        m = v > vb;
        vb = (symfall_v2d)(((symfall_v2i)v & m) | ((symfall_v2i)vb & ~m));
    }
    z0 += z1;
    z = z0[0] + z0[1];
    a = va[0] < va[1] ? va[0] : va[1];
    a = a < *lo ? a : *lo;
    b = vb[0] > vb[1] ? vb[0] : vb[1];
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

/* numpy.histogram(x, bins=edges)[0] of x[0..n) added to counts (SYMFALL_STATS_HIST_COPIES bins:
 * add the copies). */
void symfall_stats_histogram(const double *x, int64_t n, const double *edges, int64_t bins,
                             int64_t *counts)
{
    const double span = edges[bins] - edges[0];
    symfall_stats_hist(x, n, edges, bins, span > 0 ? (double)bins / span : 0.0, counts);
}

#endif /* SYMFALL_STATS_DEFINE */

#endif /* SYMFALL_STATS_H */
