"""The Crazyflie firmware's cascaded PID controller, written here from its published structure
and defaults (``configs/controllers/pid.yaml`` names the firmware file of every number; the
firmware is GPL, so only its facts are used: the code is ours).

The cascade, in the firmware's units (``docs/baselines.md`` has the conversions table):

- position, 100 Hz: body-frame position errors (m, rotated by the measured yaw) to a velocity
  set point (m/s), each PID's output limited to 1.1 x 1 m/s; the set point's velocity and
  acceleration feed-forward are not used in position mode (the firmware ignores them there);
- velocity, 100 Hz: body-frame velocity errors to the roll and pitch set points (deg, limited to
  +-20 deg; the PIDs' outputs to +-22 deg) and the vertical one to the thrust
  ``u = 1000 PID_vz + 36000`` ("PWM", at least 20000, at most 65535);
- attitude, 500 Hz: roll, pitch (legacy sign: positive nose up) and yaw (error wrapped to +-180)
  errors, deg, to body-rate set points, deg/s;
- rate, 500 Hz: body-rate errors (the gyro's, deg/s, pitch negated) to the int16 roll, pitch and
  yaw commands ("PWM", +-32767); the yaw command's sign is then flipped.

For the observers (``control/interface.py``) it reports its attitude set point as the tracked
attitude and that set point's own rate, the reference's (``euler_rate_rad_s`` in attitude mode;
in position mode zero for roll and pitch, whose set points are held between the 100 Hz updates,
and ``yaw_rate_rad_s`` for yaw), with zero acceleration, as ``se3`` does.

Each PID (pid.c): ``out = kp e + ki I - kd (y_k - y_{k-1}) / dt``, ``I`` the rectangle
integral of ``e`` clamped to the loop's limit, the derivative on the measurement (no kick). On
arming and on a set-point mode change every PID restarts from the measured state.

The legacy mixer (power_distribution_quadrotor.c, motors numbered as the paper's rotors, 1
front-right to 4 front-left): ``m1 = T - r + p + y, m2 = T - r - p - y, m3 = T + r - p + y,
m4 = T + r + p - y`` with ``r, p`` half the roll and pitch commands. Each motor's "PWM" becomes a
thrust through the Crazyflie 2.0's map (Foerster 2015: ``f = a2 u^2 + a1 u + a0``, N), and the
four thrusts become the thrust and torques of eq. (5) (corrected, ``control/allocation.py``):
that is the torque command an observer corrects, and eq. (6), its exact inverse, gives back
``Omega_i = sqrt(f_i / K_F)`` when nothing saturates. The firmware's int16 truncations (a
quantisation of one "PWM", 2.6e-6 N a motor) are left out.
"""
from __future__ import annotations

import math

from dobc_sitl_shared.config import ConfigError

from .interface import Controller, gain

__all__ = ["Pid", "Loop", "DEG_PER_RAD", "to_firmware_attitude", "to_firmware_rates",
           "pwm_to_newton", "newton_to_pwm"]

DEG_PER_RAD = 180.0 / math.pi
"""The firmware's angles are degrees, its rates deg/s."""


