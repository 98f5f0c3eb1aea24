"""The campaign tables a documentation page quotes, refreshed from the campaigns' shipped results.

A page (``docs/robustness.md``) marks each table it quotes::

    <!-- campaign table: docs/results/campaigns/delay rms_attitude_error_deg.roll loop_delay_steps -->
    | loop_delay_steps | none | cdobc | ... |
    <!-- end of campaign table -->

naming the campaign's folder (relative to the repository), the metric and the row columns
(comma-separated). :func:`refresh` rewrites every such table from the folder's ``summary.csv``
with :func:`report.side_by_side`, so the page says exactly what the results say;
``tests/test_robustness_docs.py`` checks it does. To refresh a page after a campaign::

    python -m gcs_tools.campaign.page_tables docs/robustness.md
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

from .report import side_by_side

__all__ = ["refresh", "MARKER", "END"]

MARKER = re.compile(r"<!-- campaign table: (\S+) (\S+) (\S+) -->\n")
END = "<!-- end of campaign table -->"


def refresh(text: str, root: Path) -> str:
    """``text`` with every marked table rewritten from ``root / folder / summary.csv``.

    Raises
    ------
    ValueError
        A marker without its end line, or a folder without ``summary.csv``.
    """
    import pandas as pd
    out, pos = [], 0
    for match in MARKER.finditer(text):
        end = text.find(END, match.end())
        if end < 0:
            raise ValueError(f"campaign table for {match.group(1)} has no '{END}' line")
        folder, metric, rows = match.groups()
        summary_csv = root / folder / "summary.csv"
        if not summary_csv.exists():
            raise ValueError(f"{summary_csv} not found: run the campaign and copy its results there")
        table = side_by_side(pd.read_csv(summary_csv), metric, rows.split(","))
        out += [text[pos:match.end()], table, "\n"]
        pos = end
    out.append(text[pos:])
    return "".join(out)


def main(argv=None) -> int:
    """Refresh the pages named on the command line in place."""
    args = sys.argv[1:] if argv is None else argv
    if not args:
        print("usage: python -m gcs_tools.campaign.page_tables PAGE.md [PAGE.md ...]",
              file=sys.stderr)
        return 2
    root = Path(__file__).resolve().parents[2]
    for page in args:
        path = Path(page)
        path.write_text(refresh(path.read_text(), root))
    return 0


if __name__ == "__main__":
    sys.exit(main())
