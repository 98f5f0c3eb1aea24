# Finding 1 of issue 13: the paper's claims again, over 30 seeds per cell, with confidence
# intervals: which claims hold as statistics, which were luck of seed 0.
#   gcs campaign configs/campaigns/paper-claims.yaml --out out/paper-claims
# Only the two scenarios with measurement noise: the seed draws the noise and nothing else, and
# the attitude scenario has none (Table 1's attitude case), so every seed of it is the same flight
# (checked: seeds 0 to 5 of `none` and `cdobc` gave the same metrics to the last digit,
# docs/robustness.md). Its claims rest on one deterministic flight each (docs/results.md).
# 2 x 6 x 30 = 360 flights (about 20 s of wall time each on this 2-core machine, two at a time:
# two hours; docs/robustness.md publishes what one session flew, say which).
name: paper-claims
description: "The paper's noisy scenarios (way-points, spiral), every observer, 30 seeds"
scenarios: [trajectory, waypoint]
observers: all
seeds: 30
keep_logs: failed
metrics: [rms_attitude_error_deg.roll, rms_attitude_error_deg.pitch, rms_position_error_m.norm,
          disturbance_estimate_rms_error.roll, actuator_hf_rms]
