# Finding 2 of issue 23: a 2 m/s 1-cosine gust (MIL-F-8785C, taken back as soon as it is built:
# the full pulse, 4 s) across a held way-point in a calm (configs/scenarios/waypoint-gust.yaml:
# scenario 2a's first way-point, Table 1 noise, rotor drag and ground effect on, no turbulence,
# no matched torque), every attitude observer with the force observer off and on: the peak
# deviation and the recovery time per observer. 2 x 6 observers x 30 seeds = 360 flights; the
# seed draws Table 1's noise (the wind has no random part).
#
# keep_logs: all, because the campaign's own gust columns measure from the gust to the end of
# the flight's analysis window, which holds the landing (a larger deviation than the gust's,
# about 0.29 m at touchdown): python docs/disturbances/gust_response.py DIR measures them again
# from the kept logs over the gust's 20 s (docs/disturbances.md, "A 2 m/s gust on a held
# way-point"). About 3.4 MB a log. docs/disturbances.md publishes a run with --seeds 5 (60
# flights, about 12 s of wall time each on one worker).
name: gust
description: "A 2 m/s 1-cosine gust on a held way-point: every observer with and without the force observer"
scenarios: [waypoint-gust]
observers: all
seeds: 30
sequential:        # 30 seeds only where the seed matters (docs/campaigns.md): a cell stops
  min_seeds: 6      # at 6 when every flight has the same outcome and each metric's 95 %
  rel_half_width: 0.02   # interval is within 2 % of its mean
  metrics: [gust_peak_deviation_m, rms_position_error_m.norm]
factors:
  force_observer: [false, true]
keep_logs: all
metrics: [gust_peak_deviation_m, gust_recovery_time_s, rms_position_error_m.norm,
          max_position_error_m, actuator_hf_rms]
