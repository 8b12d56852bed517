"""Issue 9.6: a real lockstep flight under a datagram flood at every port it has.

The flood (random bytes, mutated valid frames, valid frames from strangers, absurd field values,
oversized datagrams) goes at the simulator's controller port, its ground-station port (also from the
ground station's own configured address, so every datagram there is parsed) and the controller's
port. The flight must be bit-identical to the clean one, both processes must end normally, their
memory must stay flat and their counters must add up. The default suite sends a few thousand
datagrams; `pytest -m fuzz` (run by .ci/run) sends 10^5 (FUZZ_DATAGRAMS).
"""

from __future__ import annotations

import json
import math
import os
import random
import socket
import subprocess
import sys
import time

import pytest
from conftest import ROOT, SimProcess
from netutil import rss_kb, udp_drops, udp_ports_of
from pymavlink.dialects.v20 import common as ml

FULL = int(os.environ.get("FUZZ_DATAGRAMS", "100000"))
RATE_HZ = float(os.environ.get("FUZZ_RATE_HZ", "20000"))  # attack datagrams per second, all ports together


def _frames(rng: random.Random) -> list[bytes]:
    """Valid frames of every kind the processes handle, from strangers' ids and with absurd values."""
    out = []
    for sysid, compid in ((1, 191), (1, 1), (255, 190), (rng.randrange(256), rng.randrange(256))):
        tx = ml.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        big, nan, inf = 3.4e38, math.nan, math.inf
        msgs = [
            tx.heartbeat_encode(2, 12, 0, 0, 3), tx.heartbeat_encode(18, 8, 129, 0xFFFFFFFF, 4),
            tx.command_long_encode(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0),  # arm (forced)
            tx.command_long_encode(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0),  # force disarm
            tx.command_long_encode(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0), tx.command_long_encode(0, 0, 21, 0, *[nan] * 7),
            tx.command_long_encode(1, 1, 511, 0, 32, 1, 0, 0, 0, 0, 0),  # stream at 1 MHz
            tx.command_int_encode(1, 1, 0, 400, 0, 0, inf, -inf, 0, 0, 2**31 - 1, -(2**31), nan),
            tx.set_actuator_control_target_encode(rng.randrange(2**63), 0, 1, 1, [big, -big, nan, inf, 1, 1, 1, 1]),
            tx.set_actuator_control_target_encode(0, 0, 1, 1, [1.0] * 8),
            tx.statustext_encode(2, b"Failsafe: forged"), tx.statustext_encode(2, b"Crash: forged"),
            tx.attitude_quaternion_encode(4_000_000_000, nan, inf, big, -big, nan, nan, nan),
            tx.local_position_ned_encode(4_000_000_000, big, -big, nan, inf, 0, 0),
            tx.param_set_encode(1, 1, b"COM_OF_LOSS_T", 1e9, 9), tx.param_request_list_encode(1, 1),
            tx.mission_count_encode(1, 1, 65535, 0), tx.timesync_encode(0, -(2**63)),
            tx.ping_encode(2**64 - 1, 0, 0, 0),
            tx.file_transfer_protocol_encode(0, 1, 1, [rng.randrange(256) for _ in range(251)]),
            tx.set_mode_encode(1, 129, 0xFFFFFFFF),
        ]
        out += [m.pack(tx) for m in msgs]
    return out


def _datagrams(rng: random.Random, n: int) -> list[bytes]:
    """A pool of n attack datagrams of all kinds."""
    frames = _frames(rng)
    pool = []
    for k in range(n):
        kind = k % 6
        if kind == 0:
            d = rng.randbytes(rng.randrange(1, 300))
        elif kind == 1:  # a mutated valid frame (bad CRC, wrong length, flags...)
            b = bytearray(rng.choice(frames))
            for _ in range(rng.randrange(1, 4)):
                b[rng.randrange(len(b))] = rng.randrange(256)
            d = bytes(b)
        elif kind == 2:
            d = rng.choice(frames)
        elif kind == 3:  # several frames, some cut
            d = b"".join(rng.choice(frames) for _ in range(rng.randrange(2, 40)))[: rng.randrange(20, 2000)]
        elif kind == 4:
            d = b"\xfd" + rng.randbytes(rng.randrange(0, 40))
        else:
            d = rng.randbytes(rng.choice((2049, 4000, 65000)))  # oversized
        pool.append(d)
    rng.shuffle(pool)  # kinds independent of the target port
    return pool


