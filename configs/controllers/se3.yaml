# The geometric SE(3) controller (Lee, Leok and McClamroch, CDC 2010, "Geometric tracking
# control of a quadrotor UAV on SE(3)") as RotorPy writes it (rotorpy 3.0.0,
# rotorpy/controllers/quadrotor_control.py, SE3Control), with RotorPy's Crazyflie gains.
# RotorPy scales its gains by the mass and the inertia (F = m (-kp e_x - kd e_v + a_d + g e3),
# M = I (-kp_att e_R - kd_att e_w) + w x I w), so they are accelerations per unit error.
# The vehicle (mass, inertia, g) is this autopilot's own (configs/vehicle/crazyflie2.yaml).
kp_pos: [6.5, 6.5, 15.0]   # 1/s^2, position gain (x, y, z): SE3Control.__init__, kp_pos = [6.5, 6.5, 15]
kd_pos: [4.0, 4.0, 9.0]    # 1/s, velocity gain (x, y, z): SE3Control.__init__, kd_pos = [4.0, 4.0, 9]
kp_att: 310.0              # 1/s^2, attitude gain on e_R: rotorpy/vehicles/crazyflie_params.py, 'kp_att': 310
kd_att: 57.0               # 1/s, body-rate gain on e_w: rotorpy/vehicles/crazyflie_params.py, 'kd_att': 57.0
