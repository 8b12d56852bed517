"""Pieces of the PID and SE(3) baselines: error signs, thrust direction, anti-windup, allocation, options."""

from __future__ import annotations

import math

import pytest

from rctfc.control import make_controller
from rctfc.control.baseline_common import Allocator, hover_authority
from rctfc.control.pid import (
    AttitudeControl,
    PIDController,
    PositionControl,
    RateControl,
    attitude_from_thrust,
    shaped_p,
)
from rctfc.control.se3 import GeometricAttitudeControl, GeometricPositionControl, SE3Controller, attitude_error
from rctfc.errors import InputError
from rctfc.quat import from_euler, from_rotmat, qmul, rotate, rotmat, tilt_rad, to_euler
from rctfc.types import RefSample, VehicleState
from rctfc.vehicle import VehicleParams

P = VehicleParams()
G = P.g_m_s2
DT = 1e-3


# ------------------------------------------------------------------------------------------- SE(3)
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_se3_attitude_error_is_actual_minus_desired_for_a_small_rotation(axis: int) -> None:
    theta = 0.01
    q_d = from_euler(0.3, -0.2, 0.5)  # a non-trivial desired attitude
    half = [0.0, 0.0, 0.0]
    half[axis] = math.sin(theta / 2)
    q = qmul(q_d, (math.cos(theta / 2), *half))  # R = R_d exp(theta e_axis^): turned +theta in the body
    e = attitude_error(rotmat(q), rotmat(q_d))
    expect = [0.0, 0.0, 0.0]
    expect[axis] = theta
    assert e == pytest.approx(expect, abs=1e-6)
    # and the moment pushes back
    att = GeometricAttitudeControl((P.jx_kg_m2, P.jy_kg_m2, P.jz_kg_m2), DT)
    m = att.update(rotmat(q), (0.0, 0.0, 0.0), rotmat(q_d))
    assert m[axis] < 0.0
    assert att.e_R == pytest.approx(expect, abs=1e-6)


def test_se3_attitude_error_zero_when_aligned_and_antisymmetric() -> None:
    a, b = rotmat(from_euler(0.1, 0.2, -0.3)), rotmat(from_euler(-0.2, 0.05, 0.4))
    assert attitude_error(a, a) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert attitude_error(a, b) == pytest.approx(tuple(-x for x in attitude_error(b, a)), abs=1e-12)


def test_se3_hover_force_and_thrust_direction() -> None:
    pos = GeometricPositionControl(P.mass_kg, G, DT)
    level = rotmat((1.0, 0.0, 0.0, 0.0))
    f, rd = pos.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), level, RefSample())
    assert f == pytest.approx(P.mass_kg * G)
    assert rd == pytest.approx(level, abs=1e-12)
    # reference 1 m ahead (+x, north) and 0.5 m to the right (+y): thrust (along -b3d) leans that way
    f, rd = pos.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), level, RefSample(pos=(1.0, 0.5, 0.0)))
    thrust_dir = (-rd[2], -rd[5], -rd[8])  # -b3d, third column of R_d
    assert thrust_dir[0] > 0.0 and thrust_dir[1] > 0.0 and thrust_dir[2] < 0.0
    assert thrust_dir[0] == pytest.approx(2.0 * thrust_dir[1], rel=1e-9)
    roll, pitch, _ = to_euler(from_rotmat(rd))
    assert pitch < 0.0 < roll  # nose down to go north, right side down to go east (FRD)
    # Lee's heading construction: b2d is perpendicular to b1d = (cos yaw, sin yaw, 0) = (1, 0, 0)
    assert rd[1] == pytest.approx(0.0, abs=1e-12)
    # the reference below (+z, NED) lowers the thrust; above raises it
    f_dn, _ = pos.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), level, RefSample(pos=(0.0, 0.0, 0.5)))
    f_up, _ = pos.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), level, RefSample(pos=(0.0, 0.0, -0.5)))
    assert f_dn < P.mass_kg * G < f_up


def test_se3_tilt_limit_bounds_desired_tilt() -> None:
    pos = GeometricPositionControl(P.mass_kg, G, DT)
    pos.set_limits(10.0, 0.3)
    _, rd = pos.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), rotmat((1.0, 0.0, 0.0, 0.0)), RefSample(pos=(50.0, 0.0, 0.0)))
    assert math.acos(rd[8]) == pytest.approx(0.3, abs=1e-9)
    pos.set_limits(10.0, None)
    _, rd = pos.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), rotmat((1.0, 0.0, 0.0, 0.0)), RefSample(pos=(50.0, 0.0, 0.0)))
    assert math.acos(rd[8]) > 1.0


