"""The emulated autopilot's inner loops for offboard attitude and rate setpoints. Pure, plain floats.

Shaped like PX4's multicopter attitude and rate controllers (ArduPilot's are the same cascade:
P on the attitude error, PID on the body-rate error), running at the physics rate:

- AttitudeControl: the quaternion attitude controller PX4 documents (Brescianini, Hehn and D'Andrea,
  "Nonlinear quadrocopter attitude control", ETH 2013): the thrust axis is corrected first (reduced
  attitude), yaw only with weight `yaw_weight` (MC_YAW_WEIGHT); rate setpoint = K e_q with
  e_q = 2 sgn(q_e0) vec(q_e), q_e = q^-1 (x) q_d; a yaw-rate feed-forward about the NED z axis; each
  rate limited.
- RateControl: torque = P e + I + FF w_sp - D dw/dt (derivative on the measured rate, low-passed at
  `d_cutoff_hz`, as PX4 does with IMU_DGYRO_CUTOFF), in normalized torque units (rctfc/actuation.py:
  roll, pitch, yaw in [-1, 1]); the integrator stops while the mixer saturates and is clamped to
  `int_limit` (MC_RR_INT_LIM).

Gains (InnerLoopGains.px4 / .ardupilot) are the autopilots' defaults (PX4 MC_ROLL_P 6.5, MC_ROLLRATE_P
0.15, I 0.2, D 0.003, MC_YAWRATE_P 0.2, I 0.1; ArduPilot ATC_ANG_RLL_P 4.5, ATC_RAT_RLL_P 0.135,
I 0.135, D 0.0036, ATC_RAT_YAW_P 0.18, I 0.018) scaled to the plant: a rate gain in normalized torque
per rad/s acts through the vehicle's control authority A = max_torque / J (rad/s^2 per unit torque),
so each rate gain is multiplied by A_ref / A, where A_ref = (200, 200, 40) rad/s^2 is the authority
we assume for the typical ~0.5 m quadrotor those defaults were tuned on. The closed rate loop then has
the dynamics it has on that airframe (roll/pitch rate P of 0.15 -> 30 rad/s^2 per rad/s).
The attitude P gains are in rad/s per rad and need no scaling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from rctfc.actuation import max_torque_nm
from rctfc.quat import Quat, Vec3, qconj_mul, qmul
from rctfc.vehicle import VehicleParams

REFERENCE_AUTHORITY = (200.0, 200.0, 40.0)  # A_ref, rad/s^2 per unit normalized torque (see above)


def control_authority(p: VehicleParams) -> Vec3:
    """A = max_torque / J: angular acceleration per unit normalized torque (rad/s^2), roll, pitch, yaw."""
    t = max_torque_nm(p)
    return (t[0] / p.jx_kg_m2, t[1] / p.jy_kg_m2, t[2] / p.jz_kg_m2)


@dataclass(frozen=True)
class InnerLoopGains:
    att_p: Vec3  # rad/s per rad (MC_ROLL_P, MC_PITCH_P, MC_YAW_P)
    yaw_weight: float  # MC_YAW_WEIGHT (PX4); 1 for ArduPilot
    rate_max_rad_s: Vec3  # MC_ROLLRATE_MAX, MC_PITCHRATE_MAX, MC_YAWRATE_MAX
    rate_p: Vec3  # normalized torque per rad/s
    rate_i: Vec3  # normalized torque per rad
    rate_d: Vec3  # normalized torque per rad/s^2
    int_limit: Vec3  # normalized torque
    d_cutoff_hz: float = 30.0

    def scaled(self, authority: Vec3) -> InnerLoopGains:
        """The rate gains multiplied by A_ref / A (the attitude gains are airframe-independent)."""
        k = tuple(r / a for r, a in zip(REFERENCE_AUTHORITY, authority, strict=True))

        def s(v: Vec3) -> Vec3:
            return (v[0] * k[0], v[1] * k[1], v[2] * k[2])

        return replace(self, rate_p=s(self.rate_p), rate_i=s(self.rate_i), rate_d=s(self.rate_d))


PX4_DEFAULTS = InnerLoopGains(
    att_p=(6.5, 6.5, 2.8), yaw_weight=0.4,
    rate_max_rad_s=(math.radians(220.0), math.radians(220.0), math.radians(200.0)),
    rate_p=(0.15, 0.15, 0.2), rate_i=(0.2, 0.2, 0.1), rate_d=(0.003, 0.003, 0.0), int_limit=(0.3, 0.3, 0.3),
)
ARDUPILOT_DEFAULTS = InnerLoopGains(
    att_p=(4.5, 4.5, 4.5), yaw_weight=1.0,
    rate_max_rad_s=(math.radians(360.0), math.radians(360.0), math.radians(202.5)),
    rate_p=(0.135, 0.135, 0.18), rate_i=(0.135, 0.135, 0.018), rate_d=(0.0036, 0.0036, 0.0),
    int_limit=(0.5, 0.5, 0.5),
)
DEFAULTS = {"px4": PX4_DEFAULTS, "ardupilot": ARDUPILOT_DEFAULTS}


def _clamp(v: float, lim: float) -> float:
    return -lim if v < -lim else lim if v > lim else v


class AttitudeControl:
    """Attitude setpoint (quaternion, NED <- FRD) -> body rate setpoint (rad/s, FRD)."""

    def __init__(self, gains: InnerLoopGains) -> None:
        self.set_gains(gains)

    def set_gains(self, gains: InnerLoopGains) -> None:
        self._yaw_w = min(max(gains.yaw_weight, 0.0), 1.0)
        kz = gains.att_p[2] / self._yaw_w if self._yaw_w > 1e-4 else gains.att_p[2]
        self._k = (gains.att_p[0], gains.att_p[1], kz)  # the yaw weight rescales the yaw error: undo it
        self._rate_max = gains.rate_max_rad_s

    def update(self, q: Quat, q_sp: Quat, yaw_rate_ff_rad_s: float = 0.0) -> Vec3:
        # thrust axes (body z in NED): third columns of R(q), R(q_sp)
        w, x, y, z = q
        ez = (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))
        w, x, y, z = q_sp
        ezd = (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))
        # shortest rotation ez -> ezd (NED), then applied to q: the reduced attitude setpoint
        cx = ez[1] * ezd[2] - ez[2] * ezd[1]
        cy = ez[2] * ezd[0] - ez[0] * ezd[2]
        cz = ez[0] * ezd[1] - ez[1] * ezd[0]
        d = 1.0 + ez[0] * ezd[0] + ez[1] * ezd[1] + ez[2] * ezd[2]
        n = math.sqrt(d * d + cx * cx + cy * cy + cz * cz)
        if d < 1e-5 * n or n < 1e-12:  # thrust axes opposite: no unique reduced rotation, use the full one
            q_red = q_sp
        else:
            q_red = qmul((d / n, cx / n, cy / n, cz / n), q)
        # yaw left over after the reduced rotation, applied with the yaw weight
        mw, _, _, mz = qconj_mul(q_red, q_sp)
        if mw < 0.0:
            mw, mz = -mw, -mz
        mw, mz = min(mw, 1.0), max(-1.0, min(mz, 1.0))
        a = self._yaw_w * math.acos(mw)
        b = self._yaw_w * math.asin(mz)
        qd = qmul(q_red, (math.cos(a), 0.0, 0.0, math.sin(b)))
        ew, ex, ey, ez_ = qconj_mul(q, qd)  # q_e = q^-1 (x) q_d
        s = 2.0 if ew >= 0.0 else -2.0
        k = self._k
        rx, ry, rz = k[0] * s * ex, k[1] * s * ey, k[2] * s * ez_
        if yaw_rate_ff_rad_s != 0.0:  # feed-forward about NED z, expressed in the body frame: R(q)^T e3
            w, x, y, z = q
            rx += yaw_rate_ff_rad_s * 2.0 * (x * z - w * y)
            ry += yaw_rate_ff_rad_s * 2.0 * (y * z + w * x)
            rz += yaw_rate_ff_rad_s * (1.0 - 2.0 * (x * x + y * y))
        m = self._rate_max
        return (_clamp(rx, m[0]), _clamp(ry, m[1]), _clamp(rz, m[2]))


class RateControl:
    """Body rate setpoint (rad/s, FRD) -> normalized torque (roll, pitch, yaw), PID with anti-windup."""

    def __init__(self, gains: InnerLoopGains) -> None:
        self.set_gains(gains)
        self.reset()

    def set_gains(self, gains: InnerLoopGains) -> None:
        self._p, self._i, self._d = gains.rate_p, gains.rate_i, gains.rate_d
        self._int_lim = gains.int_limit
        self._cutoff_hz = gains.d_cutoff_hz

    def reset(self) -> None:
        self.integral: list[float] = [0.0, 0.0, 0.0]
        self._prev: Vec3 | None = None
        self._accel = [0.0, 0.0, 0.0]  # low-passed angular acceleration, rad/s^2

    def update(self, rate: Vec3, rate_sp: Vec3, dt_s: float, saturated: bool = False) -> Vec3:
        """saturated: the mixer could not deliver the last output (the integrator holds)."""
        if self._prev is not None:
            alpha = dt_s / (dt_s + 1.0 / (2.0 * math.pi * self._cutoff_hz))  # first-order low-pass
            acc = self._accel
            for i in range(3):
                acc[i] += alpha * ((rate[i] - self._prev[i]) / dt_s - acc[i])
        self._prev = rate
        out = []
        for i in range(3):
            e = rate_sp[i] - rate[i]
            if not saturated:
                self.integral[i] = _clamp(self.integral[i] + self._i[i] * e * dt_s, self._int_lim[i])
            out.append(self._p[i] * e + self.integral[i] - self._d[i] * self._accel[i])
        return (out[0], out[1], out[2])
