"""The PID and SE(3) baselines (rctfc/control/pid.py, se3.py) for N vehicles, over (N,) arrays.

Each is built from its scalar twin (which validates the options) and reads every gain and limit from
it; the stages mirror the scalar ones expression by expression, branches becoming masks. The shared
Mixer is rctfc.batch.rct.mix. Not batched: SE(3) with feedforward=True (raises InputError).
"""

from __future__ import annotations

import math

import numpy as np

from rctfc.batch.rct import mix
from rctfc.control.pid import PIDController
from rctfc.control.se3 import SE3Controller
from rctfc.errors import InputError
from rctfc.types import RefSample

Arr = np.ndarray


def _clip(x: Arr, lo: float, hi: float) -> Arr:
    return np.minimum(np.maximum(x, lo), hi)


def from_rotmat(r: tuple) -> tuple:
    """rctfc.quat.from_rotmat (Shepperd's method, w >= 0) over arrays; branches as masks."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    tr = r00 + r11 + r22
    b1 = tr > 0.0
    b2 = ~b1 & (r00 >= r11) & (r00 >= r22)
    b3 = ~b1 & ~b2 & (r11 >= r22)
    b4 = ~b1 & ~b2 & ~b3
    with np.errstate(invalid="ignore", divide="ignore"):
        s = 2.0 * np.sqrt(1.0 + tr)
        q = [0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s]
        if not np.all(b1):
            q = [a.copy() for a in q]
            branches = (
                (b2, 1.0 + r00 - r11 - r22, lambda s: ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)),
                (b3, 1.0 + r11 - r00 - r22, lambda s: ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)),
                (b4, 1.0 + r22 - r00 - r11, lambda s: ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)),
            )
            for sel, diag, build in branches:
                if np.any(sel):
                    for a, v in zip(q, build(2.0 * np.sqrt(diag)), strict=True):
                        a[sel] = v[sel]
    neg = q[0] < 0.0
    if np.any(neg):
        q = [np.where(neg, -a, a) for a in q]
    return tuple(q)


# ------------------------------------------------------------------------------------------- PID
class BatchPID:
    """rctfc.control.pid.PIDController over arrays: update(...) -> (commands, saturated, q_sp)."""

    name = "pid"

    def __init__(self, scalar: PIDController, n: int) -> None:
        self.scalar, self.n = scalar, n
        p, a, r, al = scalar.position, scalar.attitude, scalar.rate, scalar.allocator
        self.p = p
        self.att = a
        self.rate = r
        self.k_thrust, self.k_rp, self.k_yaw = al._k_thrust, al._k_rp, al._k_yaw
        mx = al.mixer
        self.mixer = (mx._w2_min, mx._w2_max, mx._inv_w2_max, mx._prioritized)
        self.reset()

    def reset(self) -> None:
        z = np.zeros(self.n)
        self.vel_int = [z, z, z]
        self.prev_ev: list | None = None
        self.dev = [z, z, z]
        self.rate_int = [z, z, z]
        self.prev_w: tuple | None = None
        self.dw = [z, z, z]
        self.saturated = np.zeros(self.n, dtype=bool)

    def _position(self, pos: tuple, vel: tuple, ref: RefSample) -> tuple:
        p = self.p
        dt, g, m = p.dt_s, p.g_m_s2, p.mass_kg
        kp, kv, ki, kd = p.pos_kp, p.vel_kp, p.vel_ki, p.vel_kd
        rp, rv, ra = ref.pos, ref.vel, ref.acc
        vm = p.vel_max
        vs = [_clip(rv[i] + kp[i] * (rp[i] - pos[i]), -vm[i], vm[i]) for i in range(3)]
        ev = [vs[i] - vel[i] for i in range(3)]
        if self.prev_ev is not None:
            a, d, pe = p._alpha, self.dev, self.prev_ev
            self.dev = [d[i] + a * ((ev[i] - pe[i]) / dt - d[i]) for i in range(3)]
        self.prev_ev = ev
        dv, vi = self.dev, self.vel_int
        ax = ra[0] + kv[0] * ev[0] + vi[0] + kd[0] * dv[0]
        ay = ra[1] + kv[1] * ev[1] + vi[1] + kd[1] * dv[1]
        az = ra[2] + kv[2] * ev[2] + vi[2] + kd[2] * dv[2]
        h = np.hypot(ax, ay)
        h_max = g * p.tan_tilt_max
        over = h > h_max
        with np.errstate(invalid="ignore", divide="ignore"):
            hx = np.where(over, ax * h_max / h, ax)
            hy = np.where(over, ay * h_max / h, ay)
            n = np.sqrt(hx * hx + hy * hy + g * g)
            vert = m * (g - az)
            f_min, f_max = p.thrust_min_n, p.thrust_max_n
            floor = f_min * g / n
            vert = np.where(vert < floor, floor, vert)
            top = vert >= f_max
            tilt = ~top & (vert * n > f_max * g)
            if np.any(tilt):
                k = np.sqrt(f_max * f_max - vert * vert) / vert * g / np.hypot(hx, hy)
                hx = np.where(tilt, hx * k, hx)
                hy = np.where(tilt, hy * k, hy)
                n = np.where(tilt, np.sqrt(hx * hx + hy * hy + g * g), n)
            if np.any(top):
                vert = np.where(top, f_max, vert)
                hx = np.where(top, 0.0, hx)
                hy = np.where(top, 0.0, hy)
                n = np.where(top, g, n)
        f = vert * n / g
        thrust = (f * hx / n, f * hy / n, -f * g / n)
        lim_a = (hx, hy, g - vert / m)
        want = (ax, ay, az)
        im = p.vel_int_max
        new = []
        for i in range(3):
            e = ev[i] - (want[i] - lim_a[i]) / kv[i] if kv[i] > 0.0 else ev[i]
            new.append(_clip(vi[i] + ki[i] * e * dt, -im[i], im[i]))
        self.vel_int = new
        return thrust

    @staticmethod
    def _attitude_from_thrust(t: tuple, yaw: float) -> tuple:
        n = np.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
        small = n < 1e-9
        with np.errstate(invalid="ignore", divide="ignore"):
            z = [np.where(small, 0.0, -t[0] / n), np.where(small, 0.0, -t[1] / n),
                 np.where(small, 1.0, -t[2] / n)]
        yc = (-math.sin(yaw), math.cos(yaw), 0.0)
        x = [yc[1] * z[2] - yc[2] * z[1], yc[2] * z[0] - yc[0] * z[2], yc[0] * z[1] - yc[1] * z[0]]
        nx = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
        side = nx < 1e-6
        with np.errstate(invalid="ignore", divide="ignore"):
            x = [np.where(side, yc[1], x[0] / nx), np.where(side, -yc[0], x[1] / nx), np.where(side, 0.0, x[2] / nx)]
        y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]]
        return from_rotmat((x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]))

    def _attitude(self, q: tuple, q_sp: tuple, yaw_rate_ff: float) -> list:
        w, x, y, z = q
        bw, bx, by, bz = q_sp
        # qmul(qconj(q), q_sp)
        e0 = w * bw - (-x) * bx - (-y) * by - (-z) * bz
        e1 = w * bx + (-x) * bw + (-y) * bz - (-z) * by
        e2 = w * by - (-x) * bz + (-y) * bw + (-z) * bx
        e3 = w * bz + (-x) * by - (-y) * bx + (-z) * bw
        s = np.where(e0 >= 0.0, 2.0, -2.0)
        a = self.att
        kp, lim, am = a.att_kp, a.rate_max, a.acc_max
        ff = (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))
        return [_clip(_shaped_p(s * e, kp[i], am[i]) + ff[i] * yaw_rate_ff, -lim[i], lim[i])
                for i, e in enumerate((e1, e2, e3))]

    def _rate(self, omega: tuple, rate_sp: list, saturated: Arr) -> tuple:
        r = self.rate
        dt = r.dt_s
        kp, ki, kd, jj = r.rate_kp, r.rate_ki, r.rate_kd, r.inertia
        e = [rate_sp[i] - omega[i] for i in range(3)]
        pw = self.prev_w
        if pw is not None:
            a, d = r._alpha, self.dw
            self.dw = [d[i] + a * ((omega[i] - pw[i]) / dt - d[i]) for i in range(3)]
        self.prev_w = omega
        dw, ri = self.dw, self.rate_int
        acc = [kp[i] * e[i] + ri[i] - kd[i] * dw[i] for i in range(3)]
        tx, ty, tz = jj[0] * acc[0], jj[1] * acc[1], jj[2] * acc[2]
        if r.gyro_compensation:
            wx, wy, wz = omega
            hx, hy, hz = jj[0] * wx, jj[1] * wy, jj[2] * wz
            tx = tx + (wy * hz - wz * hy)
            ty = ty + (wz * hx - wx * hz)
            tz = tz + (wx * hy - wy * hx)
        lim = r.rate_int_max
        new = []
        for i in range(3):
            step = ki[i] * e[i] * dt
            step = np.where(saturated & (step * acc[i] > 0.0), 0.0, step)
            new.append(_clip(ri[i] + step, -lim[i], lim[i]))
        self.rate_int = new
        return tx, ty, tz

    def update(self, pos: tuple, vel: tuple, q: tuple, omega: tuple, ref: RefSample) -> tuple:
        t = self._position(pos, vel, ref)
        f_t = np.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
        q_sp = self._attitude_from_thrust(t, ref.yaw)
        rate_sp = self._attitude(q, q_sp, ref.yaw_rate)
        tau = self._rate(omega, rate_sp, self.saturated)
        k = self.k_rp
        c, sat, _ = mix(f_t * self.k_thrust, tau[0] * k, tau[1] * k, tau[2] * self.k_yaw, *self.mixer)
        self.saturated = sat
        return c, sat, q_sp


def _shaped_p(error: Arr, kp: float, acc_max: float) -> Arr:
    """rctfc.control.pid.shaped_p over arrays."""
    if acc_max <= 0.0 or kp <= 0.0:
        return kp * error
    d = acc_max / (kp * kp)
    a = np.abs(error)
    with np.errstate(invalid="ignore"):
        r = np.sqrt(2.0 * acc_max * (a - 0.5 * d))
    return np.where(a <= d, kp * error, np.where(error > 0.0, r, -r))


# ------------------------------------------------------------------------------------------ SE(3)
class BatchSE3:
    """rctfc.control.se3.SE3Controller over arrays (feedforward off): update(...) -> (c, saturated, q_d)."""

    name = "se3"

    def __init__(self, scalar: SE3Controller, n: int) -> None:
        if scalar.attitude.feedforward:
            raise InputError("se3: option feedforward=True has no batched form (allowed: false)")
        self.scalar, self.n = scalar, n
        self.p, self.a = scalar.position, scalar.attitude
        al = scalar.allocator
        self.k_thrust, self.k_rp, self.k_yaw = al._k_thrust, al._k_rp, al._k_yaw
        mx = al.mixer
        self.mixer = (mx._w2_min, mx._w2_max, mx._inv_w2_max, mx._prioritized)
        self.reset()

    def reset(self) -> None:
        z = np.zeros(self.n)
        self.int_n = [z, z, z]
        self.b2d = [z, np.ones(self.n), z]

    def _position(self, pos: tuple, vel: tuple, r: tuple, ref: RefSample) -> tuple:
        p = self.p
        m, g = p.mass_kg, p.g_m_s2
        kx, kv, ki = p.k_x, p.k_v, p.k_i
        rp, rv, ra = ref.pos, ref.vel, ref.acc
        ex = [pos[i] - rp[i] for i in range(3)]
        ev = [vel[i] - rv[i] for i in range(3)]
        it = self.int_n
        ax = -kx[0] * ex[0] - kv[0] * ev[0] + m * ra[0] - it[0]
        ay = -kx[1] * ex[1] - kv[1] * ev[1] + m * ra[1] - it[1]
        az = -kx[2] * ex[2] - kv[2] * ev[2] - m * g + m * ra[2] - it[2]
        if ki[0] or ki[1] or ki[2]:
            dt, lim = p.dt_s, p.int_max_n
            self.int_n = [_clip(it[i] + ki[i] * ex[i] * dt, -lim, lim) for i in range(3)]
        t = p.tan_tilt_max
        if t is not None:
            h, h_max = np.hypot(ax, ay), np.maximum(-az, 0.0) * t
            over = h > h_max
            if np.any(over):
                with np.errstate(invalid="ignore", divide="ignore"):
                    s = h_max / h
                ax, ay = np.where(over, ax * s, ax), np.where(over, ay * s, ay)
        f = np.maximum(-(ax * r[2] + ay * r[5] + az * r[8]), 0.0)
        n = np.sqrt(ax * ax + ay * ay + az * az)
        small = n < 1e-9
        with np.errstate(invalid="ignore", divide="ignore"):
            b3 = [np.where(small, 0.0, -ax / n), np.where(small, 0.0, -ay / n), np.where(small, 1.0, -az / n)]
        b1x, b1y = math.cos(ref.yaw), math.sin(ref.yaw)
        c = (-b3[2] * b1y, b3[2] * b1x, b3[0] * b1y - b3[1] * b1x)
        nc = np.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
        ok = nc > 1e-6
        with np.errstate(invalid="ignore", divide="ignore"):
            b2 = [np.where(ok, c[i] / nc, self.b2d[i]) for i in range(3)]
        self.b2d = b2
        b1 = (b2[1] * b3[2] - b2[2] * b3[1], b2[2] * b3[0] - b2[0] * b3[2], b2[0] * b3[1] - b2[1] * b3[0])
        return f, (b1[0], b2[0], b3[0], b1[1], b2[1], b3[1], b1[2], b2[2], b3[2])

    def _attitude(self, r: tuple, omega: tuple, rd: tuple) -> tuple:
        def m(i: int, j: int) -> Arr:
            return rd[i] * r[j] + rd[3 + i] * r[3 + j] + rd[6 + i] * r[6 + j]

        er = (0.5 * (m(2, 1) - m(1, 2)), 0.5 * (m(0, 2) - m(2, 0)), 0.5 * (m(1, 0) - m(0, 1)))
        a = self.a
        kr, kw, j = a.k_R, a.k_W, a.inertia
        wx, wy, wz = omega
        mx = -kr[0] * er[0] - kw[0] * wx + 0.0
        my = -kr[1] * er[1] - kw[1] * wy + 0.0
        mz = -kr[2] * er[2] - kw[2] * wz + 0.0
        if a.gyro_compensation:
            hx, hy, hz = j[0] * wx, j[1] * wy, j[2] * wz
            mx = mx + (wy * hz - wz * hy)
            my = my + (wz * hx - wx * hz)
            mz = mz + (wx * hy - wy * hx)
        return mx, my, mz

    def update(self, pos: tuple, vel: tuple, q: tuple, omega: tuple, ref: RefSample) -> tuple:
        w, x, y, z = q
        r = (  # rctfc.quat.rotmat
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        )
        f, rd = self._position(pos, vel, r, ref)
        tau = self._attitude(r, omega, rd)
        k = self.k_rp
        c, sat, _ = mix(f * self.k_thrust, tau[0] * k, tau[1] * k, tau[2] * self.k_yaw, *self.mixer)
        return c, sat, from_rotmat(rd)
