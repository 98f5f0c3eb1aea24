"""The error-state EKF of Mueller et al. on the paper's spiral (autopilot/estimation/ekf.py).

Truth: the plant flying the 140 s spiral of eqs (27) to (29) after 2 s at rest; sensors: the
MPU-9250's noise, a constant gyro bias of (1.5, -2, 0.8) deg/s, mocap at 100 Hz with 1 cm of
noise, 12 ms late (``estimation_flight.py``). Errors are taken over the flight (after the rest).
"""
import math

import numpy as np
import pytest
from estimation_flight import (
    ACCEL_SIGMA_M_S2,
    DT,
    GYRO_BIAS_RAD_S,
    GYRO_SIGMA_RAD_S,
    REST_S,
    attitude_errors_rad,
    fly_estimator,
    rms,
    sensors,
    spiral_truth,
    tilt_errors_rad,
    yaw_errors_rad,
)
from scipy import stats

from autopilot.estimation import config as est_config
from autopilot.estimation import create
from dobc_sitl_shared.config import load_vehicle


@pytest.fixture(scope="module")
def truth():
    return spiral_truth()


@pytest.fixture(scope="module")
def stream(truth):
    return sensors(truth, seed=0)


@pytest.fixture(scope="module")
def nominal(truth, stream):
    return fly_estimator("ekf", truth, stream)


def _flight_nis(run):
    nis, t = np.asarray(run.nis), np.asarray(run.nis_t)
    return nis[t >= REST_S]


def test_it_tracks_the_spiral(truth, nominal):
    f = truth.flight
    att = attitude_errors_rad(truth.euler[f], nominal.euler[f])
    tilt = tilt_errors_rad(truth.euler[f], nominal.euler[f])
    yaw = yaw_errors_rad(truth.euler[f], nominal.euler[f])
    pos = rms(truth.pos[f] - nominal.pos[f])
    vel = rms(truth.vel[f] - nominal.vel[f])
    rates = rms(truth.rates[f] - nominal.rates[f])
    print(f"ekf on the spiral: attitude RMS {math.degrees(rms(att)):.3f} deg (max "
          f"{math.degrees(att.max()):.2f}), tilt {math.degrees(rms(tilt)):.3f}, yaw "
          f"{math.degrees(rms(yaw)):.3f}; position RMS {1000 * pos:.2f} mm; velocity RMS "
          f"{100 * vel:.2f} cm/s; rates RMS {math.degrees(rates):.3f} deg/s")
    assert math.degrees(rms(att)) < 0.3 and math.degrees(att.max()) < 1.0
    assert pos < 0.01 and vel < 0.04
    assert math.degrees(rates) < 0.5          # the 80 Hz low-pass's lag and the gyro's noise
    assert nominal.diverged is None
    assert nominal.estimator.rejected == {"position measured before the estimator started": 1}


def test_the_gyro_bias_is_calibrated_at_rest_within_four_sigma(nominal):
    bound = 4.0 * GYRO_SIGMA_RAD_S / math.sqrt(1024)       # 0.028 deg/s
    error = [abs(b - t) for b, t in zip(nominal.estimator.gyro_bias_rad_s, GYRO_BIAS_RAD_S)]
    report = nominal.estimator.report()
    print(f"residual bias after calibration {[round(math.degrees(e), 4) for e in error]} deg/s "
          f"(bound {math.degrees(bound):.3f}); calibrated at {report['gyro_calibrated_t_s']} s")
    assert max(error) < bound
    assert report["gyro_calibrated_t_s"] < REST_S


