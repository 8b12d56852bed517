"""Composed RCT controller and the registry: options, gain readings, outputs, reset, errors."""

from __future__ import annotations

import math

import pytest

from rctfc.control import CONTROLLER_NAMES, CONTROLLER_OPTIONS, RCTConfig, make_controller
from rctfc.control.rct import RCTController
from rctfc.control.rct_config import PAPER_EQ16_OPTIONS, option_specs
from rctfc.errors import InputError
from rctfc.quat import from_euler
from rctfc.types import ControlOutput, RefSample, VehicleState
from rctfc.vehicle import VehicleParams

P = VehicleParams()


def test_registry_names_and_errors():
    assert CONTROLLER_NAMES == ("rct", "pid", "se3")
    c = make_controller("rct", P, 1000.0)
    assert isinstance(c, RCTController)
    with pytest.raises(InputError, match="unknown.*allowed: rct, pid, se3"):
        make_controller("lqr", P, 1000.0)
    with pytest.raises(InputError, match="unknown option 'g_x'"):
        make_controller("rct", P, 1000.0, g_x=3)
    with pytest.raises(InputError, match="rate_hz"):
        make_controller("rct", P, 0.0)


def test_paper_preset_is_the_paper_scenario_swapped():
    cfg = RCTConfig.from_options(preset="paper")
    assert cfg.preset == "paper" and not cfg.acc_ff and cfg.att_filter_rad_s == 0.0
    assert cfg.position_gains() == ((1.0, 1.0, 25.0), (2.0, 2.0, 10.0))  # (s+1)^2, (s+5)^2
    assert cfg.attitude_gains() == ((100.0, 100.0, 25.0), (20.0, 20.0, 10.0))  # (s+10)^2, (s+5)^2
    assert cfg.g_p == (50.0, 50.0, 50.0) and cfg.g_tau == (500.0, 500.0, 100.0)
    lit = RCTConfig.from_options(gain_reading="literal", preset="paper")
    assert lit.position_gains() == ((2.0, 2.0, 10.0), (1.0, 1.0, 25.0))  # s^2 + s + 2, s^2 + 25 s + 10
    assert lit.attitude_gains() == ((20.0, 20.0, 10.0), (100.0, 100.0, 25.0))
    c = RCTController(P, 1000.0, preset="paper")
    assert c.attitude.k_p == (100.0, 100.0, 25.0) and c.position.k_d == (2.0, 2.0, 10.0)
    # the default: (s+2)^2 in x/y, g_tau = 50, reference acceleration fed forward, attitude filtered
    d = RCTConfig()
    assert d.position_gains() == ((4.0, 4.0, 25.0), (4.0, 4.0, 10.0)) and d.g_tau == (50.0, 50.0, 50.0)
    assert d.acc_ff and d.att_filter_rad_s == 10.0
    # a preset is a starting point: other options still change it, whatever their order
    assert RCTConfig.from_options(g_p=20, preset="paper").g_p == (20.0, 20.0, 20.0)
    with pytest.raises(InputError, match="preset = 'fast' unknown"):
        RCTConfig.from_options(preset="fast")


def test_option_parsing_and_validation():
    cfg = RCTConfig.from_options(g_tau="300,300,80", rct_enabled="false", tilt_max_deg="20", g_p=40)
    assert cfg.g_tau == (300.0, 300.0, 80.0) and cfg.rct_enabled is False
    assert cfg.tilt_max_deg == 20.0 and cfg.g_p == (40.0, 40.0, 40.0)
    for bad, match in [
        ({"gain_reading": "sideways"}, "gain_reading.*allowed: swapped, literal"),
        ({"g_tau": "1,2"}, "g_tau.*3 comma-separated"),
        ({"g_tau": (500.0, -1.0, 100.0)}, "g_tau.*> 0"),
        ({"rct_enabled": "maybe"}, "rct_enabled.*true or false"),
        ({"tilt_max_deg": 95}, "tilt_max_deg"),
        ({"stability_rho": (2.0, 1.0)}, "stability_rho"),
    ]:
        with pytest.raises(InputError, match=match):
            RCTConfig.from_options(**bad)
    names = {s.name for s in option_specs()}
    assert names == {f for f in RCTConfig.__dataclass_fields__} - {"given"}  # given: not an option
    assert all(s.help for s in CONTROLLER_OPTIONS["rct"])
    assert RCTConfig.from_options(**PAPER_EQ16_OPTIONS).rct_form == "error"


def hover_state(**kw) -> VehicleState:
    return VehicleState(**kw)


def test_hover_output_and_diagnostics():
    c = RCTController(P, 1000.0)
    out = c.update(hover_state(), RefSample())
    assert isinstance(out, ControlOutput)
    c_hover = P.hover_w_rad_s**2 / P.w2_max
    assert out.rotor_cmd == pytest.approx((c_hover,) * 4)
    assert not out.saturated
    assert out.thrust_n == pytest.approx(P.mass_kg * P.g_m_s2)
    assert out.quat_ref == pytest.approx((1.0, 0.0, 0.0, 0.0))
    for key in ("e_q_x", "v_p_z", "v_a_x", "f_t_n", "tilt_limited", "sat_count"):
        assert key in out.extra and math.isfinite(out.extra[key])


def test_roll_error_drives_the_rotors_of_eq3():
    # rolled +0.1 rad (right side down, FRD), desired level: torque about -x, rotor 4 (right) speeds up
    c = RCTController(P, 1000.0)
    out = c.update(hover_state(quat=from_euler(0.1, 0.0, 0.0)), RefSample())
    c1, c2, c3, c4 = out.rotor_cmd
    assert c4 > c2 and out.extra["e_q_x"] > 0.0


def test_saturation_is_reported_and_counted():
    c = RCTController(P, 1000.0)
    out = c.update(hover_state(pos_ned_m=(0.0, 0.0, 50.0)), RefSample())  # 50 m below: full thrust
    assert out.saturated and out.extra["sat_count"] == 1.0
    assert max(out.rotor_cmd) == pytest.approx(1.0)


def test_reset_reproduces_the_same_sequence():
    c = RCTController(P, 1000.0)
    states = [hover_state(pos_ned_m=(0.01 * k, -0.02 * k, 0.005 * k), vel_ned_m_s=(0.1, 0.0, -0.1),
                          quat=from_euler(0.01 * k, -0.005 * k, 0.0)) for k in range(20)]
    ref = RefSample(pos=(0.1, 0.2, -0.1))
    first = [c.update(s, ref).rotor_cmd for s in states]
    c.reset()
    second = [c.update(s, ref).rotor_cmd for s in states]
    assert first == second
    assert first[0] != first[-1]  # the sequence is not trivially constant


def test_rct_switch_zeroes_the_compensators():
    c = RCTController(P, 1000.0, rct_enabled=False)
    for _ in range(50):
        out = c.update(hover_state(pos_ned_m=(0.2, 0.0, 0.1)), RefSample())
    assert all(out.extra[k] == 0.0 for k in ("v_p_x", "v_p_y", "v_p_z", "v_a_x", "v_a_y", "v_a_z"))
    c.set_rct_enabled(True)
    for k in range(50):
        out = c.update(hover_state(pos_ned_m=(0.2, 0.0, 0.1), vel_ned_m_s=(0.0, 0.0, 0.01 * k)), RefSample())
    assert out.extra["v_p_z"] != 0.0
