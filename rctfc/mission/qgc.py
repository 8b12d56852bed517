"""Import QGroundControl `.plan` (JSON) and `QGC WPL 110` waypoint files as mission data (schema v1).

Supported mission items: NAV_TAKEOFF (22), NAV_WAYPOINT (16, param1 = hold time s, param4 = yaw deg),
NAV_LAND (21); frames GLOBAL_RELATIVE_ALT (3, 6: altitude above home) and GLOBAL (0, 5: AMSL, needs the
home altitude). Latitude/longitude become local NED about the home position (the plan's
plannedHomePosition, or WPL line 0) or else the first item with coordinates, with a flat-earth
approximation (good to about 0.1 % over a few km). Any other item is an error naming the file, the item
index and the command.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from rctfc.errors import InputError

EARTH_RADIUS_M = 6378137.0  # WGS-84 equatorial radius
CMD_WAYPOINT, CMD_LAND, CMD_TAKEOFF = 16, 21, 22
SUPPORTED = "16 NAV_WAYPOINT, 21 NAV_LAND, 22 NAV_TAKEOFF"
CMD_NAMES = {
    16: "NAV_WAYPOINT", 17: "NAV_LOITER_UNLIM", 18: "NAV_LOITER_TURNS", 19: "NAV_LOITER_TIME",
    20: "NAV_RETURN_TO_LAUNCH", 21: "NAV_LAND", 22: "NAV_TAKEOFF", 82: "NAV_SPLINE_WAYPOINT",
    84: "NAV_VTOL_TAKEOFF", 85: "NAV_VTOL_LAND", 93: "NAV_DELAY", 112: "CONDITION_DELAY",
    177: "DO_JUMP", 178: "DO_CHANGE_SPEED", 183: "DO_SET_SERVO", 201: "DO_SET_ROI", 205: "DO_MOUNT_CONTROL",
    206: "DO_SET_CAM_TRIGG_DIST", 530: "SET_CAMERA_MODE", 2000: "IMAGE_START_CAPTURE",
    2500: "VIDEO_START_CAPTURE",
}
RELATIVE_FRAMES = (3, 6)  # MAV_FRAME_GLOBAL_RELATIVE_ALT(_INT)
AMSL_FRAMES = (0, 5)  # MAV_FRAME_GLOBAL(_INT)
FRAMES = "0/5 GLOBAL (AMSL), 3/6 GLOBAL_RELATIVE_ALT"
MIN_LEG_M = 0.01  # waypoints closer than this to the current point are skipped
SEGMENT_TYPES = ("smooth", "lines")


@dataclass
class Item:
    where: str  # "file: mission.items[3]" or "file:7"
    label: str  # "mission.items[3]" or "line 7 (seq 3)"
    command: int
    frame: int
    params: tuple[float, float, float, float]  # param1..param4 (NaN when empty)
    lat_deg: float
    lon_deg: float
    alt_m: float


def is_wpl(text: str) -> bool:
    return text.lstrip().startswith("QGC WPL")


def _f(v) -> float:
    """A JSON/text parameter as float (null/empty -> NaN)."""
    return math.nan if v is None else float(v)


def _has_coords(it: Item) -> bool:
    return math.isfinite(it.lat_deg) and math.isfinite(it.lon_deg) and not (it.lat_deg == 0 and it.lon_deg == 0)


def _cmd_text(cmd: int) -> str:
    return f"command {cmd} ({CMD_NAMES[cmd]})" if cmd in CMD_NAMES else f"command {cmd}"


# ---------------------------------------------------------------- parsers


def parse_plan(text: str, path: str) -> tuple[list[Item], tuple[float, float, float] | None, float | None]:
    """QGC .plan JSON -> (items, home (lat, lon, alt AMSL) or None, hoverSpeed m/s or None)."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"{path}:{e.lineno}: malformed JSON: {e.msg} (allowed: a QGroundControl .plan file)") from e
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise InputError(f"{path}: fileType: is {doc.get('fileType') if isinstance(doc, dict) else doc!r} "
                         "(allowed: Plan, a QGroundControl .plan file)")
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise InputError(f"{path}: mission.items: missing (allowed: a list of mission items)")
    home = None
    hp = mission.get("plannedHomePosition")
    if isinstance(hp, list) and len(hp) >= 2 and all(isinstance(v, (int, float)) for v in hp[:2]):
        alt = hp[2] if len(hp) > 2 and isinstance(hp[2], (int, float)) else math.nan
        home = (float(hp[0]), float(hp[1]), float(alt))
    speed = mission.get("hoverSpeed")
    speed = float(speed) if isinstance(speed, (int, float)) and speed > 0 else None
    items = []
    for i, raw in enumerate(mission["items"]):
        label = f"mission.items[{i}]"
        where = f"{path}: {label}"
        if not isinstance(raw, dict):
            raise InputError(f"{where}: is not a mission item (allowed: SimpleItem with {SUPPORTED})")
        if raw.get("type") != "SimpleItem":
            kind = raw.get("complexItemType", raw.get("type"))
            raise InputError(f"{where}: {raw.get('type')} {kind} is not supported "
                             f"(allowed: SimpleItem with {SUPPORTED})")
        cmd, frame, params = raw.get("command"), raw.get("frame"), raw.get("params")
        if not isinstance(cmd, int) or not isinstance(frame, int) or not isinstance(params, list) or len(params) != 7:
            raise InputError(f"{where}: needs integer command and frame and 7 params (allowed: QGC plan SimpleItem)")
        try:
            p = [_f(v) for v in params]
        except (TypeError, ValueError) as e:
            raise InputError(f"{where}: params: not numbers ({params!r}) (allowed: 7 numbers or null)") from e
        items.append(Item(where, label, cmd, frame, (p[0], p[1], p[2], p[3]), p[4], p[5], p[6]))
    return items, home, speed


