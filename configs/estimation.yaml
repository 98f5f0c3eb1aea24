# State estimation in the autopilot (autopilot/estimation/; docs/design.md, "State estimation").
# "CF": the Crazyflie firmware's default (bitcraze/crazyflie-firmware, read for the numbers only:
# sensors_mpu9250_lps25h.c, sensfusion6.c, estimator_complementary.c, kalman_core*.c);
# "design": our choice, with its reason in docs/design.md.
default: paper               # design: estimator at start-up (paper, complementary, ekf): EST_TYPE
initial_yaw_rad: 0.0         # design: yaw at start (ENU: 0 faces East, the plant's start) when no mocap attitude has come
imu:
  rate_hz: 1000.0            # CF: the MPU-9250 is read every 1 ms
  gyro_lpf_hz: 80.0          # CF: GYRO_LPF_CUTOFF_FREQ, 2-pole low-pass
  accel_lpf_hz: 30.0         # CF: ACCEL_LPF_CUTOFF_FREQ, 2-pole low-pass
  gyro_range_rad_s: 34.906585   # MPU-9250 full scale, +-2000 deg/s (FS_SEL 3, as CF sets it)
  accel_range_m_s2: 156.9064    # MPU-9250 full scale, +-16 g (AFS_SEL 3, as CF sets it)
gyro_bias:
  window_samples: 1024       # CF: SENSORS_NBR_OF_BIAS_SAMPLES
  max_std_rad_s: 7.53e-3     # CF: variance below GYRO_VARIANCE_BASE 50 LSB^2 at 4000/65536 deg/s per LSB (0.43 deg/s)
  min_time_s: 1.0            # CF: GYRO_MIN_BIAS_TIMEOUT_MS, no bias in the first second
mocap:
  max_age_s: 0.1             # design: a position measured longer ago than this is refused
divergence:
  window: 50                 # design: updates per NIS window (0.5 s of 100 Hz mocap)
  false_alarm_p: 1.0e-7      # design: chance that one check of a consistent filter trips
complementary:
  rate_hz: 250.0             # CF: ATTITUDE_UPDATE_RATE of estimator_complementary.c
  two_kp: 0.8                # CF: TWO_KP_DEF; Mahony's k_P (the firmware's "2 Kp" multiplies half the cross product)
  two_ki: 0.002              # CF: TWO_KI_DEF; Mahony's k_I, likewise
  acc_noise_m_s2_rthz: 0.5   # design: white acceleration noise density of the position Kalman filter (covers Mahony's tilt error in turns)
  position_std_m: 0.01       # CF: the Kalman filter's mocap position std, used here too
ekf:
  predict_hz: 100.0          # CF: PREDICT_RATE
  proc_acc_xy: 0.5           # CF: procNoiseAcc_xy, m/s^2, added as (sigma dt)^2 per 1 ms IMU sample
  proc_acc_z: 1.0            # CF: procNoiseAcc_z
  proc_att_rad_s: 0.1        # CF: measNoiseGyro_rollpitch and measNoiseGyro_yaw, rad/s
  position_std_m: 0.01       # CF: mocap position std
  attitude_std_rad: 4.5e-3   # CF: mocap attitude std (a pose update)
  baro_std_m: 2.0            # CF: measNoiseBaro
  use_baro: false            # CF: the barometer update is compiled out by default (KALMAN_USE_BARO_UPDATE)
  # design: the accelerometer bias's random walk, the simulated MPU-9250's figure (configs/vehicle/crazyflie2.yaml)
  accel_bias_walk_m_s3_rthz: 6.0e-3
  # The Flow deck's updates (sensors.position_source flow; docs/sensing.md, "The Flow deck"):
  # CF: flowStdFixed 2.0 x FLOW_RESOLUTION 0.1 px per 10 ms sample, at thetapix / Npix =
  # 2 sin(21 deg) / 35 = 0.020478 rad per px
  flow_std_rad: 4.0956e-3
  flow_min_height_m: 0.1     # CF: the flow update's height saturated below 0.1 m
  # CF (zranger2): the VL53L1x's std 0.0025 m at 2.5 m growing exponentially to 0.2 m at 4 m
  tof_std_a_m: 0.0025
  tof_point_a_m: 2.5
  tof_std_b_m: 0.2
  tof_point_b_m: 4.0
  tof_resolution_m: 0.01     # design: DISTANCE_SENSOR's whole centimetres, (0.01 m)^2 / 12 added to the variance
  min_cos_tilt: 0.1          # CF: the ToF update only while R22 > 0.1 (tilt below 84 deg); the flow's too (design)
  gyro_before_lowpass: true  # design: predict on the gyro before the 80 Hz low-pass (CF: after it)
  initial_std:               # CF: stdDevInitial*
    position_xy_m: 100.0
    position_z_m: 1.0
    velocity_m_s: 0.01
    roll_pitch_rad: 0.01
    yaw_rad: 0.01
    accel_bias_m_s2: 0.05    # design: left after the calibration at rest (the mocap attitude's 4.5 mrad times g)
    # design: started with no motion capture at all (the Flow deck), the horizontal bias the
    # calibration at rest cannot tell from a tilt: the MPU-9250's +-60 mg turn-on tolerance as a
    # uniform's standard deviation, 60 mg / sqrt(3), shared by the bias and the tilt it mimics
    accel_bias_no_reference_m_s2: 0.34
