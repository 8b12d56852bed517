"""Roll/pitch input-gain identification (rctfc/control/gain_id.py, I1-I2) on a known plant, and in the
controller: xy_law=lqg identifies the true gains while the cascade flies, designs the LQG for them
(horizontal_lqg.py, L4) and engages it only if that design holds over ID_MARGIN (L5)."""

from __future__ import annotations

import math

import pytest

from rctfc.control import make_controller
from rctfc.control.gain_id import InputGainID
from rctfc.control.horizontal_lqg import ID_MARGIN, identified_design
from rctfc.control.tuning import stated_options
from rctfc.study.common import ROOT, fly, load_trajectory
from sim.scenario import load_scenario


def _identify(rho: tuple[float, float], tau_s: float) -> list[float]:
    """w' = rho lag(x) + d per axis at 1 kHz, from equilibrium (as a hover at the window's start): x = the
    dither plus the offset that cancels d's steady part, d = a constant plus a 1 rad/s sine."""
    gid = InputGainID(1000.0, 2.0, 0.1, 20.0, tau_s)
    a = 1.0 - math.exp(-1e-3 / tau_s) if tau_s > 0.0 else 1.0
    w, lag = [0.0, 0.0], [-0.3 / r for r in rho]
    x = list(lag)
    for k in range(2200):
        dither = gid.update(w[0], w[1], x[0], x[1])
        for i in range(2):
            x[i] = dither[i] - 0.3 / rho[i]
            lag[i] += a * (x[i] - lag[i])
            w[i] += 1e-3 * (rho[i] * lag[i] + 0.3 + 0.1 * math.sin(k * 1e-3 + i))
    assert gid.done and gid.update(0.0, 0.0, 0.0, 0.0) == (0.0, 0.0)
    return gid.rho


@pytest.mark.parametrize("rho", [(0.5, 2.0), (1.0, 1.0), (0.3, 3.3)])
@pytest.mark.parametrize("tau_s", [0.0, 0.02, 0.04])
def test_identifies_the_gain_through_the_motor_lag_and_a_disturbance(rho: tuple[float, float], tau_s: float) -> None:
    assert _identify(rho, tau_s) == pytest.approx(list(rho), rel=0.04)


def test_window_and_off() -> None:
    gid = InputGainID(1000.0, 1.0, 0.1, 20.0, 0.0)
    assert gid.rho == [1.0, 1.0] and not gid.done  # 1 until the window has closed
    first = gid.update(0.0, 0.0, 0.0, 0.0)
    assert first == (0.0, 0.1)  # (I1): sin and cos at t = 0
    for _ in range(1000):
        gid.update(0.0, 0.0, 0.0, 0.0)
    assert gid.done and gid.rho == [1.0, 1.0]  # no excitation seen: no estimate
    off = InputGainID(1000.0, 0.0, 0.1, 20.0, 0.0)
    assert not off.enabled and off.done and off.update(0.0, 0.0, 0.0, 0.0) == (0.0, 0.0)


def test_identified_design_scales_each_axis_and_is_checked() -> None:
    sc = load_scenario("gusty")
    c = make_controller("rct", sc.nominal, 1000, **stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s))
    mx, my = c.lqg.models
    (nx, ny), issues, rho, _designs = identified_design((mx, my), (0.7, 1.2), 1.3)
    assert nx.authority_rad_s2 == pytest.approx(mx.authority_rad_s2 * 1.2 * 1.3)  # x flown by pitch
    assert ny.authority_rad_s2 == pytest.approx(my.authority_rad_s2 * 0.7 * 1.3)  # y by roll
    assert issues == [] and rho == (0.7, 1.2) and ID_MARGIN == 1.25
    with pytest.warns(RuntimeWarning, match="the cascade flies on"):  # (L5): an unstable design is not flown
        c._engage_lqg(((nx, ny), ["axis x at x0.80"], rho, _designs))
    assert not c._lqg_engaged and "0.70 / 1.20" in c.lqg_engage_issue


