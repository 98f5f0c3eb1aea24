# Finding 3 of issue 25 (payload): faults-com-offset.yaml (docs/disturbances.md, "Faults and
# payloads") flown by the baselines that can fly its short way-point flight
# (configs/scenarios/short.yaml): the centre of mass 2 to 8 mm forward from arming, a constant
# pitch torque m g x_c, beyond the paper's torque limit (1e-3 N m) at 3.6 mm.
# Which baseline flies which scenario: the firmware PID and INDI (on the PID's outer loops) fly
# the navigator's 2 m/s way-point legs within their limits (1.1 m/s, 20 deg); Mellinger and SE(3)
# do not: the velocity step at a leg's start tips them past the 60 deg envelope with no
# disturbance at all (finding 1's way-point rows; SE(3) on short.yaml, seed 0: 62.8 deg, measured
# 2026-12-25), so they are not flown here (this scenario has no spiral counterpart).
# Observers: none only. INDI takes no observer, and on the firmware PID the four linear observers
# changed its tracking in finding 1 by 2 % at most (0.612 m, 1.65 deg on the way-points with and
# without one): its integrals in every loop reject what an observer would. (A PID + CDOBC cell
# would need a SPEC of its own: a SPEC with INDI is refused any observer but none.)
# Backstepping's cells are faults-com-offset.yaml's. 4 offsets x 2 controllers = 8 cells, x 30
# seeds = 240 flights (about 3 min a seed at the machine's 3 flights a minute).
name: baselines-faults-com-offset
description: "Centre of mass 2 to 8 mm forward from arming, the firmware PID and INDI, the short way-point flight"
scenarios: [short]
controllers: [pid, indi]
observers: [none]
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_position_error_m.norm, peak_tilt_deg]
factors:
  payload.com_offset.x_m: [0.002, 0.004, 0.006, 0.008]
keep_logs: failed
metrics: [rms_position_error_m.norm, max_position_error_m, peak_tilt_deg, control_effort_rad2_s,
          iae_attitude_deg_s.pitch]
