"""Loopback UDP tests: the real simulator process against a pymavlink (mavutil) peer."""

from __future__ import annotations

import json
import math
import signal
import socket
import time

import pytest
from conftest import recv_until
from pymavlink import mavutil

HOVER_C = (614.0 / 1100.0) ** 2


def peer(url: str):
    conn = mavutil.mavlink_connection(url, source_system=1, source_component=191, dialect="common")
    conn.mav.heartbeat_send(18, 8, 0, 0, 4)  # MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID
    return conn


def command(conn, cmd: int, *params: float):
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(1, 1, cmd, 0, *p)
    return recv_until(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd)


def arm_offboard(conn):
    """Arm, stream setpoints for the (frozen) state as PX4 requires before OFFBOARD, switch to OFFBOARD."""
    assert command(conn, 400, 1).result == 0
    end = time.monotonic() + 0.6
    while time.monotonic() < end:
        if (m := conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.05)) is not None:
            actuate(conn, m.time_boot_ms)
    assert command(conn, 176, 1, 6).result == 0


def next_state(conn, timeout_s: float = 5.0):
    return recv_until(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED", timeout_s)


def actuate(conn, t_ms: int, c: float = HOVER_C, target=(1, 1), controls=None):
    conn.mav.set_actuator_control_target_send(t_ms * 1000, 0, target[0], target[1],
                                              controls or [c, c, c, c, 0, 0, 0, 0])


def after(conn, t_ms: int):
    """The next state message whose time stamp differs from t_ms (i.e. the step happened)."""
    return recv_until(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.time_boot_ms != t_ms)


def step(conn, t_ms: int, **kw) -> int:
    actuate(conn, t_ms, **kw)
    return after(conn, t_ms).time_boot_ms


def test_heartbeat_identifies_a_px4_quadrotor(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    hb = recv_until(conn, lambda m: m.get_type() == "HEARTBEAT")
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert hb.type == mavutil.mavlink.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
    assert hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED == 0
    assert (hb.custom_mode >> 16) & 0xFF == 4  # AUTO (LOITER) at boot


def test_arm_and_offboard_are_acked_and_shown_in_heartbeat(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    arm_offboard(conn)
    hb = recv_until(conn, lambda m: m.get_type() == "HEARTBEAT" and m.base_mode & 128)
    assert (hb.custom_mode >> 16) & 0xFF == 6  # OFFBOARD
    assert command(conn, 12345).result == mavutil.mavlink.MAV_RESULT_UNSUPPORTED  # every command is acked


def test_lockstep_steps_one_period_per_command_and_never_twice(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    s0 = next_state(conn)
    assert s0.time_boot_ms == 0
    arm_offboard(conn)  # time runs from the first setpoint in OFFBOARD
    stamps = []
    t = 0
    for _ in range(50):
        t = step(conn, t)
        stamps.append(t)
    assert stamps == list(range(1, 51))  # 1 kHz control: exactly one millisecond per command
    # A duplicated (stale) command must not step again: only re-sent states of t = 50 ms follow.
    actuate(conn, 49)
    actuate(conn, 49)
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:
        m = conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.05)
        if m is not None:
            assert m.time_boot_ms == 50
    actuate(conn, 50)
    assert after(conn, 50).time_boot_ms == 51


def test_lost_reply_does_not_hang_the_loop_state_is_resent(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    first = next_state(conn)
    again = next_state(conn, timeout_s=1.0)  # no command sent: the simulator re-sends the same state
    assert again.time_boot_ms == first.time_boot_ms == 0


def test_bad_commands_are_rejected_counted_and_never_applied(sim_factory, tmp_path):
    report = tmp_path / "report.json"
    sim = sim_factory("--report", str(report))
    conn = peer(sim.connect_url)
    next_state(conn)
    actuate(conn, 0, controls=[math.nan, 0.5, 0.5, 0.5, 0, 0, 0, 0])
    actuate(conn, 0, controls=[1.5, 0.5, 0.5, 0.5, 0, 0, 0, 0])
    actuate(conn, 0, controls=[-0.1, 0.5, 0.5, 0.5, 0, 0, 0, 0])
    actuate(conn, 0, target=(7, 1))
    actuate(conn, 0, target=(1, 42))
    # None of them stepped the clock; the SYS_STATUS comm error counter shows the rejections.
    st = recv_until(conn, lambda m: m.get_type() == "SYS_STATUS" and m.errors_comm >= 5)
    assert st.errors_comm == 5
    assert next_state(conn).time_boot_ms == 0
    assert sim.stop() == 0
    counters = json.loads(report.read_text())["counters"]
    assert counters["rejected_non_finite"] == 1
    assert counters["rejected_range"] == 2
    assert counters["rejected_target"] == 2
    assert counters["steps"] == 0


def test_disarmed_rotors_stay_stopped_whatever_arrives(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    arm_offboard(conn)
    t = step(conn, 0, c=0.0)  # the clock has started; disarm on the ground, then command full throttle
    assert command(conn, 400, 0).result == 0
    for _ in range(200):
        t = step(conn, t, c=1.0)
    act = recv_until(conn, lambda m: m.get_type() == "ACTUATOR_CONTROL_TARGET")
    assert list(act.controls[:4]) == [0.0, 0.0, 0.0, 0.0]
    s = next_state(conn)
    assert s.z == 0.0 and s.vz == 0.0  # still on the ground


def test_failsafe_on_ground_disarms_with_statustext(sim_factory):
    sim = sim_factory("--link-timeout", "0.2")
    conn = peer(sim.connect_url)
    arm_offboard(conn)
    step(conn, 0)  # one setpoint in OFFBOARD starts the clock; then silence
    txt = recv_until(conn, lambda m: m.get_type() == "STATUSTEXT" and "Failsafe" in m.text, timeout_s=5)
    assert "disarming" in txt.text
    hb = recv_until(conn, lambda m: m.get_type() == "HEARTBEAT")
    assert hb.base_mode & 128 == 0


def test_a_controller_that_is_only_behind_keeps_lockstep(sim_factory, tmp_path):
    """Valid setpoints for an older state (a controller behind, e.g. on a loaded machine) are proof of life:
    for six times the link timeout the clock stays frozen, with no fallback to free running and no
    failsafe; silence then starts free running as before."""
    report = tmp_path / "sim.json"
    sim = sim_factory("--link-timeout", "0.2", "--report", str(report))
    conn = peer(sim.connect_url)
    arm_offboard(conn)
    t = step(conn, 0)  # the clock has started; now answer only the state before the current one
    end, newest, heartbeats = time.monotonic() + 1.2, t, []  # 6x the link timeout; >= 1 heartbeat (1 Hz)
    while time.monotonic() < end:
        actuate(conn, 0)
        while (m := conn.recv_match(type=["LOCAL_POSITION_NED", "HEARTBEAT"], blocking=True, timeout=0.02)):
            if m.get_type() == "HEARTBEAT":
                heartbeats.append((m.base_mode & 128, (m.custom_mode >> 16) & 0xFF))
            else:
                newest = max(newest, m.time_boot_ms)
    assert newest == t  # frozen: nothing stepped
    assert heartbeats and set(heartbeats) == {(128, 6)}  # armed, still OFFBOARD: no failsafe
    recv_until(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.time_boot_ms > t + 50, timeout_s=5)
    assert sim.stop() == 0
    counters = json.loads(report.read_text())["counters"]
    assert counters["stale_commands"] >= 40 and counters["free_run_steps"] > 0  # silence: free running


def test_failsafe_in_the_air_lands(sim_factory):
    sim = sim_factory("--scenario", "paper", "--link-timeout", "0.2")
    conn = peer(sim.connect_url)
    arm_offboard(conn)
    step(conn, 0)  # one setpoint in OFFBOARD starts the clock; then silence
    txt = recv_until(conn, lambda m: m.get_type() == "STATUSTEXT" and "Failsafe" in m.text, timeout_s=5)
    assert "landing" in txt.text
    hb = recv_until(conn, lambda m: m.get_type() == "HEARTBEAT" and m.base_mode & 128)
    assert ((hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF) == (4, 6)  # AUTO.LAND
    assert hb.system_status == mavutil.mavlink.MAV_STATE_CRITICAL


def _udp_listener() -> tuple[socket.socket, int]:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    return s, s.getsockname()[1]


def test_set_message_interval_changes_a_stream(sim_factory):
    sim = sim_factory("--realtime")
    conn = peer(sim.connect_url)
    assert command(conn, 511, 30, 50_000).result == 0  # ATTITUDE every 50 ms
    conn.mav.command_long_send(1, 1, 510, 0, 30, 0, 0, 0, 0, 0, 0)
    iv = recv_until(conn, lambda m: m.get_type() == "MESSAGE_INTERVAL")
    assert (iv.message_id, iv.interval_us) == (30, 50_000)
    recv_until(conn, lambda m: m.get_type() == "ATTITUDE")
    stamps = [recv_until(conn, lambda m: m.get_type() == "ATTITUDE").time_boot_ms for _ in range(5)]
    assert all(b - a == 50 for a, b in zip(stamps, stamps[1:], strict=False))
    assert command(conn, 511, 30, -1).result == 0  # disabled
    time.sleep(0.1)
    while conn.recv_match(blocking=False) is not None:
        pass
    deadline = time.monotonic() + 0.5
    while time.monotonic() < deadline:
        m = conn.recv_match(blocking=True, timeout=0.05)
        assert m is None or m.get_type() != "ATTITUDE"
    assert command(conn, 511, 999, 1000).result == mavutil.mavlink.MAV_RESULT_UNSUPPORTED


def test_gcs_output_sees_state_commands_and_forwarded_setpoints(sim_factory):
    gsock, gport = _udp_listener()
    sim = sim_factory("--gcs", f"udpout:127.0.0.1:{gport}")
    conn = peer(sim.connect_url)
    arm_offboard(conn)
    t = 0
    for _ in range(100):
        conn.mav.position_target_local_ned_send(t, 1, 0xFF8, 0.5, -0.25, -1.0, 0, 0, 0, 0, 0, 0, 0, 0)
        t = step(conn, t, c=0.4)
    gcs = mavutil.mavlink.MAVLink(None)
    seen: dict[str, object] = {}
    gsock.settimeout(2.0)
    deadline = time.monotonic() + 3
    while time.monotonic() < deadline and not ({"HEARTBEAT", "POSITION_TARGET_LOCAL_NED"} <= seen.keys()
                                               and seen.get("ACTUATOR_CONTROL_TARGET", 0)):
        for m in gcs.parse_buffer(gsock.recv(65535)) or []:
            if m.get_type() != "ACTUATOR_CONTROL_TARGET" or m.time_usec >= 50_000:
                seen[m.get_type()] = m
    gsock.close()
    pt = seen["POSITION_TARGET_LOCAL_NED"]
    assert (pt.get_srcSystem(), pt.get_srcComponent()) == (1, 191)  # forwarded unchanged from the controller
    assert (pt.x, pt.y, pt.z) == (0.5, -0.25, -1.0)
    assert [round(c, 6) for c in seen["ACTUATOR_CONTROL_TARGET"].controls[:4]] == [0.4] * 4


def test_timesync_and_ping_are_answered(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    conn.mav.timesync_send(0, 123456789)
    ts = recv_until(conn, lambda m: m.get_type() == "TIMESYNC")
    assert ts.ts1 == 123456789 and ts.tc1 > 0
    conn.mav.ping_send(42, 7, 0, 0)
    pg = recv_until(conn, lambda m: m.get_type() == "PING")
    assert (pg.time_usec, pg.seq, pg.target_system, pg.target_component) == (42, 7, 1, 191)


def _fly_fixed_sequence(sim_factory, n: int) -> list[tuple]:
    sim = sim_factory("--scenario", "paper")
    conn = peer(sim.connect_url)
    arm_offboard(conn)
    states = []
    t = 0
    for k in range(n):
        c = HOVER_C * 1.4 * (1.0 + 0.05 * math.sin(0.01 * k))
        conn.mav.set_actuator_control_target_send(t * 1000, 0, 1, 1, [c, c * 1.01, c, c * 0.99, 0, 0, 0, 0])
        s = after(conn, t)
        states.append((s.time_boot_ms, s.x, s.y, s.z, s.vx, s.vy, s.vz))
        t = s.time_boot_ms
    sim.stop()
    return states


def test_lockstep_is_bit_identical_across_runs(sim_factory):
    a = _fly_fixed_sequence(sim_factory, 300)
    b = _fly_fixed_sequence(sim_factory, 300)
    assert a == b
    assert a[-1][3] != 0.0  # the vehicle really moved (disturbances act in free air)


def test_sigint_and_sigterm_stop_cleanly(sim_factory):
    for sig in (signal.SIGINT, signal.SIGTERM):
        sim = sim_factory()
        time.sleep(0.2)
        assert sim.stop(sig) == 0
        assert "stopped at" in sim.output


def test_duration_stops_the_simulator(sim_factory):
    sim = sim_factory("--duration", "0.05")
    conn = peer(sim.connect_url)
    arm_offboard(conn)
    t = 0
    while sim.proc.poll() is None and t < 50:
        actuate(conn, t)
        m = conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.5)
        t = m.time_boot_ms if m is not None else t
    assert sim.proc.wait(timeout=5) == 0
    assert t == 50


def test_bad_scenario_is_a_one_line_error():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "sim", "--scenario", "no_such_scenario"], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1
    assert "no_such_scenario" in r.stderr


def test_failsafe_landing_touches_down_softly_and_disarms(sim_factory, tmp_path):
    report = tmp_path / "report.json"
    sim = sim_factory("--link-timeout", "0.2", "--report", str(report))
    conn = peer(sim.connect_url)
    arm_offboard(conn)
    t = 0
    for _ in range(500):  # climb for 0.5 s, then go silent
        t = step(conn, t, c=0.42)
    assert after(conn, -1).z < -0.2
    txt = recv_until(conn, lambda m: m.get_type() == "STATUSTEXT" and "Failsafe" in m.text)
    assert "landing" in txt.text
    recv_until(conn, lambda m: m.get_type() == "STATUSTEXT" and "Disarmed (landed)" in m.text, timeout_s=20)
    assert sim.stop() == 0
    rep = json.loads(report.read_text())
    assert rep["crash"] is None and rep["failsafes"] == 1
    assert abs(rep["position_ned_m"][2]) < 1e-6  # on the ground


def test_realtime_holds_late_commands_and_counts_them(sim_factory, tmp_path):
    report = tmp_path / "report.json"
    sim = sim_factory("--realtime", "--report", str(report))
    conn = peer(sim.connect_url)
    arm_offboard(conn)
    first = next_state(conn)  # steps count as late from here (armed in OFFBOARD)
    start = time.monotonic()
    n = 0
    while time.monotonic() - start < 1.0:  # answer only every 10th state: the rest are held
        s = next_state(conn)
        n += 1
        if n % 10 == 0:
            actuate(conn, s.time_boot_ms, c=0.42)
    climbing = next_state(conn)
    assert sim.stop() == 0
    rep = json.loads(report.read_text())
    assert climbing.z < -0.05 and climbing.vz < -0.2  # the held command kept lifting the vehicle
    steps = rep["counters"]["steps"]
    in_offboard = climbing.time_boot_ms - first.time_boot_ms  # 1 kHz: one step per ms
    assert 0.8 * in_offboard < rep["counters"]["late"] < steps
    assert rep["sim_time_s"] == pytest.approx(rep["wall_time_s"], rel=0.2)  # paced by the wall clock


def test_sequence_numbers_advance_per_packet(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    seqs = [recv_until(conn, lambda m: True).get_seq() for _ in range(20)]
    assert all((b - a) % 256 == 1 for a, b in zip(seqs, seqs[1:], strict=False)), seqs


def test_rearming_after_an_automatic_landing_does_not_disarm_at_once(sim_factory):
    sim = sim_factory("--link-timeout", "0.2")
    conn = peer(sim.connect_url)
    assert command(conn, 176, 1, 4, 6).result == 0  # AUTO.LAND while on the ground
    assert command(conn, 400, 1).result == 0
    recv_until(conn, lambda m: m.get_type() == "HEARTBEAT" and m.base_mode & 128)
    time.sleep(1.5)  # free running: a LAND mode would have disarmed after 0.5 s on the ground
    hb = recv_until(conn, lambda m: m.get_type() == "HEARTBEAT")
    assert hb.base_mode & 128
    assert ((hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF) == (4, 3)  # AUTO.LOITER


def test_stream_rates_from_the_command_line(sim_factory):
    sim = sim_factory("--realtime", "--stream-rate", "ATTITUDE=50", "--stream-rate", "vfr_hud=0")
    conn = peer(sim.connect_url)
    recv_until(conn, lambda m: m.get_type() == "ATTITUDE")
    stamps = [recv_until(conn, lambda m: m.get_type() == "ATTITUDE").time_boot_ms for _ in range(5)]
    assert all(b - a == 20 for a, b in zip(stamps, stamps[1:], strict=False))
    conn.mav.command_long_send(1, 1, 510, 0, 74, 0, 0, 0, 0, 0, 0)  # VFR_HUD disabled
    assert recv_until(conn, lambda m: m.get_type() == "MESSAGE_INTERVAL").interval_us == -1


def test_bad_stream_rate_is_a_one_line_error():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "sim", "--stream-rate", "NOPE=5"], capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 2 and "--stream-rate 'NOPE=5'" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_realtime_speed_factor_paces_sim_time(sim_factory, tmp_path):
    report = tmp_path / "report.json"
    sim = sim_factory("--realtime", "--speed", "3", "--report", str(report))
    time.sleep(1.5)
    assert sim.stop() == 0
    rep = json.loads(report.read_text())
    assert rep["sim_time_s"] / rep["wall_time_s"] == pytest.approx(3.0, rel=0.25)


def test_fuzzed_datagrams_are_counted_and_never_break_lockstep(sim_factory, tmp_path):
    import random

    report = tmp_path / "report.json"
    sim = sim_factory("--report", str(report))
    conn = peer(sim.connect_url)
    host, port = sim.connect_url.split(":")[1:]
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rng = random.Random(7)
    tx = mavutil.mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
    arm_offboard(conn)  # lockstep time runs from the first setpoint in OFFBOARD
    t = 0
    for k in range(200):
        junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80)))
        if k % 3 == 0:  # a valid command with flipped bytes: bad CRC
            buf = bytearray(tx.set_actuator_control_target_encode(t * 1000, 0, 1, 1, [0.3] * 8).pack(tx))
            buf[rng.randrange(10, len(buf))] ^= 0xFF
            junk = bytes(buf)
        elif k % 3 == 1:
            junk = b"\xfd" + junk  # looks like the start of a MAVLink 2 packet
        raw.sendto(junk, (host, int(port)))
        if k % 50 == 0:
            time.sleep(0.01)  # let the junk arrive first: it must not redirect the state stream to its sender
        t = step(conn, t)
    raw.close()
    assert t == 200  # every real command stepped exactly once
    assert sim.stop() == 0
    rep = json.loads(report.read_text())
    # The junk came from another address than the controller's: dropped unread, each datagram counted.
    assert rep["link_counters"]["stranger"] == 200 and rep["counters"]["steps"] == 200
