"""Telemetry model of the dashboard: pure state fed with pymavlink message objects.

No sockets and no clocks here: the I/O layer calls `handle(msg, now_s)` for every decoded message,
`bad_data(now_s, reason, nbytes)` for every invalid piece of input and `tick(now_s)` before a redraw
(`now_s` is a monotonic wall-clock time in seconds). The view only reads the model.
Units: SI, NED inertial frame, FRD body frame, quaternions [w, x, y, z], vehicle time in seconds since
boot (from `time_boot_ms`).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any

from rctfc.dash.records import (
    MAV_AUTOPILOT_INVALID,
    NON_VEHICLE_TYPES,
    POS_IGNORE_MASK,
    VEL_IGNORE_MASK,
    Attitude,
    LinkStats,
    LoopHealth,
    MissionProgress,
    Rotors,
    StreamInfo,
    Tracking,
    Vehicle,
    norm3,
)
from rctfc.quat import from_euler, to_euler
from rctfc.vehicle import VehicleParams

MAV_TYPE_ONBOARD_CONTROLLER = 18

ANY_SENDER = frozenset({"HEARTBEAT", "TIMESYNC"})  # handled whoever sends them

class TelemetryModel:
    """Everything the dashboard shows, updated message by message."""

    def __init__(self, *, sysid: int | None = None, stale_s: float = 2.0, params: VehicleParams | None = None,
                 sat_margin: float = 0.005, history_s: float = 10.0, history_bins: int = 30,
                 rate_window_s: float = 2.0, ref_max_age_s: float = 1.0, track_points: int = 600,
                 track_dt_s: float = 0.1, recent_samples: int = 2000) -> None:
        p = params or VehicleParams()
        self.stale_s = stale_s
        self.rotor_floor = p.w2_min / p.w2_max  # command at the w_min floor
        self.w_max_rad_s = p.w_max_rad_s
        self.sat_margin = sat_margin
        self.history_bins = history_bins
        self.bin_s = history_s / history_bins
        self.rate_window_s = rate_window_s
        self.ref_max_age_s = ref_max_age_s
        self.now_s = 0.0
        self.fixed_sysid = sysid is not None
        self.vehicle = Vehicle(sysid=sysid)
        self.tracking = Tracking()
        self.attitude = Attitude()
        self.rotors = Rotors()
        self.link = LinkStats()
        self.controller_output: str | None = None  # output profile from an rctfc controller's HEARTBEAT
        self.mission = MissionProgress()
        self.loop = LoopHealth()
        # Every other NAMED_VALUE_FLOAT by name: (value, vehicle time s, rx wall s). A place for figures other
        # components publish (link counters, late steps, round trips, output profile...); the view lists them.
        self.named: dict[str, tuple[float, float | None, float]] = {}
        self.track: deque = deque(maxlen=track_points)  # (north m, east m, ref north, ref east), every track_dt_s
        self.track_dt_s = track_dt_s
        self._track_next_s = -math.inf
        self._recent: deque = deque(maxlen=recent_samples)  # (vehicle t, error) before the mission window is known
        self.streams: dict[tuple[int, int], StreamInfo] = {}
        self.counts: dict[str, int] = {}  # messages per type
        self._arrivals: dict[str, deque] = {}  # rx times per type within the rate window
        self._first_seen: dict[str, float] = {}
        self._rtf_samples: deque = deque()  # (wall s, vehicle s), a few seconds
        self._handlers: dict[str, Callable[[Any, float], None]] = {
            "HEARTBEAT": self._heartbeat,
            "STATUSTEXT": self._statustext,
            "LOCAL_POSITION_NED": self._local_position,
            "POSITION_TARGET_LOCAL_NED": self._position_target,
            "SET_POSITION_TARGET_LOCAL_NED": self._position_target,
            "ATTITUDE_QUATERNION": self._attitude_quaternion,
            "ATTITUDE": self._attitude_euler,
            "ATTITUDE_TARGET": self._attitude_target,
            "ACTUATOR_CONTROL_TARGET": self._actuators,
            "SET_ACTUATOR_CONTROL_TARGET": self._actuators,
            "TIMESYNC": self._timesync,
            "SYSTEM_TIME": self._vehicle_time_only,
            "EXTENDED_SYS_STATE": self._extended_sys_state,
            "NAMED_VALUE_FLOAT": self._named_value,
        }

    # ---- input -------------------------------------------------------------------------------------
    def tick(self, now_s: float) -> None:
        """Advance the model's clock without data (ages, staleness, rates)."""
        self.now_s = max(self.now_s, now_s)

    def handle(self, msg: Any, now_s: float) -> None:
        """One decoded pymavlink message received at wall time now_s."""
        self.tick(now_s)
        mtype = msg.get_type()
        if mtype == "BAD_DATA":
            self.bad_data(now_s, getattr(msg, "reason", ""), len(msg.get_msgbuf()))
            return
        link = self.link
        if link.first_rx_s is None:
            link.first_rx_s = now_s
        link.last_rx_s = now_s
        link.messages += 1
        link.bytes += len(msg.get_msgbuf())
        self.counts[mtype] = self.counts.get(mtype, 0) + 1
        arr = self._arrivals.get(mtype)
        if arr is None:
            arr = self._arrivals[mtype] = deque()
            self._first_seen[mtype] = now_s
        arr.append(now_s)
        if arr[0] <= now_s - self.rate_window_s:
            self._trim(arr, now_s)
        if mtype.startswith("UNKNOWN_"):
            link.unknown += 1
            self._unknown_seq(msg, now_s)
            return
        hdr = msg.get_header()
        stream = self._stream(hdr.srcSystem, hdr.srcComponent)
        stream.seq.update(hdr.seq)
        stream.messages += 1
        stream.last_rx_s = now_s
        handler = self._handlers.get(mtype)
        if handler is not None and (mtype in ANY_SENDER or self._from_vehicle(hdr.srcSystem, msg)):
            handler(msg, now_s)

    def bad_data(self, now_s: float, reason: str = "", nbytes: int = 0) -> None:
        """Invalid input: reason as given by pymavlink ('Bad prefix', 'invalid MAVLink CRC ...') or
        'truncated'."""
        self.tick(now_s)
        link = self.link
        link.bad_bytes += nbytes
        r = reason.lower()
        if "prefix" in r:
            link.bad_prefix += 1
        elif "crc" in r:
            link.bad_crc += 1
        elif "truncated" in r:
            link.truncated += 1
        else:
            link.bad_other += 1

    def bad_datagram(self, now_s: float) -> None:
        self.tick(now_s)
        self.link.bad_datagrams += 1

    def datagram(self, now_s: float) -> None:
        self.link.datagrams += 1

    def link_error(self, now_s: float, text: str) -> None:
        self.tick(now_s)
        self.link.link_errors += 1
        self.link.last_error = text

    def timesync_sent(self, ts1: int, now_s: float) -> None:
        """The I/O layer sent a TIMESYNC request with this ts1: a reply gives the round trip."""
        self._timesync_pending(ts1, now_s)

    # ---- queries -----------------------------------------------------------------------------------
    def age(self, rx_s: float | None) -> float | None:
        return None if rx_s is None else max(0.0, self.now_s - rx_s)

    def is_stale(self, rx_s: float | None) -> bool:
        """True if that data never came or is older than stale_s."""
        return rx_s is None or self.now_s - rx_s > self.stale_s

    @property
    def link_state(self) -> str:
        """'NO DATA' before the first message, 'STALE' after stale_s without one, else 'OK'."""
        if self.link.last_rx_s is None:
            return "NO DATA"
        return "STALE" if self.is_stale(self.link.last_rx_s) else "OK"

    def rates(self) -> dict[str, float]:
        """Messages per second per type over the last rate_window_s (at now_s)."""
        out = {}
        now = self.now_s
        for mtype, arr in self._arrivals.items():
            self._trim(arr, now)
            elapsed = min(self.rate_window_s, max(now - self._first_seen[mtype], 0.5))
            out[mtype] = len(arr) / elapsed
        return out

    def realtime_factor(self) -> float | None:
        """Vehicle time per wall time over the last few seconds (1.0 = real time; lockstep may differ)."""
        s = self._rtf_samples
        if len(s) < 2 or s[-1][0] - s[0][0] < 0.5:
            return None
        return (s[-1][1] - s[0][1]) / (s[-1][0] - s[0][0])

    def total_loss(self) -> tuple[int, int]:
        """(lost, received) over all senders whose sequence numbers count."""
        streams = [s for s in self.streams.values() if not s.seq.frozen]
        return sum(s.seq.lost for s in streams), sum(s.seq.received for s in streams)

    def vehicle_stream(self) -> StreamInfo | None:
        v = self.vehicle
        return self.streams.get((v.sysid, v.compid)) if v.sysid is not None else None

    def error_history(self) -> list[float | None]:
        """Max error norm per history bin (oldest first), None for bins without data."""
        h = self.tracking.history
        if not h:
            return []
        last = h[-1][0]
        by_bin = {b: v for b, v in h}
        return [by_bin.get(b) for b in range(last - self.history_bins + 1, last + 1)]

    # ---- internals ---------------------------------------------------------------------------------
    def _trim(self, arr: deque, now_s: float) -> None:
        t0 = now_s - self.rate_window_s
        while arr and arr[0] <= t0:
            arr.popleft()

    def _stream(self, sysid: int, compid: int) -> StreamInfo:
        key = (sysid, compid)
        s = self.streams.get(key)
        if s is None:
            s = self.streams[key] = StreamInfo(sysid, compid)
        return s

    def _unknown_seq(self, msg: Any, now_s: float) -> None:
        """Unknown message ids still use a sequence number: count it for senders already known."""
        buf = msg.get_msgbuf()
        if len(buf) >= 7 and buf[0] == 0xFD:
            seq, sysid, compid = buf[4], buf[5], buf[6]
        elif len(buf) >= 5 and buf[0] == 0xFE:
            seq, sysid, compid = buf[2], buf[3], buf[4]
        else:
            return
        s = self.streams.get((sysid, compid))
        if s is not None:
            s.seq.update(seq)
            s.messages += 1
            s.last_rx_s = now_s

    def _from_vehicle(self, sysid: int, msg: Any) -> bool:
        v = self.vehicle.sysid
        if v is None or sysid == v:
            return True
        target = getattr(msg, "target_system", None)  # SET_* messages sent to the vehicle
        return target is not None and target in (0, v)

    def _vehicle_time(self, time_boot_ms: int, now_s: float) -> float:
        v = self.vehicle
        t = time_boot_ms * 1e-3
        if v.time_boot_s is not None and t < v.time_boot_s - 0.5:  # a new run: restart statistics
            v.time_resets += 1
            self._reset_tracking_stats()
            self._rtf_samples.clear()
            v.time_boot_s = t
        elif v.time_boot_s is None or t > v.time_boot_s:
            v.time_boot_s = t
        v.time_rx_s = now_s
        s = self._rtf_samples
        if not s or now_s - s[-1][0] >= 0.25:
            s.append((now_s, v.time_boot_s))
            while len(s) > 2 and now_s - s[1][0] >= 3.0:
                s.popleft()
        return t

    def _reset_tracking_stats(self) -> None:
        old = self.tracking
        self.tracking = Tracking(ref_pos=old.ref_pos, ref_vel=old.ref_vel, ref_yaw_rad=old.ref_yaw_rad,
                                 ref_t_s=None, ref_rx_s=old.ref_rx_s)
        self.rotors.samples = self.rotors.saturated_samples = 0
        self.rotors.rotor_sat = [0, 0, 0, 0]
        self.mission = MissionProgress()
        self._recent.clear()
        self.track.clear()

    def _heartbeat(self, msg: Any, now_s: float) -> None:
        hdr = msg.get_header()
        s = self._stream(hdr.srcSystem, hdr.srcComponent)
        s.mav_type, s.autopilot = msg.type, msg.autopilot
        v = self.vehicle
        is_vehicle = msg.type not in NON_VEHICLE_TYPES and msg.autopilot != MAV_AUTOPILOT_INVALID
        if not is_vehicle:
            if msg.type == MAV_TYPE_ONBOARD_CONTROLLER:  # rctfc control says its output profile here
                from rctfc.node.output import profile_of_code

                self.controller_output = profile_of_code(msg.custom_mode) or self.controller_output
            return
        if v.sysid is None or (v.compid is None and hdr.srcSystem == v.sysid):
            v.sysid, v.compid = hdr.srcSystem, hdr.srcComponent
        if (hdr.srcSystem, hdr.srcComponent) != (v.sysid, v.compid):
            return
        v.mav_type, v.autopilot = msg.type, msg.autopilot
        v.base_mode, v.custom_mode, v.system_status = msg.base_mode, msg.custom_mode, msg.system_status
        v.heartbeat_rx_s = now_s

    def _statustext(self, msg: Any, now_s: float) -> None:
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("ascii", "replace")
        text = text.rstrip("\x00")
        v = self.vehicle
        v.statustexts.append((now_s, v.time_boot_s, int(msg.severity), text))
        if "failsafe" in text.lower():
            v.failsafe_text = text

    def _extended_sys_state(self, msg: Any, now_s: float) -> None:
        self.vehicle.landed_state = msg.landed_state

    def _vehicle_time_only(self, msg: Any, now_s: float) -> None:
        if msg.time_boot_ms:
            self._vehicle_time(msg.time_boot_ms, now_s)

    def _local_position(self, msg: Any, now_s: float) -> None:
        t = self._vehicle_time(msg.time_boot_ms, now_s)
        tr = self.tracking  # may have been reset by a new run
        pos = (msg.x, msg.y, msg.z)
        tr.pos, tr.vel, tr.t_s, tr.rx_s = pos, (msg.vx, msg.vy, msg.vz), t, now_s
        if tr.ref_pos is None or tr.ref_t_s is None or abs(t - tr.ref_t_s) > self.ref_max_age_s:
            tr.err = tr.err_norm = None
            return
        rp = tr.ref_pos
        if tr.ref_vel is not None:  # bring the reference to the time of the position sample
            dt = t - tr.ref_t_s
            rv = tr.ref_vel
            rp = (rp[0] + rv[0] * dt, rp[1] + rv[1] * dt, rp[2] + rv[2] * dt)
        e = (pos[0] - rp[0], pos[1] - rp[1], pos[2] - rp[2])
        n = norm3(e)
        if not math.isfinite(n):
            return
        tr.err, tr.err_norm = e, n
        self._add_track(t, pos, rp)
        self._add_history(t, n)
        window = self.mission.window()
        if window is None:  # no mission window (yet): every sample counts, and is kept for a replay
            self._recent.append((t, e))
            self._add_error(t, e, n)
        elif window[0] - 1e-9 <= t <= window[1] + 1e-9:
            self._add_error(t, e, n)

    def _add_track(self, t: float, pos, rp) -> None:  # noqa: ANN001
        if t >= self._track_next_s or t < self._track_next_s - 2 * self.track_dt_s:
            self._track_next_s = t + self.track_dt_s
            self.track.append((pos[0], pos[1], rp[0], rp[1]))

    def _add_error(self, t: float, e: tuple[float, float, float], n: float) -> None:
        """One error sample into the statistics (RMS, max, history): the mission's metrics window only."""
        tr = self.tracking
        if tr.n == 0:
            tr.since_t_s = t
        tr.n += 1
        ss, mx = tr.sumsq, tr.max_abs
        for i in range(3):
            ss[i] += e[i] * e[i]
            if abs(e[i]) > mx[i]:
                mx[i] = abs(e[i])
        tr.sumsq_norm += n * n
        if n > tr.max_norm:
            tr.max_norm = n

    def _add_history(self, t: float, n: float) -> None:
        """The |e| sparkline: max error norm per bin over the last history_s, every sample."""
        tr = self.tracking
        b = int(t // self.bin_s)
        h = tr.history
        if h and h[-1][0] == b:
            if n > h[-1][1]:
                h[-1][1] = n
        elif not h or b > h[-1][0]:
            h.append([b, n])
            while h and h[0][0] <= b - self.history_bins:
                h.popleft()

    def _named_value(self, msg: Any, now_s: float) -> None:
        name = msg.name if isinstance(msg.name, str) else bytes(msg.name).decode("ascii", "replace")
        name = name.rstrip("\x00")
        value = float(msg.value)
        t = msg.time_boot_ms * 1e-3
        mi, lp = self.mission, self.loop
        if name in ("mis_t", "mis_dur", "met_from"):
            known = mi.window() is not None
            if name == "mis_t":
                mi.t_s, mi.rx_s, mi.start_vehicle_s = value, now_s, t - value
            elif name == "mis_dur":
                mi.duration_s = value
            else:
                mi.metrics_from_s = value
            if not known and mi.window() is not None:
                self._replay_recent()
        elif name == "loop_hz":
            lp.rate_hz, lp.rx_s = value, now_s
        elif name == "slow_cyc":
            lp.slow_cycles, lp.rx_s = int(value), now_s
        else:
            self.named[name] = (value, t, now_s)

    def _replay_recent(self) -> None:
        """The mission window just became known: the statistics restart over it, from the kept samples."""
        lo, hi = self.mission.window()
        tr = self.tracking
        tr.n, tr.sumsq, tr.sumsq_norm, tr.max_abs, tr.max_norm = 0, [0.0, 0.0, 0.0], 0.0, [0.0, 0.0, 0.0], 0.0
        tr.since_t_s = None
        for t, e in self._recent:
            if lo - 1e-9 <= t <= hi + 1e-9:
                self._add_error(t, e, norm3(e))
        self._recent.clear()

    def _position_target(self, msg: Any, now_s: float) -> None:
        if msg.type_mask & POS_IGNORE_MASK:
            return
        tr = self.tracking
        tr.ref_pos = (msg.x, msg.y, msg.z)
        tr.ref_vel = None if msg.type_mask & VEL_IGNORE_MASK else (msg.vx, msg.vy, msg.vz)
        tr.ref_yaw_rad = None if msg.type_mask & 0x400 else msg.yaw
        tr.ref_t_s = msg.time_boot_ms * 1e-3
        tr.ref_rx_s = now_s

    def _attitude_quaternion(self, msg: Any, now_s: float) -> None:
        a = self.attitude
        a.t_s = self._vehicle_time(msg.time_boot_ms, now_s)
        a.q = (msg.q1, msg.q2, msg.q3, msg.q4)
        a.euler_rad = to_euler(a.q) if all(math.isfinite(c) for c in a.q) else None
        a.rates_rad_s = (msg.rollspeed, msg.pitchspeed, msg.yawspeed)
        a.rx_s, a.source = now_s, "ATTITUDE_QUATERNION"

    def _attitude_euler(self, msg: Any, now_s: float) -> None:
        a = self.attitude
        if a.source == "ATTITUDE_QUATERNION" and not self.is_stale(a.rx_s):
            return  # the quaternion is the primary source
        a.t_s = self._vehicle_time(msg.time_boot_ms, now_s)
        a.euler_rad = (msg.roll, msg.pitch, msg.yaw)
        a.q = from_euler(msg.roll, msg.pitch, msg.yaw)
        a.rates_rad_s = (msg.rollspeed, msg.pitchspeed, msg.yawspeed)
        a.rx_s, a.source = now_s, "ATTITUDE"

    def _attitude_target(self, msg: Any, now_s: float) -> None:
        if msg.type_mask & 0x80:  # ATTITUDE_IGNORE
            return
        self.attitude.q_ref = tuple(msg.q)
        self.attitude.ref_rx_s = now_s

    def _actuators(self, msg: Any, now_s: float) -> None:
        mtype = msg.get_type()
        ro = self.rotors
        if mtype == "SET_ACTUATOR_CONTROL_TARGET" and ro.source == "ACTUATOR_CONTROL_TARGET" \
                and not self.is_stale(ro.rx_s):
            return  # what the vehicle applies has priority over what was sent to it
        c = tuple(float(x) for x in msg.controls[:4])
        m, floor = self.sat_margin, self.rotor_floor
        flags = tuple("MAX" if x >= 1.0 - m else "ZERO" if x <= m else "MIN" if x <= floor + m else ""
                      for x in c)
        ro.controls, ro.flags, ro.rx_s, ro.source = c, flags, now_s, mtype
        if not self.vehicle.armed:
            return  # stopped rotors are not saturation: statistics count samples while armed only
        ro.samples += 1
        if any(flags):
            ro.saturated_samples += 1
            for i, f in enumerate(flags):
                if f:
                    ro.rotor_sat[i] += 1

    def _timesync_pending(self, ts1: int, t: float) -> None:
        p = self.link.timesync_pending
        p[ts1] = t
        if len(p) > 32:
            del p[next(iter(p))]

    def _timesync(self, msg: Any, now_s: float) -> None:
        """A request (tc1 == 0) seen or sent is matched with its reply (tc1 != 0, same ts1)."""
        if msg.tc1 == 0:
            self._timesync_pending(msg.ts1, now_s)
            return
        t0 = self.link.timesync_pending.pop(msg.ts1, None)
        if t0 is not None:
            self.link.timesync_rtt_s = now_s - t0
            self.link.timesync_rx_s = now_s

