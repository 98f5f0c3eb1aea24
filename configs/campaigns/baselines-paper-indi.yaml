# Finding 1 of issue 25, INDI's part: the paper's three scenarios flown by INDI on the firmware's
# outer loops (docs/baselines.md). INDI rejects disturbances by construction and takes no
# observer, so it flies alone. 3 scenarios x 30 seeds = 90 flights.
name: baselines-paper-indi
description: "The paper's scenarios flown by INDI (no observer)"
scenarios: [attitude, waypoint, trajectory]
controllers: [indi]
observers: [none]
seeds: 30
keep_logs: failed
metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm, max_position_error_m,
          actuator_hf_rms, peak_tilt_deg]
