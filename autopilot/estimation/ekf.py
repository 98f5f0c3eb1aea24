"""The ``ekf`` rung: the error-state extended Kalman filter of Mueller, Hamer and D'Andrea, in
the form the Crazyflie flies it.

Sources: M. W. Mueller, M. Hamer, R. D'Andrea, "Fusing ultra-wideband range measurements with
accelerometers and rate gyroscopes for quadrocopter state estimation", ICRA 2015, sec. IV (state,
prediction, measurement update and reset); M. W. Mueller, M. Hehn, R. D'Andrea, "Covariance
correction step for Kalman filtering with an attitude", J. Guidance, Control, and Dynamics
40(9), 2017 (published online 2016): the reset's covariance correction. Equation numbers are not
quoted: the derivation below is ours, checked against the structure the papers describe. The
noise figures are the Crazyflie firmware's defaults (``configs/estimation.yaml``).

State (12): position ``p`` (world ENU, m), velocity ``v`` in the *body* frame (FLU, m/s), the
attitude error ``delta`` (body rotation vector, rad) about a reference quaternion ``q`` kept
outside the state: ``R_true = R(q) exp([delta]x)`` (``delta`` is zero between updates), and,
beyond the firmware's nine, the accelerometer's bias ``b`` (body FLU, m/s^2) left after the
calibration at rest, a random walk (``docs/design.md``, "Divergence": without it the
accelerometer's bias drift over the 140 s spiral biased the position innovations until the
divergence check tripped).

Model, with ``w`` the gyro, ``f`` the accelerometer's specific force (both averaged, body) and
``g_b = R' (0, 0, -g)`` gravity in the body:

    p' = R v,    v' = f - b + g_b - w x v,    R' = R [w]x,    b' = white noise.

Prediction at 100 Hz over ``dt`` (the time since the last one) on the means of the IMU samples
since then (the firmware's sub-sampling). ``w`` is the gyro *before* the 80 Hz low-pass (bias
corrected) when ``ekf.gyro_before_lowpass`` (the default; the firmware feeds the filtered one):
the low-pass delays the rate by 2.8 ms, on top of the sensor's own on-chip filter, and an
attitude integrated from it lags the motion capture's by that much, which the mocap attitude's
4.5 mrad cannot absorb in a fast manoeuvre (``docs/design.md``, "Divergence"). The integral
filters the gyro's noise itself; the controllers keep the filtered rate.

    a = f - b + g_b - w x v
    p <- p + R (v dt + a dt^2 / 2),    v <- v + a dt,    q <- q exp(w dt)
    P <- A P A' + Q

    A = I + [[0, R dt, -R [v]x dt, -R dt^2 / 2],
             [0, -[w]x dt, [g_b]x dt, -I dt],
             [0, 0, exp(-[w dt]x) - I, 0],
             [0, 0, 0, 0]]

(from ``R exp([delta]x) v = R v - R [v]x delta`` and ``exp(-[delta]x) g_b = g_b + [g_b]x
delta``; the attitude-error block is the exact rotation by ``-w dt`` where the firmware uses its
second-order expansion). All three accelerometer axes are used, in flight too: the firmware uses
only ``f_z`` when flying because a real Crazyflie's x and y readings are dominated by vibration;
the simulated IMU has none, and its x and y carry what drag there is.

Process noise as the firmware adds it: per 1 ms IMU sample, ``(sigma dt_s)^2`` on each
body-velocity state (sigma 0.5 m/s^2 for x and y, 1.0 for z), ``(sigma dt_s^2)^2`` on each
position state and ``(0.1 rad/s dt_s)^2`` on each attitude-error state, ``dt_s`` = 1 ms; a
prediction adds ``n`` times that for its ``n`` samples. (The firmware's figures are thereby
per-sample noises, not densities: the same numbers at another IMU rate mean another filter.)
The bias gets ``sigma_b^2 dt`` per prediction, ``sigma_b`` the accelerometer's bias random walk
(m/s^3/sqrt(Hz), ``ekf.accel_bias_walk_m_s3_rthz``), and starts at zero with
``ekf.initial_std.accel_bias_m_s2``.

Measurement update, for a measurement of a block of states (``H`` selects them): innovation
``y``, ``S = H P H' + R``, ``K = P H' S^-1``, ``x_err = K y``, ``P <- P - K S K'`` (float64, so
the plain form rather than the firmware's Joseph form; symmetrised), and the normalised
innovation ``y' S^-1 y`` to the divergence check. Measurements:

* mocap position (3): ``y = z - p_hat(t_measured)``, noise 0.01 m;
* mocap attitude (3), when sent: ``y`` the rotation vector from ``q_hat(t_measured)`` to the
  measured attitude, in the body frame, noise 4.5e-3 rad; processed after the position
  (sequential updates of independent measurements give the same result as a joint one);
* barometer (1), if ``ekf.use_baro`` (off by default, as in the firmware): altitude above the
  reading at the filter's start, noise 2 m;
* the Flow deck's optical flow (2), HIL_OPTICAL_FLOW: the flow about the sensor's x and y (body
  FRD, MAVLink's signs) integrated over the sample's ``T``, predicted over flat ground at height
  ``h = p_z`` (the start's height is the ground's) as the pinhole model of Greiff (Lund 2017,
  ch. 3) that the firmware's flow update follows, in this filter's FLU body:

      flow_x = r_x + T v_y c / h,    flow_y = -r_y + T v_x c / h                       (F2)

  with ``c = R_22`` (cos roll cos pitch), ``v`` the body velocity and ``r`` the body-frame
  rotation over the sample, the rotation vector between the estimate's attitudes at its start
  and end (the gyro's integral over exactly that window; the firmware takes the latest gyro
  sample times ``T``). ``h`` is held at ``ekf.flow_min_height_m`` or more (the firmware's 0.1
  m), and its Jacobian then dropped. ``H`` has the height (``-T v c / h^2``), the horizontal
  body velocity (``T c / h``) and, beyond the firmware's, the attitude error through ``c``
  (``dc/d delta = (-R_21, R_20, 0)``). ``h`` and ``R`` are the estimate's at the middle of the
  sample, from the history (as a position is compared, ``history.py``), ``v`` the current one.
  Noise ``ekf.flow_std_rad`` per axis;
* the Flow deck's range (1), DISTANCE_SENSOR: ``d = h / c`` (the firmware's ToF update), ``H``
  ``1 / c`` on the height and ``-h / c^2 dc/d delta`` on the attitude error, ``h`` and ``c`` the
  estimate's at the time it was measured (with the last prediction's attitude instead, up to
  10 ms old, a 2 rad/s roll in a 25 deg bank at 2 m put 2 cm into the innovation), noise the
  firmware's model at the measured range plus the centimetre's ``0.01^2 / 12``; both flow and
  range only while ``c > ekf.min_cos_tilt``.

Without motion capture nothing measures the horizontal position (nor the yaw): the flow
measures the body velocity, so ``p_x``, ``p_y`` integrate it and drift as a random walk whose
variance grows without bound (``docs/sensing.md``, "The Flow deck"). Nor does anything measure
the tilt at rest: the front end's calibration then takes it from the accelerometer, off by the
horizontal turn-on bias over g (up to 3.4 deg), and the bias state starts at zero, so the two
errors start as one, ``delta_x = -e_b,y / g``, ``delta_y = e_b,x / g``; the covariance starts
with that correlation (``ekf.initial_std.accel_bias_no_reference_m_s2``), which the flight's
tilted manoeuvres then separate. With the firmware's independent 0.01 rad instead the filter
trusts the tilt it started with and keeps its error: in the short way-point flight flown in one
process (seed 1, 2.5 deg of roll from a 0.43 m/s^2 bias), 1.7 deg of roll error 7.5 s after
the way-point; with the shared variance the bias is learnt in the first bank (0.40 of 0.43 m/s^2)
and the error falls to 0.2 deg.

``p_hat(t_measured)`` and ``q_hat(t_measured)`` come from the estimate's recent history, as a
measurement arrives a latency after it was taken (``history.py``); the firmware applies a
measurement as if it were of the present.

Reset after each update (the reference absorbs the error): ``q <- q exp(delta)``, ``delta <-
0``, and the covariance correction of Mueller et al. (2016): the error about the new reference
is ``delta' = J (delta_true - delta)`` to first order, ``J = I - [delta/2]x`` (the right
Jacobian of SO(3)), so ``P_att <- J P_att J'`` with the cross terms turned the same way.

Between predictions the output is extrapolated to the step's time, as in ``complementary.py``.

When the covariance is computed: the estimate a step flies on needs the means (``p``, ``v``,
``q``, ``b``) and, for an update, the covariance *before* it; the covariance *after* a prediction
or an update is first needed by the next update. So :meth:`Ekf._predict` and
:meth:`Ekf._correct` leave their covariance propagation (``P <- A P A' + Q``, ``P <- P - K S K'``
with the reset) pending, in order, and it runs in :meth:`Ekf.finish_step` (the daemon calls it
once its answer has gone), or at the latest before anything reads ``P``. The same operations on
the same numbers, in the same order: only when they run changes.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from dobc_sitl_shared import frames
from dobc_sitl_shared.range_noise import tof_std_m

from .. import native
from ..core_types import MeasuredState
from .base import ImuEstimator
from .config import value
from .consistency import NisMonitor
from .history import History
from .rotations import quat_error, quat_exp, rotate_by, rotate_small, rotation_matrix

__all__ = ["Ekf"]

_EPS_S = 1e-9
_MAX_PENDING = 8        # covariance steps left pending at most (finish_step)
_isfinite = math.isfinite


def _inverse(s: list, r: float) -> list:
    """``(S + r I)^-1`` of a symmetric 1x1 or 3x3 ``S`` (nested lists), by cofactors: a numpy
    solve costs ten times as much at this size."""
    if len(s) == 1:
        return [[1.0 / (s[0][0] + r)]]
    (a, b, c), (_, d, e), (_, _, f) = s
    a, d, f = a + r, d + r, f + r
    ca, cb, cc = d * f - e * e, c * e - b * f, b * e - c * d
    cd, ce, cf = a * f - c * c, b * c - a * e, a * d - b * b
    k = 1.0 / (a * ca + b * cb + c * cc)
    return [[ca * k, cb * k, cc * k], [cb * k, cd * k, ce * k], [cc * k, ce * k, cf * k]]


def _gain(P, i0: int, innovation: tuple, r: float) -> tuple:
    """The gain ``K = P H' S^-1`` (12 x k) of a measurement of states ``i0 .. i0 + k`` with noise
    ``r`` on each, the correction ``K y`` (a list) and the normalised innovation ``y' S^-1 y``."""
    k = len(innovation)
    rows = P[i0:i0 + k, :]
    s_inv = _inverse(rows[:, i0:i0 + k].tolist(), r)
    s_inv_y = [sum(a * b for a, b in zip(row, innovation)) for row in s_inv]
    nis = sum(a * b for a, b in zip(innovation, s_inv_y))
    gain = P[:, i0:i0 + k] @ np.array(s_inv)
    return gain, (gain @ np.array(innovation)).tolist(), nis


