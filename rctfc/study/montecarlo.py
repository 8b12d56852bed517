"""Monte Carlo study of the paper scenario: every plant parameter drawn independently, random phases.

Run i draws each of m, Jx, Jy, Jz, l_rc, k_fm, k_fw (sim.scenario.UNCERTAIN_PARAMS) as nominal times
U(FACTOR_LO, FACTOR_HI) and a phase U(0, 2 pi) for each of the six sinusoidal disturbance axes (eq 1's
d_f, d_tau, amplitudes as in the paper), ramped in over RAMP_S so that no disturbance starts as a step
(docs/DESIGN.md#the-paper-scenario; onset="ramp", the default), or switched on at t = 0 as steps (onset="step":
a random-phase sine then starts at its full value). The draw depends only on (seed, i), so results repeat, and every
controller flies the same plant in run i (a paired comparison). Flights run in a multiprocessing Pool on
the in-process closed loop; failures (refused, crashed, diverged, error) are counted per controller, never hidden: they
count as +inf in the median and the worst.

    result = run_monte_carlo(n=50, seed=0)
    write_outputs(result, "docs/results")   # montecarlo.json, montecarlo.md, montecarlo_hist.png
"""

from __future__ import annotations

import math
import os
import random
from dataclasses import replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from rctfc.errors import InputError
from rctfc.study.common import (
    DIVERGED_M,
    MAX_RMS_M,
    METRICS_FROM_S,
    PAPER_MISSION,
    check_available,
    controller_spec,
    finite_or_none,
    fly,
    fmt,
    load_trajectory,
    run_jobs,
    write_study_outputs,
)
from rctfc.study.figures import montecarlo_histogram

FACTOR_LO, FACTOR_HI = 0.6, 1.4
RAMP_S = 2.0  # disturbance ramp-in (s), septic C3 blend (sim/disturbance.py)
ONSETS = ("ramp", "step")  # disturbance onset: ramped in over RAMP_S, or a step at t = 0
DEFAULT_CONTROLLERS = ("rct", "rct_off", "pid", "se3")


def draw(run: int, seed: int) -> dict[str, Any]:
    """The random plant of run `run`: factors per UNCERTAIN_PARAMS, disturbance phases (rad), a plant seed."""
    from sim.scenario import UNCERTAIN_PARAMS

    rng = random.Random(f"rctfc-montecarlo:{seed}:{run}")
    factors = {p: rng.uniform(FACTOR_LO, FACTOR_HI) for p in UNCERTAIN_PARAMS}
    phases = {f"{kind}_{a}": rng.uniform(0.0, 2.0 * math.pi) for kind in ("force", "torque") for a in "xyz"}
    return {"run": run, "factors": factors, "phases_rad": phases, "plant_seed": rng.randrange(2**31)}


def perturbed_scenario(base: Any, d: dict[str, Any], onset: str = "ramp") -> Any:
    """base with the true plant scaled by d's factors and its sine disturbances phase-shifted, ramped in
    (onset "ramp": over at least RAMP_S) or as the base scenario has them ("step": the base's ramp_s, 0 for
    the paper scenario, so a phase-shifted sine starts as a step)."""
    dist = base.disturbance

    def shift(kind: str, axes: tuple) -> tuple:
        return tuple(
            replace(s, phase_rad=s.phase_rad + d["phases_rad"][f"{kind}_{a}"]) if s.type == "sine" else s
            for s, a in zip(axes, "xyz", strict=True)
        )

    new_dist = replace(dist, force=shift("force", dist.force), torque=shift("torque", dist.torque),
                       ramp_s=max(dist.ramp_s, RAMP_S) if onset == "ramp" else dist.ramp_s)
    return replace(base.with_uncertainty(**d["factors"]), disturbance=new_dist)


@lru_cache(maxsize=4)
def _base(scenario: str) -> Any:
    from sim.scenario import load_scenario

    return load_scenario(scenario)


@lru_cache(maxsize=4)
def _trajectory(mission: str) -> Any:
    return load_trajectory(mission)


def _job(args: tuple[int, str, int, float, str, str, bool, str]) -> tuple[int, str, dict[str, Any]]:
    run, key, seed, duration_s, scenario, mission, float32_state, onset = args
    d = draw(run, seed)
    spec = controller_spec(key)
    sc = perturbed_scenario(_base(scenario), d, onset)
    res = fly(sc, spec.name, spec.options, _trajectory(mission), duration_s, seed=d["plant_seed"],
              float32_state=float32_state)
    return run, key, res


