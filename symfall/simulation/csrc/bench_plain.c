/* bench_plain.c -- the reference for `symfall bench`: the soft-Lasso recursion and the mixture
 * sampling written as one plain C loop by hand (no CasADi, no generated code), to measure what
 * the generated kernel costs per step against the simplest program a C programmer would write.
 * It draws the same stream (numpy's PCG64, three doubles a draw) and computes the same numbers.
 */
#include <math.h>
#include <stdint.h>

__extension__ typedef unsigned __int128 u128;

void plain_run(const double coef[4], int family, const double mix[8], const uint64_t st[4],
               int64_t n, double *out)
{
    const u128 mult = ((u128)0x2360ED051FC65DA4ULL << 64) | 0x4385DF649FCCF645ULL;
    u128 s = ((u128)st[0] << 64) | st[1];
    const u128 inc = ((u128)st[2] << 64) | st[3];
    const double phi1 = coef[0], phi2 = coef[1], psi = coef[2], mu = coef[3];
    const double w = mix[0], mean = mix[7];
    double vp = mean, vn = mean;
    int64_t i;
    for (i = 0; i < n; ++i) {
        double u[3], a, b, c, x, eta, v;
        int k;
        for (k = 0; k < 3; ++k) {
            uint64_t hi, lo, xo;
            unsigned rot;
            s = s * mult + inc;
            hi = (uint64_t)(s >> 64);
            lo = (uint64_t)s;
            xo = hi ^ lo;
            rot = (unsigned)(s >> 122);
            u[k] = (double)(((xo >> rot) | (xo << ((64u - rot) & 63u))) >> 11) * 0x1.0p-53;
        }
        if (u[0] < w) { a = mix[1]; b = mix[2]; c = mix[3]; }
        else { a = mix[4]; b = mix[5]; c = mix[6]; }
        if (family == 0) {
            x = a + (b - a) * u[1];
        } else if (family == 1) {
            x = u[1] < (c - a) / (b - a) ? a + sqrt(u[1] * (b - a) * (c - a))
                                         : b - sqrt((1 - u[1]) * (b - a) * (b - c));
        } else {
            x = 0.5 * (a + b) + 0.5 * (b - a) * sqrt(u[1]) * cos(0x1.921fb54442d18p+2 * u[2]);
        }
        eta = x - mean;
        v = mu + phi1 * vn + phi2 * vp + psi * eta;
        out[i] = v;
        vp = vn;
        vn = v;
    }
}
