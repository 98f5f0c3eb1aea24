# Scenario 2a of the paper (waypoint.yaml) with the ground effect on (issue 23, finding 4): each
# rotor's thrust grows by 1 / (1 - (R / 4 z_i)^2) near the ground (Cheeseman and Bennett 1955,
# clamped at 4/3 within R/2; docs/disturbances.md), the other aerodynamic terms off. Everything
# else is waypoint.yaml's, so the two fly the same noise and disturbances seed by seed and differ
# only in the last centimetres of the landing (and the take-off's first).
# Scenario 2a of the paper (section 3.1): way-points that change one axis at a time, under
# matched disturbance torques and the measurement noise of Table 1, 140 s.
#
# Flown as a MAVLink mission (take-off, way-points with hold times, land), uploaded by the
# ground station in global coordinates about `home` (frame GLOBAL_RELATIVE_ALT, as QGroundControl
# does). Scenario time t = 0 at arming (see attitude.yaml).
#
# Disturbances of Figure 14's kind (its values are not printed): steps and a slow sine on all three
# axes, at most 1.4e-4 N m in sum (14 % of tau_max). Backstepping alone then keeps a roll error of
# about 8 deg, which the position loop (eqs 24-26, no integral action) turns into a steady position
# error of g * 0.14 rad / (K_p K_v) = 0.46 m: it follows the way-points only approximately.
name: waypoint-ground-effect
description: "Paper scenario 2a with the ground effect on (finding 4 of issue 23)"
kind: waypoint
duration_s: 140.0
disturbance:
  roll:
    - {type: step, value: 8.0e-5, start: 15.0, end: 125.0}
    - {type: sine, amplitude: 3.0e-5, frequency_hz: 0.2, start: 60.0, end: 100.0}
  pitch:
    - {type: step, value: -6.0e-5, start: 30.0, end: 110.0}
  yaw:
    - {type: step, value: 4.0e-5, start: 45.0, end: 130.0}
aerodynamics: {rotor_drag: false, body_drag: false, ground_effect: true}
noise: {enabled: true, var_pos_m2: 0.001, var_vel_m2_s2: 0.001, hold_s: 0.1}   # Table 1
reference:
  takeoff_alt_m: 5.0
  # ENU metres about home; each changes one axis of the previous one.
  waypoints:
    - {enu_m: [5.0, 0.0, 5.0], hold_s: 20.0, acceptance_m: 0.3}
    - {enu_m: [5.0, 5.0, 5.0], hold_s: 20.0, acceptance_m: 0.3}
    - {enu_m: [0.0, 5.0, 5.0], hold_s: 20.0, acceptance_m: 0.3}
    - {enu_m: [0.0, 5.0, 8.0], hold_s: 20.0, acceptance_m: 0.3}
    - {enu_m: [0.0, 0.0, 8.0], hold_s: 20.0, acceptance_m: 0.3}
  land: true
