"""``python tests/mellinger_reference.py IN.npz OUT.npz``: drone-controllers' Mellinger on
recorded states, for ``tests/test_mellinger.py``.

A program of its own because drone-controllers needs ``SCIPY_ARRAY_API=1`` set before scipy is
first imported, which a test session has done long before; setting it for the whole suite
would change how scipy dispatches everywhere. IN holds, per 500 Hz update, the state (x, v,
Euler ZYX, body rates), the set point (13 numbers, the port's ``cmd``) and the gains; OUT the
port's attitude set point (roll, pitch, yaw), thrust and four motor commands, "PWM".
"""
import os
import sys

os.environ["SCIPY_ARRAY_API"] = "1"

import numpy as np  # noqa: E402
from drone_controllers.mellinger import attitude2force_torque, state2attitude  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

MIX = np.array([[-1.0, -1.0, 1.0, 1.0], [-1.0, 1.0, 1.0, -1.0], [-1.0, 1.0, -1.0, 1.0]])


def main(src: str, dst: str) -> None:
    d = np.load(src)
    g = {k: d[k] for k in d.files}
    i_pos, i_att, prev_w = np.zeros(3), np.zeros(3), None
    rows = []
    for x, cmd in zip(g["states"], g["cmds"]):
        quat = Rotation.from_euler("ZYX", [x[8], x[7], x[6]]).as_quat()
        rpyt, i_pos = state2attitude(
            x[:3], quat, x[3:6], x[9:12], cmd, ctrl_errors=(i_pos,), ctrl_freq=500,
            mass=float(g["mass"]), kp=g["kp"], kd=g["kd"], ki=g["ki"], gravity_vec=g["gravity"],
            mass_thrust=float(g["mass_thrust"]), int_err_max=g["i_range"],
            thrust_max=float(g["pwm_max"]) / 4.0, pwm_max=float(g["pwm_max"]))
        # with thrust_max = pwm_max / 4 its thrust is massThrust x f, the "PWM" thrust
        force, torque, i_att = attitude2force_torque(
            x[:3], quat, x[3:6], x[9:12], np.array([*rpyt[:3], 4.0 * rpyt[3]]),
            prev_ang_vel=prev_w, ctrl_errors=(i_att,), ctrl_freq=500, kR=g["kR"], kw=g["kw"],
            ki_m=g["ki_m"], kd_omega=g["kd_omega"], int_err_max=g["i_range_m"],
            torque_pwm_max=g["torque_max"], thrust_max=float(g["pwm_max"]), pwm_min=0.0,
            pwm_max=float(g["pwm_max"]), L=1.0, thrust2torque=1.0, mixing_matrix=MIX)
        prev_w = x[9:12].copy()
        # thrust_max = pwm_max, L = thrust2torque = 1: force and torque are the sum and the
        # mixing matrix of the four motor commands, which the 4 x 4 system gives back
        pwm = np.linalg.solve(np.vstack([np.ones(4), MIX]), np.array([force[0], *torque]))
        rows.append([*rpyt, *pwm])
    np.save(dst, np.array(rows))


if __name__ == "__main__":
    main(*sys.argv[1:3])
