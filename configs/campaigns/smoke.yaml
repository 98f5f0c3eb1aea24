# The campaign a newcomer runs first: two observers, two seeds, one factor with two values, on the
# short scenario (configs/scenarios/short.yaml, about 10 s of flight): 8 flights.
#   gcs campaign configs/campaigns/smoke.yaml --out out/smoke
# See docs/campaigns.md for every key.
name: smoke
description: "Backstepping alone against TDDOBC, without disturbance and under the scenario's"
scenarios: [short]
observers: [none, tddobc]
seeds: 2
factors:
  disturbance_scale: [0.0, 1.0]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m]
