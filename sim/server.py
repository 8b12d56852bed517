"""The simulator process's loop: a plant behind an autopilot-like MAVLink link (the I/O edge).

Clocks
- Lockstep (default): sim time advances one control period when the controller's
  SET_ACTUATOR_CONTROL_TARGET for the state just sent arrives (matched by time stamp, so a duplicated
  or stale command never steps twice). The command computed from the state at t_k is applied over
  [t_k, t_k+1): no extra step of delay. If no command arrives within `resend_s` (wall), the state is
  sent again (a lost datagram never hangs the loop). Start-up is part of lockstep: time stays frozen
  (the state re-sent every `resend_s`) until the first valid command armed in OFFBOARD for the current
  state, whatever the wall clock does, so identical inputs give bit-identical trajectories from t = 0
  whatever the link loses. After that start, armed with no valid command (for this state or an older
  one) for `link_timeout_s` (wall), the simulator falls back to real-time free running, so that the
  failsafe (counted in sim time) can act; lockstep resumes when commands do.
- Real time: steps paced by the wall clock times `speed`; the newest valid command is held (zero-order
  hold); a step armed in OFFBOARD whose command is not for the previous state counts as `late`.

Streams are timed on a stream clock: sim time, plus wall time spent waiting while nothing steps.

Peers (rctfc/link.py does the checks and counts every drop)
- The controller link serves one controller: the first whose HEARTBEAT arrives (the handshake), or
  the one named by `controller_peer` / `controller_sysid`. Nothing is sent on it before that, and
  nothing from anyone else is read or answered. A new controller can take over only while the
  vehicle is disarmed and the current one has been silent for `peer_timeout_s`.
- A ground-station output serves its configured address (udpout) or its first HEARTBEAT sender
  (udpin). Its policy: `observe` (telemetry and read-only requests; other commands get COMMAND_ACK
  DENIED) or `command` (also arm/disarm, mode, land). Rotor commands come only from the controller.
- With a signing key, the controller link and `command` ground stations accept only signed input;
  `observe` ground stations may be unsigned (they cannot change anything).
"""

from __future__ import annotations

import math
import os
import select
import time
from dataclasses import dataclass, field

from rctfc.link import CONTROLLER_POLICY, GCS_POLICIES, Link, Policy, is_heartbeat, open_link, sum_counters
from sim import services, telemetry
from sim.autopilot import (
    ARM_FORCE_MAGIC,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_UNSUPPORTED,
    Autopilot,
    FailsafeConfig,
    check_actuator_command,
    check_attitude_target,
)
from sim.params import apply_overrides
from sim.personality import PERSONALITIES, with_actuator_mixer
from sim.services import as_int
from sim.streams import ARDUPILOT_STREAM_GROUPS, DEFAULT_RATES_HZ, REALISTIC_RATES_HZ, StreamSchedule
from sim.truth import TruthLog
from sim.wire import DelayedLink

GCS_DRAIN_POLLS = 50
DRAIN_MAX = 64  # datagrams read from one socket per drain: a flooded port cannot stall the loop
LOCAL_ONLY = {"SET_ACTUATOR_CONTROL_TARGET", "SET_ATTITUDE_TARGET", "COMMAND_LONG", "COMMAND_INT", "TIMESYNC",
              "PING", "SET_MODE", "REQUEST_DATA_STREAM", "SET_MESSAGE_INTERVAL", *services.HANDLED}
MSG_SET_MODE = 11
MSG_AUTOPILOT_VERSION = 148
MSG_HOME_POSITION = 242
BAD_DATA = ("bad_crc", "unsigned", "bad_signature", "replay", "future")  # the report's `bad_data` sums these


