# Finding 2 of issue 13 (thrust coefficient): the simulated rotors' K_F from 30 % below to 30 % above the
# one the autopilot was tuned for, on the trajectory scenario.
#   gcs campaign configs/campaigns/model-error-kf.yaml --out out/model-error-kf
# The nominal vehicle is not flown again (see model-error-mass.yaml), nor OEBDOBC.
# 4 x 5 x 30 = 600 flights; docs/robustness.md publishes --seeds 1.
name: model-error-kf
description: "Thrust coefficient K_F error (x0.7 to x1.3) on the trajectory scenario"
scenarios: [trajectory]
observers: [none, cdobc, eidbc, tddobc, udebc]
seeds: 30
factors:
  model_error.k_f: [0.7, 0.85, 1.15, 1.3]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m, actuator_hf_rms,
          max_tilt_deg]
