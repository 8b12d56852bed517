"""The paper's 6DOF model (eqs 1-5) for N vehicles at once: numpy arrays of shape (N,), one RK4 step.

The scalar `sim.plant.Plant` is the readable reference; this is the same arithmetic, expression by
expression, over arrays (tests/test_batch_equivalence.py pins the two together to 1e-9 m over 10 s,
saturation and crashes included). Frames, units and conventions as there: NED, body FRD, SI, quaternion
[w, x, y, z] body -> NED, "+" rotor layout of eq (3). Per vehicle: every VehicleParams field, motor lag,
the disturbance (BatchDisturbance). Shared by the batch: ground plane, crash tilt, initial state.

Crash policy as the scalar plant: a crashed vehicle's rotors are cut and it keeps integrating;
`crash_code` keeps the first reason (CRASH_REASONS), `crash_t_s` its time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rctfc.batch.disturbance import BatchDisturbance
from sim.plant import GroundConfig, InitialState

CRASH_NONE, CRASH_TILT, CRASH_GROUND = 0, 1, 2
CRASH_REASONS = {CRASH_NONE: "", CRASH_TILT: "tilt", CRASH_GROUND: "ground impact"}
DEFAULT_GROUND, DEFAULT_INITIAL = GroundConfig(), InitialState()
PARAM_FIELDS = (
    "mass_kg", "jx_kg_m2", "jy_kg_m2", "jz_kg_m2", "arm_length_m", "k_fm_m", "k_fw_n_s2",
    "w_min_rad_s", "w_max_rad_s", "g_m_s2",
)


@dataclass
class BatchParams:
    """True vehicle parameters, one (N,) float64 array per VehicleParams field (SI)."""

    mass_kg: np.ndarray
    jx_kg_m2: np.ndarray
    jy_kg_m2: np.ndarray
    jz_kg_m2: np.ndarray
    arm_length_m: np.ndarray
    k_fm_m: np.ndarray
    k_fw_n_s2: np.ndarray
    w_min_rad_s: np.ndarray
    w_max_rad_s: np.ndarray
    g_m_s2: np.ndarray

    @classmethod
    def from_vehicles(cls, vehicles: list) -> BatchParams:
        """From a list of VehicleParams."""
        return cls(**{f: np.array([float(getattr(v, f)) for v in vehicles]) for f in PARAM_FIELDS})

    def __len__(self) -> int:
        return len(self.mass_kg)

    def check(self) -> None:
        for f in PARAM_FIELDS[:7]:
            if not np.all(getattr(self, f) > 0.0):
                raise ValueError(f"{f} must be > 0 for every vehicle")
        if not np.all((self.w_min_rad_s >= 0.0) & (self.w_min_rad_s <= self.w_max_rad_s)):
            raise ValueError("rotor limits must satisfy 0 <= w_min_rad_s <= w_max_rad_s")


class BatchPlant:
    """N quadrotors. State arrays (N,): px, py, pz (m, NED), vx, vy, vz (m/s), qw, qx, qy, qz,
    wx, wy, wz (rad/s, FRD), rotor_w (4, N) rad/s; on_ground, armed (bool); crash_code, crash_t_s."""

    def __init__(
        self,
        params: BatchParams,
        *,
        motor_tau_s: np.ndarray | float = 0.0,
        motor_slew_rad_s2: np.ndarray | float = 0.0,
        disturbance: BatchDisturbance | None = None,
        ground: GroundConfig = DEFAULT_GROUND,
        initial: InitialState = DEFAULT_INITIAL,
        crash_tilt_rad: float | None = math.pi / 2,
        hover_start: bool = False,
    ) -> None:
        params.check()
        n = len(params)
        self.n = n
        self.params = params
        tau = np.broadcast_to(np.asarray(motor_tau_s, dtype=float), (n,)).copy()
        if not np.all(tau >= 0.0):
            raise ValueError("motor_tau_s must be >= 0")
        slew = np.broadcast_to(np.asarray(motor_slew_rad_s2, dtype=float), (n,)).copy()
        if not np.all(slew >= 0.0):
            raise ValueError("motor_slew_rad_s2 must be >= 0")
        self.motor_tau_s, self.motor_slew_rad_s2 = tau, slew
        self._slew = slew > 0.0
        self._any_slew = bool(np.any(self._slew))
        self._ideal = (tau <= 0.0) & ~self._slew
        self._any_lag = not bool(np.all(self._ideal))
        self.disturbance = disturbance
        self.ground = ground
        self.crash_tilt_rad = crash_tilt_rad
        self._cos_crash_tilt = math.cos(crash_tilt_rad) if crash_tilt_rad is not None else -2.0
        p = params
        jx, jy, jz = p.jx_kg_m2, p.jy_kg_m2, p.jz_kg_m2
        self._c = ((jy - jz) / jx, (jz - jx) / jy, (jx - jy) / jz)
        self._inv_j = (1.0 / jx, 1.0 / jy, 1.0 / jz)
        self._w2max = p.w_max_rad_s * p.w_max_rad_s
        self._w2min = p.w_min_rad_s * p.w_min_rad_s
        self._inv_m = 1.0 / p.mass_kg
        self._lag_dt = -1.0
        self.hover_start = hover_start
        self.reset(initial)

    # ----------------------------------------------------------------------------------------- state
    def reset(self, initial: InitialState | None = None) -> None:
        if initial is not None:
            self.initial = initial
        init, n = self.initial, self.n
        full = np.full
        self.t_s = 0.0
        self.px, self.py, self.pz = (full(n, float(a)) for a in init.pos_m)
        self.vx, self.vy, self.vz = (full(n, float(a)) for a in init.vel_m_s)
        q = tuple(float(a) for a in init.quat)
        qn = math.sqrt(sum(a * a for a in q))
        self.qw, self.qx, self.qy, self.qz = (full(n, a / qn) for a in q)
        self.wx, self.wy, self.wz = (full(n, float(a)) for a in init.omega_rad_s)
        self.rotor_w = np.zeros((4, n))
        self.cmd_w = np.zeros((4, n))
        self.armed = np.zeros(n, dtype=bool)
        self.cmd_saturated = np.zeros(n, dtype=bool)
        self.crash_code = np.zeros(n, dtype=np.int8)
        self.crash_t_s = np.full(n, math.nan)
        self.on_ground = np.zeros(n, dtype=bool)
        g = self.ground
        if g.enabled:
            dz = float(init.pos_m[2]) - g.z_m
            if dz > 1e-9:
                raise ValueError(f"initial position z = {init.pos_m[2]} m is below the ground at z = {g.z_m} m")
            if dz > -1e-9:
                self._settle(np.ones(n, dtype=bool))
        if self.hover_start and not np.any(self.on_ground):
            # air start (sim.plant air_start_hover): rotors at the true hover speed until the first command
            p = self.params
            w = np.minimum(np.maximum(np.sqrt(p.mass_kg * p.g_m_s2 / (4.0 * p.k_fw_n_s2)), p.w_min_rad_s),
                           p.w_max_rad_s)
            self.rotor_w[:] = w
            self.cmd_w[:] = w

    @property
    def crashed(self) -> np.ndarray:
        return self.crash_code != CRASH_NONE

    # -------------------------------------------------------------------------------------- commands
    def command_rotors(self, c: np.ndarray) -> None:
        """Rotor commands c (4, N) in [0, 1]: w_i^2 = c_i w_max^2 clipped into [w_min^2, w_max^2]."""
        w2max, w2min = self._w2max, self._w2min
        w2 = c * w2max
        hi = w2 > w2max
        lo = w2 < w2min
        np.copyto(w2, np.broadcast_to(w2max, w2.shape), where=hi)
        np.copyto(w2, np.broadcast_to(w2min, w2.shape), where=lo)
        self.cmd_saturated = np.any(hi | lo, axis=0)
        self.armed[:] = True
        self.cmd_w = np.sqrt(w2)
        ideal = self._ideal
        if np.all(ideal):
            w = self.cmd_w.copy()
            crashed = self.crashed
            if np.any(crashed):
                w[:, crashed] = 0.0
            self.rotor_w = w
        elif np.any(ideal):
            sel = ideal & ~self.crashed
            self.rotor_w[:, sel] = self.cmd_w[:, sel]
            self.rotor_w[:, ideal & self.crashed] = 0.0

    # --------------------------------------------------------------------------------------- physics
    def _rotor_speeds(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        wc = self.cmd_w
        crashed = self.crashed
        if np.any(crashed):
            wc = wc.copy()
            wc[:, crashed] = 0.0
        if not self._any_lag:
            return wc, wc, wc
        if dt != self._lag_dt:  # exp per vehicle with math.exp, as the scalar plant
            eh = np.array([math.exp(-0.5 * dt / t) if t > 0.0 else 0.0 for t in self.motor_tau_s])
            self._eh, self._e1, self._lag_dt = eh, eh * eh, dt
        w0 = self.rotor_w
        wh = wc + (w0 - wc) * self._eh
        w1 = wc + (w0 - wc) * self._e1
        if self._any_slew:
            sl, tau = self._slew, self.motor_tau_s
            wh = np.where(sl, _lag_slew(w0, wc, 0.5 * dt, tau, self.motor_slew_rad_s2), wh)
            w1 = np.where(sl, _lag_slew(w0, wc, dt, tau, self.motor_slew_rad_s2), w1)
        ideal = self._ideal
        if np.any(ideal):
            w0 = np.where(ideal, wc, w0)
            wh = np.where(ideal, wc, wh)
            w1 = np.where(ideal, wc, w1)
        return w0, wh, w1

    @property
    def accel_ned(self) -> tuple[np.ndarray, ...]:
        """Acceleration of the mass centre now (m/s^2, NED), zero while resting on the ground (sim.plant)."""
        w = self.rotor_w
        p = self.params
        k = p.k_fw_n_s2
        thrust = k * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3])
        ex, ey, ez = self._ext(self.t_s)
        qw, qx, qy, qz = self.qw, self.qx, self.qy, self.qz
        a = thrust / p.mass_kg
        acc = (-a * 2.0 * (qx * qz + qw * qy) + ex, -a * 2.0 * (qy * qz - qw * qx) + ey,
               -a * (1.0 - 2.0 * (qx * qx + qy * qy)) + ez)
        if np.any(self.on_ground):
            acc = tuple(np.where(self.on_ground, 0.0, x) for x in acc)
        return acc

    def _rotor_forces(self, w: np.ndarray) -> tuple[np.ndarray, ...]:
        """(f_T / m, tau_x, tau_y, tau_z) for rotor speeds w (4, N); tau from eq (3)."""
        p = self.params
        k = p.k_fw_n_s2
        f1, f2, f3, f4 = k * w[0] * w[0], k * w[1] * w[1], k * w[2] * w[2], k * w[3] * w[3]
        l_rc = p.arm_length_m
        return ((f1 + f2 + f3 + f4) / p.mass_kg, l_rc * (f2 - f4), l_rc * (f1 - f3),
                p.k_fm_m * (f1 - f2 + f3 - f4))

    def _inputs(self, forces: tuple[np.ndarray, ...], t: float) -> tuple[np.ndarray, ...]:
        """(f_T / m, (tau + d_tau) / J) at time t from _rotor_forces."""
        a, tx, ty, tz = forces
        d = self.disturbance
        if d is not None and d.has_torque:
            dx, dy, dz = d.torque(t)
            tx = tx + dx
            ty = ty + dy
            tz = tz + dz
        ij = self._inv_j
        return (a, tx * ij[0], ty * ij[1], tz * ij[2])

    def _ext(self, t: float) -> tuple[np.ndarray, ...]:
        """d_f / m + [0, 0, g] (m/s^2, NED)."""
        p = self.params
        d = self.disturbance
        if d is None or not d.has_force:
            z = np.zeros(self.n)
            return (z, z, p.g_m_s2)
        fx, fy, fz = d.force(t)
        im = self._inv_m
        return (fx * im, fy * im, fz * im + p.g_m_s2)

    def _settle(self, sel: np.ndarray) -> None:
        """Resting on the ground: z at the plane, at rest, level with the yaw kept (as sim.plant)."""
        self.on_ground |= sel
        self.pz[sel] = self.ground.z_m
        for a in (self.vx, self.vy, self.vz, self.wx, self.wy, self.wz):
            a[sel] = 0.0
        w, x, y, z = self.qw[sel], self.qx[sel], self.qy[sel], self.qz[sel]
        yaw = np.array([math.atan2(a, b) for a, b in zip(
            (2.0 * (w * z + x * y)).tolist(), (1.0 - 2.0 * (y * y + z * z)).tolist(), strict=True)])
        self.qw[sel] = np.array([math.cos(0.5 * a) for a in yaw.tolist()])
        self.qx[sel] = 0.0
        self.qy[sel] = 0.0
        self.qz[sel] = np.array([math.sin(0.5 * a) for a in yaw.tolist()])

    def step(self, dt_s: float) -> None:
        """Advance dt_s seconds holding the rotor commands (zero-order hold): one RK4 step, eqs (1)-(2)."""
        t0 = self.t_s
        h = dt_s
        w0, wh, w1 = self._rotor_speeds(h)
        f0 = self._rotor_forces(w0)  # ideal rotors: w0, wh and w1 are one array, its forces computed once
        fh = f0 if wh is w0 else self._rotor_forces(wh)
        f1 = f0 if w1 is w0 else self._rotor_forces(w1)
        a0, bx0, by0, bz0 = self._inputs(f0, t0)
        ex0, ey0, ez0 = self._ext(t0)
        stay = None
        if np.any(self.on_ground):
            # held at rest, level; lift off once the net vertical force points up (NED: negative)
            stay = self.on_ground & (ez0 - a0 >= 0.0)
            self.on_ground &= stay
            held = (self.px[stay], self.py[stay], self.pz[stay], self.qw[stay], self.qz[stay])
        ah, bxh, byh, bzh = self._inputs(fh, t0 + 0.5 * h)
        exh, eyh, ezh = self._ext(t0 + 0.5 * h)
        a1, bx1, by1, bz1 = self._inputs(f1, t0 + h)
        ex1, ey1, ez1 = self._ext(t0 + h)
        cx, cy, cz = self._c
        px, py, pz = self.px, self.py, self.pz
        vx, vy, vz = self.vx, self.vy, self.vz
        qw, qx, qy, qz = self.qw, self.qx, self.qy, self.qz
        wx, wy, wz = self.wx, self.wy, self.wz
        hh = 0.5 * h
        n0 = _neg_thrust(a0)
        nh = n0 if ah is a0 else _neg_thrust(ah)
        n1 = n0 if a1 is a0 else (nh if a1 is ah else _neg_thrust(a1))

        k1 = _deriv(vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, n0, ex0, ey0, ez0, bx0, by0, bz0, cx, cy, cz)
        v1x, v1y, v1z = vx + hh * k1[0], vy + hh * k1[1], vz + hh * k1[2]
        k2 = _deriv(
            v1x, v1y, v1z,
            qw + hh * k1[3], qx + hh * k1[4], qy + hh * k1[5], qz + hh * k1[6],
            wx + hh * k1[7], wy + hh * k1[8], wz + hh * k1[9],
            nh, exh, eyh, ezh, bxh, byh, bzh, cx, cy, cz,
        )
        v2x, v2y, v2z = vx + hh * k2[0], vy + hh * k2[1], vz + hh * k2[2]
        k3 = _deriv(
            v2x, v2y, v2z,
            qw + hh * k2[3], qx + hh * k2[4], qy + hh * k2[5], qz + hh * k2[6],
            wx + hh * k2[7], wy + hh * k2[8], wz + hh * k2[9],
            nh, exh, eyh, ezh, bxh, byh, bzh, cx, cy, cz,
        )
        v3x, v3y, v3z = vx + h * k3[0], vy + h * k3[1], vz + h * k3[2]
        k4 = _deriv(
            v3x, v3y, v3z,
            qw + h * k3[3], qx + h * k3[4], qy + h * k3[5], qz + h * k3[6],
            wx + h * k3[7], wy + h * k3[8], wz + h * k3[9],
            n1, ex1, ey1, ez1, bx1, by1, bz1, cx, cy, cz,
        )
        s = h / 6.0
        px = px + s * (vx + 2.0 * v1x + 2.0 * v2x + v3x)
        py = py + s * (vy + 2.0 * v1y + 2.0 * v2y + v3y)
        pz = pz + s * (vz + 2.0 * v1z + 2.0 * v2z + v3z)
        vx = vx + s * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        vy = vy + s * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        vz = vz + s * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        qw = qw + s * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        qx = qx + s * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        qy = qy + s * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
        qz = qz + s * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6])
        wx = wx + s * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7])
        wy = wy + s * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8])
        wz = wz + s * (k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9])
        n = 1.0 / np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)  # keep the quaternion unit
        qw, qx, qy, qz = qw * n, qx * n, qy * n, qz * n
        if stay is not None and np.any(stay):
            hx, hy, hz, hw, hq = held
            px[stay], py[stay], pz[stay], qw[stay], qz[stay] = hx, hy, hz, hw, hq
            for a in (vx, vy, vz, qx, qy, wx, wy, wz):
                a[stay] = 0.0

        self.t_s = t0 + h
        self.px, self.py, self.pz = px, py, pz
        self.vx, self.vy, self.vz = vx, vy, vz
        self.qw, self.qx, self.qy, self.qz = qw, qx, qy, qz
        self.wx, self.wy, self.wz = wx, wy, wz
        self.rotor_w = w1

        alive = self.crash_code == CRASH_NONE
        tipped = alive & (1.0 - 2.0 * (qx * qx + qy * qy) < self._cos_crash_tilt)
        if np.any(tipped):
            self.crash_code[tipped] = CRASH_TILT
            self.crash_t_s[tipped] = self.t_s
        g = self.ground
        if g.enabled:
            touch = pz >= g.z_m
            if stay is not None:
                touch &= ~stay
            if np.any(touch):
                hard = touch & (self.crash_code == CRASH_NONE) & (vz > g.crash_speed_m_s)
                if np.any(hard):
                    self.crash_code[hard] = CRASH_GROUND
                    self.crash_t_s[hard] = self.t_s
                self._settle(touch)


def _lag_slew(w0: np.ndarray, wc: np.ndarray, t: float, tau: np.ndarray, slew: np.ndarray) -> np.ndarray:
    """sim.plant._lag_slew over arrays: w after t s of w' = clip((wc - w) / tau, -slew, slew)."""
    e0 = wc - w0
    ae = np.abs(e0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lin = ae - tau * slew
        lin_pos = lin > 0.0
        t1 = lin / slew
        ramp = lin_pos & (t < t1)
        t_rest = np.where(lin_pos, t - t1, t)
        ae = np.where(lin_pos, tau * slew, ae)
        lag = np.where(tau <= 0.0, wc, wc - np.copysign(ae * np.exp(-t_rest / tau), e0))
        return np.where(ramp, w0 + np.copysign(slew * t, e0), lag)


def _neg_thrust(a_t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(-a_t, -a_t * 2.0): the factors _deriv uses, computed once per thrust (the same values, bit for bit)."""
    na = -a_t
    return na, na * 2.0


def _deriv(vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, nt, ex, ey, ez, bx, by, bz, cx, cy, cz):  # noqa: ANN001, ANN202
    """Right-hand side of eqs (1)-(2) for v, q, w (as sim.plant._deriv, over arrays); nt = _neg_thrust(a_t)."""
    na, na2 = nt
    ax = na2 * (qx * qz + qw * qy) + ex
    ay = na2 * (qy * qz - qw * qx) + ey
    az = na * (1.0 - 2.0 * (qx * qx + qy * qy)) + ez
    dqw = -0.5 * (qx * wx + qy * wy + qz * wz)
    dqx = 0.5 * (qw * wx + qy * wz - qz * wy)
    dqy = 0.5 * (qw * wy + qz * wx - qx * wz)
    dqz = 0.5 * (qw * wz + qx * wy - qy * wx)
    return (ax, ay, az, dqw, dqx, dqy, dqz, cx * wy * wz + bx, cy * wz * wx + by, cz * wx * wy + bz)
