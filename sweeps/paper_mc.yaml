# The paper Monte Carlo (tools/montecarlo.py before it became this sweep): the paper scenario with every
# plant parameter drawn independently in +-40 % of nominal, a random phase on each of the six sinusoidal
# disturbance axes, ramped in over 2 s; the four controllers fly the same draws (paired).
version: 1
name: paper_mc
description: Paper scenario, every parameter U(0.6, 1.4) x nominal, random disturbance phases, ramp onset.
scenario: paper
mission: ../mission/paper_sine.yaml
duration_s: 30
metrics_from_s: 5
n: 50
seed: 0
chunk: 500
controllers:
  - {label: rct, controller: rct}
  - {label: rct_off, controller: rct, options: {rct_enabled: false}}
  - {label: pid, controller: pid}
  - {label: se3, controller: se3}
vary:
  vehicle:
    mass_kg: {uniform_pct: 40}
    jx_kg_m2: {uniform_pct: 40}
    jy_kg_m2: {uniform_pct: 40}
    jz_kg_m2: {uniform_pct: 40}
    arm_length_m: {uniform_pct: 40}
    k_fm_m: {uniform_pct: 40}
    k_fw_n_s2: {uniform_pct: 40}
  disturbance:
    phase: random
    onset: ramp
    ramp_s: 2.0
failure:
  max_rms_m: 1.0
