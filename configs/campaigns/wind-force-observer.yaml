# Finding 1 of issue 23, the force observer's part: a mean wind of 0 to 3 m/s from the West on
# the way-point scenario in wind (configs/scenarios/waypoint-wind.yaml: scenario 2a's way-points,
# disturbances and Table 1 noise, rotor drag and ground effect on, Dryden turbulence of W20 =
# 3 m/s, below MIL-HDBK-1797's light (the handbook's light and moderate levels:
# wind-force-observer-turbulence.yaml), a 1.5 m/s gust at 75 s and its return at 85 s), every
# attitude observer with the force observer off and on (FOBS_ENABLE; docs/design.md, "The force
# observer"). The mean wind's North component is set to 0, so the factor is the whole mean wind;
# its least is 0.25 m/s, not 0, because the frozen turbulence field passes the vehicle at the mean
# wind's speed (0.1 m/s at least; a calm 0.25 m/s gives 2 mN of drag, a 2 cm offset without the
# observer). 3 winds x 2 x 6 observers x 30 seeds = 1080 flights; the seed draws the noise and the
# turbulence. docs/disturbances.md publishes a run with --seeds 1 (36 flights), what the machine
# allowed.
name: wind-force-observer
description: "Mean wind 0 to 3 m/s on the way-points in wind, every observer with and without the force observer"
scenarios: [waypoint-wind]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll]
factors:
  wind.east_m_s: [0.25, 1.5, 3.0]   # not 0: the turbulence is carried by the mean wind
  wind.north_m_s: [0.0]
  force_observer: [false, true]
keep_logs: failed
metrics: [rms_position_error_m.norm, max_position_error_m, rms_attitude_error_deg.roll,
          rms_attitude_error_deg.pitch, actuator_hf_rms]
