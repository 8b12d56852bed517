# Nominal scenario: the paper's quadrotor exactly as modelled (no uncertainty, no disturbance, no noise),
# starting at rest on the ground at the origin. Reference for every key of a scenario file; all keys are
# optional (defaults shown). Units SI; inertial frame NED (z down), body frame FRD; quaternions [w, x, y, z].

name: nominal                     # shown in logs; default: the file name without .yaml
description: Paper quadrotor, nominal plant, no disturbance, start on the ground.
seed: 0                           # integer >= 0; seeds gusts and sensor noise (make_plant(seed=) overrides)

# Nominal vehicle parameters: what the controller is told (Scenario.nominal). All > 0 (w_min_rad_s >= 0).
vehicle:
  mass_kg: 2.0                    # m
  jx_kg_m2: 1.25                  # J = diag(jx, jy, jz), body FRD
  jy_kg_m2: 1.25
  jz_kg_m2: 2.5
  arm_length_m: 0.2               # l_rc, rotor to mass centre (eq 3)
  k_fm_m: 1.0                     # yaw torque per unit rotor thrust (eq 3)
  k_fw_n_s2: 1.3e-5               # f_i = k_fw w_i^2 (eq 4), N s^2/rad^2; hover about 614 rad/s
  w_min_rad_s: 100.0              # rotor speed limits while armed: w_i^2 clipped into [w_min^2, w_max^2]
  w_max_rad_s: 1100.0             # actuator command c in [0, 1] means w^2 = c w_max^2
  g_m_s2: 9.81                    # gravity

# True plant = nominal x factor, per parameter (missing = 1). Allowed keys: mass_kg, jx_kg_m2, jy_kg_m2,
# jz_kg_m2, arm_length_m, k_fm_m, k_fw_n_s2; factors in (0, 10].
uncertainty: {}

motor:                            # in an air start the rotors spin at the true plant's hover speed at t = 0
  tau_s: 0.0                      # first-order lag of rotor speed (s), 0 = ideal rotors; range [0, 10]
  slew_rad_s2: 0.0                # rotor acceleration limit |w'| (rad/s^2), 0 = none

# External disturbances of eq (1): force d_f (N, inertial NED) and torque d_tau (N m, body FRD).
# Each axis x, y, z (missing = none) is one of:
#   {type: none}
#   {type: constant, value: V}
#   {type: sine, amplitude: A, freq_rad_s: 1.0, phase_rad: 0.0, offset: 0.0}   -> offset + A sin(w t + phase)
#   {type: gust, mean: 0.0, std: S, corr_time_s: T, grid_s: T/4}   seeded Gauss-Markov noise, smooth in t
disturbance:
  ramp_s: 0.0                     # fade every axis in over ramp_s seconds (C3 septic blend), >= 0
  force:
    x: {type: none}
    y: {type: none}
    z: {type: none}
  torque:
    x: {type: none}
    y: {type: none}
    z: {type: none}

# Sensor/estimator model of the state reported to the controller (sim/sensors.py): white noise (standard
# deviations, >= 0; 0 = exact), bias, random walk, an optional velocity estimator, latency.
sensors:
  pos_std_m: 0.0
  vel_std_m_s: 0.0
  att_std_rad: 0.0                # small random rotation about each body axis
  rate_std_rad_s: 0.0
  pos_bias_m: 0.0                 # std of a per-flight constant bias (per axis), also att_bias_rad,
  att_bias_rad: 0.0               #   rate_bias_rad_s
  rate_bias_rad_s: 0.0
  pos_walk_m_sqrt_s: 0.0          # random walk: the error grows as walk * sqrt(t) (also rate_walk_rad_s_sqrt_s)
  rate_walk_rad_s_sqrt_s: 0.0
  vel_source: measured            # measured (true + vel_std_m_s noise) | estimated (complementary filter on
  estimator_bandwidth_rad_s: 20.0 #   the reported position + accelerometer; < control_rate_hz / 2)
  acc_std_m_s2: 0.0               # accelerometer noise fed to the estimator
  latency_s: 0.0                  # age of every measurement (s, whole physics steps), added to the transport delay

ground:
  enabled: true                   # false: free air, no ground plane at all
  z_m: 0.0                        # ground plane height in NED (positive = below the origin)

crash:
  speed_m_s: 2.0                  # touching the ground faster than this (downwards) is a crash, > 0
  tilt_deg: 90.0                  # tilting past this (any time) is a crash, (0, 180]; 180 = never

# Initial state. On the ground (enabled and pos z == z_m) the vehicle rests level until thrust exceeds
# the weight; its position z must not be below the ground.
initial:
  pos_m: [0.0, 0.0, 0.0]          # NED
  vel_m_s: [0.0, 0.0, 0.0]        # NED
  roll_deg: 0.0                   # attitude as ZYX Euler angles (deg), or instead: quat: [1, 0, 0, 0]
  pitch_deg: 0.0                  # (not both); pitch in [-90, 90], roll and yaw in [-180, 180]
  yaw_deg: 0.0
  omega_rad_s: [0.0, 0.0, 0.0]    # body FRD rates

physics_rate_hz: 1000             # RK4 steps per simulated second, integer in [1, 100000]
control_rate_hz: 1000             # controller exchanges per second; must divide physics_rate_hz
failsafe_timeout_s: 0.5           # simulated seconds without a fresh command before the failsafe, > 0

# Transport delays in sim time (sim/rig.py), seconds, whole physics steps, in [0, 1]; exact in lockstep and
# the same in the in-process loop. With `rctfc sim --telemetry realistic` (real time) sensor_delay_s is
# instead the link latency of every datagram to the controller (wall time), plus sensor_jitter_s: messages
# then carry their sample time, so the controller sees how old they are (sim/wire.py).
transport:
  sensor_delay_s: 0.0             # the state reaches the controller this late
  actuator_delay_s: 0.0           # a command reaches the rotors this late
  sensor_jitter_s: 0.0            # rctfc sim --telemetry realistic only: each datagram up to this much later
