"""What the controller learns about a vehicle before it flies: parameters, version, stream rates.

Active reads (normal start): PARAM_REQUEST_READ per name, answered by PARAM_VALUE (the parameter
protocol: an unknown name gets no answer, so a timeout means "not there"). Passive observation
(`--dry-run`, which sends nothing): only what the vehicle streams or answers to others on the link.
`hover_from_params` and `check_guided_thrust` decide with what was read; I/O goes through the node.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from rctfc.errors import RctfcError

MAV_AUTOPILOT_PX4 = 12
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
AUTOPILOT_NAMES = {MAV_AUTOPILOT_PX4: "PX4", MAV_AUTOPILOT_ARDUPILOTMEGA: "ArduPilot"}
HOVER_PARAMS = {MAV_AUTOPILOT_PX4: "MPC_THR_HOVER", MAV_AUTOPILOT_ARDUPILOTMEGA: "MOT_THST_HOVER"}
MAV_PARAM_TYPE_REAL32 = 9
GUID_OPTIONS_THRUST_BIT = 8  # ArduPilot GUID_OPTIONS bit 3: SET_ATTITUDE_TARGET thrust is thrust, not climb rate


class PreflightError(RctfcError):
    """The vehicle is not ready or not set up for this flight; nothing was armed or commanded."""

    exit_code = 2


@dataclass
class VehicleInfo:
    autopilot: int | None = None  # MAV_AUTOPILOT of the vehicle's HEARTBEAT
    version: str | None = None  # from AUTOPILOT_VERSION.flight_sw_version
    params: dict[str, float] = field(default_factory=dict)
    rates_hz: dict[str, float] = field(default_factory=dict)  # measured stream rates

    @property
    def autopilot_name(self) -> str:
        return AUTOPILOT_NAMES.get(self.autopilot, f"MAV_AUTOPILOT {self.autopilot}")


def format_version(sw: int) -> str:
    """flight_sw_version: major.minor.patch in the top three bytes, release type in the lowest."""
    return f"{(sw >> 24) & 0xFF}.{(sw >> 16) & 0xFF}.{(sw >> 8) & 0xFF}"


def observe(info: VehicleInfo, m) -> None:
    """Take what a message tells about the vehicle (passive)."""
    mtype = m.get_type()
    if mtype == "PARAM_VALUE":
        info.params[m.param_id.rstrip("\x00") if isinstance(m.param_id, str) else m.param_id] = float(m.param_value)
    elif mtype == "AUTOPILOT_VERSION":
        info.version = format_version(m.flight_sw_version)


def read_params(node, names: list[str], timeout_s: float = 1.5, retries: int = 2) -> dict[str, float]:
    """PARAM_REQUEST_READ each name; returns those answered (an absent parameter gets no answer)."""
    got: dict[str, float] = {}
    for _ in range(retries):
        missing = [n for n in names if n not in got]
        if not missing:
            break
        for name in missing:
            node.link.send(node.link.mav.param_request_read_encode(node.target_system, 1, name.encode(), -1))
        deadline = time.monotonic() + timeout_s / retries
        while time.monotonic() < deadline and any(n not in got for n in missing):
            for m in node.link.recv(0.05):
                if m.get_type() == "PARAM_VALUE":
                    pid = m.param_id.rstrip("\x00")
                    if pid in names:
                        got[pid] = float(m.param_value)
                node._on_other(m)
    return got


def parse_param_sets(pairs: list[str]) -> dict[str, float]:
    """--param-set NAME=VALUE pairs -> {NAME: value}; InputError (exit 2) on a bad pair."""
    from rctfc.errors import InputError

    out = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        name = name.strip()
        try:
            v = float(value)
        except ValueError:
            v = math.nan
        if not sep or not name or len(name) > 16 or not math.isfinite(v):
            raise InputError(f"--param-set {pair!r}: expected NAME=NUMBER with a parameter name of at most 16 "
                             "characters (e.g. GUID_OPTIONS=8)")
        out[name] = v
    return out


def set_params(node, values: dict[str, float], timeout_s: float = 1.5) -> None:
    """PARAM_SET each value and check the PARAM_VALUE echo (the protocol's confirmation); a vehicle that
    answers with another value refused it (PreflightError). Integers travel cast to float (ArduPilot's and
    the simulator's C-cast encoding; PX4's bytewise encoding of INT32 is not supported here)."""
    for name, value in values.items():
        ptype = MAV_PARAM_TYPE_REAL32
        for _ in range(3):
            node.link.send(node.link.mav.param_set_encode(node.target_system, 1, name.encode(), value, ptype))
            echo = _wait_param(node, name, timeout_s / 3)
            if echo is not None:
                if abs(echo - value) > 1e-6 * max(1.0, abs(value)):
                    raise PreflightError(f"--param-set {name}={value:g}: the vehicle kept {name} = {echo:g}; see its "
                                         "STATUSTEXT: " + "; ".join(node.events[-1:]))
                node.info.params[name] = echo
                node.events.append(f"parameter {name} set to {echo:g}")
                break
        else:
            raise PreflightError(f"--param-set {name}: no PARAM_VALUE answer (no such parameter?)")


def _wait_param(node, name: str, timeout_s: float) -> float | None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for m in node.link.recv(0.05):
            node._on_other(m)
            if m.get_type() == "PARAM_VALUE" and m.param_id.rstrip("\x00") == name:
                return float(m.param_value)
    return None


def hover_from_params(info: VehicleInfo, flag: float | None) -> tuple[float, str]:
    """(T_hover, where it came from): the flag wins; else the autopilot's hover parameter."""
    if flag is not None:
        return flag, "--hover-throttle"
    name = HOVER_PARAMS.get(info.autopilot)
    value = info.params.get(name) if name else None
    if value is None or not 0.0 < value < 1.0:
        seen = f"{name} = {value:g}" if value is not None else f"{name or 'a hover-throttle parameter'} not read"
        raise PreflightError(f"hover throttle unknown ({seen}; {info.autopilot_name}): give --hover-throttle T "
                             "with 0 < T < 1 (the normalized thrust that holds hover)")
    return value, name


def check_guided_thrust(info: VehicleInfo, profile: str) -> None:
    """ArduPilot reads SET_ATTITUDE_TARGET.thrust as a climb rate unless GUID_OPTIONS bit 3 is set."""
    if info.autopilot != MAV_AUTOPILOT_ARDUPILOTMEGA or profile not in ("attitude", "rates"):
        return
    opts = info.params.get("GUID_OPTIONS")
    if opts is None:
        raise PreflightError(f"--output {profile}: ArduPilot parameter GUID_OPTIONS not read; set bit 3 "
                             "(value 8, 'SetAttitudeTarget interprets Thrust As Thrust') and retry")
    if not int(opts) & GUID_OPTIONS_THRUST_BIT:
        raise PreflightError(f"--output {profile}: ArduPilot GUID_OPTIONS = {int(opts)} lacks bit 3 (value 8): the "
                             "vehicle would read our thrust as a climb rate; set GUID_OPTIONS to "
                             f"{int(opts) | GUID_OPTIONS_THRUST_BIT} and retry")
