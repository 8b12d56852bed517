"""rctfc benchmarks: each figure is the median of several runs (never asserted in tests).

    python tools/bench.py [--repeats 5] [--json] [--quick]

- plant_step_us, plant_steps_s: one Plant.step at 1 kHz, paper scenario (sine disturbances, free flight)
- control_step_us: one control-law update (rct, pid, se3) on a paper-sine state
- closed_loop_steps_s: in-process closed loop (plant + RCT + reference, no UDP)
- lockstep_trivial_steps_s: `python -m sim` process in lockstep over UDP loopback against a trivial
  controller (constant hover command) in this process
- lockstep_rct_steps_s / rtf: `python -m sim --scenario paper` + `python -m rctfc control` (two
  processes) flying mission/paper_sine.yaml at 1 kHz; real-time factor = sim time / wall time
- peak_rss_mb: peak resident memory of this process and of the child processes
- batch: the batched RCT closed loop (tools/bench_batch.py): vehicle-steps/s for N = 100 .. 100,000,
  memory per vehicle, two processes of 5,000 vehicles, the scalar loop beside it, the machine's load
- rotorpy_batched: RotorPy's BatchedMultirotor at N = 1,000 and 10,000 (tools/bench_rotorpy_batched.py),
  run by RotorPy's own venv (--rotorpy-python, default venv-rotorpy/bin/python in the repo, or the
  RCTFC_ROTORPY_PYTHON environment variable); skipped, with the reason in the output, when absent

The parts run one after the other. About 8-10 minutes on an idle 2-core machine (--quick: about 2).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

sys.path.insert(0, str(ROOT / "tools"))

from bench_batch import _busy_s  # noqa: E402

from rctfc.control import make_controller  # noqa: E402
from rctfc.link import open_link  # noqa: E402
from rctfc.mission import load_mission  # noqa: E402
from rctfc.types import VehicleState  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402

ENV = dict(os.environ, PYTHONUNBUFFERED="1")


def median_of(fn, repeats: int) -> tuple[float, list[float]]:
    runs = [fn() for _ in range(repeats)]
    return statistics.median(runs), runs


def plant_step_us(n: int = 20_000) -> float:
    sc = load_scenario("paper")
    plant = sc.make_plant()
    c = sc.true.hover_w_rad_s ** 2 / sc.true.w2_max
    plant.command_rotors((c, c, c, c))
    step = plant.step
    t0 = time.perf_counter()
    for _ in range(n):
        step(1e-3)
    return (time.perf_counter() - t0) / n * 1e6


def control_step_us(name: str, n: int = 20_000) -> float:
    sc = load_scenario("paper")
    ctrl = make_controller(name, sc.nominal, 1000.0)
    traj = load_mission(ROOT / "mission" / "paper_sine.yaml").trajectory
    refs = [traj.sample(6.0 + 1e-3 * k) for k in range(100)]
    state = VehicleState(6.0, (0.3, 0.2, 0.1), (0.5, 0.4, -0.2), (0.999, 0.02, -0.03, 0.001), (0.05, -0.02, 0.01))
    upd = ctrl.update
    t0 = time.perf_counter()
    for k in range(n):
        upd(state, refs[k % 100])
    return (time.perf_counter() - t0) / n * 1e6


def closed_loop_steps_s(duration_s: float) -> float:
    from rctfc.closed_loop import run_closed_loop

    sc = load_scenario("paper")
    ctrl = make_controller("rct", sc.nominal, sc.control_rate_hz)
    traj = load_mission(ROOT / "mission" / "paper_sine.yaml").trajectory
    t0 = time.perf_counter()
    run_closed_loop(sc, ctrl, traj, duration_s)
    return duration_s * sc.control_rate_hz / (time.perf_counter() - t0)


def _start_sim(*args: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "sim", "--link", "udpin:127.0.0.1:0", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=ENV)
    m = re.search(r"controller-connect=(\S+)", proc.stdout.readline())
    assert m, "simulator did not start"
    return proc, m.group(1)


def lockstep_trivial_steps_s(steps: int) -> float:
    """The sim process against a constant hover command answered from this process."""
    proc, url = _start_sim("--scenario", "nominal")
    link = open_link(url, 1, 191)
    try:
        link.send(link.mav.heartbeat_encode(18, 8, 0, 0, 4))
        link.send(link.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))  # arm
        c = (0.4,) * 4 + (0.0,) * 4
        n, t0 = 0, 0.0
        offboard_at = time.monotonic() + 0.7  # time runs from the first setpoint in OFFBOARD (PX4's stream rule)
        while n < steps:
            if offboard_at is not None and time.monotonic() > offboard_at:
                link.send(link.mav.command_long_encode(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0))
                offboard_at = None
            for m in link.recv(1.0, 1e-3):  # spin like the controller process (UdpLink.recv)
                if m.id == 32:  # LOCAL_POSITION_NED
                    if m.time_boot_ms > 0:  # stepping (start-up excluded)
                        if n == 0:
                            t0 = time.perf_counter()
                        n += 1
                    link.send(link.mav.set_actuator_control_target_encode(m.time_boot_ms * 1000, 0, 1, 1, c))
        return (n - 1) / (time.perf_counter() - t0)
    finally:
        link.close()
        proc.terminate()
        proc.wait()


def lockstep_rct(duration_s: float) -> tuple[float, float]:
    """Two processes: sim (paper scenario) + rctfc control (RCT) on the paper sine. (steps/s, RTF)."""
    proc, url = _start_sim("--scenario", "paper")
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "rctfc", "control", "--arm", "--connect", url,
                            "mission/paper_sine.yaml", "--scenario", "paper", "--duration", str(duration_s),
                            "--log-dir", tmp], cwd=ROOT, check=True, capture_output=True, env=ENV)
            wall = time.perf_counter() - t0
            (folder,) = Path(tmp).iterdir()  # the flight's own folder under --log-dir
            cycles = json.loads((folder / "run.json").read_text())["summary"]["control_cycles"]
    finally:
        proc.terminate()
        proc.wait()
    # Wall time includes process start-up and the arming handshake (about 0.3-0.5 s).
    return cycles / wall, duration_s / wall


def rotorpy_batched(python: str, sizes: str, vehicle_steps: int) -> dict[str, object]:
    """tools/bench_rotorpy_batched.py under RotorPy's venv, or why it was skipped."""
    exe = Path(python) if Path(python).is_absolute() else ROOT / python
    if not exe.exists():
        return {"skipped": f"no RotorPy venv python at {python} (see tools/bench_rotorpy_batched.py)"}
    p = subprocess.run([str(exe), str(ROOT / "tools" / "bench_rotorpy_batched.py"), "--json", "--sizes", sizes,
                        "--vehicle-steps", str(vehicle_steps)], capture_output=True, text=True, cwd=ROOT)
    if p.returncode:
        last = (p.stderr.strip().splitlines() or ["no output"])[-1]
        return {"skipped": f"tools/bench_rotorpy_batched.py failed ({p.returncode}): {last}"}
    return json.loads(p.stdout)


