"""Flight modes the controller asks for, per autopilot (MAV_CMD_DO_SET_MODE parameters).

PX4: custom main/sub modes (OFFBOARD main 6; AUTO main 4 with sub LOITER 3, LAND 6).
ArduPilot Copter: one custom mode number (GUIDED 4, LOITER 5, LAND 9, GUIDED_NOGPS 20); it takes
SET_ATTITUDE_TARGET in GUIDED and GUIDED_NOGPS, and never takes SET_ACTUATOR_CONTROL_TARGET.
param1 of DO_SET_MODE is MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (1) for both.
"""

from __future__ import annotations

from dataclasses import dataclass

from rctfc.errors import InputError

MAV_AUTOPILOT_ARDUPILOTMEGA = 3


@dataclass(frozen=True)
class ModeSet:
    name: str
    offboard: tuple[int, int]  # (param2, param3) of DO_SET_MODE
    land: tuple[int, int]
    loiter: tuple[int, int]
    offboard_name: str
    profiles: tuple[str, ...]  # output profiles the autopilot takes

    def is_offboard(self, custom_mode: int) -> bool:
        """HEARTBEAT.custom_mode is our offboard mode."""
        return decode(self, custom_mode) == self.offboard

    def describe(self, custom_mode: int) -> tuple[int, int]:
        return decode(self, custom_mode)


PX4 = ModeSet("PX4", (6, 0), (4, 6), (4, 3), "OFFBOARD", ("rotors", "px4-actuators", "attitude", "rates"))
ARDUPILOT = ModeSet("ArduPilot", (4, 0), (9, 0), (5, 0), "GUIDED", ("attitude", "rates"))


def decode(modes: ModeSet, custom_mode: int) -> tuple[int, int]:
    if modes is ARDUPILOT:
        return (custom_mode, 0)
    return ((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)


def modes_for(autopilot: int | None) -> ModeSet:
    return ARDUPILOT if autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA else PX4


def check_profile(modes: ModeSet, profile: str) -> None:
    """Refuse a profile the autopilot does not take, before anything is sent."""
    if profile not in modes.profiles:
        raise InputError(f"--output {profile}: {modes.name} does not accept it (allowed with {modes.name}: "
                         f"{', '.join(modes.profiles)}); ArduPilot never takes SET_ACTUATOR_CONTROL_TARGET")
