/* symfall_driver.c -- the C loop that drives the generated soft-Lasso step (hand-written part).
 *
 * This file is appended, in one translation unit, to the C that CasADi's CodeGenerator writes
 * for symfall_coefficients_paper, symfall_coefficients_consistent ((eps, omega2, lam, vbar, k) ->
 * (phi1, phi2, psi, mu), computed once per parameter set) and symfall_step ((v_prev, v_n, eta,
 * phi1, phi2, psi, mu) -> v_next, the recursion (newmain) solved for v_{n+1}), so that the
 * compiler inlines the generated step into the loop below.
 *
 * Per trajectory: the initial values v_0, v_1 (given, or with random_init two draws V of the
 * mixture, before any noise), then for each step the noise eta_n = V_n - E V (one draw of the
 * mixture, in step order) and v_{n+1} = step(v_{n-1}, v_n, eta_n).  The first burn_in values
 * after v_1 are dropped, the next n are written.  Trajectory j reads only its own stream, so the
 * result does not depend on how trajectories are shared among threads.
 *
 * Threads (pthreads) only when compiled with -DSYMFALL_THREADS -pthread.
 *
 * Interruption: every thread reads the stop flag (symfall_interrupt) before each chunk of
 * SYMFALL_POLL_STEPS steps, burn-in included, and before each trajectory; when it is set the
 * call returns SYMFALL_INTERRUPTED and the output is incomplete.  The steps inside a chunk are
 * the same loop as without the flag, so the numbers and the speed do not change.
 */
#include <signal.h>
#include <stddef.h>
#include <stdint.h>
#include "symfall_mixture.h"
#include "symfall.h"

#ifdef SYMFALL_THREADS
#include <pthread.h>
#endif

/* Steps between two reads of the stop flag (2^16: a fraction of a millisecond). */
#define SYMFALL_POLL_STEPS ((int64_t)1 << 16)

/* Set by symfall_interrupt (from any thread or a signal handler), read by the loops. */
static volatile sig_atomic_t symfall_stop_flag = 0;

void symfall_interrupt(void)
{
    symfall_stop_flag = 1;
}

void symfall_clear_interrupt(void)
{
    symfall_stop_flag = 0;
}

int symfall_coefficients(int discretisation, const double params[5], double coef[4])
{
    const double *arg[5];
    double *res[4];
    int i;
    for (i = 0; i < 5; ++i) {
        arg[i] = params + i;
    }
    for (i = 0; i < 4; ++i) {
        res[i] = coef + i;
    }
    if (discretisation == SYMFALL_PAPER) {
        return symfall_coefficients_paper(arg, res, 0, 0, 0);
    }
    if (discretisation == SYMFALL_CONSISTENT) {
        return symfall_coefficients_consistent(arg, res, 0, 0, 0);
    }
    return -1;
}

/* burn_in + n steps of the generated step from (v_prev, v_n), noise drawn in step order; the
 * family is a constant at each call site below, so each family gets its own loop.  The generator
 * is carried as t, the state of the next sample's first draw (symfall_mixture_sample_at).  The
 * steps run in chunks of SYMFALL_POLL_STEPS with a read of the stop flag before each; returns 0,
 * or SYMFALL_INTERRUPTED when the flag was set (out and rng are then incomplete). */
