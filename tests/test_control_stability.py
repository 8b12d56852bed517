"""Discrete-time stability check (stability.py) and its use by the controller constructor."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from rctfc.control import make_controller
from rctfc.control.rct_filter import RCTFilter
from rctfc.control.stability import (
    MAX_GT,
    LoopModel,
    input_gain_range,
    is_stable,
    loop_matrix,
    max_stable_g,
    min_rate_hz,
    recommend_g,
    worst_radius,
)
from rctfc.errors import InputError
from rctfc.vehicle import VehicleParams

KP, KD = 100.0, 20.0  # roll/pitch, swapped reading


@pytest.mark.parametrize("form", ["rate", "error"])
def test_paper_gain_at_1khz_ok_at_250hz_unstable(form):
    m = LoopModel(form=form)
    assert is_stable(500.0, KP, KD, 1000.0, m)
    assert not is_stable(500.0, KP, KD, 250.0, m)


def test_error_form_reproduces_the_rules_of_thumb_of_the_notes():
    # ZOH: g T < ~1.37 at rho = 1; with one sample of delay g T < ~0.78 (docs/DESIGN.md#d9-rate-and-delay)
    g = max_stable_g(KP, KD, 1000.0, LoopModel("error", rho_range=(1.0, 1.0)))
    assert 1.3 < g / 1000.0 < 1.5
    g1 = max_stable_g(KP, KD, 1000.0, LoopModel("error", rho_range=(1.0, 1.0), delay_steps=1))
    assert 0.7 < g1 / 1000.0 < 0.85


def test_model_matches_a_simulation_of_the_real_filter():
    """The linear model is the loop that RCTFilter really closes: same growth or decay."""
    for rate, rho in ((250.0, 2.0), (250.0, 1.0), (1000.0, 2.0)):
        f = RCTFilter(500.0, rate, "rate")
        e, ed, t = 0.01, 0.0, 1.0 / rate
        peak_late = 0.0
        for k in range(int(4 * rate)):
            w = -KP * e - KD * ed + f.update(e, ed)
            f.set_applied(w)
            e, ed = e + t * ed + 0.5 * t * t * rho * w, ed + t * rho * w  # exact for a held input
            if k > 3 * rate:
                peak_late = max(peak_late, abs(e))
        radius = worst_radius(500.0, KP, KD, rate, LoopModel("rate", rho_range=(rho, rho)))
        assert (peak_late > 1.0) == (radius > 1.0), (rate, rho, radius, peak_late)


@pytest.mark.parametrize(("form", "g", "rate", "rho"), [
    ("rate", 500.0, 250.0, 2.0), ("rate", 500.0, 250.0, 1.0), ("error", 500.0, 250.0, 1.0),
    ("error", 200.0, 1000.0, 2.0), ("rate", 5.44, 1000.0, 0.43),
])
def test_type2_model_matches_a_simulation_of_the_real_filter(form, g, rate, rho):
    """The same for phi='type2' (RCTConfig.xy_phi): the model's third stages are the filter's."""
    f = RCTFilter(g, rate, form, phi="type2")
    kp, kd = (KP, KD) if g > 10.0 else (4.0, 4.0)
    e, ed, t = 0.01, 0.0, 1.0 / rate
    n = int((4 if g > 10.0 else 60) * rate)
    traj = []
    for _ in range(n):
        w = -kp * e - kd * ed + f.update(e, ed)
        f.set_applied(w)
        e, ed = e + t * ed + 0.5 * t * t * rho * w, ed + t * rho * w
        traj.append(abs(e))
        if abs(e) > 1e100:  # diverged
            break
    radius = worst_radius(g, kp, kd, rate, LoopModel(form, rho_range=(rho, rho), phi="type2"))
    if len(traj) < n:
        assert radius > 1.0, (form, g, rate, rho, radius)
        ratio = (traj[-1] / traj[len(traj) // 2]) ** (1.0 / (len(traj) - 1 - len(traj) // 2))
        assert ratio == pytest.approx(radius, rel=0.05)  # a short run: the other modes still show
        return
    w = n // 8
    late = max(traj[-w:])
    assert (late > 1.0) == (radius > 1.0), (form, g, rate, rho, radius, late)
    # the decay (or growth) per sample between two windows of the second half is the model's spectral radius
    if 1e-250 < late < 1e100:
        early = max(traj[n // 2: n // 2 + w])
        assert (late / early) ** (1.0 / (n - w - n // 2)) == pytest.approx(radius, abs=2e-3)


def test_recommended_gain_and_rate_are_stable():
    m = LoopModel()
    g = recommend_g(KP, KD, 250.0, m)
    assert 50.0 < g < 500.0
    assert is_stable(g, KP, KD, 250.0, m)
    assert all(is_stable(x, KP, KD, 250.0, m) for x in (0.25 * g, 0.5 * g, g))
    r = min_rate_hz(500.0, KP, KD, m)
    assert r is not None and 250.0 < r < 1000.0
    assert is_stable(500.0, KP, KD, r, m) and is_stable(500.0, KP, KD, 2 * r, m)
    assert not is_stable(500.0, KP, KD, 0.9 * r, m)


def test_pd_loop_alone_and_delay_state():
    m = LoopModel(rct=False)
    assert is_stable(500.0, KP, KD, 250.0, m)  # v = 0: the PD loop is fine at 250 Hz
    assert loop_matrix(500.0, KP, KD, 1000.0, 1.0, LoopModel(delay_steps=2)).shape == (8, 8)


def test_constructor_refuses_or_warns():
    p = VehicleParams()
    make_controller("rct", p, 1000.0, preset="paper")  # the paper's gains at 1 kHz: fine
    make_controller("rct", p, 250.0)  # the default (g_tau = 50) at 250 Hz: fine
    with pytest.raises(InputError) as e:
        make_controller("rct", p, 250.0, preset="paper")
    msg = str(e.value)
    assert "g_tau[x] = 500" in msg and "250 Hz" in msg and "on_unstable" in msg and "\n" not in msg
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        c = make_controller("rct", p, 250.0, on_unstable="warn", preset="paper")
    assert any("unstable" in str(x.message) for x in w)
    assert {i.channel for i in c.stability_issues} >= {"g_tau[x]", "g_tau[y]"}
    rec = next(i.recommended_g for i in c.stability_issues if i.channel == "g_tau[x]")
    make_controller("rct", p, 250.0, g_tau=(rec, rec, 100.0), preset="paper")  # the recommendation is accepted
    # RCT off: only the PD loops are checked
    make_controller("rct", p, 250.0, rct_enabled=False, preset="paper")


def test_zoh_error_form_needs_about_515_hz_for_g_500():
    r = min_rate_hz(500.0, KP, KD, LoopModel("error"))
    assert r is not None and 450.0 < r < 600.0
    assert math.isfinite(r)


def test_input_gain_range_follows_the_parameter_uncertainty():
    """+-40 % on every parameter independently: roll/pitch/yaw l k_fw / J spans 0.26..3.27, position
    k_fw / m 0.43..2.33 (issue 12: the fixed 0.5..2 missed most of it)."""
    lo, hi = input_gain_range("g_tau[x]", 0.4)
    assert lo == pytest.approx(0.36 / 1.4) and hi == pytest.approx(1.96 / 0.6)
    assert input_gain_range("g_p[z]", 0.4) == pytest.approx((0.6 / 1.4, 1.4 / 0.6))
    p = VehicleParams()
    make_controller("rct", p, 1000.0)  # the default covers +-40 % at 1 kHz
    with pytest.raises(InputError, match=r"true/nominal gain 0.0\d+\.\.\d+"):
        make_controller("rct", p, 1000.0, stability_uncertainty=0.8, g_tau=500)


def test_accepted_rates_are_monotonic_with_the_g_t_bound():
    """The paper's g_tau = 500 used to pass at 100 and 150 Hz (g T = 5, 3.3: a degenerate one-sample
    filter) and fail at 200 and 250 Hz; with g T <= MAX_GT every rate below the first refusal is refused."""
    p = VehicleParams()
    ok = []
    for rate in (100.0, 150.0, 200.0, 250.0, 500.0, 1000.0):
        try:
            make_controller("rct", p, rate, preset="paper")
            ok.append(rate)
        except InputError:
            pass
    assert ok == [500.0, 1000.0]
    assert 500.0 / 150.0 > MAX_GT


def test_delay_boundary_of_the_check_holds_in_the_nonlinear_loop():
    """Default gains, input gain 1 (the paper scenario's roll/pitch): the check accepts 24 ms of round-trip
    delay and refuses 28 ms; flown with that actuator delay the nonlinear loop is quiet at 24 ms and
    saturates in a limit cycle at 28 ms (measured: 0 % / 63 % of the cycles). The gains are held (no saturation
    backoff, which lowers them in that limit cycle: 28 ms then saturates 2.4 % of the cycles)."""
    import dataclasses

    from rctfc.closed_loop import SineReference, run_closed_loop
    from sim.scenario import load_scenario

    paper = load_scenario("paper")
    make_controller("rct", paper.nominal, 1000.0, stability_rho=(1.0, 1.0), stability_delay_s=0.024)
    with pytest.raises(InputError, match="g_tau"):
        make_controller("rct", paper.nominal, 1000.0, stability_rho=(1.0, 1.0), stability_delay_s=0.028)
    sat = {}
    for d in (0.024, 0.028):
        sc = dataclasses.replace(paper, actuator_delay_s=d)
        for floor in (1.0, 0.25):
            r = run_closed_loop(sc, make_controller("rct", paper.nominal, 1000.0, sat_backoff_floor=floor),
                                SineReference(duration_s=12.0), 12.0)
            assert r.crashed is None
            sat[d, floor] = float(np.mean(r.saturated[r.t >= 6.0]))
    assert sat[0.024, 1.0] < 0.01 and sat[0.028, 1.0] > 0.3
    assert sat[0.024, 0.25] < 0.01 and sat[0.028, 0.25] < 0.05  # the backoff leaves the limit cycle
