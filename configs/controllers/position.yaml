# Horizontal position loop, eqs (24) to (26) (section 3.1), and the filter that differentiates
# the phi_d, theta_d it produces (autopilot/control/command_filter.py).
gains:
  kp_x: 1.0   # K_x of eq. 26 (section 3.1: K_p = 1), 1/s
  kp_y: 1.0   # K_y of eq. 26 (section 3.1: K_p = 1), 1/s
  kv_x: 3.0   # K_vx of eq. 25 (section 3.1: K_vp = 3), 1/s
  kv_y: 3.0   # K_vy of eq. 25 (section 3.1: K_vp = 3), 1/s
tilt_max_rad: 0.5   # design: limit on phi_d, theta_d (29 deg); the paper's trajectory needs ~17 deg
command_filter:
  wn_rad_s: 20.0    # design: natural frequency, rad/s (lag 2 zeta / wn = 0.1 s)
  zeta: 1.0         # design: critically damped, no overshoot of phi_d, theta_d
