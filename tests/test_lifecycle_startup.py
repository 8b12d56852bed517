"""Start-up inside lockstep and PX4's "setpoints before OFFBOARD" rule (issue 10.1), with real processes."""

from __future__ import annotations

import json
import time

from conftest import ROOT, fly_lossy_paper, recv_until
from pymavlink import mavutil

from sim.autopilot import OffboardRule, OffboardSignal


def peer(url: str):
    conn = mavutil.mavlink_connection(url, source_system=1, source_component=191, dialect="common")
    conn.mav.heartbeat_send(18, 8, 0, 0, 4)
    return conn


def command(conn, cmd: int, *params: float):
    conn.mav.command_long_send(1, 1, cmd, 0, *(list(params) + [0.0] * (7 - len(params))))
    return recv_until(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd)


def stream(conn, wall_s: float, c: float = 0.3) -> list[int]:
    """Answer every state for wall_s with a setpoint for it; the state stamps seen."""
    stamps, end = [], time.monotonic() + wall_s
    while time.monotonic() < end:
        m = conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.1)
        if m is not None:
            stamps.append(m.time_boot_ms)
            conn.mav.set_actuator_control_target_send(m.time_boot_ms * 1000, 0, 1, 1, [c] * 4 + [0] * 4)
    return stamps


def test_offboard_rule_is_a_pure_piece():
    sig = OffboardSignal(OffboardRule(min_rate_hz=2.0, min_stream_s=0.5))
    assert "no setpoints" in sig.refusal(0.0)
    for k in range(6):
        sig.setpoint(0.1 * k)
    assert sig.refusal(0.5) is None
    assert "no setpoints" in sig.refusal(1.2)  # 0.7 s since the last: the stream has stopped
    sig.setpoint(2.0)  # a new stream starts
    assert "stream 0.10s < 0.5s" in sig.refusal(2.1)
    assert OffboardSignal(None).refusal(0.0) is None  # personalities without the rule (ArduPilot GUIDED)


