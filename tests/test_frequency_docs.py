"""docs/frequency.md's predicted margins and bandwidths are what the documented command prints.

The page says every number in its predicted tables comes from
``gcs analyze predict --observers all --axis all``; this runs that command (a real process) and
checks the page's tables are its output today, row for row.
"""
import subprocess
import sys

from sitl import ROOT

BEGIN = "<!-- predicted tables: `gcs analyze predict --observers all --axis all` prints them -->"
END = "<!-- end of the predicted tables -->"


def _rows(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if line.strip().startswith("|")]


def test_the_pages_predicted_tables_are_what_the_command_prints_today():
    page = (ROOT / "docs" / "frequency.md").read_text()
    assert BEGIN in page and END in page
    documented = _rows(page.split(BEGIN, 1)[1].split(END, 1)[0])
    run = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "analyze", "predict",
                          "--observers", "all", "--axis", "all"], capture_output=True, text=True,
                         timeout=300, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    printed = _rows(run.stdout)
    assert len(printed) == 2 * (2 + 18)          # two tables, header rows + 6 observers x 3 axes
    assert documented == printed
