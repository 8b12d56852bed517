"""Saturation backoff (rctfc/control/saturation_backoff.py, B1-B2): the scale on its own (drop, recovery,
the clipped share it settles at, the float and array forms), in the controller (off for the paper preset,
with the RCT off and when nothing clips; options refused), and the Monte Carlo's weakest plant (run 32 of the
paper_lag step-onset sweep: 0.31x the nominal roll/pitch authority) that the room schedule alone loses and the
default flies."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rctfc.closed_loop import run_closed_loop
from rctfc.control import make_controller
from rctfc.control.saturation_backoff import SaturationBackoff
from rctfc.control.tuning import stated_options
from rctfc.errors import InputError
from rctfc.study.common import ROOT, Float32Link, fly
from sim.scenario import load_scenario

NOMINAL = load_scenario("paper").nominal


def test_drops_while_clipping_and_recovers() -> None:
    b = SaturationBackoff(1000.0, 0.25, 0.05, 2.0)
    for _ in range(50):  # one drop time constant
        b.update_one(True)
    assert b.s == pytest.approx(0.25 + 0.75 * math.exp(-1.0), rel=1e-9)  # (B1) while clipping
    s0 = b.s
    for _ in range(2000):  # one recovery time constant
        b.update_one(False)
    assert b.s == pytest.approx(1.0 - (1.0 - s0) * math.exp(-1.0), rel=1e-9)  # (B1) else
    assert b.s_least == pytest.approx(s0)
    b.reset()
    assert b.s == 1.0 and b.s_least == 1.0


@pytest.mark.parametrize("share", [0.01, 0.05])
def test_settles_where_drop_and_recovery_balance(share: float) -> None:
    b = SaturationBackoff(1000.0, 0.25, 0.05, 2.0)
    period = round(1.0 / share)
    for i in range(60 * period * 10):
        b.update_one(i % period == 0)
    # d (s - s_min) / T_d = (1 - d) (1 - s) / T_r, solved for s
    d, r = share / 0.05, (1.0 - share) / 2.0
    assert b.s == pytest.approx((d * 0.25 + r) / (d + r), abs=0.02)


def test_float_path_equals_array_path() -> None:
    rng = np.random.default_rng(3)
    sat = rng.random((3000, 4)) < np.array([0.0, 0.01, 0.2, 1.0])
    arr = SaturationBackoff(1000.0, 0.3, 0.05, 2.0)
    ones = [SaturationBackoff(1000.0, 0.3, 0.05, 2.0) for _ in range(4)]
    for row in sat:
        arr.update(row)
        for b, x in zip(ones, row, strict=True):
            b.update_one(bool(x))
    assert np.array_equal(arr.s, [b.s for b in ones])
    assert np.array_equal(arr.s_least, [b.s_least for b in ones])
    assert arr.s[0] == 1.0 and arr.s[3] < 0.31


def test_where_it_runs_and_refusals() -> None:
    assert make_controller("rct", NOMINAL, 1000).backoff.enabled
    for off in ({"preset": "paper"}, {"rct_enabled": False}, {"sat_backoff_floor": 1.0}, {"stages": "position"}):
        assert not make_controller("rct", NOMINAL, 1000, **off).backoff.enabled, off
    for bad in ({"sat_backoff_floor": 0.0}, {"sat_backoff_floor": 1.5}, {"sat_backoff_drop_s": 0.0},
                {"sat_backoff_recover_s": -1.0}, {"sat_backoff_recover_s": float("nan")},
                {"sat_backoff_drop_s": 1e-310}, {"sat_backoff_recover_s": float("inf")}):
        with pytest.raises(InputError, match=next(iter(bad))):
            make_controller("rct", NOMINAL, 1000, **bad)


def test_nothing_clips_nothing_changes() -> None:
    """The paper scenario's default flight never clips: s stays 1 and the flight is the one without it."""
    sc = load_scenario("paper")
    from rctfc.study.common import PAPER_MISSION, load_trajectory

    traj = load_trajectory(PAPER_MISSION)
    ctrl = make_controller("rct", sc.nominal, 1000)
    with_it = run_closed_loop(sc, Float32Link(ctrl), traj, 8.0, seed=0)
    assert ctrl.backoff.s_least == 1.0
    without = run_closed_loop(sc, Float32Link(make_controller("rct", sc.nominal, 1000, sat_backoff_floor=1.0)),
                              traj, 8.0, seed=0)
    assert np.array_equal(with_it.pos, without.pos)


