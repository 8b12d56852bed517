"""`rctfc dash` as a real subprocess against a MAVLink sender run by the test."""

from __future__ import annotations

import os
import pty
import select
import socket
import subprocess
import sys
import threading
import time

from rctfc.dash.demo import DemoVehicle, decode_packets

WAIT_S = 20.0


def dash(*args: str, env: dict | None = None, timeout: float = 60.0) -> subprocess.CompletedProcess:
    e = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "NO_COLOR")}
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "rctfc", "dash", *args], capture_output=True, text=True,
                          env=e, timeout=timeout)


class Vehicle(threading.Thread):
    """Waits for the dashboard's heartbeat on a UDP socket, then streams demo telemetry back to it
    (100 Hz, vehicle time from 0) for `seconds`, dropping, reordering and corrupting on request."""

    def __init__(self, seconds: float = 4.0, drop: tuple[int, ...] = (), swap: int | None = None,
                 garbage_at: int | None = None) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(WAIT_S)
        self.port = self.sock.getsockname()[1]
        self.seconds, self.drop, self.swap, self.garbage_at = seconds, drop, swap, garbage_at
        self.from_dash: list = []
        self.start()

    def run(self) -> None:
        v = DemoVehicle()
        try:
            data, addr = self.sock.recvfrom(4096)
        except TimeoutError:
            return
        self.from_dash.extend(decode_packets(data))
        n = int(self.seconds * 100)
        datagrams = []
        for k in range(n):
            msgs = ([v.heartbeat()] if k % 100 == 0 else []) + v.state(k / 100)
            if k == 20:
                msgs.append(v.statustext("Takeoff detected"))
            datagrams.append(b"".join(v.pack(m) for m in msgs))
        if self.swap is not None:
            datagrams[self.swap], datagrams[self.swap + 1] = datagrams[self.swap + 1], datagrams[self.swap]
        t0 = time.monotonic()
        for k, d in enumerate(datagrams):
            if k == self.garbage_at:
                self.sock.sendto(b"\x07\x07 not a MAVLink packet \x07", addr)
            if k not in self.drop:
                self.sock.sendto(d, addr)
            delay = t0 + (k + 1) / 100 - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        self.sock.close()


def test_once_snapshot_against_a_udp_vehicle():
    # datagram 5 dropped (4 packets lost), 8 and 9 swapped (4 late), one garbage datagram
    veh = Vehicle(drop=(5,), swap=8, garbage_at=12)
    r = dash(f"udpout:127.0.0.1:{veh.port}", "--once", "--seconds", "1.5", "--width", "100")
    veh.join(WAIT_S)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "\x1b[" not in out  # a pipe: plain text
    assert "LINK OK" in out
    assert "vehicle 1/1 QUADROTOR PX4  ARMED  mode OFFBOARD (main 6 sub 0)" in out
    assert "status ACTIVE" in out
    assert "INFO      Takeoff detected" in out
    sender = next(ln for ln in out.splitlines() if ln.strip("│ ").startswith("1/1 "))
    fields = sender.strip("│ ").split()
    assert fields[1] == "QUADROTOR" and fields[3] == "4" and fields[5] == "4" and fields[6] == "0"
    assert "bad: crc 0 garbage 1 truncated 0 other 0 (1 datagrams)" in out
    for mtype in ("LOCAL_POSITION_NED", "POSITION_TARGET_LOCAL_NED", "ATTITUDE_QUATERNION",
                  "ACTUATOR_CONTROL_TARGET", "HEARTBEAT", "STATUSTEXT"):
        assert mtype in out
    rate_line = next(ln for ln in out.splitlines() if ln.strip("│ ").startswith("LOCAL_POSITION_NED "))
    assert 80.0 < float(rate_line.strip("│ ").split()[1]) < 120.0
    assert "|e|" in out and "err " in out and "1 front" in out and "█" in out
    assert {m.get_type() for m in veh.from_dash} == {"HEARTBEAT"}


def test_once_with_nothing_received_exits_3_with_one_line():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    r = dash(f"udpin:127.0.0.1:{port}", "--once", "--seconds", "0.5")
    assert r.returncode == 3
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert lines == [f"rctfc dash: error: no MAVLink message received on udpin:127.0.0.1:{port} in 0.5 s"]


def test_once_with_only_garbage_exits_3_and_says_so():
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.bind(("127.0.0.1", 0))
    sender.settimeout(WAIT_S)
    port = sender.getsockname()[1]

    def reply_garbage() -> None:
        try:
            _, addr = sender.recvfrom(4096)
            for _ in range(3):
                sender.sendto(b"\x01\x02\x03 junk", addr)
        except OSError:
            pass

    t = threading.Thread(target=reply_garbage, daemon=True)
    t.start()
    r = dash(f"udpout:127.0.0.1:{port}", "--once", "--seconds", "1.0")
    t.join(WAIT_S)
    sender.close()
    assert r.returncode == 3
    assert "no MAVLink message received" in r.stderr and "3 invalid datagrams" in r.stderr


def test_stale_link_in_snapshot():
    veh = Vehicle(seconds=0.3)
    r = dash(f"udpout:127.0.0.1:{veh.port}", "--once", "--seconds", "1.5", "--stale", "0.5")
    veh.join(WAIT_S)
    assert r.returncode == 0, r.stderr
    assert "LINK STALE: no message for" in r.stdout
    assert "STALE: no LOCAL_POSITION_NED" in r.stdout


def test_bad_arguments_exit_2_with_one_line():
    r = dash("http://nowhere", "--once")
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "not a MAVLink connection string" in r.stderr
    r = dash("udpin:127.0.0.1:0", "--once", "--seconds", "-1")
    assert r.returncode == 2 and "--seconds -1.0: must be a positive number" in r.stderr


def test_live_view_without_terminal_prints_plain_snapshot_and_honours_no_color():
    veh = Vehicle(seconds=3.0)
    r = dash(f"udpout:127.0.0.1:{veh.port}", "--seconds", "1.5", env={"NO_COLOR": "1"})
    veh.join(WAIT_S)
    assert r.returncode == 0, r.stderr
    assert "\x1b[" not in r.stdout and "mode OFFBOARD" in r.stdout


def test_live_view_on_a_terminal_redraws_in_place():
    veh = Vehicle(seconds=3.0)
    master, slave = pty.openpty()
    env = {**os.environ, "COLUMNS": "120", "LINES": "60", "TERM": "xterm-256color"}
    env.pop("NO_COLOR", None)
    p = subprocess.Popen([sys.executable, "-m", "rctfc", "dash", f"udpout:127.0.0.1:{veh.port}",
                          "--seconds", "1.5", "--refresh", "10"], stdout=slave, stderr=slave, env=env)
    os.close(slave)
    chunks = []
    end = time.monotonic() + 60
    while time.monotonic() < end:
        ready, _, _ = select.select([master], [], [], 0.5)
        if ready:
            try:
                data = os.read(master, 65536)
            except OSError:
                break
            if not data:
                break
            chunks.append(data)
        elif p.poll() is not None:
            break
    p.wait(30)
    os.close(master)
    veh.join(WAIT_S)
    out = b"".join(chunks).decode("utf-8", "replace")
    assert p.returncode == 0
    assert "\x1b[" in out  # a terminal: styled
    assert out.count("Tracking (m, m/s, NED)") >= 3  # redrawn several times
    assert "OFFBOARD" in out and "ARMED" in out