def _k(x: float) -> str:
    return f"{x:,.0f}"


def markdown(res: dict) -> str:
    """The tables of docs/BENCHMARKS.md and the README's speed section, from one run's JSON."""
    m = res.get("run", {})
    lines = [f"Run: {m.get('started_utc', '?')} UTC, {m.get('elapsed_s', '?')} s, {res.get('machine', '')}; "
             f"load average {m.get('loadavg_before', '?')} before, {m.get('loadavg_after', '?')} after; other "
             f"processes used {m.get('other_processes_cpu_s', '?')} CPU-s of the {m.get('available_cpu_s', '?')} "
             "available during the run.", "",
             "| figure | value |", "|---|---|",
             f"| plant step (RK4, paper scenario, plain floats) | {res['plant_step_us']:.1f} us "
             f"({_k(res['plant_steps_s'])} steps/s in-process) |",
             f"| control law update: RCT / PID / SE(3) | {res['control_step_us_rct']:.1f} / "
             f"{res['control_step_us_pid']:.1f} / {res['control_step_us_se3']:.1f} us |",
             f"| in-process closed loop (plant + RCT + reference) | {_k(res['closed_loop_steps_s'])} steps/s |",
             f"| lockstep over UDP, simulator process vs a trivial controller | "
             f"{_k(res['lockstep_trivial_steps_s'])} steps/s (runs {res['lockstep_trivial_runs']}) |",
             f"| lockstep over UDP, simulator + `rctfc control` (RCT, 1 kHz, paper sine, start-up included) | "
             f"{_k(res['lockstep_rct_steps_s'])} steps/s, RTF {res['lockstep_rct_rtf']:.1f} |",
             f"| peak RSS, bench process / child processes | {res['peak_rss_mb_self']:.0f} MB / "
             f"{res['peak_rss_mb_children']:.0f} MB |"]
    b = res.get("batch")
    if b:
        two = b["two_processes_n10000"]
        lines += ["", "Batched RCT closed loop (1 kHz control and physics, paper draws, float32 state; each size "
                  "in its own fresh process):", "",
                  "| N vehicles | steps | vehicle-steps/s (process CPU) | vehicle-steps/s (wall) "
                  "| memory per vehicle |",
                  "|---|---|---|---|---|"]
        for x in b["scaling"]:
            lines.append(f"| {x['n']:,} | {x['steps']:,} | {_k(x['vehicle_steps_per_cpu_s'])} | "
                         f"{_k(x['vehicle_steps_per_wall_s'])} | {x['bytes_per_vehicle'] / 1024:.1f} KiB |")
        parts = ", ".join(_k(p["vehicle_steps_per_cpu_s"]) for p in two["parts"])
        lines += ["", f"- **2 processes x 5,000 vehicles at once (the shape of `--engine local`): "
                  f"{_k(two['vehicle_steps_per_wall_s'])} vehicle-steps per wall second** ({two['wall_s']:.1f} s; "
                  f"per process {parts} per CPU second).",
                  f"- scalar in-process loop, same plant and controller: "
                  f"{_k(b['scalar_loop']['vehicle_steps_per_cpu_s'])} steps per CPU second.",
                  f"- during the batch part: load average {b['machine']['loadavg_before']} -> "
                  f"{b['machine']['loadavg_after']}, other processes {b['machine']['other_processes_cpu_s']} "
                  f"CPU-s in {b['machine']['elapsed_s']} s."]
    rp = res.get("rotorpy_batched", {})
    if "rows" in rp:
        lines += ["", f"RotorPy {rp['rotorpy']} `BatchedMultirotor` + `BatchedSE3Control` (torch "
                  f"{rp['rows'][0]['torch']}, {rp['rows'][0]['torch_threads']} thread, rk4, 1 ms steps, "
                  "`tools/bench_rotorpy_batched.py`):", "",
                  "| N vehicles | steps | vehicle-steps/s (process CPU) | vehicle-steps/s (wall) |",
                  "|---|---|---|---|"]
        for x in rp["rows"]:
            lines.append(f"| {x['n']:,} | {x['steps']:,} | {_k(x['vehicle_steps_per_cpu_s'])} | "
                         f"{_k(x['vehicle_steps_per_wall_s'])} |")
    elif rp:
        lines += ["", f"RotorPy batched: skipped: {rp.get('skipped')}"]
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="fewer steps (a smoke run)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    ap.add_argument("--no-batch", action="store_true", help="skip the batched closed loop (tools/bench_batch.py)")
    ap.add_argument("--rotorpy-python", default=os.environ.get("RCTFC_ROTORPY_PYTHON", "venv-rotorpy/bin/python"),
                    metavar="PATH", help="python of a venv with rotorpy and torch (relative: to the repo)")
    ap.add_argument("--markdown", action="store_true", help="print the docs' tables (docs/BENCHMARKS.md, README)")
    ap.add_argument("--save", default=None, metavar="FILE", help="also write the run's JSON to FILE")
    ap.add_argument("--from-json", default=None, metavar="FILE", help="print the tables of a saved run (--save)")
    a = ap.parse_args()
    if a.from_json:
        print(markdown(json.loads(Path(a.from_json).read_text())), end="")
        return 0
    r = a.repeats
    q = a.quick
    res: dict[str, object] = {}
    load0, busy0, t0 = os.getloadavg(), _busy_s(), time.perf_counter()
    started = time.strftime("%Y-%m-%d %H:%M", time.gmtime())
    res["plant_step_us"], _ = median_of(lambda: plant_step_us(5000 if q else 20_000), r)
    res["plant_steps_s"] = 1e6 / res["plant_step_us"]
    for name in ("rct", "pid", "se3"):
        res[f"control_step_us_{name}"], _ = median_of(lambda name=name: control_step_us(name, 5000 if q else 20_000), r)
    res["closed_loop_steps_s"], _ = median_of(lambda: closed_loop_steps_s(2.0 if q else 10.0), r)
    res["lockstep_trivial_steps_s"], runs = median_of(lambda: lockstep_trivial_steps_s(3000 if q else 20_000), r)
    res["lockstep_trivial_runs"] = [round(x) for x in runs]
    rct = [lockstep_rct(5.0 if q else 30.0) for _ in range(r)]
    res["lockstep_rct_steps_s"] = statistics.median(x[0] for x in rct)
    res["lockstep_rct_rtf"] = statistics.median(x[1] for x in rct)
    res["lockstep_rct_runs"] = [round(x[0]) for x in rct]
    if not a.no_batch:  # the batched closed loop (rctfc.batch), each size in its own process
        sizes = "100,1000,10000" if q else "100,1000,10000,100000"
        out = subprocess.run([sys.executable, str(ROOT / "tools" / "bench_batch.py"), "--json", "--sizes", sizes],
                             check=True, capture_output=True, text=True, cwd=ROOT).stdout
        res["batch"] = json.loads(out)
    res["rotorpy_batched"] = rotorpy_batched(a.rotorpy_python, "1000" if q else "1000,10000",
                                             20_000 if q else 200_000)
    res["peak_rss_mb_self"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    res["peak_rss_mb_children"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    res["machine"] = f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    own = sum(resource.getrusage(w).ru_utime + resource.getrusage(w).ru_stime
              for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    elapsed = time.perf_counter() - t0
    res["run"] = {"started_utc": started, "elapsed_s": round(elapsed), "own_cpu_s": round(own, 1),
                  "loadavg_before": [round(x, 2) for x in load0],
                  "loadavg_after": [round(x, 2) for x in os.getloadavg()],
                  "available_cpu_s": round(elapsed * (os.cpu_count() or 1)),
                  "other_processes_cpu_s": round(_busy_s() - busy0 - own, 1)}
    if a.save:
        Path(a.save).write_text(json.dumps(res, indent=2) + "\n")
    if a.markdown:
        print(markdown(res), end="")
        return 0
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    for k, v in res.items():
        if k in ("batch", "rotorpy_batched"):
            continue
        print(f"{k:28s} {v:.1f}" if isinstance(v, float) else f"{k:28s} {v}")
    if "batch" in res:
        b = res["batch"]
        for s in b["scaling"]:  # type: ignore[index]
            print(f"batch N={s['n']:<7d} {s['vehicle_steps_per_cpu_s']:12,.0f} vehicle-steps/CPU-s "
                  f"{s['vehicle_steps_per_wall_s']:12,.0f} /wall-s  {s['bytes_per_vehicle'] / 1024:.1f} KiB/vehicle")
        print(f"batch 2 x 5000 processes     {b['two_processes_n10000']['vehicle_steps_per_wall_s']:,.0f} "  # type: ignore[index]
              "vehicle-steps/wall-s")
        print(f"batch scalar loop            {b['scalar_loop']['vehicle_steps_per_cpu_s']:,.0f} steps/CPU-s")  # type: ignore[index]
        print(f"batch machine                {b['machine']}")  # type: ignore[index]
    rp = res["rotorpy_batched"]
    if "skipped" in rp:  # type: ignore[operator]
        print(f"rotorpy batched: skipped: {rp['skipped']}")  # type: ignore[index]
    else:
        for row in rp["rows"]:  # type: ignore[index]
            print(f"rotorpy N={row['n']:<7d} {row['vehicle_steps_per_wall_s']:12,.0f} vehicle-steps/wall-s "
                  f"{row['vehicle_steps_per_cpu_s']:12,.0f} /CPU-s ({row['torch_threads']} torch threads)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
