# Finding 3 of issue 22: docs/robustness.md's loop-delay campaign (configs/campaigns/delay.yaml)
# on the imu rung with the EKF: extra steps between the controller's answer and the rotors, where
# the sensor filters (98 Hz on-chip, 80 Hz in the firmware) already cost the loop phase. 0 steps is
# finding 1's and finding 2's spiral (sensing-claims, sensing-mocap-latency at 10 ms), not flown
# again.
# 3 delays x 6 observers x 30 seeds = 540 flights (about 20 s each on this machine, alone).
name: sensing-delay
description: "Loop delay 1 to 10 steps on the spiral, imu rung with the EKF, every observer"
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
  loop_delay_steps: [1, 3, 10]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m, actuator_hf_rms,
          max_tilt_deg, estimation_error.attitude_rms_deg]
