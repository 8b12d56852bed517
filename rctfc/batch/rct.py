"""The RCT controller (rctfc.control.rct) for N vehicles: the same stages over (N,) arrays.

Built from a scalar `RCTController`, which validates the options and checks the discretised loop's
stability once; every coefficient (gains, the RCT filters' exact ZOH/FOH coefficients) is read from
that scalar twin, so there is one discretisation. The stages mirror the scalar classes expression by
expression (tests pin each vehicle to its scalar flight). Vehicles share the controller's nominal
parameters and options; they differ in their states. The reference is shared: the desired body rate
feed-forward (ref_rate=feedforward, a function of the reference alone) is computed once per cycle by
the scalar `feedforward_rate`.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from rctfc.control.desired_attitude import feedforward_rate
from rctfc.control.horizontal_lqg import HorizontalLQG
from rctfc.control.rct import RCTController
from rctfc.control.rct_filter import RCTFilter
from rctfc.control.room_schedule import RoomSchedule
from rctfc.control.saturation_backoff import SaturationBackoff
from rctfc.control.soft_start import SoftStart
from rctfc.errors import InputError
from rctfc.types import RefSample

Arr = np.ndarray


class BatchRCTFilter:
    """rctfc.control.rct_filter.RCTFilter over arrays; coefficients from the scalar filter."""

    def __init__(self, f: RCTFilter, n: int) -> None:
        self.enabled = f.enabled
        self.rate_form = f._rate_form
        self.g = f.g
        self.a, self.b1, self.c21, self.b2 = f._a, f._b1, f._c21, f._b2
        self.type2, self.c31, self.b3 = f.type2, f._c31, f._b3  # phi='type2': the third stage
        self.m1, self.m2, self.n1, self.n2 = f._m1, f._m2, f._n1, f._n2
        self.delay_steps, self.lag_a = f.delay_steps, f._lag_a  # input model (RCTFilter.set_input_model)
        self.n = n
        self.reset()

    def reset(self) -> None:
        z = np.zeros(self.n)
        self.w1 = self.w2 = self.w3 = self.r1 = self.r2 = self.r3 = self.x = self.w = z
        self.v: Arr | float = z
        self._delay: deque | None = None
        self._lag_y: list = []
        self.primed = False
        self._fresh: Arr | None = None  # vehicles whose input model restarts at the next update

    def _model(self, w: Arr) -> Arr:
        fresh = self._fresh
        if self.delay_steps:
            if self._delay is None:
                self._delay = deque([w] * self.delay_steps)
            elif fresh is not None:  # vehicles released last cycle start their input model anew
                self._delay = deque(np.where(fresh, w, x) for x in self._delay)
            self._delay.append(w)
            w = self._delay.popleft()
        lag_y = self._lag_y
        if not lag_y:
            lag_y.extend([w] * len(self.lag_a))
        elif fresh is not None:
            lag_y[:] = [np.where(fresh, w, y) for y in lag_y]
        self._fresh = None
        for i, a in enumerate(self.lag_a):
            lag_y[i] = w = a * lag_y[i] + (1.0 - a) * w
        return w

    def set_applied(self, w: Arr) -> None:
        self.w = w

    def update(self, e: Arr, e_rate: Arr) -> Arr | float:
        if not self.enabled:
            self.v = 0.0
            return 0.0
        x = e_rate if self.rate_form else e
        if self.type2:
            return self._update_type2(e, x)
        a = self.a
        if self.primed:
            c21 = self.c21
            w, xp, w1, r1 = self.w, self.x, self.w1, self.r1
            if self.delay_steps or self.lag_a:
                w = self._model(w)
            self.w1 = a * w1 + self.b1 * w
            self.w2 = c21 * w1 + a * self.w2 + self.b2 * w
            self.r1 = a * r1 + self.m1 * xp + self.n1 * x
            self.r2 = c21 * r1 + a * self.r2 + self.m2 * xp + self.n2 * x
        else:
            self.r1 = self.r2 = x
            self.primed = True
        self.x = x
        g = self.g
        if self.rate_form:
            self.v = self.w2 - g * (self.r1 - self.r2)
        else:
            self.v = self.w2 - g * g * (x - 2.0 * self.r1 + self.r2)
        return self.v

    def _update_type2(self, e: Arr, x: Arr) -> Arr:
        """RCTFilter._update_type2 over arrays."""
        a = self.a
        if self.primed:
            c21, c31, b1, b2, b3 = self.c21, self.c31, self.b1, self.b2, self.b3
            w, xp, w1, w2, r1, r2 = self.w, self.x, self.w1, self.w2, self.r1, self.r2
            if self.delay_steps or self.lag_a:
                w = self._model(w)
            self.w1 = a * w1 + b1 * w
            self.w2 = c21 * w1 + a * w2 + b2 * w
            self.w3 = c31 * w1 + c21 * w2 + a * self.w3 + b3 * w
            self.r1 = a * r1 + b1 * xp
            self.r2 = c21 * r1 + a * r2 + b2 * xp
            self.r3 = c31 * r1 + c21 * r2 + a * self.r3 + b3 * xp
        else:  # as RCTFilter: v = 0 exactly at the priming sample
            self.r1 = self.r2 = self.r3 = x
            self.primed = True
            self.x = x
            self.v = np.zeros(self.n)
            return self.v
        self.x = x
        g = self.g
        v = 3.0 * self.w2 - 2.0 * self.w3
        if self.rate_form:
            v = v - g * (3.0 * self.r1 - 5.0 * self.r2 + 2.0 * self.r3)
        else:
            v = v - g * g * (3.0 * x - 8.0 * self.r1 + 7.0 * self.r2 - 2.0 * self.r3)
        self.v = v
        return v

    def hold(self, held: Arr, released: Arr) -> None:
        """RCTFilter.set_enabled per vehicle after this cycle's update (ground_hold.py): v = 0 where held;
        where released this cycle the scalar filter restarts (reset, then primed on this sample)."""
        if not self.enabled:
            return
        self.v = np.where(held | released, 0.0, self.v)
        if np.any(released):
            x, z = self.x, np.zeros(self.n)
            self.r1, self.r2 = np.where(released, x, self.r1), np.where(released, x, self.r2)
            self.w1, self.w2 = np.where(released, z, self.w1), np.where(released, z, self.w2)
            if self.type2:
                self.r3, self.w3 = np.where(released, x, self.r3), np.where(released, z, self.w3)
            self._fresh = released if self._fresh is None else (self._fresh | released)


class BatchLowPass:
    """rctfc.control.state_filter.LowPass over arrays (starts at the first input)."""

    def __init__(self, f: Any) -> None:
        self.w_rad_s, self.a = f.w_rad_s, f._a
        self.reset()

    def reset(self) -> None:
        self.y: tuple | None = None

    def update(self, *x: Arr) -> tuple:
        y, a = self.y, self.a
        if y is None or a == 1.0:
            self.y = x
        else:
            self.y = tuple(yi + a * (xi - yi) for xi, yi in zip(x, y, strict=True))
        return self.y


class BatchRateEstimator:
    """rctfc.control.state_filter.RateEstimator over arrays."""

    def __init__(self, f: Any) -> None:
        self.w_rad_s, self.a, self.dt = f.w_rad_s, f._a, f._dt
        self.reset()

    def reset(self) -> None:
        self.x: tuple | None = None

    def update(self, e_rate: tuple, acc_pred: tuple) -> tuple:
        x, a = self.x, self.a
        if x is None or a == 1.0:
            self.x = e_rate
            return e_rate
        dt = self.dt
        p = [x[i] + dt * acc_pred[i] for i in range(3)]
        self.x = tuple(p[i] + a * (e_rate[i] - p[i]) for i in range(3))
        return self.x


def _acc_pred(filters: list) -> tuple:
    """w - v of the last period per axis (as rctfc.control.position._acc_pred)."""
    return tuple(f.w - f.v for f in filters)


def _exp_vec(q: tuple, d: tuple) -> tuple:
    """rctfc.control.state_filter._exp_vec over arrays: q (x) exp(d / 2), unchanged where |d| < 1e-12."""
    ang = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    tiny = ang < 1e-12
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.sin(0.5 * ang) / ang
    c = np.cos(0.5 * ang)
    bw, bx, by, bz = c, k * d[0], k * d[1], k * d[2]
    aw, ax, ay, az = q
    w = aw * bw - ax * bx - ay * by - az * bz  # qmul
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    n = np.sqrt(w * w + x * x + y * y + z * z)  # qnormalize
    out = (w / n, x / n, y / n, z / n)
    if np.any(tiny):
        out = tuple(np.where(tiny, qa, qo) for qa, qo in zip(q, out, strict=True))
    return out


class BatchAttitudeFilter:
    """rctfc.control.state_filter.AttitudeFilter over arrays: update(q, omega) -> filtered q."""

    def __init__(self, f: Any) -> None:
        self.a, self.dt = f._a, f._dt
        self.reset()

    def reset(self) -> None:
        self.q: tuple | None = None
        self.w_prev: tuple = (0.0, 0.0, 0.0)

    def update(self, q: tuple, omega: tuple) -> tuple:
        a = self.a
        if a == 1.0:
            return q
        if self.q is None:
            self.q = q
        else:
            dt, wp = self.dt, self.w_prev
            qp = _exp_vec(self.q, (wp[0] * dt, wp[1] * dt, wp[2] * dt))
            aw, ax, ay, az = qp
            bw, bx, by, bz = q
            ew = aw * bw + ax * bx + ay * by + az * bz  # qconj_mul(qp, q)
            ex = aw * bx - ax * bw - ay * bz + az * by
            ey = aw * by + ax * bz - ay * bw - az * bx
            ez = aw * bz - ax * by + ay * bx - az * bw
            k = np.where(ew >= 0.0, 2.0 * a, -2.0 * a)
            self.q = _exp_vec(qp, (k * ex, k * ey, k * ez))
        self.w_prev = omega
        return self.q


class BatchRCT:
    """update(pos, vel, quat, omega, ref) -> (rotor commands (4, N), saturated (N,), q^r (4-tuple of (N,)))."""

    name = "rct"

    def __init__(self, scalar: RCTController, n: int) -> None:
        self.scalar = scalar
        self.n = n
        pc, ac, mx, dr = scalar.position, scalar.attitude, scalar.mixer, scalar.desired_rate
        self.pos_filters = [BatchRCTFilter(f, n) for f in pc.filters]
        self.att_filters = [BatchRCTFilter(f, n) for f in ac.filters]
        for f in (*self.pos_filters[:2], *self.att_filters):  # not the scalar's ground hold of the moment
            f.enabled = scalar._rct_on
        self.p_kp, self.p_kd = pc.k_p, pc.k_d
        self.a_xy, self.a_z, self.k_fw, self.g = pc._a_xy, pc._a_z, pc._k_fw, pc._g
        self.f_t_min, self.r33_floor = pc._f_t_min, pc._r33_floor
        self.gravity_ff, self.acc_ff, self.xy_measured = pc._gravity_ff, pc._acc_ff, pc._xy_measured
        self.h_max = scalar.desired._h_max
        tr = pc.thrust_ratio
        self.tr_a, self.tr_s_min, self.tr_lo, self.tr_hi = tr._a, tr._s_min, tr._lo, tr._hi
        self.rate_mode, self.rate_dt, self.rate_alpha, self.rate_g = dr.mode, dr._dt, dr._alpha, dr._g
        self.a_kp, self.a_kd, self.a_a, self.a_ia, self.a_c = ac.k_p, ac.k_d, ac._a, ac._inv_a, ac._c
        ss = scalar.soft_start  # one schedule for the batch: every vehicle starts at the same cycle
        self.att_gains, self.pos_gains = scalar._att_gains, scalar._pos_gains
        self.soft_start = SoftStart(scalar.rate_hz, ss.k0, ss.hold_s, ss.ramp_s)
        self.xy_soft = scalar._xy_soft  # (S3)
        rs = scalar.room  # (H1-H3) per vehicle
        self.room = RoomSchedule(scalar.nominal, scalar.rate_hz, rs.w_rad_s, rs.k_min)
        bo = scalar.backoff  # (B1-B2) per vehicle
        self.backoff = SaturationBackoff(scalar.rate_hz, bo.s_min, bo.drop_s, bo.recover_s)
        self.scheduled = scalar._scheduled
        self.gyro_ff = ac._gyro_ff
        self.p_lpf, self.p_est = BatchLowPass(pc._e_rate_lpf), BatchRateEstimator(pc._e_rate_est)
        im = pc.internal_model  # rctfc/control/internal_model.py (M1-M3)
        self.im_on, self.im_c, self.im_s, self.im_dt = im.enabled, im._c, im._s, im._dt
        self.im_kc, self.im_ks = im._k_cos, im._k_sin
        self.a_lpf, self.a_est = BatchLowPass(ac._e_w_lpf), BatchRateEstimator(ac._e_w_est)
        self.att_filter = BatchAttitudeFilter(scalar.att_filter)
        self.cmd_filter = BatchLowPass(scalar.cmd_filter)
        self.prioritized, self.w2_min, self.w2_max, self.inv_w2_max = (
            mx._prioritized, mx._w2_min, mx._w2_max, mx._inv_w2_max)
        self.liftoff_m, self.g_a, self.g_n_ref = scalar.ground.liftoff_m, scalar.ground.a, scalar.ground.n_ref
        self.g_reported = np.zeros(n, dtype=bool)
        self.g_any_reported = False
        self._none = np.zeros(n, dtype=bool)  # _ground's answer while nothing is held (read-only)
        self.lqg = None  # xy_law=lqg: the scalar's design over (N, n) estimates (horizontal_lqg.py)
        if scalar.lqg is not None:
            if scalar.gain_id.enabled:
                raise InputError("rct: BatchRCT runs one LQG design for all vehicles; with lqg_gain_id_s > 0 "
                                 "(one design per vehicle) make_batch_controller returns PerVehicleRCT")
            self.lqg = HorizontalLQG(scalar.lqg.models, scalar.lqg.penalty_option)  # the cached design
        self.reset()

    def set_landed(self, landed: Arr | bool) -> None:
        """GroundHold.set_landed per vehicle (G1, G2)."""
        if not np.any(landed) and not self.g_any_reported:  # the air start: nothing held, nothing to change
            return
        landed = np.broadcast_to(np.asarray(landed, dtype=bool), (self.n,)).copy()
        start = landed & ~self.g_reported
        self.g_held = (self.g_held | start) & landed
        self.g_n = np.where(start, 0, self.g_n)
        self.g_reported = landed.copy()
        self.g_any_reported = bool(np.any(landed))

    def _ground(self, z: Arr) -> tuple[Arr, Arr]:
        """GroundHold.update per vehicle -> (held this cycle, released this cycle)."""
        held0, n = self.g_held, self.g_n
        if not np.any(held0) and not np.any(self.held):  # nothing held now or last cycle: no state moves
            return self._none, self._none
        active = held0 & np.isfinite(z)  # a non-finite height is no news
        first = active & (n == 0)
        cont = active & (n > 0)
        with np.errstate(invalid="ignore"):
            lp = np.where(first, z, np.where(cont, self.g_lp + self.g_a * (z - self.g_lp), self.g_lp))
            mean = np.where(first, z, self.g_mean)
            upd = cont & (n < self.g_n_ref)
            rel = cont & ~upd & (mean - lp > self.liftoff_m)  # (G2)
            self.g_mean = np.where(upd, mean + (z - mean) / (n + 1), mean)
        self.g_lp = lp
        self.g_n = np.where(active & ~rel, n + 1, n)
        self.g_held = held0 & ~rel
        held = self.g_held.copy()
        released = self.held & ~held
        self.held = held
        return held, released

    def reset(self) -> None:
        for f in (*self.pos_filters, *self.att_filters, self.p_lpf, self.p_est, self.a_lpf, self.a_est,
                  self.att_filter, self.cmd_filter):
            f.reset()
        self.soft_start.reset()
        self.room.reset()
        self.backoff.reset()
        if self.scheduled:
            (self.p_kp, self.p_kd), (self.a_kp, self.a_kd) = self.pos_gains, self.att_gains
        if self.xy_soft:
            self._set_xy_gains(1.0)
        z = np.zeros(self.n)
        self.g_held = self.g_reported.copy()  # rctfc/control/ground_hold.py (G1, G2), per vehicle
        self.g_n = np.zeros(self.n, dtype=np.int64)
        self.g_mean = np.zeros(self.n)
        self.g_lp = np.zeros(self.n)
        self.held = np.zeros(self.n, dtype=bool)
        self._hold: tuple[Arr, Arr] | None = None
        self.rho: Arr | float = 1.0  # rctfc/control/thrust_ratio.py
        self.im_x = (z, z, z, z)  # the internal model's x1, x2 of x, then of y (M2)
        self._q_prev: tuple | None = None
        self._w_r = (z, z, z)
        self._w_r_dot = (z, z, z)
        if self.lqg is not None:
            self.lqg.reset()
            self.lqg_fresh = np.zeros(self.n, dtype=bool)  # vehicles held last cycle: start at the release

    # ------------------------------------------------------------------------------ eqs 12-16, 25-27
    def _position(self, pos: tuple, vel: tuple, q: tuple, ref: RefSample) -> tuple:
        rp, rv = ref.pos, ref.vel
        ex, ey, ez = pos[0] - rp[0], pos[1] - rp[1], pos[2] - rp[2]
        edx, edy, edz = vel[0] - rv[0], vel[1] - rv[1], vel[2] - rv[2]
        if self.p_lpf.w_rad_s > 0.0:
            edx, edy, edz = self.p_lpf.update(edx, edy, edz)
        if self.p_est.w_rad_s > 0.0:
            edx, edy, edz = self.p_est.update((edx, edy, edz), _acc_pred(self.pos_filters))
        fx, fy, fz = self.pos_filters
        vx = fx.update(ex, edx)  # eq (27)
        vy = fy.update(ey, edy)
        vz = fz.update(ez, edz)  # eqs (15)-(16)
        if self._hold is not None:  # rctfc/control/ground_hold.py
            fx.hold(*self._hold)
            fy.hold(*self._hold)
            vx, vy = fx.v, fy.v
        kp, kd = self.p_kp, self.p_kd
        wx = -kp[0] * ex - kd[0] * edx + vx
        wy = -kp[1] * ey - kd[1] * edy + vy
        wz = -kp[2] * ez - kd[2] * edz + vz
        if self.im_on:
            rx, ry = self._internal_model(ex, ey)
            wx, wy = wx - rx, wy - ry  # (M3)
        f0x = f0y = 0.0
        f0z = self.g if self.gravity_ff else 0.0
        if self.acc_ff:
            ra = ref.acc
            f0x, f0y, f0z = -ra[0], -ra[1], f0z - ra[2]
        _, q1, q2, _ = q
        r33 = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
        u1 = (f0z - wz) / (self.a_z * np.maximum(r33, self.r33_floor))  # eq (13)
        u1 = np.maximum(u1, 0.0)
        f_t = self.k_fw * u1
        k = 1.0 / (self.a_xy * self.rho * np.maximum(f_t, self.f_t_min))  # eq (26)
        self._f0 = (f0x, f0y, f0z)
        return u1, f_t, (f0x - wx) * k, (f0y - wy) * k

    def _internal_model(self, ex: Arr, ey: Arr) -> tuple[Arr, Arr]:
        """SineInternalModel.update per vehicle (M1-M2); a held vehicle gets r = 0 and keeps its state, a released one
        starts from zero (SineInternalModel.set_held)."""
        if self._hold is not None and np.any(self._hold[1]):
            self.im_x = tuple(np.where(self._hold[1], 0.0, x) for x in self.im_x)
        x1, x2, y1, y2 = self.im_x
        kc, ks, c, s, dt = self.im_kc, self.im_ks, self.im_c, self.im_s, self.im_dt
        rx, ry = kc * x1 - ks * x2, kc * y1 - ks * y2  # (M1)
        new = (c * x1 + s * x2 + dt * ex, c * x2 - s * x1, c * y1 + s * y2 + dt * ey, c * y2 - s * y1)  # (M2)
        if self._hold is None:
            self.im_x = new
            return rx, ry
        held = self._hold[0]
        self.im_x = tuple(np.where(held, old, n) for old, n in zip(self.im_x, new, strict=True))
        return np.where(held, 0.0, rx), np.where(held, 0.0, ry)

    def _position_applied(self, q: tuple, u1: Arr, up1: Arr, up2: Arr) -> None:
        qw, qx, qy, qz = q
        if self.xy_measured:
            up1 = qx * qz + qw * qy
            up2 = qy * qz - qw * qx
        f0x, f0y, f0z = self._f0
        a_f_t = self.a_xy * self.rho * self.k_fw * u1
        fx, fy, fz = self.pos_filters
        fx.set_applied(f0x - a_f_t * up1)  # eq (25)
        fy.set_applied(f0y - a_f_t * up2)
        s_z = self.a_z * (1.0 - 2.0 * (qx * qx + qy * qy)) * u1
        fz.set_applied(f0z - s_z)  # eq (12)
        a = self.tr_a
        if a > 0.0:  # ThrustRatio.update (T1)
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.clip(1.0 + fz.v / s_z, self.tr_lo, self.tr_hi)
            on = s_z >= self.tr_s_min
            if self._hold is not None:
                on &= ~self._hold[0]
            self.rho = np.where(on, self.rho + a * (r - self.rho), self.rho)

    # ------------------------------------------------------------------------ desired attitude, rate
    def _desired(self, up1: Arr, up2: Arr) -> tuple:
        bx, by = 2.0 * up1, 2.0 * up2
        h2 = bx * bx + by * by
        hm = self.h_max
        limited = h2 > hm * hm
        if np.any(limited):
            with np.errstate(divide="ignore", invalid="ignore"):
                k = hm / np.sqrt(h2)
            bx = np.where(limited, bx * k, bx)
            by = np.where(limited, by * k, by)
        self.up1, self.up2 = 0.5 * bx, 0.5 * by
        # zero_yaw_quat
        bz = np.sqrt(np.maximum(0.0, 1.0 - bx * bx - by * by))
        c_ph = np.sqrt(bx * bx + bz * bz)
        s_ph = -by
        c_th, s_th = bz / c_ph, bx / c_ph
        ch_ph = np.sqrt(0.5 * (1.0 + c_ph))
        sh_ph = s_ph / (2.0 * ch_ph)
        ch_th = np.sqrt(0.5 * (1.0 + c_th))
        sh_th = s_th / (2.0 * ch_th)
        return (ch_th * ch_ph, ch_th * sh_ph, sh_th * ch_ph, -sh_th * sh_ph)

    def _desired_rate(self, q_r: tuple, ref: RefSample) -> tuple:
        mode = self.rate_mode
        if mode == "zero":
            return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        if mode == "feedforward":
            return feedforward_rate(ref.acc, ref.jerk, ref.snap, self.rate_g)
        qp = self._q_prev
        self._q_prev = q_r
        if qp is None:
            return self._w_r, self._w_r_dot
        aw, ax, ay, az = qp
        bw, bx, by, bz = q_r
        dw = aw * bw + ax * bx + ay * by + az * bz  # qconj_mul(qp, q_r)
        dx = aw * bx - ax * bw - ay * bz + az * by
        dy = aw * by + ax * bz - ay * bw - az * bx
        dz = aw * bz - ax * by + ay * bx - az * bw
        k = np.where(dw >= 0.0, 2.0, -2.0) / self.rate_dt
        a = self.rate_alpha
        b = 1.0 - a
        w0 = self._w_r
        w = (a * w0[0] + b * k * dx, a * w0[1] + b * k * dy, a * w0[2] + b * k * dz)
        kd = b / self.rate_dt
        wd0 = self._w_r_dot
        self._w_r_dot = (a * wd0[0] + kd * (w[0] - w0[0]), a * wd0[1] + kd * (w[1] - w0[1]),
                         a * wd0[2] + kd * (w[2] - w0[2]))
        self._w_r = w
        return self._w_r, self._w_r_dot

    # ---------------------------------------------------------------------------------- eqs 28-31
    def _attitude(self, q: tuple, w: tuple, q_r: tuple, w_r: tuple, w_r_dot: tuple) -> tuple:
        aw, ax, ay, az = q_r
        bw, bx, by, bz = q
        ew = aw * bw + ax * bx + ay * by + az * bz  # q_e = (q^r)^-1 (x) q
        ex = aw * bx - ax * bw - ay * bz + az * by
        ey = aw * by + ax * bz - ay * bw - az * bx
        ez = aw * bz - ax * by + ay * bx - az * bw
        s = np.where(ew >= 0.0, 2.0, -2.0)
        eqx, eqy, eqz = s * ex, s * ey, s * ez
        wx, wy, wz = w
        f0x = f0y = f0z = 0.0
        moving = self.rate_mode == "filtered" or any(x != 0.0 for x in (*w_r, *w_r_dot))
        if moving:
            m = _rot_t(ew, ex, ey, ez)
            brx, bry, brz = _mul(m, w_r)
            bdx, bdy, bdz = _mul(m, w_r_dot)
            wx_e, wy_e, wz_e = wx - brx, wy - bry, wz - brz
            f0x = -bdx + (wy * brz - wz * bry)
            f0y = -bdy + (wz * brx - wx * brz)
            f0z = -bdz + (wx * bry - wy * brx)
        else:
            wx_e, wy_e, wz_e = wx, wy, wz
        if self.gyro_ff:
            c = self.a_c
            f0x = f0x + c[0] * wy * wz
            f0y = f0y + c[1] * wz * wx
            f0z = f0z + c[2] * wx * wy
        if self.a_lpf.w_rad_s > 0.0:
            wx_e, wy_e, wz_e = self.a_lpf.update(wx_e, wy_e, wz_e)
        if self.a_est.w_rad_s > 0.0:
            wx_e, wy_e, wz_e = self.a_est.update((wx_e, wy_e, wz_e), _acc_pred(self.att_filters))
        fx, fy, fz = self.att_filters
        vx = fx.update(eqx, wx_e)  # eq (31)
        vy = fy.update(eqy, wy_e)
        vz = fz.update(eqz, wz_e)
        if self._hold is not None:
            for f in self.att_filters:
                f.hold(*self._hold)
            vx, vy, vz = fx.v, fy.v, fz.v
        kp, kd, ia = self.a_kp, self.a_kd, self.a_ia
        u2 = (-kp[0] * eqx - kd[0] * wx_e + vx - f0x) * ia[0]  # eq (29)
        u3 = (-kp[1] * eqy - kd[1] * wy_e + vy - f0y) * ia[1]
        u4 = (-kp[2] * eqz - kd[2] * wz_e + vz - f0z) * ia[2]
        self._af0 = (f0x, f0y, f0z)
        return u2, u3, u4

    def _attitude_applied(self, u2: Arr, u3: Arr, u4: Arr) -> None:
        a, f0 = self.a_a, self._af0
        fx, fy, fz = self.att_filters
        fx.set_applied(a[0] * u2 + f0[0])
        fy.set_applied(a[1] * u3 + f0[1])
        fz.set_applied(a[2] * u4 + f0[2])

    def _schedule_gains(self, u1_applied: Arr, saturated: Arr, held: Arr) -> None:
        """RCTController._schedule_gains per vehicle: (H1-H2), (B1) where not held, (H3, B2) for the next cycle."""
        rs, bo = self.room, self.backoff
        if rs.enabled:
            h0, k0 = rs.h, rs.k
            rs.update(u1_applied)
            if np.any(held):
                rs.h, rs.k = np.where(held, h0, rs.h), np.where(held, k0, rs.k)
        if bo.enabled:
            s0, least0 = bo.s, bo.s_least
            bo.update(saturated)
            if np.any(held):
                bo.s, bo.s_least = np.where(held, s0, bo.s), np.where(held, least0, bo.s_least)
        k = rs.k * bo.s
        self._set_xy_gains(k)
        self.a_kp, self.a_kd = RoomSchedule.attitude_gains(*self.att_gains, k, self.soft_start)

    def _set_xy_gains(self, k: Arr | float) -> None:
        """RCTController._set_xy_gains per vehicle: (H3, B2) at the scale k, times the soft start's k with S3."""
        k_xy = k * self.soft_start.k if self.xy_soft else k
        self.p_kp, self.p_kd = RoomSchedule.position_gains(*self.pos_gains, k_xy)

    # ------------------------------------------------------------------------------------- update
    def update(self, pos: tuple, vel: tuple, q: tuple, omega: tuple, ref: RefSample) -> tuple:
        q_raw = q  # the LQG reads the unfiltered attitude
        q = self.att_filter.update(q, omega)
        held, released = self._ground(pos[2])
        self._hold = (held, released) if np.any(held | released) else None
        if np.any(released):  # RCTFilter.set_enabled(True) -> reset(): the estimators read w = v = 0
            for f in (*self.pos_filters[:2], *self.att_filters):
                if f.enabled:
                    f.w, f.v = np.where(released, 0.0, f.w), np.where(released, 0.0, f.v)
        u1, _f_t, up1, up2 = self._position(pos, vel, q, ref)
        if self.cmd_filter.w_rad_s > 0.0:
            u1, up1, up2 = self.cmd_filter.update(u1, up1, up2)
        q_r = self._desired(up1, up2)
        w_r, w_r_dot = self._desired_rate(q_r, ref)
        ss = self.soft_start
        if ss.enabled and ss.k < 1.0:  # rctfc/control/soft_start.py (S1, S2)
            ss.update()
            self.a_kp, self.a_kd = RoomSchedule.attitude_gains(*self.att_gains, self.room.k * self.backoff.s, ss)
            if self.xy_soft:  # (S3)
                self._set_xy_gains(self.room.k * self.backoff.s)
        u2, u3, u4 = self._attitude(q, omega, q_r, w_r, w_r_dot)
        if self.lqg is not None:  # held vehicles fly the attitude loop's torques (RCTController.update)
            wx_dot, wy_dot = self.lqg.command(q_raw, omega, pos, vel, ref, self.lqg_fresh)
            u2, u3 = np.where(held, u2, wx_dot * self.a_ia[0]), np.where(held, u3, wy_dot * self.a_ia[1])
        c, sat, applied = mix(u1, u2, u3, u4, self.w2_min, self.w2_max, self.inv_w2_max, self.prioritized)
        self._position_applied(q, applied[0], self.up1, self.up2)
        self._attitude_applied(applied[1], applied[2], applied[3])
        if self.scheduled:
            self._schedule_gains(applied[0], sat, held)
        if self.lqg is not None:
            self.lqg.command_applied(self.a_a[0] * applied[1], self.a_a[1] * applied[2], sat)
            self.lqg_fresh = held  # vehicles held this cycle start afresh at their release
        return c, sat, q_r


