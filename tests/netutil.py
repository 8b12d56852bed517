"""Helpers for attack tests: find a process's UDP ports, read its memory, act as a stranger."""

from __future__ import annotations

import os
import socket
from pathlib import Path


def udp_ports_of(pid: int) -> list[int]:
    """The local UDP ports of a process's sockets (from /proc: its fds' socket inodes in net/udp)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    ports = []
    for line in Path(f"/proc/{pid}/net/udp").read_text().splitlines()[1:]:
        cols = line.split()
        if cols[9] in inodes:
            ports.append(int(cols[1].split(":")[1], 16))
    return ports


def udp_drops(pid: int, port: int) -> int:
    """Datagrams the kernel dropped for a process's socket on `port` (receive buffer full)."""
    for line in Path(f"/proc/{pid}/net/udp").read_text().splitlines()[1:]:
        cols = line.split()
        if int(cols[1].split(":")[1], 16) == port:
            return int(cols[12])
    raise KeyError(port)


def rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise KeyError("VmRSS")


def stranger() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.05)
    return s


def received(sock: socket.socket, seconds: float) -> list[bytes]:
    """Every datagram that reaches sock within `seconds`."""
    import time

    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            out.append(sock.recv(65535))
        except TimeoutError:
            pass
    return out
