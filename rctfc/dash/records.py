"""State records of the dashboard's telemetry model, and MAVLink names and decoders. No I/O."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from rctfc.dash.seqloss import SeqTracker
from rctfc.quat import Quat, Vec3, qconj, qmul

# MAVLink constants (common.xml) used below
MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
NON_VEHICLE_TYPES = frozenset({6, 18, 26, 27, 30, 31, 32, 33, 34, 36, 38, 39, 40, 41})  # GCS, companion...
FAILSAFE_STATES = frozenset({5, 6, 8})  # MAV_STATE_CRITICAL, EMERGENCY, FLIGHT_TERMINATION
POS_IGNORE_MASK = 0x7  # POSITION_TARGET_TYPEMASK X/Y/Z_IGNORE
VEL_IGNORE_MASK = 0x38  # VX/VY/VZ_IGNORE

PX4_MAIN_MODES = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD",
                  7: "STABILIZED", 8: "RATTITUDE", 9: "SIMPLE", 10: "TERMINATION"}
PX4_AUTO_SUB_MODES = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND",
                      8: "FOLLOW_TARGET", 9: "PRECLAND", 10: "VTOL_TAKEOFF"}
PX4_POSCTL_SUB_MODES = {1: "ORBIT", 2: "SLOW"}
SEVERITY = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG")
LANDED_STATES = {0: "UNDEFINED", 1: "ON_GROUND", 2: "IN_AIR", 3: "TAKEOFF", 4: "LANDING"}


def _enum_names(enum: str, prefix: str) -> dict[int, str]:
    from pymavlink.dialects.v20 import common

    entries = common.enums[enum].items()
    return {k: v.name.removeprefix(prefix) for k, v in entries if not v.name.endswith("_END")}


MAV_TYPES = _enum_names("MAV_TYPE", "MAV_TYPE_")
MAV_AUTOPILOTS = _enum_names("MAV_AUTOPILOT", "MAV_AUTOPILOT_")
MAV_STATES = _enum_names("MAV_STATE", "MAV_STATE_")


def px4_mode_name(custom_mode: int) -> str:
    """PX4 custom mode: main_mode = bits 16..23, sub_mode = bits 24..31 (e.g. 6 << 16 = OFFBOARD)."""
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    name = PX4_MAIN_MODES.get(main, f"MAIN{main}")
    subs = PX4_AUTO_SUB_MODES if main == 4 else PX4_POSCTL_SUB_MODES if main == 3 else {}
    if sub:
        name += "." + subs.get(sub, f"SUB{sub}")
    return name


def norm3(v: Vec3) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


@dataclass
class StreamInfo:
    """One MAVLink sender (system id, component id)."""

    sysid: int
    compid: int
    seq: SeqTracker = field(default_factory=SeqTracker)
    mav_type: int | None = None  # from its HEARTBEAT
    autopilot: int | None = None
    messages: int = 0
    last_rx_s: float = 0.0


@dataclass
class Vehicle:
    sysid: int | None = None  # locked on the first vehicle HEARTBEAT (or given)
    compid: int | None = None
    mav_type: int | None = None
    autopilot: int | None = None
    base_mode: int = 0
    custom_mode: int = 0
    system_status: int | None = None
    heartbeat_rx_s: float | None = None
    time_boot_s: float | None = None  # newest vehicle time stamp (time_boot_ms / 1000)
    time_rx_s: float | None = None
    time_resets: int = 0  # vehicle time went backwards (a new run): tracking statistics restarted
    landed_state: int | None = None
    statustexts: deque = field(default_factory=lambda: deque(maxlen=5))  # (rx_s, t_boot_s, severity, text)
    failsafe_text: str | None = None  # last STATUSTEXT that mentions "failsafe"

    @property
    def armed(self) -> bool:
        return bool(self.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def mode(self) -> str:
        if self.heartbeat_rx_s is None:
            return "?"
        if not self.base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and self.custom_mode == 0:
            return f"base_mode 0x{self.base_mode:02x}"
        if self.autopilot == MAV_AUTOPILOT_PX4 or self.autopilot is None or self.autopilot == 0:
            return px4_mode_name(self.custom_mode)
        return f"custom {self.custom_mode}"

    @property
    def failsafe(self) -> bool:
        return self.system_status in FAILSAFE_STATES


@dataclass
class Tracking:
    """Position tracking: LOCAL_POSITION_NED against POSITION_TARGET_LOCAL_NED (m, m/s, NED)."""

    pos: Vec3 | None = None
    vel: Vec3 | None = None
    t_s: float | None = None  # vehicle time of pos
    rx_s: float | None = None
    ref_pos: Vec3 | None = None
    ref_vel: Vec3 | None = None
    ref_yaw_rad: float | None = None
    ref_t_s: float | None = None
    ref_rx_s: float | None = None
    err: Vec3 | None = None  # pos - ref at the time of pos (actual - desired)
    err_norm: float | None = None
    n: int = 0  # error samples in the statistics
    sumsq: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    sumsq_norm: float = 0.0
    max_abs: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    max_norm: float = 0.0
    since_t_s: float | None = None  # vehicle time of the first sample in the statistics
    history: deque = field(default_factory=deque)  # [bin index, max error norm in the bin]

    def rms(self) -> tuple[float, float, float] | None:
        if not self.n:
            return None
        s = self.sumsq
        return (math.sqrt(s[0] / self.n), math.sqrt(s[1] / self.n), math.sqrt(s[2] / self.n))

    def rms_norm(self) -> float | None:
        return math.sqrt(self.sumsq_norm / self.n) if self.n else None


@dataclass
class Attitude:
    q: Quat | None = None  # body FRD -> NED
    euler_rad: Vec3 | None = None  # roll, pitch, yaw (ZYX)
    rates_rad_s: Vec3 | None = None  # body rates p, q, r (FRD)
    t_s: float | None = None
    rx_s: float | None = None
    source: str = ""
    q_ref: Quat | None = None  # ATTITUDE_TARGET
    ref_rx_s: float | None = None

    def error_angle_rad(self) -> float | None:
        """Rotation angle of q_ref^-1 (x) q, radians."""
        if self.q is None or self.q_ref is None:
            return None
        w = abs(qmul(qconj(self.q_ref), self.q)[0])
        return 2.0 * math.acos(min(1.0, w))


@dataclass
class Rotors:
    """Rotor commands c_i in [0, 1] (w_i^2 = c_i w_max^2) and their saturation."""

    controls: tuple[float, ...] | None = None
    flags: tuple[str, ...] = ()  # per rotor: "" | "MAX" | "MIN" (w_min floor) | "ZERO"
    rx_s: float | None = None
    source: str = ""
    samples: int = 0  # while the vehicle's HEARTBEAT says armed
    saturated_samples: int = 0  # samples with at least one rotor saturated
    rotor_sat: list[int] = field(default_factory=lambda: [0, 0, 0, 0])


@dataclass
class LinkStats:
    first_rx_s: float | None = None
    last_rx_s: float | None = None  # last valid MAVLink message
    messages: int = 0
    bytes: int = 0
    datagrams: int = 0
    bad_datagrams: int = 0  # datagrams with any invalid bytes in them
    bad_crc: int = 0
    bad_prefix: int = 0  # bytes that do not start a packet (garbage)
    truncated: int = 0  # a packet cut off at the end of a datagram
    bad_other: int = 0  # invalid length, flags, signature, payload
    bad_bytes: int = 0
    unknown: int = 0  # valid frames of message ids the dialect does not know
    link_errors: int = 0  # transport errors (socket errors, disconnects)
    last_error: str = ""
    timesync_rtt_s: float | None = None
    timesync_rx_s: float | None = None
    timesync_pending: dict = field(default_factory=dict)  # ts1 -> rx/tx time of the request


@dataclass
class MissionProgress:
    """From the controller's NAMED_VALUE_FLOATs (rctfc control): mission time, its end and the metrics start,
    all mission seconds; start_vehicle_s = vehicle time (time_boot_ms) of mission t = 0."""

    t_s: float | None = None
    duration_s: float | None = None
    metrics_from_s: float | None = None
    start_vehicle_s: float | None = None
    rx_s: float | None = None

    def window(self) -> tuple[float, float] | None:
        """The metrics window in vehicle time, once known (the flight summary's window)."""
        if self.start_vehicle_s is None or self.duration_s is None or self.metrics_from_s is None:
            return None
        return self.start_vehicle_s + self.metrics_from_s, self.start_vehicle_s + self.duration_s


@dataclass
class LoopHealth:
    """The controller's loop: control cycles per wall second and slow cycles (computation longer than the
    control period), from its NAMED_VALUE_FLOATs; telemetry age is the dashboard's own (age of the state)."""

    rate_hz: float | None = None
    slow_cycles: int | None = None
    rx_s: float | None = None
