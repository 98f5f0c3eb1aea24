# Finding 3 of issue 23, the rotor's part with the fault arriving in flight:
# faults-rotor-loss.yaml (rotor 1, front right, losing 10 to 40 % of its thrust on the short
# way-point flight, configs/scenarios/short.yaml) with the loss starting at 4.0 s instead of at
# arming. The flight's time line (scenario time, s from arming; seed 0, CDOBC, healthy): take-off
# to 2 m from 0 to 2.1 s, the roll torque step at 2.0 s, the 1 m leg East from 2.1 to 2.7 s, an
# overshoot of about 0.2 m past the way-point, the tilt below 3.5 deg from 3.75 s, the hold at
# (1, 0, 2) m to 4.5 s, the landing to 9.0 s. At 4.0 s the vehicle is holding the way-point (tilt
# 1.5 deg) with the roll step rejected, and 5 s of flight follow the fault (0.5 s of hold, the
# landing). From arming every observer broke between 10 and 20 %, below the 24 % the torque limit
# allows (docs/disturbances.md, "Faults and payloads"): the vehicle left the ground with the whole
# imbalance. 25 % is added between 20 and 30 %, where single flights put CDOBC's edge (seed 0:
# 20 % completed, 0.92 m RMS, 2.4 m at worst; 25 % and 30 % tumbled). 5 losses x 6 observers x 30
# seeds = 900 flights (5 h at 3 flights a minute); a seed is 30 flights, 10 min.
name: faults-rotor-loss-in-flight
description: "Rotor 1 losing 10 to 40 % of its thrust at 4 s, in the hold, every observer, the short way-point flight"
scenarios: [short]
observers: all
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
