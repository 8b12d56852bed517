"""RCTConfig.xy_phi='type2' (rct_filter.py, tuning.py R8) on a short stress run: a weak plant of the shipped
paper_noisy step-onset Monte Carlo tracks closer than with the paper's Phi at the same slowed g_p."""

from __future__ import annotations

from pathlib import Path

from rctfc.control import make_controller
from rctfc.control.tuning import stated_options
from rctfc.study.common import fly
from rctfc.sweep import runs
from rctfc.sweep.spec import load_spec

SPEC = Path(__file__).resolve().parents[1] / "sweeps" / "mc_step_paper_noisy.yaml"
RUN = 7  # mass x0.70, J x1.22 / x1.24: paper's Phi 0.078 m, type 2 0.048 m (30 s, in-process)


def test_type2_x_y_compensators_track_a_weak_noisy_plant_closer() -> None:
    spec = load_spec(SPEC)
    cell = runs.cells(spec)[0]
    d = runs.draw(spec, RUN)
    sc = runs.scenario_for(spec, cell, d)
    traj = runs.trajectory(cell["mission"]).trajectory
    auto = make_controller("rct", sc.nominal, 1000, **stated_options(sc.sensors, sc.disturbance)).auto_tuned
    assert auto["xy_phi"] == "type2"  # R8 picks it here
    paper = {**{k: v for k, v in auto.items() if k != "xy_phi"}, "tuning": "fixed"}  # R1-R7 as auto, Phi as printed
    t_from = runs.metrics_from(spec, cell["mission"])
    with_type2 = fly(sc, "rct", {}, traj, spec.duration_s, t_from_s=t_from, seed=d["seed"])
    with_paper = fly(sc, "rct", paper, traj, spec.duration_s, t_from_s=t_from, seed=d["seed"])
    assert not with_type2["failed"] and not with_paper["failed"]
    assert with_type2["rms_norm_m"] < 0.8 * with_paper["rms_norm_m"], (with_type2["rms_norm_m"],
                                                                       with_paper["rms_norm_m"])
    assert with_type2["rms_norm_m"] < 0.06
    # reported beside the RMS; the weak plant clips now and then (R10's higher backoff floor: 5.04 %)
    assert with_type2["saturated_pct"] < 7.0
