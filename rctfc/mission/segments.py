"""Time-parametrised trajectory segments (NED metres, seconds, radians), sampled in plain floats.

Every segment starts at rest at `start_pos` (the end of the previous one). All but `sine` with
`ramp_out_s = 0` also end at rest (velocity, acceleration and jerk zero), so joins are continuous by
construction. `sample(tau)` takes the local time tau in [0, duration_s].

Yaw: each segment turns from `start_yaw` to `end_yaw` (shortest way) along a nonic smoothstep over its
whole duration; yaw is reported wrapped into [-pi, pi).
"""

from __future__ import annotations

import math
from bisect import bisect_right

from rctfc.mission.minsnap import leg_coefficients, solve_min_snap
from rctfc.mission.smooth import s7, s7_integral, s9, wrap_pi
from rctfc.quat import Vec3
from rctfc.types import RefSample

ZERO: Vec3 = (0.0, 0.0, 0.0)
SINE_PERIOD_SEARCH = 64  # sine: look for a common period within this many periods of the slowest axis
SINE_FULL_CHECK_S = 60.0  # sine: a cruise this short is sampled whole
MAX_CHECK_SAMPLES = 6000  # per check window: the limits check costs the same for any duration


class Segment:
    """Base: duration, start/end position and yaw, yaw blend. Subclasses implement sample()."""

    kind = "segment"
    ends_at_rest = True

    def __init__(self, start_pos: Vec3, duration_s: float, start_yaw: float, end_yaw: float | None):
        self.start_pos = start_pos
        self.duration_s = float(duration_s)
        self.start_yaw = wrap_pi(start_yaw)
        self._dyaw = 0.0 if end_yaw is None else wrap_pi(end_yaw - start_yaw)
        self.end_yaw = wrap_pi(self.start_yaw + self._dyaw)
        self._inv_t = 1.0 / self.duration_s if self.duration_s > 0.0 else 0.0
        self.label = self.kind  # set by the loader, e.g. "segments[2] (circle)"
        self.where = ""  # location in the source file, e.g. "mission/x.yaml:12"

    def _yaw(self, tau: float) -> tuple[float, float]:
        """(yaw rad, yaw rate rad/s) at local time tau."""
        if self._dyaw == 0.0:
            return self.start_yaw, 0.0
        s = s9(tau * self._inv_t)
        return wrap_pi(self.start_yaw + self._dyaw * s[0]), self._dyaw * s[1] * self._inv_t

    @property
    def end_pos(self) -> Vec3:
        return self.sample(self.duration_s).pos

    def sample(self, tau: float) -> RefSample:  # pragma: no cover - abstract
        raise NotImplementedError

    def check_windows(self, dt_s: float) -> list[tuple[float, float, int]]:
        """Where the limits check samples this segment: (tau0, tau1, intervals) windows whose samples
        see every speed, acceleration and height the segment reaches. Subclasses keep the number of
        samples bounded whatever the duration (the check's cost must not grow with mission seconds)."""
        return [(0.0, self.duration_s, _n(self.duration_s, dt_s))]


def _n(span_s: float, dt_s: float, cap: int = MAX_CHECK_SAMPLES) -> int:
    """Sample intervals for a window: every dt_s, but at most cap."""
    return max(1, min(cap, math.ceil(span_s / dt_s)))


class Hover(Segment):
    """Hold the start position for duration_s (optionally turning yaw)."""

    kind = "hover"

    def check_windows(self, dt_s: float) -> list[tuple[float, float, int]]:
        return [(0.0, self.duration_s, 1)]  # at rest throughout

    def sample(self, tau: float) -> RefSample:
        yaw, rate = self._yaw(tau)
        return RefSample(self.start_pos, ZERO, ZERO, ZERO, ZERO, yaw, rate)


