#!/usr/bin/env python3
"""Check that the bundled simulator looks like an autopilot to real MAVLink clients (MAVSDK, MAVProxy).

    python tools/check_clients.py [--client-python PY] [--mavproxy PATH] [--only mavsdk|mavproxy] [--require]

Run it with the project's interpreter: it starts `python -m sim --realtime` with it, once per session,
on free loopback ports. The clients live in their own venv (docs/CLIENTS.md). MAVSDK checks run if
`PY -c "import mavsdk"` works (PY: --client-python, default this interpreter); MAVProxy checks run if
--mavproxy is given, or mavproxy.py is next to PY or on PATH. Between simulator and client sits a tap
(a UDP relay) that records what the client asked and how the simulator answered.

Sessions: `mavsdk-gcs` (MAVSDK on a --gcs output: connection, telemetry, health, params, mission,
arm/hold/disarm/land), `mavsdk-offboard` (MAVSDK as the controller: set_actuator_control, offboard
start/stop, land), `mavproxy` (MAVProxy on a --gcs output, driven through its stdin) and
`mavproxy-ardupilot` and `mavsdk-ardupilot` (against `--autopilot ardupilot`: Copter modes, parameters,
arming rules).
Prints `PASS|FAIL|SKIP|NOTE <check>: <detail>` lines and a summary; exits 1 if a check failed (or,
with --require, if a client is missing), else 0. This file is also the MAVSDK driver
(`--mavsdk-driver gcs|offboard`), which PY runs.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import re
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HOME = (47.397742, 8.545594)  # the simulator's default --home (deg)
FAILED: list[str] = []


def report(kind: str, name: str, detail: str = "") -> None:
    if kind == "FAIL":
        FAILED.append(name)
    print(f"{kind:4} {name}: {detail}" if detail else f"{kind:4} {name}", flush=True)


def check(name: str, ok: bool, detail: str = "") -> bool:
    report("PASS" if ok else "FAIL", name, detail)
    return ok


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- the tap: a UDP relay that records both directions -------------------------------------------
class Tap:
    """Relay between peer A (which sends first, to `listen_port`) and peer B at `target_port`."""

    def __init__(self, target_port: int, a_is_client: bool) -> None:
        from pymavlink.dialects.v20 import common as mavlink

        self.a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.a.bind(("127.0.0.1", 0))
        self.b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.b.bind(("127.0.0.1", 0))
        self.listen_port = self.a.getsockname()[1]
        self.target = ("127.0.0.1", target_port)
        self.a_is_client = a_is_client
        self.parsers = {True: mavlink.MAVLink(None), False: mavlink.MAVLink(None)}  # key: from client
        for p in self.parsers.values():
            p.robust_parsing = True
        self.from_client: Counter[str] = Counter()
        self.commands: Counter[str] = Counter()  # "512(148)" etc.
        self.command_ids: set[int] = set()
        self.acks: dict[int, int] = {}  # command -> last result
        self._peer_a = None
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _record(self, from_client: bool, data: bytes) -> None:
        for m in self.parsers[from_client].parse_buffer(data) or []:
            t = m.get_type()
            if from_client:
                self.from_client[t] += 1
                if t in ("COMMAND_LONG", "COMMAND_INT"):
                    arg = f"({m.param1:g})" if m.command in (511, 512) and math.isfinite(m.param1) else ""
                    self.commands[f"{t[8:]} {m.command}{arg}"] += 1
                    self.command_ids.add(m.command)
            elif t == "COMMAND_ACK":
                self.acks[m.command] = m.result

    def _run(self) -> None:
        while not self._stop:
            ready, _, _ = select.select([self.a, self.b], [], [], 0.2)
            for s in ready:
                try:
                    data, addr = s.recvfrom(65535)
                    if s is self.a:
                        self._peer_a = addr
                        self.b.sendto(data, self.target)
                    elif self._peer_a is not None:
                        self.a.sendto(data, self._peer_a)
                except OSError:
                    continue
                self._record((s is self.a) == self.a_is_client, data)

    def close(self) -> None:
        self._stop = True
        self._thread.join(2)
        self.a.close()
        self.b.close()

    def summary(self, client: str) -> None:
        asked = ", ".join(f"{k} x{n}" if n > 1 else k for k, n in sorted(self.commands.items()))
        other = ", ".join(f"{k} x{n}" if n > 1 else k for k, n in sorted(self.from_client.items())
                          if k not in ("COMMAND_LONG", "COMMAND_INT", "HEARTBEAT", "SET_ACTUATOR_CONTROL_TARGET"))
        report("NOTE", f"{client} sent commands", asked or "-")
        report("NOTE", f"{client} sent other requests", other or "-")
        unanswered = sorted(self.command_ids - set(self.acks))
        check(f"{client}: every command it sent was ACKed", not unanswered,
              f"unanswered: {unanswered}" if unanswered else f"{len(self.command_ids)} command ids, results "
              + " ".join(f"{c}:{r}" for c, r in sorted(self.acks.items())))


# --- the simulator --------------------------------------------------------------------------------
class Sim:
    def __init__(self, scenario: str, gcs_port: int | None, autopilot: str = "px4") -> None:
        self.link_port = free_udp_port()
        self.report_path = Path(tempfile.mkstemp(prefix="rctfc-check-", suffix=".json")[1])
        cmd = [sys.executable, "-m", "sim", "--realtime", "--scenario", scenario, "--autopilot", autopilot,
               "--link", f"udpin:127.0.0.1:{self.link_port}", "--report", str(self.report_path)]
        if gcs_port is not None:
            cmd += ["--gcs", f"udpout:127.0.0.1:{gcs_port}", "--gcs-policy", "command"]  # the clients arm and land
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     env=dict(os.environ, PYTHONUNBUFFERED="1"))
        first = self.proc.stdout.readline()
        if "rctfc sim:" not in first:
            raise RuntimeError(f"simulator did not start: {first}{self.proc.stdout.read()}")

    def stop(self, session: str) -> dict:
        alive = self.proc.poll() is None
        if alive:
            self.proc.send_signal(signal.SIGTERM)
        try:
            out, _ = self.proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
        ok = alive and self.proc.returncode == 0 and "Traceback" not in out
        check(f"{session}: simulator ran through the session", ok, "" if ok else out.strip()[-600:])
        try:
            rep = json.loads(self.report_path.read_text())
        except (OSError, ValueError):
            rep = {}
        self.report_path.unlink(missing_ok=True)
        return rep


# --- MAVSDK (parent side) -------------------------------------------------------------------------
def run_mavsdk(client_py: str, scenario: str, thrust: float) -> None:
    for mode in ("gcs", "offboard", "ardupilot"):
        session = f"mavsdk-{mode}"
        if mode in ("gcs", "ardupilot"):  # sim --gcs udpout -> tap -> MAVSDK listening (udpin)
            client_port = free_udp_port()
            tap = Tap(client_port, a_is_client=False)
            sim = Sim(scenario, tap.listen_port, "ardupilot" if mode == "ardupilot" else "px4")
            address = f"udpin://127.0.0.1:{client_port}"
        else:  # MAVSDK (udpout) -> tap -> the simulator's controller link (udpin)
            sim = Sim(scenario, None)
            tap = Tap(sim.link_port, a_is_client=True)
            address = f"udpout://127.0.0.1:{tap.listen_port}"
        cmd = [client_py, "-W", "ignore::FutureWarning", __file__, "--mavsdk-driver", mode, "--address", address,
               "--grpc-port", str(free_udp_port()), "--thrust", f"{thrust:.4f}"]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
            lines, err = proc.stdout.splitlines(), proc.stderr
        except subprocess.TimeoutExpired as e:
            lines, err = (e.stdout or b"").decode().splitlines(), "driver timed out after 240 s"
        got = 0
        for line in lines:
            if line.startswith("CHECK "):
                r = json.loads(line[6:])
                report(r["kind"], f"{session}: {r['name']}", r["detail"])
                got += 1
        if got == 0 or "Traceback" in err:
            check(f"{session}: MAVSDK driver ran", False, err.strip()[-800:])
        time.sleep(0.3)
        tap.close()
        tap.summary(session)
        rep = sim.stop(session)
        c = rep.get("counters", {})
        report("NOTE", f"{session}: simulator counters", " ".join(f"{k}={v}" for k, v in c.items() if v))
        if mode == "offboard":
            rejected = {k: v for k, v in c.items() if k.startswith("rejected") and v}
            check(f"{session}: no actuator command rejected", bool(c) and not rejected, str(rejected or ""))


# --- MAVSDK (driver side, runs in the clients' interpreter) ----------------------------------------
def _emit(kind: str, name: str, detail: str = "") -> None:
    print("CHECK " + json.dumps({"kind": kind, "name": name, "detail": detail}), flush=True)


async def _until(subscribe, pred, timeout_s: float):
    """First value of a MAVSDK telemetry stream that satisfies pred (TimeoutError after timeout_s)."""
    async def scan():
        async for v in subscribe():
            if pred(v):
                return v
    return await asyncio.wait_for(scan(), timeout_s)


async def _step(name: str, coro, timeout_s: float = 15.0, expect_ok: bool = True, show=lambda v: ""):
    """Run one MAVSDK call as a check: PASS when it succeeds (or, expect_ok=False, a NOTE either way)."""
    try:
        value = await asyncio.wait_for(coro, timeout_s)
    except Exception as e:  # noqa: BLE001 - any client error is the check's result
        detail = f"{type(e).__name__}: {e}".strip()
        _emit("FAIL" if expect_ok else "NOTE", name, detail[:300])
        return None
    _emit("PASS" if expect_ok else "NOTE", name, "" if value is None else show(value)[:300])
    return value if value is not None else True


async def _wait(name: str, subscribe, pred, timeout_s: float, show=str):
    try:
        v = await _until(subscribe, pred, timeout_s)
    except TimeoutError:
        _emit("FAIL", name, f"not seen within {timeout_s:g} s")
        return None
    _emit("PASS", name, show(v))
    return v


async def mavsdk_gcs(d) -> None:
    from mavsdk.telemetry import FlightMode, LandedState

    t = d.telemetry
    await _step("info.get_version (AUTOPILOT_VERSION)", d.info.get_version(),
                show=lambda v: f"flight software {v.flight_sw_major}.{v.flight_sw_minor}.{v.flight_sw_patch}")
    await _wait("telemetry.position at home", t.position,
                lambda p: abs(p.latitude_deg - HOME[0]) < 1e-5 and abs(p.longitude_deg - HOME[1]) < 1e-5, 10,
                lambda p: f"{p.latitude_deg:.6f} {p.longitude_deg:.6f} {p.absolute_altitude_m:.1f} m")
    await _wait("telemetry.attitude_euler (ATTITUDE)", t.attitude_euler,
                lambda a: all(math.isfinite(x) for x in (a.roll_deg, a.pitch_deg, a.yaw_deg)), 10,
                lambda a: f"roll {a.roll_deg:.1f} pitch {a.pitch_deg:.1f} yaw {a.yaw_deg:.1f} deg")
    await _wait("telemetry.health all ok and armable", t.health,
                lambda h: all((h.is_gyrometer_calibration_ok, h.is_accelerometer_calibration_ok,
                               h.is_magnetometer_calibration_ok, h.is_local_position_ok, h.is_global_position_ok,
                               h.is_home_position_ok, h.is_armable)), 15, lambda h: "")
    await _wait("telemetry.home (HOME_POSITION)", t.home, lambda p: abs(p.latitude_deg - HOME[0]) < 1e-5, 15,
                lambda p: f"{p.latitude_deg:.6f} {p.longitude_deg:.6f}")
    await _wait("flight_mode HOLD at boot (PX4 AUTO.LOITER)", t.flight_mode, lambda m: m == FlightMode.HOLD, 5)
    await _wait("armed False at boot", t.armed, lambda a: a is False, 5)
    await _wait("landed_state ON_GROUND (EXTENDED_SYS_STATE)", t.landed_state,
                lambda s: s == LandedState.ON_GROUND, 10)
    params = await _step("param.get_all_params", d.param.get_all_params(), 30)
    if params:
        names = sorted(p.name for p in params.float_params)
        _emit("PASS" if {"COM_OF_LOSS_T", "MPC_LAND_SPEED"} <= set(names) else "FAIL",
              "parameters COM_OF_LOSS_T, MPC_LAND_SPEED present", ", ".join(names))
    items = await _step("mission_raw.download_mission", d.mission_raw.download_mission(), 20,
                        show=lambda v: f"{len(v)} items")
    if items is not None and items is not True and len(items) != 0:
        _emit("FAIL", "mission is empty", f"{len(items)} items")
    if await _step("action.arm", d.action.arm()):
        await _wait("armed True after arm", t.armed, lambda a: a is True, 5)
    if await _step("action.hold (DO_SET_MODE AUTO.LOITER)", d.action.hold()):
        await _wait("flight_mode HOLD after hold", t.flight_mode, lambda m: m == FlightMode.HOLD, 5)
    if await _step("action.disarm", d.action.disarm()):
        await _wait("armed False after disarm", t.armed, lambda a: a is False, 5)
    await _step("action.takeoff (the simulator has no takeoff mode)", d.action.takeoff(), 15, expect_ok=False)
    if await _step("action.arm (again)", d.action.arm()) and await _step("action.land (NAV_LAND)", d.action.land()):
        await _wait("flight_mode LAND after land", t.flight_mode, lambda m: m == FlightMode.LAND, 5)
        await _wait("disarmed on touchdown", t.armed, lambda a: a is False, 15)


async def mavsdk_ardupilot(d) -> None:
    """MAVSDK against `--autopilot ardupilot`: it must recognise ArduPilot and map the Copter modes."""
    from mavsdk.telemetry import FlightMode

    t = d.telemetry
    await _step("info.get_version (AUTOPILOT_VERSION)", d.info.get_version(),
                show=lambda v: f"flight software {v.flight_sw_major}.{v.flight_sw_minor}.{v.flight_sw_patch}")
    await _wait("flight_mode STABILIZED at boot (Copter STABILIZE)", t.flight_mode,
                lambda m: m == FlightMode.STABILIZED, 10)
    params = await _step("param.get_all_params", d.param.get_all_params(), 30)
    if params:
        names = {p.name for p in params.float_params} | {p.name for p in params.int_params}
        _emit("PASS" if {"MOT_THST_HOVER", "GUID_OPTIONS", "GUID_TIMEOUT"} <= names else "FAIL",
              "parameters MOT_THST_HOVER, GUID_OPTIONS, GUID_TIMEOUT present", ", ".join(sorted(names))[:300])
    await _step("param.set_param_int GUID_OPTIONS 8", d.param.set_param_int("GUID_OPTIONS", 8))
    if await _step("action.arm", d.action.arm()):
        await _wait("armed True after arm", t.armed, lambda a: a is True, 5)
    if await _step("action.hold (DO_SET_MODE LOITER)", d.action.hold()):
        await _wait("flight_mode HOLD after hold (Copter LOITER)", t.flight_mode, lambda m: m == FlightMode.HOLD, 5)
    if await _step("action.land (NAV_LAND -> LAND)", d.action.land()):
        await _wait("flight_mode LAND after land", t.flight_mode, lambda m: m == FlightMode.LAND, 5)
        await _wait("disarmed on touchdown", t.armed, lambda a: a is False, 15)


async def mavsdk_offboard(d, thrust: float) -> None:
    from mavsdk.offboard import ActuatorControl, ActuatorControlGroup
    from mavsdk.telemetry import FlightMode

    t = d.telemetry

    def control(c: float):
        return ActuatorControl([ActuatorControlGroup([c, c, c, c, 0.0, 0.0, 0.0, 0.0])])

    if not await _step("action.arm", d.action.arm()):
        return
    await _step("offboard.set_actuator_control (SET_ACTUATOR_CONTROL_TARGET)", d.offboard.set_actuator_control(
        control(thrust)))
    await asyncio.sleep(1.5)  # MAVSDK streams the setpoint at 20 Hz; PX4 wants the stream running before OFFBOARD
    if not await _step("offboard.start (DO_SET_MODE OFFBOARD)", d.offboard.start()):
        return
    await _wait("flight_mode OFFBOARD", t.flight_mode, lambda m: m == FlightMode.OFFBOARD, 5)
    await _wait(f"climbs on rotor commands c={thrust:.3f}", t.position, lambda p: p.relative_altitude_m > 1.0, 10,
                lambda p: f"relative altitude {p.relative_altitude_m:.2f} m")
    await _step("offboard.stop", d.offboard.stop())
    await _wait("flight_mode HOLD after offboard.stop", t.flight_mode, lambda m: m == FlightMode.HOLD, 5)
    if await _step("action.land", d.action.land()):
        await _wait("flight_mode LAND", t.flight_mode, lambda m: m == FlightMode.LAND, 5)
        await _wait("lands and disarms", t.armed, lambda a: a is False, 40)


async def mavsdk_driver(mode: str, address: str, grpc_port: int, thrust: float) -> None:
    from mavsdk import System

    d = System(port=grpc_port)
    await d.connect(system_address=address)
    if await _wait("core.connection_state is_connected", d.core.connection_state, lambda s: s.is_connected, 30):
        if mode == "gcs":
            await mavsdk_gcs(d)
        elif mode == "ardupilot":
            await mavsdk_ardupilot(d)
        else:
            await mavsdk_offboard(d, thrust)


# --- MAVProxy -------------------------------------------------------------------------------------
class MavProxy:
    """mavproxy.py driven through its stdin; its output is read by a thread."""

    def __init__(self, exe: str, master: str) -> None:
        self.proc = subprocess.Popen([exe, f"--master={master}", "--no-state"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     cwd=tempfile.gettempdir())
        self.lines: list[str] = []
        self.cursor = 0
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def send(self, command: str) -> None:
        self.cursor = len(self.lines)
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def expect(self, pattern: str, timeout_s: float = 5.0) -> str | None:
        """First output line since the last send() that matches pattern (None on timeout)."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        i = self.cursor
        while time.monotonic() < deadline:
            while i < len(self.lines):
                if rx.search(self.lines[i]):
                    return self.lines[i].strip()
                i += 1
            time.sleep(0.05)
        return None

    def close(self) -> str:
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        return "\n".join(self.lines)


