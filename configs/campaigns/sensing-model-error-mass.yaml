# Finding 3 of issue 22: docs/robustness.md's mass-error campaign (configs/campaigns/
# model-error-mass.yaml) on the imu rung with the EKF, so that each observer's recommendation can
# be revisited where the controllers fly on the estimate and the filtered gyro. The levels are the
# paper rung's around its break (x1.25 to x1.5 there) and one light one; the observers are that
# campaign's (OEBDOBC left out there as CDOBC's twin on the paper rung; on the imu rung it is not,
# docs/sensing.md, so it is flown here).
# 3 masses x 6 observers x 30 seeds = 540 flights (about 20 s each on this machine, alone).
name: sensing-model-error-mass
description: "Mass error x0.75 to x1.5 on the spiral, imu rung with the EKF, every observer"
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
  model_error.m: [0.75, 1.25, 1.5]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m, actuator_hf_rms,
          max_tilt_deg, estimation_error.attitude_rms_deg]
