# Finding 2 of issue 25 (mass): model-error-mass.yaml (docs/robustness.md, section 2) flown by the
# baselines that can fly its spiral, on the same six masses: where backstepping breaks (between
# x1.25 and x1.5, its altitude law having no integral), does Mellinger's altitude integral (ki_z)
# carry further, and SE(3), which has none?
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
# Backstepping's cells are model-error-mass.yaml's; the nominal mass is finding 1's spiral. 6
# masses x 2 controllers x 2 observers = 24 cells, x 30 seeds = 720 flights (about 8 min a seed at
# the machine's 3 flights a minute); the seed draws only the noise. docs/baselines.md says how
# many were flown.
name: baselines-model-error-mass
description: "Mass error (x0.5 to x2) on the trajectory scenario, Mellinger and SE(3) alone and with CDOBC"
scenarios: [trajectory]
controllers: [mellinger, se3]
observers: [none, cdobc]
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm]
factors:
  model_error.m: [0.5, 0.75, 1.25, 1.5, 1.75, 2.0]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m, actuator_hf_rms,
          max_tilt_deg]
