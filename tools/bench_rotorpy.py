"""Side-by-side with RotorPy's standard simulation loop, same run, same machine (issue 5).

    venv-rotorpy/bin/python tools/bench_rotorpy.py [--duration 10] [--repeats 5] [--rates 100,500]
        [--json] [--rctfc-python PATH | --no-rctfc] [--no-lockstep]

RotorPy is never a project dependency: install it in its own venv (`python -m venv venv-rotorpy &&
venv-rotorpy/bin/pip install rotorpy`) and run this script with that venv's python. The rctfc rows
are then measured by this same script re-run with --part rctfc under rctfc's interpreter, after the
RotorPy rows (sequentially, never concurrently: the machine has 2 cores).

Rows (each figure the median of --repeats runs of --duration simulated seconds; RTF = sim time / wall):
- rotorpy: `Environment(Multirotor(p), SE3Control(p), trajectory, sim_rate=R).run(t_final, terminate=False)`
  with RotorPy's default Crazyflie parameters, its default IMU, mocap, null estimator and no wind, and
  no plotting or animation. One step = one scipy solve_ivp (RK45) over 1/R, controller, sensors.
  Trajectories: a 3-D "circle" comparable to rctfc's paper sine (x = cos t - 1, y = sin t, z = sin t m,
  1 rad/s, starting at the vehicle's position) and hover.
- rctfc in-process: run_closed_loop (plant + controller + reference in one process, plain floats) on the
  paper scenario and mission/paper_sine.yaml, control rate R, physics (RK4) at R or at 1 kHz.
- rctfc lockstep: `python -m sim` + `python -m rctfc control`, two processes over UDP loopback with
  MAVLink, one exchange per control period; steps_s and rtf: wall time from the controller's launch to
  its exit, process start-up and arming included (as in tools/bench.py); steady_steps_s and steady_rtf:
  the loop alone, timed between the controller's first and last PROGRESS line (0.2 s of mission apart).
Tracking RMS (m, per axis, t >= 5 s; half the run if shorter) is reported only to show each run really flew.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from math import nan
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
Row = dict[str, object]


def metrics_from(duration_s: float) -> float:
    """Tracking metrics from t = 5 s (the paper scenario's window), or from half of a shorter run."""
    return min(5.0, duration_s / 2.0)


def _rms_from(t, err, t_from_s: float) -> list[float]:
    """Per-axis RMS of err (N, 3) over t >= t_from_s."""
    import numpy as np

    sel = np.asarray(t) >= t_from_s - 1e-9
    return [round(float(x), 4) for x in np.sqrt(np.mean(np.asarray(err)[sel] ** 2, axis=0))]


def _summarise(row: Row, runs: list[tuple[float, float, float]]) -> Row:
    """runs: (steps, sim_s, wall_s) per repeat -> medians of steps/s and RTF."""
    row["steps_s"] = round(statistics.median(s / w for s, _, w in runs), 1)
    row["rtf"] = round(statistics.median(t / w for _, t, w in runs), 2)
    row["runs_steps_s"] = [round(s / w) for s, _, w in runs]
    return row


# ------------------------------------------------------------------------------------------ RotorPy
def rotorpy_rows(rates: list[int], duration_s: float, repeats: int) -> list[Row]:
    import numpy as np
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.simulate import ExitStatus
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.trajectories.hover_traj import HoverTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    def trajectory(name: str):
        if name == "hover":
            return HoverTraj()
        # x = -1 + cos t, y = sin t, z = sin t (m, RotorPy's z-up world): 1 m, 1 rad/s on each axis.
        return ThreeDCircularTraj(center=np.array([-1.0, 0.0, 0.0]), radius=np.ones(3),
                                  freq=np.full(3, 1.0 / (2.0 * np.pi)))

    rows: list[Row] = []
    for rate in rates:
        for traj_name in ("circle", "hover"):
            runs, rms, completed = [], None, True
            for _ in range(repeats):
                env = Environment(vehicle=Multirotor(quad_params), controller=SE3Control(quad_params),
                                  trajectory=trajectory(traj_name), sim_rate=rate)
                t0 = time.perf_counter()
                res = env.run(t_final=duration_s, terminate=False, plot=False, animate_bool=False)
                wall = time.perf_counter() - t0
                t = res["time"]
                completed = completed and res["exit"] == ExitStatus.TIMEOUT
                runs.append((len(t) - 1, float(t[-1]), wall))
                rms = _rms_from(t, res["state"]["x"] - res["flat"]["x"], metrics_from(duration_s))
            rows.append(_summarise({
                "loop": "rotorpy Environment.run", "rate_hz": rate, "physics": f"solve_ivp RK45 per {rate} Hz step",
                "controller": "rotorpy SE3Control", "vehicle": "crazyflie (rotorpy default)",
                "trajectory": traj_name, "completed": completed, "rms_m": rms,
            }, runs))
    return rows


# ------------------------------------------------------------------------------------------ rctfc
def rctfc_inprocess_rows(rates: list[int], duration_s: float, repeats: int) -> list[Row]:
    from dataclasses import replace

    from rctfc.closed_loop import run_closed_loop
    from rctfc.control import make_controller
    from rctfc.mission import load_mission
    from sim.scenario import load_scenario

    base = load_scenario("paper")
    traj = load_mission(ROOT / "mission" / "paper_sine.yaml").trajectory
    rows: list[Row] = []
    for rate in rates:
        for phys in sorted({rate, 1000}):
            if phys % rate:
                continue
            sc = replace(base, control_rate_hz=rate, physics_rate_hz=phys)
            for name in ("rct", "se3"):
                runs, res = [], None
                for _ in range(repeats):
                    ctrl = make_controller(name, sc.nominal, rate)  # RCT: paper gains, stability-checked at rate
                    t0 = time.perf_counter()
                    res = run_closed_loop(sc, ctrl, traj, duration_s, t_from_s=metrics_from(duration_s))
                    wall = time.perf_counter() - t0
                    runs.append((len(res.t), len(res.t) / rate, wall))
                rows.append(_summarise({
                    "loop": "rctfc in-process run_closed_loop", "rate_hz": rate, "physics": f"RK4 at {phys} Hz",
                    "controller": f"rctfc {name}", "vehicle": "paper quad (2 kg), paper scenario",
                    "trajectory": "paper sine", "completed": res.crashed is None,
                    "rms_m": [round(x, 4) for x in res.rms_m],
                }, runs))
    return rows


def _scenario_file(tmp: Path, rate: int) -> Path:
    """The paper scenario with control (and physics) rate `rate` Hz, as a file for both processes."""
    import yaml

    data = yaml.safe_load((ROOT / "sim" / "scenarios" / "paper.yaml").read_text())
    data["control_rate_hz"] = rate
    data["physics_rate_hz"] = 1000 if 1000 % rate == 0 else rate
    path = tmp / f"paper_{rate}hz.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _lockstep_once(scenario: Path, controller: str, duration_s: float, tmp: Path) -> dict[str, object]:
    """One two-process flight. wall_s: controller process start to exit (start-up and arming included);
    steady_*: from the controller's PROGRESS lines (every 0.2 s of mission time), first to last."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    py = sys.executable
    sim = subprocess.Popen([py, "-m", "sim", "--link", "udpin:127.0.0.1:0", "--scenario", str(scenario)],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
    try:
        m = re.search(r"controller-connect=(\S+)", sim.stdout.readline())
        if not m:
            raise RuntimeError("simulator did not print its controller-connect URL")
        log = Path(tempfile.mkdtemp(dir=tmp))
        marks: list[tuple[float, float]] = []  # (wall s, mission s)
        with open(log / "stderr.txt", "w") as err:
            t0 = time.perf_counter()
            ctl = subprocess.Popen([py, "-m", "rctfc", "control", "--arm", "--connect", m.group(1),
                                    "mission/paper_sine.yaml", "--scenario", str(scenario), "--controller", controller,
                                    "--duration", str(duration_s), "--log-dir", str(log), "--progress",
                                    "--metrics-from", str(metrics_from(duration_s))],
                                   cwd=ROOT, stdout=subprocess.PIPE, stderr=err, text=True, env=env)
            for line in ctl.stdout:
                if line.startswith("PROGRESS "):
                    marks.append((time.perf_counter(), float(line.split()[1])))
            rc = ctl.wait()
            wall = time.perf_counter() - t0
        if rc != 0:
            raise RuntimeError(f"rctfc control exited {rc}: {(log / 'stderr.txt').read_text()[-500:]}")
        (folder,) = [p for p in log.iterdir() if p.is_dir()]  # the flight's own folder under --log-dir
        summary = json.loads((folder / "run.json").read_text())["summary"]
    finally:
        sim.terminate()
        sim.wait()
    rms = (summary.get("tracking") or {}).get("rms_m") or {}
    (w_a, t_a), (w_b, t_b) = marks[0], marks[-1]
    return {
        "steps": summary["control_cycles"], "sim_s": float(summary["flown_s"]), "wall_s": wall,
        "steady_sim_s": t_b - t_a, "steady_wall_s": w_b - w_a,
        "rms_m": [round(rms.get(a, nan), 4) for a in "xyz"],
        "flew": summary.get("outcome") == "flown" and summary.get("crash") is None,
    }


def rctfc_lockstep_rows(rates: list[int], duration_s: float, repeats: int) -> list[Row]:
    rows: list[Row] = []
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        for rate in rates:
            scenario = _scenario_file(tmp, rate)
            for name in ("rct", "se3"):
                out = [_lockstep_once(scenario, name, duration_s, tmp) for _ in range(repeats)]
                rtf = [o["steady_sim_s"] / o["steady_wall_s"] for o in out]  # type: ignore[operator]
                row: Row = {
                    "loop": "rctfc lockstep sim + control (UDP, MAVLink)", "rate_hz": rate,
                    "physics": f"RK4 at {1000 if 1000 % rate == 0 else rate} Hz", "controller": f"rctfc {name}",
                    "vehicle": "paper quad (2 kg), paper scenario", "trajectory": "paper sine",
                    "completed": all(o["flew"] for o in out), "rms_m": out[-1]["rms_m"],
                    "steady_steps_s": round(statistics.median(rtf) * rate, 1),
                    "steady_rtf": round(statistics.median(rtf), 2),
                }
                rows.append(_summarise(row, [(o["steps"], o["sim_s"], o["wall_s"]) for o in out]))  # type: ignore[misc]
    return rows


# ------------------------------------------------------------------------------------------ main
def machine() -> dict[str, object]:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": model, "nproc": os.cpu_count(), "arch": platform.machine(), "python": platform.python_version()}


def table(rows: list[Row]) -> str:
    head = ("loop", "rate_hz", "physics", "controller", "trajectory", "steps_s", "rtf", "steady_steps_s",
            "steady_rtf", "rms_m")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join(str(r.get(k, "")) for k in head) + " |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rates", default="100,500", help="control rates in Hz, comma-separated")
    ap.add_argument("--part", choices=("all", "rotorpy", "rctfc"), default="all")
    ap.add_argument("--rctfc-python", default=shutil.which("python") or "python",
                    help="interpreter with rctfc installed (default: the python on PATH)")
    ap.add_argument("--no-rctfc", action="store_true", help="RotorPy rows only")
    ap.add_argument("--no-lockstep", action="store_true", help="skip the two-process lockstep rows")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    a = ap.parse_args()
    try:
        rates = [int(x) for x in a.rates.split(",")]
    except ValueError:
        ap.error(f"--rates {a.rates!r}: allowed: positive integers separated by commas, e.g. 100,500")
    if a.duration <= 0 or a.repeats < 1 or any(r <= 0 for r in rates):
        ap.error("--duration must be > 0 s, --repeats >= 1, --rates > 0 Hz")

    res: dict[str, object] = {"machine": machine(), "duration_s": a.duration, "repeats": a.repeats, "rows": []}
    rows: list[Row] = res["rows"]  # type: ignore[assignment]
    if a.part in ("all", "rotorpy"):
        try:
            import rotorpy
        except ImportError:
            sys.exit(f"bench_rotorpy: rotorpy is not importable by {sys.executable} (run this script with the "
                     "RotorPy venv's python, e.g. venv-rotorpy/bin/python, or use --part rctfc)")
        res["rotorpy_version"] = getattr(rotorpy, "__version__", None) or _dist_version("rotorpy")
        rows += rotorpy_rows(rates, a.duration, a.repeats)
    if a.part == "rctfc":
        sys.path.insert(0, str(ROOT))
        rows += rctfc_inprocess_rows(rates, a.duration, a.repeats)
        if not a.no_lockstep:
            rows += rctfc_lockstep_rows(rates, a.duration, a.repeats)
    elif a.part == "all" and not a.no_rctfc:
        cmd = [a.rctfc_python, str(Path(__file__).resolve()), "--part", "rctfc", "--json", "--duration",
               str(a.duration), "--repeats", str(a.repeats), "--rates", a.rates] + (["--no-lockstep"] * a.no_lockstep)
        if not Path(a.rctfc_python).is_file():
            sys.exit(f"bench_rotorpy: --rctfc-python {a.rctfc_python}: no such interpreter (or use --no-rctfc)")
        out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if out.returncode != 0:
            tail = out.stderr.strip().splitlines()[-1:] or ["no output"]
            sys.exit(f"bench_rotorpy: the rctfc part under {a.rctfc_python} failed ({out.returncode}): {tail[0]}")
        sub = json.loads(out.stdout)
        rows += sub["rows"]
        res["rctfc_python"] = sub["machine"]["python"]
    if a.json:
        print(json.dumps(res, indent=2))
    else:
        m = res["machine"]
        print(f"{m['cpu']}, {m['nproc']} cores, Python {m['python']}; {a.duration:g} s sim, median of {a.repeats}")
        print(table(rows))
    return 0


def _dist_version(name: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return None


if __name__ == "__main__":
    raise SystemExit(main())
