"""Issue 3: `rctfc sim --scenario paper` and `rctfc control` as two real processes over UDP."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import ROOT, fly_lossy_paper, only_flight

DURATION_S = "12"


def fly(sim_factory, tmp_path, *control_args: str) -> dict:
    sim = sim_factory("--scenario", "paper")
    log = tmp_path / "log"
    r = subprocess.run([sys.executable, "-m", "rctfc", "control", "--arm", "--connect", sim.connect_url,
                         "mission/paper_sine.yaml", "--scenario", "paper", "--duration", DURATION_S,
                        "--metrics-from", "5", "--log-dir", str(log), *control_args],
                       cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    sim.stop()
    return json.loads((only_flight(log) / "run.json").read_text())["summary"]["tracking"]


def test_rct_tracks_the_paper_sine_within_centimetres_and_beats_rct_off(sim_factory, tmp_path):
    on = fly(sim_factory, tmp_path / "on")
    off = fly(sim_factory, tmp_path / "off", "--no-rct")
    for axis in "xyz":
        assert on["rms_m"][axis] < 0.05, on
        assert on["max_m"][axis] < 0.08, on
    assert off["rms_norm_m"] > 3 * on["rms_norm_m"], (on, off)


@pytest.mark.parametrize("controller", ["pid", "se3"])
def test_baselines_fly_the_same_mission_in_the_same_harness(sim_factory, tmp_path, controller):
    tr = fly(sim_factory, tmp_path, "--controller", controller)
    assert tr["samples"] > 6000
    assert tr["rms_norm_m"] < 0.5, tr


def start_control(sim, tmp_path, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "rctfc", "control", "--arm", "--connect", sim.connect_url,
                             "mission/hover.yaml", "--log-dir", str(tmp_path / "log"), "--progress", *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_progress(proc: subprocess.Popen, t_min_s: float) -> None:
    for line in proc.stdout:
        if line.startswith("PROGRESS") and float(line.split()[1]) >= t_min_s:
            return
    raise AssertionError("controller ended before reaching t_min_s")


def test_stale_then_lost_telemetry_is_detected_and_exit_3(sim_factory, tmp_path):
    import signal

    sim = sim_factory()
    proc = start_control(sim, tmp_path, "--stale-timeout", "0.3", "--lost-timeout", "1.5")
    wait_progress(proc, 2.0)
    sim.proc.send_signal(signal.SIGSTOP)  # the vehicle goes silent mid-flight
    try:
        out, err = proc.communicate(timeout=30)
    finally:
        sim.proc.send_signal(signal.SIGCONT)
    assert proc.returncode == 3, out + err
    assert "telemetry lost" in err
    summary = json.loads((only_flight(tmp_path / "log") / "run.json").read_text())["summary"]
    assert any(e.startswith("stale telemetry") for e in summary["events"])


def test_ctrl_c_leaves_the_vehicle_safe_and_exits_130(sim_factory, tmp_path):
    import signal

    report = tmp_path / "sim.json"
    sim = sim_factory("--report", str(report))
    proc = start_control(sim, tmp_path)
    wait_progress(proc, 3.0)  # in the air (takeoff to 1 m)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, out + err
    info = json.loads((only_flight(tmp_path / "log") / "run.json").read_text())
    assert info["summary"]["outcome"] == "interrupted"
    sim.stop()
    rep = json.loads(report.read_text())
    assert rep["mode"] == "AUTO.LAND"  # switched from OFFBOARD by the controller on its way out


def test_controller_flies_the_real_time_clock_too(sim_factory, tmp_path):
    sim = sim_factory("--realtime")
    proc = start_control(sim, tmp_path, "--duration", "3")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, out + err
    summary = json.loads((only_flight(tmp_path / "log") / "run.json").read_text())["summary"]
    assert summary["control_cycles"] > 2500  # one cycle per 1 kHz state, paced by the wall clock
    assert summary["tracking"]["rms_norm_m"] < 0.05


def test_lockstep_survives_packet_loss_with_a_bit_identical_flight(sim_factory, tmp_path):
    """5 % of the controller link's datagrams lost each way: re-sent states and cached answers make the
    flight the same, to the last bit, as the loss-free one."""
    csvs, reports = [], []
    for drop in ("0", "0.05"):
        csv, report = fly_lossy_paper(sim_factory, tmp_path, drop, 3.0)
        csvs.append(csv)
        reports.append(report["counters"])
    assert reports[1]["dropped"] > 100 and reports[1]["resends"] > 100
    assert reports[0]["dropped"] == 0
    assert csvs[0] == csvs[1]


def test_a_control_rate_unlike_the_telemetry_period_is_reported(sim_factory, tmp_path):
    sim = sim_factory()  # 1 kHz states
    proc = start_control(sim, tmp_path, "--duration", "1", "--control-rate", "500")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, out + err
    assert "telemetry period 1 ms differs from the control rate 500 Hz" in err
    summary = json.loads((only_flight(tmp_path / "log") / "run.json").read_text())["summary"]
    assert any("telemetry period" in e for e in summary["events"])
