# Finding 3 of issue 25 (gust): gust.yaml (docs/disturbances.md, "A 2 m/s gust on a held
# way-point") flown by the baselines that can fly its way-point: the 2 m/s 1-cosine gust across
# scenario 2a's first way-point, held in a calm (configs/scenarios/waypoint-gust.yaml). The force
# observer is backstepping's only: not a factor here.
# Which baseline flies which scenario: the firmware PID and INDI (on the PID's outer loops) fly
# the navigator's 2 m/s way-point legs within their limits (1.1 m/s, 20 deg); Mellinger and SE(3)
# do not: the velocity step at a leg's start tips them past the 60 deg envelope with no
# disturbance at all (finding 1's way-point rows; SE(3) on short.yaml, seed 0: 62.8 deg, measured
# 2026-12-25), so they are not flown here (this scenario has no spiral counterpart).
# Observers: none only. INDI takes no observer, and on the firmware PID the four linear observers
# changed its tracking in finding 1 by 2 % at most (0.612 m, 1.65 deg on the way-points with and
# without one): its integrals in every loop reject what an observer would. (A PID + CDOBC cell
# would need a SPEC of its own: a SPEC with INDI is refused any observer but none.)
# Backstepping's cells are gust.yaml's. keep_logs: failed, not gust.yaml's all: the campaign's
# gust columns now end where the held way-point does (0c5b889) and give gust_response.py's figures
# from the kept logs to the last digit (docs/disturbances.md), so no log is needed to measure them
# again. 2 controllers = 2 cells, x 30 seeds = 60 flights (under a minute a seed).
name: baselines-gust
description: "A 2 m/s 1-cosine gust on a held way-point: the firmware PID and INDI"
scenarios: [waypoint-gust]
controllers: [pid, indi]
observers: [none]
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [gust_peak_deviation_m, rms_position_error_m.norm]
keep_logs: failed
metrics: [gust_peak_deviation_m, gust_recovery_time_s, rms_position_error_m.norm,
          max_position_error_m, actuator_hf_rms]
