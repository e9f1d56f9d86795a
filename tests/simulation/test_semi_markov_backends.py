"""The explicit-duration (semi-Markov) chain's noise (beyond the paper) in every backend and the
exported C: the python, casadi and c backends, the fused statistics and the standalone export give
the same numbers per seed, bit for bit; its ε makes the simulated variance the mixture's; the
model file's semi-Markov keys are checked at the door."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess

import numpy as np
import pytest
from _sim_models import (assert_backends_agree, assert_fused_statistics_match,
                         semi_markov_model)

import symfall
from symfall.cli import main
from symfall.errors import SymfallError
from symfall.mixtures.chain import chain_parameters
from symfall.simulation.setup import setup_from_model
from symfall.simulation.streams import sampler, trajectory_generators

CC = shutil.which(os.environ.get("CC", "cc") or "cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")


@pytest.mark.parametrize("family, disc", [("uniform", "paper"), ("wigner", "consistent"),
                                          ("triangular", "paper")])
def test_backends_agree_bit_for_bit(family, disc):
    # 3000 steps cross several bursts and gaps, and the draws of 5 x 3000 > 2^13 cross a numpy
    # chunk
    assert_backends_agree(semi_markov_model(family, disc), 3000)


def test_the_python_sampler_carries_the_chain_across_its_chunks():
    """Draws in one call and in many calls of one trajectory's sampler are the same numbers."""
    s = setup_from_model(semi_markov_model())
    whole = sampler(s)(5000, trajectory_generators(2, 1)[0])
    sample, rng = sampler(s), trajectory_generators(2, 1)[0]
    parts = np.concatenate([sample(n, rng) for n in (1, 999, 1, 2999, 1000)])
    assert np.array_equal(whole, parts)


def test_fused_statistics_equal_those_of_the_trajectory():
    assert_fused_statistics_match(semi_markov_model("wigner", "consistent"))


def variance_ratio(setup, eps: float, sigma2: float, steps: int = 4_000_000,
                   batches: int = 200) -> tuple[float, float]:
    """(simulated var v / σ_η², its standard error) of the C loop with ε = ``eps``: batch means
    of (v − v̄)² over ``batches`` batches (each far longer than the correlation time of the chain
    and the recursion), the standard error the batch means' sd/√batches over σ_η²."""
    from symfall.simulation.kernel import load_kernel

    params = (eps, *setup.params[1:])
    x = load_kernel().run(setup.discretisation, params, setup.family, setup.mixture_vector,
                          random_init=True, v0=0.0, v1=0.0, burn_in=10_000, steps=steps,
                          seed=4)[0]
    b = ((x - setup.vbar) ** 2).reshape(batches, -1).mean(axis=1)
    return b.mean() / sigma2, b.std(ddof=1) / math.sqrt(batches) / sigma2


@pytest.mark.parametrize("disc", ["paper", "consistent"])
def test_the_epsilon_makes_the_simulated_variance_the_mixtures(disc):
    """γ(0) = σ_η² for the semi-Markov drive: the C loop's variance over 4·10⁶ steps is the
    mixture's within 4 standard errors (the ratio's own error from the statistics, ≈ 0.01);
    with the paper's ε (solved for a white drive) the same noise misses it by more than 10 of
    them (the drive's persistence adds variance)."""
    from symfall.symbolic.epsilon import solve_epsilon

    m = semi_markov_model(discretisation=disc)
    s = setup_from_model(m)
    sigma2 = m["mixture"]["variance"]
    ratio, se = variance_ratio(s, s.eps, sigma2)
    assert abs(ratio - 1) < 4 * se, (ratio, se)
    assert se < 0.05
    white = solve_epsilon(s.omega2, s.lam, m["mixture"]["k2"], disc).selected
    ratio_w, se_w = variance_ratio(s, white, sigma2)
    assert abs(ratio_w - 1) > 10 * se_w, (ratio_w, se_w)


def test_geometric_laws_give_the_two_state_chains_epsilon():
    from _sim_models import make_model
    from symfall.mixtures.chain import persistent_share
    from symfall.mixtures.superposition import superposition_from_dict
    from symfall.symbolic.epsilon import solve_epsilon

    w, kappa = 0.9683, 0.9
    c = chain_parameters(w, kappa)
    law = (lambda p: {"pmf": [p * (1 - p) ** (d - 1) for d in range(1, 30)],
                      "tail_ratio": 1 - p})
    m = semi_markov_model(gaps=law(c["p"]), bursts=law(c["q"]))
    mix = m["mixture"]
    assert mix["weight"] == pytest.approx(w, rel=1e-12)
    r = persistent_share(superposition_from_dict(mix))
    ref = solve_epsilon(make_model()["params"]["omega2"], 0.1, mix["k2"], "paper",
                        kappa=kappa, r=r)
    assert mix["epsilon"]["selected"] == pytest.approx(ref.selected, rel=1e-11)


def test_setup_reads_the_chain_and_checks_it():
    m = semi_markov_model()
    s = setup_from_model(m)
    assert s.noise == "semi-markov" and s.kappa == 0.0
    K = 2 * s.dwell.ages
    assert s.mixture_vector[9] == K and len(s.mixture_vector) == 10 + 2 * K
    assert s.mixture_dict()["chain"]["gaps"]["pmf"] == m["mixture"]["chain"]["gaps"]["pmf"]
    bad = json.loads(json.dumps(m))
    bad["mixture"]["weight"] = 0.9
    with pytest.raises(SymfallError, match="stationary share"):
        setup_from_model(bad)


@pytest.mark.parametrize("edit, words", [
    (lambda c: c["gaps"].update(tail_ratio=1.0), "mixture.chain.gaps.tail_ratio"),
    (lambda c: c["bursts"]["pmf"].__setitem__(3, -0.5), r"mixture.chain.bursts.pmf\[3\]"),
    (lambda c: c.pop("bursts"), "mixture.chain.bursts"),
    (lambda c: c["gaps"].update(pmf=[0.6, 0.6]), "sums to"),
])
def test_a_bad_semi_markov_model_file_is_one_line(tmp_path, capsys, edit, words):
    m = semi_markov_model()
    edit(m["mixture"]["chain"])
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(m))
    assert main(["simulate", str(path), "--steps", "10"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("symfall: error: ") and "\n" not in err
    assert pytest.importorskip("re").search(words, err), err


@needs_cc
def test_export_reproduces_the_cli(tmp_path, capsys):
    mf = tmp_path / "semi.json"
    mf.write_text(json.dumps(semi_markov_model("triangular")))
    out = tmp_path / "export"
    assert main(["codegen", str(mf), "-o", str(out), "--with-stats"]) == 0
    sources = sorted(p.name for p in out.glob("*.c"))
    proc = subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", *sources, "-lm",
                           "-o", "example"], cwd=out, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    run = subprocess.run([str(out / "example"), "5000", "77"], capture_output=True, text=True)
    capsys.readouterr()
    assert main(["simulate", str(mf), "--steps", "5000", "--seed", "77",
                 "--backend", "python"]) == 0
    assert run.stdout == capsys.readouterr().out


def test_model_file_round_trip_and_cli(tmp_path):
    mf = tmp_path / "m.json"
    mf.write_text(json.dumps(semi_markov_model()))
    out = tmp_path / "t.npy"
    assert main(["simulate", str(mf), "--steps", "1000", "--seed", "1", "-o", str(out)]) == 0
    assert np.array_equal(np.load(out), symfall.simulate(symfall.load_model(mf), 1000, seed=1))
