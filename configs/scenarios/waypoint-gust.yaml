# A 2 m/s 1-cosine gust on a held way-point (finding 2 of issue 23; docs/disturbances.md, "A
# 2 m/s gust on a held way-point"). Not one of the paper's: its first way-point and Table 1
# noise, with the plant's rotor drag and ground effect on (the gust acts through the drag only),
# structured as waypoint-wind.yaml is.
#
# The flight: take off to 5 m, fly to scenario 2a's first way-point (5, 0, 5) m and hold it 40 s,
# land. The vehicle reaches the way-point (its 0.3 m) at 7.5 s and is within 0.06 m of it from
# 12 s; the gust comes at 25 s, so the 5 s before it (the gust metrics' pre-gust window,
# docs/metrics.md) are a settled hold, and the hold lasts until 47.5 s, long enough for every
# recovery before the landing starts (five seeds of every observer, docs/disturbances.md).
#
# The wind: calm, no turbulence, and no matched torque: the gust is the only disturbance, what
# the seed draws is Table 1's noise. One MIL-F-8785C 1-cosine gust of 2 m/s from the South
# (blowing North, across the leg flown to the way-point) over 4 m, taken back by the opposite one
# as soon as it is built: the full 1-cosine pulse, 0 to 2 m/s and back in 4 s. (The
# specification's gust alone builds up and stays, a step of the mean wind whose steady offset
# finding 1 measures; the pulse ends, so "recovered" means back to the hold's own tracking.) The
# front passes at 2 m/s (airspeed_m_s, which a calm needs), so each half takes 2 s: slower than
# the position loop (crossover 0.5 Hz without the force observer, 0.7 Hz with it,
# docs/design.md), which meets it as a force it follows rather than a kick, and as fast as the
# force observer (wn = 1 rad/s), which has to catch up with it. At hover the gust's 2 m/s is a
# 0.017 N drag force (4 x 2064 rad/s x 1.02506e-6 x 2), 6 % of the weight.
name: waypoint-gust
description: "A 2 m/s 1-cosine gust on scenario 2a's first way-point, held in a calm; rotor drag and ground effect on"
kind: waypoint
duration_s: 65.0
noise: {enabled: true, var_pos_m2: 0.001, var_vel_m2_s2: 0.001, hold_s: 0.1}   # Table 1
aerodynamics: {rotor_drag: true, body_drag: false, ground_effect: true}
wind:
  mean_enu_m_s: [0.0, 0.0, 0.0]
  airspeed_m_s: 2.0
  gusts:
    - {amplitude_m_s: 2.0, length_m: 4.0, start_s: 25.0, direction_enu: [0.0, 1.0, 0.0]}
    - {amplitude_m_s: -2.0, length_m: 4.0, start_s: 27.0, direction_enu: [0.0, 1.0, 0.0]}
reference:
  takeoff_alt_m: 5.0
  waypoints:
    - {enu_m: [5.0, 0.0, 5.0], hold_s: 40.0, acceptance_m: 0.3}
  land: true
