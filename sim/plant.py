"""The paper's 6DOF quadrotor model, eqs (1)-(5), integrated with fixed-step RK4 in plain floats.

Frames: inertial NED (z down, gravity +g along z), body FRD; quaternion [w, x, y, z] maps body -> NED.
Rotor layout "+" (eq 3): 1 front (+x), 2 left (-y), 3 behind (-x), 4 right (+y).

    p' = v
    m v' = R [0, 0, -f_T] + [0, 0, m g] + d_f        (eq 1 with f_B = [0,0,-f_T] + R^T [0,0,m g])
    q' = 0.5 q (x) [0, w]                            (eq 2)
    J w' = -w x J w + tau + d_tau                    (eq 1, tau from eq 3, f_i = k_fw w_i^2 eq 4)

d_f is in NED (N), d_tau in body FRD (N m). J is diagonal (VehicleParams has jx, jy, jz).

Ground: a horizontal plane at z = ground.z_m. While on it the vehicle is held at rest, level (yaw kept),
until the net vertical force points up; then it lifts off. Touching down stops it dead (no sliding or
bouncing), level, yaw kept. Touching down faster than crash_speed_m_s, or a tilt past crash_tilt_rad
at any time, sets `crashed` to a reason. Crash policy: the plant keeps
integrating with the rotors cut (commands ignored, w -> 0 through the motor lag), so a crashed vehicle
falls and comes to rest on the ground if there is one; `crashed` keeps the first reason until reset().
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from rctfc.quat import Quat, Vec3
from rctfc.types import VehicleState
from rctfc.vehicle import VehicleParams

Rotor4 = tuple[float, float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)
ZERO4: Rotor4 = (0.0, 0.0, 0.0, 0.0)


class DisturbanceLike(Protocol):
    """External disturbance: force(t) -> d_f (N, NED), torque(t) -> d_tau (N m, body FRD)."""

    def force(self, t_s: float) -> Vec3: ...

    def torque(self, t_s: float) -> Vec3: ...


@dataclass(frozen=True)
class GroundConfig:
    """Ground plane at z = z_m (NED, so positive is below the origin)."""

    enabled: bool = True
    z_m: float = 0.0
    crash_speed_m_s: float = 2.0  # downward speed at contact above which it counts as a crash


@dataclass(frozen=True)
class InitialState:
    """Initial state: NED position (m) and velocity (m/s), attitude body->NED, body FRD rates (rad/s)."""

    pos_m: Vec3 = ZERO3
    vel_m_s: Vec3 = ZERO3
    quat: Quat = (1.0, 0.0, 0.0, 0.0)
    omega_rad_s: Vec3 = ZERO3


@dataclass(frozen=True)
class PlantSnapshot:
    """A full copy of the plant's state (for tests and for restoring)."""

    t_s: float
    pos: Vec3
    vel: Vec3
    quat: Quat
    omega: Vec3
    rotor_w: Rotor4
    cmd_w: Rotor4
    armed: bool
    on_ground: bool
    crashed: str | None


def _level(q: Quat) -> Quat:
    """Same yaw, zero roll and pitch."""
    w, x, y, z = q
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))


def _check_vec(name: str, v: tuple[float, ...], n: int) -> tuple[float, ...]:
    if len(v) != n or not all(math.isfinite(float(a)) for a in v):
        raise ValueError(f"{name}: expected {n} finite numbers, got {v!r}")
    return tuple(float(a) for a in v)


def _lag_slew(w0: float, wc: float, t: float, tau: float, slew: float) -> float:
    """Rotor speed after t s of w' = clip((wc - w) / tau, -slew, slew) from w0 (exact, piecewise)."""
    e0 = wc - w0
    ae = abs(e0)
    lin = ae - tau * slew  # error left to cover at the slew rate before the lag takes over
    if lin > 0.0:
        t1 = lin / slew
        if t < t1:
            return w0 + math.copysign(slew * t, e0)
        t -= t1
        ae = tau * slew
    if tau <= 0.0:
        return wc
    return wc - math.copysign(ae * math.exp(-t / tau), e0)


