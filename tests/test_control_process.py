"""Issue 3: `rctfc sim --scenario paper` and `rctfc control` as two real processes over UDP."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import ROOT

DURATION_S = "12"


def fly(sim_factory, tmp_path, *control_args: str) -> dict:
    sim = sim_factory("--scenario", "paper")
    log = tmp_path / "log"
    r = subprocess.run([sys.executable, "-m", "rctfc", "control", "--link", sim.connect_url,
                        "--mission", "mission/paper_sine.yaml", "--scenario", "paper", "--duration", DURATION_S,
                        "--metrics-from", "5", "--log", str(log), *control_args],
                       cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    sim.stop()
    return json.loads((log / "run.json").read_text())["summary"]["tracking"]


def test_rct_tracks_the_paper_sine_within_centimetres_and_beats_rct_off(sim_factory, tmp_path):
    on = fly(sim_factory, tmp_path / "on")
    off = fly(sim_factory, tmp_path / "off", "--no-rct")
    for axis in "xyz":
        assert on["rms_m"][axis] < 0.03, on
        assert on["max_m"][axis] < 0.06, on
    assert off["rms_norm_m"] > 3 * on["rms_norm_m"], (on, off)


@pytest.mark.parametrize("controller", ["pid", "se3"])
def test_baselines_fly_the_same_mission_in_the_same_harness(sim_factory, tmp_path, controller):
    tr = fly(sim_factory, tmp_path, "--controller", controller)
    assert tr["samples"] > 6000
    assert tr["rms_norm_m"] < 0.5, tr
