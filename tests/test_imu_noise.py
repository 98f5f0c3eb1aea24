"""The imu rung's rotor-noise prediction (``gcs_tools/frequency/imu_noise.py``) against flights.

Two observers fly a short hover on the imu rung with the EKF (``configs/scenarios/hover-imu.yaml``
with a 6 s hold, seed 0; the product's own path, ``fly_once``), and the rotor commands'
high-frequency RMS over the hold agrees with the prediction from the sensors' noise within 10 %.
CDOBC's comes from the gyro; OEBDOBC's, eight times larger, from the motion capture's attitude
noise, which the prediction must carry to agree. UDEBC's linearised loop does not settle on this
rung (without noise, a kick sends it into a limit cycle), and the prediction says so rather than
give a number.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from scipy import signal as sps

from dobc_sitl_shared.config import configs_dir
from gcs_tools.frequency import imu_noise
from gcs_tools.run_flight import fly_once

HOLD_S = 6.0


def _short_hover(tmp_path, hold_s=HOLD_S, sensing="imu"):
    scenario = yaml.safe_load((configs_dir() / "scenarios" / "hover-imu.yaml").read_text())
    scenario["reference"]["waypoints"][0]["hold_s"] = hold_s
    scenario["duration_s"] = hold_s + 10.0
    scenario["sensing"] = sensing
    if sensing == "paper":
        scenario["estimator"] = "paper"
    path = tmp_path / f"hover-{sensing}-short.yaml"
    path.write_text(yaml.safe_dump(scenario))
    return path


def test_predicted_rotor_noise_matches_hover_flights(tmp_path):
    scenario = _short_hover(tmp_path)
    logs = []
    for observer in ("cdobc", "oebdobc"):
        logs.append(tmp_path / f"{observer}.mcap")
        metrics = fly_once(str(scenario), observer, 0, "max", str(logs[-1]), quiet=True)
        assert metrics["completed"], metrics.get("reason")
    measured = imu_noise.flown_from_logs(logs)
    assert sorted(measured) == ["cdobc", "oebdobc"]
    flown = {observer: rms for observer, (rms, _) in measured.items()}
    for _, (t0, t1) in measured.values():
        assert t1 - t0 > HOLD_S - 2.0                  # the hold less its settling second
    predicted = {observer: imu_noise.predict_rotor_hf(observer) for observer in flown}
    print(imu_noise.rotor_hf_table(predicted, flown))
    for observer, rms in flown.items():
        assert predicted[observer]["total"] == pytest.approx(rms, rel=0.10), observer
    cdobc, oebdobc = predicted["cdobc"]["inputs"], predicted["oebdobc"]["inputs"]
    assert cdobc["gyro"] > 2.0 * cdobc["mocap_attitude"]          # CDOBC: the gyro's
    assert oebdobc["mocap_attitude"] > 5.0 * oebdobc["gyro"]      # OEBDOBC: the mocap attitude's
    assert flown["oebdobc"] > 5.0 * flown["cdobc"]


def test_a_paper_rung_log_is_refused_with_the_reason(tmp_path):
    """The prediction is of the imu rung: a hover flown on the paper rung has no estimate in its
    log, and is refused naming the file and the scenario to fly instead of compared."""
    log = tmp_path / "paper.mcap"
    metrics = fly_once(str(_short_hover(tmp_path, hold_s=1.0, sensing="paper")), "cdobc", 0, "max",
                       str(log), quiet=True)
    assert metrics["completed"], metrics.get("reason")
    with pytest.raises(ValueError, match=r"paper\.mcap: no estimate in the log .* fly "
                                         r"configs/scenarios/hover-imu\.yaml"):
        imu_noise.flown_from_logs([log])


def _hf_after_a_kick(observer: str) -> float:
    """The noiseless loop kicked by one 1e-6 rad/s gyro sample: the rotor HF over its 2nd to
    4th second (the metric's 100 Hz samples and high-pass)."""
    loop = imu_noise.ImuHoverLoop(observer)
    commands = loop.run(4000, ("gyro", 0, (1e-6, 0.0, 0.0)))[2000::loop.log_every]
    sos = sps.butter(4, 5.0, btype="highpass", fs=100.0, output="sos")
    return float(np.sqrt(np.mean(sps.sosfiltfilt(sos, commands, axis=0) ** 2)))


def test_udebc_loop_does_not_settle_on_the_imu_rung():
    result = imu_noise.predict_rotor_hf("udebc")
    assert result["total"] is None
    assert "has not decayed" in result["unsettled"]
    # Without noise UDEBC leaves hover for a limit cycle (79 rad/s); CDOBC's kick dies out.
    assert _hf_after_a_kick("udebc") > 20.0
    assert _hf_after_a_kick("cdobc") < 1e-3


def test_variance_sum_is_what_the_metric_measures_of_white_noise():
    """A loop that passes each noise sample straight to the next logged command: the predicted
    RMS is that of white noise sampled at 100 Hz through the metric's zero-phase high-pass."""
    period, log_every, steps, sigma = 10, 10, 400, 0.7
    h = np.zeros((3, period, steps, 4))
    for r in range(period):
        h[0, r, -(-r // log_every) * log_every] = 1.0      # one axis, every phase
    predicted = imu_noise.rotor_hf_rms(h, sigma, log_every)
    # Ten samples of variance sigma^2 reach each logged command: white of variance 10 sigma^2.
    rng = np.random.default_rng(1)
    noise = rng.standard_normal(400_000) * sigma * math.sqrt(period)
    sos = sps.butter(4, 5.0, btype="highpass", fs=100.0, output="sos")
    measured = float(np.sqrt(np.mean(sps.sosfiltfilt(sos, noise) ** 2)))
    assert predicted == pytest.approx(measured, rel=0.01)


def test_the_high_pass_weight_is_taken_at_the_fft_bins():
    """The sum weighs each FFT bin k (k fs / nfft) with the zero-phase filter's |H|^4 at that
    same frequency: for one logged impulse, exactly the filter's energy on the FFT's grid."""
    nfft, log_every = 8192, 10
    h = np.zeros((3, 1, 400, 4))
    h[0, 0, 0] = 1.0
    predicted = imu_noise.rotor_hf_rms(h, 1.0, log_every, nfft=nfft)
    sos = sps.butter(4, 5.0, btype="highpass", fs=100.0, output="sos")
    _, resp = sps.sosfreqz(sos, worN=nfft, whole=True)      # the bins 2 pi k / nfft exactly
    assert predicted == pytest.approx(math.sqrt(np.sum(np.abs(resp) ** 4) / nfft * log_every),
                                      rel=1e-9)
