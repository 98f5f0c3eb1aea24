# Test scenario for campaigns (tests/test_campaign.py): climb to 1 m for 2 s, hold level 1 s under
# a roll disturbance step, land; with the measurement noise of Table 1, so seeds differ. About
# 5 s of simulation time.
name: tiny
description: "Test: a 3 s hop under a roll disturbance step, Table 1 noise"
kind: attitude
duration_s: 3.0
disturbance:
  roll:
    - {type: step, value: 8.0e-5, start: 1.0}
noise: {enabled: true, var_pos_m2: 0.001, var_vel_m2_s2: 0.001, hold_s: 0.1}
reference:
  climb_alt_m: 1.0
  climb_s: 2.0
  land: true
