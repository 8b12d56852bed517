"""Desired attitude (docs/DESIGN.md#d5-desired-attitude): zero yaw, thrust axis, tilt limit; desired body rates."""

from __future__ import annotations

import math

import pytest

from rctfc.closed_loop import SineReference
from rctfc.control.desired_attitude import DesiredAttitude, DesiredRate, feedforward_rate, zero_yaw_quat
from rctfc.quat import qconj, qmul, rotate, to_euler

CASES = [(0.0, 0.0), (0.1, 0.0), (0.0, -0.2), (0.3, 0.25), (-0.3, 0.25), (-0.05, -0.45)]  # |b3_h| < 1


@pytest.mark.parametrize("up1, up2", CASES)
def test_zero_yaw_and_thrust_axis(up1, up2):
    d = DesiredAttitude(math.radians(80.0))
    q = d.update(up1, up2)
    q0, q1, q2, q3 = q
    assert q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3 == pytest.approx(1.0, abs=1e-12)
    assert q1 * q2 + q0 * q3 == pytest.approx(0.0, abs=1e-12)  # zero-yaw constraint of section 3.4
    # the paper's virtual inputs are reproduced: u_p1 = q1 q3 + q0 q2, u_p2 = q2 q3 - q0 q1
    assert q1 * q3 + q0 * q2 == pytest.approx(up1, abs=1e-12)
    assert q2 * q3 - q0 * q1 == pytest.approx(up2, abs=1e-12)
    b3 = rotate(q, (0.0, 0.0, 1.0))  # thrust axis (body z) in NED
    assert b3[0] == pytest.approx(2 * up1, abs=1e-12) and b3[1] == pytest.approx(2 * up2, abs=1e-12)
    assert b3[2] > 0.0  # pointing down: thrust (along -z body) points up
    assert not d.limited


def test_thrust_direction_produces_the_requested_acceleration_direction():
    # want +x (north) acceleration: thrust -b3 must lean north, so b3_x < 0, i.e. u_p1 < 0: pitch down
    q = zero_yaw_quat(-0.2, 0.0)
    roll, pitch, yaw = to_euler(q)
    assert pitch < 0.0 and abs(roll) < 1e-12 and abs(yaw) < 1e-12
    # want +y (east) acceleration: b3_y < 0: positive roll (right side down in FRD)
    roll, pitch, yaw = to_euler(zero_yaw_quat(0.0, -0.2))
    assert roll > 0.0 and abs(pitch) < 1e-12 and abs(yaw) < 1e-12


def test_tilt_limit_scales_the_horizontal_part_and_keeps_its_direction():
    d = DesiredAttitude(math.radians(35.0))
    q = d.update(0.4, -0.3)  # |b3_h| = 1.0: far beyond 35 deg
    assert d.limited
    b3 = rotate(q, (0.0, 0.0, 1.0))
    tilt = math.acos(b3[2])
    assert tilt == pytest.approx(math.radians(35.0), abs=1e-9)
    assert b3[0] / b3[1] == pytest.approx(0.4 / -0.3)
    assert (d.up1, d.up2) == pytest.approx((0.5 * b3[0], 0.5 * b3[1]))
    with pytest.raises(ValueError):
        DesiredAttitude(math.radians(95.0))


def body_rate_fd(qa, qb, dt):
    dq = qmul(qconj(qa), qb)
    s = 2.0 if dq[0] >= 0 else -2.0
    return (s * dq[1] / dt, s * dq[2] / dt, s * dq[3] / dt)


def q_of_ref(ref, g=9.81):
    n = (-ref.acc[0], -ref.acc[1], g - ref.acc[2])
    r = math.sqrt(sum(x * x for x in n))
    return zero_yaw_quat(n[0] / r, n[1] / r)


def test_feedforward_rate_matches_finite_differences_of_the_reference_attitude():
    # a brisk reference (2 m at 2 rad/s) so that the rates are large
    ref = SineReference(amplitude_m=(2.0, -1.5, 1.0), omega_rad_s=2.0, phase_rad=(0.3, 1.0, 0.0), ramp_s=1.0)
    h = 1e-5
    for t in (0.4, 1.3, 2.7, 5.1):
        w, wd = feedforward_rate(ref.sample(t).acc, ref.sample(t).jerk, ref.sample(t).snap, 9.81)
        w_fd = body_rate_fd(q_of_ref(ref.sample(t - h)), q_of_ref(ref.sample(t + h)), 2 * h)
        assert w == pytest.approx(w_fd, abs=1e-6)
        wp = feedforward_rate(ref.sample(t + h).acc, ref.sample(t + h).jerk, ref.sample(t + h).snap, 9.81)[0]
        wm = feedforward_rate(ref.sample(t - h).acc, ref.sample(t - h).jerk, ref.sample(t - h).snap, 9.81)[0]
        wd_fd = tuple((a - b) / (2 * h) for a, b in zip(wp, wm, strict=True))
        assert wd == pytest.approx(wd_fd, abs=1e-4)
        assert max(abs(x) for x in w) > 0.05  # not trivially zero


def test_filtered_rate_converges_to_a_constant_rotation_rate():
    rate, tau = 1000.0, 0.02
    dr = DesiredRate("filtered", rate, tau)
    w_true = (0.3, -0.2, 0.0)  # rotate about a fixed body axis at a constant rate
    n = math.sqrt(sum(x * x for x in w_true))
    axis = tuple(x / n for x in w_true)
    for k in range(400):
        ang = n * k / rate
        q = (math.cos(ang / 2), *(math.sin(ang / 2) * a for a in axis))
        w, wd = dr.update(q, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)
    assert w == pytest.approx(w_true, abs=1e-6)  # 0.4 s = 20 tau after the start
    assert wd == pytest.approx((0.0, 0.0, 0.0), abs=1e-5)
    assert DesiredRate("zero", rate).update(q, (1.0,) * 3, (1.0,) * 3, (1.0,) * 3) == ((0.0,) * 3, (0.0,) * 3)
