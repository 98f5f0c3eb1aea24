"""A simulator written for PX4 SITL flies our autopilot (issue 22, "Interoperability").

The simulator here is written in the test and speaks only PX4's sensor-level interface, over
TCP as PX4 SITL does: it serves a TCP port, the autopilot connects to it (``autopilot
--sim-tcp``, ``autopilot/hil_tcp.py``), and MAVLink frames flow back to back on the stream. Each
1 ms step the simulator sends HIL_STATE_QUATERNION (ground truth, which places home), every 10th
step the motion capture as ODOMETRY (``estimator_type`` MOCAP), then HIL_SENSOR (``fields_updated``
accel 7 | gyro 56), and integrates the step only after the HIL_ACTUATOR_CONTROLS with the same
``time_usec`` (lockstep on HIL_SENSOR time). The plant is the project's model (eqs 1 to 7, RK4);
the sensors are exact (no noise, no bias; the IMU feels the ground's push at touchdown, spread
over 10 ms as a physics engine's contact would, within the accelerometer's 16 g), the motion
capture has no latency. A ground station
sets the EKF, waits for its calibration, and flies a mission: take-off to 1 m, a way-point 1 m
North held 2 s, land. Checked on the simulator's own truth: it flies over a second within 5 cm
of 1 m and holds the way-point within 10 cm for most of its 2 s hold, every answer was in
lockstep, no divergence is reported, and the vehicle lands below the way-point and disarms.
"""
from __future__ import annotations

import socket
import threading

import numpy as np
from pymavlink.dialects.v20 import common as mavlink
from sitl import ARMED, AUTO, MISSION, Client, Sitl

from dobc_sitl_shared import frames
from dobc_sitl_shared.config import load_scenario, load_vehicle
from dobc_sitl_shared.protocol import rate_param
from gcs_tools.mission_files import MissionItem, item_to_message
from simulator.plant import Plant

VEHICLE = load_vehicle()
HOME = (47.397742, 8.545594, 488.0)
ALT_M, NORTH_M = 1.0, 1.0
MAX_STEPS = 40_000               # 40 s of simulation time at most
DT = 0.001
PUSH_STEPS = 10                  # a touchdown's push spread over 10 ms, within the IMU's 16 g


class Px4Peer(threading.Thread):
    """The PX4-style simulator: a TCP server, one autopilot, lockstep on HIL_SENSOR."""

    def __init__(self):
        super().__init__(daemon=True)
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.plant = Plant(VEHICLE)
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=51)
        self.parser = mavlink.MAVLink(None)
        self.truth = []              # (t_s, x, y, z ENU) every 10 ms
        self.stale = 0               # answers for neither this step nor the one before
        self.steps = 0
        self.error = None
        self.stop = False
        self.push = None             # [steps left, per-step (dv ENU, droll, dpitch) / s]

    def run(self):
        try:
            self.server.settimeout(30.0)
            conn, _ = self.server.accept()
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conn.settimeout(5.0)
            with conn:
                for k in range(MAX_STEPS):
                    if self.stop:
                        break
                    conn.sendall(self._batch(k))
                    controls = self._answer(conn, k * 1000)
                    omega = [c * VEHICLE.omega_max for c in controls[:4]]
                    self.plant.step(omega, self.plant.zero_input)
                    self.steps = k + 1
        except Exception as exc:     # the test thread reports it (not the autopilot's stop)
            if not self.stop:
                self.error = exc

    def _batch(self, k: int) -> bytes:
        s, mav, t_us = self.plant.state, self.mav, k * 1000
        roll, pitch, yaw = frames.euler_enu_flu_to_ned_frd(s[6], s[7], s[8])
        q = frames.euler_to_quat(roll, pitch, yaw)
        ned = frames.enu_to_ned(s[0], s[1], s[2])
        vel = frames.enu_to_ned(s[3], s[4], s[5])
        rates_flu = [s[9], s[10], s[11]]
        impulse, self.plant.contact_impulse = self.plant.contact_impulse, None
        if impulse is not None:      # a touchdown: the ground's push, felt over PUSH_STEPS
            self.push = [PUSH_STEPS, [v / (PUSH_STEPS * DT) for v in impulse]]
        push = None
        if self.push is not None:
            push = self.push[1]
            rates_flu[0] += push[3]
            rates_flu[1] += push[4]
            self.push[0] -= 1
            if not self.push[0]:
                self.push = None
        rates = frames.flu_to_frd(*rates_flu)
        lat, lon, alt = frames.ned_to_geodetic(*ned, *HOME)
        out = mav.hil_state_quaternion_encode(
            t_us, list(q), *rates, round(lat * 1e7), round(lon * 1e7), round(alt * 1e3),
            *(int(round(v * 100.0)) for v in vel), 0, 0, 0, 0, 0).pack(mav)
        if k % 10 == 0:
            self.truth.append((k * 1e-3, s[0], s[1], s[2]))
            nan21 = [float("nan")] * 21
            out += mav.odometry_encode(
                t_us, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD, *ned, list(q),
                *[float("nan")] * 6, nan21, nan21, 0, mavlink.MAV_ESTIMATOR_TYPE_MOCAP,
                100).pack(mav)
        d = self.plant._f(s, s[12:16], self.plant.zero_input)
        if s[2] <= 0.0 and d[5] <= 0.0:
            f = (0.0, 0.0, -VEHICLE.g)          # resting: the ground's reaction
        else:
            f = frames.world_to_body(*q, *frames.enu_to_ned(d[3], d[4], d[5] + VEHICLE.g))
        if push is not None:
            felt = frames.world_to_body(*q, *frames.enu_to_ned(*push[:3]))
            f = tuple(a + b for a, b in zip(f, felt))
        out += mav.hil_sensor_encode(t_us, *f, *rates, 0.2, 0.0, 0.4, 955.98, 0.0, 488.0 + s[2],
                                     20.0, 7 | 56, 0).pack(mav)
        return out

    def _answer(self, conn, t_us: int):
        while True:
            data = conn.recv(4096)
            if not data:
                raise ConnectionError("the autopilot closed the TCP link")
            for msg in self.parser.parse_buffer(data) or []:
                if msg.get_type() != "HIL_ACTUATOR_CONTROLS":
                    continue
                if msg.time_usec == t_us:
                    return msg.controls
                if msg.time_usec != t_us - 1000:    # the step before's, answered twice: the
                    self.stale += 1                 # t = 0 batch is answered before the rung is known


