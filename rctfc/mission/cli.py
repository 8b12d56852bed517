"""`rctfc mission check FILE...`, `rctfc mission import FILE [-o OUT]`, `rctfc mission sample FILE`."""

from __future__ import annotations

import argparse
import math
import sys
import textwrap
from pathlib import Path

import yaml

from rctfc.cliargs import HelpFormatter, add_alias
from rctfc.errors import EXIT_BAD_INPUT, EXIT_OK, InputError

ACTIONS = {
    "check": ("validate mission files without flying (YAML, .plan, QGC WPL 110)",
              "Loads each file as `rctfc fly` would and reports every problem as `file:line: field: what is wrong "
              "(allowed: ...)`, including a reference that leaves the scenario's flyable space (below its ground, "
              "past its crash tilt, beyond its rotors' thrust); exit 0 if all are valid, 2 otherwise. A valid "
              "mission prints its summary.",
              "rctfc mission check mission/paper_sine.yaml --scenario nominal"),
    "import": ("convert a QGroundControl .plan or QGC WPL 110 file into a YAML mission",
               "Reads the plan's takeoff, waypoints and landing (flat earth about the first position) and "
               "writes an equivalent YAML mission (`version: 1`), flown smoothly (minimum snap) or along "
               "straight lines; the result is checked like `mission check` before it is written.",
               "rctfc mission import mission/qgc_survey.plan -o survey.yaml"),
    "sample": ("print the reference as CSV (t, pos, vel, acc, yaw) for inspection",
               "Samples the mission's reference trajectory every --dt seconds from 0 to its end and prints one CSV "
               "row per sample (NED metres, m/s, m/s^2, yaw in radians).",
               "rctfc mission sample mission/circle.yaml --dt 0.5 | head"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)

    def action(name: str) -> argparse.ArgumentParser:
        help_text, description, example = ACTIONS[name]
        return sub.add_parser(name, help=help_text, description=f"{help_text}.\n\n{textwrap.fill(description, 78)}",
                              formatter_class=HelpFormatter, epilog=f"example:\n  {example}")

    p = action("check")
    p.add_argument("files", nargs="+", metavar="FILE", help="mission files")
    p.add_argument("--scenario", default=None, metavar="NAME|PATH",
                   help="also check that the reference stays in this scenario's flyable space (ground, crash tilt, "
                        "rotor thrust of the true plant; default: the scenario rctfc fly would use, the mission's "
                        "own or nominal)")
    p = action("import")
    p.add_argument("file", metavar="FILE", help="QGroundControl .plan (JSON) or QGC WPL 110 text file")
    p.add_argument("-o", "--out", metavar="OUT.yaml", help="write here (default: standard output)")
    add_alias(p, "--output", "--out", "out")
    p.add_argument("--speed", type=float, metavar="M_S",
                   help="speed along the path, m/s (default: the plan's hoverSpeed, else 2); lowered if the "
                   "limits need it")
    p.add_argument("--style", choices=["smooth", "lines"], default="smooth",
                   help="smooth: minimum-snap through the waypoints; lines: straight lines, stop at each")
    p = action("sample")
    p.add_argument("file", metavar="FILE", help="mission file")
    p.add_argument("--dt", type=float, default=0.1, metavar="S", help="sample period, s")


def run(args: argparse.Namespace) -> int:
    from rctfc.mission.files import find_mission

    if hasattr(args, "files"):
        args.files = [find_mission(f) for f in args.files]
    else:
        args.file = find_mission(args.file)
    return {"check": _check, "import": _import, "sample": _sample}[args.action](args)


def _check(args: argparse.Namespace) -> int:
    from rctfc.mission.flyable import check_flyable
    from rctfc.mission.schema import check_mission
    from sim.scenario import load_scenario

    fixed = load_scenario(args.scenario) if args.scenario else None
    status = EXIT_OK
    for f in args.files:
        mission, problems = check_mission(f)
        scenario = None
        if mission is not None:
            scenario = fixed or load_scenario(mission.scenario or "nominal")
            problems = check_flyable(mission, scenario)
            if problems:
                mission = None
        if mission is None:
            status = EXIT_BAD_INPUT
            sys.stdout.flush()
            for msg in problems:
                print(msg, file=sys.stderr)
            print(f"{f}: INVALID ({len(problems)} problem{'s' if len(problems) != 1 else ''})", file=sys.stderr,
                  flush=True)
            continue
        lines = mission.summary()
        print(f"{f}: ok: {lines[0]}; flyable in scenario {scenario.name}")
        for line in lines[1:]:
            print(line)
        sys.stdout.flush()
    return status


class _Dumper(yaml.SafeDumper):
    """Block style, with short lists of numbers written inline: [1.0, 2.0, -3.0]."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(isinstance(v, (int, float)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _represent_list)


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items() if k != "__where__"}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    return obj


def mission_yaml(data: dict, header: str) -> str:
    body = yaml.dump(_clean(data), Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=110)
    return "".join(f"# {line}\n" for line in header.splitlines()) + body


def _import(args: argparse.Namespace) -> int:
    from rctfc.mission import qgc
    from rctfc.mission.schema import mission_from_data

    src = Path(args.file)
    if args.speed is not None and not (math.isfinite(args.speed) and args.speed > 0):
        raise InputError(f"--speed: {args.speed:g} (allowed: a speed > 0 m/s)")
    if args.out and Path(args.out).resolve() == src.resolve():
        raise InputError(f"{args.out}: -o: would overwrite the input (allowed: another path)")
    if args.out:
        _check_output_file(args.out)
    try:
        text = src.read_text(encoding="utf-8")
    except OSError as e:
        raise InputError(f"{src}: cannot read: {e.strerror} (allowed: a readable .plan or QGC WPL 110 file)") from e
    except UnicodeDecodeError:
        raise InputError(f"{src}: not UTF-8 text, a binary file? (allowed: a QGroundControl .plan (JSON) or "
                         "QGC WPL 110 text file)") from None
    data = qgc.import_text(text, str(src), speed_m_s=args.speed, style=args.style)
    mission = mission_from_data(data, str(src))  # raises InputError if the result is not flyable
    header = (f"rctfc mission: imported from {src.name} by `rctfc mission import` (style {args.style}).\n"
              "Frame NED about the origin below (flat earth), metres, seconds, degrees; z is down.")
    text_out = mission_yaml(data, header)
    if args.out:
        try:
            Path(args.out).write_text(text_out, encoding="utf-8")
        except OSError as e:
            raise InputError(f"-o {args.out}: cannot write: {e.strerror} (allowed: a writable file path)") from None
        print(f"wrote {args.out}: " + "\n".join(mission.summary()))
    else:
        sys.stdout.write(text_out)
    return EXIT_OK


def _check_output_file(out: str) -> None:
    """-o names a file we can create or replace, in an existing folder: refused before anything is read."""
    import os

    p = Path(out)
    parent = p.parent
    problem = None
    if p.is_dir():
        problem = "is a folder"
    elif not parent.is_dir():
        problem = f"folder {parent} does not exist"
    elif (p.exists() and not os.access(p, os.W_OK)) or (not p.exists() and not os.access(parent, os.W_OK | os.X_OK)):
        problem = "not writable"
    elif p.exists() and not p.is_file():
        problem = "not a regular file"
    if problem:
        raise InputError(f"-o {out}: {problem} (allowed: a writable file path in an existing folder)")


def _sample(args: argparse.Namespace) -> int:
    from rctfc.mission.schema import load_mission

    if not (math.isfinite(args.dt) and args.dt > 0):
        raise InputError(f"--dt: {args.dt:g} (allowed: a period > 0 s)")
    traj = load_mission(args.file).trajectory
    print("t_s,n_m,e_m,d_m,vn_m_s,ve_m_s,vd_m_s,an_m_s2,ae_m_s2,ad_m_s2,yaw_rad")
    n = int(math.floor(traj.duration_s / args.dt + 1e-9))
    for k in range(n + 1):
        t = k * args.dt
        r = traj.sample(t)
        vals = (t, *r.pos, *r.vel, *r.acc, r.yaw)
        print(",".join(f"{v:.6g}" for v in vals))
    return EXIT_OK
