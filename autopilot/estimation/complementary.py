"""The ``complementary`` rung: Mahony attitude at 250 Hz plus a linear Kalman filter for
position and velocity from the position source.

The Crazyflie's complementary estimator (``estimator_complementary.c``) runs Mahony's filter
(``mahony.py``) at 250 Hz on the front end's filtered gyro and accelerometer and estimates only
the altitude; here x and y are estimated too, since the controllers need them: every 4 ms

1. the Mahony step with the means of the 4 filtered, bias-corrected samples;
2. the position filter's prediction (``position_kf.py``) with the world acceleration
   ``R_hat a + (0, 0, -g)``, ``a`` the mean specific force and ``R_hat`` the new attitude;
3. the estimate recorded for late measurements (``history.py``).

A mocap position (arriving late, stamped with its measuring time) is compared with the estimate
of that time and corrects the position filter; its normalised innovation feeds the divergence
check (``consistency.py``). The mocap attitude, when sent, only gives the yaw at start: Mahony's
filter has no input for it (and the yaw otherwise drifts with what the calibration missed of
the gyro's bias, under 0.01 deg/s with a good calibration). The barometer is not used: the
position source is three orders of magnitude more precise.

Between filter steps the output is extrapolated to the step's time: the attitude turned by the
mean filtered rate since the last step, the position moved by the velocity.
"""
from __future__ import annotations

from dobc_sitl_shared import frames

from ..core_types import MeasuredState
from .base import ImuEstimator
from .config import value
from .consistency import NisMonitor
from .history import History
from .mahony import Mahony
from .position_kf import PositionKalman
from .rotations import rotate_small

__all__ = ["Complementary"]

_EPS_S = 1e-9


class Complementary(ImuEstimator):
    """Mahony attitude and a linear position/velocity Kalman filter (module docstring)."""

    name = "complementary"

    def __init__(self, config: dict, g: float):
        super().__init__(config, g)
        self.period_s = 1.0 / value(config, "complementary.rate_hz", positive=True)
        self._mahony = Mahony(value(config, "complementary.two_kp"),
                              value(config, "complementary.two_ki"))
        std = value(config, "complementary.position_std_m", positive=True)
        self._kf = PositionKalman(value(config, "complementary.acc_noise_m_s2_rthz"), std)
        self._history = History(self.max_age_s, self.period_s)
        self.monitors = {"position": NisMonitor(3, self.nis_window, self.false_alarm_p, "position")}
        """The divergence check of each kind of measurement, by name."""
        self._t_step = 0.0
        self._sums = (0.0,) * 6
        self._n = 0

    def report(self) -> dict:
        return super().report() | {"mahony_bias_rad_s": self._mahony.bias_rad_s,
                                   "nis_position_window": self.monitors["position"].window_sum}

    def _restart(self) -> None:
        self._history.clear()
        self.monitors["position"].reset()

    def _initialise(self, t_s: float, quat, pos) -> None:
        self._mahony.reset(quat)
        r2 = self._kf.r2
        self._kf.reset(pos, r2, r2)
        self._t_step = t_s
        self._sums, self._n = (0.0,) * 6, 0
        self._history.clear()
        self.monitors["position"].reset()
        self._history.push(t_s, self._kf.pos, quat, self._kf.vel)

    def _sample(self, t_s: float, rates, accel) -> None:
        s = self._sums
        self._sums = (s[0] + rates[0], s[1] + rates[1], s[2] + rates[2],
                      s[3] + accel[0], s[4] + accel[1], s[5] + accel[2])
        self._n += 1
        if t_s - self._t_step >= self.period_s - _EPS_S:
            self._step(t_s)

    def _step(self, t_s: float) -> None:
        dt = t_s - self._t_step
        n = self._n
        s = self._sums
        ax, ay, az = s[3] / n, s[4] / n, s[5] / n
        q = self._mahony.update(dt, s[0] / n, s[1] / n, s[2] / n, ax, ay, az)
        qw, qx, qy, qz = q
        # World acceleration R a + gravity, R from q (rows written out: this runs at 250 Hz).
        awx = ((1.0 - 2.0 * (qy * qy + qz * qz)) * ax + 2.0 * (qx * qy - qw * qz) * ay
               + 2.0 * (qx * qz + qw * qy) * az)
        awy = (2.0 * (qx * qy + qw * qz) * ax + (1.0 - 2.0 * (qx * qx + qz * qz)) * ay
               + 2.0 * (qy * qz - qw * qx) * az)
        awz = (2.0 * (qx * qz - qw * qy) * ax + 2.0 * (qy * qz + qw * qx) * ay
               + (1.0 - 2.0 * (qx * qx + qy * qy)) * az - self.g)
        kf = self._kf
        kf.predict(dt, awx, awy, awz)
        self._history.push(t_s, kf.pos, q, kf.vel)
        self._t_step = t_s
        self._sums, self._n = (0.0,) * 6, 0

    def _position(self, t_measured_s: float, pos, quat) -> bool:
        past = self._history.at(t_measured_s)
        if past is None:
            return self._reject("position older than the estimate's history")
        (hx, hy, hz), _ = past
        nis, dp, dv = self._kf.update((pos[0] - hx, pos[1] - hy, pos[2] - hz))
        self._history.shift(dp, dv)
        reason = self.monitors["position"].add(nis)
        if reason:
            self._flag(f"{self.name}: {reason}")
        return True

    def _output(self, t_s: float) -> MeasuredState:
        tau = t_s - self._t_step
        kf = self._kf
        q = self._mahony.q
        n = self._n
        if n:
            s = self._sums
            bx, by, bz = self._mahony.bias_rad_s
            k = tau / n
            q = rotate_small(q, (s[0] - n * bx) * k, (s[1] - n * by) * k, (s[2] - n * bz) * k)
        (px, py, pz), (vx, vy, vz) = kf.pos, kf.vel
        return MeasuredState(t_s, (px + vx * tau, py + vy * tau, pz + vz * tau), kf.vel,
                             frames.quat_to_euler(*q), self._rates)