def _deriv(
    vx: float, vy: float, vz: float,
    qw: float, qx: float, qy: float, qz: float,
    wx: float, wy: float, wz: float,
    a_t: float, ex: float, ey: float, ez: float,
    bx: float, by: float, bz: float,
    cx: float, cy: float, cz: float,
) -> tuple[float, ...]:
    """Right-hand side of eqs (1)-(2) for v, q, w.

    a_t = f_T / m (thrust acceleration along body -z); e = d_f / m + [0, 0, g]; b = (tau + d_tau) / J;
    c = ((Jy-Jz)/Jx, (Jz-Jx)/Jy, (Jx-Jy)/Jz) so that (-J^-1 w x J w)_x = c_x w_y w_z etc.
    """
    # m v' = R [0,0,-f_T] + m g e3 + d_f: third column of R(q) (section 2) times -f_T
    ax = -a_t * 2.0 * (qx * qz + qw * qy) + ex
    ay = -a_t * 2.0 * (qy * qz - qw * qx) + ey
    az = -a_t * (1.0 - 2.0 * (qx * qx + qy * qy)) + ez
    # eq (2): q0' = -0.5 q1^T w, q1' = 0.5 (q0 I + S(q1)) w
    dqw = -0.5 * (qx * wx + qy * wy + qz * wz)
    dqx = 0.5 * (qw * wx + qy * wz - qz * wy)
    dqy = 0.5 * (qw * wy + qz * wx - qx * wz)
    dqz = 0.5 * (qw * wz + qx * wy - qy * wx)
    # J w' = -w x J w + tau + d_tau (diagonal J)
    return (ax, ay, az, dqw, dqx, dqy, dqz, cx * wy * wz + bx, cy * wz * wx + by, cz * wx * wy + bz)


