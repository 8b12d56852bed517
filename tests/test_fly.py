"""End-to-end: `rctfc fly` starts the real simulator and controller processes over UDP loopback."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONUNBUFFERED="1", NO_COLOR="1")


def rctfc(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rctfc", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, env=ENV)


def only_folder(parent: Path) -> Path:
    (folder,) = [p for p in parent.iterdir() if p.is_dir()]
    return folder


def test_fly_hover_writes_summary_and_complete_logs(tmp_path):
    r = rctfc("fly", "mission/hover.yaml", "--duration", "4", "--log-dir", str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "outcome      flown (exit 0)" in r.stdout
    assert "RMS error" in r.stdout and "saturation" in r.stdout and "failsafes    0" in r.stdout
    folder = only_folder(tmp_path)
    info = json.loads((folder / "run.json").read_text())
    assert info["exit_code"] == 0 and info["controller"] == "rct" and info["scenario"] == "nominal"
    assert info["versions"]["pymavlink"]
    assert info["summary"]["control_cycles"] >= 3999
    assert info["summary"]["tracking"]["rms_norm_m"] < 0.05
    assert info["simulator"]["counters"]["steps"] >= 3999
    with open(folder / "flight.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "t_s [s]" and "err_z_m [m]" in rows[0]
    assert len(rows) - 1 == info["summary"]["control_cycles"]
    assert float(rows[-1][0]) == pytest.approx(4.0, abs=0.002)
    # The .tlog parses with pymavlink and holds both directions.
    log = mavutil.mavlink_connection(str(folder / "flight.tlog"), dialect="common")
    kinds: dict[tuple[int, str], int] = {}
    while (m := log.recv_match()) is not None:
        key = (m.get_srcComponent(), m.get_type())
        kinds[key] = kinds.get(key, 0) + 1
    assert kinds[(1, "ATTITUDE_QUATERNION")] >= 4000  # from the vehicle
    assert kinds[(191, "SET_ACTUATOR_CONTROL_TARGET")] >= 4000  # from the controller
    assert kinds[(1, "COMMAND_ACK")] >= 2 and (1, "HEARTBEAT") in kinds
    # pymavlink's own mavlogdump.py reads it too.
    dump = subprocess.run([sys.executable, str(Path(sys.executable).parent / "mavlogdump.py"), "--types",
                           "COMMAND_ACK", str(folder / "flight.tlog")], capture_output=True, text=True, timeout=120)
    assert dump.returncode == 0 and dump.stdout.count("COMMAND_ACK") >= 2, dump.stderr


def test_fly_max_rms_verdict_fails_with_exit_1(tmp_path):
    r = rctfc("fly", "mission/hover.yaml", "--duration", "3", "--log-dir", str(tmp_path), "--max-rms", "0.0000001")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "verdict      FAIL: rms_m" in r.stdout


def test_fly_bad_mission_is_exit_2_and_starts_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: x\nsegments:\n  - type: warp\n")
    r = rctfc("fly", str(bad), "--log-dir", str(tmp_path / "runs"))
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "bad.yaml" in r.stderr
    assert not (tmp_path / "runs").exists()


def test_control_without_vehicle_is_exit_3():
    r = rctfc("control", "--connect", "udpout:127.0.0.1:9",  "mission/hover.yaml",
              "--heartbeat-timeout", "1")
    assert r.returncode == 3
    assert "no autopilot HEARTBEAT" in r.stderr


def test_interrupted_flight_leaves_flushed_logs_and_exit_130(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "rctfc", "fly", "mission/paper_sine.yaml", "--scenario", "paper",
                             "--log-dir", str(tmp_path)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=ENV)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if "t=" in line and "t=  0.00" not in line:
            break
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, out + err
    folder = only_folder(tmp_path)
    info = json.loads((folder / "run.json").read_text())
    assert info["summary"]["outcome"] == "interrupted" and info["exit_code"] == 130
    with open(folder / "flight.csv") as f:
        n_rows = sum(1 for _ in f) - 1
    assert n_rows == info["summary"]["control_cycles"] > 1000  # every cycle flushed


SHIPPED = sorted(p.name for p in (ROOT / "mission").iterdir() if p.suffix in (".yaml", ".plan", ".waypoints"))


@pytest.mark.parametrize("mission", SHIPPED)
def test_fly_every_shipped_mission_short_variant(tmp_path, mission):
    r = rctfc("fly", f"mission/{mission}", "--duration", "2.5", "--metrics-from", "0", "--log-dir", str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    info = json.loads((only_folder(tmp_path) / "run.json").read_text())
    assert info["summary"]["outcome"] == "flown"
    assert info["summary"]["flown_s"] == pytest.approx(2.5, abs=0.002)
    assert info["summary"]["tracking"]["rms_norm_m"] < 0.2, info["summary"]["tracking"]
    assert info["simulator"]["crash"] is None and info["simulator"]["failsafes"] == 0


def test_fly_connect_uses_a_running_simulator(sim_factory, tmp_path):
    sim = sim_factory()
    r = rctfc("fly", "mission/hover.yaml", "--connect", sim.connect_url, "--arm", "--duration", "2", "--log-dir",
              str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    info = json.loads((only_folder(tmp_path) / "run.json").read_text())
    assert info["connect"] == sim.connect_url and info["simulator"] is None
    assert info["summary"]["control_cycles"] >= 1999
    assert sim.proc.poll() is None  # fly left the simulator it did not start running


HEAD = "version: 1\nname: x\nframe: NED\nunits: {length: m, time: s, angle: deg}\nstart: ground\n"
BAD_MISSIONS = {  # file name -> (content, what the one-line error must name)
    "malformed.yaml": (HEAD + "segments: [\n", "malformed YAML"),
    "unknown_segment.yaml": (HEAD + "segments:\n  - type: warp\n", "warp"),
    "missing_field.yaml": (HEAD + "segments:\n  - type: takeoff\n", "altitude_m"),
    "impossible.yaml": (HEAD + "segments:\n  - type: takeoff\n    altitude_m: 1\n"
                        "  - type: line\n    to_m: [100, 0, -1]\n    duration_s: 2\n", "exceeds limits.max_speed_m_s"),
    "unsupported.plan": (json.dumps({"fileType": "Plan", "version": 1, "mission": {
        "plannedHomePosition": [47.0, 8.0, 400.0],
        "items": [{"type": "SimpleItem", "command": 22, "frame": 3, "params": [0, 0, 0, 0, 47.0, 8.0, 10]},
                  {"type": "SimpleItem", "command": 178, "frame": 2, "params": [1, 5, -1, 0, 0, 0, 0]}]}}),
                         "178"),
}


@pytest.mark.parametrize("name", sorted(BAD_MISSIONS))
def test_fly_bad_input_gives_one_line_and_exit_2(tmp_path, name):
    path = tmp_path / name
    content, expected = BAD_MISSIONS[name]
    path.write_text(content)
    r = rctfc("fly", str(path), "--log-dir", str(tmp_path / "runs"))
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0] and expected in lines[0], lines
    assert not (tmp_path / "runs").exists()  # nothing was started


def test_fly_realtime_with_speed_factor(tmp_path):
    r = rctfc("fly", "mission/hover.yaml", "--realtime", "--speed", "2", "--duration", "3", "--log-dir", str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    info = json.loads((only_folder(tmp_path) / "run.json").read_text())
    assert info["clock"] == "realtime"
    sim = info["simulator"]
    assert sim["counters"]["free_run_steps"] == 0 and sim["counters"]["steps"] >= 3000
    # real time runs from the simulator's start (start-up, the setpoint stream before OFFBOARD, hand-over)
    # paced: never ahead of twice the wall clock (start-up included), and faster than 1x pacing could be
    assert 1.05 < sim["sim_time_s"] / sim["wall_time_s"] <= 2.0 * 1.02
    assert info["summary"]["tracking"]["rms_norm_m"] < 0.05


def test_fly_rate_sets_both_the_controller_and_the_simulator(tmp_path):
    r = rctfc("fly", "mission/hover.yaml", "--control-rate", "500", "--duration", "2", "--log-dir", str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    info = json.loads((only_folder(tmp_path) / "run.json").read_text())
    assert info["rate_hz"] == 500
    assert 999 <= info["summary"]["control_cycles"] <= 1002  # one cycle per 2 ms state
    summary = info["summary"]  # every mission cycle and every hold setpoint of the hand-over stepped once
    assert info["simulator"]["counters"]["steps"] == summary["control_cycles"] + summary["handover_cycles"]
