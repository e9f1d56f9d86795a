"""Stage 8, after the report and the sweep: campaigns, many data files and conditions fitted in
parallel on Dask and compared in one report (docs/campaigns.md): the spec (:mod:`.spec`), one
run (:mod:`.task`, its bursts :mod:`.bursts`), the row (:mod:`.rows`), the folder
(:mod:`.folder`), the table and models (:mod:`.products`), the report (:mod:`.report`,
:mod:`.figures`), the Dask driver (:mod:`.driver`) and the notebook's :class:`Campaign`
(:mod:`.api`).
"""

from __future__ import annotations

from .api import Campaign
from .driver import CampaignResult, pending_runs, run_campaign
from .folder import CampaignFolder
from .products import read_table
from .spec import SCHEMA, CampaignSpec, Run, campaign_from_table, load_spec
from .task import run_one

__all__ = ["Campaign", "CampaignResult", "CampaignFolder", "CampaignSpec", "Run", "SCHEMA",
           "campaign_from_table", "load_spec", "pending_runs", "read_table", "run_campaign",
           "run_one"]
