"""Issue 9.1: nobody but its own peers can command the vehicle (signing off), nor fool the controller.

Each test replays an attack from the issue against the real processes on loopback; every one of them
worked before peer pinning."""

from __future__ import annotations

import json
import subprocess
import sys
import time

from conftest import ROOT, recv_until
from netutil import received, stranger, udp_ports_of
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as ml

HOVER_C = (614.0 / 1100.0) ** 2


def controller(url: str):
    conn = mavutil.mavlink_connection(url, source_system=1, source_component=191, dialect="common")
    conn.mav.heartbeat_send(18, 8, 0, 0, 4)
    return conn


def addr_of(url: str) -> tuple[str, int]:
    host, port = url.split(":")[1:]
    return host, int(port)


def test_a_stranger_can_neither_arm_nor_step_nor_read_the_controller_link(sim_factory, tmp_path):
    report = tmp_path / "sim.json"
    sim = sim_factory("--report", str(report))
    legit = controller(sim.connect_url)
    recv_until(legit, lambda m: m.get_type() == "HEARTBEAT")  # the handshake: the link is ours
    s0 = recv_until(legit, lambda m: m.get_type() == "LOCAL_POSITION_NED").time_boot_ms
    bad, tx, sim_addr = stranger(), ml.MAVLink(None, srcSystem=1, srcComponent=191), addr_of(sim.connect_url)
    for m in (tx.heartbeat_encode(18, 8, 0, 0, 4), tx.command_long_encode(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0),
              tx.command_long_encode(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0),
              tx.set_actuator_control_target_encode(s0 * 1000, 0, 1, 1, [1.0] * 4 + [0] * 4)):
        bad.sendto(m.pack(tx), sim_addr)
    assert received(bad, 1.0) == []  # no ACK, no state, not even a HEARTBEAT
    legit.mav.command_long_send(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0)  # the controller is still served
    assert recv_until(legit, lambda m: m.get_type() == "COMMAND_ACK").result == 0
    assert sim.stop() == 0
    rep = json.loads(report.read_text())
    assert not rep["armed"] and rep["counters"]["steps"] == 0
    assert rep["link_counters"]["stranger"] == 4 and rep["links"][0]["peer"]["component"] == 191


def test_the_first_controller_keeps_the_link_while_armed(sim_factory, tmp_path):
    """A second controller (own port, same ids) gets nothing while the first one flies."""
    report = tmp_path / "sim.json"
    sim = sim_factory("--report", str(report))
    first = controller(sim.connect_url)
    first.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    assert recv_until(first, lambda m: m.get_type() == "COMMAND_ACK").result == 0
    second = controller(sim.connect_url)
    second.mav.command_long_send(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0)  # force disarm
    assert second.recv_match(type="COMMAND_ACK", blocking=True, timeout=1.0) is None
    assert sim.stop() == 0
    rep = json.loads(report.read_text())
    assert rep["armed"] and rep["links"][0]["peer"]["claims"] == 1


def test_named_controller_peer_and_sysid_are_the_only_ones_served(sim_factory, tmp_path):
    named = stranger()
    report = tmp_path / "sim.json"
    port = named.getsockname()[1]
    sim = sim_factory("--controller-peer", f"127.0.0.1:{port}", "--controller-sysid", "7", "--report", str(report))
    other = controller(sim.connect_url)  # first to speak, but not the named peer
    assert other.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0) is None
    tx = ml.MAVLink(None, srcSystem=1, srcComponent=191)  # named address, wrong system id
    named.sendto(tx.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(tx), addr_of(sim.connect_url))
    tx7 = ml.MAVLink(None, srcSystem=7, srcComponent=191)
    named.sendto(tx7.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(tx7), addr_of(sim.connect_url))
    parser = ml.MAVLink(None)
    acks = [m for d in received(named, 1.0) for m in parser.parse_buffer(d) or [] if m.get_type() == "COMMAND_ACK"]
    assert [(a.command, a.result, a.target_system) for a in acks] == [(400, 0, 7)]
    assert sim.stop() == 0
    assert json.loads(report.read_text())["armed"]


