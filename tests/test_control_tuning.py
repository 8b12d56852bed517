"""tuning=auto (rctfc/control/tuning.py): bandwidths from the stated sensor specs, never the plant."""

from __future__ import annotations

import math
import random

import pytest

from rctfc.control import make_controller
from rctfc.control.tuning import (
    PM_MIN_DEG,
    estimator_noise_m_s,
    stated_sensor_options,
    velocity_noise,
    xy_phase_margin_deg,
)
from rctfc.errors import InputError
from sim.scenario import load_scenario
from sim.sensors import VelocityEstimator


def _specs(name: str) -> tuple:
    sc = load_scenario(name)
    return sc, stated_sensor_options(sc.sensors)


@pytest.mark.parametrize("name", ["paper", "paper_mocap", "paper_delay", "paper_lag", "nominal"])
def test_exact_and_mocap_grade_sensing_keep_every_default(name):
    sc, specs = _specs(name)
    c = make_controller("rct", sc.nominal, 1000, **specs)
    assert c.auto_tuned == {}
    assert c.config.g_p == (50.0, 50.0, 50.0) and c.config.vel_err_filter_rad_s == 0.0


def test_paper_noisy_specs_lower_the_velocity_path_and_filter_the_gyro():
    sc, specs = _specs("paper_noisy")
    assert specs["sensor_vel_estimator_rad_s"] == 20.0 and specs["sensor_vel_std_m_s"] == 0.0
    c = make_controller("rct", sc.nominal, 1000, **specs)
    assert set(c.auto_tuned) == {"vel_err_filter_rad_s", "cmd_filter_rad_s", "g_p", "rate_err_filter_rad_s",
                                 "sat_backoff_recover_s", "xy_phi"}
    assert c.backoff.recover_s == 2.0  # R7, with R3
    assert "sat_backoff_recover_s" not in make_controller("rct", sc.nominal, 1000, **specs,
                                                          sat_backoff_floor=1.0).auto_tuned  # R7: no backoff
    g = c.config.g_p
    assert 5.0 <= g[0] == g[1] < 20.0 and g[2] == 50.0  # R2: in proportion to the in-band noise
    assert c.position.thrust_ratio.w_rad_s == 1.0  # R4: the estimate stays on, and R2 budgets for it
    without = make_controller("rct", sc.nominal, 1000, **specs, thrust_estimator_rad_s=0.0).config.g_p
    assert g[0] == pytest.approx(max(5.0, without[0] * 0.6 / 1.4))
    assert [f.g for f in c.position.filters] == list(g)  # the stages really use the tuned bandwidths
    assert c.attitude._e_w_lpf.w_rad_s == 100.0 and c.position._e_rate_lpf.w_rad_s == 30.0


def test_r8_gives_the_slowed_x_y_compensators_the_type2_filter():
    sc, specs = _specs("paper_noisy")
    c = make_controller("rct", sc.nominal, 1000, **specs)
    assert c.auto_tuned["xy_phi"] == "type2"
    assert [f.type2 for f in c.position.filters] == [True, True, False]  # x, y; z keeps the paper's Phi
    assert not any(f.type2 for f in c.attitude.filters)
    # not with the first-order hold (the type-2 chain has none), nor with tuning=fixed, nor without R2
    assert not make_controller("rct", sc.nominal, 1000, **specs, tuning="fixed").position.filters[0].type2
    assert "xy_phi" not in make_controller("rct", sc.nominal, 1000, **specs, rct_hold="foh").auto_tuned
    gusty, gspecs = _specs("gusty")
    assert "xy_phi" not in make_controller("rct", gusty.nominal, 1000, **gspecs).auto_tuned  # white noise: no R2
    with pytest.raises(InputError, match="xy_phi"):
        make_controller("rct", sc.nominal, 1000, xy_phi="type2", rct_hold="foh")
    # nor where the constructor's check would refuse the type-2 loop: the autopilot attitude output's
    # g_p 35 with one sample of delay at 100 Hz (rctfc/node/output.py) behind companion_link's noisy link
    comp, cspecs = _specs("companion_link")
    out = {"g_p": (35.0, 35.0, 35.0), "stability_delay_steps": 1, "stages": "position"}
    c = make_controller("rct", comp.nominal, 100, **cspecs, **out)
    assert "xy_phi" not in c.auto_tuned and c.stability_issues == []
    with pytest.raises(InputError, match=r"x/y phi type2, .*g_p\[x\]"):
        make_controller("rct", comp.nominal, 100, **cspecs, **out, xy_phi="type2")
    # the guard checks y as well as x (a y gain the check would refuse: no type 2, and the controller builds)
    c = make_controller("rct", comp.nominal, 100, **cspecs, **{**out, "g_p": (5.4, 35.0, 35.0)})
    assert "xy_phi" not in c.auto_tuned and c.stability_issues == []
    assert make_controller("rct", comp.nominal, 100, **cspecs, stages="position").auto_tuned["xy_phi"] == "type2"


