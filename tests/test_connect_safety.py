"""Issue 11.3: a vehicle that is not ours. Real simulator and controller processes over UDP, real time.

--arm or the pilot arms; setpoints stream before the offboard mode is asked for; preflight refusals;
--dry-run sends nothing (a real UDP relay records every datagram the controller emits); a geofence
breach hands the vehicle to LAND.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
import time

from conftest import ROOT, recv_until
from pymavlink import mavutil

CONTROL = [sys.executable, "-m", "rctfc", "control"]


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def control(sim_url: str, tmp_path, *args: str, timeout: float = 90) -> subprocess.CompletedProcess:
    return subprocess.run([*CONTROL, "mission/hover.yaml", "--connect", sim_url, "--log-folder",
                           str(tmp_path / "log"), *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def tlog_messages(path):
    log = mavutil.mavlink_connection(str(path), dialect="common")
    out = []
    while (m := log.recv_match()) is not None:
        out.append(m)
    return out


def test_without_arm_it_waits_for_the_pilot_with_setpoints_streaming_first(sim_factory, tmp_path):
    gcs = free_port()
    sim = sim_factory("--realtime", "--gcs", f"udpout:127.0.0.1:{gcs}", "--gcs-policy", "command")  # may arm
    pilot = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs}", source_system=255)
    proc = subprocess.Popen([*CONTROL, "mission/hover.yaml", "--connect", sim.connect_url, "--clock", "fixed",
                             "--duration", "2", "--log-folder", str(tmp_path / "log")], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        hb = recv_until(pilot, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 20)
        time.sleep(4.0)  # far longer than the 1 s pre-stream: a controller that arms itself would have by now
        hb = recv_until(pilot, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 5)
        assert not hb.base_mode & 128, "the controller armed the vehicle without --arm"
        pilot.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)  # the pilot arms
        out, err = proc.communicate(timeout=90)
    finally:
        proc.kill()
        pilot.close()
    assert proc.returncode == 0, out + err
    assert "waiting for the pilot to arm" in err
    info = json.loads((tmp_path / "log" / "run.json").read_text())
    assert info["summary"]["outcome"] == "flown" and info["summary"]["clock"]["clock"] == "fixed"
    msgs = tlog_messages(tmp_path / "log" / "flight.tlog")
    sent = [m for m in msgs if m.get_srcComponent() == 191]
    assert not any(m.get_type() == "COMMAND_LONG" and m.command == 400 for m in sent)  # never armed by us
    mode_at = next(i for i, m in enumerate(sent) if m.get_type() == "COMMAND_LONG" and m.command == 176)
    before = [m for m in sent[:mode_at] if m.get_type() == "SET_ACTUATOR_CONTROL_TARGET"]
    assert len(before) >= 100  # about 1 s of setpoints at 250 Hz (and the wait) before OFFBOARD was asked for


def test_streams_too_slow_are_refused_before_anything_is_armed(sim_factory, tmp_path):
    sim = sim_factory("--realtime", "--control-rate", "20")  # the state comes at 20 Hz
    r = control(sim.connect_url, tmp_path, "--clock", "fixed", "--arm")
    assert r.returncode == 2, r.stdout + r.stderr
    assert "streams too slow: ATTITUDE_QUATERNION at" in r.stderr and "needs >= 125 Hz" in r.stderr
    msgs = tlog_messages(tmp_path / "log" / "flight.tlog")
    assert not any(m.get_type() == "COMMAND_LONG" and m.command in (400, 176) for m in msgs)


def test_ardupilot_refuses_what_it_does_not_take(sim_factory, tmp_path):
    sim = sim_factory("--realtime", "--autopilot", "ardupilot")
    r = control(sim.connect_url, tmp_path / "a", "--output", "attitude", "--arm")
    assert r.returncode == 2, r.stdout + r.stderr
    assert "GUID_OPTIONS = 0 lacks bit 3" in r.stderr
    for sub, profile in (("b", "rotors"), ("c", "px4-actuators")):
        r = control(sim.connect_url, tmp_path / sub, "--output", profile, "--arm")
        assert r.returncode == 2 and f"--output {profile}: ArduPilot does not accept it" in r.stderr, r.stderr
    for sub in ("a", "b", "c"):
        msgs = tlog_messages(tmp_path / sub / "log" / "flight.tlog")
        assert not any(m.get_type() == "COMMAND_LONG" and m.command in (400, 176) for m in msgs)


class Relay:
    """Forwards the simulator's GCS stream to the controller and records every datagram coming back."""

    def __init__(self, node_port: int) -> None:
        self.inbound = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.inbound.bind(("127.0.0.1", 0))
        self.port = self.inbound.getsockname()[1]
        self.outbound = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.outbound.bind(("127.0.0.1", 0))
        self.node = ("127.0.0.1", node_port)
        self.forwarded = 0
        self.received_from_node: list[bytes] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        import select

        while not self.stop.is_set():
            ready, _, _ = select.select([self.inbound, self.outbound], [], [], 0.05)
            for s in ready:
                data, _ = s.recvfrom(65535)
                if s is self.inbound:
                    self.outbound.sendto(data, self.node)
                    self.forwarded += 1
                else:
                    self.received_from_node.append(data)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(2)
        self.inbound.close()
        self.outbound.close()


