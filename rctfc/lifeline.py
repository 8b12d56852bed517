"""A child process that ends cleanly with its parent (no orphans; issue 10.3).

`rctfc fly` starts the simulator and the controller with `--exit-with-parent` and a pipe on their
stdin whose write end only `fly` holds. When `fly` dies in any way (SIGKILL included) the kernel closes
that end, the child's read returns EOF, and `watch_parent()` then

1. points the child's stdout/stderr at os.devnull if they were pipes to the dead parent (a later print
   would raise BrokenPipeError and lose the report), and
2. sends the child SIGTERM, which its own handler turns into a clean stop: the controller leaves the
   vehicle safe and writes run.json, the simulator writes its report.

The pipe is portable (any POSIX system) and, unlike Linux's PR_SET_PDEATHSIG, arrives after nothing
else: the output is silenced before the stop begins, so the reports are always written.
"""

from __future__ import annotations

import os
import signal
import stat
import sys
import threading


def _silence_dead_pipes() -> None:
    devnull = os.open(os.devnull, os.O_WRONLY)
    for fd in (1, 2):
        try:
            if stat.S_ISFIFO(os.fstat(fd).st_mode):
                os.dup2(devnull, fd)
        except OSError:
            pass
    os.close(devnull)


_PARENT_GONE = threading.Event()
_PARENT_PID: list[int] = []  # the parent's pid when watch_parent() started


def parent_gone() -> bool:
    """True once the parent is gone: the watcher has seen its EOF, or this process has been re-parented
    (the kernel does that at the parent's death, before any child reads the EOF). The other child sees
    the same death: the simulator may stop, disarm and say so before this child's watcher has run, and an
    outcome blaming the vehicle would then hide that the parent was killed."""
    return _PARENT_GONE.is_set() or (bool(_PARENT_PID) and os.getppid() != _PARENT_PID[0])


def _on_parent_gone() -> None:
    _PARENT_GONE.set()
    _silence_dead_pipes()
    os.kill(os.getpid(), signal.SIGTERM)


def _wait_for_eof(fd: int) -> None:
    try:
        while os.read(fd, 4096):
            pass
    except OSError:
        pass
    _on_parent_gone()


def add_exit_with_parent(p) -> None:
    """The --exit-with-parent option of `rctfc sim` and `rctfc control`."""
    p.add_argument("--exit-with-parent", action="store_true",
                   help="stop cleanly (reports written) when stdin closes, i.e. when the parent (rctfc fly) dies")


def watch_parent() -> None:
    """Stop this process cleanly (SIGTERM to itself) when the parent closes our stdin or dies.

    Call once, early, after the SIGTERM handler is installed. stdin must be the parent's pipe."""
    _PARENT_PID[:] = [os.getppid()]
    threading.Thread(target=_wait_for_eof, args=(sys.stdin.fileno(),), name="parent-watch", daemon=True).start()
