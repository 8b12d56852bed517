"""Sensor noise on the reported state: seeded Gaussian noise on position, velocity, attitude and rates.

Attitude noise is a small body-frame rotation: q_reported = q (x) exp(delta / 2), delta ~ N(0, att_std^2 I).
Zero by default, in which case the true state is returned unchanged. No I/O; the only state is the RNG.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from rctfc.quat import qmul, qnormalize
from rctfc.types import VehicleState


@dataclass(frozen=True)
class SensorNoiseConfig:
    """Standard deviations of the reported-state noise (0 = exact)."""

    pos_std_m: float = 0.0
    vel_std_m_s: float = 0.0
    att_std_rad: float = 0.0  # per body axis, small rotation
    rate_std_rad_s: float = 0.0

    @property
    def is_zero(self) -> bool:
        return self.pos_std_m == self.vel_std_m_s == self.att_std_rad == self.rate_std_rad_s == 0.0


class SensorModel:
    """measure(true_state) -> reported state. Deterministic given the seed and the call sequence."""

    def __init__(self, config: SensorNoiseConfig = SensorNoiseConfig(), seed: int | str = 0) -> None:
        for name in ("pos_std_m", "vel_std_m_s", "att_std_rad", "rate_std_rad_s"):
            if not getattr(config, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0")
        self.config = config
        self._rng = random.Random(f"{seed}:sensors")

    def measure(self, s: VehicleState) -> VehicleState:
        c = self.config
        if c.is_zero:
            return s
        g = self._rng.gauss
        pos, vel, quat, omega = s.pos_ned_m, s.vel_ned_m_s, s.quat, s.omega_frd_rad_s
        if c.pos_std_m > 0.0:
            sd = c.pos_std_m
            pos = (pos[0] + g(0.0, sd), pos[1] + g(0.0, sd), pos[2] + g(0.0, sd))
        if c.vel_std_m_s > 0.0:
            sd = c.vel_std_m_s
            vel = (vel[0] + g(0.0, sd), vel[1] + g(0.0, sd), vel[2] + g(0.0, sd))
        if c.att_std_rad > 0.0:
            sd = c.att_std_rad
            dx, dy, dz = g(0.0, sd), g(0.0, sd), g(0.0, sd)
            ang = math.sqrt(dx * dx + dy * dy + dz * dz)
            k = math.sin(0.5 * ang) / ang if ang > 1e-12 else 0.5
            quat = qnormalize(qmul(quat, (math.cos(0.5 * ang), k * dx, k * dy, k * dz)))
        if c.rate_std_rad_s > 0.0:
            sd = c.rate_std_rad_s
            omega = (omega[0] + g(0.0, sd), omega[1] + g(0.0, sd), omega[2] + g(0.0, sd))
        return VehicleState(s.t_s, pos, vel, quat, omega)
