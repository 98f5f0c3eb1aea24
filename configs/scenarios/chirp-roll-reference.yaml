# Identification of the attitude tracking (docs/frequency.md): hover at 1 m in attitude mode,
# altitude held, while the roll reference sweeps logarithmically from 0.1 Hz to 100 Hz.
#
#   gcs fly chirp-roll-reference --spawn --observer cdobc --log out/frequency/ref-cdobc.mcap
#   gcs analyze identify out/frequency/ref-*.mcap --axis roll --out docs/frequency/identified
#
# - setpoint_rate_hz 1000: one attitude setpoint per control step (the other attitude scenarios
#   stream at 50 Hz, which would alias a sweep beyond 25 Hz); log_rate_hz 1000 as in
#   chirp-roll-disturbance.yaml, the reference taken from the ATTITUDE_TARGET the controller
#   tracked.
# - Amplitude 2e-4 rad (0.011 deg): UDEBC's torque command reaches 1.1 N m per rad of reference
#   at its 22.5 Hz resonance (predicted), 2.2e-4 N m here, within the torque box (1e-3 N m).
# - No disturbance, no noise.
name: chirp-roll-reference
description: "Identification: hover at 1 m, one logarithmic roll-reference sweep from 0.1 to 100 Hz"
kind: attitude
duration_s: 101.0
log_rate_hz: 1000
disturbance: {}
noise: {enabled: false}
reference:
  climb_alt_m: 1.0
  climb_s: 6.0
  setpoint_rate_hz: 1000.0
  # In reference time (from 0.5 s after arming; the attitude stream starts at climb_s).
  roll:
    - {type: chirp, amplitude: 2.0e-4, f0_hz: 0.1, f1_hz: 100.0, duration_s: 90.0, start: 8.0}
  land: true
