"""The regime-switching noise (beyond the paper) in every backend and the exported C.

The chain's part choice reuses each draw's first double u0 (symfall.mixtures.chain), so the python,
casadi and c backends, the fused statistics and the standalone export must give the same numbers
per seed, bit for bit, and κ = 0 must be the paper's iid model exactly.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from _sim_models import (assert_backends_agree, assert_fused_statistics_match,  # noqa: E402
                         make_model)

import symfall
from symfall.cli import main
from symfall.errors import SymfallError
from symfall.mixtures.chain import chain_parameters, persistent_share
from symfall.mixtures.superposition import superposition_from_dict
from symfall.simulation.setup import setup_from_model
from symfall.symbolic.epsilon import solve_epsilon

CC = shutil.which(os.environ.get("CC", "cc") or "cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")


def markov_model(family: str = "uniform", disc: str = "paper", kappa: float = 0.9) -> dict:
    """make_model's model with the chain's noise of persistence κ and its generalised ε."""
    m = make_model(family, disc)
    mix = m["mixture"]
    sp = superposition_from_dict(mix)
    r = persistent_share(sp)
    sol = solve_epsilon(m["params"]["omega2"], m["params"]["lam"], mix["k2"], disc,
                        kappa=kappa, r=r)
    mix["epsilon"] = sol.to_dict()
    mix["noise"] = "markov"
    mix["chain"] = {**chain_parameters(mix["weight"], kappa), "estimator": "given"}
    return m


@pytest.mark.parametrize("family, disc", [("uniform", "paper"), ("wigner", "consistent"),
                                          ("triangular", "paper")])
def test_backends_agree_bit_for_bit(family, disc):
    assert_backends_agree(markov_model(family, disc, kappa=0.95), 700)


def test_kappa_zero_is_the_iid_model_bit_for_bit():
    iid = make_model("wigner")
    m = markov_model("wigner", kappa=0.0)
    assert m["mixture"]["epsilon"]["selected"] == iid["mixture"]["epsilon"]["selected"]
    for backend in ("python", "c"):
        a = symfall.simulate(m, 2000, seed=3, backend=backend, trajectories=5, random_init=True)
        b = symfall.simulate(iid, 2000, seed=3, backend=backend, trajectories=5, random_init=True)
        assert np.array_equal(a, b)


def test_the_c_chain_keeps_the_variance_its_epsilon_was_solved_for():
    """The generalised ε equation says γ(0) = σ_η² for the chain's drive: the C backend's
    variance over 4·10⁶ steps equals the mixture's within 4 standard errors (batch means over
    200 batches of 20,000 steps, far longer than the correlation time), and the same stream
    with the iid draw gives other velocities."""
    m = markov_model(kappa=0.95)
    x = symfall.simulate(m, 4_000_000, seed=4, burn_in=10_000)
    assert not np.array_equal(x[:1000], symfall.simulate(make_model(), 1000, seed=4,
                                                          burn_in=10_000))
    sigma2 = m["mixture"]["variance"]
    batches = ((x - x.mean()) ** 2).reshape(200, -1).mean(axis=1)
    se = batches.std(ddof=1) / np.sqrt(batches.size)
    assert abs(batches.mean() - sigma2) < 4 * se


def test_fused_statistics_equal_those_of_the_trajectory():
    assert_fused_statistics_match(markov_model(kappa=0.9))


def test_setup_reads_the_chain_and_checks_its_epsilon():
    m = markov_model(kappa=0.8)
    s = setup_from_model(m)
    assert (s.noise, s.kappa) == ("markov", 0.8)
    assert s.mixture_vector[8:] == (0.8, 0.0)  # κ, and no semi-Markov tables (K = 0)
    assert s.chain_thresholds == (s.weight + (1 - s.weight) * 0.8, s.weight - s.weight * 0.8)
    bad = json.loads(json.dumps(m))
    bad["mixture"]["epsilon"] = make_model()["mixture"]["epsilon"]  # the iid ε: not a root
    with pytest.raises(SymfallError, match="does not solve the ε equation"):
        setup_from_model(bad)
    bad = json.loads(json.dumps(m))
    bad["mixture"]["chain"]["kappa"] = 1.0
    with pytest.raises(SymfallError, match="κ"):
        setup_from_model(bad)


@needs_cc
def test_export_reproduces_the_cli_with_the_chain(tmp_path, capsys):
    mf = tmp_path / "markov.json"
    mf.write_text(json.dumps(markov_model("triangular", kappa=0.97)))
    out = tmp_path / "export"
    assert main(["codegen", str(mf), "-o", str(out)]) == 0
    assert "0.97" in (out / "symfall_model.h").read_text()
    sources = sorted(p.name for p in out.glob("*.c"))
    proc = subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", *sources, "-lm",
                           "-o", "example"], cwd=out, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    run = subprocess.run([str(out / "example"), "400", "77"], capture_output=True, text=True)
    capsys.readouterr()
    assert main(["simulate", str(mf), "--steps", "400", "--seed", "77", "--backend", "c"]) == 0
    assert run.stdout == capsys.readouterr().out


def test_chunked_sweep_simulation_refuses_the_chain():
    from symfall.sweep.task import simulate_chunks

    s = setup_from_model(markov_model())
    with pytest.raises(SymfallError, match="iid noise only"):
        next(simulate_chunks(s, 10, 0, s.vbar, s.vbar))


def test_model_file_round_trip_and_cli(tmp_path: Path, capsys):
    mf = tmp_path / "m.json"
    mf.write_text(json.dumps(markov_model(kappa=0.9)))
    out = tmp_path / "t.npy"
    assert main(["simulate", str(mf), "--steps", "1000", "--seed", "1", "-o", str(out)]) == 0
    assert np.array_equal(np.load(out), symfall.simulate(symfall.load_model(mf), 1000, seed=1))
