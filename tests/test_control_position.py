"""Position channels (eqs 12-16, 25-27): hover, signs, tilt compensation, gravity feed-forward
(docs/DESIGN.md#d3-gravity-feed-forward) and the anti-windup of feeding the applied (clipped) input to the RCT
filter."""

from __future__ import annotations

import math

import pytest

from rctfc.control.position import PositionControl
from rctfc.quat import from_euler
from rctfc.types import RefSample
from rctfc.vehicle import VehicleParams

P = VehicleParams()
Z3 = (0.0, 0.0, 0.0)
LEVEL = (1.0, 0.0, 0.0, 0.0)
HOVER_U1 = P.mass_kg * P.g_m_s2 / P.k_fw_n_s2


def make(**kw) -> PositionControl:
    return PositionControl(P, 1000.0, (1.0, 1.0, 25.0), (2.0, 2.0, 10.0), (50.0, 50.0, 50.0), **kw)


def test_hover_on_the_reference_needs_the_weight_and_no_tilt():
    c = make()
    u1, f_t, up1, up2 = c.update(Z3, Z3, LEVEL, RefSample())
    assert u1 == pytest.approx(HOVER_U1)
    assert f_t == pytest.approx(P.mass_kg * P.g_m_s2)
    assert (up1, up2) == (0.0, 0.0)


def test_tilt_is_compensated_in_u1_with_a_floor():
    c = make(r33_floor=0.5)
    q = from_euler(math.radians(30.0), 0.0, 0.0)
    u1, _, _, _ = c.update(Z3, Z3, q, RefSample())
    assert u1 == pytest.approx(HOVER_U1 / math.cos(math.radians(30.0)))
    q = from_euler(math.radians(80.0), 0.0, 0.0)  # beyond the floor cos 60 = 0.5
    u1, _, _, _ = c.update(Z3, Z3, q, RefSample())
    assert u1 == pytest.approx(HOVER_U1 / 0.5)


def test_error_signs_ned():
    c = make(rct_enabled=False)
    # 1 m north of the reference: accelerate south, thrust (-b3) leans south, so b3_x = 2 u_p1 > 0
    _, _, up1, up2 = c.update((1.0, 0.0, 0.0), Z3, LEVEL, RefSample())
    assert up1 > 0.0 and up2 == 0.0
    _, _, up1, up2 = c.update((0.0, -1.0, 0.0), Z3, LEVEL, RefSample())  # 1 m west: go east
    assert up2 < 0.0 and up1 == 0.0
    u1, _, _, _ = c.update((0.0, 0.0, 0.5), Z3, LEVEL, RefSample())  # 0.5 m below: climb
    assert u1 == pytest.approx(HOVER_U1 * (1.0 + 25.0 * 0.5 / P.g_m_s2))
    # eq (26) magnitude: a_f1 f_T u_p1 = k_p e with f_T the vertical channel's thrust
    _, f_t, up1, _ = c.update((0.3, 0.0, 0.0), Z3, LEVEL, RefSample())
    assert (2.0 / P.mass_kg) * f_t * up1 == pytest.approx(1.0 * 0.3)


def test_reference_acceleration_feedforward():
    ref = RefSample(acc=(1.0, -0.5, -2.0))
    off = make(rct_enabled=False).update(Z3, Z3, LEVEL, ref)
    on = make(rct_enabled=False, acc_ff=True).update(Z3, Z3, LEVEL, ref)
    assert off[2] == 0.0 and off[0] == pytest.approx(HOVER_U1)
    assert on[0] == pytest.approx(HOVER_U1 * (P.g_m_s2 + 2.0) / P.g_m_s2)  # 2 m/s^2 upwards
    assert (2.0 / P.mass_kg) * on[1] * on[2] == pytest.approx(-1.0)  # -(a_f1 f_T u_p1) = +1 m/s^2 north
    assert (2.0 / P.mass_kg) * on[1] * on[3] == pytest.approx(0.5)


def fly_vertical(c: PositionControl, mass_true: float, seconds: float, u1_max: float = math.inf,
                 feed_requested: bool = False, z_ref: float = 0.0) -> list[float]:
    """Level vertical flight e'' = g - k_fw u1 / m_true; u1 clipped to [0, u1_max]. Returns z per cycle."""
    z = vz = 0.0
    out = []
    h = 1e-4
    for _ in range(int(seconds * 1000)):
        u1, _, _, _ = c.update((0.0, 0.0, z), (0.0, 0.0, vz), LEVEL, RefSample(pos=(0.0, 0.0, z_ref)))
        ua = min(max(u1, 0.0), u1_max)
        c.set_applied(u1 if feed_requested else ua, 0.0, 0.0)
        for _ in range(10):
            a = P.g_m_s2 - P.k_fw_n_s2 * ua / mass_true
            z, vz = z + h * vz + 0.5 * h * h * a, vz + h * a
        out.append(z)
    return out


@pytest.mark.parametrize("form", ["rate", "error"])
def test_without_gravity_feedforward_the_rct_absorbs_gravity(form):
    z = fly_vertical(make(form=form, gravity_ff=False), 1.4 * P.mass_kg, 5.0)
    assert abs(z[-1]) < 1e-3 and max(abs(x) for x in z) < 0.05
    z_off = fly_vertical(make(form=form, gravity_ff=False, rct_enabled=False), 1.4 * P.mass_kg, 5.0)
    assert z_off[-1] == pytest.approx(1.4 * P.g_m_s2 / 25.0, rel=0.02)  # PD alone: k_p e carries the weight


def test_rct_removes_the_mass_error_that_the_pd_loop_leaves():
    z_on = fly_vertical(make(), 1.4 * P.mass_kg, 5.0)
    z_off = fly_vertical(make(rct_enabled=False), 1.4 * P.mass_kg, 5.0)
    # PD alone with gravity fed forward: k_p e carries the missing 0.4 m g, e = 0.4 g / k_p below
    assert z_off[-1] == pytest.approx(0.4 * P.g_m_s2 / 25.0, rel=0.02)
    assert abs(z_on[-1]) < 1e-4


@pytest.mark.parametrize("form", ["rate", "error"])
def test_feeding_the_applied_input_prevents_windup(form):
    # climb 2 m with the thrust capped at 1.25 x the true weight: long saturation
    cap = 1.25 * 1.4 * HOVER_U1
    z_ok = fly_vertical(make(form=form), 1.4 * P.mass_kg, 8.0, u1_max=cap, z_ref=-2.0)
    z_wound = fly_vertical(make(form=form), 1.4 * P.mass_kg, 8.0, u1_max=cap, z_ref=-2.0, feed_requested=True)
    overshoot_ok = -2.0 - min(z_ok)
    overshoot_wound = -2.0 - min(z_wound)
    assert abs(z_ok[-1] + 2.0) < 1e-3
    assert overshoot_ok < 0.01
    assert overshoot_wound > 1.0  # fed the requested input, the filter winds up and overshoots metres
