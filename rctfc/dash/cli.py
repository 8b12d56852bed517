"""`rctfc dash URL`: live terminal telemetry dashboard on any MAVLink stream (read-only)."""

from __future__ import annotations

import argparse
import math
import sys
import threading

from rctfc.cliargs import add_alias
from rctfc.errors import InputError, LinkError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("url", help="pymavlink connection string, e.g. udpin:127.0.0.1:14550, "
                        "udpout:127.0.0.1:14550, tcp:127.0.0.1:5760, /dev/ttyUSB0,57600")
    parser.add_argument("--once", action="store_true",
                        help="collect for --seconds, print one snapshot and exit (exit 3 if nothing came)")
    parser.add_argument("--seconds", type=float, default=None,
                        help="how long to collect with --once (default 2), or to run the live view (default: "
                        "until Ctrl-C)")
    parser.add_argument("--refresh", type=float, default=5.0, metavar="HZ",
                        help="redraw rate in Hz (default 5; data is read at full rate)")
    add_alias(parser, "--rate", "--refresh", "refresh", type=float)
    parser.add_argument("--no-heartbeat", action="store_true",
                        help="send nothing at all (default: a GCS HEARTBEAT once a second, so that udpout "
                        "peers learn our address)")
    parser.add_argument("--timesync", action="store_true",
                        help="also send a TIMESYNC request once a second and show the round trip")
    parser.add_argument("--system-id", type=int, default=None,
                        help="vehicle system id to show (default: the first vehicle HEARTBEAT)")
    add_alias(parser, "--sysid", "--system-id", "system_id", type=int)
    parser.add_argument("--stale", type=float, default=2.0, help="seconds without data before it is shown "
                        "as STALE (default 2)")
    parser.add_argument("--dialect", default="common", help="pymavlink MAVLink 2 dialect (default common)")
    parser.add_argument("--width", type=int, default=None, help="output width in columns for snapshots "
                        "(default: the terminal's, 80 for pipes)")
    parser.add_argument("--plain-every", type=float, default=5.0,
                        help="without a terminal, print a snapshot every this many seconds (default 5)")


def _check(args: argparse.Namespace) -> None:
    def positive(name: str, value: float | None, allow_none: bool = True) -> None:
        if value is None and allow_none:
            return
        if value is None or not math.isfinite(value) or value <= 0:
            raise InputError(f"--{name} {value}: must be a positive number")

    positive("seconds", args.seconds)
    positive("refresh", args.refresh, False)
    positive("stale", args.stale, False)
    positive("plain-every", args.plain_every, False)
    if args.refresh > 50:
        raise InputError(f"--refresh {args.refresh}: at most 50 Hz (data is read at full rate anyway)")
    if args.system_id is not None and not 1 <= args.system_id <= 255:
        raise InputError(f"--system-id {args.system_id}: must be 1..255")
    if args.width is not None and not 40 <= args.width <= 1000:
        raise InputError(f"--width {args.width}: must be 40..1000")


def _console(args: argparse.Namespace):  # noqa: ANN202 (rich Console)
    from rich.console import Console

    return Console(width=args.width) if args.width else Console()


def _announce(source, model) -> None:  # noqa: ANN001
    if source.url.rstrip().endswith(":0"):  # ephemeral port: say which one we got
        print(f"rctfc dash: listening on {source.local_address()}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    _check(args)
    from rctfc.dash.app import collect, run_dashboard
    from rctfc.dash.view import render

    if args.once:
        seconds = args.seconds or 2.0
        model = collect(args.url, seconds, heartbeat=not args.no_heartbeat, timesync=args.timesync,
                        sysid=args.system_id, stale_s=args.stale, dialect=args.dialect, on_open=_announce)
        if model.link.messages == 0:
            lk = model.link
            extra = f" ({lk.bad_datagrams} invalid datagrams, {lk.bad_bytes} bad bytes)" if lk.bad_bytes else ""
            raise LinkError(f"no MAVLink message received on {args.url} in {seconds:g} s{extra}")
        _console(args).print(render(model, f"rctfc dash {args.url}"))
        return 0
    run_dashboard(args.url, console=_console(args), seconds=args.seconds, redraw_hz=args.refresh,
                  heartbeat=not args.no_heartbeat, timesync=args.timesync, sysid=args.system_id,
                  stale_s=args.stale, dialect=args.dialect, plain_every_s=args.plain_every, on_open=_announce)
    return 0


class DashboardStop(threading.Event):
    """Stops a background dashboard: set() also waits (a few seconds at most) for its last frame."""

    def __init__(self) -> None:
        super().__init__()
        self.thread: threading.Thread | None = None
        self.model = None  # the dashboard's TelemetryModel once it runs

    def set(self) -> None:
        super().set()
        t = self.thread
        if t is not None and t is not threading.current_thread() and t.is_alive():
            t.join(5.0)


def start_background_dashboard(console=None, **options) -> tuple[DashboardStop, str]:  # noqa: ANN001
    """Show the live dashboard in a thread, listening on an ephemeral UDP port of 127.0.0.1.

    Returns (stop, url): give `url` (udpout:127.0.0.1:PORT) to the MAVLink sender (e.g. `rctfc sim
    --gcs URL`); `stop.set()` ends the dashboard. options go to rctfc.dash.app.run_dashboard."""
    from rctfc.dash.app import run_dashboard

    stop = DashboardStop()
    ready = threading.Event()
    info: dict = {}

    def on_open(source, model) -> None:  # noqa: ANN001
        info["address"] = source.local_address()
        stop.model = model
        ready.set()

    def target() -> None:
        try:
            run_dashboard("udpin:127.0.0.1:0", stop, console=console, on_open=on_open, **options)
        except BaseException as e:  # reported to the caller if it happens before the link is open
            info["error"] = e
            ready.set()

    stop.thread = threading.Thread(target=target, name="rctfc-dash")
    stop.thread.start()
    if not ready.wait(10.0) or "error" in info:
        super(DashboardStop, stop).set()
        raise info.get("error") or LinkError("the dashboard did not start within 10 s")
    return stop, f"udpout:{info['address']}"
