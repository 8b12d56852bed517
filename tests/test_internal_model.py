"""The x/y internal model of a sine (rctfc/control/internal_model.py, M1-M3; option xy_internal_model_rad_s)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from rctfc.batch import make_batch_controller
from rctfc.batch.rct import BatchRCT
from rctfc.control import make_controller
from rctfc.control.internal_model import SineInternalModel
from rctfc.errors import InputError
from rctfc.study.common import ROOT, fly
from rctfc.types import RefSample, VehicleState
from sim.scenario import load_scenario

NOMINAL = load_scenario("paper").nominal


def test_impulse_response_is_the_resonator_of_m1() -> None:
    """e = 1/T once: x = (cos w t, -sin w t) exactly, so r_k = K cos(w (k-1) T - phi), read before the update."""
    w, k, phi, rate = 1.3, 0.7, math.radians(-135.0), 1000.0
    im = SineInternalModel(rate)
    im.set_model(w, k, phi)
    assert im.update(rate, -2.0 * rate) == (0.0, 0.0)  # strictly proper: this cycle's e acts from the next
    for n in range(1, 5001):
        rx, ry = im.update(0.0, 0.0)
        expected = k * math.cos(w * (n - 1) / rate - phi)
        assert rx == pytest.approx(expected, abs=1e-9)
        assert ry == pytest.approx(-2.0 * expected, abs=1e-9)


def _double_integrator(phase_deg: float | None, duration_s: float = 60.0) -> float:
    """e'' = -4 e - 4 e' - r + sin t at 1 kHz, K = 2: the largest |e| over the last 10 s."""
    im = SineInternalModel(1000.0)
    if phase_deg is not None:
        im.set_model(1.0, 2.0, math.radians(phase_deg))
    e = ed = 0.0
    worst, dt = 0.0, 1e-3
    n = round(duration_s / dt)
    for i in range(n):
        r, _ = im.update(e, 0.0)
        edd = -4.0 * e - 4.0 * ed - r + math.sin(i * dt)  # (M3) r subtracted from the desired acceleration
        ed += edd * dt
        e += ed * dt
        if i * dt >= duration_s - 10.0:
            worst = max(worst, abs(e))
    return worst


def test_it_rejects_the_sine_it_models_and_the_phase_rule_holds() -> None:
    """For this loop G = P S0 at 1 rad/s is 1 / (3 + 4 j): 0.2 at -53.13 deg. phi = arg G converges at
    K |G| / 2 = 0.2 / s; phi = arg G + 180 deg moves the resonant poles the other way (internal_model.py)."""
    without = _double_integrator(None)
    assert without == pytest.approx(0.2, rel=0.02)  # |1 / (4 - w^2 + 4 j w)| at w = 1
    arg_g = -math.degrees(math.atan2(4.0, 3.0))
    assert _double_integrator(arg_g) < 1e-3 * without
    assert _double_integrator(arg_g + 180.0) > 2.0 * without


def test_option_sets_the_stage_and_is_validated() -> None:
    c = make_controller("rct", NOMINAL, 1000, xy_internal_model_rad_s=1.0)
    im = c.position.internal_model
    assert im.enabled and im.w_rad_s == 1.0
    assert not make_controller("rct", NOMINAL, 1000).position.internal_model.enabled
    bad = [("xy_internal_model_rad_s", -1.0, "0 <= x <= 10000"), ("xy_internal_model_gain", 0.0, "0.001 <= x"),
           ("xy_internal_model_phase_deg", 200.0, "-180 <= x <= 180")]
    for name, value, allowed in bad:
        with pytest.raises(InputError, match=rf"option {name} = .*allowed: {allowed}"):
            make_controller("rct", NOMINAL, 1000, **{name: value})
    batch = make_batch_controller("rct", NOMINAL, 1000, 3, xy_internal_model_rad_s=1.0)
    assert isinstance(batch, BatchRCT) and batch.im_on  # its batched twin (tests/test_batch_equivalence.py)