class Move(Segment):
    """Straight rest-to-rest move p = p0 + (p1 - p0) S9(tau / T): takeoff, line, land."""

    def __init__(self, kind: str, start_pos: Vec3, end_pos: Vec3, duration_s: float,
                 start_yaw: float, end_yaw: float | None):
        self.kind = kind
        super().__init__(start_pos, duration_s, start_yaw, end_yaw)
        self._end = end_pos
        self._d = (end_pos[0] - start_pos[0], end_pos[1] - start_pos[1], end_pos[2] - start_pos[2])

    @property
    def end_pos(self) -> Vec3:
        return self._end

    def check_windows(self, dt_s: float) -> list[tuple[float, float, int]]:
        return [(0.0, self.duration_s, _n(self.duration_s, dt_s, 2000))]  # one S9 profile, scaled

    def sample(self, tau: float) -> RefSample:
        it = self._inv_t
        s0, s1, s2, s3, s4 = s9(tau * it)
        s1 *= it
        s2 *= it * it
        s3 *= it * it * it
        s4 *= it * it * it * it
        dx, dy, dz = self._d
        x, y, z = self.start_pos
        yaw, rate = self._yaw(tau)
        return RefSample(
            (x + dx * s0, y + dy * s0, z + dz * s0),
            (dx * s1, dy * s1, dz * s1),
            (dx * s2, dy * s2, dz * s2),
            (dx * s3, dy * s3, dz * s3),
            (dx * s4, dy * s4, dz * s4),
            yaw,
            rate,
        )


class Step(Segment):
    """A raw position step: the reference jumps to end_pos at the segment's start and holds it for
    duration_s (velocity and higher derivatives zero). NOT smooth, on purpose: it tests the controller's
    response to a step (the vehicle cannot follow a jump; expect overshoot and saturation)."""

    kind = "step"

    def __init__(self, start_pos: Vec3, end_pos: Vec3, duration_s: float, start_yaw: float,
                 end_yaw: float | None):
        super().__init__(start_pos, duration_s, start_yaw, end_yaw)
        self._end = end_pos

    @property
    def end_pos(self) -> Vec3:
        return self._end

    def sample(self, tau: float) -> RefSample:
        yaw, rate = self._yaw(tau)
        return RefSample(self._end, ZERO, ZERO, ZERO, ZERO, yaw, rate)


def move_duration(distance_m: float, peak_speed_m_s: float) -> float:
    """Duration of an S9 rest-to-rest move whose peak speed is peak_speed_m_s."""
    return distance_m * (630.0 / 256.0) / peak_speed_m_s


# --- shapes driven by a phase angle theta(t) (circle, helix, figure-8) ---

# d^k p / dtheta^k for k = 0..4, flat: (x0, y0, z0, x1, y1, z1, ..., x4, y4, z4)
ShapeDerivs = tuple[float, ...]


class CircleShape:
    """Horizontal circle (optionally climbing: a helix). bearing = compass angle centre -> point."""

    def __init__(self, center: Vec3, radius_m: float, bearing0_rad: float, clockwise: bool,
                 dz_per_rad: float = 0.0):
        self.c = center
        self.r = radius_m
        self.b0 = bearing0_rad
        self.sig = 1.0 if clockwise else -1.0  # clockwise seen from above = bearing increasing
        self.kz = dz_per_rad

    def __call__(self, th: float) -> ShapeDerivs:
        b = self.b0 + self.sig * th
        rc, rs = self.r * math.cos(b), self.r * math.sin(b)
        sg, kz, c = self.sig, self.kz, self.c
        return (c[0] + rc, c[1] + rs, c[2] + kz * th,
                -sg * rs, sg * rc, kz,
                -rc, -rs, 0.0,
                sg * rs, -sg * rc, 0.0,
                rc, rs, 0.0)


