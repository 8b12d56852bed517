"""`rctfc control --dry-run`: look at a vehicle without touching it. Sends NOTHING.

It listens for `DRY_RUN_LISTEN_S` on the link (so the vehicle, or a router such as MAVProxy's `--out`,
must speak first: `udpin:` or serial; a `udpout:` link hears nothing until we speak, and a dry run
never does), then prints what it learnt (autopilot type and version from HEARTBEAT and any
AUTOPILOT_VERSION on the link, parameters seen in PARAM_VALUE, armed state and mode, stream rates),
the preflight checks of a real start, and the messages a real start would send. Exit 0 when every
check passes, 2 when one fails, 3 when no vehicle was heard.
"""

from __future__ import annotations

import time

from rctfc.errors import InputError, LinkError
from rctfc.link import open_link
from rctfc.node.fixed_loop import WARN_RATE_FRACTION, requested_rates
from rctfc.node.modes import check_profile, decode, modes_for
from rctfc.node.offboard import LAND_DETECTOR_RATE_HZ
from rctfc.node.vehicle_info import (
    HOVER_PARAMS,
    PreflightError,
    VehicleInfo,
    check_guided_thrust,
    hover_from_params,
    observe,
)

DRY_RUN_LISTEN_S = 3.0
NAMES = {31: "ATTITUDE_QUATERNION", 32: "LOCAL_POSITION_NED"}


def listen(url: str, seconds: float, signing_key: bytes | None = None) -> tuple[VehicleInfo, dict, dict[str, int]]:
    """Receive only, for `seconds`: (vehicle info, last vehicle HEARTBEAT fields, message counts)."""
    link = open_link(url, 1, 191, signing_key)
    info, hb, counts = VehicleInfo(), {}, {}
    try:
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            for m in link.recv(min(0.1, left)):
                mtype = m.get_type()
                counts[mtype] = counts.get(mtype, 0) + 1
                if mtype == "HEARTBEAT" and m.get_srcComponent() == 1 and m.autopilot != 8:
                    info.autopilot = m.autopilot
                    hb = {"system": m.get_srcSystem(), "armed": bool(m.base_mode & 128), "custom_mode": m.custom_mode}
                observe(info, m)
    finally:
        link.close()
    return info, hb, counts


def dry_run(cfg, setup, mission, fixed: dict | None, arm: bool, max_time_s: float | None,
            seconds: float = DRY_RUN_LISTEN_S) -> int:
    if cfg.link_url.startswith("udpout:"):
        raise InputError(f"--dry-run: link {cfg.link_url} hears nothing until we speak, and a dry run sends nothing: "
                         "use a link the vehicle speaks on first (udpin:HOST:PORT with the vehicle or MAVProxy "
                         "--out sending there, or a serial port)")
    info, hb, counts = listen(cfg.link_url, seconds, cfg.signing_key)
    if not hb:
        raise LinkError(f"--dry-run: no autopilot HEARTBEAT on {cfg.link_url} in {seconds:g} s")
    modes = modes_for(info.autopilot)
    profile = setup.profile
    for name in NAMES.values():
        info.rates_hz[name] = counts.get(name, 0) / seconds
    version = info.version or "(version not seen: AUTOPILOT_VERSION is sent on request only)"
    lines = [f"vehicle  system {hb['system']}, {info.autopilot_name} {version}",
             f"state    {'ARMED' if hb['armed'] else 'disarmed'}, mode {decode(modes, hb['custom_mode'])}",
             "params   " + (", ".join(f"{k}={v:g}" for k, v in sorted(info.params.items())) or "none seen "
                            "(a real start reads them with PARAM_REQUEST_READ)")]
    checks: list[tuple[bool, str]] = []

    def check(fn, ok_text: str) -> None:
        try:
            fn()
            checks.append((True, ok_text))
        except (PreflightError, InputError) as e:
            checks.append((False, str(e)))

    check(lambda: check_profile(modes, profile), f"{modes.name} takes --output {profile}")
    if profile in ("attitude", "rates"):
        hover_name = HOVER_PARAMS.get(info.autopilot)
        check(lambda: hover_from_params(info, setup.hover_flag), "hover throttle known")
        check(lambda: check_guided_thrust(info, profile), "thrust is thrust (GUID_OPTIONS bit 3)"
              if info.autopilot == 3 else "thrust normalized by the hover throttle")
    rate = fixed["rate_hz"] if fixed else cfg.rate_hz
    want = requested_rates(rate) if fixed else {}
    for mid, name in NAMES.items():
        got = info.rates_hz[name]
        need = want.get(mid)
        if got == 0:
            checks.append((False, f"{name}: not streaming" + (" (no position estimate)" if mid == 32 else "")))
        elif need is not None and got < WARN_RATE_FRACTION * need:
            checks.append((False, f"{name} at {got:.1f} Hz, a real start asks {need:g} Hz (SET_MESSAGE_INTERVAL); "
                                  "it must reach at least half"))
        else:
            checks.append((True, f"{name} at {got:.1f} Hz"))
    lines.append("checks")
    lines += [f"  [{'ok' if ok else 'FAIL'}] {text}" for ok, text in checks]
    duration = mission.trajectory.duration_s if max_time_s is None else min(max_time_s, mission.trajectory.duration_s)
    msg = {"rotors": "SET_ACTUATOR_CONTROL_TARGET (per-rotor c_i)",
           "px4-actuators": "SET_ACTUATOR_CONTROL_TARGET group 0 (roll, pitch, yaw, thrust)",
           "attitude": "SET_ATTITUDE_TARGET (q^r + thrust)", "rates": "SET_ATTITUDE_TARGET (body rates + thrust)"}
    would = ["HEARTBEAT (onboard controller, 1 Hz)"]
    if fixed:
        would += [f"COMMAND_LONG SET_MESSAGE_INTERVAL {NAMES[k]} at {v:g} Hz" for k, v in want.items()]
        would.append("TIMESYNC requests (4 Hz)")
    if cfg.ground_start and cfg.run_info.get("controller") == "rct":  # OffboardNode.request_land_detector
        would.append(f"COMMAND_LONG SET_MESSAGE_INTERVAL EXTENDED_SYS_STATE at {LAND_DETECTOR_RATE_HZ:g} Hz (a ground "
                     "start with the RCT: its ground hold ends at the land detector's report; the default rate "
                     "asked back at the end)")
    if profile in ("attitude", "rates") and setup.hover_flag is None:
        would.append(f"PARAM_REQUEST_READ {hover_name}" + (", GUID_OPTIONS" if info.autopilot == 3 else ""))
    if fixed:
        would.append(f"{msg[profile]} at {rate:g} Hz holding the mission start for {fixed['prestream_s']:g} s")
    would.append("COMMAND_LONG ARM_DISARM arm" if arm else "nothing until the pilot arms (no --arm)")
    would.append(f"COMMAND_LONG DO_SET_MODE {modes.offboard_name} {modes.offboard}")
    would.append(f"{msg[profile]} at {rate:g} Hz for {duration:g} s of mission")
    if fixed:
        would.append(f"on a breach of {fixed['limits'].describe()}: DO_SET_MODE LAND {modes.land}")
    would.append(f"at the end or on Ctrl-C: DO_SET_MODE LAND {modes.land} (or disarm on the ground)")
    lines.append("would send (nothing was sent)")
    lines += [f"  {w}" for w in would]
    print("rctfc control --dry-run\n" + "\n".join(lines), flush=True)
    return 0 if all(ok for ok, _ in checks) else 2
