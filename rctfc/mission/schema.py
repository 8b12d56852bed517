"""Mission files (schema version 1, docs/MISSIONS.md): validation with file:line messages, and loading.

Frame NED (z down), metres, seconds; angles in degrees unless the key ends in `_rad`. Every mission
starts at rest at the origin; `start: ground` missions must begin with a takeoff and stay above z = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from rctfc import inputfile
from rctfc.errors import InputError
from rctfc.mission.builders import BUILDERS, COMMON_KEYS, MAX_MISSION_S, MAX_SEGMENTS, SEGMENT_KEYS, Ctx
from rctfc.mission.segments import MinSnap, Segment
from rctfc.mission.source import Problems, Reader, Val, from_python, parse_yaml
from rctfc.mission.trajectory import Peak, Stats, Trajectory, merge, shifted, stats, tilt_rad

SCHEMA_VERSION = 1
TOP_KEYS = ["version", "name", "description", "frame", "units", "start", "scenario", "metrics_from_s", "max_error_m",
            "limits",
            "origin", "segments"]
UNITS = {"length": "m", "time": "s", "angle": "deg"}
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
    max_error_m: float | None = None  # divergence verdict of rctfc fly (None: rctfc.verdict.DEFAULT_MAX_ERROR_M)

    @property
    def duration_s(self) -> float:
        return self.trajectory.duration_s

    def stats(self, dt_s: float = 0.01) -> Stats:
        """Peaks over the whole mission (per segment, see segment_stats: cost bounded per segment)."""
        out = None
        for seg, t0 in zip(self.segments, self.trajectory.starts_s, strict=True):
            st = shifted(segment_stats(seg, dt_s), t0)
            out = st if out is None else merge(out, st)
        return out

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
    """Peaks of one segment over its own duration, sampled in its check windows (a bounded number of
    samples whatever its duration); a long incommensurate sine adds its analytic bound."""
    out = None
    for t0, t1, n in seg.check_windows(dt_s):
        st = stats(seg.sample, t0, t1, n=n)
        out = st if out is None else merge(out, st)
    bound = getattr(seg, "cruise_bound", lambda: None)()
    if bound is not None:
        v, a, ah, ad, zmax = bound
        t = seg.ramp_in_s
        out = merge(out, Stats(Peak(v, t), Peak(a, t), Peak(tilt_bound(ah, ad), t), Peak(zmax, t),
                               Peak(seg.start_pos[2] - seg.amp[2], t)))
    return out


def tilt_bound(acc_h_m_s2: float, acc_down_m_s2: float) -> float:
    """The largest tilt (rad) with horizontal acceleration <= acc_h and downward acceleration <= acc_down."""
    return tilt_rad((acc_h_m_s2, 0.0, acc_down_m_s2))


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
    max_error = r.number("max_error_m", default=None, lo=0.0, lo_open=True, unit="m")
    limits = _limits(r, problems)
    origin = _origin(r, problems)

    segs_val = r.d.get("segments")
    if segs_val is None or not isinstance(segs_val.v, list) or not segs_val.v:
        r.bad("segments", "missing or empty" if segs_val is None or segs_val.v in (None, []) else
              "is not a list", "a non-empty list of segments: " + ", ".join(SEGMENT_KEYS))
        return None
    n = len(segs_val.v)
    if n > MAX_SEGMENTS:
        r.bad("segments", f"has {n} segments", f"at most {MAX_SEGMENTS}")
        return None
    segments: list[Segment] = []
    ctx = Ctx(pos=(0.0, 0.0, 0.0), yaw=0.0, index=0, last=False)
    total_s = 0.0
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
        total_s += seg.duration_s
        if not total_s <= MAX_MISSION_S:  # durations derived from speeds, turns, loops
            problems.add(sv.where, seg.label, f"ends at t = {total_s:.4g} s",
                         f"missions of at most {MAX_MISSION_S:g} s: fewer turns or loops, a higher speed")
            return None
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
                   start=start, scenario=scenario, limits=limits, origin=origin, metrics_from_s=metrics_from or 0.0,
                   max_error_m=max_error)


def _assert_joins(traj: Trajectory) -> None:
    """Internal consistency: each segment starts exactly where (and as) the previous one ended (a `step`
    jumps on purpose: only its start_pos must match)."""
    for a, b in zip(traj.segments, traj.segments[1:], strict=False):
        if b.kind == "step":
            if math.dist(a.sample(a.duration_s).pos, b.start_pos) > 1e-6:
                raise AssertionError(f"step {b.label} does not start where {a.label} ends")
            continue
        ra, rb = a.sample(a.duration_s), b.sample(0.0)
        for va, vb in ((ra.pos, rb.pos), (ra.vel, rb.vel), (ra.acc, rb.acc)):
            if math.dist(va, vb) > 1e-6:
                raise AssertionError(f"discontinuous join {a.label} -> {b.label}: {va} vs {vb}")


# ---------------------------------------------------------------- entry points


def _read_tree(path: str, problems: Problems) -> Val | None:
    from rctfc.mission import qgc  # importers, loaded only when needed

    p = Path(path)
    try:
        text = inputfile.read_text(p, path, "a mission file (.yaml, .plan, .waypoints)")
    except InputError as e:
        problems.items.append(str(e))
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
