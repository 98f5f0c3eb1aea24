# Finding 3 of issue 25 (wind), the firmware PID's and INDI's part: wind-force-observer.yaml
# (docs/disturbances.md) flown by the baselines that can fly its way-points
# (configs/scenarios/waypoint-wind.yaml: scenario 2a's way-points, rotor drag and ground effect
# on, light Dryden turbulence, a 1.5 m/s gust at 75 s), the same three mean winds from the West.
# The force observer (FOBS_ENABLE) is backstepping's position loop's only: not a factor here.
# Which baseline flies which scenario: the firmware PID and INDI (on the PID's outer loops) fly
# the navigator's 2 m/s way-point legs within their limits (1.1 m/s, 20 deg); Mellinger and SE(3)
# do not: the velocity step at a leg's start tips them past the 60 deg envelope with no
# disturbance at all (finding 1's way-point rows; SE(3) on short.yaml, seed 0: 62.8 deg, measured
# 2026-12-25), so they fly the spiral's SPEC beside this one. Observers: none only. INDI takes no
# observer, and on the firmware PID the four linear observers changed its tracking in finding 1 by
# 2 % at most (0.612 m, 1.65 deg on the way-points with and without one): its integrals in every
# loop reject what an observer would. (A PID + CDOBC cell would need a SPEC of its own: a SPEC
# with INDI is refused any observer but none.)
# Backstepping's cells are wind-force-observer.yaml's. 3 winds x 2 controllers = 6 cells, x 30
# seeds = 180 flights (about 2 min a seed at the machine's 3 flights a minute); the seed draws the
# noise and the turbulence.
name: baselines-wind-waypoint
description: "Mean wind 0.25 to 3 m/s on the way-points in wind, the firmware PID and INDI"
scenarios: [waypoint-wind]
controllers: [pid, indi]
observers: [none]
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm]
factors:
  wind.east_m_s: [0.25, 1.5, 3.0]   # not 0: the turbulence is carried by the mean wind
  wind.north_m_s: [0.0]
keep_logs: failed
metrics: [rms_position_error_m.norm, max_position_error_m, rms_attitude_error_deg.roll,
          rms_attitude_error_deg.pitch, actuator_hf_rms]
