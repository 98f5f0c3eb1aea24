# Identification of the disturbance rejection (docs/frequency.md): hover at 1 m in attitude mode
# (attitude references zero, altitude held) while a logarithmic sweep of roll torque runs from
# 0.1 Hz to 100 Hz. Fly it with every observer, then identify the logs:
#
#   gcs fly chirp-roll-disturbance --spawn --observer cdobc --log out/frequency/dist-cdobc.mcap
#   gcs analyze identify out/frequency/dist-*.mcap --axis roll --out docs/frequency/identified
#
# - log_rate_hz 1000: the simulator sends its TRUTH (the torque it applies, the true attitude)
#   every step, and the ground station asks for the estimate and the rotor commands every step:
#   Welch's H1 needs input and response sampled together at the loop's own rate.
# - Amplitude 2e-6 N m (0.2 % of tau_max = 1e-3 N m, Table A1), so that every loop stays linear:
#   UDEBC resonates at 22.5 Hz with a torque command 240 times the disturbance (predicted,
#   `gcs analyze predict`), 4.8e-4 N m here, half the torque box; the sweep at 5e-5 N m would
#   saturate it. For backstepping alone the roll reaches 2e-6 x 1631 rad/(N m) = 0.19 deg.
# - 90 s for three decades (30 s per decade): the low end needs long Welch segments.
# - No noise: the coherence then measures what is not linear, not the sensor.
name: chirp-roll-disturbance
description: "Identification: hover at 1 m, one logarithmic roll-torque sweep from 0.1 to 100 Hz"
kind: attitude
duration_s: 101.0
log_rate_hz: 1000
disturbance:
  roll:
    - {type: chirp, amplitude: 2.0e-6, f0_hz: 0.1, f1_hz: 100.0, duration_s: 90.0, start: 8.0}
noise: {enabled: false}
reference:
  climb_alt_m: 1.0        # hover altitude
  climb_s: 6.0            # position setpoint at 1 m for this long, then attitude mode
  land: true
