# Incremental nonlinear dynamic inversion of the attitude (Smeur, Chu and de Croon, "Adaptive
# incremental nonlinear dynamic inversion for attitude control of micro air vehicles", JGCD 39(3),
# 2016), on top of the Crazyflie firmware's position and velocity loops (pid.yaml's position,
# velocity and thrust_map sections, 100 Hz). Every number here is a design choice of ours
# (docs/baselines.md gives the reasons): Smeur et al. tune for a Bebop with faster motors.
#   tau_cmd = tau_f + I (alpha_ref - Omega_dot_f)        (Smeur et al. 2016's INDI law, in torque units; the equation number not checked)
#   alpha_ref = k_rate (k_att e - Omega_f)               (their attitude and rate P loops)
# tau_f: the rotor model's applied torque (eq. 7 on the commanded speeds: the autopilot has no
# rotor-speed sensor), filtered by the same filter as the gyro (their synchronisation).
# With INDI the torque reaches the body through the rotor lag only (A(s) = 1/(T_rot s + 1)), so
# the rate loop is T_rot s^2 + s + k_rate (damping 0.58 at 15 1/s with the paper's 50 ms) and the
# attitude loop must be slower still; the firmware's velocity loop (25 deg per m/s) needs it fast.
# In one process, hovering after a (0.5, 0.3, 0.3) m step: k_att, k_rate = 3, 10 limit-cycle
# (16.5 deg), 8, 25 too (20.8 deg), 5, 15 settle (0.14 deg of tilt left after 5 s).
k_att: 5.0          # 1/s, attitude error to body-rate reference (roll, pitch, yaw)
k_rate: 15.0        # 1/s, rate error to angular-acceleration reference
filter_wn_rad_s: 50.0   # natural frequency of the second-order low-pass on gyro and torque
filter_zeta: 0.7        # its damping
