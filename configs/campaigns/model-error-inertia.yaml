# Finding 2 of issue 13 (roll inertia): the simulated vehicle with half to twice the roll inertia
# I_x the autopilot was tuned for (configs/vehicle/crazyflie2.yaml), on the trajectory scenario. Where does
# backstepping alone break, and how far does each observer extend that?
#   gcs campaign configs/campaigns/model-error-inertia.yaml --out out/model-error-inertia
# The nominal vehicle (scale 1) is not flown again: it is the delay campaign's 0-step flight and
# docs/results/metrics.json's. OEBDOBC is left out of the model-error campaigns: with the paper's
# gains it is CDOBC to four digits in every flight flown so far (docs/results.md, claim 2).
# 4 x 5 x 30 = 600 flights; docs/robustness.md publishes --seeds 1 (the seed draws only the noise).
name: model-error-inertia
description: "Roll inertia error (x0.5 to x2) on the trajectory scenario"
scenarios: [trajectory]
observers: [none, cdobc, eidbc, tddobc, udebc]
seeds: 30
factors:
  model_error.ix: [0.5, 0.75, 1.5, 2.0]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m, actuator_hf_rms,
          max_tilt_deg]
