"""`rctfc sim` / `python -m sim`: run the bundled quadrotor simulator as an autopilot on a MAVLink link."""

from __future__ import annotations

import argparse
import json
import signal
import sys

from rctfc.cliargs import add_alias, check_link_url, check_positive
from rctfc.errors import InputError
from rctfc.link import GCS_POLICIES, LinkCounters, add_key_arguments, key_from_options, parse_host_port
from sim.telemetry import Home


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default="nominal", help="scenario name (sim/scenarios/NAME.yaml) or path")
    p.add_argument("--link", default="udpin:127.0.0.1:14540",
                   help="controller link, a pymavlink connection string (default %(default)s)")
    p.add_argument("--gcs", action="append", default=[], metavar="URL",
                   help="ground station / dashboard output, e.g. udpout:127.0.0.1:14550 (repeatable)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--lockstep", dest="lockstep", action="store_true", default=True,
                       help="advance one control period per controller command (default)")
    clock.add_argument("--realtime", dest="lockstep", action="store_false", help="pace steps by the wall clock")
    p.add_argument("--speed", type=float, default=None,
                   help="with --realtime: sim seconds per wall second (default 1)")
    p.add_argument("--duration", type=float, default=None, help="stop after this much sim time (s)")
    p.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4",
                   help="autopilot personality: heartbeat, modes, parameters, setpoint rules (default %(default)s)")
    p.add_argument("--mixer", choices=("passthrough", "quad-plus"), default="passthrough",
                   help="SET_ACTUATOR_CONTROL_TARGET group 0: per-rotor commands c_i in [0, 1] (passthrough, the "
                        "rotors profile) or PX4 <= 1.13 roll/pitch/yaw/thrust through a quad + mixer (quad-plus)")
    p.add_argument("--param-set", dest="param_set", action="append", default=[], metavar="NAME=VALUE",
                   help="start value of a parameter of the personality, e.g. --param-set GUID_OPTIONS=8 (repeatable)")
    p.add_argument("--telemetry", choices=("paired", "realistic"), default="paired",
                   help="paired: ATTITUDE_QUATERNION + LOCAL_POSITION_NED every control period, one stamp (exact, "
                        "lockstep); realistic (needs --realtime): each stream at the autopilot's own rate and "
                        "stamps, SET_MESSAGE_INTERVAL changes them, the scenario's link latency and jitter")
    p.add_argument("--system-id", type=int, default=1, help="MAVLink system id (default %(default)s)")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's random seed")
    p.add_argument("--control-rate", type=int, default=None, metavar="HZ",
                   help="override the scenario's control_rate_hz (must divide physics_rate_hz)")
    p.add_argument("--home", default="47.397742,8.545594,488.0", help="LAT,LON,ALT of the local origin")
    p.add_argument("--link-timeout", type=float, default=0.5,
                   help="lockstep: armed with no command this long (wall s) -> free running (default %(default)s)")
    p.add_argument("--spin-us", type=float, default=1000.0,
                   help="lockstep: poll for the command this long before sleeping, us (0: never; default %(default)s)")
    p.add_argument("--stream-rate", action="append", default=[], metavar="MESSAGE=HZ",
                   help="telemetry stream rate, e.g. --stream-rate ATTITUDE=50 (0 disables; repeatable; sim time)")
    add_alias(p, "--rate", "--stream-rate", "stream_rate", append=True)
    add_key_arguments(p)
    p.add_argument("--controller-peer", default=None, metavar="HOST:PORT",
                   help="serve only the controller at this address (default: the first one whose HEARTBEAT arrives)")
    p.add_argument("--controller-sysid", type=int, default=None, metavar="ID",
                   help="serve only a controller with this MAVLink system id (default: the first one's)")
    p.add_argument("--gcs-policy", choices=tuple(GCS_POLICIES), default="observe",
                   help="what --gcs ground stations may do: observe (telemetry; commands refused) or command "
                        "(also arm/disarm, mode, land; never rotor commands) (default %(default)s)")
    p.add_argument("--drop", type=float, default=0.0, metavar="P",
                   help="fault injection: drop each controller-link datagram, either way, with probability P")
    p.add_argument("--report", default=None, metavar="PATH", help="write a JSON run report here on exit")
    p.add_argument("--truth", default=None, metavar="PATH",
                   help="write the TRUE plant state of every control step here (CSV, sim time; rctfc fly uses it "
                        "for true-state tracking errors)")
    from rctfc.lifeline import add_exit_with_parent

    add_exit_with_parent(p)


