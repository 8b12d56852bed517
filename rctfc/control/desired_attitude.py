"""Desired attitude q^r from the virtual inputs u_p1, u_p2 (section 3.3-3.4), and the desired body rate.

u_p1 = q1 q3 + q0 q2 and u_p2 = q2 q3 - q0 q1 are half the x, y components of the desired thrust axis
b3 = R^r e3 (body z, pointing down when level). Zero yaw, q1 q2 + q0 q3 = 0, means R^r[1,0] = 0, i.e.
R^r = Ry(theta) Rx(phi) (docs/DESIGN.md#d5-desired-attitude). With b3 = (sin th cos ph, -sin ph, cos th cos ph):
    q^r = (C_th C_ph, C_th S_ph, S_th C_ph, -S_th S_ph),  C, S = cos, sin of the half angles.
A tilt limit (not in the paper) scales the horizontal part of b3 to at most sin(tilt_max).
"""

from __future__ import annotations

import math

from rctfc.quat import Quat, Vec3, qconj_mul

ZERO3: Vec3 = (0.0, 0.0, 0.0)


def zero_yaw_quat(bx: float, by: float) -> Quat:
    """q^r with thrust axis b3 = (bx, by, +sqrt(1 - bx^2 - by^2)) and zero yaw; needs bx^2 + by^2 < 1."""
    bz = math.sqrt(max(0.0, 1.0 - bx * bx - by * by))
    c_ph = math.sqrt(bx * bx + bz * bz)  # cos(phi) > 0
    s_ph = -by
    c_th, s_th = bz / c_ph, bx / c_ph
    ch_ph = math.sqrt(0.5 * (1.0 + c_ph))
    sh_ph = s_ph / (2.0 * ch_ph)
    ch_th = math.sqrt(0.5 * (1.0 + c_th))
    sh_th = s_th / (2.0 * ch_th)
    return (ch_th * ch_ph, ch_th * sh_ph, sh_th * ch_ph, -sh_th * sh_ph)


class DesiredAttitude:
    """u_p1, u_p2 -> q^r (zero yaw), with a tilt limit. After update(): up1, up2 (as limited), limited."""

    def __init__(self, tilt_max_rad: float = math.radians(35.0)) -> None:
        self.set_tilt_limit(tilt_max_rad)
        self.reset()

    def set_tilt_limit(self, tilt_max_rad: float) -> None:
        if not 0.0 < tilt_max_rad < 0.5 * math.pi:
            raise ValueError(f"tilt limit must be in (0, pi/2) rad, got {tilt_max_rad!r}")
        self._h_max = math.sin(tilt_max_rad)

    def reset(self) -> None:
        self.q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.up1 = self.up2 = 0.0
        self.limited = False

    def update(self, up1: float, up2: float) -> Quat:
        bx, by = 2.0 * up1, 2.0 * up2
        h2 = bx * bx + by * by
        hm = self._h_max
        limited = h2 > hm * hm
        if limited:
            k = hm / math.sqrt(h2)
            bx *= k
            by *= k
        self.up1, self.up2, self.limited = 0.5 * bx, 0.5 * by, limited
        self.q = zero_yaw_quat(bx, by)
        return self.q


def feedforward_rate(acc: Vec3, jerk: Vec3, snap: Vec3, g: float) -> tuple[Vec3, Vec3]:
    """Body rate w^r and its derivative (rad/s, rad/s^2) of R^r = Ry Rx along a reference, assuming
    perfect tracking: b3 is parallel to n = g e3 - acc (NED), n' = -jerk, n'' = -snap."""
    nx, ny, nz = -acc[0], -acc[1], g - acc[2]
    dnx, dny, dnz = -jerk[0], -jerk[1], -jerk[2]
    ddx, ddy, ddz = -snap[0], -snap[1], -snap[2]
    r = math.sqrt(nx * nx + ny * ny + nz * nz)
    bx, by, bz = nx / r, ny / r, nz / r
    rd = bx * dnx + by * dny + bz * dnz  # |n|'
    dbx, dby, dbz = (dnx - bx * rd) / r, (dny - by * rd) / r, (dnz - bz * rd) / r
    rdd = dbx * dnx + dby * dny + dbz * dnz + bx * ddx + by * ddy + bz * ddz  # |n|''
    ebx = (ddx - 2.0 * dbx * rd - bx * rdd) / r
    eby = (ddy - 2.0 * dby * rd - by * rdd) / r
    ebz = (ddz - 2.0 * dbz * rd - bz * rdd) / r
    # phi = -asin(by), theta = atan2(bx, bz); w = (phi', theta' cos phi, -theta' sin phi)
    s_ph = -by
    c2 = bx * bx + bz * bz
    c_ph = math.sqrt(c2)
    dph = -dby / c_ph
    ddph = (dph * dph * s_ph - eby) / c_ph
    num = bz * dbx - bx * dbz
    dth = num / c2
    ddth = ((bz * ebx - bx * ebz) * c2 - num * 2.0 * (bx * dbx + bz * dbz)) / (c2 * c2)
    w = (dph, dth * c_ph, -dth * s_ph)
    wd = (ddph, ddth * c_ph - dth * s_ph * dph, -ddth * s_ph - dth * c_ph * dph)
    return w, wd


class DesiredRate:
    """w_b^r and w_b^r' (docs/DESIGN.md#d6-desired-body-rate): 'zero', 'filtered' (first-order filtered
    differences of q^r and of the rate, time constant tau_s, exact discretisation) or 'feedforward'
    (feedforward_rate)."""

    def __init__(self, mode: str, rate_hz: float, tau_s: float = 0.02, g: float = 9.81) -> None:
        if mode not in ("zero", "filtered", "feedforward"):
            raise ValueError(f"desired-rate mode {mode!r} unknown (allowed: zero, filtered, feedforward)")
        self.mode = mode
        self._dt = 1.0 / rate_hz
        self._alpha = math.exp(-self._dt / tau_s)
        self._g = g
        self.reset()

    def reset(self) -> None:
        self._q_prev: Quat | None = None
        self.w: Vec3 = ZERO3
        self.w_dot: Vec3 = ZERO3

    def update(self, q_r: Quat, acc: Vec3, jerk: Vec3, snap: Vec3) -> tuple[Vec3, Vec3]:
        if self.mode == "zero":
            return ZERO3, ZERO3
        if self.mode == "feedforward":
            self.w, self.w_dot = feedforward_rate(acc, jerk, snap, self._g)
            return self.w, self.w_dot
        qp = self._q_prev
        self._q_prev = q_r
        if qp is None:
            return self.w, self.w_dot
        # body rate of q^r over the last period: 2 vec(qp^-1 (x) q_r) / T (shortest way)
        dw, dx, dy, dz = qconj_mul(qp, q_r)
        k = (2.0 if dw >= 0.0 else -2.0) / self._dt
        a = self._alpha
        b = 1.0 - a
        w0 = self.w
        w = (a * w0[0] + b * k * dx, a * w0[1] + b * k * dy, a * w0[2] + b * k * dz)
        kd = b / self._dt
        wd0 = self.w_dot
        self.w_dot = (
            a * wd0[0] + kd * (w[0] - w0[0]), a * wd0[1] + kd * (w[1] - w0[1]), a * wd0[2] + kd * (w[2] - w0[2])
        )
        self.w = w
        return self.w, self.w_dot
