"""Issue 9.4: state time stamps must be plausible at the controller; a jump is refused and counted and
never ends a mission (before, a forged time_boot_ms = 4e9 ended a 19.8 s mission at 3.6 s with exit 0)."""

from __future__ import annotations

import json
import select
import socket
import subprocess
import sys
import threading

from conftest import ROOT
from pymavlink.dialects.v20 import common as ml

from rctfc.node.stateclock import BACKWARDS, JUMP, NEW, RESENT, StateClock


def test_state_clock_classifies_stamps():
    c = StateClock(period_ms=1.0)
    assert [c.update(t, 0.0) for t in (0, 1, 2, 2, 3)] == [NEW, NEW, NEW, RESENT, NEW]
    assert c.update(1, 0.0) == BACKWARDS and c.update(4_000_000_000, 0.001) == JUMP and c.last_ms == 3
    assert c.update(4, 0.002) == NEW  # the real stream goes on
    assert c.update(504, 0.030) == NEW  # real time: 0.5 s of sim time in 28 ms of wall at <= 20x: plausible
    assert c.update(1505, 0.031) == NEW  # a 1 s gap read at once (a lost state in a queued burst): plausible
    assert c.update(4505, 0.032) == JUMP  # 3 s of sim time in 1 ms of wall: not


def test_a_consistent_new_timeline_is_taken_after_ten_states():
    c = StateClock(period_ms=4.0)
    c.update(100, 0.0)
    verdicts = [c.update(900_000 + 4 * k, 0.0) for k in range(10)]
    assert verdicts == [JUMP] * 9 + [NEW] and c.last_ms == 900_036


class Relay:
    """A UDP relay between the controller and the simulator (an on-path box) that can inject datagrams
    towards the controller from the vehicle's address."""

    def __init__(self, sim_port: int) -> None:
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.sim = ("127.0.0.1", sim_port)
        self.controller = None
        self.states = 0
        self.inject_after: int | None = None
        self.inject: list[bytes] = []
        self.stop = False
        threading.Thread(target=self._run, daemon=True).start()

    def _run(self) -> None:
        while not self.stop:
            for s in select.select([self.front, self.back], [], [], 0.05)[0]:
                data, addr = s.recvfrom(65535)
                if s is self.front:
                    self.controller = addr
                    self.back.sendto(data, self.sim)
                elif self.controller is not None:
                    self.front.sendto(data, self.controller)
                    self.states += 1
                    if self.inject_after is not None and self.states >= self.inject_after and self.inject:
                        for d in self.inject:
                            self.front.sendto(d, self.controller)
                        self.inject = []


def test_forged_state_jump_from_the_vehicle_address_never_ends_the_mission(sim_factory, tmp_path):
    sim = sim_factory()
    relay = Relay(int(sim.connect_url.rsplit(":", 1)[1]))
    tx = ml.MAVLink(None, srcSystem=1, srcComponent=1)
    forged = b"".join(m.pack(tx) for m in (tx.attitude_quaternion_encode(4_000_000_000, 1, 0, 0, 0, 0, 0, 0),
                                           tx.local_position_ned_encode(4_000_000_000, 0, 0, -1, 0, 0, 0)))
    relay.inject, relay.inject_after = [forged, forged], 1500  # twice: a re-sent forged state is refused too
    log = tmp_path / "log"
    r = subprocess.run([sys.executable, "-m", "rctfc", "control", "--arm", "--connect",
                        f"udpout:127.0.0.1:{relay.front.getsockname()[1]}", "mission/hover.yaml", "--duration", "3",
                        "--log-folder", str(log)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    relay.stop = True
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((log / "run.json").read_text())["summary"]
    assert not relay.inject  # it was sent
    # Flown to the mission's end (a loaded machine may make the simulator free-run a little: fewer cycles).
    assert 2.99 <= summary["flown_s"] <= 3.01 and summary["control_cycles"] >= 2000
    assert summary["link_counters"]["implausible"] >= 2 and summary["link_counters"]["stranger"] == 0
    assert any("implausible state time stamp 4000000000" in e for e in summary["events"])
