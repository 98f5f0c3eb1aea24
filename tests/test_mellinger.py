"""``mellinger`` against ``drone-controllers`` (issue 25), an independent Python port of the
Crazyflie's Mellinger controller from the package registry (a test dependency only): over a
recorded flight, at each of the 500 Hz updates, the same state and set point give the same
attitude set point and thrust (its ``state2attitude``) and the same four motor "PWM" commands
(its ``attitude2force_torque``) within 1e-6 relative.

The port runs in a program of its own (``tests/mellinger_reference.py``: it needs
``SCIPY_ARRAY_API=1`` before scipy's first import). It is given this autopilot's numbers where
its defaults differ (``docs/baselines.md``, "mellinger against drone-controllers", explains
each): our mass and g, the firmware's kd_z = 0.4 (the port has 0.5), no minimum "PWM" (the
port clips at 7000, the idle thrust, which these flights do not reach), and, to read its motor
commands back out of its SI outputs, ``thrust_max = pwm_max`` and ``L = thrust2torque = 1``.
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
from harness import fly

from autopilot.flight_controller import FlightController, MeasuredState, Setpoint
from dobc_sitl_shared.config import load_controller, load_vehicle

REFERENCE = Path(__file__).with_name("mellinger_reference.py")


def _setpoint(t):
    if t < 1.0:
        return Setpoint(mode="position", pos_m=(0.3, -0.2, 1.2), yaw_rad=0.2)
    s = t - 1.0
    return Setpoint(mode="position", pos_m=(0.3 + 0.2 * math.sin(s), -0.2, 1.2 + 0.1 * s),
                    vel_m_s=(0.2 * math.cos(s), 0.0, 0.1), acc_m_s2=(-0.2 * math.sin(s), 0.0, 0.0),
                    yaw_rad=0.2 + 0.3 * s)


def test_mellinger_agrees_with_drone_controllers_over_a_flight(tmp_path):
    v = load_vehicle()
    config = load_controller()
    mel = config["mellinger"]
    pg, ag = mel["position"], mel["attitude"]
    run = fly(_setpoint, 1.6, controller=FlightController(v, config, observer="none",
                                                         controller="mellinger"))
    assert np.abs(run.state[-1, :3] - (0.3 + 0.2 * math.sin(0.6), -0.2, 1.26)).max() < 0.1
    probe = FlightController(v, config, observer="none", controller="mellinger")
    law = probe._law
    ours, states, cmds = [], [], []
    for k in range(len(run.t)):
        x = run.state[k]
        sp = _setpoint(float(run.t[k]))
        probe.step(MeasuredState(float(run.t[k]), tuple(x[:3]), tuple(x[3:6]), tuple(x[6:9]),
                                 tuple(x[9:12])), sp)
        if k % 2:
            continue                       # the controller updates every other step (500 Hz)
        t = law.thrust_pwm
        roll, pitch, yaw = law.commands
        pwm = np.clip([t - roll / 2 + pitch / 2 + yaw, t - roll / 2 - pitch / 2 - yaw,
                       t + roll / 2 - pitch / 2 + yaw, t + roll / 2 + pitch / 2 - yaw],
                      0.0, mel["pwm_max"])     # the legacy mixer (power_distribution)
        ours.append([*law._target, t, *pwm])
        states.append(x[:12])
        cmds.append([*sp.pos_m, *sp.vel_m_s, *sp.acc_m_s2, sp.yaw_rad, 0.0, 0.0, 0.0])
    three = lambda xy, z: np.array([xy, xy, z])        # noqa: E731
    np.savez(tmp_path / "in.npz", states=np.array(states), cmds=np.array(cmds), mass=v.m,
             gravity=np.array([0.0, 0.0, -v.g]), mass_thrust=mel["mass_thrust"],
             pwm_max=mel["pwm_max"], kp=three(pg["kp_xy"], pg["kp_z"]),
             kd=three(pg["kd_xy"], pg["kd_z"]), ki=three(pg["ki_xy"], pg["ki_z"]),
             i_range=three(pg["i_range_xy"], pg["i_range_z"]), kR=three(ag["kR_xy"], ag["kR_z"]),
             kw=three(ag["kw_xy"], ag["kw_z"]), ki_m=three(ag["ki_m_xy"], ag["ki_m_z"]),
             kd_omega=three(ag["kd_omega_rp"], 0.0),
             i_range_m=three(ag["i_range_m_xy"], ag["i_range_m_z"]),
             torque_max=np.full(3, ag["output_limit"]))
    out = tmp_path / "out.npy"
    done = subprocess.run([sys.executable, str(REFERENCE), str(tmp_path / "in.npz"), str(out)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    theirs, ours = np.load(out), np.array(ours)
    attitude = np.abs(ours[:, :3] - theirs[:, :3]).max()
    thrust = np.max(np.abs(ours[:, 3] - theirs[:, 3]) / ours[:, 3])
    pwm = np.max(np.abs(ours[:, 4:] - theirs[:, 4:]) / ours[:, 4:])
    print(f"mellinger vs drone-controllers over {len(ours)} updates: attitude set point within "
          f"{attitude:.1e} rad, thrust {thrust:.1e}, motor PWM {pwm:.1e} relative")
    assert attitude < 1e-6 and thrust < 1e-6 and pwm < 1e-6
