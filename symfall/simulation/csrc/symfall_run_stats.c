/* symfall_run_stats.c -- the simulation fused with the pattern statistics (hand-written part).
 *
 * Appended, in the same translation unit, after symfall_driver.c (whose loop it calls) where the
 * statistics are wanted: the library that Python loads (symfall/patterns/cstats.py, fused.py)
 * and the standalone export made with `symfall codegen --with-stats`.  symfall_run_stats
 * simulates one trajectory in cache-sized blocks and feeds each block to the pattern statistics
 * of symfall_stats.h as it comes, keeping none.
 */
#define SYMFALL_STATS_DEFINE
#include "symfall_stats.h"

/* One trajectory's burn_in + n steps from the PCG64 state (state_hi, state_lo, inc_hi, inc_lo),
 * simulated in blocks of SYMFALL_STATS_BLOCK steps into scratch (SYMFALL_STATS_BLOCK doubles) and
 * fed to the pattern statistics s (symfall_stats.h) as they come: the trajectory is never kept.
 * The velocities are those of symfall_run, bit for bit: the same draws in the same order, the
 * same step.  v_state = (v_prev, v_n, thr): (v_prev, v_n) start as (v0, v1), or two draws of the
 * mixture with random_init, and end as the last two velocities; thr is the next draw's part
 * threshold (symfall_mixture.h; the semi-Markov chain's state), -1 at a trajectory's start, and
 * ends as the next one's; state ends as the generator after the last draw, so a later
 * call continues the trajectory (random_init = 0, burn_in = 0).  keep: NULL, or n doubles that
 * receive the kept velocities (then the blocks are simulated there instead of in scratch), for a
 * later pass over them.  Returns 0, -1 for bad arguments, SYMFALL_INTERRUPTED (the stop flag is
 * read before each block). */
int symfall_run_stats(int discretisation, const double params[5], int family,
                      const double *mixture, int random_init, double v_state[3], int64_t burn_in,
                      int64_t n, uint64_t state[4], double *scratch, double *keep,
                      symfall_stats *s)
{
    double coef[4];
    symfall_mixture mix;
    symfall_pcg64 rng;
    double v_prev = v_state[0], v_n = v_state[1], thr = v_state[2];
    int64_t done = 0, total = burn_in + n;
    int status = 0;

    if (n < 0 || burn_in < 0 || scratch == NULL || s == NULL
        || symfall_coefficients(discretisation, params, coef) != 0
        || symfall_mixture_init(&mix, family, mixture) != 0) {
        return -1;
    }
    rng.state_hi = state[0];
    rng.state_lo = state[1];
    rng.inc_hi = state[2];
    rng.inc_lo = state[3];
    if (mix.n_states > 0 ? !(thr >= 0.0 && thr < (double)mix.n_states)
                         : !(thr >= 0.0 && thr <= 1.0)) {
        thr = symfall_chain_start(&mix); /* the chain's stationary start */
    }
    if (random_init) {
        v_prev = symfall_mixture_sample(&mix, &rng, &thr);
        v_n = symfall_mixture_sample(&mix, &rng, &thr);
    }
    /* the burn-in, then the kept steps, each in blocks from its start: the kept blocks begin at
     * multiples of SYMFALL_STATS_BLOCK of the trajectory, as symfall_stats_feed cuts an array */
    while (done < total) {
        const int64_t left = done < burn_in ? burn_in - done : total - done;
        const int64_t b = left < SYMFALL_STATS_BLOCK ? left : SYMFALL_STATS_BLOCK;
        double *out = keep != NULL && done >= burn_in ? keep + (done - burn_in) : scratch;
        if (symfall_stop_flag) {
            status = SYMFALL_INTERRUPTED;
            break;
        }
        symfall_steps_of(coef, &mix, &rng, v_prev, v_n, 0, b, out, &thr);
        v_prev = b >= 2 ? out[b - 2] : v_n;
        v_n = out[b - 1];
        if (done >= burn_in && symfall_stats_feed(s, out, b) != 0) {
            return -1;
        }
        done += b;
    }
    state[0] = rng.state_hi;
    state[1] = rng.state_lo;
    v_state[0] = v_prev;
    v_state[1] = v_n;
    v_state[2] = thr;
    return status;
}