def test_gusty_default_identifies_the_true_gains_then_flies_the_lqg() -> None:
    """gusty's plant: roll gain 0.9 / 1.3 = 0.69, pitch 0.9 / 0.8 = 1.125 of nominal (k_fw x0.9, Jx x1.3,
    Jy x0.8); the LQG engages 0.2 s after the 2 s window that starts at the lift-off."""
    sc = load_scenario("gusty")
    traj = load_trajectory(ROOT / "mission" / "gusty_sine.yaml")
    from rctfc.closed_loop import run_closed_loop
    from rctfc.study.common import Float32Link

    told = stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s)
    early = make_controller("rct", sc.nominal, 1000, **told)
    run_closed_loop(sc, Float32Link(early), traj, 2.5)
    assert not early._lqg_engaged  # 0.7 s on the ground, then the window: the cascade still flies
    c = make_controller("rct", sc.nominal, 1000, **told)
    run_closed_loop(sc, Float32Link(c), traj, 4.0)
    est = c.estimates()
    assert est["lqg_engaged"] == 1.0 and c.lqg_engage_issue is None
    assert est["lqg_gain_id_rho_roll"] == pytest.approx(0.9 / 1.3, rel=0.05)
    assert est["lqg_gain_id_rho_pitch"] == pytest.approx(0.9 / 0.8, rel=0.05)
    assert c.attitude.input_gains[0] == pytest.approx(est["lqg_gain_id_rho_roll"] * 0.2 * 1.3e-5 / 1.25)


def test_the_shipped_gusty_flight_meets_its_targets() -> None:
    """Issue 12's gusty targets on the shipped scenario and seed (30 s, in-process): 3D RMS <= 0.03 m,
    saturated <= 1 % of the cycles, chatter <= 2x RCT off."""
    sc = load_scenario("gusty")
    traj = load_trajectory(ROOT / "mission" / "gusty_sine.yaml")
    out = fly(sc, "rct", {}, traj, 30.0)
    off = fly(sc, "rct", {"rct_enabled": False}, traj, 30.0)
    assert not out["failed"], out["reason"]
    assert out["rms_norm_m"] <= 0.03 and out["saturated_pct"] <= 1.0
    assert out["cmd_step_rms"] <= 2.0 * off["cmd_step_rms"]


def test_identification_options_refused_in_one_line() -> None:
    sc = load_scenario("gusty")
    told = stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s)
    from rctfc.errors import InputError

    with pytest.raises(InputError, match="lqg_gain_id_amp_rad_s2 = 0.0 invalid with lqg_gain_id_s > 0"):
        make_controller("rct", sc.nominal, 1000, **told, lqg_gain_id_amp_rad_s2=0.0)
    with pytest.raises(InputError, match="lqg_gain_id_freq_rad_s = 20 invalid at 25 Hz"):
        make_controller("rct", sc.nominal, 25, **told)


def test_a_failed_or_invalid_identification_leaves_the_cascade() -> None:
    from concurrent.futures import Future

    sc = load_scenario("gusty")
    c = make_controller("rct", sc.nominal, 1000, **stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s))
    failed: Future = Future()
    failed.set_exception(ValueError("singular"))
    c._lqg_job = failed
    with pytest.warns(RuntimeWarning, match="identified design failed"):
        c._collect_lqg()
    assert not c._lqg_engaged and c._lqg_job is None
    job = identified_design(c.lqg.models, (0.7, 1.1), 1.2)
    c.gain_id.valid = False  # e.g. the mixer clipped the whole window
    with pytest.warns(RuntimeWarning, match="saw too little of its dither"):
        c._engage_lqg(job)
    assert not c._lqg_engaged
    c.gain_id.valid = True
    c._engage_lqg(job)
    assert c._lqg_engaged and c.lqg.models == job[0]
