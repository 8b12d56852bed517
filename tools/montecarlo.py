"""The paper Monte Carlo, as a sweep: sweeps/paper_mc.yaml through `rctfc sweep` (batched closed loop).

    python tools/montecarlo.py [-n 50] [--seed 0] [--duration S] [--out results/montecarlo]
                               [--controllers rct,rct_off,pid,se3] [--engine local|dask] [--workers P]
                               [--scenario paper] [--onset ramp|step] [--exact-state] [--stem montecarlo]

The same as `rctfc sweep sweeps/paper_mc.yaml --n N --duration S --seed K --engine E --out DIR` with the
spec's controllers, scenario, onset or float32 state replaced when asked. OUT gets the sweep's runs.csv,
summary.json, summary.md, cdf.png (rctfc/sweep/engine.py) and STEM.md, a copy of the summary table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rctfc.errors import InputError, RctfcError  # noqa: E402
from rctfc.sweep.engine import run_sweep  # noqa: E402
from rctfc.sweep.spec import parse_spec  # noqa: E402

SPEC = ROOT / "sweeps" / "paper_mc.yaml"


def spec_text(controllers: str | None, scenario: str | None, onset: str | None, exact: bool) -> str:
    """paper_mc.yaml with the asked replacements (the text the output folder records)."""
    doc = yaml.safe_load(SPEC.read_text())
    if controllers:
        want = [c.strip() for c in controllers.split(",") if c.strip()]
        known = {c["label"]: c for c in doc["controllers"]}
        bad = [c for c in want if c not in known]
        if bad:
            raise InputError(f"--controllers: {bad[0]!r} unknown (allowed: {', '.join(known)})")
        doc["controllers"] = [known[c] for c in want]
    if scenario:
        doc["scenario"] = scenario
    if onset:
        doc["vary"]["disturbance"]["onset"] = onset
    if exact:
        doc["float32_state"] = False
    return yaml.safe_dump(doc, sort_keys=False)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-n", "--n", type=int, default=None, help="random plants (runs per controller), default 50")
    p.add_argument("--seed", type=int, default=None, help="seed of the draws (default 0)")
    p.add_argument("--duration", type=float, default=None, help="seconds per flight (default 30)")
    p.add_argument("-o", "--out", default="results/montecarlo", help="output folder (default results/montecarlo)")
    p.add_argument("--controllers", default=None, help="comma-separated labels of the spec (rct,rct_off,pid,se3)")
    p.add_argument("--engine", default="local", choices=("local", "dask"))
    p.add_argument("--workers", "--processes", dest="workers", type=int, default=None,
                   help="worker processes (default: all cores)")
    p.add_argument("--exact-state", action="store_true", help="controller sees exact doubles, not float32")
    p.add_argument("--scenario", default=None, help="base scenario (default paper; e.g. paper_mocap)")
    p.add_argument("--onset", choices=("ramp", "step"), default=None, help="disturbance onset (default ramp)")
    p.add_argument("--stem", default="montecarlo", help="name of the table copy STEM.md (default montecarlo)")
    args = p.parse_args(argv)
    try:
        text = spec_text(args.controllers, args.scenario, args.onset, args.exact_state)
        spec = parse_spec(text, str(SPEC.relative_to(ROOT)), SPEC.parent)
        spec = spec.with_overrides(n=args.n, duration_s=args.duration, seed=args.seed)
        out = Path(args.out)
        run_sweep(spec, out, text, engine=args.engine, workers=args.workers)
    except RctfcError as e:
        print(f"montecarlo: error: {e}", file=sys.stderr)
        return e.exit_code
    table = (out / "summary.md").read_text()
    (out / f"{args.stem}.md").write_text(table)
    print(table, end="")
    print(f"{out}/runs.csv, summary.json, summary.md, {args.stem}.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
