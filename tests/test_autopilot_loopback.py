"""Issue 11.4: the paper scenario in every output profile against both autopilot personalities, in real
time with realistic telemetry (streams at their own rates and stamps, TIMESYNC, SET_MESSAGE_INTERVAL),
the controller on its fixed-rate clock. Real processes on UDP loopback (rctfc/loopback.py: the
controller starts first, so the paper's free-air start loses little height before it takes over).
hover.yaml in every profile and the issue's `rctfc fly` command: tests/test_autopilot_flights.py.

CI time: paper_sine.yaml flies its first 8 s, metrics over t >= 5 s (after the 4 s ramp-in): about
11 s of wall time per flight.
"""

from __future__ import annotations

import pytest
from conftest import ROOT

from rctfc.loopback import fly_loopback

ACCEPTED = [("px4", "rotors"), ("px4", "px4-actuators"), ("px4", "attitude"), ("px4", "rates"),
            ("ardupilot", "attitude"), ("ardupilot", "rates")]
# RMS error norm bound, measured and true state. Idle, every profile tracks within 1-4 cm over t = 5..8 s
# (README "Flying a real autopilot"); a broken profile diverges or ends > 0.5 m off. Real time on a
# shared, overloaded machine (load > 5 on 2 cores) degrades the loops: the bound leaves room for that.
SECONDS, METRICS_FROM_S, BOUND_M = 8.0, 5.0, 0.3


@pytest.mark.parametrize("autopilot,output", ACCEPTED)
def test_paper_sine_in_every_profile_on_realistic_telemetry(tmp_path, autopilot, output):
    seconds, metrics_from, bound = SECONDS, METRICS_FROM_S, BOUND_M
    r = fly_loopback(str(ROOT / "mission/paper_sine.yaml"), tmp_path, output=output, autopilot=autopilot,
                     duration_s=seconds, control_args=("--metrics-from", str(metrics_from)))
    assert r.exit_code == 0, r.control_output[-2000:]
    s = r.run["summary"]
    assert s["outcome"] == "flown" and r.run["output"] == output and s["flown_s"] >= seconds - 0.05
    clock = s["clock"]
    assert clock["clock"] == "fixed" and clock["safety_breach"] is None
    for name, want in clock["requested_rates_hz"].items():  # SET_MESSAGE_INTERVAL was honoured
        assert clock["mission_stream_rates_hz"][name] > 0.8 * want, clock
    assert r.sim_report["telemetry"] == "realistic" and r.sim_report["autopilot"] == autopilot
    assert not r.sim_report["crash"] and r.sim_report["failsafes"] == 0
    health = (f"{s['control_cycles']} cycles in {s['flown_s']:.1f} s at {clock['rate_hz']:g} Hz, "
              f"{clock['late_ticks']} late ticks, {clock['stale_cycles']} stale")
    assert s["tracking"]["rms_norm_m"] < bound, (s["tracking"], health)
    assert r.true_tracking is not None and r.true_tracking["rms_norm_m"] < bound, (r.true_tracking, health)
    # The hand-over (LAND in the air) keeps the hold setpoint streaming at the control rate until confirmed:
    # the first 20 ms receive window always holds a tick at >= 100 Hz (node/fixed_loop.py, _handover_pump).
    assert s["handover"].startswith("confirmed") and s["handover_cycles"] >= 1, (s["handover"], s["handover_cycles"])
    if output in ("attitude", "rates"):
        assert any("hover throttle" in e for e in s["events"])  # read from MPC_THR_HOVER / MOT_THST_HOVER
