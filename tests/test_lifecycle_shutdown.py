"""No orphans, no false outcomes (issue 10.3): `rctfc fly` killed with SIGTERM, SIGHUP or SIGKILL leaves
no process behind, and the children write their reports with an outcome that is not "flown"."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from procutil import alive, children_of

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONUNBUFFERED="1", NO_COLOR="1")

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table in /proc")


def start_fly(tmp_path: Path) -> tuple[subprocess.Popen, set[int]]:
    """A real-time flight long enough to be killed in the middle; returns fly and its two children."""
    fly = subprocess.Popen([sys.executable, "-m", "rctfc", "fly", "mission/hover.yaml", "--realtime",
                            "--log-dir", str(tmp_path)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True, env=ENV)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # wait until the controller reports progress past t = 1 s
        line = fly.stdout.readline()
        if "t=" in line and "t=  0.00" not in line:
            break
    kids = children_of(fly.pid)
    assert len(kids) == 2, kids  # the simulator and the controller
    return fly, kids


def wait_gone(pids: set[int], timeout_s: float) -> set[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(alive(p) for p in pids):
        time.sleep(0.05)
    return {p for p in pids if alive(p)}


def reports(tmp_path: Path) -> tuple[dict, dict]:
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    return json.loads((folder / "run.json").read_text()), json.loads((folder / "sim.json").read_text())


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_fly_stops_its_children_on_sigterm_and_sighup(tmp_path, sig):
    fly, kids = start_fly(tmp_path)
    fly.send_signal(sig)
    fly.communicate(timeout=60)
    assert fly.returncode == 128 + sig
    assert wait_gone(kids, 30) == set()  # generous under CI load; measured figures are in the issue note
    run, sim = reports(tmp_path)
    assert run["exit_code"] == 128 + sig
    assert run["summary"]["outcome"].startswith("interrupted") and run["summary"]["flown_s"] < 10
    assert sim["armed"] is False or sim["mode"] == "AUTO.LAND"


def test_children_stop_cleanly_when_fly_is_killed(tmp_path):
    fly, kids = start_fly(tmp_path)
    fly.kill()  # SIGKILL: fly cannot clean up; the children see their stdin pipe close
    fly.wait(timeout=10)
    left = wait_gone(kids, 30)
    for p in left:
        os.kill(p, signal.SIGKILL)
    assert left == set()
    run, sim = reports(tmp_path)  # both children wrote their reports on the way out
    assert run["summary"]["outcome"] != "flown" and run["summary"]["outcome"].startswith("interrupted")
    assert run["summary"]["exit_code"] == 128 + signal.SIGTERM
    assert sim["counters"]["steps"] > 0
