"""N scalar RCT controllers behind the batched controller's interface, for an option set whose stages are
per vehicle in flight: xy_law=lqg with its start-up identification designs one LQG per vehicle, from that
vehicle's identified roll/pitch gains, at that vehicle's own cycle (rctfc/control/horizontal_lqg.py, L4-L5).
The scalar controller is the implementation, so each vehicle flies exactly its scalar flight; the price is
a Python loop over the vehicles each cycle (about 60 us per vehicle)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rctfc.types import RefSample, VehicleState


class PerVehicleRCT:
    """update(pos, vel, quat, omega, ref) -> (rotor commands (4, N), saturated (N,), q^r (4-tuple of (N,)))."""

    name = "rct"

    def __init__(self, controllers: list[Any]) -> None:
        self.controllers = controllers
        self.n = len(controllers)
        self.stopped = np.zeros(self.n, dtype=bool)  # a controller that raised: that vehicle gets no more commands

    def reset(self) -> None:
        for c in self.controllers:
            c.reset()
        self.stopped[:] = False

    def set_landed(self, landed: np.ndarray | bool) -> None:
        flags = np.broadcast_to(np.asarray(landed, dtype=bool), (self.n,))
        for c, f in zip(self.controllers, flags, strict=True):
            c.set_landed(bool(f))

    def update(self, pos: tuple, vel: tuple, q: tuple, omega: tuple, ref: RefSample) -> tuple:
        n = self.n
        cmd = np.zeros((4, n))
        sat = np.zeros(n, dtype=bool)
        q_r = np.zeros((4, n))
        q_r[0] = 1.0
        rows = np.stack((*pos, *vel, *q, *omega))  # (13, N)
        for i, c in enumerate(self.controllers):
            s = rows[:, i].tolist()
            if self.stopped[i] or not all(math.isfinite(x) for x in s):  # a crashed vehicle: no command
                continue
            try:
                out = c.update(VehicleState(0.0, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:10]), tuple(s[10:13])), ref)
            except (ArithmeticError, ValueError):  # a state past the model (a crash in progress): stop it
                self.stopped[i] = True
                continue
            cmd[:, i] = out.rotor_cmd
            sat[i] = out.saturated
            q_r[:, i] = out.quat_ref
        return cmd, sat, (q_r[0], q_r[1], q_r[2], q_r[3])
