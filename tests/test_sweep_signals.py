"""A running `rctfc sweep` (engine local, a real pool of 2 worker processes) stopped by SIGTERM, or by
Ctrl-C (SIGINT to its whole process group, as a terminal sends it): no worker outlives it, the finished
chunks stay, it says so in one line, and the same command then resumes and completes the sweep."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from procutil import alive, children_of

from rctfc.sweep import report

ROOT = Path(__file__).resolve().parents[1]
SPEC = f"""version: 1
name: stoppable
scenario: paper
mission: {ROOT / "mission" / "paper_sine.yaml"}
duration_s: 1.0
metrics_from_s: 0.5
n: 6
seed: 5
chunk: 1
controllers:
  - {{label: rct, controller: rct}}
  - {{label: pid, controller: pid}}
vary:
  vehicle:
    mass_kg: {{uniform_pct: 20}}
"""
RUNS = 2 * 6


def _command(spec: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "rctfc", "sweep", str(spec), "--out", str(out), "--workers", "2", "--no-color"]


@pytest.mark.parametrize("how", ["sigterm", "ctrl-c"])
def test_stopped_sweep_leaves_no_worker_and_resumes(tmp_path: Path, how: str) -> None:
    spec = tmp_path / "stoppable.yaml"
    spec.write_text(SPEC)
    out = tmp_path / "out"
    proc = subprocess.Popen(_command(spec, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120.0
        workers: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None:
            workers |= children_of(proc.pid)
            if len(workers) >= 2 and any((out / "chunks").glob("*.csv")):
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be stopped"
        assert len(workers) >= 2, "no pool workers seen"
        if how == "sigterm":
            proc.send_signal(signal.SIGTERM)
        else:
            os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == (143 if how == "sigterm" else 130)
    deadline = time.monotonic() + 10.0
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [w for w in workers if alive(w)], "a pool worker outlived the stopped sweep"
    lines = err.strip().splitlines()
    assert "Traceback" not in err
    assert lines[-1].startswith("rctfc sweep: " + ("SIGTERM" if how == "sigterm" else "interrupted"))
    assert "the same command resumes" in lines[-1]
    assert not (out / "runs.csv").exists()
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "chunks").glob("*.csv")}
    assert 1 <= len(kept) < RUNS
    assert not list((out / "chunks").glob("*.tmp"))
    again = subprocess.run(_command(spec, out), capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert f"sweep stoppable: {len(kept)}/{RUNS} runs done" in again.stderr  # resumed from the kept chunks
    assert {n: (out / "chunks" / n).stat().st_mtime_ns for n in kept} == kept  # not flown again
    rows = report.read_csv(out / "runs.csv")
    assert sorted((int(r["cell"]), int(r["run"])) for r in rows) == [(c, r) for c in range(2) for r in range(6)]
