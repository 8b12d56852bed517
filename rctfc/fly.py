"""`rctfc fly MISSION`: fly a mission end to end and leave a log and a verdict.

With no `--connect`, it starts the bundled simulator (`python -m sim`) and the controller
(`python -m rctfc control`) as two processes talking MAVLink over UDP loopback, in lockstep unless
`--realtime`. Each flight gets a fresh folder (under `--log-dir`, default `runs/`): flight.tlog (both
directions), flight.csv (control tick), run.json (mission, scenario, controller, versions, summary),
plus sim.log, control.log and sim.json (the simulator's report).

Signed by default: each flight gets a fresh random MAVLink 2 signing key (or the one from
--signing-key-file / $RCTFC_SIGNING_KEY), handed to both children in their environment, never on a
command line. With --connect the key is the vehicle's: given, or none.

Exit codes (rctfc.errors): 0 flown to the mission's end and every verdict passed, 1 flown but a verdict
failed, 2 bad input, 3 no link, 4 failsafe or crash, 5 the vehicle left OFFBOARD (not by us), 70 internal
error, 130 interrupted (SIGINT), 143 / 129 stopped by SIGTERM / SIGHUP. The children stop with fly,
also when it is killed (rctfc.lifeline).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import secrets
import signal
import subprocess
import sys
import threading
from pathlib import Path

from rctfc import __version__
from rctfc.cliargs import (
    add_alias,
    add_mission_argument,
    check_link_url,
    check_positive,
    flight_folder,
    resolve_mission,
)
from rctfc.errors import EXIT_INTERRUPTED, InputError, LinkError
from rctfc.node.cli import add_controller_arguments, clock_of, controller_label

EXIT_VERDICT_FAILED = 1


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_mission_argument(p)
    p.add_argument("--scenario", default=None,
                   help="simulator scenario (default: the mission's suggestion, else nominal)")
    p.add_argument("--connect", default=None, metavar="URL",
                   help="fly against an already running simulator or autopilot (only the controller starts)")
    p.add_argument("--realtime", action="store_true", help="pace the simulator by the wall clock")
    p.add_argument("--speed", type=float, default=None, help="with --realtime: sim seconds per wall second (default 1)")
    p.add_argument("--log-dir", default="runs", metavar="DIR",
                   help="parent folder: each flight writes a fresh DIR/STAMP-MISSION-SCENARIO-CONTROLLER/")
    add_alias(p, "--log", "--log-dir", "log_dir")
    p.add_argument("--seed", type=int, default=None, help="simulator random seed (gusts, sensor noise)")
    p.add_argument("--max-rms", type=float, default=None, metavar="M",
                   help="verdict: fail (exit 1) if the RMS position error norm exceeds M metres")
    p.add_argument("--max-error", type=float, default=None, metavar="M",
                   help="divergence verdict: fail (exit 1) if the position error norm ever exceeds M metres in the "
                        "metrics window (default: the mission's max_error_m, else 2 m)")
    p.add_argument("--max-late", type=float, default=None, metavar="F",
                   help="verdict (real time): fail (exit 1) if more than the fraction F (0..1) of the steps in "
                        "OFFBOARD had no command for their own state")
    p.add_argument("--no-color", action="store_true", help="plain progress lines (also NO_COLOR or no TTY)")
    p.add_argument("--dash", action="store_true", help="show the live telemetry dashboard during the flight")
    p.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4",
                   help="personality of the simulator rctfc fly starts (default %(default)s); it is set up for "
                        "--output as a user sets up the real one: quad-plus mixer for px4-actuators, "
                        "GUID_OPTIONS=8 (thrust is thrust) for ArduPilot attitude/rates")
    p.add_argument("--telemetry", choices=("paired", "realistic"), default="paired",
                   help="the simulator's telemetry (rctfc sim --telemetry): realistic needs --realtime and "
                        "flies the fixed-rate control clock (default %(default)s)")
    add_controller_arguments(p)


def _start_sim(args, scenario: str, folder: Path, gcs_urls: list[str], env: dict) -> tuple[subprocess.Popen, str]:
    cmd = [sys.executable, "-m", "sim", "--scenario", scenario, "--link", "udpin:127.0.0.1:0",
           "--report", str(folder / "sim.json"), "--truth", str(folder / "truth.csv")]
    if args.realtime:
        cmd += ["--realtime", "--speed", str(args.speed or 1.0)]
    if args.seed is not None:
        cmd += ["--seed", str(args.seed)]
    if args.control_rate is not None:  # the simulator steps at the controller's rate
        cmd += ["--control-rate", str(int(args.control_rate))]
    cmd += ["--autopilot", args.autopilot, "--telemetry", args.telemetry]
    if args.output == "px4-actuators":  # group 0 = roll, pitch, yaw, thrust through the simulator's mixer
        cmd += ["--mixer", "quad-plus"]
    for u in gcs_urls:
        cmd += ["--gcs", u]
    log = open(folder / "sim.log", "w")
    proc = subprocess.Popen(cmd + ["--exit-with-parent"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log,
                            text=True, start_new_session=True, env=env)
    line = proc.stdout.readline()
    log.write(line)
    m = re.search(r"controller-connect=(\S+)", line)
    if not m:
        proc.wait(timeout=10)
        log.close()
        raise LinkError(f"the simulator did not start (see {folder / 'sim.log'}): "
                        f"{(folder / 'sim.log').read_text().strip().splitlines()[-1:] or 'no output'}")

    def drain() -> None:
        for rest in proc.stdout:
            log.write(rest)
        log.close()

    threading.Thread(target=drain, daemon=True).start()
    return proc, m.group(1)


class Progress:
    """A rich progress bar with a live error line, or plain periodic lines."""

    def __init__(self, plain: bool, title: str) -> None:
        self.plain = plain
        self.title = title
        self._next_plain_s = 0.0
        self._bar = None
        if not plain:
            from rich.progress import BarColumn, TextColumn, TimeElapsedColumn
            from rich.progress import Progress as RichProgress

            self._bar = RichProgress(TextColumn("[bold]{task.description}"), BarColumn(),
                                     TextColumn("{task.completed:6.2f}/{task.total:.2f} s"),
                                     TextColumn("err {task.fields[err]}"), TimeElapsedColumn())
            self._task = self._bar.add_task(title, total=1.0, err="-")
            self._bar.start()

    def update(self, t_s: float, duration_s: float, err_m: float) -> None:
        if self._bar is not None:
            self._bar.update(self._task, completed=t_s, total=duration_s, err=f"{err_m:.4f} m")
        elif t_s >= self._next_plain_s:
            self._next_plain_s = t_s + max(1.0, duration_s / 10)
            print(f"{self.title}: t={t_s:6.2f}/{duration_s:.2f} s  error={err_m:.4f} m", flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()


class _Stop:
    """The first SIGINT, SIGTERM or SIGHUP raises KeyboardInterrupt; later ones are ignored, so that the
    shutdown (controller leaves the vehicle safe, simulator stops, logs flushed) is never cut short."""

    def __init__(self) -> None:
        self.signum = signal.SIGINT

    @property
    def exit_code(self) -> int:
        return EXIT_INTERRUPTED if self.signum == signal.SIGINT else 128 + self.signum

    def install(self) -> None:
        self.signum, self._fired = signal.SIGINT, False
        for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(s, self._on_signal)

    def _on_signal(self, signum, frame) -> None:
        if not self._fired:
            self._fired = True
            self.signum = signum
            raise KeyboardInterrupt


_STOP = _Stop()


def run(args: argparse.Namespace) -> int:
    """Exit codes: see the module docstring. On its own death (even SIGKILL) the children notice
    (rctfc.lifeline: their stdin pipe closes) and stop cleanly."""
    _STOP.install()  # also if a parent left SIGINT ignored
    return fly_flight(args)[0]


def flight_args(mission: str, **overrides) -> argparse.Namespace:
    """The options of `rctfc fly MISSION` as a Namespace (for callers such as `rctfc compare`)."""
    p = argparse.ArgumentParser()
    add_arguments(p)
    args = p.parse_args([mission])
    for k, v in overrides.items():
        if not hasattr(args, k):
            raise KeyError(k)
        setattr(args, k, v)
    return args


def fly_flight(args: argparse.Namespace, show_summary: bool = True) -> tuple[int, Path]:
    """Fly one mission; returns (exit code, log folder)."""
    mission, sc = check_flight(args)  # bad input fails here, before anything is created or started
    env = _child_env(args.flight_key if args.flight_key is not None or args.connect is not None
                     else secrets.token_bytes(32))
    scenario = args.scenario or mission.scenario or "nominal"  # as given: a name or a path
    folder = flight_folder(args.log_dir, mission.name, sc.name, controller_label(args))
    plain = args.no_color or bool(os.environ.get("NO_COLOR")) or not sys.stdout.isatty() or args.dash
    sim_proc = None
    dash_stop = None
    try:
        gcs: list[str] = []
        if args.dash:
            dash_stop, dash_url = _start_dash()
            gcs.append(dash_url)
        if args.connect is None:
            sim_proc, link = _start_sim(args, scenario, folder, gcs, env)
        else:
            link = args.connect
        code = _run_controller(args, link, scenario, folder, plain, mission.name, env)
    except KeyboardInterrupt:
        code = _STOP.exit_code
    finally:
        sim_report = _stop_sim(sim_proc, folder)
        if dash_stop is not None:
            dash_stop.set()
    return _finish(args, folder, code, scenario, sim_report, show_summary), folder


def check_flight(args: argparse.Namespace):  # noqa: ANN201 (Mission, Scenario)
    """Refuse bad input before anything is created or started: the options of both processes, the
    mission and scenario, the controller and its options. Returns (mission, scenario)."""
    from rctfc.link import key_from_options
    from rctfc.node.cli import build
    from sim.cli import check_seed

    resolve_mission(args)
    if args.speed is not None and not args.realtime:
        raise InputError(f"--speed {args.speed:g}: only with --realtime (lockstep runs as fast as the controller "
                         "answers)")
    check_positive(args.speed, "--speed", "(sim seconds per wall second)")
    if args.telemetry == "realistic":
        if not args.realtime and args.connect is None:
            raise InputError("--telemetry realistic: needs --realtime (lockstep runs on paired telemetry)")
        if args.clock is None:
            args.clock = "fixed"  # asynchronous streams: the controller's own fixed-rate clock
    check_positive(args.max_rms, "--max-rms", "m", allow_zero=True)
    check_positive(args.max_error, "--max-error", "m")
    if args.max_late is not None and not 0.0 <= args.max_late <= 1.0:
        raise InputError(f"--max-late: {args.max_late:g} is not a fraction (allowed: 0 .. 1)")
    check_seed(args.seed)
    if args.connect is not None:
        check_link_url(args.connect, "--connect")
    elif args.dry_run:
        raise InputError("--dry-run: only with --connect URL (a vehicle rctfc did not start)")
    else:  # our own simulator: its personality is known before it starts
        from rctfc.node.modes import ARDUPILOT, PX4, check_profile

        check_profile(ARDUPILOT if args.autopilot == "ardupilot" else PX4, args.output)
    args.flight_key = key_from_options(args, "rctfc fly")
    from rctfc.node.vehicle_info import parse_param_sets

    parse_param_sets(args.param_set)
    mission, scenario, _, _, _ = build(args)  # mission, scenario, --duration, --control-rate, --set, --no-rct
    if args.connect is None:
        from rctfc.mission.flyable import check_flyable
        from sim.cli import apply_control_rate

        apply_control_rate(scenario, args.control_rate, lockstep=not args.realtime)
        problems = check_flyable(mission, scenario)  # our simulator: we know its ground, tilt and rotors
        if problems:
            more = f" (and {len(problems) - 1} more: rctfc mission check {args.mission} --scenario " \
                   f"{args.scenario or mission.scenario or 'nominal'})" if len(problems) > 1 else ""
            raise InputError(f"not flyable: {problems[0]}{more}")
    return mission, scenario


def _child_env(key: bytes | None) -> dict:
    """The children's environment: the signing key goes there (readable by our user only, unlike a
    command line, which `ps` shows everyone), or nowhere when the flight is unsigned."""
    from rctfc.link import KEY_ENV

    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.pop(KEY_ENV, None)
    if key is not None:
        env[KEY_ENV] = key.hex()
    return env


def _run_controller(args, link: str, scenario: str, folder: Path, plain: bool, title: str, env: dict) -> int:
    cmd = [sys.executable, "-m", "rctfc", "control", args.mission, "--connect", link,
           "--scenario", scenario, "--log-folder", str(folder), "--controller", args.controller, "--progress"]
    if args.no_rct:
        cmd.append("--no-rct")
    for s in args.set:
        cmd += ["--set", s]
    if args.control_rate is not None:
        cmd += ["--control-rate", str(args.control_rate)]
    if args.metrics_from is not None:
        cmd += ["--metrics-from", str(args.metrics_from)]
    cmd += ["--output", args.output, "--prestream", str(args.prestream)]
    if args.connect is None or args.arm:  # a vehicle we did not start is armed only with --arm
        cmd.append("--arm")
    if args.dry_run:
        cmd.append("--dry-run")
    for pair in args.param_set:
        cmd += ["--param-set", pair]
    if args.connect is None and args.autopilot == "ardupilot" and args.output in ("attitude", "rates"):
        cmd += ["--param-set", "GUID_OPTIONS=8"]  # our own simulator: SET_ATTITUDE_TARGET thrust is thrust
    if args.clock is None:
        cmd += ["--clock", clock_of(args)]  # realistic telemetry has no paired state: the fixed clock
    for flag in ("hover_throttle", "clock", "fence_radius", "fence_height", "tilt_limit"):
        if getattr(args, flag) is not None:
            cmd += ["--" + flag.replace("_", "-"), str(getattr(args, flag))]
    if args.duration is not None:
        cmd += ["--duration", str(args.duration)]
    log = open(folder / "control.log", "w")
    proc = subprocess.Popen(cmd + ["--exit-with-parent"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True, env=env)
    progress = Progress(plain, title)
    try:
        for line in proc.stdout:
            if line.startswith("PROGRESS "):
                _, t, d, e = line.split()
                progress.update(float(t), float(d), float(e))
            else:
                log.write(line)
                if line.startswith("rctfc control: error:"):
                    progress.close()
                    print(line.rstrip(), file=sys.stderr)
        return proc.wait()
    except KeyboardInterrupt:
        sig = _STOP.signum
        proc.send_signal(sig)  # the controller leaves the vehicle safe and flushes its logs
        try:
            for line in proc.stdout:
                log.write(line)
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
        return _STOP.exit_code
    finally:
        progress.close()
        log.close()


def _stop_sim(proc: subprocess.Popen | None, folder: Path) -> dict | None:
    if proc is None:
        return None
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    path = folder / "sim.json"
    return json.loads(path.read_text()) if path.exists() else None


def _start_dash():
    from rctfc.dash.cli import start_background_dashboard

    return start_background_dashboard()


def _finish(args, folder: Path, code: int, scenario: str, sim_report: dict | None, show: bool) -> int:
    run_path = folder / "run.json"
    info = json.loads(run_path.read_text()) if run_path.exists() else {}
    summary = info.get("summary")
    if sim_report is not None:
        if summary is not None and sim_report.get("crash") and code == 0:
            code = 4
        if summary is not None and sim_report.get("failsafes") and code == 0:
            code = 4
    verdict, verdicts, warnings = None, [], []
    if summary is not None:
        from rctfc.node.health import warnings as link_warnings
        from rctfc.verdict import DEFAULT_MAX_ERROR_M, flight_verdicts

        counters = (sim_report or {}).get("counters", {})
        late = counters["late"] / counters["offboard_steps"] if counters.get("offboard_steps") else None
        max_error = args.max_error or info.get("max_error_m") or DEFAULT_MAX_ERROR_M
        verdicts = flight_verdicts(summary["tracking"], max_error_m=max_error, max_rms_m=args.max_rms,
                                   late_fraction=late, max_late=args.max_late)
        verdict = "pass" if all(v["passed"] for v in verdicts) else "fail"
        if verdict == "fail" and code == 0:
            code = EXIT_VERDICT_FAILED
        summary["late_fraction"] = late
        warnings = link_warnings(summary.get("link") or {}, late, args.realtime)
        for w in warnings:
            print(f"rctfc fly: warning: {w}", file=sys.stderr, flush=True)
    if summary is not None:
        _add_true_tracking(args, folder, summary)
    info.update({
        "scenario": scenario, "connect": args.connect, "clock": "realtime" if args.realtime else "lockstep",
        "seed": sim_report.get("seed", args.seed) if sim_report else args.seed,
        "seed_note": "used by the simulator" if sim_report else "unknown: not our simulator (--connect)",
        "simulator": sim_report, "exit_code": code, "verdict": verdict, "verdicts": verdicts, "warnings": warnings,
        "max_rms_m": args.max_rms,
        "git": git_commit(),
        "versions": {"rctfc": __version__, "python": sys.version.split()[0], **_dep_versions()},
    })
    run_path.write_text(json.dumps(info, indent=2, default=str) + "\n")
    if show:
        _print_summary(folder, info, code)
    return code


def _add_true_tracking(args, folder: Path, summary: dict) -> None:
    """summary["tracking_true"]: the errors against the simulator's true state (truth.csv), beside the
    measured ones in summary["tracking"]; absent with --connect (the vehicle's truth is unknown)."""
    from rctfc.mission import load_mission
    from rctfc.node.flightlog import true_tracking

    truth = folder / "truth.csv"
    start = summary.get("mission_start_vehicle_s")
    if not truth.exists() or start is None:
        return
    traj = load_mission(args.mission).trajectory
    end = min(summary["flown_s"], traj.duration_s, args.duration or math.inf)  # the controlled cycles
    summary["tracking_true"] = true_tracking(truth, traj, start, summary["tracking"]["metrics_from_s"], end)


def git_commit() -> dict:
    """The commit of the rctfc source tree that flew, or None (with the reason) outside a git checkout."""
    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        return {"commit": None, "note": "not a git checkout (an installed package)"}
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired) as e:
        return {"commit": None, "note": f"git not usable: {e}"}
    if head.returncode != 0:
        return {"commit": None, "note": head.stderr.strip() or "git rev-parse failed"}
    return {"commit": head.stdout.strip(), "dirty": bool(dirty.stdout.strip())}


