# Finding 2 of issue 13 (thrust coefficient): each observer against K_F errors of +-30 % on the
# trajectory scenario. 7 x 6 x 30 = 1260 flights.
# Not yet run.
name: model-error-kf
description: "Thrust coefficient K_F error on the trajectory scenario, every observer"
scenarios: [trajectory]
observers: all
seeds: 30
factors:
  model_error.k_f: {from: 0.7, to: 1.3, num: 7}
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m]
