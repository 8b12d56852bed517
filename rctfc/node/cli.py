"""`rctfc control`: the offboard controller process."""

from __future__ import annotations

import argparse
import signal
import sys
import traceback

from rctfc.cliargs import (
    add_alias,
    add_mission_argument,
    check_link_url,
    flight_folder,
    resolve_mission,
    writable_folder,
)
from rctfc.errors import EXIT_INTERNAL, EXIT_INTERRUPTED, InputError, RctfcError
from rctfc.link import add_key_arguments, key_from_options
from rctfc.node.output import FIXED_CLOCK_DEFAULTS, PROFILES, rct_stages

CONTROLLERS = ("rct", "pid", "se3")


def add_controller_arguments(p: argparse.ArgumentParser) -> None:
    """Options shared by `rctfc control` and `rctfc fly`."""
    p.add_argument("--controller", choices=CONTROLLERS, default="rct", help="control law (default %(default)s)")
    p.add_argument("--no-rct", action="store_true", help="RCT controller with the robust compensators off")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="controller option, e.g. --set gain_reading=literal --set g_tau=250,250,100 (repeatable)")
    p.add_argument("--control-rate", type=float, default=None, metavar="HZ",
                   help="control rate in Hz (default: the scenario's control_rate_hz on the lockstep clock, where "
                        "rctfc fly also sets the simulator's; on the fixed clock the profile's: 250 Hz rotors and "
                        "px4-actuators, 100 Hz attitude and rates)")
    add_alias(p, "--rate", "--control-rate", "control_rate", type=float)
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="fly only the first S seconds of the mission (short test variants)")
    add_key_arguments(p)  # MAVLink 2 signing key shared with the vehicle
    p.add_argument("--output", choices=PROFILES, default="rotors",
                   help="what is sent to the autopilot (rctfc/node/output.py): rotors (per-rotor commands, the "
                        "bundled simulator), px4-actuators (group-0 torques + thrust, PX4 <= 1.13), attitude "
                        "(SET_ATTITUDE_TARGET q + thrust), rates (SET_ATTITUDE_TARGET body rates + thrust); "
                        "default %(default)s")
    p.add_argument("--hover-throttle", type=float, default=None, metavar="T",
                   help="normalized thrust (0 < T < 1) that holds hover, for --output attitude|rates (default: "
                        "the vehicle's MPC_THR_HOVER or MOT_THST_HOVER)")
    p.add_argument("--metrics-from", type=float, default=None,
                   help="tracking metrics from this mission time on, s (default: the mission's, else 0)")
    add_vehicle_arguments(p)


