# Finding 3 of issue 25 (the imu rung), the firmware PID's and INDI's part: sensing-claims.yaml's
# way-point scenario (docs/sensing.md) on the EKF, flown by the baselines that can fly it.
# Which baseline flies which scenario: the firmware PID and INDI (on the PID's outer loops) fly
# the navigator's 2 m/s way-point legs within their limits (1.1 m/s, 20 deg); Mellinger and SE(3)
# do not: the velocity step at a leg's start tips them past the 60 deg envelope with no
# disturbance at all (finding 1's way-point rows; SE(3) on short.yaml, seed 0: 62.8 deg, measured
# 2026-12-25), so they fly the spiral's SPEC beside this one. Observers: none only. INDI takes no
# observer, and on the firmware PID the four linear observers changed its tracking in finding 1 by
# 2 % at most (0.612 m, 1.65 deg on the way-points with and without one): its integrals in every
# loop reject what an observer would. (A PID + CDOBC cell would need a SPEC of its own: a SPEC
# with INDI is refused any observer but none.)
# Backstepping's cells are sensing-claims.yaml's EKF cells. 2 controllers = 2 cells, x 30 seeds =
# 60 flights (about a minute a seed); the seed draws the sensors' noise and turn-on biases.
name: baselines-imu-waypoint
description: "The way-points on the imu rung with the EKF: the firmware PID and INDI"
scenarios: [waypoint]
controllers: [pid, indi]
observers: [none]
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm]
factors:
  sensing: [imu]
  estimator: [ekf]
keep_logs: failed
metrics: [rms_attitude_error_deg.roll, rms_attitude_error_deg.pitch, rms_position_error_m.norm,
          disturbance_estimate_rms_error.roll, actuator_hf_rms, estimation_error.attitude_rms_deg,
          estimation_error.rate_rms_deg_s, estimation_error.position_rms_m]
