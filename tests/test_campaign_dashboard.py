"""The Dask dashboard of ``gcs campaign``: served (bokeh is in the campaign extra), its address
printed first, and a page that answers there."""
from __future__ import annotations

import io
import re
import urllib.request

import pytest

distributed = pytest.importorskip("distributed")

from gcs_tools.campaign.engine import _print_dashboard  # noqa: E402


def test_dashboard_is_served_and_its_address_printed():
    pytest.importorskip("bokeh", reason="the dashboard needs bokeh (pip install -e '.[campaign]')")
    with distributed.LocalCluster(n_workers=0, processes=False,
                                  dashboard_address=":0",
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        out = io.StringIO()
        _print_dashboard(client, out)
        found = re.fullmatch(r"Dask dashboard at (http://[^ ]+:\d+/status)\n", out.getvalue())
        assert found, out.getvalue()
        with urllib.request.urlopen(found.group(1), timeout=10) as page:
            assert page.status == 200
            assert b"Dask" in page.read()

