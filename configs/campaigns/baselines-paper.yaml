# Finding 1 of issue 25: the paper's three scenarios with the baselines a Crazyflie user would
# pick instead (docs/baselines.md), each alone (observer none) and with each of the paper's
# observers subtracted from its torque command; backstepping's own cells are paper-claims.yaml's.
# INDI takes no observer: baselines-paper-indi.yaml flies it alone.
# 3 scenarios x 3 controllers x 6 observers x 30 seeds = 1620 flights; docs/baselines.md says
# how many seeds were flown.
name: baselines-paper
description: "The paper's scenarios flown by the firmware PID, Mellinger and SE(3), alone and with each observer"
scenarios: [attitude, waypoint, trajectory]
controllers: [pid, mellinger, se3]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm]
keep_logs: failed
metrics: [rms_attitude_error_deg.roll, rms_position_error_m.norm, max_position_error_m,
          actuator_hf_rms, peak_tilt_deg, disturbance_estimate_rms_error.roll]
