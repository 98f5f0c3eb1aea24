# Finding 1 of issue 22: the paper's claims on the imu rung, with each estimator.
#   gcs campaign configs/campaigns/sensing-claims.yaml --out out/sensing-claims [--seeds N]
# The simulator sends HIL_SENSOR (the Crazyflie 2.0's MPU-9250 and LPS25H models, motion capture
# as ODOMETRY) and the state only as ground truth; the autopilot flies on its own estimate
# (EST_TYPE: the EKF or the complementary filter). Only the noisy scenarios, as paper-claims.yaml:
# the seed draws the sensors' noise and turn-on biases there.
# 2 scenarios x 6 observers x 2 estimators x 30 seeds = 720 flights (an imu flight costs about
# 1.5 to 2 times a paper flight's wall time; docs/sensing.md says how many seeds were flown).
name: sensing-claims
description: "The paper's noisy scenarios on the imu rung, every observer, EKF and complementary filter"
scenarios: [trajectory, waypoint]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm, actuator_hf_rms]
factors:
  sensing: [imu]
  estimator: [ekf, complementary]
keep_logs: failed
metrics: [rms_attitude_error_deg.roll, rms_attitude_error_deg.pitch, rms_position_error_m.norm,
          disturbance_estimate_rms_error.roll, actuator_hf_rms, estimation_error.attitude_rms_deg,
          estimation_error.rate_rms_deg_s, estimation_error.position_rms_m]
