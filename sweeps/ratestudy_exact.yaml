# The rate study with the exact state (doubles, as no MAVLink link carries it): the paper scenario flown by RCT at
# 1000, 500 and 250 Hz control (physics stays at 1 kHz) in the shipped defaults, with the paper preset's
# g_tau (forced to fly: on_unstable=warn) or the g_tau the discrete stability check recommends at that
# rate, the literal eq 16 realisation likewise, and RCT off as the floor. One plant (the scenario's).
# Differs from ratestudy.yaml only in float32_state: false.
version: 1
name: ratestudy_exact
description: RCT at 1000/500/250 Hz, paper vs recommended g_tau, defaults and the literal eq 16, RCT off. Exact (double) state.
scenario: paper
mission: ../mission/paper_sine.yaml
duration_s: 30
metrics_from_s: 5
n: 1
control_rate_hz: [1000, 500, 250]
controllers:
  - {label: defaults, controller: rct, options: {on_unstable: warn}}
  - {label: paper preset paper g_tau, controller: rct, options: {preset: paper, on_unstable: warn}}
  - {label: paper preset recommended g_tau, controller: rct, options: {preset: paper, g_tau: recommended}}
  - label: eq 16 paper g_tau
    controller: rct
    options: {preset: paper, rct_form: error, ref_rate: zero, xy_model: reference, on_unstable: warn}
  - label: eq 16 recommended g_tau
    controller: rct
    options: {preset: paper, rct_form: error, ref_rate: zero, xy_model: reference, g_tau: recommended}
  - {label: RCT off, controller: rct, options: {preset: paper, rct_enabled: false, on_unstable: warn}}
float32_state: false
