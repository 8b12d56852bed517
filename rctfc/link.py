"""MAVLink 2 endpoints (the link layer).

`open_link(url)` takes a pymavlink connection string. UDP strings get the fast path: a bare pymavlink
`MAVLink` object on our own socket (docs/DESIGN.md#speed: +35-49 % over `mavutil`). Anything else (tcp:, tcpin:,
serial devices) goes through `mavutil`. Both expose the same small API:

- `send(*msgs)`: pack the messages into one datagram (all encoding by pymavlink);
- `recv(timeout_s)`: wait up to `timeout_s` for input and return the parsed messages (maybe none);
- `mav`: the pymavlink `MAVLink` encoder (use `link.mav.heartbeat_encode(...)` etc.);
- counters `packets_in`, `packets_out`, `bad_data`; `tap(outgoing: bool, packet: bytes)` hook for logs;
- `enable_signing(key)`: MAVLink 2 signing; then only packets signed with the key are accepted (the
  others count as `bad_data`), so no stray sender can command the vehicle.

URL forms: `udpin:HOST:PORT` (alias `udp:`) binds and answers the last sender; `udpout:HOST:PORT`
sends to HOST:PORT from an ephemeral port. PORT 0 binds an ephemeral port (see `local_url`).
"""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

Message = mavlink.MAVLink_message
Tap = Callable[[bool, bytes], None]


def _mav(source_system: int, source_component: int) -> mavlink.MAVLink:
    mav = mavlink.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
    mav.robust_parsing = True
    return mav


def parse_signing_key(text: str) -> bytes:
    """A MAVLink 2 signing key: 64 hex digits, or any other passphrase (its SHA-256, as MAVProxy does)."""
    import hashlib

    t = text.strip()
    if not t:
        from rctfc.errors import InputError

        raise InputError("--signing-key: empty (allowed: 64 hex digits or a passphrase)")
    if len(t) == 64:
        try:
            return bytes.fromhex(t)
        except ValueError:
            pass
    return hashlib.sha256(t.encode()).digest()


def _signing_timestamp() -> int:
    """MAVLink 2 signing time stamp: 10 us units since 2015-01-01 (keeps replay protection monotonic)."""
    return int((max(time.time(), 1420070400) - 1420070400) * 1e5)


def _apply_signing(mav: mavlink.MAVLink, key: bytes | None, sign_outgoing: bool, link_id: int) -> None:
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = sign_outgoing and key is not None
    mav.signing.link_id = link_id
    mav.signing.timestamp = _signing_timestamp()
    mav.signing.allow_unsigned_callback = None  # with a key, unsigned or badly signed packets are BAD_DATA


def _split_host_port(url: str, rest: str) -> tuple[str, int]:
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        from rctfc.errors import InputError

        raise InputError(f"link {url!r}: expected HOST:PORT after the scheme (e.g. udpin:127.0.0.1:14540)")
    return host or "0.0.0.0", int(port)


