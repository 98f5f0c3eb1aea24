# The spiral of the paper (trajectory.yaml: scenario 2b, eqs 27 to 29, 140 s, its disturbances
# and Table 1 noise) flown in wind, with the plant's rotor drag and ground effect on (issue 23;
# docs/disturbances.md). Not one of the paper's: the autopilot's model stays the paper's, so the
# drag is a model error the controller meets as an unmatched force, and the wind a disturbance.
# Structured as waypoint-wind.yaml is, so the two read the same.
#
# The wind: 1.5 m/s from the West-South-West (blowing East-North-East), as waypoint-wind's, and
# Dryden turbulence at the spiral's 10 m (MIL-HDBK-1797 low altitude, W20 = 3 m/s: sigma_w
# 0.3 m/s, sigma_u = sigma_v 0.57 m/s, L_u = 67 m; 5.8 knots, below the handbook's light of 15
# knots, which configs/campaigns/wind-force-observer-spiral-turbulence.yaml flies with the
# moderate 30). No gust: the spiral never holds still, so a gust's peak deviation and recovery
# would be the manoeuvre's as much as the gust's (waypoint-gust.yaml measures those on a held
# way-point).
#
# The drag here is mostly the vehicle's own: the spiral reaches 9.4 m/s (eqs 27-28 at a = 30 m,
# 2 pi / 20 rad/s), where rotor drag is 4 x 2064 rad/s x 1.02506e-6 x 9.4 = 0.080 N, 29 % of the
# weight, in still air; a 3 m/s wind adds or takes 0.025 N of it round each turn. The reference's
# acceleration feed-forward knows nothing of it. Flown as trajectory.yaml is (offboard setpoints,
# reference time = scenario time - 0.5 s).
name: trajectory-wind
description: "The spiral of scenario 2b in a 1.5 m/s wind with light turbulence, rotor drag and ground effect on"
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
noise: {enabled: true, var_pos_m2: 0.001, var_vel_m2_s2: 0.001, hold_s: 0.1}   # Table 1
aerodynamics: {rotor_drag: true, body_drag: false, ground_effect: true}
wind:
  mean_enu_m_s: [1.4, 0.55, 0.0]
  turbulence: {altitude_m: 10.0, w20_m_s: 3.0}
reference:
  shape: spiral_eq27_29
  setpoint_rate_hz: 50.0
  land: true
