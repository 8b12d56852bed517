"""`rctfc compare` on a short run: every compared controller through the real processes, table and figures."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import ROOT

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_compare_short_run_rct_beats_rct_off_and_writes_table_and_figures(tmp_path):
    out = tmp_path / "cmp"
    r = subprocess.run([sys.executable, "-m", "rctfc", "compare", "--duration", "8", "--out", str(out)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300, env=dict(os.environ, NO_COLOR="1"))
    assert r.returncode == 0, r.stdout + r.stderr
    runs = {run["label"]: run for run in json.loads((out / "results.json").read_text())["runs"]}
    assert set(runs) == {"RCT on", "RCT off", "RCT on, paper preset", "RCT off, paper preset", "PID", "SE(3)"}
    assert runs["RCT on, paper preset"]["options"] == ["preset=paper"]
    for pair in (("RCT on", "RCT off"), ("RCT on, paper preset", "RCT off, paper preset")):
        on, off = runs[pair[0]]["metrics"], runs[pair[1]]["metrics"]
        assert on["samples"] == off["samples"] > 2900  # t in [5, 8] s at 1 kHz
        for axis in "xy":  # the paper's claim: RCT restrains the uncertainty in the lateral channels
            assert off[f"rms_{axis}_m"] > 5 * on[f"rms_{axis}_m"], (pair, on, off)
        assert on["att_err_rms_deg"] < off["att_err_rms_deg"]
        # saturation and chatter beside the RMS; the paper scenario is flown quietly
        assert on["saturated_pct"] < 1.0 and on["cmd_step_rms"] < 2.0 * off["cmd_step_rms"] + 1e-4
    # the default is more accurate than the paper preset (measured in-process: 0.0041 vs 0.048 m over 30 s)
    assert runs["RCT on"]["metrics"]["rms_norm_m"] < runs["RCT on, paper preset"]["metrics"]["rms_norm_m"]
    table = (out / "results.md").read_text()
    assert table.count("\n| ") >= 7 and "RCT off" in table and "saturated [% cycles] | chatter" in table
    for name in ("positions", "quaternions", "errors", "controls"):
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == PNG_SIGNATURE and png.stat().st_size > 10_000
