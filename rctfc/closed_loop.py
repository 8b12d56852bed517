"""In-process closed loop: controller and plant in one process, same exchange as lockstep MAVLink.

At each control instant t_k the controller sees the (sensor-model) state at t_k and the reference at t_k;
its command is applied over [t_k, t_k+1) (zero-order hold), integrated with physics_rate / control_rate
plant substeps; the scenario's transport delays and sensor latency shift both exactly as in the
simulator process (sim/rig.py). Metrics: RMS and max position error per axis over t >= t_from.

Also SineReference: the paper scenario's reference p^r = A sin(w t + phase) + offset per axis (NED),
faded in with a septic (C3) blend over ramp_s so that it starts at rest (docs/DESIGN.md#the-paper-scenario).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from rctfc.errors import InputError
from rctfc.quat import Vec3
from rctfc.types import RefSample

if TYPE_CHECKING:
    from rctfc.control import Controller
    from sim.scenario import Scenario


class Trajectory(Protocol):
    duration_s: float

    def sample(self, t_s: float) -> RefSample: ...


def septic_blend(tau: float) -> tuple[float, float, float, float, float]:
    """s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7 on [0, 1] and its first four derivatives."""
    if tau <= 0.0:
        return (0.0, 0.0, 0.0, 0.0, 0.0)
    if tau >= 1.0:
        return (1.0, 0.0, 0.0, 0.0, 0.0)
    t = tau
    t2 = t * t
    t3 = t2 * t
    return (
        t2 * t2 * (35.0 + t * (-84.0 + t * (70.0 - 20.0 * t))),
        t3 * (140.0 + t * (-420.0 + t * (420.0 - 140.0 * t))),
        t2 * (420.0 + t * (-1680.0 + t * (2100.0 - 840.0 * t))),
        t * (840.0 + t * (-5040.0 + t * (8400.0 - 4200.0 * t))),
        840.0 + t * (-10080.0 + t * (25200.0 - 16800.0 * t)),
    )


@dataclass(frozen=True)
class SineReference:
    """p^r_i(t) = s(t / ramp_s) A_i sin(w t + phase_i) + offset_i (m, NED), with derivatives to snap."""

    amplitude_m: Vec3 = (1.0, 1.0, 1.0)
    omega_rad_s: float = 1.0
    phase_rad: Vec3 = (0.0, 0.0, 0.0)
    offset_m: Vec3 = (0.0, 0.0, 0.0)
    ramp_s: float = 4.0
    duration_s: float = 30.0

    def sample(self, t_s: float) -> RefSample:
        w = self.omega_rad_s
        if self.ramp_s > 0.0:
            s0, s1, s2, s3, s4 = septic_blend(t_s / self.ramp_s)
            r = 1.0 / self.ramp_s
            s1, s2, s3, s4 = s1 * r, s2 * r * r, s3 * r**3, s4 * r**4
        else:
            s0, s1, s2, s3, s4 = 1.0, 0.0, 0.0, 0.0, 0.0
        out: list[list[float]] = [[], [], [], [], []]
        for a, ph, off in zip(self.amplitude_m, self.phase_rad, self.offset_m, strict=True):
            sn, cs = math.sin(w * t_s + ph), math.cos(w * t_s + ph)
            # derivatives of a sin(w t + ph): d0..d4
            d = (a * sn, a * w * cs, -a * w * w * sn, -a * w**3 * cs, a * w**4 * sn)
            out[0].append(off + s0 * d[0])
            out[1].append(s1 * d[0] + s0 * d[1])
            out[2].append(s2 * d[0] + 2 * s1 * d[1] + s0 * d[2])
            out[3].append(s3 * d[0] + 3 * s2 * d[1] + 3 * s1 * d[2] + s0 * d[3])
            out[4].append(s4 * d[0] + 4 * s3 * d[1] + 6 * s2 * d[2] + 4 * s1 * d[3] + s0 * d[4])
        p, v, acc, j, sn4 = (tuple(x) for x in out)
        return RefSample(pos=p, vel=v, acc=acc, jerk=j, snap=sn4)  # type: ignore[arg-type]


@dataclass
class ClosedLoopResult:
    """Arrays per control step (N samples at t_k, before the command is applied)."""

    t: np.ndarray  # (N,) s
    ref_pos: np.ndarray  # (N, 3) m NED
    pos: np.ndarray  # (N, 3) true position, m NED
    vel: np.ndarray  # (N, 3) m/s
    quat: np.ndarray  # (N, 4) [w, x, y, z]
    omega: np.ndarray  # (N, 3) rad/s body
    quat_ref: np.ndarray  # (N, 4)
    rotor_cmd: np.ndarray  # (N, 4) c_i in [0, 1]
    saturated: np.ndarray  # (N,) bool
    t_from_s: float
    crashed: str | None = None
    crash_t_s: float | None = None
    wall_s: float = 0.0
    rms_m: tuple[float, float, float] = (math.nan,) * 3
    max_m: tuple[float, float, float] = (math.nan,) * 3
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def saturation_fraction(self) -> float:
        return float(np.mean(self.saturated)) if len(self.saturated) else 0.0

    def metrics(self, t_from_s: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(RMS, max) of |p - p^r| per axis over t >= t_from_s."""
        sel = self.t >= t_from_s - 1e-9
        if not np.any(sel):
            return (math.nan,) * 3, (math.nan,) * 3
        err = self.pos[sel] - self.ref_pos[sel]
        return tuple(np.sqrt(np.mean(err**2, axis=0)).tolist()), tuple(np.max(np.abs(err), axis=0).tolist())


