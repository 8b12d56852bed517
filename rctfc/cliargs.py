"""One flag vocabulary for every `rctfc` subcommand (README "Command-line conventions").

- The mission is the first positional argument (`rctfc fly|control|compare MISSION`).
- `--log-dir DIR` is the parent folder: each flight writes a fresh `DIR/STAMP-MISSION-SCENARIO-CONTROLLER/`.
- `--control-rate HZ` is the control loop rate, `--stream-rate MESSAGE=HZ` a telemetry stream rate,
  `--refresh HZ` the dashboard's redraw rate, `--out DIR` (`-o`) every output folder or file.
- Old spellings stay for one release as deprecated aliases: they work and print one warning line on stderr.
- Every `--help` shows the defaults and an example.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import re
import sys
from datetime import datetime
from pathlib import Path


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Shows `(default: X)` after every option that has a meaningful default (not None/False/[]),
    unless its help already says it; keeps the description and epilog (examples) as written."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.help == argparse.SUPPRESS or "default" in text or action.nargs == 0:  # flags: no value
            return text
        d = action.default
        if d is None or d is False or d == [] or d is argparse.SUPPRESS or isinstance(action, argparse._VersionAction):
            return text
        if action.option_strings or action.nargs in ("?", "*"):
            text += " (default: %(default)s)"
        return text


def warn_deprecated(old: str, new: str, note: str = "") -> None:
    print(f"rctfc: warning: {old} is deprecated and goes in the next release; use {new}{note}",
          file=sys.stderr, flush=True)


class DeprecatedAlias(argparse.Action):
    """An old spelling of an option: stores like the new one (same dest) and warns once on stderr."""

    def __init__(self, option_strings, dest, new: str, note: str = "", append: bool = False, **kwargs):
        self.new, self.note, self.append = new, note, append
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        warn_deprecated(option_string or self.option_strings[0], self.new, self.note)
        if self.append:
            setattr(namespace, self.dest, [*(getattr(namespace, self.dest, None) or []), values])
        else:
            setattr(namespace, self.dest, values)


def add_alias(p: argparse.ArgumentParser, old: str, new: str, dest: str, note: str = "", append: bool = False,
              **kwargs) -> None:
    """Register `old` as a deprecated spelling of `new` (hidden from --help)."""
    p.add_argument(old, dest=dest, action=DeprecatedAlias, new=new, note=note, append=append,
                   help=argparse.SUPPRESS, default=argparse.SUPPRESS, **kwargs)


def add_mission_argument(p: argparse.ArgumentParser, help_text: str = "") -> None:
    """MISSION as the first positional argument; `--mission FILE` kept as a deprecated alias.
    Call `resolve_mission(args)` in run()."""
    p.add_argument("mission", nargs="?", default=None, metavar="MISSION",
                   help=help_text or "mission file: YAML (mission/*.yaml), QGroundControl .plan or QGC WPL 110")
    p.add_argument("--mission", dest="mission_flag", action=DeprecatedAlias, new="the positional MISSION",
                   help=argparse.SUPPRESS, default=None)


def resolve_mission(args: argparse.Namespace, default: str | None = None) -> str:
    """The mission from the positional argument or the deprecated `--mission` (not both), else `default`;
    a file name that is not here but is a shipped mission (`mission/paper_sine.yaml`, `paper_sine`) means
    the shipped one (rctfc/mission/files.py)."""
    from rctfc.errors import InputError

    flag = getattr(args, "mission_flag", None)
    if flag is not None:
        if args.mission is not None and args.mission != flag:
            raise InputError(f"MISSION: given twice ({args.mission!r} and --mission {flag!r}); give it once")
        args.mission = flag
        args.mission_flag = None
    if not args.mission:
        args.mission = default
    if not args.mission:
        raise InputError("MISSION: missing (allowed: a mission file, e.g. mission/hover.yaml)")
    from rctfc.mission.files import find_mission

    args.mission = find_mission(args.mission)  # a shipped mission by name works from any folder
    return args.mission


def flight_folder(parent: str | Path, mission_name: str, scenario: str, controller: str) -> Path:
    """A fresh folder `PARENT/STAMP-MISSION-SCENARIO-CONTROLLER[-N]` (created)."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    safe = "-".join(re.sub(r"[^A-Za-z0-9_.]+", "_", s)[:40] for s in (mission_name, scenario, controller))
    base = Path(parent) / f"{stamp}-{safe}"
    folder, n = base, 1
    while True:
        try:
            folder.mkdir(parents=True)
            return folder
        except FileExistsError:
            n += 1
            folder = Path(f"{base}-{n}")
        except OSError as e:
            from rctfc.errors import InputError

            raise InputError(f"--log-dir {parent}: cannot create a flight folder there: {e.strerror} "
                             "(allowed: a writable folder, created if missing)") from None


