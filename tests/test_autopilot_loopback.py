"""Issue 11.4: every output profile against both autopilot personalities, in real time with realistic
telemetry (streams at their own rates and stamps, TIMESYNC, SET_MESSAGE_INTERVAL), controller on its
fixed-rate clock. Real processes on UDP loopback (rctfc/loopback.py).

CI time: hover.yaml flies its first 6 s (take-off and hover) and paper_sine.yaml its first 8 s with the
metrics over t >= 5 s (after the 4 s ramp-in); about 10 s of wall time per flight.
"""

from __future__ import annotations

import json

import pytest
from conftest import ROOT

from rctfc.loopback import fly_loopback

ACCEPTED = [("px4", "rotors"), ("px4", "px4-actuators"), ("px4", "attitude"), ("px4", "rates"),
            ("ardupilot", "attitude"), ("ardupilot", "rates")]
FLIGHTS = {  # mission -> (seconds flown, metrics from, bound on the RMS error norm, measured and true, m)
    "mission/hover.yaml": (6.0, 0.0, 0.05),
    "mission/paper_sine.yaml": (8.0, 5.0, 0.10),
}


@pytest.mark.parametrize("mission", list(FLIGHTS))
@pytest.mark.parametrize("autopilot,output", ACCEPTED)
def test_profile_flies_on_realistic_telemetry(tmp_path, mission, autopilot, output):
    seconds, metrics_from, bound = FLIGHTS[mission]
    r = fly_loopback(str(ROOT / mission), tmp_path, output=output, autopilot=autopilot, duration_s=seconds,
                     control_args=("--metrics-from", str(metrics_from)))
    assert r.exit_code == 0, r.control_output[-2000:]
    s = r.run["summary"]
    assert s["outcome"] == "flown" and r.run["output"] == output and s["flown_s"] >= seconds - 0.05
    clock = s["clock"]
    assert clock["clock"] == "fixed" and clock["safety_breach"] is None
    for name, want in clock["requested_rates_hz"].items():  # SET_MESSAGE_INTERVAL was honoured
        assert clock["stream_rates_hz"][name] > 0.8 * want, clock
    assert r.sim_report["telemetry"] == "realistic" and r.sim_report["autopilot"] == autopilot
    assert not r.sim_report["crash"] and r.sim_report["failsafes"] == 0
    assert s["tracking"]["rms_norm_m"] < bound, s["tracking"]
    assert r.true_tracking is not None and r.true_tracking["rms_norm_m"] < bound, r.true_tracking
    if output in ("attitude", "rates"):
        assert any("hover throttle" in e for e in s["events"])  # read from MPC_THR_HOVER / MOT_THST_HOVER


def test_fly_hover_attitude_on_ardupilot_realistic_flies_and_lands(tmp_path):
    """The issue's own command, whole mission (about 25 s of wall time)."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "rctfc", "fly", "mission/hover.yaml", "--output", "attitude",
                        "--autopilot", "ardupilot", "--telemetry", "realistic", "--realtime", "--log-dir",
                        str(tmp_path), "--no-color"], cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    info = json.loads((folder / "run.json").read_text())
    assert info["summary"]["outcome"] == "flown" and info["output"] == "attitude"
    sim = info["simulator"]
    assert sim["autopilot"] == "ardupilot" and sim["telemetry"] == "realistic" and not sim["crash"]
    assert sim["position_ned_m"][2] > -0.05  # back on the ground
    assert sim["mode"] == "LAND" or not sim["armed"]