def test_it_shifts_u_p_by_r_and_is_held_on_the_ground() -> None:
    """(M3) through eq 26: u_p = (f0 - w_des) k, so u_p moves by r k; held, nothing integrates."""
    state = VehicleState(t_s=0.0, pos_ned_m=(0.3, -0.2, 0.0), vel_ned_m_s=(0.0, 0.0, 0.0),
                         quat=(1.0, 0.0, 0.0, 0.0), omega_frd_rad_s=(0.0, 0.0, 0.0))
    ref = RefSample()  # hover at the origin
    on = make_controller("rct", NOMINAL, 1000, xy_internal_model_rad_s=1.0).position
    off = make_controller("rct", NOMINAL, 1000).position
    for _ in range(200):
        a = on.update(state.pos_ned_m, state.vel_ned_m_s, state.quat, ref)
        b = off.update(state.pos_ned_m, state.vel_ned_m_s, state.quat, ref)
        for p in (on, off):
            p.set_applied(a[0], a[2], a[3])
    rx, ry = on.internal_model.r
    assert rx != 0.0 and ry == pytest.approx(-2.0 / 3.0 * rx, rel=1e-9)  # linear in e, per axis
    k = 1.0 / (2.0 / NOMINAL.mass_kg * on.thrust_ratio.rho * a[1])
    assert a[2] - b[2] == pytest.approx(rx * k, rel=1e-9) and a[3] - b[3] == pytest.approx(ry * k, rel=1e-9)
    on.internal_model.held = True
    on.internal_model.reset()
    for _ in range(50):
        on.update(state.pos_ned_m, state.vel_ned_m_s, state.quat, ref)
    assert on.internal_model.r == (0.0, 0.0) and on.internal_model._x == (0.0, 0.0, 0.0, 0.0)


def test_paper_noisy_weak_plant_flies_closer_with_it() -> None:
    """paper_noisy sweep run 29 (0.37 of the nominal roll authority x room): the 1 rad/s residual the x/y RCT
    leaves through the backed-off attitude loop (docs/rct_controller.md, round 13). tuning=auto turns the
    model on from the stated sine (R9, with the x/y soft start and R10's backoff floor); given at 0 Hz it stays
    off (and R10 with it)."""
    from rctfc.sweep import runs as sweep_runs
    from rctfc.sweep.spec import load_spec

    spec = load_spec(Path(ROOT) / "sweeps" / "mc_step_paper_noisy.yaml")
    d = sweep_runs.draw(spec, 29)
    cell = sweep_runs.cells(spec)[0]
    sc, traj = sweep_runs.scenario_for(spec, cell, d), sweep_runs.trajectory(cell["mission"]).trajectory
    base = fly(sc, "rct", {"xy_internal_model_rad_s": 0.0}, traj, spec.duration_s, seed=d["seed"])
    with_it = fly(sc, "rct", {}, traj, spec.duration_s, seed=d["seed"])
    assert base["status"] == with_it["status"] == "ok"
    assert with_it["rms_norm_m"] < 0.85 * base["rms_norm_m"]
    assert with_it["saturated_pct"] < base["saturated_pct"] + 2.0  # the higher floor (R10) clips a little more


def test_a_model_that_would_soften_the_x_y_loop_or_alias_is_refused_or_not_tuned() -> None:
    """fits(): the DC gain K sin(phi) / w may take at most half of k_p at the start-up scale, and w T <= 0.05.
    Given by hand: one clear InputError; stated: R9 leaves the model off."""
    for w, rate, allowed in ((0.1, 1000, "K |sin phi| / w <= k_p / 2"), (60.0, 1000, "at most 50 rad/s"),
                             (6.0, 100, "at most 5 rad/s")):
        with pytest.raises(InputError, match=rf"option xy_internal_model_rad_s = {w!r} invalid: .*{allowed}"):
            make_controller("rct", NOMINAL, rate, xy_internal_model_rad_s=w, xy_soft_start=True)
        assert "xy_internal_model_rad_s" not in make_controller("rct", NOMINAL, rate,
                                                                disturbance_sine_rad_s=w).auto_tuned
    # without the x/y soft start the gains at the start are the full ones: 0.1 rad/s then fits (4 - 1.41 >= 2)
    assert make_controller("rct", NOMINAL, 1000, xy_internal_model_rad_s=0.1).position.internal_model.enabled
    assert make_controller("rct", NOMINAL, 1000, disturbance_sine_rad_s=0.3).auto_tuned == {
        "xy_internal_model_rad_s": 0.3, "xy_soft_start": True}
    # R9 asks the constructor's own check, with S3 as it will fly: 0.15 rad/s fits only without S3
    assert make_controller("rct", NOMINAL, 1000, disturbance_sine_rad_s=0.15).auto_tuned == {}
    assert make_controller("rct", NOMINAL, 1000, disturbance_sine_rad_s=0.15, xy_soft_start=False).auto_tuned == {
        "xy_internal_model_rad_s": 0.15}


def test_held_then_released_starts_from_zero() -> None:
    im = SineInternalModel(1000.0)
    im.set_model(1.0, 0.2, math.radians(-135.0))
    for _ in range(100):
        im.update(0.5, -0.5)
    assert im.r != (0.0, 0.0)
    im.set_held(True)
    assert im.update(0.5, -0.5) == (0.0, 0.0)
    im.set_held(False)  # released: what it integrated before the landing is gone
    assert im.update(0.5, -0.5) == (0.0, 0.0) and im._x[1] == 0.0 and im._x[0] == pytest.approx(5e-4)
