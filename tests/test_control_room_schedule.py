"""Room schedule (rctfc/control/room_schedule.py, H1-H3): the estimate and the scale on their own, in the
controller (held on the ground, off for the paper preset, the LQG and the RCT off), and a light Monte Carlo
plant (run 7 of the paper_lag step-onset sweep: mass x0.69, hovering near w_min) that the default loses
without it and flies with it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rctfc.closed_loop import run_closed_loop
from rctfc.control import make_controller
from rctfc.control.room_schedule import RoomSchedule
from rctfc.control.tuning import stated_options
from rctfc.errors import InputError
from rctfc.study.common import ROOT, Float32Link, fly
from rctfc.types import RefSample, VehicleState
from sim.scenario import load_scenario

NOMINAL = load_scenario("paper").nominal


def _settled(rs: RoomSchedule, h: float, seconds: float = 20.0) -> float:
    for _ in range(int(seconds * 1000)):
        k = rs.update(4.0 * h)
    return float(k)


def test_nominal_or_more_room_keeps_the_gains() -> None:
    rs = RoomSchedule(NOMINAL, 1000.0, 1.0, 0.5)
    h_n = rs.h_nominal
    assert h_n == pytest.approx(NOMINAL.mass_kg * NOMINAL.g_m_s2 / (4 * NOMINAL.k_fw_n_s2))
    assert _settled(rs, h_n) == 1.0
    assert _settled(rs, 1.4 * h_n) == 1.0  # the paper's heavier plant: more room below, enough above


def test_light_plant_scales_by_the_root_of_its_room() -> None:
    rs = RoomSchedule(NOMINAL, 1000.0, 1.0, 0.3)
    lo, h_n = NOMINAL.w2_min, rs.h_nominal
    room_n = min(h_n - lo, NOMINAL.w2_max - h_n)
    h = 0.6 * h_n
    assert _settled(rs, h) == pytest.approx(math.sqrt((h - lo) / room_n), rel=1e-6)  # (H2)
    assert _settled(rs, lo + 0.01 * room_n) == pytest.approx(0.3)  # the floor
    h_hi = NOMINAL.w2_max - 0.5 * room_n  # near the top limit: the room above counts
    assert _settled(rs, h_hi) == pytest.approx(math.sqrt(0.5), rel=1e-6)


def test_first_order_estimate_and_reset() -> None:
    rs = RoomSchedule(NOMINAL, 1000.0, 2.0, 0.5)
    h_n = rs.h_nominal
    for _ in range(500):  # 0.5 s = one time constant at 2 rad/s
        rs.update(4.0 * 0.5 * h_n)
    assert rs.h == pytest.approx(h_n - (1 - math.exp(-1.0)) * 0.5 * h_n, rel=1e-9)  # (H1)
    rs.reset()
    assert rs.h == h_n and rs.k == 1.0
    off = RoomSchedule(NOMINAL, 1000.0, 0.0, 0.5)
    assert not off.enabled
    # update() over arrays (the batch) and update_one() in floats (the scalar hot path): the same numbers,
    # through the floor, the square root and the cap
    arr = RoomSchedule(NOMINAL, 1000.0, 20.0, 0.5)
    one = RoomSchedule(NOMINAL, 1000.0, 20.0, 0.5)
    lo = NOMINAL.w2_min
    us = [4.0 * u for u in np.concatenate([np.full(400, lo + 0.05 * (h_n - lo)), np.full(400, 0.5 * h_n),
                                           np.full(400, 1.2 * h_n)])]
    ks = set()
    for u in us:
        k_arr = arr.update(np.array([u, 4.0 * h_n]))
        k_one = one.update_one(u)
        assert k_arr[0] == k_one and arr.h[0] == one.h
        assert k_arr[1] == 1.0
        ks.add(round(k_one, 3))
    assert {0.5, 1.0} <= ks and len(ks) > 10
    assert RoomSchedule.scale((100.0, 25.0), (20.0, 10.0), 0.5) == ((25.0, 6.25), (10.0, 5.0))  # (H3)
    with pytest.raises(ValueError):
        RoomSchedule(NOMINAL, 1000.0, -1.0, 0.5)
    with pytest.raises(ValueError):
        RoomSchedule(NOMINAL, 1000.0, 1.0, 0.0)


def test_options_and_where_it_is_off() -> None:
    assert make_controller("rct", NOMINAL, 1000).room.enabled
    assert not make_controller("rct", NOMINAL, 1000, preset="paper").room.enabled
    assert not make_controller("rct", NOMINAL, 1000, rct_enabled=False).room.enabled  # the comparison
    assert not make_controller("rct", NOMINAL, 1000, stages="position").room.enabled  # autopilot attitude
    for bad in ({"room_schedule_floor": 0.0}, {"room_schedule_floor": 1.5}, {"room_schedule_rad_s": -1.0}):
        with pytest.raises(InputError, match="room_schedule"):
            make_controller("rct", NOMINAL, 1000, **bad)


def test_held_on_the_ground_the_estimate_stays() -> None:
    """A reference 1 m below the vehicle asks for less than the hover collective: in the air that lowers k
    (H1-H2), on the ground (land detector: landed) the estimate holds at the nominal hover (H1)."""
    below = RefSample(pos=(0.0, 0.0, 1.0))
    state = VehicleState(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ground = make_controller("rct", NOMINAL, 1000, att_soft_start_scale=1.0)
    ground.set_landed(True)
    air = make_controller("rct", NOMINAL, 1000, att_soft_start_scale=1.0, sat_backoff_floor=1.0)  # the room alone
    kp0, kd0 = air.attitude.k_p, air.position.k_d
    for _ in range(1000):
        ground.update(state, below)
        air.update(state, below)
    assert ground.room.h == ground.room.h_nominal and ground.room.k == 1.0
    assert ground.attitude.k_p == kp0
    k = air.room.k
    assert 0.5 <= k < 0.95
    assert air.attitude.k_p == pytest.approx(tuple(k * k * x for x in kp0))  # (H3), attitude
    assert air.position.k_d[:2] == pytest.approx((k * kd0[0], k * kd0[1])) and air.position.k_d[2] == kd0[2]


def _sweep_run(name: str, run: int):  # noqa: ANN202
    from rctfc.sweep import runs as sweep_runs
    from rctfc.sweep.spec import load_spec

    spec = load_spec(Path(ROOT) / "sweeps" / f"{name}.yaml")
    d = sweep_runs.draw(spec, run)
    cell = sweep_runs.cells(spec)[0]
    return sweep_runs.scenario_for(spec, cell, d), sweep_runs.trajectory(cell["mission"]).trajectory, d["seed"]


def test_light_plant_flies_with_the_schedule_and_crashes_without() -> None:
    """paper_lag sweep run 7: hovers at w^2 0.68 x the nominal's room above w_min (k 0.83 after the start)."""
    sc, traj, seed = _sweep_run("mc_step_paper_lag", 7)
    # the room schedule alone: the saturation backoff flies it too, and so do round 13's internal model of the
    # stated sine with the x/y soft start
    alone = {"sat_backoff_floor": 1.0, "xy_internal_model_rad_s": 0.0, "xy_soft_start": False}
    with_it = fly(sc, "rct", alone, traj, 12.0, seed=seed)
    without = fly(sc, "rct", {**alone, "room_schedule_rad_s": 0.0}, traj, 12.0, seed=seed)
    assert without["status"] == "crashed"
    assert with_it["status"] == "ok", with_it["reason"]
    assert with_it["rms_norm_m"] < 0.03 and with_it["saturated_pct"] < 1.0
    ctrl = make_controller("rct", sc.nominal, 1000, **stated_options(sc.sensors, sc.disturbance, sc.motor_tau_s),
                           **alone)
    run_closed_loop(sc, Float32Link(ctrl), traj, 12.0, seed=seed)
    h = sc.true.mass_kg * sc.true.g_m_s2 / (4 * sc.true.k_fw_n_s2)  # the true hover w^2 per rotor
    lo, h_n = sc.nominal.w2_min, ctrl.room.h_nominal
    assert ctrl.room.k == pytest.approx(math.sqrt((h - lo) / (h_n - lo)), abs=0.05)  # the true room's