class Figure8Shape:
    """Figure-8 through its crossing point p0: x = L/2 sin th along heading h, y = W/2 sin 2th to its right."""

    def __init__(self, p0: Vec3, length_m: float, width_m: float, heading_rad: float):
        self.p0 = p0
        self.a = 0.5 * length_m
        self.b = 0.5 * width_m
        self.ch, self.sh = math.cos(heading_rad), math.sin(heading_rad)

    def __call__(self, th: float) -> ShapeDerivs:
        a1, a2 = self.a * math.sin(th), self.a * math.cos(th)
        b1, b2 = self.b * math.sin(2.0 * th), self.b * math.cos(2.0 * th)
        ch, sh = self.ch, self.sh
        # x derivatives: a1, a2, -a1, -a2, a1; y derivatives: b1, 2 b2, -4 b1, -8 b2, 16 b1
        n0, e0 = a1 * ch - b1 * sh, a1 * sh + b1 * ch
        n1, e1 = a2 * ch - 2.0 * b2 * sh, a2 * sh + 2.0 * b2 * ch
        n2, e2 = -a1 * ch + 4.0 * b1 * sh, -a1 * sh - 4.0 * b1 * ch
        n3, e3 = -a2 * ch + 8.0 * b2 * sh, -a2 * sh - 8.0 * b2 * ch
        n4, e4 = a1 * ch - 16.0 * b1 * sh, a1 * sh + 16.0 * b1 * ch
        p = self.p0
        return (p[0] + n0, p[1] + e0, p[2], n1, e1, 0.0, n2, e2, 0.0, n3, e3, 0.0, n4, e4, 0.0)


class PhaseSegment(Segment):
    """p(t) = shape(theta(t)); theta' ramps 0 -> omega -> 0 with S7 over ramp_s at each end (C4, rest to rest).

    Total angle theta_total = omega (T_cruise + ramp_s); derivatives by Faa di Bruno up to snap.
    """

    def __init__(self, kind: str, start_pos: Vec3, shape, omega_rad_s: float, theta_total_rad: float,
                 ramp_s: float, start_yaw: float, end_yaw: float | None):
        self.kind = kind
        self.shape = shape
        self.omega = omega_rad_s
        self.theta_total = theta_total_rad
        self.ramp_s = ramp_s
        self.cruise_s = theta_total_rad / omega_rad_s - ramp_s
        super().__init__(start_pos, self.cruise_s + 2.0 * ramp_s, start_yaw, end_yaw)

    def check_windows(self, dt_s: float) -> list[tuple[float, float, int]]:
        """The ramps, and one period of the cruise (the shape repeats every 2 pi of theta; a helix's
        height is monotonic, so its extremes are at the ends)."""
        tr, cruise = self.ramp_s, self.cruise_s
        period = min(cruise, 2.0 * math.pi / self.omega)
        return [(0.0, tr, _n(tr, dt_s)), (tr, tr + period, _n(period, dt_s)),
                (tr + cruise, self.duration_s, _n(tr, dt_s))]

    def _phase(self, tau: float) -> tuple[float, float, float, float, float]:
        """theta and its time derivatives 1..4 (rad, rad/s, ...)."""
        w, tr = self.omega, self.ramp_s
        if tau < tr:
            s0, s1, s2, s3, _ = s7(tau / tr)
            return w * tr * s7_integral(tau / tr), w * s0, w * s1 / tr, w * s2 / tr**2, w * s3 / tr**3
        if tau <= tr + self.cruise_s:
            return w * (tau - 0.5 * tr), w, 0.0, 0.0, 0.0
        v = min((self.duration_s - tau) / tr, 1.0)
        s0, s1, s2, s3, _ = s7(v)
        return (self.theta_total - w * tr * s7_integral(v), w * s0, -w * s1 / tr, w * s2 / tr**2,
                -w * s3 / tr**3)

    def sample(self, tau: float) -> RefSample:
        h0, h1, h2, h3, h4 = self._phase(tau)
        x0, y0, z0, x1, y1, z1, x2, y2, z2, x3, y3, z3, x4, y4, z4 = self.shape(h0)
        # Faa di Bruno, with p^(k) = d^k p / dtheta^k and h_k = d^k theta / dt^k:
        # v = p1 h1; a = p2 h1^2 + p1 h2; j = p3 h1^3 + 3 p2 h1 h2 + p1 h3;
        # snap = p4 h1^4 + 6 p3 h1^2 h2 + p2 (3 h2^2 + 4 h1 h3) + p1 h4
        q2 = h1 * h1
        q3 = q2 * h1
        q4 = q2 * q2
        c3 = 3.0 * h1 * h2
        c4a = 6.0 * q2 * h2
        c4b = 3.0 * h2 * h2 + 4.0 * h1 * h3
        yaw, rate = self._yaw(tau)
        return RefSample(
            (x0, y0, z0),
            (x1 * h1, y1 * h1, z1 * h1),
            (x2 * q2 + x1 * h2, y2 * q2 + y1 * h2, z2 * q2 + z1 * h2),
            (x3 * q3 + x2 * c3 + x1 * h3, y3 * q3 + y2 * c3 + y1 * h3, z3 * q3 + z2 * c3 + z1 * h3),
            (x4 * q4 + x3 * c4a + x2 * c4b + x1 * h4, y4 * q4 + y3 * c4a + y2 * c4b + y1 * h4,
             z4 * q4 + z3 * c4a + z2 * c4b + z1 * h4),
            yaw,
            rate,
        )


