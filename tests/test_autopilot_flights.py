"""End to end: `rctfc fly` in every output profile against both personalities, in real time with
`--telemetry realistic` (asynchronous streams, the controller's fixed-rate clock, TIMESYNC).

Real processes on loopback UDP. Each flight must exit 0, track within a bound on the true state the
simulator logs, with no failsafe and no rejected setpoint, and the simulator must have flown the
personality, telemetry and input stage asked for. ArduPilot takes SET_ATTITUDE_TARGET only: `rotors`
and `px4-actuators` against it are refused up front (tests/test_connect_safety.py).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

PROFILES = [("px4", "rotors"), ("px4", "px4-actuators"), ("px4", "attitude"), ("px4", "rates"),
            ("ardupilot", "attitude"), ("ardupilot", "rates")]


def fly(tmp_path: Path, mission: str, autopilot: str, output: str, *extra: str) -> tuple[dict, dict, str]:
    cmd = [sys.executable, "-m", "rctfc", "fly", f"mission/{mission}.yaml", "--output", output, "--autopilot",
           autopilot, "--telemetry", "realistic", "--realtime", "--log-dir", str(tmp_path), "--no-color", *extra]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=240,
                       env=dict(os.environ, PYTHONUNBUFFERED="1"))
    assert r.returncode == 0, r.stdout + r.stderr
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    run = json.loads((folder / "run.json").read_text())
    sim = json.loads((folder / "sim.json").read_text())
    return run, sim, r.stdout


def check_sim(sim: dict, autopilot: str, output: str) -> None:
    assert (sim["autopilot"], sim["telemetry"]) == (autopilot, "realistic")
    assert sim["mixer"] == ("quad-plus" if output == "px4-actuators" else "passthrough")
    assert sim["failsafes"] == 0 and sim["crash"] is None and sim["guided_timeouts"] == 0
    assert sum(v for k, v in sim["counters"].items() if k.startswith("rejected")) == 0


@pytest.mark.parametrize("autopilot, output", PROFILES)
def test_hover_in_every_profile(tmp_path, autopilot, output):
    run, sim, _ = fly(tmp_path, "hover", autopilot, output, "--duration", "8")
    check_sim(sim, autopilot, output)
    summary = run["summary"]
    assert summary["outcome"] == "flown" and summary["clock"]["clock"] == "fixed"
    assert summary["tracking_true"]["rms_norm_m"] < 0.05
    assert summary["tracking_true"]["max_m"]["z"] < 0.1


def test_ardupilot_attitude_hover_flies_and_lands(tmp_path):
    """The issue's acceptance command, the whole mission: take off, hover, land."""
    run, sim, out = fly(tmp_path, "hover", "ardupilot", "attitude")
    assert "outcome      flown (exit 0)" in out
    check_sim(sim, "ardupilot", "attitude")
    assert run["summary"]["tracking_true"]["rms_norm_m"] < 0.05
    assert sim["position_ned_m"][2] > -0.05  # back on the ground
    assert not sim["armed"] or sim["mode"] == "LAND"  # disarmed on the ground, or handed to LAND


@pytest.mark.parametrize("autopilot, output", [("px4", "attitude"), ("ardupilot", "rates")])
def test_hover_behind_a_companion_link_with_estimator_lag_latency_and_jitter(tmp_path, autopilot, output):
    """sim/scenarios/companion_link.yaml: EKF-like noise and 10 ms lag, 5 ms link latency + 5 ms jitter."""
    run, sim, _ = fly(tmp_path, "hover", autopilot, output, "--scenario", "companion_link", "--duration", "8")
    check_sim(sim, autopilot, output)
    assert sim["wire"]["latency_s"] == 0.005 and sim["wire"]["jitter_s"] == 0.005 and sim["wire"]["datagrams"] > 500
    summary = run["summary"]
    assert summary["clock"]["timesync_rtt_s"] >= 0.005  # the controller sees the link's latency
    assert summary["tracking_true"]["rms_norm_m"] < 0.05