WPL_FIELDS = "INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE"


def parse_wpl(text: str, path: str) -> tuple[list[Item], tuple[float, float, float] | None]:
    """QGC WPL 110 text -> (items, home or None). Line with index 0 and command 16 is the home position
    (Mission Planner / ArduPilot convention): the origin, not flown. param4 (yaw) 0 means no yaw given."""
    lines = text.splitlines()
    header = lines[0].strip() if lines else ""
    if header != "QGC WPL 110":
        raise InputError(f"{path}:1: header: is {header!r} (allowed: QGC WPL 110)")
    items, home = [], None
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cols = line.split("\t") if "\t" in line else line.split()
        cols = [c.strip() for c in cols]
        if len(cols) != 12:
            raise InputError(f"{path}:{n}: expected 12 fields, got {len(cols)} (allowed: {WPL_FIELDS})")
        try:
            seq, _, frame, cmd = (int(c) for c in cols[:4])
            p = [float(c) for c in cols[4:11]]
        except ValueError as e:
            raise InputError(f"{path}:{n}: not a number: {e} (allowed: {WPL_FIELDS})") from e
        if seq == 0 and cmd == CMD_WAYPOINT:
            home = (p[4], p[5], p[6] if frame in AMSL_FRAMES else math.nan)
            continue
        yaw = math.nan if p[3] == 0.0 else p[3]  # Mission Planner writes 0 for "no yaw given"
        items.append(Item(f"{path}:{n}", f"line {n} (seq {seq})", cmd, frame, (p[0], p[1], p[2], yaw),
                          p[4], p[5], p[6]))
    return items, home


# ---------------------------------------------------------------- conversion


