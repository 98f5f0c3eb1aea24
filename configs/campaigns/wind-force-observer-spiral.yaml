# Finding 1 of issue 23, the spiral's part: a mean wind of 0.25 to 3 m/s from the West on the
# spiral in wind (configs/scenarios/trajectory-wind.yaml: scenario 2b's spiral of eqs 27 to 29,
# its disturbances and Table 1 noise, rotor drag and ground effect on, Dryden turbulence of W20 =
# 3 m/s at 10 m, below MIL-HDBK-1797's light (the handbook's light and moderate levels:
# wind-force-observer-spiral-turbulence.yaml), no gust), every attitude observer with the force
# observer off and on (FOBS_ENABLE; docs/design.md, "The force observer"), as
# wind-force-observer.yaml flies the way-points. The mean wind's North component is set to 0, so
# the factor is the whole mean wind; its least is 0.25 m/s, not 0, because the frozen turbulence
# field passes the vehicle at the mean wind's speed. 3 winds x 2 x 6 observers x 30 seeds = 1080
# flights; the seed draws the noise and the turbulence. docs/disturbances.md publishes a run with
# --seeds 2 (72 flights, about 13 min a seed on one worker).
name: wind-force-observer-spiral
description: "Mean wind 0.25 to 3 m/s on the spiral in wind, every observer with and without the force observer"
scenarios: [trajectory-wind]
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
