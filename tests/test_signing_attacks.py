"""Issue 9.2: signing that holds. The four attacks on pymavlink's own replay state, each of which
worked before (`ReplayGuard` keeps the state per link, updates it only after the signature verifies,
survives parser resets and restarts, and bounds time stamps ahead of the wall clock)."""

from __future__ import annotations

import json
import subprocess
import sys
import time

from conftest import ROOT
from netutil import stranger, udp_ports_of
from pymavlink.dialects.v20 import common as ml

from rctfc.link import SIGNING_AHEAD_S, open_link, parse_signing_key, signing_timestamp

KEY = parse_signing_key("correct horse battery staple")


def signed_pair():
    """A udpin 'vehicle' claimed by a signed 'controller'; returns (vehicle, controller, captured packets)."""
    vehicle = open_link("udpin:127.0.0.1:0", 1, 1, KEY)
    ctrl = open_link(vehicle.local_url, 1, 191, KEY)
    captured: list[bytes] = []
    ctrl.tap = lambda outgoing, p: captured.append(bytes(p)) if outgoing else None
    ctrl.send(ctrl.mav.heartbeat_encode(18, 8, 0, 0, 4))
    ctrl.send(ctrl.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    got = vehicle.recv(2.0) + vehicle.recv(2.0)
    assert [m.get_type() for m in got] == ["HEARTBEAT", "COMMAND_LONG"]
    return vehicle, ctrl, captured


def test_our_signing_time_stamp_follows_the_wall_clock():
    vehicle, ctrl, captured = signed_pair()
    stamp = int.from_bytes(captured[-1][-12:-6], "little")
    assert abs(stamp - signing_timestamp()) < 2e5  # within 2 s of now, in 10 us units since 2015
    assert signing_timestamp(1420070400 + 1.0) == 100_000


def test_truncated_datagram_does_not_reset_the_replay_state():
    vehicle, ctrl, captured = signed_pair()
    ctrl.send_bytes(b"\xfd\x09\x00")  # a new parser follows
    ctrl.send_bytes(captured[1])  # the captured ARM again
    assert vehicle.recv(1.0) == [] and vehicle.recv(1.0) == []
    assert vehicle.counters.bad_crc == 1 and vehicle.counters.replay == 1


def test_restarted_endpoint_refuses_what_was_captured_before():
    vehicle, ctrl, captured = signed_pair()
    vehicle.close()
    restarted = open_link("udpin:127.0.0.1:0", 1, 1, KEY)
    raw = stranger()
    for p in captured:
        raw.sendto(p, restarted.sock.getsockname())
    assert restarted.recv(1.0) == [] and restarted.recv(1.0) == []
    assert restarted.counters.replay == 2 and not restarted.gate.claimed


def test_forged_far_future_time_stamp_with_a_bad_signature_does_not_lock_out_the_peer():
    vehicle, ctrl, captured = signed_pair()
    forged = bytearray(captured[1])
    forged[-12:-6] = (2**48 - 1).to_bytes(6, "little")
    forged[-6:] = b"garbag"
    ctrl.send_bytes(bytes(forged))
    assert vehicle.recv(1.0) == [] and vehicle.counters.bad_signature == 1
    ctrl.send(ctrl.mav.command_long_encode(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0))
    assert [m.get_type() for m in vehicle.recv(1.0)] == ["COMMAND_LONG"]  # the real peer is still heard


def test_correctly_signed_far_future_time_stamp_is_refused():
    vehicle, ctrl, captured = signed_pair()
    ctrl.mav.signing.timestamp = signing_timestamp() + int(3600e5)  # one hour ahead, signed with the key
    ctrl.send_bytes(ctrl.mav.command_long_encode(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0).pack(ctrl.mav))
    assert vehicle.recv(1.0) == [] and vehicle.counters.future == 1
    ctrl.mav.signing.timestamp = signing_timestamp() + int(0.5 * SIGNING_AHEAD_S * 1e5)  # within the window
    ctrl.send_bytes(ctrl.mav.command_long_encode(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0).pack(ctrl.mav))
    assert [m.get_type() for m in vehicle.recv(1.0)] == ["COMMAND_LONG"]


def test_signed_flight_survives_replays_and_poison_at_both_ports(sim_factory, tmp_path):
    """Replayed captured frames, a poisoning frame (forged source, time stamp 2^48-1, garbage signature)
    and a truncated datagram, sent at the simulator and at the controller during a signed flight."""
    keyfile = tmp_path / "key"
    keyfile.write_text(KEY.hex())
    keyfile.chmod(0o600)
    report = tmp_path / "sim.json"
    sim = sim_factory("--signing-key-file", str(keyfile), "--report", str(report))
    log = tmp_path / "log"
    proc = subprocess.Popen([sys.executable, "-m", "rctfc", "control", "--arm", "--connect", sim.connect_url,
                             "mission/hover.yaml", "--duration", "3", "--log-folder", str(log), "--progress",
                             "--signing-key-file", str(keyfile)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if line.startswith("PROGRESS") and float(line.split()[1]) >= 0.5:
            break
    tx = ml.MAVLink(None, srcSystem=1, srcComponent=191)
    tx.signing.secret_key, tx.signing.sign_outgoing, tx.signing.timestamp = b"x" * 32, True, 2**48 - 1
    poison = [tx.command_long_encode(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0).pack(tx)]
    tx.srcComponent = 1
    poison.append(tx.heartbeat_encode(2, 12, 0, 0, 3).pack(tx))
    sim_port = int(sim.connect_url.rsplit(":", 1)[1])
    ctrl_port = udp_ports_of(proc.pid)[0]
    bad = stranger()
    time.sleep(0.2)
    for port in (sim_port, ctrl_port):
        for p in [*poison, b"\xfd\x09\x00"]:
            bad.sendto(p, ("127.0.0.1", port))
    out = proc.communicate(timeout=120)[0]
    assert proc.returncode == 0, out
    summary = json.loads((log / "run.json").read_text())["summary"]
    assert 2.99 <= summary["flown_s"] <= 3.01 and summary["failsafes"] == 0
    assert summary["link_counters"]["stranger"] == 3
    # Replay the flight's own signed ARM and OFFBOARD from the .tlog at the (still running) simulator.
    from pymavlink import mavutil

    tlog = mavutil.mavlink_connection(str(log / "flight.tlog"), dialect="common")
    cmds = [bytes(m.get_msgbuf()) for m in iter(lambda: tlog.recv_match(type="COMMAND_LONG"), None)]
    assert cmds and all(c[2] & 1 for c in cmds)  # signed
    for c in cmds:
        bad.sendto(c, ("127.0.0.1", sim_port))
    time.sleep(0.3)
    assert sim.stop() == 0
    rep = json.loads(report.read_text())
    # The controller left the vehicle landing; the replayed OFFBOARD would have switched it back.
    assert rep["mode"] == "AUTO.LAND" and rep["failsafes"] == 0 and rep["link_counters"]["bad_signature"] == 0
    assert rep["link_counters"]["stranger"] == 3 + len(cmds)