@dataclass
class SimOptions:
    link_url: str = "udpin:127.0.0.1:14540"
    gcs_urls: list[str] = field(default_factory=list)
    lockstep: bool = True
    speed: float = 1.0  # real-time mode: sim seconds per wall second
    duration_s: float | None = None  # sim time; None runs until stopped
    system_id: int = 1
    resend_s: float = 0.02  # lockstep: resend the state after this much wall time without a command
    link_timeout_s: float = 0.5  # lockstep: armed and silent this long (wall) -> free running
    spin_s: float = 1e-3  # lockstep: poll this long for the command before sleeping (UdpLink.recv)
    home: telemetry.Home = field(default_factory=telemetry.Home)
    stream_rates_hz: dict[str, float] = field(default_factory=dict)  # overrides of streams.DEFAULT_RATES_HZ
    signing_key: bytes | None = None  # MAVLink 2 signing on every output: unsigned input is dropped
    drop_p: float = 0.0  # fault injection on the controller link: datagram loss probability, each way
    autopilot: str = "px4"  # personality (sim/personality.py): px4 | ardupilot
    mixer: str = "passthrough"  # SET_ACTUATOR_CONTROL_TARGET: per-rotor (passthrough) | PX4 group 0 (quad-plus)
    truth_path: str | None = None  # write the true state of every control step here (sim/truth.py)
    telemetry: str = "paired"  # paired: the state pair every tick | realistic: streams at their own rates
    params: list[tuple[str, float]] = field(default_factory=list)  # start values (--param-set NAME=VALUE)
    controller_peer: tuple[str, int] | None = None  # the only address the controller link serves
    controller_sysid: int | None = None  # the only system id the controller link serves
    gcs_policy: str = "observe"  # what ground stations may do (rctfc.link.GCS_POLICIES)
    peer_timeout_s: float = 3.0  # disarmed and silent this long (wall): a new controller may claim the link


class Output:
    """One MAVLink output (the controller link or a ground station) with its own stream rates."""

    def __init__(self, link: Link, is_controller: bool, rates_hz: dict[str, float] | None, policy: Policy) -> None:
        self.link = link
        self.is_controller = is_controller
        self.policy = policy
        self.streams = StreamSchedule(rates_hz)
        self.claims_seen = 0  # the link's claims greeted with a HEARTBEAT

    def describe(self) -> dict:
        return {"role": "controller" if self.is_controller else "gcs", "url": self.link.url,
                "policy": self.policy.name, "peer": self.link.gate.describe(), **self.link.counters.as_dict()}


