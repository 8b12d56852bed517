"""Issue 9.3: secure by default. `rctfc fly` signs every flight with a fresh key that no command line
shows; `--signing-key-file` (owner-only) and $RCTFC_SIGNING_KEY for the processes; `--signing-key`
still works but warns."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from conftest import ROOT
from pymavlink import mavutil

KEY_HEX = "5e" * 32


def _children(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        kids += [int(k) for k in (task / "children").read_text().split()]
    return kids


def _cmdline(pid: int) -> str:
    return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()


def _environ(pid: int) -> dict[str, str]:
    items = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    return dict(i.decode().split("=", 1) for i in items if b"=" in i)


def _watch_fly(*args: str, env: dict | None = None) -> tuple[subprocess.CompletedProcess, list[tuple[str, dict]]]:
    """Run `rctfc fly` and read the command line and environment of its two children while they run."""
    proc = subprocess.Popen([sys.executable, "-m", "rctfc", "fly", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    seen: dict[int, tuple[str, dict]] = {}
    deadline = time.monotonic() + 60
    while len(seen) < 2 and time.monotonic() < deadline and proc.poll() is None:
        for kid in _children(proc.pid):
            if kid not in seen:
                try:
                    cmd = _cmdline(kid)
                    if " -m sim " in cmd or " -m rctfc control " in cmd:  # after exec (a fork shows ours)
                        seen[kid] = (cmd, _environ(kid))
                except OSError:
                    pass
        time.sleep(0.01)
    fly_cmdline = _cmdline(proc.pid) if proc.poll() is None else ""
    out, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), [("fly", {"cmd": fly_cmdline}),
                                                                               *seen.values()]


def test_fly_signs_every_flight_with_a_fresh_key_no_command_line_shows(tmp_path):
    r, procs = _watch_fly("mission/hover.yaml", "--duration", "2", "--log-dir", str(tmp_path / "a"))
    assert r.returncode == 0, r.stdout + r.stderr
    (_, fly), (sim_cmd, sim_env), (ctl_cmd, ctl_env) = procs
    assert "-m sim" in sim_cmd and "control" in ctl_cmd
    key = sim_env["RCTFC_SIGNING_KEY"]
    assert len(key) == 64 and ctl_env["RCTFC_SIGNING_KEY"] == key
    for cmd in (fly["cmd"], sim_cmd, ctl_cmd):
        assert key not in cmd and "signing-key" not in cmd
    folder = next((tmp_path / "a").iterdir())
    run = json.loads((folder / "run.json").read_text())
    assert run["simulator"]["signed"] and key not in (folder / "run.json").read_text()
    log = mavutil.mavlink_connection(str(folder / "flight.tlog"), dialect="common")
    log.setup_signing(bytes.fromhex(key), sign_outgoing=False)
    m = log.recv_match(type="SET_ACTUATOR_CONTROL_TARGET")
    assert m is not None and m.get_signed()  # signed with that key (pymavlink verified it)
    r2, procs2 = _watch_fly("mission/hover.yaml", "--duration", "0.5", "--log-dir", str(tmp_path / "b"))
    assert r2.returncode == 0 and procs2[1][1]["RCTFC_SIGNING_KEY"] != key  # fresh per flight


def test_fly_signing_key_option_warns_and_stays_off_the_children_command_lines(tmp_path):
    r, procs = _watch_fly("mission/hover.yaml", "--duration", "0.5", "--log-dir", str(tmp_path),
                          "--signing-key", KEY_HEX)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "warning: --signing-key puts the key on the command line" in r.stderr
    for cmd, env in procs[1:]:
        assert KEY_HEX not in cmd and env["RCTFC_SIGNING_KEY"] == KEY_HEX


def test_key_file_readable_by_others_is_refused_before_anything_starts(tmp_path):
    keyfile = tmp_path / "key"
    keyfile.write_text(KEY_HEX + "\n")
    keyfile.chmod(0o644)
    for cmd in (["sim"], ["control", "mission/hover.yaml"], ["fly", "mission/hover.yaml", "--log-dir",
                                                              str(tmp_path / "runs")]):
        r = subprocess.run([sys.executable, "-m", "rctfc", *cmd, "--signing-key-file", str(keyfile)], cwd=ROOT,
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 2, (cmd, r.stdout, r.stderr)
        assert r.stderr.strip().splitlines()[-1].endswith(f"(allowed: owner only, chmod 600 {keyfile})")
    assert not (tmp_path / "runs").exists()


def test_environment_key_signs_the_simulator(sim_factory, tmp_path):
    report = tmp_path / "sim.json"
    os.environ["RCTFC_SIGNING_KEY"] = KEY_HEX
    try:
        sim = sim_factory("--report", str(report))
    finally:
        del os.environ["RCTFC_SIGNING_KEY"]
    conn = mavutil.mavlink_connection(sim.connect_url, source_system=1, source_component=191, dialect="common")
    conn.mav.heartbeat_send(18, 8, 0, 0, 4)  # unsigned: not served
    assert conn.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0) is None
    assert sim.stop() == 0
    rep = json.loads(report.read_text())
    assert rep["signed"] and rep["link_counters"]["unsigned"] == 1
