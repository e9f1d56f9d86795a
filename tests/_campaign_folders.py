"""Campaign and report folders for the tests, made without fitting anything (test helper): the
folder's own write sequence (:class:`symfall.campaign.folder.CampaignFolder`) with made-up
records and products, and a report-kind folder (:class:`symfall.folders.OutputFolder`)."""

from __future__ import annotations

import os
from pathlib import Path

from symfall.campaign.folder import CampaignFolder
from symfall.campaign.products import PRODUCTS
from symfall.folders import OutputFolder

#: Made-up run keys (the spec's keys of a folder's records).
KEYS = [f"{i:x}" * 64 for i in range(1, 4)]


def row(i: int) -> dict:
    """A made-up row of run ``i``: a failed one (no model), NaN and numpy values among its
    numbers, as a run's row can hold them."""
    import numpy as np

    return {"name": f"run{i}", "key": KEYS[i], "status": "failed", "error": f"why {i}",
            "omega2": float("nan"), "samples": np.int64(100 + i), "dt": np.float64(0.02)}


def products(n: int, figures: bool = True, model: bytes = b"{}\n") -> dict[str, bytes]:
    """Made-up products of ``n`` runs: the table, a model file each (``model``), a figure
    when ``figures``."""
    out = {"campaign.csv": f"rows,{n}\n".encode(), "campaign.md": b"# campaign\n",
           **{f"models/run{i}.json": model for i in range(n)}}
    if figures:
        out["figures/condition-c.png"] = b"png"
    return out


def write_sequence(out: str | os.PathLike, records: range, figures: bool = True,
                   keys=KEYS, model: bytes = b"{}\n") -> None:
    """What a campaign command writes: the records of ``records`` one by one, then the
    products (the figure only when ``figures``; each model file ``model``)."""
    with CampaignFolder(out, keys=keys) as folder:
        for i in records:
            folder.write_record(KEYS[i], row(i), None)
        folder.write_products(products(len(folder.records()), figures, model), PRODUCTS)


def campaign_folder(out: str | os.PathLike, model: bytes = b"{}\n") -> Path:
    """A whole campaign folder at ``out``: two records and their products."""
    write_sequence(out, range(2), model=model)
    return Path(out)


def report_folder(out: str | os.PathLike, model: bytes = b"{}\n") -> Path:
    """A folder of the report kind (its manifest, a report.md and models/m.json)."""
    with OutputFolder(out, kind="report") as staging:
        (staging / "report.md").write_text("# a report\n")
        (staging / "models").mkdir()
        (staging / "models" / "m.json").write_bytes(model)
    return Path(out)
