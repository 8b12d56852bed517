"""The `rctfc` command. Each subcommand lives in its own module exposing
`add_arguments(parser)` and `run(args) -> int`; modules are imported only when chosen."""

from __future__ import annotations

import argparse
import importlib
import sys

from rctfc import __version__
from rctfc.errors import EXIT_INTERRUPTED, RctfcError

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "sim": ("sim.cli", "run the bundled quadrotor plant simulator (an autopilot on a MAVLink link)"),
    "control": ("rctfc.node.cli", "run the offboard controller process against a MAVLink vehicle"),
    "fly": ("rctfc.fly", "fly a mission end to end (simulator + controller), with logs and a verdict"),
    "mission": ("rctfc.mission.cli", "check or import trajectory missions"),
    "dash": ("rctfc.dash.cli", "live terminal telemetry dashboard on any MAVLink stream"),
    "compare": ("rctfc.compare", "reproduce the paper's comparison (RCT on/off, PID, SE(3))"),
    "plot": ("rctfc.plot", "plot one flight log, or overlay several"),
}


def build_parser(argv: list[str]) -> tuple[argparse.ArgumentParser, argparse.ArgumentParser | None, str | None]:
    parser = argparse.ArgumentParser(
        prog="rctfc", description="MAVLink SITL quadrotor flight controller with robust trajectory tracking (RCT)."
    )
    parser.add_argument("--version", action="version", version=f"rctfc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = next((a for a in argv if not a.startswith("-")), None)
    chosen_parser = None
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            importlib.import_module(module).add_arguments(p)
            chosen_parser = p
    return parser, chosen_parser, chosen if chosen in SUBCOMMANDS else None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser, _, chosen = build_parser(argv)
    args = parser.parse_args(argv)
    if chosen is None:
        parser.print_help()
        return 2
    module = importlib.import_module(SUBCOMMANDS[chosen][0])
    try:
        return int(module.run(args) or 0)
    except RctfcError as e:
        print(f"rctfc {chosen}: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    raise SystemExit(main())