def test_offboard_is_denied_without_a_setpoint_stream_and_time_stays_frozen(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    assert command(conn, 400, 1).result == 0  # armed
    assert command(conn, 176, 1, 6).result == mavutil.mavlink.MAV_RESULT_DENIED
    txt = recv_until(conn, lambda m: m.get_type() == "STATUSTEXT" and m.text.startswith("Offboard denied"))
    assert "2 Hz" in txt.text
    # Armed, streaming but not yet in OFFBOARD, for longer than the link timeout: time does not move.
    assert set(stream(conn, 1.5)) == {0}
    assert command(conn, 176, 1, 6).result == 0  # now the stream has lasted long enough
    assert set(stream(conn, 0.3)) != {0}  # the first setpoint in OFFBOARD starts the clock


def test_realtime_air_start_is_held_by_the_autopilot_until_the_controller_comes(sim_factory):
    sim = sim_factory("--scenario", "paper", "--realtime")  # free air, no ground: used to free-fall
    conn = peer(sim.connect_url)
    time.sleep(1.5)
    hb = recv_until(conn, lambda m: m.get_type() == "HEARTBEAT")
    assert hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED  # armed at boot, in its hold mode
    assert (hb.custom_mode >> 16) & 0xFF == 4
    # The hold controller knows only the nominal plant (40 % light): it sags, then its integrator recovers.
    pos = recv_until(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.time_boot_ms > 1500)
    assert abs(pos.z) < 1.0  # 1.5 s of free fall would be 11 m
    pos = recv_until(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.time_boot_ms > 4000, timeout_s=10)
    assert abs(pos.z) < 0.2 and abs(pos.vz) < 0.3


def test_lockstep_is_bit_identical_from_t0_at_20_and_30_percent_loss(sim_factory, tmp_path):
    """Before, start-up free-ran while OFFBOARD was being requested: 20 % loss cost 0.226 m in z at t = 0.15 s."""
    ref_csv, _ = fly_lossy_paper(sim_factory, tmp_path, "0", 0.6)
    for drop in ("0.2", "0.3"):
        csv, rep = fly_lossy_paper(sim_factory, tmp_path, drop, 0.6)
        assert rep["counters"]["dropped"] > 150 and rep["counters"]["resends"] > 150
        rows, ref_rows = csv.splitlines(), ref_csv.splitlines()
        assert rows[1].startswith("0,")  # the first row after the header is t = 0
        assert rows == ref_rows, drop


def test_controller_retries_offboard_while_denied(sim_factory, tmp_path):
    """A controller that asks too early is DENIED and asks again while streaming; the flight still starts."""
    from rctfc.control import make_controller
    from rctfc.mission import load_mission
    from rctfc.node.cli import fly_node
    from rctfc.node.offboard import NodeConfig
    from sim.scenario import load_scenario

    sim = sim_factory()
    cfg = NodeConfig(link_url=sim.connect_url, offboard_stream_s=0.1, log_dir=tmp_path)
    nominal = load_scenario("nominal").nominal
    code = fly_node(cfg, make_controller("rct", nominal, 1000), load_mission(ROOT / "mission/hover.yaml").trajectory,
                    max_time_s=1.0, quiet=True)
    assert code == 0
    summary = json.loads((tmp_path / "run.json").read_text())["summary"]
    assert summary["outcome"] == "flown"
    assert any(e.startswith("Offboard denied") for e in summary["events"]), summary["events"]


class _AckLateVehicle:
    """A scripted PX4-like lockstep vehicle on real UDP (pymavlink): frozen at t = 0 until armed in OFFBOARD,
    but it steps on the first setpoint after DO_SET_MODE OFFBOARD and sends that command's ACK only after
    one more step: the order a lost or delayed COMMAND_ACK gives with the real simulator."""

    OFFBOARD, LAND, HOLD = 6 << 16, (4 << 16) | (6 << 24), (4 << 16) | (3 << 24)

    def __init__(self) -> None:
        import threading

        self.conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=1, source_component=1,
                                               dialect="common")
        self.port = self.conn.port.getsockname()[1]
        self.t_ms, self.armed, self.mode, self.pending = 0, False, self.HOLD, False
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _send_state(self) -> None:
        mav = self.conn.mav
        mav.attitude_quaternion_send(self.t_ms, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        mav.local_position_ned_send(self.t_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def _heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(2, 12, 1 | (128 if self.armed else 0), self.mode, 4)

    def _run(self) -> None:
        next_hb = next_state = 0.0
        while not self.stop.is_set():
            now = time.monotonic()
            if now >= next_hb and self.conn.clients:
                self._heartbeat()
                next_hb = now + 0.5
            if now >= next_state and self.conn.clients:
                self._send_state()  # the frozen state, re-sent
                next_state = now + 0.02
            m = self.conn.recv_match(blocking=True, timeout=0.005)
            if m is None:
                continue
            kind = m.get_type()
            if kind == "COMMAND_LONG":
                if m.command == 176 and int(m.param2) == 6:
                    self.pending = True  # accepted, but the ACK comes late
                    continue
                if m.command == 400:
                    self.armed = m.param1 > 0.5
                elif m.command == 176:
                    self.mode = (int(m.param2) << 16) | (int(m.param3) << 24)
                self.conn.mav.command_ack_send(m.command, 0)
                self._heartbeat()
            elif kind == "SET_ACTUATOR_CONTROL_TARGET" and m.time_usec // 1000 == self.t_ms and self.armed \
                    and (self.pending or self.mode == self.OFFBOARD):
                self.t_ms += 1  # one lockstep step on the command for the current state
                self._send_state()
                next_state = time.monotonic() + 0.02
                if self.pending and self.t_ms == 2:
                    self.pending, self.mode = False, self.OFFBOARD
                    self.conn.mav.command_ack_send(176, 0)
                    self._heartbeat()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5)
        self.conn.close()


def test_mission_starts_at_the_state_the_simulator_stepped_from_when_the_ack_comes_late(tmp_path):
    """The simulator steps on the controller's answer to the frozen state as soon as it accepts OFFBOARD; when
    its ACK arrives after that step, the mission still starts at t = 0 with that answer as its first cycle
    (before: the mission clock started one state later, and 20-30 % loss broke the bit-identity now and then)."""
    from rctfc.control import make_controller
    from rctfc.mission import load_mission
    from rctfc.node.cli import fly_node
    from rctfc.node.offboard import NodeConfig
    from sim.scenario import load_scenario

    vehicle = _AckLateVehicle()
    try:
        cfg = NodeConfig(link_url=f"udpout:127.0.0.1:{vehicle.port}", offboard_stream_s=0.1, log_dir=tmp_path)
        nominal = load_scenario("nominal").nominal
        fly_node(cfg, make_controller("rct", nominal, 1000), load_mission(ROOT / "mission/hover.yaml").trajectory,
                 max_time_s=0.02, quiet=True)
    finally:
        vehicle.close()
    summary = json.loads((tmp_path / "run.json").read_text())["summary"]
    rows = (tmp_path / "flight.csv").read_text().splitlines()[1:]
    assert summary["mission_start_vehicle_s"] == 0.0, summary
    assert rows[0].startswith("0,") and rows[1].startswith("0.001,"), rows[:2]
