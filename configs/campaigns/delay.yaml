# Finding 3 of issue 13: 0 to 10 extra steps of loop delay on the trajectory scenario. At what
# delay does each observer go unstable (the line plot's dashed boundary)? Compare with each
# observer's design (the delay margins of docs/frequency.md: UDEBC 0.2 steps, the others 40 to 72).
# Dense where UDEBC is predicted to break; 10 checks the others' prediction. 5 x 6 x 30 = 900 flights; docs/robustness.md publishes
# --seeds 1 (the seed draws only the noise).
name: delay
description: "Loop delay 0 to 10 steps on the trajectory scenario, every observer"
scenarios: [trajectory]
observers: all
seeds: 30
factors:
  loop_delay_steps: [0, 1, 2, 3, 10]
keep_logs: failed
metrics: [rms_position_error_m.norm, rms_attitude_error_deg.roll, max_position_error_m, actuator_hf_rms,
          max_tilt_deg]
