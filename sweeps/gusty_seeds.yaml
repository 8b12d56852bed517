# The gusty scenario over 40 gust and sensor-noise seeds (issue 12): nothing else varies, each run draws
# its own seed (the gusts and the noise); the controllers fly the same seeds (paired): the default, the
# default before rule R5 (tuning=auto's R1 and R4 choices, fixed: what tuning=auto gave before round 7),
# the horizontal LQG (xy_law=lqg, round 8; its stability check needs the stated uncertainty at 0.2) and
# RCT off. Ground start, take-off, then the 1 m sine (mission/gusty_sine.yaml).
# Results: docs/results/gusty_seeds/.
version: 1
name: gusty_seeds
description: gusty, 40 gust and noise seeds; default RCT, the default before R5, the horizontal LQG, RCT off.
scenario: gusty
mission: ../mission/gusty_sine.yaml
duration_s: 30
metrics_from_s: 5
n: 40
seed: 0
chunk: 40
controllers:
  - {label: rct, controller: rct}
  - {label: rct_before_r5, controller: rct, options: {tuning: fixed, vel_err_filter_rad_s: 30, cmd_filter_rad_s: 30,
                                                     thrust_estimator_rad_s: 0}}
  - {label: rct_lqg, controller: rct, options: {xy_law: lqg, stability_uncertainty: 0.2}}
  - {label: rct_off, controller: rct, options: {rct_enabled: false}}
failure:
  max_rms_m: 1.0
