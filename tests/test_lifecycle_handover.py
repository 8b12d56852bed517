"""The controller follows the vehicle's state (issue 10.2): a mode change by anyone ends the mission with
its own exit code, and the end-of-mission hand-over is confirmed, with retries, even on a lossy link."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

from conftest import ROOT, recv_until
from pymavlink import mavutil

from rctfc.errors import EXIT_MODE_LEFT


def free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def control(sim, tmp_path, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "rctfc", "control", "--arm", "--connect", sim.connect_url,
                             "mission/hover.yaml", "--log-folder", str(tmp_path / "log"), "--progress", *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_ground_station_switching_modes_ends_the_mission_with_exit_5(sim_factory, tmp_path):
    port = free_port()
    sim = sim_factory("--realtime", "--gcs", f"udpout:127.0.0.1:{port}", "--gcs-policy", "command",
                      "--report", str(tmp_path / "sim.json"))
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
    proc = control(sim, tmp_path)
    for line in proc.stdout:  # flying: 2 s into the mission
        if line.startswith("PROGRESS") and float(line.split()[1]) >= 2.0:
            break
    recv_until(gcs, lambda m: m.get_type() == "HEARTBEAT")
    gcs.mav.command_long_send(1, 1, 176, 0, 1, 4, 3, 0, 0, 0, 0)  # the pilot takes over: AUTO.LOITER
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_MODE_LEFT, out + err
    line = [x for x in err.splitlines() if x.startswith("rctfc control: error:")]
    assert len(line) == 1 and "left OFFBOARD" in line[0] and "not flown to its end" in line[0]
    summary = json.loads((tmp_path / "log" / "run.json").read_text())["summary"]
    assert summary["outcome"].startswith("error: the vehicle left OFFBOARD") and summary["exit_code"] == 5
    assert summary["left_offboard"] == "now in mode 4.3"
    assert summary["failsafes"] == 0  # noticed from the HEARTBEAT, not from a failsafe message


def test_end_of_mission_hand_over_is_confirmed_on_a_lossy_real_time_link(sim_factory, tmp_path):
    """30 % of datagrams lost each way, real time: before, the simulator's OFFBOARD failsafe fired after a
    successful mission in 3 of 6 runs (the controller stopped commanding before its AUTO.LAND was acked)."""
    report = tmp_path / "sim.json"
    sim = sim_factory("--realtime", "--drop", "0.3", "--report", str(report))
    proc = control(sim, tmp_path, "--duration", "2")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, out + err
    time.sleep(1.0)  # longer than the failsafe timeout: a hand-over left unconfirmed would fire it now
    assert sim.stop() == 0
    rep = json.loads(report.read_text())
    summary = json.loads((tmp_path / "log" / "run.json").read_text())["summary"]
    assert summary["outcome"] == "flown"
    # confirmed: AUTO.LAND acked and shown by a HEARTBEAT, or (the 2 s takeoff barely off the ground, its
    # LAND acks lost) already landed and disarmed by the vehicle; never the OFFBOARD-loss failsafe
    handover = summary["handover"]
    assert handover.startswith(("confirmed in mode 4.6", "vehicle disarmed")), handover
    assert rep["failsafes"] == 0 and (rep["mode"] == "AUTO.LAND" or handover.startswith("vehicle disarmed"))
