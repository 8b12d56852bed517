"""Mission files (schema version 1, docs/MISSIONS.md): validation with file:line messages, and loading.

Frame NED (z down), metres, seconds; angles in degrees unless the key ends in `_rad`. Every mission
starts at rest at the origin; `start: ground` missions must begin with a takeoff and stay above z = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from rctfc.errors import InputError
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
    move_duration,
)
from rctfc.mission.source import Problems, Reader, Val, from_python, parse_yaml
from rctfc.mission.trajectory import Stats, Trajectory, stats
from rctfc.quat import Vec3

SCHEMA_VERSION = 1
TOP_KEYS = ["version", "name", "description", "frame", "units", "start", "scenario", "metrics_from_s", "limits",
            "origin", "segments"]
UNITS = {"length": "m", "time": "s", "angle": "deg"}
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
}
DEFAULT_SPEED_M_S = {"takeoff": 1.0, "line": 1.0, "land": 0.5, "waypoints": 1.0}
DEFAULT_RAMP_S = 3.0
DEFAULT_SINE_RAMP_S = 4.0
DEFAULT_CORRIDOR_M = 1.0  # waypoints: max distance of the path from the straight legs
GROUND_TOL_M = 1e-6


@dataclass(frozen=True)
class Limits:
    """What the vehicle can follow; every sample of the reference must stay within them."""

    max_speed_m_s: float = 5.0
    max_acc_m_s2: float = 4.0
    max_tilt_rad: float = math.radians(35.0)


@dataclass
class Mission:
    name: str
    source: Path
    segments: list[Segment]
    trajectory: Trajectory
    description: str = ""
    start: str = "ground"  # "ground": on the ground at the origin; "air": at rest in free air at the origin
    scenario: str | None = None  # suggested simulator scenario (sim.scenario.load_scenario name)
    limits: Limits = field(default_factory=Limits)
    origin: dict[str, float] | None = None  # geodetic origin of the local frame (lat_deg, lon_deg, alt_amsl_m)
    metrics_from_s: float = 0.0  # tracking metrics (RMS, max error) are taken from this mission time on

    @property
    def duration_s(self) -> float:
        return self.trajectory.duration_s

    def stats(self, dt_s: float = 0.01) -> Stats:
        return stats(self.trajectory.sample, 0.0, self.trajectory.duration_s, dt_s)

    def segment_stats(self, seg: Segment, dt_s: float = 0.01) -> Stats:
        return segment_stats(seg, dt_s)

    def summary(self) -> list[str]:
        """Short human-readable description: duration, peaks, segment list."""
        st = self.stats()
        lines = [
            f"{self.name}: {self.duration_s:.2f} s, {len(self.segments)} segments, start {self.start}"
            + (f", scenario {self.scenario}" if self.scenario else "")
            + (f", metrics from {self.metrics_from_s:g} s" if self.metrics_from_s else ""),
            f"  max speed {st.speed_m_s.value:.2f} m/s (t={st.speed_m_s.t_s:.2f} s), "
            f"max acc {st.acc_m_s2.value:.2f} m/s^2 (t={st.acc_m_s2.t_s:.2f} s), "
            f"max tilt {math.degrees(st.tilt_rad.value):.1f} deg (t={st.tilt_rad.t_s:.2f} s)",
            f"  limits {self.limits.max_speed_m_s:g} m/s, {self.limits.max_acc_m_s2:g} m/s^2, "
            f"{math.degrees(self.limits.max_tilt_rad):g} deg; z range {st.min_z_m.value:.2f} .. "
            f"{st.max_z_m.value:.2f} m (NED, down positive)",
        ]
        for i, (seg, t0) in enumerate(zip(self.segments, self.trajectory.starts_s, strict=True)):
            p = [round(x, 2) + 0.0 for x in seg.end_pos]
            extra = ""
            if isinstance(seg, MinSnap):
                added = len(seg.points) - len(seg.given)
                extra = f", through {len(seg.given) - 1} points" + (f" (+{added} on the legs)" if added else "")
            lines.append(f"  [{i}] {seg.kind:9s} {t0:7.2f} .. {t0 + seg.duration_s:7.2f} s  "
                         f"ends at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m{extra}")
        return lines


@dataclass
class _Ctx:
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
        return r.number("duration_s", lo=0.0, lo_open=True, unit="s")
    speed = r.number("speed_m_s", default=DEFAULT_SPEED_M_S[kind], lo=0.0, lo_open=True, unit="m/s")
    return None if speed is None else move_duration(distance_m, speed)


def _takeoff(r: Reader, c: _Ctx) -> Segment | None:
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


def _land(r: Reader, c: _Ctx) -> Segment | None:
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


def _hover(r: Reader, c: _Ctx) -> Segment | None:
    t = r.number("duration_s", lo=0.0, lo_open=True, unit="s")
    yaw = r.angle("yaw")
    if t is None or c.pos is None or r.failed():
        return None
    return Hover(c.pos, t, c.yaw, yaw)


def _line(r: Reader, c: _Ctx) -> Segment | None:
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


def _circle(r: Reader, c: _Ctx, helix: bool) -> Segment | None:
    radius = r.number("radius_m", lo=0.0, lo_open=True, unit="m")
    key = r.exclusive(["speed_m_s", "period_s"], required=True)
    rate = r.number(key, lo=0.0, lo_open=True, unit="m/s" if key == "speed_m_s" else "s") if key else None
    turns = r.number("turns", default=1.0, lo=0.0, lo_open=True)
    clockwise = r.choice("direction", ["cw", "ccw"], default="cw") == "cw"
    bearing = r.angle("center_bearing", default=0.0)
    ramp = r.number("ramp_s", default=DEFAULT_RAMP_S, lo=0.0, lo_open=True, unit="s")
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


def _figure8(r: Reader, c: _Ctx) -> Segment | None:
    length = r.number("length_m", lo=0.0, lo_open=True, unit="m")
    width = r.number("width_m", lo=0.0, lo_open=True, unit="m")
    period = r.number("period_s", lo=0.0, lo_open=True, unit="s")
    loops = r.number("loops", default=1.0, lo=0.0, lo_open=True)
    heading = r.angle("heading", default=0.0)
    ramp = r.number("ramp_s", default=DEFAULT_RAMP_S, lo=0.0, lo_open=True, unit="s")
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


def _sine(r: Reader, c: _Ctx) -> Segment | None:
    duration = r.number("duration_s", lo=0.0, lo_open=True, unit="s")
    amp = r.numbers("amplitude_m", n=3, scalar_ok=True, lo=0.0, unit="m")
    key = r.exclusive(["omega_rad_s", "frequency_hz"], required=True)
    rate = r.numbers(key, n=3, scalar_ok=True, lo=0.0, lo_open=True,
                     unit="rad/s" if key == "omega_rad_s" else "Hz") if key else None
    phase = r.angle("phase", default=[0.0, 0.0, 0.0], per_axis=True)
    ramp_in = r.number("ramp_in_s", default=DEFAULT_SINE_RAMP_S, lo=0.0, unit="s")
    ramp_out = r.number("ramp_out_s", default=ramp_in, lo=0.0, unit="s")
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


def _waypoints(r: Reader, c: _Ctx) -> Segment | None:
    pts = r.points("points_m")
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
        refined = corridor_points(full, corridor)
        if refined is None:
            r.bad("max_deviation_m", f"{corridor:g} m cannot be met with a few hundred added points",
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
    "circle": lambda r, c: _circle(r, c, helix=False),
    "helix": lambda r, c: _circle(r, c, helix=True),
    "figure8": _figure8,
    "sine": _sine,
    "waypoints": _waypoints,
    "land": _land,
}


# ---------------------------------------------------------------- mission


def _limits(r: Reader, problems: Problems) -> Limits:
    if not r.has("limits"):
        return Limits()
    lr = Reader(r.d["limits"], "limits", problems)
    if not lr.ok:
        return Limits()
    lr.check_keys(["max_speed_m_s", "max_acc_m_s2", "max_tilt_deg", "max_tilt_rad"])
    d = Limits()
    speed = lr.number("max_speed_m_s", default=d.max_speed_m_s, lo=0.0, lo_open=True, unit="m/s")
    acc = lr.number("max_acc_m_s2", default=d.max_acc_m_s2, lo=0.0, lo_open=True, unit="m/s^2")
    key = lr.exclusive(["max_tilt_deg", "max_tilt_rad"], required=False)
    tilt = d.max_tilt_rad
    if key == "max_tilt_deg":
        tilt_deg = lr.number(key, lo=0.0, lo_open=True, hi=89.0, unit="deg")
        tilt = None if tilt_deg is None else math.radians(tilt_deg)
    elif key == "max_tilt_rad":
        tilt = lr.number(key, lo=0.0, lo_open=True, hi=math.radians(89.0), unit="rad")
    return Limits(speed or d.max_speed_m_s, acc or d.max_acc_m_s2, tilt or d.max_tilt_rad)


def _origin(r: Reader, problems: Problems) -> dict[str, float] | None:
    if not r.has("origin"):
        return None
    o = Reader(r.d["origin"], "origin", problems)
    if not o.ok:
        return None
    o.check_keys(["lat_deg", "lon_deg", "alt_amsl_m"])
    out = {"lat_deg": o.number("lat_deg", lo=-90.0, hi=90.0, unit="deg"),
           "lon_deg": o.number("lon_deg", lo=-180.0, hi=180.0, unit="deg")}
    if o.has("alt_amsl_m"):
        out["alt_amsl_m"] = o.number("alt_amsl_m", unit="m")
    return None if o.failed() else out  # type: ignore[return-value]


def segment_stats(seg: Segment, dt_s: float = 0.01) -> Stats:
    """Peaks of one segment over its own duration."""
    return stats(seg.sample, 0.0, seg.duration_s, dt_s)


def _check_limits(seg: Segment, t0: float, limits: Limits, start: str, problems: Problems) -> None:
    st = segment_stats(seg)
    lab, where = seg.label, seg.where
    if st.speed_m_s.value > limits.max_speed_m_s * (1 + 1e-9):
        problems.add(where, lab, f"speed {st.speed_m_s.value:.3g} m/s at t={t0 + st.speed_m_s.t_s:.2f} s exceeds "
                     f"limits.max_speed_m_s", f"<= {limits.max_speed_m_s:g} m/s: slow this segment down")
    if st.acc_m_s2.value > limits.max_acc_m_s2 * (1 + 1e-9):
        problems.add(where, lab, f"acceleration {st.acc_m_s2.value:.3g} m/s^2 at t={t0 + st.acc_m_s2.t_s:.2f} s "
                     f"exceeds limits.max_acc_m_s2", f"<= {limits.max_acc_m_s2:g} m/s^2: slow down or widen")
    tilt = st.tilt_rad.value
    if tilt >= math.pi / 2:
        problems.add(where, lab, f"downward acceleration >= g at t={t0 + st.tilt_rad.t_s:.2f} s needs thrust "
                     f"pulling down", f"tilt <= {math.degrees(limits.max_tilt_rad):g} deg")
    elif tilt > limits.max_tilt_rad * (1 + 1e-9):
        problems.add(where, lab, f"tilt {math.degrees(tilt):.3g} deg at t={t0 + st.tilt_rad.t_s:.2f} s exceeds "
                     f"limits.max_tilt_deg", f"<= {math.degrees(limits.max_tilt_rad):g} deg")
    if start == "ground" and st.max_z_m.value > GROUND_TOL_M:
        problems.add(where, lab, f"goes {st.max_z_m.value:.3g} m below the ground (z > 0) at "
                     f"t={t0 + st.max_z_m.t_s:.2f} s", "z <= 0 (NED, down positive) when start is ground")


def build_mission(root: Val, path: str, problems: Problems, check_limits: bool = True) -> Mission | None:
    """Validate a mission tree, recording every problem; the Mission when there are none.
    check_limits=False skips the limits and ground checks (used by importers that then fit speeds)."""
    r = Reader(root, "", problems)
    if not r.ok:
        return None
    r.check_keys(TOP_KEYS)
    if r.has("version") and r.d["version"].v != SCHEMA_VERSION:
        r.bad("version", f"unsupported schema version {r.d['version'].v!r}", str(SCHEMA_VERSION))
    elif not r.has("version"):
        r.bad("version", "missing", str(SCHEMA_VERSION))
    r.choice("frame", ["NED"])
    if r.has("units"):
        ur = Reader(r.d["units"], "units", problems)
        if ur.ok:
            ur.check_keys(list(UNITS))
            for k, v in UNITS.items():
                ur.choice(k, [v])
    else:
        r.bad("units", "missing", "{length: m, time: s, angle: deg}")
    name = r.text("name", default=Path(path).stem)
    description = r.text("description", default="")
    start = r.choice("start", ["ground", "air"], default="ground")
    scenario = r.text("scenario", default=None)
    metrics_from = r.number("metrics_from_s", default=0.0, lo=0.0, unit="s")
    limits = _limits(r, problems)
    origin = _origin(r, problems)

    segs_val = r.d.get("segments")
    if segs_val is None or not isinstance(segs_val.v, list) or not segs_val.v:
        r.bad("segments", "missing or empty" if segs_val is None or segs_val.v in (None, []) else
              "is not a list", "a non-empty list of segments: " + ", ".join(SEGMENT_KEYS))
        return None
    segments: list[Segment] = []
    ctx = _Ctx(pos=(0.0, 0.0, 0.0), yaw=0.0, index=0, last=False)
    n = len(segs_val.v)
    for i, sv in enumerate(segs_val.v):
        sr = Reader(sv, f"segments[{i}]", problems)
        ctx.index, ctx.last = i, i == n - 1
        kind = sr.choice("type", list(SEGMENT_KEYS)) if sr.ok else None
        if kind is None:
            ctx.pos = None
            continue
        if i == 0 and start == "ground" and kind != "takeoff":
            sr.bad("type", f"a mission with start: ground must begin with takeoff, not {kind}",
                   "takeoff, or start: air")
        sr.check_keys(COMMON_KEYS + SEGMENT_KEYS[kind])
        seg = BUILDERS[kind](sr, ctx)
        if seg is None or sr.failed():
            ctx.pos = None
            continue
        seg.label, seg.where = f"segments[{i}] ({kind})", sv.where
        segments.append(seg)
        ctx.pos, ctx.yaw = seg.end_pos, seg.end_yaw
    if problems.items:
        return None
    traj = Trajectory(segments)
    _assert_joins(traj)
    if metrics_from is not None and metrics_from >= traj.duration_s:
        r.bad("metrics_from_s", f"{metrics_from:g} s is not before the end of the mission ({traj.duration_s:.3g} s)",
              f"0 <= metrics_from_s < {traj.duration_s:.3g}")
    for seg, t0 in zip(segments, traj.starts_s, strict=True):
        if check_limits:
            _check_limits(seg, t0, limits, start, problems)
    if problems.items:
        return None
    return Mission(name=name, source=Path(path), segments=segments, trajectory=traj, description=description,
                   start=start, scenario=scenario, limits=limits, origin=origin, metrics_from_s=metrics_from or 0.0)


def _assert_joins(traj: Trajectory) -> None:
    """Internal consistency: each segment starts exactly where (and as) the previous one ended."""
    for a, b in zip(traj.segments, traj.segments[1:], strict=False):
        ra, rb = a.sample(a.duration_s), b.sample(0.0)
        for va, vb in ((ra.pos, rb.pos), (ra.vel, rb.vel), (ra.acc, rb.acc)):
            if math.dist(va, vb) > 1e-6:
                raise AssertionError(f"discontinuous join {a.label} -> {b.label}: {va} vs {vb}")


# ---------------------------------------------------------------- entry points


def _read_tree(path: str, problems: Problems) -> Val | None:
    from rctfc.mission import qgc  # importers, loaded only when needed

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        problems.add(path, "", f"cannot read: {e.strerror}", "a readable mission file (.yaml, .plan, .waypoints)")
        return None
    except UnicodeDecodeError:
        problems.add(path, "", "not UTF-8 text", "a mission file (.yaml, .plan, .waypoints)")
        return None
    if p.suffix.lower() == ".plan" or qgc.is_wpl(text):
        try:
            return from_python(qgc.import_text(text, path), path)
        except InputError as e:
            problems.items.append(str(e))
            return None
    return parse_yaml(text, path, problems)


def check_mission(path: str | Path) -> tuple[Mission | None, list[str]]:
    """Validate a mission file (YAML, QGC .plan or QGC WPL 110): (mission or None, every problem)."""
    problems = Problems()
    tree = _read_tree(str(path), problems)
    mission = build_mission(tree, str(path), problems) if tree is not None else None
    return mission, problems.items


def load_mission(path: str | Path) -> Mission:
    """Load and validate a mission; raises InputError (the first problem, one line) if it is invalid."""
    mission, problems = check_mission(path)
    if mission is None:
        more = f" (and {len(problems) - 1} more; see rctfc mission check)" if len(problems) > 1 else ""
        raise InputError(problems[0] + more)
    return mission


def mission_from_data(data: dict, where: str) -> Mission:
    """Build a mission from plain Python data (same schema as the YAML); raises InputError."""
    problems = Problems()
    mission = build_mission(from_python(data, where), where, problems)
    if mission is None:
        raise InputError(problems.items[0])
    return mission
