# A minimum-snap tour through five points (NED, metres: z negative is up), then back above the origin.
version: 1
name: waypoint_tour
description: Take off to 2 m, minimum-snap tour through five waypoints at 1.2 m/s average, land.
frame: NED
units: {length: m, time: s, angle: deg}
start: ground
scenario: nominal
segments:
  - type: takeoff
    altitude_m: 2.0
  - type: waypoints
    points_m:
      - [4.0, 0.0, -2.0]
      - [4.0, 4.0, -3.0]
      - [0.0, 4.0, -2.5]
      - [-2.0, 2.0, -2.0]
      - [0.0, 0.0, -2.0]
    speed_m_s: 1.5          # peak speed; leg times are shared out by distance
  - type: hover
    duration_s: 2.0
  - type: line
    by_m: [0.0, 0.0, 1.0]   # 1 m down
    speed_m_s: 0.5
  - type: land
