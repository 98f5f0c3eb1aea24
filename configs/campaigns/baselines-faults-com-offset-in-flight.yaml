# Finding 3 of issue 25 (payload, in flight): faults-com-offset-in-flight.yaml (docs/disturbances.md,
# "The fault arriving in flight") flown by the baselines that fly the short way-point flight
# (configs/scenarios/short.yaml): the centre of mass 2 to 8 mm forward from 4.0 s, in the hold at
# (1, 0, 2) m. From arming (baselines-faults-com-offset.yaml) the PID and INDI tumble from 4 mm
# as backstepping with every observer does; in flight backstepping with CDOBC kept 3 mm and lost
# 4 mm (one flight each), at the paper's torque limit (1e-3 N m at 3.6 mm), which binds the
# baselines too: every controller's torques pass through eq. (6) with Table A1's limits
# (docs/baselines.md, "The interface").
# Which baseline flies which scenario, and why observers: none only: baselines-faults-com-offset.yaml.
# 5 offsets x 2 controllers = 10 cells, x 30 seeds = 300 flights.
name: baselines-faults-com-offset-in-flight
description: "Centre of mass 2 to 8 mm forward from 4 s, in the hold, the firmware PID and INDI, the short way-point flight"
scenarios: [short]
controllers: [pid, indi]
observers: [none]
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
