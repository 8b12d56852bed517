# Stress reference for scenarios that start on the ground (gusty): take off to 2 m, then the paper's
# sin t on every NED axis (1 m, 1 rad/s) about the hover point, C3 ramp-in over 4 s; metrics from 5 s.
version: 1
name: gusty_sine
description: Take off to 2 m in 4 s, then sin t on each NED axis (1 m, 1 rad/s) with a 4 s ramp-in, 30 s in all.
frame: NED
units: {length: m, time: s, angle: deg}
start: ground
scenario: gusty
metrics_from_s: 5.0
segments:
  - type: takeoff
    altitude_m: 2.0
    duration_s: 4.0
  - type: sine
    duration_s: 26.0
    amplitude_m: [1.0, 1.0, 1.0]
    omega_rad_s: [1.0, 1.0, 1.0]
    ramp_in_s: 4.0
    ramp_out_s: 0.0
