# Finding 1 of issue 25, INDI's part: the paper's three scenarios flown by INDI on the firmware's
# outer loops (docs/baselines.md). INDI rejects disturbances by construction and takes no
# observer, so it flies alone. 3 scenarios x 30 seeds = 90 flights.
name: baselines-paper-indi
description: "The paper's scenarios flown by INDI (no observer)"
scenarios: [attitude, waypoint, trajectory]
controllers: [indi]
observers: [none]
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm]
keep_logs: failed
metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm, max_position_error_m,
          actuator_hf_rms, peak_tilt_deg]
