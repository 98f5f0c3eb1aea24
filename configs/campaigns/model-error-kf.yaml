# Finding 2 of issue 13 (thrust coefficient): each observer against K_F errors of +-30 % on the
# trajectory scenario. 5 x 6 x 30 = 900 flights; docs/robustness.md publishes --seeds 1.
# Not yet run.
name: model-error-kf
description: "Thrust coefficient K_F error on the trajectory scenario, every observer"
scenarios: [trajectory]
observers: all
seeds: 30
factors:
  model_error.k_f: [0.7, 0.85, 1.0, 1.15, 1.3]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m]
