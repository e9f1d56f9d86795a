r"""Is a regenerated report the committed one?  Compared at what floating point promises.

The committed ``reports/default`` and ``models/`` were written on one machine; a user's machine
has another CPU, another OpenBLAS kernel, another thread count.  The same code then gives the
same *computation* with other rounding: sums taken in another order, iterative solvers stopped
one rounding apart.  What that can change, and so what we compare:

* **Strings, booleans, integers: exactly.**  Counts (samples, bursts, runs) are thresholds on
  continuous values; a perturbation δ of the values flips a threshold with probability about
  (comparisons) × 2δ × (density at the threshold).  With the report's ~10⁶ comparisons, values
  of order 1 cm/s and δ ≲ 10⁻⁸ (below), that is ≲ 10⁻², and it was 0 in every measurement.

* **Floats: |a − b| ≤ RTOL·max(|a|, |b|) + ATOL** with RTOL = 1e-6, ATOL = 1e-12.  Derived from
  the loosest computation the report runs, not tuned:

  - sums, moments, least squares and closed forms: rounding ε = 2.2e-16 times the condition
    of the problem (the normal equations' cond(G) ≲ 10⁴ on the benchmark): ≲ 10⁻¹¹;
  - the recursion's likelihood (the model): ipopt stopped at a tolerance of 1e-11 with exact
    derivatives, its profile bound by Brent's method to 1e-9: measured ≤ 3·10⁻¹⁰ between
    OpenBLAS kernels;
  - standard errors from central second differences of a log-likelihood ℓ with step h (the
    regime chain's information, h = 3·10⁻³): the rounding of ℓ, ε|ℓ|, over h²|ℓ''|, with
    |ℓ| ≈ 4·10⁴ and |ℓ''| ≳ 50 for the chain's switching rates: ≈ 2·10⁻⁸ relative;
  - everything simulated downstream of a fitted parameter inherits its relative error times
    the simulator's sensitivity (≲ 10 for the stationary recursion): ≲ 2·10⁻⁷.

  So 1e-6 is the loosest bound with a margin of 5; measured across five OpenBLAS settings
  (Haswell, Zen, SandyBridge, Prescott kernels; 1 and 2 threads) the largest relative
  difference was 4e-9.  ATOL covers numbers that are zero but for rounding (E ζ / sd ζ of the
  constrained fit, ~1e-17).  A real change of the code moves numbers by far more: the tests
  show a change of 1e-5 in one intermediate number caught.

* **Arrays** (a list of at least ``ARRAY`` = 8 floats: an autocorrelation, a histogram; not a
  short list of unlike numbers such as the ε equation's roots) at RTOL times the array's own
  scale, max |x|: an autocorrelation near zero at lag 45 is 1 − (a sum near 1), and its
  rounding is relative to 1, not to itself (measured: 1.4e-9 absolute at 4e-4).

* **Figures: by what they plot**, ``report.json``'s ``figure_data``
  (:mod:`symfall.report.figure_data`), never by PNG bytes (fonts and anti-aliasing differ
  between machines).  Each digest number is compared at RTOL times the array's own scale
  (max |min|, |max|), since a mean or a ramp may be zero but for rounding.

* **Markdown: its text exactly with the numbers taken out, and the numbers** as printed:
  integers exactly, decimals within one unit of their last printed digit (a value that is
  0.123449… on one machine and 0.123450… on another prints 0.1234 and 0.1235) or RTOL.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

RTOL = 1e-6
ATOL = 1e-12
#: A list of floats this long is an array (compared at its own scale), a shorter one number by
#: number.
ARRAY = 8
#: report.json keys that say where and how long, not what.
WHERE = frozenset({"seconds", "read", "models_dir", "path"})
_DIGEST = frozenset({"n", "nan", "min", "max", "mean", "sd", "ramp"})
_NUMBER = re.compile(r"(?<![\w.])[-−]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w])")


def close(a: float, b: float, scale: float | None = None) -> bool:
    """a and b are the same number to RTOL (relative to ``scale`` when given) and ATOL."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    ref = max(abs(a), abs(b)) if scale is None else scale
    return abs(a - b) <= RTOL * ref + ATOL


def _digest_scale(d: dict) -> float:
    return max(abs(d.get("min") or 0.0), abs(d.get("max") or 0.0))