def check_seed(seed: int | None) -> None:
    """--seed: None or 0 .. MAX_SEED (InputError otherwise)."""
    from sim.scenario import MAX_SEED

    if seed is not None and not 0 <= seed <= MAX_SEED:
        raise InputError(f"--seed: {seed} is out of range (allowed: an integer 0 .. {MAX_SEED})")


def _parse_home(text: str) -> Home:
    try:
        lat, lon, alt = (float(x) for x in text.split(","))
    except ValueError:
        raise InputError(f"--home: expected LAT,LON,ALT in degrees and metres, got {text!r}") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise InputError(f"--home: latitude must be in [-90, 90] and longitude in [-180, 180], got {text!r}")
    return Home(lat, lon, alt)


def _parse_rates(pairs: list[str]) -> dict[str, float]:
    from sim.streams import DEFAULT_RATES_HZ

    rates = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        name = name.strip().upper()
        if not sep or name not in DEFAULT_RATES_HZ:
            raise InputError(f"--stream-rate {pair!r}: expected MESSAGE=HZ with MESSAGE one of "
                             f"{', '.join(DEFAULT_RATES_HZ)}")
        try:
            hz = float(value)
        except ValueError:
            hz = -1.0
        if not 0.0 <= hz <= 1000.0:
            raise InputError(f"--stream-rate {pair!r}: HZ must be a number in [0, 1000] (0 disables the stream)")
        rates[name] = hz
    return rates


def check_input(args: argparse.Namespace) -> None:
    """Everything that can be refused before a scenario is loaded or a socket opened."""
    if args.speed is not None and args.lockstep:
        raise InputError(f"--speed {args.speed:g}: only with --realtime (lockstep runs as fast as the controller "
                         "answers)")
    check_positive(args.speed, "--speed", "(sim seconds per wall second)")
    check_positive(args.duration, "--duration", "s of sim time")
    check_seed(args.seed)
    if args.telemetry == "realistic" and args.lockstep:
        raise InputError("--telemetry realistic: real autopilots stream on their own clock; needs --realtime "
                         "(lockstep runs on paired telemetry)")
    if args.mixer == "quad-plus" and args.autopilot != "px4":
        raise InputError("--mixer quad-plus: offboard actuator controls are PX4's (<= 1.13); ArduPilot never "
                         "accepted them (allowed: --autopilot px4, or --mixer passthrough)")
    check_link_url(args.link, "--link")
    for url in args.gcs:
        check_link_url(url, "--gcs")


def apply_control_rate(scenario, rate_hz: float | None, lockstep: bool):  # noqa: ANN001, ANN201 (sim.scenario)
    """The scenario with `--control-rate` applied; refuses a rate the simulator cannot step at."""
    from dataclasses import replace

    if rate_hz is not None:
        if rate_hz != int(rate_hz) or rate_hz <= 0 or scenario.physics_rate_hz % int(rate_hz):
            ok = [str(r) for r in (1000, 500, 250, 200, 100) if r <= scenario.physics_rate_hz
                  and not scenario.physics_rate_hz % r]
            raise InputError(f"--control-rate {rate_hz:g}: must be a whole number of Hz that divides the scenario's "
                             f"physics_rate_hz ({scenario.physics_rate_hz} Hz)"
                             + (f", e.g. {', '.join(ok)}" if ok else ""))
        scenario = replace(scenario, control_rate_hz=int(rate_hz))
    if lockstep and scenario.control_rate_hz > 1000:
        raise InputError(f"{scenario.name}: control_rate_hz: {scenario.control_rate_hz} is too fast for lockstep "
                         "(allowed: <= 1000 Hz, commands are matched by millisecond time stamps)")
    return scenario


