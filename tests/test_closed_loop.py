"""In-process closed loop on the real plant (sim.plant) and the paper scenario (sim/scenarios/paper.yaml)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rctfc.closed_loop import SineReference, run_closed_loop, septic_blend
from rctfc.control import make_controller
from rctfc.control.rct_config import PAPER_EQ16_OPTIONS
from rctfc.control.tuning import stated_sensor_options
from rctfc.errors import InputError
from rctfc.quat import from_euler
from rctfc.types import ControlOutput, RefSample, VehicleState
from sim.plant import InitialState
from sim.scenario import load_scenario


@pytest.fixture(scope="module")
def paper():
    return load_scenario("paper")


def test_sine_reference_starts_at_rest_and_is_consistent():
    ref = SineReference()
    s0 = ref.sample(0.0)
    for v in (s0.pos, s0.vel, s0.acc, s0.jerk):
        assert v == (0.0, 0.0, 0.0)
    h = 1e-5
    for t in (0.7, 2.0, 3.9, 4.5, 12.0):
        a, b, c = ref.sample(t - h), ref.sample(t), ref.sample(t + h)
        for lo, mid, hi in (("pos", "vel", "pos"), ("vel", "acc", "vel"), ("acc", "jerk", "acc"),
                            ("jerk", "snap", "jerk")):
            fd = [(x - y) / (2 * h) for x, y in zip(getattr(c, lo), getattr(a, hi), strict=True)]
            assert getattr(b, mid) == pytest.approx(fd, abs=1e-5)
    assert ref.sample(10.0).pos == pytest.approx((math.sin(10.0),) * 3)  # the ramp is over
    assert septic_blend(0.5)[0] == pytest.approx(0.5)


class Scripted:
    """A test controller: records the states it is given and plays a fixed command sequence."""

    def __init__(self, cmds):
        self.cmds, self.seen, self.k = cmds, [], 0

    def reset(self):
        self.seen, self.k = [], 0

    def update(self, state: VehicleState, ref: RefSample) -> ControlOutput:
        self.seen.append(state.t_s)
        c = self.cmds[self.k % len(self.cmds)]
        self.k += 1
        return ControlOutput(c)


def test_exchange_semantics_match_a_hand_written_lockstep_loop(paper):
    h = paper.nominal.hover_w_rad_s**2 / paper.nominal.w2_max
    cmds = [(h * 1.02, h * 0.99, h * 1.0, h * 1.01), (h * 0.98, h * 1.0, h * 1.03, h * 0.99)]
    ctl = Scripted(cmds)
    res = run_closed_loop(paper, ctl, SineReference(), 0.2, control_rate_hz=250, physics_rate_hz=1000)
    assert len(res.t) == 50 and ctl.seen == pytest.approx([k / 250 for k in range(50)], abs=1e-9)
    plant = paper.make_plant()
    for k in range(50):
        assert res.pos[k] == pytest.approx(plant.pos, abs=1e-12)  # state at t_k, before command k
        plant.command_rotors(cmds[k % 2])  # command k is held over [t_k, t_k+1)
        for _ in range(4):
            plant.step(1e-3)
    assert res.rotor_cmd[1] == pytest.approx(cmds[1])


def test_bad_rates_are_rejected(paper):
    c = make_controller("rct", paper.nominal, 1000.0)
    with pytest.raises(InputError, match="multiple"):
        run_closed_loop(paper, c, SineReference(), 1.0, control_rate_hz=300, physics_rate_hz=1000)
    with pytest.raises(InputError, match="duration"):
        run_closed_loop(paper, c, SineReference(), -1.0)


@pytest.fixture(scope="module")
def paper_runs(paper):
    out = {}
    # the literal reading's 0.2 rad/s attitude pole needs w_b^r to follow all of q^r: ref_rate filtered
    literal = {"gain_reading": "literal", "ref_rate": "filtered"}
    for label, opts in (("on", {}), ("off", {"rct_enabled": False}), ("swapped_filtered", {"ref_rate": "filtered"}),
                        ("literal", literal), ("literal_off", dict(literal, rct_enabled=False)),
                        ("literal_eq16", dict(PAPER_EQ16_OPTIONS, gain_reading="literal"))):
        c = make_controller("rct", paper.nominal, paper.control_rate_hz, preset="paper", **opts)
        out[label] = run_closed_loop(paper, c, SineReference(), 30.0, t_from_s=5.0)
    c = make_controller("rct", paper.nominal, paper.control_rate_hz)
    out["default"] = run_closed_loop(paper, c, SineReference(), 30.0, t_from_s=5.0)
    return out


def test_default_tracks_the_paper_scenario_within_a_centimetre(paper_runs):
    """Issue 12 target: 3D RMS <= 0.010 m, no saturation. Measured 0.0041 m (2.7 / 2.9 / 1.0 mm) with the
    specific-thrust estimate, 0.0088 m without it: <= 0.006 m pins the estimate's share."""
    r = paper_runs["default"]
    assert r.crashed is None and math.sqrt(sum(x * x for x in r.rms_m)) <= 0.006, r.rms_m
    assert r.saturation_fraction == 0.0


