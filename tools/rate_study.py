"""RCT at several control rates with the paper's g_tau and the controller's recommended g_tau
(rctfc/study/ratestudy.py), on the paper scenario.

    python tools/rate_study.py [--rates 1000,500,250] [--duration S] [--out results/ratestudy]

Writes OUT/ratestudy.json, OUT/ratestudy.md and OUT/ratestudy.png and prints the table with the wall time.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rctfc.errors import RctfcError  # noqa: E402
from rctfc.study.ratestudy import RATES_HZ, markdown, run_rate_study, write_outputs  # noqa: E402

STEM = "ratestudy"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rates", default=",".join(str(r) for r in RATES_HZ), help="control rates, Hz, comma-separated")
    p.add_argument("--duration", type=float, default=None, help="seconds per flight (default: the mission's, 30)")
    p.add_argument("-o", "--out", default="results/ratestudy",
                   help="output folder (default results/ratestudy; --out docs/results: the shipped ones)")
    p.add_argument("--processes", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--exact-state", action="store_true",
                   help=f"controller sees exact doubles, not float32 as over MAVLink (outputs {STEM}_exact.*)")
    args = p.parse_args(argv)
    try:
        rates = tuple(int(r) for r in args.rates.split(",") if r.strip())
    except ValueError:
        print(f"rate_study: error: --rates {args.rates!r}: expected integers in Hz, e.g. 1000,500,250",
              file=sys.stderr)
        return 2
    try:
        result = run_rate_study(rates=rates, duration_s=args.duration, processes=args.processes,
                                float32_state=not args.exact_state)
        paths = write_outputs(result, args.out, stem=f"{STEM}_exact" if args.exact_state else STEM)
    except RctfcError as e:
        print(f"rate_study: error: {e}", file=sys.stderr)
        return e.exit_code
    print(markdown(result))
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
