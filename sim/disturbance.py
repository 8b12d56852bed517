"""External disturbances of eq (1): d_f (N, inertial NED) and d_tau (N m, body FRD).

Each axis is a scalar signal of time: none, constant, sine, or a seeded random gust. A gust is a
first-order Gauss-Markov sequence on a fixed time grid, interpolated with Catmull-Rom splines: a
deterministic (given the seed), C1-smooth function of t, so the plant's RK4 substeps see consistent
values whatever the order of evaluation. An optional ramp-in (septic smoothstep, C3) fades a whole
channel in over ramp_s so that random-phase disturbances do not start as steps.

Evaluation is cheap (the plant calls force(t) and torque(t) three times per RK4 step).
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field

from rctfc.quat import Vec3

Signal = Callable[[float], float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)
SIGNAL_TYPES = ("none", "constant", "sine", "gust")


def septic_ramp(t_s: float, ramp_s: float) -> float:
    """0 at t <= 0, 1 at t >= ramp_s, C3 in between (first three derivatives vanish at both ends)."""
    if t_s >= ramp_s:
        return 1.0
    if t_s <= 0.0:
        return 0.0
    s = t_s / ramp_s
    s4 = s * s * s * s
    return s4 * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s)))


class Zero:
    def __call__(self, t_s: float) -> float:
        return 0.0


@dataclass(frozen=True)
class Constant:
    value: float

    def __call__(self, t_s: float) -> float:
        return self.value


@dataclass(frozen=True)
class Sine:
    """offset + amplitude sin(freq_rad_s t + phase_rad)."""

    amplitude: float
    freq_rad_s: float = 1.0
    phase_rad: float = 0.0
    offset: float = 0.0

    def __call__(self, t_s: float) -> float:
        return self.offset + self.amplitude * math.sin(self.freq_rad_s * t_s + self.phase_rad)


class Gust:
    """mean + Gauss-Markov noise (standard deviation std, correlation time corr_time_s), smooth in t.

    Grid points every grid_s seconds (default corr_time_s / 4) are drawn in order from a
    random.Random(seed) stream, extended lazily as t grows; times before 0 read the value at 0.
    """

    def __init__(self, mean: float, std: float, corr_time_s: float, seed: int | str,
                 grid_s: float | None = None) -> None:
        if not std >= 0.0 or not corr_time_s > 0.0:
            raise ValueError("gust needs std >= 0 and corr_time_s > 0")
        self.mean, self.std, self.corr_time_s = float(mean), float(std), float(corr_time_s)
        self.grid_s = float(grid_s) if grid_s is not None else corr_time_s / 4.0
        if not self.grid_s > 0.0:
            raise ValueError("gust grid_s must be > 0")
        self._inv_grid = 1.0 / self.grid_s
        self._rng = random.Random(seed)
        self._a = math.exp(-self.grid_s / self.corr_time_s)
        self._b = self.std * math.sqrt(1.0 - self._a * self._a)
        # _v[k] is the value at t = (k - 1) grid_s (one point before 0 for the spline)
        x = self.std * self._rng.gauss(0.0, 1.0)
        self._v: list[float] = [x]
        self._extend(4)

    def _extend(self, n: int) -> None:
        v, a, b, gauss = self._v, self._a, self._b, self._rng.gauss
        x = v[-1]
        while len(v) < n:
            x = a * x + b * gauss(0.0, 1.0)
            v.append(x)

    def __call__(self, t_s: float) -> float:
        u = t_s * self._inv_grid
        if u < 0.0:
            u = 0.0
        i = int(u)
        s = u - i
        v = self._v
        if i + 3 >= len(v):
            self._extend(i + 4 + 64)
        p0, p1, p2, p3 = v[i], v[i + 1], v[i + 2], v[i + 3]
        # Catmull-Rom between p1 (t = i grid) and p2 (t = (i+1) grid)
        return self.mean + p1 + 0.5 * s * (
            (p2 - p0) + s * ((2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) + s * (3.0 * (p1 - p2) + p3 - p0))
        )


class Vec3Signal:
    """Three scalar signals (x, y, z) with an optional ramp-in over ramp_s seconds; returns a 3-tuple."""

    def __init__(self, x: Signal, y: Signal, z: Signal, ramp_s: float = 0.0) -> None:
        if not ramp_s >= 0.0:
            raise ValueError("ramp_s must be >= 0")
        self.x, self.y, self.z, self.ramp_s = x, y, z, float(ramp_s)
        self.is_zero = all(isinstance(s, Zero) for s in (x, y, z))

    def __call__(self, t_s: float) -> Vec3:
        if self.is_zero:
            return ZERO3
        vx, vy, vz = self.x(t_s), self.y(t_s), self.z(t_s)
        if t_s < self.ramp_s:
            r = septic_ramp(t_s, self.ramp_s)
            return (r * vx, r * vy, r * vz)
        return (vx, vy, vz)


class Disturbance:
    """The pair the plant reads: force(t) -> d_f (N, NED), torque(t) -> d_tau (N m, body FRD)."""

    def __init__(self, force: Vec3Signal, torque: Vec3Signal) -> None:
        self.force = force
        self.torque = torque

    @property
    def is_zero(self) -> bool:
        return self.force.is_zero and self.torque.is_zero


# ------------------------------------------------------------------------------ configuration
@dataclass(frozen=True)
class SignalConfig:
    """One axis as written in a scenario file. Fields not used by `type` are ignored."""

    type: str = "none"  # none | constant | sine | gust
    value: float = 0.0  # constant
    amplitude: float = 0.0  # sine
    freq_rad_s: float = 1.0  # sine
    phase_rad: float = 0.0  # sine
    offset: float = 0.0  # sine
    mean: float = 0.0  # gust
    std: float = 0.0  # gust
    corr_time_s: float = 1.0  # gust
    grid_s: float | None = None  # gust (default corr_time_s / 4)

    def build(self, seed: int | str) -> Signal:
        if self.type == "none":
            return Zero()
        if self.type == "constant":
            return Constant(self.value)
        if self.type == "sine":
            return Sine(self.amplitude, self.freq_rad_s, self.phase_rad, self.offset)
        if self.type == "gust":
            return Gust(self.mean, self.std, self.corr_time_s, seed, self.grid_s)
        raise ValueError(f"unknown signal type {self.type!r} (allowed: {', '.join(SIGNAL_TYPES)})")


def _none3() -> tuple[SignalConfig, SignalConfig, SignalConfig]:
    return (SignalConfig(), SignalConfig(), SignalConfig())


@dataclass(frozen=True)
class DisturbanceConfig:
    """force: d_f axes (N, NED); torque: d_tau axes (N m, body FRD); ramp_s: ramp-in time of both."""

    force: tuple[SignalConfig, SignalConfig, SignalConfig] = field(default_factory=_none3)
    torque: tuple[SignalConfig, SignalConfig, SignalConfig] = field(default_factory=_none3)
    ramp_s: float = 0.0

    @property
    def is_zero(self) -> bool:
        return all(s.type == "none" for s in (*self.force, *self.torque))

    def build(self, seed: int) -> Disturbance | None:
        """The disturbance (None when every axis is none). Each gust axis gets its own seeded stream."""
        if self.is_zero:
            return None

        def vec(name: str, axes: tuple[SignalConfig, ...]) -> Vec3Signal:
            x, y, z = (a.build(f"{seed}:{name}:{k}") for k, a in zip("xyz", axes, strict=True))
            return Vec3Signal(x, y, z, self.ramp_s)

        return Disturbance(vec("force", self.force), vec("torque", self.torque))


def paper_disturbance_config() -> DisturbanceConfig:
    """Section 4: d_tau = 0.2 sin t on each axis, d_f = (0.2 sin t, 0.2 sin t, sin t)."""
    s02 = SignalConfig(type="sine", amplitude=0.2, freq_rad_s=1.0)
    return DisturbanceConfig(
        force=(s02, s02, SignalConfig(type="sine", amplitude=1.0, freq_rad_s=1.0)),
        torque=(s02, s02, s02),
    )