class _Builder:
    """Turns items into segments: path points accumulate and are flushed into waypoints/line segments."""

    def __init__(self, style: str, speed: float):
        self.style, self.speed = style, speed
        self.segments: list[dict] = []
        self.pending: list[tuple[tuple[float, float, float], str]] = []  # (point, where)
        self.pending_yaw: float | None = None
        self.pos = (0.0, 0.0, 0.0)  # end of the last point added
        self.yaw_deg = 0.0  # yaw the vehicle will have, degrees

    def yaw_change(self, yaw_deg: float | None) -> float | None:
        """yaw_deg if it differs from the current yaw (and make it current), else None."""
        if yaw_deg is None or abs((yaw_deg - self.yaw_deg + 180.0) % 360.0 - 180.0) < 1e-6:
            return None
        self.yaw_deg = yaw_deg
        return yaw_deg

    def add_point(self, p: tuple[float, float, float], where: str, yaw_deg: float | None) -> None:
        yaw_deg = self.yaw_change(yaw_deg)
        if math.dist(p, self.pos) < MIN_LEG_M:
            if yaw_deg is not None:  # turn on the spot
                self.flush()
                self.segments.append({"type": "hover", "duration_s": 2.0, "yaw_deg": yaw_deg, "__where__": where})
            return
        self.pending.append((p, where))
        self.pos = p
        if yaw_deg is not None:  # a yaw change ends the smooth piece at this point
            self.pending_yaw = yaw_deg
            self.flush()

    def flush(self) -> None:
        if not self.pending:
            return
        yaw = {} if self.pending_yaw is None else {"yaw_deg": self.pending_yaw}
        if self.style == "smooth":
            self.segments.append({"type": "waypoints", "points_m": [list(p) for p, _ in self.pending],
                                  "speed_m_s": self.speed, **yaw, "__where__": self.pending[0][1]})
        else:
            for k, (p, where) in enumerate(self.pending):
                last = k == len(self.pending) - 1
                self.segments.append({"type": "line", "to_m": list(p), "speed_m_s": self.speed,
                                      **(yaw if last else {}), "__where__": where})
        self.pending, self.pending_yaw = [], None

    def add(self, seg: dict) -> None:
        self.flush()
        self.segments.append(seg)


def items_to_mission(items: list[Item], home: tuple[float, float, float] | None, path: str, kind: str,
                     speed_m_s: float, style: str = "smooth") -> dict:
    """Mission data (schema v1, plain Python) from parsed items."""
    if style not in SEGMENT_TYPES:
        raise InputError(f"{path}: style: is {style!r} (allowed: {', '.join(SEGMENT_TYPES)})")
    for it in items:
        if it.command not in (CMD_WAYPOINT, CMD_LAND, CMD_TAKEOFF):
            raise InputError(f"{it.where}: {_cmd_text(it.command)} is not supported (allowed: {SUPPORTED})")
        if it.frame not in RELATIVE_FRAMES + AMSL_FRAMES:
            raise InputError(f"{it.where}: frame: {it.frame} with {_cmd_text(it.command)} is not supported "
                             f"(allowed: {FRAMES})")
    if home is None:
        first = next((it for it in items if _has_coords(it)), None)
        if first is None:
            raise InputError(f"{path}: no item has latitude/longitude and there is no home position "
                             "(allowed: a plannedHomePosition or items with coordinates)")
        home = (first.lat_deg, first.lon_deg, first.alt_m if first.frame in AMSL_FRAMES else math.nan)
    lat0, lon0, alt0 = home
    cos_lat0 = math.cos(math.radians(lat0))
    b = _Builder(style, speed_m_s)

    def local(it: Item) -> tuple[float, float, float]:
        if it.frame in AMSL_FRAMES:
            if not math.isfinite(alt0):
                raise InputError(f"{it.where}: frame: {it.frame} (AMSL altitude) needs the home altitude "
                                 f"(allowed: {FRAMES}; frame 3 is relative to home)")
            up = it.alt_m - alt0
        else:
            up = it.alt_m
        if not math.isfinite(up):
            raise InputError(f"{it.where}: altitude (param7) is empty (allowed: a number in m)")
        if _has_coords(it):
            n = math.radians(it.lat_deg - lat0) * EARTH_RADIUS_M
            e = math.radians(it.lon_deg - lon0) * EARTH_RADIUS_M * cos_lat0
        else:  # no coordinates: at the current horizontal position
            n, e = b.pos[0], b.pos[1]
        return (round(n, 3), round(e, 3), round(-up, 3) + 0.0)

    airborne = False
    for it in items:
        p = local(it)
        yaw = None if not math.isfinite(it.params[3]) else round(it.params[3], 3)
        if it.command == CMD_TAKEOFF:
            if airborne:
                raise InputError(f"{it.where}: {_cmd_text(it.command)} while already flying (allowed: takeoff "
                                 "first, or after a land)")
            if p[2] >= 0:
                raise InputError(f"{it.where}: takeoff altitude {-p[2]:g} m is not above home (allowed: > 0 m)")
            b.add({"type": "takeoff", "altitude_m": -p[2], "__where__": it.where, **_yaw(b.yaw_change(yaw))})
            b.pos, airborne = (b.pos[0], b.pos[1], p[2]), True
            if _has_coords(it):
                b.add_point(p, it.where, None)
            continue
        if not airborne:  # plans without an explicit takeoff: climb to the first item's altitude
            if p[2] >= 0:
                raise InputError(f"{it.where}: {_cmd_text(it.command)} at {-p[2]:g} m before any takeoff "
                                 "(allowed: a takeoff item first)")
            b.add({"type": "takeoff", "altitude_m": -p[2], "__where__": it.where})
            b.pos, airborne = (b.pos[0], b.pos[1], p[2]), True
        if it.command == CMD_WAYPOINT:
            b.add_point(p, it.where, yaw)
            hold = it.params[0]
            if math.isfinite(hold) and hold > 0:
                b.add({"type": "hover", "duration_s": hold, "__where__": it.where})
        else:  # land: fly over the landing point (if given), then descend to the ground
            if _has_coords(it):
                b.add_point((p[0], p[1], b.pos[2]), it.where, None)
            b.add({"type": "land", "__where__": it.where, **_yaw(b.yaw_change(yaw))})
            b.pos, airborne = (b.pos[0], b.pos[1], 0.0), False
    b.flush()
    if not b.segments:
        raise InputError(f"{path}: no mission items (allowed: {SUPPORTED})")
    origin = {"lat_deg": lat0, "lon_deg": lon0}
    if math.isfinite(alt0):
        origin["alt_amsl_m"] = alt0
    return {
        "version": 1,
        "name": Path(path).stem,
        "description": f"imported from {Path(path).name} ({kind}, {len(items)} items)",
        "frame": "NED",
        "units": {"length": "m", "time": "s", "angle": "deg"},
        "start": "ground",
        "scenario": "nominal",
        "origin": origin,
        "segments": b.segments,
    }


