# Stress: a 20 m x 10 m horizontal figure-8 at 5 m/s through the crossing (17.8 s per loop, peak
# acceleration 2.5 m/s^2), two loops, for the paper's uncertain, disturbed plant in free air.
version: 1
name: figure8_fast
description: Two loops of a 20 m x 10 m figure-8, 5 m/s at the crossing, paper scenario (free air).
frame: NED
units: {length: m, time: s, angle: deg}
start: air
scenario: paper
metrics_from_s: 5.0
limits: {max_speed_m_s: 5.5, max_acc_m_s2: 4.0, max_tilt_deg: 35.0}
segments:
  - type: figure8
    length_m: 20.0
    width_m: 10.0
    period_s: 17.8
    loops: 2.0
    heading_deg: 0.0
    ramp_s: 4.0
