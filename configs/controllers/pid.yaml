# The Crazyflie firmware's cascaded PID controller (controller "pid"; docs/baselines.md), in the
# firmware's own units, converted explicitly by autopilot/control/pid.py. Facts read from
# bitcraze/crazyflie-firmware (GPL; commit 2a18fc29, 2026-08-21), no code taken:
#   "cf2" = src/platform/interface/platform_defaults_cf2.h, "pos" = src/modules/src/controller/
#   position_controller_pid.c, "att" = .../attitude_pid_controller.c, "pid" = src/utils/src/pid.c
#   and src/utils/interface/pid.h, "stab" = src/modules/interface/stabilizer_types.h.
# Each PID: [kp, ki, kd]; output = kp e + ki int(e) - kd d(measured)/dt (pid.c), integral
# clamped to +-i_limit. kff is 0 for every loop in cf2, so it is left out.
rates_hz:
  position: 100          # POSITION_RATE = RATE_100_HZ (stab); position and velocity loops
  attitude: 500          # ATTITUDE_RATE = RATE_500_HZ (stab); attitude and rate loops
position:                # m -> m/s
  x: [2.0, 0.0, 0.0]     # PID_POS_X_KP/KI/KD (cf2): (m/s)/m, (m/s)/(m s), (m/s) s/m
  y: [2.0, 0.0, 0.0]     # PID_POS_Y_* (cf2)
  z: [2.0, 0.5, 0.0]     # PID_POS_Z_* (cf2)
  i_limit: 5000.0        # DEFAULT_PID_INTEGRATION_LIMIT (pid.h): pos never sets its own, m s
  vel_max_xy_m_s: 1.0    # PID_POS_VEL_X_MAX, PID_POS_VEL_Y_MAX (cf2), m/s
  vel_max_z_m_s: 1.0     # PID_POS_VEL_Z_MAX (cf2), m/s; pos uses max(this, 0.5)
  vel_max_overhead: 1.10 # velMaxOverhead (pos): the position PIDs' output limit is 1.1 x the maximum
velocity:                # m/s -> deg (x, y) and -> 1000 "PWM" (z)
  x: [25.0, 1.0, 0.0]    # PID_VEL_X_* (cf2): deg/(m/s), deg/m, deg/(m/s^2)
  y: [25.0, 1.0, 0.0]    # PID_VEL_Y_* (cf2)
  z: [25.0, 15.0, 0.0]   # PID_VEL_Z_* (cf2): thrustScale (1000 PWM) per m/s, per m, per m/s^2
  i_limit: 5000.0        # DEFAULT_PID_INTEGRATION_LIMIT (pid.h), m
  tilt_max_deg: 20.0     # PID_VEL_ROLL_MAX, PID_VEL_PITCH_MAX (cf2): roll and pitch set points, deg
  tilt_overhead: 1.10    # rpLimitOverhead (pos): the x, y velocity PIDs' output limit, 1.1 x 20 deg
  thrust_scale: 1000.0   # thrustScale (pos): "PWM" per unit of the vz PID's output
  thrust_base: 36000.0   # PID_VEL_THRUST_BASE (cf2): "PWM", the approximate hover thrust
  thrust_min: 20000.0    # PID_VEL_THRUST_MIN (cf2): "PWM"
attitude:                # deg -> deg/s
  roll: [6.0, 3.0, 0.0]      # PID_ROLL_KP/KI/KD (cf2)
  pitch: [6.0, 3.0, 0.0]     # PID_PITCH_* (cf2), on the legacy pitch (positive nose up)
  yaw: [6.0, 1.0, 0.35]      # PID_YAW_* (cf2), the error wrapped to +-180 deg
  i_limit: [20.0, 20.0, 360.0]   # PID_ROLL/PITCH/YAW_INTEGRATION_LIMIT (cf2), deg s
rate:                    # deg/s -> "PWM" (int16 roll, pitch, yaw commands of the legacy mixer)
  roll: [250.0, 500.0, 2.5]      # PID_ROLL_RATE_KP/KI/KD (cf2)
  pitch: [250.0, 500.0, 2.5]     # PID_PITCH_RATE_* (cf2)
  yaw: [120.0, 16.7, 0.0]        # PID_YAW_RATE_* (cf2)
  i_limit: [33.3, 33.3, 166.7]   # PID_*_RATE_INTEGRATION_LIMIT (cf2), deg
  output_limit: 32767.0          # saturateSignedInt16 (att): +-INT16_MAX "PWM"
# The Crazyflie 2.0's thrust per motor as a function of its "PWM" command u (0 to 65535):
# f = a2 u^2 + a1 u + a0, N. J. Foerster, "System Identification of the Crazyflie 2.0 Nano
# Quadrocopter", BSc thesis, ETH Zurich, 2015 (the map of the stock 2.0 motors and propellers).
thrust_map: {a2: 2.130295e-11, a1: 1.032633e-6, a0: 5.484560e-4}
pwm_max: 65535.0         # UINT16_MAX: the motor command's range is [0, 65535]
