"""The studies' in-process loop stands for the real link: the lockstep processes (MAVLink, float32 state)
fly like the in-process loop with Float32Link, and unlike exact doubles where that matters."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from rctfc.plot import load_log
from rctfc.study.common import PAPER_MISSION, fly, load_trajectory
from rctfc.study.ratestudy import CHATTER_STEP, EQ16
from sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_lockstep_chatters_like_the_float32_model(tmp_path: Path) -> None:
    """The eq 16 filter form at g_tau = 500 turns the float32 rounding of the MAVLink state into rotor
    chatter (measured: cmd step RMS 0.30 lockstep, 0.31 in-process float32, 5e-5 with exact doubles)."""
    sets = [a for k, v in EQ16.items() for a in ("--set", f"{k}={v}")]
    proc = subprocess.run(
        [sys.executable, "-m", "rctfc", "fly", "mission/paper_sine.yaml", "--scenario", "paper", "--duration", "8",
         "--log-dir", str(tmp_path), "--no-color", *sets],
        cwd=ROOT, capture_output=True, text=True, timeout=180,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    d = load_log(folder)
    sel = d.t >= 5.0
    cmd = np.stack([d.cols[f"c{i}"] for i in range(1, 5)], axis=1)[sel]
    lockstep_step = float(np.sqrt(np.mean(np.diff(cmd, axis=0) ** 2)))
    lockstep_rms = [float(np.sqrt(np.mean(d.cols[f"err_{a}_m"][sel] ** 2))) for a in "xyz"]

    sc, traj = load_scenario("paper"), load_trajectory(PAPER_MISSION)
    f32 = fly(sc, "rct", EQ16, traj, 8.0, float32_state=True)
    exact = fly(sc, "rct", EQ16, traj, 8.0, float32_state=False)
    assert lockstep_step > CHATTER_STEP and f32["cmd_step_rms"] > CHATTER_STEP
    assert 0.5 < lockstep_step / f32["cmd_step_rms"] < 2.0
    assert exact["cmd_step_rms"] < CHATTER_STEP / 10.0
    for i in range(3):
        assert abs(lockstep_rms[i] - f32["rms_m"][i]) < 0.05 * f32["rms_m"][i]
