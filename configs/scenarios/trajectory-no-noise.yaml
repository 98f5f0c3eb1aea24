# Control experiment for claim 5 of docs/results.md: scenario 2b (the spiral of eqs 27 to 29, 140 s)
# with the same disturbances as configs/scenarios/trajectory.yaml and NO measurement noise, so that
# the effect of Table 1's noise is measured like for like (same references, same disturbances).
#
# Flown as an offboard setpoint stream (SET_POSITION_TARGET_LOCAL_NED with position, velocity and
# acceleration feed-forward from the analytic derivatives of eqs 27-29), each setpoint stamped with
# the simulation time it is meant for; reference time starts 0.5 s after arming (gcs_tools/fly.py,
# REFERENCE_LEAD_S), so scenario time = reference time + 0.5 s.
# The spiral ends at z = 0 at t = 140 s, where the vehicle lands and disarms.
name: trajectory-no-noise
description: "Scenario 2b without measurement noise (control experiment for the noise claim)"
kind: trajectory
duration_s: 140.0
disturbance:
  roll:
    - {type: step, value: 8.0e-5, start: 15.0, end: 125.0}
    - {type: sine, amplitude: 3.0e-5, frequency_hz: 0.2, start: 60.0, end: 100.0}
  pitch:
    - {type: step, value: -6.0e-5, start: 30.0, end: 110.0}
  yaw:
    - {type: step, value: 4.0e-5, start: 45.0, end: 130.0}
noise: {enabled: false}
reference:
  shape: spiral_eq27_29
  setpoint_rate_hz: 50.0
  land: true
