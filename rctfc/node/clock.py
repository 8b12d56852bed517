"""The fixed-rate control clock on asynchronous telemetry (ROUND2.md "clock", issue 11). No I/O.

A real autopilot streams ATTITUDE_QUATERNION and LOCAL_POSITION_NED separately, each at its own rate and
with its own `time_boot_ms`. The control law instead runs at its fixed rate on the controller's own
clock; each cycle it takes the newest sample of each kind and brings them to the control instant:
- `VehicleClock` maps the local monotonic clock to the vehicle's boot clock. TIMESYNC (MAVLink's
  protocol: we send tc1 = 0, ts1 = our ns; the vehicle answers tc1 = its ns with our ts1 echoed) gives
  offset = tc1 - (ts1 + t_rx) / 2 with the round trip t_rx - ts1; the estimate keeps the samples of
  short round trips and smooths them (PX4's timesync filters the same way). Until one arrives, the lower
  envelope of (stamp - arrival) of the telemetry is used: it can only lag the truth by the link latency;
  it also replaces a TIMESYNC answer that is not on the telemetry's clock (`timesync_consistent`).
- `Propagator` extrapolates to the control instant t: position and velocity with the acceleration of the
  nominal model, a = g e3 - (f_T / m) R(q) e3 (NED, eq 1) using the last commanded collective thrust,
  and the attitude with the measured body rate, q (x) exp(w dt / 2). The extrapolation is capped at
  `max_dt_s`; older samples make the state stale, reported by the node. A sample's age is also bounded by
  its local time since arrival plus MAX_PROPAGATION_LATENCY_S: a vehicle clock estimate that runs ahead
  (a simulator falling behind real time, TIMESYNC catching up) then neither over-propagates nor makes
  fresh samples look stale; a sample that arrived more than `max_dt_s` ago is stale whatever its stamp
  (a stamp ahead of the vehicle's time, which newer samples cannot replace, would otherwise freeze it).
- `ControlClock` says when the next cycle is due (phase kept, never more than one cycle behind).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rctfc.quat import Quat, Vec3, qmul, rotate
from rctfc.types import VehicleState

RTT_GATE = 3.0  # accept TIMESYNC samples whose round trip is within this factor of the best (plus 1 ms)
OFFSET_SMOOTHING = 0.2
ENVELOPE_WINDOW_S = 1.0
MAX_LATENCY_S = 0.5  # a TIMESYNC mapping that makes telemetry older than this on arrival is not believed
MAX_PROPAGATION_LATENCY_S = 0.05  # link + estimator latency a sample's age may add to its time since arrival


class VehicleClock:
    """Local monotonic seconds -> vehicle boot seconds (offset only; see the module docstring)."""

    def __init__(self) -> None:
        self.offset_s: float | None = None  # vehicle - local, from TIMESYNC
        self.envelope_s: float | None = None  # max of (stamp - arrival) over the last two windows
        self._window_max: float | None = None
        self._prev_max: float | None = None
        self._window_end_s: float | None = None
        self.rtt_s: float | None = None  # best TIMESYNC round trip
        self.last_rtt_s: float | None = None
        self.samples = 0

    @property
    def timesync_consistent(self) -> bool:
        """False when TIMESYNC is not the telemetry's clock: a sample would have arrived before it was
        stamped, or more than MAX_LATENCY_S after (then the telemetry envelope is used instead)."""
        if self.offset_s is None or self.envelope_s is None:
            return True
        return self.offset_s - MAX_LATENCY_S <= self.envelope_s <= self.offset_s + 0.005

    @property
    def source(self) -> str:
        if self.offset_s is not None and self.timesync_consistent:
            return "timesync"
        return "telemetry" if self.envelope_s is not None else "none"

    def on_timesync(self, tc1_ns: int, ts1_ns: int, now_ns: int) -> bool:
        """One TIMESYNC answer; True if it was used."""
        rtt = (now_ns - ts1_ns) * 1e-9
        if rtt < 0 or tc1_ns <= 0:
            return False
        self.last_rtt_s = rtt
        if self.rtt_s is None or rtt < self.rtt_s:
            self.rtt_s = rtt
        if rtt > RTT_GATE * self.rtt_s + 1e-3:
            return False
        offset = tc1_ns * 1e-9 - 0.5 * (ts1_ns + now_ns) * 1e-9
        if self.offset_s is None or self.samples < 3:
            self.offset_s = offset if self.offset_s is None else 0.5 * (self.offset_s + offset)
        else:
            self.offset_s += OFFSET_SMOOTHING * (offset - self.offset_s)
        self.samples += 1
        return True

    def on_stamp(self, stamp_s: float, arrival_s: float) -> None:
        """A telemetry sample stamped stamp_s (vehicle) that arrived at arrival_s (local). The envelope is
        the max over the current and the previous ENVELOPE_WINDOW_S, so that it follows a vehicle clock
        that runs slow (a simulator behind real time) instead of keeping an old maximum."""
        d = stamp_s - arrival_s
        if self._window_end_s is None or arrival_s >= self._window_end_s:
            prev = self._window_max
            self._window_max = d
            self._window_end_s = arrival_s + ENVELOPE_WINDOW_S
            self.envelope_s = d if prev is None else max(prev, d)
            self._prev_max = d if prev is None else prev
        else:
            if d > self._window_max:
                self._window_max = d
            self.envelope_s = max(self._prev_max, self._window_max)

    def to_vehicle_s(self, local_s: float) -> float | None:
        off = self.offset_s if self.source == "timesync" else self.envelope_s
        return None if off is None else local_s + off


@dataclass(slots=True)
class Sample:
    t_s: float  # vehicle time stamp
    values: tuple  # (pos, vel) for position, (quat, omega) for attitude
    arrival_s: float | None = None  # local time of arrival


class Propagator:
    """Newest attitude and position samples -> VehicleState at a control instant (module docstring)."""

    def __init__(self, mass_kg: float, g_m_s2: float = 9.81, max_dt_s: float = 0.2) -> None:
        self._m, self._g, self.max_dt_s = mass_kg, g_m_s2, max_dt_s
        self.att: Sample | None = None
        self.pos: Sample | None = None
        self.thrust_n = mass_kg * g_m_s2  # last commanded f_T; hover until told

    def set_thrust(self, thrust_n: float) -> None:
        if math.isfinite(thrust_n):
            self.thrust_n = thrust_n

    def on_attitude(self, t_s: float, quat: Quat, omega: Vec3, arrival_s: float | None = None) -> None:
        if self.att is None or t_s >= self.att.t_s:
            self.att = Sample(t_s, (quat, omega), arrival_s)

    def on_position(self, t_s: float, pos: Vec3, vel: Vec3, arrival_s: float | None = None) -> None:
        if self.pos is None or t_s >= self.pos.t_s:
            self.pos = Sample(t_s, (pos, vel), arrival_s)

    def _dt(self, sample: Sample, t_s: float, now_s: float | None) -> float:
        """Vehicle seconds from the sample to t_s; with the local time now_s, the age is also bounded by
        the time since arrival plus MAX_PROPAGATION_LATENCY_S, so that a vehicle clock estimate running
        ahead (a simulator that fell behind real time) cannot make fresh samples look stale."""
        dt = t_s - sample.t_s
        if now_s is not None and sample.arrival_s is not None:
            dt = min(dt, now_s - sample.arrival_s + MAX_PROPAGATION_LATENCY_S)
        return dt

    def ages_s(self, t_s: float) -> tuple[float, float]:
        """(attitude age, position age) at vehicle time t_s; inf when none yet."""
        a = t_s - self.att.t_s if self.att is not None else math.inf
        p = t_s - self.pos.t_s if self.pos is not None else math.inf
        return a, p

    def state_at(self, t_s: float, now_s: float | None = None) -> VehicleState | None:
        """The state propagated to vehicle time t_s (local time now_s, if known, bounds the ages), or None
        without both samples or when one is older than max_dt_s."""
        att, pos = self.att, self.pos
        if att is None or pos is None:
            return None
        if now_s is not None and any(x.arrival_s is not None and now_s - x.arrival_s > self.max_dt_s
                                     for x in (att, pos)):
            return None  # nothing new has come for max_dt_s, whatever its stamp says (a stamp ahead of time)
        dt_a, dt_p = self._dt(att, t_s, now_s), self._dt(pos, t_s, now_s)
        if dt_a > self.max_dt_s or dt_p > self.max_dt_s:
            return None
        q, w = att.values
        if dt_a > 0.0:
            q = _integrate(q, w, dt_a)
        p, v = pos.values
        if dt_p > 0.0:
            b3 = rotate(q, (0.0, 0.0, 1.0))
            k = -self.thrust_n / self._m
            a = (k * b3[0], k * b3[1], self._g + k * b3[2])  # eq (1), nominal mass, no drag
            h = 0.5 * dt_p * dt_p
            p = (p[0] + v[0] * dt_p + a[0] * h, p[1] + v[1] * dt_p + a[1] * h, p[2] + v[2] * dt_p + a[2] * h)
            v = (v[0] + a[0] * dt_p, v[1] + a[1] * dt_p, v[2] + a[2] * dt_p)
        return VehicleState(t_s, p, v, q, w)


def _integrate(q: Quat, w: Vec3, dt: float) -> Quat:
    """q (x) exp(w dt / 2): constant body rate w (FRD, rad/s) for dt seconds."""
    wx, wy, wz = w
    n = math.sqrt(wx * wx + wy * wy + wz * wz)
    if n * dt < 1e-12:
        return q
    half = 0.5 * n * dt
    s = math.sin(half) / n
    return qmul(q, (math.cos(half), wx * s, wy * s, wz * s))


class ControlClock:
    """Fixed-rate ticks on the local clock: due(now) -> True once per period (phase kept)."""

    def __init__(self, rate_hz: float) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"control rate must be > 0 Hz, got {rate_hz!r}")
        self.period_s = 1.0 / rate_hz
        self.next_s: float | None = None
        self.late = 0  # ticks that came more than one period late (the loop fell behind)

    def due(self, now_s: float) -> bool:
        if self.next_s is None:
            self.next_s = now_s + self.period_s
            return True
        if now_s < self.next_s:
            return False
        if now_s - self.next_s > self.period_s:
            self.late += 1
            self.next_s = now_s + self.period_s  # never try to catch up with a burst
        else:
            self.next_s += self.period_s
        return True

    def wait_s(self, now_s: float) -> float:
        return 0.0 if self.next_s is None else max(0.0, self.next_s - now_s)
