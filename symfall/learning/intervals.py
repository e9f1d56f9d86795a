r"""95 % intervals of ω², c, d, k², λ and ε that carry the tracking noise's uncertainty.

Each replicate of a block bootstrap (:func:`interval_record`; PCG64(SeedSequence(seed,
spawn_key=(0,))), the seed the fit's) resamples blocks of consecutive
library rows (block length :func:`block_length`, the series' memory) and, when the noise level is
estimated, draws the level σ²* ~ N(σ̂², se²) (clipped at 0) independently: the moments of the
replicate are corrected at σ²* (:mod:`symfall.learning.moments`), the four-term least squares
with β9 = 1 (and E ζ = 0 when the fit has it) is solved, and the parameters follow as for the
point estimate (:func:`paper_parameters`).  The intervals are the replicates' 2.5 % and 97.5 %
quantiles.  Treating σ̂² and the moments as independent ignores their (positive) correlation
through the noise; it widens the intervals, never narrows them.

What the data do not determine (:func:`undetermined`): a parameter whose interval is wider than
its own value (relative width (hi − lo)/|estimate| > 1; for d, which is O(1) and may cross 0,
hi − lo > 1), or that more than 5 % of the replicates cannot give (ω², k² and ε need an
admissible model: the noise may explain all of E v''²).  The intervals are taken over the
replicates that give the parameter.
"""

from __future__ import annotations

import math

import numpy as np

from ..symbolic.expressions import k2_expression, reformulation
from .lasso import least_squares_on_support
from .moments import Corrected, LibraryMoments, block_sums

__all__ = ["PARAMETERS", "FAILED_SHARE", "block_length", "paper_parameters", "constrained_fit",
           "interval_record", "intervals_from_blocks", "coefficient_intervals",
           "coefficient_intervals_from_blocks", "rows", "undetermined"]

#: The parameters with intervals (model file ``intervals``), in order.
PARAMETERS: tuple[str, ...] = ("omega2", "c", "d", "k2", "lam", "epsilon")
#: Above this share of replicates without an admissible model nothing is determined.
FAILED_SHARE = 0.05
_PAPER = ("v", "ddv", "v*ddv", "ddv^2")


