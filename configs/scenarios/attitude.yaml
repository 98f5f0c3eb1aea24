# Scenario 1 of the paper (section 3.1): attitude references at constant altitude under matched
# disturbance torques, no measurement noise, 80 s.
#
# Time base: scenario time t = 0 when the vehicle is armed (the simulator sees the armed flag in
# HIL_ACTUATOR_CONTROLS); disturbances are functions of scenario time. The ground station's
# reference time starts 0.5 s after arming (gcs_tools/fly.py, REFERENCE_LEAD_S; the arming instant
# comes exactly from the simulator's truth stream): it climbs to the hold altitude with position setpoints
# for `climb_s`, then streams the attitude references (SET_ATTITUDE_TARGET with thrust ignored, so
# the autopilot holds the altitude) until `duration_s`, then lands.
#
# The paper does not print its reference signals or Figure 9's disturbance values. Ours:
# - references: doublets (+a then -a for equal times), so the horizontal velocity the tilt
#   builds up is taken back out and the vehicle stays within a few tens of metres; a yaw step.
# - disturbances: steps and sines of 0.5e-4 to 1.0e-4 N m. The largest sum is 1.5e-4 N m, 15 % of
#   the torque limit tau_max = 1e-3 N m (Table A1), so every observer has room to reject it.
#   For backstepping alone, the steady roll error is d / (I_x (1 + a1 a2)) (from eq. 21's error
#   dynamics, Table A2: a1 = a2 = 6), 1e-4 N m -> 0.163 rad = 9.3 deg: clearly visible, as in
#   the paper's Figure 10.
name: attitude
description: "Paper scenario 1: attitude doublets and a yaw step at 1 m under torque disturbances"
kind: attitude
duration_s: 80.0
disturbance:
  roll:
    - {type: step, value: 1.0e-4, start: 10.0, end: 40.0}
    - {type: sine, amplitude: 5.0e-5, frequency_hz: 0.5, start: 45.0, end: 75.0}
  pitch:
    - {type: step, value: -8.0e-5, start: 20.0, end: 50.0}
    - {type: sine, amplitude: 4.0e-5, frequency_hz: 0.25, start: 50.0, end: 75.0}
  yaw:
    - {type: step, value: 5.0e-5, start: 25.0, end: 60.0}
noise: {enabled: false}
reference:
  climb_alt_m: 1.0        # altitude held during the attitude manoeuvres
  climb_s: 8.0            # position setpoint at the hold altitude for this long first
  # Attitude references (rad), in reference time (from arming; the climb takes the first 8 s).
  roll:
    - {type: step, value: 0.1745, start: 15.0, end: 17.0}
    - {type: step, value: -0.1745, start: 17.0, end: 19.0}
    - {type: step, value: 0.0873, start: 55.0, end: 57.0}
    - {type: step, value: -0.0873, start: 57.0, end: 59.0}
  pitch:
    - {type: step, value: 0.1745, start: 30.0, end: 32.0}
    - {type: step, value: -0.1745, start: 32.0, end: 34.0}
  yaw:
    - {type: step, value: 0.5236, start: 40.0, end: 65.0}
  land: true
