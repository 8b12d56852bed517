"""Logs and metrics (issue 14, item 7): the scenario in the summary and the folder name, the seed used and
the git commit in run.json, tracking errors against the simulator's true state beside the measured ones,
.tlog stamps in sim time for lockstep flights, shipped missions found from any folder, studies written
to an output folder and never over docs/ by default."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, only_flight
from pymavlink import mavutil

ENV = dict(os.environ, PYTHONUNBUFFERED="1", NO_COLOR="1")


@pytest.fixture(scope="module")
def gusty_flight(tmp_path_factory) -> tuple[Path, str]:
    """A short lockstep flight in the gusty scenario (sensor noise, gusts) with an explicit seed."""
    parent = tmp_path_factory.mktemp("runs")
    r = subprocess.run([sys.executable, "-m", "rctfc", "fly", "mission/hover.yaml", "--scenario", "gusty",
                        "--seed", "7", "--duration", "6", "--metrics-from", "2", "--log-dir", str(parent)],
                       cwd=ROOT, capture_output=True, text=True, timeout=240, env=ENV)
    assert r.returncode == 0, r.stdout + r.stderr
    return only_flight(parent), r.stdout


def test_folder_name_and_summary_say_the_scenario(gusty_flight):
    folder, out = gusty_flight
    assert re.fullmatch(r"\d{8}-\d{6}-hover-gusty-rct", folder.name), folder.name
    assert "scenario gusty" in out and "seed 7" in out


def test_run_json_has_the_seed_used_and_the_commit(gusty_flight):
    info = json.loads((gusty_flight[0] / "run.json").read_text())
    assert info["seed"] == 7 and info["simulator"]["seed"] == 7
    git = info["git"]
    assert (git["commit"] is not None and re.fullmatch(r"[0-9a-f]{40}", git["commit"])) or git["note"]


def test_true_state_errors_beside_the_measured_ones(gusty_flight):
    folder, out = gusty_flight
    summary = json.loads((folder / "run.json").read_text())["summary"]
    measured, true = summary["tracking"], summary["tracking_true"]
    assert true["samples"] == measured["samples"] > 3000
    # gusty's position sensor noise inflates the measured z error; the truth does not see it
    assert true["rms_m"]["z"] < 0.7 * measured["rms_m"]["z"], (true, measured)
    assert "(measured state)" in out and "(true state)" in out
    # tuning=auto R4: gusty's white velocity noise turns the specific-thrust estimate off (rho stays 1)
    est = summary["controller_estimates"]
    assert (est["thrust_ratio_rho"], est["thrust_estimator_rad_s"]) == (1.0, 0.0)
    # the ground hold (rctfc/control/ground_hold.py) from the mission's first cycle (a ground start) until the
    # lift-off: the node asks for EXTENDED_SYS_STATE at 50 Hz (OffboardNode.request_land_detector), so the hold
    # ends within a message period of the plant's contact, as in-process (measured 0.961 s against 0.956 s;
    # at the stream's default 1 Hz the 3 cm climb of G2 ended it, 1.02 s)
    assert abs(est["ground_hold_s"] - _in_process_ground_hold_s()) <= 0.03, est
    # the room schedule (rctfc/control/room_schedule.py): gusty's heavier plant hovers with more room than
    # the nominal vehicle, so its bandwidths stay; the hover estimate reads the true plant's w^2, not nominal
    assert est["room_scale_k"] == 1.0
    assert 1.1 * 377_000 < est["room_hover_w2_rad2_s2"] < 1.6 * 377_000, est


def _in_process_ground_hold_s() -> float:
    """The same take-off in-process, where the land detector is the plant's contact every cycle."""
    from rctfc.closed_loop import run_closed_loop
    from rctfc.control import make_controller
    from rctfc.control.tuning import stated_options
    from rctfc.study.common import Float32Link, load_trajectory
    from sim.scenario import load_scenario

    sc = load_scenario("gusty")
    ctrl = make_controller("rct", sc.nominal, 1000, **stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s))
    run_closed_loop(sc, Float32Link(ctrl), load_trajectory(ROOT / "mission" / "hover.yaml"), 2.0, seed=7)
    return ctrl.estimates()["ground_hold_s"]


