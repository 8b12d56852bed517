"""Shared fixtures: real simulator processes on loopback UDP and pymavlink peers."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


class SimProcess:
    """`python -m sim` as a real process; `connect_url` is where a controller reaches it."""

    def __init__(self, *args: str) -> None:
        cmd = [sys.executable, "-m", "sim", "--link", "udpin:127.0.0.1:0", *args]
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env=env)
        line = self.proc.stdout.readline()
        m = re.search(r"controller-connect=(\S+)", line)
        if not m:
            self.proc.kill()
            raise RuntimeError(f"simulator did not start: {line!r} {self.proc.stderr.read()}")
        self.connect_url = m.group(1)
        self.output = ""

    def stop(self, sig: int = signal.SIGTERM, timeout_s: float = 10.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            out, err = self.proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
        self.output = out + err
        return self.proc.returncode


@pytest.fixture
def sim_factory():
    procs: list[SimProcess] = []

    def start(*args: str) -> SimProcess:
        p = SimProcess(*args)
        procs.append(p)
        return p

    yield start
    for p in procs:
        p.stop(signal.SIGKILL) if p.proc.poll() is None else None


def recv_until(conn, predicate, timeout_s: float = 5.0):
    """Read messages from a mavutil connection until predicate(msg) is true; return that message."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = conn.recv_match(blocking=True, timeout=0.1)
        if m is not None and predicate(m):
            return m
    raise AssertionError("timed out waiting for a matching MAVLink message")


def only_flight(parent: Path) -> Path:
    """The one flight folder that `rctfc fly|control --log-dir PARENT` made under PARENT."""
    (folder,) = [p for p in Path(parent).iterdir() if p.is_dir()]
    return folder


def fly_lossy_paper(sim_factory, tmp_path: Path, drop: str, duration_s: float) -> tuple[str, dict]:
    """The paper mission's first duration_s flown lockstep by `rctfc control` against a simulator that loses
    `drop` of the controller link's datagrams each way: (flight.csv text, the simulator's report).
    --link-timeout 5: the identity under loss is tested, not the free-running fallback, which a stall of the
    controller over 0.5 s on a loaded machine would set off."""
    report = tmp_path / f"sim-{drop}.json"
    sim = sim_factory("--scenario", "paper", "--drop", drop, "--report", str(report), "--link-timeout", "5")
    log = tmp_path / f"log-{drop}"
    r = subprocess.run([sys.executable, "-m", "rctfc", "control", "--arm", "--connect", sim.connect_url,
                        "mission/paper_sine.yaml", "--duration", str(duration_s), "--log-folder", str(log)],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    sim.stop()
    return (log / "flight.csv").read_text(), json.loads(report.read_text())