def _dep_versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("pymavlink", "numpy", "pyyaml", "rich"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            pass
    return out


def _print_summary(folder: Path, info: dict, code: int) -> None:
    summary = info.get("summary")
    print(f"rctfc fly: log {folder}")
    if summary is None:
        print(f"rctfc fly: no flight summary (exit {code}); see {folder / 'control.log'}")
        return
    from rctfc.node.flightlog import format_tracking

    tr = summary["tracking"]
    rms, mx = format_tracking(tr)
    sim = info.get("simulator") or {}
    print(f"  outcome      {summary['outcome']} (exit {code})")
    print(f"  mission      {info.get('mission_name', '?')}  scenario {info.get('scenario')}  "
          f"controller {info.get('controller')}  seed {info.get('seed')}")
    print(f"  flown        {summary['flown_s']:.2f} s mission time, {summary['control_cycles']} control cycles")
    true = summary.get("tracking_true")
    label = "  (measured state)" if true else ""
    print(f"  RMS error    {rms}{label}")
    print(f"  max error    {mx}{label}")
    if true:
        rms_t, mx_t = format_tracking(true)
        print(f"  RMS error    {rms_t}  (true state)")
        print(f"  max error    {mx_t}  (true state)")
    sat_pct, chatter = tr.get("saturated_pct"), tr.get("cmd_step_rms")
    print(f"  saturation   {tr['saturation_s']:.3f} s"
          + (f" ({sat_pct:.1f} % of the cycles from {tr['metrics_from_s']:g} s)" if sat_pct is not None else "")
          + (f"; chatter {chatter:.5f} (RMS change of c_i per cycle)" if chatter is not None else ""))
    crash = sim.get("crash") or summary.get("crash")
    failsafes = max(summary["failsafes"], sim.get("failsafes", 0))
    print(f"  failsafes    {failsafes}" + (f"  crash: {crash}" if crash else ""))
    if sim:
        print(f"  simulator    {sim['sim_time_s']:.2f} s sim in {sim['wall_time_s']:.2f} s wall; "
              f"resends {sim['counters']['resends']}, rejected "
              f"{sum(v for k, v in sim['counters'].items() if k.startswith('rejected'))}")
    link = summary.get("link") or {}
    rtt, age = link.get("rtt_s"), link.get("telemetry_age_s")
    late = summary.get("late_fraction")
    if rtt or late is not None:
        print("  link         " + "; ".join(x for x in (
            f"round trip median {rtt['median'] * 1e3:.2f} ms, p95 {rtt['p95'] * 1e3:.2f} ms" if rtt else "",
            f"telemetry age p95 {age['p95'] * 1e3:.2f} ms" if age and info.get("clock") == "realtime" else "",
            f"late steps {late * 100:.1f} %" if late is not None else "") if x))
    for v in info.get("verdicts") or []:
        value = "none" if v["value"] is None else f"{v['value']:.4g}"
        print(f"  verdict      {'pass' if v['passed'] else 'FAIL'}: {v['name']} {value} (limit {v['limit']:g})")
    for w in info.get("warnings") or []:
        print(f"  warning      {w}")


