"""Link health of a flight as the controller sees it (issue 10.4): TIMESYNC round-trip time and the age
of the telemetry on arrival, robust statistics over many samples, and the control period estimated from
the state stamps (the median of their differences, not the first two). Pure: times are passed in.

Telemetry age = (vehicle time now, from the TIMESYNC offset: node/clock.py VehicleClock) - the state's
stamp. It means something only when the vehicle's clock runs with the wall clock (real time); in
lockstep `rctfc fly` reports the round trip only.

Limits: what the control law tolerates. The paper's gains track within centimetres with up to about
10 ms of transport delay each way and lose it beyond 20 ms (issue 10: 20 ms each way gave RMS z
0.052 m on a 1 m hover, 50 ms gave 0.32 m), so MAX_RTT_S = 40 ms and MAX_AGE_S = 20 ms are where a
flight is warned about; late steps above MAX_LATE_FRACTION likewise.
"""

from __future__ import annotations

import math
import statistics

from rctfc.node.clock import VehicleClock

MAX_RTT_S = 0.040
MAX_AGE_S = 0.020
MAX_LATE_FRACTION = 0.10
MAX_SAMPLES = 4096  # kept per statistic (the newest; older ones dropped in halves)
PERIOD_MIN_SAMPLES = 50  # the period warning waits for this many state intervals


def robust(samples: list[float]) -> dict | None:
    """median, 95th percentile and max of samples (None when there are none)."""
    if not samples:
        return None
    xs = sorted(samples)
    return {"n": len(xs), "median": statistics.median(xs), "p95": xs[min(len(xs) - 1, int(0.95 * len(xs)))],
            "max": xs[-1]}


class LinkHealth:
    def __init__(self) -> None:
        self.clock = VehicleClock()
        self.rtt_s: list[float] = []
        self.age_s: list[float] = []
        self.periods_ms: list[int] = []
        self._ts1_sent: set[int] = set()

    @staticmethod
    def _keep(xs: list, x) -> None:
        xs.append(x)
        if len(xs) > MAX_SAMPLES:
            del xs[: MAX_SAMPLES // 2]

    def timesync_request(self, now_ns: int) -> int:
        """ts1 to send in a TIMESYNC request (tc1 = 0)."""
        self._ts1_sent.add(now_ns)
        if len(self._ts1_sent) > 16:
            self._ts1_sent.discard(min(self._ts1_sent))
        return now_ns

    def on_timesync(self, tc1_ns: int, ts1_ns: int, now_ns: int) -> None:
        if tc1_ns == 0 or ts1_ns not in self._ts1_sent:
            return  # a request, or not our answer
        self._ts1_sent.discard(ts1_ns)
        self._keep(self.rtt_s, (now_ns - ts1_ns) * 1e-9)
        self.clock.on_timesync(tc1_ns, ts1_ns, now_ns)

    def on_state(self, stamp_s: float, arrival_s: float) -> None:
        self.clock.on_stamp(stamp_s, arrival_s)
        if self.clock.offset_s is not None and self.clock.source == "timesync":
            self._keep(self.age_s, arrival_s + self.clock.offset_s - stamp_s)

    def on_period(self, period_ms: int) -> None:
        self._keep(self.periods_ms, period_ms)

    def period_ms(self) -> float | None:
        """Median state interval (ms) once PERIOD_MIN_SAMPLES are in: jitter and re-sends do not move it."""
        return statistics.median(self.periods_ms) if len(self.periods_ms) >= PERIOD_MIN_SAMPLES else None

    def summary(self) -> dict:
        return {"rtt_s": robust(self.rtt_s), "telemetry_age_s": robust(self.age_s),
                "state_period_ms": self.period_ms(), "limits": {"rtt_s": MAX_RTT_S, "telemetry_age_s": MAX_AGE_S,
                                                                 "late_fraction": MAX_LATE_FRACTION}}


def warnings(link: dict, late_fraction: float | None, realtime: bool) -> list[str]:
    """Warnings (one line each) when a real-time flight's link exceeds what the control law tolerates."""
    out = []
    if not realtime:
        return out
    rtt, age = link.get("rtt_s"), link.get("telemetry_age_s")
    if rtt and rtt["p95"] > MAX_RTT_S:
        out.append(f"round-trip time p95 {rtt['p95'] * 1e3:.1f} ms > {MAX_RTT_S * 1e3:g} ms the control law tolerates")
    if age and age["p95"] > MAX_AGE_S:
        out.append(f"telemetry age p95 {age['p95'] * 1e3:.1f} ms > {MAX_AGE_S * 1e3:g} ms the control law tolerates")
    if late_fraction is not None and math.isfinite(late_fraction) and late_fraction > MAX_LATE_FRACTION:
        out.append(f"{late_fraction * 100:.1f} % of the steps were late (no command for their state) > "
                   f"{MAX_LATE_FRACTION * 100:g} %")
    return out
