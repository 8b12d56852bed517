"""Plausibility of the vehicle's state time stamps at the controller (pure, no I/O).

A state's `time_boot_ms` drives the mission clock, so a forged or corrupted stamp (e.g. 4e9 ms) must
never end a mission. A new stamp is accepted if it is later than the last accepted one by at most
`2 * period + SLACK_MS + max_speed * wall time since then`: lockstep advances one period per state,
real time at `--speed` (<= max_speed) times the wall clock, lost datagrams widen the gap as wall time
passes, and SLACK_MS covers states read in a burst from a queue (a lost one among them is a gap in
no wall time). Anything else is refused and counted, except that `resync_states` consecutive refused states
each one or two periods after the previous one are taken as the vehicle's new timeline (a rebooted
autopilot, a real-time simulator faster than max_speed that lost a datagram).
"""

from __future__ import annotations

MAX_SPEED = 20.0  # sim seconds per wall second a gap may cover
RESYNC_STATES = 10
SLACK_MS = 1000.0  # a gap this long is plausible whenever it is read

NEW, RESENT, BACKWARDS, JUMP = "new", "resent", "backwards", "jump"


class StateClock:
    """Classifies state time stamps: NEW (use it), RESENT (same stamp again), BACKWARDS or JUMP (refuse)."""

    def __init__(self, period_ms: float, max_speed: float = MAX_SPEED, resync_states: int = RESYNC_STATES) -> None:
        self.period_ms = period_ms
        self.max_speed = max_speed
        self.resync_states = resync_states
        self.last_ms: int | None = None
        self._last_wall_s = 0.0
        self._run: list[int] = []  # consecutive refused stamps that continue each other

    def set_period_ms(self, period_ms: float) -> None:
        self.period_ms = period_ms

    def update(self, t_ms: int, wall_s: float) -> str:
        """Classify t_ms arriving at wall time wall_s (s, monotonic); NEW stamps become the last accepted."""
        last = self.last_ms
        if last is not None:
            dt = t_ms - last
            if dt == 0:
                return RESENT
            limit = 2.0 * self.period_ms + SLACK_MS + self.max_speed * (wall_s - self._last_wall_s) * 1000.0
            if dt < 0 or dt > limit:
                if self._continues_run(t_ms):
                    self._run.clear()
                else:
                    return BACKWARDS if dt < 0 else JUMP
        self._run.clear()
        self.last_ms = t_ms
        self._last_wall_s = wall_s
        return NEW

    def _continues_run(self, t_ms: int) -> bool:
        run = self._run
        if run and not 0 < t_ms - run[-1] <= 2.0 * self.period_ms:
            run.clear()
        run.append(t_ms)
        return len(run) >= self.resync_states