def test_se3_yaw_reference_sets_heading() -> None:
    c = SE3Controller(P, 1000.0)
    out = c.update(VehicleState(), RefSample(yaw=0.7))
    assert to_euler(out.quat_ref)[2] == pytest.approx(0.7, abs=1e-9)


def test_se3_feedforward_desired_rate_matches_a_turning_reference() -> None:
    att = GeometricAttitudeControl((P.jx_kg_m2, P.jy_kg_m2, P.jz_kg_m2), DT)
    att.set_feedforward(True, 0.01)
    rate = 0.4  # rad/s about body x of R_d
    for k in range(400):
        q_d = from_euler(rate * k * DT, 0.0, 0.0)
        att.update(rotmat(q_d), (0.0, 0.0, 0.0), rotmat(q_d))
    assert att.w_d == pytest.approx((rate, 0.0, 0.0), abs=1e-6)
    assert att.w_d_dot == pytest.approx((0.0, 0.0, 0.0), abs=1e-3)


# --------------------------------------------------------------------------------------------- PID
def test_pid_hover_thrust_and_direction_of_thrust() -> None:
    pc = PositionControl(P.mass_kg, G, DT)
    pc.set_limits((5.0, 5.0, 3.0), (3.0, 3.0, 6.0), 0.5, 1.0, 60.0)
    t = pc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), RefSample())
    assert t == pytest.approx((0.0, 0.0, -P.mass_kg * G))
    # reference ahead (+x) and to the left (-y): thrust leans +x, -y; attitude nose down, left side down
    pc.reset()
    t = pc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), RefSample(pos=(0.3, -0.3, 0.0)))
    assert t[0] > 0.0 and t[1] < 0.0 and t[2] < 0.0
    q = attitude_from_thrust(t, 0.0)
    roll, pitch, yaw = to_euler(q)
    assert pitch < 0.0 and roll < 0.0 and yaw == pytest.approx(0.0, abs=1e-12)
    assert to_euler(attitude_from_thrust(t, -2.0))[2] == pytest.approx(-2.0, abs=1e-12)
    # body -z of the desired attitude is along the thrust
    n = math.sqrt(sum(x * x for x in t))
    assert rotate(q, (0.0, 0.0, -1.0)) == pytest.approx(tuple(x / n for x in t), abs=1e-12)


def test_pid_tilt_limit_and_vertical_priority() -> None:
    pc = PositionControl(P.mass_kg, G, DT)
    pc.set_limits((5.0, 5.0, 3.0), (3.0, 3.0, 6.0), 0.25, 1.0, 60.0)
    t = pc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), RefSample(pos=(100.0, 0.0, 0.0)))
    tilt = math.atan2(math.hypot(t[0], t[1]), -t[2])
    assert tilt == pytest.approx(0.25, abs=1e-9)
    assert -t[2] == pytest.approx(P.mass_kg * G, rel=1e-9)  # vertical force kept at the weight
    # asking for more than thrust_max straight up: no tilt left, collective at the limit
    pc.reset()
    pc.set_limits((5.0, 5.0, 30.0), (3.0, 3.0, 6.0), 0.25, 1.0, 25.0)
    t = pc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), RefSample(pos=(100.0, 0.0, -100.0)))
    assert t == pytest.approx((0.0, 0.0, -25.0))


def test_pid_velocity_integrator_is_clamped_and_stops_under_saturation() -> None:
    pc = PositionControl(P.mass_kg, G, DT)
    pc.set_gains((1.0, 1.0, 1.0), (2.0, 2.0, 4.0), (5.0, 5.0, 5.0), (0.0, 0.0, 0.0))
    pc.set_limits((5.0, 5.0, 3.0), (0.8, 0.8, 2.0), 1.2, 1.0, 100.0)
    # a constant, unsaturated velocity error held for 10 s: unclamped the integrator would reach 2.5 m/s^2
    for _ in range(10_000):
        pc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), RefSample(vel=(0.05, 0.0, 0.1)))
    assert pc.vel_int[0] == pytest.approx(0.8)  # clamped
    assert pc.vel_int[2] == pytest.approx(2.0)
    assert pc.vel_int[1] == 0.0
    # deep in the tilt limit for 5 s (velocity error 5 m/s): back-calculation holds the horizontal
    # integrator at the acceleration the limit lets through, far below its clamp (plain: 125 -> 10)
    pc.reset()
    pc.set_limits((5.0, 5.0, 3.0), (10.0, 10.0, 10.0), 0.1, 1.0, 100.0)
    for _ in range(5_000):
        pc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), RefSample(pos=(20.0, 0.0, 0.0)))
    a_lim = G * math.tan(0.1)
    assert pc.acc_sp[0] == pytest.approx(a_lim)
    assert 0.0 < pc.vel_int[0] <= a_lim * 1.001