def test_the_position_innovations_are_chi_square_consistent(nominal):
    # Bar-Shalom, Li and Kirubarajan (2001), sec. 5.4.2: the NIS of a consistent filter is
    # chi-square with 3 dof; its mean over a window of K updates lies within the two-sided 95 %
    # interval of chi2(3 K) / K in 95 % of the windows. The Crazyflie's process noise is
    # larger than the simulated IMU's, so the filter is slightly conservative (mean below 3):
    # over the whole flight's 14 000 updates that shows (the flight-long test is printed).
    nis = _flight_nis(nominal)
    k = 100
    windows = nis[:len(nis) // k * k].reshape(-1, k).mean(axis=1)
    low, high = stats.chi2.ppf([0.025, 0.975], 3 * k) / k
    inside = np.mean((windows >= low) & (windows <= high))
    whole = stats.chi2.cdf(nis.sum(), 3 * len(nis))
    ks = stats.kstest(nis, stats.chi2(3).cdf)
    print(f"NIS over {len(nis)} updates: mean {nis.mean():.3f} (3 expected); {100 * inside:.1f} % "
          f"of {len(windows)} 1 s windows inside [{low:.2f}, {high:.2f}]; whole-flight "
          f"chi-square cdf {whole:.4f}; KS against chi2(3): D {ks.statistic:.4f}, "
          f"p {ks.pvalue:.3g}")
    assert inside >= 0.90
    assert nis.mean() == pytest.approx(3.0, rel=0.05)


def test_process_noise_matched_to_the_imu_raises_the_nis_towards_and_past_three(truth, stream,
                                                                                nominal):
    # The per-sample noises of the simulated IMU instead of the Crazyflie's figures: less
    # process noise, so a larger NIS; above 3 by what the noise figures leave out (the
    # low-passes' lag, the delayed update's approximations).
    config = est_config.load()
    config["ekf"] = dict(config["ekf"], proc_acc_xy=ACCEL_SIGMA_M_S2, proc_acc_z=ACCEL_SIGMA_M_S2,
                         proc_att_rad_s=GYRO_SIGMA_RAD_S)
    matched = fly_estimator("ekf", truth, stream, config=config)
    cf, mine = _flight_nis(nominal).mean(), _flight_nis(matched).mean()
    print(f"NIS mean: Crazyflie noise figures {cf:.3f}, matched to the IMU {mine:.3f}")
    assert cf < mine < 3.3
    assert matched.diverged is None


def test_comparing_late_mocap_with_the_past_estimate_keeps_the_position_within_its_noise(
        truth, stream, nominal):
    late_as_now = sensors(truth, seed=0)
    late_as_now.mocap_t_measured = late_as_now.mocap_t_arrival.copy()    # as the firmware does
    ignored = fly_estimator("ekf", truth, late_as_now)
    f = truth.flight
    kept, lost = rms(truth.pos[f] - nominal.pos[f]), rms(truth.pos[f] - ignored.pos[f])
    print(f"position RMS with the 12 ms latency handled {1000 * kept:.1f} mm, ignored "
          f"{1000 * lost:.1f} mm")
    assert lost > 5.0 * kept


def test_a_one_metre_jump_of_the_mocap_is_reported_at_once(truth):
    jumped = sensors(truth, seed=0, mocap_offset_from_s=60.0, mocap_offset_m=(1.0, 0.0, 0.0))
    run = fly_estimator("ekf", truth, jumped, until_s=61.0)
    print(f"diverged at {run.diverged_t} s: {run.diverged}")
    assert run.diverged_t is not None and 60.0 < run.diverged_t < 60.05
    assert run.diverged.startswith("ekf: position innovations inconsistent: NIS ")


def test_a_gyro_bias_jump_after_calibration_is_reported_within_a_second(truth):
    jump = math.radians(10.0)
    drifted = sensors(truth, seed=0, gyro_bias_jump_from_s=60.0, gyro_bias_jump_rad_s=(jump, 0, 0))
    run = fly_estimator("ekf", truth, drifted, until_s=63.0)
    print(f"10 deg/s roll-rate bias from 60 s: diverged at {run.diverged_t} s: {run.diverged}")
    assert run.diverged_t is not None and 60.0 < run.diverged_t < 61.0
    assert "position innovations inconsistent" in run.diverged


def test_the_mocap_attitude_when_sent_makes_the_attitude_better(truth, stream, nominal):
    with_att = fly_estimator("ekf", truth, stream, with_attitude=True)
    f = truth.flight
    a0 = math.degrees(rms(attitude_errors_rad(truth.euler[f], nominal.euler[f])))
    a1 = math.degrees(rms(attitude_errors_rad(truth.euler[f], with_att.euler[f])))
    print(f"attitude RMS without the mocap attitude {a0:.3f} deg, with {a1:.3f} deg")
    assert a1 < 0.75 * a0
    assert with_att.estimator.monitors["attitude"].count > 10_000 and with_att.diverged is None


def test_the_barometer_when_enabled_is_fused_without_harm(truth, stream, nominal):
    config = est_config.load()
    config["ekf"] = dict(config["ekf"], use_baro=True)
    rng = np.random.default_rng(9)
    noise = rng.normal(0.0, 0.1, len(truth.t))
    every = int(round(0.04 / DT))                  # 25 Hz

    def baro(k):
        return 488.0 + truth.pos[k, 2] + noise[k] if k % every == 0 else None

    run = fly_estimator("ekf", truth, stream, config=config, baro=baro)
    f = truth.flight
    z0, z1 = rms(truth.pos[f, 2] - nominal.pos[f, 2]), rms(truth.pos[f, 2] - run.pos[f, 2])
    print(f"altitude RMS without the barometer {1000 * z0:.2f} mm, with {1000 * z1:.2f} mm")
    assert run.estimator.monitors["baro"].count > 3000
    assert z1 < 1.1 * z0 and run.diverged is None


def test_the_accelerometers_turn_on_bias_is_taken_out_at_rest(truth):
    # The MPU-9250's zero-g tolerance, +-60 mg on x and y and +-80 mg on z, at its extremes. With
    # a mocap attitude at rest the bias is measured; without, only the scale is (as the
    # Crazyflie does), and the horizontal bias tilts the attitude estimate by its own angle.
    bias = (0.06 * 9.80665, -0.06 * 9.80665, 0.08 * 9.80665)
    biased = sensors(truth, seed=0, accel_bias_m_s2=bias)
    f = truth.flight
    blind = fly_estimator("ekf", truth, biased)
    seen = fly_estimator("ekf", truth, biased, with_attitude=True)
    angle = math.degrees(math.atan2(math.hypot(bias[0], bias[1]), 9.8 + bias[2]))
    tilt_blind = math.degrees(rms(tilt_errors_rad(truth.euler[f], blind.euler[f])))
    tilt_seen = math.degrees(rms(tilt_errors_rad(truth.euler[f], seen.euler[f])))
    print(f"accelerometer bias {[round(b, 3) for b in bias]} m/s^2: tilt RMS {tilt_blind:.2f} deg "
          f"without the mocap attitude (the bias's angle {angle:.2f}), {tilt_seen:.3f} with it; "
          f"bias measured {[round(b, 3) for b in seen.estimator.accel_bias_m_s2]}; position RMS "
          f"{1000 * rms(truth.pos[f] - blind.pos[f]):.1f} / "
          f"{1000 * rms(truth.pos[f] - seen.pos[f]):.1f} mm")
    assert blind.diverged is None and seen.diverged is None
    assert tilt_blind == pytest.approx(angle, rel=0.15)
    assert tilt_seen < 0.2
    assert seen.estimator.accel_bias_m_s2 == pytest.approx(bias, abs=0.05)
    assert rms(truth.pos[f] - blind.pos[f]) < 0.01 and rms(truth.pos[f] - seen.pos[f]) < 0.01


def test_the_covariance_left_for_after_the_answer_gives_the_same_filter_to_the_bit(truth, stream):
    """The daemon calls ``finish_step`` once its answer has gone, and the covariance work of the
    step's prediction and updates runs there (ekf.py, "When the covariance is computed"); a
    caller that never calls it gets that work done before the next update. Both are the same
    operations in the same order: every output and the final covariance are equal, not close,
    over 20 s of the spiral with the mocap attitude (two updates a sample)."""
    config, g = est_config.load(), load_vehicle().g
    eager, lazy = create("ekf", config, g), create("ekf", config, g)
    arrivals, measured = stream.mocap_t_arrival, stream.mocap_t_measured
    j = updates = 0
    for k in range(int(round((REST_S + 20.0) / DT))):
        t = k * DT
        while j < len(arrivals) and arrivals[j] <= t + 1e-9:
            for est in (eager, lazy):
                est.position(measured[j], stream.mocap_pos_ned[j], stream.mocap_q_ned_frd[j])
            updates += 1
            j += 1
        for est in (eager, lazy):
            est.imu(t, stream.gyro_frd[k], stream.accel_frd[k])
        assert tuple(eager.state(t)) == tuple(lazy.state(t)), k
        assert len(eager._pending) <= 2    # an update's and a prediction's at most
        eager.finish_step()
    assert updates > 2000
    assert np.array_equal(eager.covariance, lazy.covariance)
    assert eager.monitors["attitude"].count == lazy.monitors["attitude"].count > 2000
    assert eager.monitors["position"].window_sum == lazy.monitors["position"].window_sum


def test_the_estimate_stamped_with_the_step_time_is_the_state_s_floats(truth, stream):
    """The daemon flies each step on ``state_stamped(t_s, stamp)`` (the C twin builds it in one
    go, ekf.py ``_state_stamped_c``): the very floats of ``state(t_s)`` with the stamp replaced
    (repr: signed zeros too), before the filter starts and in flight, over 3 s of the spiral."""
    config, g = est_config.load(), load_vehicle().g
    est = create("ekf", config, g)
    arrivals, measured = stream.mocap_t_arrival, stream.mocap_t_measured
    j = started = 0
    for k in range(int(round((REST_S + 3.0) / DT))):
        t = k * DT
        while j < len(arrivals) and arrivals[j] <= t + 1e-9:
            est.position(measured[j], stream.mocap_pos_ned[j], stream.mocap_q_ned_frd[j])
            j += 1
        est.imu(t, stream.gyro_frd[k], stream.accel_frd[k])
        stamp = k * 1e-3 + 7.0
        got = est.state_stamped(t, stamp)
        assert repr(tuple(got)) == repr((stamp, *est.state(t)[1:])), k
        assert type(got) is type(est.state(t))
        started += est._started
        est.finish_step()
    assert started > 2000 and est.state_stamped.__name__ == (
        "_state_stamped_c" if est.compiled else "state_stamped")


@pytest.mark.parametrize("key", ["ekf.flow_std_rad", "ekf.tof_std_a_m", "ekf.position_std_m",
                                 "ekf.predict_hz"])
def test_a_zero_noise_figure_or_rate_is_refused_when_the_filter_is_built(key):
    """A measurement noise of zero would make an update's covariance singular in flight (the
    daemon would raise from np.linalg.inv); it is refused when the EKF is built, naming the
    file and the key, as a missing key is."""
    from autopilot.estimation.ekf import Ekf
    from dobc_sitl_shared.config import ConfigError
    config = est_config.load()
    section, name = key.split(".")
    config[section] = dict(config[section], **{name: 0.0})
    with pytest.raises(ConfigError) as err:
        Ekf(config, 9.81)
    assert err.value.key == key and "must be above 0, got 0.0" in str(err.value)
    assert err.value.path.endswith("estimation.yaml")
    Ekf(est_config.load(), 9.81)                        # the shipped figures are all positive
