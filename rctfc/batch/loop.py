"""The batched closed loop: N plants and N controllers stepped together, metrics accumulated online.

Same exchange as rctfc.closed_loop.run_closed_loop (and the lockstep MAVLink processes): at t_k every
controller sees its plant's state at t_k (rounded to float32 as MAVLink carries it, by default) and
the shared reference at t_k; the command is held over [t_k, t_k+1), integrated with
physics_rate / control_rate RK4 substeps. A vehicle's metrics stop at its crash (the scalar loop stops
there); the others fly on. Nothing is stored per step unless `record` is given (tests).

Metrics per vehicle, over t >= t_from_s unless named otherwise (as rctfc.study.common.fly):
rms_m, max_m per axis (m), rms_norm_m, max_norm_m, att_err_rms_deg (angle between q and q^r),
cmd_step_rms (RMS of the sample-to-sample rotor-command change: chatter, command units),
peak_rotor_cmd and saturation_s (whole flight), crash reason and time, non-finite state.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rctfc.batch.plant import CRASH_NONE, BatchPlant
from rctfc.batch.rig import BatchRig


@dataclass
class BatchResult:
    """Per-vehicle metrics, (N,) or (N, 3) arrays; record: per-step arrays when asked for."""

    t_from_s: float
    steps: int
    rms_m: np.ndarray
    max_m: np.ndarray
    rms_norm_m: np.ndarray
    max_norm_m: np.ndarray
    att_err_rms_deg: np.ndarray
    att_err_max_deg: np.ndarray
    cmd_step_rms: np.ndarray
    peak_rotor_cmd: np.ndarray
    saturation_s: np.ndarray
    crash_code: np.ndarray
    crash_t_s: np.ndarray
    nonfinite: np.ndarray
    flown_s: np.ndarray
    wall_s: float = 0.0
    cpu_s: float = 0.0
    record: dict[str, np.ndarray] = field(default_factory=dict)


class _Float32Round:
    """The 13 state arrays rounded to float32 and back, as MAVLink carries them: one cast per array into
    a preallocated float32 block, then one widening into a fresh (13, N) float64 block per call (fresh,
    since controllers keep references to what they were given)."""

    def __init__(self, n: int) -> None:
        self._f32 = np.empty((13, n), dtype=np.float32)

    def __call__(self, arrays: tuple) -> tuple:
        b32 = self._f32
        for i, a in enumerate(arrays):
            b32[i] = a
        s = b32.astype(np.float64)
        return tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:10]), tuple(s[10:13])


def run_batch(
    vehicles: BatchPlant | BatchRig,
    controller: Any,
    trajectory: Any,
    duration_s: float,
    *,
    control_rate_hz: int,
    physics_rate_hz: int,
    t_from_s: float = 5.0,
    float32_state: bool = True,
    record: bool = False,
) -> BatchResult:
    """Fly `trajectory` (shared reference, .sample(t) -> RefSample) with one controller per vehicle;
    vehicles: a BatchRig (delays, sensor model) or a bare BatchPlant (exact, undelayed sensors)."""
    rig = vehicles if isinstance(vehicles, BatchRig) else BatchRig(vehicles)
    plant = rig.plant
    if physics_rate_hz % control_rate_hz:
        raise ValueError("physics_rate_hz must be a multiple of control_rate_hz")
    n = plant.n
    sub = physics_rate_hz // control_rate_hz
    dt_phys = 1.0 / physics_rate_hz
    steps = int(round(duration_s * control_rate_hz))
    controller.reset()
    set_landed = getattr(controller, "set_landed", None)
    sq = np.zeros((3, n))
    mx = np.zeros((3, n))
    max_norm = np.zeros(n)
    att_sq = np.zeros(n)
    att_max = np.zeros(n)
    chat = np.zeros(n)
    peak = np.zeros(n)
    sat_count = np.zeros(n, dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    flown = np.zeros(n, dtype=np.int64)
    nonfinite = np.zeros(n, dtype=bool)
    prev_c: np.ndarray | None = None
    rec: dict[str, list] = {"t": [], "pos": [], "cmd": [], "alive": []} if record else {}
    alive = np.ones(n, dtype=bool)
    all_alive = True  # the common case: no np.where masks needed
    f32 = _Float32Round(n)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    for k in range(steps):
        t = k / control_rate_hz
        pos = (plant.px, plant.py, plant.pz)
        quat = (plant.qw, plant.qx, plant.qy, plant.qz)
        m_pos, m_vel, m_q, m_w = rig.measure()
        if float32_state:
            m_pos, m_vel, m_q, m_w = f32((*m_pos, *m_vel, *m_q, *m_w))
        ref = trajectory.sample(t)
        if set_landed is not None:
            set_landed(plant.on_ground)  # as rctfc.closed_loop: the simulator's land detector
        c, sat, q_r = controller.update(m_pos, m_vel, m_q, m_w, ref)
        rig.command(c)
        # metrics of sample k (true state at t_k), for vehicles not crashed before t_k
        flown += alive
        if all_alive:
            sat_count += sat
            np.maximum(peak, np.max(c, axis=0), out=peak)
        else:
            sat_count += sat & alive
            np.maximum(peak, np.where(alive, np.max(c, axis=0), 0.0), out=peak)
        if t >= t_from_s - 1e-9:
            e = np.stack((pos[0] - ref.pos[0], pos[1] - ref.pos[1], pos[2] - ref.pos[2]))
            if not all_alive:
                e = np.where(alive, e, 0.0)
            sq += e * e
            np.maximum(mx, np.abs(e), out=mx)
            np.maximum(max_norm, np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), out=max_norm)
            dot = np.abs(quat[0] * q_r[0] + quat[1] * q_r[1] + quat[2] * q_r[2] + quat[3] * q_r[3])
            ang = 2.0 * np.arccos(np.minimum(dot, 1.0))
            if not all_alive:
                ang = np.where(alive, ang, 0.0)
            att_sq += ang * ang
            np.maximum(att_max, ang, out=att_max)
            if prev_c is not None:
                d = c - prev_c
                dd = np.sum(d * d, axis=0)
                chat += dd if all_alive else np.where(alive, dd, 0.0)
            count += alive
            prev_c = c
        if record:
            rec["t"].append(t)
            rec["pos"].append(np.stack(pos))
            rec["cmd"].append(c)
            rec["alive"].append(alive.copy())
        rig.advance(sub, dt_phys)
        alive = plant.crash_code == CRASH_NONE
        all_alive = all_alive and bool(alive.all())
        if k % 256 == 255:
            bad = ~(np.isfinite(plant.px) & np.isfinite(plant.py) & np.isfinite(plant.pz))
            nonfinite |= bad & alive
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    bad = ~(np.isfinite(plant.px) & np.isfinite(plant.py) & np.isfinite(plant.pz))
    nonfinite |= bad
    with np.errstate(divide="ignore", invalid="ignore"):
        cnt = np.where(count > 0, count, np.nan)
        rms = np.sqrt(sq / cnt)
        att_rms = np.degrees(np.sqrt(att_sq / cnt))
        cmd_step = np.sqrt(chat / (4.0 * np.where(count > 1, count - 1, np.nan)))
    out = BatchResult(
        t_from_s=t_from_s, steps=steps, rms_m=rms.T, max_m=np.where(count > 0, mx, np.nan).T,
        rms_norm_m=np.sqrt(np.sum(rms * rms, axis=0)), max_norm_m=np.where(count > 0, max_norm, np.nan),
        att_err_rms_deg=att_rms, att_err_max_deg=np.where(count > 0, np.degrees(att_max), np.nan),
        cmd_step_rms=cmd_step, peak_rotor_cmd=peak, saturation_s=sat_count / control_rate_hz,
        crash_code=plant.crash_code.copy(), crash_t_s=plant.crash_t_s.copy(), nonfinite=nonfinite,
        flown_s=flown / control_rate_hz, wall_s=wall, cpu_s=cpu,
    )
    if record:
        out.record = {
            "t": np.array(rec["t"]), "pos": np.array(rec["pos"]), "cmd": np.array(rec["cmd"]),
            "alive": np.array(rec["alive"]),
        }
    return out
