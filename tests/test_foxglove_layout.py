"""The shipped Foxglove layout (docs/foxglove/dobc-flight.json) is the one gcs_tools.foxglove_layout
builds, and everything it shows is in a flight's log."""
from __future__ import annotations

import json
import re

import pytest

pytest.importorskip("foxglove", reason="the layout is built with foxglove-sdk")

from gcs_tools import foxglove_layout  # noqa: E402
from gcs_tools.scene3d import FIGURES_SCHEMA, TOPIC_FIGURES, TOPICS  # noqa: E402


def test_shipped_layout_is_the_built_one():
    assert foxglove_layout.LAYOUT_PATH.read_text() == foxglove_layout.layout_json(), \
        "docs/foxglove/dobc-flight.json is stale: python -m gcs_tools.foxglove_layout"


def test_every_plotted_field_is_in_the_figures_schema():
    paths = foxglove_layout.plotted_paths()
    assert len(paths) == 2 * 3 + 2 * 3 + 4 + 4
    for path in paths:
        found = re.fullmatch(re.escape(TOPIC_FIGURES) + r"\.(\w+)(?:\.(\w+)|\[(\d)\])", path)
        assert found, path
        field, member, index = found.groups()
        prop = FIGURES_SCHEMA["properties"][field]
        if member is not None:
            assert member in prop["properties"], path
        else:
            assert prop["type"] == "array" and int(index) < prop["maxItems"], path


def test_the_3d_panel_shows_the_scene_topics():
    layout = json.loads(foxglove_layout.LAYOUT_PATH.read_text())
    scene = layout["content"]["items"][0]["content"]
    assert scene["panelType"] == "ThreeDee"
    assert set(scene["config"]["topics"]) <= set(TOPICS)
    assert scene["config"]["followTf"] == "body" and scene["config"]["fixedFrame"] == "world"