def mix(u1: Arr, u2: Arr, u3: Arr, u4: Arr, lo: float, hi: float, inv_hi: float, prioritized: bool) -> tuple:
    """rctfc.control.mixer.Mixer.update over arrays: (commands (4, N), saturated (N,), applied u1..u4)."""
    reduced = None
    if prioritized:
        p1, p2, p3, p4 = _prioritize(u1, u2, u3, u4, lo, hi)
        reduced = (p1 != u1) | (p2 != u2) | (p3 != u3) | (p4 != u4)
        u1, u2, u3, u4 = p1, p2, p3, p4
    s13 = 0.25 * (u1 + u4)
    s24 = 0.25 * (u1 - u4)
    h2 = 0.5 * u2
    h3 = 0.5 * u3
    w2 = np.stack((s13 + h3, s24 + h2, s13 - h3, s24 - h2))
    out = (w2 < lo) | (w2 > hi)
    clipped = np.any(out, axis=0)
    np.clip(w2, lo, hi, out=w2)
    a, b, c, d = w2
    sat = clipped | reduced if reduced is not None else clipped
    if np.any(clipped):
        applied = tuple(np.where(clipped, f, u) for f, u in zip(
            (a + b + c + d, b - d, a - c, a - b + c - d), (u1, u2, u3, u4), strict=True))
    else:
        applied = (u1, u2, u3, u4)
    return w2 * inv_hi, sat, applied


