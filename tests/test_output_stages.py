"""Output stages (rctfc/node/output.py) and the setpoint split (rctfc/control/setpoint.py)."""

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from rctfc.actuation import hover_throttle, max_thrust_n, mix_group0
from rctfc.control import make_controller
from rctfc.errors import InputError
from rctfc.node.modes import ARDUPILOT, PX4, check_profile
from rctfc.node.output import MASK_ATTITUDE_IGNORE, MASK_BODY_RATES_IGNORE, make_output
from rctfc.node.vehicle_info import PreflightError, VehicleInfo, check_guided_thrust, hover_from_params
from rctfc.quat import from_euler
from rctfc.types import RefSample, VehicleState
from rctfc.vehicle import VehicleParams

NOM = VehicleParams()
HOVER = hover_throttle(NOM)
STATE = VehicleState(1.0, (0.1, -0.2, 0.05), (0.0, 0.1, 0.0), from_euler(0.02, -0.01, 0.0), (0.1, 0.0, 0.0))
REF = RefSample(pos=(0.0, 0.0, 0.0), acc=(0.3, 0.0, 0.0))
MAV = mavlink.MAVLink(None, 1, 191)


def rct(rate=1000.0, **kw):
    return make_controller("rct", NOM, rate, **kw)


def decode(msg):
    return MAV.decode(bytearray(msg.pack(MAV)))


def test_rotors_sends_the_rotor_commands():
    out_stage = make_output("rotors", rct(), NOM)
    out = out_stage.update(STATE, REF)
    m = decode(out_stage.encode(MAV, 1, 1000))
    assert m.get_type() == "SET_ACTUATOR_CONTROL_TARGET" and m.time_usec == 1_000_000
    assert tuple(m.controls[:4]) == pytest.approx(out.rotor_cmd, abs=1e-6)


def test_px4_actuators_mix_back_to_the_same_rotor_commands():
    out_stage = make_output("px4-actuators", rct(), NOM)
    out = out_stage.update(STATE, REF)
    m = decode(out_stage.encode(MAV, 1, 1000))
    roll, pitch, yaw, thrust = m.controls[:4]
    assert mix_group0(roll, pitch, yaw, thrust) == pytest.approx(out.rotor_cmd, abs=1e-6)
    assert roll != 0.0 and pitch != 0.0 and 0.0 < thrust < 1.0
    assert tuple(m.controls[4:]) == (0.0, 0.0, 0.0, 0.0)


def test_attitude_split_gives_the_full_cascades_desired_attitude_and_thrust():
    full = rct().update(STATE, REF)
    stage = make_output("attitude", rct(stages="position"), NOM, HOVER, autopilot=12)
    out = stage.update(STATE, REF)
    assert out.quat_ref == pytest.approx(full.quat_ref, abs=1e-12)
    assert out.thrust_n == pytest.approx(full.thrust_n, rel=1e-12)
    m = decode(stage.encode(MAV, 1, 1234))
    assert m.get_type() == "SET_ATTITUDE_TARGET" and m.time_boot_ms == 1234
    assert m.type_mask == MASK_BODY_RATES_IGNORE  # PX4 ignores rates beside an attitude
    assert tuple(m.q) == pytest.approx(full.quat_ref, abs=1e-6)
    assert m.thrust == pytest.approx(full.thrust_n / max_thrust_n(NOM), abs=1e-6)
    assert all(math.isnan(c) for c in out.rotor_cmd)  # the autopilot mixes, nothing to claim


def test_attitude_for_ardupilot_sends_the_rate_feedforward():
    stage = make_output("attitude", rct(stages="position"), NOM, HOVER, autopilot=3)
    stage.update(STATE, RefSample(jerk=(0.0, 1.0, 0.0)))
    m = decode(stage.encode(MAV, 1, 10))
    assert m.type_mask == 0 and m.body_roll_rate != 0.0


def test_thrust_is_clipped_and_reported():
    stage = make_output("attitude", rct(stages="position"), NOM, HOVER)
    out = stage.update(VehicleState(0.0, (0.0, 0.0, 50.0)), RefSample())  # 50 m below: full climb
    assert stage.sp.thrust == 1.0 and out.saturated


def test_rates_close_the_attitude_error_offboard():
    stage = make_output("rates", rct(stages="position"), NOM, HOVER)
    level_ref = RefSample()
    rolled = VehicleState(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), from_euler(0.1, 0.0, 0.0))
    stage.update(rolled, level_ref)
    sp = stage.sp
    assert sp.rates_frd_rad_s[0] == pytest.approx(-6.5 * 0.1, rel=0.02)  # PX4 MC_ROLL_P on the roll error
    m = decode(stage.encode(MAV, 1, 10))
    assert m.type_mask == MASK_ATTITUDE_IGNORE and m.body_roll_rate == pytest.approx(sp.rates_frd_rad_s[0])


def test_stability_check_knows_the_profile():
    with pytest.raises(InputError, match="g_tau"):
        rct(250.0, preset="paper")  # the paper's g_tau = 500 needs about 1 kHz when eqs 28-31 run offboard
    rct(250.0, preset="paper", stages="position")  # the autopilot closes the attitude loop: only g_p is checked
    with pytest.raises(InputError, match="g_p"):
        rct(100.0, stages="position", g_p="100,100,100", stability_delay_steps=1)  # but g_p still is


def test_profiles_the_autopilot_does_not_take_are_refused():
    for profile in ("rotors", "px4-actuators"):
        with pytest.raises(InputError, match="ArduPilot does not accept"):
            check_profile(ARDUPILOT, profile)
    for profile in ("rotors", "px4-actuators", "attitude", "rates"):
        check_profile(PX4, profile)


def test_ardupilot_thrust_needs_guid_options_bit_3():
    info = VehicleInfo(autopilot=3, params={"GUID_OPTIONS": 0.0})
    with pytest.raises(PreflightError, match="GUID_OPTIONS = 0 lacks bit 3.*set GUID_OPTIONS to 8"):
        check_guided_thrust(info, "attitude")
    info.params["GUID_OPTIONS"] = 9.0
    check_guided_thrust(info, "rates")
    check_guided_thrust(VehicleInfo(autopilot=12), "attitude")  # PX4: thrust is thrust


def test_hover_throttle_from_flag_or_parameter():
    assert hover_from_params(VehicleInfo(12, params={"MPC_THR_HOVER": 0.4}), None) == (0.4, "MPC_THR_HOVER")
    assert hover_from_params(VehicleInfo(3, params={"MOT_THST_HOVER": 0.35}), 0.3) == (0.3, "--hover-throttle")
    with pytest.raises(PreflightError, match="MOT_THST_HOVER not read.*--hover-throttle"):
        hover_from_params(VehicleInfo(3), None)
