# A short way-point flight for smoke tests and first campaigns (not one of the paper's): take off
# to 2 m, one way-point 1 m East held 2 s under a roll disturbance step, land. The 1 m acceptance
# radius lets backstepping alone (whose steady roll error under the step holds it tens of
# centimetres off the way-point) complete the mission too. About 12 s of simulation time, a few
# seconds of wall time at --speed max on an idle machine. Noise of Table 1.
name: short
description: "Short smoke-test flight: one way-point under a roll disturbance step"
kind: waypoint
duration_s: 12.0
disturbance:
  roll:
    - {type: step, value: 8.0e-5, start: 2.0}
noise: {enabled: true, var_pos_m2: 0.001, var_vel_m2_s2: 0.001, hold_s: 0.1}   # Table 1
reference:
  takeoff_alt_m: 2.0
  waypoints:
    - {enu_m: [1.0, 0.0, 2.0], hold_s: 2.0, acceptance_m: 1.0}
  land: true
