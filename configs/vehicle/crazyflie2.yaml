# Crazyflie 2.0 nano-quadrotor: the paper's Table A1 (Förster 2015 identification).
# Units are SI. Rotors are numbered as in the paper: 1 front-right, 2 rear-right,
# 3 rear-left, 4 front-left (X configuration, Figure 1).
#
# Note on `l`: the paper's l = 0.065 m enters the mixer (eqs 5 and 6) as l/sqrt(2) = 0.046 m.
# That is the real Crazyflie's centre-to-motor distance, not its moment arm (about 0.0325 m),
# so the paper's vehicle has sqrt(2) more roll/pitch authority than the real one.
# We follow the paper by default; set l: 0.046 to model the real moment arm of 0.0325 m.
m: 0.028          # kg, mass (Table A1)
l: 0.065          # m, arm length as used in eqs 5 and 6 (Table A1)
k_f: 1.61e-8      # N s^2, thrust factor f_i = K_F Omega_i^2 (Table A1)
kappa: 0.006      # m, torque-to-thrust ratio tau_i = kappa f_i (Table A1)
ix: 16.571710e-6  # kg m^2 (Table A1)
iy: 16.655602e-6  # kg m^2 (Table A1)
iz: 29.261652e-6  # kg m^2 (Table A1)
g: 9.8            # m/s^2 (Table A1)
j: 0.0            # kg m^2, propeller inertia (Table A1: gyroscopic terms vanish)
t_rot: 0.05       # s, rotor time constant of eq. 7 (Table A1)
omega_min: 0.0    # rad/s (Table A1)
omega_max: 3050.0 # rad/s (Table A1)
u1_min: 0.07      # N, total thrust lower limit (Table A1)
u1_max: 0.71      # N, total thrust upper limit (Table A1)
tau_min: -1.0e-3  # N m, torque lower limit (Table A1)
tau_max: 1.0e-3   # N m, torque upper limit (Table A1)

# Aerodynamics: simulator only, each term turned on by a scenario's `aerodynamics:` (off by
# default; the autopilot's model stays the paper's, so every term on is also a model error).
# Equations in simulator/aerodynamics.py and docs/disturbances.md. With every term off, or these
# coefficients all zero, the plant is the paper's to the last digit.
k_d: 1.02506e-6   # N/(rad/s m/s), rotor drag in the rotor plane, H_i = -Omega_i K a_i, K = diag(k_d, k_d, k_z): RotorPy's Crazyflie (rotorpy/vehicles/crazyflie_params.py, 'k_d': 10.2506e-07), from Förster 2015's system identification
k_z: 7.553e-7     # N/(rad/s m/s), rotor drag along the rotor axis (induced inflow): RotorPy's Crazyflie 'k_z', Förster 2015
k_flap: 0.0       # N m/(rad/s m/s), rotor flapping moment: RotorPy's Crazyflie 'k_flap' is 0 (not identified); set it to study flapping
c_dx: 0.0         # N/(m/s)^2, parasitic body drag along body x: RotorPy's Crazyflie 'c_Dx' is 0 (not identified); body drag stays off until a value is set
c_dy: 0.0         # N/(m/s)^2, along body y: RotorPy's 'c_Dy', 0
c_dz: 0.0         # N/(m/s)^2, along body z: RotorPy's 'c_Dz', 0
r_rotor: 0.023    # m, rotor radius R of ground effect (Cheeseman-Bennett): half the Crazyflie 2.0's 46 mm propeller
h_rotor: 0.025    # m, rotor plane above the ground when landed: an estimate (the Crazyflie 2.0 is 29 mm tall, Bitcraze, with the propellers near the top), not a measurement