def _param_count(autopilot: str) -> int:
    sys.path.insert(0, str(ROOT))
    from rctfc.vehicle import VehicleParams
    from sim.autopilot import Autopilot, FailsafeConfig
    from sim.personality import PERSONALITIES

    return len(Autopilot(VehicleParams(), FailsafeConfig(), True, PERSONALITIES[autopilot]).params)


def run_mavproxy(exe: str, scenario: str, transcript: Path | None, autopilot: str = "px4") -> None:
    session = "mavproxy" if autopilot == "px4" else f"mavproxy-{autopilot}"
    client_port = free_udp_port()
    tap = Tap(client_port, a_is_client=False)
    sim = Sim(scenario, tap.listen_port, autopilot)
    mp = MavProxy(exe, f"udpin:127.0.0.1:{client_port}")

    def step(name: str, command: str | None, *patterns: str, timeout_s: float = 8.0) -> bool:
        if command is not None:
            mp.send(command)
        for pat in patterns:
            line = mp.expect(pat, timeout_s)
            if line is None:
                return check(f"{session}: {name}", False, f"no line matching {pat!r}")
        return check(f"{session}: {name}", True, line if patterns else "")

    try:
        step("detects the vehicle", None, r"Detected vehicle 1:1", timeout_s=20)
        if autopilot == "ardupilot":
            _ardupilot_steps(step, mp, session)
        else:
            _px4_steps(step, mp, session)
    finally:
        text = mp.close()
        if transcript is not None:
            transcript.write_text(text + "\n")
        time.sleep(0.3)
        tap.close()
    tap.summary(session)
    rep = sim.stop(session)
    report("NOTE", f"{session}: simulator counters",
           " ".join(f"{k}={v}" for k, v in rep.get("counters", {}).items() if v))


