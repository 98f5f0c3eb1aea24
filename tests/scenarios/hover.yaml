# Test scenario: climb to 1.5 m with position setpoints, hold level there to 8 s (attitude references
# all zero, the autopilot holding the altitude), land; no disturbance, no noise. What the
# robustness factors' tests fly (tests/test_campaign_factors.py). An attitude-kind flight: its
# phases end on time, so a vehicle that sags below the set altitude (a heavier one, with no
# integral action in the position loop) still lands when the script says.
name: hover
description: "Test: hover at 1.5 m to 8 s, no disturbance, no noise"
kind: attitude
duration_s: 8.0
noise: {enabled: false}
reference:
  climb_alt_m: 1.5
  climb_s: 5.0
  land: true
