"""The Flow deck v2: the imu rung's other position source, an optical flow sensor and a ranger.

Both look down along the body's z axis (FRD) from the centre of mass, over flat ground at the
local frame's origin (the plant's z = 0), and each samples on its own schedule (``rate_hz``,
steps counted as the other sensors count them), waits ``latency_s`` in a delay line and is
delivered stamped with the time it was measured, as ``mocap.py`` does.

Optical flow (PMW3901, HIL_OPTICAL_FLOW). A downward camera at height ``h`` above the ground,
tilted so that its axis meets the ground at ``d = h / c`` (``c = cos(roll) cos(pitch)``, the
body z axis's component along the world's down), sees the ground point on its axis move, in its
own frame, at ``-(v + w x (0, 0, d))``; as an angular rate about the sensor's axes, MAVLink's
convention (a RH rotation of the sensor gives a positive flow, a motion along +y a negative flow
about x, along +x a positive flow about y) gives, with ``v`` and ``w`` the body velocity and
rates, FRD:

    flow_x = w_x - v_y c / h,        flow_y = w_y + v_x c / h                          (F1)

the pinhole model at the image centre of Greiff (Lund 2017, ch. 3), the one the Crazyflie's
Kalman filter predicts (in its FLU body and pixels). Each sample is the integral of (F1) over the
steps since the previous one (rectangle rule at the 1 ms step), plus white noise of
``noise_px * rad_per_px`` rad per axis; ``integrated_*gyro`` the integral of the true rates
(the PMW3901 has no gyro; the autopilot's EKF uses its own IMU, not these). Where the camera is
nearer the ground than ``min_range_m`` (or does not see it, ``c <= 0``) the sample has quality
0 and zero flow ("no valid flow"), else quality 255.

Range (VL53L1x, DISTANCE_SENSOR). The distance along the body's +z (down) to the ground,
``h / c``, plus white noise of the firmware's model ``TofParams.std_m`` at that range,
rounded to MAVLink's whole centimetres. Beyond ``max_range_m`` (or with ``c <= 0``) there is no
target: ``current_distance`` is ``max_distance + 1`` cm and ``signal_quality`` 1 (invalid);
below ``min_range_m`` the reading is sent as measured with ``signal_quality`` 1, and outside
``[min_distance, max_distance]`` a receiver discards it (PX4's rule).
"""
from __future__ import annotations

import math
from collections import deque

from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared import frames
from dobc_sitl_shared.config import FlowParams, TofParams
from dobc_sitl_shared.hil_codec import FastFrame

from .sensor_noise import Normals, steps_per_sample

__all__ = ["FlowDeck", "flow_rates", "tof_range", "body_motion"]

QUALITY_VALID = 255
SIGNAL_VALID, SIGNAL_INVALID = 100, 1       # DISTANCE_SENSOR.signal_quality (0 is "unknown")


def flow_rates(v_frd, w_frd, c: float, h_m: float) -> tuple[float, float]:
    """(F1): the flow rates about the sensor's x and y, rad/s, of body velocity ``v_frd``
    (m/s) and rates ``w_frd`` (rad/s) at height ``h_m`` with ``c`` = cos(roll) cos(pitch).

    >>> flow_rates((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, 2.0)
    (0.0, 0.5)
    """
    k = c / h_m
    return w_frd[0] - v_frd[1] * k, w_frd[1] + v_frd[0] * k


def tof_range(c: float, h_m: float) -> float:
    """The distance along the body's down axis to flat ground, m (inf when it looks up)."""
    return h_m / c if c > 0.0 else math.inf


