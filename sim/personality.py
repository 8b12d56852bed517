"""Autopilot personalities: how the emulated autopilot looks on the wire as PX4 or ArduPilot Copter. No I/O.

A personality owns the HEARTBEAT autopilot type and mode encoding, the mode table (names as pymavlink's
`mode_mapping()` gives them, so `set_mode("GUIDED")` and MAVProxy's `mode` command work), which modes
may be armed in, which setpoint messages each external-control mode obeys, and AUTOPILOT_VERSION.
Every mode has a kind that the autopilot state machine acts on:
  external: the rotors follow the offboard setpoints (PX4 OFFBOARD, ArduPilot GUIDED / GUIDED_NOGPS);
  hold:     the autopilot's own controller holds position (PX4 AUTO.LOITER / POSCTL, ArduPilot LOITER;
            also ArduPilot STABILIZE / ALT_HOLD / POSHOLD: the simulator has no RC, so a pilot's
            centred sticks are modelled as holding position);
  land:     it descends at the land speed and disarms on touchdown (PX4 AUTO.LAND, ArduPilot LAND);
  rtl:      it flies home at the current altitude, then lands (PX4 AUTO.RTL, ArduPilot RTL; neither
            climbs to a return altitude here).

Encodings:
- PX4: custom_mode = main_mode << 16 | sub_mode << 24 (px4_custom_mode.h); MAV_CMD_DO_SET_MODE param2
  = main mode, param3 = sub mode; HEARTBEAT autopilot MAV_AUTOPILOT_PX4.
- ArduPilot Copter: custom_mode = the Copter mode number (STABILIZE 0, ALT_HOLD 2, GUIDED 4, LOITER 5,
  RTL 6, LAND 9, POSHOLD 16, BRAKE 17, GUIDED_NOGPS 20); MAV_CMD_DO_SET_MODE param1 =
  MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 = the mode number (what pymavlink's set_mode_apm sends);
  HEARTBEAT autopilot MAV_AUTOPILOT_ARDUPILOTMEGA. ArduPilot refuses to arm in LAND, RTL and BRAKE
  ("Arm: Mode not armable"); GUIDED and GUIDED_NOGPS obey SET_ATTITUDE_TARGET only (ArduPilot never
  accepted SET_ACTUATOR_CONTROL_TARGET).
The simulator's own per-rotor pass-through (`rctfc sim --mixer passthrough`, the `rotors` profile) is
not an autopilot feature: it works in the external mode of either personality.
Both also take the SET_MODE message (base_mode with the custom flag, custom_mode as above).
"""

from __future__ import annotations

from dataclasses import dataclass

EXTERNAL, HOLD, LAND, RTL = "external", "hold", "land", "rtl"

MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
# MAV_PROTOCOL_CAPABILITY bits (common.xml)
CAP_MISSION_INT = 4
CAP_COMMAND_INT = 8
CAP_SET_ATTITUDE_TARGET = 64
CAP_MAVLINK2 = 8192
CAP_PARAM_ENCODE_C_CAST = 131072

ATTITUDE_TARGET = "SET_ATTITUDE_TARGET"
ACTUATOR_TARGET = "SET_ACTUATOR_CONTROL_TARGET"


def px4_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    return (main_mode << 16) | (sub_mode << 24)


def firmware_version(major: int, minor: int, patch: int, official: bool = True) -> int:
    """AUTOPILOT_VERSION.flight_sw_version: major, minor, patch, FIRMWARE_VERSION_TYPE (255 official)."""
    return (major << 24) | (minor << 16) | (patch << 8) | (255 if official else 0)


@dataclass(frozen=True)
class Mode:
    name: str  # as pymavlink names it (PX4 modes with PX4's own dotted names, e.g. AUTO.LOITER)
    custom_mode: int  # HEARTBEAT.custom_mode
    kind: str  # EXTERNAL, HOLD, LAND or RTL
    armable: bool = True
    setpoints: frozenset[str] = frozenset()  # message types that command the vehicle in this mode


