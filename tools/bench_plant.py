"""Benchmark one Plant.step(dt) at 1 kHz (plain-float RK4) in the configurations the simulator uses.

    python tools/bench_plant.py [--steps N] [--repeats R]

Prints microseconds per step (median and best of R repeats) for: free flight without disturbance,
the paper scenario (sinusoidal disturbances), the gusty scenario (gusts, motor lag) and resting on
the ground. Speed is measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rctfc.vehicle import VehicleParams  # noqa: E402
from sim.plant import GroundConfig, Plant  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402


def _hover_cmd(p: VehicleParams) -> tuple[float, float, float, float]:
    c = p.hover_w_rad_s**2 / p.w2_max
    return (c * 1.01, c * 0.99, c * 1.005, c * 0.995)  # slightly uneven: a non-trivial motion


def bench(make: Callable[[], Plant], steps: int, repeats: int, dt: float = 1e-3) -> tuple[float, float]:
    results = []
    for _ in range(repeats):
        plant = make()
        step = plant.step
        t0 = time.perf_counter()
        for _ in range(steps):
            step(dt)
        results.append((time.perf_counter() - t0) / steps * 1e6)
    return statistics.median(results), min(results)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    p = VehicleParams()

    def free() -> Plant:
        pl = Plant(p, ground=GroundConfig(enabled=False))
        pl.command_rotors(_hover_cmd(p))
        return pl

    def scenario(name: str) -> Plant:
        s = load_scenario(name)
        pl = s.make_plant()
        pl.command_rotors(_hover_cmd(s.true) if not s.ground.enabled else (0.5,) * 4)  # gusty: climbs
        return pl

    def resting() -> Plant:
        pl = Plant(p)
        pl.command_rotors(None)
        return pl

    cases = [
        ("free flight, no disturbance", free),
        ("paper scenario (sine d_f, d_tau)", lambda: scenario("paper")),
        ("gusty scenario (gusts, motor lag)", lambda: scenario("gusty")),
        ("resting on the ground", resting),
    ]
    print(f"Plant.step(1 ms), {a.steps} steps x {a.repeats} repeats, Python {sys.version.split()[0]}")
    for label, make in cases:
        med, best = bench(make, a.steps, a.repeats)
        print(f"  {label:36s} {med:6.2f} us/step median  {best:6.2f} best  ({1e6 / med:,.0f} steps/s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
