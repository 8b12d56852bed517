"""`rctfc sim --telemetry realistic`: the controller link streams like a real autopilot's companion port.

Rates are judged from the messages' own time stamps (sim time), never from the wall clock.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

from conftest import ROOT, recv_until
from pymavlink import mavutil

ML = mavutil.mavlink
STATE = ("ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "ATTITUDE")


def connect(url: str):
    conn = mavutil.mavlink_connection(url, source_system=1, source_component=191, dialect="common")
    conn.mav.heartbeat_send(ML.MAV_TYPE_ONBOARD_CONTROLLER, ML.MAV_AUTOPILOT_INVALID, 0, 0, 4)
    return conn


def stamps(conn, seconds: float) -> dict[str, list[int]]:
    """time_boot_ms of every state message received during `seconds` of wall time."""
    out: dict[str, list[int]] = {n: [] for n in STATE}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        m = conn.recv_match(type=list(STATE), blocking=True, timeout=0.1)
        if m is not None:
            out[m.get_type()].append(m.time_boot_ms)
    return out


def interval_ms(ts: list[int]) -> float:
    return statistics.median(b - a for a, b in zip(ts, ts[1:], strict=False))


def set_interval(conn, msg_id: int, interval_us: float) -> int:
    conn.mav.command_long_send(1, 1, ML.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, interval_us, 0, 0, 0, 0, 0)
    return recv_until(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == 511).result


def test_px4_realistic_streams_run_at_their_own_rates_and_stamps(sim_factory):
    conn = connect(sim_factory("--realtime", "--telemetry", "realistic").connect_url)
    recv_until(conn, lambda m: m.get_type() == "HEARTBEAT")
    got = stamps(conn, 1.5)
    # PX4's onboard link: ATTITUDE 100 Hz, ATTITUDE_QUATERNION 50 Hz, LOCAL_POSITION_NED 30 Hz
    assert interval_ms(got["ATTITUDE"]) == 10
    assert interval_ms(got["ATTITUDE_QUATERNION"]) == 20
    assert 33 <= interval_ms(got["LOCAL_POSITION_NED"]) <= 34
    unpaired = set(got["ATTITUDE_QUATERNION"]) - set(got["LOCAL_POSITION_NED"])
    assert len(unpaired) > len(got["ATTITUDE_QUATERNION"]) // 2  # each stream has its own stamps
    assert set_interval(conn, 31, 4000) == ML.MAV_RESULT_ACCEPTED  # ATTITUDE_QUATERNION at 250 Hz
    assert set_interval(conn, 32, 20000) == ML.MAV_RESULT_ACCEPTED  # LOCAL_POSITION_NED at 50 Hz
    time.sleep(0.2)
    got = stamps(conn, 1.0)
    assert interval_ms(got["ATTITUDE_QUATERNION"]) == 4 and interval_ms(got["LOCAL_POSITION_NED"]) == 20


def test_ardupilot_sends_attitude_quaternion_only_when_asked(sim_factory):
    conn = connect(sim_factory("--realtime", "--telemetry", "realistic", "--autopilot", "ardupilot").connect_url)
    recv_until(conn, lambda m: m.get_type() == "HEARTBEAT")
    got = stamps(conn, 1.0)
    assert got["ATTITUDE_QUATERNION"] == [] and len(got["ATTITUDE"]) >= 2
    assert 240 <= interval_ms(got["ATTITUDE"]) <= 260  # EXTRA1 at 4 Hz
    assert set_interval(conn, 31, 10000) == ML.MAV_RESULT_ACCEPTED
    time.sleep(0.2)
    got = stamps(conn, 1.0)
    assert interval_ms(got["ATTITUDE_QUATERNION"]) == 10


def _scenario(tmp_path: Path, delay_s: float, jitter_s: float) -> str:
    text = (ROOT / "sim" / "scenarios" / "nominal.yaml").read_text()
    text = text.replace("  sensor_delay_s: 0.0 ", f"  sensor_delay_s: {delay_s} ")
    text = text.replace("  sensor_jitter_s: 0.0 ", f"  sensor_jitter_s: {jitter_s} ")
    path = tmp_path / "laggy.yaml"
    path.write_text(text)
    return str(path)


def test_link_latency_delays_every_datagram_and_timesync_sees_it(sim_factory, tmp_path):
    sim = sim_factory("--realtime", "--telemetry", "realistic", "--scenario", _scenario(tmp_path, 0.08, 0.02))
    conn = connect(sim.connect_url)
    recv_until(conn, lambda m: m.get_type() == "HEARTBEAT")
    rtts, offsets = [], []
    for _ in range(5):
        ts1 = time.monotonic_ns()
        conn.mav.timesync_send(0, ts1)
        reply = recv_until(conn, lambda m, ts1=ts1: m.get_type() == "TIMESYNC" and m.ts1 == ts1)
        rtts.append((time.monotonic_ns() - ts1) * 1e-9)
        att = recv_until(conn, lambda m: m.get_type() == "ATTITUDE")
        offsets.append(reply.tc1 * 1e-6 - att.time_boot_ms)  # the vehicle clock vs the stamps it sends, ms
    assert min(rtts) >= 0.08  # the reply waited for the wire's latency
    assert all(-50.0 < o < 50.0 for o in offsets)  # TIMESYNC answers on the clock of time_boot_ms
    assert sim.stop() == 0


def test_realistic_telemetry_needs_the_realtime_clock():
    r = subprocess.run([sys.executable, "-m", "sim", "--telemetry", "realistic"], cwd=ROOT, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "--telemetry realistic" in r.stderr and "--realtime" in r.stderr


def test_ardupilot_stream_groups_follow_request_data_stream_and_px4_ignores_it(sim_factory):
    ap = connect(sim_factory("--realtime", "--telemetry", "realistic", "--autopilot", "ardupilot").connect_url)
    px4 = connect(sim_factory("--realtime", "--telemetry", "realistic").connect_url)
    for conn in (ap, px4):
        recv_until(conn, lambda m: m.get_type() == "HEARTBEAT")
        conn.mav.request_data_stream_send(1, 1, ML.MAV_DATA_STREAM_EXTRA1, 50, 1)  # ATTITUDE's group at 50 Hz
        conn.mav.request_data_stream_send(1, 1, ML.MAV_DATA_STREAM_POSITION, 10, 1)
    time.sleep(0.3)
    got = stamps(ap, 1.0)
    assert interval_ms(got["ATTITUDE"]) == 20 and interval_ms(got["LOCAL_POSITION_NED"]) == 100
    got = stamps(px4, 1.0)
    assert interval_ms(got["ATTITUDE"]) == 10 and 33 <= interval_ms(got["LOCAL_POSITION_NED"]) <= 34  # unchanged
    ap.mav.request_data_stream_send(1, 1, ML.MAV_DATA_STREAM_ALL, 0, 0)  # stop all groups
    time.sleep(0.3)
    while ap.recv_match(blocking=False) is not None:  # what was sent before the stop
        pass
    assert stamps(ap, 0.6)["ATTITUDE"] == []


def test_the_issues_stream_rates_reach_the_controller_only_with_realistic_telemetry(sim_factory):
    """Issue 11: `--rate ATTITUDE_QUATERNION=250 --rate LOCAL_POSITION_NED=50` used to leave the controller
    on the paired 1 kHz state."""
    rates = ("--stream-rate", "ATTITUDE_QUATERNION=250", "--stream-rate", "LOCAL_POSITION_NED=50")
    conn = connect(sim_factory("--realtime", "--telemetry", "realistic", *rates).connect_url)
    recv_until(conn, lambda m: m.get_type() == "HEARTBEAT")
    got = stamps(conn, 1.0)
    assert interval_ms(got["ATTITUDE_QUATERNION"]) == 4 and interval_ms(got["LOCAL_POSITION_NED"]) == 20
    r = subprocess.run([sys.executable, "-m", "sim", "--realtime", "--duration", "0.01", *rates], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "apply there only with --telemetry realistic" in r.stderr