def test_paper_scenario_rct_on_tracks_within_a_few_cm(paper_runs):
    r = paper_runs["on"]
    assert r.crashed is None and len(r.t) == 30000
    assert all(x < 0.05 for x in r.rms_m), r.rms_m  # measured: about 3.4, 3.4, 0.2 cm
    assert all(x < 0.08 for x in r.max_m), r.max_m
    assert all(x < 0.03 for x in paper_runs["swapped_filtered"].rms_m)  # measured: about 2.2, 2.2, 0.2 cm
    assert r.saturation_fraction < 0.01


def test_paper_scenario_rct_off_is_clearly_worse(paper_runs):
    on, off = paper_runs["on"], paper_runs["off"]
    assert off.crashed is None
    for axis in range(3):
        assert off.rms_m[axis] > 10 * on.rms_m[axis], (off.rms_m, on.rms_m)
    assert min(off.rms_m[:2]) > 0.2  # the 1.4x mass and the disturbances, uncompensated


def test_both_gain_readings_fly(paper_runs):
    for label in ("literal", "literal_eq16"):
        lit = paper_runs[label]
        assert lit.crashed is None
        assert all(x < 0.1 for x in lit.rms_m), (label, lit.rms_m)  # measured: about 4.7 and 3.0 cm on x, y
    assert paper_runs["literal_off"].rms_m[0] > 5 * paper_runs["literal"].rms_m[0]


class Step:
    duration_s = 15.0

    def sample(self, t_s: float) -> RefSample:
        return RefSample(pos=(1.0 if t_s >= 1.0 else 0.0, 0.0, 0.0))


def test_defaults_recover_from_a_step_and_an_initial_tilt_where_the_eq16_variant_limit_cycles(paper):
    tilted = dataclasses.replace(paper, initial=InitialState(quat=from_euler(math.radians(10), math.radians(5), 0)))
    hold = SineReference(amplitude_m=(0.0, 0.0, 0.0), duration_s=15.0)
    for scen, traj in ((paper, Step()), (tilted, hold)):
        ok = run_closed_loop(scen, make_controller("rct", paper.nominal, 1000.0, preset="paper"), traj, 15.0,
                             t_from_s=10.0)
        assert ok.crashed is None and max(ok.max_m) < 0.05, ok.max_m
        eq16 = make_controller("rct", paper.nominal, 1000.0, **PAPER_EQ16_OPTIONS)
        bad = run_closed_loop(scen, eq16, traj, 15.0, t_from_s=10.0)
        assert bad.crashed is not None or max(bad.max_m) > 0.5  # sustained limit cycle


def test_stability_check_prediction_holds_in_the_nonlinear_loop(paper):
    """Roll/pitch input gain 2x nominal (J halved): the check refuses 250 Hz and accepts 1 kHz; forced
    to 250 Hz the real loop buzzes against the rotor limits, at 1 kHz it does not."""
    scen = paper.with_uncertainty(jx_kg_m2=0.5, jy_kg_m2=0.5)
    with pytest.raises(InputError):
        make_controller("rct", paper.nominal, 250.0, preset="paper")
    with pytest.warns(RuntimeWarning):
        c250 = make_controller("rct", paper.nominal, 250.0, on_unstable="warn", preset="paper")
    r250 = run_closed_loop(scen, c250, SineReference(), 8.0, control_rate_hz=250, physics_rate_hz=1000)
    r1k = run_closed_loop(scen, make_controller("rct", paper.nominal, 1000.0, preset="paper"), SineReference(), 8.0)
    late = r250.t >= 3.0
    assert np.mean(r250.saturated[late]) > 0.2
    assert np.mean(r1k.saturated[r1k.t >= 3.0]) == 0.0
    assert np.std(np.diff(r250.rotor_cmd[late, 1])) > 20 * np.std(np.diff(r1k.rotor_cmd[r1k.t >= 3.0, 1]))


def test_physics_substeps(paper):
    c = make_controller("rct", paper.nominal, 1000.0)
    a = run_closed_loop(paper, c, SineReference(), 8.0, physics_rate_hz=1000)
    b = run_closed_loop(paper, c, SineReference(), 8.0, physics_rate_hz=4000)
    assert len(a.t) == len(b.t) == 8000
    assert np.max(np.abs(a.pos - b.pos)) < 1e-3  # RK4 at 1 kHz is already converged


class Takeoff:
    """Climb 2 m (septic blend over 4 s), then move 2 m north from t = 6 s to 10 s."""

    duration_s = 16.0

    def sample(self, t_s: float) -> RefSample:
        z, x = septic_blend(t_s / 4.0), septic_blend((t_s - 6.0) / 4.0)
        return RefSample(
            pos=(2 * x[0], 0.0, -2 * z[0]), vel=(2 * x[1] / 4, 0.0, -2 * z[1] / 4),
            acc=(2 * x[2] / 16, 0.0, -2 * z[2] / 16), jerk=(2 * x[3] / 64, 0.0, -2 * z[3] / 64),
            snap=(2 * x[4] / 256, 0.0, -2 * z[4] / 256),
        )


