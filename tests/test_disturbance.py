"""Disturbance signals (sine, gust, ramp-in) and sensor noise."""

from __future__ import annotations

import math
import statistics

import pytest

from rctfc.quat import from_euler, qconj, qmul
from rctfc.types import VehicleState
from sim.disturbance import (
    Constant,
    DisturbanceConfig,
    Gust,
    SignalConfig,
    Sine,
    Vec3Signal,
    Zero,
    paper_disturbance_config,
    septic_ramp,
)
from sim.sensors import SensorModel, SensorNoiseConfig


def test_sine_shape():
    s = Sine(amplitude=0.7, freq_rad_s=2.5, phase_rad=0.3, offset=-0.1)
    for t in (0.0, 0.13, 1.0, 7.7, 100.0):
        assert s(t) == pytest.approx(-0.1 + 0.7 * math.sin(2.5 * t + 0.3), abs=1e-15)
    assert Constant(1.5)(123.0) == 1.5 and Zero()(5.0) == 0.0


def test_paper_disturbance_values():
    d = paper_disturbance_config().build(seed=0)
    assert d is not None
    for t in (0.0, 0.5, 1.0, math.pi / 2, 4.0):
        s = math.sin(t)
        assert d.force(t) == pytest.approx((0.2 * s, 0.2 * s, s), abs=1e-15)
        assert d.torque(t) == pytest.approx((0.2 * s, 0.2 * s, 0.2 * s), abs=1e-15)


def test_all_none_builds_no_disturbance():
    assert DisturbanceConfig().build(seed=3) is None


def test_gust_is_deterministic_given_the_seed_and_query_order():
    a = Gust(0.5, 1.0, 2.0, seed="s1")
    b = Gust(0.5, 1.0, 2.0, seed="s1")
    far = b(250.0)  # b extends its grid far ahead first
    times = [0.001 * k for k in range(0, 300_000, 997)]
    va = [a(t) for t in times]
    assert a(250.0) == far
    assert [b(t) for t in reversed(times)][::-1] == va
    c = Gust(0.5, 1.0, 2.0, seed="s2")
    assert [c(t) for t in times] != va


def test_gust_is_smooth_in_time():
    g = Gust(0.0, 1.0, 0.4, seed=7)  # grid 0.1 s
    h = 1e-7
    for k in range(1, 50):
        knot = 0.1 * k
        left, right = g(knot - h), g(knot + h)
        assert abs(right - left) < 1e-5  # continuous
        d_left = (g(knot - h) - g(knot - 2 * h)) / h
        d_right = (g(knot + 2 * h) - g(knot + h)) / h
        assert d_left == pytest.approx(d_right, abs=1e-3 * (1 + abs(d_left)))  # C1 (Catmull-Rom)
    assert g(-5.0) == g(0.0)


def test_gust_statistics():
    g = Gust(0.3, 0.8, 1.0, seed=11)
    xs = [g(0.05 * k) for k in range(80_000)]  # 4000 s, about 2000 correlation times
    assert statistics.fmean(xs) == pytest.approx(0.3, abs=0.1)
    # Catmull-Rom between knots lowers the variance a little; the knots themselves have std 0.8
    assert statistics.pstdev(xs) == pytest.approx(0.8, rel=0.15)
    # correlation after one correlation time is about e^-1
    n = len(xs) - 20
    m = statistics.fmean(xs)
    c0 = sum((x - m) ** 2 for x in xs[:n]) / n
    c1 = sum((xs[i] - m) * (xs[i + 20] - m) for i in range(n)) / n
    assert c1 / c0 == pytest.approx(math.exp(-1.0), abs=0.1)


def test_septic_ramp():
    T = 4.0
    assert septic_ramp(-1.0, T) == 0.0 and septic_ramp(0.0, T) == 0.0
    assert septic_ramp(T, T) == 1.0 and septic_ramp(10.0, T) == 1.0
    assert septic_ramp(T / 2, T) == pytest.approx(0.5)
    vals = [septic_ramp(T * k / 100, T) for k in range(101)]
    assert all(b >= a for a, b in zip(vals, vals[1:], strict=False))
    s = 1e-3  # first three derivatives vanish at both ends: r ~ 35 s^4 near 0
    assert septic_ramp(s * T, T) == pytest.approx(35 * s**4, rel=1e-2)
    assert 1 - septic_ramp((1 - s) * T, T) == pytest.approx(35 * s**4, rel=1e-2)


