# Issue 25, finding 3 on the way-points, for the two baselines the navigator's 2 m/s legs tip out of the
# envelope (docs/baselines.md, "Not done"): Mellinger and SE(3) with the legs at 1 m/s (the
# parameter MPC_XY_CRUISE, PX4's name), where both complete short.yaml (seed 0, no observer: SE(3)
# 0.131 m RMS, 47.3 deg peak tilt; Mellinger 0.083 m, 39.3 deg), and backstepping at the same speed
# beside them, each alone and with CDOBC (the paper's default observer; the observers on any
# controller that outputs torques). The firmware PID and INDI fly the same disturbance at 2 m/s in
# baselines-faults-com-offset.yaml. Shipped, not flown yet.
name: baselines-cruise-com-offset
description: "Centre of mass 2 to 8 mm forward from arming, legs at 1 m/s: Mellinger and SE(3) beside backstepping, the short way-point flight"
scenarios: [short]
controllers: [backstepping, mellinger, se3]
observers: [none, cdobc]
seeds: 30
sequential:
  min_seeds: 6
  rel_half_width: 0.02
  metrics: [rms_position_error_m.norm, peak_tilt_deg]
factors:
  param.MPC_XY_CRUISE: [1.0]
  payload.com_offset.x_m: [0.002, 0.004, 0.006, 0.008]
keep_logs: failed
metrics: [rms_position_error_m.norm, max_position_error_m, peak_tilt_deg, control_effort_rad2_s,
          iae_attitude_deg_s.pitch]
