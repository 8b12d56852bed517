"""The autopilot emulation's state machine: arming, modes, command validation, failsafes. No I/O.

Modes come from the personality (sim/personality.py: PX4 or ArduPilot Copter encodings and names); the
state machine acts on each mode's kind: external (the rotors follow the offboard setpoints: PX4
OFFBOARD, ArduPilot GUIDED), hold (the autopilot's own controller holds position; the mode at boot),
land (it descends, then disarms), rtl (home at the current altitude, then land).

Failsafe (documented behaviour): armed in an external mode with no valid command for
`failsafe_timeout_s` of sim time -> on the ground: disarm; in the air: the land mode at
`descent_m_s`, disarm on touchdown (or after `free_air_land_s` when the ground is disabled).
A crash disarms. Each transition is announced with a STATUSTEXT.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.internal_control import HoldLandController
from sim.params import build_params
from sim.personality import EXTERNAL, LAND, PX4, RTL, Mode, Personality

RTL_ARRIVED_M = 0.5  # RTL: horizontal distance to home (m) at which the descent starts

# MAVLink enum values used here (common.xml).
SEVERITY_CRITICAL = 2
SEVERITY_WARNING = 4
SEVERITY_INFO = 6
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
ARM_FORCE_MAGIC = 21196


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

    def __init__(self, nominal, failsafe: FailsafeConfig, ground_enabled: bool,
                 personality: Personality = PX4) -> None:
        self.personality = personality
        self.failsafe = failsafe
        self.ground_enabled = ground_enabled
        self.armed = False
        self.mode: Mode = personality.mode(personality.boot_mode)
        self.last_valid_cmd_t_s = -math.inf
        self.offboard_cmd: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self.internal = HoldLandController(nominal)
        self.crash_reason: str | None = None
        self.failsafe_active = False
        self.failsafe_count = 0
        self._land_start_t_s = 0.0
        self.messages: list[tuple[int, str]] = []  # pending STATUSTEXTs (severity, text)
        self.params = build_params(personality.name, nominal, self)

    @property
    def mode_name(self) -> str:
        return self.mode.name

    @property
    def custom_mode(self) -> int:
        return self.mode.custom_mode

    @property
    def in_external_mode(self) -> bool:
        """In the mode where the rotors follow offboard setpoints (OFFBOARD, GUIDED)."""
        return self.mode.kind == EXTERNAL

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
            if not self.mode.armable and not force:
                self.say(SEVERITY_CRITICAL, f"Arm: Mode not armable ({self.mode.name})")
                return MAV_RESULT_DENIED
            self.armed = True
            self.last_valid_cmd_t_s = t_s
            self.internal.set_hold(pos)
            if self.mode.kind in (LAND, RTL):  # a finished landing must not disarm the new flight
                self.mode = self.personality.mode(self.personality.boot_mode)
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

    def set_mode(self, custom_mode: int, t_s: float, pos) -> int:
        """A mode by its HEARTBEAT custom_mode encoding (the personality's)."""
        mode = self.personality.by_custom_mode(custom_mode)
        if mode is None:
            return MAV_RESULT_UNSUPPORTED
        self._enter(mode, t_s, pos)
        return MAV_RESULT_ACCEPTED

    def land(self, t_s: float, pos) -> int:
        """MAV_CMD_NAV_LAND: the personality's land mode."""
        self._enter(self.personality.mode(self.personality.land_mode), t_s, pos)
        return MAV_RESULT_ACCEPTED

    def _enter(self, mode: Mode, t_s: float, pos) -> None:
        self.mode = mode
        if mode.kind == EXTERNAL:
            self.last_valid_cmd_t_s = t_s
            self.failsafe_active = False
        elif mode.kind == LAND:
            self._start_land(t_s, pos)
        elif mode.kind == RTL:
            self.internal.set_hold((0.0, 0.0, pos[2]))
        else:
            self.internal.set_hold(pos)
        self.say(SEVERITY_INFO, f"Mode {mode.name}")

    def _start_land(self, t_s: float, pos) -> None:
        self.mode = self.personality.mode(self.personality.land_mode)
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
        if self.mode.kind == EXTERNAL:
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
        kind = self.mode.kind
        if kind == EXTERNAL and t_s - self.last_valid_cmd_t_s > self.failsafe.failsafe_timeout_s:
            self.failsafe_active = True
            self.failsafe_count += 1
            if plant.on_ground:
                self.say(SEVERITY_CRITICAL, "Failsafe: offboard lost on ground, disarming")
                self.disarm("failsafe")
            else:
                self.say(SEVERITY_CRITICAL, f"Failsafe: offboard lost, landing ({self.personality.land_mode})")
                self._start_land(t_s, plant.pos)
        elif kind == RTL and math.hypot(plant.pos[0], plant.pos[1]) < RTL_ARRIVED_M:
            self._start_land(t_s, plant.pos)
        elif kind == LAND:
            landed = plant.on_ground and t_s - self._land_start_t_s > 0.5
            expired = not self.ground_enabled and t_s - self._land_start_t_s > self.failsafe.free_air_land_s
            if landed or expired:
                self.disarm("landed" if landed else "free-air descent finished")
