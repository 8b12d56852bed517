"""Benchmark: microseconds per Trajectory.sample(t) for each shipped mission, sampled at 1 kHz over the
whole mission (as the control loop does). Usage: python tools/bench_mission.py [FILE...]"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from rctfc.mission import load_mission


def bench(path: str, repeats: int = 5) -> tuple[float, dict[str, float]]:
    traj = load_mission(path).trajectory
    n = int(traj.duration_s * 1000)
    ts = [k * 1e-3 for k in range(n)]
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for t in ts:
            traj.sample(t)
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    per_kind: dict[str, float] = {}
    for seg, start in zip(traj.segments, traj.starts_s, strict=True):
        m = max(1, int(seg.duration_s * 1000))
        local = [start + k * 1e-3 for k in range(m)]
        for _ in range(repeats):
            t0 = time.perf_counter()
            for t in local:
                traj.sample(t)
            us = (time.perf_counter() - t0) / m * 1e6
            per_kind[seg.kind] = min(per_kind.get(seg.kind, us), us)
    return best, per_kind


def main() -> None:
    files = sys.argv[1:] or sorted(str(p) for p in Path("mission").iterdir() if p.is_file())
    for f in files:
        mean, kinds = bench(f)
        detail = ", ".join(f"{k} {v:.2f}" for k, v in kinds.items())
        print(f"{f:32s} {mean:5.2f} us/sample (best of 5 passes at 1 kHz)  [{detail}]")


if __name__ == "__main__":
    main()
