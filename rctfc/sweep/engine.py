"""Running a sweep's chunks: one code path, two engines, resumable output folder.

- `local`: a process pool over the cores (fork), chunks handed out one at a time;
- `dask`: dask.distributed (the [cluster] extra). Without --address it starts a LocalCluster of real
  worker processes on this machine; with --address it submits to a running scheduler (the workers
  need rctfc installed). Each chunk is one task, `rctfc.sweep.runs.run_chunk`, in both engines, and a
  run's result depends only on the spec and its index: identical across engines for a seed.

The folder: spec.yaml (a copy), plan.json (what defines the sweep, with overrides), chunks/*.csv (each
finished chunk, written atomically), then runs.csv, summary.json, summary.md and cdf.png. A sweep
interrupted (Ctrl-C, SIGTERM, a lost worker) resumes from its finished chunks when started again with the
same spec and overrides into the same folder, with the same code (code_sha256: the rctfc and sim sources);
a folder holding another sweep, or chunks flown by other code, is refused.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rctfc.errors import InputError
from rctfc.sweep import report
from rctfc.sweep.runs import cells, check_plan, columns, plan_chunks, run_chunk
from rctfc.sweep.spec import SweepSpec

ENGINES = ("local", "dask")


def code_sha256() -> str:
    """SHA-256 over the Python sources of the packages a run's result depends on (rctfc, sim): chunks
    flown by other code are not resumed into, since a folder's rows must come from one version."""
    import hashlib

    root = Path(__file__).resolve().parents[2]
    h = hashlib.sha256()
    for pkg in ("rctfc", "sim"):
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def plan_identity(spec: SweepSpec) -> dict[str, Any]:
    return {"spec_sha256": spec.text_sha256, "n": spec.n, "duration_s": spec.duration_s, "seed": spec.seed,
            "chunk": spec.chunk, "format": 1, "code_sha256": code_sha256()}


def _chunk_name(c: int, a: int) -> str:
    return f"cell{c:03d}_run{a:08d}.csv"


def prepare_out(spec: SweepSpec, out: Path, spec_text: str) -> set[str]:
    """Create or reopen the output folder; the names of the chunk files already finished."""
    ident = plan_identity(spec)
    plan = out / "plan.json"
    if plan.exists():
        try:
            old = json.loads(plan.read_text())
        except (OSError, ValueError) as e:
            raise InputError(f"{plan}: unreadable ({e}); use a new --out folder") from e
        was = old.get("identity") or {}
        if {k: v for k, v in was.items() if k != "code_sha256"} != {k: v for k, v in ident.items()
                                                                  if k != "code_sha256"}:
            raise InputError(f"{out}: holds another sweep (different spec or overrides); use a new --out folder")
        if was.get("code_sha256") != ident["code_sha256"]:
            raise InputError(f"{out}: its chunks were flown by other code (the rctfc/sim sources changed since); "
                             "use a new --out folder")
    elif out.exists() and any(out.iterdir()):
        raise InputError(f"{out}: exists and is not a sweep folder (allowed: a new or empty folder, or an "
                         "interrupted sweep of the same spec)")
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    (out / "spec.yaml").write_text(spec_text)
    plan.write_text(json.dumps({"identity": ident, "name": spec.name, "source": spec.source,
                                "spec_dir": spec.base_dir}, indent=1) + "\n")
    return {p.name for p in (out / "chunks").glob("*.csv")}


