"""MAVLink 2 endpoints (the link layer): whom a link serves, what it accepts, what it costs.

`open_link(url)` takes a pymavlink connection string. UDP strings get the fast path: a bare pymavlink
`MAVLink` object on our own socket (docs/DESIGN.md#speed: +35-49 % over `mavutil`). Anything else (tcp:, tcpin:,
serial devices) goes through `mavutil`. Both expose the same small API:

- `send(*msgs)`: pack the messages into as few datagrams as the size bounds allow (encoding by pymavlink);
- `recv(timeout_s)`: wait up to `timeout_s` for input and return the accepted messages (maybe none);
- `mav`: the pymavlink `MAVLink` encoder (use `link.mav.heartbeat_encode(...)` etc.);
- `counters` (`LinkCounters`): datagrams and messages in and out, and every drop by reason;
- `gate` (`PeerGate`): the one peer (address, system id, component id) the link serves;
- `tap(outgoing: bool, packet: bytes)` hook for logs (accepted input and all output);
- `enable_signing(key)`: MAVLink 2 signing with our own replay state (`ReplayGuard`).

What arrives is checked in this order, each step counted when it drops something:
1. size: a datagram over `MAX_DATAGRAM_BYTES` is dropped unread (`oversize`);
2. address: from anyone but the peer's address, dropped unparsed (`stranger`), unless the link is open
   to a new claimant (see `PeerGate`);
3. framing and CRC by pymavlink (`bad_crc`: garbage, bad CRC, truncated or unparseable frames); at most
   `MAX_MESSAGES_PER_DATAGRAM` frames are read from one datagram, the rest is dropped (`excess`);
4. signature (with a key): `unsigned`, `bad_signature`, `replay` (time stamp not newer than the last
   one accepted from that stream), `future` (more than `SIGNING_AHEAD_S` ahead of our wall clock);
5. system/component id of the peer (`stranger`, or `unclaimed` before anyone has claimed the link).
The owner of the link counts `refused` (its policy says no) and `implausible` (e.g. a time jump).

URL forms: `udpin:HOST:PORT` (alias `udp:`) binds and serves the peer that claims it; `udpout:HOST:PORT`
sends to HOST:PORT from an ephemeral port and accepts only HOST:PORT. PORT 0 binds an ephemeral port.
"""

from __future__ import annotations

import hashlib
import math
import os
import select
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

Message = mavlink.MAVLink_message
Tap = Callable[[bool, bytes], None]

MAX_DATAGRAM_BYTES = 2048  # a MAVLink 2 frame is at most 280 bytes; 64 KB would cost the parser ~50 ms
MAX_MESSAGES_PER_DATAGRAM = 16  # our own largest bundle is 11 stream messages
SIGNING_AHEAD_S = 10.0  # a signed time stamp further ahead of our wall clock than this is refused
SIGNING_EPOCH_S = 1420070400  # 2015-01-01T00:00:00Z: MAVLink 2 signing time stamps count 10 us from here
IFLAG_SIGNED = mavlink.MAVLINK_IFLAG_SIGNED
KEY_ENV = "RCTFC_SIGNING_KEY"  # the signing key (64 hex digits or a passphrase) for `rctfc sim` / `control`


def _mav(source_system: int, source_component: int) -> mavlink.MAVLink:
    mav = mavlink.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
    mav.robust_parsing = True
    return mav


# --- keys ------------------------------------------------------------------------------------------------
def parse_signing_key(text: str, where: str = "--signing-key") -> bytes:
    """A MAVLink 2 signing key: 64 hex digits, or any other passphrase (its SHA-256, as MAVProxy does)."""
    t = text.strip()
    if not t:
        from rctfc.errors import InputError

        raise InputError(f"{where}: empty (allowed: 64 hex digits or a passphrase)")
    if len(t) == 64:
        try:
            return bytes.fromhex(t)
        except ValueError:
            pass
    return hashlib.sha256(t.encode()).digest()


