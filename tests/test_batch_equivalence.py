"""The batched closed loop against the scalar in-process loop: every vehicle's trajectory within 1e-9 m
over 10 s (1e-7 m with the horizontal LQG's matrix products), for each controller, with saturation, motor
lag, gusts, ground contact and crashes."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rctfc.batch import CRASH_REASONS, make_batch_controller, rig_from_scenarios, run_batch
from rctfc.closed_loop import run_closed_loop
from rctfc.control import make_controller
from rctfc.control.tuning import stated_disturbance_options, stated_options, stated_sensor_options
from rctfc.study.common import PAPER_MISSION, Float32Link, load_trajectory
from rctfc.study.montecarlo import draw, perturbed_scenario
from sim.disturbance import SignalConfig
from sim.plant import GroundConfig
from sim.scenario import load_scenario
from sim.sensors import SensorNoiseConfig

DURATION_S = 10.0
TOL_M = 1e-9


def _paper_draws(n: int) -> tuple[list, list[int]]:
    base = load_scenario("paper")
    ds = [draw(i, 7) for i in range(n)]
    scs = [perturbed_scenario(base, d) for d in ds]
    # lag with a slew limit on one vehicle, lag alone on another, ideal rotors on the rest
    scs[0] = replace(scs[0], motor_tau_s=0.01, motor_slew_rad_s2=20000.0)
    scs[1] = replace(scs[1], motor_tau_s=0.015)
    return scs, [d["plant_seed"] for d in ds]


def _fly_both(scs: list, seeds: list[int], name: str, options: dict, traj) -> list[tuple]:
    nominal = scs[0].nominal
    plant = rig_from_scenarios(scs, seeds, DURATION_S, 1000)
    batch = run_batch(plant, make_batch_controller(name, nominal, 1000, len(scs), **options), traj, DURATION_S,
                      control_rate_hz=1000, physics_rate_hz=1000, record=True)
    out = []
    for i, (sc, seed) in enumerate(zip(scs, seeds, strict=True)):
        ref = run_closed_loop(sc, Float32Link(make_controller(name, nominal, 1000, **options)), traj, DURATION_S,
                              seed=seed)
        k = len(ref.t)
        diff = float(np.max(np.abs(batch.record["pos"][:k, :, i] - ref.pos)))
        out.append((i, ref, batch, diff, k))
    return out


STAGES = {  # every optional stage of the RCT controller at once (rct_config.py)
    "vel_err_filter_rad_s": 30.0, "rate_err_filter_rad_s": 60.0, "cmd_filter_rad_s": 50.0,
    "vel_err_estimator_rad_s": 20.0, "rate_err_estimator_rad_s": 40.0, "model_delay_s": 0.002,
    "model_motor_tau_s": 0.01, "thrust_estimator_rad_s": 2.0, "preset": "paper", "on_unstable": "warn",
}


@pytest.mark.parametrize("name, options", [
    ("rct", {}), ("rct", {"preset": "paper", "rct_enabled": False}), ("rct", STAGES), ("pid", {}), ("se3", {}),
])
def test_batch_matches_scalar_paper_draws(name: str, options: dict) -> None:
    traj = load_trajectory(PAPER_MISSION)
    scs, seeds = _paper_draws(2)
    saturated = 0
    for i, ref, batch, diff, k in _fly_both(scs, seeds, name, options, traj):
        assert diff < TOL_M, f"vehicle {i}: batched trajectory is {diff:.3g} m from the scalar one"
        assert k == batch.steps or batch.crash_code[i]
        np.testing.assert_allclose(batch.rms_m[i], ref.rms_m, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(batch.saturation_s[i], np.count_nonzero(ref.saturated) / 1000, atol=1e-12)
        saturated += int(np.count_nonzero(ref.saturated))
    if name in ("pid", "se3"):  # these draws drive the baselines into their rotor limits
        assert saturated > 0


def test_batch_matches_scalar_crashes_ground_gusts() -> None:
    """Ground at 1 m below the start: a vehicle too weak to hover hits it hard (crash), one is flipped
    by a torque (tilt crash), the others fly through gusts with motor lag."""
    traj = load_trajectory(PAPER_MISSION)
    gusty = load_scenario("gusty")
    base = replace(gusty, sensors=SensorNoiseConfig(), ground=GroundConfig(enabled=True, z_m=1.5))
    weak = replace(base, true=base.true.scaled(k_fw_n_s2=0.3))
    tq = base.disturbance
    flip = replace(base, disturbance=replace(
        tq, torque=(SignalConfig(type="gust", mean=40.0, std=0.05, corr_time_s=0.5), *tq.torque[1:])))
    scs = [base, weak, flip, replace(base, true=base.true.scaled(mass_kg=1.3))]
    seeds = [11, 12, 13, 14]
    results = _fly_both(scs, seeds, "rct", {"thrust_estimator_rad_s": 1.0}, traj)  # rho held on the ground
    for i, ref, batch, diff, _k in results:
        assert diff < TOL_M, f"vehicle {i}: batched trajectory is {diff:.3g} m from the scalar one"
        if ref.crashed:
            assert batch.crash_code[i] != 0
            assert batch.crash_t_s[i] == pytest.approx(ref.crash_t_s, abs=1e-9)
        else:
            assert batch.crash_code[i] == 0
    batch = results[0][2]
    assert CRASH_REASONS[int(batch.crash_code[1])] == "ground impact"
    assert CRASH_REASONS[int(batch.crash_code[2])] == "tilt"
    assert results[1][1].crashed and results[2][1].crashed and not results[0][1].crashed


@pytest.mark.parametrize("scenario", ["paper_delay", "paper_lag", "paper_noisy"])
def test_batch_matches_scalar_realism(scenario: str) -> None:
    """Transport delays, motor lag with slew limit, and the scalar sensor model (noise, bias, velocity
    estimate) per vehicle, as sim.rig.Rig applies them; the controller told the scenario's sensor and
    disturbance specs (tuning=auto: paper_noisy's filters, lowered g_p and type-2 x/y compensators, R8; the x/y
    internal model of the stated sine, R9, and paper_noisy's backoff floor, R10)."""
    traj = load_trajectory(PAPER_MISSION)
    base = load_scenario(scenario)
    ds = [draw(i, 3) for i in range(2)]
    scs = [perturbed_scenario(base, d, "step") for d in ds]
    options = {**stated_sensor_options(base.sensors), **stated_disturbance_options(base.disturbance)}
    tuned = make_controller("rct", base.nominal, 1000, **options).config
    assert (tuned.xy_phi == "type2") == (scenario == "paper_noisy")
    assert tuned.xy_internal_model_rad_s == 1.0 and tuned.xy_soft_start  # R9 from the stated sine, S3
    assert (tuned.sat_backoff_floor == 0.45) == (scenario == "paper_noisy")  # R10
    for i, ref, _batch, diff, _k in _fly_both(scs, [d["plant_seed"] for d in ds], "rct", options, traj):
        assert diff < TOL_M, f"{scenario} vehicle {i}: batched trajectory is {diff:.3g} m from the scalar one"
        assert not ref.crashed


def test_batch_matches_scalar_ground_start_hold() -> None:
    """Take-off from the ground (gusty): the ground hold (rctfc/control/ground_hold.py) per vehicle, with
    the input model's delay and lags restarting at each vehicle's own lift-off."""
    traj = load_trajectory(Path(__file__).resolve().parents[1] / "mission" / "gusty_sine.yaml")
    base = load_scenario("gusty")
    scs = [base, replace(base, true=base.true.scaled(mass_kg=1.25)),
           replace(base, true=base.true.scaled(k_fw_n_s2=1.3))]
    options = {**stated_sensor_options(base.sensors), "model_delay_s": 0.002, "model_motor_tau_s": 0.01,
               "rate_err_filter_rad_s": 60.0, "thrust_estimator_rad_s": 1.0, "vel_err_estimator_rad_s": 20.0,
               "rate_err_estimator_rad_s": 40.0, "xy_internal_model_rad_s": 1.0}  # held until each lift-off
    lift = []
    for i, ref, batch_, diff, _k in _fly_both(scs, [21, 22, 23], "rct", options, traj):
        assert diff < TOL_M, f"vehicle {i}: batched trajectory is {diff:.3g} m from the scalar one"
        lift.append(int(np.argmax(-ref.pos[:, 2] > 1e-12)))
        assert bool(batch_.crash_code[i]) == bool(ref.crashed)  # (the estimators flip one over: gusty)
    assert min(lift) > 100 and len(set(lift)) == 3  # each stood a while and lifted off at its own cycle


def test_batch_matches_scalar_horizontal_lqg() -> None:
    """xy_law=lqg, told gusty's stated sensor, gust and motor specs: the horizontal LQG per vehicle, started
    at each vehicle's own release from the ground, with its saturation blend (horizontal_lqg.py L2)."""
    traj = load_trajectory(Path(__file__).resolve().parents[1] / "mission" / "gusty_sine.yaml")
    base = load_scenario("gusty")
    scs = [base, replace(base, true=base.true.scaled(mass_kg=1.25)),
           replace(base, true=base.true.scaled(k_fw_n_s2=1.3))]
    options = {**stated_options(base.sensors, base.disturbance, base.motor_tau_s), "xy_law": "lqg",
               "lqg_gain_id_s": 0.0, "stability_uncertainty": 0.2}  # one shared design: BatchRCT's LQG
    lift, saturated = [], 0
    tol_m = 1e-7  # the estimator's matrix products round differently for (n,) and (N, n) (BLAS kernels)
    for i, ref, _batch, diff, _k in _fly_both(scs, [21, 22, 23], "rct", options, traj):
        assert diff < tol_m, f"vehicle {i}: batched trajectory is {diff:.3g} m from the scalar one"
        assert not ref.crashed
        lift.append(int(np.argmax(-ref.pos[:, 2] > 1e-12)))
        saturated += int(np.count_nonzero(ref.saturated))
    assert len(set(lift)) == 3  # each released at its own cycle
    assert saturated > 0  # the mixer clipped, so the blend (L2) moved


def test_batch_ground_hold_matches_the_scalar_one() -> None:
    """GroundHold (G1, G2) per vehicle against BatchRCT's: reports, climbs, a NaN height, a second hold."""
    from rctfc.control.ground_hold import GroundHold

    nominal = load_scenario("gusty").nominal
    batch = make_batch_controller("rct", nominal, 1000, 3)
    scalars = [GroundHold(1000.0) for _ in range(3)]
    batch.reset()
    rng = np.random.default_rng(5)
    released = 0
    for k in range(3000):
        landed = np.array([k < 2500, 100 <= k < 1200 or k >= 2000, k % 700 < 350])
        z = rng.normal(0.0, 0.01, 3) - np.array([0.0, 0.1, 0.2]) * (k > 400) * (k % 900 > 450)
        if k == 50:
            z[0] = np.nan
        batch.set_landed(landed)
        held, rel = batch._ground(z)
        for i, g in enumerate(scalars):
            g.set_landed(bool(landed[i]))
            assert g.update(float(z[i])) == held[i], (k, i)
        released += int(np.count_nonzero(rel))
    assert released >= 3  # G2 released holds (climbs of 10 and 20 cm) as well as the detector


def test_batch_matches_scalar_room_schedule() -> None:
    """The room schedule (rctfc/control/room_schedule.py, H1-H3) and the saturation backoff
    (saturation_backoff.py, B1-B2) per vehicle: two light step-onset plants of
    the paper_lag sweep (runs 7 and 32, hovering near w_min: k < 1), the nominal one (k = 1), and a light
    plant taking off from the ground (gusty: the estimate held until its own release)."""
    from rctfc.sweep import runs as sweep_runs
    from rctfc.sweep.spec import load_spec

    spec = load_spec(Path(__file__).resolve().parents[1] / "sweeps" / "mc_step_paper_lag.yaml")
    cell = sweep_runs.cells(spec)[0]
    ds = [sweep_runs.draw(spec, r) for r in (7, 32)]
    scs = [sweep_runs.scenario_for(spec, cell, d) for d in ds]
    scs.append(replace(scs[0], true=scs[0].nominal))
    traj = load_trajectory(PAPER_MISSION)
    options = {"model_motor_tau_s": 0.04}
    for i, _ref, _batch_r, diff, _k in _fly_both(scs, [d["seed"] for d in ds] + [5], "rct", options, traj):
        assert diff < TOL_M, f"vehicle {i}: batched trajectory is {diff:.3g} m from the scalar one"
    batch = make_batch_controller("rct", scs[0].nominal, 1000, 3, **options)
    run_batch(rig_from_scenarios(scs, [1, 2, 3], 2.0, 1000), batch, traj, 2.0, control_rate_hz=1000,
              physics_rate_hz=1000)
    k = batch.room.k
    assert k[0] < 0.9 and k[1] < 0.9 and k[2] == 1.0
    assert batch.backoff.s_least[1] < 0.9  # run 32 clips: the saturation backoff (B1-B2) ran in the comparison

    gusty = load_scenario("gusty")
    ground = [gusty, replace(gusty, true=gusty.true.scaled(mass_kg=0.55))]
    traj_g = load_trajectory(Path(__file__).resolve().parents[1] / "mission" / "gusty_sine.yaml")
    options_g = {**stated_options(gusty.sensors, gusty.disturbance, gusty.motor_tau_s), "xy_law": "cascade"}
    for i, ref, batch_g, diff, _k in _fly_both(ground, [31, 32], "rct", options_g, traj_g):
        assert diff < TOL_M, f"ground vehicle {i}: batched trajectory is {diff:.3g} m from the scalar one"
        assert bool(batch_g.crash_code[i]) == bool(ref.crashed)
        assert int(np.argmax(-ref.pos[:, 2] > 1e-12)) > 20  # stood on the ground (held) before lifting off


def test_batch_flies_the_identified_lqg_per_vehicle() -> None:
    """gusty's default (R6: the LQG designed for each vehicle's identified roll/pitch gains, L4-L5): the
    batch runs one scalar controller per vehicle (rctfc/batch/per_vehicle.py), trajectory for trajectory."""
    from rctfc.batch.per_vehicle import PerVehicleRCT

    traj = load_trajectory(Path(__file__).resolve().parents[1] / "mission" / "gusty_sine.yaml")
    base = load_scenario("gusty")
    scs = [base, replace(base, true=base.true.scaled(mass_kg=1.1)), replace(base, true=base.true.scaled(jx_kg_m2=0.8))]
    options = stated_options(base.sensors, base.disturbance, base.motor_tau_s)
    assert isinstance(make_batch_controller("rct", base.nominal, 1000, 3, **options), PerVehicleRCT)
    for i, ref, _batch, diff, _k in _fly_both(scs, [1, 2, 3], "rct", options, traj):
        assert diff == 0.0, f"vehicle {i}: batched trajectory is {diff:.3g} m from the scalar one"
        assert not ref.crashed
