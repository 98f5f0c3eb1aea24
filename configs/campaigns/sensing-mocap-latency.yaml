# Finding 2 of issue 22, the position source's part: each observer's sensitivity to the motion
# capture's latency, 0 to 40 ms (10 ms by default, configs/vehicle/crazyflie2.yaml), on the
# spiral, on the imu rung with the EKF (which delays its update to the measurement's time).
# 4 latencies x 6 observers x 30 seeds = 720 flights; docs/sensing.md says how many were flown.
name: sensing-mocap-latency
description: "The spiral on the imu rung with the EKF, motion capture latency 0 to 40 ms, every observer"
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
  sensors.mocap.latency_s: [0.0, 0.01, 0.02, 0.04]
reuse: [sensing-claims]     # its identical flights (the default level) are copied, not flown again
keep_logs: failed
metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm, actuator_hf_rms,
          estimation_error.position_rms_m, estimation_error.attitude_rms_deg]
