"""Output stages: the control law's result for one cycle as the message an autopilot takes (issue 11).

    rctfc control --output rotors|px4-actuators|attitude|rates

- `rotors` (default): SET_ACTUATOR_CONTROL_TARGET group 0, controls 0-3 = rotor commands c_i in
  [0, 1] (w_i^2 = c_i w_max^2), for the bundled simulator only.
- `px4-actuators`: SET_ACTUATOR_CONTROL_TARGET group 0 as PX4 <= 1.13 defines it (controls 0-2 roll,
  pitch, yaw torque in [-1, 1], control 3 thrust in [0, 1]), from the full cascade's rotor commands
  through the "+" frame normalization of rctfc/actuation.py (torque scales from the nominal vehicle
  parameters: l k_fw w_max^2 on roll and pitch, 2 k_fm k_fw w_max^2 on yaw, 4 k_fw w_max^2 thrust).
  PX4 removed offboard actuator control in v1.14; before, it needed a pass-through mixer to drive
  motors directly.
- `attitude`: SET_ATTITUDE_TARGET with q^r and the normalized thrust (control/setpoint.AttitudeTarget);
  the body-rate feed-forward w_b^r is sent where the autopilot uses it (ArduPilot takes the rates
  beside the quaternion; PX4's offboard attitude setpoint ignores them, so they are masked out).
- `rates`: SET_ATTITUDE_TARGET with body rates + thrust, the attitude field ignored
  (control/setpoint.RateTarget).
Each stage: update(state, ref) -> ControlOutput, then encode(mav, target_system, t_ms) -> the message of
that cycle (pure: pymavlink encodes, the node sends). Stamps: SET_ACTUATOR_CONTROL_TARGET echoes the
state's time in time_usec (the lockstep match); SET_ATTITUDE_TARGET carries time_boot_ms.
"""

from __future__ import annotations

from rctfc.actuation import unmix_group0
from rctfc.control.setpoint import AttitudeTarget, RateTarget, Setpoint
from rctfc.errors import InputError
from rctfc.types import ControlOutput, RefSample, VehicleState
from rctfc.vehicle import VehicleParams

PROFILES = ("rotors", "px4-actuators", "attitude", "rates")
# The controller's own HEARTBEAT (component 191) says its profile in custom_mode (1 + index): ground
# stations such as `rctfc dash` show it. 0 = unknown.


def profile_code(name: str) -> int:
    return PROFILES.index(name) + 1 if name in PROFILES else 0


def profile_of_code(code: int) -> str | None:
    return PROFILES[code - 1] if 1 <= code <= len(PROFILES) else None

MAV_AUTOPILOT_ARDUPILOTMEGA = 3
# ATTITUDE_TARGET_TYPEMASK bits (MAVLink common)
MASK_BODY_RATES_IGNORE = 1 | 2 | 4
MASK_ATTITUDE_IGNORE = 128

# On the fixed-rate clock (asynchronous telemetry) each profile flies at its own default rate with gains
# within what the stability check recommends there with one sample of delay (control/stability.py: at
# 250 Hz g_tau <= 66 and g_p <= 106, so the defaults g_tau = g_p = 50; at 100 Hz g_p <= 36 in z; the
# paper's g_tau = 500 needs >= 731 Hz). The lockstep clock keeps the scenario's rate.
FIXED_CLOCK_DEFAULTS: dict[str, tuple[float, dict[str, str]]] = {
    "rotors": (250.0, {"stability_delay_steps": "1"}),
    "px4-actuators": (250.0, {"stability_delay_steps": "1"}),
    "attitude": (100.0, {"g_p": "35,35,35", "stability_delay_steps": "1"}),
    "rates": (100.0, {"g_p": "35,35,35", "stability_delay_steps": "1"}),
}


def rct_stages(profile: str) -> str:
    """RCTConfig.stages for a profile: the attitude stages run offboard only for rotor-level outputs."""
    return "all" if profile in ("rotors", "px4-actuators") else "position"


class RotorsOutput:
    """Per-rotor commands c_i in [0, 1] (SET_ACTUATOR_CONTROL_TARGET group 0, the bundled simulator's)."""

    name = "rotors"

    def __init__(self, controller) -> None:
        self.controller = controller
        self.controls: tuple[float, ...] = (0.0,) * 8

    def reset(self) -> None:
        self.controller.reset()

    def update(self, state: VehicleState, ref: RefSample) -> ControlOutput:
        out = self.controller.update(state, ref)
        self.controls = (*self._controls(out.rotor_cmd), 0.0, 0.0, 0.0, 0.0)
        return out

    @staticmethod
    def _controls(c) -> tuple[float, float, float, float]:
        return c[0], c[1], c[2], c[3]

    def encode(self, mav, target_system: int, t_ms: int):
        return mav.set_actuator_control_target_encode(t_ms * 1000, 0, target_system, 1, self.controls)


class Px4ActuatorsOutput(RotorsOutput):
    """Group 0 as PX4 <= 1.13: normalized roll, pitch, yaw torque and thrust (rctfc/actuation.py)."""

    name = "px4-actuators"

    @staticmethod
    def _controls(c) -> tuple[float, float, float, float]:
        return unmix_group0((c[0], c[1], c[2], c[3]))


class AttitudeOutput:
    """SET_ATTITUDE_TARGET: q^r + normalized thrust (+ w_b^r feed-forward where the autopilot uses it)."""

    name = "attitude"

    def __init__(self, target: AttitudeTarget | RateTarget, send_rates: bool) -> None:
        self.target = target
        self.mask = 0 if send_rates else MASK_BODY_RATES_IGNORE
        self.sp: Setpoint | None = None

    def reset(self) -> None:
        self.target.reset()

    def update(self, state: VehicleState, ref: RefSample) -> ControlOutput:
        self.sp = self.target.update(state, ref)
        return self.sp.out

    def encode(self, mav, target_system: int, t_ms: int):
        sp = self.sp
        w = sp.rates_frd_rad_s
        return mav.set_attitude_target_encode(t_ms & 0xFFFFFFFF, target_system, 1, self.mask, sp.quat,
                                              w[0], w[1], w[2], sp.thrust)


class RatesOutput(AttitudeOutput):
    """SET_ATTITUDE_TARGET: body-rate setpoint + normalized thrust, attitude ignored."""

    name = "rates"

    def __init__(self, target: RateTarget) -> None:
        super().__init__(target, True)
        self.mask = MASK_ATTITUDE_IGNORE


def make_output(profile: str, controller, nominal: VehicleParams, hover_throttle: float | None = None,
                autopilot: int | None = None):
    """The output stage of a profile around a controller. hover_throttle is needed by attitude and rates."""
    if profile == "rotors":
        return RotorsOutput(controller)
    if profile == "px4-actuators":
        return Px4ActuatorsOutput(controller)
    if profile not in PROFILES:
        raise InputError(f"--output: {profile!r} unknown (allowed: {', '.join(PROFILES)})")
    if hover_throttle is None:
        raise InputError(f"--output {profile}: needs the hover throttle (the vehicle's MPC_THR_HOVER or "
                         "MOT_THST_HOVER, or --hover-throttle T with 0 < T < 1)")
    if not 0.0 < hover_throttle < 1.0:
        raise InputError(f"--hover-throttle: must be in (0, 1), got {hover_throttle:g}")
    attitude = AttitudeTarget(controller, nominal, hover_throttle)
    if profile == "attitude":
        return AttitudeOutput(attitude, send_rates=autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA)
    return RatesOutput(RateTarget(attitude))