class Plant:
    """Quadrotor rigid body with rotors, ground contact and disturbances. Pure physics: no I/O, no clock.

    State attributes (tuples of floats): t_s (s), pos (m, NED), vel (m/s, NED), quat (body->NED),
    omega (rad/s, body FRD), rotor_w (actual rotor speeds, rad/s); on_ground; crashed (None or reason).
    """

    def __init__(
        self,
        params: VehicleParams,
        *,
        motor_tau_s: float = 0.0,
        motor_slew_rad_s2: float = 0.0,
        disturbance: DisturbanceLike | None = None,
        ground: GroundConfig = GroundConfig(),
        initial: InitialState = InitialState(),
        crash_tilt_rad: float | None = math.pi / 2,
        air_start_hover: bool = False,
    ) -> None:
        for name in ("mass_kg", "jx_kg_m2", "jy_kg_m2", "jz_kg_m2", "arm_length_m", "k_fm_m", "k_fw_n_s2"):
            if not getattr(params, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(params, name)!r}")
        if not 0.0 <= params.w_min_rad_s <= params.w_max_rad_s:
            raise ValueError("rotor limits must satisfy 0 <= w_min_rad_s <= w_max_rad_s")
        if not motor_tau_s >= 0.0:
            raise ValueError(f"motor_tau_s must be >= 0, got {motor_tau_s!r}")
        self.params = params
        if not motor_slew_rad_s2 >= 0.0:
            raise ValueError(f"motor_slew_rad_s2 must be >= 0, got {motor_slew_rad_s2!r}")
        self.motor_tau_s = float(motor_tau_s)
        self.motor_slew_rad_s2 = float(motor_slew_rad_s2)  # 0 = no slew limit
        self._ideal_rotors = self.motor_tau_s <= 0.0 and self.motor_slew_rad_s2 <= 0.0
        self.disturbance = disturbance
        self.ground = ground
        self.crash_tilt_rad = crash_tilt_rad
        self.air_start_hover = bool(air_start_hover)
        self._cos_crash_tilt = math.cos(crash_tilt_rad) if crash_tilt_rad is not None else -2.0
        jx, jy, jz = params.jx_kg_m2, params.jy_kg_m2, params.jz_kg_m2
        self._c = ((jy - jz) / jx, (jz - jx) / jy, (jx - jy) / jz)
        self._inv_j = (1.0 / jx, 1.0 / jy, 1.0 / jz)
        self.reset(initial)

    # ----------------------------------------------------------------------------------------- state
    def reset(self, initial: InitialState | None = None) -> None:
        """Back to an initial state (default: the one given at construction), disarmed, not crashed."""
        if initial is not None:
            self.initial = initial
        init = self.initial
        self.t_s = 0.0
        self.pos: Vec3 = _check_vec("initial.pos_m", init.pos_m, 3)  # type: ignore[assignment]
        self.vel: Vec3 = _check_vec("initial.vel_m_s", init.vel_m_s, 3)  # type: ignore[assignment]
        q = _check_vec("initial.quat", init.quat, 4)
        n = math.sqrt(sum(a * a for a in q))
        if n < 1e-9:
            raise ValueError("initial.quat must not be zero")
        self.quat: Quat = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
        self.omega: Vec3 = _check_vec("initial.omega_rad_s", init.omega_rad_s, 3)  # type: ignore[assignment]
        self.rotor_w: Rotor4 = ZERO4
        self._cmd_w: Rotor4 = ZERO4
        self.armed = False
        self.cmd_saturated = False
        self.crashed: str | None = None
        self.on_ground = False
        g = self.ground
        if g.enabled:
            dz = self.pos[2] - g.z_m
            if dz > 1e-9:
                raise ValueError(f"initial position z = {self.pos[2]} m is below the ground at z = {g.z_m} m")
            if dz > -1e-9:
                self._settle_on_ground()
        if self.air_start_hover and not self.on_ground:
            # air start: the rotors already spin at the true plant's hover speed (no drop while a
            # lagging motor spins up), held until the first command (scenarios ask for this)
            p = self.params
            w = min(max(math.sqrt(p.mass_kg * p.g_m_s2 / (4.0 * p.k_fw_n_s2)), p.w_min_rad_s), p.w_max_rad_s)
            self.rotor_w = self._cmd_w = (w, w, w, w)

    def snapshot(self) -> PlantSnapshot:
        return PlantSnapshot(
            self.t_s, self.pos, self.vel, self.quat, self.omega, self.rotor_w, self._cmd_w,
            self.armed, self.on_ground, self.crashed,
        )

    def restore(self, s: PlantSnapshot) -> None:
        self.t_s, self.pos, self.vel, self.quat, self.omega = s.t_s, s.pos, s.vel, s.quat, s.omega
        self.rotor_w, self._cmd_w, self.armed = s.rotor_w, s.cmd_w, s.armed
        self.on_ground, self.crashed = s.on_ground, s.crashed

    def vehicle_state(self) -> VehicleState:
        """True state in the controller's record type (apply sim.sensors for noisy reports)."""
        return VehicleState(self.t_s, self.pos, self.vel, self.quat, self.omega)

    @property
    def thrust_n(self) -> float:
        """Collective thrust f_T = sum k_fw w_i^2 (eq 4) at the current rotor speeds, N."""
        w1, w2, w3, w4 = self.rotor_w
        return self.params.k_fw_n_s2 * (w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4)

    @property
    def accel_ned(self) -> Vec3:
        """Acceleration of the mass centre now (m/s^2, NED), zero while resting on the ground."""
        if self.on_ground:
            return ZERO3
        p = self.params
        ex, ey, ez = self._ext_accel(self.t_s)
        qw, qx, qy, qz = self.quat
        a = self.thrust_n / p.mass_kg
        return (
            -a * 2.0 * (qx * qz + qw * qy) + ex,
            -a * 2.0 * (qy * qz - qw * qx) + ey,
            -a * (1.0 - 2.0 * (qx * qx + qy * qy)) + ez,
        )

    # -------------------------------------------------------------------------------------- commands
    def command_rotors(self, c: tuple[float, ...] | None) -> None:
        """Rotor commands c_i in [0, 1]: w_i^2 = c_i w_max^2 clipped into [w_min^2, w_max^2].

        None = disarmed: rotors stopped (w = 0). Held (zero-order hold) until the next call.
        """
        if c is None:
            self.armed = False
            self._cmd_w = ZERO4
            self.cmd_saturated = False
        else:
            self._set_command(c)
        if self._ideal_rotors:  # ideal rotors are at the commanded speed at once
            self.rotor_w = ZERO4 if self.crashed else self._cmd_w

    def _set_command(self, c: tuple[float, ...]) -> None:
        if len(c) != 4:
            raise ValueError(f"rotor command needs 4 values, got {len(c)}")
        p = self.params
        w2max, w2min = p.w2_max, p.w2_min
        out = []
        sat = False
        for ci in c:
            if not math.isfinite(ci):
                raise ValueError(f"rotor command must be finite, got {c!r}")
            w2 = ci * w2max
            if w2 > w2max:
                w2, sat = w2max, True
            elif w2 < w2min:
                w2, sat = w2min, True
            out.append(math.sqrt(w2))
        self.armed = True
        self.cmd_saturated = sat
        self._cmd_w = (out[0], out[1], out[2], out[3])

    # --------------------------------------------------------------------------------------- physics
    def _ext_accel(self, t: float) -> Vec3:
        """d_f / m + [0, 0, g] (m/s^2, NED)."""
        p = self.params
        if self.disturbance is None:
            return (0.0, 0.0, p.g_m_s2)
        fx, fy, fz = self.disturbance.force(t)
        im = 1.0 / p.mass_kg
        return (fx * im, fy * im, fz * im + p.g_m_s2)

    def _ang_accel_in(self, w: Rotor4, t: float) -> tuple[float, float, float, float]:
        """(f_T / m, (tau + d_tau) / J) for rotor speeds w at time t; tau from eq (3)."""
        p = self.params
        k = p.k_fw_n_s2
        f1, f2, f3, f4 = k * w[0] * w[0], k * w[1] * w[1], k * w[2] * w[2], k * w[3] * w[3]
        l_rc = p.arm_length_m
        tx = l_rc * (f2 - f4)
        ty = l_rc * (f1 - f3)
        tz = p.k_fm_m * (f1 - f2 + f3 - f4)
        if self.disturbance is not None:
            dx, dy, dz = self.disturbance.torque(t)
            tx += dx
            ty += dy
            tz += dz
        ij = self._inv_j
        return ((f1 + f2 + f3 + f4) / p.mass_kg, tx * ij[0], ty * ij[1], tz * ij[2])

    def _rotor_speeds(self, dt: float) -> tuple[Rotor4, Rotor4, Rotor4]:
        """Rotor speeds at t, t + dt/2, t + dt: exact solution of the first-order lag w' = (w_c - w)/tau,
        or with a slew limit, of w' = clip((w_c - w)/tau, -S, S) (tau = 0: w moves at S to w_c)."""
        wc = ZERO4 if self.crashed else self._cmd_w
        tau = self.motor_tau_s
        if self._ideal_rotors:
            return wc, wc, wc
        w0 = self.rotor_w
        if self.motor_slew_rad_s2 > 0.0:
            sl = self.motor_slew_rad_s2
            wh = tuple(_lag_slew(w, c, 0.5 * dt, tau, sl) for c, w in zip(wc, w0, strict=True))
            w1 = tuple(_lag_slew(w, c, dt, tau, sl) for c, w in zip(wc, w0, strict=True))
            return w0, wh, w1  # type: ignore[return-value]
        eh = math.exp(-0.5 * dt / tau)
        e1 = eh * eh
        wh = tuple(c + (w - c) * eh for c, w in zip(wc, w0, strict=True))
        w1 = tuple(c + (w - c) * e1 for c, w in zip(wc, w0, strict=True))
        return w0, wh, w1  # type: ignore[return-value]

    def _settle_on_ground(self) -> None:
        self.on_ground = True
        self.pos = (self.pos[0], self.pos[1], self.ground.z_m)
        self.vel = ZERO3
        self.omega = ZERO3
        self.quat = _level(self.quat)

    def step(self, dt_s: float) -> None:
        """Advance dt_s seconds holding the current rotor command (zero-order hold), one RK4 step."""
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
        t0 = self.t_s
        h = dt_s
        w0, wh, w1 = self._rotor_speeds(h)
        if self.on_ground:
            # held at rest, level; lift off once the net vertical force points up (NED: negative)
            a_t0, _, _, _ = self._ang_accel_in(w0, t0)
            if self._ext_accel(t0)[2] - a_t0 >= 0.0:
                self.rotor_w = w1
                self.t_s = t0 + h
                return
            self.on_ground = False
        # per-substep inputs: thrust accel, external accel, (tau + d_tau)/J at t, t + h/2, t + h
        a0, bx0, by0, bz0 = self._ang_accel_in(w0, t0)
        ex0, ey0, ez0 = self._ext_accel(t0)
        ah, bxh, byh, bzh = self._ang_accel_in(wh, t0 + 0.5 * h)
        exh, eyh, ezh = self._ext_accel(t0 + 0.5 * h)
        a1, bx1, by1, bz1 = self._ang_accel_in(w1, t0 + h)
        ex1, ey1, ez1 = self._ext_accel(t0 + h)
        cx, cy, cz = self._c

        px, py, pz = self.pos
        vx, vy, vz = self.vel
        qw, qx, qy, qz = self.quat
        wx, wy, wz = self.omega
        hh = 0.5 * h

        k1 = _deriv(vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, a0, ex0, ey0, ez0, bx0, by0, bz0, cx, cy, cz)
        v1x, v1y, v1z = vx + hh * k1[0], vy + hh * k1[1], vz + hh * k1[2]
        k2 = _deriv(
            v1x, v1y, v1z,
            qw + hh * k1[3], qx + hh * k1[4], qy + hh * k1[5], qz + hh * k1[6],
            wx + hh * k1[7], wy + hh * k1[8], wz + hh * k1[9],
            ah, exh, eyh, ezh, bxh, byh, bzh, cx, cy, cz,
        )
        v2x, v2y, v2z = vx + hh * k2[0], vy + hh * k2[1], vz + hh * k2[2]
        k3 = _deriv(
            v2x, v2y, v2z,
            qw + hh * k2[3], qx + hh * k2[4], qy + hh * k2[5], qz + hh * k2[6],
            wx + hh * k2[7], wy + hh * k2[8], wz + hh * k2[9],
            ah, exh, eyh, ezh, bxh, byh, bzh, cx, cy, cz,
        )
        v3x, v3y, v3z = vx + h * k3[0], vy + h * k3[1], vz + h * k3[2]
        k4 = _deriv(
            v3x, v3y, v3z,
            qw + h * k3[3], qx + h * k3[4], qy + h * k3[5], qz + h * k3[6],
            wx + h * k3[7], wy + h * k3[8], wz + h * k3[9],
            a1, ex1, ey1, ez1, bx1, by1, bz1, cx, cy, cz,
        )
        s = h / 6.0
        # position: p' = v, with the stage velocities
        px += s * (vx + 2.0 * v1x + 2.0 * v2x + v3x)
        py += s * (vy + 2.0 * v1y + 2.0 * v2y + v3y)
        pz += s * (vz + 2.0 * v1z + 2.0 * v2z + v3z)
        vx += s * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        vy += s * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        vz += s * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        qw += s * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        qx += s * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        qy += s * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
        qz += s * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6])
        wx += s * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7])
        wy += s * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8])
        wz += s * (k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9])
        n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)  # keep the quaternion unit
        qw, qx, qy, qz = qw * n, qx * n, qy * n, qz * n

        self.t_s = t0 + h
        self.pos = (px, py, pz)
        self.vel = (vx, vy, vz)
        self.quat = (qw, qx, qy, qz)
        self.omega = (wx, wy, wz)
        self.rotor_w = w1

        if self.crashed is None and 1.0 - 2.0 * (qx * qx + qy * qy) < self._cos_crash_tilt:
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy)))))
            limit = math.degrees(self.crash_tilt_rad or 0.0)
            self.crashed = f"tilt {tilt:.0f} deg past the {limit:.0f} deg limit"
        g = self.ground
        if g.enabled and pz >= g.z_m:
            if self.crashed is None and vz > g.crash_speed_m_s:
                self.crashed = f"hit the ground at {vz:.2f} m/s (crash speed {g.crash_speed_m_s:g} m/s)"
            self._settle_on_ground()