def test_gusty_white_velocity_noise_filters_without_lowering_g_p():
    sc, specs = _specs("gusty")
    c = make_controller("rct", sc.nominal, 1000, **specs)
    assert c.auto_tuned == {"vel_err_filter_rad_s": 30.0, "cmd_filter_rad_s": 30.0, "thrust_estimator_rad_s": 0.0,
                            "pos_kd": (2.253, 2.253, 25.0)}


def test_r5_gives_back_the_phase_margin_the_r1_filters_take():
    """(R5) The x/y loop's margin: 34.5 deg unfiltered, 20.7 deg with R1's two 30 rad/s low-passes; R5's k_p
    is the largest with PM_MIN_DEG, and the stages fly it."""
    assert xy_phase_margin_deg(4.0, 4.0, 0.0, 0.0, 100.0, 20.0) == pytest.approx(34.5, abs=0.1)
    assert xy_phase_margin_deg(4.0, 4.0, 30.0, 30.0, 100.0, 20.0) == pytest.approx(20.7, abs=0.1)
    sc, specs = _specs("gusty")
    no_s3 = {"xy_soft_start": False}  # S3 would scale the live gains during the start
    c = make_controller("rct", sc.nominal, 1000, **specs, **no_s3)
    k = c.position.k_p[0]
    assert c.position.k_p == (k, k, 25.0) and c.position.k_d == (4.0, 4.0, 10.0)
    assert xy_phase_margin_deg(k, 4.0, 30.0, 30.0, 100.0, 20.0) >= PM_MIN_DEG
    assert xy_phase_margin_deg(k + 0.01, 4.0, 30.0, 30.0, 100.0, 20.0) < PM_MIN_DEG
    # the margin falls as k_p rises (R5's bisection relies on it)
    pms = [xy_phase_margin_deg(x, 4.0, 30.0, 30.0, 100.0, 20.0) for x in (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 20.0)]
    assert pms == sorted(pms, reverse=True) and pms[-1] < 0.0  # an unstable loop reads negative
    # where halving k_p cannot reach the margin (a slow attitude loop), R5 goes no further than half
    slow = make_controller("rct", sc.nominal, 1000, **specs, **no_s3, att_kd=(49.0, 49.0, 25.0),
                           att_kp=(14.0, 14.0, 10.0))
    assert slow.position.k_p[0] == 2.0
    assert xy_phase_margin_deg(2.0, 4.0, 30.0, 30.0, 49.0, 14.0) < PM_MIN_DEG
    assert make_controller("rct", sc.nominal, 1000, **specs, **no_s3, stages="position").position.k_p[0] == 4.0
    # an x/y gain the caller set is left as set; so is fixed tuning
    assert make_controller("rct", sc.nominal, 1000, **specs, **no_s3, pos_kd=(3.0, 3.0, 25.0)).position.k_p[0] == 3.0
    assert make_controller("rct", sc.nominal, 1000, **specs, **no_s3, tuning="fixed").position.k_p[0] == 4.0
    assert make_controller("rct", sc.nominal, 1000, **specs, **no_s3, rct_enabled=False).position.k_p[0] == 4.0


def test_explicit_options_fixed_tuning_and_the_paper_preset_win():
    sc, specs = _specs("paper_noisy")
    c = make_controller("rct", sc.nominal, 1000, **specs, g_p=(30.0, 30.0, 50.0), rate_err_filter_rad_s=60.0)
    assert c.config.g_p == (30.0, 30.0, 50.0) and c.config.rate_err_filter_rad_s == 60.0
    assert c.config.vel_err_filter_rad_s == 30.0
    assert make_controller("rct", sc.nominal, 1000, **specs, tuning="fixed").auto_tuned == {}
    assert make_controller("rct", sc.nominal, 1000, **specs, preset="paper").auto_tuned == {}