class UdpLink:
    """A MAVLink endpoint on a plain UDP socket."""

    def __init__(self, url: str, source_system: int, source_component: int) -> None:
        scheme, _, rest = url.partition(":")
        host, port = _split_host_port(url, rest)
        self.url = url
        self.mav = _mav(source_system, source_component)
        self._rx = _mav(source_system, source_component)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.listening = scheme in ("udpin", "udp")
        if self.listening:
            self.sock.bind((host, port))
            self.peer: tuple[str, int] | None = None
        else:
            self.sock.bind(("127.0.0.1" if host.startswith("127.") else "0.0.0.0", 0))
            self.peer = (host, port)
        self.sock.setblocking(False)  # waits use select(); see recv()
        self._wait_avg_s = 0.0  # moving average of recv() waits, for the adaptive spin
        self.packets_in = 0
        self.packets_out = 0
        self.bad_data = 0
        self.tap: Tap | None = None
        self.signing_key: bytes | None = None
        self._drop_p = 0.0
        self.dropped = 0

    def set_drop(self, probability: float, seed: int = 0) -> None:
        """Fault injection: drop each datagram, sent or received, with this probability (seeded)."""
        import random

        self._drop_p = probability
        self._rng = random.Random(seed)

    def enable_signing(self, key: bytes, link_id: int = 0) -> None:
        """Sign everything sent and accept only packets signed with `key` (MAVLink 2 signing)."""
        self.signing_key = key
        _apply_signing(self.mav, key, True, link_id)
        _apply_signing(self._rx, key, False, link_id)

    @property
    def local_url(self) -> str:
        """The URL a peer should use to reach this endpoint (resolves an ephemeral port)."""
        host, port = self.sock.getsockname()[:2]
        return f"udpout:{'127.0.0.1' if host == '0.0.0.0' else host}:{port}"

    def send(self, *msgs: Message) -> bool:
        """Pack `msgs` into one datagram. False if no peer is known yet (udpin before first input)."""
        if self.peer is None:
            return False
        mav = self.mav
        packets = []
        for m in msgs:
            packets.append(m.pack(mav))
            mav.seq = (mav.seq + 1) % 256  # pack() does not advance it (MAVLink.send would)
        self.send_bytes(b"".join(packets) if len(packets) > 1 else packets[0])
        if self.tap is not None:
            for p in packets:
                self.tap(True, p)
        return True

    def send_bytes(self, data: bytes) -> None:
        """Send already packed MAVLink packets (e.g. forwarded ones)."""
        if self.peer is None:
            return
        if self._drop_p and self._rng.random() < self._drop_p:
            self.dropped += 1
            return
        try:
            self.sock.sendto(data, self.peer)
            self.packets_out += 1
        except OSError:
            pass  # peer gone (ICMP unreachable on loopback); the protocol's timeouts handle it

    def recv(self, timeout_s: float | None, spin_s: float = 0.0) -> list[Message]:
        """Wait up to timeout_s (None: forever, 0: poll) for one datagram; return its messages.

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
        if self._drop_p and self._rng.random() < self._drop_p:
            self.dropped += 1
            return []
        msgs = self._parse(data)
        if self.listening and msgs:
            self.peer = addr  # answer the last sender of valid MAVLink (garbage or bad signatures never redirect)
        return msgs

    def _new_parser(self) -> None:
        self._rx = _mav(self.mav.srcSystem, self.mav.srcComponent)
        if self.signing_key is not None:
            _apply_signing(self._rx, self.signing_key, False, self.mav.signing.link_id)

    def _parse(self, data: bytes) -> list[Message]:
        try:
            msgs = self._rx.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some malformed input even in robust mode
            self.bad_data += 1
            self._new_parser()
            return []
        if self._rx.buf_len():  # a truncated packet: a UDP datagram never continues in the next one
            self.bad_data += 1
            self._new_parser()
        good = []
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                self.bad_data += 1
                continue
            good.append(m)
            if self.tap is not None:
                self.tap(False, bytes(m.get_msgbuf()))
        self.packets_in += len(good)
        return good

    def fileno(self) -> int:
        return self.sock.fileno()

    def close(self) -> None:
        self.sock.close()


class MavutilLink:
    """Fallback for non-UDP connection strings (serial, TCP), via pymavlink's mavutil."""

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
        self.packets_in = 0
        self.packets_out = 0
        self.bad_data = 0
        self.tap: Tap | None = None

    def enable_signing(self, key: bytes, link_id: int = 0) -> None:
        self.conn.setup_signing(key, sign_outgoing=True, link_id=link_id)

    @property
    def local_url(self) -> str:
        return self.url

    def send(self, *msgs: Message) -> bool:
        for m in msgs:
            self.mav.send(m)
            self.packets_out += 1
            if self.tap is not None:
                self.tap(True, bytes(m.get_msgbuf()))
        return True

    def send_bytes(self, data: bytes) -> None:
        self.conn.write(data)

    def recv(self, timeout_s: float | None, spin_s: float = 0.0) -> list[Message]:
        m = self.conn.recv_match(blocking=True, timeout=timeout_s if timeout_s is not None else 3600)
        if m is None:
            return []
        if m.get_type() == "BAD_DATA":
            self.bad_data += 1
            return []
        self.packets_in += 1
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
