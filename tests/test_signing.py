"""MAVLink 2 signing: with a key, only packets signed with it can command the simulated vehicle."""

from __future__ import annotations

import json
import subprocess
import sys
import time

from conftest import ROOT, only_flight
from pymavlink import mavutil

from rctfc.link import open_link, parse_signing_key

KEY = "correct horse battery staple"


def test_signing_key_forms():
    hexkey = "00" * 31 + "ff"
    assert parse_signing_key(hexkey) == bytes(31) + b"\xff"
    assert len(parse_signing_key(KEY)) == 32 and parse_signing_key(KEY) != parse_signing_key(KEY + "!")


def test_signed_controller_flies_a_signed_vehicle(sim_factory, tmp_path):
    report = tmp_path / "sim.json"
    sim = sim_factory("--signing-key", KEY, "--report", str(report))
    r = subprocess.run([sys.executable, "-m", "rctfc", "control", "--arm", "--connect", sim.connect_url,
                        "mission/hover.yaml", "--duration", "2", "--signing-key", KEY,
                        "--log-dir", str(tmp_path / "log")],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    sim.stop()
    rep = json.loads(report.read_text())
    assert rep["signed"] and rep["counters"]["steps"] >= 2000 and rep["counters"]["bad_data"] == 0
    # What the vehicle sent was signed: the controller's .tlog holds signed packets (13-byte signature).
    log = mavutil.mavlink_connection(str(only_flight(tmp_path / "log") / "flight.tlog"), dialect="common")
    log.setup_signing(parse_signing_key(KEY), sign_outgoing=False)
    kinds = {(m.get_srcComponent(), m.get_type()): m.get_signed()
             for m in iter(lambda: log.recv_match(type=["ATTITUDE_QUATERNION", "SET_ACTUATOR_CONTROL_TARGET"]), None)}
    assert kinds == {(1, "ATTITUDE_QUATERNION"): True, (191, "SET_ACTUATOR_CONTROL_TARGET"): True}


def _try_to_command(sim_url: str, key: bytes | None) -> tuple[bool, int]:
    """Arm and step as a stray sender; returns (got an ACK, last state time stamp)."""
    link = open_link(sim_url, 1, 191, key)
    try:
        link.send(link.mav.heartbeat_encode(18, 8, 0, 0, 4))
        link.send(link.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        acked, t_ms = False, -1
        start = time.monotonic()
        deadline, offboard_at = start + 1.5, start + 0.7  # OFFBOARD after 0.7 s of setpoints (PX4's rule)
        while time.monotonic() < deadline:
            if offboard_at is not None and time.monotonic() > offboard_at:
                link.send(link.mav.command_long_encode(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0))
                offboard_at = None
            for m in link.recv(0.05):
                if m.get_type() == "COMMAND_ACK":
                    acked = True
                elif m.get_type() == "LOCAL_POSITION_NED":
                    t_ms = m.time_boot_ms
                    link.send(link.mav.set_actuator_control_target_encode(t_ms * 1000, 0, 1, 1, [0.5] * 4 + [0] * 4))
        return acked, t_ms
    finally:
        link.close()


def test_unsigned_or_wrongly_signed_senders_cannot_command(sim_factory, tmp_path):
    report = tmp_path / "sim.json"
    sim = sim_factory("--signing-key", KEY, "--report", str(report))
    # Unsigned: no ACK, and the vehicle does not even answer it (a stray sender never becomes the peer).
    assert _try_to_command(sim.connect_url, None) == (False, -1)
    assert _try_to_command(sim.connect_url, parse_signing_key("wrong key")) == (False, -1)  # can't even read
    sim.stop()
    rep = json.loads(report.read_text())
    # Both senders sent a HEARTBEAT and an arm command, all four dropped as bad data.
    assert not rep["armed"] and rep["counters"]["steps"] == 0 and rep["counters"]["bad_data"] >= 4


def test_signed_sender_is_accepted(sim_factory):
    sim = sim_factory("--signing-key", KEY)
    acked, t_ms = _try_to_command(sim.connect_url, parse_signing_key(KEY))
    assert acked and t_ms > 100
