/* symfall.h -- the soft-Lasso simulator of symfall as a C library.
 *
 * The recursion (newmain) of Wu & Yang, "A soft Lasso model for the motion of a ball falling in
 * the non-Newtonian fluid": v_{n+1} = mu + phi1 v_n + phi2 v_{n-1} + psi eta_n with
 * (phi1, phi2, psi, mu) computed once from (eps, omega2, lam, vbar, k) by the CasADi-generated
 * coefficient function, and eta_n = V_n - E V drawn from a two-part mixture.  Time in samples
 * (one step = one sample): omega2 per step^2, lam per step; eps and k dimensionless; velocities
 * in the data's unit.
 */
#ifndef SYMFALL_H
#define SYMFALL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

enum { SYMFALL_PAPER = 0, SYMFALL_CONSISTENT = 1 };
#define SYMFALL_MAX_THREADS 64
/* The status of a run stopped by symfall_interrupt. */
#define SYMFALL_INTERRUPTED (-2)

/* (phi1, phi2, psi, mu) from params = (eps, omega2, lam, vbar, k); 0 on success. */
int symfall_coefficients(int discretisation, const double params[5], double coef[4]);

/* m trajectories of n velocities into out (m x n, row-major), after burn_in dropped steps.
 * family: 0 uniform, 1 triangular, 2 wigner; mixture = (weight, a1, b1, mode1, a2, b2, mode2,
 * mean, kappa, K, ...): kappa = 0 is the paper's iid noise; kappa != 0 the regime-switching noise
 * (beyond the paper), whose part choice follows a two-state Markov chain of persistence kappa with
 * stationary share weight of the first part, from the same three doubles per draw; K = 0, or the
 * semi-Markov chain's 2L states followed by its tables cont[K] and start[K] (symfall_mixture.h).
 * Initial values v0, v1, or two draws of the mixture when random_init != 0.
 * symfall_run takes each trajectory's PCG64 state (state_hi, state_lo, inc_hi, inc_lo per
 * trajectory, 4*m words); symfall_simulate seeds trajectory j with
 * numpy.random.PCG64(numpy.random.SeedSequence(seed, spawn_key=(j,))).
 * Returns 0, -1 for bad arguments, or SYMFALL_INTERRUPTED (-2) when symfall_interrupt was
 * called before or during the run (out is then incomplete). */
int symfall_run(int discretisation, const double params[5], int family, const double *mixture,
                int random_init, double v0, double v1, int64_t burn_in, int64_t n, int64_t m,
                const uint64_t *states, double *out, int nthreads);
int symfall_simulate(int discretisation, const double params[5], int family,
                     const double *mixture, int random_init, double v0, double v1,
                     int64_t burn_in, int64_t n, int64_t m, uint64_t seed, double *out,
                     int nthreads);

/* Ask every running (and later) symfall_run / symfall_simulate to stop: each thread reads the
 * flag every 2^16 steps and before each trajectory, and the call returns SYMFALL_INTERRUPTED.
 * Async-signal-safe (one store to a volatile sig_atomic_t).  The flag stays set until
 * symfall_clear_interrupt. */
void symfall_interrupt(void);
void symfall_clear_interrupt(void);

#ifdef __cplusplus
}
#endif

#endif /* SYMFALL_H */
