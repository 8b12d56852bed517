"""Attitude soft start (rctfc/control/soft_start.py): the schedule (S1, S2), and a light Monte Carlo plant
(run 19 of the step-onset draws: mass x0.65, roll input gain x0.50) that the default attitude loop
saturates from the first 40 ms and for good without it; with it the start saturates less and is over by 3 s."""

from __future__ import annotations

import numpy as np
import pytest

from rctfc.closed_loop import run_closed_loop
from rctfc.control import make_controller
from rctfc.control.soft_start import SoftStart
from rctfc.study.common import ROOT, Float32Link, load_trajectory
from rctfc.study.montecarlo import draw, perturbed_scenario
from sim.scenario import load_scenario


def test_schedule_holds_ramps_and_restarts() -> None:
    s = SoftStart(100.0, 0.5, 1.0, 1.0)
    ks = [s.update() for _ in range(250)]
    assert ks[0] == ks[99] == 0.5  # held for 1 s
    assert ks[150] == pytest.approx(0.75)  # halfway up the ramp at t = 1.5 s
    assert ks[200] == ks[249] == 1.0
    kp, kd = s.scale_gains((100.0, 100.0, 25.0), (20.0, 20.0, 10.0))
    assert kp == (100.0, 100.0, 25.0) and kd == (20.0, 20.0, 10.0)
    s.reset()
    assert s.update() == 0.5
    assert s.scale_gains((100.0,), (20.0,)) == ((25.0,), (10.0,))  # poles (s + 10)^2 -> (s + 5)^2
    off = SoftStart(100.0, 1.0, 1.0, 1.0)
    assert not off.enabled and off.update() == 1.0
    with pytest.raises(ValueError):
        SoftStart(100.0, 0.0, 1.0, 1.0)


def test_paper_preset_and_rct_off_have_no_soft_start() -> None:
    nominal = load_scenario("paper").nominal
    assert not make_controller("rct", nominal, 1000, preset="paper").soft_start.enabled
    assert make_controller("rct", nominal, 1000).soft_start.enabled
    assert not make_controller("rct", nominal, 1000, rct_enabled=False).soft_start.enabled  # the comparison


def _light_plant_saturation(**options) -> float:
    d = draw(19, 0)
    sc = perturbed_scenario(load_scenario("paper"), d, "step")
    options = {"sat_backoff_floor": 1.0, **options}  # the soft start alone (the saturation backoff rescues it too)
    ctrl = Float32Link(make_controller("rct", sc.nominal, 1000, **options))
    res = run_closed_loop(sc, ctrl, load_trajectory(ROOT / "mission" / "paper_sine.yaml"), 5.0,
                          seed=d["plant_seed"])
    assert not res.crashed
    return float(np.mean(res.saturated[res.t >= 3.5]))  # share of cycles, t in [3.5, 5] s


def test_light_plant_leaves_saturation_after_the_soft_start() -> None:
    assert _light_plant_saturation() < 0.02
    assert _light_plant_saturation(att_soft_start_scale=1.0) > 0.5  # without it: the rotors at a limit
    # the saturation backoff (saturation_backoff.py) alone also takes it out of saturation
    assert _light_plant_saturation(att_soft_start_scale=1.0, sat_backoff_floor=0.25) < 0.02


def test_xy_soft_start_scales_the_x_y_gains_with_the_attitude_ones() -> None:
    """(S3): with xy_soft_start the x/y k_p, k_d follow k^2, k from the first cycle to the end of the ramp; z and
    xy_soft_start=False keep their gains. Room schedule and backoff off, so k is the soft start's alone."""
    from rctfc.types import RefSample, VehicleState

    nominal = load_scenario("paper").nominal
    fixed = {"room_schedule_rad_s": 0.0, "sat_backoff_floor": 1.0, "att_soft_start_scale": 0.5,
             "att_soft_start_s": 0.1, "att_soft_start_ramp_s": 0.1}
    on = make_controller("rct", nominal, 1000, xy_soft_start=True, **fixed)
    off = make_controller("rct", nominal, 1000, xy_soft_start=False, **fixed)
    kp0, kd0 = off.position.k_p, off.position.k_d
    assert on.position.k_p == pytest.approx((0.25 * kp0[0], 0.25 * kp0[1], kp0[2]))
    assert on.position.k_d == pytest.approx((0.5 * kd0[0], 0.5 * kd0[1], kd0[2]))
    hover = VehicleState(quat=(1.0, 0.0, 0.0, 0.0))
    seen = []
    for _ in range(250):
        for c in (on, off):
            c.update(hover, RefSample())
        k = on.soft_start.k
        assert on.position.k_p == pytest.approx((k * k * kp0[0], k * k * kp0[1], kp0[2]))
        assert on.position.k_d == pytest.approx((k * kd0[0], k * kd0[1], kd0[2]))
        assert off.position.k_p == kp0 and off.position.k_d == kd0
        seen.append(k)
    assert seen[0] == 0.5 and 0.5 < seen[150] < 1.0 and seen[-1] == 1.0
    on.reset()
    assert on.position.k_p[0] == pytest.approx(0.25 * kp0[0])  # the next start starts slow again
    autopilot = make_controller("rct", nominal, 1000, xy_soft_start=True, stages="position", **fixed)
    plain = make_controller("rct", nominal, 1000, xy_soft_start=False, stages="position", **fixed)
    assert autopilot.position.k_p == plain.position.k_p  # an autopilot's attitude loop has no soft start
