"""A sequence of segments as one reference: sample(t_s) -> RefSample, plus offline statistics."""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

from rctfc.mission.segments import ZERO, Segment
from rctfc.types import RefSample
from rctfc.vehicle import GRAVITY_M_S2


class Trajectory:
    """Segments back to back from t = 0. Before 0: the start at rest; after duration_s: the end position
    held at rest (zero derivatives, final yaw)."""

    def __init__(self, segments: list[Segment]):
        if not segments:
            raise ValueError("a trajectory needs at least one segment")
        self.segments = list(segments)
        starts, t = [], 0.0
        for seg in self.segments:
            starts.append(t)
            t += seg.duration_s
        self.starts_s = starts
        self.duration_s = t
        self._seg_ends = [s + seg.duration_s for s, seg in zip(starts, self.segments, strict=True)]
        self._i = 0
        last = self.segments[-1]
        self._end_pos = last.end_pos
        self._end_yaw = last.end_yaw

    def segment_at(self, t_s: float) -> int:
        """Index of the segment active at t_s (clamped)."""
        i = bisect_right(self.starts_s, t_s) - 1
        return min(max(i, 0), len(self.segments) - 1)

    def sample(self, t_s: float) -> RefSample:
        """Reference at time t_s (s since mission start): NED m, m/s, m/s^2, m/s^3, m/s^4, yaw rad, rad/s."""
        i = self._i  # consecutive calls usually stay in the same segment
        t0 = self.starts_s[i]
        if t_s < t0 or t_s >= self._seg_ends[i]:
            if t_s > self.duration_s:
                return RefSample(self._end_pos, ZERO, ZERO, ZERO, ZERO, self._end_yaw, 0.0)
            if t_s <= 0.0:
                return self.segments[0].sample(0.0)
            i = self._i = self.segment_at(t_s)
            t0 = self.starts_s[i]
        return self.segments[i].sample(t_s - t0)


@dataclass(frozen=True)
class Peak:
    value: float
    t_s: float


def tilt_rad(acc_ned: tuple[float, float, float], g: float = GRAVITY_M_S2) -> float:
    """Tilt of the thrust axis needed for acceleration acc (NED): atan(|a_h| / (g - a_down)); pi/2 or more
    when the reference accelerates downwards at g or faster (thrust would have to pull down)."""
    ah = math.hypot(acc_ned[0], acc_ned[1])
    return math.atan2(ah, g - acc_ned[2])


@dataclass(frozen=True)
class Stats:
    """Peaks of a trajectory (or a time window of it), sampled every dt_s."""

    speed_m_s: Peak
    acc_m_s2: Peak
    tilt_rad: Peak
    max_z_m: Peak  # lowest point (NED z is down)
    min_z_m: Peak  # highest point


def merge(a: Stats, b: Stats) -> Stats:
    """The peaks of two windows together."""
    def hi(p: Peak, q: Peak) -> Peak:
        return q if q.value > p.value else p

    def lo(p: Peak, q: Peak) -> Peak:
        return q if q.value < p.value else p

    return Stats(hi(a.speed_m_s, b.speed_m_s), hi(a.acc_m_s2, b.acc_m_s2), hi(a.tilt_rad, b.tilt_rad),
                 hi(a.max_z_m, b.max_z_m), lo(a.min_z_m, b.min_z_m))


def shifted(s: Stats, dt_s: float) -> Stats:
    """The same peaks with their times moved by dt_s."""
    return Stats(*(Peak(p.value, p.t_s + dt_s) for p in (s.speed_m_s, s.acc_m_s2, s.tilt_rad, s.max_z_m, s.min_z_m)))


def stats(sample, t0_s: float, t1_s: float, dt_s: float = 0.005, n: int | None = None) -> Stats:
    """Peak speed, acceleration, tilt and z of sample(t) over [t0_s, t1_s] (both ends included), in n
    intervals (default: every dt_s)."""
    if n is None:
        n = max(1, math.ceil((t1_s - t0_s) / dt_s))
    best = {"v": Peak(-1.0, t0_s), "a": Peak(-1.0, t0_s), "tilt": Peak(-1.0, t0_s),
            "zmax": Peak(-math.inf, t0_s), "zmin": Peak(math.inf, t0_s)}
    for k in range(n + 1):
        t = t0_s + (t1_s - t0_s) * k / n
        r = sample(t)
        v = math.sqrt(r.vel[0] ** 2 + r.vel[1] ** 2 + r.vel[2] ** 2)
        a = math.sqrt(r.acc[0] ** 2 + r.acc[1] ** 2 + r.acc[2] ** 2)
        tl = tilt_rad(r.acc)
        z = r.pos[2]
        if v > best["v"].value:
            best["v"] = Peak(v, t)
        if a > best["a"].value:
            best["a"] = Peak(a, t)
        if tl > best["tilt"].value:
            best["tilt"] = Peak(tl, t)
        if z > best["zmax"].value:
            best["zmax"] = Peak(z, t)
        if z < best["zmin"].value:
            best["zmin"] = Peak(z, t)
    return Stats(best["v"], best["a"], best["tilt"], best["zmax"], best["zmin"])
