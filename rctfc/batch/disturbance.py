"""Disturbances of eq (1) for N vehicles: d_f (N, NED) and d_tau (N m, body FRD) as (N,) arrays.

Same signals as sim.disturbance (none, constant, sine, gust; septic ramp-in over ramp_s), one type per
axis for the whole batch, every parameter per vehicle. Gusts reuse the scalar module's own seeded
Gauss-Markov grid (sim.disturbance.Gust, same seed strings), so a batched vehicle sees exactly the gust
its scalar twin sees. Values are cached for the last few times: RK4 asks for t0, t0 + h/2 and t0 + h,
and t0 + h is the next step's t0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.disturbance import DisturbanceConfig, Gust

AXES = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z")


@dataclass
class AxisArrays:
    """One axis over the batch: type, and (N,) arrays of the fields that type uses."""

    type: str = "none"
    value: np.ndarray | None = None  # constant
    amplitude: np.ndarray | None = None  # sine
    freq_rad_s: np.ndarray | None = None
    phase_rad: np.ndarray | None = None
    offset: np.ndarray | None = None
    gust: GustGrid | None = None
    cos_phase: np.ndarray | None = None  # set when every vehicle has the same frequency
    sin_phase: np.ndarray | None = None

    def __post_init__(self) -> None:
        w = self.freq_rad_s
        if self.type == "sine" and w is not None and np.all(w == w[0]):
            self.cos_phase, self.sin_phase = np.cos(self.phase_rad), np.sin(self.phase_rad)


class GustGrid:
    """Grid values of N scalar gusts (sim.disturbance.Gust), Catmull-Rom interpolated over arrays."""

    def __init__(self, gusts: list[Gust], duration_s: float) -> None:
        self.mean = np.array([g.mean for g in gusts])
        self.inv_grid = np.array([g._inv_grid for g in gusts])
        k = max(int(duration_s * float(np.max(self.inv_grid))) + 8, 8)
        for g in gusts:  # the scalar gust extends its own stream lazily; ask it for enough points
            g(k / g._inv_grid if g._inv_grid > 0 else 0.0)
        self.v = np.array([g._v[: k + 4] for g in gusts])
        self._rows = np.arange(len(gusts))

    def __call__(self, t_s: float) -> np.ndarray:
        u = np.maximum(t_s * self.inv_grid, 0.0)
        i = u.astype(np.int64)
        s = u - i
        r, v = self._rows, self.v
        p0, p1, p2, p3 = v[r, i], v[r, i + 1], v[r, i + 2], v[r, i + 3]
        return self.mean + p1 + 0.5 * s * (
            (p2 - p0) + s * ((2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) + s * (3.0 * (p1 - p2) + p3 - p0))
        )


class BatchDisturbance:
    """force(t) -> (dfx, dfy, dfz), torque(t) -> (dtx, dty, dtz), each an (N,) array (or 0.0)."""

    def __init__(self, n: int, axes: dict[str, AxisArrays], ramp_s: np.ndarray | float = 0.0) -> None:
        self.n = n
        self.axes = [axes.get(a, AxisArrays()) for a in AXES]
        self.ramp_s = np.broadcast_to(np.asarray(ramp_s, dtype=float), (n,)).copy()
        self._any_ramp = bool(np.any(self.ramp_s > 0.0))
        kinds = [a.type for a in self.axes]
        self.has_force = any(k != "none" for k in kinds[:3])
        self.has_torque = any(k != "none" for k in kinds[3:])
        self._cache: dict[float, tuple] = {}

    @classmethod
    def from_configs(cls, configs: list[DisturbanceConfig], seeds: list[int], duration_s: float) -> BatchDisturbance:
        """N scalar scenario disturbances (sim.disturbance.DisturbanceConfig, with each plant's seed)."""
        n = len(configs)
        axes: dict[str, AxisArrays] = {}
        for name in AXES:
            chan, k = name.split("_")
            sigs = [(c.force if chan == "force" else c.torque)["xyz".index(k)] for c in configs]
            kind = sigs[0].type
            if any(s.type != kind for s in sigs):
                raise ValueError(f"disturbance {chan}.{k}: every vehicle of a batch needs the same signal type")
            if kind == "constant":
                arr = AxisArrays(kind, value=np.array([s.value for s in sigs]))
            elif kind == "sine":
                arr = AxisArrays(
                    kind, amplitude=np.array([s.amplitude for s in sigs]),
                    freq_rad_s=np.array([s.freq_rad_s for s in sigs]),
                    phase_rad=np.array([s.phase_rad for s in sigs]), offset=np.array([s.offset for s in sigs]),
                )
            elif kind == "gust":
                gusts = [s.build(f"{seed}:{chan}:{k}") for s, seed in zip(sigs, seeds, strict=True)]
                arr = AxisArrays(kind, gust=GustGrid(gusts, duration_s))  # type: ignore[arg-type]
            else:
                arr = AxisArrays()
            axes[name] = arr
        zero_chan = {
            chan: [all(s.type == "none" for s in (c.force if chan == "force" else c.torque)) for c in configs]
            for chan in ("force", "torque")
        }
        for chan, zs in zero_chan.items():
            if any(zs) and not all(zs):
                raise ValueError(f"disturbance {chan}: zero for some vehicles of a batch, not for others")
        return cls(n, axes, np.array([c.ramp_s for c in configs]))

    def _axis(self, a: AxisArrays, t: float) -> np.ndarray | float:
        if a.type == "none":
            return 0.0
        if a.type == "constant":
            return a.value  # type: ignore[return-value]
        if a.type == "sine":
            w = a.freq_rad_s
            if a.cos_phase is not None:  # one frequency: sin(w t + ph) = sin(w t) cos(ph) + cos(w t) sin(ph)
                wt = float(w[0]) * t  # type: ignore[index]
                sw, cw = math.sin(wt), math.cos(wt)
                return a.offset + a.amplitude * (sw * a.cos_phase + cw * a.sin_phase)  # type: ignore[operator]
            return a.offset + a.amplitude * np.sin(w * t + a.phase_rad)  # type: ignore[operator]
        return a.gust(t)  # type: ignore[misc]

    def _eval(self, t: float) -> tuple:
        hit = self._cache.get(t)
        if hit is not None:
            return hit
        vals = [self._axis(a, t) for a in self.axes]
        if self._any_ramp:
            rs = self.ramp_s
            if np.any(t < rs):
                r = _septic_ramp(t, rs)
                vals = [v * r if not isinstance(v, float) else v for v in vals]
        out = tuple(vals)
        if len(self._cache) > 4:
            self._cache.clear()
        self._cache[t] = out
        return out

    def force(self, t_s: float) -> tuple:
        v = self._eval(t_s)
        return v[0], v[1], v[2]

    def torque(self, t_s: float) -> tuple:
        v = self._eval(t_s)
        return v[3], v[4], v[5]


def _septic_ramp(t_s: float, ramp_s: np.ndarray) -> np.ndarray:
    """sim.disturbance.septic_ramp(t_s, ramp_s) over an array of ramp times (1 where t >= ramp_s)."""
    if t_s <= 0.0:
        return np.where(t_s >= ramp_s, 1.0, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = t_s / ramp_s
    s4 = s * s * s * s
    return np.where(t_s >= ramp_s, 1.0, s4 * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s))))
