"""Several trajectories per call interleaved on one core (SYMFALL_LANES = 4 recursions in one
loop body, each with its own PCG64 stream): bit for bit the per-trajectory results."""

from __future__ import annotations

import numpy as np
import pytest

from symfall.simulation.kernel import load_kernel, states_of
from symfall.patterns.fused import simulate
from symfall.simulation.setup import setup_from_model
from symfall.simulation.streams import trajectory_generators

import _sim_models


def _run(setup, states, steps, burn_in, random_init, nthreads):
    return load_kernel().run(setup.discretisation, setup.params, setup.family,
                             setup.mixture_vector, random_init=random_init, v0=1.5, v1=7.0,
                             burn_in=burn_in, steps=steps, states=states,
                             trajectories=states.shape[0], nthreads=nthreads)


@pytest.mark.parametrize("family", ["uniform", "triangular", "wigner"])
@pytest.mark.parametrize("m, burn_in, random_init", [(4, 0, False), (5, 70_000, True),
                                                     (9, 3, False)])
def test_interleaved_trajectories_are_the_single_ones_bit_for_bit(family, m, burn_in,
                                                                  random_init):
    setup = setup_from_model(_sim_models.make_model(family))
    states = states_of(trajectory_generators(11, m))
    singles = np.vstack([_run(setup, states[j:j + 1], 2000, burn_in, random_init, 1)
                         for j in range(m)])
    for nthreads in (1, 2):
        np.testing.assert_array_equal(_run(setup, states, 2000, burn_in, random_init, nthreads),
                                      singles)


def test_the_seeded_entry_point_interleaves_the_same_streams():
    model = _sim_models.make_model("uniform")
    four = simulate(model, steps=500, seed=3, trajectories=4, backend="c")
    python = simulate(model, steps=500, seed=3, trajectories=4, backend="python")
    np.testing.assert_array_equal(four, python)
