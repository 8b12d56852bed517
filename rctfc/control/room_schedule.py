"""Horizontal bandwidth from the rotor room at hover: a plant that hovers near a rotor limit flies slower.

The roll/pitch torque the rotors can give about hover is bounded by the room the hover speed leaves,
min(h - w_min^2, w_max^2 - h) with h the hover w^2 per rotor. A light plant (or strong rotors) hovers near
w_min; there the nominal (s + 10)^2 attitude loop and the (s + 2)^2 x/y loop ask for more angular
acceleration than the rotors have, and the saturated cascade diverges (docs/rct_controller.md, Monte Carlo,
round 9). The controller knows h without knowing the plant: it is what its own vertical loop applies.

    h_k = h_(k-1) + a (u1_k / 4 - h_(k-1)),   a = 1 - exp(-w_h dt), h_0 = nominal hover       (H1)
    k = clamp(sqrt(room(h) / room(h_N)), k_min, 1)                                           (H2)
    attitude (K_p, K_d) -> (k^2 K_p, k K_d),  x/y position (k_p, k_d) -> (k^2 k_p, k k_d)      (H3)

u1 is the applied collective (after the mixer's clipping, rad^2/s^2). (H2): poles (s + k w0)^2 ask for k^2
of the angular acceleration; k < 1 only where the room is below the nominal vehicle's, so a plant with
the nominal room or more (the paper's heavier vehicle, gusty) flies its gains unchanged. (H3) moves the
attitude and x/y loops together, keeping their bandwidth ratio. The caller holds (H1) while the vehicle
is on the ground (its collective then is not the hover's). Works on floats and on numpy arrays alike.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rctfc.control.soft_start import SoftStart
from rctfc.control.state_filter import lowpass_gain
from rctfc.vehicle import VehicleParams


class RoomSchedule:
    """update(u1_applied) -> k (H1-H2) for the next cycle; scale(k_p, k_d, k) -> (H3)."""

    def __init__(self, nominal: VehicleParams, rate_hz: float, w_rad_s: float, k_min: float) -> None:
        self._lo, self._hi = nominal.w2_min, nominal.w2_max
        self.h_nominal = nominal.mass_kg * nominal.g_m_s2 / (4.0 * nominal.k_fw_n_s2)
        self._room_n = min(self.h_nominal - self._lo, self._hi - self.h_nominal)
        self._rate_hz = float(rate_hz)
        self.set_bandwidth(w_rad_s)
        self.set_floor(k_min)
        self.reset()

    def set_bandwidth(self, w_rad_s: float) -> None:
        """w_h (rad/s) of (H1); 0 = off (k stays 1)."""
        a = lowpass_gain(w_rad_s, self._rate_hz)  # checks w >= 0
        self.w_rad_s = float(w_rad_s)
        self._a = a if self.w_rad_s > 0.0 else 0.0

    def room_ratio(self) -> float:
        """The room at the hover estimate h over the nominal vehicle's (unclamped; w^2 units, (H2)'s)."""
        return float(min(self.h - self._lo, self._hi - self.h) / self._room_n)

    def set_floor(self, k_min: float) -> None:
        if not 0.0 < k_min <= 1.0:
            raise ValueError(f"room schedule floor must be in (0, 1], got {k_min!r}")
        self.k_min = float(k_min)

    @property
    def enabled(self) -> bool:
        return self.w_rad_s > 0.0

    def reset(self) -> None:
        self.h: Any = self.h_nominal
        self.k: Any = 1.0

    def update(self, u1_applied: Any) -> Any:
        """(H1) with this cycle's applied collective, then (H2), per vehicle over arrays; returns k."""
        self.h = h = self.h + self._a * (0.25 * u1_applied - self.h)
        room = np.minimum(h - self._lo, self._hi - h) * (1.0 / self._room_n)
        self.k = np.sqrt(np.clip(room, self.k_min * self.k_min, 1.0))
        return self.k

    def update_one(self, u1_applied: float) -> float:
        """update() for one vehicle in plain floats (the scalar controller's hot path; tests pin the two)."""
        self.h = h = self.h + self._a * (0.25 * u1_applied - self.h)
        room = min(h - self._lo, self._hi - h) * (1.0 / self._room_n)
        self.k = 1.0 if room >= 1.0 else math.sqrt(max(room, self.k_min * self.k_min))
        return self.k

    @staticmethod
    def scale(k_p: tuple, k_d: tuple, k: Any) -> tuple[tuple, tuple]:
        """(H3): poles (s + w0)^2 -> (s + k w0)^2 per axis."""
        return tuple(k * k * x for x in k_p), tuple(k * x for x in k_d)

    @staticmethod
    def position_gains(k_p: tuple, k_d: tuple, k: Any) -> tuple[tuple, tuple]:
        """(H3) on the x/y position gains (x, y scaled, z as given)."""
        return (k * k * k_p[0], k * k * k_p[1], k_p[2]), (k * k_d[0], k * k_d[1], k_d[2])

    @staticmethod
    def attitude_gains(k_p: tuple, k_d: tuple, k: Any, soft_start: SoftStart) -> tuple[tuple, tuple]:
        """(H3) on the attitude gains, then the soft start's (S2) for its current scale (1 once it is over)."""
        return soft_start.scale_gains(*RoomSchedule.scale(k_p, k_d, k))