class Sine(Segment):
    """Per-axis sine about the start point, p = p0 + E(t) A sin(w t + phi), E an S7 envelope (C3).

    E ramps 0 -> 1 over ramp_in_s and 1 -> 0 over ramp_out_s; between them p is exactly the sine.
    ramp_out_s = 0 leaves the segment ending in motion (allowed only as the last segment).
    """

    kind = "sine"

    def __init__(self, start_pos: Vec3, duration_s: float, amplitude_m: Vec3, omega_rad_s: Vec3,
                 phase_rad: Vec3, ramp_in_s: float, ramp_out_s: float, start_yaw: float,
                 end_yaw: float | None):
        super().__init__(start_pos, duration_s, start_yaw, end_yaw)
        self.amp, self.omega, self.phase = amplitude_m, omega_rad_s, phase_rad
        self.ramp_in_s, self.ramp_out_s = ramp_in_s, ramp_out_s
        self.ends_at_rest = ramp_out_s > 0.0
        self._axes = tuple(zip(start_pos, amplitude_m, omega_rad_s, phase_rad, strict=True))

    def common_period_s(self) -> float | None:
        """The smallest T <= SINE_PERIOD_SEARCH periods of the slowest axis after which every moving axis
        repeats, or None (incommensurate frequencies)."""
        ws = [w for a, w in zip(self.amp, self.omega, strict=True) if a != 0.0]
        if not ws:
            return 0.0
        base = 2.0 * math.pi / min(ws)
        for k in range(1, SINE_PERIOD_SEARCH + 1):
            cycles = [w * k * base / (2.0 * math.pi) for w in ws]
            if all(abs(c - round(c)) < 1e-9 * max(1.0, c) for c in cycles):
                return k * base
        return None

    def check_windows(self, dt_s: float) -> list[tuple[float, float, int]]:
        """The ramps, and the cruise between them: one common period of the axes, or all of it when it
        is shorter than SINE_FULL_CHECK_S (else cruise_bound() covers it)."""
        t_in, t_out, d = self.ramp_in_s, self.ramp_out_s, self.duration_s
        cruise = d - t_in - t_out
        period = self.common_period_s()
        span = min(cruise, SINE_FULL_CHECK_S if period is None else period)
        wins = [(t_in, t_in + span, _n(span, dt_s)), (d - t_out, d, _n(t_out, dt_s))]
        return ([(0.0, t_in, _n(t_in, dt_s))] if t_in > 0.0 else []) + wins

    def cruise_bound(self) -> tuple[float, float, float, float, float] | None:
        """Upper bounds (speed m/s, acceleration m/s^2, horizontal acc, down acc, lowest z m) over a cruise
        that check_windows() does not sample whole (long, incommensurate frequencies), else None."""
        cruise = self.duration_s - self.ramp_in_s - self.ramp_out_s
        if cruise <= SINE_FULL_CHECK_S or self.common_period_s() is not None:
            return None
        v = [a * w for a, w in zip(self.amp, self.omega, strict=True)]
        acc = [a * w * w for a, w in zip(self.amp, self.omega, strict=True)]
        return (math.sqrt(sum(x * x for x in v)), math.sqrt(sum(x * x for x in acc)), math.hypot(acc[0], acc[1]),
                acc[2], self.start_pos[2] + self.amp[2])

    def _envelope(self, tau: float) -> tuple[float, float, float, float, float] | None:
        """(E, E', E'', E''', E'''') or None where E = 1."""
        tin, tout = self.ramp_in_s, self.ramp_out_s
        if tin > 0.0 and tau < tin:
            s0, s1, s2, s3, s4 = s7(tau / tin)
            return s0, s1 / tin, s2 / tin**2, s3 / tin**3, s4 / tin**4
        if tout > 0.0 and tau > self.duration_s - tout:
            s0, s1, s2, s3, s4 = s7((self.duration_s - tau) / tout)
            return s0, -s1 / tout, s2 / tout**2, -s3 / tout**3, s4 / tout**4
        return None

    def sample(self, tau: float) -> RefSample:
        env = self._envelope(tau)
        cols = []
        for p0, a, w, ph in self._axes:
            sn, cs = math.sin(w * tau + ph), math.cos(w * tau + ph)
            aw = a * w
            aww = aw * w
            f0, f1, f2, f3, f4 = a * sn, aw * cs, -aww * sn, -aww * w * cs, aww * w * w * sn
            if env is None:
                cols.append((p0 + f0, f1, f2, f3, f4))
            else:  # Leibniz rule for (E f)^(n)
                e0, e1, e2, e3, e4 = env
                cols.append((
                    p0 + e0 * f0,
                    e0 * f1 + e1 * f0,
                    e0 * f2 + 2.0 * e1 * f1 + e2 * f0,
                    e0 * f3 + 3.0 * e1 * f2 + 3.0 * e2 * f1 + e3 * f0,
                    e0 * f4 + 4.0 * e1 * f3 + 6.0 * e2 * f2 + 4.0 * e3 * f1 + e4 * f0,
                ))
        x, y, z = cols
        yaw, rate = self._yaw(tau)
        return RefSample((x[0], y[0], z[0]), (x[1], y[1], z[1]), (x[2], y[2], z[2]), (x[3], y[3], z[3]),
                         (x[4], y[4], z[4]), yaw, rate)


