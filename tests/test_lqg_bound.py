"""rctfc/study/lqg_bound.py: the LQG bound on gusty's horizontal error (what any linear controller could do)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rctfc.study.lqg_bound import (
    N_STATES,
    SMOOTH_PER_GRID,
    axis_models,
    bound,
    care,
    lqg_gains,
    lqg_point,
    plant,
    saturated_share,
)
from sim.disturbance import Gust
from sim.scenario import load_scenario


def test_care_solves_the_regulator_and_the_filter_riccati_equations():
    m = axis_models(load_scenario("gusty"))[1]
    a, b, g, w, c, v = plant(m)
    q = np.zeros((N_STATES, N_STATES))
    q[0, 0] = 1.0
    r = np.array([[1e-3]])
    x = care(a, b, q, r)
    residual = a.T @ x + x @ a - x @ b @ np.linalg.solve(r, b.T) @ x + q
    assert np.max(np.abs(residual)) < 1e-6 * np.max(np.abs(x))
    assert np.all(np.linalg.eigvals(a - b @ np.linalg.solve(r, b.T) @ x).real < 0.0)  # stabilising
    for sensors in ("stated", "exact"):  # the filter's, with the noise floor when sensing is exact
        mm = m if sensors == "stated" else dataclasses.replace(m, pos_std_m=0.0, vel_std_m_s=0.0, att_std_rad=0.0,
                                                             rate_std_rad_s=0.0, torque_std_rad_s2=0.0)
        a, _, g, w, c, v = plant(mm)
        _, gain_l = lqg_gains(mm, 1e-3)
        assert np.all(np.linalg.eigvals(a - gain_l @ c).real < 0.0)


def test_scenarios_the_model_would_misread_are_refused():
    for name in ("paper", "paper_noisy", "paper_delay"):
        with pytest.raises(ValueError, match="lqg bound: scenario"):
            axis_models(load_scenario(name))


def test_closed_loop_rms_matches_a_simulation_of_the_same_loop():
    """The Lyapunov covariance against an Euler-Maruyama run of plant (with its 20 ms motor lag), Kalman
    filter and LQR (200 s at 1 kHz), the sensor noise drawn per sample with the scenario's stated stds."""
    m = axis_models(load_scenario("gusty"))[1]
    lam = 3e-3
    rms_p, rms_u = lqg_point(m, lam)
    a, b, g, w, c, _ = plant(m)
    k, gain_l = lqg_gains(m, lam)
    dt, n = 1e-3, 200_000
    rng = np.random.default_rng(1)
    x, xh = np.zeros(N_STATES), np.zeros(N_STATES)
    assert m.rate_hz == 1.0 / dt
    meas_std = np.array([m.pos_std_m, m.vel_std_m_s, m.att_std_rad, m.rate_std_rad_s])  # per sample, as stated
    proc = rng.standard_normal((n, 2)) * np.sqrt(np.diag(w) * dt)
    sens = rng.standard_normal((n, 4)) * meas_std
    ps, us = np.empty(n), np.empty(n)
    for i in range(n):
        u = -(k @ xh)
        y = c @ x + sens[i]
        x = x + dt * (a @ x + b @ u) + g @ proc[i]
        xh = xh + dt * (a @ xh + b @ u + gain_l @ (y - c @ xh))
        ps[i], us[i] = x[0], u[0]
    tail = slice(20_000, None)
    assert np.sqrt(np.mean(ps[tail] ** 2)) == pytest.approx(rms_p, rel=0.2)
    assert np.sqrt(np.mean(us[tail] ** 2)) == pytest.approx(rms_u, rel=0.1)


def test_the_gust_model_is_no_rougher_than_the_simulated_gust_where_the_error_lives():
    """The bound flatters the controller only if its gust is at least as smooth as sim.disturbance.Gust:
    the model's spectrum, OU x |w_s / (s + w_s)|^2, at or below the spline's from 1 to 11.5 rad/s (above it the
    spline falls faster, to its zero at 2 pi / grid_s, where the model has < 0.1 % of its low-frequency density)."""
    corr, dt, n, seg = 1.5, 0.01, 100_000, 4096
    psd, count = 0.0, 0
    for seed in range(3):
        gust = Gust(0.0, 1.0, corr, seed)
        x = np.array([gust(i * dt) for i in range(n)])
        for k0 in range(0, n - seg, seg // 2):
            win = np.hanning(seg)
            psd = psd + np.abs(np.fft.rfft((x[k0:k0 + seg] - x[k0:k0 + seg].mean()) * win)) ** 2
            count += 1
    psd = psd / count / np.sum(np.hanning(seg) ** 2) * dt * 2.0
    om = np.fft.rfftfreq(seg, dt) * 2.0 * np.pi
    ou = 4.0 * corr / (1.0 + (om * corr) ** 2)  # one-sided, unit variance
    ws = SMOOTH_PER_GRID / (corr / 4.0)
    model = ou / (1.0 + (om / ws) ** 2) ** 2
    band = (om >= 1.0) & (om <= 11.5)
    assert np.all(model[band] <= 1.1 * psd[band])  # 10 %: the spectral estimate's scatter
    assert np.all(psd[(om >= 0.3) & (om <= 4.0)] == pytest.approx(ou[(om >= 0.3) & (om <= 4.0)], rel=0.35))


def test_gusty_bound_and_how_it_moves():
    sc = load_scenario("gusty")
    x_axis, y_axis = axis_models(sc)
    assert y_axis.authority_rad_s2 == pytest.approx(1.42, abs=0.01)  # roll: J_x 1.3x nominal
    assert x_axis.authority_rad_s2 == pytest.approx(2.31, abs=0.01)
    lams = np.logspace(-6, 0, 61)
    b1 = bound((x_axis, y_axis), 0.01, lams)
    assert 0.01 < b1.rms_3d_m < 0.03 and b1.saturated_share <= 0.01
    assert bound((x_axis, y_axis), 0.05, lams).rms_3d_m < b1.rms_3d_m  # more saturation allowed: less error
    assert x_axis.motor_tau_s == 0.02
    exact = [dataclasses.replace(m, pos_std_m=0.0, vel_std_m_s=0.0, att_std_rad=0.0, rate_std_rad_s=0.0)
             for m in (x_axis, y_axis)]
    assert bound(tuple(exact), 0.01, lams).rms_3d_m < 0.3 * b1.rms_3d_m  # the sensor noise is what costs
    rough = [dataclasses.replace(m, smooth_rad_s=50.0) for m in (x_axis, y_axis)]
    assert bound(tuple(rough), 0.01, lams).rms_3d_m > b1.rms_3d_m
    assert saturated_share(1.0, 0.5) == pytest.approx(math.erfc(2.0 / math.sqrt(2.0)))
