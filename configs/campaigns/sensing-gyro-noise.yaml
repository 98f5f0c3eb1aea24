# Finding 2 of issue 22, the gyro's part: each observer's sensitivity to the gyro's noise
# density, x0.5 to x4 of the MPU-9250's 0.01 deg/s/sqrt(Hz) (configs/vehicle/crazyflie2.yaml),
# on the spiral, on the imu rung with the EKF: where each observer stops being worth having.
# 4 densities x 6 observers x 30 seeds = 720 flights; docs/sensing.md says how many were flown.
name: sensing-gyro-noise
description: "The spiral on the imu rung with the EKF, the gyro's noise density x0.5 to x4, every observer"
scenarios: [trajectory]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm, actuator_hf_rms]
factors:
  sensing: [imu]
  estimator: [ekf]
  sensors.gyro.noise_density_deg_s_rthz: [0.005, 0.01, 0.02, 0.04]
reuse: [sensing-claims]     # its identical flights (the default level) are copied, not flown again
keep_logs: failed
metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm, actuator_hf_rms,
          disturbance_estimate_rms_error.roll, estimation_error.rate_rms_deg_s]