def test_truth_stream_has_one_row_per_control_step(gusty_flight):
    folder, _ = gusty_flight
    sim = json.loads((folder / "sim.json").read_text())
    rows = (folder / "truth.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,x_m,y_m,z_m") and len(rows) - 1 == sim["counters"]["steps"] + 1


def test_tlog_is_stamped_in_sim_time_for_a_lockstep_flight(gusty_flight):
    """Between two states the .tlog stamps advance exactly as the states' sim time stamps do."""
    log = mavutil.mavlink_connection(str(gusty_flight[0] / "flight.tlog"), dialect="common")
    states = []
    while (m := log.recv_match(type="ATTITUDE_QUATERNION")) is not None:
        states.append((m._timestamp, m.time_boot_ms))
    assert len(states) > 3000
    # from a state after the start (the state at t = 0 is re-sent while time is frozen before OFFBOARD)
    (s0, b0), (s1, b1) = next(s for s in states if s[1] >= 10), states[-1]
    assert abs((s1 - s0) - (b1 - b0) * 1e-3) < 1e-3, (s1 - s0, (b1 - b0) * 1e-3)


def _commands(tlog: Path) -> list[tuple]:
    """(type, command, param1, param2, result) of every COMMAND_LONG and COMMAND_ACK in a .tlog, in order."""
    log = mavutil.mavlink_connection(str(tlog), dialect="common")
    out = []
    while (m := log.recv_match(type=["COMMAND_LONG", "COMMAND_ACK"])) is not None:
        out.append((m.get_type(), m.command, getattr(m, "param1", None), getattr(m, "param2", None),
                    getattr(m, "result", None)))
    return out


def test_ground_start_asks_for_the_land_detector_at_50_hz_and_back(gusty_flight, tmp_path):
    """OffboardNode.request_land_detector: a ground start with the RCT asks EXTENDED_SYS_STATE (245) at 50 Hz
    (SET_MESSAGE_INTERVAL, 511; 20000 us) before it arms, acked, and its default rate (0) at the end; an air
    start asks nothing."""
    cmds = _commands(gusty_flight[0] / "flight.tlog")
    ask = cmds.index(("COMMAND_LONG", 511, 245.0, 20000.0, None))
    assert ("COMMAND_ACK", 511, None, None, 0) in cmds[ask:]
    assert ask < cmds.index(("COMMAND_LONG", 400, 1.0, 0.0, None))  # before the arming
    assert cmds[-1][:4] == ("COMMAND_LONG", 511, 245.0, 0.0)
    r = subprocess.run([sys.executable, "-m", "rctfc", "fly", "mission/paper_sine.yaml", "--scenario", "paper",
                        "--duration", "1", "--metrics-from", "0", "--log-dir", str(tmp_path)],
                       cwd=ROOT, capture_output=True, text=True, timeout=240, env=ENV)
    assert r.returncode == 0, r.stdout + r.stderr
    air = _commands(only_flight(tmp_path) / "flight.tlog")
    assert air and not any(c[1] == 511 for c in air), air


def test_compare_works_from_any_folder(tmp_path):
    r = subprocess.run([sys.executable, "-m", "rctfc", "compare", "--duration", "1", "--metrics-from", "0",
                        "--no-plots", "--out", "cmp"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=400, env=ENV)
    assert r.returncode == 0, r.stdout + r.stderr
    res = json.loads((tmp_path / "cmp" / "results.json").read_text())
    assert Path(res["mission"]).name == "paper_sine.yaml" and len(res["runs"]) == 6
    assert all(run["metrics"] is not None for run in res["runs"]), res["runs"]


def test_montecarlo_writes_to_results_not_docs(tmp_path):
    docs = ROOT / "docs" / "results" / "montecarlo" / "summary.md"
    before = docs.stat().st_mtime_ns
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "montecarlo.py"), "-n", "1", "--duration", "6",
                        "--controllers", "rct", "--processes", "1"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "results" / "montecarlo" / "montecarlo.md").exists()
    assert docs.stat().st_mtime_ns == before
