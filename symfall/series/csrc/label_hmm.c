/* The two-state chain's forward-backward (symfall.series.label_hmm.forward_backward) in C.
 *
 * One trajectory of T samples; l0[n], l1[n] are the log emission densities of sample n under
 * the low (0) and high (1) label, scaled per sample to e_n = exp(l_n - max) (floored at 1e-280);
 * p = P(low -> high), q = P(high -> low), the first label from the stationary law
 * w = q / (p + q).
 *
 * Scaled recursions (Rabiner 1989, section V.A), the vectors known up to a factor:
 *   forward   a_0 ~ (w e0_0, (1 - w) e1_0),  a_n ~ e_n * (P^T a_{n-1}),  log-likelihood =
 *             log of the sum of a_{T-1} with its factors;
 *   backward  b_{T-1} ~ (1, 1),  b_n ~ P (e_{n+1} * b_{n+1});
 *   gamma_n ~ a_n * b_n;  xi_n(i, j) ~ a_n(i) P(i, j) e_{n+1}(j) b_{n+1}(j), summed over n.
 * gamma0/gamma1 hold a_n on the forward pass and gamma_n after the backward one.  The numbers
 * equal the numpy prefix-product reference's to rounding (a test).  Returns 0, or 1 when a sum
 * is not a positive finite number (then the outputs are not to be read).
 */
#include <math.h>
#include <stdint.h>

static int forward_backward(int64_t T, const double *e0, const double *e1, double p, double q,
                            double *gamma0, double *gamma1, double *xi, double *loglik)
{
    const double stay0 = 1.0 - p, stay1 = 1.0 - q, w = q / (p + q);
    double a0 = w * e0[0], a1 = (1.0 - w) * e1[0], c = a0 + a1, ll = 0.0, r;
    double b0 = 1.0, b1 = 1.0, s00 = 0.0, s01 = 0.0, s10 = 0.0, s11 = 0.0;
    int64_t n;
    /* The vectors are rescaled only when their sum falls below SMALL (every few hundred
     * samples: each step multiplies the sum by at most 1, the emissions' largest being 1), so no
     * division lies on the recursions' chain of dependencies; sum_n log c_n is the log of the
     * rescalings' factors and of the last sum. */
    const double SMALL = 1e-150;
    if (!(c > 0.0) || !isfinite(c)) return 1;
    gamma0[0] = a0;
    gamma1[0] = a1;
    for (n = 1; n < T; ++n) {
        const double x0 = gamma0[n - 1], x1 = gamma1[n - 1];
        a0 = e0[n] * (stay0 * x0 + q * x1);
        a1 = e1[n] * (p * x0 + stay1 * x1);
        c = a0 + a1;
        if (c < SMALL) {
            if (!(c > 0.0)) return 1;
            ll += log(c);
            r = 1.0 / c;
            a0 *= r;
            a1 *= r;
        }
        gamma0[n] = a0;
        gamma1[n] = a1;
    }
    c = a0 + a1;
    if (!(c > 0.0) || !isfinite(c)) return 1;
    ll += log(c);
    for (n = T - 2; n >= 0; --n) {
        const double f0 = e0[n + 1] * b0, f1 = e1[n + 1] * b1;  /* e_{n+1} * b_{n+1} */
        const double x0 = gamma0[n], x1 = gamma1[n];           /* a_n */
        const double m00 = x0 * stay0 * f0, m01 = x0 * p * f1;
        const double m10 = x1 * q * f0, m11 = x1 * stay1 * f1;
        const double s = m00 + m01 + m10 + m11;
        double g0, g1;
        if (!(s > 0.0) || !isfinite(s)) return 1;
        r = 1.0 / s;
        s00 += m00 * r; s01 += m01 * r; s10 += m10 * r; s11 += m11 * r;
        /* gamma_{n+1} from a_{n+1} and b_{n+1} */
        g0 = gamma0[n + 1] * b0;
        g1 = gamma1[n + 1] * b1;
        r = 1.0 / (g0 + g1);
        gamma0[n + 1] = g0 * r;
        gamma1[n + 1] = g1 * r;
        b0 = stay0 * f0 + p * f1;
        b1 = q * f0 + stay1 * f1;
        c = b0 + b1;
        if (c < SMALL) {
            if (!(c > 0.0)) return 1;
            r = 1.0 / c;
            b0 *= r;
            b1 *= r;
        }
    }
    {
        const double g0 = gamma0[0] * b0, g1 = gamma1[0] * b1;
        r = 1.0 / (g0 + g1);
        gamma0[0] = g0 * r;
        gamma1[0] = g1 * r;
    }
    xi[0] = s00; xi[1] = s01; xi[2] = s10; xi[3] = s11;
    *loglik = ll;
    return 0;
}

/* From the log emissions l0[n], l1[n]: e_n = max(exp(l_n - max(l0[n], l1[n])), 1e-280) into the
 * scratch e0, e1 (as the numpy reference scales them: no label impossible), then the recursions;
 * the log-likelihood includes the sum of the per-sample maxima. */
int symfall_forward_backward(int64_t T, const double *l0, const double *l1, double p, double q,
                             double *e0, double *e1, double *gamma0, double *gamma1, double *xi,
                             double *loglik)
{
    double top_sum = 0.0, carry = 0.0;  /* Neumaier's compensated sum of the maxima */
    int64_t n;
    int status;
    for (n = 0; n < T; ++n) {
        const double top = l0[n] > l1[n] ? l0[n] : l1[n];
        const double x0 = exp(l0[n] - top), x1 = exp(l1[n] - top);
        const double t = top_sum + top;
        if (!isfinite(top)) return 1;
        e0[n] = x0 > 1e-280 ? x0 : 1e-280;
        e1[n] = x1 > 1e-280 ? x1 : 1e-280;
        carry += fabs(top_sum) >= fabs(top) ? (top_sum - t) + top : (top - t) + top_sum;
        top_sum = t;
    }
    status = forward_backward(T, e0, e1, p, q, gamma0, gamma1, xi, loglik);
    if (status == 0) *loglik += top_sum + carry;
    return status;
}