def read_key_file(path: str) -> bytes:
    """A signing key from a file that only its owner may read (like ssh, a readable key is refused)."""
    from rctfc.errors import InputError

    p = Path(path)
    try:
        mode = p.stat().st_mode
        text = p.read_text()
    except OSError as e:
        raise InputError(f"--signing-key-file {path}: cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise InputError(f"--signing-key-file {path}: not text (allowed: 64 hex digits or a passphrase)") from None
    if mode & 0o077:
        raise InputError(f"--signing-key-file {path}: permissions {mode & 0o777:o} let others read the key "
                         f"(allowed: owner only, chmod 600 {path})")
    return parse_signing_key(text, f"--signing-key-file {path}")


def write_key_file(path: Path, key: bytes) -> None:
    """Write a key as 64 hex digits to a new file readable by its owner only (0600 from the start)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(key.hex() + "\n")


def signing_timestamp(wall_s: float | None = None) -> int:
    """MAVLink 2 signing time stamp of a wall-clock time: 10 us units since 2015-01-01 (the spec's clock)."""
    t = time.time() if wall_s is None else wall_s
    return int((max(t, SIGNING_EPOCH_S) - SIGNING_EPOCH_S) * 1e5)


# --- what a link counts ----------------------------------------------------------------------------------
@dataclass(slots=True)
class LinkCounters:
    """One link's traffic and drops. The same record in both processes' reports (`as_dict`)."""

    datagrams_in: int = 0  # datagrams (or stream reads) received
    messages_in: int = 0  # messages accepted and handed to the owner
    datagrams_out: int = 0
    messages_out: int = 0
    oversize: int = 0  # datagrams over MAX_DATAGRAM_BYTES, dropped unread
    excess: int = 0  # datagrams cut after MAX_MESSAGES_PER_DATAGRAM frames
    bad_crc: int = 0  # garbage, bad CRC, truncated or unparseable frames
    unsigned: int = 0  # signing on: a frame without a signature
    bad_signature: int = 0  # signing on: a signature that does not verify with our key
    replay: int = 0  # signing on: a time stamp not newer than the last one accepted from its stream
    future: int = 0  # signing on: a time stamp more than SIGNING_AHEAD_S ahead of our wall clock
    stranger: int = 0  # from an address or system/component other than the peer's
    unclaimed: int = 0  # frames before any peer claimed the link (udpin), other than a claim
    refused: int = 0  # the owner's policy refused it (e.g. a ground station's command in observe mode)
    implausible: int = 0  # the owner found the content implausible (e.g. a jump of the state time stamp)
    injected_drops: int = 0  # fault injection (set_drop), either way

    DROP_REASONS = ("oversize", "excess", "bad_crc", "unsigned", "bad_signature", "replay", "future",
                    "stranger", "unclaimed", "refused", "implausible")

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def dropped(self) -> int:
        """Everything dropped for a reason (units differ: whole datagrams for oversize/stranger-by-address)."""
        return sum(getattr(self, k) for k in self.DROP_REASONS)


def sum_counters(records) -> dict[str, int]:
    """Totals of several `LinkCounters` (a process with several links reports these)."""
    total = LinkCounters()
    for r in records:
        for f in fields(r):
            setattr(total, f.name, getattr(total, f.name) + getattr(r, f.name))
    return total.as_dict()


# --- whom a link serves ------------------------------------------------------------------------------------
def is_heartbeat(m: Message) -> bool:
    return m.id == 0


class PeerGate:
    """The one peer a link serves: (address, system id, component id). Pure, no I/O.

    Parts given at construction are fixed. With a `claim` rule, the missing parts are learned from the
    first sender whose message satisfies it (e.g. a HEARTBEAT: the handshake); until then every other
    message counts as `unclaimed`. A claimed peer is displaced by a new claimant only while `locked()`
    is false (e.g. the vehicle is disarmed) and the peer has been silent for `timeout_s`; so nobody
    takes over a flying vehicle. Without a claim rule the given parts are the whole peer (`pin_ids`
    False: any system/component id at that address, e.g. a ground station output).
    """

    def __init__(self, address: tuple[str, int] | None = None, system: int | None = None,
                 component: int | None = None, claim: Callable[[Message], bool] | None = None,
                 pin_ids: bool = True, timeout_s: float = math.inf,
                 locked: Callable[[], bool] = lambda: True) -> None:
        self._given = (address, system, component)
        self.claim = claim
        self.pin_ids = pin_ids
        self.timeout_s = timeout_s
        self.locked = locked
        self.claims = 0
        self.release()

    def release(self) -> None:
        """Forget the learned parts of the peer (the given ones stay)."""
        self.address, self.system, self.component = self._given
        self.claimed = self.claim is None
        self.last_heard_s = -math.inf

    def _open_to_claimants(self, now_s: float) -> bool:
        return (self.claim is not None and self._given[0] is None and not self.locked()
                and now_s - self.last_heard_s > self.timeout_s)

    def expects(self, addr: tuple[str, int], now_s: float) -> bool:
        """Whether a datagram from addr is worth parsing at all."""
        return self.address is None or addr == self.address or self._open_to_claimants(now_s)

    def admit(self, addr: tuple[str, int], m: Message, now_s: float) -> str | None:
        """None if m is from the peer (claiming the link if it may), else the reason to drop it."""
        sysid, compid = m.get_srcSystem(), m.get_srcComponent()
        if self.claimed:
            if ((self.address is None or addr == self.address) and (self.system is None or sysid == self.system)
                    and (self.component is None or compid == self.component)):
                self.last_heard_s = now_s
                return None
            if not self._open_to_claimants(now_s):
                return "stranger"
        given_addr, given_sys, given_comp = self._given
        if ((given_addr is not None and addr != given_addr) or (given_sys is not None and sysid != given_sys)
                or (given_comp is not None and compid != given_comp)):
            return "stranger"
        if not self.claim(m):
            return "stranger" if self.claimed else "unclaimed"
        self.address = addr
        if self.pin_ids:
            self.system, self.component = sysid, compid
        self.claimed = True
        self.claims += 1
        self.last_heard_s = now_s
        return None

    def describe(self) -> dict:
        return {"address": None if self.address is None else f"{self.address[0]}:{self.address[1]}",
                "system": self.system, "component": self.component, "claimed": self.claimed, "claims": self.claims}


@dataclass(frozen=True)
class Policy:
    """What a peer may send: message types, and which COMMAND_LONG/COMMAND_INT ids (None: any)."""

    name: str
    messages: frozenset[str] | None
    commands: frozenset[int] | None

    def allows(self, m: Message) -> bool:
        mtype = m.get_type()
        if self.messages is not None and mtype not in self.messages:
            return False
        if self.commands is not None and mtype in ("COMMAND_LONG", "COMMAND_INT"):
            return m.command in self.commands
        return True


# MAV_CMD ids: 510 GET_MESSAGE_INTERVAL, 511 SET_MESSAGE_INTERVAL, 512 REQUEST_MESSAGE,
# 520 REQUEST_AUTOPILOT_CAPABILITIES, 410 GET_HOME_POSITION; 400 COMPONENT_ARM_DISARM, 176 DO_SET_MODE, 21 NAV_LAND.
READ_ONLY_COMMANDS = frozenset({410, 510, 511, 512, 520})
VEHICLE_COMMANDS = frozenset({400, 176, 21})
GCS_MESSAGES = frozenset({"HEARTBEAT", "COMMAND_LONG", "COMMAND_INT", "TIMESYNC", "PING", "REQUEST_DATA_STREAM",
                          "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET", "MISSION_REQUEST_LIST",
                          "MISSION_COUNT", "MISSION_CLEAR_ALL", "FILE_TRANSFER_PROTOCOL"})
CONTROLLER_POLICY = Policy("controller", None, None)
OBSERVE_POLICY = Policy("observe", GCS_MESSAGES, READ_ONLY_COMMANDS)
COMMAND_POLICY = Policy("command", GCS_MESSAGES | {"SET_MODE"}, READ_ONLY_COMMANDS | VEHICLE_COMMANDS)
GCS_POLICIES = {"observe": OBSERVE_POLICY, "command": COMMAND_POLICY}


# --- signing -------------------------------------------------------------------------------------------------
class ReplayGuard:
    """Our own MAVLink 2 replay state for one link; pymavlink only computes the signature.

    pymavlink's `MAVLink.check_signature` stores a stream's time stamp before it checks the signature
    (so one forged packet can lock a stream out) and keeps it in the parser (so a parser reset or a
    restart forgets it). Here the signature is checked by pymavlink on a scratch object with empty
    state, and only then the time stamp is compared with and stored as the last accepted one of its
    stream (link_id, system, component). A stream never seen before must be newer than the moment this
    guard was made (a restarted process refuses everything captured before it started: the senders'
    clocks must agree within the time the restart took) and no time stamp may be more than `ahead_s`
    ahead of our wall clock.
    """

    def __init__(self, key: bytes, accept_unsigned: bool = False, ahead_s: float = SIGNING_AHEAD_S,
                 clock: Callable[[], float] = time.time) -> None:
        self._verifier = mavlink.MAVLink(None)
        self._verifier.signing.secret_key = key
        self.accept_unsigned = accept_unsigned
        self.ahead = int(ahead_s * 1e5)
        self.clock = clock
        self.floor = signing_timestamp(clock())
        self.last: dict[tuple[int, int, int], int] = {}

    def check(self, m: Message) -> str | None:
        """None if m may be accepted, else the counter to charge."""
        buf = m.get_msgbuf()
        if not m.get_header().incompat_flags & IFLAG_SIGNED:
            return None if self.accept_unsigned else "unsigned"
        sysid, compid = m.get_srcSystem(), m.get_srcComponent()
        v = self._verifier.signing
        v.stream_timestamps.clear()  # a scratch state: pymavlink's check is then the signature alone
        v.timestamp = 0
        if not self._verifier.check_signature(buf, sysid, compid):
            return "bad_signature"
        stamp = int.from_bytes(buf[-12:-6], "little")
        stream = (buf[-13], sysid, compid)
        if stamp <= self.last.get(stream, self.floor):
            return "replay"
        if stamp > signing_timestamp(self.clock()) + self.ahead:
            return "future"
        self.last[stream] = stamp
        return None


def _start_signing(mav: mavlink.MAVLink, key: bytes, link_id: int) -> None:
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = signing_timestamp()


def _resolve(host: str) -> str:
    try:
        return socket.gethostbyname(host)
    except OSError:
        return host


def _split_host_port(url: str, rest: str) -> tuple[str, int]:
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit() or int(port) > 65535:
        from rctfc.errors import InputError

        raise InputError(f"link {url!r}: expected HOST:PORT after the scheme (e.g. udpin:127.0.0.1:14540)")
    return host or "0.0.0.0", int(port)


def parse_host_port(text: str, where: str) -> tuple[str, int]:
    """HOST:PORT of a command-line option as a socket address (HOST resolved)."""
    from rctfc.errors import InputError

    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) <= 65535:
        raise InputError(f"{where} {text!r}: expected HOST:PORT (e.g. 127.0.0.1:14541)")
    return _resolve(host), int(port)


# --- endpoints ------------------------------------------------------------------------------------------------
class UdpLink:
    """A MAVLink endpoint on a plain UDP socket, serving one peer (`gate`)."""

    def __init__(self, url: str, source_system: int, source_component: int) -> None:
        scheme, _, rest = url.partition(":")
        host, port = _split_host_port(url, rest)
        self.url = url
        self.mav = _mav(source_system, source_component)
        self._rx = _mav(source_system, source_component)  # no key: signatures are checked by `guard`
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.listening = scheme in ("udpin", "udp")
        if self.listening:
            self.sock.bind((host, port))
            self.remote: tuple[str, int] | None = None
        else:
            self.sock.bind(("127.0.0.1" if host.startswith("127.") else "0.0.0.0", 0))
            self.remote = (_resolve(host), port)
        self.sock.setblocking(False)  # waits use select(); see recv()
        self._wait_avg_s = 0.0  # moving average of recv() waits, for the adaptive spin
        self.counters = LinkCounters()
        self.tap: Tap | None = None
        self.guard: ReplayGuard | None = None
        self._drop_p = 0.0
        self.pin()

    def pin(self, address: tuple[str, int] | None = None, system: int | None = None, component: int | None = None,
            claim: Callable[[Message], bool] | None = is_heartbeat, pin_ids: bool = True,
            timeout_s: float = math.inf, locked: Callable[[], bool] = lambda: True) -> PeerGate:
        """Set whom this link serves (see `PeerGate`); a udpout link's address is always its URL's.

        Default (called by the constructor): udpin serves the first HEARTBEAT sender for good; udpout
        serves its URL's address, any system/component id."""
        if self.remote is not None:
            address = self.remote
            if claim is is_heartbeat and system is None and component is None:
                claim, pin_ids = None, False
        self.gate = PeerGate(address, system, component, claim, pin_ids, timeout_s, locked)
        return self.gate

    @property
    def peer(self) -> tuple[str, int] | None:
        return self.gate.address

    def set_drop(self, probability: float, seed: int = 0) -> None:
        """Fault injection: drop each datagram, sent or received, with this probability (seeded)."""
        import random

        self._drop_p = probability
        self._rng = random.Random(seed)

    def enable_signing(self, key: bytes, link_id: int = 0, accept_unsigned: bool = False) -> None:
        """Sign everything sent; accept only frames signed with `key`, newer than the last accepted one of
        their stream (`ReplayGuard`). `accept_unsigned`: unsigned frames pass too (signed ones must verify)."""
        _start_signing(self.mav, key, link_id)
        self.guard = ReplayGuard(key, accept_unsigned)

    @property
    def signing_key(self) -> bytes | None:
        return self.mav.signing.secret_key

    @property
    def local_url(self) -> str:
        """The URL a peer should use to reach this endpoint (resolves an ephemeral port)."""
        host, port = self.sock.getsockname()[:2]
        return f"udpout:{'127.0.0.1' if host == '0.0.0.0' else host}:{port}"

    def send(self, *msgs: Message) -> bool:
        """Pack `msgs` into one datagram (more if the size bounds need). False if there is no peer yet."""
        if self.gate.address is None:
            return False
        mav = self.mav
        if self.guard is not None:  # the signing clock follows the wall clock (MAVLink 2 signing spec)
            mav.signing.timestamp = max(mav.signing.timestamp, signing_timestamp())
        packets = []
        for m in msgs:
            packets.append(m.pack(mav))
            mav.seq = (mav.seq + 1) % 256  # pack() does not advance it (MAVLink.send would)
        self.counters.messages_out += len(packets)
        if len(packets) == 1:
            self.send_bytes(packets[0])
        else:
            chunk: list[bytes] = []
            size = 0
            for p in packets:
                if chunk and (len(chunk) == MAX_MESSAGES_PER_DATAGRAM or size + len(p) > MAX_DATAGRAM_BYTES):
                    self.send_bytes(b"".join(chunk))
                    chunk, size = [], 0
                chunk.append(p)
                size += len(p)
            self.send_bytes(b"".join(chunk))
        if self.tap is not None:
            for p in packets:
                self.tap(True, p)
        return True

    def send_bytes(self, data: bytes) -> None:
        """Send already packed MAVLink packets (e.g. forwarded ones) to the peer."""
        peer = self.gate.address
        if peer is None:
            return
        if self._drop_p and self._rng.random() < self._drop_p:
            self.counters.injected_drops += 1
            return
        try:
            self.sock.sendto(data, peer)
            self.counters.datagrams_out += 1
        except OSError:
            pass  # peer gone (ICMP unreachable on loopback); the protocol's timeouts handle it

    def recv(self, timeout_s: float | None, spin_s: float = 0.0) -> list[Message]:
        """Wait up to timeout_s (None: forever, 0: poll) for one datagram; return its accepted messages.

        spin_s > 0 first polls the socket for up to that long before sleeping in select(). On this
        machine class a sleeping process takes about 60 us to wake (VM idle exits), longer than a
        lockstep peer takes to answer, so spinning roughly doubles the lockstep rate (tools/bench.py).
        It is adaptive: it spins only while the recent waits (moving average) were short compared with
        spin_s, so real-time pacing and idle links sleep as usual.
        """
        sock = self.sock
        try:
            data, addr = sock.recvfrom(65535)
            if spin_s:
                self._wait_avg_s *= 0.9
        except BlockingIOError:
            if timeout_s == 0.0:
                return []
            clock = time.perf_counter
            t0 = clock()
            data = None
            if spin_s and self._wait_avg_s < 0.5 * spin_s:
                end = t0 + (spin_s if timeout_s is None else min(spin_s, timeout_s))
                recvfrom = sock.recvfrom
                while True:
                    try:
                        data, addr = recvfrom(65535)
                        break
                    except BlockingIOError:
                        if clock() > end:
                            break
            if data is None:
                remaining = None if timeout_s is None else max(0.0, timeout_s - (clock() - t0))
                ready = select.select((sock,), (), (), remaining)[0]
                try:
                    data, addr = sock.recvfrom(65535) if ready else (None, None)
                except (BlockingIOError, InterruptedError, OSError):
                    data = None
            if spin_s:
                self._wait_avg_s += 0.1 * ((clock() - t0) - self._wait_avg_s)
            if data is None:
                return []
        except OSError:
            return []
        return self.accept(data, addr)

    def accept(self, data: bytes, addr: tuple[str, int]) -> list[Message]:
        """The messages of one received datagram that pass every check (module docstring), in order."""
        c = self.counters
        c.datagrams_in += 1
        if self._drop_p and self._rng.random() < self._drop_p:
            c.injected_drops += 1
            return []
        if len(data) > MAX_DATAGRAM_BYTES:
            c.oversize += 1
            return []
        now_s = time.monotonic()
        gate = self.gate
        if not gate.expects(addr, now_s):
            c.stranger += 1
            return []
        guard = self.guard
        good = []
        for m in self._frames(data):
            why = guard.check(m) if guard is not None else None
            if why is None:
                why = gate.admit(addr, m, now_s)
                if why is None:
                    good.append(m)
                    if self.tap is not None:
                        self.tap(False, bytes(m.get_msgbuf()))
                    continue
            setattr(c, why, getattr(c, why) + 1)
        c.messages_in += len(good)
        return good

    def _frames(self, data: bytes) -> list[Message]:
        """The valid frames of one datagram (pymavlink framing and CRC), at most MAX_MESSAGES_PER_DATAGRAM."""
        c = self.counters
        rx = self._rx
        out = []
        n = 0
        try:
            m = rx.parse_char(data)
            while m is not None:
                if m.get_type() == "BAD_DATA":
                    c.bad_crc += 1
                else:
                    out.append(m)
                n += 1
                if n == MAX_MESSAGES_PER_DATAGRAM:
                    if rx.buf_len():
                        c.excess += 1
                        self._rx = _mav(self.mav.srcSystem, self.mav.srcComponent)
                    return out
                m = rx.parse_char(b"")
        except Exception:  # pymavlink raises on some malformed input even in robust mode
            c.bad_crc += 1
            self._rx = _mav(self.mav.srcSystem, self.mav.srcComponent)
            return out
        if rx.buf_len():  # a truncated packet: a UDP datagram never continues in the next one
            c.bad_crc += 1
            self._rx = _mav(self.mav.srcSystem, self.mav.srcComponent)
        return out

    def fileno(self) -> int:
        return self.sock.fileno()

    def close(self) -> None:
        self.sock.close()


class MavutilLink:
    """Fallback for non-UDP connection strings (serial, TCP), via pymavlink's mavutil.

    A stream has one physical peer: the gate pins its system/component ids. pymavlink frames and
    checks the CRC (frames are bounded at 280 bytes); signing uses the same `ReplayGuard`."""

    def __init__(self, url: str, source_system: int, source_component: int) -> None:
        from pymavlink import mavutil

        self.url = url
        try:
            self.conn = mavutil.mavlink_connection(
                url, source_system=source_system, source_component=source_component, dialect="common"
            )
        except Exception as e:
            from rctfc.errors import LinkError

            raise LinkError(f"link {url!r}: cannot open: {e}") from e
        self.conn.mav.robust_parsing = True
        self.mav = self.conn.mav
        self.counters = LinkCounters()
        self.tap: Tap | None = None
        self.guard: ReplayGuard | None = None
        self.remote = None
        self.pin()

    def pin(self, address=None, system: int | None = None, component: int | None = None,
            claim: Callable[[Message], bool] | None = is_heartbeat, pin_ids: bool = True,
            timeout_s: float = math.inf, locked: Callable[[], bool] = lambda: True) -> PeerGate:
        self.gate = PeerGate(None, system, component, claim, pin_ids, timeout_s, locked)
        return self.gate

    @property
    def peer(self):
        return self.url

    def enable_signing(self, key: bytes, link_id: int = 0, accept_unsigned: bool = False) -> None:
        # pymavlink signs what we send; its own verdict on input is overridden (its replay state can be
        # poisoned) and `guard` decides.
        self.conn.setup_signing(key, sign_outgoing=True, link_id=link_id, allow_unsigned_callback=lambda mav, mid: True)
        self.mav.signing.timestamp = signing_timestamp()
        self.guard = ReplayGuard(key, accept_unsigned)

    @property
    def local_url(self) -> str:
        return self.url

    def send(self, *msgs: Message) -> bool:
        if self.guard is not None:
            self.mav.signing.timestamp = max(self.mav.signing.timestamp, signing_timestamp())
        for m in msgs:
            self.mav.send(m)
            self.counters.messages_out += 1
            self.counters.datagrams_out += 1
            if self.tap is not None:
                self.tap(True, bytes(m.get_msgbuf()))
        return True

    def send_bytes(self, data: bytes) -> None:
        self.conn.write(data)

    def recv(self, timeout_s: float | None, spin_s: float = 0.0) -> list[Message]:
        m = self.conn.recv_match(blocking=True, timeout=timeout_s if timeout_s is not None else 3600)
        if m is None:
            return []
        c = self.counters
        c.datagrams_in += 1
        if m.get_type() == "BAD_DATA":
            c.bad_crc += 1
            return []
        why = self.guard.check(m) if self.guard is not None else None
        if why is None:
            why = self.gate.admit(None, m, time.monotonic())
        if why is not None:
            setattr(c, why, getattr(c, why) + 1)
            return []
        c.messages_in += 1
        if self.tap is not None:
            self.tap(False, bytes(m.get_msgbuf()))
        return [m]

    def fileno(self) -> int:
        return self.conn.fd

    def close(self) -> None:
        self.conn.close()


Link = UdpLink | MavutilLink


def open_link(url: str, source_system: int = 1, source_component: int = 1, signing_key: bytes | None = None) -> Link:
    """Open a MAVLink 2 endpoint for a pymavlink connection string, signed if a key is given."""
    scheme = url.partition(":")[0]
    if scheme in ("udpin", "udp", "udpout"):
        try:
            link: Link = UdpLink(url, source_system, source_component)
        except OSError as e:
            from rctfc.errors import LinkError

            raise LinkError(f"link {url!r}: cannot open: {e.strerror or e}") from e
    else:
        link = MavutilLink(url, source_system, source_component)
    if signing_key is not None:
        link.enable_signing(signing_key)
    return link


def add_key_arguments(p) -> None:
    """`--signing-key-file` and `--signing-key` (one vocabulary for sim, control and fly)."""
    p.add_argument("--signing-key-file", default=None, metavar="PATH",
                   help=f"MAVLink 2 signing key file, owner-only (chmod 600): 64 hex digits or a passphrase; "
                        f"or set {KEY_ENV}")
    p.add_argument("--signing-key", default=None, metavar="KEY",
                   help="the signing key itself (deprecated: `ps` shows it; use --signing-key-file or "
                        f"{KEY_ENV})")


def key_from_options(args, prog: str) -> bytes | None:
    """The signing key from --signing-key-file, --signing-key (with a warning) or $RCTFC_SIGNING_KEY; or None."""
    import sys

    from rctfc.errors import InputError

    key_file, key_text = getattr(args, "signing_key_file", None), getattr(args, "signing_key", None)
    if key_file is not None and key_text is not None:
        raise InputError("--signing-key-file and --signing-key: give one of them, not both")
    if key_file is not None:
        return read_key_file(key_file)
    if key_text is not None:
        key = parse_signing_key(key_text)
        print(f"{prog}: warning: --signing-key puts the key on the command line, where `ps` shows it to every "
              f"user; use --signing-key-file PATH or {KEY_ENV}", file=sys.stderr, flush=True)
        return key
    env = os.environ.get(KEY_ENV)
    return parse_signing_key(env, KEY_ENV) if env is not None else None