def _px4_steps(step, mp: MavProxy, session: str) -> None:
    step("shows the PX4 mode from HEARTBEAT", None, r"Mode LOITER", timeout_s=10)
    step("fetches the parameters", None, rf"Received {_param_count('px4')} parameters", timeout_s=20)
    mp.send("status")
    shown = [n for n in ("HEARTBEAT", "SYS_STATUS", "ATTITUDE", "GLOBAL_POSITION_INT", "VFR_HUD", "GPS_RAW_INT")
             if mp.expect(rf"\b{n} {{", 5)]
    check(f"{session}: status shows the telemetry", len(shown) == 6, " ".join(shown))
    step("arm throttle", "arm throttle", r"COMPONENT_ARM_DISARM: ACCEPTED", r"(?<!DIS)ARMED")
    step("disarm", "disarm", r"COMPONENT_ARM_DISARM: ACCEPTED", r"DISARMED")
    mp.send("mode LAND")
    if mp.expect(r"Mode LAND", 3):
        check(f"{session}: 'mode LAND' (MAVProxy's mode command)", True)
    else:
        bug = mp.expect(r"not a float", 0.1)
        why = f"client bug, MAVProxy hands its PX4 mode tuple to set_mode_px4 ({bug!r}); " \
            "'long DO_SET_MODE 1 MAIN SUB' works"
        report("NOTE" if bug else "FAIL", f"{session}: 'mode LAND' (MAVProxy's mode command)",
               why if bug else "no mode change")
    step("arm throttle (again)", "arm throttle", r"COMPONENT_ARM_DISARM: ACCEPTED")
    step("long DO_SET_MODE 1 4 6 -> AUTO.LAND, lands, disarms", "long DO_SET_MODE 1 4 6",
         r"DO_SET_MODE: ACCEPTED", r"Mode LAND", r"DISARMED", timeout_s=15)
    step("long DO_SET_MODE 1 4 3 -> AUTO.LOITER", "long DO_SET_MODE 1 4 3", r"Mode LOITER")
    step("arm throttle (in LOITER)", "arm throttle", r"COMPONENT_ARM_DISARM: ACCEPTED")
    step("command_int NAV_LAND -> AUTO.LAND, disarms", "command_int GLOBAL NAV_LAND 0 0 0 0 0 0 0 0 0",
         r"NAV_LAND: ACCEPTED", r"Mode LAND", r"DISARMED", timeout_s=15)
    step("wp list (empty mission)", "wp list", r"Requesting 0 waypoints")
    step("param show", "param show COM_OF_LOSS_T", r"COM_OF_LOSS_T\s+\d")
    step("an unknown command is ACKed, refused (UNSUPPORTED, or DENIED by the ground-station policy)", "long 12345",
         r"COMMAND_ACK \{command : 12345, result : [23]\b")