def _prioritize(u1: Arr, u2: Arr, u3: Arr, u4: Arr, lo: float, hi: float) -> tuple:
    """rctfc.control.mixer.Mixer._prioritize over arrays."""
    t4 = np.minimum(np.maximum(0.25 * u1, lo), hi)
    room = np.minimum(t4 - lo, hi - t4)
    a2, a3 = np.abs(u2), np.abs(u3)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(0.5 * a2 > room, room / (0.5 * a2), 1.0)
        k = np.where(0.5 * a3 > room, np.minimum(k, room / (0.5 * a3)), k)
    u2 = u2 * k
    u3 = u3 * k
    h2, h3 = 0.5 * np.abs(u2), 0.5 * np.abs(u3)
    y_hi = 4.0 * np.minimum(hi - t4 - h3, t4 - h2 - lo)
    y_lo = -4.0 * np.minimum(hi - t4 - h2, t4 - h3 - lo)
    u4 = np.where(y_hi >= y_lo, np.minimum(np.maximum(u4, y_lo), y_hi), 0.0)
    return 4.0 * t4, u2, u3, u4


def _rot_t(w: Arr, x: Arr, y: Arr, z: Arr) -> tuple:
    """R(q)^T row-major (as rctfc.control.attitude._rot_t)."""
    return (
        1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y),
        2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x),
        2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y),
    )


def _mul(m: tuple, v: tuple) -> tuple:
    return (
        m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
        m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
        m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
    )