def test_defaults_fly_the_gusty_scenario_from_the_ground():
    """Gusts, per-parameter uncertainty, 20 ms motor lag and sensor noise, taking off from the ground. The
    default as every flight path builds it: told the scenario's sensor specs (tuning=auto, its R1 filters).
    Without them the loop is on the edge in this noise: over seeds 0-10 and the shipped one it crashed 2 of
    12 before the ground hold and 3 of 12 with it; told them, 1 of 12 either way with the same RMS."""
    sc = load_scenario("gusty")
    told = stated_sensor_options(sc.sensors)
    on = run_closed_loop(sc, make_controller("rct", sc.nominal, sc.control_rate_hz, **told), Takeoff(), 16.0,
                         t_from_s=0.0)
    off = run_closed_loop(sc, make_controller("rct", sc.nominal, sc.control_rate_hz, rct_enabled=False, **told),
                          Takeoff(), 16.0, t_from_s=0.0)
    assert on.crashed is None and off.crashed is None
    assert max(on.rms_m) < 0.1  # measured: 3.8, 3.7, 0.5 cm
    assert on.pos[-1] == pytest.approx((2.0, 0.0, -2.0), abs=0.15)
    assert off.rms_m[0] > 3 * on.rms_m[0]  # measured 0.140 / 0.038 m (the R1 filters cost the RCT some gust rejection)


def test_r5_keeps_the_gusty_cascade_from_the_oscillation_that_crashed_seed_0():
    """tuning=auto R5 (tuning.py): R1's filters took the x/y loop's phase margin to 21 deg, and over gusty's
    gust and noise seeds 0-19 the default lost 5 (seed 0 at t = 7.3 s: a 1.5 s roll / y oscillation grown
    through the saturated roll pair). With R5's x/y k_p (margin 28 deg) it loses none; seed 0 over 12 s."""
    from rctfc.study.common import ROOT, fly, load_trajectory

    sc, traj = load_scenario("gusty"), load_trajectory(ROOT / "mission" / "gusty_sine.yaml")
    r = fly(sc, "rct", {}, traj, 12.0, seed=0)
    assert not r["failed"], r["reason"]
    # measured 0.052 m, 6.8 % saturated over t = 5-12 s (0.049 m, 3.0 % over the mission's 30 s); the R1-only
    # tuning (tuning=fixed, vel_err_filter_rad_s = cmd_filter_rad_s = 30, thrust_estimator_rad_s = 0) crashes
    assert r["rms_norm_m"] < 0.08 and r["saturated_pct"] < 10.0, (r["rms_norm_m"], r["saturated_pct"])


# scenario -> (max saturated %, max 3D RMS m) over 16 s; issue 12's targets except gusty, whose 0.03 m the
# default misses (0.052 m; with exact sensing 0.021 m: its velocity noise is the bound, docs/rct_controller.md
# "Targets" and "Round 7")
STRESS_BOUNDS = {"paper_delay": (1.0, 0.03), "paper_lag": (1.0, 0.03), "paper_mocap": (1.0, 0.03),
                 "paper_noisy": (1.0, 0.06), "gusty": (2.0, 0.06)}


@pytest.mark.parametrize("name", list(STRESS_BOUNDS))
def test_default_is_accurate_and_quiet_on_a_short_stress_run(name):
    """Issue 12 targets on 16 s of the stress scenarios (in-process, float32 state as over MAVLink, the
    scenario's stated sensor specs given to tuning=auto): saturated cycles, 3D RMS over t >= 5 s as
    STRESS_BOUNDS, chatter <= 2x RCT off (measured over 16 s: paper_noisy 0.033 m, 0 % saturated, 1.0x;
    gusty 0.052 m, 0.9 %, 0.95x; before tuning=auto 69 % and 24 % saturated; paper_lag's ratio of two
    smooth signals, 1e-4 vs 5e-5, is 1.7x over 16 s and 2.1x over 12 s). The paper preset, for contrast,
    saturates in paper_delay (a limit cycle held by the rotor limits)."""
    from rctfc.study.common import PAPER_MISSION, ROOT, fly, load_trajectory

    mission = ROOT / "mission" / "gusty_sine.yaml" if name == "gusty" else PAPER_MISSION
    sc, traj = load_scenario(name), load_trajectory(mission)
    on = fly(sc, "rct", {}, traj, 16.0)
    off = fly(sc, "rct", {"rct_enabled": False}, traj, 16.0)
    max_sat, max_rms = STRESS_BOUNDS[name]
    assert not on["failed"], on["reason"]
    assert on["saturated_pct"] <= max_sat and on["rms_norm_m"] <= max_rms, (on["saturated_pct"], on["rms_norm_m"])
    assert on["cmd_step_rms"] <= 2.0 * off["cmd_step_rms"]
    if name == "paper_delay":
        paper = fly(sc, "rct", {"preset": "paper", "on_unstable": "warn"}, traj, 12.0)
        assert paper["saturated_pct"] > 30.0
