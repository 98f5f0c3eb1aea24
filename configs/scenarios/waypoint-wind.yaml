# The way-point scenario of the paper (waypoint.yaml: scenario 2a, 140 s, its disturbances and
# Table 1 noise) flown in wind, with the plant's rotor drag and ground effect on (issue 23;
# docs/disturbances.md). Not one of the paper's: the autopilot's model stays the paper's, so the
# drag is a model error the controller meets as an unmatched force, and the wind a disturbance.
#
# The wind: 1.5 m/s from the West-South-West (blowing East-North-East), Dryden turbulence at the
# flight's 5 m (MIL-HDBK-1797 low altitude, W20 = 3 m/s: sigma_w 0.3 m/s, sigma_u = sigma_v
# 0.58 m/s; 5.8 knots, below the handbook's light of 15 knots, which
# configs/campaigns/wind-force-observer-turbulence.yaml flies with the moderate 30), and one
# 1-cosine gust of 1.5 m/s from the South over 6 m at 75 s (MIL-F-8785C), taken back by a second
# one at 85 s. At hover, rotor drag makes a 1.5 m/s wind a 0.013 N force
# (4 x 2064 rad/s x 1.02506e-6 x 1.5): a steady tilt of 2.7 deg and, with no integral action in
# the position loop, an offset of about 0.15 m downwind.
name: waypoint-wind
description: "Way-points of scenario 2a in a 1.5 m/s wind with light turbulence and a gust, rotor drag and ground effect on"
kind: waypoint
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
  turbulence: {altitude_m: 5.0, w20_m_s: 3.0}
  gusts:
    - {amplitude_m_s: 1.5, length_m: 6.0, start_s: 75.0, direction_enu: [0.0, 1.0, 0.0]}
    - {amplitude_m_s: -1.5, length_m: 6.0, start_s: 85.0, direction_enu: [0.0, 1.0, 0.0]}
reference:
  takeoff_alt_m: 5.0
  waypoints:
    - {enu_m: [5.0, 0.0, 5.0], hold_s: 20.0, acceptance_m: 0.3}
    - {enu_m: [5.0, 5.0, 5.0], hold_s: 20.0, acceptance_m: 0.3}
    - {enu_m: [0.0, 5.0, 5.0], hold_s: 20.0, acceptance_m: 0.3}
    - {enu_m: [0.0, 5.0, 8.0], hold_s: 20.0, acceptance_m: 0.3}
    - {enu_m: [0.0, 0.0, 8.0], hold_s: 20.0, acceptance_m: 0.3}
  land: true
