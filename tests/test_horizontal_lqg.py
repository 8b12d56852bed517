"""rctfc/control/horizontal_lqg.py and the design in rctfc/control/lqg_model.py (xy_law=lqg, issue 12)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rctfc.control import make_controller
from rctfc.control.horizontal_lqg import (
    BLEND_UP_S,
    SAT_SHARE_PER_AXIS,
    HorizontalLQG,
    body_from_tilt_acc,
    nominal_models,
    tilt_map,
    tilt_ned,
)
from rctfc.control.lqg_model import discrete_lqg, lqg_gains, lqg_share, penalty_for_share, plant, unstable_gains
from rctfc.control.tuning import stated_options
from rctfc.errors import InputError
from rctfc.quat import from_euler, qmul
from sim.scenario import load_scenario


def _gusty_models():
    sc = load_scenario("gusty")
    o = stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s)
    return sc, nominal_models(
        sc.nominal, 1000.0, pos_std_m=o["sensor_pos_std_m"], vel_std_m_s=o["sensor_vel_std_m_s"],
        att_std_rad=o["sensor_att_std_rad"], rate_std_rad_s=o["sensor_rate_std_rad_s"],
        force_std_n=o["wind_force_std_n"], force_corr_s=o["wind_force_corr_s"],
        torque_std_n_m=o["wind_torque_std_n_m"], torque_corr_s=o["wind_torque_corr_s"],
        motor_tau_s=o["vehicle_motor_tau_s"])


def test_stated_gusts_and_the_nominal_vehicle_make_the_models():
    sc, (mx, my) = _gusty_models()
    assert mx.gust_std_m_s2 == pytest.approx(0.8 / 2.0) and mx.gust_corr_s == 1.5  # nominal mass, not the true
    assert mx.torque_std_rad_s2 == pytest.approx(0.05 / 1.25) and mx.motor_tau_s == 0.02
    hover = 2.0 * 9.81 / 4.0
    assert mx.authority_rad_s2 == pytest.approx(2 * 0.2 * (hover - 1.3e-5 * 100.0**2) / 1.25)
    assert mx == my  # the nominal vehicle is symmetric: both axes get one design


def test_penalty_is_the_least_within_the_saturation_budget():
    _, (m, _) = _gusty_models()
    lam = penalty_for_share(m, SAT_SHARE_PER_AXIS)
    assert lqg_share(m, lam) <= SAT_SHARE_PER_AXIS < lqg_share(m, lam / 1.1)
    assert 1e-4 < lam < 1e-1


def test_discrete_estimator_matches_the_continuous_one():
    """F, G_u, G_y hold u and y over the period (ZOH): against a fine Euler run of x' = (A - LC) x + Bu + Ly."""
    _, (m, _) = _gusty_models()
    lam = 3e-3
    a, b, _, _, c, _ = plant(m)
    _, gain_l = lqg_gains(m, lam)
    d = discrete_lqg(m, lam, 1e-3)
    rng = np.random.default_rng(3)
    x0, u, y = rng.normal(size=8) * 0.1, 0.7, rng.normal(size=4) * 0.05
    x = x0.copy()
    for _ in range(10000):  # 1 ms in 0.1 us steps
        x = x + 1e-7 * ((a - gain_l @ c) @ x + b[:, 0] * u + gain_l @ y)
    np.testing.assert_allclose(d.f @ x0 + d.g_u * u + d.g_y @ y, x, rtol=1e-4, atol=1e-9)


def test_gain_margin_covers_a_20_percent_uncertainty_not_40():
    """The loop with the true roll/pitch input gain rho x nominal (the estimator keeps the nominal model):
    stable over the +-20 % per-parameter range (0.53..1.8), unstable at 0.46 and below, so the +-40 % range
    (0.26..3.27) the cascade is checked for is refused (RCTController._check_lqg)."""
    _, (m, _) = _gusty_models()
    lam = penalty_for_share(m, SAT_SHARE_PER_AXIS)
    assert unstable_gains(m, lam, np.geomspace(0.533, 1.8, 25)) == []
    assert unstable_gains(m, lam, np.array([0.26, 0.4, 0.5, 3.27])) == [0.26, 0.4]


