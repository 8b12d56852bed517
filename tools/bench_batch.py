"""Batched closed-loop benchmark (rctfc.batch): vehicle-steps per second and memory per vehicle.

    python tools/bench_batch.py [--json] [--sizes 100,1000,10000,100000] [--controller rct] [--set KEY=VALUE ...]

Every figure flies the paper Monte Carlo plant draws (sweeps/paper_10k.yaml: every parameter +-40 %,
random phases, step onset) with the RCT controller at 1 kHz control and physics, the state rounded to
float32 as over MAVLink, each size in its own fresh process:
- scaling: one process, N vehicles, vehicle-steps per second of process CPU time (and of wall time);
- memory: (peak RSS - RSS before building the batch) / N, bytes per vehicle;
- two processes: the local engine's shape, 2 processes of N/2 vehicles each at the same time;
  vehicle-steps per wall second of the pair;
- the scalar in-process loop (rctfc.closed_loop, one vehicle) beside it, per process CPU second.
Also the machine's load: os.getloadavg() before and after, and the CPU seconds other processes used
during the run (from /proc/stat, minus this benchmark's own), since the machine is shared.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_VEHICLE_STEPS = 20_000_000  # per measurement (about 10-20 s of CPU)


def _rss_kb() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * (os.sysconf("SC_PAGE_SIZE") // 1024)


def _options(sets: list[str]) -> dict:
    """--set KEY=VALUE controller options, parsed as rctfc's --set (rctfc.node.cli.parse_options)."""
    from rctfc.errors import InputError
    from rctfc.node.cli import parse_options

    try:
        return parse_options(sets, no_rct=False)
    except InputError as e:
        raise SystemExit(f"bench_batch: {e}") from None


def part(n: int, steps: int, controller: str, options: dict) -> dict:
    """One measurement in this process."""
    from rctfc.batch import make_batch_controller, rig_from_scenarios, run_batch
    from rctfc.sweep.runs import cells, draw, scenario_for, trajectory
    from rctfc.sweep.spec import load_spec

    spec = load_spec(ROOT / "sweeps" / "paper_10k.yaml")
    cell = cells(spec)[0]
    rss0 = _rss_kb()
    draws = [draw(spec, r) for r in range(n)]
    scs = [scenario_for(spec, cell, d) for d in draws]
    duration = steps / 1000.0
    rig = rig_from_scenarios(scs, [d["seed"] for d in draws], duration, 1000)
    ctrl = make_batch_controller(controller, scs[0].nominal, 1000, n, **options)
    traj = trajectory(cell["mission"]).trajectory
    res = run_batch(rig, ctrl, traj, duration, control_rate_hz=1000, physics_rate_hz=1000, t_from_s=0.0)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"n": n, "steps": steps, "cpu_s": res.cpu_s, "wall_s": res.wall_s,
            "vehicle_steps_per_cpu_s": n * steps / res.cpu_s, "vehicle_steps_per_wall_s": n * steps / res.wall_s,
            "bytes_per_vehicle": (peak - rss0) * 1024 / n, "crashed": int((res.crash_code != 0).sum())}


def scalar_part(steps: int, options: dict) -> dict:
    from rctfc.closed_loop import run_closed_loop
    from rctfc.control import make_controller
    from rctfc.study.common import Float32Link
    from rctfc.sweep.runs import cells, draw, scenario_for, trajectory
    from rctfc.sweep.spec import load_spec

    spec = load_spec(ROOT / "sweeps" / "paper_10k.yaml")
    cell = cells(spec)[0]
    d = draw(spec, 0)
    sc = scenario_for(spec, cell, d)
    ctrl = Float32Link(make_controller("rct", sc.nominal, 1000, **options))
    c0, w0 = time.process_time(), time.perf_counter()
    run_closed_loop(sc, ctrl, trajectory(cell["mission"]).trajectory, steps / 1000.0, seed=d["seed"])
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    return {"n": 1, "steps": steps, "cpu_s": cpu, "wall_s": wall, "vehicle_steps_per_cpu_s": steps / cpu,
            "vehicle_steps_per_wall_s": steps / wall}


