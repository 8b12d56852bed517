"""Offboard setpoints -> rotor commands, through the autopilot's own inner loops where a real one has them.

One input stage per setpoint kind, all feeding the same plant (ROUND2.md):
- ROTORS: SET_ACTUATOR_CONTROL_TARGET with per-rotor commands c_i in [0, 1] (`--mixer passthrough`, the
  bundled `rotors` profile): applied as they are.
- GROUP0: SET_ACTUATOR_CONTROL_TARGET group 0 as PX4 <= 1.13 defines it (`--mixer quad-plus`): roll,
  pitch, yaw torque in [-1, 1] and thrust in [0, 1] through the PX4-style quad "+" mixer below.
- ATTITUDE: SET_ATTITUDE_TARGET attitude + collective thrust (+ body-rate feed-forward): AttitudeControl,
  RateControl, mixer (sim/inner_loop.py).
- RATES: SET_ATTITUDE_TARGET body rates + thrust: RateControl, mixer.
Thrust is the normalized collective thrust of rctfc/actuation.py (T f_max, f_max = 4 k_fw w_max^2).
ArduPilot without GUID_OPTIONS bit 3 reads the thrust field as a climb rate (0.5 = hold altitude, 1 =
WPNAV_SPEED_UP, 0 = WPNAV_SPEED_DN); `set_climb_rate` then closes a vertical-speed loop instead
(P gain PSC_VELZ_P = 5 1/s, hover throttle feed-forward, tilt compensated).
The loops see the plant's true attitude, rates and velocity (the emulated autopilot's estimator is exact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rctfc.actuation import hover_throttle
from rctfc.control.mixer import Mixer
from rctfc.quat import Quat, Vec3
from rctfc.vehicle import VehicleParams
from sim.inner_loop import AttitudeControl, InnerLoopGains, RateControl

Rotor4 = tuple[float, float, float, float]
ROTORS, GROUP0, ATTITUDE, RATES = "rotors", "group0", "attitude", "rates"
CLIMB_VEL_P = 5.0  # 1/s, ArduPilot PSC_VELZ_P default: climb-rate error -> vertical acceleration / g


class Group0Mixer:
    """PX4-style quad "+" mixer: group-0 controls -> rotor commands, with PX4's priorities when saturated.

    Unsaturated it is rctfc.actuation.mix_group0 (c1 = T + p/2 + y/2, ...). When a rotor would leave
    [w_min^2, w_max^2], the thrust is kept, roll and pitch are scaled down together, and yaw gets what
    room is left (yaw is reduced first, as PX4's mixer does with airmode off; PX4 may also shift the
    thrust a little, this one does not). Shares rctfc.control.mixer.Mixer ('prioritized')."""

    def __init__(self, nominal: VehicleParams) -> None:
        self._mixer = Mixer(nominal, "prioritized")
        self._w2 = nominal.w2_max

    @property
    def saturated(self) -> bool:
        return self._mixer.saturated

    def update(self, roll: float, pitch: float, yaw: float, thrust: float) -> Rotor4:
        w = self._w2  # mix_group0 in eq (5) inputs: u1 = 4 T W, u2 = r W, u3 = p W, u4 = 2 y W
        return self._mixer.update(4.0 * thrust * w, roll * w, pitch * w, 2.0 * yaw * w)


@dataclass(frozen=True)
class Setpoint:
    """One offboard setpoint as the autopilot read it (immutable: it can travel through a delay line)."""

    kind: str  # ROTORS, GROUP0, ATTITUDE or RATES
    values: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)  # ROTORS: c_1..c_4; GROUP0: roll, pitch, yaw, thrust
    q: Quat = (1.0, 0.0, 0.0, 0.0)  # ATTITUDE: NED <- FRD
    rates: Vec3 = (0.0, 0.0, 0.0)  # RATES: body rates; ATTITUDE: body-rate feed-forward (rad/s)
    yaw_ff_ned: float = 0.0  # ATTITUDE: yaw-rate feed-forward about NED z (PX4's yaw_sp_move_rate), rad/s
    thrust: float = 0.0  # normalized collective thrust
    climb_m_s: float | None = None  # ArduPilot: the thrust field read as a climb rate (m/s, up) instead

    @property
    def uses_inner_loops(self) -> bool:
        return self.kind != ROTORS


class InputStage:
    """The autopilot's inner loops and mixer: a setpoint -> rotor commands, once per physics step."""

    def __init__(self, nominal: VehicleParams, gains: InnerLoopGains) -> None:
        self.gains = gains
        self.attitude = AttitudeControl(gains)
        self.rate = RateControl(gains)
        self.mixer = Group0Mixer(nominal)
        self.hover = hover_throttle(nominal)

    def set_gains(self, gains: InnerLoopGains) -> None:
        self.gains = gains
        self.attitude.set_gains(gains)
        self.rate.set_gains(gains)

    def reset(self) -> None:
        """Forget the integrators (on entering the external mode)."""
        self.rate.reset()

    def update(self, sp: Setpoint, quat: Quat, omega: Vec3, vel_ned: Vec3, dt_s: float) -> Rotor4:
        kind = sp.kind
        if kind == ROTORS:
            v = sp.values
            return (v[0], v[1], v[2], v[3])
        if kind == GROUP0:
            return self.mixer.update(*sp.values)
        if kind == ATTITUDE:
            rx, ry, rz = self.attitude.update(quat, sp.q, sp.yaw_ff_ned)
            ff = sp.rates
            rates_sp = (rx + ff[0], ry + ff[1], rz + ff[2])
        else:
            rates_sp = sp.rates
        r, p, y = self.rate.update(omega, rates_sp, dt_s, self.mixer.saturated)
        thrust = sp.thrust if sp.climb_m_s is None else self._climb_thrust(sp.climb_m_s, quat, vel_ned)
        return self.mixer.update(r, p, y, thrust)

    def _climb_thrust(self, climb_m_s: float, quat: Quat, vel_ned: Vec3) -> float:
        """Vertical-speed loop: T = T_hover (1 + K (climb_sp - climb) / g) / cos(tilt), in [0, 1]."""
        _, x, y, _ = quat
        cos_tilt = max(0.5, 1.0 - 2.0 * (x * x + y * y))
        t = self.hover * (1.0 + CLIMB_VEL_P * (climb_m_s - (-vel_ned[2])) / 9.81) / cos_tilt
        return min(1.0, max(0.0, t)) if math.isfinite(t) else 0.0
