# Finding 3 of issue 13: 0 to 10 extra steps of loop delay on the trajectory scenario. At what
# delay does each observer go unstable (the line plot's dashed boundary)? Compare with each
# observer's design (the UDE's 1.6 degree phase margin at 1 ms, docs/design.md). 11 x 6 x 30 =
# 1980 flights.
# Not yet run.
name: delay
description: "Loop delay 0 to 10 steps on the trajectory scenario, every observer"
scenarios: [trajectory]
observers: all
seeds: 30
factors:
  loop_delay_steps: {from: 0, to: 10, step: 1}
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m]
