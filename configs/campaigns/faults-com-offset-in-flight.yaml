# Finding 3 of issue 23, the payload's part with the offset arriving in flight:
# faults-com-offset.yaml (the centre of mass 2 to 8 mm forward of the rotors' centre on the short
# way-point flight, configs/scenarios/short.yaml) with the offset appearing at 4.0 s instead of at
# arming: a payload shifting in the hold, a pitch torque step of m g x_c. The flight's time line
# as in faults-rotor-loss-in-flight.yaml: at 4.0 s the vehicle holds (1, 0, 2) m, 0.5 s before
# the landing. The paper's torque limit (1e-3 N m) is reached at 3.6 mm; from arming every
# observer broke between 2 and 4 mm. 3 mm is added between them (seed 0, CDOBC: 3 mm completed,
# 0.50 m RMS; 4 mm tumbled). 5 offsets x 6 observers x 30 seeds = 900 flights (5 h at 3 flights a
# minute); a seed is 30 flights, 10 min.
name: faults-com-offset-in-flight
description: "Centre of mass 2 to 8 mm forward from 4 s, in the hold, every observer, the short way-point flight"
scenarios: [short]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_position_error_m.norm, peak_tilt_deg]
factors:
  payload.com_offset.x_m: [0.002, 0.003, 0.004, 0.006, 0.008]
  payload.com_offset.start_s: [4.0]   # in the hold at (1, 0, 2) m, 0.5 s before the landing
keep_logs: failed
metrics: [rms_position_error_m.norm, max_position_error_m, peak_tilt_deg, control_effort_rad2_s,
          iae_attitude_deg_s.pitch]
