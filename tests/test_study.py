"""Studies on the in-process closed loop: the paper's claim, a short Monte Carlo, the rate study."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from rctfc.errors import InputError
from rctfc.study.common import PAPER_MISSION, fly, load_trajectory
from rctfc.study.montecarlo import FACTOR_HI, FACTOR_LO, RAMP_S, draw, perturbed_scenario, run_monte_carlo, summarize
from rctfc.study.montecarlo import write_outputs as write_mc
from rctfc.study.ratestudy import VARIANTS, flight_verdict, run_rate_study
from rctfc.study.ratestudy import write_outputs as write_rs
from sim.scenario import UNCERTAIN_PARAMS, load_scenario

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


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


@pytest.fixture(scope="module")
def short_mc() -> dict:
    return run_monte_carlo(n=3, seed=7, controllers=("rct", "rct_off"), duration_s=6.0, processes=2)


def test_monte_carlo_structure(short_mc: dict) -> None:
    r = short_mc
    assert set(r["summary"]) == {"rct", "rct_off"}
    for key, runs in r["runs"].items():
        assert [x["run"] for x in runs] == [0, 1, 2]
        for x in runs:
            assert x["failed"] is False and x["status"] == "ok"
            assert len(x["rms_m"]) == 3 and all(v > 0.0 and math.isfinite(v) for v in x["rms_m"])
            assert x["rms_norm_m"] == pytest.approx(math.sqrt(sum(v * v for v in x["rms_m"])))
        s = r["summary"][key]
        norms = sorted(x["rms_norm_m"] for x in runs)
        assert s["runs"] == 3 and s["failures"] == 0
        assert s["rms_norm_m"]["median"] == pytest.approx(norms[1])
        assert s["rms_norm_m"]["worst"] == pytest.approx(norms[-1])
    # paired comparison: RCT on beats RCT off on every random plant
    for on, off in zip(r["runs"]["rct"], r["runs"]["rct_off"], strict=True):
        assert on["rms_norm_m"] < off["rms_norm_m"]
    assert len(r["draws"]) == 3 and r["config"]["processes"] == 2


def test_monte_carlo_is_reproducible_in_and_out_of_the_pool(short_mc: dict) -> None:
    again = run_monte_carlo(n=3, seed=7, controllers=("rct", "rct_off"), duration_s=6.0, processes=1)
    for key in ("rct", "rct_off"):
        assert [x["rms_m"] for x in again["runs"][key]] == [x["rms_m"] for x in short_mc["runs"][key]]
    assert again["draws"] == short_mc["draws"]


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


def test_failures_count_as_infinite_in_the_summary() -> None:
    ok = {"failed": False, "status": "ok", "rms_m": [0.1, 0.1, 0.1], "rms_norm_m": 0.2, "max_norm_m": 0.3,
          "att_err_rms_deg": 1.0, "saturation_s": 0.0}
    bad = {"failed": True, "status": "crashed", "reason": "tilt", "saturation_s": 1.0}
    s = summarize([ok, dict(ok, rms_norm_m=0.4), bad])
    assert s["failures"] == 1 and s["failures_by_status"] == {"crashed": 1}
    assert s["rms_norm_m"]["median"] == pytest.approx(0.4) and s["rms_norm_m"]["worst"] is None
    assert s["worst_flown_rms_norm_m"] == pytest.approx(0.4) and s["worst_run"] == 2


def test_monte_carlo_outputs(short_mc: dict, tmp_path: Path) -> None:
    paths = write_mc(short_mc, tmp_path)
    assert [p.name for p in paths] == ["montecarlo.json", "montecarlo.md", "montecarlo_hist.png"]
    data = json.loads(paths[0].read_text())
    assert data["summary"]["rct"]["runs"] == 3
    md = paths[1].read_text()
    assert "| RCT | 3 | 0 |" in md and "| RCT off | 3 | 0 |" in md
    assert paths[2].read_bytes()[:8] == PNG_SIGNATURE


def test_bad_study_input() -> None:
    with pytest.raises(InputError, match="unknown"):
        run_monte_carlo(n=1, controllers=("nope",), duration_s=6.0, processes=1)
    with pytest.raises(InputError, match="duration"):
        run_monte_carlo(n=1, controllers=("rct",), duration_s=2.0, processes=1)
    with pytest.raises(InputError, match="divide"):
        run_rate_study(rates=(300,), duration_s=6.0, processes=1)


def test_rate_study_at_250_hz(tmp_path: Path) -> None:
    """At 250 Hz the paper's g_tau = 500 fails the controller's discrete stability check for the eq 16 form
    (g T = 2 > 1.37, docs/DESIGN.md#d9-rate-and-delay); the g_tau it recommends passes it and flies the paper
    scenario far better
    than RCT off. (What the paper's gains do in the nonlinear loop is the study's finding, not asserted.)"""
    r = run_rate_study(rates=(250,), duration_s=6.0, processes=2)
    rows = {row["variant"]: row for row in r["rows"]}
    assert set(rows) == {v[0] for v in VARIANTS}
    off = rows["RCT off"]
    assert not off["failed"] and not off["rct"]
    shipped = rows["defaults"]
    assert shipped["predicted_stable"] and not shipped["failed"] and shipped["rms_norm_m"] < off["rms_norm_m"] / 5.0
    for filters in ("paper preset", "eq 16"):
        paper, rec = rows[f"{filters}, paper g_tau"], rows[f"{filters}, recommended g_tau"]
        assert paper["g_tau"] == [500.0, 500.0, 100.0]
        assert rec["predicted_stable"] and not rec["failed"], rec["reason"]
        assert rec["rms_norm_m"] < off["rms_norm_m"] / 5.0
        if not paper["predicted_stable"]:
            assert rec["g_tau"][0] < 500.0 and rec["g_tau"][1] < 500.0
    eq16 = rows["eq 16, paper g_tau"]
    assert not eq16["predicted_stable"] and any("g_tau[x]" in s for s in eq16["predicted_issues"])
    assert rows["eq 16, recommended g_tau"]["options"]["rct_form"] == "error"
    paths = write_rs(r, tmp_path)
    md = paths[1].read_text()
    assert "| 250 | eq 16, paper g_tau | 500, 500, 100 | unstable |" in md
    assert paths[2].read_bytes()[:8] == PNG_SIGNATURE


def test_verdict_flags_chatter() -> None:
    ok = {"failed": False, "cmd_step_rms": 0.0002, "saturation_s": 0.0, "flown_s": 30.0}
    assert flight_verdict(ok) == "ok"
    assert flight_verdict(dict(ok, cmd_step_rms=0.3, saturation_s=1.0)) == "chatter"
    assert flight_verdict(dict(ok, cmd_step_rms=0.3, saturation_s=20.0)) == "chatter, saturated"
    assert flight_verdict({"failed": True, "status": "crashed"}) == "crashed"
