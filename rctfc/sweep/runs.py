"""A sweep's cells, draws and chunks, and one chunk flown by the batched closed loop.

- cells: the product controllers x control rates x missions x every grid variable (spec order);
- run r's random draw depends only on (seed, r) (numpy Generator seeded with [seed, r]), so every cell
  flies the same draw in run r (paired comparison) and a run's result does not depend on the chunking or
  the engine; the draw ends with the run's seed (gusts, sensor noise: the scenario seed of its replay);
- scenario_for(): the run's scenario (a sim.scenario.Scenario, the very object a replay writes out);
- a chunk is (cell, first run, end run): one batched flight of up to spec.chunk vehicles.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import fields, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from rctfc.errors import InputError
from rctfc.sweep.spec import SweepSpec, Var

METRICS = (
    "rms_x_m", "rms_y_m", "rms_z_m", "max_x_m", "max_y_m", "max_z_m", "rms_norm_m", "max_norm_m",
    "att_err_rms_deg", "att_err_max_deg", "cmd_step_rms", "peak_rotor_cmd", "saturation_s", "flown_s",
)
PHASE_AXES = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z")


def cells(spec: SweepSpec) -> list[dict[str, Any]]:
    """Every cell as a dict: controller (label), rate_hz, mission, and each grid variable's value."""
    axes: list[tuple[str, tuple]] = [
        ("controller", tuple(c.label for c in spec.controllers)),
        ("rate_hz", spec.rates_hz),
        ("mission", spec.missions),
    ]
    axes += [(v.path, v.values) for v in spec.grid_vars]
    names = [a for a, _ in axes]
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*(v for _, v in axes))]


def draw(spec: SweepSpec, run: int) -> dict[str, Any]:
    """Run `run`'s random values: each random variable (sorted by path), the six phases, and its seed."""
    rng = np.random.default_rng([spec.seed, run])
    out: dict[str, Any] = {}
    for v in sorted(spec.random_vars, key=lambda v: v.path):
        out[v.path] = _sample(v, rng)
    if spec.phase_random:
        for a in PHASE_AXES:
            out[f"phase.{a}"] = float(rng.uniform(0.0, 2.0 * math.pi))
    out["seed"] = int(rng.integers(0, 2**31))
    return out


def _sample(v: Var, rng: np.random.Generator) -> float:
    if v.kind == "uniform_pct":
        p = v.values[0] / 100.0
        return float(1.0 + rng.uniform(-p, p))
    if v.kind == "normal_pct":
        while True:  # a factor below 0.05 is drawn again (a plant must keep positive parameters)
            x = float(1.0 + rng.normal(0.0, v.values[0] / 100.0))
            if x >= 0.05:
                return x
    return float(rng.uniform(v.values[0], v.values[1]))


def value(spec: SweepSpec, path: str, cell: dict[str, Any], d: dict[str, Any]) -> Any:
    """The value of variable `path` in this cell and draw (None when it is not varied)."""
    v = spec.vars.get(path)
    if v is None:
        return None
    if v.kind == "fixed":
        return v.values[0]
    if v.kind == "grid":
        return cell[path]
    return d[path]


@lru_cache(maxsize=8)
def base_scenario(name: str) -> Any:
    from sim.scenario import load_scenario

    return load_scenario(name)


@lru_cache(maxsize=8)
def trajectory(mission: str) -> Any:
    from rctfc.mission import load_mission

    return load_mission(mission)


def metrics_from(spec: SweepSpec, mission: str) -> float:
    if spec.metrics_from_s is not None:
        return spec.metrics_from_s
    return float(getattr(trajectory(mission), "metrics_from_s", 0.0))


def check_plan(spec: SweepSpec) -> None:
    """What the spec cannot show alone: every mission's metrics window must start before the end."""
    for m in spec.missions:
        t = metrics_from(spec, m)
        if t >= spec.duration_s:
            raise InputError(f"{spec.source}: duration_s: {spec.duration_s:g} s ends before the metrics start at "
                             f"{t:g} s ({Path(m).name}) (allowed: duration_s > metrics_from_s)")


def _scale_signal(s: Any, k: float) -> Any:
    if k == 1.0 or s.type == "none":
        return s
    return replace(s, value=s.value * k, amplitude=s.amplitude * k, offset=s.offset * k, mean=s.mean * k,
                   std=s.std * k)


