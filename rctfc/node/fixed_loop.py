"""The controller on a vehicle's own asynchronous telemetry: the fixed-rate clock path (issue 11).

Sequence (the lockstep path in offboard.py stays for the bundled simulator's paired state):
1. ask for the streams the profile needs with MAV_CMD_SET_MESSAGE_INTERVAL (ATTITUDE_QUATERNION at the
   control rate, LOCAL_POSITION_NED at min(rate, 50 Hz)) and start TIMESYNC (clock.py);
2. pre-stream: run the control law at its fixed rate on the newest samples and stream setpoints that
   hold the mission's first point, for `prestream_s` (PX4 takes OFFBOARD only after setpoints have
   streamed faster than 2 Hz; ArduPilot GUIDED wants them as well). After PREFLIGHT_S the preflight
   checks: a position estimate arrives, the measured stream rates reach `min_rate_fraction` of the
   request (else refuse, exit 2, nothing armed; below 80 % a warning);
3. arm only with `--arm` (then, while the pre-stream completes, the autopilot's hold mode holds the
   vehicle); otherwise wait, setpoints streaming, until the pilot arms (HEARTBEAT);
4. request OFFBOARD (PX4) or GUIDED (ArduPilot) without stopping the stream; when the vehicle is
   armed in that mode, the controller starts fresh and the mission clock starts;
5. fly at the fixed rate; a geofence or tilt breach (safety.py) switches to the land mode and ends
   the flight (exit 4); leaving the mode, disarming, failsafe or lost telemetry end it too.
No fresh state (none within `Propagator.max_dt_s`): the last setpoint is held for `--stale-timeout`, then
the stream stops, so that the autopilot's own offboard-loss failsafe acts (PX4 COM_OF_LOSS_T, ArduPilot
GUID_TIMEOUT) instead of a rotor command held blind; after `--lost-timeout` the node gives up (exit 3).
Commands in the loop are sent without blocking (the COMMAND_ACK is awaited between cycles), so the
setpoint stream never pauses. The node's finish() hands the vehicle over (LAND, or disarm on the ground),
streaming the hold setpoint at the control rate until the autopilot confirms (_handover_pump).
"""

from __future__ import annotations

import math
import sys
import time

from rctfc.errors import FlightError, LinkError
from rctfc.node.clock import ControlClock, Propagator, VehicleClock
from rctfc.node.offboard import MAV_CMD_SET_MESSAGE_INTERVAL, MSG_ATTITUDE_QUATERNION, MSG_LOCAL_POSITION_NED
from rctfc.node.safety import Limits, SafetyMonitor
from rctfc.node.vehicle_info import PreflightError
from rctfc.types import RefSample

MAV_CMD_ARM = 400
MAV_CMD_DO_SET_MODE = 176
POSITION_RATE_MAX_HZ = 50.0
WARN_RATE_FRACTION = 0.8
COMMAND_RETRY_S = 0.5
TIMESYNC_PERIOD_S = 0.25  # a clock that drifts (a loaded simulator) is followed within about a second
PREFLIGHT_S = 0.5  # stream rates are measured over this much pre-stream before anything is armed
MODE_RETRY_RESULTS = (1, 2)  # MAV_RESULT_TEMPORARILY_REJECTED, MAV_RESULT_DENIED
MAX_STAMP_AHEAD_S = 2.0  # a state stamped further ahead of the vehicle clock estimate is refused
PREFLIGHT_MIN_S = 0.2  # ... and never less, even with --prestream 0


def requested_rates(rate_hz: float) -> dict[int, float]:
    """Stream rates (Hz) the fixed clock asks for at a control rate."""
    return {MSG_ATTITUDE_QUATERNION: rate_hz, MSG_LOCAL_POSITION_NED: min(rate_hz, POSITION_RATE_MAX_HZ)}


class _Command:
    """A COMMAND_LONG in flight: re-sent every COMMAND_RETRY_S until its COMMAND_ACK."""

    def __init__(self, cmd: int, params: tuple[float, ...], retries: int = 4) -> None:
        self.cmd, self.params, self.retries = cmd, params, retries
        self.sent = 0
        self.next_s = 0.0
        self.result: int | None = None


