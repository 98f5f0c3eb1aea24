# A hover on the imu sensing rung, for the rotor-noise prediction of `gcs analyze predict
# --sensing imu` (docs/sensing.md, "Frequency terms"): take off to 1 m, hold the take-off point
# 20 s as a way-point, land. No disturbance, no manoeuvre, no Table 1 noise (the imu rung's
# state comes from the sensor models and the EKF): over the hold, what passes the 5 Hz
# high-pass of actuator_hf_rms is the sensors' noise. gcs_tools.frequency.imu_noise.hover_window
# picks the hold (the longest stretch of constant position reference) out of the log. About 30 s
# of simulation time, 10 s of wall time at --speed max.
name: hover-imu
description: "Hover on the imu rung: the rotors' noise from the sensors alone"
kind: waypoint
duration_s: 30.0
sensing: imu
estimator: ekf
disturbance: {}
noise: {enabled: false, var_pos_m2: 0.001, var_vel_m2_s2: 0.001, hold_s: 0.1}
reference:
  takeoff_alt_m: 1.0
  waypoints:
    - {enu_m: [0.0, 0.0, 1.0], hold_s: 20.0, acceptance_m: 0.3}
  land: true