def _covariance_update(P, gain, rows, ex: float, ey: float, ez: float) -> np.ndarray:
    """``P - K H P`` (``rows`` is ``H P``) and the reset's ``J P_att J'`` (Mueller et al. 2016),
    ``J = I - [delta/2]x``, ``delta = (ex, ey, ez)``: a new array."""
    P = P - gain @ rows
    j = np.array(((1.0, 0.5 * ez, -0.5 * ey), (-0.5 * ez, 1.0, 0.5 * ex),
                  (0.5 * ey, -0.5 * ex, 1.0)))
    P[6:9, :] = j @ P[6:9, :]
    P[:, 6:9] = P[:, 6:9] @ j.T
    return P


def _propagated(P0, dt: float, n: int, r, v, w, g_b, rh, q_sample, q_bias: float):
    """The prediction's ``A P0 A' + Q`` (the module docstring), symmetrised, from the rotation,
    body velocity, mean rate and body gravity before the prediction: a new array."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    vx, vy, vz = v
    wx, wy, wz = w
    gx, gy, gz = g_b
    # A, row by row (see the module docstring); the attitude block is exp(-[w dt]x).
    d00, d01, d02, d10, d11, d12, d20, d21, d22 = rotation_matrix(
        quat_exp(-wx * dt, -wy * dt, -wz * dt))
    a = np.array((
        (1.0, 0.0, 0.0, r00 * dt, r01 * dt, r02 * dt,
         (r02 * vy - r01 * vz) * dt, (r00 * vz - r02 * vx) * dt, (r01 * vx - r00 * vy) * dt,
         rh[0], rh[1], rh[2]),
        (0.0, 1.0, 0.0, r10 * dt, r11 * dt, r12 * dt,
         (r12 * vy - r11 * vz) * dt, (r10 * vz - r12 * vx) * dt, (r11 * vx - r10 * vy) * dt,
         rh[3], rh[4], rh[5]),
        (0.0, 0.0, 1.0, r20 * dt, r21 * dt, r22 * dt,
         (r22 * vy - r21 * vz) * dt, (r20 * vz - r22 * vx) * dt, (r21 * vx - r20 * vy) * dt,
         rh[6], rh[7], rh[8]),
        (0.0, 0.0, 0.0, 1.0, wz * dt, -wy * dt, 0.0, -gz * dt, gy * dt, -dt, 0.0, 0.0),
        (0.0, 0.0, 0.0, -wz * dt, 1.0, wx * dt, gz * dt, 0.0, -gx * dt, 0.0, -dt, 0.0),
        (0.0, 0.0, 0.0, wy * dt, -wx * dt, 1.0, -gy * dt, gx * dt, 0.0, 0.0, 0.0, -dt),
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, d00, d01, d02, 0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, d10, d11, d12, 0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, d20, d21, d22, 0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)))
    P = a @ P0 @ a.T
    # Symmetrised here, once per prediction: the updates' P - K S K' keeps it to rounding.
    P = 0.5 * (P + P.T)
    P[_DIAG] += n * q_sample
    P[_BIAS_DIAG] += q_bias * dt
    return P


_DIAG = np.diag_indices(12)
_BIAS_DIAG = (np.arange(9, 12), np.arange(9, 12))
_UPDATE_TWIN = []       # [whether the twin's update sums as numpy does here], once known


def update_twin_matches() -> bool:
    """Whether the C twin's ``ekf_gain``, ``ekf_update_covariance`` and ``ekf_propagate`` give
    :func:`_gain`'s, :func:`_covariance_update`'s and :func:`_propagated`'s numbers to the bit
    on this machine: numpy hands their products to its BLAS, whose kernels the C transcribes
    for the shapes it has (``autopilot/_native.c``, "the EKF's measurement update"); another
    machine's BLAS may sum otherwise, and then the Python runs. Checked once a process on fixed
    random covariances (a diagonal one among them, whose zeros carry signs) and predictions, in
    a few milliseconds."""
    if not _UPDATE_TWIN:
        module = native.module
        ok = all(hasattr(module, name) for name in
                 ("ekf_gain", "ekf_update_covariance", "ekf_propagate"))
        rng = np.random.default_rng(22)
        for case in range(48 if ok else 0):
            m = rng.standard_normal((12, 12)) * 10.0 ** float(rng.integers(-6, 3))
            P = np.diag(rng.random(12)) if case % 6 == 0 else m @ m.T
            y = rng.standard_normal(3) * np.where(rng.random(3) < 0.2, 0.0, 1.0)
            i0, r, y = (0, 3, 6, 9)[case % 4], 10.0 ** float(rng.integers(-6, 1)), tuple(y.tolist())
            gain, dx, nis = _gain(P, i0, y, r)
            twin_gain = np.empty((12, 3))
            twin_dx, twin_nis = module.ekf_gain(P, i0, y, r, twin_gain)
            rows, (ex, ey, ez) = P[i0:i0 + 3, :], dx[6:9]
            cov = _covariance_update(P, gain, rows, ex, ey, ez)
            twin_cov = np.empty((12, 12))
            module.ekf_update_covariance(P, twin_gain, rows, ex, ey, ez, twin_cov)
            ok = (gain.tobytes() == twin_gain.tobytes() and cov.tobytes() == twin_cov.tobytes()
                  and [v.hex() for v in dx + [nis]] == [v.hex() for v in twin_dx + [twin_nis]])
            # A prediction of 1 to 12 samples from a random attitude, velocity, rate, gravity.
            q = rng.standard_normal(4)
            args = (0.001 * float(rng.integers(1, 13)), int(rng.integers(1, 13)),
                    rotation_matrix(tuple((q / np.linalg.norm(q)).tolist())),
                    *(tuple((rng.standard_normal(3) * s).tolist()) for s in (3.0, 2.0, 9.8)),
                    tuple((rng.standard_normal(9) * 1e-5).tolist()))
            q_sample = rng.random(12) * 1e-6
            q_sample[9:] = 0.0
            twin_cov = np.empty((12, 12))
            module.ekf_propagate(cov, *args, q_sample, 1e-6, twin_cov)
            ok = ok and _propagated(cov, *args, q_sample, 1e-6).tobytes() == twin_cov.tobytes()
            if not ok:
                break
        _UPDATE_TWIN.append(ok)
    return _UPDATE_TWIN[0]


class Ekf(ImuEstimator):
    """Error-state EKF on position, body velocity and attitude error (module docstring).

    ``compiled``: compute the output and the running filter's IMU step with the C twins of
    :meth:`_output` and of :meth:`imu` with :meth:`_sample` (``autopilot/_native.c``
    ``ekf_output`` and ``ekf_imu``, the same numbers to the bit; the autopilot's twin,
    ``autopilot/native.py``), and the measurement updates' and the prediction's covariance with
    ``ekf_gain``, ``ekf_update_covariance`` and ``ekf_propagate`` where they match numpy's
    products on this machine (:func:`update_twin_matches`), and there the whole motion-capture
    sample in one call (``ekf_mocap``: :meth:`position` with :meth:`_position`, whose C is
    ``ekf_position``); None: when it is built, up to date
    and DOBC_PURE_PYTHON does not say otherwise. Compiled, its ``sensor_twin`` is the daemon's
    step input in flight in one C call (``ekf_sensor``: ``autopilot.services.hil.sensor_step``).
    """

    name = "ekf"
    _native_gain = _native_covariance = None    # the twin's update, where it matches (__init__)
    _native_propagate = None                    # the twin's prediction, likewise
    _native_position = _native_mocap = None     # the twin's whole mocap update, likewise

    def __init__(self, config: dict, g: float, compiled: bool | None = None):
        super().__init__(config, g)
        self.compiled = native.TWIN.choose(compiled)
        if self.compiled:
            self._output, self.imu = self._output_c, self._imu_c
            self.state_stamped = self._state_stamped_c
            self._native_output, self._euler_terms = native.module.ekf_output, native.euler_terms()
            self._native_imu = native.module.ekf_imu
            sensor = getattr(native.module, "ekf_sensor", None)     # a build before it: None
            if sensor is not None:
                self.sensor_twin = functools.partial(sensor, self, self._euler_terms,
                                                     MeasuredState)
            if update_twin_matches():
                self._native_gain = native.module.ekf_gain
                self._native_covariance = native.module.ekf_update_covariance
                self._native_propagate = native.module.ekf_propagate
                position = getattr(native.module, "ekf_position", None)     # a build before it
                if position is not None:
                    self._native_position = functools.partial(position, np.empty)
                    self._position = self._position_c
                    self._native_mocap = functools.partial(native.module.ekf_mocap, np.empty)
                    self.position = self._mocap_c
        self.period_s = 1.0 / value(config, "ekf.predict_hz", positive=True)
        xy, z = value(config, "ekf.proc_acc_xy"), value(config, "ekf.proc_acc_z")
        att = value(config, "ekf.proc_att_rad_s")
        d = self.dt_imu
        self._q_sample = np.array([(xy * d * d) ** 2, (xy * d * d) ** 2, (z * d * d) ** 2,
                                   (xy * d) ** 2, (xy * d) ** 2, (z * d) ** 2,
                                   (att * d) ** 2, (att * d) ** 2, (att * d) ** 2,
                                   0.0, 0.0, 0.0])
        self._r_pos = value(config, "ekf.position_std_m", positive=True) ** 2
        self._r_att = value(config, "ekf.attitude_std_rad", positive=True) ** 2
        self._r_baro = value(config, "ekf.baro_std_m", positive=True) ** 2
        self.use_baro = value(config, "ekf.use_baro", bool)
        self.raw_gyro_in_filter = value(config, "ekf.gyro_before_lowpass", bool)
        init = [value(config, f"ekf.initial_std.{key}") for key in
                ("position_xy_m", "position_z_m", "velocity_m_s", "roll_pitch_rad", "yaw_rad")]
        pxy, pz, vel, rp, yaw = init
        ba = value(config, "ekf.initial_std.accel_bias_m_s2")
        self._q_bias = value(config, "ekf.accel_bias_walk_m_s3_rthz") ** 2
        self._p0 = np.diag(np.array([pxy, pxy, pz, vel, vel, vel, rp, rp, yaw, ba, ba, ba]) ** 2)
        # Started without any motion capture (the Flow deck), the tilt came from the
        # accelerometer alone, so it is off by the horizontal bias over g, and the two errors
        # are one: delta_x = -e_by / g, delta_y = e_bx / g (FLU; the module docstring, "Without
        # motion capture"). Their shared variance sigma^2 J J' is added.
        var = value(config, "ekf.initial_std.accel_bias_no_reference_m_s2") ** 2
        p0 = self._p0.copy()
        for i_delta, i_bias, sign in ((6, 10, -1.0), (7, 9, 1.0)):
            p0[i_bias, i_bias] += var
            p0[i_delta, i_delta] += var / (g * g)
            p0[i_delta, i_bias] = p0[i_bias, i_delta] = sign * var / g
        self._p0_no_reference = p0
        self._history = History(self.max_age_s, self.period_s)
        window, p = self.nis_window, self.false_alarm_p
        self.monitors = {"position": NisMonitor(3, window, p, "position"),
                         "attitude": NisMonitor(3, window, p, "mocap attitude"),
                         "baro": NisMonitor(1, window, p, "barometer")}
        """The divergence check of each kind of measurement, by name (the Flow deck's, "flow"
        and "distance", from its first measurement)."""
        self._r_flow = value(config, "ekf.flow_std_rad", positive=True) ** 2
        self._flow_min_h = value(config, "ekf.flow_min_height_m")
        self._tof_model = tuple(value(config, f"ekf.tof_{key}", positive=True) for key in
                                ("std_a_m", "point_a_m", "std_b_m", "point_b_m"))
        self._r_tof_quantum = value(config, "ekf.tof_resolution_m") ** 2 / 12.0
        self._min_cos_tilt = value(config, "ekf.min_cos_tilt")
        self._initialise(0.0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    # ------------------------------------------------------------------ filter state
    @property
    def covariance(self) -> np.ndarray:
        """The 12x12 covariance (p, v, delta, accelerometer bias), a copy."""
        self.finish_step()
        return self._P.copy()

    def finish_step(self) -> None:
        """The covariance propagation the step left pending (module docstring), in order."""
        pending = self._pending
        if pending:
            self._pending = []
            for work, args in pending:
                work(*args)

    @property
    def accel_bias_estimate_m_s2(self) -> tuple:
        """The filter's accelerometer bias (body FLU, m/s^2), beyond the calibration's."""
        return self._b

    def report(self) -> dict:
        return super().report() | {f"nis_{name}_window": mon.window_sum
                                   for name, mon in self.monitors.items()} | {
            "accel_bias_estimate_m_s2": self._b}

    def _restart(self) -> None:
        self._history.clear()
        for mon in self.monitors.values():
            mon.reset()

    def _initialise(self, t_s: float, quat, pos) -> None:
        self._p = tuple(pos)
        self._v = (0.0, 0.0, 0.0)
        self._b = (0.0, 0.0, 0.0)
        self._q = quat
        self._P = (self._p0 if self.position_seen else self._p0_no_reference).copy()
        self._pending = []      # covariance work left for finish_step: (method, arguments)
        self._R = rotation_matrix(quat)
        self._v_world = (0.0, 0.0, 0.0)
        self._t_pred = t_s
        self._sums, self._n = (0.0,) * 6, 0
        self._baro_ref = None
        self._restart()
        self._history.push(t_s, self._p, quat, self._v_world)

    # ------------------------------------------------------------------ prediction
    def _sample(self, t_s: float, rates, accel) -> None:
        s = self._sums
        self._sums = (s[0] + rates[0], s[1] + rates[1], s[2] + rates[2],
                      s[3] + accel[0], s[4] + accel[1], s[5] + accel[2])
        self._n += 1
        if t_s - self._t_pred >= self.period_s - _EPS_S:
            self._predict(t_s)

    def _predict(self, t_s: float) -> None:
        dt = t_s - self._t_pred
        n = self._n
        s = self._sums
        wx, wy, wz = s[0] / n, s[1] / n, s[2] / n
        bx, by, bz = self._b
        fx, fy, fz = s[3] / n - bx, s[4] / n - by, s[5] / n - bz
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = self._R
        vx, vy, vz = self._v
        g = self.g
        gx, gy, gz = -g * r20, -g * r21, -g * r22
        ax = fx + gx - (wy * vz - wz * vy)
        ay = fy + gy - (wz * vx - wx * vz)
        az = fz + gz - (wx * vy - wy * vx)
        h = 0.5 * dt * dt
        bx, by, bz = vx * dt + ax * h, vy * dt + ay * h, vz * dt + az * h
        rh = (-r00 * h, -r01 * h, -r02 * h, -r10 * h, -r11 * h, -r12 * h,
              -r20 * h, -r21 * h, -r22 * h)
        px, py, pz = self._p
        self._p = (px + r00 * bx + r01 * by + r02 * bz,
                   py + r10 * bx + r11 * by + r12 * bz,
                   pz + r20 * bx + r21 * by + r22 * bz)
        self._v = (vx + ax * dt, vy + ay * dt, vz + az * dt)
        if len(self._pending) >= _MAX_PENDING:
            self.finish_step()      # a caller that never calls it (a benchmark's loop)
        self._pending.append((self._propagate, (dt, n, self._R, (vx, vy, vz), (wx, wy, wz),
                                                 (gx, gy, gz), rh)))
        self._q = rotate_by(self._q, wx * dt, wy * dt, wz * dt)
        self._t_pred = t_s
        self._sums, self._n = (0.0,) * 6, 0
        self._refresh()
        p, v = self._p, self._v
        if not (_isfinite(p[0]) and _isfinite(p[1]) and _isfinite(p[2]) and _isfinite(v[0])
                and _isfinite(v[1]) and _isfinite(v[2])):
            self._flag(f"{self.name}: state not finite")
        self._history.push(t_s, self._p, self._q, self._v_world, (wx, wy, wz))

    def _propagate(self, dt: float, n: int, r, v, w, g_b, rh) -> None:
        """The prediction's ``P <- A P A' + Q`` (module docstring), from the rotation, body
        velocity, mean rate and body gravity before the prediction (:func:`_propagated`, or its C
        twin where it matches)."""
        if self._native_propagate is not None:
            P = np.empty((12, 12))
            self._native_propagate(self._P, dt, n, r, v, w, g_b, rh, self._q_sample,
                                   self._q_bias, P)
            self._P = P
        else:
            self._P = _propagated(self._P, dt, n, r, v, w, g_b, rh, self._q_sample,
                                  self._q_bias)

    def _refresh(self) -> None:
        """Rotation matrix and world velocity of the current q and v."""
        r = self._R = rotation_matrix(self._q)
        vx, vy, vz = self._v
        self._v_world = (r[0] * vx + r[1] * vy + r[2] * vz,
                         r[3] * vx + r[4] * vy + r[5] * vz,
                         r[6] * vx + r[7] * vy + r[8] * vz)

    # ------------------------------------------------------------------ measurements
    def _position(self, t_measured_s: float, pos, quat) -> bool:
        past = self._history.at(t_measured_s)
        if past is None:
            return self._reject("position older than the estimate's history")
        (hx, hy, hz), _ = past
        self._correct(0, (pos[0] - hx, pos[1] - hy, pos[2] - hz), self._r_pos, "position")
        if quat is not None:
            _, q_then = self._history.at(t_measured_s)
            self._correct(6, quat_error(q_then, quat), self._r_att, "attitude")
        return True

    def _position_c(self, t_measured_s: float, pos, quat) -> bool:
        """:meth:`_position` in one C call (``ekf_position``: the history's lookups and shift,
        both corrections with their resets and divergence checks, the position's covariance,
        the attitude's left pending), or the Python where the twin hands it back (None, nothing
        changed: a lookup past the history, whose refusal is the Python's)."""
        done = self._native_position(self, t_measured_s, pos, quat)
        return Ekf._position(self, t_measured_s, pos, quat) if done is None else done

    def _mocap_c(self, t_measured_s: float, pos_ned_m, q_ned_frd=None) -> bool:
        """:meth:`position` with its checks and frames in the same C call (``ekf_mocap``), or
        the Python where the twin hands it back (a sample refused, one before the start, and
        whatever ``ekf_position`` hands back)."""
        done = self._native_mocap(self, t_measured_s, pos_ned_m, q_ned_frd)
        if done is None:
            return ImuEstimator.position(self, t_measured_s, pos_ned_m, q_ned_frd)
        return done

    def _baro(self, t_s: float, alt_m: float) -> bool:
        if not self.use_baro:
            return False
        if self._baro_ref is None:
            self._baro_ref = alt_m - self._p[2]
            return True
        self._correct(2, (alt_m - self._baro_ref - self._p[2],), self._r_baro, "baro")
        return True

    def _flow(self, t_s: float, dt_s: float, flow_x_rad: float, flow_y_rad: float) -> bool:
        """The optical flow update (F2), the innovation from the estimate over the sample's
        window, the Jacobian at the current state."""
        end, start = self._history.at(t_s), self._history.at(t_s - dt_s)
        mid = self._history.at(t_s - 0.5 * dt_s)
        if end is None or start is None or mid is None:
            return self._reject("flow older than the estimate's history")
        r = rotation_matrix(mid[1])     # the tilt of the sample's own time, not the last prediction's
        c = r[8]
        if c <= self._min_cos_tilt:
            return self._reject("flow at a tilt beyond the limit")
        rx, ry, _ = quat_error(start[1], end[1])
        h = mid[0][2]
        floored = h < self._flow_min_h
        if floored:
            h = self._flow_min_h
        vx, vy, _ = self._v
        k = dt_s * c / h
        jac = np.zeros((2, 12))
        jac[0, 4] = jac[1, 3] = k
        if not floored:
            jac[0, 2], jac[1, 2] = -vy * k / h, -vx * k / h
        dcx, dcy = -r[7], r[6]          # dc / d delta_x, dc / d delta_y
        ky, kx = dt_s * vy / h, dt_s * vx / h
        jac[0, 6], jac[0, 7] = ky * dcx, ky * dcy
        jac[1, 6], jac[1, 7] = kx * dcx, kx * dcy
        self._correct_rows(jac, (flow_x_rad - rx - vy * k, flow_y_rad + ry - vx * k),
                           self._r_flow, "flow", 2, "optical flow")
        return True

    def _distance(self, t_s: float, distance_m: float) -> bool:
        """The range update, ``d = h / c``, the height from the estimate at ``t_s``."""
        past = self._history.at(t_s)
        if past is None:
            return self._reject("distance older than the estimate's history")
        r = rotation_matrix(past[1])
        c = r[8]
        if c <= self._min_cos_tilt:
            return self._reject("distance at a tilt beyond the limit")
        h = past[0][2]
        jac = np.zeros((1, 12))
        jac[0, 2] = 1.0 / c
        k = -h / (c * c)
        jac[0, 6], jac[0, 7] = k * -r[7], k * r[6]
        noise = tof_std_m(distance_m, *self._tof_model) ** 2 + self._r_tof_quantum
        self._correct_rows(jac, (distance_m - h / c,), noise, "distance", 1, "distance")
        return True

    def _correct_rows(self, jac: np.ndarray, innovation: tuple, r: float, kind: str, dim: int,
                      label: str) -> None:
        """Update with a measurement of Jacobian ``jac`` (k x 12) and noise ``r`` on each of its
        ``k`` components (``dim``), then reset, as :meth:`_correct` does for a block of states.
        Its divergence check, ``kind`` (``label`` in its words), starts at the first."""
        self.finish_step()
        if kind not in self.monitors:
            self.monitors[kind] = NisMonitor(dim, self.nis_window, self.false_alarm_p, label)
        rows = jac @ self._P                              # H P
        s_inv = np.linalg.inv(rows @ jac.T + r * np.eye(dim))
        y = np.array(innovation)
        nis = float(y @ s_inv @ y)
        gain = rows.T @ s_inv                             # P H' S^-1 (P symmetric)
        self._apply((gain @ y).tolist(), gain, rows, nis, kind)

    def _correct(self, i0: int, innovation: tuple, r: float, kind: str) -> None:
        """Update with a measurement of states ``i0 .. i0 + len(innovation)``, then reset."""
        self.finish_step()
        P = self._P
        rows = P[i0:i0 + len(innovation), :]
        if self._native_gain is not None and len(innovation) == 3:
            gain = np.empty((12, 3))
            dx, nis = self._native_gain(P, i0, innovation, r, gain)
        else:
            gain, dx, nis = _gain(P, i0, innovation, r)
        self._apply(dx, gain, rows, nis, kind)

    def _apply(self, dx: list, gain, rows, nis: float, kind: str) -> None:
        """The update's state correction ``dx`` (12), the reset, the history's shift and the
        divergence check; the covariance's ``P - K H P`` (``gain``, ``rows`` = H P) pending."""
        v_world_before = self._v_world
        px, py, pz = self._p
        vx, vy, vz = self._v
        self._p = (px + dx[0], py + dx[1], pz + dx[2])
        self._v = (vx + dx[3], vy + dx[4], vz + dx[5])
        bx, by, bz = self._b
        self._b = (bx + dx[9], by + dx[10], bz + dx[11])
        ex, ey, ez = dx[6], dx[7], dx[8]
        self._q = rotate_by(self._q, ex, ey, ez)
        self._pending.append((self._update_covariance, (gain, rows, ex, ey, ez)))
        self._refresh()
        vw = self._v_world
        self._history.shift(dx[0:3], (vw[0] - v_world_before[0], vw[1] - v_world_before[1],
                                      vw[2] - v_world_before[2]), (ex, ey, ez))
        reason = self.monitors[kind].add(nis)
        if reason:
            self._flag(f"{self.name}: {reason}")

    def _update_covariance(self, gain, rows, ex: float, ey: float, ez: float) -> None:
        """The update's ``P <- P - K S K'`` (as ``P - K H P``; ``rows`` is ``H P``, of the ``P``
        the gain was computed from, which nothing has changed since) and the reset's."""
        if self._native_covariance is not None and len(rows) == 3 and gain.shape == (12, 3):
            P = np.empty((12, 12))
            self._native_covariance(self._P, gain, rows, ex, ey, ez, P)
            self._P = P
        else:
            self._P = _covariance_update(self._P, gain, rows, ex, ey, ez)

    # ------------------------------------------------------------------ output
    def _output(self, t_s: float) -> MeasuredState:
        tau = t_s - self._t_pred
        q = self._q
        n = self._n
        if n:
            s = self._sums
            k = tau / n
            q = rotate_small(q, s[0] * k, s[1] * k, s[2] * k)
        px, py, pz = self._p
        vw = self._v_world
        return MeasuredState(t_s, (px + vw[0] * tau, py + vw[1] * tau, pz + vw[2] * tau), vw,
                             frames.quat_to_euler(*q), self._rates)

    def _imu_c(self, t_s: float, gyro_frd, accel_frd) -> bool:
        """:meth:`imu`, its running filter's step by the C twin (the rest in Python)."""
        due = self._native_imu(self, t_s, gyro_frd, accel_frd)
        if due is None:
            return ImuEstimator.imu(self, t_s, gyro_frd, accel_frd)
        if due:
            self._predict(t_s)
        return True

    def _state_stamped_c(self, t_s: float, stamp_s: float) -> MeasuredState:
        """:meth:`state_stamped` by the C twin: :meth:`_output_c` of ``t_s`` with the stamp
        ``stamp_s`` (the twin's first argument is only the stamp), one MeasuredState."""
        if not self._started:
            return ImuEstimator.state_stamped(self, t_s, stamp_s)
        return self._native_output(stamp_s, t_s - self._t_pred, self._q, self._n, self._sums,
                                   self._p, self._v_world, self._rates, self._euler_terms,
                                   MeasuredState)

    def _output_c(self, t_s: float) -> MeasuredState:
        """:meth:`_output` by the C twin."""
        return self._native_output(t_s, t_s - self._t_pred, self._q, self._n, self._sums, self._p,
                                   self._v_world, self._rates, self._euler_terms, MeasuredState)
