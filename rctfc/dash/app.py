"""The dashboard loop: read at full rate, redraw a few times a second.

`run_dashboard(url, stop_event)` is the entry point for other commands (e.g. `rctfc fly --dash` in a
thread); `collect(url, seconds)` gathers a model for a snapshot.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from rich.console import Console
from rich.live import Live

from rctfc.dash.model import TelemetryModel
from rctfc.dash.source import MavSource
from rctfc.dash.view import DashboardView, render
from rctfc.vehicle import VehicleParams

HEARTBEAT_PERIOD_S = 1.0
TIMESYNC_PERIOD_S = 1.0


def run_loop(source: MavSource, model: TelemetryModel, *, duration_s: float | None = None,
             stop_event: threading.Event | None = None, heartbeat: bool = True, timesync: bool = False,
             redraw_hz: float = 5.0, on_redraw: Callable[[], None] | None = None) -> None:
    """Feed the model from the source until duration_s has passed or stop_event is set."""
    t0 = time.monotonic()
    end = t0 + duration_s if duration_s is not None else float("inf")
    next_hb = next_ts = next_draw = t0
    period = 1.0 / redraw_hz
    while True:
        now = time.monotonic()
        if now >= end or (stop_event is not None and stop_event.is_set()):
            break
        if heartbeat and now >= next_hb:
            source.send_heartbeat()
            next_hb = now + HEARTBEAT_PERIOD_S
        if timesync and now >= next_ts:
            source.send_timesync(model, now)
            next_ts = now + TIMESYNC_PERIOD_S
        if on_redraw is not None and now >= next_draw:
            model.tick(now)
            on_redraw()
            next_draw = now + period
        wake = min(end, next_draw if on_redraw is not None else end, next_hb if heartbeat else end,
                   next_ts if timesync else end, now + 0.1)
        source.poll(model, timeout_s=max(0.0, wake - time.monotonic()))
    model.tick(time.monotonic())


def make_model(sysid: int | None = None, stale_s: float = 2.0, params: VehicleParams | None = None
               ) -> TelemetryModel:
    return TelemetryModel(sysid=sysid, stale_s=stale_s, params=params)


def collect(url: str, seconds: float, *, heartbeat: bool = True, timesync: bool = False,
            sysid: int | None = None, stale_s: float = 2.0, params: VehicleParams | None = None,
            dialect: str = "common", on_open: Callable[[MavSource, TelemetryModel], None] | None = None
            ) -> TelemetryModel:
    """Attach to url for `seconds` and return the filled model (no display)."""
    source = MavSource(url, dialect=dialect)
    try:
        model = make_model(sysid, stale_s, params)
        if on_open is not None:
            on_open(source, model)
        run_loop(source, model, duration_s=seconds, heartbeat=heartbeat, timesync=timesync)
        return model
    finally:
        source.close()


def run_dashboard(url: str, stop_event: threading.Event | None = None, *, console: Console | None = None,
                  seconds: float | None = None, redraw_hz: float = 5.0, heartbeat: bool = True,
                  timesync: bool = False, sysid: int | None = None, stale_s: float = 2.0,
                  params: VehicleParams | None = None, dialect: str = "common", plain_every_s: float = 5.0,
                  on_open: Callable[[MavSource, TelemetryModel], None] | None = None) -> TelemetryModel:
    """Show the live dashboard for url until stop_event is set, `seconds` have passed or Ctrl-C.

    On a terminal the display is redrawn in place (rich Live, redraw_hz); otherwise (a pipe, a log) a
    plain snapshot is printed every plain_every_s and once at the end. on_open(source, model) is called
    once the link is open (the model may be read from another thread). Returns the final model.
    """
    console = console or Console()
    source = MavSource(url, dialect=dialect)
    model = make_model(sysid, stale_s, params)
    shown = url[:-1] + source.local_address().rpartition(":")[2] if url.endswith(":0") else url
    title = f"rctfc dash {shown}"
    try:
        if on_open is not None:
            on_open(source, model)
        if console.is_terminal:
            def frame() -> DashboardView:
                return render(model, title, height=console.height)  # fits the terminal by priority

            with Live(frame(), console=console, auto_refresh=False, transient=False) as live:
                run_loop(source, model, duration_s=seconds, stop_event=stop_event, heartbeat=heartbeat,
                         timesync=timesync, redraw_hz=redraw_hz,
                         on_redraw=lambda: live.update(frame(), refresh=True))
                live.update(frame(), refresh=True)
        else:
            state = {"next": time.monotonic() + plain_every_s}

            def plain() -> None:
                if time.monotonic() >= state["next"]:
                    console.print(render(model, title))
                    state["next"] = time.monotonic() + plain_every_s

            try:
                run_loop(source, model, duration_s=seconds, stop_event=stop_event, heartbeat=heartbeat,
                         timesync=timesync, redraw_hz=redraw_hz, on_redraw=plain)
            finally:
                console.print(render(model, title))
    finally:
        source.close()
    return model
