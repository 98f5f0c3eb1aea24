"""Robustness campaigns: many real flights on Dask, one results table, statistics and figures.

``gcs campaign SPEC --out DIR`` (``gcs_tools/cli.py`` parses; this package does the rest): the
SPEC (:mod:`.spec`, documented in ``docs/campaigns.md``) expands into tasks, each one flight
through a spawned SITL (:mod:`.task`), run on a ``dask.distributed`` cluster, resumably
(:mod:`.engine`); the report (:mod:`.report`) gives per observer and condition the mean, standard
deviation and bootstrap confidence interval over seeds, and Wilcoxon signed-rank comparisons of
the observers paired by seed. A SPEC's ``sequential`` key (:mod:`.sequential`) flies each cell only
as many seeds as its numbers need.
"""
from __future__ import annotations

from .engine import run_campaign
from .spec import CampaignSpec, Task, expand, load_spec

__all__ = ["run_campaign", "load_spec", "expand", "CampaignSpec", "Task"]
