# A climbing helix: three turns of a 1.5 m radius at 1.2 m/s, climbing 3 m (from 1 m to 4 m altitude),
# turning counter-clockwise seen from above, then yaw to 90 deg (east) while hovering, and land.
version: 1
name: helix
description: Take off to 1 m, climb 3 m along a 3-turn helix, turn to face east, land.
frame: NED
units: {length: m, time: s, angle: deg}
start: ground
scenario: nominal
segments:
  - type: takeoff
    altitude_m: 1.0
  - type: helix
    radius_m: 1.5
    speed_m_s: 1.2
    turns: 3.0
    climb_m: 3.0            # upwards: NED z goes from -1 to -4
    direction: ccw
    center_bearing_deg: 0   # centre 1.5 m north of the start point
  - type: hover
    duration_s: 4.0
    yaw_deg: 90             # smooth yaw turn over the hover
  - type: land
    speed_m_s: 0.8