def _fly(tmp_path, name: str, attack_n: int, duration_s: float) -> dict:
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    report = tmp_path / f"{name}-sim.json"
    # --link-timeout 5: a stall over 0.5 s while the flood loads the machine must not start free running
    sim = SimProcess("--scenario", "nominal", "--gcs", f"udpout:127.0.0.1:{gcs.getsockname()[1]}",
                     "--report", str(report), "--link-timeout", "5")
    log = tmp_path / name
    mission = tmp_path / "long_hover.yaml"  # the shipped hover is 16 s: too short to outlast the full flood
    hover = (ROOT / "mission/hover.yaml").read_text()
    mission.write_text(hover.replace("duration_s: 10.0", f"duration_s: {duration_s}"))
    ctl = subprocess.Popen([sys.executable, "-m", "rctfc", "control", "--arm", str(mission), "--connect",
                            sim.connect_url, "--duration", str(duration_s), "--log-folder", str(log), "--progress"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sent = {"sim": 0, "gcs": 0, "ctl": 0}
    result: dict = {"sent": sent}
    try:
        for line in ctl.stdout:
            if line.startswith("PROGRESS") and float(line.split()[1]) >= 0.2:
                break
        if attack_n:
            sim_port = int(sim.connect_url.rsplit(":", 1)[1])
            gcs.settimeout(5)
            gcs_port = gcs.recvfrom(65535)[1][1]  # where the simulator's GCS output sends from
            ctl_port = udp_ports_of(ctl.pid)[0]
            strangers = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(3)]
            pool = _datagrams(random.Random(9), 4000)
            targets = [("sim", sim_port, strangers[0]), ("gcs", gcs_port, strangers[1]), ("gcs", gcs_port, gcs),
                       ("ctl", ctl_port, strangers[2])]
            rss0 = None
            t0 = time.monotonic()
            for k in range(attack_n):
                name_, port, sock = targets[k % 4]
                try:
                    sock.sendto(pool[k % len(pool)], ("127.0.0.1", port))
                except OSError:  # e.g. EMSGSIZE never happens under 64 KB; ENOBUFS under load: count only sent
                    continue
                sent[name_] += 1
                if k == attack_n // 10:
                    rss0 = (rss_kb(sim.proc.pid), rss_kb(ctl.pid))
                if k % 200 == 0:
                    lag = k / RATE_HZ - (time.monotonic() - t0)
                    if lag > 0:
                        time.sleep(lag)
            result["attack_s"] = time.monotonic() - t0
            time.sleep(0.5)  # the queues drain
            assert ctl.poll() is None, "the flight ended before the attack was measured: lengthen it"
            result["rss_kb"] = (rss0, (rss_kb(sim.proc.pid), rss_kb(ctl.pid)))
            result["drops"] = {"sim": udp_drops(sim.proc.pid, sim_port), "gcs": udp_drops(sim.proc.pid, gcs_port),
                               "ctl": udp_drops(ctl.pid, ctl_port)}
            assert ctl.poll() is None, "the flight ended while the attack was measured: lengthen it"
            for s in strangers:
                s.close()
        out = ctl.communicate(timeout=600)[0]
        assert ctl.returncode == 0, out
        assert sim.stop() == 0, sim.output
    finally:
        if ctl.poll() is None:
            ctl.kill()
        sim.stop()
        gcs.close()
    result["csv"] = (log / "flight.csv").read_text()
    result["run"] = json.loads((log / "run.json").read_text())["summary"]
    result["sim"] = json.loads(report.read_text())
    return result


def _check(tmp_path, n: int) -> dict:
    # Lockstep runs several times faster than real time on a quiet machine; the flight must outlast the attack
    # (n / RATE_HZ of wall time) plus the drain and the /proc reads, with a wide margin.
    duration_s = 24.0 if n <= 5000 else 120.0  # lockstep ~5x real time here: 3x the attack plus drain
    clean = _fly(tmp_path, "clean", 0, duration_s)
    hit = _fly(tmp_path, "attacked", n, duration_s)
    assert hit["csv"] == clean["csv"] and len(clean["csv"]) > 1000  # bit-identical trajectory
    assert hit["run"]["tracking"] == clean["run"]["tracking"] and hit["run"]["failsafes"] == 0
    sim_links, ctl = hit["sim"]["links"], hit["run"]["link_counters"]
    sent, drops = hit["sent"], hit["drops"]
    # Every attack datagram at the simulator's controller port is a stranger's (or oversized): dropped unread.
    sim_ctrl = sim_links[0]
    assert sent["sim"] - drops["sim"] <= sim_ctrl["stranger"] + sim_ctrl["oversize"] <= sent["sim"]
    assert sim_ctrl["peer"]["claims"] == 1 and sim_ctrl["bad_crc"] == 0  # the controller's own frames are clean
    # The GCS port gets nothing but the attack: all of it read, each datagram counted once.
    gcs_link = sim_links[1]
    assert sent["gcs"] - drops["gcs"] <= gcs_link["datagrams_in"] <= sent["gcs"]
    assert gcs_link["oversize"] > 0 and gcs_link["bad_crc"] > 0 and gcs_link["stranger"] > 0
    assert gcs_link["refused"] > 0 and gcs_link["excess"] > 0
    assert sent["ctl"] - drops["ctl"] <= ctl["stranger"] + ctl["oversize"] <= sent["ctl"]
    assert hit["sim"]["failsafes"] == 0 and hit["sim"]["crash"] is None
    (sim0, ctl0), (sim1, ctl1) = hit["rss_kb"]
    assert sim1 - sim0 < 4096 and ctl1 - ctl0 < 4096, hit["rss_kb"]  # flat: < 4 MB growth over 90 % of the attack
    return hit


def test_flight_under_a_datagram_flood_is_bit_identical(tmp_path):
    _check(tmp_path, 4000)


@pytest.mark.fuzz
def test_flight_under_a_full_datagram_flood_is_bit_identical(tmp_path):
    hit = _check(tmp_path, FULL)
    steps = hit["sim"]["counters"]["steps"]
    print(f"\nfuzz: {sum(hit['sent'].values())} datagrams in {hit['attack_s']:.1f} s "
          f"({sum(hit['sent'].values()) / hit['attack_s']:.0f}/s) {hit['sent']}; kernel drops {hit['drops']}; "
          f"{steps} lockstep steps in {hit['sim']['wall_time_s']:.1f} s wall; rss kB {hit['rss_kb']}")
    print("fuzz: sim links", json.dumps([{k: v for k, v in link.items() if v} for link in hit["sim"]["links"]]))
    print("fuzz: controller", json.dumps({k: v for k, v in hit["run"]["link_counters"].items() if v}))
