# paper_mocap: the paper scenario (paper.yaml) with motion-capture-grade sensing instead of the exact state:
# 1 mm position, 0.05 deg attitude and 0.003 rad/s rate noise, a small gyro bias, and the velocity from a
# complementary filter on the position (so its noise follows from the position noise). Keys: nominal.yaml.

name: paper_mocap
description: The paper scenario sensed by motion capture - 1 mm, 0.05 deg, 0.003 rad/s, estimated velocity.
seed: 0

vehicle:                          # nominal (what the controller is told)
  mass_kg: 2.0
  jx_kg_m2: 1.25
  jy_kg_m2: 1.25
  jz_kg_m2: 2.5
  arm_length_m: 0.2
  k_fm_m: 1.0
  k_fw_n_s2: 1.3e-5               # not in the paper (docs/DESIGN.md#d4-rotor-constants): hover about 614 rad/s
  w_min_rad_s: 100.0              # not in the paper either
  w_max_rad_s: 1100.0
  g_m_s2: 9.81                    # "Vehicle parameters are assumed to be 40% larger than the nominal parameters" (k_fw is not one of them).
# Note: the uniform uplift leaves A_tau = l k_fw / J unchanged (docs/DESIGN.md#d8-uniform-uplift).
uncertainty:
  mass_kg: 1.4
  jx_kg_m2: 1.4
  jy_kg_m2: 1.4
  jz_kg_m2: 1.4
  arm_length_m: 1.4
  k_fm_m: 1.4

motor:
  tau_s: 0.0                      # ideal rotors, as in the paper

disturbance:
  ramp_s: 0.0                     # sin t starts at 0: no ramp needed
  force:                          # d_f, N, NED
    x: {type: sine, amplitude: 0.2, freq_rad_s: 1.0, phase_rad: 0.0}
    y: {type: sine, amplitude: 0.2, freq_rad_s: 1.0, phase_rad: 0.0}
    z: {type: sine, amplitude: 1.0, freq_rad_s: 1.0, phase_rad: 0.0}
  torque:                         # d_tau, N m, body FRD
    x: {type: sine, amplitude: 0.2, freq_rad_s: 1.0, phase_rad: 0.0}
    y: {type: sine, amplitude: 0.2, freq_rad_s: 1.0, phase_rad: 0.0}
    z: {type: sine, amplitude: 0.2, freq_rad_s: 1.0, phase_rad: 0.0}

sensors:                          # motion capture + gyro; velocity from a complementary filter
  pos_std_m: 0.001                # white, per axis
  att_std_rad: 0.000873           # 0.05 deg, small body rotation
  rate_std_rad_s: 0.003
  rate_bias_rad_s: 0.0005         # per-flight gyro bias (std per axis)
  vel_source: estimated           # velocity = complementary filter on the position + accelerometer
  estimator_bandwidth_rad_s: 20.0
  acc_std_m_s2: 0.05

ground:
  enabled: false                  # the paper's world has no ground

crash:
  speed_m_s: 2.0
  tilt_deg: 90.0                  # flipping over still ends the run

initial:                          # at rest in free air at the origin, level
  pos_m: [0.0, 0.0, 0.0]
  vel_m_s: [0.0, 0.0, 0.0]
  quat: [1.0, 0.0, 0.0, 0.0]
  omega_rad_s: [0.0, 0.0, 0.0]

physics_rate_hz: 1000             # the paper's gains need the attitude loop at 1 kHz (docs/DESIGN.md#d9-rate-and-delay)
control_rate_hz: 1000
failsafe_timeout_s: 0.5
