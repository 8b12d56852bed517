"""The emulated autopilot's own controller for HOLD and LAND (used in failsafes, not by the paper).

A small velocity -> thrust vector -> attitude PD cascade in plain floats. It knows only the nominal
vehicle parameters, like a real autopilot tuned for the airframe; an integral of the velocity error
(as PX4's MPC_XY_VEL_I / MPC_Z_VEL_I) takes out what the nominal model gets wrong, e.g. the paper's
40 % heavier plant, which would otherwise sag metres below a hold point.
"""

from __future__ import annotations

import math

from rctfc.control.mixer import Allocator
from rctfc.quat import Quat, Vec3, rotmat
from rctfc.vehicle import VehicleParams

MAX_TILT_RAD = math.radians(20.0)
MAX_HOLD_SPEED_M_S = 1.0


class HoldLandController:
    """Velocity setpoint (from a hold position or a descent rate) to rotor commands."""

    def __init__(self, params: VehicleParams) -> None:
        self.params = params
        self.allocator = Allocator(params, desaturation=False)
        self.k_pos = 0.8  # 1/s, position error to velocity setpoint
        self.k_vel = 3.0  # 1/s, velocity error to acceleration
        self.k_att = 16.0  # 1/s^2, attitude error to angular acceleration
        self.k_rate = 8.0  # 1/s, body rate damping
        self.k_int = 4.0  # 1/s^2, velocity error integral to acceleration
        self.int_max_m_s2 = 0.5 * params.g_m_s2  # anti-windup clamp of the integral term
        self.dt_s = 1e-3  # update period (set_dt)
        self._int = [0.0, 0.0, 0.0]  # integral term, m/s^2 (NED)
        self.hold_pos: Vec3 = (0.0, 0.0, 0.0)
        self.descent_m_s: float | None = None  # None: hold position; else descend at this speed (down > 0)

    def set_dt(self, dt_s: float) -> None:
        self.dt_s = dt_s

    def set_hold(self, pos_ned_m: Vec3) -> None:
        self.hold_pos = pos_ned_m
        self.descent_m_s = None

    def set_descend(self, pos_ned_m: Vec3, speed_m_s: float) -> None:
        self.hold_pos = pos_ned_m
        self.descent_m_s = speed_m_s

    def update(self, pos: Vec3, vel: Vec3, quat: Quat, omega: Vec3) -> tuple[float, float, float, float]:
        p = self.params
        vsp = [max(-MAX_HOLD_SPEED_M_S, min(MAX_HOLD_SPEED_M_S, self.k_pos * (h - x)))
               for h, x in zip(self.hold_pos, pos, strict=True)]
        if self.descent_m_s is not None:
            vsp[2] = self.descent_m_s
        lim, ki_dt, acc = self.int_max_m_s2, self.k_int * self.dt_s, []
        for i in range(3):
            e = vsp[i] - vel[i]
            self._int[i] = max(-lim, min(lim, self._int[i] + ki_dt * e))
            acc.append(self.k_vel * e + self._int[i])
        ax, ay, az = acc
        # f_T b3 = m (g e3 - a): desired body z axis (down) and collective thrust, with a tilt limit.
        tx, ty, tz = -p.mass_kg * ax, -p.mass_kg * ay, p.mass_kg * (p.g_m_s2 - az)
        tz = max(tz, 0.3 * p.mass_kg * p.g_m_s2)
        horiz = math.hypot(tx, ty)
        if horiz > tz * math.tan(MAX_TILT_RAD):
            s = tz * math.tan(MAX_TILT_RAD) / horiz
            tx, ty = tx * s, ty * s
        norm = math.sqrt(tx * tx + ty * ty + tz * tz)
        bdx, bdy, bdz = tx / norm, ty / norm, tz / norm
        r = rotmat(quat)
        b3x, b3y, b3z = r[2], r[5], r[8]
        thrust = norm * max(0.0, bdx * b3x + bdy * b3y + bdz * b3z)
        # Rotation axis b3 x b3d in NED, into body: R^T (b3 x b3d).
        cx, cy, cz = b3y * bdz - b3z * bdy, b3z * bdx - b3x * bdz, b3x * bdy - b3y * bdx
        ex = r[0] * cx + r[3] * cy + r[6] * cz
        ey = r[1] * cx + r[4] * cy + r[7] * cz
        tau = (
            p.jx_kg_m2 * (self.k_att * ex - self.k_rate * omega[0]),
            p.jy_kg_m2 * (self.k_att * ey - self.k_rate * omega[1]),
            p.jz_kg_m2 * (-self.k_rate * omega[2]),
        )
        return self.allocator.update(thrust, tau)  # eqs (3)-(5)