def run_closed_loop(
    scenario: Scenario,
    controller: Controller,
    trajectory: Trajectory,
    duration_s: float | None = None,
    *,
    t_from_s: float = 5.0,
    control_rate_hz: int | None = None,
    physics_rate_hz: int | None = None,
    seed: int | None = None,
    stop_on_crash: bool = True,
    extra_keys: tuple[str, ...] = (),
) -> ClosedLoopResult:
    """Fly trajectory with controller on scenario's true plant (disturbances, sensor noise included).

    Rates default to the scenario's; physics_rate must be a multiple of control_rate. extra_keys:
    ControlOutput.extra entries to record."""
    ctrl_hz = int(control_rate_hz or scenario.control_rate_hz)
    phys_hz = int(physics_rate_hz or scenario.physics_rate_hz)
    if ctrl_hz <= 0 or phys_hz <= 0 or phys_hz % ctrl_hz:
        raise InputError(
            f"closed loop: physics_rate_hz = {phys_hz} must be a positive multiple of control_rate_hz = {ctrl_hz}"
        )
    dur = float(trajectory.duration_s if duration_s is None else duration_s)
    if not (math.isfinite(dur) and dur > 0.0):
        raise InputError(f"closed loop: duration_s must be a finite number > 0, got {duration_s!r}")
    sub = phys_hz // ctrl_hz
    dt_phys = 1.0 / phys_hz
    n = int(round(dur * ctrl_hz))
    rig = scenario.make_rig(seed, ctrl_hz)  # plant + transport delays + sensors, as the simulator process
    plant = rig.plant
    controller.reset()
    set_landed = getattr(controller, "set_landed", None)
    rec_t, rec_ref, rec_pos, rec_vel, rec_q, rec_w, rec_qr, rec_c, rec_sat = ([] for _ in range(9))
    rec_extra: dict[str, list[float]] = {k: [] for k in extra_keys}
    crashed, crash_t = None, None
    start = time.perf_counter()
    for k in range(n):
        t = k / ctrl_hz
        true_state = plant.vehicle_state()
        ref = trajectory.sample(t)
        if set_landed is not None:
            set_landed(plant.on_ground)  # the simulator's land detector (EXTENDED_SYS_STATE), every cycle
        out = controller.update(rig.measure(), ref)
        rig.command(out.rotor_cmd)
        rec_t.append(t)
        rec_ref.append(ref.pos)
        rec_pos.append(true_state.pos_ned_m)
        rec_vel.append(true_state.vel_ned_m_s)
        rec_q.append(true_state.quat)
        rec_w.append(true_state.omega_frd_rad_s)
        rec_qr.append(out.quat_ref)
        rec_c.append(out.rotor_cmd)
        rec_sat.append(out.saturated)
        for key in extra_keys:
            rec_extra[key].append(out.extra.get(key, math.nan))
        rig.advance(sub, dt_phys)
        if plant.crashed and crashed is None:
            crashed, crash_t = plant.crashed, plant.t_s
            if stop_on_crash:
                break
    wall = time.perf_counter() - start
    res = ClosedLoopResult(
        t=np.array(rec_t), ref_pos=np.array(rec_ref).reshape(-1, 3), pos=np.array(rec_pos).reshape(-1, 3),
        vel=np.array(rec_vel).reshape(-1, 3), quat=np.array(rec_q).reshape(-1, 4),
        omega=np.array(rec_w).reshape(-1, 3), quat_ref=np.array(rec_qr).reshape(-1, 4),
        rotor_cmd=np.array(rec_c).reshape(-1, 4), saturated=np.array(rec_sat, dtype=bool), t_from_s=t_from_s,
        crashed=crashed, crash_t_s=crash_t, wall_s=wall, extra={k: np.array(v) for k, v in rec_extra.items()},
    )
    rms, mx = res.metrics(t_from_s)
    res.rms_m, res.max_m = rms, mx  # type: ignore[assignment]
    return res