def run(args: argparse.Namespace) -> int:
    from sim.params import parse_param_overrides
    from sim.scenario import load_scenario
    from sim.server import SimOptions, SimServer

    check_input(args)
    if not 0.0 <= args.drop < 1.0:
        raise InputError(f"--drop: a probability in [0, 1), got {args.drop:g}")
    if not 1 <= args.system_id <= 255:
        raise InputError(f"--system-id: must be in 1..255, got {args.system_id}")
    if args.controller_sysid is not None and not 1 <= args.controller_sysid <= 255:
        raise InputError(f"--controller-sysid: must be in 1..255, got {args.controller_sysid}")
    peer = parse_host_port(args.controller_peer, "--controller-peer") if args.controller_peer else None
    key = key_from_options(args, "rctfc sim")
    scenario = load_scenario(args.scenario)
    from dataclasses import replace

    if args.seed is not None:
        scenario = replace(scenario, seed=args.seed)
    scenario = apply_control_rate(scenario, args.control_rate, args.lockstep)
    if scenario.sensor_jitter_s > 0 and args.telemetry != "realistic":
        print(f"rctfc sim: note: {scenario.name}: transport.sensor_jitter_s applies only with --telemetry realistic",
              file=sys.stderr)
    state_rates = [n for n in _parse_rates(args.stream_rate) if n in ("ATTITUDE_QUATERNION", "LOCAL_POSITION_NED")]
    if state_rates and args.telemetry != "realistic":
        print(f"rctfc sim: note: --stream-rate {', '.join(state_rates)}: the controller link gets the paired state "
              "every control period; these rates apply there only with --telemetry realistic (ground stations: "
              "always)", file=sys.stderr)
    options = SimOptions(link_url=args.link, gcs_urls=args.gcs, lockstep=args.lockstep, speed=args.speed or 1.0,
                         duration_s=args.duration, system_id=args.system_id, home=_parse_home(args.home),
                         link_timeout_s=args.link_timeout, spin_s=max(0.0, args.spin_us) * 1e-6,
                         stream_rates_hz=_parse_rates(args.stream_rate), drop_p=args.drop, autopilot=args.autopilot,
                         mixer=args.mixer, telemetry=args.telemetry, params=parse_param_overrides(args.param_set),
                         signing_key=key, controller_peer=peer, controller_sysid=args.controller_sysid,
                         gcs_policy=args.gcs_policy,
                         truth_path=args.truth)
    server = SimServer(scenario, options)

    def stop(signum, frame):
        server.stop_requested = True

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    if args.exit_with_parent:
        from rctfc.lifeline import watch_parent

        watch_parent()
    ctrl = server.controller.link
    clock = "lockstep" if args.lockstep else "realtime"
    print(f"rctfc sim: scenario={scenario.name} autopilot={args.autopilot} clock={clock} telemetry={args.telemetry} "
          f"link={ctrl.url} controller-connect={ctrl.local_url} "
          f"gcs={','.join(o.link.url for o in server.outputs[1:]) or '-'}", flush=True)
    try:
        server.run()
    finally:
        rep = server.report()  # the state as the run left it, before close() disarms
        server.close()
        for s, h in old.items():
            signal.signal(s, h)
        if args.report:  # first: a print to a reader that has gone must not lose it
            with open(args.report, "w") as f:
                json.dump(rep, f, indent=2)
        try:
            c = rep["counters"]
            print(f"rctfc sim: stopped at t={rep['sim_time_s']:.3f} s after {c['steps']} steps in "
                  f"{rep['wall_time_s']:.2f} s wall; resends={c['resends']} stale={c['stale_commands']} "
                  f"late={c['late']} rejected={sum(v for k, v in c.items() if k.startswith('rejected'))} "
                  f"failsafes={rep['failsafes']} crash={rep['crash'] or 'no'}", flush=True)
            drops = {k: v for k, v in rep["link_counters"].items() if k in LinkCounters.DROP_REASONS and v}
            print(f"rctfc sim: link input dropped: {' '.join(f'{k}={v}' for k, v in drops.items()) or 'none'}",
                  flush=True)
        except BrokenPipeError:
            pass
    return 0


def main(argv: list[str] | None = None) -> int:
    from rctfc.cli import main as rctfc_main

    return rctfc_main(["sim", *(sys.argv[1:] if argv is None else argv)])
