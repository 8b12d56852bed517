"""Limits that end an offboard flight on a vehicle that is not ours: geofence and tilt. Pure code.

The fence is a cylinder around the mission's first reference point (NED; the node sets it, else the
first position seen): a horizontal radius and a maximum height above that point (metres). The tilt
limit bounds the angle between body z and the vertical (radians). A breach is reported once as one
line; the node then switches the vehicle to its land mode and ends the mission (exit 4). Limits come
from flags, else from the mission (its reach plus a margin, its tilt limit plus 15 deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rctfc.quat import Quat, Vec3, tilt_rad


@dataclass(frozen=True)
class Limits:
    fence_radius_m: float | None = None  # horizontal distance from the start
    fence_height_m: float | None = None  # height above the start (up = -z NED)
    tilt_max_rad: float | None = None

    def describe(self) -> str:
        parts = []
        if self.fence_radius_m is not None:
            parts.append(f"radius {self.fence_radius_m:g} m")
        if self.fence_height_m is not None:
            parts.append(f"height {self.fence_height_m:g} m")
        if self.tilt_max_rad is not None:
            parts.append(f"tilt {math.degrees(self.tilt_max_rad):g} deg")
        return ", ".join(parts) or "none"


class SafetyMonitor:
    """update(pos, quat) -> None while inside the limits, else the breach (one line)."""

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self.origin: Vec3 | None = None
        self.breach: str | None = None

    def set_origin(self, pos: Vec3) -> None:
        self.origin = pos

    def update(self, pos: Vec3, quat: Quat) -> str | None:
        if self.breach is not None:
            return self.breach
        lim, o = self.limits, self.origin
        if o is None:
            o = self.origin = pos
        dx, dy = pos[0] - o[0], pos[1] - o[1]
        if lim.fence_radius_m is not None and dx * dx + dy * dy > lim.fence_radius_m ** 2:
            self.breach = (f"geofence: {math.hypot(dx, dy):.2f} m from the start, radius {lim.fence_radius_m:g} m")
        elif lim.fence_height_m is not None and o[2] - pos[2] > lim.fence_height_m:
            self.breach = f"geofence: {o[2] - pos[2]:.2f} m above the start, limit {lim.fence_height_m:g} m"
        elif lim.tilt_max_rad is not None and (tilt := tilt_rad(quat)) > lim.tilt_max_rad:
            self.breach = f"tilt {math.degrees(tilt):.1f} deg, limit {math.degrees(lim.tilt_max_rad):g} deg"
        return self.breach
