"""Link latency and jitter on the vehicle -> controller direction (`rctfc sim --telemetry realistic`).

DelayedLink wraps a Link: every datagram it is asked to send leaves `latency_s` plus a seeded uniform
jitter in [0, jitter_s] later (wall time), in order (a telemetry radio or a serial/UDP bridge does not
reorder). Messages keep the time stamps they were built with, so a receiver sees the true age of each
sample. Packing (sequence numbers, signing) happens when the datagram leaves. Everything else (recv,
peers, counters) is the wrapped link's. The clock is passed in: `flush(now_s)`, `next_due_s`.
"""

from __future__ import annotations

import math
import random
from collections import deque


class DelayedLink:
    def __init__(self, link, latency_s: float, jitter_s: float, seed: int = 0) -> None:
        if not (latency_s >= 0.0 and jitter_s >= 0.0):
            raise ValueError(f"latency and jitter must be >= 0 s, got {latency_s!r}, {jitter_s!r}")
        self.link = link
        self.latency_s = latency_s
        self.jitter_s = jitter_s
        self._rng = random.Random(f"{seed}:wire")
        self._queue: deque[tuple[float, tuple, bytes | None]] = deque()
        self._last_due = -math.inf
        self.clock = None  # a callable returning now (s); set by the owner (time.monotonic)
        self.delayed = 0  # datagrams sent through the delay

    def __getattr__(self, name: str):
        return getattr(self.link, name)

    def _due(self) -> float:
        due = self.clock() + self.latency_s + (self._rng.uniform(0.0, self.jitter_s) if self.jitter_s else 0.0)
        self._last_due = max(due, self._last_due)  # in order
        return self._last_due

    def send(self, *msgs) -> bool:
        self._queue.append((self._due(), msgs, None))
        return self.link.peer is not None

    def send_bytes(self, data: bytes) -> None:
        self._queue.append((self._due(), (), data))

    @property
    def next_due_s(self) -> float:
        return self._queue[0][0] if self._queue else math.inf

    def flush(self, now_s: float) -> None:
        """Send every datagram whose time has come."""
        q = self._queue
        while q and q[0][0] <= now_s:
            _, msgs, data = q.popleft()
            if data is None:
                self.link.send(*msgs)
            else:
                self.link.send_bytes(data)
            self.delayed += 1

    def close(self) -> None:
        self.flush(math.inf)
        self.link.close()