def test_update_restores_errors_and_batches_like_the_scalar():
    _, models = _gusty_models()
    one = HorizontalLQG(models)
    y0 = np.zeros(4)
    assert one.update(y0, y0) == (0.0, 0.0)
    one.reset()
    ys = [np.array((0.1, 0.0, 0.0, 0.0)), np.array((-0.05, 0.02, 0.01, 0.0))]
    u = one.update(*ys)
    assert u[0] < 0.0 < u[1]  # north of the reference: tilt south (th'' < 0); south: tilt north
    many = HorizontalLQG(models)
    ub = many.update(np.stack([ys[0], y0, ys[0]]), np.stack([ys[1], y0, ys[1]]))
    assert ub[0][0] == pytest.approx(u[0], abs=1e-12) and ub[0][1] == 0.0
    for _ in range(50):  # and on: the estimator's steps agree row by row
        one.set_applied(*u, False)
        many.set_applied(*ub, np.array([False, False, False]))
        u, ub = one.update(*ys), many.update(np.stack([ys[0], y0, ys[0]]), np.stack([ys[1], y0, ys[1]]))
    assert ub[0][2] == pytest.approx(u[0], rel=1e-9) and ub[1][0] == pytest.approx(u[1], rel=1e-9)


def test_saturation_blends_towards_the_fallback_and_back():
    _, models = _gusty_models()
    lqg = HorizontalLQG(models)
    assert lqg.penalties[0] > 0.0 and np.all(np.abs(lqg.fallback_k[0]) <= np.abs(lqg.laws[0].k) + 1e-9)
    y = np.array((0.1, 0.0, 0.0, 0.0))
    lqg.update(y, y)
    n_up = round(BLEND_UP_S * 1000)
    for _ in range(n_up):
        lqg.set_applied(0.0, 0.0, True)
    assert lqg.sigma == pytest.approx(1.0)
    lqg.set_applied(0.0, 0.0, False)
    assert 0.99 < lqg.sigma < 1.0  # back over BLEND_DOWN_S
    lqg.start(y, y)
    assert lqg.sigma == 0.0


@pytest.mark.parametrize("euler", [(0.1, -0.05, 0.0), (0.05, 0.08, 1.2), (-0.2, 0.1, -2.5)])
def test_tilt_geometry_is_exact(euler):
    """th = -(R e3)_xy; th' = M (w_y, w_x) against a numerical derivative under body rates w; and
    body_from_tilt_acc inverts M."""
    q = from_euler(*euler)
    w = np.array((0.3, -0.2, 0.5))
    dt = 1e-6
    rot = np.array(_rotvec_quat(w * dt))
    q2 = qmul(q, rot)  # body rates: q' = q (x) (0, w) / 2
    th1, th2 = np.array(tilt_ned(tuple(q))), np.array(tilt_ned(tuple(q2)))
    m = tilt_map(tuple(q))
    rate = np.array((m[0] * w[1] + m[1] * w[0], m[2] * w[1] + m[3] * w[0]))
    np.testing.assert_allclose((th2 - th1) / dt, rate, rtol=1e-4, atol=1e-7)
    wx, wy = body_from_tilt_acc(m, 0.4, -0.3)
    assert m[0] * wy + m[1] * wx == pytest.approx(0.4) and m[2] * wy + m[3] * wx == pytest.approx(-0.3)
    if euler[2] == 0.0:  # small tilt, no yaw: x by -pitch, y by roll
        assert tilt_ned(tuple(q))[0] == pytest.approx(-math.sin(euler[1]) * math.cos(euler[0]), rel=1e-9)


def _rotvec_quat(v):
    a = float(np.linalg.norm(v))
    return (math.cos(a / 2), *(v / a * math.sin(a / 2)))


