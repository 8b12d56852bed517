# The paper scenario reference (docs/DESIGN.md#the-paper-scenario): p^r = (sin t, sin t, sin t) m in NED,
# from rest at the origin, entering through a C3 septic envelope over the first 4 s, 30 s in all.
# z is DOWN in NED: the z reference goes 1 m below the start. The paper's world has no ground, so the
# vehicle starts at rest in free air (start: air) and the scenario disables the ground plane.
version: 1
name: paper_sine
description: Paper section 4 reference, sin t on each NED axis (1 m, 1 rad/s), 4 s C3 ramp-in, 30 s.
frame: NED
units: {length: m, time: s, angle: deg}
start: air
scenario: paper
metrics_from_s: 5.0                  # RMS / max tracking errors over t >= 5 s (docs/DESIGN.md#the-paper-scenario)
segments:
  - type: sine
    duration_s: 30.0
    amplitude_m: [1.0, 1.0, 1.0]     # north, east, down
    omega_rad_s: [1.0, 1.0, 1.0]
    phase_deg: [0.0, 0.0, 0.0]
    ramp_in_s: 4.0                   # p = S7(t/4) sin t for t < 4 s, exactly sin t afterwards
    ramp_out_s: 0.0                  # ends still moving: the comparison window runs to 30 s
