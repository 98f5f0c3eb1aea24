# Finding 2 of issue 25 (loop delay): delay.yaml (docs/robustness.md, section 3) flown by the
# baselines that can fly its spiral, on the same 0 to 10 extra steps: their predicted delay
# margins at hover are 12.2 ms (SE(3)) and 8.9 ms (Mellinger), 7.4 to 11.4 ms with CDOBC
# (docs/baselines.md, "Closed loops at hover"), so 10 steps is beyond Mellinger's.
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
# Backstepping's cells are delay.yaml's. 5 delays x 2 controllers x 2 observers = 20 cells, x 30
# seeds = 600 flights (about 7 min a seed at the machine's 3 flights a minute); the seed draws
# only the noise.
name: baselines-delay
description: "Loop delay 0 to 10 steps on the trajectory scenario, Mellinger and SE(3) alone and with CDOBC"
scenarios: [trajectory]
controllers: [mellinger, se3]
observers: [none, cdobc]
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm]
factors:
  loop_delay_steps: [0, 1, 2, 3, 10]
reuse: [baselines-paper]     # its identical flights (the default level) are copied, not flown again
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m, actuator_hf_rms,
          max_tilt_deg]
