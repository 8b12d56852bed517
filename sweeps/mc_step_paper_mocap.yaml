# The issue-12 Monte Carlo over the stress scenario paper_mocap: every plant parameter drawn independently in
# +-40 % of nominal, a random phase on each of the six sinusoidal disturbance axes, switched on as steps
# at t = 0; RCT on and off fly the same draws (paired). Results: docs/results/mc_step_paper_mocap/.
version: 1
name: mc_step_paper_mocap
description: paper_mocap, every parameter U(0.6, 1.4) x nominal, random disturbance phases, step onset.
scenario: paper_mocap
mission: ../mission/paper_sine.yaml
duration_s: 30
metrics_from_s: 5
n: 50
seed: 0
chunk: 50
controllers:
  - {label: rct, controller: rct}
  - {label: rct_off, controller: rct, options: {rct_enabled: false}}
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