class FixedRateLoop:
    def __init__(self, node, rate_hz: float, mass_kg: float, *, arm: bool = False, prestream_s: float = 1.0,
                 min_rate_fraction: float = 0.5, limits: Limits | None = None, g_m_s2: float = 9.81,
                 quiet: bool = False) -> None:
        self.node = node
        self.rate_hz = rate_hz
        self.clock = ControlClock(rate_hz)
        self.vclock = VehicleClock()
        self.prop = Propagator(mass_kg, g_m_s2)
        self.arm = arm
        self.prestream_s = prestream_s
        self._mode_attempts = 0
        self.min_rate_fraction = min_rate_fraction
        self.safety = SafetyMonitor(limits or Limits())
        self.quiet = quiet
        self.requested = requested_rates(rate_hz)
        self.counts = {MSG_ATTITUDE_QUATERNION: 0, MSG_LOCAL_POSITION_NED: 0}
        self.phase = "prestream"
        self.stale_cycles = 0
        self.prestream_setpoints = 0
        self._cmd: _Command | None = None
        self._mission_counts: tuple[float, dict[int, int]] | None = None
        self._ts1_sent: set[int] = set()
        node.handover_pump = self._handover_pump  # hold setpoints at this clock's rate during the hand-over

    # ------------------------------------------------------------------------------ helpers
    def _say(self, text: str, warn: bool = False) -> None:
        self.node.events.append(text)
        if not self.quiet or warn:
            print(f"rctfc control: {'warning: ' if warn else ''}{text}", file=sys.stderr, flush=True)

    def request_streams(self) -> None:
        """SET_MESSAGE_INTERVAL for the streams the clock needs (blocking, before any setpoint)."""
        for msg_id, hz in self.requested.items():
            result = self.node.command(MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), 1e6 / hz)
            if result != 0:
                self._say(f"SET_MESSAGE_INTERVAL {msg_id} at {hz:g} Hz refused (MAV_RESULT {result})", warn=True)
        self.node.request_land_detector()  # a ground start: the land detector at 50 Hz (OffboardNode)

    def _send_timesync(self, now_ns: int) -> None:
        self._ts1_sent.add(now_ns)
        if len(self._ts1_sent) > 16:
            self._ts1_sent.discard(min(self._ts1_sent))
        self.node.link.send(self.node.link.mav.timesync_encode(0, now_ns))

    def _start_command(self, cmd: int, *params: float) -> None:
        self._cmd = _Command(cmd, params + (0.0,) * (7 - len(params)))

    def _pump_command(self, now: float) -> None:
        c = self._cmd
        if c is None or c.result is not None or now < c.next_s:
            return
        if c.sent > c.retries:
            raise LinkError(f"no COMMAND_ACK for command {c.cmd} from system {self.node.target_system}")
        node = self.node
        node.link.send(node.link.mav.command_long_encode(node.target_system, 1, c.cmd, c.sent, *c.params))
        c.sent += 1
        c.next_s = now + COMMAND_RETRY_S

    # ------------------------------------------------------------------------------ messages
    def _plausible(self, m, now: float) -> bool:
        """A state sample is used only with finite values and a stamp at most MAX_STAMP_AHEAD_S ahead of the
        vehicle clock estimate (a jump no clock makes; the propagator could not replace it). Refused ones are
        counted as `implausible` on the link, the first three noted in the events."""
        t = m.time_boot_ms * 1e-3
        t_v = self.vclock.to_vehicle_s(now)
        if m.id == MSG_ATTITUDE_QUATERNION:
            values = (m.q1, m.q2, m.q3, m.q4, m.rollspeed, m.pitchspeed, m.yawspeed)
        else:
            values = (m.x, m.y, m.z, m.vx, m.vy, m.vz)
        finite = all(math.isfinite(v) for v in values)
        ahead_s = t - t_v if t_v is not None else 0.0
        if finite and ahead_s <= MAX_STAMP_AHEAD_S:
            return True
        counters = self.node.link.counters
        counters.implausible += 1
        if counters.implausible <= 3:
            why = "non-finite values" if not finite else f"stamp {ahead_s:.3f} s ahead of the vehicle clock"
            self._say(f"implausible {m.get_type()} at {m.time_boot_ms} ms ({why}): refused", warn=True)
        return False

    def _on_message(self, m, now: float) -> None:
        mid = m.id
        if mid in (MSG_ATTITUDE_QUATERNION, MSG_LOCAL_POSITION_NED) and not self._plausible(m, now):
            return
        if mid == MSG_ATTITUDE_QUATERNION:
            t = m.time_boot_ms * 1e-3
            self.vclock.on_stamp(t, now)
            self.prop.on_attitude(t, (m.q1, m.q2, m.q3, m.q4), (m.rollspeed, m.pitchspeed, m.yawspeed), now)
            self.counts[mid] += 1
        elif mid == MSG_LOCAL_POSITION_NED:
            t = m.time_boot_ms * 1e-3
            self.vclock.on_stamp(t, now)
            self.prop.on_position(t, (m.x, m.y, m.z), (m.vx, m.vy, m.vz), now)
            self.counts[mid] += 1
        elif m.get_type() == "TIMESYNC":
            if m.tc1 != 0 and m.ts1 in self._ts1_sent:
                self._ts1_sent.discard(m.ts1)
                self.vclock.on_timesync(m.tc1, m.ts1, time.monotonic_ns())
        elif m.get_type() == "COMMAND_ACK" and (c := self._cmd) is not None and m.command == c.cmd \
                and c.result is None:
            c.result = m.result  # this clock's own non-blocking command
        else:
            self.node._on_other(m)  # everything else, other ACKs too (the node's hand-over waits on them)

    def _hold_setpoint(self, state, ref, t_ms: int) -> None:
        """One setpoint outside the mission (the pre-stream's first point, the hand-over's hold): the law's
        output for the propagated state, sent and cached; its thrust feeds the propagator."""
        node = self.node
        out = node.output.update(state, ref)
        node._cached = node.output.encode(node.link.mav, node.target_system, t_ms)
        node.link.send(node._cached)
        self.prop.set_thrust(out.thrust_n)

    def _handover_pump(self, timeout_s: float) -> None:
        """The node's hand-over (OffboardNode._hand_over) on this clock: receive, and at the control rate send
        the hold setpoint (the node's _hold_ref, at rest) from the propagated state, so the stream does not
        pause while the land mode or the disarm is confirmed. No fresh state: nothing is sent (no blind
        command; the autopilot's offboard-loss failsafe acts, as in the mission)."""
        node = self.node
        if node._hold_ref is None and self.phase == "mission":  # this clock keeps its own phase, not node.phase
            ref = node.trajectory.sample(min(node.t_rel_s, node.duration_s))
            node._hold_ref = RefSample(ref.pos, yaw=ref.yaw)
        end = time.monotonic() + timeout_s
        while True:
            now = time.monotonic()
            for m in node.link.recv(max(0.0, min(end - now, self.clock.wait_s(now))), 0.0):
                self._on_message(m, time.monotonic())
                if m.id in (MSG_ATTITUDE_QUATERNION, MSG_LOCAL_POSITION_NED):
                    node._last_ms = m.time_boot_ms  # the vehicle is talking (_hand_over's silence check)
            now = time.monotonic()
            if self.clock.due(now) and node._hold_ref is not None:
                t_v = self.vclock.to_vehicle_s(now)
                state = self.prop.state_at(t_v, now) if t_v is not None else None
                if state is not None:
                    self._hold_setpoint(state, node._hold_ref, int(t_v * 1000.0))
                    node.hold_cycles += 1
            if now >= end:
                return

    # ------------------------------------------------------------------------------ checks
    def measured_rates(self, window_s: float) -> dict[int, float]:
        return {k: n / window_s for k, n in self.counts.items()}

    def preflight(self, window_s: float) -> None:
        """Refuse (PreflightError) without a position estimate or with streams too slow; warn below 80 %."""
        rates = self.measured_rates(window_s)
        self.node.info.rates_hz.update({"ATTITUDE_QUATERNION": rates[MSG_ATTITUDE_QUATERNION],
                                        "LOCAL_POSITION_NED": rates[MSG_LOCAL_POSITION_NED]})
        if self.counts[MSG_LOCAL_POSITION_NED] == 0:
            raise PreflightError(f"no position estimate: no LOCAL_POSITION_NED in {window_s:.1f} s (the vehicle "
                                 "needs a local position: EKF origin, GPS or external vision)")
        if self.counts[MSG_ATTITUDE_QUATERNION] == 0:
            raise PreflightError(f"no attitude: no ATTITUDE_QUATERNION in {window_s:.1f} s")
        names = {MSG_ATTITUDE_QUATERNION: "ATTITUDE_QUATERNION", MSG_LOCAL_POSITION_NED: "LOCAL_POSITION_NED"}
        for k, want in self.requested.items():
            got = rates[k]
            if got < self.min_rate_fraction * want:
                raise PreflightError(f"streams too slow: {names[k]} at {got:.1f} Hz, the {self.rate_hz:g} Hz control "
                                     f"clock needs >= {self.min_rate_fraction * want:.0f} Hz (asked {want:g} Hz; "
                                     "raise it on the autopilot, e.g. MAVLink stream rates, or lower --rate)")
            if got < WARN_RATE_FRACTION * want:
                self._say(f"{names[k]} at {got:.1f} Hz, asked {want:g} Hz", warn=True)

    # ------------------------------------------------------------------------------ the loop
    def run(self) -> None:
        node = self.node
        cfg = node.cfg
        link = node.link
        spin_s = 0.0  # the clock sleeps between cycles (no lockstep round trip to hurry)
        t0 = time.monotonic()
        next_hb = next_ts = t0
        last_state = t0
        stale_reported = False
        ref0 = node.trajectory.sample(0.0)
        while True:
            now = time.monotonic()
            for m in link.recv(min(0.05, self.clock.wait_s(now)), spin_s):
                self._on_message(m, time.monotonic())
            now = time.monotonic()
            if now >= next_hb:
                node._heartbeat()
                next_hb = now + 1.0
            if now >= next_ts:
                self._send_timesync(time.monotonic_ns())
                next_ts = now + (0.1 if self.vclock.samples < 5 else TIMESYNC_PERIOD_S)
            self._pump_command(now)
            self._step_phase(now, t0)
            if not self.clock.due(now):
                continue
            t_v = self.vclock.to_vehicle_s(now)
            state = self.prop.state_at(t_v, now) if t_v is not None else None
            if state is None:
                self.stale_cycles += 1
                stale = now - last_state > cfg.stale_s
                if stale and not stale_reported:
                    stale_reported = True
                    self._say(f"stale telemetry at t={node.t_rel_s:.3f} s: setpoints stopped, the autopilot's "
                              "offboard-loss failsafe takes over")
                if now - last_state > cfg.lost_s:
                    raise LinkError(f"telemetry lost for {cfg.lost_s:g} s at t={node.t_rel_s:.3f} s")
                if node._cached is not None and not stale:
                    link.send(node._cached)  # a short gap: hold the last setpoint; then stop (module docstring)
                continue
            last_state, stale_reported = now, False
            t_ms = int(t_v * 1000.0)
            if self.phase != "mission":
                self._hold_setpoint(state, ref0, t_ms)
                self.prestream_setpoints += 1
                continue
            t_rel = node.t_rel_s = t_v - node.t_start_s
            if t_rel > node.duration_s:
                return
            out = node._cycle(t_ms, t_rel, state)
            self.prop.set_thrust(out.thrust_n)
            breach = self.safety.update(state.pos_ned_m, state.quat)
            if breach is not None:
                self._say(f"{breach} at t={t_rel:.2f} s: switching to {node.modes.name} land mode", warn=True)
                node.command(MAV_CMD_DO_SET_MODE, 1.0, *node.modes.land)
                raise FlightError(f"safety limit breached: {breach}")
            self._check_vehicle(t_rel)

    def _check_vehicle(self, t_rel: float) -> None:
        node = self.node
        if node.crash:
            raise FlightError(f"vehicle crashed: {node.crash}")
        if node.failsafes:
            raise FlightError(f"autopilot failsafe at t={t_rel:.3f} s: {node.events[-1]}")
        if not node.armed:
            raise FlightError(f"vehicle disarmed during the mission at t={t_rel:.3f} s")
        if node.mode != node.modes.offboard:
            raise FlightError(f"vehicle left {node.modes.offboard_name} at t={t_rel:.3f} s (mode {node.mode})")

    def _step_phase(self, now: float, t0: float) -> None:
        """prestream -> (arming | waiting) -> switching -> mission (module docstring). The preflight checks
        run after PREFLIGHT_S of streaming, so that --arm arms early (an armed autopilot holds the vehicle
        in its hold mode while the pre-stream completes)."""
        node = self.node
        if self.phase == "prestream":
            if now - t0 < max(PREFLIGHT_MIN_S, min(PREFLIGHT_S, self.prestream_s)) or self.prestream_setpoints < 3:
                return
            self.preflight(now - t0)
            if node.armed:
                self.phase = "armed"
            elif self.arm:
                self.phase = "arming"
                self._start_command(MAV_CMD_ARM, 1.0)
            else:
                self.phase = "waiting"
                self._say("setpoints streaming; waiting for the pilot to arm (rctfc arms only with --arm)")
        elif self.phase == "waiting":
            if node.armed:
                self.phase = "armed"
        elif self.phase == "arming":
            c = self._cmd
            if c.result is not None and c.result != 0:
                raise FlightError(f"arming refused (MAV_RESULT {c.result}); see the vehicle's STATUSTEXT: "
                                  + "; ".join(node.events[-2:]))
            if c.result == 0 and node.armed:  # ACKed and confirmed by a HEARTBEAT
                self.phase = "armed"
        elif self.phase == "armed":
            if now - t0 >= self.prestream_s:
                self._to_switching()
        elif self.phase == "switching":
            c = self._cmd
            # DENIED / TEMPORARILY_REJECTED: keep streaming setpoints (PX4 wants the stream running first)
            # and ask again after another offboard_stream_s, as the lockstep path does (NodeConfig)
            if c.result in MODE_RETRY_RESULTS and self._mode_attempts < node.cfg.offboard_attempts:
                self.phase = "armed"
                self.prestream_s = now - t0 + node.cfg.offboard_stream_s
                return
            if c.result is not None and c.result != 0:
                raise FlightError(f"{node.modes.offboard_name} mode refused (MAV_RESULT {c.result}); "
                                  + "; ".join(node.events[-2:]))
            if c.result == 0 and node.armed and node.mode == node.modes.offboard:  # confirmed by a HEARTBEAT
                self._start_mission()

    def _to_switching(self) -> None:
        self.phase = "switching"
        self._mode_attempts += 1
        self._start_command(MAV_CMD_DO_SET_MODE, 1.0, *self.node.modes.offboard)

    def _start_mission(self) -> None:
        node = self.node
        node.output.reset()  # the pre-stream ran the law on the ground: start it fresh
        node.tell_landed_at_start()
        now = time.monotonic()
        t_v = self.vclock.to_vehicle_s(now)
        node.t_start_s = t_v
        node.t_rel_s = 0.0
        self.safety.set_origin(node.trajectory.sample(0.0).pos)  # the fence is around the mission's start
        self.phase = "mission"
        self._mission_counts = (now, dict(self.counts))
        self._say(f"{node.modes.offboard_name}: mission started on the fixed {self.rate_hz:g} Hz clock "
                  f"(vehicle clock from {self.vclock.source}; limits {self.safety.limits.describe()})")

    def mission_rates_hz(self) -> dict[str, float]:
        """Stream rates measured over the mission (the preflight figures cover only the pre-stream)."""
        if self._mission_counts is None:
            return {}
        t0, c0 = self._mission_counts
        dt = max(1e-9, time.monotonic() - t0)
        return {"ATTITUDE_QUATERNION": (self.counts[MSG_ATTITUDE_QUATERNION] - c0[MSG_ATTITUDE_QUATERNION]) / dt,
                "LOCAL_POSITION_NED": (self.counts[MSG_LOCAL_POSITION_NED] - c0[MSG_LOCAL_POSITION_NED]) / dt}

    def summary(self) -> dict:
        return {
            "clock": "fixed", "rate_hz": self.rate_hz, "clock_source": self.vclock.source,
            "timesync_rtt_s": self.vclock.rtt_s, "late_ticks": self.clock.late, "stale_cycles": self.stale_cycles,
            "stream_rates_hz": dict(self.node.info.rates_hz), "mission_stream_rates_hz": self.mission_rates_hz(),
            "requested_rates_hz": {
                "ATTITUDE_QUATERNION": self.requested[MSG_ATTITUDE_QUATERNION],
                "LOCAL_POSITION_NED": self.requested[MSG_LOCAL_POSITION_NED]},
            "safety_breach": self.safety.breach,
        }


def fence_from_trajectory(trajectory, margin_m: float = 3.0, dt_s: float = 0.1) -> tuple[float, float]:
    """(radius, height) of the smallest fence around the reference from its start, plus margin_m."""
    p0 = trajectory.sample(0.0).pos
    r = h = 0.0
    n = max(1, math.ceil(trajectory.duration_s / dt_s))
    for i in range(n + 1):
        p = trajectory.sample(min(i * dt_s, trajectory.duration_s)).pos
        r = max(r, math.hypot(p[0] - p0[0], p[1] - p0[1]))
        h = max(h, p0[2] - p[2])
    return r + margin_m, h + margin_m
