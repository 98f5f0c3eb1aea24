# Finding 3 of issue 23, the payload's part: the centre of mass 2 to 8 mm forward of the rotors'
# centre, from arming, on the short way-point flight (configs/scenarios/short.yaml), every
# attitude observer. The offset is a constant pitch torque m g x_c at hover, a matched
# disturbance, beyond the paper's torque limit (1e-3 N m) at 3.6 mm (docs/disturbances.md,
# "Faults and payloads"). 4 offsets x 6 observers x 30 seeds = 720 flights;
# docs/disturbances.md publishes a run with --seeds 1 (24 flights).
name: faults-com-offset
description: "Centre of mass 2 to 8 mm forward from arming, every observer, the short way-point flight"
scenarios: [short]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_position_error_m.norm, peak_tilt_deg]
factors:
  payload.com_offset.x_m: [0.002, 0.004, 0.006, 0.008]
keep_logs: failed
metrics: [rms_position_error_m.norm, max_position_error_m, peak_tilt_deg, control_effort_rad2_s,
          iae_attitude_deg_s.pitch]
