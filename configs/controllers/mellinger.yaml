# Mellinger and Kumar (ICRA 2011, "Minimum snap trajectory generation and control for
# quadrotors") as the Crazyflie firmware runs it (controller "mellinger"; docs/baselines.md),
# with the firmware's defaults. Facts read from bitcraze/crazyflie-firmware (GPL; commit
# 2a18fc29, 2026-08-21), src/modules/src/controller/controller_mellinger.c ("mel"), no code
# taken; the firmware's gains are in N (position) and "PWM" (attitude), not scaled by the mass
# or the inertia. The mass is the autopilot's vehicle's (configs/vehicle), not the firmware's
# CF_MASS.
rate_hz: 500              # ATTITUDE_RATE (stabilizer_types.h): the whole controller runs at 500 Hz (mel)
position:
  kp_xy: 0.4              # N/m (mel, .kp_xy)
  kd_xy: 0.2              # N/(m/s) (mel, .kd_xy)
  ki_xy: 0.05             # N/(m s) (mel, .ki_xy)
  i_range_xy: 2.0         # m s, clamp of the x, y position-error integrals (mel, .i_range_xy)
  kp_z: 1.25              # N/m (mel, .kp_z)
  kd_z: 0.4               # N/(m/s) (mel, .kd_z)
  ki_z: 0.05              # N/(m s) (mel, .ki_z)
  i_range_z: 0.4          # m s (mel, .i_range_z)
attitude:                 # e_R = vee(R_d^T R - R^T R_d), no 1/2 (mel); outputs in "PWM"
  kR_xy: 70000.0          # PWM per unit of e_R, roll and pitch (mel, .kR_xy)
  kw_xy: 20000.0          # PWM/(rad/s), roll and pitch (mel, .kw_xy)
  ki_m_xy: 0.0            # PWM/(rad s) (mel, .ki_m_xy)
  i_range_m_xy: 1.0       # rad s (mel, .i_range_m_xy)
  kR_z: 60000.0           # PWM per unit of e_R, yaw (mel, .kR_z)
  kw_z: 12000.0           # PWM/(rad/s), yaw (mel, .kw_z)
  ki_m_z: 500.0           # PWM/(rad s), yaw (mel, .ki_m_z)
  i_range_m_z: 1500.0     # rad s (mel, .i_range_m_z)
  kd_omega_rp: 200.0      # PWM/(rad/s^2), on the change of the roll and pitch rate errors (mel)
  output_limit: 32000.0   # "PWM", clamp of the roll, pitch and yaw commands (mel)
mass_thrust: 132000.0     # "PWM" per N of collective thrust: control.thrust = massThrust F (mel, .massThrust)
# The legacy mixer and the Crazyflie 2.0 thrust map, as for the PID (pid.yaml):
thrust_map: {a2: 2.130295e-11, a1: 1.032633e-6, a0: 5.484560e-4}   # N per motor, Foerster 2015
pwm_max: 65535.0          # UINT16_MAX
