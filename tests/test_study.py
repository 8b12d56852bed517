"""Studies: the paper's claim on the in-process loop, the reference draws, and the rate study as a sweep
(sweeps/ratestudy.yaml through rctfc sweep, at 250 Hz)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml

from rctfc.study.common import PAPER_MISSION, fly, load_trajectory
from rctfc.study.montecarlo import FACTOR_HI, FACTOR_LO, RAMP_S, draw, perturbed_scenario
from rctfc.study.ratestudy import EQ16, PAPER, flight_verdict, recommended_g_tau, stability_issues
from rctfc.sweep import report
from rctfc.sweep.engine import run_sweep
from rctfc.sweep.spec import parse_spec
from sim.scenario import UNCERTAIN_PARAMS, load_scenario

ROOT = Path(__file__).resolve().parents[1]



def test_paper_claim_rct_on_beats_rct_off_by_a_wide_margin() -> None:
    """Paper section 4: with 40% larger parameters and the sine disturbances, the RCT's additive inputs
    improve tracking 'especially in the longitudinal and latitudinal position channel'. Measured here on
    8 s (metrics from 5 s) with the controller of the day: 18x-39x in x and y, 75x-85x in z; asserted with
    a wide margin (> 5x on every axis)."""
    sc = load_scenario("paper")
    traj = load_trajectory(PAPER_MISSION)
    on = fly(sc, "rct", {}, traj, 8.0)
    off = fly(sc, "rct", {"rct_enabled": False}, traj, 8.0)
    assert not on["failed"] and not off["failed"], (on["reason"], off["reason"])
    for i in (0, 1, 2):
        assert off["rms_m"][i] / on["rms_m"][i] > 5.0, (on["rms_m"], off["rms_m"])
    assert on["max_norm_m"] < 0.1  # centimetre tracking of a 1 m, 1 rad/s sine with RCT on


def test_float32_link_rounds_as_mavlink_does() -> None:
    from pymavlink.dialects.v20 import common as mavlink

    from rctfc.study.common import Float32Link
    from rctfc.types import ControlOutput, RefSample, VehicleState

    seen: list[VehicleState] = []

    class Recorder:
        def reset(self) -> None: ...

        def update(self, state: VehicleState, ref: RefSample) -> ControlOutput:
            seen.append(state)
            return ControlOutput((0.0, 0.0, 0.0, 0.0))

    state = VehicleState(1.234, (0.1234567891, -1.000000123, 2.5e-9), (0.3, -0.7, 1e-12),
                         (0.99999, 0.00123456789, -0.0031, 0.004), (0.123456789, 0.0, -2.0))
    Float32Link(Recorder()).update(state, RefSample())
    mav = mavlink.MAVLink(None)
    lp_msg = mavlink.MAVLink_local_position_ned_message(1234, *state.pos_ned_m, *state.vel_ned_m_s)
    lp = mav.parse_char(lp_msg.pack(mav))
    aq = mav.parse_char(mavlink.MAVLink_attitude_quaternion_message(1234, *state.quat, *state.omega_frd_rad_s,
                                                                    [0.0] * 4).pack(mav))
    got = seen[0]
    assert got.pos_ned_m == (lp.x, lp.y, lp.z) and got.vel_ned_m_s == (lp.vx, lp.vy, lp.vz)
    assert got.quat == (aq.q1, aq.q2, aq.q3, aq.q4)
    assert got.omega_frd_rad_s == (aq.rollspeed, aq.pitchspeed, aq.yawspeed)
    assert got.pos_ned_m != state.pos_ned_m  # really rounded


def test_draws_are_independent_seeded_and_in_range() -> None:
    draws = [draw(i, 0) for i in range(20)]
    assert draw(3, 0) == draws[3] and draw(3, 1) != draws[3]
    for d in draws:
        assert set(d["factors"]) == set(UNCERTAIN_PARAMS)
        assert all(FACTOR_LO <= f <= FACTOR_HI for f in d["factors"].values())
        assert len(d["phases_rad"]) == 6 and all(0.0 <= p < 2.0 * math.pi for p in d["phases_rad"].values())
    masses = [d["factors"]["mass_kg"] for d in draws]
    inertias = [d["factors"]["jx_kg_m2"] for d in draws]
    assert len(set(masses)) == 20 and masses != inertias  # each parameter drawn on its own
    assert min(masses) < 0.8 and max(masses) > 1.2  # the draws cover the +-40% range


def test_perturbed_scenario_scales_the_true_plant_and_shifts_phases() -> None:
    base = load_scenario("paper")
    d = draw(5, 0)
    sc = perturbed_scenario(base, d)
    assert sc.nominal == base.nominal
    assert sc.true.mass_kg == pytest.approx(base.nominal.mass_kg * d["factors"]["mass_kg"])
    assert sc.true.k_fw_n_s2 == pytest.approx(base.nominal.k_fw_n_s2 * d["factors"]["k_fw_n_s2"])
    assert sc.disturbance.ramp_s == RAMP_S
    assert sc.disturbance.force[2].phase_rad == pytest.approx(d["phases_rad"]["force_z"])
    assert sc.disturbance.torque[0].amplitude == base.disturbance.torque[0].amplitude
    # ramped in: the force is 0 at t = 0 although sin(phase) is not
    dist = sc.make_plant().disturbance
    assert dist.force(0.0) == (0.0, 0.0, 0.0) and dist.torque(0.0) == (0.0, 0.0, 0.0)
    ph = d["phases_rad"]["force_z"]
    assert dist.force(RAMP_S + 1.0)[2] == pytest.approx(math.sin(RAMP_S + 1.0 + ph))  # amplitude 1 N in z


def test_rate_study_sweep_at_250_hz(tmp_path: Path) -> None:
    """sweeps/ratestudy.yaml at 250 Hz, 6 s: the paper's g_tau = 500 fails the controller's discrete
    stability check for the eq 16 form (g T = 2 > 1.37, docs/DESIGN.md#d9-rate-and-delay); the g_tau it
    recommends passes it and flies the paper scenario far better than RCT off, as do the defaults. (What
    the paper's gains do in the nonlinear loop is the study's finding, not asserted.)"""
    spec_path = ROOT / "sweeps" / "ratestudy.yaml"
    doc = yaml.safe_load(spec_path.read_text())
    doc["control_rate_hz"] = [250]
    text = yaml.safe_dump(doc, sort_keys=False)
    spec = parse_spec(text, "ratestudy.yaml", spec_path.parent).with_overrides(duration_s=6.0)
    run_sweep(spec, tmp_path / "rs", text, workers=2)
    rows = {r["controller"]: r for r in report.read_csv(tmp_path / "rs" / "runs.csv")}
    assert set(rows) == {c["label"] for c in doc["controllers"]}
    assert all(int(r["rate_hz"]) == 250 for r in rows.values())
    off = rows["RCT off"]
    assert off["status"] == "ok", off["reason"]
    for label in ("defaults", "paper preset recommended g_tau", "eq 16 recommended g_tau"):
        assert rows[label]["status"] == "ok", (label, rows[label]["reason"])
        assert float(rows[label]["rms_norm_m"]) < float(off["rms_norm_m"]) / 5.0, label
    nominal = load_scenario("paper").nominal
    eq16 = stability_issues(nominal, 250, **EQ16, g_tau=(500.0, 500.0, 100.0))
    assert any(i.channel == "g_tau[x]" for i in eq16)
    assert not stability_issues(nominal, 250)  # the defaults: predicted stable
    for base in (PAPER, EQ16):
        rec = recommended_g_tau(nominal, 250, (500.0, 500.0, 100.0), **base)
        assert not stability_issues(nominal, 250, **base, g_tau=rec)
    summary = json.loads((tmp_path / "rs" / "summary.json").read_text())
    assert len(summary["cells"]) == 6
    assert (tmp_path / "rs" / "summary.md").read_text().count("|") > 20


def test_verdict_flags_chatter() -> None:
    ok = {"failed": False, "cmd_step_rms": 0.0002, "saturation_s": 0.0, "flown_s": 30.0}
    assert flight_verdict(ok) == "ok"
    assert flight_verdict(dict(ok, cmd_step_rms=0.3, saturation_s=1.0)) == "chatter"
    assert flight_verdict(dict(ok, cmd_step_rms=0.3, saturation_s=20.0)) == "chatter, saturated"
    assert flight_verdict({"failed": True, "status": "crashed"}) == "crashed"
