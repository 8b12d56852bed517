"""The autopilot emulation's state machine: arming, modes, command validation, failsafes. No I/O.

Modes come from the personality (sim/personality.py: PX4 or ArduPilot Copter encodings and names); the
state machine acts on each mode's kind: external (the rotors follow the offboard setpoints: PX4
OFFBOARD, ArduPilot GUIDED), hold (the autopilot's own controller holds position; the mode at boot),
land (it descends, then disarms), rtl (home at the current altitude, then land).

Entering the external mode needs a live setpoint stream where the personality says so (OffboardRule,
PX4's "> 2 Hz before the switch"); otherwise COMMAND_ACK DENIED and a STATUSTEXT. A vehicle that
starts in the air boots armed in its hold mode (boot_in_air).

Offboard setpoints (per-rotor or PX4 group-0 actuator controls, SET_ATTITUDE_TARGET) go through the
input stages (sim/input_stage.py: the autopilot's inner loops and mixer), evaluated every physics step.

Failsafe (documented behaviour): armed in an external mode with no valid setpoint for
`failsafe_timeout_s` (PX4's COM_OF_LOSS_T) of sim time -> on the ground: disarm; in the air: the land
mode at `descent_m_s`, disarm on touchdown (or after `free_air_land_s` when the ground is disabled).
This is PX4's rule for every setpoint kind, and the simulator's own rule for per-rotor commands in
either personality. ArduPilot GUIDED with attitude targets follows ArduPilot instead: after
GUID_TIMEOUT it levels and holds the climb rate at zero, staying in GUIDED (`_guided_timeout`).
A crash disarms. Each transition is announced with a STATUSTEXT.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.inner_loop import DEFAULTS, control_authority
from sim.input_stage import ATTITUDE, GROUP0, RATES, ROTORS, InputStage, Setpoint
from sim.internal_control import HoldLandController
from sim.params import GUID_OPTION_THRUST_IS_THRUST, build_params
from sim.personality import EXTERNAL, LAND, PX4, RTL, Mode, Personality

RTL_ARRIVED_M = 0.5  # RTL: horizontal distance to home (m) at which the descent starts
# ATTITUDE_TARGET_TYPEMASK bits (common.xml)
IGNORE_ROLL_RATE, IGNORE_PITCH_RATE, IGNORE_YAW_RATE = 1, 2, 4
THRUST_BODY_SET, IGNORE_THROTTLE, IGNORE_ATTITUDE = 32, 64, 128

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


@dataclass(frozen=True)
class OffboardRule:
    """PX4's rule for entering OFFBOARD: the vehicle must already receive a setpoint stream ("proof of
    life") at more than `min_rate_hz` (docs.px4.io, Offboard Mode: "setpoints must be streamed at > 2Hz
    before entering the mode"; v1.16 enables offboard only after the signal has been received for more
    than a second). Leaving OFFBOARD when the stream stops is FailsafeConfig.failsafe_timeout_s (PX4's
    COM_OF_LOSS_T). ArduPilot's GUIDED has no such rule (offboard_rule_for)."""

    min_rate_hz: float = 2.0  # a gap longer than 1 / min_rate_hz restarts the stream
    min_stream_s: float = 0.5  # the stream must have lasted this long (PX4 v1.16: about 1 s)


def offboard_rule_for(personality: Personality) -> OffboardRule | None:
    """The personality's OffboardRule (its own `offboard_rule` attribute if it has one; PX4: the default)."""
    return getattr(personality, "offboard_rule", OffboardRule() if personality.name == "px4" else None)


class OffboardSignal:
    """Setpoint arrivals on one clock (the simulator's stream clock: sim time, plus wall time while
    nothing steps) judged by an OffboardRule (None: always ready). Pure: no clock of its own."""

    def __init__(self, rule: OffboardRule | None) -> None:
        self.rule = rule
        self._first_s = math.inf
        self._last_s = -math.inf

    def setpoint(self, t_s: float) -> None:
        if self.rule is not None and t_s - self._last_s > 1.0 / self.rule.min_rate_hz:
            self._first_s = t_s  # a new stream
        self._last_s = t_s

    def refusal(self, t_s: float) -> str | None:
        """None if the external mode may be entered at t_s, else why not (a STATUSTEXT, <= 50 characters)."""
        rule = self.rule
        if rule is None:
            return None
        if t_s - self._last_s > 1.0 / rule.min_rate_hz:
            return f"Offboard denied: no setpoints (need >{rule.min_rate_hz:g} Hz)"
        if t_s - self._first_s < rule.min_stream_s:
            return f"Offboard denied: stream {t_s - self._first_s:.2f}s < {rule.min_stream_s:g}s"
        return None


