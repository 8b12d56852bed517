"""Start-up schedule of the attitude bandwidth: the loop starts slow and reaches its gains in a few seconds.

Per control cycle since reset (the node resets the controller when the mission starts) a scale

    k(t) = k0                                  for t < hold_s
         = k0 + (1 - k0) (t - hold_s) / ramp_s  up to 1 at t = hold_s + ramp_s        (S1)

moves the attitude poles (s + w0)^2 -> (s + k w0)^2:  K_p -> k^2 K_p,  K_d -> k K_d       (S2)

Why: the disturbances of a study switch on as steps at t = 0 while the C3 ramp-in starts; the x/y RCT
(g_p = 50) then asks for about 1 deg of tilt within 40 ms, and on a plant with little angular-acceleration
authority (a light vehicle: small rotor room at hover, a low l k_fw / J) the (s + 10)^2 attitude loop
saturates from t = 0.04 s and never recovers (the saturated cascade diverges over 10 s). Started at
(s + 5)^2, the same plants fly the default gains after the start (docs/rct_controller.md, Monte Carlo).
k0 = 1 switches it off. With RCTConfig.xy_soft_start the x/y position bandwidth follows the same k
(RoomSchedule.position_gains with k_room s k), so the cascade keeps its bandwidth ratio        (S3)
while the attitude loop starts slow (tuning=auto's R9 turns it on with the x/y internal model;
docs/rct_controller.md, round 13).
"""

from __future__ import annotations


class SoftStart:
    """update() -> k (S1) for this cycle, then advances one control period; reset() restarts at t = 0."""

    def __init__(self, rate_hz: float, k0: float, hold_s: float, ramp_s: float) -> None:
        self._dt = 1.0 / float(rate_hz)
        self.set_schedule(k0, hold_s, ramp_s)
        self.reset()

    def set_schedule(self, k0: float, hold_s: float, ramp_s: float) -> None:
        """k0 in (0, 1] (1 = off), hold_s >= 0 and ramp_s >= 0 in seconds."""
        if not 0.0 < k0 <= 1.0:
            raise ValueError(f"soft-start scale must be in (0, 1], got {k0!r}")
        if hold_s < 0.0 or ramp_s < 0.0:
            raise ValueError(f"soft-start times must be >= 0 s, got {hold_s!r}, {ramp_s!r}")
        self.k0, self.hold_s, self.ramp_s = float(k0), float(hold_s), float(ramp_s)

    @property
    def enabled(self) -> bool:
        return self.k0 < 1.0 and self.hold_s + self.ramp_s > 0.0

    def reset(self) -> None:
        self._n = 0
        self.k = self.k0 if self.enabled else 1.0

    def update(self) -> float:
        t = self._n * self._dt
        self._n += 1
        if not self.enabled or t >= self.hold_s + self.ramp_s:
            self.k = 1.0
        elif t < self.hold_s:
            self.k = self.k0
        else:
            self.k = self.k0 + (1.0 - self.k0) * (t - self.hold_s) / self.ramp_s  # (S1)
        return self.k

    def scale_gains(self, k_p: tuple, k_d: tuple) -> tuple[tuple, tuple]:
        """(S2) for the current k."""
        k = self.k
        return tuple(k * k * x for x in k_p), tuple(k * x for x in k_d)
