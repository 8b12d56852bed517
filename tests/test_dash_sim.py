"""The dashboard attached to the real simulator's GCS output during a real controller flight."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading

from conftest import ROOT
from rich.console import Console

from rctfc.dash.app import collect
from rctfc.dash.view import render


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_dashboard_shows_state_setpoints_rotors_and_a_clean_vehicle_link(sim_factory, tmp_path):
    port = free_udp_port()
    result = {}
    dash = threading.Thread(target=lambda: result.setdefault("model", collect(f"udpin:127.0.0.1:{port}", 6.0)))
    dash.start()
    sim = sim_factory("--realtime", "--gcs", f"udpout:127.0.0.1:{port}")
    ctl = subprocess.run([sys.executable, "-m", "rctfc", "control", "--arm", "--connect", sim.connect_url,
                          "mission/hover.yaml", "--duration", "4", "--log-dir", str(tmp_path)], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert ctl.returncode == 0, ctl.stderr
    dash.join(timeout=30)
    model = result["model"]
    console = Console(record=True, width=130, color_system=None)
    console.print(render(model))
    text = console.export_text()
    assert "QUADROTOR" in text and "PX4" in text
    assert "OFFBOARD" in text or "AUTO.LAND" in text or "AUTO" in text
    assert "POSITION_TARGET_LOCAL_NED" in text and "ACTUATOR_CONTROL_TARGET" in text
    assert "1 front" in text and "4 right" in text
    assert "controller output rotors" in text  # from the controller's HEARTBEAT (node/output.py profile_code)
    vs = model.vehicle_stream()
    assert vs is not None and vs.seq.received > 100
    assert vs.seq.lost == 0  # loopback: the vehicle's own stream loses nothing
    assert model.tracking.n > 10  # errors computed against the forwarded reference
    # what the controller streams for ground stations (issue 14.5): attitude setpoint, mission, loop health
    assert model.attitude.q_ref is not None and model.attitude.error_angle_rad() is not None
    assert model.mission.duration_s == 4.0 and model.mission.window() is not None
    assert model.loop.rate_hz is not None and model.loop.rate_hz > 0 and model.loop.slow_cycles is not None
    assert "rms/max over the mission window" in text and "cycles/s" in text
