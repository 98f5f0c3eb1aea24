"""The estimator interface, and the IMU front end that every IMU-driven estimator shares.

An estimator turns what arrives from the simulator into the :class:`~autopilot.core_types.
MeasuredState` that the position loop, backstepping and every observer consume. It is a pure
object: the daemon calls it, it opens no socket and reads no clock (every time is simulation
time, from the messages). Per 1 ms lockstep step the daemon calls

    est.imu(t_s, gyro_frd, accel_frd)          # HIL_SENSOR: body FRD, rad/s and m/s^2
    est.position(t_measured_s, pos_ned_m, q)   # ODOMETRY, when one arrived (100 Hz)
    est.baro(t_s, alt_m)                       # HIL_SENSOR's pressure_alt, when updated (25 Hz)
    est.flow(t_s, dt_s, fx, fy, quality)       # HIL_OPTICAL_FLOW, the Flow deck (100 Hz)
    est.distance(t_s, d_m, min_m, max_m)       # DISTANCE_SENSOR downward, the Flow deck (40 Hz)
    state = est.state(t_s)                     # what the controllers get this step

(``paper`` takes ``est.hil_state(measured_state)`` instead, today's HIL_STATE_QUATERNION
decode). Inputs arrive in MAVLink's frames (NED world, FRD body) and are converted here, once,
with ``dobc_sitl_shared/frames.py``; inside, everything is the paper's frames (ENU world, FLU
body), like the output.

Every input is checked before use: a NaN or infinite field, a gyro or accelerometer reading
beyond the sensor's full scale, an IMU time that does not advance, a position measured after
the newest IMU time, older than ``mocap.max_age_s`` or before the filter started, an attitude
that is not a unit quaternion, a barometric altitude outside the sensor's range, a flow with
quality 0 or a non-positive integration time, a distance outside the sensor's own valid range
(or any of them measured outside the times a position may be): each is
refused and counted in :attr:`Estimator.rejected` by reason, and the estimate carries on from
what it had (the IMU's filters and the prediction skip the sample, the next prediction spans
the gap with the samples it has; the output extrapolates). A refused IMU sample still advances
the clock that positions are checked against.

The IMU front end (:class:`ImuEstimator`), as the Crazyflie's sensor task does it (NOTES,
"Crazyflie sensors and estimators"): FRD -> FLU; the raw sample into the gyro bias calibration
(``gyro_bias.py``); each axis through a 2-pole low-pass (gyro 80 Hz, accelerometer 30 Hz,
``lpf2p.py``); the frozen bias subtracted from the filtered gyro (the filter is linear with unit
DC gain, so filtering first and subtracting after is the same once settled, and the freeze
causes no jump). The filtered, bias-corrected gyro is the rate every controller uses
(``MeasuredState.rates_rad_s``). Until the bias is found the filter is not started (its output
is the latest mocap position, level, at the initial yaw) and :attr:`Estimator.prearm_reason`
says why arming must wait. At the freeze the accelerometer is calibrated from the same window
at rest: when a mocap attitude has come, its bias (the mean specific force minus gravity seen
in that attitude: the MPU-9250's zero-g output is off by up to 60 mg, 80 mg on z); otherwise
the Crazyflie's scale (g over the mean's magnitude), which cannot tell a horizontal bias from a
tilt. The filter then starts at the latest mocap position, in the mocap attitude if one has
come, else tilted as the window's mean specific force says, at ``initial_yaw_rad``.

Adding an estimator: one module ``autopilot/estimation/<name>.py`` with a subclass whose
``name`` is ``<name>``, the name in ``dobc_sitl_shared/estimators.py`` (its index there is its
``EST_TYPE`` value) and its numbers in ``configs/estimation.yaml``; ``registry.py`` finds it.
"""
from __future__ import annotations

import math
from typing import ClassVar

from dobc_sitl_shared import frames

from ..core_types import MeasuredState
from .config import value
from .gyro_bias import GyroBiasCalibration
from .lpf2p import LowPass2p
from .rotations import rotation_matrix, tilt_quat

__all__ = ["Estimator", "ImuEstimator"]

_V3 = (0.0, 0.0, 0.0)
_BARO_RANGE_M = (-2000.0, 11000.0)   # LPS25H's 260 to 1260 hPa in the standard atmosphere
_isfinite = math.isfinite
_HALF_US = 0.5e-6