def test_ground_station_output_serves_only_its_address_and_observes(sim_factory, tmp_path):
    gcs = stranger()
    report = tmp_path / "sim.json"
    sim = sim_factory("--realtime", "--gcs", f"udpout:127.0.0.1:{gcs.getsockname()[1]}", "--report", str(report))
    parser = ml.MAVLink(None)
    sim_gcs_addr = None
    end = time.monotonic() + 5
    while sim_gcs_addr is None and time.monotonic() < end:
        try:
            data, sim_gcs_addr = gcs.recvfrom(65535)
        except TimeoutError:
            pass
    tx = ml.MAVLink(None, srcSystem=255, srcComponent=190)
    arm, mode = tx.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), tx.command_long_encode(1, 1, 176, 0, 1, 6,
                                                                                                  0, 0, 0, 0, 0)
    bad = stranger()  # another port: dropped unread, never answered
    for m in (tx.heartbeat_encode(6, 8, 0, 0, 4), arm, mode):
        bad.sendto(m.pack(tx), sim_gcs_addr)
    assert received(bad, 0.5) == []
    for m in (arm, mode, tx.set_actuator_control_target_encode(0, 0, 1, 1, [1.0] * 4 + [0] * 4)):
        gcs.sendto(m.pack(tx), sim_gcs_addr)  # the ground station itself: observe policy
    acks = [m for d in received(gcs, 1.0) for m in parser.parse_buffer(d) or [] if m.get_type() == "COMMAND_ACK"]
    assert sorted((a.command, a.result) for a in acks) == [(176, 2), (400, 2)]  # DENIED
    assert sim.stop() == 0
    rep = json.loads(report.read_text())
    assert not rep["armed"] and rep["mode"] == "AUTO.LOITER"
    gcs_link = rep["links"][1]
    assert (gcs_link["stranger"], gcs_link["refused"], gcs_link["policy"]) == (3, 3, "observe")


def test_forged_vehicle_events_and_states_from_strangers_never_end_the_mission(sim_factory, tmp_path):
    """Forged "Failsafe" STATUSTEXT, a disarmed HEARTBEAT and a state at time_boot_ms = 4e9 at the
    controller's port: before pinning each one ended the mission (the last one with exit 0)."""
    sim = sim_factory()
    log = tmp_path / "log"
    proc = subprocess.Popen([sys.executable, "-m", "rctfc", "control", "--arm", "--connect", sim.connect_url,
                             "mission/hover.yaml", "--duration", "3", "--log-folder", str(log), "--progress"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if line.startswith("PROGRESS") and float(line.split()[1]) >= 0.5:
            break
    port = udp_ports_of(proc.pid)[0]
    tx, bad = ml.MAVLink(None, srcSystem=1, srcComponent=1), stranger()
    forged = [tx.statustext_encode(2, b"Failsafe: offboard lost, landing (AUTO.LAND)"),
              tx.heartbeat_encode(2, 12, 0, 0, 3),
              tx.statustext_encode(2, b"Crash: forged"),
              tx.attitude_quaternion_encode(4_000_000_000, 1, 0, 0, 0, 0, 0, 0),
              tx.local_position_ned_encode(4_000_000_000, 0, 0, -1, 0, 0, 0)]
    for m in forged:
        bad.sendto(m.pack(tx), ("127.0.0.1", port))
    bad.sendto(b"".join(m.pack(tx) for m in forged[3:]), ("127.0.0.1", port))
    out = proc.communicate(timeout=120)[0]
    assert proc.returncode == 0, out
    summary = json.loads((log / "run.json").read_text())["summary"]
    assert 2.99 <= summary["flown_s"] <= 3.01 and summary["failsafes"] == 0 and summary["crash"] is None
    assert summary["control_cycles"] >= 3000
    assert summary["link_counters"]["stranger"] == 6