def to_firmware_attitude(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in the firmware's units and signs from the paper's ZYX angles (rad):
    degrees, and the legacy pitch, positive nose up (``pitch = -theta``)."""
    return phi * DEG_PER_RAD, -theta * DEG_PER_RAD, psi * DEG_PER_RAD


def to_firmware_rates(p: float, q: float, r: float) -> tuple[float, float, float]:
    """The rate loop's inputs from the body rates (FLU, rad/s): deg/s, the pitch rate negated
    as the firmware feeds its gyro (``gyro.x, -gyro.y, gyro.z``)."""
    return p * DEG_PER_RAD, -q * DEG_PER_RAD, r * DEG_PER_RAD


def pwm_to_newton(u: float, thrust_map: dict) -> float:
    """One motor's thrust (N) at the "PWM" command ``u`` (0 to 65535), Foerster 2015."""
    return (thrust_map["a2"] * u + thrust_map["a1"]) * u + thrust_map["a0"]


def newton_to_pwm(f: float, thrust_map: dict) -> float:
    """The inverse of :func:`pwm_to_newton` (the positive root), "PWM"."""
    a2, a1, a0 = thrust_map["a2"], thrust_map["a1"], thrust_map["a0"]
    return (-a1 + math.sqrt(a1 * a1 + 4.0 * a2 * (f - a0))) / (2.0 * a2)


class Loop:
    """One of the firmware's PIDs (pid.c's update), in whatever units its gains have.

    Parameters
    ----------
    gains : sequence of 3 floats
        kp, ki, kd.
    dt : float
        Its period, s.
    i_limit : float
        Clamp of the integral (0: none).
    out_limit : float
        Clamp of the output (0: none).
    wrap : bool
        Error and measurement differences wrapped to +-180 (the yaw angle's loop).
    """

    __slots__ = ("kp", "ki", "kd", "dt", "i_limit", "out_limit", "wrap", "integ", "prev")

    def __init__(self, gains, dt: float, i_limit: float = 0.0, out_limit: float = 0.0,
                 wrap: bool = False):
        self.kp, self.ki, self.kd = gains
        self.dt, self.i_limit, self.out_limit, self.wrap = dt, i_limit, out_limit, wrap
        self.reset(0.0)

    def reset(self, actual: float) -> None:
        self.integ = 0.0
        self.prev = actual

    def update(self, desired: float, measured: float) -> float:
        e = desired - measured
        delta = self.prev - measured
        if self.wrap:
            e = _wrap180(e)
            delta = _wrap180(delta)
        out = self.kp * e + self.kd * delta / self.dt
        integ = self.integ + e * self.dt
        lim = self.i_limit
        if lim:
            integ = -lim if integ < -lim else lim if integ > lim else integ
        self.integ = integ
        out += self.ki * integ
        lim = self.out_limit
        if lim:
            out = -lim if out < -lim else lim if out > lim else out
        self.prev = measured
        return out


def _wrap180(a: float) -> float:
    if a > 180.0:
        return a - 360.0
    if a < -180.0:
        return a + 360.0
    return a


def _every(config: dict, key: str, dt: float) -> int:
    rate = gain(config["rates_hz"] | {"__file__": config.get("__file__")}, key, "pid")
    n = round(1.0 / (rate * dt))
    if n < 1 or abs(n * rate * dt - 1.0) > 1e-9:
        raise ConfigError(config.get("__file__", "configs/controllers/pid.yaml"),
                          f"rates_hz.{key}", f"{rate} Hz is not the control rate "
                          f"{1.0 / dt:g} Hz divided by a whole number")
    return n


class Pid(Controller):
    """The firmware's cascade (see the module docstring)."""

    name = "pid"

    def __init__(self, vehicle, config, dt):
        super().__init__(vehicle, config, dt)
        path = config.get("__file__")

        def section(key):
            if not isinstance(config.get(key), dict):
                raise ConfigError(path or "configs/controllers/pid.yaml", key, "missing section")
            return config[key] | {"__file__": path}

        self._pos_every = _every(config, "position", dt)
        self._att_every = _every(config, "attitude", dt)
        dt_pos, dt_att = self._pos_every * dt, self._att_every * dt
        pos, vel, att, rate = (section(k) for k in ("position", "velocity", "attitude", "rate"))
        xy_max = gain(pos, "vel_max_xy_m_s", "pid") * gain(pos, "vel_max_overhead", "pid")
        z_max = max(gain(pos, "vel_max_z_m_s", "pid"), 0.5) * gain(pos, "vel_max_overhead", "pid")
        i_pos, i_vel = gain(pos, "i_limit", "pid"), gain(vel, "i_limit", "pid")
        self._tilt = gain(vel, "tilt_max_deg", "pid")
        tilt_out = self._tilt * gain(vel, "tilt_overhead", "pid")
        self._thrust_scale = gain(vel, "thrust_scale", "pid")
        self._thrust_base = gain(vel, "thrust_base", "pid")
        self._thrust_min = gain(vel, "thrust_min", "pid")
        self._pwm_max = gain(config | {"__file__": path}, "pwm_max", "pid")
        tmap = section("thrust_map")
        self.thrust_map = {k: gain(tmap, k, "pid", positive=False) for k in ("a2", "a1", "a0")}
        self._pos = [Loop(gain(pos, axis, "pid", 3), dt_pos, i_pos, lim)
                     for axis, lim in (("x", xy_max), ("y", xy_max), ("z", z_max))]
        self._vel = [Loop(gain(vel, axis, "pid", 3), dt_pos, i_vel, lim)
                     for axis, lim in (("x", tilt_out), ("y", tilt_out),
                                       ("z", self._pwm_max / 2.0 / self._thrust_scale))]
        i_att, i_rate = gain(att, "i_limit", "pid", 3), gain(rate, "i_limit", "pid", 3)
        out_rate = gain(rate, "output_limit", "pid")
        self._att = [Loop(gain(att, axis, "pid", 3), dt_att, i_att[k], 0.0, wrap=axis == "yaw")
                     for k, axis in enumerate(("roll", "pitch", "yaw"))]
        self._rate = [Loop(gain(rate, axis, "pid", 3), dt_att, i_rate[k], out_rate)
                      for k, axis in enumerate(("roll", "pitch", "yaw"))]
        v = vehicle
        self._arm = v.l / math.sqrt(2.0)
        self.reset()

    def reset(self) -> None:
        self._tick = 0
        self._mode = None
        self.thrust_pwm = 0.0
        self.attitude_sp = [0.0, 0.0, 0.0]      # roll, legacy pitch, yaw, deg
        self.rate_sp = (0.0, 0.0, 0.0)          # deg/s
        self.commands = (0.0, 0.0, 0.0)         # roll, pitch, yaw "PWM", as the mixer takes them

    def _reinitialise(self, pos, attitude) -> None:
        """pid.c's reset of every loop on the measured state (controllerPidReinitialize)."""
        for loop, actual in zip(self._pos, pos):
            loop.reset(actual)
        for loop in (*self._vel, *self._rate):
            loop.reset(0.0)
        for loop, actual in zip(self._att, attitude):
            loop.reset(actual)
        self.attitude_sp[0], self.attitude_sp[1] = attitude[0], attitude[1]

    def _position(self, pos, vel, sp, yaw_deg: float) -> None:
        """Position and velocity loops (100 Hz): thrust "PWM" and roll, pitch set points."""
        c, s = math.cos(yaw_deg / DEG_PER_RAD), math.sin(yaw_deg / DEG_PER_RAD)
        px, py, pz = self._pos
        vx, vy, vz = self._vel
        pos_d = sp.pos_m
        if sp.mode == "position":
            v_bx = px.update(pos_d[0] * c + pos_d[1] * s, pos[0] * c + pos[1] * s)
            v_by = py.update(-pos_d[0] * s + pos_d[1] * c, -pos[0] * s + pos[1] * c)
        else:      # roll and pitch come from the set point: the firmware's x, y "disabled"
            v_bx = v_by = 0.0
        v_bz = pz.update(pos_d[2], pos[2])
        lim = self._tilt
        pitch = -vx.update(v_bx, vel[0] * c + vel[1] * s)
        roll = -vy.update(v_by, -vel[0] * s + vel[1] * c)
        self.attitude_sp[0] = -lim if roll < -lim else lim if roll > lim else roll
        self.attitude_sp[1] = -lim if pitch < -lim else lim if pitch > lim else pitch
        thrust = vz.update(v_bz, vel[2]) * self._thrust_scale + self._thrust_base
        thrust = max(thrust, self._thrust_min)
        self.thrust_pwm = min(max(thrust, 0.0), self._pwm_max)

    def step(self, state, sp, y_dot, rotors):
        _, pos, vel, (phi, theta, psi), (p, q, r) = state
        attitude = to_firmware_attitude(phi, theta, psi)
        if sp.mode != self._mode:
            if sp.mode not in ("position", "attitude"):
                raise ValueError(f"unknown setpoint mode {sp.mode!r}")
            self._reinitialise(pos, attitude)
            self._mode = sp.mode
        tick = self._tick
        self._tick = tick + 1
        att_tick = tick % self._att_every == 0
        if not att_tick and tick % self._pos_every:
            return self._out                  # nothing updates on this step: the last output
        if att_tick:
            yaw = sp.yaw_rad if sp.mode == "position" else sp.euler_rad[2]
            self.attitude_sp[2] = _wrap180(math.remainder(yaw * DEG_PER_RAD, 360.0))
        if tick % self._pos_every == 0:
            self._position(pos, vel, sp, attitude[2])
        if att_tick:
            if sp.mode == "attitude":
                self.attitude_sp[0], self.attitude_sp[1] = (sp.euler_rad[0] * DEG_PER_RAD,
                                                            -sp.euler_rad[1] * DEG_PER_RAD)
            self.rate_sp = tuple(loop.update(d, a) for loop, d, a
                                 in zip(self._att, self.attitude_sp, attitude))
            rates = to_firmware_rates(p, q, r)
            roll, pitch, yaw = (loop.update(d, a) for loop, d, a
                                in zip(self._rate, self.rate_sp, rates))
            self.commands = (roll, pitch, -yaw)
        f1, f2, f3, f4 = self.motor_thrusts()
        arm = self._arm
        torques = (arm * (-f1 - f2 + f3 + f4), arm * (-f1 + f2 + f3 - f4),
                   self.airframe.kappa * (-f1 + f2 - f3 + f4))
        roll_sp, pitch_sp, yaw_sp = self.attitude_sp
        target = (roll_sp / DEG_PER_RAD, -pitch_sp / DEG_PER_RAD, yaw_sp / DEG_PER_RAD)
        # The tracked attitude's own rate (as se3 reports it), not the attitude loop's rate set
        # point: UDEBC's e_dot (eq. 19) would carry the attitude PID in it and go unstable
        # (docs/baselines.md, "Why pid + udebc was unstable at hover").
        rd = tuple(sp.euler_rate_rad_s) if sp.mode == "attitude" else (0.0, 0.0, sp.yaw_rate_rad_s)
        self._out = (f1 + f2 + f3 + f4, torques, target, rd, (0.0, 0.0, 0.0))
        return self._out

    def motor_pwm(self) -> tuple[float, float, float, float]:
        """The legacy mixer's four motor commands, "PWM", clipped to [0, 65535]."""
        t = self.thrust_pwm
        roll, pitch, yaw = self.commands
        r, p = roll / 2.0, pitch / 2.0
        top = self._pwm_max
        return tuple(0.0 if m < 0.0 else top if m > top else m
                     for m in (t - r + p + yaw, t - r - p - yaw, t + r - p + yaw, t + r + p - yaw))

    def motor_thrusts(self) -> tuple[float, float, float, float]:
        """Each motor's thrust (N) through the Crazyflie 2.0's map."""
        tmap = self.thrust_map
        return tuple(pwm_to_newton(u, tmap) for u in self.motor_pwm())
