"""``gcs analyze predict --controllers`` (issue 25): a baseline's closed loop at hover linearised
from the code that flies, as backstepping's is (``gcs_tools/frequency/linearise.py``), its
margins in the same table (``pid`` and ``indi``: ``tests/test_predict_pid_indi.py``).

The numbers asserted are those ``gcs analyze predict --controllers se3,mellinger --observers
none,cdobc`` prints (``docs/baselines.md``, "Closed loops at hover"). Mellinger's loop, updated
every 2 ms as the firmware runs it, is linearised over that period (lifted: two 1 ms steps with
the inputs held), so its responses end at 250 Hz.
"""
import subprocess
import sys
from pathlib import Path

import pytest

from gcs_tools.frequency import predict as pred

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def se3():
    return pred.predict(["none", "cdobc"], ["roll", "pitch"], controllers=["se3"])


def test_se3s_hover_margins_as_printed(se3):
    assert list(se3) == ["se3", "se3+cdobc"]
    table = pred.margins_table(se3)
    for row in ("| se3 | roll | 28.2 | -∞ | 21.9 | 4.97 | 0.380 | 3.35 / 21.5 | 2.80 | 5.4 | 12.2 |",
                "| se3+cdobc | roll | 36.6 | -10.4 | 23.2 | 5.65 | 0.384 | 3.37 / 21.7 | 2.52 | "
                "5.4 | 11.4 |"):
        assert row in table, table
    m = se3["se3"]["roll"]["margins"]
    # RotorPy's kp_att 310, kd_att 57 with the paper's 50 ms rotor lag: a 5 Hz crossover
    # with 22 deg of phase, a quarter of backstepping's delay margin
    assert m["phase_deg"] == pytest.approx(21.9, abs=0.05)
    assert m["crossover_hz"] == pytest.approx(4.97, abs=0.005)
    assert se3["se3"]["roll"]["spectral_radius"] < 1.0
    # no integral: a constant torque leaves an offset (45.8 dB rad/(N m)); CDOBC removes it
    b = se3["se3"]["roll"]["bandwidths"]
    assert b["d_to_angle_dc_db"] == pytest.approx(45.8, abs=0.05)
    assert se3["se3+cdobc"]["roll"]["bandwidths"]["d_to_angle_dc_db"] == float("-inf")


def test_backsteppings_rows_keep_their_names_and_numbers(se3):
    both = pred.predict(["cdobc"], ["roll"], controllers=["backstepping", "se3"])
    assert list(both) == ["cdobc", "se3+cdobc"]
    assert both["cdobc"]["roll"]["margins"] == pred.predict(["cdobc"], ["roll"])["cdobc"]["roll"][
        "margins"]
    assert both["se3+cdobc"]["roll"]["margins"] == se3["se3+cdobc"]["roll"]["margins"]


@pytest.fixture(scope="module")
def mellinger():
    return pred.predict(["none", "cdobc"], ["roll", "yaw"], controllers=["mellinger"])


def test_mellingers_hover_margins_as_printed(mellinger):
    table = pred.margins_table(mellinger)
    for row in ("| mellinger | roll | 23.2 | -∞ | 44.1 | 13.80 | 0.799 | 7.35 / 43.6 | 1.38 | "
                "16.4 | 8.9 |",
                "| mellinger | yaw | 25.7 | -63.6 | 17.2 | 3.22 | 0.302 | 2.64 / 17.2 | 3.43 | "
                "3.3 | 14.8 |",
                "| mellinger+cdobc | roll | 21.9 | -21.1 | 40.4 | 15.18 | 0.705 | 6.39 / 38.8 | "
                "1.46 | 16.8 | 7.4 |"):
        assert row in table, table
    roll = mellinger["mellinger"]["roll"]
    assert roll["loop"]["freq_hz"][-1] <= 250.0            # the lifted loop's Nyquist
    assert roll["spectral_radius"] == pytest.approx(0.9999833, abs=1e-6)   # test_baselines'
    # no roll integral (ki_m_xy = 0): an offset of 29.4 dB rad/(N m); the yaw integral none
    assert roll["bandwidths"]["d_to_angle_dc_db"] == pytest.approx(29.4, abs=0.05)
    assert mellinger["mellinger"]["yaw"]["bandwidths"]["d_to_angle_dc_db"] == float("-inf")
    with pytest.raises(ValueError, match="sampled every 2 ms: frequencies must lie in"):
        pred.predict(["none"], ["roll"], freqs_hz=[1.0, 300.0], controllers=["mellinger"])


def test_the_cli_refuses_an_unknown_controller_in_one_line_before_linearising_anything():
    run = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "analyze", "predict",
                          "--controllers", "se3,lqr", "--observers", "none"],
                         capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert run.returncode == 1 and run.stdout == ""
    assert run.stderr.startswith("gcs: unknown controller 'lqr'; one of backstepping, se3, "
                                 "mellinger, pid, indi or all"), run.stderr
    assert run.stderr.count("\n") == 1
