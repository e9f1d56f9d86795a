r"""``symfall.Campaign``: a campaign in a notebook, from a spec or a table of files and conditions.

>>> camp = symfall.Campaign("campaign.toml")                     # doctest: +SKIP
>>> table = camp.run("results", workers=2)                       # a pandas DataFrame
>>> camp = symfall.Campaign(df, base="drops/", defaults={"fps": 50, "position_col": "y"})
>>> camp.run("results").plot.scatter("concentration_mM", "omega2")   # doctest: +SKIP

``run`` does what ``symfall campaign SPEC -o DIR`` does (:func:`symfall.campaign.driver.run_campaign`:
resumable, each row written once) and returns the table (one row a run, the columns of
docs/campaigns.md) as a DataFrame; the progress line is drawn in the notebook's cell.
"""

from __future__ import annotations

import os
from typing import Any, Mapping

from ..errors import SymfallError
from .spec import CampaignSpec, campaign_from_table, load_spec

__all__ = ["Campaign"]


class Campaign:
    """A campaign: many data files with their conditions, fitted and compared.

    Parameters
    ----------
    source : path, pandas.DataFrame or list of mappings
        A spec (TOML, docs/campaigns.md), or a table of runs: a ``data`` column (file paths,
        relative to ``base``), reading options and settings by their names (``position_col``,
        ``fps``, ``scale``, ``family``, …), the conditions as further columns.
    base : path, optional
        Where a table's data paths are relative to (default the current directory).
    defaults : mapping, optional
        What every run of a table shares (a spec's ``[defaults]``).
    title : str, optional
        The report's title (default the spec's ``title``, else its name, else "campaign").

    Attributes
    ----------
    spec : CampaignSpec
        The runs, checked (a bad spec or table raises :class:`~symfall.errors.SymfallError`).
    result_ : CampaignResult
        What the last :meth:`run` did (after it).
    """

    def __init__(self, source, base: str | os.PathLike | None = None,
                 defaults: Mapping[str, Any] | None = None, title: str | None = None):
        if isinstance(source, (str, os.PathLike)):
            if base is not None or defaults is not None:
                raise SymfallError("base and defaults apply to a table of runs; a spec file "
                                   "has its own [defaults] and is relative to itself")
            self.spec = load_spec(source)
            if title is not None:
                self.spec = CampaignSpec(self.spec.source, self.spec.runs, title)
        else:
            self.spec = campaign_from_table(source, base or ".", defaults, title or "campaign")

    def __repr__(self) -> str:
        return f"Campaign({self.spec.title!r}, {len(self.spec.runs)} runs)"

    @property
    def runs(self) -> list[dict]:
        """Each run's name, data file, conditions and key (a list of dicts)."""
        return [{"name": r.name, "data": r.data, **dict(r.conditions), "key": r.key}
                for r in self.spec.runs]

    def run(self, output: str | os.PathLike, *, workers: int | None = None,
            scheduler: str | None = None, client=None, progress: bool | Any = True):
        """Run the campaign into the folder ``output`` (done runs are kept, not redone) and
        return its table as a pandas DataFrame (``campaign.parquet``: one row a run, in the
        spec's order)."""
        from .driver import run_campaign
        from .products import read_table

        self.result_ = run_campaign(self.spec, output, client=client, scheduler=scheduler,
                                    workers=workers, progress=progress)
        return read_table(output)
