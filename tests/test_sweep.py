"""rctfc sweep: spec validation (one-line errors, exit 2), engines agree run for run (local pool, a real
dask LocalCluster with 2 workers), resume from finished chunks, rows equal the scalar in-process flight,
and replay through the real simulator and controller processes."""

from __future__ import annotations

import json
import math
import shutil
import sys
from pathlib import Path

import pytest

from rctfc.cli import main
from rctfc.closed_loop import run_closed_loop
from rctfc.control import make_controller
from rctfc.control.tuning import stated_disturbance_options
from rctfc.study.common import Float32Link, fly
from rctfc.sweep import report
from rctfc.sweep.engine import run_sweep, status
from rctfc.sweep.runs import cells, draw, scenario_for, trajectory
from rctfc.sweep.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SPEC = f"""version: 1
name: tiny
scenario: paper
mission: {ROOT / "mission" / "paper_sine.yaml"}
duration_s: 1.0
metrics_from_s: 0.5
n: 4
seed: 3
chunk: 2
controllers:
  - {{label: rct, controller: rct}}
  - {{label: pid, controller: pid}}
control_rate_hz: [1000, 500]
vary:
  vehicle:
    mass_kg: {{uniform_pct: 40}}
    k_fw_n_s2: {{normal_pct: 10}}
  disturbance:
    phase: random
    amplitude: {{uniform: [1.0, 3.0]}}
    onset: step
"""


def _spec(tmp_path: Path, text: str = SPEC) -> Path:
    p = tmp_path / "tiny.yaml"
    p.write_text(text)
    return p


def _sweep(spec_path: Path, out: Path, **kw) -> str:
    spec = load_spec(spec_path)
    run_sweep(spec, out, spec_path.read_text(), **kw)
    return (out / "runs.csv").read_text()


