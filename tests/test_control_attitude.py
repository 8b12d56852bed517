"""Attitude channel (eqs 28-31): error sign (docs/DESIGN.md#d2-attitude-error-sign), torque direction, double cover,
rotation of w^r into the body frame, and a closed single-axis loop that converges."""

from __future__ import annotations

import math

import pytest

from rctfc.control.attitude import AttitudeControl
from rctfc.quat import from_euler, qmul, rotate
from rctfc.vehicle import VehicleParams

P = VehicleParams()
Z3 = (0.0, 0.0, 0.0)
LEVEL = (1.0, 0.0, 0.0, 0.0)


def make(rct: bool = False, **kw) -> AttitudeControl:
    return AttitudeControl(P, 1000.0, (100.0, 100.0, 25.0), (20.0, 20.0, 10.0), (500.0, 500.0, 100.0),
                           rct_enabled=rct, **kw)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_small_positive_angle_error_gives_positive_e_q_and_restoring_torque(axis):
    ang = [0.0, 0.0, 0.0]
    ang[axis] = 0.02  # actual attitude rotated +0.02 rad about the axis, desired level
    q = from_euler(*ang)
    c = make()
    u = c.update(q, Z3, LEVEL, Z3, Z3)
    assert c.e_q[axis] == pytest.approx(0.02, rel=1e-3)  # 2 sin(0.01) ~ 0.02: actual - desired
    assert all(abs(c.e_q[i]) < 1e-12 for i in range(3) if i != axis)
    assert u[axis] < 0.0  # torque input opposite to the error
    # torque from eq (3) with the mixer's inputs: tau_x = l k_fw u2, tau_y = l k_fw u3, tau_z = k_fm k_fw u4
    tau = (P.arm_length_m * P.k_fw_n_s2 * u[0], P.arm_length_m * P.k_fw_n_s2 * u[1], P.k_fm_m * P.k_fw_n_s2 * u[2])
    assert tau[axis] * ang[axis] < 0.0
    # and the magnitude is K_p e_q / A_tau
    a = (P.arm_length_m * P.k_fw_n_s2 / P.jx_kg_m2, P.arm_length_m * P.k_fw_n_s2 / P.jy_kg_m2,
         P.k_fm_m * P.k_fw_n_s2 / P.jz_kg_m2)[axis]
    assert u[axis] == pytest.approx(-c.k_p[axis] * c.e_q[axis] / a)


def test_error_is_relative_to_the_desired_attitude_and_sign_invariant():
    q_r = from_euler(0.3, -0.2, 0.5)
    delta = from_euler(0.01, 0.0, 0.0)  # small extra roll in the body frame: q = q_r (x) delta
    q = qmul(q_r, delta)
    c = make()
    c.update(q, Z3, q_r, Z3, Z3)
    assert c.e_q == pytest.approx((2 * math.sin(0.005), 0.0, 0.0), abs=1e-12)
    e1 = c.e_q
    c.update(tuple(-x for x in q), Z3, q_r, Z3, Z3)  # -q is the same attitude
    assert c.e_q == pytest.approx(e1, abs=1e-12)


def test_rate_error_and_damping():
    c = make()
    u = c.update(LEVEL, (0.1, 0.0, 0.0), LEVEL, Z3, Z3)
    assert c.e_w == (0.1, 0.0, 0.0)
    assert u[0] < 0.0  # damping opposes the roll rate
    # a desired rate equal to the actual one cancels the rate error (q = q_r: no rotation needed)
    c.update(LEVEL, (0.1, -0.2, 0.3), LEVEL, (0.1, -0.2, 0.3), Z3)
    assert c.e_w == pytest.approx(Z3, abs=1e-15)


def test_desired_rate_is_rotated_into_the_current_body_frame():
    q_r = LEVEL
    q = from_euler(0.0, 0.0, math.pi / 2)  # body yawed 90 deg from desired
    c = make()
    w_r = (1.0, 0.0, 0.0)  # desired roll rate about the desired x axis
    c.update(q, Z3, q_r, w_r, Z3)
    # desired x axis is the body's -y axis: R(q_e)^T w_r = (0, -1, 0), so e_w = -(0, -1, 0)
    assert c.e_w == pytest.approx((0.0, 1.0, 0.0), abs=1e-12)
    assert rotate((q[0], -q[1], -q[2], -q[3]), w_r) == pytest.approx((0.0, -1.0, 0.0), abs=1e-12)


def test_gyro_feedforward_cancels_the_gyroscopic_term():
    c = make(gyro_ff=True)
    w = (0.0, 0.4, 0.5)  # (w x J w)_x = (Jz - Jy) wy wz != 0 since Jz != Jy
    u = c.update(LEVEL, w, LEVEL, Z3, Z3)
    c0 = make()
    u0 = c0.update(LEVEL, w, LEVEL, Z3, Z3)
    # extra torque input on x = (w x J w)_x / (l k_fw) = (Jz - Jy) wy wz / (l k_fw)
    extra = (P.jz_kg_m2 - P.jy_kg_m2) * 0.4 * 0.5 / (P.arm_length_m * P.k_fw_n_s2)
    assert u[0] - u0[0] == pytest.approx(extra, rel=1e-9)


@pytest.mark.parametrize("hold", ["zoh", "foh"])
@pytest.mark.parametrize("form", ["error", "rate"])
@pytest.mark.parametrize("rct", [False, True])
def test_single_axis_loop_converges_and_rct_rejects_a_constant_torque(form, hold, rct):
    """Roll only: true input gain 0.7 x nominal, constant 0.2 N m disturbance, start 0.1 rad off."""
    c = AttitudeControl(P, 1000.0, (100.0, 100.0, 25.0), (20.0, 20.0, 10.0), (500.0, 500.0, 100.0),
                        form=form, hold=hold, rct_enabled=rct)
    a_true = 0.7 * P.arm_length_m * P.k_fw_n_s2 / P.jx_kg_m2
    d = 0.2 / P.jx_kg_m2
    phi, p = 0.1, 0.0
    h = 1e-4
    for _ in range(8000):  # 8 s (form error with ZOH has a slow mode, ~0.6 rad/s, see stability.py)
        q = (math.cos(phi / 2), math.sin(phi / 2), 0.0, 0.0)
        u2, u3, u4 = c.update(q, (p, 0.0, 0.0), LEVEL, Z3, Z3)
        c.set_applied(u2, u3, u4)
        for _ in range(10):
            acc = a_true * u2 + d
            phi, p = phi + h * p + 0.5 * h * h * acc, p + h * acc
    steady = d / (0.7 * 100.0)  # PD alone: rho K_p phi = d
    if rct and form == "error" and hold == "zoh":
        # the slow mode of this discretisation: the 0.1 rad start decays as exp(-0.6 t), not exp(-10 t)
        assert 0.1 * math.exp(-0.8 * 8.0) < abs(phi) < 0.1 * math.exp(-0.4 * 8.0)
    elif rct:
        assert abs(phi) < 0.01 * steady
    else:
        assert phi == pytest.approx(steady, rel=0.02)
