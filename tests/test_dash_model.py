"""The dashboard model and its rendering, driven by real MAVLink packets (packed, then parsed back)."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink
from rich.console import Console

from rctfc.dash.demo import DemoVehicle, decode_packets, px4_custom_mode
from rctfc.dash.model import TelemetryModel
from rctfc.dash.records import px4_mode_name
from rctfc.dash.view import render, sparkline
from rctfc.quat import from_euler
from rctfc.vehicle import VehicleParams


def deliver(model: TelemetryModel, sender: DemoVehicle, msgs: list, now_s: float) -> None:
    for msg in decode_packets(b"".join(sender.pack(m) for m in msgs)):
        model.handle(msg, now_s)


def text_of(model: TelemetryModel, width: int = 100) -> str:
    console = Console(record=True, width=width, color_system=None, force_terminal=False)
    console.print(render(model))
    return console.export_text()


def fly(model: TelemetryModel, v: DemoVehicle, seconds: float, rate_hz: float = 50.0, t0: float = 0.0,
        wall0: float = 100.0) -> None:
    """Heartbeat at 1 Hz and the demo state at rate_hz, vehicle time t0.., wall time wall0.. (real time)."""
    n = int(seconds * rate_hz)
    for k in range(n):
        t = t0 + k / rate_hz
        msgs = ([v.heartbeat()] if k % int(rate_hz) == 0 else []) + v.state(t)
        deliver(model, v, msgs, wall0 + (t - t0))


def test_px4_mode_decoding():
    assert px4_mode_name(px4_custom_mode(6)) == "OFFBOARD"
    assert px4_mode_name(px4_custom_mode(4, 3)) == "AUTO.LOITER"
    assert px4_mode_name(px4_custom_mode(4, 6)) == "AUTO.LAND"
    assert px4_mode_name(px4_custom_mode(3)) == "POSCTL"
    assert px4_mode_name(px4_custom_mode(42, 7)) == "MAIN42.SUB7"


def test_vehicle_mode_and_arming_from_heartbeat():
    model = TelemetryModel()
    v = DemoVehicle(sysid=7, compid=1)
    deliver(model, v, [v.heartbeat(armed=False, main_mode=4, sub_mode=3, status=3)], 1.0)
    veh = model.vehicle
    assert (veh.sysid, veh.compid, veh.mode, veh.armed) == (7, 1, "AUTO.LOITER", False)
    out = text_of(model)
    assert "DISARMED" in out and "AUTO.LOITER" in out and "STANDBY" in out and "vehicle 7/1 QUADROTOR PX4" in out
    deliver(model, v, [v.heartbeat(armed=True, main_mode=6)], 2.0)
    out = text_of(model)
    assert model.vehicle.armed and "ARMED" in out and "DISARMED" not in out
    assert "mode OFFBOARD (main 6 sub 0)" in out


def test_companion_and_gcs_heartbeats_do_not_become_the_vehicle():
    model = TelemetryModel()
    ctrl = DemoVehicle(sysid=1, compid=191)
    hb_ctrl = mavlink.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3)  # ONBOARD_CONTROLLER, INVALID autopilot
    deliver(model, ctrl, [hb_ctrl], 1.0)
    assert model.vehicle.sysid is None
    v = DemoVehicle(sysid=1, compid=1)
    deliver(model, v, [v.heartbeat()], 1.1)
    assert (model.vehicle.sysid, model.vehicle.compid) == (1, 1)


def test_tracking_error_rms_and_max_match_the_sent_trajectory():
    model = TelemetryModel()
    v = DemoVehicle()
    fly(model, v, seconds=6.0, rate_hz=50.0)
    tr = model.tracking
    t_last = 6.0 - 1 / 50.0
    assert tr.t_s == t_last
    rp, _ = DemoVehicle.reference(t_last)
    e = DemoVehicle.error(t_last)
    for i in range(3):
        assert abs(tr.pos[i] - (rp[i] + e[i])) < 1e-6
        assert abs(tr.err[i] - e[i]) < 1e-4  # float32 on the wire
    # statistics from the errors the demo put in
    errs = [DemoVehicle.error(k / 50.0) for k in range(300)]
    rms_x = math.sqrt(sum(x[0] ** 2 for x in errs) / len(errs))
    max_norm = max(math.sqrt(sum(c * c for c in x)) for x in errs)
    assert tr.n == len(errs)
    assert abs(tr.rms()[0] - rms_x) < 1e-4
    assert abs(tr.max_norm - max_norm) < 1e-4
    out = text_of(model)
    assert f"{tr.err[0]:+8.3f}" in out and f"{tr.pos[2]:+8.3f}" in out
    assert f"{tr.rms_norm():8.3f}" in out
    assert f"rms/max over all {tr.n} samples" in out  # no mission window from a controller here


def test_reference_is_brought_to_the_time_of_the_position_sample():
    model = TelemetryModel()
    v = DemoVehicle()
    tgt = mavlink.MAVLink_position_target_local_ned_message(1000, 1, 0b1001_1100_0000, 1.0, 2.0, 3.0,
                                                            0.5, 0.0, -1.0, 0, 0, 0, 0, 0)
    pos = mavlink.MAVLink_local_position_ned_message(1200, 1.2, 2.0, 2.5, 0, 0, 0)  # 0.2 s later
    deliver(model, v, [tgt, pos], 1.0)
    err = model.tracking.err
    assert abs(err[0] - (1.2 - 1.1)) < 1e-6
    assert abs(err[1]) < 1e-6
    assert abs(err[2] - (2.5 - 2.8)) < 1e-6


def test_no_error_without_reference_and_old_reference_is_not_used():
    model = TelemetryModel()
    v = DemoVehicle()
    deliver(model, v, [mavlink.MAVLink_local_position_ned_message(1000, 1, 2, 3, 0, 0, 0)], 1.0)
    assert model.tracking.err is None
    assert "no reference (POSITION_TARGET_LOCAL_NED) yet" in text_of(model)
    tgt = mavlink.MAVLink_position_target_local_ned_message(1000, 1, 0b1001_1111_1000, 1, 2, 3,
                                                            0, 0, 0, 0, 0, 0, 0, 0)
    deliver(model, v, [tgt, mavlink.MAVLink_local_position_ned_message(5000, 1, 2, 3, 0, 0, 0)], 2.0)
    assert model.tracking.err is None  # the reference is 4 s older than the position


def test_attitude_panel_shows_quaternion_euler_and_rates():
    model = TelemetryModel()
    v = DemoVehicle()
    q = from_euler(math.radians(10), math.radians(-5), math.radians(30))
    att = mavlink.MAVLink_attitude_quaternion_message(1000, *q, math.radians(20), 0.0, math.radians(-3))
    deliver(model, v, [att], 1.0)
    roll, pitch, yaw = model.attitude.euler_rad
    assert abs(math.degrees(roll) - 10) < 1e-3 and abs(math.degrees(pitch) + 5) < 1e-3
    assert abs(math.degrees(yaw) - 30) < 1e-3
    out = text_of(model)
    assert "+10.00" in out and "-5.00" in out and "+30.00" in out and "+20.00" in out and "-3.00" in out
    assert f"{q[0]:+8.4f}" in out


def test_rotor_bars_and_saturation_flags():
    params = VehicleParams()
    floor = params.w2_min / params.w2_max
    model = TelemetryModel(params=params)
    v = DemoVehicle()
    act = mavlink.MAVLink_actuator_control_target_message(0, 0, [1.0, floor, 0.0, 0.5, 0, 0, 0, 0])
    deliver(model, v, [v.heartbeat(armed=True), act], 1.0)
    assert model.rotors.flags == ("MAX", "MIN", "ZERO", "")
    out = text_of(model)
    rows = [ln.strip("│ ") for ln in out.splitlines()]
    lines = {r.split()[1]: r for r in rows if r.startswith(("1 ", "2 ", "3 ", "4 "))}
    assert "█" * 20 in lines["front"] and "SAT MAX" in lines["front"]
    assert "SAT MIN" in lines["left"] and " 0.008" in lines["left"]
    assert "SAT ZERO" in lines["back"] and "░" * 20 in lines["back"]
    assert "█" * 10 + "░" * 10 in lines["right"] and "SAT" not in lines["right"]
    assert "778 rad/s" in lines["right"]  # sqrt(0.5) * 1100
    assert "saturated 100.0 % of 1" in out


def test_zero_rotors_while_disarmed_are_not_counted_as_saturation():
    model = TelemetryModel()
    v = DemoVehicle()
    idle = mavlink.MAVLink_actuator_control_target_message(0, 0, [0.0] * 8)
    deliver(model, v, [idle], 0.5)  # armed state unknown before the first HEARTBEAT: not counted
    deliver(model, v, [v.heartbeat(armed=False), idle], 1.0)
    assert model.rotors.flags == ("ZERO",) * 4 and model.rotors.samples == 0
    out = text_of(model)
    assert "disarmed: rotors stopped" in out and "SAT" not in out
    deliver(model, v, [v.heartbeat(armed=True), idle], 2.0)
    assert model.rotors.samples == 1 and model.rotors.saturated_samples == 1


def test_frozen_sequence_numbers_are_reported_not_counted_as_loss():
    model = TelemetryModel()
    v = DemoVehicle()
    msgs = []
    for k in range(30):
        msgs += v.state(k / 50)
    wire = b"".join(v.pack(m, seq=0) for m in [v.heartbeat(), *msgs])  # a sender that never counts
    for msg in decode_packets(wire):
        model.handle(msg, 1.0)
    assert model.total_loss() == (0, 0)
    out = text_of(model, width=100)
    assert "vehicle 1/1: seq does not increment: loss unknown" in out
    sender = next(ln.strip("│ ").split() for ln in out.splitlines() if ln.strip("│ ").startswith("1/1 "))
    assert sender[4] == "frozen"


def test_rates_per_message_type():
    model = TelemetryModel()
    v = DemoVehicle()
    fly(model, v, seconds=4.0, rate_hz=50.0)
    rates = model.rates()
    assert abs(rates["LOCAL_POSITION_NED"] - 50.0) < 0.5
    assert abs(rates["HEARTBEAT"] - 1.0) < 0.05
    out = text_of(model)
    line = next(ln for ln in out.splitlines() if ln.strip("│ ").startswith("ATTITUDE_QUATERNION "))
    assert "50.0" in line and "200" in line  # rate and count


def test_stale_link_is_shown_as_stale_and_rates_decay():
    model = TelemetryModel(stale_s=2.0)
    v = DemoVehicle()
    fly(model, v, seconds=1.0, rate_hz=50.0)
    assert model.link_state == "OK"
    assert "STALE" not in text_of(model)
    model.tick(100.98 + 3.0)
    assert model.link_state == "STALE"
    out = text_of(model)
    assert "LINK STALE: no message for 3.0 s" in out
    assert "STALE: no LOCAL_POSITION_NED for 3.0 s" in out
    assert "STALE: no ATTITUDE_QUATERNION" in out and "STALE: no ACTUATOR_CONTROL_TARGET" in out
    assert model.rates()["LOCAL_POSITION_NED"] == 0.0


def test_nothing_received_says_no_data():
    out = text_of(TelemetryModel())
    assert "NO DATA" in out and "no LOCAL_POSITION_NED received yet" in out


def test_statustext_and_failsafe():
    model = TelemetryModel()
    v = DemoVehicle()
    deliver(model, v, [v.heartbeat(), v.statustext("armed by offboard", 6)], 1.0)
    deliver(model, v, [v.heartbeat(status=5), v.statustext("Failsafe: offboard signal lost", 2)], 2.0)
    out = text_of(model, width=120)
    assert "INFO      armed by offboard" in out
    assert "CRITICAL  Failsafe: offboard signal lost" in out
    assert "FAILSAFE: Failsafe: offboard signal lost" in out and "status CRITICAL" in out
    for k in range(10):
        deliver(model, v, [v.statustext(f"note {k}")], 3.0)
    assert len(model.vehicle.statustexts) == 5 and model.vehicle.statustexts[-1][3] == "note 9"


def test_other_systems_do_not_overwrite_the_vehicle():
    model = TelemetryModel()
    v, other = DemoVehicle(sysid=1), DemoVehicle(sysid=2)
    deliver(model, v, [v.heartbeat(), mavlink.MAVLink_local_position_ned_message(1000, 1, 1, 1, 0, 0, 0)], 1.0)
    deliver(model, other, [other.heartbeat(main_mode=2),
                           mavlink.MAVLink_local_position_ned_message(1000, 9, 9, 9, 0, 0, 0)], 1.1)
    assert model.tracking.pos == (1.0, 1.0, 1.0) and model.vehicle.mode == "OFFBOARD"
    assert (2, 1) in model.streams  # still counted on the link


def test_new_run_restarts_the_statistics():
    model = TelemetryModel()
    v = DemoVehicle()
    fly(model, v, seconds=2.0)
    assert model.tracking.n > 0
    fly(model, v, seconds=0.5, wall0=200.0)  # vehicle time starts again at 0
    assert model.vehicle.time_resets == 1
    assert model.tracking.n == 24 and model.tracking.since_t_s < 0.1


def test_realtime_factor_of_a_lockstep_vehicle():
    model = TelemetryModel()
    v = DemoVehicle()
    for k in range(400):  # vehicle time runs 4x faster than wall time
        t = k / 100.0
        deliver(model, v, v.state(t), 50.0 + t / 4.0)
    assert abs(model.realtime_factor() - 4.0) < 0.05
    assert "(x4.00 real time)" in text_of(model)


def test_timesync_round_trip_from_request_and_reply():
    model = TelemetryModel()
    gcs, veh = DemoVehicle(sysid=255, compid=190), DemoVehicle(sysid=1, compid=1)
    deliver(model, veh, [veh.heartbeat()], 9.9)  # locked on vehicle 1: the GCS request still counts
    deliver(model, gcs, [mavlink.MAVLink_timesync_message(0, 123456789)], 10.000)
    deliver(model, veh, [mavlink.MAVLink_timesync_message(5_000_000, 123456789)], 10.004)
    assert abs(model.link.timesync_rtt_s - 0.004) < 1e-9
    model.timesync_sent(42, 11.0)
    deliver(model, veh, [mavlink.MAVLink_timesync_message(6_000_000, 42)], 11.0025)
    assert abs(model.link.timesync_rtt_s - 0.0025) < 1e-9
    assert "timesync rtt 2.50 ms" in text_of(model, width=140)


def test_bad_data_and_unknown_messages_are_counted():
    model = TelemetryModel()
    v = DemoVehicle()
    good = v.pack(v.heartbeat())
    bad_crc = bytearray(v.pack(v.heartbeat()))
    bad_crc[12] ^= 0xFF
    unknown = bytearray(v.pack(v.heartbeat()))
    unknown[7:10] = (60000).to_bytes(3, "little")  # a message id no dialect has (CRC cannot be checked)
    for msg in decode_packets(b"\x01\x02\x03garbage" + good + bytes(bad_crc) + bytes(unknown)):
        model.handle(msg, 1.0)
    lk = model.link
    assert (lk.bad_prefix, lk.bad_crc, lk.unknown, lk.messages) == (1, 1, 1, 2)
    assert model.counts["UNKNOWN_60000"] == 1
    seq = model.streams[(1, 1)].seq
    assert (seq.received, seq.lost) == (2, 1)  # the corrupted packet is a gap; the unknown one is not
    out = text_of(model, width=140)
    assert "bad: crc 1 garbage 1" in out and "1 unknown" in out


def test_sparkline_scales_to_the_largest_value():
    assert sparkline([0.0, 0.5, 1.0, None]) == "▁▅█ "
    assert sparkline([0.0, 1.0], ascii_only=True) == "_@"
    assert sparkline([]) == ""


def test_wide_console_uses_two_columns_and_compact_view_is_shorter():
    model = TelemetryModel()
    v = DemoVehicle()
    fly(model, v, seconds=3.0)
    wide = text_of(model, width=130)
    assert any("Tracking" in ln and "Attitude" in ln for ln in wide.splitlines())
    narrow = text_of(model, width=80)
    assert not any("Tracking" in ln and "Attitude" in ln for ln in narrow.splitlines())
    console = Console(record=True, width=80, color_system=None)
    console.print(render(model, compact=True))
    compact = console.export_text()
    assert "rates /s: ACTUATOR_CONTROL_TARGET=50.0" in compact
    assert len(compact.splitlines()) < len(narrow.splitlines())


def test_non_finite_values_are_shown_as_dashes_not_crashes():
    model = TelemetryModel()
    v = DemoVehicle()
    nan, inf = float("nan"), float("inf")
    deliver(model, v, [
        v.heartbeat(),
        mavlink.MAVLink_position_target_local_ned_message(1000, 1, 0b1001_1100_0000, 0, 0, 0, 0, 0, 0,
                                                          0, 0, 0, 0, 0),
        mavlink.MAVLink_local_position_ned_message(1000, nan, 1.0, inf, nan, 0, 0),
        mavlink.MAVLink_attitude_quaternion_message(1000, nan, 0, 0, 0, nan, 0, 0),
        mavlink.MAVLink_actuator_control_target_message(0, 0, [nan, inf, -inf, 0.5, 0, 0, 0, 0]),
    ], 1.0)
    assert model.tracking.err is None and model.tracking.n == 0  # no NaN in the statistics
    assert model.attitude.euler_rad is None
    out = text_of(model)
    assert "nan" not in out.lower() and "inf" not in out.lower().replace("info", "")
    assert "0.500" in out
