# Finding 1 of issue 13: the paper's five claims again, over 30 seeds per cell, with confidence
# intervals: which claims hold as statistics, which were luck of seed 0. 3 x 6 x 30 = 540 flights
# (a 140 s flight took 29 s of wall time on an idle core for docs/results/metrics.json: over two
# hours on two cores; give it a cluster). Not yet run.
#   gcs campaign configs/campaigns/paper-claims.yaml --out out/paper-claims
name: paper-claims
description: "The paper's three scenarios, every observer, 30 seeds"
scenarios: [attitude, waypoint, trajectory]
observers: all
seeds: 30
keep_logs: failed
metrics: [rms_attitude_error_deg.roll, rms_attitude_error_deg.pitch, rms_position_error_m.norm,
          disturbance_estimate_rms_error.roll, actuator_hf_rms]
