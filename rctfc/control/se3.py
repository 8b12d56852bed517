"""Geometric tracking controller on SE(3) of Lee, Leok and McClamroch (2010), as a baseline.

Their model is ours: inertial e3 points down and the thrust acts along -b3 (m x'' = m g e3 - f R e3),
i.e. NED / FRD, so their equations apply unchanged (our own implementation):

    e_x = x - x_d,  e_v = v - v_d                                     (position, velocity errors)
    A   = -k_x e_x - k_v e_v - m g e3 + m x_d''   [- k_i int(e_x)]     (desired force, N, NED)
    f   = -A . R e3                                                   (collective thrust, N)
    b3d = -A / |A|,  b1d = (cos yaw, sin yaw, 0),  b2d = b3d x b1d / |b3d x b1d|
    R_d = [b2d x b3d, b2d, b3d]
    e_R = 1/2 vee(R_d^T R - R^T R_d),  e_W = W - R^T R_d W_d          (W_d = 0 here)
    M   = -k_R e_R - k_W e_W + W x J W                                (body torque, N m)

Gains (per axis, diagonal; a number applies to all three): k_x (N/m), k_v (N s/m), k_i (N/(m s)),
k_R (N m/rad), k_W (N m s/rad). Only nominal m and J are used. Defaults are tuned for the paper's
vehicle (m = 2 kg, J = diag(1.25, 1.25, 2.5) kg m^2, rotors 100..1100 rad/s) at 1 kHz: its large J
leaves about 1.5 rad/s^2 of roll/pitch authority at hover thrust, so against large errors the attitude
loop is slow and stiff horizontal gains limit-cycle. Hence soft horizontal gains (about 1.4 rad/s),
a stiff vertical k_x (no tilt needed there) and a tilt limit of 0.3 rad on the horizontal part of A
(not in the paper; tilt_max_rad=None removes it). Without k_i (Lee 2010 has none) a wrong nominal
mass leaves a vertical offset (m_true - m_nom) g / k_x,z and a 1 - m_nom/m_true shortfall of the
feed-forward m x_d''. With W_d = 0 (feedforward off, the default) R lags a moving R_d by about
k_W / k_R seconds; feedforward=True differentiates R_d to supply W_d and W_d'.
"""

from __future__ import annotations

import math
from typing import Any

from rctfc.control.baseline_common import (
    Allocator,
    as_float,
    as_vec3,
    check_rate,
    clamp,
    merge_options,
)
from rctfc.errors import InputError
from rctfc.quat import Vec3, from_rotmat, rotmat
from rctfc.types import ControlOutput, RefSample, VehicleState
from rctfc.vehicle import VehicleParams

ZERO3: Vec3 = (0.0, 0.0, 0.0)
Mat3 = tuple[float, float, float, float, float, float, float, float, float]  # row-major

_DEFAULTS: dict[str, Any] = {
    "k_x": (4.0, 4.0, 60.0),
    "k_v": (8.0, 8.0, 22.0),
    "k_i": (0.0, 0.0, 0.0),
    "int_max_n": 10.0,
    "k_R": (60.0, 60.0, 20.0),
    "k_W": (25.0, 25.0, 15.0),
    "tilt_max_rad": 0.3,
    "feedforward": False,
    "ff_tau_s": 0.2,
    "gyro_compensation": True,
    "desaturation": True,
}


def attitude_error(r: Mat3, rd: Mat3) -> Vec3:
    """e_R = 1/2 vee(R_d^T R - R^T R_d) (rad for small angles): the rotation of R away from R_d,
    in the body frame; positive about an axis when R is turned positively from R_d about it."""
    # M = R_d^T R: M_ij = (column i of R_d) . (column j of R)
    def m(i: int, j: int) -> float:
        return rd[i] * r[j] + rd[3 + i] * r[3 + j] + rd[6 + i] * r[6 + j]

    return (0.5 * (m(2, 1) - m(1, 2)), 0.5 * (m(0, 2) - m(2, 0)), 0.5 * (m(1, 0) - m(0, 1)))


