# Finding 3 of issue 25 (the imu rung): sensing-claims.yaml's spiral (docs/sensing.md) flown by
# the baselines that can fly it, on the EKF: the simulator sends HIL_SENSOR (the MPU-9250 and
# LPS25H models, motion capture as ODOMETRY) and the autopilot flies on its own estimate. The
# complementary filter is left out (the EKF is the one docs/sensing.md recommends).
# Which baseline flies which scenario: Mellinger and SE(3) fly the spiral (eqs 27 to 29) with its
# feed-forward; the firmware PID and INDI (the PID's outer loops) cannot, within the firmware's
# published limits (1.1 m/s, 20 deg) they lag it by 15.8 m and leave the envelope whatever the
# model (docs/baselines.md, "The spiral through the SITL"): they fly the same factor on the
# way-point scenario instead (the -waypoint SPEC beside this one). Observers: none (a baseline as
# its own design flies it) and CDOBC for the four linear observers, whose tracking on a baseline
# agreed within 1.5 % in finding 1 (docs/baselines.md); UDEBC is left out: it replaces the
# controller's attitude law (eq. 19), so its loop is the same on every controller (se3 + udebc and
# pid + udebc have the same spectral radius at hover as backstepping + udebc's 22.5 Hz mode), and
# its robustness is the one the backstepping campaign flew.
# Backstepping's cells are sensing-claims.yaml's EKF cells. 2 controllers x 2 observers = 4 cells,
# x 30 seeds = 120 flights (an imu flight costs about 1.5 to 2 times a paper flight's wall time:
# about 2 min a seed); the seed draws the sensors' noise and turn-on biases.
name: baselines-imu
description: "The spiral on the imu rung with the EKF: Mellinger and SE(3) alone and with CDOBC"
scenarios: [trajectory]
controllers: [mellinger, se3]
observers: [none, cdobc]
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
