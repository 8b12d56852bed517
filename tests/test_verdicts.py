"""Verdicts that catch bad flights (issue 10.4) and the studies' failure rule (issue 10.6)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rctfc.node.health import MAX_LATE_FRACTION, LinkHealth, robust, warnings
from rctfc.verdict import DEFAULT_MAX_ERROR_M, flight_verdicts, run_failed

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONUNBUFFERED="1", NO_COLOR="1")


def fly(tmp_path: Path, *args: str) -> tuple[subprocess.CompletedProcess, dict]:
    r = subprocess.run([sys.executable, "-m", "rctfc", "fly", *args, "--log-dir", str(tmp_path)], cwd=ROOT,
                       capture_output=True, text=True, timeout=240, env=ENV)
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    return r, json.loads((folder / "run.json").read_text())


def test_flight_verdicts_fail_on_divergence_missing_statistics_and_late_steps():
    tr = {"rms_norm_m": 0.1, "max_norm_m": 0.3}
    assert all(v["passed"] for v in flight_verdicts(tr, max_error_m=DEFAULT_MAX_ERROR_M))
    (div,) = flight_verdicts({"rms_norm_m": 684.0, "max_norm_m": 1200.0}, max_error_m=DEFAULT_MAX_ERROR_M)
    assert div == {"name": "max_error_m", "value": 1200.0, "limit": DEFAULT_MAX_ERROR_M, "passed": False}
    assert not flight_verdicts({"rms_norm_m": None, "max_norm_m": None}, max_error_m=2.0)[0]["passed"]
    assert not flight_verdicts({"max_norm_m": math.nan}, max_error_m=2.0)[0]["passed"]
    late = flight_verdicts(tr, max_error_m=2.0, late_fraction=0.95, max_late=0.1)[-1]
    assert late["name"] == "late_fraction" and not late["passed"]


def test_study_failure_rule():
    assert run_failed(True, 0.01, 0.02) == "crash"
    assert run_failed(False, math.nan, 0.02) == "non-finite"
    assert run_failed(False, 1.17, 1.9) == "rms"  # RCT off's worst Monte Carlo run: a failure now
    assert run_failed(False, 0.03, 0.06) is None
    assert run_failed(False, 0.5, 3.0, max_error_m=2.0) == "max error"


def test_period_estimate_is_robust_to_jitter_and_resends():
    h = LinkHealth()
    h.on_period(2)  # the first two states 2 ms apart (a re-send, jitter): the old check warned on this
    assert h.period_ms() is None  # no estimate from a few samples
    for k in range(200):
        h.on_period((1, 1, 2, 0, 1)[k % 5])
    assert h.period_ms() == 1


def test_round_trip_and_age_statistics_and_warnings():
    h = LinkHealth()
    for k in range(20):
        ts1 = h.timesync_request(k * 10_000_000)
        h.on_timesync(5_000_000_000 + k * 10_000_000, ts1, ts1 + 30_000_000)  # 30 ms round trips
    h.on_timesync(1, 12345, 99999)  # not an answer to us: ignored
    s = h.summary()
    assert s["rtt_s"]["n"] == 20 and s["rtt_s"]["median"] == pytest.approx(0.030)
    assert robust([]) is None
    link = {"rtt_s": {"p95": 0.08, "median": 0.05}, "telemetry_age_s": {"p95": 0.05}}
    w = warnings(link, 0.5, realtime=True)
    assert len(w) == 3 and "round-trip" in w[0] and "telemetry age" in w[1] and "late" in w[2]
    assert warnings(link, 0.5, realtime=False) == []  # lockstep: the wall clock says nothing
    assert warnings({}, MAX_LATE_FRACTION / 2, realtime=True) == []


def test_default_divergence_verdict_and_the_missions_limit(tmp_path):
    mission = tmp_path / "m.yaml"
    mission.write_text((ROOT / "mission" / "hover.yaml").read_text() + "max_error_m: 1.0e-9\n")
    r, info = fly(tmp_path / "strict", str(mission), "--duration", "2")
    assert r.returncode == 1, r.stdout + r.stderr  # flown, but the mission's divergence limit failed
    (v,) = info["verdicts"]
    assert v["name"] == "max_error_m" and v["limit"] == 1e-9 and not v["passed"] and info["verdict"] == "fail"
    assert "verdict      FAIL: max_error_m" in r.stdout
    r, info = fly(tmp_path / "default", "mission/hover.yaml", "--duration", "2")
    assert r.returncode == 0 and info["verdicts"][0]["limit"] == DEFAULT_MAX_ERROR_M and info["verdict"] == "pass"
    link = info["summary"]["link"]
    assert link["rtt_s"]["n"] >= 3 and link["state_period_ms"] == 1  # measured, robust


def test_max_late_verdict_in_real_time(tmp_path):
    r, info = fly(tmp_path, "mission/hover.yaml", "--duration", "2", "--realtime", "--max-late", "0")
    counters = info["simulator"]["counters"]
    late = counters["late"] / counters["offboard_steps"]
    v = info["verdicts"][-1]
    assert v["name"] == "late_fraction" and v["value"] == pytest.approx(late) and v["passed"] == (late == 0)
    assert r.returncode == (0 if late == 0 else 1), r.stdout + r.stderr
    assert info["summary"]["link"]["telemetry_age_s"]["n"] > 10  # real time: the age is measured too


def test_max_late_must_be_a_fraction(tmp_path):
    r = subprocess.run([sys.executable, "-m", "rctfc", "fly", "mission/hover.yaml", "--max-late", "5",
                        "--log-dir", str(tmp_path / "runs")], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--max-late" in r.stderr and not (tmp_path / "runs").exists()