class GeometricPositionControl:
    """Desired force A, collective thrust f and desired attitude R_d (Lee et al. 2010, eqs for f, b3d).

    update() returns (f, R_d); f >= 0 N. tilt_max_rad (None = off) bounds the angle of -A from
    straight up by scaling its horizontal part; k_i adds an integral of e_x (clamped to +-int_max_n N).
    """

    def __init__(self, mass_kg: float, g_m_s2: float, dt_s: float) -> None:
        self.mass_kg, self.g_m_s2, self.dt_s = mass_kg, g_m_s2, dt_s
        d = _DEFAULTS
        self.set_gains(d["k_x"], d["k_v"], d["k_i"])
        self.set_limits(d["int_max_n"], d["tilt_max_rad"])
        self.reset()

    def set_gains(self, k_x: Vec3, k_v: Vec3, k_i: Vec3) -> None:
        """k_x N/m, k_v N s/m, k_i N/(m s); per NED axis."""
        self.k_x, self.k_v, self.k_i = k_x, k_v, k_i

    def set_limits(self, int_max_n: float, tilt_max_rad: float | None) -> None:
        """Integral clamp (N) per axis; tilt limit (rad) or None."""
        self.int_max_n = int_max_n
        self.tan_tilt_max = None if tilt_max_rad is None else math.tan(tilt_max_rad)

    def reset(self) -> None:
        self.int_n: Vec3 = ZERO3  # k_i int(e_x), N
        self._b2d: Vec3 = (0.0, 1.0, 0.0)
        self.force_n: Vec3 = (0.0, 0.0, -self.mass_kg * self.g_m_s2)  # A

    def update(self, pos: Vec3, vel: Vec3, r: Mat3, ref: RefSample) -> tuple[float, Mat3]:
        m, g = self.mass_kg, self.g_m_s2
        kx, kv, ki = self.k_x, self.k_v, self.k_i
        rp, rv, ra = ref.pos, ref.vel, ref.acc
        ex = (pos[0] - rp[0], pos[1] - rp[1], pos[2] - rp[2])
        ev = (vel[0] - rv[0], vel[1] - rv[1], vel[2] - rv[2])
        it = self.int_n
        ax = -kx[0] * ex[0] - kv[0] * ev[0] + m * ra[0] - it[0]
        ay = -kx[1] * ex[1] - kv[1] * ev[1] + m * ra[1] - it[1]
        az = -kx[2] * ex[2] - kv[2] * ev[2] - m * g + m * ra[2] - it[2]
        if ki[0] or ki[1] or ki[2]:
            dt, lim = self.dt_s, self.int_max_n
            self.int_n = (
                clamp(it[0] + ki[0] * ex[0] * dt, -lim, lim),
                clamp(it[1] + ki[1] * ex[1] * dt, -lim, lim),
                clamp(it[2] + ki[2] * ex[2] * dt, -lim, lim),
            )
        t = self.tan_tilt_max
        if t is not None:
            h, h_max = math.hypot(ax, ay), max(-az, 0.0) * t
            if h > h_max:
                s = h_max / h
                ax, ay = ax * s, ay * s
        self.force_n = (ax, ay, az)
        # f = -A . R e3 (third column of R)
        f = -(ax * r[2] + ay * r[5] + az * r[8])
        if f < 0.0:
            f = 0.0
        n = math.sqrt(ax * ax + ay * ay + az * az)
        if n < 1e-9:
            b3 = (0.0, 0.0, 1.0)
        else:
            b3 = (-ax / n, -ay / n, -az / n)
        b1x, b1y = math.cos(ref.yaw), math.sin(ref.yaw)
        # b2d = b3d x b1d / |.|, b1d = (b1x, b1y, 0)
        c = (-b3[2] * b1y, b3[2] * b1x, b3[0] * b1y - b3[1] * b1x)
        nc = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
        b2 = (c[0] / nc, c[1] / nc, c[2] / nc) if nc > 1e-6 else self._b2d
        self._b2d = b2
        # b1c = b2d x b3d
        b1 = (b2[1] * b3[2] - b2[2] * b3[1], b2[2] * b3[0] - b2[0] * b3[2], b2[0] * b3[1] - b2[1] * b3[0])
        rd = (b1[0], b2[0], b3[0], b1[1], b2[1], b3[1], b1[2], b2[2], b3[2])
        return f, rd