SYMFALL_INLINE int symfall_steps(const double coef[4], const symfall_mixture *mixture,
                                 int family, symfall_pcg64 *rng, double v_prev, double v_n,
                                 int64_t burn_in, int64_t n, double *out)
{
    double eta, v_next;
    double phi1 = coef[0], phi2 = coef[1], psi = coef[2], mu = coef[3];
    const double *arg[7];
    double *res[1];
    /* a local copy: the stores to out[] cannot alias it, so it stays in registers */
    const symfall_mixture mix_copy = *mixture;
    const symfall_mixture *mix = &mix_copy;
    symfall_pcg64_ahead ahead;
    symfall_w128 t, last;
    int64_t i, end;

    if (burn_in + n < 1) {
        return 0;
    }
    symfall_pcg64_ahead_init(rng, &ahead);
    t = symfall_pcg64_peek(rng, &ahead, 1);
    last = t;
    arg[0] = &v_prev;
    arg[1] = &v_n;
    arg[2] = &eta;
    arg[3] = &phi1;
    arg[4] = &phi2;
    arg[5] = &psi;
    arg[6] = &mu;
    res[0] = &v_next;
    for (i = 0; i < burn_in;) {
        if (symfall_stop_flag) {
            return SYMFALL_INTERRUPTED;
        }
        end = burn_in - i > SYMFALL_POLL_STEPS ? i + SYMFALL_POLL_STEPS : burn_in;
        for (; i < end; ++i) {
            eta = symfall_mixture_sample_at(mix, family, t, &ahead) - mix->mean;
            last = t;
            t = symfall_w128_muladd(t, ahead.m3, ahead.c3);
            symfall_step(arg, res, 0, 0, 0);
            v_prev = v_n;
            v_n = v_next;
        }
    }
    for (i = 0; i < n;) {
        if (symfall_stop_flag) {
            return SYMFALL_INTERRUPTED;
        }
        end = n - i > SYMFALL_POLL_STEPS ? i + SYMFALL_POLL_STEPS : n;
        for (; i < end; ++i) {
            eta = symfall_mixture_sample_at(mix, family, t, &ahead) - mix->mean;
            last = t;
            t = symfall_w128_muladd(t, ahead.m3, ahead.c3);
            symfall_step(arg, res, 0, 0, 0);
            out[i] = v_next;
            v_prev = v_n;
            v_n = v_next;
        }
    }
    /* the generator after the last sample's third draw */
    last = symfall_w128_muladd(last, ahead.m2, ahead.c2);
    rng->state_hi = last.hi;
    rng->state_lo = last.lo;
    return 0;
}

/* One trajectory: the initial values, then burn_in + n steps; 0 or SYMFALL_INTERRUPTED. */
static int symfall_trajectory(const double coef[4], const symfall_mixture *mix, int random_init,
                               double v0, double v1, int64_t burn_in, int64_t n,
                               symfall_pcg64 *rng, double *out)
{
    double v_prev, v_n;
    if (random_init) {
        v_prev = symfall_mixture_sample(mix, rng);
        v_n = symfall_mixture_sample(mix, rng);
    } else {
        v_prev = v0;
        v_n = v1;
    }
    switch (mix->family) {
    case SYMFALL_TRIANGULAR:
        return symfall_steps(coef, mix, SYMFALL_TRIANGULAR, rng, v_prev, v_n, burn_in, n, out);
    case SYMFALL_WIGNER:
        return symfall_steps(coef, mix, SYMFALL_WIGNER, rng, v_prev, v_n, burn_in, n, out);
    default:
        return symfall_steps(coef, mix, SYMFALL_UNIFORM, rng, v_prev, v_n, burn_in, n, out);
    }
}

typedef struct {
    const double *coef;
    const symfall_mixture *mix;
    int random_init;
    double v0, v1;
    int64_t burn_in, n, j0, j1;
    const uint64_t *states; /* 4 per trajectory, or NULL: seed from seed and j */
    uint64_t seed;
    double *out;
    int status; /* 0, or SYMFALL_INTERRUPTED */
} symfall_job;

static void symfall_do_job(symfall_job *job)
{
    int64_t j;
    job->status = 0;
    for (j = job->j0; j < job->j1; ++j) {
        symfall_pcg64 rng;
        if (symfall_stop_flag) {
            job->status = SYMFALL_INTERRUPTED;
            return;
        }
        if (job->states != NULL) {
            rng.state_hi = job->states[4 * j];
            rng.state_lo = job->states[4 * j + 1];
            rng.inc_hi = job->states[4 * j + 2];
            rng.inc_lo = job->states[4 * j + 3];
        } else {
            symfall_pcg64_seed(job->seed, (uint64_t)j, &rng);
        }
        if (symfall_trajectory(job->coef, job->mix, job->random_init, job->v0, job->v1,
                               job->burn_in, job->n, &rng, job->out + j * job->n) != 0) {
            job->status = SYMFALL_INTERRUPTED;
            return;
        }
    }
}

