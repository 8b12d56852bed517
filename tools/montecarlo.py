"""Monte Carlo study of the paper scenario (rctfc/study/montecarlo.py): N random plants per controller.

    python tools/montecarlo.py [-n 50] [--seed 0] [--duration S] [--out results/montecarlo]
                                              [--controllers rct,rct_off,pid,se3] [--processes P]
                                              [--scenario paper] [--onset ramp|step] [--stem NAME]

Writes OUT/montecarlo.json (every run), OUT/montecarlo.md (the table) and OUT/montecarlo_hist.png, and
prints the table with the wall time (speed is measured here, never asserted in tests).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rctfc.errors import RctfcError  # noqa: E402
from rctfc.study.montecarlo import DEFAULT_CONTROLLERS, markdown, run_monte_carlo, write_outputs  # noqa: E402

STEM = "montecarlo"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-n", type=int, default=50, help="random plants (runs per controller), default 50")
    p.add_argument("--seed", type=int, default=0, help="study seed (draws depend only on seed and run index)")
    p.add_argument("--duration", type=float, default=None, help="seconds per flight (default: the mission's, 30)")
    p.add_argument("-o", "--out", default="results/montecarlo",
                   help="output folder (default results/montecarlo; --out docs/results: the shipped ones)")
    p.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS),
                   help=f"comma-separated, from {', '.join(DEFAULT_CONTROLLERS)}")
    p.add_argument("--processes", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--exact-state", action="store_true",
                   help=f"controller sees exact doubles, not float32 as over MAVLink (outputs {STEM}_exact.*)")
    p.add_argument("--scenario", default="paper", help="base scenario (default paper; e.g. paper_mocap)")
    p.add_argument("--onset", choices=("ramp", "step"), default="ramp",
                   help="disturbance onset: ramped in over 2 s (default) or steps at t = 0")
    p.add_argument("--stem", default=None, help=f"output file stem (default {STEM}[_exact])")
    args = p.parse_args(argv)
    try:
        result = run_monte_carlo(n=args.n, seed=args.seed, duration_s=args.duration, processes=args.processes,
                                 float32_state=not args.exact_state, scenario=args.scenario, onset=args.onset,
                                 controllers=tuple(c.strip() for c in args.controllers.split(",") if c.strip()))
        stem = args.stem or (f"{STEM}_exact" if args.exact_state else STEM)
        paths = write_outputs(result, args.out, stem=stem)
    except RctfcError as e:
        print(f"montecarlo: error: {e}", file=sys.stderr)
        return e.exit_code
    print(markdown(result))
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