def scenario_for(spec: SweepSpec, cell: dict[str, Any], d: dict[str, Any]) -> Any:
    """The scenario run d flies in this cell: the base scenario with every varied quantity applied."""
    sc = base_scenario(spec.scenario)
    factors = dict(sc.uncertainty)
    for path in spec.vars:
        if path.startswith("vehicle."):
            factors[path.split(".", 1)[1]] = value(spec, path, cell, d)
    sc = sc.with_uncertainty(**factors) if factors != sc.uncertainty else sc
    kw: dict[str, Any] = {"seed": d["seed"]}
    for key, attr in (("motor.tau_s", "motor_tau_s"), ("motor.slew_rad_s2", "motor_slew_rad_s2"),
                      ("transport.sensor_delay_s", "sensor_delay_s"),
                      ("transport.actuator_delay_s", "actuator_delay_s")):
        x = value(spec, key, cell, d)
        if x is not None:
            kw[attr] = float(x)
    dist = sc.disturbance
    amp = value(spec, "disturbance.amplitude", cell, d)
    onset = value(spec, "disturbance.onset", cell, d)
    if amp is not None or spec.phase_random or onset is not None:
        k = 1.0 if amp is None else float(amp)

        def chan(kind: str, axes: tuple) -> tuple:
            out = []
            for s, a in zip(axes, "xyz", strict=True):
                s = _scale_signal(s, k)
                if spec.phase_random and s.type == "sine":
                    s = replace(s, phase_rad=s.phase_rad + d[f"phase.{kind}_{a}"])
                out.append(s)
            return tuple(out)

        ramp = dist.ramp_s if onset in (None, "step") else max(dist.ramp_s, spec.ramp_s)
        dist = replace(dist, force=chan("force", dist.force), torque=chan("torque", dist.torque), ramp_s=ramp)
        kw["disturbance"] = dist
    noise = value(spec, "sensors.noise_scale", cell, d)
    if noise is not None and noise != 1.0:
        s = sc.sensors
        scaled = {f.name: getattr(s, f.name) * float(noise) for f in fields(s)
                  if any(w in f.name for w in ("std", "bias", "walk")) and isinstance(getattr(s, f.name), float)}
        kw["sensors"] = replace(s, **scaled)
    return replace(sc, **kw)


def plan_chunks(spec: SweepSpec) -> list[tuple[int, int, int]]:
    """(cell, first run, end run) for every chunk, run-major: every cell's first chunk, then every cell's
    second, ..., so that the finished part of an interrupted sweep is a paired comparison of its first runs."""
    return [(c, a, min(a + spec.chunk, spec.n)) for a in range(0, spec.n, spec.chunk)
            for c in range(len(cells(spec)))]


def run_chunk(task: tuple[SweepSpec, int, int, int]) -> tuple[tuple[int, int, int], list[dict[str, Any]]]:
    """Fly runs a..b-1 of cell c as one batch; returns ((c, a, b), one row per run)."""
    import warnings

    from rctfc.batch import CRASH_REASONS, make_batch_controller, rig_from_scenarios, run_batch
    from rctfc.control.tuning import stated_disturbance_options, stated_sensor_options

    spec, c, a, b = task
    cell = cells(spec)[c]
    entry = next(e for e in spec.controllers if e.label == cell["controller"])
    draws = [draw(spec, r) for r in range(a, b)]
    rows = [_row_base(spec, c, cell, entry, r, d) for r, d in zip(range(a, b), draws, strict=True)]
    rate = int(cell["rate_hz"])
    scs = [scenario_for(spec, cell, d) for d in draws]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            options = controller_options(entry, scs[0].nominal, rate)
            if entry.controller == "rct":  # the sensors' data sheet, for tuning=auto, as fly and rctfc fly
                dist, motor = stated_wind_and_motor(spec, scs)
                options = {**stated_sensor_options(stated_sensors(spec, scs)), **stated_disturbance_options(dist),
                           "vehicle_motor_tau_s": motor, **options}
            ctrl = make_batch_controller(entry.controller, scs[0].nominal, rate, len(scs), **options)
    except InputError as e:
        for row in rows:
            row.update(status="refused", failed=True, reason=str(e))
        return (c, a, b), rows
    rig = rig_from_scenarios(scs, [d["seed"] for d in draws], spec.duration_s, rate)
    mission = trajectory(cell["mission"])
    t_from = metrics_from(spec, cell["mission"])
    with np.errstate(all="ignore"):
        res = run_batch(rig, ctrl, mission.trajectory, spec.duration_s, control_rate_hz=rate,
                        physics_rate_hz=scs[0].physics_rate_hz, t_from_s=t_from, float32_state=spec.float32_state)
    for i, row in enumerate(rows):
        m = {
            "rms_x_m": res.rms_m[i, 0], "rms_y_m": res.rms_m[i, 1], "rms_z_m": res.rms_m[i, 2],
            "max_x_m": res.max_m[i, 0], "max_y_m": res.max_m[i, 1], "max_z_m": res.max_m[i, 2],
            "rms_norm_m": res.rms_norm_m[i], "max_norm_m": res.max_norm_m[i],
            "att_err_rms_deg": res.att_err_rms_deg[i], "att_err_max_deg": res.att_err_max_deg[i],
            "cmd_step_rms": res.cmd_step_rms[i], "peak_rotor_cmd": res.peak_rotor_cmd[i],
            "saturation_s": res.saturation_s[i], "flown_s": res.flown_s[i],
        }
        row.update({k: float(v) for k, v in m.items()})
        code = int(res.crash_code[i])
        status, reason = "ok", ""
        if code:
            status, reason = "crashed", f"{CRASH_REASONS[code]} at t={res.crash_t_s[i]:.3f} s"
        elif res.nonfinite[i] or not (math.isfinite(row["rms_norm_m"]) and math.isfinite(row["max_norm_m"])):
            status, reason = "diverged", "non-finite state"
        elif row["rms_norm_m"] > spec.max_rms_m:
            status, reason = "diverged", f"RMS error {row['rms_norm_m']:.3g} m > {spec.max_rms_m:g} m"
        elif spec.max_error_m is not None and row["max_norm_m"] > spec.max_error_m:
            status, reason = "diverged", f"max error {row['max_norm_m']:.3g} m > {spec.max_error_m:g} m"
        row.update(status=status, failed=status != "ok", reason=reason,
                   crash_t_s=float(res.crash_t_s[i]) if code else math.nan)
    return (c, a, b), rows


