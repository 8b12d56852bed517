# A horizontal figure-8, 6 m long (north-south) and 3 m wide, 12 s per loop, two loops, at 2 m altitude.
version: 1
name: figure8
description: Take off to 2 m, two loops of a 6 m x 3 m figure-8 (12 s per loop), land.
frame: NED
units: {length: m, time: s, angle: deg}
start: ground
scenario: nominal
segments:
  - type: takeoff
    altitude_m: 2.0
  - type: figure8
    length_m: 6.0
    width_m: 3.0
    period_s: 12.0
    loops: 2.0
    heading_deg: 0.0        # long axis along north
    ramp_s: 4.0
  - type: hover
    duration_s: 2.0
  - type: land
