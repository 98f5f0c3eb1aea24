# Finding 3 of issue 23, the rotor's part: a loss of effectiveness of 10 to 40 % on rotor 1 (front
# right), from arming, on the short way-point flight (configs/scenarios/short.yaml: take-off to
# 2 m, one way-point 1 m East under a roll torque step, landing; Table 1 noise), every attitude
# observer: which keep the vehicle flying and on track, and where each one breaks. The paper's
# torque limit (1e-3 N m) leaves room for a loss of about 24 % (docs/disturbances.md, "Faults and
# payloads"). 4 losses x 6 observers x 30 seeds = 720 flights; docs/disturbances.md publishes a
# run with --seeds 1 (24 flights).
name: faults-rotor-loss
description: "Rotor 1 losing 10 to 40 % of its thrust from arming, every observer, the short way-point flight"
scenarios: [short]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_position_error_m.norm, peak_tilt_deg]
factors:
  faults.rotor_loss.loss: [0.1, 0.2, 0.3, 0.4]
keep_logs: failed
metrics: [rms_position_error_m.norm, max_position_error_m, peak_tilt_deg, control_effort_rad2_s,
          iae_attitude_deg_s.roll]