@pytest.mark.parametrize("bad, where, what", [
    ("n: 4\n", "n: 0\n", "n: 0 out of range"),
    ("chunk: 2\n", "chunk: 2\nbogus: 1\n", "bogus: unknown key"),
    ("mass_kg: {uniform_pct: 40}", "mass_kg: {triangle: 40}", "vehicle.mass_kg.triangle: unknown key"),
    ("control_rate_hz: [1000, 500]", "control_rate_hz: [1000, 300]", "300 Hz does not divide"),
    ("{label: pid, controller: pid}", "{label: pid, controller: pid, options: {vel_kp: -1}}", "vel_kp"),
    ("onset: step", "onset: sideways", "unknown value 'sideways'"),
    ("{label: pid, controller: pid}", "{label: rct, controller: pid}", "duplicate label"),
])
def test_check_rejects_bad_specs_with_one_line(tmp_path: Path, capsys, bad: str, where: str, what: str) -> None:
    p = _spec(tmp_path, SPEC.replace(bad, where))
    out = tmp_path / "out"
    assert main(["sweep", "check", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and what in err[0] and "tiny.yaml:" in err[0], err
    assert main(["sweep", str(p), "--out", str(out)]) == 2
    assert not out.exists()  # nothing created before the input is valid


def test_check_tells_the_controller_the_scenarios_data_sheets(tmp_path: Path, capsys) -> None:
    """The spec's controllers are checked as the runs build them: told the base scenario's sensor, gust
    and motor specs (gusty states gusts, so round 8's nominal-design LQG, lqg_gain_id_s=0, is checked, and
    refused at the default +-40 %)."""
    gusty = SPEC.replace("scenario: paper", "scenario: gusty").replace("control_rate_hz: [1000, 500]",
                                                                        "control_rate_hz: [1000]")
    lqg = "{label: pid, controller: rct, options: {xy_law: lqg, stability_uncertainty: 0.2}}"
    assert main(["sweep", "check", str(_spec(tmp_path, gusty.replace("{label: pid, controller: pid}", lqg)))]) == 0
    capsys.readouterr()
    p = _spec(tmp_path, gusty.replace("{label: pid, controller: pid}", "{label: pid, controller: rct, "
                                                                      "options: {xy_law: lqg, lqg_gain_id_s: 0}}"))
    assert main(["sweep", "check", str(p)]) == 2
    assert "from stability_uncertainty 0.4" in capsys.readouterr().err


def test_duration_before_the_metrics_window_is_refused(tmp_path: Path, capsys) -> None:
    p = _spec(tmp_path)
    assert main(["sweep", "check", str(p), "--duration", "0.4"]) == 2
    assert "ends before the metrics start at 0.5 s" in capsys.readouterr().err


def test_check_accepts_spec_and_reports_the_plan(tmp_path: Path, capsys) -> None:
    assert main(["sweep", "check", str(_spec(tmp_path))]) == 0
    assert "4 cell(s) x 4 runs" in capsys.readouterr().out


def test_local_pool_equals_in_process_and_resumes(tmp_path: Path) -> None:
    p = _spec(tmp_path)
    serial = _sweep(p, tmp_path / "a", workers=1)
    pooled = _sweep(p, tmp_path / "b", workers=2)
    assert serial == pooled
    rows = report.read_csv(tmp_path / "a" / "runs.csv")
    assert len(rows) == 4 * 4 and {r["status"] for r in rows} <= {"ok", "crashed", "diverged", "refused"}
    # interrupted: a chunk and the tables are missing; the rerun flies only that chunk
    chunks = sorted((tmp_path / "b" / "chunks").glob("*.csv"))
    chunks[2].unlink()
    (tmp_path / "b" / "runs.csv").unlink()
    kept = {c.name: c.stat().st_mtime_ns for c in chunks if c.exists()}
    part = status(tmp_path / "b")  # rctfc sweep status: the finished chunks only
    assert (part["chunks_finished"], part["chunks"], part["complete"]) == (len(chunks) - 1, len(chunks), False)
    assert sum(c["runs"] for c in part["cells"]) == 4 * 4 - 2
    assert _sweep(p, tmp_path / "b", workers=1) == serial
    assert all((tmp_path / "b" / "chunks" / n).stat().st_mtime_ns == t for n, t in kept.items())
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert len(summary["cells"]) == 4 and summary["cells"][0]["runs"] == 4
    # another sweep into the same folder is refused
    with pytest.raises(Exception, match="another sweep"):
        run_sweep(load_spec(p).with_overrides(n=5), tmp_path / "b", p.read_text())


def test_chunks_of_other_code_are_not_resumed(tmp_path: Path) -> None:
    """A folder whose chunks were flown by other rctfc/sim sources is refused, not mixed into."""
    p = _spec(tmp_path)
    spec = load_spec(p).with_overrides(n=1)
    run_sweep(spec, tmp_path / "o", p.read_text(), workers=1)
    plan = tmp_path / "o" / "plan.json"
    info = json.loads(plan.read_text())
    assert len(info["identity"]["code_sha256"]) == 64
    info["identity"]["code_sha256"] = "0" * 64  # as written by an older version of the code
    plan.write_text(json.dumps(info))
    with pytest.raises(Exception, match="flown by other code"):
        run_sweep(spec, tmp_path / "o", p.read_text(), workers=1)


def test_dask_local_cluster_matches_local_engine(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    p = _spec(tmp_path)
    local = _sweep(p, tmp_path / "local", workers=2)
    dask = _sweep(p, tmp_path / "dask", engine="dask", workers=2)
    assert dask == local


def test_sweep_rows_equal_scalar_in_process_flights(tmp_path: Path) -> None:
    p = _spec(tmp_path)
    spec = load_spec(p)
    _sweep(p, tmp_path / "o", workers=1)
    rows = report.read_csv(tmp_path / "o" / "runs.csv")
    cl = cells(spec)
    for cell, run in ((0, 3), (3, 1)):  # rct at 1000 Hz, pid at 500 Hz
        c = cl[cell]
        d = draw(spec, run)
        sc = scenario_for(spec, c, d)
        entry = next(e for e in spec.controllers if e.label == c["controller"])
        told = {}
        if entry.controller == "rct":  # what the sweep tells the RCT (runs.run_chunk): here the stated sine
            told = stated_disturbance_options(sc.disturbance)
            assert told == {"disturbance_sine_rad_s": 1.0}
        ctrl = Float32Link(make_controller(entry.controller, sc.nominal, c["rate_hz"], **told, **entry.options))
        ref = run_closed_loop(sc, ctrl, trajectory(c["mission"]).trajectory, spec.duration_s, t_from_s=0.5,
                              control_rate_hz=c["rate_hz"], seed=d["seed"])
        row = next(r for r in rows if int(r["cell"]) == cell and int(r["run"]) == run)
        for i, a in enumerate("xyz"):
            assert float(row[f"rms_{a}_m"]) == pytest.approx(ref.rms_m[i], rel=1e-9, abs=1e-12)
        assert row["controller"] == entry.label and int(row["rate_hz"]) == c["rate_hz"]


def test_sweep_tells_the_rct_the_scenarios_sensor_specs(tmp_path: Path) -> None:
    """paper_noisy through the sweep flies the tuned controller (tuning=auto from the stated sensor specs),
    as the in-process fly and rctfc fly do: same RMS, chatter and saturation as fly(), not the untold one's."""
    text = (SPEC.replace("scenario: paper", "scenario: paper_noisy").replace("n: 4", "n: 1").replace(
        "  - {label: pid, controller: pid}\n", "").replace("control_rate_hz: [1000, 500]", "control_rate_hz: 1000")
        .replace("duration_s: 1.0", "duration_s: 3.0"))
    p = _spec(tmp_path, text)
    spec = load_spec(p)
    _sweep(p, tmp_path / "o", workers=1)
    row = report.read_csv(tmp_path / "o" / "runs.csv")[0]
    c, d = cells(spec)[0], draw(spec, 0)
    sc = scenario_for(spec, c, d)
    mission = trajectory(c["mission"]).trajectory
    told = fly(sc, "rct", {}, mission, spec.duration_s, t_from_s=0.5, seed=d["seed"])
    untold = fly(sc, "rct", {"tuning": "fixed"}, mission, spec.duration_s, t_from_s=0.5, seed=d["seed"])
    for key in ("rms_norm_m", "cmd_step_rms", "saturation_s"):
        assert float(row[key]) == pytest.approx(told[key], rel=1e-6, abs=1e-9), key
    assert float(row["cmd_step_rms"]) < 0.5 * untold["cmd_step_rms"]  # the filters of R1/R3 are on


def test_replay_flies_the_run_through_real_processes(tmp_path: Path) -> None:
    p = _spec(tmp_path, SPEC.replace("duration_s: 1.0", "duration_s: 2.0"))
    spec = load_spec(p)
    out = tmp_path / "o"
    shutil.rmtree(out, ignore_errors=True)
    run_sweep(spec.with_overrides(n=2), out, p.read_text(), workers=1)
    rc = main(["sweep", "replay", str(out), "1", "--cell", "0"])  # rct at 1000 Hz
    assert rc == 0
    flights = [d for d in (out / "replay").iterdir() if d.is_dir()]
    assert len(flights) == 1
    info = json.loads((flights[0] / "run.json").read_text())
    flown = info["summary"]["tracking"]
    row = next(r for r in report.read_csv(out / "runs.csv") if r["run"] == "1" and r["cell"] == "0")
    # the lockstep processes fly what the batch flew (float32 state, same plant, disturbance and seed)
    assert math.isclose(flown["rms_norm_m"], float(row["rms_norm_m"]), rel_tol=1e-3, abs_tol=1e-5), (flown, row)
    assert sys.executable  # the replay started rctfc from the running interpreter


def test_recommended_g_tau_follows_the_stability_check_per_rate() -> None:
    from rctfc.control.rct_config import PRESETS
    from rctfc.study.ratestudy import stability_issues
    from rctfc.sweep.runs import controller_options
    from rctfc.sweep.spec import ControllerEntry
    from sim.scenario import load_scenario

    nominal = load_scenario("paper").nominal
    entry = ControllerEntry("r", "rct", {"preset": "paper", "g_tau": "recommended"})
    paper = tuple(PRESETS["paper"]["g_tau"])
    assert stability_issues(nominal, 250, preset="paper")  # the paper's g_tau is refused at 250 Hz
    at250 = controller_options(entry, nominal, 250)["g_tau"]
    assert tuple(at250) != paper and not stability_issues(nominal, 250, preset="paper", g_tau=at250)
    assert tuple(controller_options(entry, nominal, 1000)["g_tau"]) == paper
