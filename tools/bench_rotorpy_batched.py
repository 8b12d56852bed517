"""RotorPy's batched simulator (torch), vehicle-steps per second: run with RotorPy's own venv.

    venv-rotorpy/bin/python tools/bench_rotorpy_batched.py [--sizes 1000,10000] [--vehicle-steps 200000] [--json]

RotorPy is never a project dependency (`python -m venv venv-rotorpy && venv-rotorpy/bin/pip install
rotorpy torch`). Each size flies N Crazyflies (RotorPy's `crazyflie_params`, its default aerodynamics)
holding a hover point under `BatchedSE3Control`, stepped by `BatchedMultirotor.step` with the fixed-step
"rk4" integrator (its faster option; the default "dopri5" is adaptive) at 1 kHz: per step one
controller update and one vehicle step, the core of `rotorpy.simulate.simulate_batch` without its
sensors, safety checks and history. Torch runs one thread by default (--threads), one core as each
rctfc process: its OpenMP pool of 2 threads slowed 10-30x here whenever another process held a core.
The tracking error at the end is printed only to show that the vehicles really flew.
"""

from __future__ import annotations

import argparse
import json
import time


def measure(n: int, steps: int, threads: int) -> dict:
    import numpy as np
    import torch

    if threads:
        torch.set_num_threads(threads)
    from rotorpy.controllers.quadrotor_control import BatchedSE3Control
    from rotorpy.trajectories.hover_traj import BatchedHoverTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import BatchedMultirotor, BatchedMultirotorParams

    dev = torch.device("cpu")
    params = BatchedMultirotorParams([quad_params] * n, n, dev)
    hover_w = float((quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"])) ** 0.5)
    state = {"x": torch.zeros(n, 3, dtype=torch.double), "v": torch.zeros(n, 3, dtype=torch.double),
             "q": torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=torch.double).repeat(n, 1),  # RotorPy: [x, y, z, w]
             "w": torch.zeros(n, 3, dtype=torch.double), "wind": torch.zeros(n, 3, dtype=torch.double),
             "rotor_speeds": torch.full((n, 4), hover_w, dtype=torch.double)}
    state["x"][:, 2] = 0.1  # 0.1 m off the hover point (RotorPy: z up)
    vehicle = BatchedMultirotor(params, n, state, dev, integrator="rk4")
    ctrl = BatchedSE3Control(params, n, dev)
    flat = BatchedHoverTraj(n).flat_outputs
    dt = 1e-3
    idxs = np.arange(n)  # the running-vehicle index array, as simulate_batch passes it
    c0, w0 = time.process_time(), time.perf_counter()
    for k in range(steps):
        control = ctrl.update(k * dt, state, flat, idxs=idxs)
        state = vehicle.step(state, control, dt, idxs)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    err = float(torch.linalg.norm(state["x"], dim=1).max())
    return {"n": n, "steps": steps, "cpu_s": cpu, "wall_s": wall, "vehicle_steps_per_wall_s": n * steps / wall,
            "vehicle_steps_per_cpu_s": n * steps / cpu, "max_position_error_m": err,
            "torch": torch.__version__, "torch_threads": torch.get_num_threads()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000")
    ap.add_argument("--vehicle-steps", type=int, default=200_000,
                    help="vehicle-steps per size (steps = this / N, at least 10): about 40-60 s each here")
    ap.add_argument("--threads", type=int, default=1,
                    help="torch threads (default 1, one core as each rctfc process; 0: torch's default)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    from importlib.metadata import version

    import rotorpy  # noqa: F401  (fail early, with ImportError, outside RotorPy's venv)

    rows = [measure(int(n), max(10, a.vehicle_steps // int(n)), a.threads) for n in a.sizes.split(",")]
    res = {"rotorpy": version("rotorpy"), "rows": rows}
    if a.json:
        print(json.dumps(res, indent=1))
        return 0
    for r in rows:
        print(f"RotorPy BatchedMultirotor N = {r['n']:,}: {r['vehicle_steps_per_wall_s']:,.0f} vehicle-steps/s "
              f"(wall), {r['vehicle_steps_per_cpu_s']:,.0f} per CPU s, {r['torch_threads']} torch threads, "
              f"max |error| {r['max_position_error_m']:.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
