"""Benchmark one controller update() (plain floats) on states recorded from a paper-scenario flight.

    python tools/bench_control.py [--controllers rct,pid,se3] [--repeats R] [--seconds S]

First flies the paper scenario in-process with RCT for S seconds (default 10) to record realistic
(state, reference) pairs, then times each controller's update() over them. Prints microseconds per
update (median and best of R repeats), for RCT in its default configuration, RCT off, and the RCT
options that add work. Also times the whole in-process closed loop (plant + controller) per step.
Speed is measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rctfc.closed_loop import SineReference, run_closed_loop  # noqa: E402
from rctfc.control import make_controller  # noqa: E402
from rctfc.control.rct_config import PAPER_EQ16_OPTIONS  # noqa: E402
from rctfc.errors import RctfcError  # noqa: E402
from rctfc.types import RefSample, VehicleState  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402


def record(seconds: float) -> list[tuple[VehicleState, RefSample]]:
    sc = load_scenario("paper")
    traj = SineReference()
    res = run_closed_loop(sc, make_controller("rct", sc.nominal, sc.control_rate_hz), traj, seconds)
    pairs = []
    for i, t in enumerate(res.t):
        s = VehicleState(
            float(t), tuple(res.pos[i].tolist()), tuple(res.vel[i].tolist()), tuple(res.quat[i].tolist()),
            tuple(res.omega[i].tolist()),
        )
        pairs.append((s, traj.sample(float(t))))
    return pairs


def bench(name: str, options: dict, pairs: list, repeats: int) -> tuple[float, float]:
    sc = load_scenario("paper")
    results = []
    for _ in range(repeats):
        c = make_controller(name, sc.nominal, sc.control_rate_hz, **options)
        upd = c.update
        t0 = time.perf_counter()
        for s, r in pairs:
            upd(s, r)
        results.append((time.perf_counter() - t0) / len(pairs) * 1e6)
    return statistics.median(results), min(results)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="rct,pid,se3")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    pairs = record(a.seconds)
    cases: list[tuple[str, str, dict]] = []
    for name in a.controllers.split(","):
        if name == "rct":
            cases += [
                ("rct", "rct (defaults)", {}),
                ("rct", "rct, no room schedule", {"room_schedule_rad_s": 0.0}),
                ("rct", "rct, type-2 x/y (xy_phi)", {"xy_phi": "type2"}),
                ("rct", "rct, x/y internal model (R9)", {"xy_internal_model_rad_s": 1.0, "xy_soft_start": True}),
                ("rct", "rct, RCT off", {"rct_enabled": False}),
                ("rct", "rct, paper eq-16 options", dict(PAPER_EQ16_OPTIONS)),
                ("rct", "rct, all feed-forwards", {"acc_ff": True, "gyro_ff": True, "ref_rate": "feedforward"}),
            ]
        else:
            cases.append((name, name, {}))
    print(f"controller update() on {len(pairs)} recorded paper-scenario states, {a.repeats} repeats")
    for name, label, opts in cases:
        try:
            med, best = bench(name, opts, pairs, a.repeats)
        except RctfcError as e:
            print(f"  {label:28s} unavailable: {e}")
            continue
        print(f"  {label:28s} {med:6.1f} us median, {best:6.1f} us best")
    sc = load_scenario("paper")
    res = run_closed_loop(sc, make_controller("rct", sc.nominal, sc.control_rate_hz), SineReference(), a.seconds)
    print(f"  in-process closed loop (plant RK4 + rct + recording): {res.wall_s / len(res.t) * 1e6:.1f} us/step")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
