"""Helpers for process-lifecycle tests: children and liveness from /proc (zombies count as gone)."""

from __future__ import annotations

from pathlib import Path


def children_of(pid: int) -> set[int]:
    """Live child processes of pid (from /proc/*/stat)."""
    out = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.add(int(d.name))
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"
