# Finding 4 of issue 23: the ground effect during the landing of the way-point scenario. The
# same flight without and with it (waypoint.yaml, waypoint-ground-effect.yaml: the ground effect
# is the only difference), every attitude observer; the landing's last 0.15 m timed, its
# touchdown speed and any rebound (docs/metrics.md, "Response to disturbances").
# 2 scenarios x 6 observers x 30 seeds = 360 flights; docs/disturbances.md says how many seeds
# were flown.
name: ground-effect-landing
description: "The way-point scenario's landing without and with the ground effect, every observer"
scenarios: [waypoint, waypoint-ground-effect]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [landing_touchdown_speed_m_s, landing_final_descent_s, rms_position_error_m.norm]
keep_logs: failed
metrics: [landing_final_descent_s, landing_touchdown_speed_m_s, landing_rebound_m,
          rms_position_error_m.norm]
