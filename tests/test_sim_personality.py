"""Autopilot personalities (`rctfc sim --autopilot px4|ardupilot`) against pymavlink's own mode handling.

pymavlink decides from HEARTBEAT which mode table applies (`mode_mapping()`), names the mode
(`flightmode`) and encodes `set_mode(name)` per autopilot (PX4: DO_SET_MODE main/sub mode; ArduPilot:
DO_SET_MODE with the Copter mode number); the real simulator process must agree on every mode.
"""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from conftest import ROOT, recv_until
from pymavlink import mavutil

from rctfc.actuation import hover_throttle
from sim.scenario import load_scenario

ML = mavutil.mavlink


def connect(url: str):
    conn = mavutil.mavlink_connection(url, source_system=245, source_component=190, dialect="common")
    conn.mav.heartbeat_send(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    conn.wait_heartbeat(timeout=10)
    return conn


def ack(conn, cmd: int) -> int:
    return recv_until(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd).result


def mode_after(conn, custom_mode: int) -> str:
    """The mode name pymavlink shows once a HEARTBEAT carries custom_mode."""
    recv_until(conn, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
               and m.custom_mode == custom_mode)
    return conn.flightmode


def arm(conn) -> int:
    conn.mav.command_long_send(1, 1, ML.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    return ack(conn, ML.MAV_CMD_COMPONENT_ARM_DISARM)


def params(conn) -> dict:
    conn.mav.param_request_list_send(1, 1)
    first = recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE")
    out = {first.param_id: first}
    while len(out) < first.param_count:
        pv = recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE")
        out[pv.param_id] = pv
    return out


def test_px4_modes_are_named_and_set_by_pymavlink(sim_factory):
    conn = connect(sim_factory().connect_url)
    assert conn.field("HEARTBEAT", "autopilot") == ML.MAV_AUTOPILOT_PX4
    assert conn.flightmode == "LOITER"
    mapping = conn.mode_mapping()
    assert arm(conn) == ML.MAV_RESULT_ACCEPTED
    for name in ("RTL", "LAND", "LOITER", "POSCTL"):
        conn.set_mode(name)
        assert ack(conn, ML.MAV_CMD_DO_SET_MODE) == ML.MAV_RESULT_ACCEPTED
        base, main, sub = mapping[name]
        assert mode_after(conn, main << 16 | sub << 24) == name
    conn.set_mode("ACRO")  # a PX4 mode the simulator does not fly
    assert ack(conn, ML.MAV_CMD_DO_SET_MODE) == ML.MAV_RESULT_UNSUPPORTED


def test_ardupilot_modes_are_named_and_set_by_pymavlink(sim_factory):
    conn = connect(sim_factory("--autopilot", "ardupilot").connect_url)
    hb = conn.messages["HEARTBEAT"]
    assert (hb.autopilot, hb.type) == (ML.MAV_AUTOPILOT_ARDUPILOTMEGA, ML.MAV_TYPE_QUADROTOR)
    assert hb.base_mode & ML.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert conn.flightmode == "STABILIZE"
    mapping = conn.mode_mapping()
    assert {n: mapping[n] for n in ("STABILIZE", "GUIDED", "LOITER", "RTL", "LAND", "GUIDED_NOGPS")} == {
        "STABILIZE": 0, "GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9, "GUIDED_NOGPS": 20}
    for name in ("GUIDED", "LOITER", "GUIDED_NOGPS", "LAND", "RTL", "POSHOLD", "STABILIZE"):
        conn.set_mode(name)
        assert ack(conn, ML.MAV_CMD_DO_SET_MODE) == ML.MAV_RESULT_ACCEPTED
        assert mode_after(conn, mapping[name]) == name
    conn.mav.set_mode_send(1, ML.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mapping["GUIDED"])  # SET_MODE (#11)
    assert ack(conn, 11) == ML.MAV_RESULT_ACCEPTED
    assert mode_after(conn, 4) == "GUIDED"
    assert conn.messages["HEARTBEAT"].base_mode & ML.MAV_MODE_FLAG_GUIDED_ENABLED
    conn.set_mode("AUTO")  # a Copter mode the simulator does not fly
    assert ack(conn, ML.MAV_CMD_DO_SET_MODE) == ML.MAV_RESULT_UNSUPPORTED


def test_ardupilot_refuses_to_arm_in_land_and_arms_in_guided(sim_factory):
    conn = connect(sim_factory("--autopilot", "ardupilot").connect_url)
    conn.set_mode("LAND")
    assert ack(conn, ML.MAV_CMD_DO_SET_MODE) == ML.MAV_RESULT_ACCEPTED
    assert arm(conn) == ML.MAV_RESULT_DENIED
    assert "Mode not armable" in recv_until(conn, lambda m: m.get_type() == "STATUSTEXT").text
    conn.set_mode("GUIDED")
    assert ack(conn, ML.MAV_CMD_DO_SET_MODE) == ML.MAV_RESULT_ACCEPTED
    assert arm(conn) == ML.MAV_RESULT_ACCEPTED
    recv_until(conn, lambda m: m.get_type() == "HEARTBEAT" and m.base_mode & ML.MAV_MODE_FLAG_SAFETY_ARMED)
    assert conn.motors_armed() and conn.flightmode == "GUIDED"


@pytest.mark.parametrize("autopilot, version, extra_cap", [
    ("px4", (1, 14), 0),
    ("ardupilot", (4, 5), ML.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST),
])
def test_autopilot_version_on_request(sim_factory, autopilot, version, extra_cap):
    conn = connect(sim_factory("--autopilot", autopilot).connect_url)
    conn.mav.command_long_send(1, 1, ML.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
    assert ack(conn, ML.MAV_CMD_REQUEST_MESSAGE) == ML.MAV_RESULT_ACCEPTED
    av = recv_until(conn, lambda m: m.get_type() == "AUTOPILOT_VERSION")
    assert (av.flight_sw_version >> 24, (av.flight_sw_version >> 16) & 0xFF) == version
    for cap in (ML.MAV_PROTOCOL_CAPABILITY_MAVLINK2, ML.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET, extra_cap):
        assert av.capabilities & cap == cap


def test_px4_parameters_hover_throttle_from_the_plant(sim_factory):
    conn = connect(sim_factory("--scenario", "paper").connect_url)
    p = params(conn)
    expected = hover_throttle(load_scenario("paper").nominal)
    assert math.isclose(p["MPC_THR_HOVER"].param_value, expected, rel_tol=1e-6)
    assert 0.2 < expected < 0.5
    assert p["COM_OF_LOSS_T"].param_type == ML.MAV_PARAM_TYPE_REAL32
    conn.mav.param_set_send(1, 1, b"COM_OF_LOSS_T", 1.0, ML.MAV_PARAM_TYPE_REAL32)
    pv = recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "COM_OF_LOSS_T")
    assert pv.param_value == 1.0


def test_ardupilot_parameters_guided_options_and_timeout(sim_factory):
    conn = connect(sim_factory("--autopilot", "ardupilot").connect_url)
    p = params(conn)
    assert math.isclose(p["MOT_THST_HOVER"].param_value, hover_throttle(load_scenario("nominal").nominal),
                        rel_tol=1e-6)
    assert (p["GUID_OPTIONS"].param_value, p["GUID_OPTIONS"].param_type) == (0.0, ML.MAV_PARAM_TYPE_INT32)
    assert p["GUID_TIMEOUT"].param_value == 3.0
    assert "MPC_THR_HOVER" not in p and "COM_OF_LOSS_T" not in p
    conn.mav.param_set_send(1, 1, b"GUID_OPTIONS", 8.0, ML.MAV_PARAM_TYPE_INT32)  # bit 3: thrust is thrust
    assert recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE").param_value == 8.0
    conn.mav.param_set_send(1, 1, b"GUID_TIMEOUT", 10.0, ML.MAV_PARAM_TYPE_REAL32)  # documented range 0.1-5 s
    assert recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE").param_value == 3.0
    conn.mav.param_request_read_send(1, 1, b"GUID_OPTIONS", -1)
    assert recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE").param_value == 8.0


def test_inner_loop_gains_are_parameters_and_param_sets_start_values(sim_factory):
    conn = connect(sim_factory("--param-set", "MC_ROLL_P=5.0", "--param-set", "COM_OF_LOSS_T=1.0").connect_url)
    p = params(conn)
    assert p["MC_ROLL_P"].param_value == 5.0 and p["COM_OF_LOSS_T"].param_value == 1.0
    assert p["MC_YAW_WEIGHT"].param_value == pytest.approx(0.4)
    assert p["MC_ROLLRATE_MAX"].param_value == pytest.approx(220.0)  # deg/s, PX4's default
    assert p["MC_ROLLRATE_P"].param_value > 0.15  # PX4's 0.15 scaled to this plant's low control authority
    conn.mav.param_set_send(1, 1, b"MC_PITCHRATE_P", 2.5, ML.MAV_PARAM_TYPE_REAL32)
    assert recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE").param_value == 2.5


@pytest.mark.parametrize("args, expected", [
    (["--param-set", "GUID_OPTIONS=8"], "not a parameter of the px4 personality"),
    (["--autopilot", "ardupilot", "--param-set", "GUID_TIMEOUT=9"], "GUID_TIMEOUT: 9 refused (allowed"),
    (["--autopilot", "ardupilot", "--param-set", "GUID_OPTIONS=2.5"], "allowed: an integer"),
    (["--param-set", "MC_ROLL_P"], "expected NAME=VALUE"),
])
def test_bad_param_start_values_are_one_line_and_exit_2(args, expected):
    r = subprocess.run([sys.executable, "-m", "sim", *args], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and expected in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "controller-connect" not in r.stdout  # refused before any socket opened