def test_options_given_at_their_default_value_are_left_as_given():
    sc, specs = _specs("paper_noisy")
    given = {"xy_phi": "paper", "g_p": (50.0, 50.0, 50.0), "rate_err_filter_rad_s": 0.0}
    c = make_controller("rct", sc.nominal, 1000, **specs, **given)
    assert not set(given) & set(c.auto_tuned)  # R8, R2 and R3's filter left alone
    assert [f.type2 for f in c.position.filters] == [False, False, False]
    assert c.config.g_p == (50.0, 50.0, 50.0) and c.attitude._e_w_lpf.w_rad_s == 0.0
    assert c.config.vel_err_filter_rad_s == 30.0  # the options nobody gave are still tuned
    assert c.config.given >= set(given) and "given" not in c.config.as_dict()
    with pytest.raises(InputError, match="unknown option 'given'"):
        make_controller("rct", sc.nominal, 1000, given=frozenset())


def test_bad_sensor_specs_are_refused_in_one_line():
    nominal = load_scenario("paper").nominal
    with pytest.raises(InputError, match="sensor_pos_std_m"):
        make_controller("rct", nominal, 1000, sensor_pos_std_m=-0.01)
    with pytest.raises(InputError, match="tuning"):
        make_controller("rct", nominal, 1000, tuning="magic")


def test_estimator_noise_formula_matches_the_simulated_estimator():
    """(T1) against sim.sensors.VelocityEstimator fed white position noise at rest (20 s at 1 kHz)."""
    est, rng = VelocityEstimator(20.0, 1000.0), random.Random(3)
    vs = [est.update((rng.gauss(0.0, 0.01), 0.0, 0.0), (0.0, 0.0, 0.0))[0] for _ in range(20000)]
    tail = vs[2000:]
    std = math.sqrt(sum(v * v for v in tail) / len(tail))
    assert std == pytest.approx(estimator_noise_m_s(0.01, 20.0, 1000.0), rel=0.1)
    sigma_v, sigma_b = velocity_noise(0.0, 0.02, 0.0, 1000.0)  # white: the band's share of the variance
    assert sigma_v == 0.02 and sigma_b == pytest.approx(0.02 * math.sqrt(20.0 / (math.pi * 1000.0)))


def test_a_stated_sine_turns_on_the_internal_model_r9_and_noisy_gyros_raise_the_floor_r10():
    from dataclasses import replace

    from rctfc.control.tuning import BACKOFF_FLOOR_NOISY, stated_disturbance_options, stated_options
    from sim.disturbance import SignalConfig

    paper, gusty = load_scenario("paper"), load_scenario("gusty")
    assert stated_disturbance_options(paper.disturbance) == {"disturbance_sine_rad_s": 1.0}
    assert "disturbance_sine_rad_s" not in stated_disturbance_options(gusty.disturbance)  # gusts: no sine
    f = paper.disturbance.force
    two = replace(paper.disturbance, force=(f[0], replace(f[1], freq_rad_s=2.0), f[2]))
    assert "disturbance_sine_rad_s" not in stated_disturbance_options(two)  # one frequency only
    off = replace(paper.disturbance, force=(SignalConfig(), SignalConfig(), f[2]),
                  torque=(SignalConfig(), SignalConfig(), paper.disturbance.torque[2]))
    assert "disturbance_sine_rad_s" not in stated_disturbance_options(off)  # only z and yaw: not horizontal
    told = stated_options(paper.sensors, paper.disturbance)
    c = make_controller("rct", paper.nominal, 1000, **told)
    assert c.auto_tuned == {"xy_internal_model_rad_s": 1.0, "xy_soft_start": True}
    assert c.position.internal_model.enabled and c._xy_soft
    assert not make_controller("rct", paper.nominal, 1000, **told, rct_enabled=False).position.internal_model.enabled
    kept = make_controller("rct", paper.nominal, 1000, **told, xy_internal_model_rad_s=0.0)
    assert kept.auto_tuned == {} and not kept.position.internal_model.enabled and not kept._xy_soft
    assert make_controller("rct", paper.nominal, 1000, **told, tuning="fixed").auto_tuned == {}
    noisy = load_scenario("paper_noisy")
    n = make_controller("rct", noisy.nominal, 1000, **stated_options(noisy.sensors, noisy.disturbance))
    assert n.auto_tuned["xy_internal_model_rad_s"] == 1.0
    assert n.auto_tuned["sat_backoff_floor"] == BACKOFF_FLOOR_NOISY == n.backoff.s_min
    n0 = make_controller("rct", noisy.nominal, 1000, **stated_options(noisy.sensors, noisy.disturbance),
                         xy_internal_model_rad_s=0.0)
    assert "sat_backoff_floor" not in n0.auto_tuned  # R10 only with the internal model on