class GeometricAttitudeControl:
    """M = -k_R e_R - k_W e_W + W x J W - J (W^ R^T R_d W_d - R^T R_d W_d') (Lee et al. 2010), N m, FRD.

    W_d and W_d' (desired body rates of R_d, rad/s and rad/s^2) come from differences of successive
    R_d, each through a first-order low-pass of time constant ff_tau_s; with feedforward off (the
    default) W_d = W_d' = 0 and M = -k_R e_R - k_W W + W x J W.
    """

    def __init__(self, inertia: Vec3, dt_s: float) -> None:
        self.inertia, self.dt_s = inertia, dt_s
        self.set_gains(_DEFAULTS["k_R"], _DEFAULTS["k_W"])
        self.set_feedforward(_DEFAULTS["feedforward"], _DEFAULTS["ff_tau_s"])
        self.gyro_compensation = True
        self.reset()

    def set_gains(self, k_R: Vec3, k_W: Vec3) -> None:  # noqa: N803 (the paper's names)
        """k_R N m/rad, k_W N m s/rad; per body axis."""
        self.k_R, self.k_W = k_R, k_W

    def set_feedforward(self, enabled: bool, tau_s: float) -> None:
        """Desired-rate feed-forward on/off; low-pass time constant tau_s (s) of W_d and W_d'."""
        self.feedforward = enabled
        self._a = math.exp(-self.dt_s / tau_s) if tau_s > 0.0 else 0.0

    def reset(self) -> None:
        self.e_R: Vec3 = ZERO3
        self.w_d: Vec3 = ZERO3  # desired body rate of R_d, rad/s (in the R_d frame)
        self.w_d_dot: Vec3 = ZERO3
        self._rd_prev: Mat3 | None = None

    def _desired_rate(self, rd: Mat3) -> None:
        p = self._rd_prev
        self._rd_prev = rd
        if p is None:
            return
        # W_d ~ vee(R_d,prev^T R_d) / T (skew part)
        e = attitude_error(rd, p)
        a, b, k = self._a, 1.0 - self._a, 1.0 / self.dt_s
        w0 = self.w_d
        w = (a * w0[0] + b * k * e[0], a * w0[1] + b * k * e[1], a * w0[2] + b * k * e[2])
        d0 = self.w_d_dot
        self.w_d_dot = (
            a * d0[0] + b * k * (w[0] - w0[0]),
            a * d0[1] + b * k * (w[1] - w0[1]),
            a * d0[2] + b * k * (w[2] - w0[2]),
        )
        self.w_d = w

    def update(self, r: Mat3, omega: Vec3, rd: Mat3) -> Vec3:
        er = attitude_error(r, rd)
        self.e_R = er
        kr, kw, j = self.k_R, self.k_W, self.inertia
        wx, wy, wz = omega
        if self.feedforward:
            self._desired_rate(rd)
            # R^T R_d maps the R_d frame into the body frame: C_ij = (column i of R) . (column j of R_d)
            def c(i: int, jj: int) -> float:
                return r[i] * rd[jj] + r[3 + i] * rd[3 + jj] + r[6 + i] * rd[6 + jj]

            wd, wdd = self.w_d, self.w_d_dot
            cw = tuple(c(i, 0) * wd[0] + c(i, 1) * wd[1] + c(i, 2) * wd[2] for i in range(3))
            cwd = tuple(c(i, 0) * wdd[0] + c(i, 1) * wdd[1] + c(i, 2) * wdd[2] for i in range(3))
            ex_w, ey_w, ez_w = wx - cw[0], wy - cw[1], wz - cw[2]
            # -J (W x (R^T R_d W_d) - R^T R_d W_d')
            fx = -j[0] * ((wy * cw[2] - wz * cw[1]) - cwd[0])
            fy = -j[1] * ((wz * cw[0] - wx * cw[2]) - cwd[1])
            fz = -j[2] * ((wx * cw[1] - wy * cw[0]) - cwd[2])
        else:
            ex_w, ey_w, ez_w = wx, wy, wz
            fx = fy = fz = 0.0
        mx = -kr[0] * er[0] - kw[0] * ex_w + fx
        my = -kr[1] * er[1] - kw[1] * ey_w + fy
        mz = -kr[2] * er[2] - kw[2] * ez_w + fz
        if self.gyro_compensation:
            hx, hy, hz = j[0] * wx, j[1] * wy, j[2] * wz
            mx += wy * hz - wz * hy
            my += wz * hx - wx * hz
            mz += wx * hy - wy * hx
        return (mx, my, mz)


