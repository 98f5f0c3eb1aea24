# Finding 2 of issue 13 (mass and inertia): each observer's position and attitude error on the
# trajectory scenario against mass and roll-inertia errors of -50 % to +100 % (scale factors 0.5
# to 2), crossed: where does backstepping alone break, and how far does each observer extend
# that? 3 x 3 x 6 x 30 = 1620 flights: a cluster's work; docs/robustness.md publishes --seeds 1.
# Not yet run.
name: model-error
description: "Mass x roll inertia error on the trajectory scenario, every observer"
scenarios: [trajectory]
observers: all
seeds: 30
factors:
  model_error.m: [0.5, 1.0, 2.0]
  model_error.ix: [0.5, 1.0, 2.0]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m]
