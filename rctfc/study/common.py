"""What the studies share: the compared controllers, one in-process flight -> metrics, verdicts.

A flight is `rctfc.closed_loop.run_closed_loop` (same plant and controller code as the lockstep MAVLink
processes, no UDP). A run *fails* when the controller refuses its gains, raises, the plant crashes
(tilt past the scenario's limit), or rctfc.verdict.run_failed says so after the metrics start (non-finite,
RMS error norm above STUDY_MAX_RMS_M = 1 m, max error norm above DIVERGED_M): failures are counted and
reported with the bounds, never dropped.
"""

from __future__ import annotations

import math
import struct
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from rctfc.errors import InputError
from rctfc.verdict import STUDY_MAX_ERROR_M, STUDY_MAX_RMS_M, run_failed

ROOT = Path(__file__).resolve().parents[2]
PAPER_MISSION = ROOT / "mission" / "paper_sine.yaml"
METRICS_FROM_S = 5.0  # docs/DESIGN.md#the-paper-scenario: metrics over t >= 5 s
DIVERGED_M = STUDY_MAX_ERROR_M  # max position error norm (m) beyond which a flight counts as diverged
MAX_RMS_M = STUDY_MAX_RMS_M  # RMS position error norm (m) beyond which a flight counts as failed


def load_trajectory(mission: str | Path):  # noqa: ANN201
    from rctfc.mission import load_mission

    return load_mission(mission).trajectory


def attitude_error_rad(quat: np.ndarray, quat_ref: np.ndarray) -> np.ndarray:
    """Rotation angle between q and q^r (rad), rows [w, x, y, z]: 2 acos |q . q^r|."""
    dot = np.abs(np.sum(quat * quat_ref, axis=1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def _f32(v: tuple[float, ...]) -> tuple[float, ...]:
    return struct.unpack(f"{len(v)}f", struct.pack(f"{len(v)}f", *v))


class Float32Link:
    """Controller wrapper: the state rounded to float32, as ATTITUDE_QUATERNION and LOCAL_POSITION_NED carry
    it over MAVLink (the time stamp is whole milliseconds there; at 1 kHz and below that is exact)."""

    def __init__(self, controller: Any) -> None:
        self.controller = controller

    def reset(self) -> None:
        self.controller.reset()

    def __getattr__(self, name: str) -> Any:  # the rest of the controller's interface (set_landed, ...)
        if name == "controller":  # not set yet (e.g. while unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.controller, name)

    def update(self, state: Any, ref: Any) -> Any:
        from rctfc.types import VehicleState

        s = VehicleState(state.t_s, _f32(state.pos_ned_m), _f32(state.vel_ned_m_s), _f32(state.quat),
                         _f32(state.omega_frd_rad_s))
        return self.controller.update(s, ref)


def fly(
    scenario: Any, name: str, options: dict[str, Any], trajectory: Any, duration_s: float,
    *, rate_hz: int | None = None, t_from_s: float = METRICS_FROM_S, seed: int | None = None,
    float32_state: bool = True,
) -> dict[str, Any]:
    """One in-process flight -> JSON-ready metrics (SI units; angles in degrees where named _deg; rotor
    commands c_i in [0, 1]; metrics over t >= t_from_s except saturation_s, over the whole flight).

    float32_state: the controller sees the state rounded to float32 as over the MAVLink link (default), so
    that in-process results stand for what the lockstep processes fly; False = exact doubles."""
    from rctfc.closed_loop import run_closed_loop
    from rctfc.control import make_controller

    rate = int(rate_hz or scenario.control_rate_hz)
    if name == "rct":  # the sensors' data sheet, for tuning=auto; explicit options win
        from rctfc.control.tuning import stated_options

        options = {**stated_options(scenario.sensors, scenario.disturbance, scenario.motor_tau_s),
                   **options}
    out: dict[str, Any] = {"failed": False, "status": "ok", "reason": None, "warning": None}
    start = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ctrl = make_controller(name, scenario.nominal, rate, **options)
        if float32_state:
            ctrl = Float32Link(ctrl)
        if caught:
            out["warning"] = str(caught[0].message)
        res = run_closed_loop(scenario, ctrl, trajectory, duration_s, t_from_s=t_from_s, control_rate_hz=rate,
                              seed=seed)
    except InputError as e:
        return {**out, "failed": True, "status": "refused", "reason": str(e), "wall_s": time.perf_counter() - start}
    except (ArithmeticError, ValueError) as e:
        return {**out, "failed": True, "status": "error", "reason": f"{type(e).__name__}: {e}",
                "wall_s": time.perf_counter() - start}
    out["wall_s"] = time.perf_counter() - start
    out["flown_s"] = float(res.t[-1] + 1.0 / rate) if len(res.t) else 0.0
    sel = res.t >= t_from_s - 1e-9
    err = res.pos[sel] - res.ref_pos[sel]
    err_norm = np.sqrt(np.sum(err**2, axis=1)) if len(err) else np.array([math.nan])
    att = np.degrees(attitude_error_rad(res.quat[sel], res.quat_ref[sel])) if len(err) else np.array([math.nan])
    out.update(
        rms_m=[float(x) for x in res.rms_m],
        max_m=[float(x) for x in res.max_m],
        rms_norm_m=float(math.sqrt(sum(x * x for x in res.rms_m))),
        max_norm_m=float(np.max(err_norm)),
        att_err_rms_deg=float(np.sqrt(np.mean(att**2))),
        att_err_max_deg=float(np.max(att)),
        peak_rotor_cmd=float(np.max(res.rotor_cmd)) if len(res.rotor_cmd) else math.nan,
        cmd_step_rms=_step_rms(res.rotor_cmd[sel]),
        saturated_pct=float(100.0 * np.mean(res.saturated[sel])) if np.any(sel) else math.nan,
        saturation_s=float(np.count_nonzero(res.saturated)) / rate,
        crashed=res.crashed,
        crash_t_s=res.crash_t_s,
    )
    why = run_failed(bool(res.crashed), out["rms_norm_m"], out["max_norm_m"], max_rms_m=MAX_RMS_M,
                     max_error_m=DIVERGED_M)
    if why == "crash":
        out.update(failed=True, status="crashed", reason=f"{res.crashed} at t={res.crash_t_s:.3f} s")
    elif why == "non-finite":
        out.update(failed=True, status="diverged", reason="non-finite state or no samples after metrics start")
    elif why == "rms":
        out.update(failed=True, status="inaccurate", reason=f"RMS error {out['rms_norm_m']:.3g} m > {MAX_RMS_M:g} m")
    elif why == "max error":
        reason = f"position error {out['max_norm_m']:.3g} m > {DIVERGED_M:g} m"
        out.update(failed=True, status="diverged", reason=reason)
    return out


def _step_rms(cmd: np.ndarray) -> float:
    """RMS of the sample-to-sample change of the rotor commands (chatter indicator, command units)."""
    if len(cmd) < 2:
        return math.nan
    return float(np.sqrt(np.mean(np.diff(cmd, axis=0) ** 2)))