class MinSnap(Segment):
    """Minimum-snap polynomial from start_pos through points (NED m), rest to rest; legs of given durations."""

    kind = "waypoints"

    def __init__(self, start_pos: Vec3, points: list[Vec3], durations_s: list[float], start_yaw: float,
                 end_yaw: float | None):
        super().__init__(start_pos, sum(durations_s), start_yaw, end_yaw)
        self.points = [start_pos, *points]
        self.given = self.points  # the waypoints as written (points may add corridor midpoints)
        self.durations_s = list(durations_s)
        self._legs = [leg_coefficients(c) for c in solve_min_snap(self.points, self.durations_s)]
        starts, t = [], 0.0
        for d in durations_s:
            starts.append(t)
            t += d
        self._starts = starts
        self._end = points[-1]

    @property
    def end_pos(self) -> Vec3:
        return self._end

    def check_windows(self, dt_s: float) -> list[tuple[float, float, int]]:
        return [(t0, t0 + d, _n(d, dt_s, 200)) for t0, d in zip(self._starts, self.durations_s, strict=True)]

    def sample(self, tau: float) -> RefSample:
        i = bisect_right(self._starts, tau) - 1
        i = 0 if i < 0 else i
        t = min(tau - self._starts[i], self.durations_s[i])
        res = []
        for axis in self._legs[i]:
            (c0, c1, c2, c3, c4, c5, c6, c7), (d0, d1, d2, d3, d4, d5, d6), (e0, e1, e2, e3, e4, e5), \
                (f0, f1, f2, f3, f4), (g0, g1, g2, g3) = axis
            res.append((
                c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * (c5 + t * (c6 + t * c7)))))),
                d0 + t * (d1 + t * (d2 + t * (d3 + t * (d4 + t * (d5 + t * d6))))),
                e0 + t * (e1 + t * (e2 + t * (e3 + t * (e4 + t * e5)))),
                f0 + t * (f1 + t * (f2 + t * (f3 + t * f4))),
                g0 + t * (g1 + t * (g2 + t * g3)),
            ))
        x, y, z = res
        yaw, rate = self._yaw(tau)
        return RefSample((x[0], y[0], z[0]), (x[1], y[1], z[1]), (x[2], y[2], z[2]), (x[3], y[3], z[3]),
                         (x[4], y[4], z[4]), yaw, rate)