def differences(a, b, where: str = "") -> list[str]:
    """Where the JSON values ``a`` and ``b`` differ beyond what rounding promises (module)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) - WHERE != set(b) - WHERE:
            return [f"{where}: keys {sorted((set(a) ^ set(b)) - WHERE)}"]
        if _DIGEST <= set(a) and isinstance(a.get("n"), int):  # a figure array's digest
            scale = max(_digest_scale(a), _digest_scale(b))
            return [f"{where}.{k}: {a[k]} != {b[k]}" for k in sorted(_DIGEST)
                    if not _number_same(a[k], b[k], scale)]
        return [d for k in a if k not in WHERE for d in differences(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} != {len(b)} items"]
        if len(a) >= ARRAY and all(isinstance(x, float) for x in a + b):  # at its own scale
            scale = max(max(abs(x) for x in a + b if math.isfinite(x)), 0.0) if any(
                math.isfinite(x) for x in a + b) else None
            return [f"{where}[{i}]: {x!r} != {y!r}" for i, (x, y) in enumerate(zip(a, b))
                    if not _number_same(x, y, scale)]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]")]
    if isinstance(a, str) and isinstance(b, str):  # text: its numbers as printed
        return [] if not _line_differences(a, b) else [f"{where}: {a!r} != {b!r}"]
    return [] if _number_same(a, b) else [f"{where}: {a!r} != {b!r}"]


def _number_same(a, b, scale: float | None = None) -> bool:
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, int) and isinstance(b, int):
        return a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return close(float(a), float(b), scale)
    return a == b


def _printed_unit(text: str) -> float:
    """One unit in the last printed digit of the decimal ``text``."""
    mantissa, _, exponent = text.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (-decimals + (int(exponent) if exponent else 0))


def markdown_differences(a: str, b: str) -> list[str]:
    """Where two Markdown texts differ: line by line, the text with its numbers taken out
    exactly, the numbers as the module says."""
    la, lb = a.splitlines(), b.splitlines()
    if len(la) != len(lb):
        return [f"{len(la)} != {len(lb)} lines"]
    return [f"line {i}: {d}" for i, (x, y) in enumerate(zip(la, lb), 1)
            for d in _line_differences(x, y)]


def _line_differences(x: str, y: str) -> list[str]:
    """Where one line of text differs from another: its text with the numbers taken out
    exactly, its numbers as printed (integers exactly, decimals to their last digit)."""
    if x == y:
        return []
    if _NUMBER.sub("#", x) != _NUMBER.sub("#", y):
        return [f"{x!r} != {y!r}"]
    out = []
    for p, q in zip(_NUMBER.findall(x), _NUMBER.findall(y)):
        if p == q:
            continue
        integer = not re.search(r"[.e]", p + q)
        fp, fq = (float(s.replace("−", "-")) for s in (p, q))
        unit = max(_printed_unit(p), _printed_unit(q))
        if integer or not (abs(fp - fq) <= unit * (1 + 1e-9) or close(fp, fq)):
            out.append(f"{p} != {q} in {x!r}")
    return out


def report_differences(committed: Path, fresh: Path, committed_models: Path,
                       fresh_models: Path) -> list[str]:
    """Every difference between a committed report (and its models folder) and a fresh one."""
    def load(path: Path):
        return json.loads(path.read_text(encoding="utf-8"))

    bad = []
    names = sorted(p.name for p in committed_models.iterdir())
    if names != sorted(p.name for p in fresh_models.iterdir()):
        bad.append(f"models/: {names} != {sorted(p.name for p in fresh_models.iterdir())}")
    figures = sorted(p.name for p in (committed / "figures").iterdir())
    if figures != sorted(p.name for p in (fresh / "figures").iterdir()):
        bad.append(f"figures/: {figures}")
    bad += differences(load(committed / "report.json"), load(fresh / "report.json"),
                       "report.json")
    for model in sorted(fresh_models.glob("*.json")):  # (not the manifest: its hashes are of
        if not model.name.startswith(".") and (committed_models / model.name).is_file():  # bytes)
            bad += differences(load(committed_models / model.name), load(model), model.name)

    def text(path: Path, models: str) -> str:
        lines = path.read_text(encoding="utf-8").replace(f"`{models}/", "`models/").splitlines()
        return "\n".join(line for line in lines if not line.startswith("symfall 0.1.0, seed"))

    bad += ["report.md " + d for d in markdown_differences(
        text(committed / "report.md", str(committed_models)),
        text(fresh / "report.md", str(fresh_models)))]
    return bad
