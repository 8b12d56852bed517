"""Live terminal telemetry dashboard: model (pure), view (rich), source (MAVLink I/O), app (loop)."""

from __future__ import annotations

from rctfc.dash.app import collect, run_dashboard
from rctfc.dash.model import TelemetryModel
from rctfc.dash.view import render

__all__ = ["TelemetryModel", "collect", "render", "run_dashboard"]
