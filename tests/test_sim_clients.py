"""What real ground stations (MAVSDK, MAVProxy) need from the simulator, checked with pymavlink alone.

Each test replays requests the way those clients send them (tools/check_clients.py drives the real
clients; see docs/CLIENTS.md): NaN for unused command parameters, COMMAND_INT, REQUEST_MESSAGE,
parameter / mission / FTP requests on connect.
"""

from __future__ import annotations

import math
import socket
import time
from pathlib import Path

import pytest
from conftest import recv_until
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

ML = mavutil.mavlink
NAN = math.nan
ROOT = Path(__file__).resolve().parents[1]


def peer(url: str):
    conn = mavutil.mavlink_connection(url, source_system=245, source_component=190, dialect="common")
    conn.mav.heartbeat_send(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    return conn


def ack_of(conn, cmd: int):
    return recv_until(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd)


def command_nan(conn, cmd: int, *params: float):
    """COMMAND_LONG as MAVSDK sends it: unused parameters are NaN."""
    p = list(params) + [NAN] * (7 - len(params))
    conn.mav.command_long_send(1, 1, cmd, 0, *p)
    return ack_of(conn, cmd)


def command_int(conn, cmd: int, p1: float = 0.0, p2: float = 0.0, x: int = 0, y: int = 0, z: float = 0.0):
    conn.mav.command_int_send(1, 1, ML.MAV_FRAME_GLOBAL, cmd, 0, 0, p1, p2, 0.0, 0.0, x, y, z)
    return ack_of(conn, cmd)


def heartbeat_where(conn, pred):
    return recv_until(conn, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and pred(m))


def px4_mode(hb) -> tuple[int, int]:
    return (hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF


def test_mavsdk_style_nan_parameters_arm_land_and_never_kill_the_simulator(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    assert command_nan(conn, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == ML.MAV_RESULT_ACCEPTED
    heartbeat_where(conn, lambda m: m.base_mode & ML.MAV_MODE_FLAG_SAFETY_ARMED)
    assert command_nan(conn, ML.MAV_CMD_NAV_LAND).result == ML.MAV_RESULT_ACCEPTED
    assert px4_mode(heartbeat_where(conn, lambda m: True)) == (4, 6)  # AUTO.LAND
    # A NaN where a value is required (mode, message id, interval, arm/disarm) is refused, not guessed.
    for cmd in (ML.MAV_CMD_DO_SET_MODE, ML.MAV_CMD_SET_MESSAGE_INTERVAL, ML.MAV_CMD_GET_MESSAGE_INTERVAL,
                ML.MAV_CMD_REQUEST_MESSAGE, ML.MAV_CMD_COMPONENT_ARM_DISARM):
        assert command_nan(conn, cmd, NAN).result == ML.MAV_RESULT_DENIED
    assert command_nan(conn, ML.MAV_CMD_SET_MESSAGE_INTERVAL, 30, NAN).result == ML.MAV_RESULT_DENIED
    for huge in (1e30, math.inf, -1.0):
        assert command_nan(conn, ML.MAV_CMD_GET_MESSAGE_INTERVAL, huge).result == ML.MAV_RESULT_DENIED
    assert sim.proc.poll() is None


def test_mavsdk_hold_is_do_set_mode_auto_loiter(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    assert command_nan(conn, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == ML.MAV_RESULT_ACCEPTED
    end = time.monotonic() + 0.7  # MAVSDK's offboard.start() needs a setpoint first; PX4 needs a stream
    while time.monotonic() < end:
        if (m := conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.05)) is not None:
            conn.mav.set_actuator_control_target_send(m.time_boot_ms * 1000, 0, 1, 1, [0.0] * 8)
    assert command_nan(conn, ML.MAV_CMD_DO_SET_MODE, 129, 6, 0).result == ML.MAV_RESULT_ACCEPTED  # OFFBOARD
    assert command_nan(conn, ML.MAV_CMD_DO_SET_MODE, 129, 4, 3).result == ML.MAV_RESULT_ACCEPTED  # MAVSDK hold()
    assert px4_mode(heartbeat_where(conn, lambda m: True)) == (4, 3)


def test_command_int_is_dispatched_like_command_long(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    assert command_int(conn, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == ML.MAV_RESULT_ACCEPTED
    heartbeat_where(conn, lambda m: m.base_mode & ML.MAV_MODE_FLAG_SAFETY_ARMED)
    # MAVProxy: command_int GLOBAL NAV_LAND 0 0 0 0 0 0 LAT LON 0 (the location is not used)
    assert command_int(conn, ML.MAV_CMD_NAV_LAND, x=473977420, y=85455940).result == ML.MAV_RESULT_ACCEPTED
    assert px4_mode(heartbeat_where(conn, lambda m: True)) == (4, 6)
    assert command_int(conn, 12345).result == ML.MAV_RESULT_UNSUPPORTED


def test_request_message_answers_autopilot_version_and_home(sim_factory):
    sim = sim_factory("--home", "10.5,-20.25,100.0")
    conn = peer(sim.connect_url)
    assert command_nan(conn, ML.MAV_CMD_REQUEST_MESSAGE, 148).result == ML.MAV_RESULT_ACCEPTED
    av = recv_until(conn, lambda m: m.get_type() == "AUTOPILOT_VERSION")
    for cap in (ML.MAV_PROTOCOL_CAPABILITY_MAVLINK2, ML.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                ML.MAV_PROTOCOL_CAPABILITY_MISSION_INT):
        assert av.capabilities & cap
    assert (av.flight_sw_version >> 24, (av.flight_sw_version >> 16) & 0xFF) == (1, 14)
    for cmd, p1 in ((ML.MAV_CMD_REQUEST_MESSAGE, 242), (ML.MAV_CMD_GET_HOME_POSITION, 0)):
        while conn.recv_match(blocking=False) is not None:  # drop earlier HOME_POSITIONs
            pass
        assert command_nan(conn, cmd, p1).result == ML.MAV_RESULT_ACCEPTED
        home = recv_until(conn, lambda m: m.get_type() == "HOME_POSITION")
        assert (home.latitude, home.longitude, home.altitude) == (105_000_000, -202_500_000, 100_000)
    # PROTOCOL_VERSION (300) is not in pymavlink's common dialect: refused, but ACKed.
    assert command_nan(conn, ML.MAV_CMD_REQUEST_MESSAGE, 300).result == ML.MAV_RESULT_UNSUPPORTED


def _scenario_with_failsafe(tmp_path: Path, timeout_s: float) -> str:
    text = (ROOT / "sim" / "scenarios" / "nominal.yaml").read_text()
    assert "failsafe_timeout_s: 0.5" in text
    path = tmp_path / "slow_failsafe.yaml"
    path.write_text(text.replace("failsafe_timeout_s: 0.5", f"failsafe_timeout_s: {timeout_s}"))
    return str(path)


def test_parameters_reflect_the_scenario_and_refuse_bad_writes(sim_factory, tmp_path):
    sim = sim_factory("--scenario", _scenario_with_failsafe(tmp_path, 1.25))
    conn = peer(sim.connect_url)
    conn.mav.param_request_list_send(1, 1)
    values = {}
    pv = recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE")
    count = pv.param_count
    values[pv.param_id] = (pv.param_index, pv.param_value)
    while len(values) < count:
        pv = recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE")
        assert pv.param_count == count and pv.param_type == ML.MAV_PARAM_TYPE_REAL32
        values[pv.param_id] = (pv.param_index, pv.param_value)
    assert sorted(i for i, _ in values.values()) == list(range(count))
    assert values["COM_OF_LOSS_T"][1] == 1.25
    assert math.isclose(values["MPC_LAND_SPEED"][1], 0.7, rel_tol=1e-6)
    conn.mav.param_request_read_send(1, 1, b"MPC_LAND_SPEED", -1)
    assert recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE").param_id == "MPC_LAND_SPEED"
    conn.mav.param_request_read_send(1, 1, b"", values["COM_OF_LOSS_T"][0])
    assert recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE").param_id == "COM_OF_LOSS_T"
    conn.mav.param_set_send(1, 1, b"COM_OF_LOSS_T", 99.0, ML.MAV_PARAM_TYPE_REAL32)  # PX4's range is [0, 60]
    pv = recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE")
    assert (pv.param_id, pv.param_value) == ("COM_OF_LOSS_T", 1.25)  # unchanged = refused
    assert "allowed" in recv_until(conn, lambda m: m.get_type() == "STATUSTEXT").text
    conn.mav.param_set_send(1, 1, b"MPC_LAND_SPEED", 3.0, ML.MAV_PARAM_TYPE_REAL32)
    pv = recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE")
    assert (pv.param_id, round(pv.param_value, 3)) == ("MPC_LAND_SPEED", 0.7)
    assert "read-only" in recv_until(conn, lambda m: m.get_type() == "STATUSTEXT").text


def test_mission_protocol_holds_no_mission_and_refuses_uploads(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    for mission_type in (ML.MAV_MISSION_TYPE_MISSION, ML.MAV_MISSION_TYPE_FENCE, ML.MAV_MISSION_TYPE_RALLY):
        conn.mav.mission_request_list_send(1, 1, mission_type)
        mc = recv_until(conn, lambda m: m.get_type() == "MISSION_COUNT")
        assert (mc.count, mc.mission_type, mc.target_system, mc.target_component) == (0, mission_type, 245, 190)
    conn.mav.mission_count_send(1, 1, 3, ML.MAV_MISSION_TYPE_MISSION)
    assert recv_until(conn, lambda m: m.get_type() == "MISSION_ACK").type == ML.MAV_MISSION_UNSUPPORTED
    conn.mav.mission_clear_all_send(1, 1, ML.MAV_MISSION_TYPE_MISSION)
    assert recv_until(conn, lambda m: m.get_type() == "MISSION_ACK").type == ML.MAV_MISSION_ACCEPTED


def test_ftp_requests_get_an_immediate_nak(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    # MAVProxy's first request: OpenFileRO (opcode 4), seq 0, session 141, "@PARAM/param.pck"
    path = b"@PARAM/param.pck?withdefaults=1"
    request = bytes([0, 0, 141, 4, len(path), 0, 0, 0, 0, 0, 0, 0]) + path
    conn.mav.file_transfer_protocol_send(0, 1, 1, list(request.ljust(251, b"\x00")))
    reply = bytes(recv_until(conn, lambda m: m.get_type() == "FILE_TRANSFER_PROTOCOL").payload)
    seq, session, opcode, size, req_opcode = int.from_bytes(reply[:2], "little"), *reply[2:6]
    assert (seq, session, opcode, size, req_opcode) == (1, 141, 129, 1, 4)  # NAK of OpenFileRO
    assert reply[12] == 7  # UnknownCommand: no FTP service


def test_sys_status_says_armable_and_no_fence_breach(sim_factory):
    sim = sim_factory()
    conn = peer(sim.connect_url)
    st = recv_until(conn, lambda m: m.get_type() == "SYS_STATUS")
    prearm, fence = ML.MAV_SYS_STATUS_PREARM_CHECK, ML.MAV_SYS_STATUS_GEOFENCE
    assert st.onboard_control_sensors_present & prearm and st.onboard_control_sensors_health & prearm
    assert st.onboard_control_sensors_health & fence and not st.onboard_control_sensors_present & fence
    for bit in (ML.MAV_SYS_STATUS_SENSOR_3D_GYRO, ML.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
                ML.MAV_SYS_STATUS_SENSOR_3D_MAG, ML.MAV_SYS_STATUS_SENSOR_GPS):
        assert st.onboard_control_sensors_present & bit and st.onboard_control_sensors_health & bit


@pytest.mark.parametrize("policy, arm_result", [("observe", ML.MAV_RESULT_DENIED), ("command", ML.MAV_RESULT_ACCEPTED)])
def test_ground_station_link_answers_the_same_requests(sim_factory, policy, arm_result):
    """MAVProxy/MAVSDK sit on a --gcs udpout link: requests arriving there are answered there; arming
    only with --gcs-policy command (observe, the default, refuses it with COMMAND_ACK DENIED)."""
    gsock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gsock.bind(("127.0.0.1", 0))
    gsock.settimeout(0.5)
    args = ("--gcs-policy", policy) if policy != "observe" else ()
    sim = sim_factory("--realtime", "--gcs", f"udpout:127.0.0.1:{gsock.getsockname()[1]}", *args)
    # MAVLink 2 definitions (COMMAND_ACK's target ids are an extension): mavutil.mavlink is the v1 dialect
    # unless MAVLINK20 was set before pymavlink was first imported
    parser = mavlink2.MAVLink(None)
    gcs = mavlink2.MAVLink(None, srcSystem=255, srcComponent=230)

    def receive_until(pred, timeout_s: float = 5.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                data, addr = gsock.recvfrom(65535)
            except TimeoutError:
                continue
            for m in parser.parse_buffer(data) or []:
                if pred(m):
                    return m, addr
        raise AssertionError("timed out waiting for a matching message on the GCS link")

    hb, sim_addr = receive_until(lambda m: m.get_type() == "HEARTBEAT")
    assert (hb.get_srcSystem(), hb.get_srcComponent(), hb.autopilot) == (1, 1, ML.MAV_AUTOPILOT_PX4)
    gsock.sendto(gcs.command_long_encode(1, 0, ML.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(gcs),
                 sim_addr)  # MAVProxy "arm throttle" (target component 0)
    ack, _ = receive_until(lambda m: m.get_type() == "COMMAND_ACK")
    assert (ack.command, ack.result, ack.target_system, ack.target_component) == (400, arm_result, 255, 230)
    gsock.sendto(gcs.param_request_list_encode(1, 1).pack(gcs), sim_addr)
    pv, _ = receive_until(lambda m: m.get_type() == "PARAM_VALUE")
    assert pv.param_count >= 3 and pv.param_index == 0
    gsock.sendto(gcs.mission_request_list_encode(1, 1, 0).pack(gcs), sim_addr)
    mc, _ = receive_until(lambda m: m.get_type() == "MISSION_COUNT")
    assert (mc.count, mc.target_system) == (0, 255)
    gsock.close()
    assert sim.proc.poll() is None
