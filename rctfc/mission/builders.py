"""Segment builders: read one segment's keys (schema v1, docs/MISSIONS.md) and make the Segment.

Each builder records every problem through its Reader and returns None when the segment is invalid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rctfc.mission.minsnap import corridor_points, peak_speed
from rctfc.mission.segments import (
    CircleShape,
    Figure8Shape,
    Hover,
    MinSnap,
    Move,
    PhaseSegment,
    Segment,
    Sine,
    Step,
    move_duration,
)
from rctfc.mission.source import Reader
from rctfc.quat import Vec3

COMMON_KEYS = ["type", "yaw_deg", "yaw_rad"]
SEGMENT_KEYS: dict[str, list[str]] = {
    "takeoff": ["altitude_m", "speed_m_s", "duration_s"],
    "hover": ["duration_s"],
    "line": ["to_m", "by_m", "speed_m_s", "duration_s"],
    "circle": ["radius_m", "speed_m_s", "period_s", "turns", "direction", "center_bearing_deg",
               "center_bearing_rad", "ramp_s"],
    "helix": ["radius_m", "speed_m_s", "period_s", "turns", "direction", "center_bearing_deg",
              "center_bearing_rad", "ramp_s", "climb_m"],
    "figure8": ["length_m", "width_m", "period_s", "loops", "heading_deg", "heading_rad", "ramp_s"],
    "sine": ["duration_s", "amplitude_m", "omega_rad_s", "frequency_hz", "phase_deg", "phase_rad",
             "ramp_in_s", "ramp_out_s"],
    "waypoints": ["points_m", "speed_m_s", "durations_s", "max_deviation_m"],
    "land": ["speed_m_s", "duration_s"],
    "step": ["to_m", "by_m", "duration_s"],
}
DEFAULT_SPEED_M_S = {"takeoff": 1.0, "line": 1.0, "land": 0.5, "waypoints": 1.0}
DEFAULT_RAMP_S = 3.0
DEFAULT_SINE_RAMP_S = 4.0
DEFAULT_CORRIDOR_M = 1.0  # waypoints: max distance of the path from the straight legs
# Documented maxima (docs/MISSIONS.md): they bound the time and memory a check can take.
MAX_MISSION_S = 3600.0  # the whole mission, and so each segment
MAX_SEGMENTS = 200
MAX_WAYPOINTS = 50  # points_m per waypoints segment (a dense minimum-snap solve, 8 unknowns per leg)
MAX_CORRIDOR_POINTS = 120  # points after max_deviation_m has added midpoints on the legs
MAX_RAMP_S = 60.0  # ramp_s, ramp_in_s, ramp_out_s


@dataclass
class Ctx:
    """Where the previous segment left the vehicle (pos None: unknown after an invalid segment)."""

    pos: Vec3 | None
    yaw: float
    index: int
    last: bool


# ---------------------------------------------------------------- segment builders


def _timing(r: Reader, distance_m: float, kind: str) -> float | None:
    """Duration from `duration_s`, or from `speed_m_s` (peak speed of the move)."""
    n0 = len(r.problems)
    key = r.exclusive(["speed_m_s", "duration_s"], required=False)
    if len(r.problems) > n0:
        return None
    if key == "duration_s":
        return r.number("duration_s", lo=0.0, lo_open=True, hi=MAX_MISSION_S, unit="s")
    speed = r.number("speed_m_s", default=DEFAULT_SPEED_M_S[kind], lo=0.0, lo_open=True, unit="m/s")
    return None if speed is None else move_duration(distance_m, speed)


def _takeoff(r: Reader, c: Ctx) -> Segment | None:
    alt = r.number("altitude_m", lo=0.0, lo_open=True, unit="m")
    yaw = r.angle("yaw")
    if alt is None or c.pos is None:
        _timing(r, 1.0, "takeoff")
        return None
    if -alt >= c.pos[2] - 1e-9:
        r.bad("altitude_m", f"{alt:g} m is not above the current altitude {-c.pos[2]:g} m",
              f"an altitude > {-c.pos[2]:g} m")
        return None
    t = _timing(r, c.pos[2] + alt, "takeoff")
    if t is None or r.failed():
        return None
    return Move("takeoff", c.pos, (c.pos[0], c.pos[1], -alt), t, c.yaw, yaw)


def _land(r: Reader, c: Ctx) -> Segment | None:
    yaw = r.angle("yaw")
    if c.pos is None:
        _timing(r, 1.0, "land")
        return None
    if c.pos[2] >= -1e-9:
        r.problems.add(r.m.where, r.prefix, "already on the ground (z >= 0) before land",
                       "land only from above the ground")
        return None
    t = _timing(r, -c.pos[2], "land")
    if t is None or r.failed():
        return None
    return Move("land", c.pos, (c.pos[0], c.pos[1], 0.0), t, c.yaw, yaw)


def _hover(r: Reader, c: Ctx) -> Segment | None:
    t = r.number("duration_s", lo=0.0, lo_open=True, hi=MAX_MISSION_S, unit="s")
    yaw = r.angle("yaw")
    if t is None or c.pos is None or r.failed():
        return None
    return Hover(c.pos, t, c.yaw, yaw)


def _line(r: Reader, c: Ctx) -> Segment | None:
    key = r.exclusive(["to_m", "by_m"], required=True)
    vec = r.numbers(key, n=3, unit="m") if key else None
    yaw = r.angle("yaw")
    if vec is None or c.pos is None:
        _timing(r, 1.0, "line")
        return None
    p = c.pos
    end = tuple(vec) if key == "to_m" else (p[0] + vec[0], p[1] + vec[1], p[2] + vec[2])
    dist = math.dist(p, end)
    if dist < 1e-6:
        r.bad(key, "zero-length line (ends where it starts)", "a different end point, or use hover")
        return None
    t = _timing(r, dist, "line")
    if t is None or r.failed():
        return None
    return Move("line", p, end, t, c.yaw, yaw)  # type: ignore[arg-type]


def _step(r: Reader, c: Ctx) -> Segment | None:
    """A raw position step (not smooth: segments.Step), then a hold of duration_s."""
    key = r.exclusive(["to_m", "by_m"], required=True)
    vec = r.numbers(key, n=3, unit="m") if key else None
    t = r.number("duration_s", lo=0.0, lo_open=True, unit="s")
    yaw = r.angle("yaw")
    if vec is None or t is None or c.pos is None or r.failed():
        return None
    p = c.pos
    end = tuple(vec) if key == "to_m" else (p[0] + vec[0], p[1] + vec[1], p[2] + vec[2])
    if math.dist(p, end) < 1e-6:
        r.bad(key, "zero-size step (ends where it starts)", "a different end point, or use hover")
        return None
    return Step(p, end, t, c.yaw, yaw)  # type: ignore[arg-type]


def _circle(r: Reader, c: Ctx, helix: bool) -> Segment | None:
    radius = r.number("radius_m", lo=0.0, lo_open=True, unit="m")
    key = r.exclusive(["speed_m_s", "period_s"], required=True)
    rate = r.number(key, lo=0.0, lo_open=True, unit="m/s" if key == "speed_m_s" else "s") if key else None
    turns = r.number("turns", default=1.0, lo=0.0, lo_open=True)
    clockwise = r.choice("direction", ["cw", "ccw"], default="cw") == "cw"
    bearing = r.angle("center_bearing", default=0.0)
    ramp = r.number("ramp_s", default=DEFAULT_RAMP_S, lo=0.0, lo_open=True, hi=MAX_RAMP_S, unit="s")
    climb = r.number("climb_m", unit="m") if helix else 0.0
    yaw = r.angle("yaw")
    if r.failed() or c.pos is None:
        return None
    omega = rate / radius if key == "speed_m_s" else 2.0 * math.pi / rate
    theta_total = 2.0 * math.pi * turns
    if theta_total / omega < ramp:
        r.bad("turns", f"{turns:g} turns take {theta_total / omega:.3g} s, less than ramp_s {ramp:g} s",
              f"turns >= {ramp * omega / (2 * math.pi):.3g} at this rate, or a shorter ramp_s")
        return None
    p = c.pos
    center = (p[0] + radius * math.cos(bearing), p[1] + radius * math.sin(bearing), p[2])
    shape = CircleShape(center, radius, bearing + math.pi, clockwise, -climb / theta_total)
    return PhaseSegment("helix" if helix else "circle", p, shape, omega, theta_total, ramp, c.yaw, yaw)


def _figure8(r: Reader, c: Ctx) -> Segment | None:
    length = r.number("length_m", lo=0.0, lo_open=True, unit="m")
    width = r.number("width_m", lo=0.0, lo_open=True, unit="m")
    period = r.number("period_s", lo=0.0, lo_open=True, unit="s")
    loops = r.number("loops", default=1.0, lo=0.0, lo_open=True)
    heading = r.angle("heading", default=0.0)
    ramp = r.number("ramp_s", default=DEFAULT_RAMP_S, lo=0.0, lo_open=True, hi=MAX_RAMP_S, unit="s")
    yaw = r.angle("yaw")
    if r.failed() or c.pos is None:
        return None
    if loops * period < ramp:
        r.bad("loops", f"{loops:g} loops take {loops * period:.3g} s, less than ramp_s {ramp:g} s",
              f"loops >= {ramp / period:.3g}, or a shorter ramp_s")
        return None
    omega = 2.0 * math.pi / period
    shape = Figure8Shape(c.pos, length, width, heading)
    return PhaseSegment("figure8", c.pos, shape, omega, 2.0 * math.pi * loops, ramp, c.yaw, yaw)


def _sine(r: Reader, c: Ctx) -> Segment | None:
    duration = r.number("duration_s", lo=0.0, lo_open=True, hi=MAX_MISSION_S, unit="s")
    amp = r.numbers("amplitude_m", n=3, scalar_ok=True, lo=0.0, unit="m")
    key = r.exclusive(["omega_rad_s", "frequency_hz"], required=True)
    rate = r.numbers(key, n=3, scalar_ok=True, lo=0.0, lo_open=True,
                     unit="rad/s" if key == "omega_rad_s" else "Hz") if key else None
    phase = r.angle("phase", default=[0.0, 0.0, 0.0], per_axis=True)
    ramp_in = r.number("ramp_in_s", default=DEFAULT_SINE_RAMP_S, lo=0.0, hi=MAX_RAMP_S, unit="s")
    ramp_out = r.number("ramp_out_s", default=ramp_in, lo=0.0, hi=MAX_RAMP_S, unit="s")
    yaw = r.angle("yaw")
    if r.failed():
        return None
    if ramp_in == 0.0 and c.index > 0:
        r.bad("ramp_in_s", "0 would jump from rest into the sine", "> 0 (0 only in the first segment)")
    if ramp_out == 0.0 and not c.last:
        r.bad("ramp_out_s", "0 leaves the sine moving but another segment follows",
              "> 0 (0 only in the last segment)")
    if ramp_in + ramp_out > duration:
        r.bad("duration_s", f"{duration:g} s is shorter than ramp_in_s + ramp_out_s = {ramp_in + ramp_out:g} s",
              f">= {ramp_in + ramp_out:g} s")
    if r.failed() or c.pos is None:
        return None
    omega = rate if key == "omega_rad_s" else [2.0 * math.pi * f for f in rate]
    return Sine(c.pos, duration, tuple(amp), tuple(omega), tuple(phase), ramp_in, ramp_out, c.yaw, yaw)


def _waypoints(r: Reader, c: Ctx) -> Segment | None:
    pts = r.points("points_m", MAX_WAYPOINTS)
    n0 = len(r.problems)
    key = r.exclusive(["speed_m_s", "durations_s"], required=False)
    speed = durations = None
    corridor = DEFAULT_CORRIDOR_M
    if len(r.problems) == n0:
        if key == "durations_s":
            durations = r.numbers("durations_s", n=len(pts) if pts else None, lo=0.0, lo_open=True, unit="s")
            if r.has("max_deviation_m"):
                r.bad("max_deviation_m", "cannot be used with durations_s (it adds waypoints)",
                      "speed_m_s with max_deviation_m, or durations_s alone")
        else:
            speed = r.number("speed_m_s", default=DEFAULT_SPEED_M_S["waypoints"], lo=0.0, lo_open=True,
                             unit="m/s")
            if r.has("max_deviation_m") and r.d["max_deviation_m"].v is None:
                corridor = None
            else:
                corridor = r.number("max_deviation_m", default=DEFAULT_CORRIDOR_M, lo=0.0, lo_open=True,
                                    unit="m (or null: pure minimum snap)")
    yaw = r.angle("yaw")
    if r.failed() or c.pos is None:
        return None
    full = [c.pos, *pts]
    for i in range(1, len(full)):
        if math.dist(full[i - 1], full[i]) < 1e-6:
            what = "equals the start (previous segment's end)" if i == 1 else f"repeats points_m[{i - 2}]"
            r.bad("points_m", f"points_m[{i - 1}] {what}", "consecutive points at least 1e-6 m apart")
            return None
    if durations is not None:
        return MinSnap(c.pos, pts, durations, c.yaw, yaw)
    if corridor is not None:
        refined = corridor_points(full, corridor, MAX_CORRIDOR_POINTS)
        if refined is None:
            r.bad("max_deviation_m", f"{corridor:g} m cannot be met within {MAX_CORRIDOR_POINTS} points",
                  "a larger max_deviation_m")
            return None
        full = refined
    # Leg times in proportion to distance, then all scaled so that the peak speed is speed_m_s.
    durations = [math.dist(full[i - 1], full[i]) for i in range(1, len(full))]
    peak = peak_speed(full, durations)
    seg = MinSnap(c.pos, full[1:], [d * peak / speed for d in durations], c.yaw, yaw)
    seg.given = [c.pos, *pts]
    return seg


BUILDERS = {
    "takeoff": _takeoff,
    "hover": _hover,
    "line": _line,
    "step": _step,
    "circle": lambda r, c: _circle(r, c, helix=False),
    "helix": lambda r, c: _circle(r, c, helix=True),
    "figure8": _figure8,
    "sine": _sine,
    "waypoints": _waypoints,
    "land": _land,
}