def _worker_signals() -> None:
    """Pool worker: Ctrl-C (SIGINT to the whole process group) is for the parent alone, and SIGTERM
    kills at once, so that Pool.terminate() (the parent's stop) ends a worker mid-chunk."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


def _local(tasks: list, workers: int) -> Iterator[tuple]:
    """Chunks on a process pool. The workers come from a forkserver (a clean process), not a fork of this
    one: a fork inherits the caller's threads' locks (a progress bar, a test runner, a dask client) and
    its signal handlers, and such a worker could hang. At the end the pool is closed and joined (each
    worker exits by itself); leaving the generator early (an exception, a signal turned into
    KeyboardInterrupt by the CLI) terminates and joins every worker."""
    if workers <= 1 or len(tasks) <= 1:
        for t in tasks:
            yield run_chunk(t)
        return
    import multiprocessing

    pool = multiprocessing.get_context("forkserver").Pool(min(workers, len(tasks)), initializer=_worker_signals)
    try:
        yield from pool.imap_unordered(run_chunk, tasks, chunksize=1)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()


def _dask(tasks: list, workers: int, address: str | None) -> Iterator[tuple]:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as e:
        raise InputError("--engine dask needs dask.distributed: pip install -e '.[cluster]'") from e
    cluster = None
    if address:
        client = Client(address, timeout="20s")
    else:
        cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    try:
        futures = client.map(run_chunk, tasks, pure=False)
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(spec: SweepSpec, out: Path, spec_text: str, *, engine: str = "local", workers: int | None = None,
              address: str | None = None, progress: Callable[[int, int, int], None] | None = None) -> dict:
    """Fly every unfinished chunk, then write runs.csv, summary.json, summary.md and cdf.png."""
    if engine not in ENGINES:
        raise InputError(f"--engine: {engine!r} unknown (allowed: {', '.join(ENGINES)})")
    if address and engine != "dask":
        raise InputError("--address: needs --engine dask")
    workers = workers or os.cpu_count() or 1
    check_plan(spec)
    done = prepare_out(spec, out, spec_text)
    cols = columns(spec)
    todo = [(spec, c, a, b) for c, a, b in plan_chunks(spec) if _chunk_name(c, a) not in done]
    total_runs = len(cells(spec)) * spec.n
    finished = total_runs - sum(b - a for _, _, a, b in todo)
    start = time.perf_counter()
    if progress:
        progress(finished, total_runs, 0)
    it = _dask(todo, workers, address) if engine == "dask" else _local(todo, workers)
    try:
        for (c, a, b), rows in it:
            path = out / "chunks" / _chunk_name(c, a)
            tmp = path.with_suffix(".tmp")
            tmp.write_text(report.rows_to_csv(rows, cols))
            os.replace(tmp, path)  # atomic: a chunk file is whole or absent, whenever a stop comes
            finished += b - a
            if progress:
                progress(finished, total_runs, b - a)
    finally:
        it.close()  # stops the engine's workers now, also on KeyboardInterrupt
    wall = time.perf_counter() - start
    return finish(spec, out, cols, wall, engine)


def chunks_finished(spec: SweepSpec, out: Path) -> tuple[int, int]:
    """(finished, total) chunk files of the sweep in `out`."""
    names = {p.name for p in (out / "chunks").glob("*.csv")}
    plan = plan_chunks(spec)
    return sum(_chunk_name(c, a) in names for c, a, _b in plan), len(plan)


def finish(spec: SweepSpec, out: Path, cols: list[str], wall_s: float, engine: str,
           partial: bool = False) -> dict:
    """runs.csv, summary.json, summary.md, cdf.png from every chunk; partial: from the finished chunks
    only, as summary_partial.json / .md (`rctfc sweep status OUT`, while a sweep runs or after a stop)."""
    rows: list[dict[str, Any]] = []
    finished = 0
    for c, a, _b in plan_chunks(spec):
        path = out / "chunks" / _chunk_name(c, a)
        if partial and not path.exists():
            continue
        rows += report.read_csv(path)
        finished += 1
    rows.sort(key=lambda r: (int(r["cell"]), int(r["run"])))
    if not partial:
        (out / "runs.csv").write_text(report.rows_to_csv(rows, cols))
    meta = {
        "complete": finished == len(plan_chunks(spec)),
        "chunks_finished": finished, "chunks": len(plan_chunks(spec)),
        "name": spec.name, "description": spec.description, "scenario": spec.scenario and Path(spec.scenario).name,
        "missions": [Path(m).stem for m in spec.missions], "n": spec.n, "seed": spec.seed,
        "duration_s": spec.duration_s, "chunk": spec.chunk, "engine": engine, "wall_s_last_session": wall_s,
        "failure_rule": {"crash": True, "non_finite": True, "max_rms_m": spec.max_rms_m,
                         "max_error_m": spec.max_error_m},
        "python": sys.version.split()[0],
    }
    cl = cells(spec)
    summary = report.summarize(rows, cl, meta)
    stem = "summary_partial" if partial else "summary"
    report.write_summary(out / f"{stem}.json", summary)
    (out / f"{stem}.md").write_text(report.summary_markdown(summary))
    report.figure(rows, cl, out / ("cdf_partial.png" if partial else "cdf.png"))
    return summary


def reopen(out: Path) -> SweepSpec:
    """The spec of a sweep folder, with the overrides it was started with."""
    from rctfc.sweep.spec import ROOT, parse_spec

    spec_path, plan = out / "spec.yaml", out / "plan.json"
    if not spec_path.is_file() or not plan.is_file():
        raise InputError(f"{out}: not a sweep folder (no spec.yaml / plan.json)")
    info = json.loads(plan.read_text())
    ident = info["identity"]
    base = Path(info.get("spec_dir") or ROOT / "sweeps")  # relative paths in the spec are from its folder
    spec = parse_spec(spec_path.read_text(), str(spec_path), base if base.is_dir() else ROOT / "sweeps")
    return spec.with_overrides(n=ident["n"], duration_s=ident["duration_s"], seed=ident["seed"],
                               chunk=ident["chunk"])


def status(out: Path) -> dict:
    """Summarize the finished chunks of a running or stopped sweep (summary_partial.*)."""
    spec = reopen(out)
    return finish(spec, out, columns(spec), 0.0, "-", partial=True)