def test_pid_rate_integrator_clamped_and_frozen_while_saturated() -> None:
    rc = RateControl((P.jx_kg_m2, P.jy_kg_m2, P.jz_kg_m2), DT)
    rc.set_gains((10.0, 10.0, 10.0), (4.0, 4.0, 4.0), (0.0, 0.0, 0.0))
    rc.set_integrator_limit((0.5, 0.5, 0.5))
    for _ in range(2_000):
        rc.update((0.0, 0.0, 0.0), (0.2, -0.2, 0.0))
    assert rc.rate_int == pytest.approx((0.5, -0.5, 0.0))
    rc.reset()
    for _ in range(2_000):
        rc.update((0.0, 0.0, 0.0), (0.2, -0.2, 0.0), saturated=True)
    assert rc.rate_int == (0.0, 0.0, 0.0)
    # saturated, but the error now opposes the demand: unwinding is allowed
    rc.rate_int = (0.5, 0.0, 0.0)
    tau = rc.update((0.0, 0.0, 0.0), (-0.01, 0.0, 0.0), saturated=True)
    assert tau[0] > 0.0 and rc.rate_int[0] < 0.5


def test_pid_rate_torque_scales_with_nominal_inertia_and_gyro_term() -> None:
    rc = RateControl((P.jx_kg_m2, P.jy_kg_m2, P.jz_kg_m2), DT)
    rc.set_gains((10.0, 10.0, 10.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert rc.update((0.0, 0.0, 0.0), (0.1, 0.2, -0.3)) == pytest.approx(
        (1.25 * 1.0, 1.25 * 2.0, 2.5 * -3.0)
    )
    rc.reset()
    rc.gyro_compensation = True
    w = (0.3, 0.0, 0.4)
    tau = rc.update(w, w)  # zero rate error: only omega x J omega = (0, 0.4*1.25*0.3 - 0.3*2.5*0.4, 0)
    assert tau == pytest.approx((0.0, -0.15, 0.0), abs=1e-12)


def test_pid_attitude_error_sign_and_shaping() -> None:
    ac = AttitudeControl()
    ac.set_gains((8.0, 8.0, 3.0))
    ac.set_rate_limits((10.0, 10.0, 10.0))
    # desired 0.01 rad of roll from level: positive roll-rate setpoint, about kp * 0.01
    r = ac.update((1.0, 0.0, 0.0, 0.0), from_euler(0.01, 0.0, 0.0))
    assert r[0] == pytest.approx(0.08, rel=1e-3) and abs(r[1]) < 1e-9 and abs(r[2]) < 1e-6
    r = ac.update(from_euler(0.0, 0.0, 0.01), (1.0, 0.0, 0.0, 0.0))  # actual yawed +: yaw back
    assert r[2] == pytest.approx(-0.03, rel=1e-3)
    # shaping: beyond acc/kp^2 the rate grows as sqrt, continuous at the knee, odd
    kp, acc = 8.0, 1.2
    knee = acc / kp**2
    assert shaped_p(knee, kp, acc) == pytest.approx(kp * knee)
    assert shaped_p(knee * 1.000001, kp, acc) == pytest.approx(kp * knee, rel=1e-5)
    assert shaped_p(0.3, kp, acc) == pytest.approx(math.sqrt(2 * acc * (0.3 - knee / 2)))
    assert shaped_p(-0.3, kp, acc) == -shaped_p(0.3, kp, acc)
    assert shaped_p(0.3, kp, 0.0) == pytest.approx(kp * 0.3)
    # a rate from shaped_p can be braked to zero within the error with deceleration acc
    for e in (0.05, 0.2, 0.6):
        w = shaped_p(e, kp, acc)
        assert w * w / (2 * acc) <= e + 1e-12


def test_hover_authority_of_the_paper_vehicle() -> None:
    a = hover_authority(P)
    w2h = P.mass_kg * G / (4 * P.k_fw_n_s2)
    room = w2h - P.w2_min  # below hover is the smaller side here
    assert a[0] == pytest.approx(2 * 0.2 * 1.3e-5 * room / 1.25)
    assert 1.4 < a[0] < 1.7 and a[0] == a[1]
    assert a[2] == pytest.approx(4 * 1.0 * 1.3e-5 * room / 2.5)


def test_allocator_reproduces_thrust_and_torque_and_prioritizes() -> None:
    al = Allocator(P)
    al.update(22.0, (0.3, -0.2, 0.1))
    u1, u2, u3, u4 = al.mixer.applied
    k = P.k_fw_n_s2
    assert (k * u1, P.arm_length_m * k * u2, P.arm_length_m * k * u3, P.k_fm_m * k * u4) == pytest.approx(
        (22.0, 0.3, -0.2, 0.1)
    )
    assert not al.saturated
    al.update(20.0, (30.0, 0.0, 0.0))  # far beyond the roll authority: roll reduced, thrust kept
    u1, u2, _, _ = al.mixer.applied
    assert al.saturated and k * u1 == pytest.approx(20.0) and 0.0 < P.arm_length_m * k * u2 < 30.0


# ------------------------------------------------------------------------------- interface, options
@pytest.mark.parametrize("name", ["pid", "se3"])
def test_registry_builds_the_baselines_and_reset_restores_fresh_behaviour(name: str) -> None:
    c = make_controller(name, P, 1000.0)
    st = VehicleState(0.0, (0.4, -0.2, 0.1), (0.1, 0.0, -0.1), from_euler(0.05, -0.03, 0.1), (0.1, -0.1, 0.05))
    ref = RefSample(pos=(0.0, 0.0, 0.0))
    first = c.update(st, ref)
    assert len(first.rotor_cmd) == 4 and all(0.0 <= x <= 1.0 for x in first.rotor_cmd)
    assert first.thrust_n > 0.0 and abs(sum(q * q for q in first.quat_ref) - 1.0) < 1e-9
    for _ in range(500):
        c.update(st, ref)
    c.reset()
    again = c.update(st, ref)
    assert again.rotor_cmd == pytest.approx(first.rotor_cmd, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("cls", [PIDController, SE3Controller])
def test_level_hover_state_gives_four_equal_hover_commands(cls: type) -> None:
    out = cls(P, 1000.0).update(VehicleState(), RefSample())
    c_h = P.hover_w_rad_s**2 / P.w2_max
    assert out.rotor_cmd == pytest.approx((c_h,) * 4, rel=1e-9)
    assert not out.saturated and tilt_rad(out.quat_ref) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    ("cls", "options", "message"),
    [
        (PIDController, {"pos_gain": 1.0}, "unknown option 'pos_gain' (allowed:"),
        (PIDController, {"vel_kp": (1.0, 2.0)}, "vel_kp must be a number or 3 numbers, got 2 values"),
        (PIDController, {"att_kp": -1.0}, "att_kp must be a finite number >= 0"),
        (PIDController, {"tilt_max_rad": 2.0}, "tilt_max_rad must be < pi/2"),
        (PIDController, {"rate_kp": float("nan")}, "rate_kp must be a finite number"),
        (SE3Controller, {"kx": 4.0}, "unknown option 'kx' (allowed:"),
        (SE3Controller, {"k_R": "stiff"}, "k_R must be a number or 3 numbers"),
        (SE3Controller, {"tilt_max_rad": 0.0}, "tilt_max_rad must be a finite number > 0"),
    ],
)
def test_bad_options_are_one_line_input_errors(cls: type, options: dict, message: str) -> None:
    with pytest.raises(InputError) as ei:
        cls(P, 1000.0, **options)
    assert message in str(ei.value) and "\n" not in str(ei.value)


@pytest.mark.parametrize("cls", [PIDController, SE3Controller])
def test_rates_that_the_discrete_loop_cannot_take_are_refused(cls: type) -> None:
    with pytest.raises(InputError, match="rate_hz must be a finite number > 0"):
        cls(P, 0.0)
    with pytest.raises(InputError, match="too high for 20 Hz"):
        cls(P, 20.0)
    cls(P, 250.0)  # fine
