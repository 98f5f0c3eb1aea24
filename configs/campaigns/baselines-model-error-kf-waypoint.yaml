# Finding 2 of issue 25 (thrust coefficient), the firmware PID's and INDI's part:
# model-error-kf.yaml's four K_F errors on the paper's way-point scenario (2a), the one they can
# fly (baselines-model-error-kf.yaml flies Mellinger and SE(3) on the spiral).
# Which baseline flies which scenario: the firmware PID and INDI (on the PID's outer loops) fly
# the navigator's 2 m/s way-point legs within their limits (1.1 m/s, 20 deg); Mellinger and SE(3)
# do not: the velocity step at a leg's start tips them past the 60 deg envelope with no
# disturbance at all (finding 1's way-point rows; SE(3) on short.yaml, seed 0: 62.8 deg, measured
# 2026-12-25), so they fly the spiral's SPEC beside this one. Observers: none only. INDI takes no
# observer, and on the firmware PID the four linear observers changed its tracking in finding 1 by
# 2 % at most (0.612 m, 1.65 deg on the way-points with and without one): its integrals in every
# loop reject what an observer would. (A PID + CDOBC cell would need a SPEC of its own: a SPEC
# with INDI is refused any observer but none.)
# Backstepping on the way-points with these errors is not in docs/robustness.md (its campaigns fly
# the spiral). 4 errors x 2 controllers = 8 cells, x 30 seeds = 240 flights (about 3 min a seed at
# the machine's 3 flights a minute); the seed draws only the noise.
name: baselines-model-error-kf-waypoint
description: "Thrust coefficient K_F error (x0.7 to x1.3) on the way-point scenario, the firmware PID and INDI"
scenarios: [waypoint]
controllers: [pid, indi]
observers: [none]
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm]
factors:
  model_error.k_f: [0.7, 0.85, 1.15, 1.3]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m, actuator_hf_rms,
          max_tilt_deg]