class Estimator:
    """What every estimator offers the daemon; the inputs it does not use are accepted and
    ignored.

    Parameters
    ----------
    config : dict
        ``autopilot.estimation.config.load()``.
    g : float
        Gravity, m/s^2 (the vehicle's, ``VehicleParams.g``).

    Attributes
    ----------
    rejected : dict of str to int
        Inputs refused, counted by reason.
    """

    name: ClassVar[str] = ""
    sensor_twin = None
    """A compiled imu-rung step input, ``(fields, epoch_us, stamp_s) -> MeasuredState or None``:
    ``autopilot.services.hil.sensor_step`` of this estimator in one C call, or None when a
    sample is the Python's (nothing changed then); None here (the compiled EKF sets one)."""

    def __init__(self, config: dict, g: float):
        self.config = config
        self.g = g
        self.rejected: dict[str, int] = {}
        self._diverged: str | None = None

    # ------------------------------------------------------------------ inputs
    def hil_state(self, state: MeasuredState) -> None:
        """The simulator's own state (HIL_STATE_QUATERNION, decoded): used by ``paper`` only."""

    def imu(self, t_s: float, gyro_frd, accel_frd) -> bool:
        """One IMU sample: rates (rad/s) and specific force (m/s^2), body FRD, at ``t_s`` (s).
        Returns whether it was used."""
        return False

    def position(self, t_measured_s: float, pos_ned_m, q_ned_frd=None) -> bool:
        """A position (NED, m) measured at ``t_measured_s`` (s), and optionally the attitude
        quaternion (FRD body in NED). Returns whether it was used."""
        return False

    def baro(self, t_s: float, alt_m: float) -> bool:
        """A barometric altitude (m, up) at ``t_s``. Returns whether it was used."""
        return False

    def flow(self, t_s: float, dt_s: float, flow_x_rad: float, flow_y_rad: float,
             quality: int) -> bool:
        """An optical flow sample (HIL_OPTICAL_FLOW): the flow about the sensor's x and y
        (body FRD, rad, MAVLink's signs) integrated over the ``dt_s`` seconds up to ``t_s``,
        and its quality (0: no valid flow). Returns whether it was used."""
        return False

    def distance(self, t_s: float, distance_m: float, min_m: float, max_m: float) -> bool:
        """A downward range (DISTANCE_SENSOR, PITCH_270), m, measured at ``t_s``, and the
        sensor's valid range. Returns whether it was used."""
        return False

    def finish_step(self) -> None:
        """The step's answer has gone: work the step could leave until now (the EKF's
        covariance), done before the next inputs. Nothing here."""

    # ------------------------------------------------------------------ outputs
    def state(self, t_s: float) -> MeasuredState:
        """The estimate for the controllers at ``t_s`` (ENU / FLU, SI)."""
        raise NotImplementedError

    def state_stamped(self, t_s: float, stamp_s: float) -> MeasuredState:
        """:meth:`state` at ``t_s`` (the estimator's clock) stamped ``stamp_s`` instead (the
        daemon's step flies at the simulation's time): the same floats but the stamp. A filter
        may build it in one go (the EKF's C twin does)."""
        return MeasuredState(stamp_s, *self.state(t_s)[1:])

    @property
    def calibrated(self) -> bool:
        """The sensors' start-up calibration is done (always, without sensors)."""
        return True

    @property
    def diverged(self) -> str | None:
        """Why the estimate is no longer to be trusted, or None. Latched until :meth:`reset`."""
        return self._diverged

    @property
    def prearm_reason(self) -> str | None:
        """Why arming must wait (calibration, divergence), in a ground station's words; None
        when ready."""
        return f"estimator diverged: {self._diverged}" if self._diverged else None

    def report(self) -> dict:
        """Plain numbers for the log: rejections, divergence, and each estimator's own."""
        return {"estimator": self.name, "rejected": dict(self.rejected), "diverged": self._diverged}

    def reset(self) -> None:
        """Start the estimate afresh from the next inputs (a frozen calibration is kept)."""
        self._diverged = None

    def restart_flight(self) -> None:
        """Start afresh for a flight whose clock may start anywhere: :meth:`reset` here."""
        self.reset()

    # ------------------------------------------------------------------ for subclasses
    def _reject(self, reason: str) -> bool:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        return False

    def _flag(self, reason: str) -> None:
        if self._diverged is None:
            self._diverged = reason