def _ardupilot_steps(step, mp: MavProxy, session: str) -> None:
    """MAVProxy is ArduPilot's own ground station: its mode names, parameters and arming as a Copter's."""
    step("shows the Copter mode from HEARTBEAT", None, r"Mode STABILIZE", timeout_s=10)
    step("fetches the parameters", None, rf"Received {_param_count('ardupilot')} parameters", timeout_s=20)
    step("param show GUID_OPTIONS (ArduPilot's default 0)", "param show GUID_OPTIONS", r"GUID_OPTIONS\s+0\b")
    mp.send("param set GUID_OPTIONS 8")  # MAVProxy prints nothing on success: read it back
    time.sleep(1.0)
    step("param set GUID_OPTIONS 8 (thrust is thrust), read back", "param show GUID_OPTIONS", r"GUID_OPTIONS\s+8\b")
    step("param set GUID_TIMEOUT 9 is refused (range 0.1-5 s)", "param set GUID_TIMEOUT 9", r"GUID_TIMEOUT: 9 refused")
    step("mode LAND (MAVProxy's mode command)", "mode LAND", r"Mode LAND")
    step("arm throttle in LAND is refused", "arm throttle", r"Mode not armable")
    step("mode GUIDED", "mode GUIDED", r"Mode GUIDED")
    step("arm throttle (in GUIDED)", "arm throttle", r"COMPONENT_ARM_DISARM: ACCEPTED", r"(?<!DIS)ARMED")
    step("mode LOITER", "mode LOITER", r"Mode LOITER")
    step("mode LAND -> lands, disarms", "mode LAND", r"Mode LAND", r"DISARMED", timeout_s=15)
    step("mode GUIDED_NOGPS", "mode GUIDED_NOGPS", r"Mode GUIDED_NOGPS")
    step("mode AUTO is refused (not flown here)", "mode AUTO", r"DO_SET_MODE: UNSUPPORTED")


