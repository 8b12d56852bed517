"""The shared normalization of thrust and group-0 torques (rctfc/actuation.py) against eqs (3)-(5)."""

import itertools
import math

import pytest

from rctfc.actuation import (
    hover_throttle,
    max_thrust_n,
    max_torque_nm,
    mix_group0,
    normalized_to_thrust,
    thrust_to_normalized,
    unmix_group0,
)
from rctfc.control.mixer import w2_to_inputs
from rctfc.vehicle import VehicleParams

P = VehicleParams()


def wrench(c, p=P):
    """Collective thrust (N) and FRD torque (N m) of rotor commands, from eqs (3)-(5)."""
    u1, u2, u3, u4 = w2_to_inputs(tuple(ci * p.w2_max for ci in c))
    k = p.k_fw_n_s2
    return k * u1, (p.arm_length_m * k * u2, p.arm_length_m * k * u3, p.k_fm_m * k * u4)


def test_hover_throttle_carries_the_weight():
    t = hover_throttle(P)
    f, _ = wrench((t, t, t, t))
    assert f == pytest.approx(P.mass_kg * P.g_m_s2)
    assert 0.3 < t < 0.32  # 2 kg, k_fw 1.3e-5, w_max 1100 rad/s: 19.62 N of 62.9 N
    assert normalized_to_thrust(thrust_to_normalized(12.3, 2.0, t), 2.0, t) == pytest.approx(12.3)
    assert thrust_to_normalized(P.mass_kg * P.g_m_s2, P.mass_kg, t) == pytest.approx(t)
    assert max_thrust_n(P) == pytest.approx(4 * P.k_fw_n_s2 * 1100.0**2)


@pytest.mark.parametrize("g0", [(1, 0, 0, 0.5), (0, 1, 0, 0.5), (0, 0, 1, 0.5), (0.3, -0.2, 0.1, 0.4)])
def test_group0_torques_match_the_physical_scale(g0):
    roll, pitch, yaw, thrust = g0
    f, tau = wrench(mix_group0(roll, pitch, yaw, thrust))
    tmax = max_torque_nm(P)
    assert f == pytest.approx(thrust * max_thrust_n(P))
    assert tau == pytest.approx((roll * tmax[0], pitch * tmax[1], yaw * tmax[2]))


def test_positive_roll_speeds_up_the_left_rotor():
    c = mix_group0(0.2, 0.0, 0.0, 0.5)
    assert c[1] > 0.5 > c[3]  # rotor 2 left, rotor 4 right: right wing down is +roll (FRD)
    assert c[0] == c[2] == 0.5


def test_unmix_inverts_mix_and_stays_in_range():
    grid = (0.0, 0.3, 1.0)
    for c in itertools.product(grid, repeat=4):
        g0 = unmix_group0(c)
        assert all(-1.0 <= v <= 1.0 for v in g0[:3]) and 0.0 <= g0[3] <= 1.0
        assert mix_group0(*g0) == pytest.approx(c)
    assert not math.isclose(unmix_group0((1, 0, 1, 0))[2], 0.0)
