"""The `rctfc` command. Each subcommand lives in its own module exposing
`add_arguments(parser)` and `run(args) -> int`; modules are imported only when chosen."""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from rctfc import __version__
from rctfc.cliargs import HelpFormatter
from rctfc.errors import EXIT_INTERNAL, EXIT_INTERRUPTED, RctfcError

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "sim": ("sim.cli", "run the bundled quadrotor plant simulator (an autopilot on a MAVLink link)"),
    "control": ("rctfc.node.cli", "run the offboard controller process against a MAVLink vehicle"),
    "fly": ("rctfc.fly", "fly a mission end to end (simulator + controller), with logs and a verdict"),
    "mission": ("rctfc.mission.cli", "check or import trajectory missions"),
    "dash": ("rctfc.dash.cli", "live terminal telemetry dashboard on any MAVLink stream"),
    "compare": ("rctfc.compare", "reproduce the paper's comparison (RCT on/off, PID, SE(3))"),
    "plot": ("rctfc.plot", "plot one flight log, or overlay several"),
    "sweep": ("rctfc.sweep.cli", "studies at scale: batched closed-loop sweeps (check, run, replay)"),
}

EXAMPLES: dict[str, str] = {
    "sim": "rctfc sim --scenario paper --gcs udpout:127.0.0.1:14550 --stream-rate ATTITUDE=50",
    "control": "rctfc control mission/paper_sine.yaml --scenario paper --log-dir runs",
    "fly": "rctfc fly mission/paper_sine.yaml --scenario paper --log-dir runs --max-rms 0.1",
    "mission": "rctfc mission check mission/*.yaml\n  rctfc mission import mission/qgc_survey.plan -o survey.yaml",
    "dash": "rctfc dash udpin:127.0.0.1:14550 --refresh 10",
    "compare": "rctfc compare mission/paper_sine.yaml --scenario paper --out results/compare",
    "plot": "rctfc plot runs/FLIGHT_FOLDER --out plots",
    "sweep": "rctfc sweep sweeps/paper_mc.yaml --n 200 --engine dask --out results/mc\n"
             "  rctfc sweep check sweeps/paper_mc.yaml\n  rctfc sweep replay results/mc 17 --controller pid",
}


def example(text: str) -> str:
    """The epilog of a --help: one or more example command lines."""
    return "example:\n  " + text


def build_parser(argv: list[str]) -> tuple[argparse.ArgumentParser, argparse.ArgumentParser | None, str | None]:
    parser = argparse.ArgumentParser(
        prog="rctfc", description="MAVLink SITL quadrotor flight controller with robust trajectory tracking (RCT).",
        formatter_class=HelpFormatter, epilog=example(EXAMPLES["fly"]),
    )
    parser.add_argument("--version", action="version", version=f"rctfc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = next((a for a in argv if not a.startswith("-")), None)
    chosen_parser = None
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text, formatter_class=HelpFormatter,
                           epilog=example(EXAMPLES[name]))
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
    except BrokenPipeError:
        return _quiet_broken_pipe()
    except Exception:  # a bug: its own exit code, with the traceback to report
        import traceback

        print(f"rctfc {chosen}: internal error (please report):\n{traceback.format_exc()}", file=sys.stderr)
        return EXIT_INTERNAL


def _quiet_broken_pipe() -> int:
    """The reader of our standard output went away (`rctfc mission sample F | head -2`): stop quietly,
    exit 0, and keep Python from complaining while it flushes stdout at exit."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except OSError:
        pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