def test_vec3_ramp_in_scales_every_axis():
    v = Vec3Signal(Constant(1.0), Sine(2.0, 1.0, 1.0), Constant(-3.0), ramp_s=2.0)
    for t in (0.0, 0.5, 1.0, 1.9, 2.0, 3.0):
        r = septic_ramp(t, 2.0)
        assert v(t) == pytest.approx((r, r * 2.0 * math.sin(t + 1.0), -3.0 * r), abs=1e-15)


def test_gust_axes_get_independent_streams_and_seed_changes_them():
    g = SignalConfig(type="gust", std=1.0, corr_time_s=0.5)
    cfg = DisturbanceConfig(force=(g, g, g), torque=(g, SignalConfig(), g), ramp_s=0.0)
    d1, d2, d3 = cfg.build(1), cfg.build(1), cfg.build(2)
    assert d1 is not None and d2 is not None and d3 is not None
    f = d1.force(3.3)
    assert len(set(f)) == 3  # x, y, z differ
    assert d1.torque(3.3) != f and d1.torque(3.3)[1] == 0.0
    assert d2.force(3.3) == f
    assert d3.force(3.3) != f


def test_signal_config_rejects_unknown_type():
    with pytest.raises(ValueError, match="allowed: none, constant, sine, gust"):
        SignalConfig(type="foo").build(0)


# ---------------------------------------------------------------------------------------- sensors
STATE = VehicleState(1.0, (1.0, 2.0, -3.0), (0.1, -0.2, 0.3), from_euler(0.1, 0.2, 0.3), (0.01, 0.02, 0.03))


def test_zero_noise_reports_the_true_state():
    s = SensorModel().measure(STATE)
    assert s is STATE


def test_sensor_noise_is_seeded_and_has_the_configured_size():
    cfg = SensorNoiseConfig(pos_std_m=0.05, vel_std_m_s=0.1, att_std_rad=0.01, rate_std_rad_s=0.02)
    a, b, c = SensorModel(cfg, seed=4), SensorModel(cfg, seed=4), SensorModel(cfg, seed=5)
    ra = [a.measure(STATE) for _ in range(3000)]
    rb = [b.measure(STATE) for _ in range(3000)]
    assert ra == rb
    assert c.measure(STATE) != ra[0]
    dx = [r.pos_ned_m[0] - 1.0 for r in ra]
    dv = [r.vel_ned_m_s[2] - 0.3 for r in ra]
    dw = [r.omega_frd_rad_s[1] - 0.02 for r in ra]
    assert statistics.pstdev(dx) == pytest.approx(0.05, rel=0.1)
    assert statistics.pstdev(dv) == pytest.approx(0.1, rel=0.1)
    assert statistics.pstdev(dw) == pytest.approx(0.02, rel=0.1)
    assert abs(statistics.fmean(dx)) < 0.005
    # attitude: unit quaternions, body-frame error angle about each axis with std att_std_rad
    errs = []
    for r in ra:
        assert math.sqrt(sum(x * x for x in r.quat)) == pytest.approx(1.0, abs=1e-12)
        e = qmul(qconj(STATE.quat), r.quat)
        errs.append(2.0 * e[1] * math.copysign(1.0, e[0]))
    assert statistics.pstdev(errs) == pytest.approx(0.01, rel=0.1)
    assert ra[0].t_s == STATE.t_s


def test_negative_noise_rejected():
    with pytest.raises(ValueError):
        SensorModel(SensorNoiseConfig(pos_std_m=-1.0))


def test_gusts_and_noise_repeat_across_processes():
    """Seeds are strings hashed by random.Random (sha512), not by hash(): PYTHONHASHSEED must not matter."""
    import os
    import subprocess
    import sys

    code = (
        "from sim.scenario import load_scenario\n"
        "s = load_scenario('gusty'); p = s.make_plant()\n"
        "print(p.disturbance.force(7.3), p.disturbance.torque(2.2), s.make_sensors().measure(p.vehicle_state()))\n"
    )
    outs = set()
    for h in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": h}
        outs.add(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                check=True).stdout)
    assert len(outs) == 1 and "(" in outs.pop()