def check_actuator_command(msg, system_id: int, group0: bool = False) -> str | None:
    """Validate SET_ACTUATOR_CONTROL_TARGET (#139). Returns None if valid, else the reason.

    Per-rotor (pass-through): controls 0-3 in [0, 1]. group0 (PX4 <= 1.13): controls 0-2 (roll, pitch,
    yaw) in [-1, 1], control 3 (thrust) in [0, 1]. Controls 4-7 must be finite."""
    if msg.target_system != system_id or msg.target_component not in (0, 1):
        return "target"
    if msg.group_mlx != 0:
        return "group"
    controls = msg.controls
    for i in range(4):
        c = controls[i]
        if not math.isfinite(c):
            return "non_finite"
        if c > 1.0 or c < (-1.0 if group0 and i < 3 else 0.0):
            return "range"
    for i in range(4, 8):
        if not math.isfinite(controls[i]):
            return "non_finite"
    return None


def check_attitude_target(msg, system_id: int, px4: bool) -> str | None:
    """Validate SET_ATTITUDE_TARGET (#82). Returns None if valid, else the reason.

    Every field in use finite (ignored ones may hold NaN, as MAVSDK sends them); q within 10 % of unit
    norm; thrust in [0, 1] (no reverse thrust). Refused as 'unsupported': neither an attitude nor the
    body rates (PX4 needs roll and pitch rate, ArduPilot all three); on ArduPilot a message without
    thrust (IGNORE_THROTTLE), which ArduPilot Copter ignores."""
    if msg.target_system != system_id or msg.target_component not in (0, 1):
        return "target"
    mask = msg.type_mask
    values = [] if mask & IGNORE_ATTITUDE else list(msg.q)  # only the fields in use (ignored ones may be NaN)
    for bit, v in ((IGNORE_ROLL_RATE, msg.body_roll_rate), (IGNORE_PITCH_RATE, msg.body_pitch_rate),
                   (IGNORE_YAW_RATE, msg.body_yaw_rate)):
        if not mask & bit:
            values.append(v)
    if mask & THRUST_BODY_SET:
        values += list(msg.thrust_body)
    elif not mask & IGNORE_THROTTLE:
        values.append(msg.thrust)
    if not all(math.isfinite(v) for v in values):
        return "non_finite"
    if not mask & IGNORE_ATTITUDE:
        n2 = sum(v * v for v in msg.q)
        if not 0.81 <= n2 <= 1.21:
            return "range"
    elif mask & (IGNORE_ROLL_RATE | IGNORE_PITCH_RATE) or (mask & IGNORE_YAW_RATE and not px4):
        return "unsupported"
    if mask & IGNORE_THROTTLE and not px4:
        return "unsupported"
    thrust = -msg.thrust_body[2] if mask & THRUST_BODY_SET else msg.thrust
    if not mask & IGNORE_THROTTLE and not 0.0 <= thrust <= 1.0:
        return "range"
    return None


def _level(q) -> tuple[float, float, float, float]:
    """Same yaw, zero roll and pitch."""
    w, x, y, z = q
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))