def _yaw(yaw: float | None) -> dict:
    return {} if yaw is None else {"yaw_deg": yaw}


def fit_to_limits(data: dict, where: str, max_iter: int = 12) -> dict:
    """Lower the speed of waypoint/line segments until the mission meets its limits (speed, acc, tilt)."""
    from rctfc.mission.schema import Limits, build_mission
    from rctfc.mission.source import Problems, from_python

    for _ in range(max_iter):
        probs = Problems()
        mission = build_mission(from_python(data, where), where, probs, check_limits=False)
        if mission is None:
            return data  # not a limits problem: validation reports it
        lim: Limits = mission.limits
        factor = 1.0
        for seg, raw in zip(mission.segments, data["segments"], strict=True):
            if raw["type"] not in ("waypoints", "line"):
                continue
            st = mission.segment_stats(seg)
            tan_max = math.tan(lim.max_tilt_rad)
            factor = max(factor, st.speed_m_s.value / lim.max_speed_m_s,
                         math.sqrt(st.acc_m_s2.value / lim.max_acc_m_s2),
                         math.sqrt(max(math.tan(min(st.tilt_rad.value, 1.5)) / tan_max, 0.0)))
        if factor <= 1.0:
            return data
        for raw in data["segments"]:
            if raw["type"] in ("waypoints", "line"):
                raw["speed_m_s"] = round(raw["speed_m_s"] / (factor * 1.02), 3)
    return data


def import_text(text: str, path: str, speed_m_s: float | None = None, style: str = "smooth") -> dict:
    """Mission data from the text of a .plan or QGC WPL 110 file, slowed down to meet the default limits.

    speed_m_s: peak speed along the path (default: the plan's hoverSpeed, else 2 m/s). Style "smooth":
    minimum-snap pieces through the waypoints; "lines": straight rest-to-rest lines, stopping at each.
    """
    if is_wpl(text):
        items, home = parse_wpl(text, path)
        plan_speed, kind = None, "QGC WPL 110"
    else:
        items, home, plan_speed = parse_plan(text, path)
        kind = "QGroundControl plan"
    speed = speed_m_s or plan_speed or 2.0
    data = items_to_mission(items, home, path, kind, speed, style)
    return fit_to_limits(data, path)
