"""The ground hold (rctfc/control/ground_hold.py, G1-G2): on the ground the attitude and x/y compensators
hold v = 0 instead of integrating the torque and force the ground takes; lift-off releases them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rctfc.closed_loop import run_closed_loop
from rctfc.control import make_controller
from rctfc.control.ground_hold import LIFTOFF_M, GroundHold
from rctfc.study.common import Float32Link, load_trajectory
from sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
GUSTY_MISSION = ROOT / "mission" / "gusty_sine.yaml"


def _climb(g: GroundHold, z0: float, dz: float, n: int = 1000) -> int:
    """Cycles until g releases while the height moves from z0 by dz (NED) and stays; -1 if never."""
    for k in range(n):
        if not g.update(z0 + dz):
            return k
    return -1


def test_hold_starts_on_a_landed_report_and_ends_at_the_climb():
    g = GroundHold(1000.0)
    assert not g.update(0.0)  # nothing reported: air
    g.set_landed(True)
    assert all(g.update(0.0) for _ in range(100))  # (G1)
    assert 50 < _climb(g, 0.0, -2.0 * LIFTOFF_M) < 100  # (G2): the height low-passed at 10 rad/s, 69 ms
    g.set_landed(True)  # a slow detector still says landed: no new hold
    assert not g.update(-2.0 * LIFTOFF_M)
    g.set_landed(False)
    g.set_landed(True)  # landed again after in air: a new hold, from the new height
    assert all(g.update(-3.0) for _ in range(100))
    assert _climb(g, -3.0, -0.9 * LIFTOFF_M) == -1  # less than LIFTOFF_M above the ground: still held
    g.set_landed(False)  # (G2): the detector
    assert not g.update(-3.0)


def test_position_noise_on_the_ground_does_not_release_it():
    """gusty's 1 cm per sample: two samples 5 cm apart are common, the filtered height stays put."""
    g = GroundHold(1000.0)
    g.set_landed(True)
    rng = np.random.default_rng(3)
    z = rng.normal(0.0, 0.01, 20000)
    assert np.ptp(z) > LIFTOFF_M
    assert all(g.update(float(x)) for x in z)


def test_reset_keeps_the_last_report():
    g = GroundHold(1000.0)
    g.set_landed(True)
    assert all(g.update(0.0) for _ in range(200))
    assert _climb(g, 0.0, -1.0) > 0
    assert not g.held
    g.reset()  # a controller reset at the mission start on the ground
    assert g.update(-1.0)


class _NoLandDetector:
    """The controller without its set_landed (the closed loop then tells it nothing)."""

    def __init__(self, controller) -> None:
        self.controller = controller

    def reset(self) -> None:
        self.controller.reset()

    def update(self, state, ref):
        return self.controller.update(state, ref)


def _takeoff(told: bool):
    sc = load_scenario("gusty")
    ctrl = make_controller("rct", sc.nominal, 1000)
    link = Float32Link(ctrl) if told else _NoLandDetector(Float32Link(ctrl))
    res = run_closed_loop(sc, link, load_trajectory(GUSTY_MISSION), 1.5, extra_keys=("v_a_x", "v_a_y", "v_p_x"))
    return ctrl, res


def test_on_the_ground_the_compensators_hold_and_the_rotors_stay_even():
    ctrl, res = _takeoff(True)
    _, free = _takeoff(False)
    c, c_free = res.rotor_cmd, free.rotor_cmd
    ground = -res.pos[:, 2] <= 1e-12  # still standing (the plant rests at z = 0)
    assert np.count_nonzero(ground) > 300  # the gusty take-off stands 0.54 s first
    for key in ("v_a_x", "v_a_y", "v_p_x"):
        assert np.all(res.extra[key][ground] == 0.0), key
    # mean differential of the roll and pitch rotor pairs while standing: the noise averages out, a wound-up
    # compensator does not (measured: roll 0.002 with the hold, 0.41 without)
    bias = np.abs(np.mean(c[ground][:, [1, 0]] - c[ground][:, [3, 2]], axis=0))
    free_ground = -free.pos[:, 2] <= 1e-12
    bias_free = np.abs(np.mean(c_free[free_ground][:, [1, 0]] - c_free[free_ground][:, [3, 2]], axis=0))
    assert np.max(bias) < 0.05 and np.max(bias_free) > 0.3, (bias, bias_free)
    assert not ctrl.ground.held and not res.crashed  # released after the lift-off
    assert np.any(res.extra["v_a_x"][~ground] != 0.0)  # and compensating in the air


def test_an_air_start_is_never_held():
    sc = load_scenario("paper")
    ctrl = make_controller("rct", sc.nominal, 1000)
    traj = load_trajectory(ROOT / "mission" / "paper_sine.yaml")
    res = run_closed_loop(sc, Float32Link(ctrl), traj, 0.2, extra_keys=("v_a_x",))
    assert np.count_nonzero(res.extra["v_a_x"]) > 150 and not ctrl.ground.held