class ImuEstimator(Estimator):
    """An estimator fed by the IMU and a position source, behind the shared front end.

    Subclasses implement ``_initialise(t, q, p)`` (start the filter at attitude ``q`` and
    position ``p``, ENU / FLU), ``_sample(t, rates, accel)`` (one bias-corrected sample, FLU:
    the accelerometer low-passed, the gyro too unless :attr:`raw_gyro_in_filter`),
    ``_position(t_measured, pos_enu, q_enu_flu)``, ``_output(t)`` and optionally
    ``_baro(t, alt)`` and ``_restart()`` (forget filter state on reset).
    """

    raw_gyro_in_filter = False
    """Whether ``_sample`` gets the gyro before the 80 Hz low-pass (bias-corrected) instead of
    after it; the controllers' rate (``MeasuredState.rates_rad_s``) is the filtered one either
    way."""

    def __init__(self, config: dict, g: float):
        super().__init__(config, g)
        rate = value(config, "imu.rate_hz", positive=True)
        self.dt_imu = 1.0 / rate
        self._gyro_range = value(config, "imu.gyro_range_rad_s")
        self._accel_range = value(config, "imu.accel_range_m_s2")
        self._gyro_lp = LowPass2p(value(config, "imu.gyro_lpf_hz"), rate)
        self._accel_lp = LowPass2p(value(config, "imu.accel_lpf_hz"), rate)
        self._calibration = GyroBiasCalibration(value(config, "gyro_bias.window_samples", int),
                                                value(config, "gyro_bias.max_std_rad_s"),
                                                value(config, "gyro_bias.min_time_s"))
        self.max_age_s = value(config, "mocap.max_age_s")
        self.nis_window = value(config, "divergence.window", int)
        self.false_alarm_p = value(config, "divergence.false_alarm_p")
        self.initial_yaw_rad = value(config, "initial_yaw_rad")
        self._t_imu = -math.inf      # the newest accepted IMU sample
        self._t_now = -math.inf      # the newest IMU time seen, accepted or not
        self._rates = _V3
        self._accel = (0.0, 0.0, g)
        self.accel_bias_m_s2 = _V3
        """Accelerometer bias removed from every sample (FLU, m/s^2), found with the gyro's."""
        self.accel_scale = 1.0
        """Scale applied to every accelerometer sample after the bias, found with the gyro's."""
        self._mocap_pos = None
        self._mocap_quat = None
        self.position_seen = False
        """A position source (motion capture) has given a usable sample since start-up."""
        self._started = False
        self._ever_started = False
        self._t_start = math.inf
        self._first_start = None     # (attitude, position) the filter first started from
        self._flight_start = False   # restart_flight() called: the next sample starts it

    @property
    def calibrated(self) -> bool:
        return self._calibration.calibrated

    @property
    def gyro_bias_rad_s(self) -> tuple:
        """The frozen gyro bias (FLU, rad/s); zeros until calibrated."""
        return self._calibration.bias_rad_s

    @property
    def prearm_reason(self) -> str | None:
        return self._calibration.status() or super().prearm_reason

    def report(self) -> dict:
        cal = self._calibration
        return super().report() | {
            "gyro_bias_rad_s": cal.bias_rad_s, "gyro_calibrated_t_s": cal.calibrated_t_s,
            "gyro_residual_rad_s": cal.residual_rad_s, "gyro_residual_t_s": cal.residual_t_s,
            "accel_bias_m_s2": self.accel_bias_m_s2, "accel_scale": self.accel_scale}

    def reset(self) -> None:
        super().reset()
        self._started = False
        self._restart()

    def restart_flight(self) -> None:
        """Start afresh for a flight, from the calibration alone (before :meth:`imu` of the
        flight's first step, whose clock the caller restarts: times from then on may count from
        any origin, earlier inputs are forgotten).

        The filter, its low-passes (primed with the calibration window's means: the frozen gyro
        bias and the mean specific force) and its clocks are cleared, and the next IMU sample only
        starts the filter, at the attitude and position it first started from (the calibration
        window's), its own values unused. Nothing of the time the vehicle waited on the ground
        remains, so a flight from the same calibration is the same whenever it was armed
        (``docs/design.md``, "State estimation in the loop"). Before calibration: :meth:`reset`.
        """
        self.reset()
        if self._first_start is None:
            return
        cal = self._calibration
        self._gyro_lp.reset()
        self._accel_lp.reset()
        self._gyro_lp.apply(*cal.bias_rad_s)
        self._accel_lp.apply(*cal.specific_force_m_s2)
        self._rates = _V3
        self._accel = self._corrected(cal.specific_force_m_s2)
        self._mocap_quat, self._mocap_pos = self._first_start
        self._t_imu = self._t_now = -math.inf
        self._t_start = math.inf
        self._flight_start = True

    # ------------------------------------------------------------------ inputs
    def imu(self, t_s: float, gyro_frd, accel_frd) -> bool:
        gx, gy, gz = gyro_frd
        ax, ay, az = accel_frd
        if t_s > self._t_now and _isfinite(t_s):
            self._t_now = t_s       # the clock advances with a refused sample too
        if not (_isfinite(gx) and _isfinite(gy) and _isfinite(gz) and _isfinite(ax)
                and _isfinite(ay) and _isfinite(az) and _isfinite(t_s)):
            return self._reject("imu not finite")
        lim = self._gyro_range
        if gx > lim or gx < -lim or gy > lim or gy < -lim or gz > lim or gz < -lim:
            return self._reject("gyro beyond full scale")
        lim = self._accel_range
        if ax > lim or ax < -lim or ay > lim or ay < -lim or az > lim or az < -lim:
            return self._reject("accelerometer beyond full scale")
        if t_s <= self._t_imu:
            return self._reject("imu time not increasing")
        self._t_imu = t_s
        if self._flight_start:
            self._flight_start = False
            self._start(t_s)         # from the calibration (restart_flight), not this sample
            return True
        gx, gy, gz = frames.frd_to_flu(gx, gy, gz)
        ax, ay, az = frames.frd_to_flu(ax, ay, az)
        cal = self._calibration
        cal.add(t_s, gx, gy, gz, ax, ay, az)
        fx, fy, fz = self._gyro_lp.apply(gx, gy, gz)
        ax, ay, az = self._accel_lp.apply(ax, ay, az)
        bx, by, bz = self.accel_bias_m_s2
        k = self.accel_scale
        accel = ((ax - bx) * k, (ay - by) * k, (az - bz) * k)
        bx, by, bz = cal.bias_rad_s
        rates = (fx - bx, fy - by, fz - bz)
        self._rates = rates
        self._accel = accel
        if self._started:
            self._sample(t_s, (gx - bx, gy - by, gz - bz) if self.raw_gyro_in_filter else rates,
                         accel)
        elif cal.calibrated:
            self._start(t_s)
        return True

    def position(self, t_measured_s: float, pos_ned_m, q_ned_frd=None) -> bool:
        n, e, d = pos_ned_m
        if not (_isfinite(n) and _isfinite(e) and _isfinite(d) and _isfinite(t_measured_s)):
            return self._reject("position not finite")
        quat = None
        if q_ned_frd is not None:
            qw, qx, qy, qz = q_ned_frd
            norm2 = qw * qw + qx * qx + qy * qy + qz * qz
            if not _isfinite(norm2) or abs(norm2 - 1.0) > 1e-3:
                return self._reject("mocap attitude not a unit quaternion")
            quat = frames.quat_ned_frd_to_enu_flu(qw, qx, qy, qz)
        if t_measured_s > self._t_now + self.dt_imu:
            return self._reject("position measured after the newest imu sample")
        pos = frames.ned_to_enu(n, e, d)
        self._mocap_pos = pos
        self.position_seen = True
        if quat is not None:
            self._mocap_quat = quat
        if not self._started:
            return True
        if self._t_now - t_measured_s > self.max_age_s:
            return self._reject("position too old")
        if t_measured_s < self._t_start:
            return self._reject("position measured before the estimator started")
        return self._position(t_measured_s, pos, quat)

    def baro(self, t_s: float, alt_m: float) -> bool:
        if not (_isfinite(alt_m) and _isfinite(t_s)):
            return self._reject("barometer not finite")
        if not _BARO_RANGE_M[0] <= alt_m <= _BARO_RANGE_M[1]:
            return self._reject("barometer beyond its range")
        return self._baro(t_s, alt_m) if self._started else True

    def flow(self, t_s: float, dt_s: float, flow_x_rad: float, flow_y_rad: float,
             quality: int) -> bool:
        if not (_isfinite(t_s) and _isfinite(dt_s) and _isfinite(flow_x_rad)
                and _isfinite(flow_y_rad)):
            return self._reject("flow not finite")
        if dt_s <= 0.0:
            return self._reject("flow integration time not positive")
        if quality == 0:
            return self._reject("flow quality 0 (no valid flow)")
        if not self._fresh(t_s - dt_s, t_s, "flow"):
            return False
        return self._flow(t_s, dt_s, flow_x_rad, flow_y_rad)

    def distance(self, t_s: float, distance_m: float, min_m: float, max_m: float) -> bool:
        if not (_isfinite(t_s) and _isfinite(distance_m)):
            return self._reject("distance not finite")
        if not min_m <= distance_m <= max_m:
            return self._reject("distance outside the sensor's range")
        if not self._fresh(t_s, t_s, "distance"):
            return False
        return self._distance(t_s, distance_m)

    def _fresh(self, t_from_s: float, t_to_s: float, what: str) -> bool:
        """A measurement of ``t_from_s .. t_to_s`` for a running filter: not after the newest
        IMU sample, not older than ``mocap.max_age_s``, not from before the filter started
        (each refused and counted, as a position is); False, uncounted, before it started."""
        # Half a microsecond of slack: a sample of this step, sent before its HIL_SENSOR, is one
        # IMU period after the newest, and k * 1e-3 may exceed (k - 1) * 1e-3 + 1e-3 by a bit.
        if t_to_s > self._t_now + self.dt_imu + _HALF_US:
            return self._reject(f"{what} measured after the newest imu sample")
        if not self._started:
            return False
        if self._t_now - t_to_s > self.max_age_s:
            return self._reject(f"{what} too old")
        if t_from_s < self._t_start:
            return self._reject(f"{what} measured before the estimator started")
        return True

    # ------------------------------------------------------------------ output
    def state(self, t_s: float) -> MeasuredState:
        if self._started:
            return self._output(t_s)
        yaw = (frames.quat_to_euler(*self._mocap_quat)[2] if self._mocap_quat is not None
               else self.initial_yaw_rad)
        return MeasuredState(t_s, self._mocap_pos or _V3, _V3, (0.0, 0.0, yaw), self._rates)

    # ------------------------------------------------------------------ for subclasses
    def _start(self, t_s: float) -> None:
        if not self._ever_started:
            self._calibrate_accelerometer()
        mocap_q = self._mocap_quat
        if mocap_q is not None:
            quat = mocap_q
        else:
            # The first start tilts from the calibration window's mean (at rest, 1024
            # samples); a restart (reset, landed) from the low-passed accelerometer of the moment.
            f = self._accel if self._ever_started else self._corrected(
                self._calibration.specific_force_m_s2)
            quat = tilt_quat(*f, self.initial_yaw_rad)
        pos = self._mocap_pos or _V3
        if self._first_start is None:
            self._first_start = (mocap_q, pos)
        self._initialise(t_s, quat, pos)
        self._started = self._ever_started = True
        self._t_start = t_s

    def _calibrate_accelerometer(self) -> None:
        """At the gyro's freeze, from the same window at rest: with a mocap attitude, the bias
        (the mean specific force minus gravity seen in that attitude); without, the Crazyflie's
        scale (gravity over the mean's magnitude), which leaves the horizontal bias to tilt
        the attitude estimate."""
        f = self._calibration.specific_force_m_s2
        if self._mocap_quat is not None:
            r = rotation_matrix(self._mocap_quat)
            g = self.g
            self.accel_bias_m_s2 = (f[0] - r[6] * g, f[1] - r[7] * g, f[2] - r[8] * g)
        else:
            self.accel_scale = self.g / math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])

    def _corrected(self, f):
        bx, by, bz = self.accel_bias_m_s2
        k = self.accel_scale
        return ((f[0] - bx) * k, (f[1] - by) * k, (f[2] - bz) * k)

    def _baro(self, t_s: float, alt_m: float) -> bool:
        return False

    def _flow(self, t_s: float, dt_s: float, flow_x_rad: float, flow_y_rad: float) -> bool:
        return False

    def _distance(self, t_s: float, distance_m: float) -> bool:
        return False

    def _restart(self) -> None:
        """Forget the filter's own state (monitors, history) before it is started again."""

    def _initialise(self, t_s: float, quat, pos) -> None:
        raise NotImplementedError

    def _sample(self, t_s: float, rates, accel) -> None:
        raise NotImplementedError

    def _position(self, t_measured_s: float, pos, quat) -> bool:
        raise NotImplementedError

    def _output(self, t_s: float) -> MeasuredState:
        raise NotImplementedError
