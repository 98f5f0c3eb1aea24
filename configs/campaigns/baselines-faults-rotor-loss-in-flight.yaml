# Finding 3 of issue 25 (rotor loss, in flight): faults-rotor-loss-in-flight.yaml (docs/disturbances.md,
# "The fault arriving in flight") flown by the baselines that fly the short way-point flight
# (configs/scenarios/short.yaml): rotor 1 losing 10 to 40 % of its thrust from 4.0 s, in the
# hold at (1, 0, 2) m, 0.5 s before the landing. From arming (baselines-faults-rotor-loss.yaml)
# the PID and INDI tumble from 20 % as backstepping with every observer does; in flight
# backstepping with CDOBC kept 20 % and lost 25 % (one flight each), about where the paper's
# torque limit binds (1e-3 N m at 24 %, docs/disturbances.md): every controller's torques pass
# through eq. (6) with Table A1's limits, the baselines' too (docs/baselines.md, "The interface").
# Which baseline flies which scenario, and why observers: none only: baselines-faults-rotor-loss.yaml.
# 5 losses x 2 controllers = 10 cells, x 30 seeds = 300 flights.
name: baselines-faults-rotor-loss-in-flight
description: "Rotor 1 losing 10 to 40 % of its thrust from 4 s, in the hold, the firmware PID and INDI, the short way-point flight"
scenarios: [short]
controllers: [pid, indi]
observers: [none]
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_position_error_m.norm, peak_tilt_deg]
factors:
  faults.rotor_loss.loss: [0.1, 0.2, 0.25, 0.3, 0.4]
  faults.rotor_loss.start_s: [4.0]   # in the hold at (1, 0, 2) m, 0.5 s before the landing
keep_logs: failed
metrics: [rms_position_error_m.norm, max_position_error_m, peak_tilt_deg, control_effort_rad2_s,
          iae_attitude_deg_s.roll]