# The sensors of the imu sensing rung (simulator --sensing imu; docs/protocol.md, "HIL link, imu
# rung"; docs/design.md, "Sensor models of the imu rung"). Each number in the unit its source
# prints (the key names it), with the source; dobc_sitl_shared/config.py's load_sensors() turns
# them into SI. A scenario's `sensors:` overrides any key, and adds `noise_scale` / `bias_scale`.
# Sources: "PS" = InvenSense MPU-9250 Product Specification PS-MPU-9250A-01 rev 1.1; the LPS25H
# datasheet (STMicroelectronics DocID023722); the AK8963 datasheet (AKM); "firmware" = the
# Crazyflie firmware's sensor set-up for the CF2.0 (sensors_mpu9250_lps25h.c) and its Kalman
# filter's defaults; "Gazebo" = the IMU and magnetometer plugins PX4 SITL uses
# (rotors_simulator gazebo_imu_plugin.h, PX4 gazebo_magnetometer_plugin.h).
sensors:
  gyro:                                  # MPU-9250 gyroscope, read every 1 ms step (1 kHz, as the firmware)
    # one-sided, PS 3.1 "Rate noise spectral density"; PS 3.1's 0.1 deg/s RMS at 92 Hz agrees
    # (0.01 * sqrt(92) = 0.096)
    noise_density_deg_s_rthz: 0.01
    turn_on_bias_deg_s: 5.0              # +-, drawn uniformly per seed and axis: PS 3.1 "Initial ZRO tolerance"
    # none in the PS: Gazebo's ADIS16448 default (kDefaultAdisGyroscopeRandomWalk)
    bias_random_walk_rad_s2_rthz: 3.8785e-5
    full_scale_deg_s: 2000.0             # FS_SEL = 3 as the firmware sets it (PS 3.1)
    adc_bits: 16                         # PS 3.1; the firmware's 2 * 2000 / 65536 deg/s per LSB
    # the on-chip DLPF as the firmware selects it (MPU6500_DLPF_BW_98, DLPF_CFG = 2; the MPU-9250
    # Register Map gives 92 Hz for that setting)
    lowpass_hz: 98.0
  accel:                                 # MPU-9250 accelerometer, every 1 ms step
    noise_density_ug_rthz: 300.0         # one-sided, PS 3.2 "Noise power spectral density"
    # +-, drawn uniformly per seed and axis: PS 3.2 "Initial tolerance" of the zero-g output,
    # x and y / z
    turn_on_bias_mg: [60.0, 60.0, 80.0]
    # none in the PS: Gazebo's ADIS16448 default (kDefaultAdisAccelerometerRandomWalk)
    bias_random_walk_m_s3_rthz: 6.0e-3
    full_scale_g: 16.0                   # AFS_SEL = 3 as the firmware sets it (PS 3.2)
    adc_bits: 16                         # PS 3.2; the firmware's 2 * 16 / 65536 g per LSB
    lowpass_hz: 41.0                     # the on-chip DLPF as the firmware selects it (MPU6500_ACCEL_DLPF_BW_41)
  barometer:                             # LPS25H
    rate_hz: 25.0                        # output data rate as the firmware sets it
    noise_hpa: 0.01                      # RMS per sample: LPS25H datasheet, "High-resolution mode: 1 Pa RMS"
    resolution_hpa: 2.44140625e-4        # 1/4096 hPa: 24-bit output, 4096 LSB/hPa (LPS25H datasheet)
  magnetometer:                          # AK8963 (inside the MPU-9250)
    rate_hz: 100.0                       # continuous measurement mode 2 as the firmware sets it
    noise_density_gauss_rthz: 4.0e-4     # none in the AK8963 datasheet: Gazebo's default
    resolution_ut: 0.15                  # 16-bit output (AK8963 datasheet)
    full_scale_ut: 4912.0                # measurement range (AK8963 datasheet)
    # WMM-2025 at the default home (47.397742 N, 8.545594 E, 488 m) for 2026.0, computed with
    # pygeomag 1.1.0: declination 3.5 deg, inclination 63.5 deg, 0.484 gauss. Another place
    # needs its own (a scenario's sensors.magnetometer.earth_field_ned_gauss).
    earth_field_ned_gauss: [0.21523, 0.01334, 0.43290]
  mocap:                                 # motion capture: the imu rung's position source (ODOMETRY)
    rate_hz: 100.0                       # the issue's figure
    position_std_m: 0.01                 # white, per axis: the firmware's Kalman default for mocap position
    attitude_std_rad: 4.5e-3             # white, per Euler angle: the firmware's Kalman default for mocap attitude
    # a choice, not a measurement (one sample period); scenario sensors.mocap.latency_s or
    # simulator --mocap-latency-ms
    latency_s: 0.010
  # The Flow deck v2, the imu rung's other position source (scenario sensors.position_source: flow
  # or simulator --position-source flow; docs/sensing.md, "The Flow deck"). "firmware" here is
  # the Crazyflie firmware's flow deck drivers (flowdeck_v1v2.c, zranger2.c) and its Kalman
  # filter's flow and ToF updates (mm_flow.c, mm_tof.c), read for their numbers only.
  flow:                                  # PMW3901 optical flow sensor, looking down along body z (FRD)
    rate_hz: 100.0                       # the issue's figure; the firmware's flow task runs every 10 ms
    pixels: 35.0                         # firmware Npix (the PMW3901's 35 x 35 pixel array)
    field_of_view_deg: 42.0              # firmware: thetapix = 2 sin(42 deg / 2), "42 degrees is the angle of aperture"
    # white, per sample and axis: the firmware's flowStdFixed 2.0 times its FLOW_RESOLUTION 0.1
    # (its motion counts are 10 per pixel), the standard deviation its Kalman filter assumes
    noise_px: 0.2
    min_range_m: 0.08                    # PMW3901 datasheet: working range 80 mm to infinity
    latency_s: 0.0                       # a choice: none modelled by default
  tof:                                   # VL53L1x time-of-flight ranger, along body z (FRD) down
    rate_hz: 40.0                        # the issue's figure
    min_range_m: 0.04                    # VL53L1X datasheet: ranging from 4 cm
    max_range_m: 4.0                     # VL53L1X datasheet: up to 4 m in long distance mode
    # the firmware's zranger2 noise model: std_a at point_a growing exponentially to std_b at
    # point_b (expStdA, expPointA, expStdB, expPointB)
    std_a_m: 0.0025
    point_a_m: 2.5
    std_b_m: 0.2
    point_b_m: 4.0
    latency_s: 0.0                       # a choice: none modelled by default
