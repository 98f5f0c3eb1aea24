# The short way-point flight (short.yaml) on the imu rung with the Flow deck as the position
# source instead of motion capture (docs/sensing.md, "The Flow deck"): HIL_OPTICAL_FLOW at
# 100 Hz and a downward ToF DISTANCE_SENSOR at 40 Hz, no ODOMETRY. Take off to 2 m, one
# way-point 1 m East held 2 s under a roll disturbance step, land. Nothing measures the
# horizontal position: the EKF integrates the flow's velocity, and the vehicle flies to where
# its estimate says the way-point is (the truth drifts from it, docs/sensing.md gives by how
# much). About 12 s of simulation time.
name: short-flow
description: "Short way-point flight on the Flow deck (optical flow and ToF, no motion capture)"
kind: waypoint
duration_s: 12.0
sensing: imu
estimator: ekf
sensors: {position_source: flow}
disturbance:
  roll:
    - {type: step, value: 8.0e-5, start: 2.0}
noise: {enabled: false, var_pos_m2: 0.001, var_vel_m2_s2: 0.001, hold_s: 0.1}
reference:
  takeoff_alt_m: 2.0
  waypoints:
    - {enu_m: [1.0, 0.0, 2.0], hold_s: 2.0, acceptance_m: 1.0}
  land: true
