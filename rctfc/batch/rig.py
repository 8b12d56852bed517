"""sim.rig.Rig for N vehicles: the batched plant behind transport delays and the sensor model.

Delays (controller -> rotors, sensors -> controller) are whole physics steps, shared by the batch, and
act exactly as in sim/rig.py. The sensor model is the scalar `sim.sensors.SensorModel`, one per
vehicle with its own seed: one implementation of the noise, bias, random walk and velocity estimate,
and a vehicle's noise is the very sequence the simulator process draws for the same seed (so
`rctfc sweep replay` flies the same noise). It costs a Python call per vehicle per cycle, so a batch
with sensor noise runs about ten times slower than one with exact sensors.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from rctfc.batch.plant import BatchPlant
from rctfc.types import VehicleState

STATE = ("px", "py", "pz", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz")


class _Delay:
    """sim.rig.DelayLine: push(x) returns what was pushed n calls earlier (fill before that)."""

    def __init__(self, n: int, fill: Any = None) -> None:
        self.n = n
        self._q: deque = deque([fill] * n)

    def push(self, x: Any) -> Any:
        if self.n == 0:
            return x
        self._q.append(x)
        return self._q.popleft()


class BatchRig:
    """command(c) once per control period, advance(substeps, dt), measure() -> 13 state arrays."""

    def __init__(self, plant: BatchPlant, *, actuator_delay_steps: int = 0, sensor_delay_steps: int = 0,
                 sensors: list | None = None) -> None:
        self.plant = plant
        self.sensors = sensors  # None: exact sensors
        self._act = _Delay(actuator_delay_steps)
        self._seen = self._snapshot()
        self._sense = _Delay(sensor_delay_steps, self._seen)
        self._pending: np.ndarray | None = None

    def _snapshot(self) -> tuple:
        p = self.plant
        state = tuple(getattr(p, k) for k in STATE)
        return state, (p.accel_ned if self.sensors is not None else None)

    def command(self, c: np.ndarray) -> None:
        self._pending = c
        if self._act.n == 0:
            self.plant.command_rotors(c)

    def advance(self, substeps: int, dt_s: float) -> None:
        plant, c = self.plant, self._pending
        for _ in range(substeps):
            if self._act.n and c is not None:
                applied = self._act.push(c)
                if applied is not None:
                    plant.command_rotors(applied)
            plant.step(dt_s)
            if self._sense.n:
                self._seen = self._sense.push(self._snapshot())

    def measure(self) -> tuple:
        """(pos, vel, quat, omega) as tuples of (N,) arrays: the reported state now."""
        if self._sense.n:
            state, acc = self._seen
        else:
            state, acc = self._snapshot()
        if self.sensors is not None:
            state = self._measure_scalar(state, acc)
        return state[0:3], state[3:6], state[6:10], state[10:13]

    def _measure_scalar(self, state: tuple, acc: tuple) -> tuple:
        t = self.plant.t_s
        cols = np.stack(state).T.tolist()
        accs = np.stack(acc).T.tolist()
        out = []
        for s, a, model in zip(cols, accs, self.sensors, strict=True):  # type: ignore[arg-type]
            m = model.measure(VehicleState(t, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:10]), tuple(s[10:13])),
                              tuple(a))
            out.append((*m.pos_ned_m, *m.vel_ned_m_s, *m.quat, *m.omega_frd_rad_s))
        return tuple(np.array(out).T)
