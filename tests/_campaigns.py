"""Campaign specs for the tests (test helper): the example's series with small settings."""

from __future__ import annotations

#: The settings that keep a run short (the defaults are the report's: 10⁵ steps, 8 burst runs).
SMALL = {"steps": 20_000, "burst_steps": 5_000, "burst_runs": 2, "replicates": 20, "seed": 7}


def spec_text(files: list[str], settings: dict | None = None, extra: str = "") -> str:
    """A spec over ``files`` (their conditions from the names ballXmm-YmM.csv) and settings."""
    lines = ['title = "test campaign"', "[defaults]", 'fluid = "CPyCl"']
    lines += [f"{k} = {v!r}" for k, v in {**SMALL, **(settings or {})}.items()]
    for f in files:
        ball, conc = f.removesuffix(".csv").replace("ball", "").split("mm-")
        lines += ["", "[[run]]", f'data = "{f}"', f"ball_mm = {float(ball)}",
                  f"concentration_mM = {int(conc.removesuffix('mM'))}"]
    return "\n".join(lines) + "\n" + extra
