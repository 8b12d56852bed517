# 10,000 plants of the paper scenario, 30 s each, for the four controllers (40,000 flights): every plant
# parameter drawn independently in +-40 % of nominal, a random phase on each of the six sinusoidal
# disturbance axes, switched on as steps at t = 0 (no ramp). Paired: the four controllers fly the same
# 10,000 draws. Summary in docs/results/sweep_paper_10k/.
version: 1
name: paper_10k
description: Paper scenario, 10,000 plants (every parameter U(0.6, 1.4) x nominal), random phases, step onset.
scenario: paper
mission: ../mission/paper_sine.yaml
duration_s: 30
metrics_from_s: 5
n: 10000
seed: 0
chunk: 2500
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
    onset: step
failure:
  max_rms_m: 1.0