def test_the_lqg_flies_where_gusts_are_stated_and_is_checked():
    sc = load_scenario("gusty")
    told = stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s)
    assert told["wind_force_std_n"] == 0.8 and told["vehicle_motor_tau_s"] == 0.02
    default = make_controller("rct", sc.nominal, 1000, **told)  # R6: gusts stated, velocity measured
    assert default.lqg is not None and default.auto_tuned["xy_law"] == "lqg" and default.gain_id.enabled
    assert default.lqg_issues == []  # its nominal design is never flown: the identified one is checked (L5)
    assert make_controller("rct", sc.nominal, 1000, **told, xy_law="cascade").lqg is None
    assert make_controller("rct", sc.nominal, 1000, **told, tuning="fixed").lqg is None  # 'auto' as given
    assert make_controller("rct", sc.nominal, 1000, **told, rct_enabled=False).lqg is None
    assert make_controller("rct", sc.nominal, 1000, **{**told, "sensor_vel_estimator_rad_s": 20.0}).lqg is None
    assert make_controller("rct", sc.nominal, 1000, **told, lqg_gain_id_s=0.0).lqg is None  # R6 needs it
    no_wind = {k: v for k, v in told.items() if not k.startswith("wind_")}
    assert make_controller("rct", sc.nominal, 1000, **no_wind).lqg is None
    # the cascade's check covers the channels it flies: with the identification x/y too (the take-off, L4)
    fast = {"g_p": (3000.0, 3000.0, 50.0), "on_unstable": "warn"}
    with pytest.warns(RuntimeWarning, match="discretised loop unstable"):
        flown = {i.channel for i in make_controller("rct", sc.nominal, 1000, **told, **fast).stability_issues}
    assert "g_p[x]" in flown
    # round 8's nominal design (no identification) is checked at construction over the stated uncertainty
    nominal = {**told, "xy_law": "lqg", "lqg_gain_id_s": 0.0}
    flown = {i.channel for i in make_controller("rct", sc.nominal, 1000, **nominal, **fast,
                                                 stability_uncertainty=0.2).stability_issues}
    assert flown == set()  # the LQG flies x/y from the release: the cascade's check judges z and yaw only
    with pytest.raises(InputError, match="unstable over the true/nominal roll/pitch gain 0.257..3.27"):
        make_controller("rct", sc.nominal, 1000, **nominal)
    c = make_controller("rct", sc.nominal, 1000, **nominal, stability_uncertainty=0.2)
    assert c.lqg is not None and c.lqg_issues == [] and not c.gain_id.enabled
    with pytest.warns(RuntimeWarning, match="xy_law=lqg"):
        assert make_controller("rct", sc.nominal, 1000, **nominal, on_unstable="warn").lqg_issues
    paper = load_scenario("paper")  # sinusoids are not statistics a controller is told
    assert "wind_force_std_n" not in stated_options(paper.sensors, paper.disturbance)
    with pytest.raises(InputError, match="xy_law = 'lqg' needs stages = 'all'"):
        make_controller("rct", sc.nominal, 1000, xy_law="lqg", stages="position")
    with pytest.raises(InputError, match="needs a measured velocity"):
        make_controller("rct", sc.nominal, 1000, xy_law="lqg", wind_force_std_n=0.8, sensor_vel_estimator_rad_s=20.0)
    with pytest.raises(InputError, match="needs the stated gust statistics"):
        make_controller("rct", sc.nominal, 1000, xy_law="lqg")
    with pytest.raises(InputError, match="RCT-off comparison is the cascade's"):
        make_controller("rct", sc.nominal, 1000, **told, xy_law="lqg", rct_enabled=False)
    with pytest.raises(InputError, match=r"from stability_rho 0.3, 1\): .* takes gains from 0.4"):
        make_controller("rct", sc.nominal, 1000, **nominal, stability_rho=(0.3, 1.0))
    with pytest.raises(InputError, match="wind_force_corr_s"):
        make_controller("rct", sc.nominal, 1000, wind_force_corr_s=0.0)
    for bad, match in (({"lqg_gain_id_s": 0.5}, "lqg_gain_id_s"), ({"lqg_gain_id_freq_rad_s": 1.0}, "freq"),
                       ({"lqg_gain_id_amp_rad_s2": -0.1}, "lqg_gain_id_amp")):
        with pytest.raises(InputError, match=match):
            make_controller("rct", sc.nominal, 1000, **told, **bad)


def test_lqg_flies_a_short_gusty_run_quieter_than_the_cascade():
    """16 s of gusty from the ground (in-process, float32 state, the stated specs): the default (R6: the LQG
    designed for the identified gains) against the cascade (xy_law=cascade) and round 8's nominal LQG."""
    from rctfc.study.common import ROOT, fly, load_trajectory

    sc, traj = load_scenario("gusty"), load_trajectory(ROOT / "mission" / "gusty_sine.yaml")
    default = fly(sc, "rct", {}, traj, 16.0)
    nominal = fly(sc, "rct", {"xy_law": "lqg", "lqg_gain_id_s": 0.0, "stability_uncertainty": 0.2}, traj, 16.0)
    cascade = fly(sc, "rct", {"xy_law": "cascade"}, traj, 16.0)
    for lqg in (default, nominal):
        assert not lqg["failed"], lqg["reason"]
        assert lqg["rms_norm_m"] < 0.8 * cascade["rms_norm_m"] and lqg["saturated_pct"] < 2.0
        assert lqg["cmd_step_rms"] < 0.7 * cascade["cmd_step_rms"]
    assert default["rms_norm_m"] < 0.95 * nominal["rms_norm_m"]  # the identified design (L4): 0.033 vs 0.036 m
