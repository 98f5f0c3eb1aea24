"""``se3`` against RotorPy's ``SE3Control`` (issue 25): the same state and setpoint give the same
rotor speeds within 1e-9 relative, over a recorded flight.

RotorPy (a test dependency only, pyproject's ``test`` extra) is given this autopilot's vehicle:
its mass and inertias, rotors at ``(+-l/sqrt 2, +-l/sqrt 2)`` in the paper's numbering (1
front-right, 2 rear-right, 3 rear-left, 4 front-left) with yaw directions ``- + - +`` (eq. 5
corrected), ``k_eta = K_F``, ``k_m = kappa K_F``, and g of Table A1 (RotorPy's own is 9.81).
Its mixer is then eq. (6), and its speeds are compared where nothing saturates (RotorPy has no
limits; the allocation's are Table A1's).
"""
from __future__ import annotations

import math

import numpy as np
from harness import fly
from rotorpy.controllers import quadrotor_control as rotorpy
from scipy.spatial.transform import Rotation

from autopilot.flight_controller import FlightController, MeasuredState, Setpoint
from dobc_sitl_shared.config import load_controller, load_vehicle


def _rotorpy_for(v):
    a = v.l / math.sqrt(2.0)
    params = {"mass": v.m, "Ixx": v.ix, "Iyy": v.iy, "Izz": v.iz, "Ixy": 0.0, "Ixz": 0.0,
              "Iyz": 0.0, "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0, "num_rotors": 4,
              "rotor_pos": {"r1": np.array([a, -a, 0.0]), "r2": np.array([-a, -a, 0.0]),
                            "r3": np.array([-a, a, 0.0]), "r4": np.array([a, a, 0.0])},
              "rotor_directions": np.array([-1, 1, -1, 1]),
              "rotor_speed_min": v.omega_min, "rotor_speed_max": v.omega_max,
              "k_eta": v.k_f, "k_m": v.kappa * v.k_f, "k_d": 0.0, "k_z": 0.0, "k_flap": 0.0,
              "tau_m": v.t_rot, "kp_att": 310.0, "kd_att": 57.0}
    ctrl = rotorpy.SE3Control(params)
    ctrl.g = v.g
    return ctrl


def _setpoint(t):
    """A way-point step, then a moving reference with feed-forward and a yaw turn."""
    if t < 1.5:
        return Setpoint(mode="position", pos_m=(0.3, -0.2, 1.2), yaw_rad=0.0)
    s = t - 1.5
    return Setpoint(mode="position", pos_m=(0.3 + 0.2 * math.sin(s), -0.2, 1.2 + 0.1 * s),
                    vel_m_s=(0.2 * math.cos(s), 0.0, 0.1), acc_m_s2=(-0.2 * math.sin(s), 0.0, 0.0),
                    yaw_rad=0.3 * s, yaw_rate_rad_s=0.3)


def test_se3_gives_rotorpys_rotor_speeds_over_a_flight():
    v = load_vehicle()
    fc = FlightController(v, load_controller(), observer="none", controller="se3")
    run = fly(_setpoint, 3.0, controller=fc)
    assert np.abs(run.state[-1, :3] - (0.3 + 0.2 * math.sin(1.5), -0.2, 1.35)).max() < 0.05
    ref = _rotorpy_for(v)
    probe = FlightController(v, load_controller(), observer="none", controller="se3")
    compared = 0
    worst = 0.0
    for k in range(0, len(run.t), 7):
        x = run.state[k]
        t = float(run.t[k])
        sp = _setpoint(t)
        state = {"x": x[:3], "v": x[3:6], "w": x[9:12],
                 "q": Rotation.from_euler("ZYX", [x[8], x[7], x[6]]).as_quat()}
        flat = {"x": np.array(sp.pos_m), "x_dot": np.array(sp.vel_m_s),
                "x_ddot": np.array(sp.acc_m_s2), "x_dddot": np.zeros(3),
                "x_ddddot": np.zeros(3), "yaw": sp.yaw_rad, "yaw_dot": sp.yaw_rate_rad_s}
        out = ref.update(t, state, flat)
        expected = out["cmd_motor_speeds"]
        ours = probe.step(MeasuredState(t, tuple(x[:3]), tuple(x[3:6]), tuple(x[6:9]),
                                        tuple(x[9:12])), sp)
        unsaturated = (v.u1_min < out["cmd_thrust"] < v.u1_max
                       and np.all(np.abs(out["cmd_moment"]) < v.tau_max)
                       and np.all(expected > v.omega_min) and np.all(expected < v.omega_max))
        if unsaturated:
            compared += 1
            worst = max(worst, float(np.max(np.abs(np.array(ours) - expected) / expected)))
    assert compared > 0.9 * len(range(0, len(run.t), 7))
    print(f"se3 vs RotorPy: {compared} states compared, worst relative difference {worst:.2e}")
    assert worst < 1e-9, worst
