"""docs/robustness.md says what the shipped campaign results say.

Each campaign the page quotes ships its results in ``docs/results/campaigns/NAME/`` (the
``results.csv`` table of every flight, and the ``summary.csv`` the report computed from it). The
statistics must follow from the table (recomputed here with the report's own code), and the
page's tables must be those statistics (``gcs_tools/campaign/page_tables.py``).
"""
import math
from pathlib import Path

import pandas as pd
import pytest

from gcs_tools.campaign.page_tables import MARKER, refresh
from gcs_tools.campaign.report import summarise
from gcs_tools.campaign.spec import load_spec

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "robustness.md"
SHIPPED = sorted(p for p in (ROOT / "docs" / "results" / "campaigns").glob("*")
                 if (p / "summary.csv").exists())


def test_the_page_quotes_every_shipped_campaign_and_its_tables_are_the_results():
    text = PAGE.read_text()
    quoted = {Path(m.group(1)).name for m in MARKER.finditer(text)}
    assert quoted == {p.name for p in SHIPPED} and len(quoted) >= 4
    assert refresh(text, ROOT) == text, \
        "docs/robustness.md's tables differ from the results: python -m " \
        "gcs_tools.campaign.page_tables docs/robustness.md"


@pytest.mark.parametrize("folder", SHIPPED, ids=lambda p: p.name)
def test_shipped_statistics_follow_from_the_shipped_table(folder):
    spec = load_spec(ROOT / "configs" / "campaigns" / f"{folder.name}.yaml")
    table = pd.read_csv(folder / "results.csv")
    shipped = pd.read_csv(folder / "summary.csv")
    again = summarise(table, spec)
    assert len(again) == len(shipped) > 0
    for (_, a), (_, b) in zip(again.iterrows(), shipped.iterrows()):
        assert (a["observer"], a["metric"], a["flights"], a["diverged"]) == \
            (b["observer"], b["metric"], b["flights"], b["diverged"])
        for column in ("mean", "std", "ci_low", "ci_high"):
            if math.isnan(b[column]):
                assert math.isnan(a[column])
            else:
                assert a[column] == pytest.approx(b[column], rel=1e-12)
