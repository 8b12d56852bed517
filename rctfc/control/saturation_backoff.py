"""Saturation backoff: while the rotors clip, the attitude and x/y loops fly slower (issue 12, round 10).

The room schedule (room_schedule.py) reads the rotor room from the hover collective, but not the true
roll/pitch input gain (rho) nor the share of the room that noise and a torque disturbance use. Where the
rest is too small (the Monte Carlo's light plants: rho x room down to 0.3 of the nominal, paper_noisy's
0.5 deg of attitude noise on them), the cascade asks for more angular acceleration than the rotors have,
the attitude lags its reference, and the x/y loop around it diverges. The mixer knows when it clips:

    s_k = s_(k-1) + a_d (s_min - s_(k-1))   in a cycle the mixer clipped,  a_d = 1 - exp(-dt / T_d)   (B1)
    s_k = s_(k-1) + a_r (1 - s_(k-1))       else,                           a_r = 1 - exp(-dt / T_r)
    k = k_room s: attitude (K_p, K_d) -> (k^2 K_p, k K_d), x/y position (k_p, k_d) -> (k^2 k_p, k k_d)  (B2)

(B1) drops fast (T_d 0.05 s) and recovers slowly (T_r 1 s; 2 s where tuning=auto's R7 applies, noisy
gyros): at a clipped share d of the cycles s settles where d (s - s_min) / T_d = (1 - d) (1 - s) / T_r,
about 0.87 at d = 1 % and 0.62 at 5 % (s_min 0.25, T_r 1 s), so it regulates the clipping rather than
switching on it. (B2) shares room_schedule.py's (H3): both loops
slow together, their bandwidth ratio kept. s = 1 while nothing clips: a vehicle that never saturates flies
its gains unchanged. Works on floats (update_one, the scalar hot path) and numpy arrays (update) alike.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rctfc.control.state_filter import lowpass_gain


class SaturationBackoff:
    """update(saturated) -> s (B1) for the next cycle; the caller multiplies the room schedule's k by it."""

    def __init__(self, rate_hz: float, s_min: float, drop_s: float, recover_s: float) -> None:
        self._rate_hz = float(rate_hz)
        self.set_floor(s_min)
        self.set_time_constants(drop_s, recover_s)
        self.reset()

    def set_floor(self, s_min: float) -> None:
        """s_min in (0, 1]; 1 = off (s stays 1)."""
        if not 0.0 < s_min <= 1.0:
            raise ValueError(f"saturation backoff floor must be in (0, 1], got {s_min!r}")
        self.s_min = float(s_min)

    def set_time_constants(self, drop_s: float, recover_s: float) -> None:
        """T_d, T_r (s, > 0) of (B1)."""
        if not (1e-4 <= drop_s <= 1e4 and 1e-4 <= recover_s <= 1e4):
            raise ValueError(f"saturation backoff time constants must be in 0.0001..10000 s, got {drop_s!r}, "
                             f"{recover_s!r}")
        self.drop_s, self.recover_s = float(drop_s), float(recover_s)
        self._a_d = lowpass_gain(1.0 / drop_s, self._rate_hz)
        self._a_r = lowpass_gain(1.0 / recover_s, self._rate_hz)

    @property
    def enabled(self) -> bool:
        return self.s_min < 1.0

    def reset(self) -> None:
        self.s: Any = 1.0
        self.s_least: Any = 1.0  # the least s since the reset (reported)

    def update(self, saturated: Any) -> Any:
        """(B1) per vehicle over arrays (saturated: bool (N,)); returns s."""
        s = self.s
        self.s = s = np.where(saturated, s + self._a_d * (self.s_min - s), s + self._a_r * (1.0 - s))
        self.s_least = np.minimum(self.s_least, s)
        return s

    def update_one(self, saturated: bool) -> float:
        """update() for one vehicle in plain floats (tests pin the two equal)."""
        s = self.s
        s = s + self._a_d * (self.s_min - s) if saturated else s + self._a_r * (1.0 - s)
        self.s = s
        if s < self.s_least:
            self.s_least = s
        return s
