"""The emulated autopilot's inner loops and mixer (sim/inner_loop.py, sim/input_stage.py) as pure pieces."""

from __future__ import annotations

import itertools
import math

import pytest

from rctfc.actuation import max_torque_nm, mix_group0
from rctfc.quat import from_euler, to_euler
from rctfc.vehicle import VehicleParams
from sim.inner_loop import DEFAULTS, PX4_DEFAULTS, REFERENCE_AUTHORITY, AttitudeControl, RateControl, control_authority
from sim.input_stage import ATTITUDE, Group0Mixer, InputStage, Setpoint
from sim.plant import InitialState, Plant

P = VehicleParams()


def test_group0_mixer_is_the_shared_mix_when_nothing_saturates():
    """Two forms of one equation: the mixer on eq (5) inputs and rctfc.actuation.mix_group0."""
    mixer = Group0Mixer(P)
    for r, p, y in itertools.product((-0.1, 0.0, 0.07), repeat=3):
        c = mixer.update(r, p, y, 0.4)
        assert not mixer.saturated
        assert c == pytest.approx(mix_group0(r, p, y, 0.4), abs=1e-12)


def test_group0_mixer_keeps_thrust_and_roll_pitch_direction_when_saturated():
    mixer = Group0Mixer(P)
    c = mixer.update(0.8, 0.4, 0.3, 0.3)  # far more than the rotors can give around T = 0.3
    assert mixer.saturated
    assert sum(c) / 4 == pytest.approx(0.3, abs=1e-9)  # thrust kept
    roll, pitch = c[1] - c[3], c[0] - c[2]
    assert roll / pitch == pytest.approx(2.0, rel=1e-6)  # roll and pitch scaled together
    w2_min = P.w2_min / P.w2_max
    assert all(w2_min - 1e-12 <= ci <= 1.0 + 1e-12 for ci in c)


def test_rate_gains_are_the_defaults_scaled_by_the_control_authority():
    a = control_authority(P)
    t = max_torque_nm(P)
    assert a == pytest.approx((t[0] / P.jx_kg_m2, t[1] / P.jy_kg_m2, t[2] / P.jz_kg_m2))
    g = PX4_DEFAULTS.scaled(a)
    for i in range(3):  # angular acceleration per rad/s of rate error is what it is on the reference frame
        assert g.rate_p[i] * a[i] == pytest.approx(PX4_DEFAULTS.rate_p[i] * REFERENCE_AUTHORITY[i])
        assert g.rate_i[i] * a[i] == pytest.approx(PX4_DEFAULTS.rate_i[i] * REFERENCE_AUTHORITY[i])
    assert g.att_p == PX4_DEFAULTS.att_p


def test_attitude_error_gives_the_proportional_rate_on_a_small_tilt():
    ctl = AttitudeControl(PX4_DEFAULTS)
    e = math.radians(2.0)
    rates = ctl.update((1.0, 0.0, 0.0, 0.0), from_euler(e, 0.0, 0.0))
    assert rates[0] == pytest.approx(6.5 * e, rel=1e-3) and abs(rates[1]) < 1e-9 and abs(rates[2]) < 1e-9
    big = ctl.update((1.0, 0.0, 0.0, 0.0), from_euler(1.0, 0.0, 0.0))
    assert big[0] == pytest.approx(math.radians(220.0))  # MC_ROLLRATE_MAX


def test_yaw_is_weighted_below_tilt_as_px4_does():
    ctl = AttitudeControl(PX4_DEFAULTS)
    e = math.radians(2.0)
    yaw_only = ctl.update((1.0, 0.0, 0.0, 0.0), from_euler(0.0, 0.0, e))
    # the yaw gain is MC_YAW_P: weight 0.4 of the error times MC_YAW_P / weight
    assert yaw_only[2] == pytest.approx(2.8 * e, rel=1e-3)
    both = ctl.update((1.0, 0.0, 0.0, 0.0), from_euler(math.radians(10.0), 0.0, math.radians(60.0)))
    tilt_rate = math.hypot(both[0], both[1])  # the tilt is corrected at full gain whatever the yaw error
    assert tilt_rate == pytest.approx(6.5 * math.radians(10.0), rel=0.01)
    # the yaw: 0.4 of the 60 deg error at MC_YAW_P / 0.4, i.e. MC_YAW_P times the error
    assert both[2] == pytest.approx(2.8 * math.radians(60.0), rel=0.05)


def test_rate_integrator_holds_while_the_mixer_saturates_and_is_clamped():
    ctl = RateControl(PX4_DEFAULTS)
    for _ in range(100):
        ctl.update((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 1e-3, saturated=True)
    assert ctl.integral == [0.0, 0.0, 0.0]
    for _ in range(100000):
        ctl.update((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 1e-3)
    assert ctl.integral[0] == pytest.approx(PX4_DEFAULTS.int_limit[0])


@pytest.mark.parametrize("personality", list(DEFAULTS))
def test_attitude_step_settles_on_the_plant(personality):
    """5 deg roll step with hover thrust on the nominal plant in free air: settles within 3 s, overshoot
    below 20 %; the rotors saturate only at the start (the paper's airframe has little authority)."""
    plant = Plant(P)
    plant.reset(InitialState(pos_m=(0.0, 0.0, -10.0)))
    stage = InputStage(P, DEFAULTS[personality].scaled(control_authority(P)))
    sp = Setpoint(ATTITUDE, q=from_euler(math.radians(5.0), 0.0, 0.0), thrust=stage.hover)
    peak, saturated = 0.0, []
    for k in range(3000):
        plant.command_rotors(stage.update(sp, plant.quat, plant.omega, plant.vel, 1e-3))
        plant.step(1e-3)
        peak = max(peak, to_euler(plant.quat)[0])
        if stage.mixer.saturated:
            saturated.append(k)
    assert saturated and max(saturated) < 500
    assert to_euler(plant.quat)[0] == pytest.approx(math.radians(5.0), abs=math.radians(0.1))
    assert peak < math.radians(6.0)
