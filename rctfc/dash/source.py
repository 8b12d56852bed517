"""The dashboard's MAVLink input: a pymavlink mavutil connection read as raw bytes.

mavutil opens the transport (udpin/udpout/tcp/tcpin/serial...); decoding uses our own pymavlink parser
(robust_parsing: bad bytes come out as BAD_DATA instead of exceptions), so that on datagram links every
datagram is parsed on its own: a packet cut off at the end of a datagram is counted as truncated and
cannot swallow the next datagram. Nothing is sent except, optionally, a GCS HEARTBEAT (so that
`udpout` peers learn our address) and TIMESYNC requests.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import re
import socket
import time
from typing import Any

from rctfc.cliargs import parse_url
from rctfc.dash.model import TelemetryModel
from rctfc.errors import InputError, LinkError

MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, MAV_STATE_ACTIVE = 6, 8, 4
MAV_COMP_ID_MISSIONPLANNER = 190
UDP_RCVBUF_BYTES = 4 << 20
READ_BYTES = 65536


def load_dialect(name: str) -> Any:
    if not re.fullmatch(r"\w+", name):
        raise InputError(f"--dialect {name!r}: expected a pymavlink v2.0 dialect name such as common")
    try:
        return importlib.import_module(f"pymavlink.dialects.v20.{name}")
    except ImportError:
        raise InputError(f"--dialect {name!r}: no such pymavlink v2.0 dialect (e.g. common, ardupilotmega, "
                         "development, all)") from None


class MavSource:
    """Reads a MAVLink stream into a TelemetryModel; `poll()` never blocks longer than its timeout."""

    def __init__(self, url: str, *, dialect: str = "common", source_system: int = 255,
                 source_component: int = MAV_COMP_ID_MISSIONPLANNER) -> None:
        from pymavlink import mavutil

        device, baud = parse_url(url)
        self.url = url
        self.mod = load_dialect(dialect)
        quiet = io.StringIO()  # mavutil prints connection chatter to stdout
        try:
            with contextlib.redirect_stdout(quiet):
                kw: dict[str, Any] = {"baud": baud} if baud else {}
                self.conn = mavutil.mavlink_connection(device, source_system=source_system,
                                                       source_component=source_component,
                                                       robust_parsing=True, retries=0, **kw)
        except (ValueError, socket.gaierror) as e:
            raise InputError(f"dash URL {url!r}: {e}") from None
        except OSError as e:
            raise LinkError(f"cannot open {url}: {e.strerror or e}") from None
        except Exception as e:  # e.g. serial.SerialException
            raise LinkError(f"cannot open {url}: {e}") from None
        self.datagrams = isinstance(self.conn, mavutil.mavudp | mavutil.mavmcast)
        self.stream_kind = type(self.conn).__name__
        if self.datagrams:
            with contextlib.suppress(OSError):
                self.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RCVBUF_BYTES)
        self.parser = self._new_parser()
        self.out = self.mod.MAVLink(self.conn, srcSystem=source_system, srcComponent=source_component)
        self._down_until = 0.0

    def _new_parser(self) -> Any:
        p = self.mod.MAVLink(None)
        p.robust_parsing = True
        return p

    def local_address(self) -> str:
        port = getattr(self.conn, "listen", None) or getattr(self.conn, "port", None)
        try:
            host, p = port.getsockname()[:2]
            return f"{host}:{p}"
        except Exception:
            return "?"

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.conn.close()

    # ---- output (the only things ever sent) -----------------------------------------------------------
    def send_heartbeat(self) -> None:
        with contextlib.suppress(Exception):
            self.out.heartbeat_send(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE)

    def send_timesync(self, model: TelemetryModel, now_s: float) -> None:
        ts1 = time.monotonic_ns()
        with contextlib.suppress(Exception):
            self.out.timesync_send(0, ts1)
            model.timesync_sent(ts1, now_s)

    # ---- input ------------------------------------------------------------------------------------------
    def poll(self, model: TelemetryModel, timeout_s: float, budget_s: float = 0.05) -> int:
        """Wait up to timeout_s for data, then feed everything available (for at most about budget_s)
        into the model. Returns the number of messages decoded. Transport errors are counted, not raised."""
        now = time.monotonic()
        if now < self._down_until:  # a stream link is down: retry later
            time.sleep(max(0.0, min(timeout_s, self._down_until - now)))
            if time.monotonic() >= self._down_until:
                self._reconnect(model)
            return 0
        try:
            if not self.conn.select(max(0.0, timeout_s)):
                return 0
        except Exception as e:
            self._fail(model, f"select: {e}")
            return 0
        if self._at_eof():
            self._fail(model, "connection closed by peer")
            return 0
        n = 0
        deadline = time.monotonic() + budget_s
        while True:
            try:
                if self.datagrams:
                    data = self.conn.recv(READ_BYTES)
                else:
                    with contextlib.redirect_stdout(io.StringIO()):
                        data = self.conn.recv(READ_BYTES)
            except Exception as e:
                self._fail(model, f"receive: {e}")
                break
            if not data:
                break
            now = time.monotonic()
            n += self.feed(bytes(data) if isinstance(data, bytes | bytearray) else data.encode("latin-1"),
                           model, now)
            if now > deadline:
                break
        return n

    def feed(self, data: bytes, model: TelemetryModel, now_s: float) -> int:
        """Parse one chunk (one datagram on UDP) and pass every message and bad piece to the model."""
        n = 0
        bad = False
        try:
            msgs = self.parser.parse_buffer(data) or ()
        except Exception as e:  # should not happen with robust_parsing; never let it stop us
            model.bad_data(now_s, f"parser error: {e}", len(data))
            self.parser = self._new_parser()
            msgs, bad = (), True
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                bad = True
            else:
                n += 1
            try:
                model.handle(msg, now_s)
            except Exception as e:  # a message the model cannot digest must not stop the dashboard
                model.bad_data(now_s, f"undigestible {msg.get_type()}: {e}", len(msg.get_msgbuf()))
                model.link.last_error = f"undigestible {msg.get_type()}: {e}"
        if self.datagrams:
            model.datagram(now_s)
            left = self.parser.buf_len()
            if left > 0:  # a packet cut off at the end of the datagram
                model.bad_data(now_s, "truncated packet", left)
                self.parser = self._new_parser()
                bad = True
            if bad:
                model.bad_datagram(now_s)
        return n

    def _at_eof(self) -> bool:
        """A connected TCP socket that is readable but has no bytes: the peer closed it."""
        if self.stream_kind not in ("mavtcp", "mavtcpin") or getattr(self.conn, "port", None) is None:
            return False
        try:
            return self.conn.port.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) == b""
        except BlockingIOError:
            return False
        except OSError:
            return True

    def _fail(self, model: TelemetryModel, text: str) -> None:
        model.link_error(time.monotonic(), text)
        if not self.datagrams:
            self._down_until = time.monotonic() + 1.0
            self.parser = self._new_parser()
        else:
            time.sleep(0.01)

    def _reconnect(self, model: TelemetryModel) -> None:
        """Stream links only: tcp reconnects, tcpin goes back to accepting."""
        c = self.conn
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                if self.stream_kind == "mavtcp":
                    with contextlib.suppress(Exception):
                        c.port.close()
                    c.do_connect()
                    c.fd = c.port.fileno()
                elif self.stream_kind == "mavtcpin" and c.port is not None:
                    with contextlib.suppress(Exception):
                        c.port.close()
                    c.port = None
                    c.fd = c.listen.fileno()
        except Exception as e:
            model.link_error(time.monotonic(), f"reconnect: {e}")
            self._down_until = time.monotonic() + 1.0