class SE3Controller:
    """The Lee-Leok-McClamroch geometric controller behind the rctfc.control interface.

    Options (keyword, all optional; gains one number or three per axis, units in the module docstring):
    k_x, k_v, k_i, int_max_n (N), k_R, k_W, tilt_max_rad (None = off, else < pi/2), feedforward (bool,
    W_d and W_d' from differences of R_d), ff_tau_s (s, their low-pass), gyro_compensation (bool, the
    W x J W term, on as in the paper), desaturation (bool, scale torques into the rotor limits before
    mixing, thrust first).
    """

    name = "se3"

    def __init__(self, nominal: VehicleParams, rate_hz: float, **options: Any) -> None:
        owner = "SE3Controller"
        self.nominal = nominal
        self.rate_hz = check_rate(owner, rate_hz)
        dt = 1.0 / self.rate_hz
        o = merge_options(owner, _DEFAULTS, options)
        v3 = {k: as_vec3(owner, k, o[k]) for k in ("k_x", "k_v", "k_i", "k_R", "k_W")}
        tilt = o["tilt_max_rad"]
        if tilt is not None:
            tilt = as_float(owner, "tilt_max_rad", tilt, positive=True)
            if tilt >= 0.5 * math.pi:
                raise InputError(f"{owner}: option tilt_max_rad must be < pi/2 (1.5708), got {tilt!r}")
        inertia = (nominal.jx_kg_m2, nominal.jy_kg_m2, nominal.jz_kg_m2)
        # explicit rate damping: omega[k+1] = (1 - k_W T / J) omega[k] needs k_W T / J well below 1
        worst = max(v3["k_W"][i] / inertia[i] for i in range(3)) * dt
        if worst >= 0.5:
            raise InputError(
                f"{owner}: k_W / J = {worst * self.rate_hz:g} 1/s is too high for {self.rate_hz:g} Hz "
                f"(need (k_W / J) / rate_hz < 0.5)"
            )
        self.position = GeometricPositionControl(nominal.mass_kg, nominal.g_m_s2, dt)
        self.position.set_gains(v3["k_x"], v3["k_v"], v3["k_i"])
        self.position.set_limits(as_float(owner, "int_max_n", o["int_max_n"]), tilt)
        self.attitude = GeometricAttitudeControl(inertia, dt)
        self.attitude.set_gains(v3["k_R"], v3["k_W"])
        self.attitude.set_feedforward(bool(o["feedforward"]), as_float(owner, "ff_tau_s", o["ff_tau_s"]))
        self.attitude.gyro_compensation = bool(o["gyro_compensation"])
        self.allocator = Allocator(nominal, desaturation=bool(o["desaturation"]))

    def reset(self) -> None:
        self.position.reset()
        self.attitude.reset()
        self.allocator.reset()

    def update(self, state: VehicleState, ref: RefSample) -> ControlOutput:
        r = rotmat(state.quat)  # type: ignore[assignment]
        f, rd = self.position.update(state.pos_ned_m, state.vel_ned_m_s, r, ref)
        tau = self.attitude.update(r, state.omega_frd_rad_s, rd)
        cmd = self.allocator.update(f, tau)
        return ControlOutput(cmd, self.allocator.saturated, f, from_rotmat(rd))
