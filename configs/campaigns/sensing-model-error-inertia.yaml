# Finding 3 of issue 22: docs/robustness.md's roll-inertia campaign (configs/campaigns/
# model-error-inertia.yaml) on the imu rung with the EKF. Inertia is the axis two of that page's
# recommendations rest on: EIDBC "only where the real vehicle has no more roll inertia than its
# model", UDEBC "the least sensitive to inertia error". The levels are one on each side of the
# model and the heaviest of the paper rung's campaign (x0.75, x1.5, x2; x1 is sensing-claims'
# spiral, not flown again); every observer (OEBDOBC is no longer CDOBC's twin on this rung,
# docs/sensing.md).
# 3 inertias x 6 observers x 30 seeds = 540 flights (about 20 s each on this machine, alone).
name: sensing-model-error-inertia
description: "Roll inertia error x0.75 to x2 on the spiral, imu rung with the EKF, every observer"
scenarios: [trajectory]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm, actuator_hf_rms]
factors:
  sensing: [imu]
  estimator: [ekf]
  model_error.ix: [0.75, 1.5, 2.0]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m, actuator_hf_rms,
          max_tilt_deg, estimation_error.attitude_rms_deg]