class SimServer:
    def __init__(self, scenario, options: SimOptions) -> None:
        self.scenario = scenario
        self.options = options
        self.realistic = options.telemetry == "realistic"
        if self.realistic:  # sensor_delay_s is the wire's latency then, not a delay of the state's content
            from dataclasses import replace

            scenario = replace(scenario, sensor_delay_s=0.0)
        self.rig = scenario.make_rig()  # plant + transport delays + sensor model (sim/rig.py)
        self.plant = self.rig.plant
        self.autopilot = Autopilot(
            scenario.nominal,
            FailsafeConfig(failsafe_timeout_s=scenario.failsafe_timeout_s),
            scenario.ground.enabled,
            self._personality(options),
        )
        apply_overrides(self.autopilot.params, options.params, options.autopilot)  # before any socket opens
        self.period_us = round(1e6 / scenario.control_rate_hz)
        self.substeps = max(1, round(scenario.physics_rate_hz / scenario.control_rate_hz))
        self.dt_phys_s = self.period_us * 1e-6 / self.substeps
        self.tick = 0
        self.stream_clock_s = 0.0
        self.applied: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self.counters: dict[str, int] = {
            "steps": 0, "resends": 0, "stale_commands": 0, "late": 0, "offboard_steps": 0, "free_run_steps": 0,
            "rejected_target": 0, "rejected_group": 0, "rejected_range": 0, "rejected_non_finite": 0,
            "rejected_unsupported": 0,
            "forwarded": 0,
        }
        self.stop_requested = False
        rates = {**DEFAULT_RATES_HZ, **options.stream_rates_hz}
        ctrl_rates = {**REALISTIC_RATES_HZ[options.autopilot], **options.stream_rates_hz} if self.realistic else rates
        link = self._open(options.link_url, CONTROLLER_POLICY)
        self.wire: DelayedLink | None = None
        wire_s = (self.scenario.sensor_delay_s, self.scenario.sensor_jitter_s)
        if self.realistic and (wire_s[0] > 0 or wire_s[1] > 0):
            link = self.wire = DelayedLink(link, *wire_s, seed=scenario.seed)
            self.wire.clock = time.monotonic
        self.controller = Output(link, True, ctrl_rates, CONTROLLER_POLICY)
        gcs_policy = GCS_POLICIES[options.gcs_policy]
        self.outputs = [self.controller] + [Output(self._open(u, gcs_policy), False, rates, gcs_policy)
                                            for u in options.gcs_urls]
        if options.drop_p > 0:
            self.controller.link.set_drop(options.drop_p, scenario.seed)
        self._polls = 0
        self._by_fd = {o.link.fileno(): o for o in self.outputs}
        self._fds = list(self._by_fd)
        self._last_valid_wall = -math.inf
        self._cmd_stamp_ms = -1  # stamp (ms) of the newest accepted command
        self._t0_wall = time.monotonic()
        self.truth = TruthLog(options.truth_path) if options.truth_path else None
        self._last_step_wall = self._t0_wall
        self.started = False  # the first setpoint armed in OFFBOARD has arrived (lockstep time runs from it)
        self.autopilot.internal.set_dt(self.period_us * 1e-6)
        if not self.plant.on_ground:
            self.autopilot.boot_in_air(self.plant.pos)
        self._report_state()

    @staticmethod
    def _personality(options: SimOptions):
        p = PERSONALITIES[options.autopilot]
        return with_actuator_mixer(p) if options.mixer == "quad-plus" else p

    def _open(self, url: str, policy: Policy) -> Link:
        """A link that serves one peer (module docstring); signed input only if it may command."""
        o = self.options
        link = open_link(url, o.system_id, 1)
        if o.signing_key is not None:
            link.enable_signing(o.signing_key, accept_unsigned=policy is GCS_POLICIES["observe"])
        if policy is CONTROLLER_POLICY:
            claim = is_heartbeat if o.controller_peer is None else _anything  # a named peer needs no handshake
            link.pin(o.controller_peer, o.controller_sysid, None, claim, True, o.peer_timeout_s,
                     lambda: self.autopilot.armed)
        else:
            link.pin(claim=is_heartbeat, pin_ids=False, timeout_s=o.peer_timeout_s, locked=lambda: False)
        return link

    # --- time ---------------------------------------------------------------------------------
    @property
    def t_us(self) -> int:
        return self.tick * self.period_us

    @property
    def t_s(self) -> float:
        return self.tick * self.period_us * 1e-6

    def _matches_tick(self, time_usec: int) -> bool:
        """A command is for the current state if it echoes its time stamp (in us, or in ms as MAVSDK does)."""
        t_ms = self.t_us // 1000
        return time_usec // 1000 == t_ms or time_usec == t_ms

    # --- the loop ------------------------------------------------------------------------------
    def run(self) -> None:
        self._publish()
        wall_next = time.monotonic()
        end_tick = None if self.options.duration_s is None else round(self.options.duration_s * 1e6 / self.period_us)
        while not self.stop_requested and (end_tick is None or self.tick < end_tick):
            if self.options.lockstep and not self._free_running_now():
                if self._wait_lockstep():
                    self._advance()
                wall_next = time.monotonic()
            else:
                self._wait_until(wall_next)
                # late: a step without the command for the state just sent (paired telemetry only: with
                # realistic telemetry setpoints come on the controller's own clock, not per state)
                if not self.realistic and self._expects_commands():
                    self.counters["offboard_steps"] += 1  # the denominator of the late fraction (rctfc fly)
                    if self._cmd_stamp_ms != self.t_us // 1000:
                        self.counters["late"] += 1
                if self.options.lockstep:
                    self.counters["free_run_steps"] += 1
                self._advance()
                speed = self.options.speed if not self.options.lockstep else 1.0
                wall_next = max(wall_next + self.period_us * 1e-6 / speed, time.monotonic() - 0.1)
        self._flush_statustexts()

    def _poll(self, timeout_s: float, spin_s: float = 0.0) -> bool:
        """Wait up to timeout_s for input on any output and handle it. True if the current tick's command came.

        The controller link is polled first, spinning up to spin_s (see UdpLink.recv); ground station
        inputs are drained on every GCS_DRAIN_POLLS-th call and whenever the controller is quiet."""
        ctrl = self.controller
        if len(self._fds) == 1:
            msgs = ctrl.link.recv(timeout_s, spin_s)
            return self._handle_all(ctrl, msgs) if msgs else False
        self._polls += 1
        got = False
        if self._polls % GCS_DRAIN_POLLS == 0:
            for out in self.outputs[1:]:
                got = self._drain(out) or got
        if spin_s > 0.0 and (msgs := ctrl.link.recv(min(spin_s, timeout_s), spin_s)):
            return self._handle_all(ctrl, msgs) or got
        ready, _, _ = select.select(self._fds, [], [], max(0.0, timeout_s - spin_s))
        for fd in ready:
            got = self._drain(self._by_fd[fd]) or got
        return got

    def _drain(self, out: Output) -> bool:
        """Handle up to DRAIN_MAX queued datagrams of one output (dropped ones too: they count)."""
        got = False
        counters = out.link.counters
        for _ in range(DRAIN_MAX):
            before = counters.datagrams_in
            msgs = out.link.recv(0.0)
            if msgs:
                got = self._handle_all(out, msgs) or got
            elif counters.datagrams_in == before:
                break  # nothing queued
        return got

    def _wait_lockstep(self) -> bool:
        deadline = time.monotonic() + self.options.resend_s
        while not self.stop_requested:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            if self._poll(remaining, self.options.spin_s):
                return True
        self.counters["resends"] += 1
        self.stream_clock_s += self.options.resend_s
        self._publish()
        return False

    def _wait_until(self, wall_deadline: float) -> None:
        wire = self.wire
        while not self.stop_requested:
            now = time.monotonic()
            if wire is not None:
                wire.flush(now)
            remaining = wall_deadline - now
            if remaining <= 0:
                return
            self._poll(remaining if wire is None else max(0.0, min(remaining, wire.next_due_s - now)))

    def _advance(self) -> None:
        ap = self.autopilot
        if (sp := ap.inner_setpoint()) is not None:
            # the setpoint travels through the transport delay; the autopilot's loops run every physics step
            self.rig.command(sp)
            self.rig.advance(self.substeps, self.dt_phys_s, lambda s, dt: ap.inner_rotor_commands(s, self.plant, dt))
            rotors = ap.last_inner_rotors
        else:
            rotors = ap.rotor_commands(self.plant)
            self.rig.command(rotors)
            self.rig.advance(self.substeps, self.dt_phys_s)
        self.tick += 1
        self._last_step_wall = time.monotonic()
        self.counters["steps"] += 1
        self.stream_clock_s += self.period_us * 1e-6
        self.applied = rotors if rotors is not None else (0.0, 0.0, 0.0, 0.0)
        self.autopilot.update(self.t_s, self.plant)
        self._report_state()
        self._publish()

    def _report_state(self) -> None:
        self.reported = self.rig.measure()
        if self.truth is not None:
            self.truth.add(self.t_s, self.plant)

    # --- output -------------------------------------------------------------------------------
    def _publish(self) -> None:
        """The state pair to the controller, then whatever streams are due on every output."""
        t_us = self.t_us
        t_ms = t_us // 1000
        ctrl = self.controller
        if not self.realistic:
            ctrl.link.send(*telemetry.state_pair(ctrl.link.mav, self.reported, t_ms))
        for out in self.outputs:
            due = out.streams.due(self.stream_clock_s)
            if out.is_controller and not self.realistic:
                due = [n for n in due if n not in ("ATTITUDE_QUATERNION", "LOCAL_POSITION_NED")]
            if due:
                mav = out.link.mav
                out.link.send(*[telemetry.build(n, mav, self.reported, t_ms, t_us, self.autopilot, self.plant,
                                                self.options.home, self.applied, self.counters) for n in due])
        if self.autopilot.messages:
            self._flush_statustexts()

    def _flush_statustexts(self) -> None:
        for severity, text in self.autopilot.messages:
            for out in self.outputs:
                out.link.send(out.link.mav.statustext_encode(severity, text[:50].encode()))
        self.autopilot.messages.clear()

    # --- input --------------------------------------------------------------------------------
    def _handle_all(self, out: Output, msgs) -> bool:
        got = False
        for m in msgs:
            got = self._handle(out, m) or got
        return got

    def _handle(self, out: Output, m) -> bool:
        mtype = m.get_type()
        if mtype in ("SET_ACTUATOR_CONTROL_TARGET", "SET_ATTITUDE_TARGET"):
            return self._on_setpoint(out, m)
        if out.claims_seen != out.link.gate.claims:  # a new peer: greet it at once
            out.claims_seen = out.link.gate.claims
            out.link.send(telemetry.heartbeat(out.link.mav, self.autopilot))
        if not out.policy.allows(m):
            out.link.counters.refused += 1
            if mtype in ("COMMAND_LONG", "COMMAND_INT") and self._for_us(m):
                out.link.send(out.link.mav.command_ack_encode(m.command, MAV_RESULT_DENIED, 0, 0,
                                                              m.get_srcSystem(), m.get_srcComponent()))
            return False
        if mtype in ("COMMAND_LONG", "COMMAND_INT"):
            self._on_command(out, m)
        elif mtype == "SET_MODE":
            self._on_set_mode(out, m)
        elif mtype == "REQUEST_DATA_STREAM":
            self._on_request_data_stream(out, m)
        elif mtype in services.HANDLED:
            if self._for_us(m) and (replies := services.answer(m, out.link.mav, self.autopilot)):
                out.link.send(*replies)
        elif mtype == "TIMESYNC":
            if m.tc1 == 0:
                out.link.send(out.link.mav.timesync_encode(self._vehicle_clock_ns(), m.ts1))
        elif mtype == "PING":
            if m.target_system == 0:
                out.link.send(out.link.mav.ping_encode(m.time_usec, m.seq, m.get_srcSystem(), m.get_srcComponent()))
        elif out.is_controller and mtype not in LOCAL_ONLY:
            buf = bytes(m.get_msgbuf())
            for gcs in self.outputs[1:]:
                gcs.link.send_bytes(buf)
            self.counters["forwarded"] += 1
        return False

    def _on_setpoint(self, out: Output, m) -> bool:
        """An offboard setpoint: validated, matched to the tick in lockstep, handed to the input stages.
        True if it is the current tick's command."""
        if not out.is_controller:  # (ground-station policies never allow it: a second guard)
            out.link.counters.refused += 1
            return False
        ap = self.autopilot
        attitude = m.get_type() == "SET_ATTITUDE_TARGET"
        group0 = self.options.mixer == "quad-plus"
        if attitude:
            reason = check_attitude_target(m, self.options.system_id, ap.personality.px4_encoding)
        else:
            reason = check_actuator_command(m, self.options.system_id, group0)
        if reason is not None:
            self.counters["rejected_" + reason] += 1
            return False
        # the state's stamp echoed: time_boot_ms (ms) in SET_ATTITUDE_TARGET, time_usec in #139
        ap.offboard_signal.setpoint(self.stream_clock_s)  # any valid setpoint is proof of life (OffboardRule)
        for_tick = m.time_boot_ms == self.t_us // 1000 if attitude else self._matches_tick(m.time_usec)
        if self.options.lockstep and not self._free_running_now() and not for_tick:
            self.counters["stale_commands"] += 1
            # a valid setpoint for an older state: the controller is alive, only behind (a loaded machine,
            # lost datagrams); lockstep keeps waiting instead of falling back to free running
            self._last_valid_wall = time.monotonic()
            return False
        if attitude:
            ap.accept_attitude_target(m, self.t_s)
        else:
            ap.accept_command(m.controls, self.t_s, group0)
        self._last_valid_wall = time.monotonic()
        self._cmd_stamp_ms = self.t_us // 1000 if for_tick else -1
        if not self.started:  # start-up: time stays frozen until the first setpoint armed in OFFBOARD
            if not (for_tick and self._expects_commands()):
                return False
            self.started = True
        return True

    def _expects_commands(self) -> bool:
        """Armed in OFFBOARD: every step should have a fresh command (ArduPilot's GUIDED holds position
        until the first target, so only once one came)."""
        ap = self.autopilot
        return ap.armed and ap.in_external_mode and (ap.personality.px4_encoding or ap.setpoint is not None)

    def _free_running_now(self) -> bool:
        """Lockstep fallback: after the start, armed and without a valid command for link_timeout_s (wall)."""
        return self.started and self.autopilot.armed and \
            time.monotonic() - self._last_valid_wall > self.options.link_timeout_s

    def _vehicle_clock_ns(self) -> int:
        """TIMESYNC tc1: the vehicle's time since boot, the clock of every time_boot_ms it sends (sim
        time; in real time it runs with the wall clock, and between steps the wall time since the last one
        is added, scaled by the speed). Paired telemetry keeps the wall clock since start."""
        if not self.realistic:
            return time.monotonic_ns() - int(self._t0_wall * 1e9)
        since_step_s = min(time.monotonic() - self._last_step_wall, self.period_us * 1e-6 / self.options.speed)
        return self.t_us * 1000 + int(since_step_s * self.options.speed * 1e9)

    def _for_us(self, m) -> bool:
        return m.target_system in (0, self.options.system_id) and m.target_component in (0, 1)

    def _on_command(self, out: Output, m) -> None:
        """COMMAND_LONG or COMMAND_INT (same dispatch; every command addressed to us is ACKed)."""
        if not self._for_us(m):
            return
        ap, p = self.autopilot, self.plant
        cmd = m.command
        p1, p2, p3 = services.command_params(m)[:3]
        before = (ap.armed, ap.custom_mode)
        result = MAV_RESULT_UNSUPPORTED
        extra = None
        if cmd == 400:  # MAV_CMD_COMPONENT_ARM_DISARM: param1 1 arm / 0 disarm, param2 force magic
            result = ap.arm(p1 > 0.5, p2 == ARM_FORCE_MAGIC, self.t_s, p.on_ground, p.pos) if math.isfinite(p1) \
                else MAV_RESULT_DENIED
            if result == MAV_RESULT_ACCEPTED and ap.armed:
                self._last_valid_wall = time.monotonic()
        elif cmd == 176:  # MAV_CMD_DO_SET_MODE: base mode (custom flag), PX4 main + sub mode or ArduPilot number
            base, main = as_int(p1, 0, 255), as_int(p2, 0, 255)
            if base is not None and base & 1 and main is not None:
                custom = ap.personality.custom_mode_from_command(main, as_int(p3, 0, 255) or 0)
                result = ap.set_mode(custom, self.t_s, p.pos, self.stream_clock_s)
                self._last_valid_wall = time.monotonic()
            else:
                result = MAV_RESULT_DENIED
        elif cmd == 21:  # MAV_CMD_NAV_LAND
            result = ap.land(self.t_s, p.pos)
        elif cmd in (510, 511, 512, 520):
            msg_id = MSG_AUTOPILOT_VERSION if cmd == 520 else as_int(p1, 0, 0xFFFF)
            if msg_id is None:
                result = MAV_RESULT_DENIED
            elif cmd == 511:  # MAV_CMD_SET_MESSAGE_INTERVAL
                if not math.isfinite(p2):
                    result = MAV_RESULT_DENIED
                else:
                    ok = out.streams.set_interval_us(msg_id, p2)
                    result = MAV_RESULT_ACCEPTED if ok else MAV_RESULT_UNSUPPORTED
            elif cmd == 510:  # MAV_CMD_GET_MESSAGE_INTERVAL
                extra = out.link.mav.message_interval_encode(msg_id, out.streams.interval_us(msg_id))
                result = MAV_RESULT_ACCEPTED
            else:  # MAV_CMD_REQUEST_MESSAGE, MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
                extra, result = self._requested(out, msg_id)
        elif cmd == 410:  # MAV_CMD_GET_HOME_POSITION (deprecated; MAVProxy still sends it)
            extra, result = self._requested(out, MSG_HOME_POSITION)
        out.link.send(out.link.mav.command_ack_encode(cmd, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()))
        if extra is not None:
            out.link.send(extra)
        self._announce(before)

    def _on_set_mode(self, out: Output, m) -> None:
        """SET_MODE (#11, what MAVProxy and older clients send): custom_mode in the personality's encoding.
        Acknowledged as ArduPilot does, with COMMAND_ACK for command id 11 (PX4: MAV_CMD_DO_SET_MODE)."""
        if m.target_system != self.options.system_id:
            return
        ap = self.autopilot
        before = (ap.armed, ap.custom_mode)
        if m.base_mode & 1:
            result = ap.set_mode(m.custom_mode, self.t_s, self.plant.pos, self.stream_clock_s)
            self._last_valid_wall = time.monotonic()
        else:
            result = MAV_RESULT_DENIED
        cmd = 176 if ap.personality.px4_encoding else MSG_SET_MODE
        out.link.send(out.link.mav.command_ack_encode(cmd, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()))
        self._announce(before)

    def _on_request_data_stream(self, out: Output, m) -> None:
        """REQUEST_DATA_STREAM (deprecated, still how MAVProxy and mavros ask ArduPilot): one stream group
        (0: all) on the link it came in on at req_message_rate Hz, or off (start_stop 0). ArduPilot
        only; PX4 ignores the message. No reply (the protocol has none)."""
        if self.autopilot.personality.px4_encoding or not self._for_us(m):
            return
        groups = ARDUPILOT_STREAM_GROUPS if m.req_stream_id == 0 else \
            {m.req_stream_id: ARDUPILOT_STREAM_GROUPS.get(m.req_stream_id, ())}
        rate = float(m.req_message_rate) if m.start_stop else 0.0
        for names in groups.values():
            for name in names:
                out.streams.set_rate_hz(name, rate)

    def _announce(self, before: tuple[bool, int]) -> None:
        """Clients show arming and modes from HEARTBEAT: after a change, tell them at once."""
        ap = self.autopilot
        if (ap.armed, ap.custom_mode) != before:
            for o in self.outputs:
                o.link.send(telemetry.heartbeat(o.link.mav, ap))
        if ap.messages:
            self._flush_statustexts()

    def _requested(self, out: Output, msg_id: int):
        from sim.streams import NAMES_BY_ID

        mav = out.link.mav
        if msg_id == MSG_AUTOPILOT_VERSION:
            return telemetry.autopilot_version(mav, self.autopilot.personality), MAV_RESULT_ACCEPTED
        name = NAMES_BY_ID.get(msg_id)
        if name is None:
            return None, MAV_RESULT_UNSUPPORTED
        msg = telemetry.build(name, mav, self.reported, self.t_us // 1000, self.t_us, self.autopilot, self.plant,
                              self.options.home, self.applied, self.counters)
        return msg, MAV_RESULT_ACCEPTED

    def report(self) -> dict:
        wall = time.monotonic() - self._t0_wall
        link_totals = sum_counters(o.link.counters for o in self.outputs)
        return {
            "sim_time_s": self.t_s,
            "scenario": self.scenario.name,
            "seed": self.scenario.seed,  # the seed used (the scenario's, or --seed)
            "wall_time_s": wall,
            "cpu_time_s": time.process_time(),
            "cpu_user_s": os.times().user,
            "cpu_sys_s": os.times().system,
            "started": self.started,
            "armed": self.autopilot.armed,
            "mode": self.autopilot.mode_name,
            "autopilot": self.options.autopilot,
            "mixer": self.options.mixer,
            "guided_timeouts": self.autopilot.guided_timeouts,
            "telemetry": self.options.telemetry,
            "wire": None if self.wire is None else {"latency_s": self.wire.latency_s, "jitter_s": self.wire.jitter_s,
                                                    "datagrams": self.wire.delayed},
            "stream_rates_hz": self._controller_rates_hz(),
            "crash": self.autopilot.crash_reason,
            "failsafes": self.autopilot.failsafe_count,
            "counters": {**self.counters, "bad_data": sum(link_totals[k] for k in BAD_DATA),
                         "dropped": self.controller.link.counters.injected_drops},
            "link_counters": link_totals,
            "links": [o.describe() for o in self.outputs],
            "signed": self.options.signing_key is not None,
            "position_ned_m": list(self.plant.pos),
        }

    def _controller_rates_hz(self) -> dict[str, float]:
        """The controller link's stream rates (Hz, sim time); paired telemetry sends the state every step."""
        rates = {n: (0.0 if math.isinf(iv) else 1.0 / iv) for n, iv in self.controller.streams.interval_s.items()}
        if not self.realistic:
            rates["ATTITUDE_QUATERNION"] = rates["LOCAL_POSITION_NED"] = 1e6 / self.period_us
        return rates

    def close(self) -> None:
        if self.truth is not None:
            self.truth.close()
        if self.autopilot.armed:
            self.autopilot.disarm("simulator stopping")
        self._flush_statustexts()
        for out in self.outputs:  # the final state, so that a controller handing over stops waiting
            out.link.send(telemetry.heartbeat(out.link.mav, self.autopilot))
        for out in self.outputs:
            out.link.close()


def _anything(m) -> bool:
    return True
