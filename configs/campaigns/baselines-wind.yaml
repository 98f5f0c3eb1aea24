# Finding 3 of issue 25 (wind): wind-force-observer-spiral.yaml (docs/disturbances.md) flown by
# the baselines that can fly its spiral: the spiral in wind
# (configs/scenarios/trajectory-wind.yaml: rotor drag and ground effect on, light Dryden
# turbulence), the same three mean winds from the West. The force observer (FOBS_ENABLE) is
# backstepping's position loop's only, so it is not a factor here: the baselines fly as the
# backstepping campaign's force-observer-off cells do.
# Which baseline flies which scenario: Mellinger and SE(3) fly the spiral (eqs 27 to 29) with its
# feed-forward; the firmware PID and INDI (the PID's outer loops) cannot, within the firmware's
# published limits (1.1 m/s, 20 deg) they lag it by 15.8 m and leave the envelope whatever the
# model (docs/baselines.md, "The spiral through the SITL"): they fly the same factor on the
# way-point scenario instead (the -waypoint SPEC beside this one). Observers: none (a baseline as
# its own design flies it) and CDOBC for the four linear observers, whose tracking on a baseline
# agreed within 1.5 % in finding 1 (docs/baselines.md); UDEBC is left out: it replaces the
# controller's attitude law (eq. 19), so its loop is the same on every controller (se3 + udebc and
# pid + udebc have the same spectral radius at hover as backstepping + udebc's 22.5 Hz mode), and
# its robustness is the one the backstepping campaign flew.
# Backstepping's cells are wind-force-observer-spiral.yaml's. 3 winds x 2 controllers x 2
# observers = 12 cells, x 30 seeds = 360 flights (about 4 min a seed at the machine's 3 flights a
# minute); the seed draws the noise and the turbulence.
name: baselines-wind
description: "Mean wind 0.25 to 3 m/s on the spiral in wind, Mellinger and SE(3) alone and with CDOBC"
scenarios: [trajectory-wind]
controllers: [mellinger, se3]
observers: [none, cdobc]
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm]
factors:
  wind.east_m_s: [0.25, 1.5, 3.0]   # not 0: the turbulence is carried by the mean wind
  wind.north_m_s: [0.0]
keep_logs: failed
metrics: [rms_position_error_m.norm, max_position_error_m, rms_attitude_error_deg.roll,
          rms_attitude_error_deg.pitch, actuator_hf_rms]
