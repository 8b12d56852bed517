# Gusty: a stress test beyond the paper. Nominal vehicle; the true plant differs per parameter
# (heavier, softer rotors, shifted inertia), seeded random gusts faded in over 2 s, slow motors,
# light sensor noise; ground on, start at rest on it. Every key is documented in nominal.yaml.

name: gusty
description: Per-parameter uncertainty, seeded random gusts (ramped in), motor lag 20 ms, sensor noise.
seed: 1

vehicle:
  mass_kg: 2.0
  jx_kg_m2: 1.25
  jy_kg_m2: 1.25
  jz_kg_m2: 2.5
  arm_length_m: 0.2
  k_fm_m: 1.0
  k_fw_n_s2: 1.3e-5
  w_min_rad_s: 100.0
  w_max_rad_s: 1100.0
  g_m_s2: 9.81

uncertainty:                      # true / nominal, each parameter on its own
  mass_kg: 1.2
  jx_kg_m2: 1.3
  jy_kg_m2: 0.8
  jz_kg_m2: 1.1
  arm_length_m: 1.0
  k_fm_m: 0.7
  k_fw_n_s2: 0.9

motor:
  tau_s: 0.02                     # 20 ms rotor speed lag

disturbance:
  ramp_s: 2.0                     # gusts fade in over the first 2 s
  force:                          # N, NED: a steady 0.5 N northward wind with gusts, weaker vertically
    x: {type: gust, mean: 0.5, std: 0.8, corr_time_s: 1.5}
    y: {type: gust, mean: 0.0, std: 0.8, corr_time_s: 1.5}
    z: {type: gust, mean: 0.0, std: 0.4, corr_time_s: 1.0}
  torque:                         # N m, body FRD
    x: {type: gust, mean: 0.0, std: 0.05, corr_time_s: 0.5}
    y: {type: gust, mean: 0.0, std: 0.05, corr_time_s: 0.5}
    z: {type: gust, mean: 0.0, std: 0.02, corr_time_s: 0.5}

sensors:
  pos_std_m: 0.01
  vel_std_m_s: 0.02
  att_std_rad: 0.002
  rate_std_rad_s: 0.005

ground:
  enabled: true
  z_m: 0.0

crash:
  speed_m_s: 2.0
  tilt_deg: 90.0

initial:
  pos_m: [0.0, 0.0, 0.0]
  vel_m_s: [0.0, 0.0, 0.0]
  roll_deg: 0.0
  pitch_deg: 0.0
  yaw_deg: 0.0
  omega_rad_s: [0.0, 0.0, 0.0]

physics_rate_hz: 1000
control_rate_hz: 1000
failsafe_timeout_s: 0.5
