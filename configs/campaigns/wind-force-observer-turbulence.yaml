# Finding 1 of issue 23, the turbulence levels: wind-force-observer.yaml (the way-points in wind,
# configs/scenarios/waypoint-wind.yaml, every attitude observer with the force observer off and on)
# at MIL-HDBK-1797's light and moderate turbulence, W20 = 15 and 30 knots at 20 ft:
# wind.turbulence.w20_m_s 7.717 and 15.433 m/s (the key is m/s, simulator/wind.py). At the
# flight's 5 m these give sigma_u = sigma_v 1.50 and 3.00 m/s, sigma_w 0.77 and 1.54 m/s
# (L_u = 36.6 m, L_w = 5 m). The scenario's own W20 = 3 m/s, which wind-force-observer.yaml flies,
# is 5.8 knots, below the handbook's light (sigma_u 0.58 m/s). The intensities are set apart from
# the mean wind (0.25 and 3 m/s from the West, the ends of the other SPEC's range; not 0: the
# frozen turbulence field passes the vehicle at the mean wind's speed, so at 0.25 m/s its u
# component changes over tau_u = L_u / V = 146 s, a slowly wandering wind of sigma_u, and at
# 3 m/s over 12 s). 2 levels x 2 winds x 2 x 6 observers = 48 cells, x 30 seeds = 1440 flights,
# 8 h at 3 flights a minute (a seed is 48 flights, 16 min); the seed draws the noise and the
# turbulence.
name: wind-force-observer-turbulence
description: "Light and moderate turbulence (MIL-HDBK-1797) on the way-points in wind, every observer with and without the force observer"
scenarios: [waypoint-wind]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll]
factors:
  wind.turbulence.w20_m_s: [7.717, 15.433]   # 15 and 30 knots: light and moderate
  wind.east_m_s: [0.25, 3.0]
  wind.north_m_s: [0.0]
  force_observer: [false, true]
keep_logs: failed
metrics: [rms_position_error_m.norm, max_position_error_m, rms_attitude_error_deg.roll,
          rms_attitude_error_deg.pitch, actuator_hf_rms]
