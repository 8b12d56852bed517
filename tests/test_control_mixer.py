"""Mixer: exact inverse of eq (5), clipping into the rotor limits, saturation flag, torque signs."""

from __future__ import annotations

import pytest

from rctfc.control.mixer import Mixer, inputs_to_w2, w2_to_inputs
from rctfc.vehicle import VehicleParams

P = VehicleParams()


def test_round_trip_u_to_w2_to_u():
    for u in [(1.5e6, 1e4, -2e4, 3e4), (4e5, 0.0, 0.0, 0.0), (1.2e6, -3e5, 2e5, -1e5)]:
        back = w2_to_inputs(inputs_to_w2(*u))
        assert back == pytest.approx(u, rel=1e-12, abs=1e-6)


def test_round_trip_w2_to_u_to_w2():
    w2 = (3.1e5, 4.2e5, 5.3e5, 2.0e5)
    assert inputs_to_w2(*w2_to_inputs(w2)) == pytest.approx(w2, rel=1e-12)


def test_hover_is_four_equal_rotors_and_unsaturated():
    m = Mixer(P)
    w2h = P.hover_w_rad_s**2
    c = m.update(4 * w2h, 0.0, 0.0, 0.0)
    assert c == pytest.approx((w2h / P.w2_max,) * 4)
    assert not m.saturated and m.saturation_count == 0
    assert m.applied == pytest.approx((4 * w2h, 0.0, 0.0, 0.0))


def test_torque_inputs_drive_the_rotors_of_eq3():
    # u2 = w2^2 - w4^2 > 0 -> tau_x = l (f2 - f4) > 0: rotor 2 (left) faster than rotor 4 (right)
    w2 = inputs_to_w2(1.6e6, 1e5, 0.0, 0.0)
    assert w2[1] > w2[3] and w2[0] == pytest.approx(w2[2])
    # u3 > 0: rotor 1 (front) faster than rotor 3 (behind) -> tau_y > 0 (nose up in FRD)
    w2 = inputs_to_w2(1.6e6, 0.0, 1e5, 0.0)
    assert w2[0] > w2[2] and w2[1] == pytest.approx(w2[3])
    # u4 > 0: rotors 1 and 3 faster than 2 and 4
    w2 = inputs_to_w2(1.6e6, 0.0, 0.0, 1e5)
    assert w2[0] == pytest.approx(w2[2]) and w2[0] > w2[1] and w2[1] == pytest.approx(w2[3])


def test_clipping_sets_flag_counts_and_reports_applied_inputs():
    m = Mixer(P)
    m.update(4.6e6, 0.0, 0.0, 0.0)  # 1.15e6 per rotor, just below w_max^2 = 1.21e6
    assert not m.saturated
    c = m.update(4.0e6, 6e5, 0.0, 0.0)  # w2^2 = 1e6 + 3e5 > w_max^2
    assert m.saturated and m.saturation_count == 1
    assert max(c) == pytest.approx(1.0)
    assert all(0.0 <= ci <= 1.0 for ci in c)
    assert m.w2[1] == pytest.approx(P.w2_max)
    # applied inputs are eq (5) of the clipped speeds, smaller than requested on u2 and u1
    assert m.applied == pytest.approx(w2_to_inputs(m.w2))
    assert m.applied[1] < 6e5 and m.applied[0] < 4.0e6
    c = m.update(0.0, 0.0, 0.0, 0.0)  # below w_min: every rotor held at w_min^2
    assert m.saturated and m.saturation_count == 2
    assert m.w2 == pytest.approx((P.w2_min,) * 4)
    assert c == pytest.approx((P.w2_min / P.w2_max,) * 4)
    m.reset()
    assert m.saturation_count == 0 and not m.saturated


def test_bad_limits_rejected():
    with pytest.raises(ValueError):
        Mixer(VehicleParams(w_min_rad_s=500.0, w_max_rad_s=400.0))


def test_prioritized_keeps_thrust_and_torque_direction_and_sacrifices_yaw():
    m = Mixer(P, mode="prioritized")
    w2h = P.hover_w_rad_s**2
    u1 = 4 * w2h
    c = m.update(u1, 2e6, 1e6, 5e5)  # roll/pitch far beyond the room around hover, plus yaw
    assert m.saturated and m.saturation_count == 1
    u = m.applied
    assert u == pytest.approx(w2_to_inputs(m.w2), rel=1e-9, abs=1e-3)
    assert u[0] == pytest.approx(u1, rel=1e-9)  # thrust kept
    assert u[1] / u[2] == pytest.approx(2.0, rel=1e-9)  # roll/pitch scaled together: same direction
    assert abs(u[3]) < 1e-3 * u1  # no room left for yaw
    assert all(P.w2_min - 1e-6 <= w <= P.w2_max + 1e-6 for w in m.w2)
    assert all(0.0 <= ci <= 1.0 for ci in c)
    # clip mode on the same request changes the thrust and produces yaw
    mc = Mixer(P)
    mc.update(u1, 2e6, 1e6, 5e5)
    assert abs(mc.applied[0] - u1) > 1e4


def test_prioritized_is_exact_when_nothing_saturates():
    m = Mixer(P, mode="prioritized")
    req = (1.6e6, 1e4, -2e4, 3e4)
    m.update(*req)
    assert not m.saturated and m.applied == pytest.approx(req)
    m.update(1.6e6, 1e4, -2e4, 1.8e6)  # only yaw too large: clamped, roll/pitch and thrust untouched
    assert m.saturated
    assert m.applied[:3] == pytest.approx((1.6e6, 1e4, -2e4), rel=1e-9) and 0 < m.applied[3] < 1.8e6
    with pytest.raises(ValueError):
        Mixer(P, mode="airmode")
