"""Per-output telemetry stream rates (changeable by MAV_CMD_SET_MESSAGE_INTERVAL). No I/O."""

from __future__ import annotations

import math

# Default rates in Hz of the stream clock (sim time while the simulation runs).
DEFAULT_RATES_HZ: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 2.0,
    "EXTENDED_SYS_STATE": 1.0,
    "ATTITUDE": 20.0,
    "ATTITUDE_QUATERNION": 20.0,
    "LOCAL_POSITION_NED": 20.0,
    "ACTUATOR_CONTROL_TARGET": 20.0,
    "GLOBAL_POSITION_INT": 5.0,
    "GPS_RAW_INT": 1.0,
    "VFR_HUD": 4.0,
    "HOME_POSITION": 0.2,
}

# `--telemetry realistic`: the controller link streams like the autopilot's companion-computer port.
# PX4: the "onboard" MAVLink mode (mavlink_main.cpp, MAVLINK_MODE_ONBOARD): ATTITUDE 100 Hz,
# ATTITUDE_QUATERNION 50 Hz, LOCAL_POSITION_NED 30 Hz, GLOBAL_POSITION_INT 50 Hz, EXTENDED_SYS_STATE
# 5 Hz, ACTUATOR_CONTROL_TARGET 10 Hz, HOME_POSITION 0.5 Hz. ArduPilot streams groups at its SRn_*
# rates (ATTITUDE in EXTRA1, LOCAL_POSITION_NED in POSITION; modelled as 4 Hz and 3 Hz) and sends
# ATTITUDE_QUATERNION only when asked: companion computers set what they need with
# MAV_CMD_SET_MESSAGE_INTERVAL (ardupilot.org, "Requesting Data From The Autopilot").
REALISTIC_RATES_HZ: dict[str, dict[str, float]] = {
    "px4": {**DEFAULT_RATES_HZ, "ATTITUDE": 100.0, "ATTITUDE_QUATERNION": 50.0, "LOCAL_POSITION_NED": 30.0,
            "GLOBAL_POSITION_INT": 50.0, "EXTENDED_SYS_STATE": 5.0, "ACTUATOR_CONTROL_TARGET": 10.0,
            "HOME_POSITION": 0.5, "VFR_HUD": 10.0, "GPS_RAW_INT": 5.0},
    "ardupilot": {**DEFAULT_RATES_HZ, "ATTITUDE": 4.0, "ATTITUDE_QUATERNION": 0.0, "LOCAL_POSITION_NED": 3.0,
                  "GLOBAL_POSITION_INT": 3.0, "ACTUATOR_CONTROL_TARGET": 0.0, "VFR_HUD": 4.0},
}

# ArduPilot's stream groups (MAV_DATA_STREAM ids of REQUEST_DATA_STREAM; GCS_Common.cpp's STREAM_*_msgs),
# restricted to the messages the simulator streams. 0 (ALL) is every group. PX4 has no such groups.
ARDUPILOT_STREAM_GROUPS: dict[int, tuple[str, ...]] = {
    2: ("SYS_STATUS", "GPS_RAW_INT"),  # EXTENDED_STATUS
    6: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),  # POSITION
    10: ("ATTITUDE",),  # EXTRA1
    11: ("VFR_HUD",),  # EXTRA2
}

MESSAGE_IDS: dict[str, int] = {
    "HEARTBEAT": 0,
    "SYS_STATUS": 1,
    "GPS_RAW_INT": 24,
    "ATTITUDE": 30,
    "ATTITUDE_QUATERNION": 31,
    "LOCAL_POSITION_NED": 32,
    "GLOBAL_POSITION_INT": 33,
    "VFR_HUD": 74,
    "ACTUATOR_CONTROL_TARGET": 140,
    "HOME_POSITION": 242,
    "EXTENDED_SYS_STATE": 245,
}
NAMES_BY_ID = {v: k for k, v in MESSAGE_IDS.items()}


class StreamSchedule:
    """Which streamed messages are due at a given clock time."""

    def __init__(self, rates_hz: dict[str, float] | None = None) -> None:
        self.defaults = dict(DEFAULT_RATES_HZ if rates_hz is None else rates_hz)
        self.interval_s = {k: (1.0 / v if v > 0 else math.inf) for k, v in self.defaults.items()}
        self._next = {k: 0.0 for k in self.interval_s}
        self._earliest = 0.0

    def set_interval_us(self, message_id: int, interval_us: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL semantics: -1 disables, 0 restores the default."""
        name = NAMES_BY_ID.get(int(message_id))
        if name is None:
            return False
        if interval_us < 0:
            self.interval_s[name] = math.inf
        elif interval_us == 0:
            rate = self.defaults.get(name, 0.0)
            self.interval_s[name] = 1.0 / rate if rate > 0 else math.inf
        else:
            self.interval_s[name] = interval_us * 1e-6
        self._next[name] = 0.0
        self._earliest = 0.0
        return True

    def set_rate_hz(self, name: str, rate_hz: float) -> None:
        """A stream's rate by name (0 stops it)."""
        self.interval_s[name] = 1.0 / rate_hz if rate_hz > 0 else math.inf
        self._next[name] = 0.0
        self._earliest = 0.0

    def interval_us(self, message_id: int) -> int:
        """Current interval for MESSAGE_INTERVAL replies: -1 disabled, 0 unknown message."""
        name = NAMES_BY_ID.get(int(message_id))
        if name is None:
            return 0
        iv = self.interval_s[name]
        return -1 if math.isinf(iv) else round(iv * 1e6)

    def due(self, now_s: float) -> list[str]:
        if now_s < self._earliest:
            return []
        out = []
        for name, nxt in self._next.items():
            if now_s >= nxt:
                iv = self.interval_s[name]
                if math.isinf(iv):
                    self._next[name] = math.inf
                    continue
                out.append(name)
                # Keep the phase, but never fall behind by more than one interval.
                self._next[name] = max(nxt + iv, now_s + 0.5 * iv) if nxt > 0 else now_s + iv
        self._earliest = min(self._next.values())
        return out
