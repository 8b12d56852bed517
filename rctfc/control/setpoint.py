"""Attitude and body-rate setpoints for an autopilot that closes the inner loops itself (issue 11).

The cascade split follows the output profile (ROUND2.md):
- `AttitudeTarget` runs only the outer part of a controller: for RCT the position channels with their
  compensators (eqs 12-16, 25-27), the desired attitude q^r (zero yaw, tilt limit) and the desired body
  rate w_b^r as feed-forward; the attitude stages (eqs 28-31) and the mixer stay unused, since the
  autopilot's attitude loop takes their place. The collective thrust is normalized with the vehicle's
  hover throttle (rctfc/actuation.py) and clipped into [0, 1]; the RCT filters are fed the thrust
  that clipping leaves (anti-windup, as with the rotor mixer). A baseline (PID, SE(3)) runs whole and
  hands over its desired attitude and thrust.
- `RateTarget` adds the attitude error loop offboard: from eq (9), e_q' = e_w = w_B - R(q_e)^T w^r
  for small errors, so the rate setpoint w_sp = R(q_e)^T w^r - K e_q gives e_q' = -K e_q: a first-order
  loop per axis with the paper's attitude error e_q = 2 sgn(q_e0) vec(q_e), q_e = (q^r)^-1 (x) q.
  Default K like PX4's MC_ROLL_P / MC_PITCH_P / MC_YAW_P (6.5, 6.5, 2.8 1/s); the autopilot's rate
  loop must be faster.
Pure code, plain floats, SI units, FRD body rates, quaternions [w, x, y, z] body -> NED.
"""

from __future__ import annotations

from dataclasses import dataclass

from rctfc.actuation import normalized_to_thrust, thrust_to_normalized
from rctfc.quat import Quat, Vec3, qconj, qconj_mul, rotate
from rctfc.types import ControlOutput, RefSample, VehicleState
from rctfc.vehicle import VehicleParams

PX4_ATTITUDE_P: Vec3 = (6.5, 6.5, 2.8)  # MC_ROLL_P, MC_PITCH_P, MC_YAW_P defaults (1/s)
NAN4 = (float("nan"),) * 4


@dataclass(slots=True)
class Setpoint:
    """One cycle's setpoint for the autopilot: attitude q^r, body rates and normalized thrust."""

    quat: Quat  # desired attitude q^r, body FRD -> NED
    rates_frd_rad_s: Vec3  # w_b^r feed-forward (AttitudeTarget) or the rate setpoint (RateTarget)
    thrust: float  # collective thrust normalized to [0, 1] (clipped)
    out: ControlOutput  # for the logs and statistics (rotor_cmd NaN: the autopilot mixes)


class AttitudeTarget:
    """update(state, ref) -> Setpoint with q^r, w_b^r and the normalized thrust.

    controller: an RCTController (its position stages run alone) or any Controller (run whole).
    hover_throttle: the vehicle's T_hover (MPC_THR_HOVER / MOT_THST_HOVER, or a flag)."""

    def __init__(self, controller, nominal: VehicleParams, hover_throttle: float) -> None:
        if not 0.0 < hover_throttle < 1.0:
            raise ValueError(f"hover throttle must be in (0, 1), got {hover_throttle!r}")
        self.controller = controller
        self._split = getattr(controller, "name", "") == "rct"
        self._mass, self._g = nominal.mass_kg, nominal.g_m_s2
        self._k_fw = nominal.k_fw_n_s2
        self.set_hover_throttle(hover_throttle)
        self.reset()

    def set_hover_throttle(self, hover: float) -> None:
        self.hover = hover
        self.f_max_n = normalized_to_thrust(1.0, self._mass, hover, self._g)  # thrust at T = 1 (N)

    def reset(self) -> None:
        self.controller.reset()
        self.saturation_count = 0

    def update(self, state: VehicleState, ref: RefSample) -> Setpoint:
        if self._split:
            q_r, w_r, f_t, limited = self._rct_outer(state, ref)
        else:
            out = self.controller.update(state, ref)
            q_r, w_r, f_t, limited = out.quat_ref, (0.0, 0.0, 0.0), out.thrust_n, False
        t = thrust_to_normalized(f_t, self._mass, self.hover, self._g)
        clipped = t > 1.0 or t < 0.0
        t = min(max(t, 0.0), 1.0)
        if self._split:
            c = self.controller
            c.position.set_applied(normalized_to_thrust(t, self._mass, self.hover, self._g) / self._k_fw,
                                   c.desired.up1, c.desired.up2)
        saturated = clipped
        self.saturation_count += saturated
        out = ControlOutput(NAN4, saturated, f_t, q_r, {"thrust_norm": t, "tilt_limited": float(limited)})
        return Setpoint(q_r, w_r, t, out)

    def _rct_outer(self, state: VehicleState, ref: RefSample) -> tuple[Quat, Vec3, float, bool]:
        """RCT's position stages, desired attitude and desired rate (rct.py without eqs 28-31 and the mixer)."""
        c = self.controller
        _, f_t, up1, up2 = c.position.update(state.pos_ned_m, state.vel_ned_m_s, state.quat, ref)
        q_r = c.desired.update(up1, up2)
        w_r, _ = c.desired_rate.update(q_r, ref.acc, ref.jerk, ref.snap)
        return q_r, w_r, f_t, c.desired.limited


class RateTarget:
    """AttitudeTarget plus the attitude error loop offboard: update(state, ref) -> Setpoint whose
    rates_frd_rad_s is the body-rate setpoint w_sp = R(q_e)^T w^r - K e_q (see the module docstring)."""

    def __init__(self, attitude: AttitudeTarget, k_att: Vec3 = PX4_ATTITUDE_P) -> None:
        self.attitude = attitude
        self.set_gains(k_att)
        self.reset()

    def set_gains(self, k_att: Vec3) -> None:
        """K per axis roll, pitch, yaw (1/s): the attitude error's closed-loop pole."""
        if len(k_att) != 3 or not all(k > 0.0 for k in k_att):
            raise ValueError(f"attitude gains must be 3 numbers > 0, got {k_att!r}")
        self.k_att = tuple(k_att)

    def reset(self) -> None:
        self.attitude.reset()
        self.e_q: Vec3 = (0.0, 0.0, 0.0)

    def update(self, state: VehicleState, ref: RefSample) -> Setpoint:
        sp = self.attitude.update(state, ref)
        q_e = qconj_mul(sp.quat, state.quat)  # q_e = (q^r)^-1 (x) q
        s = 2.0 if q_e[0] >= 0.0 else -2.0
        e_q = (s * q_e[1], s * q_e[2], s * q_e[3])
        w_r = rotate(qconj(q_e), sp.rates_frd_rad_s)  # R(q_e)^T w^r: w^r in the current body frame
        k = self.k_att
        rates = (w_r[0] - k[0] * e_q[0], w_r[1] - k[1] * e_q[1], w_r[2] - k[2] * e_q[2])
        self.e_q = e_q
        sp.out.extra.update({"e_q_x": e_q[0], "e_q_y": e_q[1], "e_q_z": e_q[2]})
        return Setpoint(sp.quat, rates, sp.thrust, sp.out)