def block_length(v: np.ndarray, n_rows: int, cutoff: float = 0.05) -> int:
    """Block length [rows]: the larger of n^(1/3) and twice the first lag at which the velocity's
    autocorrelation falls below ``cutoff`` (a block spans the memory), at most n/10."""
    x = np.asarray(v, dtype=float) - np.mean(v)
    n = x.size
    nfft = 1 << int(math.ceil(math.log2(max(2 * n, 2))))
    f = np.fft.rfft(x, nfft)
    acf = np.fft.irfft(f * np.conj(f), nfft)[: min(n, 5000)]
    acf = acf / acf[0] if acf[0] > 0 else acf
    below = np.nonzero(np.abs(acf) < cutoff)[0]
    memory = int(below[0]) if below.size else acf.size
    return int(max(math.ceil(n_rows ** (1 / 3)), min(2 * memory, n_rows // 10), 2))


def constrained_fit(gram: np.ndarray, means: np.ndarray | None, fixed: int) -> np.ndarray:
    """b with b_fixed = 1 minimising bᵀGb (under m·b = 0 when ``means`` is given), for a stack
    of replicates (B×k×k); a singular replicate gives NaN."""
    gram = np.asarray(gram, dtype=float)
    k = gram.shape[-1]
    free = [i for i in range(k) if i != fixed]
    p = len(free)
    size = p + (means is not None)
    kkt = np.zeros(gram.shape[:-2] + (size, size))
    kkt[..., :p, :p] = gram[..., free, :][..., :, free]
    rhs = -gram[..., free, fixed]
    if means is not None:
        mf = means[..., free]
        kkt[..., :p, p] = mf
        kkt[..., p, :p] = mf
        rhs = np.concatenate([rhs, -means[..., [fixed]]], axis=-1)
    out = np.ones(gram.shape[:-1])
    sol = np.full(rhs.shape, np.nan)
    for i in np.ndindex(kkt.shape[:-2]):
        try:
            sol[i] = np.linalg.solve(kkt[i], rhs[i])
        except np.linalg.LinAlgError:
            pass
    out[..., free] = sol[..., :p]
    return out


def paper_parameters(b: np.ndarray, corr: Corrected, names=_PAPER) -> dict:
    """ω² [1/step²], c, d, k², λ [1/step] from the coefficients ``b`` over ``names`` (keyed as the
    library) and the corrected moments, elementwise over replicates (NaN where undefined)."""
    idx = {t: i for i, t in enumerate(names)}
    b9, b6 = b[..., idx["ddv^2"]], b[..., idx["v*ddv"]]
    b3, b1 = -b[..., idx["ddv"]], -b[..., idx["v"]]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        omega2, c, d = (np.asarray(x, dtype=float) for x in reformulation(b9, b6, b3, b1))
        var = np.asarray(corr.var, dtype=float)
        k2 = np.asarray(k2_expression(var, corr.vbar, c, d), dtype=float)
        lam = np.sqrt(np.where((var > 0) & (corr.dv2 >= 0), corr.dv2 / var, np.nan))
    return {"omega2": omega2, "c": c, "d": d, "k2": k2, "lam": lam}


def _epsilons(p: dict, discretisation: str) -> np.ndarray:
    """The selected ε of each replicate (NaN where none is admissible or the inputs are not),
    all replicates solved together (:func:`symfall.symbolic.epsilon_batch.selected_epsilons`)."""
    from ..symbolic.epsilon_batch import selected_epsilons

    return selected_epsilons(p["omega2"], p["lam"], p["k2"], discretisation)


def _resampled(sums: tuple, pick: np.ndarray, gather: bool) -> tuple:
    """Each replicate's sums of its picked blocks: gathered for all replicates at once
    (``gather``), or one replicate at a time, in less memory (the same sums in the same order)."""
    gg, t9, rows = sums
    if gather:
        return gg[pick].sum(axis=1), t9[pick].sum(axis=1), rows[pick].sum(axis=1)
    return (np.stack([gg[p].sum(axis=0) for p in pick]),
            np.stack([t9[p].sum(axis=0) for p in pick]), np.array([rows[p].sum() for p in pick]))


def _resampled_moments(moments: LibraryMoments, sums: tuple, noise, replicates: int, seed: int,
                       gather: bool = True) -> Corrected:
    """The replicates' corrected moments: each replicate's blocks drawn with replacement and,
    when the noise level is estimated, its level redrawn (module docstring), from the stream
    PCG64(SeedSequence(seed, spawn_key=(0,))): the same seed and blocks, the same replicates."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=(0,))))
    sigma2, sigma2_se = noise.variance, noise.variance_se if noise.method == "estimated" else 0.0
    if noise.method == "estimated":
        sigma2 = float(noise.details.get("variance_raw", sigma2))
    nb = sums[0].shape[0]
    pick = rng.integers(0, nb, size=(replicates, nb))
    s2 = np.full(replicates, sigma2)
    if sigma2_se > 0:
        s2 = np.clip(sigma2 + sigma2_se * rng.standard_normal(replicates), 0.0, None)
    gg, t9, n = _resampled(sums, pick, gather)
    return moments.at(s2, gg=gg, t9=t9, n=n)


def interval_record(moments: LibraryMoments, theta9, series_v, point: dict, noise, *,
                    replicates: int, seed: int, constrained: bool, discretisation: str
                    ) -> tuple[dict, dict]:
    """(the model file's ``intervals``: ``[lo, hi]`` of each of :data:`PARAMETERS`, their
    bootstrap ``se``, ``failed_share``, ``undetermined`` (names) and how they were made; the
    admissible replicates' values of each parameter, for intervals at other levels)."""
    block = block_length(series_v, moments.n)
    return intervals_from_blocks(moments, block, block_sums(theta9, moments.names, block), point,
                                 noise, replicates=replicates, seed=seed,
                                 constrained=constrained, discretisation=discretisation)


def intervals_from_blocks(moments: LibraryMoments, block: int, sums: tuple, point: dict, noise,
                          *, replicates: int, seed: int, constrained: bool, discretisation: str,
                          gather: bool = True) -> tuple[dict, dict]:
    """:func:`interval_record` from the blocks' sums (:func:`symfall.learning.moments.block_sums`
    of blocks of ``block`` rows), as a chunked fit accumulates them; ``gather=False`` sums one
    replicate's blocks at a time, in less memory."""
    corr = _resampled_moments(moments, sums, noise, replicates, seed, gather)
    b = constrained_fit(corr.gram, corr.means if constrained else None,
                        list(moments.names).index("ddv^2"))
    p = paper_parameters(b, corr, moments.names)
    p["epsilon"] = _epsilons(p, discretisation)
    ok = (p["omega2"] > 0) & (p["k2"] > 0) & np.isfinite(p["epsilon"])
    rec = {"level": 0.95, "replicates": int(replicates), "block_length": int(block),
           "seed": int(seed), "failed_share": float(1.0 - ok.mean()), "failed": {}, "se": {}}
    kept = {}
    for name in PARAMETERS:
        valid = _valid(name, p[name], ok)
        x = kept[name] = p[name][valid]
        rec["failed"][name] = float(1.0 - valid.mean())
        if x.size >= 10:
            lo, hi = np.quantile(x, [0.025, 0.975])
            rec[name] = [float(lo), float(hi)]
            rec["se"][name] = float(np.std(x, ddof=1))
        else:
            rec[name], rec["se"][name] = None, None
    rec["betas"] = _beta_intervals(b[np.all(np.isfinite(b), axis=1)], moments.names)
    rec["undetermined"] = undetermined(rec, point)
    rec["method"] = ("block bootstrap of the library rows (blocks of the series' memory), the "
                     "noise level redrawn from its estimate's sampling law in each replicate; "
                     "percentile 95 % intervals; four-term least squares with beta9 = 1"
                     + (" and E zeta = 0" if constrained else ""))
    return rec, kept


def coefficient_intervals(moments: LibraryMoments, theta9, series_v, b: np.ndarray, noise, *,
                          replicates: int, seed: int, constrained: bool) -> dict:
    """:func:`coefficient_intervals_from_blocks` of the library rows ``theta9`` (all nine terms,
    as :func:`interval_record` reads them) in blocks of the series' memory."""
    block = block_length(series_v, moments.n)
    return coefficient_intervals_from_blocks(
        moments, block, block_sums(theta9, moments.names, block), b, noise,
        replicates=replicates, seed=seed, constrained=constrained)


def coefficient_intervals_from_blocks(moments: LibraryMoments, block: int, sums: tuple,
                                      b: np.ndarray, noise, *, replicates: int, seed: int,
                                      constrained: bool, gather: bool = True) -> dict:
    """95 % intervals of the coefficients of the least squares on the support of ``b`` (over
    ``moments.names``, b9 = 1; under m·b = 0 when ``constrained``): the model file's
    ``intervals.coefficients``.

    The replicates are the parameters' (:func:`intervals_from_blocks`: the same blocks, noise
    levels and seed); in each, the least squares is refitted on the support (the debiased
    fit's refit, :func:`symfall.learning.lasso.least_squares_on_support`), and the intervals
    are the replicates' 2.5 % and 97.5 % quantiles.  They are conditional on the support: the
    selection is not redone in a replicate (a bootstrap of the Lasso itself is inconsistent
    where coefficients are zero, Chatterjee & Lahiri 2011), so they say how well the data fix
    the selected model's coefficients, not how sure the selection is."""
    corr = _resampled_moments(moments, sums, noise, replicates, seed, gather)
    names = list(moments.names)
    fixed = names.index("ddv^2")
    b = np.asarray(b, dtype=float)
    out = np.stack([least_squares_on_support(corr.gram[i], b, fixed,
                                             corr.means[i] if constrained else None)
                    for i in range(int(replicates))])
    ok = np.all(np.isfinite(out), axis=1)
    support = [j for j, name in enumerate(names) if b[j] != 0.0 and j != fixed]
    terms = {}
    for j in support:
        x = out[ok, j]
        lo_hi = [float(q) for q in np.quantile(x, [0.025, 0.975])] if x.size >= 10 else None
        terms[names[j]] = {"estimate": float(b[j]), "interval": lo_hi,
                           "se": float(np.std(x, ddof=1)) if x.size >= 10 else None}
    return {"level": 0.95, "terms": terms, "replicates": int(replicates),
            "block_length": int(block), "seed": int(seed),
            "failed_share": float(1.0 - ok.mean()) if ok.size else 1.0,
            "method": ("block bootstrap of the library rows (the parameters' replicates), the "
                       "least squares with beta9 = 1" + (" and E Theta b = 0" if constrained
                                                         else "")
                       + " refitted on the selected support in each; percentile 95 % "
                       "intervals, conditional on the support")}


def _valid(name: str, x: np.ndarray, admissible: np.ndarray) -> np.ndarray:
    """The replicates in which parameter ``name`` exists: ω², k² and ε those with an admissible
    model (ε needs ω² > 0 and k² > 0), λ, c and d wherever they are finite."""
    if name in ("omega2", "k2", "epsilon"):
        return admissible & np.isfinite(x)
    return np.isfinite(x)


def _beta_intervals(b: np.ndarray, names) -> dict:
    """[lo, hi] and s.e. of the paper's β6, β3, β1 (β9 = 1 fixed) over the admissible replicates."""
    from ..symbolic.expressions import PAPER_TERM_SIGNS, PAPER_TERMS

    out = {}
    for beta in ("beta6", "beta3", "beta1"):
        x = PAPER_TERM_SIGNS[beta] * b[:, list(names).index(PAPER_TERMS[beta])]
        if x.size >= 10:
            lo, hi = np.quantile(x, [0.025, 0.975])
            out[beta] = {"interval": [float(lo), float(hi)], "se": float(np.std(x, ddof=1))}
    return out


def rows(record: dict | None, params: dict) -> dict:
    """``{name: {"estimate", "lo", "hi", "se"}}`` of the parameters and the β's of an
    ``intervals`` record (the tables' view; empty without a record)."""
    if not record:
        return {}
    out = {}
    for name in PARAMETERS:
        if record.get(name) is not None:
            out[name] = {"estimate": params.get(name), "lo": record[name][0],
                         "hi": record[name][1], "se": record["se"].get(name)}
    for beta, r in (record.get("betas") or {}).items():
        out[beta] = {"estimate": (params.get("betas") or {}).get(beta), "lo": r["interval"][0],
                     "hi": r["interval"][1], "se": r["se"]}
    return out


def undetermined(rec: dict, point: dict) -> list[str]:
    """The parameters the data do not determine (module docstring)."""
    out = []
    for name in PARAMETERS:
        iv, est = rec.get(name), point.get(name)
        if iv is None or est is None or rec["failed"].get(name, 0.0) > FAILED_SHARE:
            out.append(name)
            continue
        width = iv[1] - iv[0]
        if (width > 1.0) if name == "d" else (width > abs(est)):
            out.append(name)
    return out
