"""The simulator's input stages against the real process: SET_ATTITUDE_TARGET (attitude or body rates +
thrust) through the emulated autopilot's inner loops, PX4 group-0 actuator controls through its mixer,
ArduPilot's reading of the thrust field and its guided attitude-target timeout.

The setpoint sender in this file is deliberately simple (a PD position loop on the paired state); it
only flies if the simulator's attitude and rate loops do their job.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time

import pytest
from conftest import ROOT, recv_until
from pymavlink import mavutil

from rctfc.actuation import max_torque_nm
from rctfc.quat import from_euler, to_euler
from sim.scenario import load_scenario

ML = mavutil.mavlink
G = 9.81
IGNORE_RATES = 1 | 2 | 4
IGNORE_ATTITUDE = 128
PRESTREAM = 60  # exchanges of setpoints before OFFBOARD is asked for (PX4: the stream must already run)


def connect(url: str):
    conn = mavutil.mavlink_connection(url, source_system=1, source_component=191, dialect="common")
    conn.mav.heartbeat_send(ML.MAV_TYPE_ONBOARD_CONTROLLER, ML.MAV_AUTOPILOT_INVALID, 0, 0, 4)
    return conn


def command(conn, cmd: int, *params: float) -> int:
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(1, 1, cmd, 0, *p)
    return recv_until(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd).result


def read_param(conn, name: str) -> float:
    conn.mav.param_request_read_send(1, 1, name.encode(), -1)
    return recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name).param_value


def set_param(conn, name: str, value: float, mav_type: int = ML.MAV_PARAM_TYPE_REAL32) -> float:
    conn.mav.param_set_send(1, 1, name.encode(), value, mav_type)
    return recv_until(conn, lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name).param_value


def state(conn, timeout_s: float = 5.0):
    """The next paired state (ATTITUDE_QUATERNION, LOCAL_POSITION_NED) with one time stamp."""
    att = None
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = conn.recv_match(type=["ATTITUDE_QUATERNION", "LOCAL_POSITION_NED"], blocking=True, timeout=0.1)
        if m is None:
            continue
        if m.get_type() == "ATTITUDE_QUATERNION":
            att = m
        elif att is not None and att.time_boot_ms == m.time_boot_ms:
            return att, m
    raise AssertionError("no paired state")


def hover_setpoint(att, pos, hover: float, z_ref: float = -1.0):
    """PD on position -> desired thrust vector -> (attitude quaternion, normalized thrust), zero yaw."""
    ax = 1.0 * (0.0 - pos.x) - 1.8 * pos.vx
    ay = 1.0 * (0.0 - pos.y) - 1.8 * pos.vy
    az = 2.0 * (z_ref - pos.z) - 2.5 * pos.vz
    fx, fy, fz = -ax, -ay, G - az  # thrust direction (up, NED) per unit mass
    norm = math.sqrt(fx * fx + fy * fy + fz * fz)
    roll = math.asin(max(-0.3, min(0.3, fy / norm)))
    pitch = math.atan2(-fx, fz)
    return from_euler(roll, max(-0.3, min(0.3, pitch)), 0.0), hover * norm / G


def send_attitude(conn, t_ms: int, q, thrust: float, mask: int = IGNORE_RATES, rates=(0.0, 0.0, 0.0)):
    conn.mav.set_attitude_target_send(t_ms, 1, 1, mask, list(q), rates[0], rates[1], rates[2], thrust)


def fly(conn, n: int, setpoint) -> tuple:
    """n lockstep exchanges: each state answered by setpoint(att, pos) -> None (already sent)."""
    att = pos = None
    for _ in range(n):
        att, pos = state(conn)
        setpoint(att, pos)
    return att, pos


def drain(conn) -> None:
    """Drop what is queued, so that the next message read is fresh."""
    while conn.recv_match(blocking=False) is not None:
        pass


def start(sim_factory, *args: str):
    sim = sim_factory("--control-rate", "100", *args)  # 100 Hz setpoints, inner loops at the 1 kHz physics
    return sim, connect(sim.connect_url)


@pytest.mark.parametrize("autopilot, mode, kind", [
    ("px4", (1, 6, 0), "attitude"),
    ("px4", (1, 6, 0), "rates"),
    ("ardupilot", (1, 4, 0), "attitude"),
    ("ardupilot", (1, 20, 0), "rates"),
])
def test_attitude_target_flight_takes_off_and_holds_hover(sim_factory, autopilot, mode, kind):
    sim, conn = start(sim_factory, "--autopilot", autopilot)
    hover = read_param(conn, "MPC_THR_HOVER" if autopilot == "px4" else "MOT_THST_HOVER")
    if autopilot == "ardupilot":
        assert set_param(conn, "GUID_OPTIONS", 8, ML.MAV_PARAM_TYPE_INT32) == 8  # thrust is thrust

    def setpoint(att, pos):
        q, thrust = hover_setpoint(att, pos, hover)
        if kind == "attitude":
            send_attitude(conn, pos.time_boot_ms, q, thrust)
        else:  # the offboard side closes the attitude loop: rate = 5 (q^-1 q_d) vector part
            qe = (att.q1, att.q2, att.q3, att.q4)
            r_sp, p_sp, y_sp = to_euler(q)
            r, p, y = to_euler(qe)
            rates = (5.0 * (r_sp - r), 5.0 * (p_sp - p), -2.0 * y)
            send_attitude(conn, pos.time_boot_ms, (1, 0, 0, 0), thrust, IGNORE_ATTITUDE, rates)

    fly(conn, PRESTREAM, setpoint)  # setpoints stream before arming and the mode switch
    assert command(conn, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ML.MAV_RESULT_ACCEPTED
    assert command(conn, ML.MAV_CMD_DO_SET_MODE, *mode) == ML.MAV_RESULT_ACCEPTED
    att, pos = fly(conn, 800, setpoint)  # 8 s
    assert pos.time_boot_ms >= 7900  # 8 s flown (7.99 s when sim time waits for OFFBOARD before it runs)
    assert abs(pos.z + 1.0) < 0.05 and abs(pos.vz) < 0.05, (pos.z, pos.vz)
    assert math.hypot(pos.x, pos.y) < 0.05
    roll, pitch, _ = to_euler((att.q1, att.q2, att.q3, att.q4))
    assert max(abs(roll), abs(pitch)) < math.radians(1.0)
    assert sim.stop() == 0
    assert "rejected=0" in sim.output and "failsafes=0" in sim.output


def test_ardupilot_reads_thrust_as_climb_rate_unless_guid_options_bit_3(sim_factory):
    sim, conn = start(sim_factory, "--autopilot", "ardupilot")
    assert read_param(conn, "GUID_OPTIONS") == 0  # ArduPilot's default
    level = (1.0, 0.0, 0.0, 0.0)
    fly(conn, 5, lambda att, pos: send_attitude(conn, pos.time_boot_ms, level, 0.75))
    assert command(conn, ML.MAV_CMD_DO_SET_MODE, 1, 4) == ML.MAV_RESULT_ACCEPTED  # GUIDED
    assert command(conn, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ML.MAV_RESULT_ACCEPTED
    _, pos = fly(conn, 300, lambda att, pos: send_attitude(conn, pos.time_boot_ms, level, 0.75))
    assert pos.vz == pytest.approx(-1.25, abs=0.05)  # (0.75 - 0.5) * 2 * WPNAV_SPEED_UP 2.5 m/s, up
    _, pos = fly(conn, 300, lambda att, pos: send_attitude(conn, pos.time_boot_ms, level, 0.5))
    assert abs(pos.vz) < 0.05  # 0.5: hold the altitude, whatever the hover throttle
    assert sim.stop() == 0


def test_px4_group0_actuator_controls_go_through_the_quad_plus_mixer(sim_factory):
    sim, conn = start(sim_factory, "--mixer", "quad-plus")
    conn.mav.command_long_send(1, 1, ML.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
    av = recv_until(conn, lambda m: m.get_type() == "AUTOPILOT_VERSION")
    assert (av.flight_sw_version >> 24, (av.flight_sw_version >> 16) & 0xFF) == (1, 13)  # v1.14 dropped #139

    def group0(roll: float, thrust: float):
        return lambda att, pos: conn.mav.set_actuator_control_target_send(
            pos.time_boot_ms * 1000, 0, 1, 1, [roll, 0.0, 0.0, thrust, 0, 0, 0, 0])

    fly(conn, PRESTREAM, group0(0.0, 0.0))
    assert command(conn, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ML.MAV_RESULT_ACCEPTED
    assert command(conn, ML.MAV_CMD_DO_SET_MODE, 1, 6) == ML.MAV_RESULT_ACCEPTED
    att, pos = fly(conn, 100, group0(0.0, 0.5))  # 1 s at T = 0.5 > hover 0.31: climbs, level
    assert pos.vz < -1.0 and abs(att.rollspeed) < 1e-6 and abs(att.pitchspeed) < 1e-6
    att, _ = fly(conn, 20, group0(0.1, 0.5))  # +roll torque: right side down, roll rate grows
    nominal = load_scenario("nominal").nominal  # 19 steps of 10 ms at roll 0.1 of l k_fw w_max^2
    expected = 0.19 * 0.1 * max_torque_nm(nominal)[0] / nominal.jx_kg_m2
    assert att.rollspeed == pytest.approx(expected, rel=0.02) and abs(att.pitchspeed) < 1e-6
    # Per-rotor values outside the group-0 ranges are refused and counted.
    conn.mav.set_actuator_control_target_send(0, 0, 1, 1, [0.0, 0.0, 0.0, 1.5, 0, 0, 0, 0])
    assert sim.stop() == 0
    assert "rejected=1" in sim.output


def test_quad_plus_mixer_is_refused_for_ardupilot():
    cmd = [sys.executable, "-m", "sim", "--autopilot", "ardupilot", "--mixer", "quad-plus", "--duration", "1"]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert "--mixer quad-plus" in r.stderr and "ArduPilot" in r.stderr and "rctfc sim:" not in r.stdout


@pytest.mark.parametrize("autopilot, rejected", [("ardupilot", 6), ("px4", 4)])
def test_bad_attitude_targets_are_rejected_and_counted(sim_factory, autopilot, rejected):
    sim, conn = start(sim_factory, "--autopilot", autopilot)
    send = conn.mav.set_attitude_target_send
    send(0, 1, 1, IGNORE_RATES, [1, 0, 0, 0], 0, 0, 0, math.nan)  # non-finite
    send(0, 1, 1, IGNORE_RATES, [2, 0, 0, 0], 0, 0, 0, 0.5)  # not a unit quaternion
    send(0, 1, 1, IGNORE_RATES, [1, 0, 0, 0], 0, 0, 0, 1.5)  # thrust > 1
    send(0, 7, 1, IGNORE_RATES, [1, 0, 0, 0], 0, 0, 0, 0.5)  # another vehicle
    send(0, 1, 1, IGNORE_ATTITUDE | 4, [1, 0, 0, 0], 0, 0, 0, 0.5)  # no yaw rate: PX4 takes it, ArduPilot not
    send(0, 1, 1, IGNORE_RATES | 64, [1, 0, 0, 0], 0, 0, 0, 0.5)  # no thrust: PX4 reads 0, ArduPilot ignores it
    nan = math.nan  # ignored fields may be NaN (MAVSDK sends them so): accepted by both
    send(0, 1, 1, IGNORE_RATES, [1, 0, 0, 0], nan, nan, nan, 0.5)
    send(0, 1, 1, IGNORE_ATTITUDE, [nan, nan, nan, nan], 0.1, 0.0, 0.0, 0.5)
    state(conn)
    time.sleep(0.3)
    assert sim.stop() == 0
    assert f"rejected={rejected}" in sim.output


def test_ardupilot_guided_attitude_timeout_levels_and_stays_guided(sim_factory):
    sim, conn = start(sim_factory, "--autopilot", "ardupilot", "--realtime")
    assert set_param(conn, "GUID_OPTIONS", 8, ML.MAV_PARAM_TYPE_INT32) == 8
    assert set_param(conn, "GUID_TIMEOUT", 0.5) == 0.5
    hover = read_param(conn, "MOT_THST_HOVER")
    assert command(conn, ML.MAV_CMD_DO_SET_MODE, 1, 4) == ML.MAV_RESULT_ACCEPTED
    assert command(conn, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ML.MAV_RESULT_ACCEPTED
    tilted = from_euler(math.radians(4.0), 0.0, 0.0)
    end = time.monotonic() + 2.0
    while time.monotonic() < end:  # real time: stream at about 50 Hz, tilted 4 deg, climbing gently
        send_attitude(conn, 0, tilted, hover * 1.2)
        time.sleep(0.02)
    drain(conn)
    att = recv_until(conn, lambda m: m.get_type() == "ATTITUDE")
    assert att.roll > math.radians(3.0)
    text = recv_until(conn, lambda m: m.get_type() == "STATUSTEXT" and "timed out" in m.text, 5.0).text
    assert "Guided" in text
    time.sleep(2.0)
    drain(conn)
    att = recv_until(conn, lambda m: m.get_type() == "ATTITUDE")
    pos = recv_until(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED")
    hb = recv_until(conn, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1)
    assert abs(att.roll) < math.radians(0.5) and abs(pos.vz) < 0.15  # level, climb rate held at zero
    assert hb.custom_mode == 4 and hb.base_mode & ML.MAV_MODE_FLAG_SAFETY_ARMED  # still GUIDED, armed
    assert sim.stop() == 0
    assert "failsafes=0" in sim.output


@pytest.mark.parametrize("delay_s", [0.0, 0.02])
def test_px4_attitude_setpoints_that_stop_trigger_the_offboard_loss_failsafe(sim_factory, tmp_path, delay_s):
    """Also with a transport delay: setpoints still in flight when the land controller takes over."""
    text = (ROOT / "sim" / "scenarios" / "nominal.yaml").read_text()
    scenario = tmp_path / "delayed.yaml"
    scenario.write_text(text.replace("  actuator_delay_s: 0.0 ", f"  actuator_delay_s: {delay_s} "))
    sim, conn = start(sim_factory, "--param-set", "COM_OF_LOSS_T=1.0", "--scenario", str(scenario))
    hover = read_param(conn, "MPC_THR_HOVER")

    def setpoint(att, pos):
        q, thrust = hover_setpoint(att, pos, hover)
        send_attitude(conn, pos.time_boot_ms, q, thrust)

    fly(conn, PRESTREAM, setpoint)
    assert command(conn, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ML.MAV_RESULT_ACCEPTED
    assert command(conn, ML.MAV_CMD_DO_SET_MODE, 1, 6) == ML.MAV_RESULT_ACCEPTED
    _, pos = fly(conn, 400, setpoint)
    assert pos.z < -0.8  # airborne
    stopped_ms = pos.time_boot_ms
    text = recv_until(conn, lambda m: m.get_type() == "STATUSTEXT" and "Failsafe" in m.text, 15.0).text
    assert "landing (AUTO.LAND)" in text
    hb = recv_until(conn, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1)
    assert ((hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF) == (4, 6)  # AUTO.LAND
    late = recv_until(conn, lambda m: m.get_type() == "LOCAL_POSITION_NED")
    assert late.time_boot_ms - stopped_ms >= 1000  # COM_OF_LOSS_T of sim time passed first
    assert sim.stop() == 0 and "failsafes=1" in sim.output


def _setpoint_of(conn, kind: str):
    if kind == "group0":
        return lambda att, pos: conn.mav.set_actuator_control_target_send(
            pos.time_boot_ms * 1000, 0, 1, 1, [0.0, 0.0, 0.0, 0.0, 0, 0, 0, 0])
    mask = IGNORE_RATES if kind == "attitude" else IGNORE_ATTITUDE
    return lambda att, pos: send_attitude(conn, pos.time_boot_ms, (1, 0, 0, 0), 0.0, mask)


@pytest.mark.parametrize("kind", ["attitude", "rates", "group0"])
def test_px4_offboard_needs_a_stream_of_any_setpoint_kind_first(sim_factory, kind):
    """PX4 (docs.px4.io, Offboard Mode): "The vehicle must be already be receiving a stream of target
    setpoints (>2Hz) before this mode can be engaged"; attitude, rate and group-0 setpoints all count."""
    sim, conn = start(sim_factory, *(("--mixer", "quad-plus") if kind == "group0" else ()))
    assert command(conn, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ML.MAV_RESULT_ACCEPTED
    assert command(conn, ML.MAV_CMD_DO_SET_MODE, 1, 6) == ML.MAV_RESULT_DENIED
    assert recv_until(conn, lambda m: m.get_type() == "STATUSTEXT" and "Offboard denied" in m.text)
    fly(conn, PRESTREAM, _setpoint_of(conn, kind))
    assert command(conn, ML.MAV_CMD_DO_SET_MODE, 1, 6) == ML.MAV_RESULT_ACCEPTED
    hb = recv_until(conn, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1)
    assert (hb.custom_mode >> 16) & 0xFF == 6  # OFFBOARD
    assert sim.stop() == 0 and "rejected=0" in sim.output