def test_weakest_monte_carlo_plant_flies_with_it_and_crashes_without() -> None:
    """paper_lag sweep run 32 (mass x0.60, roll/pitch gain x0.53, 0.58 of the nominal room)."""
    from rctfc.sweep import runs as sweep_runs
    from rctfc.sweep.spec import load_spec

    spec = load_spec(Path(ROOT) / "sweeps" / "mc_step_paper_lag.yaml")
    d = sweep_runs.draw(spec, 32)
    cell = sweep_runs.cells(spec)[0]
    sc, traj = sweep_runs.scenario_for(spec, cell, d), sweep_runs.trajectory(cell["mission"]).trajectory
    without = fly(sc, "rct", {"sat_backoff_floor": 1.0}, traj, 12.0, seed=d["seed"])
    assert without["status"] == "crashed"
    with_it = fly(sc, "rct", {}, traj, 12.0, t_from_s=5.0, seed=d["seed"])
    assert with_it["status"] == "ok", with_it["reason"]
    assert with_it["rms_norm_m"] < 0.1, with_it["rms_norm_m"]  # 0.079 m over 5-12 s; 0.044 m over 5-30 s
    ctrl = make_controller("rct", sc.nominal, 1000, **stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s))
    run_closed_loop(sc, Float32Link(ctrl), traj, 12.0, seed=d["seed"])
    assert ctrl.backoff.s_least < 0.8  # it did back off
    assert ctrl.estimates()["sat_backoff_s_least"] == ctrl.backoff.s_least


def test_stability_check_covers_the_least_bandwidth_scale() -> None:
    """The cascade's check (stability.py) covers the gains the room schedule (floor 0.5) and the backoff
    (floor 0.25) fly, down to 0.125 x: at 20 ms of stated delay both scales are reported; with neither running,
    only the gains as given."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        both = make_controller("rct", NOMINAL, 1000, stability_delay_s=0.02, on_unstable="warn")
        fixed = make_controller("rct", NOMINAL, 1000, stability_delay_s=0.02, on_unstable="warn",
                                sat_backoff_floor=1.0, room_schedule_rad_s=0.0)
    low = " (gains x0.125: room_schedule_floor x sat_backoff_floor; or raise those)"
    scaled = [i.channel for i in both.stability_issues if i.channel.endswith(low)]
    assert f"g_tau[x]{low}" in scaled and f"g_p[x]{low}" in scaled
    assert not any("gains x" in i.channel for i in fixed.stability_issues)
    assert {i.channel for i in fixed.stability_issues} <= {i.channel for i in both.stability_issues}
    assert make_controller("rct", NOMINAL, 1000).stability_issues == []  # no delay: every scale is stable


def test_batch_schedule_holds_the_backoff_of_held_vehicles() -> None:
    """BatchRCT._schedule_gains against three scalar controllers, with cycles that are held and clipped at once:
    a held vehicle keeps its s (the scalar controller does not schedule while held)."""
    from rctfc.batch import make_batch_controller

    batch = make_batch_controller("rct", NOMINAL, 1000, 3, att_soft_start_scale=1.0)
    one = [make_controller("rct", NOMINAL, 1000, att_soft_start_scale=1.0) for _ in range(3)]
    rng = np.random.default_rng(5)
    h = one[0].room.h_nominal
    for _ in range(3000):
        u1 = 4.0 * h * rng.uniform(0.3, 1.2, 3)
        sat, held = rng.random(3) < 0.3, rng.random(3) < 0.2
        batch._schedule_gains(u1, sat, held)
        for i, c in enumerate(one):
            if not held[i]:
                c._schedule_gains(float(u1[i]), bool(sat[i]))
    assert np.array_equal(batch.backoff.s, [c.backoff.s for c in one])
    assert np.array_equal(batch.backoff.s_least, [c.backoff.s_least for c in one])
    assert np.allclose(batch.a_kp[0], [c.attitude.k_p[0] for c in one], rtol=1e-12, atol=0.0)
    assert np.allclose(batch.p_kd[0], [c.position.k_d[0] for c in one], rtol=1e-12, atol=0.0)
    assert max(batch.backoff.s) < 1.0