@dataclass(frozen=True)
class Personality:
    name: str
    mav_autopilot: int
    modes: tuple[Mode, ...]
    boot_mode: str  # mode at power-on
    land_mode: str  # where NAV_LAND and the failsafe go
    flight_sw_version: int
    capabilities: int
    px4_encoding: bool  # DO_SET_MODE carries main/sub mode (PX4) or the mode number (ArduPilot)

    def mode(self, name: str) -> Mode:
        for m in self.modes:
            if m.name == name:
                return m
        raise KeyError(name)

    def by_custom_mode(self, custom_mode: int) -> Mode | None:
        for m in self.modes:
            if m.custom_mode == custom_mode:
                return m
        return None

    def mode_of_kind(self, kind: str) -> Mode:
        return next(m for m in self.modes if m.kind == kind)

    def custom_mode_from_command(self, main_or_number: int, sub_mode: int) -> int:
        """custom_mode from MAV_CMD_DO_SET_MODE param2 (and param3 on PX4)."""
        return px4_custom_mode(main_or_number, sub_mode) if self.px4_encoding else main_or_number

    def base_mode(self, mode: Mode) -> int:
        """HEARTBEAT.base_mode flags besides SAFETY_ARMED."""
        if self.px4_encoding:
            return MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        guided = MAV_MODE_FLAG_GUIDED_ENABLED if mode.kind == EXTERNAL else 0
        return MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED | guided


_PX4_SETPOINTS = frozenset({ATTITUDE_TARGET, ACTUATOR_TARGET})
_AP_SETPOINTS = frozenset({ATTITUDE_TARGET})

PX4 = Personality(
    name="px4",
    mav_autopilot=MAV_AUTOPILOT_PX4,
    modes=(
        Mode("OFFBOARD", px4_custom_mode(6), EXTERNAL, setpoints=_PX4_SETPOINTS),
        Mode("AUTO.LOITER", px4_custom_mode(4, 3), HOLD),
        Mode("AUTO.LAND", px4_custom_mode(4, 6), LAND),
        Mode("AUTO.RTL", px4_custom_mode(4, 5), RTL),
        Mode("POSCTL", px4_custom_mode(3), HOLD),
    ),
    boot_mode="AUTO.LOITER",
    land_mode="AUTO.LAND",
    flight_sw_version=(1 << 24) | (14 << 16),
    capabilities=CAP_MAVLINK2 | CAP_COMMAND_INT | CAP_MISSION_INT | CAP_SET_ATTITUDE_TARGET,
    px4_encoding=True,
)

ARDUPILOT = Personality(
    name="ardupilot",
    mav_autopilot=MAV_AUTOPILOT_ARDUPILOTMEGA,
    modes=(
        Mode("STABILIZE", 0, HOLD),
        Mode("ALT_HOLD", 2, HOLD),
        Mode("GUIDED", 4, EXTERNAL, setpoints=_AP_SETPOINTS),
        Mode("LOITER", 5, HOLD),
        Mode("RTL", 6, RTL, armable=False),
        Mode("LAND", 9, LAND, armable=False),
        Mode("POSHOLD", 16, HOLD),
        Mode("BRAKE", 17, HOLD, armable=False),
        Mode("GUIDED_NOGPS", 20, EXTERNAL, setpoints=_AP_SETPOINTS),
    ),
    boot_mode="STABILIZE",
    land_mode="LAND",
    flight_sw_version=firmware_version(4, 5, 7),
    capabilities=CAP_MAVLINK2 | CAP_COMMAND_INT | CAP_MISSION_INT | CAP_SET_ATTITUDE_TARGET
    | CAP_PARAM_ENCODE_C_CAST,
    px4_encoding=False,
)

PERSONALITIES = {p.name: p for p in (PX4, ARDUPILOT)}


def with_actuator_mixer(p: Personality) -> Personality:
    """PX4 as v1.13 with a quad "+" mixer: OFFBOARD also obeys group-0 actuator controls (roll, pitch,
    yaw torque, thrust), so AUTOPILOT_VERSION says 1.13.3 (v1.14 removed offboard actuator control; the
    capability bit that once announced it, 1024, is reserved in today's common.xml, so none is set)."""
    from dataclasses import replace

    return replace(p, flight_sw_version=firmware_version(1, 13, 3))
