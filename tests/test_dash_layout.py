"""Dashboard layout and content (issue 14, item 5): it fits 80x24, 120x40 and 200x60 by priority (status
and alarms, rotors 1-4, link first), never cuts a number, uses the mission's metrics window for its
statistics and says so, shows stopped rotors when disarmed, the attitude setpoint and error, mission
progress, loop health and a top-down track."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink
from rich.console import Console
from test_dash_model import deliver

from rctfc.dash.demo import DemoVehicle
from rctfc.dash.model import TelemetryModel
from rctfc.dash.view import render
from rctfc.quat import from_euler, qconj, qmul

RATE_HZ = 50
MISSION_START_S, METRICS_FROM_S, DURATION_S = 1.0, 5.0, 30.0
Q_REF = from_euler(0.04, -0.03, 0.0)


def named(ms: int, t_s: float) -> list:
    values = (("mis_t", t_s - MISSION_START_S), ("mis_dur", DURATION_S), ("met_from", METRICS_FROM_S),
              ("loop_hz", 998.0), ("slow_cyc", 2.0))
    return [mavlink.MAVLink_named_value_float_message(ms, n.encode(), v) for n, v in values]


def flight(seconds: float = 12.0, crash: bool = True, armed: bool = True) -> TelemetryModel:
    """A demo vehicle with a controller's ground-station stream: reference, ATTITUDE_TARGET, mission and
    loop-health NAMED_VALUE_FLOATs (5 Hz), two STATUSTEXTs, the last a crash."""
    model, v = TelemetryModel(), DemoVehicle()
    for k in range(int(seconds * RATE_HZ)):
        t = k / RATE_HZ
        ms = int(round(t * 1000))
        msgs = ([v.heartbeat(armed=armed)] if k % RATE_HZ == 0 else []) + v.state(t)
        msgs.append(mavlink.MAVLink_attitude_target_message(ms, 7, Q_REF, 0, 0, 0, 0.45))
        if k % (RATE_HZ // 5) == 0:
            msgs += named(ms, t)
        if k == 100:
            msgs.append(v.statustext("Armed, OFFBOARD"))
        deliver(model, v, msgs, 100.0 + t)
    if crash:
        deliver(model, v, [v.statustext("Crash: hit the ground at 3.1 m/s", 2)], 100.0 + seconds)
    return model


def screen(model: TelemetryModel, width: int, height: int) -> str:
    console = Console(width=width, height=height, record=True, color_system=None)
    console.print(render(model, height=height))
    return console.export_text()


@pytest.mark.parametrize("width, height", [(80, 24), (120, 40), (200, 60)])
def test_fits_by_priority_and_never_cuts_a_number(width, height):
    model = flight()
    text = screen(model, width, height)
    lines = text.splitlines()
    assert len(lines) <= height, len(lines)
    assert max(len(ln) for ln in lines) <= width
    assert "…" not in text and "..." not in text  # rich's ellipsis: nothing was cut
    assert "ARMED" in text and "mode OFFBOARD" in text and "Crash: hit the ground" in text
    for i, name in enumerate(("front", "left", "back", "right")):
        assert f"{i + 1} {name}" in text
        assert f"{model.rotors.controls[i]:6.3f}".strip() in text
    assert "link OK" in text or "state OK" in text
    assert "mission" in text and "loop" in text


def test_larger_terminals_show_more():
    model = flight()
    small, large = screen(model, 80, 24), screen(model, 200, 60)
    for extra in ("Track (top view", "q ref", "sender", "ATTITUDE_TARGET"):
        assert extra in large
    assert sum(extra in small for extra in ("q ref", "sender", "rate /s")) < 3


def test_statistics_use_the_mission_window_and_say_so():
    model = flight(crash=False)
    tr = model.tracking
    samples = [k / RATE_HZ for k in range(int(12.0 * RATE_HZ))]
    window = [t for t in samples if MISSION_START_S + METRICS_FROM_S - 1e-9 <= t <= MISSION_START_S + DURATION_S]
    assert tr.n == len(window)
    errs = [DemoVehicle.error(t) for t in window]
    assert abs(tr.rms()[0] - math.sqrt(sum(e[0] ** 2 for e in errs) / len(errs))) < 1e-4
    assert f"mission window t = {METRICS_FROM_S:.2f} .. {DURATION_S:.2f} s" in screen(model, 200, 60)


def test_disarmed_rotors_are_shown_stopped():
    model = flight(seconds=3.0, crash=False, armed=False)
    text = screen(model, 120, 40)
    assert text.count("stopped") >= 4 and "0 rad/s" in text
    assert f"{model.rotors.controls[0]:6.3f}".strip() not in text.split("disarmed:")[0]  # no bar at the command


def test_attitude_setpoint_error_progress_loop_health_and_track():
    model = flight(crash=False)
    text = screen(model, 200, 60)
    qe = qmul(qconj(Q_REF), model.attitude.q)
    err_deg = math.degrees(2 * math.acos(min(1.0, abs(qe[0]))))
    assert f"{err_deg:.2f}" in text
    assert "10.80 / 30.00 s" in text  # the last progress message: vehicle t 11.8 s, mission t 10.8 s
    assert "998 cycles/s" in text and "slow 2" in text and "telemetry age" in text
    assert "Track (top view, NED)" in text and "@" in text and "N up, E right" in text