def _stats(values: list[float]) -> dict[str, float | None]:
    arr = np.array(values, dtype=float)
    return {"median": finite_or_none(float(np.median(arr))), "worst": finite_or_none(float(np.max(arr))),
            "best": finite_or_none(float(np.min(arr)))}


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Median / worst / best over runs (failed runs count as +inf), failure counts by status."""
    inf = math.inf
    norm = [inf if r["failed"] else r["rms_norm_m"] for r in runs]
    per_axis = {a: _stats([inf if r["failed"] else r["rms_m"][i] for r in runs]) for i, a in enumerate("xyz")}
    statuses: dict[str, int] = {}
    for r in runs:
        if r["failed"]:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    flown = [r for r in runs if not r["failed"]]
    worst_run = int(np.argmax(norm)) if runs else None
    return {
        "runs": len(runs),
        "failures": sum(statuses.values()),
        "failures_by_status": statuses,
        "rms_norm_m": _stats(norm),
        "rms_m": per_axis,
        "worst_run": worst_run,
        "worst_flown_rms_norm_m": finite_or_none(max((r["rms_norm_m"] for r in flown), default=math.nan)),
        "max_norm_m": _stats([inf if r["failed"] else r["max_norm_m"] for r in runs]),
        "att_err_rms_deg": _stats([inf if r["failed"] else r["att_err_rms_deg"] for r in runs]),
        "saturation_s_median": finite_or_none(float(np.median([r.get("saturation_s", math.nan) for r in runs])))
        if runs else None,
        "saturated_pct": _stats([inf if r["failed"] else r.get("saturated_pct", math.nan) for r in runs]),
        "cmd_step_rms": _stats([inf if r["failed"] else r.get("cmd_step_rms", math.nan) for r in runs]),
    }


def run_monte_carlo(
    n: int = 50, seed: int = 0, controllers: tuple[str, ...] = DEFAULT_CONTROLLERS,
    duration_s: float | None = None, processes: int | None = None, scenario: str = "paper",
    mission: str | Path = PAPER_MISSION, float32_state: bool = True, onset: str = "ramp",
) -> dict[str, Any]:
    """n random plants x controllers, in a Pool of `processes` (default: all cores; 1 = in this process).

    duration_s defaults to the mission's (30 s for the paper); metrics from METRICS_FROM_S. float32_state:
    the controller sees the state rounded as over MAVLink (default) or exact doubles."""
    if n < 1:
        raise InputError(f"montecarlo: n = {n} runs (allowed: >= 1)")
    if onset not in ONSETS:
        raise InputError(f"montecarlo: onset {onset!r} unknown (allowed: {', '.join(ONSETS)})")
    for key in controllers:
        controller_spec(key)
    base = _base(scenario)
    traj = _trajectory(str(mission))
    dur = float(traj.duration_s if duration_s is None else duration_s)
    if not (math.isfinite(dur) and dur > METRICS_FROM_S):
        raise InputError(f"montecarlo: duration {dur:g} s (allowed: > {METRICS_FROM_S:g} s, the metrics start)")
    check_available(tuple(controllers), base.nominal, base.control_rate_hz)
    procs = max(1, int(processes or os.cpu_count() or 1))
    jobs = [(i, key, seed, dur, scenario, str(mission), float32_state, onset)
            for i in range(n) for key in controllers]
    done, wall = run_jobs(_job, jobs, procs)
    by_key: dict[str, list[dict[str, Any]]] = {k: [{}] * n for k in controllers}
    for run, key, res in done:
        by_key[key][run] = {"run": run, **res}
    cpu_s = sum(r["wall_s"] for rs in by_key.values() for r in rs)
    return {
        "config": {
            "n": n, "seed": seed, "controllers": list(controllers), "scenario": scenario,
            "mission": _rel(mission), "duration_s": dur, "metrics_from_s": METRICS_FROM_S,
            "factor_range": [FACTOR_LO, FACTOR_HI], "disturbance_onset": onset,
            "disturbance_ramp_s": max(base.disturbance.ramp_s, RAMP_S) if onset == "ramp" else base.disturbance.ramp_s,
            "diverged_m": DIVERGED_M, "max_rms_m": MAX_RMS_M,
            "control_rate_hz": base.control_rate_hz, "physics_rate_hz": base.physics_rate_hz,
            "processes": procs, "cpu_count": os.cpu_count(), "float32_state": float32_state,
        },
        "timing": {"wall_s": wall, "flight_s_sum": cpu_s, "flights": len(jobs),
                   "flight_s_mean": cpu_s / len(jobs)},
        "draws": [draw(i, seed) for i in range(n)],
        "runs": by_key,
        "summary": {k: summarize(rs) for k, rs in by_key.items()},
    }


def _rel(p: str | Path) -> str:
    try:
        return os.path.relpath(p)
    except ValueError:
        return str(p)


# ----------------------------------------------------------------------------------------- outputs
def markdown(result: dict[str, Any]) -> str:
    from rctfc.study.common import controller_spec as spec

    c, t = result["config"], result["timing"]
    lines = [
        f"# Monte Carlo: {c['n']} random plants, seed {c['seed']}",
        "",
        f"Scenario `{c['scenario']}`, mission `{c['mission']}`, {c['duration_s']:g} s at {c['control_rate_hz']} Hz, "
        f"metrics over t >= {c['metrics_from_s']:g} s. Each of m, Jx, Jy, Jz, l_rc, k_fm, k_fw drawn "
        f"independently as nominal x U({c['factor_range'][0]:g}, {c['factor_range'][1]:g}); the paper's sine "
        f"disturbances with random phases, "
        + (f"ramped in over {c['disturbance_ramp_s']:g} s" if c.get("disturbance_onset", "ramp") == "ramp"
           or c['disturbance_ramp_s'] > 0 else "switched on as steps at t = 0")
        + ". Every controller flies the "
        f"same plants. A run fails if refused, crashed, non-finite, its RMS error norm exceeds "
        f"{c.get('max_rms_m', math.inf):g} m or its max error norm {c['diverged_m']:g} m; "
        "failures count as +inf (`fail`) in median and worst. Saturated cycles (a rotor at a limit or an input "
        "reduced to fit) and chatter (RMS change of the rotor commands c_i per control cycle) over the metrics "
        "window. The controller sees the state "
        + ("rounded to float32 as over MAVLink." if c.get("float32_state", True) else "exactly (doubles)."),
        "",
        "| controller | runs | failed | median RMS norm [m] | worst RMS norm [m] | median RMS x / y / z [m] "
        "| worst max error [m] | saturated cycles median / worst [%] | chatter median / worst "
        "| median attitude error RMS [deg] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for key, s in result["summary"].items():
        ax = " / ".join(fmt(s["rms_m"][a]["median"]) for a in "xyz")
        lines.append(
            f"| {spec(key).label} | {s['runs']} | {s['failures']} | {fmt(s['rms_norm_m']['median'])} "
            f"| {fmt(s['rms_norm_m']['worst'])} | {ax} | {fmt(s['max_norm_m']['worst'])} "
            f"| {_pair(s, 'saturated_pct', 1)} | {_pair(s, 'cmd_step_rms', 5)} "
            f"| {fmt(s['att_err_rms_deg']['median'], 3)} |"
        )
    failed = [(key, r) for key, rs in result["runs"].items() for r in rs if r["failed"]]
    if failed:
        lines += ["", "Failed runs:", ""]
        lines += [f"- {spec(k).label}, run {r['run']}: {r['status']}: {r['reason']}" for k, r in failed]
    lines += [
        "",
        f"Wall time {t['wall_s']:.1f} s for {t['flights']} flights on {c['processes']} processes "
        f"({t['flight_s_mean']:.2f} s per flight).",
        "",
    ]
    return "\n".join(lines)


def _pair(s: dict[str, Any], key: str, digits: int) -> str:
    st = s.get(key) or {}
    return f"{fmt(st.get('median'), digits)} / {fmt(st.get('worst'), digits)}"


def write_outputs(result: dict[str, Any], out_dir: str | Path, stem: str = "montecarlo") -> list[Path]:
    """JSON (everything), Markdown (the table) and, if matplotlib is installed, the figure PNG."""
    return write_study_outputs(result, out_dir, stem, markdown(result), montecarlo_histogram, f"{stem}_hist.png")
