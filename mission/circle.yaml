# Two turns of a 2 m radius horizontal circle at 1.5 m altitude, 1.5 m/s, clockwise seen from above.
version: 1
name: circle
description: Take off to 1.5 m, two clockwise turns of a 2 m circle at 1.5 m/s, land.
frame: NED
units: {length: m, time: s, angle: deg}
start: ground
scenario: nominal
limits: {max_speed_m_s: 5.0, max_acc_m_s2: 4.0, max_tilt_deg: 35.0}
segments:
  - type: takeoff
    altitude_m: 1.5
  - type: hover
    duration_s: 2.0
  - type: circle
    radius_m: 2.0
    speed_m_s: 1.5          # tangential speed once ramped up (centripetal 1.1 m/s^2)
    turns: 2.0
    direction: cw
    center_bearing_deg: 90  # centre 2 m east of the start point
    ramp_s: 3.0
  - type: hover
    duration_s: 2.0
  - type: land