# --- main -----------------------------------------------------------------------------------------
def _hover_thrust(scenario: str) -> float:
    """Rotor command 15 % above hover for the nominal vehicle (w^2 = c w_max^2)."""
    sys.path.insert(0, str(ROOT))
    from rctfc.vehicle import w2_to_rotor_command
    from sim.scenario import load_scenario

    nominal = load_scenario(scenario).nominal
    return 1.15 * w2_to_rotor_command(nominal.hover_w_rad_s ** 2, nominal)


def _find_mavproxy(given: str | None, client_py: str) -> str | None:
    if given:
        return given
    beside = Path(client_py).parent / "mavproxy.py"
    return str(beside) if beside.exists() else shutil.which("mavproxy.py")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--client-python", default=sys.executable, help="interpreter with mavsdk (default: this one)")
    ap.add_argument("--mavproxy", default=None, help="path of mavproxy.py (default: beside --client-python or PATH)")
    ap.add_argument("--only", choices=("mavsdk", "mavproxy"), default=None)
    ap.add_argument("--scenario", default="nominal")
    ap.add_argument("--require", action="store_true", help="a missing client is a failure, not a skip")
    ap.add_argument("--transcript", type=Path, default=None, help="write MAVProxy's console output here")
    ap.add_argument("--mavsdk-driver", choices=("gcs", "offboard", "ardupilot"), help=argparse.SUPPRESS)
    ap.add_argument("--address", help=argparse.SUPPRESS)
    ap.add_argument("--grpc-port", type=int, default=50051, help=argparse.SUPPRESS)
    ap.add_argument("--thrust", type=float, default=0.36, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.mavsdk_driver:
        asyncio.run(mavsdk_driver(args.mavsdk_driver, args.address, args.grpc_port, args.thrust))
        return 0

    t0 = time.monotonic()
    missing = "FAIL" if args.require else "SKIP"
    if args.only in (None, "mavsdk"):
        probe = subprocess.run([args.client_python, "-W", "ignore", "-c", "import mavsdk, importlib.metadata as m; "
                                "print(m.version('mavsdk'))"], capture_output=True, text=True)
        if probe.returncode == 0:
            report("NOTE", "mavsdk", f"version {probe.stdout.strip()} ({args.client_python})")
            run_mavsdk(args.client_python, args.scenario, _hover_thrust(args.scenario))
        else:
            report(missing, "mavsdk", f"not importable by {args.client_python} (see docs/CLIENTS.md)")
    if args.only in (None, "mavproxy"):
        exe = _find_mavproxy(args.mavproxy, args.client_python)
        if exe:
            ver = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=60).stdout
            m = re.search(r"Version:\s*(\S+)", ver)
            report("NOTE", "mavproxy", f"version {m.group(1) if m else '?'} ({exe})")
            run_mavproxy(exe, args.scenario, args.transcript)
            run_mavproxy(exe, args.scenario, None, "ardupilot")
        else:
            report(missing, "mavproxy", "mavproxy.py not found (give --mavproxy; see docs/CLIENTS.md)")
    print(f"{'FAILED' if FAILED else 'OK'}: {len(FAILED)} failed check(s) in {time.monotonic() - t0:.0f} s"
          + (f": {', '.join(FAILED)}" if FAILED else ""), flush=True)
    return 1 if FAILED else 0


if __name__ == "__main__":
    raise SystemExit(main())