def stated_sensors(spec: SweepSpec, scs: list[Any]) -> Any:
    """The sensor specs the chunk's one batched controller is told: its runs' sensors block when they share
    one (fixed or grid noise_scale), else (noise_scale random per run) the base scenario's."""
    first = scs[0].sensors
    return first if all(sc.sensors == first for sc in scs) else base_scenario(spec.scenario).sensors


def stated_wind_and_motor(spec: SweepSpec, scs: list[Any]) -> tuple[Any, float]:
    """The disturbance block and motor lag (s) the chunk's controller is told, as stated_sensors: its runs'
    own when they share them (what `rctfc fly` of one run states), else the base scenario's."""
    first, base = scs[0], None
    same_d = all(sc.disturbance == first.disturbance for sc in scs)
    same_m = all(sc.motor_tau_s == first.motor_tau_s for sc in scs)
    if not (same_d and same_m):
        base = base_scenario(spec.scenario)
    return (first.disturbance if same_d else base.disturbance,
            float(first.motor_tau_s if same_m else base.motor_tau_s))


def controller_options(entry: Any, nominal: Any, rate_hz: int) -> dict[str, Any]:
    """The entry's options at this rate; `g_tau: recommended` becomes the option set's own g_tau with every
    axis the controller's discrete stability check flags replaced by the g it recommends at this rate (as
    the rate study, rctfc/study/ratestudy.py)."""
    opts = dict(entry.options)
    if opts.get("g_tau") == "recommended":
        from rctfc.control.rct_config import RCTConfig
        from rctfc.study.ratestudy import recommended_g_tau

        del opts["g_tau"]
        base = tuple(RCTConfig.from_options(**{k: v for k, v in opts.items() if k != "on_unstable"}).g_tau)
        opts["g_tau"] = recommended_g_tau(nominal, rate_hz, base, **{k: v for k, v in opts.items()
                                                                     if k != "on_unstable"})
    return opts


def _row_base(spec: SweepSpec, c: int, cell: dict[str, Any], entry: Any, r: int, d: dict[str, Any]) -> dict:
    row: dict[str, Any] = {"run": r, "cell": c, "controller": cell["controller"], "law": entry.controller,
                           "rate_hz": cell["rate_hz"], "mission": Path(cell["mission"]).stem, "seed": d["seed"]}
    for v in spec.grid_vars:
        row[v.path] = cell[v.path]
    for key, x in d.items():
        if key != "seed":
            row[key] = x
    row.update({k: math.nan for k in METRICS}, crash_t_s=math.nan)
    return row


def columns(spec: SweepSpec) -> list[str]:
    """The per-run table's columns, in order."""
    cols = ["run", "cell", "controller", "law", "rate_hz", "mission", "seed"]
    cols += [v.path for v in spec.grid_vars]
    cols += sorted(v.path for v in spec.random_vars)
    if spec.phase_random:
        cols += [f"phase.{a}" for a in PHASE_AXES]
    cols += ["status", "failed", "reason", *METRICS, "crash_t_s"]
    return cols
