"""`rctfc sweep replay OUT RUN`: fly one run of a finished (or interrupted) sweep again through the real
simulator and controller processes (`rctfc fly`), with the same plant, disturbances and noise.

The run's scenario (rctfc.sweep.runs.scenario_for, the object its batch flew) is written as a scenario
file, OUT/replay/run<RUN>-cell<CELL>.yaml, with the run's seed (gusts and sensor noise draw from the
same streams in the simulator process); the controller, its options and the control rate are the cell's.
The flight's logs go under OUT/replay/ for `rctfc plot` and `rctfc dash`; the sweep's recorded metrics
are printed beside the flight's.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import yaml

from rctfc.errors import InputError
from rctfc.sweep import report
from rctfc.sweep.runs import cells, draw, metrics_from, scenario_for


def scenario_document(sc: Any) -> dict[str, Any]:
    """A scenario file's content (sim/scenarios schema) that loads back into this Scenario."""
    def sig(s: Any) -> dict[str, Any]:
        d = {k: v for k, v in asdict(s).items() if v is not None}
        keep = {"none": (), "constant": ("value",), "sine": ("amplitude", "freq_rad_s", "phase_rad", "offset"),
                "gust": ("mean", "std", "corr_time_s", "grid_s")}[s.type]
        return {"type": s.type, **{k: d[k] for k in keep if k in d}}

    dist = sc.disturbance
    init = sc.initial
    return {
        "name": f"{sc.name}-replay", "description": "written by rctfc sweep replay", "seed": int(sc.seed),
        "vehicle": asdict(sc.nominal), "uncertainty": dict(sc.uncertainty),
        "motor": {"tau_s": sc.motor_tau_s, "slew_rad_s2": sc.motor_slew_rad_s2},
        "disturbance": {
            "ramp_s": dist.ramp_s,
            "force": {a: sig(s) for a, s in zip("xyz", dist.force, strict=True)},
            "torque": {a: sig(s) for a, s in zip("xyz", dist.torque, strict=True)},
        },
        "sensors": {f.name: getattr(sc.sensors, f.name) for f in fields(sc.sensors)},
        "ground": {"enabled": sc.ground.enabled, "z_m": sc.ground.z_m},
        "crash": {"speed_m_s": sc.ground.crash_speed_m_s, "tilt_deg": sc.crash_tilt_deg},
        "initial": {"pos_m": list(init.pos_m), "vel_m_s": list(init.vel_m_s), "quat": list(init.quat),
                    "omega_rad_s": list(init.omega_rad_s)},
        "physics_rate_hz": sc.physics_rate_hz, "control_rate_hz": sc.control_rate_hz,
        "failsafe_timeout_s": sc.failsafe_timeout_s,
        "transport": {"sensor_delay_s": sc.sensor_delay_s, "actuator_delay_s": sc.actuator_delay_s},
    }


def _set_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list | tuple):
        return ",".join(repr(float(x)) for x in v)
    return str(v)


def replay(out: Path, run: int, cell: int | None = None, controller: str | None = None,
           extra: list[str] | None = None) -> int:
    from rctfc.sweep.engine import reopen

    spec = reopen(out)
    cl = cells(spec)
    if not 0 <= run < spec.n:
        raise InputError(f"RUN: {run} out of range (allowed: 0 .. {spec.n - 1})")
    if controller is not None:
        matches = [i for i, c in enumerate(cl) if c["controller"] == controller]
        if not matches:
            raise InputError(f"--controller: {controller!r} not in this sweep (allowed: "
                             f"{', '.join(sorted({c['controller'] for c in cl}))})")
        if cell is None:
            cell = matches[0]
    cell = 0 if cell is None else cell
    if not 0 <= cell < len(cl):
        raise InputError(f"--cell: {cell} out of range (allowed: 0 .. {len(cl) - 1})")
    c = cl[cell]
    entry = next(e for e in spec.controllers if e.label == c["controller"])
    d = draw(spec, run)
    sc = scenario_for(spec, c, d)
    folder = out / "replay"
    folder.mkdir(exist_ok=True)
    scen_file = folder / f"run{run}-cell{cell}.yaml"
    scen_file.write_text(yaml.safe_dump(scenario_document(sc), sort_keys=False))
    cmd = [sys.executable, "-m", "rctfc", "fly", c["mission"], "--scenario", str(scen_file),
           "--controller", entry.controller, "--control-rate", str(c["rate_hz"]),
           "--duration", repr(spec.duration_s), "--metrics-from", repr(metrics_from(spec, c["mission"])),
           "--seed", str(d["seed"]),
           "--log-dir", str(folder), "--no-color"]
    for k, v in entry.options.items():
        cmd += ["--set", f"{k}={_set_value(v)}"]
    cmd += extra or []
    recorded = _recorded(out, run, cell)
    print(f"replay: run {run}, cell {cell} ({c['controller']} at {c['rate_hz']} Hz), seed {d['seed']}, "
          f"scenario {scen_file}", flush=True)
    if recorded:
        print("replay: the sweep recorded status {status}, RMS norm {rms_norm_m} m, max {max_norm_m} m, "
              "saturation {saturation_s} s".format(**recorded), flush=True)
    return subprocess.call(cmd)


def _recorded(out: Path, run: int, cell: int) -> dict[str, str] | None:
    for p in (out / "runs.csv", *sorted((out / "chunks").glob(f"cell{cell:03d}_*.csv"))):
        if p.is_file():
            for r in report.read_csv(p):
                if int(r["run"]) == run and int(r["cell"]) == cell:
                    return r
    return None
