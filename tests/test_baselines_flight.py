"""The PID and SE(3) baselines in the real closed loop (rctfc.closed_loop with the sim plant, in-process).

Nominal plant: hold hover from a small offset and recover a small tilt. Paper scenario (40 % heavier
plant, the paper's disturbances, sine reference with the septic ramp): fly 20 s, bounded error after 5 s.
Measured with the defaults (1 kHz, docs/baselines.md): RMS x, y, z over t >= 5 s
PID 0.047, 0.049, 0.042 m; SE(3) 0.155, 0.163, 0.131 m (feed-forward on: 0.069, 0.078, 0.131 m).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rctfc.closed_loop import SineReference, run_closed_loop, septic_blend
from rctfc.control import make_controller
from rctfc.quat import from_euler
from rctfc.types import RefSample
from sim.disturbance import DisturbanceConfig
from sim.plant import InitialState
from sim.scenario import Scenario, load_scenario

BASELINES = ["pid", "se3"]


class Hold:
    """Hold the origin, heading north."""

    def __init__(self, duration_s: float) -> None:
        self.duration_s = duration_s

    def sample(self, t_s: float) -> RefSample:
        return RefSample()


class ClimbAndGo:
    """From the ground: climb 2 m (septic blend over 4 s), then 2 m north from t = 6 s to 10 s."""

    duration_s = 16.0

    def sample(self, t_s: float) -> RefSample:
        z, x = septic_blend(t_s / 4.0), septic_blend((t_s - 6.0) / 4.0)
        return RefSample(
            pos=(2.0 * x[0], 0.0, -2.0 * z[0]), vel=(0.5 * x[1], 0.0, -0.5 * z[1]),
            acc=(x[2] / 8.0, 0.0, -z[2] / 8.0),
        )


def nominal_free_air(initial: InitialState) -> Scenario:
    """The paper vehicle, true = nominal, no disturbance, no ground, from the given initial state."""
    paper = load_scenario("paper")
    return dataclasses.replace(
        paper, true=paper.nominal, uncertainty={}, disturbance=DisturbanceConfig(), initial=initial
    )


def tilt_deg(quat: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2), -1.0, 1.0)))


@pytest.mark.parametrize("name", BASELINES)
def test_holds_hover_from_a_small_offset(name: str) -> None:
    offset = (0.3, -0.2, 0.2)  # m NED: behind, left and below the set point
    sc = nominal_free_air(InitialState(pos_m=offset))
    res = run_closed_loop(sc, make_controller(name, sc.nominal, sc.control_rate_hz), Hold(12.0), t_from_s=10.0)
    assert res.crashed is None
    dist = np.linalg.norm(res.pos, axis=1)
    assert dist[0] == pytest.approx(math.dist(offset, (0.0, 0.0, 0.0)))
    assert dist.max() < 1.2 * dist[0]  # no large overshoot on the way
    assert max(res.max_m) < 0.02  # settled within 2 cm for t >= 10 s
    assert np.abs(res.vel[-1]).max() < 0.01
    assert tilt_deg(res.quat)[-1] < 0.2


@pytest.mark.parametrize("name", BASELINES)
def test_recovers_a_small_tilt(name: str) -> None:
    q0 = from_euler(math.radians(10.0), math.radians(-8.0), math.radians(5.0))
    sc = nominal_free_air(InitialState(quat=q0, omega_rad_s=(0.1, -0.05, 0.0)))
    res = run_closed_loop(sc, make_controller(name, sc.nominal, sc.control_rate_hz), Hold(15.0), t_from_s=12.0)
    assert res.crashed is None
    tilt = tilt_deg(res.quat)
    assert tilt[0] > 12.0
    assert tilt.max() < 20.0  # no flip-over, no large overshoot of the attitude
    assert tilt[res.t >= 12.0].max() < 0.3
    # the drift while levelling is brought back
    assert np.linalg.norm(res.pos, axis=1).max() < 1.5
    assert max(res.max_m) < 0.03


@pytest.mark.parametrize(
    ("name", "options", "rms_bound_m"),
    [("pid", {}, 0.1), ("se3", {}, 0.25), ("se3", {"feedforward": True}, 0.2)],
)
def test_flies_the_paper_scenario_with_bounded_error(name: str, options: dict, rms_bound_m: float) -> None:
    sc = load_scenario("paper")
    ctrl = make_controller(name, sc.nominal, sc.control_rate_hz, **options)
    res = run_closed_loop(sc, ctrl, SineReference(duration_s=20.0), 20.0, t_from_s=5.0)
    assert res.crashed is None
    assert len(res.t) == 20_000
    assert np.all(np.isfinite(res.pos)) and np.all(np.isfinite(res.rotor_cmd))
    rms, mx = res.rms_m, res.max_m
    print(f"{name} {options}: RMS {[round(x, 4) for x in rms]} m, max {[round(x, 4) for x in mx]} m")
    assert all(math.isfinite(x) for x in (*rms, *mx))
    # the sanity bound of the task (0.5 m RMS), and a tighter one that catches a regression of the tuning
    assert max(rms) < min(0.5, rms_bound_m)
    assert max(mx) < 2.0 * rms_bound_m
    assert tilt_deg(res.quat).max() < 25.0


@pytest.mark.parametrize(("name", "options"), [("pid", {}), ("se3", {}), ("se3", {"feedforward": True})])
def test_take_off_and_move_in_the_gusty_scenario(name: str, options: dict) -> None:
    """Ground start, per-parameter uncertainty, seeded gusts, 20 ms motor lag and sensor noise."""
    sc = load_scenario("gusty")
    ctrl = make_controller(name, sc.nominal, sc.control_rate_hz, **options)
    res = run_closed_loop(sc, ctrl, ClimbAndGo(), 16.0, t_from_s=0.0)
    print(f"{name} {options}: RMS {[round(x, 4) for x in res.rms_m]} m, saturated {res.saturation_fraction:.3f}")
    assert res.crashed is None
    assert res.pos[-1] == pytest.approx((2.0, 0.0, -2.0), abs=0.25)
    assert max(res.rms_m) < 0.35
    assert res.saturation_fraction < 0.2  # sensor noise does not drive the rotors into their limits
