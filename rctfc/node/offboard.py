"""The offboard controller loop (the I/O edge around a pure control law).

Sequence: open the link, send our HEARTBEAT (component 191, onboard computer) and wait for the
vehicle's (component 1) with a timeout; wait for its state; arm; stream setpoints for the state it
sends (the control law with the mission's start reference) for `offboard_stream_s`, as PX4 requires
before OFFBOARD, and ask for OFFBOARD (retried while DENIED); then for every new state pair
(ATTITUDE_QUATERNION + LOCAL_POSITION_NED with one `time_boot_ms`) run one control cycle and answer
with SET_ACTUATOR_CONTROL_TARGET stamped `time_usec = time_boot_ms * 1000`. A re-sent state (same
stamp, after a lost datagram in lockstep) gets the cached command again: the control law never steps
twice for one state. The control clock is the telemetry's time stamps, never the wall clock.

The mission clock starts at the state on which OFFBOARD was accepted. Armed state and mode are
followed from every HEARTBEAT: once a HEARTBEAT has confirmed OFFBOARD, any other mode or a disarm
ends the mission (ModeLeftError, exit 5; a failsafe STATUSTEXT or a crash, exit 4).

Stale telemetry (no new state for `stale_s` wall seconds) is reported and the last command is held
(the autopilot holds it too); after `lost_s` the node gives up (exit 3). At the end of the mission,
on Ctrl-C or on any error, the node hands the vehicle over: it keeps commanding (holding the last
reference position at rest) and asks for a disarm on the ground, else the land mode, retrying every
`handover_retry_s`, until the vehicle confirms (COMMAND_ACK accepted and a later HEARTBEAT in the new
mode or disarmed) or `handover_timeout_s` passes; then the logs are flushed.

Trust: the link serves only the vehicle (its address, its autopilot component 1 and the system id of
its first autopilot HEARTBEAT); everything else is dropped and counted (rctfc/link.py), so HEARTBEAT
and STATUSTEXT events count only from the vehicle. State time stamps must be plausible (`StateClock`):
a refused one is counted (`implausible`) and never steps or ends the mission.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from rctfc import __version__
from rctfc.errors import FlightError, LinkError, ModeLeftError
from rctfc.link import open_link
from rctfc.node.flightlog import FlightLog, TrackingStats
from rctfc.node.health import LinkHealth
from rctfc.node.modes import PX4, decode, modes_for
from rctfc.node.output import RotorsOutput, profile_code
from rctfc.node.stateclock import NEW, RESENT, StateClock
from rctfc.node.vehicle_info import VehicleInfo, observe
from rctfc.types import RefSample, VehicleState

COMP_ONBOARD_COMPUTER = 191
MSG_ATTITUDE_QUATERNION = 31
MSG_LOCAL_POSITION_NED = 32
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MSG_EXTENDED_SYS_STATE = 245
# on a ground start the RCT's ground hold ends at the land detector's IN_AIR (ground_hold.py, G2): asked at this
# rate (SET_MESSAGE_INTERVAL) instead of the stream's 1-5 Hz, the hold ends within 20 ms of the lift-off
LAND_DETECTOR_RATE_HZ = 50.0
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
PX4_MAIN_OFFBOARD = 6
PX4_AUTO_LAND = (4, 6)
FRAME_LOCAL_NED = 1
PROGRESS_PERIOD_S = 0.2  # mission time between progress callbacks
TIMESYNC_PERIOD_S = 0.2  # wall: round-trip samples for the link health (node/health.py)
TIMESYNC_FIRST_S = 0.05  # wall: the period until the first 5 round trips are in
HEALTH_RATE_HZ = 5.0  # mission and loop-health NAMED_VALUE_FLOATs for ground stations, mission time
ATTITUDE_TARGET_RATES_IGNORED = 0b111  # ATTITUDE_TARGET_TYPEMASK: body roll, pitch and yaw rates not given


@dataclass
class NodeConfig:
    link_url: str = "udpout:127.0.0.1:14540"
    heartbeat_timeout_s: float = 10.0
    command_timeout_s: float = 4.0  # per command, over all its retries
    stale_s: float = 0.5
    lost_s: float = 3.0
    setpoint_rate_hz: float = 50.0  # POSITION_TARGET_LOCAL_NED stream, sim time
    metrics_from_s: float = 0.0
    ground_start: bool = False  # the mission starts on the ground: the controller is told landed at its start
    log_dir: Path | None = None
    run_info: dict = field(default_factory=dict)  # mission, scenario, controller... for run.json
    progress: object | None = None  # callable(t_rel_s, duration_s, err_norm_m) or None
    spin_s: float = 1e-3  # poll for the next state this long before sleeping (UdpLink.recv)
    signing_key: bytes | None = None  # MAVLink 2 signing (the vehicle must use the same key)
    rate_hz: float | None = None  # the control law's rate: warn if the telemetry period differs
    offboard_stream_s: float = 0.6  # stream setpoints this long (wall) before asking for OFFBOARD
    offboard_attempts: int = 8  # OFFBOARD requests while DENIED (each after another offboard_stream_s)
    handover_timeout_s: float = 5.0  # end: keep commanding at most this long (wall) for the confirmation
    handover_retry_s: float = 0.25  # end: repeat the mode/disarm command this often until confirmed


class OffboardNode:
    def __init__(self, cfg: NodeConfig, controller, trajectory, max_time_s: float | None = None,
                 output=None) -> None:
        self.cfg = cfg
        self.duration_s = trajectory.duration_s if max_time_s is None else min(max_time_s, trajectory.duration_s)
        self.controller = controller
        self._set_landed = getattr(controller, "set_landed", None)  # the RCT's ground hold (ground_hold.py)
        self.output = output if output is not None else RotorsOutput(controller)  # node/output.py
        self.info = VehicleInfo()  # autopilot type, version, parameters, stream rates (node/vehicle_info.py)
        self.modes = PX4  # the autopilot's mode numbers (node/modes.py), set from its HEARTBEAT
        self.trajectory = trajectory
        self.link = None
        self.target_system = 1
        self.stats = TrackingStats(cfg.metrics_from_s)
        self.log = FlightLog(cfg.log_dir) if cfg.log_dir is not None else None
        self.events: list[str] = []
        self.failsafes = 0
        self.crash: str | None = None
        self.armed = False
        self.mode: tuple[int, int] = (0, 0)
        self.landed: bool | None = None  # from EXTENDED_SYS_STATE; unknown until the first one
        self._land_rate_asked = False  # request_land_detector
        self.t_start_s: float | None = None
        self.t_rel_s = 0.0
        self.cycles = 0
        self.resent = 0
        self.outcome = "not started"
        self.extra_summary: dict = {}  # e.g. the fixed clock's figures (node/fixed_loop.py)
        self._cached = None  # the last setpoint message (re-sent on a re-sent state, or to hold)
        self._sp_period_ms = 1000.0 / cfg.setpoint_rate_hz
        self._next_sp_ms = 0.0
        self._next_progress_s = 0.0
        self.slow_cycles = 0  # cycles whose computation took longer than the control period
        self._period_s = 1.0 / cfg.rate_hz if cfg.rate_hz else math.inf
        self._next_health_s = 0.0
        self._health_mark = (0.0, 0)  # (wall s, cycles) at the last loop-health message
        self.phase = "connect"  # connect -> stream (setpoints before OFFBOARD) -> mission -> hold (hand-over)
        self.heartbeats = 0  # from the vehicle
        self.offboard_confirmed = False  # a HEARTBEAT showed OFFBOARD after the switch was accepted
        self._hb_at_offboard = 0
        self.left: str | None = None  # how the vehicle left OFFBOARD (not by us), once confirmed
        self.acks: dict[int, tuple[int, int]] = {}  # command -> (MAV_RESULT, heartbeats seen when it came)
        self.handover: str | None = None  # how the end hand-over went
        self._hold_ref: RefSample | None = None
        self._stream_cycles = 0
        self._offboard_requested = False  # DO_SET_MODE OFFBOARD sent (lockstep start-up, _on_state)
        self.hold_cycles = 0  # setpoints while handing over at the end
        # Receives (and keeps the hold setpoints going) while handing over; the fixed-rate clock (fixed_loop.py)
        # puts its own here, since its telemetry is not paired and pump() would send no setpoint.
        self.handover_pump = self.pump
        self._stream_row = None  # the last control cycle before OFFBOARD (becomes the mission's first)
        self._att = None
        self._last_ms = -1
        self._last_fresh = time.monotonic()
        self._clock = StateClock(1000.0 / cfg.rate_hz if cfg.rate_hz else 20.0)  # plausible state stamps
        self.health = LinkHealth()  # round trip, telemetry age, state period (node/health.py)
        self._period_checked = False

    # --- connection ------------------------------------------------------------------------------
    def connect(self) -> None:
        self.link = open_link(self.cfg.link_url, 1, COMP_ONBOARD_COMPUTER, self.cfg.signing_key)
        self.link.pin(component=1, claim=_is_autopilot_heartbeat)  # the vehicle's address is the URL's
        if self.log is not None:
            self.link.tap = self.log.tap
        deadline = time.monotonic() + self.cfg.heartbeat_timeout_s
        next_hb = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() >= next_hb:
                self._heartbeat()
                next_hb = time.monotonic() + 0.1  # a udpin vehicle learns our address from it
            for m in self.link.recv(0.1):
                if _is_autopilot_heartbeat(m):
                    self.target_system = m.get_srcSystem()
                    self.info.autopilot = m.autopilot
                    self.modes = modes_for(m.autopilot)
                    self._on_heartbeat(m)
                    return
        raise LinkError(f"no autopilot HEARTBEAT on {self.cfg.link_url} within {self.cfg.heartbeat_timeout_s:g} s "
                        "(is the simulator running? start it with: rctfc sim)")

    def _heartbeat(self) -> None:
        self.link.send(self.link.mav.heartbeat_encode(MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0,
                                                      profile_code(self.output.name), 4))  # node/output.py

    def pump(self, timeout_s: float, spin_s: float = 0.0) -> bool:
        """Receive for up to timeout_s and handle everything (states get their setpoint). True at the mission end."""
        done = False
        for m in self.link.recv(timeout_s, spin_s):
            mid = m.id
            if mid == MSG_ATTITUDE_QUATERNION:
                self._att = m
            elif mid == MSG_LOCAL_POSITION_NED:
                att = self._att
                if att is not None and att.time_boot_ms == m.time_boot_ms and self._on_state(att, m):
                    done = True
            else:
                self._on_other(m)
        return done

    def command(self, cmd: int, *params: float, retries: int = 10) -> int:
        """COMMAND_LONG with retries, answering states meanwhile; returns the MAV_RESULT of the COMMAND_ACK."""
        p = list(params) + [0.0] * (7 - len(params))
        self.acks.pop(cmd, None)
        for confirmation in range(retries):
            self.link.send(self.link.mav.command_long_encode(self.target_system, 1, cmd, confirmation, *p))
            deadline = time.monotonic() + self.cfg.command_timeout_s / retries
            while time.monotonic() < deadline:
                self.pump(0.02)
                if cmd in self.acks:
                    return self.acks[cmd][0]
        raise LinkError(f"no COMMAND_ACK for command {cmd} from system {self.target_system}")

    def _stream_for(self, wall_s: float) -> None:
        """Answer the vehicle's states with setpoints for wall_s (PX4: a stream must exist before OFFBOARD)."""
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            self.pump(0.02)
        if time.monotonic() - self._last_fresh > self.cfg.lost_s:
            raise LinkError(f"no state from the vehicle for {self.cfg.lost_s:g} s before OFFBOARD")

    def request_land_detector(self) -> None:
        """On a ground start with a controller that holds on the ground (the RCT's ground hold): EXTENDED_SYS_STATE
        at LAND_DETECTOR_RATE_HZ (MAV_CMD_SET_MESSAGE_INTERVAL), so that the hold ends within 1/50 s of the
        detector's IN_AIR rather than up to a message period later or at the 3 cm measured climb (G2; gusty
        through the processes: the hold 0.968 -> 0.681 s, 0.0318 -> 0.0291 m). Once per flight; finish() asks
        for the default rate again (also after a refusal or a lost COMMAND_ACK: asking is harmless). A refusal or
        no COMMAND_ACK is one warning line: the climb still ends the hold."""
        if self._land_rate_asked or not (self.cfg.ground_start and self._set_landed is not None):
            return
        self._land_rate_asked = True
        try:
            result = self.command(MAV_CMD_SET_MESSAGE_INTERVAL, float(MSG_EXTENDED_SYS_STATE),
                                  1e6 / LAND_DETECTOR_RATE_HZ)
        except LinkError:  # no COMMAND_ACK: the request is an optimisation, the flight goes on
            result = None
        if result == 0:
            return
        why = "no COMMAND_ACK" if result is None else f"refused (MAV_RESULT {result})"
        text = (f"SET_MESSAGE_INTERVAL EXTENDED_SYS_STATE at {LAND_DETECTOR_RATE_HZ:g} Hz {why}: the ground hold "
                "ends at the stream's own rate or after a 3 cm climb")
        self.events.append(text)
        print(f"rctfc control: warning: {text}", file=sys.stderr, flush=True)

    def arm_and_offboard(self, arm: bool = True) -> None:
        """Wait for the state; arm (only if `arm`; otherwise wait for the pilot to arm); stream setpoints; switch
        to the offboard mode (retried while DENIED). The mission clock starts there."""
        self.phase = "stream"
        self._last_fresh = time.monotonic()
        deadline = self._last_fresh + self.cfg.lost_s
        while self._last_ms < 0:
            if time.monotonic() > deadline:
                raise LinkError(f"no state (ATTITUDE_QUATERNION + LOCAL_POSITION_NED) from the vehicle within "
                                f"{self.cfg.lost_s:g} s")
            self.pump(0.05)
        self.request_land_detector()
        if not arm:
            self.wait_armed()
            result = 0
        else:
            result = self.command(400, 1.0)
        if result != 0:
            raise FlightError(f"arming refused (MAV_RESULT {result}); see the vehicle's STATUSTEXT: "
                              + "; ".join(self.events[-2:]))
        for _ in range(self.cfg.offboard_attempts):
            self._stream_for(self.cfg.offboard_stream_s)
            self._offboard_requested = True
            result = self.command(176, 1.0, *self.modes.offboard)
            if result == 0:
                break
        else:
            raise FlightError(f"{self.modes.offboard_name} mode refused (MAV_RESULT {result}) after "
                              f"{self.cfg.offboard_attempts} tries while streaming setpoints: "
                              + "; ".join(self.events[-2:]))
        self._start_mission()

    def _start_mission(self) -> None:
        """OFFBOARD accepted: the mission clock starts at the newest state. In lockstep that is the state the
        stream answered (time is frozen until then), and its cycle becomes the mission's first; in real time
        the control law ran on states the autopilot flew, so it starts afresh."""
        if self.phase == "mission":  # already started by the simulator's first step (_on_state)
            return
        self.phase = "mission"
        self.armed, self.mode = True, self.modes.offboard
        self._hb_at_offboard = self.heartbeats
        lockstep = self._stream_cycles == 1 and self._stream_row is not None
        self.t_start_s = self._stream_row[2].t_s if lockstep else self._last_ms * 1e-3
        self.t_rel_s = 0.0
        if not lockstep:
            self.controller.reset()
            self._cached = None  # real time: the next state is new, computed by the reset law
        self.tell_landed_at_start()
        if lockstep:
            self._record(*self._stream_row)

    def tell_landed_at_start(self) -> None:
        """A mission that starts on the ground (or a vehicle the detector last saw landed): the controller is
        told landed now, not at the detector's next message (1-5 Hz), so its ground hold covers the standing."""
        if self._set_landed is not None and (self.cfg.ground_start or self.landed):
            self._set_landed(True)

    def wait_armed(self) -> None:
        """Wait (Ctrl-C to stop) until the vehicle's HEARTBEAT says armed: rctfc arms only with --arm."""
        print("rctfc control: waiting for the pilot to arm the vehicle (rctfc arms only with --arm)",
              file=sys.stderr, flush=True)
        next_hb = 0.0
        while not self.armed:
            if time.monotonic() >= next_hb:
                self._heartbeat()
                next_hb = time.monotonic() + 1.0
            self.pump(0.1)  # streaming setpoints meanwhile

    # --- the control loop --------------------------------------------------------------------------
    def run(self) -> None:
        """Fly the trajectory to its end. Raises LinkError / FlightError / ModeLeftError on loss, failsafe,
        crash or the vehicle leaving OFFBOARD."""
        spin_s = self.cfg.spin_s
        self._last_fresh = time.monotonic()
        next_hb = self._last_fresh + 1.0
        next_ts = self._last_fresh
        stale_reported = False
        while True:
            done = self.pump(0.05, spin_s)  # True at the mission's end, after the checks below
            now = time.monotonic()
            if now >= next_hb:
                self._heartbeat()
                next_hb = now + 1.0
            if now >= next_ts:  # TIMESYNC: round-trip time and the vehicle clock (telemetry age)
                self.link.send(self.link.mav.timesync_encode(0, self.health.timesync_request(time.monotonic_ns())))
                # faster until 5 round trips are in: a short lockstep flight lasts well under a second of wall
                next_ts = now + (TIMESYNC_FIRST_S if len(self.health.rtt_s) < 5 else TIMESYNC_PERIOD_S)
            if self.crash:
                raise FlightError(f"vehicle crashed: {self.crash}")
            if self.failsafes:
                raise FlightError(f"autopilot failsafe at t={self.t_rel_s:.3f} s: {self.events[-1]}")
            if self.left is not None:
                raise ModeLeftError(f"the vehicle left {self.modes.offboard_name} at t={self.t_rel_s:.3f} s "
                                    f"({self.left}); mission ended, not flown to its end"
                                    + (f"; last message: {self.events[-1]}" if self.events else ""))
            if done:
                return
            silent_s = now - self._last_fresh
            if silent_s > self.cfg.stale_s and not stale_reported:
                stale_reported = True
                self.events.append(f"stale telemetry at t={self.t_rel_s:.3f} s: holding the last command")
            elif silent_s <= self.cfg.stale_s:
                stale_reported = False
            if silent_s > self.cfg.lost_s:
                raise LinkError(f"telemetry lost for {self.cfg.lost_s:g} s at t={self.t_rel_s:.3f} s")

    def _on_state(self, att, m) -> bool:
        """One state pair: a control cycle, or the cached answer to a re-sent state. True at the mission end."""
        t_ms = m.time_boot_ms
        verdict = self._clock.update(t_ms, time.monotonic())
        if verdict == RESENT and self._cached is not None:
            self.link.send(self._cached)  # the state was re-sent: answer with the same command
            self.resent += 1
            return False
        if verdict != NEW:  # reordered, or a jump no clock makes: refused, counted
            self.link.counters.implausible += 1
            if self.link.counters.implausible <= 3:
                self.events.append(f"implausible state time stamp {t_ms} ms ({verdict}) after {self._last_ms} ms: "
                                   "refused")
            return False
        if self.phase == "mission" and self._last_ms >= 0:
            self._watch_link(t_ms)
        self._last_ms = t_ms
        self._last_fresh = time.monotonic()
        t_s = t_ms * 1e-3
        if self.log is not None:
            self.log.vehicle_time(t_ms)
        if self.phase == "stream" and self._offboard_requested and self._stream_cycles == 1:
            # Lockstep start-up: a new state after the one frozen time answered means the simulator accepted
            # OFFBOARD and stepped on our answer before its COMMAND_ACK reached us (lost or still in flight):
            # that answer was the mission's first cycle, so the mission starts there, as it would on the ACK.
            self._start_mission()
        if self.phase != "mission":
            return self._off_mission_cycle(att, m, t_ms, t_s)
        t_rel = self.t_rel_s = t_s - self.t_start_s
        if t_rel > self.duration_s:  # the end: hold the final reference (no gap in commands) and hand over
            end = self.trajectory.sample(self.duration_s)
            self._hold_ref = RefSample(end.pos, yaw=end.yaw)
            self.phase = "hold"
            self._off_mission_cycle(att, m, t_ms, t_s)
            return True
        state = VehicleState(t_s, (m.x, m.y, m.z), (m.vx, m.vy, m.vz), (att.q1, att.q2, att.q3, att.q4),
                             (att.rollspeed, att.pitchspeed, att.yawspeed))
        self._cycle(t_ms, t_rel, state)
        return False

    def _cycle(self, t_ms: int, t_rel: float, state: VehicleState):
        """One control cycle for the state at mission time t_rel (vehicle stamp t_ms): command, logs.
        Shared by the lockstep path and the fixed-rate clock (node/fixed_loop.py). Returns the output."""
        t0 = time.perf_counter()
        ref = self.trajectory.sample(t_rel)
        output = self.output
        out = output.update(state, ref)
        mav = self.link.mav
        self._cached = output.encode(mav, self.target_system, t_ms)
        rp = ref.pos
        pos = state.pos_ned_m
        err = (pos[0] - rp[0], pos[1] - rp[1], pos[2] - rp[2])
        if t_ms >= self._next_sp_ms:  # the reference for ground stations, at setpoint_rate_hz
            self._next_sp_ms = t_ms + self._sp_period_ms
            rv, ra = ref.vel, ref.acc
            self.link.send(self._cached, mav.position_target_local_ned_encode(
                t_ms, FRAME_LOCAL_NED, 0, rp[0], rp[1], rp[2], rv[0], rv[1], rv[2], ra[0], ra[1], ra[2],
                ref.yaw, ref.yaw_rate), *self._ground_station(mav, t_ms, t_rel, out))
            if self.cfg.progress is not None and t_rel >= self._next_progress_s:
                self._next_progress_s = t_rel + PROGRESS_PERIOD_S
                self.cfg.progress(t_rel, self.duration_s, math.sqrt(err[0] ** 2 + err[1] ** 2 + err[2] ** 2))
        else:
            self.link.send(self._cached)
        self.slow_cycles += time.perf_counter() - t0 > self._period_s
        self._record(t_rel, ref, state, out, err)
        return out

    def _record(self, t_rel: float, ref: RefSample, state: VehicleState, out, err) -> None:
        """One mission cycle into the statistics and the CSV."""
        self.cycles += 1
        self.stats.add(t_rel, err, out.saturated, out.rotor_cmd)
        if self.log is not None:
            self.log.row((t_rel, *ref.pos, *ref.vel, *state.pos_ned_m, *state.vel_ned_m_s, *state.quat,
                          *state.omega_frd_rad_s, *out.quat_ref, *err, out.thrust_n, *out.rotor_cmd,
                          int(out.saturated)))

    def _off_mission_cycle(self, att, m, t_ms: int, t_s: float) -> bool:
        """A setpoint outside the mission: before OFFBOARD (the mission's start reference; PX4 needs the stream)
        or during the hand-over (the hold reference). Not in the statistics."""
        if self.phase == "stream":
            ref = self.trajectory.sample(0.0)
        elif self.phase == "hold":
            ref = self._hold_ref
        else:
            return False  # not streaming (yet)
        state = VehicleState(t_s, (m.x, m.y, m.z), (m.vx, m.vy, m.vz), (att.q1, att.q2, att.q3, att.q4),
                             (att.rollspeed, att.pitchspeed, att.yawspeed))
        out = self.output.update(state, ref)
        self._cached = self.output.encode(self.link.mav, self.target_system, t_ms)
        self.link.send(self._cached)
        if self.phase == "hold":
            self.hold_cycles += 1
        else:
            self._stream_cycles += 1
            rp = ref.pos
            self._stream_row = (0.0, ref, state, out, (m.x - rp[0], m.y - rp[1], m.z - rp[2]))
        return False

    def _ground_station(self, mav, t_ms: int, t_rel: float, out) -> list:  # noqa: ANN001
        """What ground stations see of the controller, beside the reference: ATTITUDE_TARGET (q^r; thrust as
        the mean rotor command, body rates not given) with every setpoint, and at HEALTH_RATE_HZ (mission time)
        NAMED_VALUE_FLOATs: mission time, duration and metrics start (s), control cycles per wall second,
        and slow cycles (whose computation took longer than the control period). `rctfc dash` shows them."""
        msgs = [mav.attitude_target_encode(t_ms, ATTITUDE_TARGET_RATES_IGNORED, out.quat_ref, 0.0, 0.0, 0.0,
                                           sum(out.rotor_cmd) / 4.0)]
        if t_rel >= self._next_health_s:
            self._next_health_s = t_rel + 1.0 / HEALTH_RATE_HZ
            now = time.monotonic()
            wall, cycles = self._health_mark
            rate = (self.cycles - cycles) / (now - wall) if now > wall and cycles else 0.0
            self._health_mark = (now, self.cycles)
            health = [(n, xs[-1] * 1e3) for n, xs in (("rtt_ms", self.health.rtt_s), ("tm_age_ms", self.health.age_s))
                      if xs]  # the link's newest round trip and telemetry age (node/health.py), for rctfc dash
            for name, value in (("mis_t", t_rel), ("mis_dur", self.duration_s), ("met_from", self.cfg.metrics_from_s),
                                ("loop_hz", rate), ("slow_cyc", float(self.slow_cycles)), *health):
                msgs.append(mav.named_value_float_encode(t_ms, name.encode(), value))
        return msgs

    def _watch_link(self, t_ms: int) -> None:
        """Link health per mission state (node/health.py): the state interval, every 10th state's age."""
        health = self.health
        health.on_period(t_ms - self._last_ms)
        if self.cycles % 10 == 0:
            health.on_state(t_ms * 1e-3, time.monotonic())
        if not self._period_checked and self.cfg.rate_hz and (period := health.period_ms()) is not None:
            self._period_checked = True
            self._check_period(period)

    def _check_period(self, period_ms: float) -> None:
        """Warn when the telemetry period (a robust estimate over many states) differs from the control rate."""
        expected_ms = 1000.0 / self.cfg.rate_hz
        if abs(period_ms - expected_ms) > 0.5:
            text = (f"telemetry period {period_ms:g} ms differs from the control rate {self.cfg.rate_hz:g} Hz "
                    f"({expected_ms:g} ms; median of {len(self.health.periods_ms)} state intervals): the control "
                    "law is discretised for its rate")
            self.events.append(text)
            print(f"rctfc control: warning: {text}", file=sys.stderr, flush=True)

    def _on_other(self, m) -> None:
        if m.get_srcComponent() != 1 or m.get_srcSystem() != self.target_system:
            return  # (the link admits only the vehicle; a second guard for vehicle events)
        mtype = m.get_type()
        observe(self.info, m)
        if mtype == "COMMAND_ACK":
            self.acks[m.command] = (m.result, self.heartbeats)
        elif mtype == "TIMESYNC":
            self.health.on_timesync(m.tc1, m.ts1, time.monotonic_ns())
        elif mtype == "HEARTBEAT":
            self._on_heartbeat(m)
        elif mtype == "STATUSTEXT":
            text = m.text
            self.events.append(text)
            if text.startswith("Failsafe"):
                self.failsafes += 1
            elif text.startswith("Crash"):
                self.crash = text
        elif mtype == "EXTENDED_SYS_STATE" and m.landed_state in (1, 2, 3, 4):  # 0: undefined, no news
            self.landed = m.landed_state == 1  # ON_GROUND; IN_AIR, TAKEOFF, LANDING
            if self._set_landed is not None:  # the RCT holds its attitude and x/y compensators on the ground
                self._set_landed(self.landed)

    def _on_heartbeat(self, m) -> None:
        """Armed state and mode from every HEARTBEAT. In the mission, once OFFBOARD has been confirmed by one
        (or two have come since the switch, so none is from before it), any other mode or a disarm is noted."""
        self.heartbeats += 1
        self.armed = bool(m.base_mode & 128)
        self.mode = decode(self.modes, m.custom_mode)
        if self.phase != "mission":
            return
        if self.armed and self.mode == self.modes.offboard:
            self.offboard_confirmed = True
        elif self.left is None and (self.offboard_confirmed or self.heartbeats - self._hb_at_offboard >= 2):
            self.left = "disarmed" if not self.armed else f"now in mode {self.mode[0]}.{self.mode[1]}"

    # --- ending ------------------------------------------------------------------------------------------
    def finish(self, outcome: str, exit_code: int | None = None) -> dict:
        """Hand the vehicle over (_hand_over), flush logs, return the summary. outcome is "flown" only when the
        mission ran to its end (rctfc.node.cli.fly_node)."""
        self.outcome = outcome
        self.exit_code = exit_code
        if self.link is not None and self.armed:
            try:
                self._hand_over()
            except OSError as e:
                self.handover = f"link error while handing over: {e}"
            self.events.append(f"hand-over: {self.handover}")
        if self.link is not None and self._land_rate_asked:  # the land detector's stream back to its default rate
            try:
                self.link.send(self.link.mav.command_long_encode(
                    self.target_system, 1, MAV_CMD_SET_MESSAGE_INTERVAL, 0, float(MSG_EXTENDED_SYS_STATE), 0.0,
                    0, 0, 0, 0, 0))
            except OSError:
                pass
        summary = self.summary()
        if self.log is not None:
            self.log.close({**self.cfg.run_info, "rctfc_version": __version__, "summary": summary})
        if self.link is not None:
            self.link.close()
        return summary

    def _hand_over(self) -> None:
        """Keep commanding (the last reference position, at rest) while asking for a disarm on the ground, else
        the land mode, every handover_retry_s, until a COMMAND_ACK accepts it and a later HEARTBEAT shows the
        vehicle in that mode or disarmed; a disarmed HEARTBEAT ends it at any time."""
        if self.phase == "mission":
            self._hold_ref = RefSample(self.trajectory.sample(min(self.t_rel_s, self.duration_s)).pos)
        elif self.phase == "stream" and self._stream_row is not None:
            self._hold_ref = RefSample(self._stream_row[2].pos_ned_m)
        self.phase = "hold" if self._hold_ref is not None else "ending"
        land = self.modes.land
        cmd, params = (400, (0.0,)) if self.landed else (176, (1.0, *land))
        self.acks.pop(cmd, None)
        start = time.monotonic()
        next_send, sends, last_rx = start, 0, start
        while True:
            now = time.monotonic()
            if not self.armed:
                self.handover = f"vehicle disarmed ({now - start:.2f} s, {sends} requests)"
                return
            ack = self.acks.get(cmd)
            if ack is not None and ack[0] == 0 and self.heartbeats > ack[1] and (cmd == 400 or self.mode == land):
                self.handover = f"confirmed in mode {land[0]}.{land[1]} ({now - start:.2f} s, {sends} requests)"
                return
            if ack is not None and ack[0] != 0 and cmd == 400:  # disarm refused (in the air after all): land
                cmd, params = 176, (1.0, *land)
                self.acks.pop(cmd, None)
                next_send = now
            if now - start > self.cfg.handover_timeout_s or now - last_rx > 1.0:
                self.handover = (f"not confirmed after {now - start:.2f} s and {sends} requests"
                                 + (" (vehicle silent)" if now - last_rx > 1.0 else ""))
                return
            if now >= next_send:
                p = list(params) + [0.0] * (7 - len(params))
                self.link.send(self.link.mav.command_long_encode(self.target_system, 1, cmd, sends % 256, *p))
                sends += 1
                next_send = now + self.cfg.handover_retry_s
            seen = (self.heartbeats, len(self.acks), self._last_ms)
            self.handover_pump(0.02)
            if (self.heartbeats, len(self.acks), self._last_ms) != seen:
                last_rx = time.monotonic()

    def summary(self) -> dict:
        return {
            "outcome": self.outcome,
            "flown_s": self.t_rel_s,
            "mission_start_vehicle_s": self.t_start_s,  # vehicle time (time_boot_ms) of mission t = 0
            "control_cycles": self.cycles,
            "slow_cycles": self.slow_cycles,
            "resent_states_answered": self.resent,
            "handover_cycles": self.hold_cycles,
            "tracking": self.stats.summary(),
            "failsafes": self.failsafes,
            "crash": self.crash,
            "exit_code": getattr(self, "exit_code", None),
            "left_offboard": self.left,
            "handover": self.handover,
            "link": self.health.summary(),
            "events": self.events[-20:],
            **self.extra_summary,
            "controller_estimates": _estimates(self.controller),
            "link_counters": self.link.counters.as_dict() if self.link is not None else None,
        }


def _estimates(controller) -> dict:  # noqa: ANN001
    """What the controller learned in flight (e.g. the RCT's specific-thrust ratio rho), for run.json."""
    f = getattr(controller, "estimates", None)
    return f() if callable(f) else {}


def _is_autopilot_heartbeat(m) -> bool:
    """The handshake that pins the vehicle: a HEARTBEAT of an autopilot (component 1)."""
    return m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and m.autopilot != MAV_AUTOPILOT_INVALID
