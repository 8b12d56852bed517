"""Cascaded PID baseline, shaped like PX4's multicopter stack (structure only, our own code).

    position P -> velocity PID (+ ref.acc feed-forward, anti-windup) -> thrust direction and collective
    (tilt limit) -> desired attitude (thrust axis + ref.yaw) -> attitude P on the quaternion error
    -> body-rate PID -> torques -> desaturation -> shared mixer (exact inverse of eq 5, clipped).

Frames: NED inertial, FRD body; thrust acts along body -z. Only the nominal VehicleParams are used: the
mass turns acceleration into thrust, J turns angular acceleration into torque. So every gain is in
acceleration units and independent of the vehicle's size:

position  pos_kp (1/s): velocity setpoint per metre of position error;
          vel_kp (1/s): acceleration (m/s^2) per m/s of velocity error;
          vel_ki (1/s^2): acceleration per metre of integrated velocity error;
          vel_kd (-): acceleration per m/s^2 of velocity-error rate; vel_int_max (m/s^2) clamp.
attitude  att_kp (1/s): body-rate setpoint (rad/s) per radian of attitude error; att_acc_max (rad/s^2):
          angular acceleration the rate setpoint must be brakeable with (shaped P); rate_max (rad/s).
rate      rate_kp (1/s): angular acceleration (rad/s^2) per rad/s of rate error; rate_ki (1/s^2): per
          radian of integrated rate error; rate_kd (-): per rad/s^2 of measured rate change;
          rate_int_max (rad/s^2) clamp.

Default gains are tuned for the paper's vehicle (m = 2 kg, J = diag(1.25, 1.25, 2.5) kg m^2, l = 0.2 m,
rotors 100..1100 rad/s) at 1 kHz. Its large J leaves about 1.5 rad/s^2 of roll/pitch authority at hover
thrust (2.5 with the collective free), so a fast outer loop meets a slow attitude: large errors then
limit-cycle. Hence the shaped attitude P, the 0.25 rad tilt limit and moderate horizontal gains
(velocity loop ~2.5 rad/s, position ~0.8 rad/s); the vertical loop, which needs no tilt, is faster.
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
    cross,
    hover_authority,
    merge_options,
    norm,
)
from rctfc.errors import InputError
from rctfc.quat import Quat, Vec3, from_rotmat, qconj, qmul
from rctfc.types import ControlOutput, RefSample, VehicleState
from rctfc.vehicle import VehicleParams

ZERO3: Vec3 = (0.0, 0.0, 0.0)

_DEFAULTS: dict[str, Any] = {
    "pos_kp": (0.8, 0.8, 1.5),
    "vel_kp": (2.5, 2.5, 8.0),
    "vel_ki": (1.0, 1.0, 4.0),
    "vel_kd": (0.0, 0.0, 0.0),
    "vel_int_max": (3.0, 3.0, 6.0),
    "vel_max": (5.0, 5.0, 3.0),
    "vel_deriv_cutoff_hz": 10.0,
    "tilt_max_rad": 0.25,
    "thrust_min_frac": 0.05,
    "thrust_max_frac": 0.85,
    "att_kp": (8.0, 8.0, 3.0),
    "rate_max": (1.5, 1.5, 1.0),
    "att_acc_max": None,
    "rate_kp": (20.0, 20.0, 8.0),
    "rate_ki": (2.0, 2.0, 2.0),
    "rate_kd": (0.0, 0.0, 0.0),
    "rate_int_max": (1.0, 1.0, 1.0),
    "rate_deriv_cutoff_hz": 30.0,
    "gyro_compensation": False,
    "desaturation": True,
}


def _lpf_alpha(cutoff_hz: float, dt_s: float) -> float:
    """Smoothing factor of a first-order low-pass filter (1 = no filtering)."""
    if cutoff_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt_s / (dt_s + rc)


class PositionControl:
    """Position P and velocity PID to a thrust vector (N, NED), like PX4's PositionControl.

    The acceleration setpoint a = ref.acc + vel_kp e_v + integral + vel_kd e_v' (m/s^2, NED) sets the
    thrust *direction* from (a_x, a_y, -g) (horizontal part limited to g tan(tilt_max)), and the
    collective from the vertical need: f cos(tilt) = m_nom (g - a_z), f clipped to [thrust_min_n,
    thrust_max_n] (horizontal reduced first at the top). So a wrong nominal mass is absorbed by the
    vertical integrator alone and the horizontal response stays as tuned. The velocity integrator
    integrates the error minus what the limits removed (back-calculation through 1/vel_kp) and is
    clamped to +-vel_int_max.
    """

    def __init__(self, mass_kg: float, g_m_s2: float, dt_s: float) -> None:
        self.mass_kg = mass_kg
        self.g_m_s2 = g_m_s2
        self.dt_s = dt_s
        d = _DEFAULTS
        self.set_gains(d["pos_kp"], d["vel_kp"], d["vel_ki"], d["vel_kd"])
        self.set_limits(d["vel_max"], d["vel_int_max"], d["tilt_max_rad"], 0.0, math.inf)
        self.set_derivative_cutoff(d["vel_deriv_cutoff_hz"])
        self.reset()

    def set_gains(self, pos_kp: Vec3, vel_kp: Vec3, vel_ki: Vec3, vel_kd: Vec3) -> None:
        """pos_kp 1/s, vel_kp 1/s, vel_ki 1/s^2, vel_kd dimensionless; per NED axis."""
        self.pos_kp, self.vel_kp, self.vel_ki, self.vel_kd = pos_kp, vel_kp, vel_ki, vel_kd

    def set_limits(
        self, vel_max: Vec3, vel_int_max: Vec3, tilt_max_rad: float, thrust_min_n: float, thrust_max_n: float
    ) -> None:
        """Velocity setpoint clamp (m/s), integrator clamp (m/s^2), tilt (rad), thrust range (N)."""
        self.vel_max, self.vel_int_max = vel_max, vel_int_max
        self.tan_tilt_max = math.tan(tilt_max_rad)
        self.thrust_min_n, self.thrust_max_n = thrust_min_n, thrust_max_n

    def set_derivative_cutoff(self, cutoff_hz: float) -> None:
        """Low-pass cutoff (Hz) on the velocity-error derivative; 0 = unfiltered."""
        self._alpha = _lpf_alpha(cutoff_hz, self.dt_s)

    def reset(self) -> None:
        self.vel_int: Vec3 = ZERO3  # m/s^2
        self._prev_ev: Vec3 | None = None
        self._dev: Vec3 = ZERO3
        self.vel_sp: Vec3 = ZERO3
        self.acc_sp: Vec3 = ZERO3  # after the limits

    def update(self, pos: Vec3, vel: Vec3, ref: RefSample) -> Vec3:
        dt, g, m = self.dt_s, self.g_m_s2, self.mass_kg
        kp, kv, ki, kd = self.pos_kp, self.vel_kp, self.vel_ki, self.vel_kd
        rp, rv, ra = ref.pos, ref.vel, ref.acc
        vm = self.vel_max
        vs = (
            clamp(rv[0] + kp[0] * (rp[0] - pos[0]), -vm[0], vm[0]),
            clamp(rv[1] + kp[1] * (rp[1] - pos[1]), -vm[1], vm[1]),
            clamp(rv[2] + kp[2] * (rp[2] - pos[2]), -vm[2], vm[2]),
        )
        ev = (vs[0] - vel[0], vs[1] - vel[1], vs[2] - vel[2])
        if self._prev_ev is not None:
            a, d, pe = self._alpha, self._dev, self._prev_ev
            self._dev = (
                d[0] + a * ((ev[0] - pe[0]) / dt - d[0]),
                d[1] + a * ((ev[1] - pe[1]) / dt - d[1]),
                d[2] + a * ((ev[2] - pe[2]) / dt - d[2]),
            )
        self._prev_ev = ev
        dv, vi = self._dev, self.vel_int
        ax = ra[0] + kv[0] * ev[0] + vi[0] + kd[0] * dv[0]
        ay = ra[1] + kv[1] * ev[1] + vi[1] + kd[1] * dv[1]
        az = ra[2] + kv[2] * ev[2] + vi[2] + kd[2] * dv[2]

        # direction from (a_x, a_y, -g): tilt limit on the horizontal part
        h = math.hypot(ax, ay)
        h_max = g * self.tan_tilt_max
        hx, hy = (ax * h_max / h, ay * h_max / h) if h > h_max else (ax, ay)
        # collective: f cos(tilt) = m (g - a_z), cos(tilt) = g / |(hx, hy, g)|
        n = math.sqrt(hx * hx + hy * hy + g * g)
        vert = m * (g - az)  # upward force needed, N
        f_min, f_max = self.thrust_min_n, self.thrust_max_n
        if vert < f_min * g / n:
            vert = f_min * g / n
        if vert >= f_max:  # no room to tilt: all of it vertical
            vert, hx, hy, n = f_max, 0.0, 0.0, g
        elif vert * n > f_max * g:  # tilt reduced until the collective fits
            k = math.sqrt(f_max * f_max - vert * vert) / vert * g / math.hypot(hx, hy)
            hx, hy = hx * k, hy * k
            n = math.sqrt(hx * hx + hy * hy + g * g)
        f = vert * n / g
        thrust = (f * hx / n, f * hy / n, -f * g / n)

        # anti-windup: integrate the error minus what the limits did not let through
        lim_a = (hx, hy, g - vert / m)
        want = (ax, ay, az)
        im = self.vel_int_max
        new = []
        for i in range(3):
            e = ev[i] - (want[i] - lim_a[i]) / kv[i] if kv[i] > 0.0 else ev[i]
            new.append(clamp(vi[i] + ki[i] * e * dt, -im[i], im[i]))
        self.vel_int = (new[0], new[1], new[2])
        self.vel_sp, self.acc_sp = vs, lim_a
        return thrust


def attitude_from_thrust(thrust_ned: Vec3, yaw_rad: float) -> Quat:
    """Desired attitude whose body -z is along the thrust vector and whose ZYX yaw is yaw_rad.

    Body z (FRD, down when level) = -T/|T|; with y_c = (-sin yaw, cos yaw, 0): x = y_c x z / |.|,
    y = z x x, so body x stays in the vertical plane of the heading (as PX4's bodyzToAttitude).
    Level for T = 0; body x straight down/up if T is horizontal along the heading.
    """
    n = norm(thrust_ned)
    if n < 1e-9:
        z = (0.0, 0.0, 1.0)
    else:
        z = (-thrust_ned[0] / n, -thrust_ned[1] / n, -thrust_ned[2] / n)
    yc = (-math.sin(yaw_rad), math.cos(yaw_rad), 0.0)
    x = cross(yc, z)
    nx = norm(x)
    if nx < 1e-6:  # z along y_c (thrust sideways): keep x horizontal along the heading
        x = (yc[1], -yc[0], 0.0)
    else:
        x = (x[0] / nx, x[1] / nx, x[2] / nx)
    y = cross(z, x)
    # columns x, y, z of R (body -> NED), row-major
    return from_rotmat((x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]))


def shaped_p(error: float, kp: float, acc_max: float) -> float:
    """P control whose output (a rate) can be stopped with at most acc_max: kp * error near zero,
    sqrt(2 acc_max (|error| - d/2)) beyond d = acc_max / kp^2 (continuous there). acc_max <= 0: plain P."""
    if acc_max <= 0.0 or kp <= 0.0:
        return kp * error
    d = acc_max / (kp * kp)
    a = abs(error)
    if a <= d:
        return kp * error
    r = math.sqrt(2.0 * acc_max * (a - 0.5 * d))
    return r if error > 0.0 else -r


class AttitudeControl:
    """Quaternion attitude P to a body-rate setpoint, like PX4's AttitudeControl (no yaw weighting).

    e = 2 sgn(q_e0) vec(q_e), q_e = q^-1 (x) q_sp: the rotation (body frame, rad) taking the actual
    attitude to the desired one, so rate_sp = att_kp * e (+ yaw-rate feed-forward) drives the error to 0.
    With acc_max > 0 on an axis the P is shaped (shaped_p) so that the rate it asks for can be braked
    with that angular acceleration: needed here, where large J leaves little torque authority.
    """

    def __init__(self) -> None:
        self.set_gains(_DEFAULTS["att_kp"])
        self.set_rate_limits(_DEFAULTS["rate_max"])
        self.set_acc_limits(ZERO3)

    def set_gains(self, att_kp: Vec3) -> None:
        """att_kp (1/s) per body axis."""
        self.att_kp = att_kp

    def set_rate_limits(self, rate_max: Vec3) -> None:
        """Body-rate setpoint clamp (rad/s) per axis."""
        self.rate_max = rate_max

    def set_acc_limits(self, acc_max: Vec3) -> None:
        """Angular acceleration budget (rad/s^2) per axis for the P shaping; 0 = plain P."""
        self.acc_max = acc_max

    def update(self, q: Quat, q_sp: Quat, yaw_rate_ff: float = 0.0) -> Vec3:
        qe = qmul(qconj(q), q_sp)
        s = 2.0 if qe[0] >= 0.0 else -2.0
        kp, lim, am = self.att_kp, self.rate_max, self.acc_max
        # yaw-rate feed-forward about NED z, expressed in the body: R^T e3 = third row of R
        w, x, y, z = q
        fx, fy, fz = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)
        return (
            clamp(shaped_p(s * qe[1], kp[0], am[0]) + fx * yaw_rate_ff, -lim[0], lim[0]),
            clamp(shaped_p(s * qe[2], kp[1], am[1]) + fy * yaw_rate_ff, -lim[1], lim[1]),
            clamp(shaped_p(s * qe[3], kp[2], am[2]) + fz * yaw_rate_ff, -lim[2], lim[2]),
        )


class RateControl:
    """Body-rate PID to torque (N m): tau = J_nom (kp e + integral - kd d(omega)/dt) [+ omega x J omega].

    Derivative on the measurement (no setpoint kick), low-pass filtered. The integrator is clamped to
    +-rate_int_max and, while the allocation saturated on the previous cycle, does not move in the
    direction of the demand on that axis (conditional integration).
    """

    def __init__(self, inertia: Vec3, dt_s: float) -> None:
        self.inertia = inertia
        self.dt_s = dt_s
        d = _DEFAULTS
        self.set_gains(d["rate_kp"], d["rate_ki"], d["rate_kd"])
        self.set_integrator_limit(d["rate_int_max"])
        self.set_derivative_cutoff(d["rate_deriv_cutoff_hz"])
        self.gyro_compensation = False
        self.reset()

    def set_gains(self, rate_kp: Vec3, rate_ki: Vec3, rate_kd: Vec3) -> None:
        """rate_kp 1/s, rate_ki 1/s^2, rate_kd dimensionless; per body axis."""
        self.rate_kp, self.rate_ki, self.rate_kd = rate_kp, rate_ki, rate_kd

    def set_integrator_limit(self, rate_int_max: Vec3) -> None:
        """Integrator clamp (rad/s^2) per axis."""
        self.rate_int_max = rate_int_max

    def set_derivative_cutoff(self, cutoff_hz: float) -> None:
        """Low-pass cutoff (Hz) on the measured angular acceleration; 0 = unfiltered."""
        self._alpha = _lpf_alpha(cutoff_hz, self.dt_s)

    def reset(self) -> None:
        self.rate_int: Vec3 = ZERO3
        self._prev_w: Vec3 | None = None
        self._dw: Vec3 = ZERO3

    def update(self, omega: Vec3, rate_sp: Vec3, saturated: bool = False) -> Vec3:
        dt = self.dt_s
        kp, ki, kd, jj = self.rate_kp, self.rate_ki, self.rate_kd, self.inertia
        wx, wy, wz = omega
        ex, ey, ez = rate_sp[0] - wx, rate_sp[1] - wy, rate_sp[2] - wz
        pw = self._prev_w
        if pw is not None:
            a, d = self._alpha, self._dw
            self._dw = (
                d[0] + a * ((wx - pw[0]) / dt - d[0]),
                d[1] + a * ((wy - pw[1]) / dt - d[1]),
                d[2] + a * ((wz - pw[2]) / dt - d[2]),
            )
        self._prev_w = omega
        dw, ri = self._dw, self.rate_int
        acc = (  # angular acceleration demand, rad/s^2
            kp[0] * ex + ri[0] - kd[0] * dw[0],
            kp[1] * ey + ri[1] - kd[1] * dw[1],
            kp[2] * ez + ri[2] - kd[2] * dw[2],
        )
        tx, ty, tz = jj[0] * acc[0], jj[1] * acc[1], jj[2] * acc[2]
        if self.gyro_compensation:  # + omega x J omega
            hx, hy, hz = jj[0] * wx, jj[1] * wy, jj[2] * wz
            tx += wy * hz - wz * hy
            ty += wz * hx - wx * hz
            tz += wx * hy - wy * hx
        lim = self.rate_int_max
        new = []
        for i, e in enumerate((ex, ey, ez)):
            step = ki[i] * e * dt
            if saturated and step * acc[i] > 0.0:  # would push further into saturation
                step = 0.0
            new.append(clamp(ri[i] + step, -lim[i], lim[i]))
        self.rate_int = (new[0], new[1], new[2])
        return (tx, ty, tz)


class PIDController:
    """Cascaded PID baseline with the controller interface of rctfc.control: update(state, ref), reset().

    Options (keyword, all optional; a gain is one number for all axes or three for x, y, z / roll,
    pitch, yaw; defaults in _DEFAULTS, units in the module docstring): pos_kp, vel_kp, vel_ki, vel_kd,
    vel_int_max, vel_max (m/s), vel_deriv_cutoff_hz (Hz, 0 = unfiltered), tilt_max_rad (< pi/2),
    thrust_min_frac and thrust_max_frac (of the nominal maximum 4 k_fw w_max^2), att_kp, rate_max,
    att_acc_max (default None = 3/4 of the nominal authority at hover thrust, hover_authority; 0 = plain
    P as PX4), rate_kp, rate_ki, rate_kd, rate_int_max, rate_deriv_cutoff_hz, gyro_compensation (bool,
    add omega x J omega), desaturation (bool, scale torques into the rotor limits before mixing).
    """

    name = "pid"

    def __init__(self, nominal: VehicleParams, rate_hz: float, **options: Any) -> None:
        owner = "PIDController"
        self.nominal = nominal
        self.rate_hz = check_rate(owner, rate_hz)
        dt = 1.0 / self.rate_hz
        o = merge_options(owner, _DEFAULTS, options)
        v3 = {k: as_vec3(owner, k, o[k]) for k in _DEFAULTS if isinstance(_DEFAULTS[k], tuple)}
        acc = o["att_acc_max"]
        v3["att_acc_max"] = (
            hover_authority(nominal, 0.75) if acc is None else as_vec3(owner, "att_acc_max", acc)
        )
        tilt = as_float(owner, "tilt_max_rad", o["tilt_max_rad"], positive=True)
        if tilt >= 0.5 * math.pi:
            raise InputError(f"{owner}: option tilt_max_rad must be < pi/2 (1.5708), got {tilt!r}")
        f_max_all = 4.0 * nominal.k_fw_n_s2 * nominal.w2_max
        t_min = as_float(owner, "thrust_min_frac", o["thrust_min_frac"]) * f_max_all
        t_max = as_float(owner, "thrust_max_frac", o["thrust_max_frac"], positive=True) * f_max_all
        if not t_min < t_max <= f_max_all:
            raise InputError(
                f"{owner}: options thrust_min_frac < thrust_max_frac <= 1 required, got "
                f"{o['thrust_min_frac']!r} and {o['thrust_max_frac']!r}"
            )
        # a discrete rate loop e[k+1] = (1 - kp T) e[k] (plus delay) needs kp T well below 1
        if max(v3["rate_kp"]) * dt >= 0.5:
            raise InputError(
                f"{owner}: rate_kp {max(v3['rate_kp']):g} 1/s is too high for {self.rate_hz:g} Hz "
                f"(need rate_kp / rate_hz < 0.5)"
            )

        self.position = PositionControl(nominal.mass_kg, nominal.g_m_s2, dt)
        self.position.set_gains(v3["pos_kp"], v3["vel_kp"], v3["vel_ki"], v3["vel_kd"])
        self.position.set_limits(v3["vel_max"], v3["vel_int_max"], tilt, t_min, t_max)
        self.position.set_derivative_cutoff(as_float(owner, "vel_deriv_cutoff_hz", o["vel_deriv_cutoff_hz"]))
        self.attitude = AttitudeControl()
        self.attitude.set_gains(v3["att_kp"])
        self.attitude.set_rate_limits(v3["rate_max"])
        self.attitude.set_acc_limits(v3["att_acc_max"])
        self.rate = RateControl((nominal.jx_kg_m2, nominal.jy_kg_m2, nominal.jz_kg_m2), dt)
        self.rate.set_gains(v3["rate_kp"], v3["rate_ki"], v3["rate_kd"])
        self.rate.set_integrator_limit(v3["rate_int_max"])
        self.rate.set_derivative_cutoff(as_float(owner, "rate_deriv_cutoff_hz", o["rate_deriv_cutoff_hz"]))
        self.rate.gyro_compensation = bool(o["gyro_compensation"])
        self.allocator = Allocator(nominal, desaturation=bool(o["desaturation"]))

    def reset(self) -> None:
        self.position.reset()
        self.rate.reset()
        self.allocator.reset()

    def update(self, state: VehicleState, ref: RefSample) -> ControlOutput:
        thrust_vec = self.position.update(state.pos_ned_m, state.vel_ned_m_s, ref)
        f_t = norm(thrust_vec)
        q_sp = attitude_from_thrust(thrust_vec, ref.yaw)
        rate_sp = self.attitude.update(state.quat, q_sp, ref.yaw_rate)
        tau = self.rate.update(state.omega_frd_rad_s, rate_sp, self.allocator.saturated)
        cmd = self.allocator.update(f_t, tau)
        return ControlOutput(cmd, self.allocator.saturated, f_t, q_sp)