class Autopilot:
    """Arming, modes and failsafes of the emulated autopilot."""

    def __init__(self, nominal, failsafe: FailsafeConfig, ground_enabled: bool,
                 personality: Personality = PX4, offboard_rule: OffboardRule | None = None) -> None:
        self.personality = personality
        self.offboard_signal = OffboardSignal(offboard_rule or offboard_rule_for(personality))
        self.failsafe = failsafe
        self.ground_enabled = ground_enabled
        self.armed = False
        self.mode: Mode = personality.mode(personality.boot_mode)
        self.last_valid_cmd_t_s = -math.inf
        self.internal = HoldLandController(nominal)
        self.input = InputStage(nominal, DEFAULTS[personality.name].scaled(control_authority(nominal)))
        self.setpoint: Setpoint | None = None  # the latest offboard setpoint (None: none yet in this mode)
        self.last_inner_rotors: tuple[float, float, float, float] | None = None  # the inner loops' last output
        self._quat = (1.0, 0.0, 0.0, 0.0)  # the attitude at the last update()
        self.guided_timeouts = 0  # ArduPilot: GUID_TIMEOUT expiries (attitude target levelled)
        self._levelled = False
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

    def boot_in_air(self, pos) -> None:
        """A vehicle that starts in the air starts armed, held by the autopilot's own controller in the
        boot (hold) mode: never left to fall while a controller connects."""
        self.armed = True
        self.internal.set_hold(pos)
        self.say(SEVERITY_INFO, f"In the air at boot: armed, {self.mode.name} holds")

    def disarm(self, why: str) -> None:
        if self.armed:
            self.armed = False
            self.say(SEVERITY_INFO, f"Disarmed ({why})")
        self.failsafe_active = False

    def set_mode(self, custom_mode: int, t_s: float, pos, signal_t_s: float | None = None) -> int:
        """A mode by its HEARTBEAT custom_mode encoding (the personality's). Entering the external mode
        needs a live setpoint stream (OffboardSignal; signal_t_s: now on its clock, default t_s)."""
        mode = self.personality.by_custom_mode(custom_mode)
        if mode is None:
            return MAV_RESULT_UNSUPPORTED
        if mode.kind == EXTERNAL and self.mode.kind != EXTERNAL:
            why = self.offboard_signal.refusal(t_s if signal_t_s is None else signal_t_s)
            if why is not None:
                self.say(SEVERITY_WARNING, why)
                return MAV_RESULT_DENIED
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
            self.input.reset()
            if mode.name == "GUIDED_NOGPS":  # ArduPilot: angle control from the start, level, zero climb rate
                self.setpoint = Setpoint(ATTITUDE, q=_level(self._quat), climb_m_s=0.0)
                self._levelled = True
            elif not self.personality.px4_encoding:
                self.setpoint = None  # ArduPilot GUIDED starts by holding position until a target arrives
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
    def accept_command(self, controls, t_s: float, group0: bool = False) -> None:
        """A validated SET_ACTUATOR_CONTROL_TARGET: per-rotor commands, or PX4 group-0 controls."""
        self.setpoint = Setpoint(GROUP0 if group0 else ROTORS, (controls[0], controls[1], controls[2], controls[3]))
        self.last_valid_cmd_t_s = t_s

    def accept_attitude_target(self, m, t_s: float) -> None:
        """A validated SET_ATTITUDE_TARGET, read as the personality reads it.

        PX4: the attitude (+ body_yaw_rate as the yaw-rate feed-forward) when given, else the body rates;
        thrust, or -thrust_body[2] with THRUST_BODY_SET; IGNORE_THROTTLE leaves the thrust setpoint at 0
        (PX4's mavlink_receiver fills it only from the message); an ignored yaw rate is 0.
        ArduPilot Copter (GUIDED angle control): the attitude with every given body rate as feed-forward,
        else the body rates; the thrust field is thrust only with GUID_OPTIONS bit 3, otherwise a climb
        rate: (thrust - 0.5) * 2 * WPNAV_SPEED_UP (above 0.5) or WPNAV_SPEED_DN (below)."""
        mask = m.type_mask
        px4 = self.personality.px4_encoding
        if mask & IGNORE_THROTTLE:
            thrust = 0.0
        else:
            thrust = -m.thrust_body[2] if mask & THRUST_BODY_SET else m.thrust
        climb = None
        if not px4 and not int(self.params["GUID_OPTIONS"]) & GUID_OPTION_THRUST_IS_THRUST:
            speed = self.params["WPNAV_SPEED_UP"] if thrust > 0.5 else self.params["WPNAV_SPEED_DN"]
            climb = (thrust - 0.5) * 2.0 * speed * 0.01
        rates = (0.0 if mask & IGNORE_ROLL_RATE else m.body_roll_rate,
                 0.0 if mask & IGNORE_PITCH_RATE else m.body_pitch_rate,
                 0.0 if mask & IGNORE_YAW_RATE else m.body_yaw_rate)
        if mask & IGNORE_ATTITUDE:
            self.setpoint = Setpoint(RATES, rates=rates, thrust=thrust, climb_m_s=climb)
        else:
            w, x, y, z = m.q
            n = math.sqrt(w * w + x * x + y * y + z * z)
            q = (w / n, x / n, y / n, z / n)
            if px4:
                self.setpoint = Setpoint(ATTITUDE, q=q, yaw_ff_ned=rates[2], thrust=thrust, climb_m_s=climb)
            else:
                self.setpoint = Setpoint(ATTITUDE, q=q, rates=rates, thrust=thrust, climb_m_s=climb)
        self.last_valid_cmd_t_s = t_s
        self._levelled = False

    def inner_setpoint(self) -> Setpoint | None:
        """The setpoint the inner loops fly now (armed, external mode, not per-rotor), else None."""
        sp = self.setpoint
        if self.armed and self.mode.kind == EXTERNAL and sp is not None and sp.uses_inner_loops:
            return sp
        return None

    def inner_rotor_commands(self, sp, plant, dt_s: float) -> tuple[float, float, float, float] | None:
        """Per physics step: the (possibly transport-delayed) setpoint through the inner loops and mixer.
        Anything but a Setpoint (a per-rotor command still in flight, or nothing) keeps the rotors as they are."""
        if not isinstance(sp, Setpoint) or not self.armed:
            return None
        self.last_inner_rotors = self.input.update(sp, plant.quat, plant.omega, plant.vel, dt_s)
        return self.last_inner_rotors

    def rotor_commands(self, plant) -> tuple[float, float, float, float] | None:
        """Once per control period, when no inner loop runs: None when disarmed (stopped), the per-rotor
        setpoint in the external mode, else the autopilot's own hold/land controller."""
        if not self.armed:
            return None
        if self.mode.kind == EXTERNAL:
            sp = self.setpoint
            if sp is not None:
                return self.input.update(sp, plant.quat, plant.omega, plant.vel, 0.0)
            if self.personality.px4_encoding:
                return (0.0, 0.0, 0.0, 0.0)
        return self.internal.update(plant.pos, plant.vel, plant.quat, plant.omega)

    def _guided_timeout(self, plant) -> None:
        """ArduPilot Copter, GUIDED angle control with no new target for GUID_TIMEOUT: level the attitude
        target (keeping its yaw), zero the body rates and hold the climb rate at zero; stay in GUIDED
        (ArduCopter mode_guided.cpp, angle_control_run). GUID_TIMEOUT's documentation: "Guided mode
        timeout after which vehicle will stop or return to level if no updates are received from caller"."""
        sp = self.setpoint
        q = sp.q if sp is not None and sp.kind == ATTITUDE else plant.quat
        self.setpoint = Setpoint(ATTITUDE, q=_level(q), climb_m_s=0.0)
        self._levelled = True
        self.guided_timeouts += 1
        self.say(SEVERITY_WARNING, "Guided: attitude target timed out, levelling")

    def update(self, t_s: float, plant) -> None:
        """Failsafe and crash supervision, once per control period."""
        self._quat = plant.quat
        if plant.crashed and self.crash_reason is None:
            self.crash_reason = plant.crashed
            self.say(SEVERITY_CRITICAL, f"Crash: {plant.crashed}")
            self.disarm("crash")
        if not self.armed:
            return
        kind = self.mode.kind
        silent_s = t_s - self.last_valid_cmd_t_s
        px4 = self.personality.px4_encoding
        sp_kind = self.setpoint.kind if self.setpoint is not None else None
        if kind == EXTERNAL and not px4 and sp_kind in (ATTITUDE, RATES) and not self._levelled \
                and silent_s > self.params["GUID_TIMEOUT"]:
            self._guided_timeout(plant)
        elif kind == EXTERNAL and (px4 or sp_kind == ROTORS) and silent_s > self.failsafe.failsafe_timeout_s:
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
