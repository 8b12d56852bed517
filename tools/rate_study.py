"""The rate study, as a sweep: sweeps/ratestudy.yaml through `rctfc sweep` (batched closed loop).

    python tools/rate_study.py [--rates 1000,500,250] [--duration S] [--out results/ratestudy]
                               [--engine local|dask] [--workers P] [--exact-state]

The same as `rctfc sweep sweeps/ratestudy.yaml --duration S --out DIR` with the control rates or the
float32 state replaced when asked. OUT gets runs.csv (one row per rate and variant: RMS / max per axis,
saturation, chatter, failure and reason), summary.json, summary.md and ratestudy.md (a copy).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rctfc.errors import RctfcError  # noqa: E402
from rctfc.sweep.engine import run_sweep  # noqa: E402
from rctfc.sweep.spec import parse_spec  # noqa: E402

SPEC = ROOT / "sweeps" / "ratestudy.yaml"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rates", default=None, help="control rates, Hz, comma-separated (default 1000,500,250)")
    p.add_argument("--duration", type=float, default=None, help="seconds per flight (default 30)")
    p.add_argument("-o", "--out", default="results/ratestudy", help="output folder (default results/ratestudy)")
    p.add_argument("--engine", default="local", choices=("local", "dask"))
    p.add_argument("--workers", "--processes", dest="workers", type=int, default=None,
                   help="worker processes (default: all cores)")
    p.add_argument("--exact-state", action="store_true", help="controller sees exact doubles, not float32")
    args = p.parse_args(argv)
    doc = yaml.safe_load(SPEC.read_text())
    if args.rates:
        try:
            doc["control_rate_hz"] = [int(r) for r in args.rates.split(",") if r.strip()]
        except ValueError:
            print(f"rate_study: error: --rates {args.rates!r}: expected integers in Hz, e.g. 1000,500,250",
                  file=sys.stderr)
            return 2
    if args.exact_state:
        doc["float32_state"] = False
    text = yaml.safe_dump(doc, sort_keys=False)
    out = Path(args.out)
    try:
        spec = parse_spec(text, str(SPEC.relative_to(ROOT)), SPEC.parent).with_overrides(duration_s=args.duration)
        run_sweep(spec, out, text, engine=args.engine, workers=args.workers)
    except RctfcError as e:
        print(f"rate_study: error: {e}", file=sys.stderr)
        return e.exit_code
    table = (out / "summary.md").read_text()
    (out / "ratestudy.md").write_text(table)
    print(table, end="")
    print(f"{out}/runs.csv, summary.json, summary.md, ratestudy.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