def _busy_s() -> float:
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    return (v[0] + v[1] + v[2] + v[5] + v[6]) / os.sysconf("SC_CLK_TCK")  # user nice system irq softirq


def _spawn(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, __file__, *args], stdout=subprocess.PIPE, text=True, cwd=ROOT)


def _collect(p: subprocess.Popen) -> dict:
    out, _ = p.communicate()
    if p.returncode:
        raise RuntimeError(f"benchmark part failed ({p.returncode})")
    return json.loads(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--sizes", default="100,1000,10000,100000")
    ap.add_argument("--controller", default="rct")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="controller option (repeatable), e.g. --set xy_internal_model_rad_s=1")
    ap.add_argument("--part", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--steps", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--scalar", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    options = _options(a.set)
    sets = [x for item in a.set for x in ("--set", item)]
    if a.scalar:
        print(json.dumps(scalar_part(a.steps or 20_000, options)))
        return 0
    if a.part is not None:
        print(json.dumps(part(a.part, a.steps, a.controller, options)))
        return 0
    load0, busy0, t0 = os.getloadavg(), _busy_s(), time.perf_counter()
    own0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    res: dict[str, object] = {"controller": a.controller, "rate_hz": 1000, "options": options}
    scaling = []
    for n in (int(x) for x in a.sizes.split(",")):
        steps = max(200, min(20_000, TARGET_VEHICLE_STEPS // n))
        scaling.append(_collect(_spawn(["--part", str(n), "--steps", str(steps), "--controller", a.controller, *sets])))
    res["scaling"] = scaling
    steps = TARGET_VEHICLE_STEPS // 10_000
    pair = [_spawn(["--part", "5000", "--steps", str(steps), "--controller", a.controller, *sets]) for _ in range(2)]
    w0 = time.perf_counter()
    parts = [_collect(p) for p in pair]
    wall = time.perf_counter() - w0
    res["two_processes_n10000"] = {"parts": parts, "wall_s": wall,
                                   "vehicle_steps_per_wall_s": 10_000 * steps / wall}
    res["scalar_loop"] = _collect(_spawn(["--scalar", "--steps", "20000", *sets]))
    own1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    own = (own1.ru_utime + own1.ru_stime) - (own0.ru_utime + own0.ru_stime)
    elapsed = time.perf_counter() - t0
    res["machine"] = {"cores": os.cpu_count(), "python": sys.version.split()[0],
                      "loadavg_before": [round(x, 2) for x in load0],
                      "loadavg_after": [round(x, 2) for x in os.getloadavg()], "elapsed_s": round(elapsed, 1),
                      "other_processes_cpu_s": round(_busy_s() - busy0 - own, 1), "own_cpu_s": round(own, 1)}
    if a.json:
        print(json.dumps(res, indent=1))
        return 0
    print(f"batched {a.controller} closed loop, 1 kHz, paper draws, options {options or 'none'} (process CPU time; "
          "wall in brackets)")
    print("| N | vehicle-steps/s (CPU) | vehicle-steps/s (wall) | memory per vehicle |")
    print("|---|---|---|---|")
    for s in scaling:
        print(f"| {s['n']:,} | {s['vehicle_steps_per_cpu_s']:,.0f} | {s['vehicle_steps_per_wall_s']:,.0f} | "
              f"{s['bytes_per_vehicle'] / 1024:.1f} KiB |")
    t = res["two_processes_n10000"]
    print(f"two processes x 5,000 vehicles: {t['vehicle_steps_per_wall_s']:,.0f} vehicle-steps per wall second")
    s = res["scalar_loop"]
    print(f"scalar in-process loop: {s['vehicle_steps_per_cpu_s']:,.0f} steps per CPU second")
    print(f"machine: {res['machine']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
