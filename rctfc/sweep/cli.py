"""`rctfc sweep SPEC.yaml`, `rctfc sweep check SPEC.yaml`, `rctfc sweep status OUT`, `rctfc sweep replay OUT RUN`.

    rctfc sweep sweeps/paper_mc.yaml --n 200 --engine dask --out results/mc
    rctfc sweep check sweeps/paper_mc.yaml
    rctfc sweep replay results/mc 17 --controller pid
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path

from rctfc.errors import EXIT_INTERRUPTED, EXIT_OK, InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("target", metavar="SPEC.yaml | check | status | replay",
                   help="a sweep spec to run; 'check SPEC' validates it; 'status OUT' summarizes the finished "
                   "chunks of a running or stopped sweep; 'replay OUT RUN' flies one run again")
    p.add_argument("rest", nargs="*", metavar="ARG", help="check: SPEC; status: OUT; replay: OUT RUN")
    p.add_argument("--n", type=int, default=None, metavar="N", help="runs per cell (overrides the spec's n)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="seconds flown per run")
    p.add_argument("--seed", type=int, default=None, metavar="K", help="seed of the draws")
    p.add_argument("--chunk", type=int, default=None, metavar="RUNS", help="runs per task (batch size)")
    p.add_argument("--engine", default="local", choices=("local", "dask"),
                   help="local: process pool on this machine (default); dask: dask.distributed")
    p.add_argument("--address", default=None, metavar="URL",
                   help="with --engine dask: a running scheduler (default: start a LocalCluster here)")
    p.add_argument("--workers", type=int, default=None, metavar="K", help="worker processes (default: cores)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default sweeps-out/NAME); an interrupted sweep resumes in it")
    p.add_argument("--no-color", action="store_true", help="plain progress lines (also NO_COLOR or no TTY)")
    p.add_argument("--cell", type=int, default=None, help="replay: the cell of the run (default 0)")
    p.add_argument("--controller", default=None, metavar="LABEL",
                   help="replay: the first cell flown by this controller label")


def run(args: argparse.Namespace) -> int:
    from rctfc.sweep.spec import load_spec

    if args.target == "check":
        if len(args.rest) != 1:
            raise InputError("sweep check: expected one SPEC.yaml")
        spec = _overrides(load_spec(args.rest[0]), args)
        from rctfc.sweep.runs import cells, check_plan

        check_plan(spec)

        nc = len(cells(spec))
        print(f"{args.rest[0]}: OK: {spec.name}: {nc} cell(s) x {spec.n} runs = {nc * spec.n} flights of "
              f"{spec.duration_s:g} s, chunks of {spec.chunk}")
        return EXIT_OK
    if args.target == "status":
        if len(args.rest) != 1:
            raise InputError("sweep status: expected OUT")
        from rctfc.sweep.engine import status

        out = Path(args.rest[0])
        summary = status(out)
        print((out / "summary_partial.md").read_text(), end="")
        print(f"sweep {summary['name']}: {summary['chunks_finished']} of {summary['chunks']} chunks finished; "
              f"{out}/summary_partial.json, summary_partial.md")
        return EXIT_OK
    if args.target == "replay":
        if len(args.rest) != 2:
            raise InputError("sweep replay: expected OUT RUN")
        from rctfc.sweep.replay import replay

        try:
            run_i = int(args.rest[1])
        except ValueError:
            raise InputError(f"sweep replay: RUN must be an integer, got {args.rest[1]!r}") from None
        return replay(Path(args.rest[0]), run_i, args.cell, args.controller)
    if args.rest:
        raise InputError(f"sweep: unexpected arguments {' '.join(args.rest)} (usage: rctfc sweep SPEC.yaml)")
    spec_path = Path(args.target)
    spec = _overrides(load_spec(spec_path), args)
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers: {args.workers} out of range (allowed: >= 1)")
    out = Path(args.out) if args.out else Path("sweeps-out") / spec.name
    from rctfc.sweep.engine import chunks_finished, run_sweep

    plain = args.no_color or bool(os.environ.get("NO_COLOR")) or not sys.stderr.isatty()
    stop = _Stop()
    stop.install()
    try:
        with _Progress(plain, spec.name) as prog:
            summary = run_sweep(spec, out, spec_path.read_text(encoding="utf-8"), engine=args.engine,
                                workers=args.workers, address=args.address, progress=prog.update)
    except KeyboardInterrupt:
        done, total = chunks_finished(spec, out) if (out / "plan.json").exists() else (0, 0)
        print(f"rctfc sweep: {stop.name}: stopped; {done} of {total} chunks finished in {out}; "
              "the same command resumes", file=sys.stderr)
        return stop.exit_code
    finally:
        stop.uninstall()
    print((out / "summary.md").read_text(), end="")
    fails = sum(c["failures"] for c in summary["cells"])
    print(f"sweep {spec.name}: {sum(c['runs'] for c in summary['cells'])} runs, {fails} failed; "
          f"{out}/runs.csv, summary.json, summary.md" + (", cdf.png" if (out / "cdf.png").exists() else ""))
    return EXIT_OK


def _overrides(spec, args: argparse.Namespace):  # noqa: ANN001, ANN202
    return spec.with_overrides(n=args.n, duration_s=args.duration, seed=args.seed, chunk=args.chunk)


class _Stop:
    """The first SIGINT, SIGTERM or SIGHUP raises KeyboardInterrupt (the engine then stops its workers and
    keeps the finished chunks); later ones are ignored so that the stop is not cut short."""

    def __init__(self) -> None:
        self.signum: int = signal.SIGINT
        self._fired = False
        self._old: dict = {}

    @property
    def name(self) -> str:
        return "interrupted" if self.signum == signal.SIGINT else signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        return EXIT_INTERRUPTED if self.signum == signal.SIGINT else 128 + self.signum

    def install(self) -> None:
        for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            self._old[s] = signal.signal(s, self._on_signal)

    def uninstall(self) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)

    def _on_signal(self, signum: int, frame: object) -> None:
        if not self._fired:
            self._fired = True
            self.signum = signum
            raise KeyboardInterrupt


class _Progress:
    """A rich progress bar with ETA, or plain lines (no TTY / --no-color): update(done, total, step)."""

    def __init__(self, plain: bool, name: str) -> None:
        self.plain, self.name = plain, name
        self._bar = None
        self._last = 0.0

    def __enter__(self) -> _Progress:
        if not self.plain:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn, TimeRemainingColumn

            self._bar = Progress("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
                                 "runs", TimeElapsedColumn(), "ETA", TimeRemainingColumn(), transient=False)
            self._bar.__enter__()
            self._task = self._bar.add_task(f"sweep {self.name}", total=None)
        self._t0 = time.monotonic()
        return self

    def update(self, done: int, total: int, step: int) -> None:
        if self._bar is not None:
            self._bar.update(self._task, completed=done, total=total)
            return
        now = time.monotonic()
        if step == 0:
            self._done0 = done
            print(f"sweep {self.name}: {done}/{total} runs done", file=sys.stderr, flush=True)
            return
        if now - self._last < 2.0 and done < total:
            return
        self._last = now
        rate = (done - self._done0) / max(now - self._t0, 1e-9)
        eta = (total - done) / rate if rate > 0 else float("inf")
        print(f"sweep {self.name}: {done}/{total} runs, ETA {eta:.0f} s", file=sys.stderr, flush=True)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.__exit__(None, None, None)
