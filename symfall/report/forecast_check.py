r"""Prediction of the held-out part (§8): the fitted recursion's forecast against AutoReg.

The same cut as the out-of-sample validation (:func:`symfall.report.validation.split_series`):
the training fit's model (its likelihood: the recursion φ1, φ2, the drive σ_u² with its memory
κ, r, the tracking noise σ, around v̄) forecasts every held-out sample h = 1 and h =
:data:`STEPS` steps ahead by its Kalman filter (:func:`symfall.learning.kalman.forecast`), run
over each whole trajectory from its start, so that the forecast from origin t conditions on
everything observed up to t, training part included.  The origins are the held-out samples
whose target t + h lies in the same trajectory's held-out part.

The yardstick is the one time-series users know, statsmodels' ``AutoReg`` with a constant, its
order p chosen by Akaike's criterion over 0 … :data:`MAX_ORDER` (``ar_select_order``), made
here by least squares in numpy (statsmodels is not a dependency of symfall; the test extra has
it, and tests/report/test_forecast_check.py checks that p and the forecasts are statsmodels'
own): fitted on the training parts (concatenated when the series has several
trajectories: the p rows that straddle each join are a small contamination, said in the
record), forecasting from the same origins with the p last values of each trajectory.  Beside
both: the training part's mean and the last value y_t.  Everything in the data's velocity unit;
nothing here is random.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SymfallError

__all__ = ["STEPS", "MAX_ORDER", "forecast_numbers", "autoreg_order", "autoreg_forecasts"]

#: The longer horizon [steps].
STEPS = 10
#: AutoReg's largest order (Akaike's criterion chooses p ≤ this).
MAX_ORDER = 60


def _lagged(y: np.ndarray, order: int, start: int) -> tuple[np.ndarray, np.ndarray]:
    """(targets y_t, regressors [1, y_{t−1} … y_{t−order}]) for t = start … n − 1."""
    rows = np.arange(start, y.size)
    X = np.column_stack([np.ones(rows.size)] + [y[rows - j] for j in range(1, order + 1)])
    return y[rows], X


def autoreg_order(train: np.ndarray, max_order: int = MAX_ORDER) -> int:
    """p by Akaike's criterion, as statsmodels' ``ar_select_order(train, maxlag, ic="aic",
    trend="c")`` chooses it: every order 0 … max_order fitted by least squares on the same
    sample (t ≥ max_order), AIC = m log(SSR_p/m) + 2(p + 1) up to a constant, m the rows."""
    best, best_aic = 0, math.inf
    y, X = _lagged(train, max_order, max_order)
    for p in range(max_order + 1):
        coef, *_ = np.linalg.lstsq(X[:, :p + 1], y, rcond=None)
        ssr = float(np.sum((y - X[:, :p + 1] @ coef) ** 2))
        aic = y.size * math.log(ssr / y.size) + 2 * (p + 1)
        if p == 0 or aic < best_aic:
            best, best_aic = p, aic
    return best


def autoreg_forecasts(train: np.ndarray, trajectories: list[np.ndarray],
                      origins: list[np.ndarray], steps: int,
                      max_order: int = MAX_ORDER) -> tuple[int, list[np.ndarray]]:
    """(p, the forecasts (origins, steps) of each trajectory) of the AR(p) with a constant, p by
    :func:`autoreg_order`, its coefficients by least squares on ``train`` (t ≥ p), as
    statsmodels' ``AutoReg(train, lags=p, trend="c").fit()`` makes them; trajectory j's
    forecasts from ``origins[j]`` read its own p last values and iterate the recursion."""
    order = max(0, min(int(max_order), train.size // 4))
    p = autoreg_order(train, order)
    y, X = _lagged(train, p, p)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    const, phi = float(coef[0]), coef[1:]
    out = []
    for traj, o in zip(trajectories, origins):
        window = (np.stack([traj[o - j] for j in range(p)], axis=1) if p
                  else np.zeros((o.size, 0)))  # column j: y_{t−j}
        pred = np.empty((o.size, steps))
        for h in range(steps):
            nxt = const + window @ phi
            pred[:, h] = nxt
            if p:
                window = np.column_stack([nxt, window[:, :-1]])
        out.append(pred)
    return p, out


def forecast_numbers(series, model, share: float, steps: int = STEPS,
                     max_order: int = MAX_ORDER) -> dict:
    """The held-out prediction's record (module docstring): RMSE at 1 and ``steps`` steps of
    the model's forecast, AutoReg's, the training mean's and the last value's, with the number
    of origins, p and the ratios to AutoReg."""
    from ..learning.kalman import forecast

    trajectories, cuts = [], []
    for seg in series.segments():
        y = np.asarray(series.v[seg], dtype=float)
        cut = int(round(share * y.size))
        if y.size - cut > steps and cut > 2 * steps:
            trajectories.append(y)
            cuts.append(cut)
    if not trajectories:
        raise SymfallError(f"no trajectory has a held-out part longer than {steps} steps")
    origins = [np.arange(c, y.size - steps) for y, c in zip(trajectories, cuts)]
    train = np.concatenate([y[:c] for y, c in zip(trajectories, cuts)])
    ours = [forecast(model, y, steps)[o] for y, o in zip(trajectories, origins)]
    p, theirs = autoreg_forecasts(train, trajectories, origins, steps, max_order)
    mean = float(train.mean())
    rows = {}
    for name, preds in (("model", ours), ("autoreg", theirs),
                        ("mean", [np.full((o.size, steps), mean) for o in origins]),
                        ("last", [np.repeat(y[o, None], steps, axis=1)
                                  for y, o in zip(trajectories, origins)])):
        rows[name] = {str(h): _rmse(trajectories, origins, preds, h) for h in (1, steps)}
    ratio = {str(h): rows["model"][str(h)] / rows["autoreg"][str(h)]
             if rows["autoreg"][str(h)] > 0 else None for h in (1, steps)}
    return {"steps": [1, steps], "origins": int(sum(o.size for o in origins)),
            "trajectories": len(trajectories), "autoreg_order": p,
            "autoreg_joins": len(trajectories) - 1, "rmse": rows, "ratio_to_autoreg": ratio}


def _rmse(trajectories, origins, preds, h: int) -> float:
    sq = sum(float(np.sum((y[o + h] - f[:, h - 1]) ** 2))
             for y, o, f in zip(trajectories, origins, preds))
    n = sum(o.size for o in origins)
    return math.sqrt(sq / n)
