"""Measurement conditioning before the control law, and a command low-pass: small pure stages.

LowPass: first-order low-pass x_f += a (x - x_f), a = 1 - exp(-w T) (exact under ZOH; w = 0 passes
through). PositionControl and AttitudeControl use it on their rate errors e' (velocity error, e_w): a
D-term / gyro filter on the error, not on the measurement, so that a moving reference is not lagged.
AttitudeFilter (one update() per control period T): complementary filter on the measured attitude,
    q_f <- q_f (x) exp(w_B,k-1 T / 2)            (propagated by the raw gyro), then
    q_f <- q_f (x) exp(a_q delta / 2),  delta = 2 sgn vec(q_f^-1 (x) q_meas),  a_q = 1 - exp(-w_q T):
attitude noise is cut to about sqrt(w_q T / 2) of itself; a gyro bias b leaves an offset of about b / w_q.

The RCT filters see the filtered errors; RCTFilter's input model (set_input_model) passes the applied
input through the same lag, so that the estimate Delta = e'' - w compares like with like.
"""

from __future__ import annotations

import math

from rctfc.quat import Quat, Vec3, qconj_mul, qmul, qnormalize
from rctfc.types import VehicleState


def lowpass_gain(w_rad_s: float, rate_hz: float) -> float:
    """a = 1 - exp(-w T) of x_f += a (x - x_f) (1 = pass through when w = 0)."""
    if not (math.isfinite(w_rad_s) and w_rad_s >= 0.0):
        raise ValueError(f"filter bandwidth must be a finite number >= 0 rad/s, got {w_rad_s!r}")
    return 1.0 if w_rad_s == 0.0 else 1.0 - math.exp(-w_rad_s / rate_hz)


class LowPass:
    """First-order low-pass of n signals; starts at the first input (no kick)."""

    def __init__(self, w_rad_s: float, rate_hz: float, n: int = 3) -> None:
        self._rate = rate_hz
        self._n = n
        self.set_bandwidth(w_rad_s)
        self.reset()

    def set_bandwidth(self, w_rad_s: float) -> None:
        self.w_rad_s = float(w_rad_s)
        self._a = lowpass_gain(w_rad_s, self._rate)

    def reset(self) -> None:
        self.y: tuple[float, ...] | None = None

    def update(self, *x: float) -> tuple[float, ...]:
        y, a = self.y, self._a
        if y is None or a == 1.0:
            self.y = x
        else:
            self.y = tuple(yi + a * (xi - yi) for xi, yi in zip(x, y, strict=True))
        return self.y


class RateEstimator:
    """Error-rate estimate for the channels e'' = w + Delta of the RCT (three axes), without the lag of a
    low-pass: predicted with the model acceleration of the input applied over the last period and the RCT's
    own estimate of Delta (v = -Phi Delta, so e'' ~ w - v), then pulled to the measured rate,

        x_pred = x + T (w_{k-1} - v_{k-1}),   x = x_pred + a (e'_meas - x_pred),   a = 1 - exp(-w_e T).

    With a right model the estimate follows e' without lag and the measurement noise is cut to about
    sqrt(w_e T / 2) of itself; w_e = 0 passes the measurement through."""

    def __init__(self, w_rad_s: float, rate_hz: float) -> None:
        self._dt = 1.0 / rate_hz
        self.w_rad_s = float(w_rad_s)
        self._a = lowpass_gain(w_rad_s, rate_hz)
        self.reset()

    def reset(self) -> None:
        self.x: Vec3 | None = None

    def update(self, e_rate: Vec3, acc_pred: Vec3) -> Vec3:
        """e_rate: measured error rates; acc_pred: w - v of the last period (per s^2)."""
        x, a = self.x, self._a
        if x is None or a == 1.0:
            self.x = e_rate
            return e_rate
        dt = self._dt
        p0, p1, p2 = x[0] + dt * acc_pred[0], x[1] + dt * acc_pred[1], x[2] + dt * acc_pred[2]
        self.x = (p0 + a * (e_rate[0] - p0), p1 + a * (e_rate[1] - p1), p2 + a * (e_rate[2] - p2))
        return self.x


def _exp_vec(q: Quat, d: Vec3) -> Quat:
    """q (x) exp(d / 2) for a rotation vector d (rad)."""
    ang = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    if ang < 1e-12:
        return q
    k = math.sin(0.5 * ang) / ang
    return qnormalize(qmul(q, (math.cos(0.5 * ang), k * d[0], k * d[1], k * d[2])))


class AttitudeFilter:
    """update(measured state) -> the state with the attitude replaced by the complementary filter's."""

    def __init__(self, rate_hz: float, att_rad_s: float = 0.0) -> None:
        self._dt = 1.0 / rate_hz
        self._rate = rate_hz
        self.set_bandwidth(att_rad_s)
        self.reset()

    def set_bandwidth(self, att_rad_s: float) -> None:
        self.w_rad_s = float(att_rad_s)
        self._a = lowpass_gain(att_rad_s, self._rate)

    def reset(self) -> None:
        self._q: Quat | None = None
        self._w_prev: Vec3 = (0.0, 0.0, 0.0)

    def update(self, s: VehicleState) -> VehicleState:
        a = self._a
        if a == 1.0:
            return s
        q = s.quat
        if self._q is None:
            self._q = q
        else:
            dt, wp = self._dt, self._w_prev
            qp = _exp_vec(self._q, (wp[0] * dt, wp[1] * dt, wp[2] * dt))  # predict with the gyro
            ew, ex, ey, ez = qconj_mul(qp, q)  # qp^-1 (x) q_meas
            k = 2.0 * a if ew >= 0.0 else -2.0 * a
            self._q = _exp_vec(qp, (k * ex, k * ey, k * ez))  # correct towards the measurement
        self._w_prev = s.omega_frd_rad_s
        return VehicleState(s.t_s, s.pos_ned_m, s.vel_ned_m_s, self._q, s.omega_frd_rad_s)
