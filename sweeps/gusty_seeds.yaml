# The gusty scenario over 40 gust and sensor-noise seeds (issue 12): nothing else varies, each run draws
# its own seed (the gusts and the noise); the controllers fly the same seeds (paired): the default (since
# round 9, rule R6: the horizontal LQG designed for the roll/pitch gains it identifies at the start), the
# cascade (xy_law=cascade: the default of rounds 7-8), the cascade before rule R5 (tuning=auto's R1 and R4
# choices, fixed: what tuning=auto gave before round 7), the horizontal LQG of round 8 (the nominal design,
# no identification; its stability check needs the stated uncertainty at 0.2) and RCT off. Ground start,
# take-off, then the 1 m sine (mission/gusty_sine.yaml). Results: docs/results/gusty_seeds/.
version: 1
name: gusty_seeds
description: gusty, 40 gust and noise seeds; default RCT (LQG), the cascade, the cascade before R5, the round-8 LQG, RCT off.
scenario: gusty
mission: ../mission/gusty_sine.yaml
duration_s: 30
metrics_from_s: 5
n: 40
seed: 0
chunk: 40
controllers:
  - {label: rct, controller: rct}
  - {label: rct_cascade, controller: rct, options: {xy_law: cascade}}
  - {label: rct_before_r5, controller: rct, options: {tuning: fixed, vel_err_filter_rad_s: 30, cmd_filter_rad_s: 30,
                                                     thrust_estimator_rad_s: 0}}
  - {label: rct_lqg_nominal, controller: rct, options: {xy_law: lqg, lqg_gain_id_s: 0, stability_uncertainty: 0.2}}
  - {label: rct_off, controller: rct, options: {rct_enabled: false}}
failure:
  max_rms_m: 1.0
