"""The autopilot emulation's state machine: arming, modes, command validation, failsafes. No I/O.

Modes use PX4's encoding, `custom_mode = main_mode << 16 | sub_mode << 24`:
OFFBOARD (main 6): rotors follow SET_ACTUATOR_CONTROL_TARGET; AUTO.LOITER (4, 3): the autopilot's own
controller holds position (the mode at boot); AUTO.LAND (4, 6): it descends, then disarms.

Failsafe (documented behaviour): armed in OFFBOARD with no valid actuator command for
`failsafe_timeout_s` of sim time -> on the ground: disarm; in the air: AUTO.LAND at
`descent_m_s`, disarm on touchdown (or after `free_air_land_s` when the ground is disabled).
A crash disarms. Each transition is announced with a STATUSTEXT.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.internal_control import HoldLandController

PX4_MAIN_AUTO = 4
PX4_MAIN_OFFBOARD = 6
PX4_SUB_AUTO_LOITER = 3
PX4_SUB_AUTO_LAND = 6

MODE_NAMES = {
    (PX4_MAIN_OFFBOARD, 0): "OFFBOARD",
    (PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER): "AUTO.LOITER",
    (PX4_MAIN_AUTO, PX4_SUB_AUTO_LAND): "AUTO.LAND",
}

# MAVLink enum values used here (common.xml).
SEVERITY_CRITICAL = 2
SEVERITY_WARNING = 4
SEVERITY_INFO = 6
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
ARM_FORCE_MAGIC = 21196


def px4_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    return (main_mode << 16) | (sub_mode << 24)


def decode_px4_custom_mode(custom_mode: int) -> tuple[int, int]:
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


@dataclass
class FailsafeConfig:
    failsafe_timeout_s: float = 0.5  # sim time without a valid command before the failsafe acts
    descent_m_s: float = 0.7  # AUTO.LAND descent speed (down)
    free_air_land_s: float = 5.0  # with no ground: descend this long, then disarm


def check_actuator_command(msg, system_id: int) -> str | None:
    """Validate SET_ACTUATOR_CONTROL_TARGET (#139). Returns None if valid, else the reason."""
    if msg.target_system != system_id or msg.target_component not in (0, 1):
        return "target"
    if msg.group_mlx != 0:
        return "group"
    controls = msg.controls
    for i in range(4):
        c = controls[i]
        if not math.isfinite(c):
            return "non_finite"
        if c < 0.0 or c > 1.0:
            return "range"
    for i in range(4, 8):
        if not math.isfinite(controls[i]):
            return "non_finite"
    return None


class Autopilot:
    """Arming, modes and failsafes of the emulated autopilot."""

    def __init__(self, nominal, failsafe: FailsafeConfig, ground_enabled: bool) -> None:
        self.failsafe = failsafe
        self.ground_enabled = ground_enabled
        self.armed = False
        self.main_mode, self.sub_mode = PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER
        self.last_valid_cmd_t_s = -math.inf
        self.offboard_cmd: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self.internal = HoldLandController(nominal)
        self.crash_reason: str | None = None
        self.failsafe_active = False
        self.failsafe_count = 0
        self._land_start_t_s = 0.0
        self.messages: list[tuple[int, str]] = []  # pending STATUSTEXTs (severity, text)

    @property
    def mode_name(self) -> str:
        return MODE_NAMES.get((self.main_mode, self.sub_mode), f"{self.main_mode}.{self.sub_mode}")

    @property
    def custom_mode(self) -> int:
        return px4_custom_mode(self.main_mode, self.sub_mode)

    def say(self, severity: int, text: str) -> None:
        self.messages.append((severity, text))

    # --- commands (COMMAND_LONG) ------------------------------------------------------------
    def arm(self, arm: bool, force: bool, t_s: float, on_ground: bool, pos) -> int:
        if arm == self.armed:
            return MAV_RESULT_ACCEPTED
        if arm:
            if self.crash_reason is not None and not force:
                self.say(SEVERITY_CRITICAL, f"Arming denied: crashed ({self.crash_reason})")
                return MAV_RESULT_DENIED
            self.armed = True
            self.last_valid_cmd_t_s = t_s
            self.internal.set_hold(pos)
            if (self.main_mode, self.sub_mode) == (PX4_MAIN_AUTO, PX4_SUB_AUTO_LAND):
                self.sub_mode = PX4_SUB_AUTO_LOITER  # a finished landing must not disarm the new flight
            self.say(SEVERITY_INFO, "Armed")
            return MAV_RESULT_ACCEPTED
        if not on_ground and not force:
            self.say(SEVERITY_WARNING, "Disarm denied: in the air (use force)")
            return MAV_RESULT_DENIED
        self.disarm("by command")
        return MAV_RESULT_ACCEPTED

    def disarm(self, why: str) -> None:
        if self.armed:
            self.armed = False
            self.say(SEVERITY_INFO, f"Disarmed ({why})")
        self.failsafe_active = False

    def set_mode(self, main_mode: int, sub_mode: int, t_s: float, pos) -> int:
        if (main_mode, sub_mode) not in MODE_NAMES:
            return MAV_RESULT_UNSUPPORTED
        self.main_mode, self.sub_mode = main_mode, sub_mode
        if main_mode == PX4_MAIN_OFFBOARD:
            self.last_valid_cmd_t_s = t_s
            self.failsafe_active = False
        elif sub_mode == PX4_SUB_AUTO_LAND:
            self._start_land(t_s, pos)
        else:
            self.internal.set_hold(pos)
        self.say(SEVERITY_INFO, f"Mode {self.mode_name}")
        return MAV_RESULT_ACCEPTED

    def _start_land(self, t_s: float, pos) -> None:
        self.main_mode, self.sub_mode = PX4_MAIN_AUTO, PX4_SUB_AUTO_LAND
        self._land_start_t_s = t_s
        self.internal.set_descend(pos, self.failsafe.descent_m_s)

    # --- per step ---------------------------------------------------------------------------
    def accept_command(self, controls, t_s: float) -> None:
        self.offboard_cmd = (controls[0], controls[1], controls[2], controls[3])
        self.last_valid_cmd_t_s = t_s

    def rotor_commands(self, plant) -> tuple[float, float, float, float] | None:
        """What the rotors get this step: None when disarmed (stopped)."""
        if not self.armed:
            return None
        if self.main_mode == PX4_MAIN_OFFBOARD:
            return self.offboard_cmd
        return self.internal.update(plant.pos, plant.vel, plant.quat, plant.omega)

    def update(self, t_s: float, plant) -> None:
        """Failsafe and crash supervision, once per control period."""
        if plant.crashed and self.crash_reason is None:
            self.crash_reason = plant.crashed
            self.say(SEVERITY_CRITICAL, f"Crash: {plant.crashed}")
            self.disarm("crash")
        if not self.armed:
            return
        if self.main_mode == PX4_MAIN_OFFBOARD and t_s - self.last_valid_cmd_t_s > self.failsafe.failsafe_timeout_s:
            self.failsafe_active = True
            self.failsafe_count += 1
            if plant.on_ground:
                self.say(SEVERITY_CRITICAL, "Failsafe: offboard lost on ground, disarming")
                self.disarm("failsafe")
            else:
                self.say(SEVERITY_CRITICAL, "Failsafe: offboard lost, landing (AUTO.LAND)")
                self._start_land(t_s, plant.pos)
        elif self.sub_mode == PX4_SUB_AUTO_LAND and self.main_mode == PX4_MAIN_AUTO:
            landed = plant.on_ground and t_s - self._land_start_t_s > 0.5
            expired = not self.ground_enabled and t_s - self._land_start_t_s > self.failsafe.free_air_land_s
            if landed or expired:
                self.disarm("landed" if landed else "free-air descent finished")