class FlowDeck:
    """``frames(k, time_us, ...)`` at every step: the flow and range frames delivered then.

    Parameters
    ----------
    flow : FlowParams
    tof : TofParams
    flow_rng, tof_rng : numpy.random.Generator
        Each sensor's own stream: two draws per flow sample, one per range sample.
    dt : float
        The plant's step, s.
    sysid, compid : int
        The simulator's MAVLink identity.
    """

    def __init__(self, flow: FlowParams, tof: TofParams, flow_rng, tof_rng, dt: float,
                 sysid: int, compid: int):
        self.flow, self.tof = flow, tof
        self.flow_every = steps_per_sample(flow.rate_hz, dt, "the flow sensor")
        self.tof_every = steps_per_sample(tof.rate_hz, dt, "the range sensor")
        self.flow_latency_steps = round(flow.latency_s / dt)
        self.tof_latency_steps = round(tof.latency_s / dt)
        self._flow_std_rad = flow.noise_px * flow.rad_per_px
        self._dt = dt
        self._dt_us = round(dt * 1e6)
        self._ids = (sysid, compid)
        self._min_cm = round(tof.min_range_m * 100.0)
        self._max_cm = round(tof.max_range_m * 100.0)
        self._flow_frame = FastFrame(mavlink.MAVLink_hil_optical_flow_message)
        self._tof_frame = FastFrame(mavlink.MAVLink_distance_sensor_message)
        self.restart(flow_rng, tof_rng)

    def restart(self, flow_rng, tof_rng) -> None:
        """Noise from the given streams from now on; integrals and samples on their way dropped."""
        self._flow_normals = Normals(flow_rng, 2)
        self._tof_normals = Normals(tof_rng, 1)
        self._flow_line: deque = deque()
        self._tof_line: deque = deque()
        self._sums = [0.0] * 5          # flow x, y, gyro x, y, z: rad
        self._n = 0                     # steps in the sums

    def frames(self, k: int, k0: int, v_frd, w_frd, c: float, h_m: float) -> list[bytes]:
        """Integrate step ``k`` (schedules counted from ``k0``) and measure what is due; return
        the frames due for delivery now (flow before range).

        ``v_frd``, ``w_frd``: the body velocity (m/s) and rates (rad/s), FRD; ``c`` =
        cos(roll) cos(pitch); ``h_m`` the height of the sensors above the ground.
        """
        dt = self._dt
        valid = c > 0.0 and h_m / c >= self.flow.min_range_m
        s = self._sums
        if valid:
            fx, fy = flow_rates(v_frd, w_frd, c, h_m)
            s[0] += fx * dt
            s[1] += fy * dt
        s[2] += w_frd[0] * dt
        s[3] += w_frd[1] * dt
        s[4] += w_frd[2] * dt
        self._n += 1
        ks = k - k0
        if ks % self.flow_every == 0:
            self._measure_flow(k, valid)
        if ks % self.tof_every == 0:
            self._measure_range(k, tof_range(c, h_m))
        out = []
        for line in (self._flow_line, self._tof_line):
            while line and line[0][0] <= k:
                out.append(line.popleft()[1])
        return out

    def _measure_flow(self, k: int, valid: bool) -> None:
        s, n = self._sums, self._n
        if valid:
            w = self._flow_normals.next()
            std = self._flow_std_rad
            fx, fy, quality = s[0] + std * w[0], s[1] + std * w[1], QUALITY_VALID
        else:
            fx = fy = 0.0
            quality = 0
        frame = self._flow_frame.encode(*self._ids, k * self._dt_us, n * self._dt_us, fx, fy,
                                        s[2], s[3], s[4], 0, -1.0, 0, 0, quality)
        self._flow_line.append((k + self.flow_latency_steps, frame))
        self._sums = [0.0] * 5
        self._n = 0

    def _measure_range(self, k: int, range_m: float) -> None:
        tof = self.tof
        w = self._tof_normals.next()[0]
        if range_m > tof.max_range_m:
            cm, signal, var = self._max_cm + 1, SIGNAL_INVALID, 255
        else:
            std = tof.std_m(range_m)
            cm = max(0, min(65535, round((range_m + std * w) * 100.0)))
            signal = SIGNAL_VALID if range_m >= tof.min_range_m else SIGNAL_INVALID
            # the noise's and the centimetre's variance, cm^2 (255: unknown)
            var = min(254, math.ceil((std * 100.0) ** 2 + 1.0 / 12.0))
        frame = self._tof_frame.encode(
            *self._ids, (k * self._dt_us) // 1000, self._min_cm, self._max_cm, cm,
            mavlink.MAV_DISTANCE_SENSOR_LASER, 0, mavlink.MAV_SENSOR_ROTATION_PITCH_270, var,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, signal)
        self._tof_line.append((k + self.tof_latency_steps, frame))

    def describe(self) -> str:
        return (f"Flow deck: HIL_OPTICAL_FLOW {self.flow.rate_hz:g} Hz "
                f"({self.flow_latency_steps} steps latency), DISTANCE_SENSOR {self.tof.rate_hz:g} "
                f"Hz ({self.tof_latency_steps} steps latency), no motion capture")


def body_motion(s, q) -> tuple:
    """The body velocity and rates (FRD) and cos(roll) cos(pitch) of plant state ``s`` (ENU /
    FLU) with attitude quaternion ``q`` (FRD in NED)."""
    v = frames.world_to_body(*q, *frames.enu_to_ned(s[3], s[4], s[5]))
    w = frames.flu_to_frd(s[9], s[10], s[11])
    qw, qx, qy, qz = q
    c = 1.0 - 2.0 * (qx * qx + qy * qy)      # R[2][2]: the body z axis along the world's
    return v, w, c
