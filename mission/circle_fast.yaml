# Stress: a 5 m/s horizontal circle of 8 m radius (centripetal 3.1 m/s^2, tilt about 18 deg), two turns,
# for the paper's uncertain, disturbed plant in free air. Metrics from 5 s (the ramp-up takes 4 s).
version: 1
name: circle_fast
description: Two clockwise turns of an 8 m circle at 5 m/s, paper scenario (free air), 4 s ramp.
frame: NED
units: {length: m, time: s, angle: deg}
start: air
scenario: paper
metrics_from_s: 5.0
limits: {max_speed_m_s: 5.5, max_acc_m_s2: 4.0, max_tilt_deg: 35.0}
segments:
  - type: circle
    radius_m: 8.0
    speed_m_s: 5.0
    turns: 2.0
    direction: cw
    center_bearing_deg: 90
    ramp_s: 4.0