def test_dry_run_sends_nothing_on_the_wire(sim_factory, tmp_path):
    node_port = free_port()
    relay = Relay(node_port)
    try:
        sim_factory("--realtime", "--gcs", f"udpout:127.0.0.1:{relay.port}")
        r = subprocess.run([*CONTROL, "mission/hover.yaml", "--connect", f"udpin:127.0.0.1:{node_port}",
                            "--dry-run", "--output", "attitude", "--arm"], cwd=ROOT, capture_output=True, text=True,
                           timeout=60)
        time.sleep(0.3)
    finally:
        relay.close()
    assert relay.forwarded > 20, "the relay carried no telemetry: the test would prove nothing"
    assert relay.received_from_node == [], f"--dry-run sent {len(relay.received_from_node)} datagrams"
    out = r.stdout
    assert "vehicle  system 1, PX4" in out and "would send (nothing was sent)" in out, out + r.stderr
    assert "SET_ATTITUDE_TARGET (q^r + thrust) at 100 Hz" in out and "COMMAND_LONG ARM_DISARM arm" in out
    assert "[ok] PX4 takes --output attitude" in out
    assert "[FAIL] hover throttle unknown" in out and r.returncode == 2  # MPC_THR_HOVER is only read on request


def test_dry_run_needs_a_link_the_vehicle_speaks_on(tmp_path):
    r = subprocess.run([*CONTROL, "mission/hover.yaml", "--connect", "udpout:127.0.0.1:9", "--dry-run"],
                       cwd=ROOT, capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "hears nothing until we speak" in r.stderr, r.stderr


def test_geofence_breach_hands_the_vehicle_to_land(sim_factory, tmp_path):
    sim = sim_factory("--realtime")
    r = control(sim.connect_url, tmp_path, "--clock", "fixed", "--arm", "--fence-height", "0.5")
    assert r.returncode == 4, r.stdout + r.stderr
    assert "geofence:" in r.stderr and "switching to PX4 land mode" in r.stderr
    info = json.loads((tmp_path / "log" / "run.json").read_text())["summary"]
    assert info["clock"]["safety_breach"].startswith("geofence: 0.5")
    assert info["clock"]["safety_breach"].endswith("above the start, limit 0.5 m")
    assert 0.5 < info["flown_s"] < 4.0  # the take-off to 1 m passes 0.5 m after about 1.5 s
    pilot_view = tlog_messages(tmp_path / "log" / "flight.tlog")
    modes = [m.custom_mode for m in pilot_view if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
    assert (4 << 16 | 6 << 24) in modes  # AUTO.LAND confirmed by the vehicle


def test_ctrl_c_on_the_fixed_clock_hands_the_vehicle_to_land(sim_factory, tmp_path):
    import signal

    sim = sim_factory("--realtime", "--report", str(tmp_path / "sim.json"))
    proc = subprocess.Popen([*CONTROL, "mission/hover.yaml", "--connect", sim.connect_url, "--clock", "fixed", "--arm",
                             "--progress", "--log-folder", str(tmp_path / "log")], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stdout:  # in the air: past the take-off's first metre
            if line.startswith("PROGRESS") and float(line.split()[1]) >= 3.0:
                break
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130
    info = json.loads((tmp_path / "log" / "run.json").read_text())["summary"]
    assert info["outcome"] == "interrupted" and info["flown_s"] < 10.0
    msgs = tlog_messages(tmp_path / "log" / "flight.tlog")
    sent_land = [m for m in msgs
                 if m.get_type() == "COMMAND_LONG" and m.command == 176 and (m.param2, m.param3) == (4, 6)]
    acks = [m for m in msgs if m.get_type() == "COMMAND_ACK" and m.command == 176]
    assert sent_land and acks and acks[-1].result == 0  # asked for AUTO.LAND, accepted
    time.sleep(0.5)
    sim.stop()
    report = json.loads((tmp_path / "sim.json").read_text())
    assert report["mode"] == "AUTO.LAND" and not report["crash"], report["mode"]  # the autopilot is landing
