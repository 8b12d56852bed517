"""`rctfc mission check FILE...`, `rctfc mission import FILE [-o OUT]`, `rctfc mission sample FILE`."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import yaml

from rctfc.errors import EXIT_BAD_INPUT, EXIT_OK, InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    p = sub.add_parser("check", help="validate mission files without flying (YAML, .plan, QGC WPL 110)")
    p.add_argument("files", nargs="+", metavar="FILE")
    p = sub.add_parser("import", help="convert a QGroundControl .plan or QGC WPL 110 file into a YAML mission")
    p.add_argument("file", metavar="FILE")
    p.add_argument("-o", "--output", metavar="OUT.yaml", help="write here (default: standard output)")
    p.add_argument("--speed", type=float, metavar="M_S",
                   help="speed along the path, m/s (default: the plan's hoverSpeed, else 2); lowered if the "
                   "limits need it")
    p.add_argument("--style", choices=["smooth", "lines"], default="smooth",
                   help="smooth: minimum-snap through the waypoints; lines: straight lines, stop at each")
    p = sub.add_parser("sample", help="print the reference as CSV (t, pos, vel, acc, yaw) for inspection")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--dt", type=float, default=0.1, metavar="S", help="sample period, s (default 0.1)")


def run(args: argparse.Namespace) -> int:
    return {"check": _check, "import": _import, "sample": _sample}[args.action](args)


def _check(args: argparse.Namespace) -> int:
    from rctfc.mission.schema import check_mission

    status = EXIT_OK
    for f in args.files:
        mission, problems = check_mission(f)
        if mission is None:
            status = EXIT_BAD_INPUT
            sys.stdout.flush()
            for msg in problems:
                print(msg, file=sys.stderr)
            print(f"{f}: INVALID ({len(problems)} problem{'s' if len(problems) != 1 else ''})", file=sys.stderr,
                  flush=True)
            continue
        lines = mission.summary()
        print(f"{f}: ok: {lines[0]}")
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
    if args.output and Path(args.output).resolve() == src.resolve():
        raise InputError(f"{args.output}: -o: would overwrite the input (allowed: another path)")
    try:
        text = src.read_text(encoding="utf-8")
    except OSError as e:
        raise InputError(f"{src}: cannot read: {e.strerror} (allowed: a readable .plan or QGC WPL 110 file)") from e
    data = qgc.import_text(text, str(src), speed_m_s=args.speed, style=args.style)
    mission = mission_from_data(data, str(src))  # raises InputError if the result is not flyable
    header = (f"rctfc mission: imported from {src.name} by `rctfc mission import` (style {args.style}).\n"
              "Frame NED about the origin below (flat earth), metres, seconds, degrees; z is down.")
    text_out = mission_yaml(data, header)
    if args.output:
        Path(args.output).write_text(text_out, encoding="utf-8")
        print(f"wrote {args.output}: " + "\n".join(mission.summary()))
    else:
        sys.stdout.write(text_out)
    return EXIT_OK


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