# ------------------------------------------------------------------------------------ input checks
URL_FORMS = ("udpin:HOST:PORT, udpout:HOST:PORT, udp:HOST:PORT, udpbcast:HOST:PORT, tcp:HOST:PORT, "
             "tcpin:HOST:PORT, mcast:[IP:PORT], HOST:PORT (= udpin), or a serial device /dev/tty...[,BAUD]")
NET_PREFIXES = ("udpin:", "udpout:", "udpbcast:", "udp:", "tcpin:", "tcp:")


def parse_url(url: str, what: str = "dash URL") -> tuple[str, int | None]:
    """Check a pymavlink connection string; returns (mavutil device, baud or None). Raises InputError
    naming `what` (the flag)."""
    from rctfc.errors import InputError

    u = url.strip()
    if re.fullmatch(r"[\w.\-]+:\d+", u):
        u = "udpin:" + u
    for prefix in NET_PREFIXES:
        if u.startswith(prefix):
            hostport = u[len(prefix):]
            m = re.fullmatch(r"([\w.\-]+):(\d+)", hostport)
            if not m or not 0 <= int(m.group(2)) <= 65535:
                raise InputError(f"{what} {url!r}: expected {prefix}HOST:PORT with PORT 0..65535")
            if int(m.group(2)) == 0 and prefix in ("udpout:", "tcp:", "udpbcast:"):
                raise InputError(f"{what} {url!r}: {prefix} needs a real PORT (1..65535)")
            return u, None
    if u.startswith("mcast:"):
        return u, None
    m = re.fullmatch(r"(/dev/[\w./\-]+|COM\d+)(?:,(\d+))?", u)
    if m:
        return m.group(1), int(m.group(2)) if m.group(2) else 57600
    raise InputError(f"{what} {url!r}: not a MAVLink connection string (allowed: {URL_FORMS})")


def check_link_url(url: str, what: str) -> None:
    """Refuse a connection string this machine cannot open, before anything starts: a bad form, or a
    serial device without pyserial (pymavlink would fail later with "No module named 'serial'")."""
    from rctfc.errors import InputError

    device, baud = parse_url(url, what)
    if baud is not None and importlib.util.find_spec("serial") is None:
        raise InputError(f"{what} {url!r}: a serial link needs pyserial, which is not installed "
                         "(pip install pyserial), or use a network link such as udpin:127.0.0.1:14540")


def writable_folder(path: str | Path, what: str) -> Path:
    """Create `path` (and parents) if needed and prove it is writable; InputError otherwise."""
    import tempfile

    from rctfc.errors import InputError

    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as e:
        raise InputError(f"{what} {path}: not a writable folder: {e.strerror or e} "
                         "(allowed: a folder you can write, created if missing)") from None
    return p


def check_positive(value: float | None, what: str, unit: str, allow_zero: bool = False) -> None:
    """None passes (not given); otherwise a finite number > 0 (>= 0 with allow_zero)."""
    from rctfc.errors import InputError

    if value is None:
        return
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise InputError(f"{what} {value:g}: out of range (allowed: a number {'>=' if allow_zero else '>'} 0 {unit})")