def add_vehicle_arguments(p: argparse.ArgumentParser) -> None:
    """Clock and safety options for a vehicle that is not ours (issue 11; node/fixed_loop.py)."""
    p.add_argument("--clock", choices=("lockstep", "fixed"), default=None,
                   help="lockstep: one cycle per paired state (the bundled simulator); fixed: the control law's own "
                        "fixed-rate clock on asynchronous telemetry (real autopilots, --telemetry realistic). "
                        "Default: lockstep for --output rotors, else fixed")
    p.add_argument("--arm", action="store_true",
                   help="arm the vehicle (without it rctfc waits, setpoints streaming, for the pilot to arm; "
                        "rctfc fly arms the simulator it starts itself)")
    p.add_argument("--dry-run", action="store_true",
                   help="listen only: show the vehicle, its parameters and stream rates, the checks and what would "
                        "be sent, and send nothing (needs a link the vehicle speaks on first, e.g. udpin:)")
    p.add_argument("--fence-radius", type=float, default=None, metavar="M",
                   help="geofence: horizontal distance from the mission's first point, m (default: the mission's reach "
                        "+ 3 m); "
                        "a breach switches to LAND (fixed clock)")
    p.add_argument("--fence-height", type=float, default=None, metavar="M",
                   help="geofence: height above the mission's first point, m (default: the mission's + 3 m)")
    p.add_argument("--tilt-limit", type=float, default=None, metavar="DEG",
                   help="tilt limit, deg (default: the mission's limits.max_tilt + 15, at most 80); a breach "
                        "switches to LAND (fixed clock)")
    p.add_argument("--param-set", action="append", default=[], metavar="NAME=VALUE",
                   help="set a vehicle parameter before flying (PARAM_SET, confirmed by its PARAM_VALUE echo; "
                        "repeatable), e.g. GUID_OPTIONS=8 on ArduPilot")
    p.add_argument("--prestream", type=float, default=1.0, metavar="S",
                   help="stream setpoints this long before asking for OFFBOARD/GUIDED (fixed clock; default "
                        "%(default)s s)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_mission_argument(p)
    p.add_argument("--connect", default="udpout:127.0.0.1:14540", metavar="URL",
                   help="the vehicle, a pymavlink connection string (default %(default)s)")
    add_alias(p, "--link", "--connect", "connect")
    p.add_argument("--scenario", default=None,
                   help="scenario whose NOMINAL vehicle parameters the controller uses (default: the mission's "
                        "suggestion, else nominal); the true plant is never read")
    p.add_argument("--log-dir", default=None, metavar="DIR",
                   help="parent folder: the flight writes flight.tlog, flight.csv and run.json into a fresh "
                        "DIR/STAMP-MISSION-SCENARIO-CONTROLLER/ (default: no log)")
    p.add_argument("--log-folder", default=None, help=argparse.SUPPRESS)  # the exact folder (rctfc fly)
    add_alias(p, "--log", "--log-dir", "log_folder",
              note=" (--log named the folder itself; --log-dir DIR is its parent: each flight gets its own folder)")
    p.add_argument("--heartbeat-timeout", type=float, default=10.0, help="seconds to wait for the vehicle")
    p.add_argument("--stale-timeout", type=float, default=0.5,
                   help="no new state this long (wall s): report stale telemetry, hold the last command")
    p.add_argument("--lost-timeout", type=float, default=3.0,
                   help="no new state this long (wall s): give up, leave the vehicle safe, exit 3")
    p.add_argument("--spin-us", type=float, default=1000.0,
                   help="poll for the next state this long before sleeping, us (0: never; default %(default)s)")
    p.add_argument("--progress", action="store_true",
                   help="print machine-readable 'PROGRESS t_s duration_s error_m' lines (used by rctfc fly)")
    from rctfc.lifeline import add_exit_with_parent

    add_exit_with_parent(p)
    add_controller_arguments(p)


def parse_options(pairs: list[str], no_rct: bool) -> dict[str, str | bool]:
    opts: dict[str, str | bool] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise InputError(f"--set {pair!r}: expected KEY=VALUE (e.g. gain_reading=literal)")
        opts[key.strip()] = value.strip()
    if no_rct:
        opts["rct_enabled"] = False
    return opts


def build(args: argparse.Namespace):
    """Mission, nominal parameters, controller and run info from the parsed options."""
    from rctfc.control import make_controller
    from rctfc.mission import load_mission
    from sim.scenario import load_scenario

    mission = load_mission(resolve_mission(args))
    if args.duration is not None and args.duration <= 0:
        raise InputError(f"--duration: must be > 0 s, got {args.duration:g}")
    scenario = load_scenario(args.scenario or mission.scenario or "nominal")
    clock = clock_of(args)
    fixed_rate, fixed_options = FIXED_CLOCK_DEFAULTS[args.output]
    if args.control_rate is not None:
        rate = args.control_rate
    else:
        rate = fixed_rate if clock == "fixed" else scenario.control_rate_hz
    if rate <= 0:
        raise InputError(f"--control-rate: must be > 0 Hz, got {rate:g}")
    options = parse_options(args.set, args.no_rct)
    if clock == "fixed" and args.controller == "rct":
        for k, v in fixed_options.items():  # gains stable for the profile's default rate; --set wins
            options.setdefault(k, v)
    if args.no_rct and args.controller != "rct":
        raise InputError(f"--no-rct: only applies to --controller rct, not {args.controller}")
    if args.controller == "rct":
        from rctfc.control.tuning import stated_options

        options.setdefault("stages", rct_stages(args.output))
        stated = stated_options(scenario.sensors, scenario.disturbance, scenario.motor_tau_s)  # the data sheets
        for k, v in stated.items():
            options.setdefault(k, v)
    if args.hover_throttle is not None and not 0.0 < args.hover_throttle < 1.0:
        raise InputError(f"--hover-throttle: must be in (0, 1), got {args.hover_throttle:g}")
    controller = make_controller(args.controller, scenario.nominal, rate, **options)
    metrics_from = args.metrics_from
    if metrics_from is None:
        metrics_from = getattr(mission, "metrics_from_s", 0.0) or 0.0
    info = {
        "mission": str(mission.source), "mission_name": mission.name, "scenario_nominal": scenario.name,
        "controller": args.controller, "controller_options": {k: str(v) for k, v in options.items()},
        "rate_hz": rate, "metrics_from_s": metrics_from, "output": args.output, "control_clock": clock,
        "max_error_m": mission.max_error_m,
        "controller_auto_tuned": {k: str(v) for k, v in getattr(controller, "auto_tuned", {}).items()},
    }
    return mission, scenario, controller, metrics_from, info


def clock_of(args: argparse.Namespace) -> str:
    """--clock, else fixed for real-autopilot profiles and for the simulator's realistic telemetry (fly)."""
    if args.clock:
        return args.clock
    realistic = getattr(args, "telemetry", "paired") == "realistic"
    return "lockstep" if args.output == "rotors" and not realistic else "fixed"


def safety_limits(args: argparse.Namespace, mission):
    """Geofence and tilt limit from the flags, else from the mission (node/safety.py)."""
    import math

    from rctfc.node.fixed_loop import fence_from_trajectory
    from rctfc.node.safety import Limits

    for name in ("fence_radius", "fence_height", "tilt_limit"):
        v = getattr(args, name)
        if v is not None and not (math.isfinite(v) and v > 0):
            raise InputError(f"--{name.replace('_', '-')}: must be a number > 0, got {v:g}")
    if args.tilt_limit is not None and args.tilt_limit >= 90:
        raise InputError(f"--tilt-limit: must be < 90 deg, got {args.tilt_limit:g}")
    radius, height = (args.fence_radius, args.fence_height)
    if radius is None or height is None:
        r, h = fence_from_trajectory(mission.trajectory)
        radius, height = radius or r, height or h
    tilt = args.tilt_limit
    tilt_rad = math.radians(tilt) if tilt is not None else min(mission.limits.max_tilt_rad + math.radians(15),
                                                                math.radians(80))
    return Limits(radius, height, tilt_rad)


def run(args: argparse.Namespace) -> int:
    from rctfc.node.offboard import NodeConfig

    mission, scenario, controller, metrics_from, info = build(args)
    if not 0 < args.stale_timeout < args.lost_timeout:
        raise InputError("--stale-timeout and --lost-timeout: need 0 < stale < lost, got "
                         f"{args.stale_timeout:g} and {args.lost_timeout:g}")
    check_link_url(args.connect, "--connect")
    key = key_from_options(args, "rctfc control")
    log_dir = writable_folder(args.log_folder, "--log") if args.log_folder else None
    if log_dir is None and args.log_dir:
        log_dir = flight_folder(args.log_dir, mission.name, scenario.name, controller_label(args))
        print(f"rctfc control: log {log_dir}", flush=True)
    cfg = NodeConfig(link_url=args.connect, heartbeat_timeout_s=args.heartbeat_timeout, metrics_from_s=metrics_from,
                     stale_s=args.stale_timeout, lost_s=args.lost_timeout, spin_s=max(0.0, args.spin_us) * 1e-6,
                     signing_key=key, log_dir=log_dir, run_info={**info, "link": args.connect},
                     progress=_print_progress if args.progress else None, rate_hz=info["rate_hz"],
                     ground_start=mission.start == "ground")
    from rctfc.node.vehicle_info import parse_param_sets

    setup = OutputSetup(args.output, scenario.nominal, args.hover_throttle, parse_param_sets(args.param_set))
    if not 0 <= args.prestream <= 30:
        raise InputError(f"--prestream: must be within 0..30 s, got {args.prestream:g}")
    fixed = None
    if info["control_clock"] == "fixed":
        fixed = {"rate_hz": info["rate_hz"], "mass_kg": scenario.nominal.mass_kg, "g_m_s2": scenario.nominal.g_m_s2,
                 "prestream_s": args.prestream, "limits": safety_limits(args, mission)}
    if args.dry_run:
        from rctfc.node.dry_run import dry_run

        return dry_run(cfg, setup, mission, fixed, args.arm, args.duration)
    return fly_node(cfg, controller, mission.trajectory, max_time_s=args.duration, setup=setup, arm=args.arm,
                    fixed=fixed, exit_with_parent=args.exit_with_parent)


def controller_label(args: argparse.Namespace) -> str:
    """The controller as folder names and summaries say it: rct, rct-norct, pid, se3."""
    return args.controller + ("-norct" if args.no_rct else "")


def _print_progress(t_s: float, duration_s: float, err_m: float) -> None:
    try:
        print(f"PROGRESS {t_s:.3f} {duration_s:.3f} {err_m:.5f}", flush=True)
    except BrokenPipeError:
        pass  # the reader (rctfc fly) is gone: --exit-with-parent stops us; never lose the flight for it


class OutputSetup:
    """The output profile and what it needs, resolved against the vehicle once connected."""

    def __init__(self, profile: str = "rotors", nominal=None, hover_throttle: float | None = None,
                 param_sets: dict[str, float] | None = None) -> None:
        self.profile, self.nominal, self.hover_flag = profile, nominal, hover_throttle
        self.param_sets = param_sets or {}

    def apply(self, node) -> None:
        """Check that the vehicle takes the profile, read what it needs, install the output stage."""
        from rctfc.node.modes import check_profile
        from rctfc.node.output import make_output
        from rctfc.node.vehicle_info import HOVER_PARAMS, check_guided_thrust, hover_from_params, read_params

        check_profile(node.modes, self.profile)
        if self.param_sets:
            from rctfc.node.vehicle_info import set_params

            set_params(node, self.param_sets)
        if self.profile in ("rotors", "px4-actuators"):
            node.output = make_output(self.profile, node.controller, self.nominal)
            return
        info = node.info
        wanted = [n for n in (HOVER_PARAMS.get(info.autopilot),) if n and self.hover_flag is None]
        if info.autopilot == 3:
            wanted.append("GUID_OPTIONS")
        if wanted:
            info.params.update(read_params(node, [n for n in wanted if n not in info.params]))
        check_guided_thrust(info, self.profile)
        hover, source = hover_from_params(info, self.hover_flag)
        node.events.append(f"output {self.profile}: hover throttle {hover:.4f} from {source}")
        node.output = make_output(self.profile, node.controller, self.nominal, hover, info.autopilot)


def fly_node(cfg, controller, trajectory, max_time_s: float | None = None, quiet: bool = False,
             setup: OutputSetup | None = None, arm: bool = True, fixed: dict | None = None,
             exit_with_parent: bool = False) -> int:
    """Connect, arm, fly, leave safe. Returns the exit code (rctfc.errors: 0 flown, 3 no link, 4 failsafe
    or crash, 5 left OFFBOARD, 70 internal error, 130 interrupted, 128 + N on signal N)."""
    from rctfc.node.offboard import OffboardNode

    node = OffboardNode(cfg, controller, trajectory, max_time_s)
    stop_signal: list[int] = []

    def on_term(signum, frame):
        if not stop_signal:  # once: a second signal must not cut the landing short
            stop_signal.append(signum)
            raise KeyboardInterrupt

    # SIGINT too, explicitly: a parent that started us in the background may have left it ignored.
    old = {s: signal.signal(s, on_term) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    if exit_with_parent:
        from rctfc.lifeline import watch_parent

        watch_parent()
    code, outcome = EXIT_INTERNAL, "internal error"
    loop = None
    try:
        node.connect()
        if setup is not None:
            setup.apply(node)
        if fixed is None:
            node.arm_and_offboard(arm)
            node.run()
        else:
            from rctfc.node.fixed_loop import FixedRateLoop

            loop = FixedRateLoop(node, arm=arm, quiet=quiet, **fixed)
            loop.request_streams()
            loop.run()
        code, outcome = 0, "flown"
    except KeyboardInterrupt:
        sig = stop_signal[0] if stop_signal else signal.SIGINT
        code = EXIT_INTERRUPTED if sig == signal.SIGINT else 128 + sig
        outcome = "interrupted" if sig == signal.SIGINT else f"interrupted ({signal.Signals(sig).name})"
    except RctfcError as e:
        code, outcome = e.exit_code, f"error: {e}"
        from rctfc.lifeline import parent_gone

        if exit_with_parent and parent_gone():  # the simulator stopped with the parent: interrupted
            stop_signal.append(signal.SIGTERM)  # the watcher's own SIGTERM, due now, must not cut this short
            code, outcome = 128 + signal.SIGTERM, f"interrupted (SIGTERM; parent gone: {e})"
        _say(f"rctfc control: error: {e}", sys.stderr)
    except Exception as e:  # a bug: its own outcome and exit code, the vehicle still left safe
        code, outcome = EXIT_INTERNAL, f"internal error: {type(e).__name__}: {e}"
        _say(f"rctfc control: internal error: {traceback.format_exc()}", sys.stderr)
    finally:
        stop_signal.append(0)  # signals from now on are ignored: leaving the vehicle safe is not cut short
        if loop is not None:
            node.extra_summary["clock"] = loop.summary()
        summary = node.finish(outcome, code)
        for s, h in old.items():
            signal.signal(s, h)
    if not quiet:
        from rctfc.node.flightlog import format_tracking

        tr = summary["tracking"]
        rms, mx = format_tracking(tr)
        _say(f"rctfc control: done ({outcome}); scenario {cfg.run_info.get('scenario_nominal')}; "
             f"{summary['flown_s']:.2f} s, {summary['control_cycles']} cycles; "
             f"RMS {rms}; max {mx}; saturation {tr['saturation_s']:.3f} s; failsafes {summary['failsafes']}")
    return code


def _say(text: str, stream=None) -> None:
    """print that survives a reader that has gone (rctfc fly killed): the reports are already written."""
    try:
        print(text, file=stream or sys.stdout, flush=True)
    except BrokenPipeError:
        pass