#ifdef SYMFALL_THREADS
static void *symfall_thread(void *job)
{
    symfall_do_job((symfall_job *)job);
    return NULL;
}
#endif

static int symfall_run_jobs(const double coef[4], int family, const double mixture[8],
                            int random_init, double v0, double v1, int64_t burn_in, int64_t n,
                            int64_t m, const uint64_t *states, uint64_t seed, double *out,
                            int nthreads)
{
    symfall_mixture mix;
    symfall_job jobs[SYMFALL_MAX_THREADS];
    int t;

    if (n < 1 || m < 1 || burn_in < 0 || out == NULL) {
        return -1;
    }
    if (symfall_mixture_init(&mix, family, mixture) != 0) {
        return -1;
    }
    if (nthreads < 1) {
        nthreads = 1;
    }
    if (nthreads > SYMFALL_MAX_THREADS) {
        nthreads = SYMFALL_MAX_THREADS;
    }
    if ((int64_t)nthreads > m) {
        nthreads = (int)m;
    }
#ifndef SYMFALL_THREADS
    nthreads = 1;
#endif
    for (t = 0; t < nthreads; ++t) {
        jobs[t].coef = coef;
        jobs[t].mix = &mix;
        jobs[t].random_init = random_init;
        jobs[t].v0 = v0;
        jobs[t].v1 = v1;
        jobs[t].burn_in = burn_in;
        jobs[t].n = n;
        jobs[t].j0 = m * t / nthreads;
        jobs[t].j1 = m * (t + 1) / nthreads;
        jobs[t].states = states;
        jobs[t].seed = seed;
        jobs[t].out = out;
        jobs[t].status = 0;
    }
#ifdef SYMFALL_THREADS
    {
        pthread_t threads[SYMFALL_MAX_THREADS];
        int started[SYMFALL_MAX_THREADS];
        for (t = 1; t < nthreads; ++t) {
            started[t] = pthread_create(&threads[t], NULL, symfall_thread, &jobs[t]) == 0;
            if (!started[t]) {
                symfall_do_job(&jobs[t]); /* no thread: do it here, same result */
            }
        }
        symfall_do_job(&jobs[0]);
        for (t = 1; t < nthreads; ++t) {
            if (started[t]) {
                pthread_join(threads[t], NULL);
            }
        }
    }
#else
    for (t = 0; t < nthreads; ++t) {
        symfall_do_job(&jobs[t]);
    }
#endif
    for (t = 0; t < nthreads; ++t) {
        if (jobs[t].status != 0) {
            return SYMFALL_INTERRUPTED;
        }
    }
    return 0;
}

int symfall_run(int discretisation, const double params[5], int family, const double mixture[8],
                int random_init, double v0, double v1, int64_t burn_in, int64_t n, int64_t m,
                const uint64_t *states, double *out, int nthreads)
{
    double coef[4];
    if (states == NULL || symfall_coefficients(discretisation, params, coef) != 0) {
        return -1;
    }
    return symfall_run_jobs(coef, family, mixture, random_init, v0, v1, burn_in, n, m, states, 0,
                            out, nthreads);
}

int symfall_simulate(int discretisation, const double params[5], int family,
                     const double mixture[8], int random_init, double v0, double v1,
                     int64_t burn_in, int64_t n, int64_t m, uint64_t seed, double *out,
                     int nthreads)
{
    double coef[4];
    if (symfall_coefficients(discretisation, params, coef) != 0) {
        return -1;
    }
    return symfall_run_jobs(coef, family, mixture, random_init, v0, v1, burn_in, n, m, NULL, seed,
                            out, nthreads);
}
