# Take off from the origin to 1 m altitude (z = -1 m in NED), hover 10 s, land where it took off.
version: 1
name: hover
description: Take off to 1 m, hover 10 s, land.
frame: NED
units: {length: m, time: s, angle: deg}
start: ground
scenario: nominal
segments:
  - type: takeoff
    altitude_m: 1.0
    speed_m_s: 0.5         # peak climb rate
  - type: hover
    duration_s: 10.0
  - type: land
    speed_m_s: 0.5         # peak descent rate
