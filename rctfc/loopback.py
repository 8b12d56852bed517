"""Loopback flights as against a real autopilot: `rctfc control` on the fixed clock against the bundled
simulator in real time with `--telemetry realistic` (issue 11; used by tests and tools/autopilot_table.py).

The controller starts first and waits for the vehicle's HEARTBEAT; then the simulator starts on the port
the controller already sends to. Scenarios that start in free air (the paper's) then lose the least
height before the controller takes over: in real time the simulator's clock runs from its start, and a
disarmed vehicle in the air falls (`rctfc fly` starts the simulator first: about 1-2 s of fall).
Both are real processes on UDP loopback; the simulator is set up as a user sets up the real autopilot
(quad + mixer for px4-actuators; GUID_OPTIONS bit 3 for ArduPilot attitude/rates, via --param-set).
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

CONTROLLER_START_S = 2.0  # the controller's imports before the simulator starts


@dataclass
class LoopbackResult:
    exit_code: int
    run: dict  # run.json (empty if none was written)
    sim_report: dict  # the simulator's --report
    control_output: str

    true_tracking: dict | None = None  # against the simulator's true state (truth.csv)

    @property
    def tracking(self) -> dict:
        return self.run.get("summary", {}).get("tracking", {})


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fly_loopback(mission: str, folder: Path, *, output: str, autopilot: str = "px4", scenario: str | None = None,
                 duration_s: float | None = None, control_args: tuple[str, ...] = (),
                 sim_args: tuple[str, ...] = (), timeout_s: float = 120.0) -> LoopbackResult:
    from rctfc.mission import load_mission

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    traj_mission = load_mission(mission)
    scenario = scenario or traj_mission.scenario or "nominal"
    port = _free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    ctl_cmd = [sys.executable, "-m", "rctfc", "control", mission, "--connect", f"udpout:127.0.0.1:{port}",
               "--output", output, "--clock", "fixed", "--arm", "--prestream", "0", "--heartbeat-timeout", "30",
               "--log-folder", str(folder / "log")]
    ctl_cmd += ["--scenario", scenario]
    if duration_s is not None:
        ctl_cmd += ["--duration", str(duration_s)]
    if autopilot == "ardupilot" and output in ("attitude", "rates"):
        ctl_cmd += ["--param-set", "GUID_OPTIONS=8"]
    sim_cmd = [sys.executable, "-m", "sim", "--link", f"udpin:127.0.0.1:{port}", "--realtime", "--telemetry",
               "realistic", "--autopilot", autopilot, "--report", str(folder / "sim.json"), "--truth",
               str(folder / "truth.csv"), "--scenario", scenario, *sim_args]
    if output == "px4-actuators":
        sim_cmd += ["--mixer", "quad-plus"]
    ctl = subprocess.Popen([*ctl_cmd, *control_args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           env=env)
    sim = None
    try:
        time.sleep(CONTROLLER_START_S)
        sim = subprocess.Popen(sim_cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        out, _ = ctl.communicate(timeout=timeout_s)
    finally:
        if ctl.poll() is None:
            ctl.kill()
            ctl.wait()
        if sim is not None:
            sim.terminate()
            try:
                sim.wait(10)
            except subprocess.TimeoutExpired:
                sim.kill()
                sim.wait()
    run_path, sim_path = folder / "log" / "run.json", folder / "sim.json"
    run = json.loads(run_path.read_text()) if run_path.exists() else {}
    report = json.loads(sim_path.read_text()) if sim_path.exists() else {}
    result = LoopbackResult(ctl.returncode, run, report, out or "")
    summary = run.get("summary", {})
    start = summary.get("mission_start_vehicle_s")
    if (folder / "truth.csv").exists() and start is not None and summary.get("tracking"):
        from rctfc.node.flightlog import true_tracking

        end = min(summary["flown_s"], traj_mission.trajectory.duration_s, duration_s or float("inf"))
        result.true_tracking = true_tracking(folder / "truth.csv", traj_mission.trajectory, start,
                                             summary["tracking"]["metrics_from_s"], end)
    return result