def _mission():
    scenario = load_scenario("waypoint")
    home = (scenario.home["lat_deg"], scenario.home["lon_deg"], scenario.home["alt_m"])
    assert home == HOME
    wp = frames.ned_to_geodetic(NORTH_M, 0.0, 0.0, *home)
    frame = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    return [
        MissionItem(seq=0, frame=frame, command=mavlink.MAV_CMD_NAV_TAKEOFF, x=home[0], y=home[1],
                    z=ALT_M, current=1),
        MissionItem(seq=1, frame=frame, command=mavlink.MAV_CMD_NAV_WAYPOINT, param1=2.0,
                    param2=0.1, x=wp[0], y=wp[1], z=ALT_M),
        MissionItem(seq=2, frame=frame, command=mavlink.MAV_CMD_NAV_LAND, x=wp[0], y=wp[1], z=0.0),
    ]


def test_a_px4_style_simulator_over_tcp_flies_a_hover_and_a_waypoint(tmp_path):
    peer = Px4Peer()
    peer.start()
    sitl = Sitl(tmp_path, scenario="waypoint")
    sitl.start_autopilot("--sim-tcp", f"127.0.0.1:{peer.port}")
    client = None
    try:
        client = Client(sitl)
        client.wait(lambda: client.link.heartbeat is not None and client.sys_status is not None,
                    "heartbeat and SYS_STATUS", None, 30.0)
        client.link.param_set(rate_param(0), 0)
        assert client.link.param_set("EST_TYPE", 2) == 2
        old = client.sys_status
        client.wait(lambda: client.sys_status is not old
                    and client.sys_status.onboard_control_sensors_health
                    & mavlink.MAV_SYS_STATUS_PREARM_CHECK, "the EKF calibrated", 5.0)
        items = _mission()
        client.link.mission_upload([item_to_message(i) for i in items])
        client.link.arm()
        client.link.set_mode(AUTO, MISSION)
        client.wait(lambda: len(client.link.reached) >= len(items), "the mission's last item",
                    30.0)
        client.wait_heartbeat(lambda hb: not hb.base_mode & ARMED, "disarmed after landing",
                              sim_s=10.0)
        texts = " ".join(client.link.texts)
        assert "diverged" not in texts, texts
    finally:
        peer.stop = True
        if client is not None:
            client.close()
        sitl.stop()
        peer.join(5.0)
    assert peer.error is None, f"{peer.error!r}\n{sitl.logs()}"
    assert peer.stale == 0
    truth = np.array(peer.truth)          # every 10 ms
    t, x, y, z = truth.T
    hovering = np.abs(z - ALT_M) < 0.05
    at_wp = np.hypot(np.hypot(x, y - NORTH_M), z - ALT_M) < 0.1
    print(f"PX4 peer: {peer.steps} steps; {hovering.sum() * 0.01:.2f} s within 5 cm of the hover "
          f"altitude, {at_wp.sum() * 0.01:.2f} s within 10 cm of the way-point; highest "
          f"{z.max():.3f} m; landed at z {z[-1]:.3f} m, {np.hypot(x[-1], y[-1] - NORTH_M):.3f} m "
          "from below the way-point")
    assert hovering.sum() * 0.01 > 1.2
    assert at_wp.sum() * 0.01 > 0.8                 # of the 2 s hold (1.08 s when written)
    assert z.max() < ALT_M + 0.15
    assert z[-1] < 0.01 and np.hypot(x[-1], y[-1] - NORTH_M) < 0.15
