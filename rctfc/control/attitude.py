"""Attitude channel, eqs (28)-(31): u_tau = (u2, u3, u4) from q, w_B and the desired q^r, w_b^r.

Attitude error (docs/DESIGN.md#d2-attitude-error-sign): q_e = (q^r)^-1 (x) q,  e_q = 2 sgn(q_e0) vec(q_e)
(actual - desired, so that e_q' = e_w for small errors, eq 9). A small positive roll gives e_q,x > 0 and a negative u2.
e_w = w_B - R(q_e)^T w^r (w^r rotated into the current body frame; = w_B - w_b^r of the paper for small
errors). Model per axis (eqs 10, 28):  e_q'' = A_tau^N u_tau + f0 + Delta_tau, with the known part
    f0 = -R(q_e)^T w^r' + w_B x R(q_e)^T w^r  [- J^-1 (w_B x J w_B) with the gyroscopic feed-forward],
and the law (29)-(30):  A_tau^N u_tau = -K_p e_q - K_d e_w + v_A - f0,  v_A = -Phi_tau Delta_tau (31).
A_tau^N = J^-1 diag(l k_fw, l k_fw, k_fm k_fw), nominal.
"""

from __future__ import annotations

from rctfc.control.rct_filter import RCTFilter
from rctfc.control.state_filter import LowPass, RateEstimator
from rctfc.quat import Quat, Vec3, qconj_mul
from rctfc.vehicle import VehicleParams


class AttitudeControl:
    """Outputs per cycle: (u2, u3, u4) in rad^2/s^2 (torque inputs of eq 5). Diagnostics: e_q, e_w, v."""

    def __init__(
        self,
        nominal: VehicleParams,
        rate_hz: float,
        k_p: Vec3,
        k_d: Vec3,
        g_tau: Vec3,
        *,
        form: str = "rate",
        hold: str = "zoh",
        rct_enabled: bool = True,
        gyro_ff: bool = False,
    ) -> None:
        p = nominal
        lk = p.arm_length_m * p.k_fw_n_s2
        self._a = (lk / p.jx_kg_m2, lk / p.jy_kg_m2, p.k_fm_m * p.k_fw_n_s2 / p.jz_kg_m2)  # A_tau^N
        self._inv_a = tuple(1.0 / a for a in self._a)
        self._a_n = self._a
        jx, jy, jz = p.jx_kg_m2, p.jy_kg_m2, p.jz_kg_m2
        self._c = ((jy - jz) / jx, (jz - jx) / jy, (jx - jy) / jz)  # -J^-1 w x J w = c * (wy wz, ...)
        self.filters = tuple(RCTFilter(g, rate_hz, form, rct_enabled, hold) for g in g_tau)
        self.set_gains(k_p, k_d)
        self.set_gyro_ff(gyro_ff)
        self._rate_hz = rate_hz
        self.set_rate_filter(0.0)
        self.set_rate_estimator(0.0)
        self.reset()

    @property
    def input_gains(self) -> Vec3:
        """A_tau^N per axis (rad/s^2 of angular acceleration per unit of u2, u3, u4; nominal)."""
        return self._a

    # ------------------------------------------------------------------------------------ setters
    def set_input_gain_scale(self, rho_x: float, rho_y: float) -> None:
        """A_tau = rho A_tau^N for roll and pitch (an identified true/nominal gain, gain_id.py); 1, 1 = nominal."""
        self._a = (rho_x * self._a_n[0], rho_y * self._a_n[1], self._a_n[2])
        self._inv_a = tuple(1.0 / a for a in self._a)

    def set_gains(self, k_p: Vec3, k_d: Vec3) -> None:
        """K_tau^p on e_q (1/s^2) and K_tau^d on e_w (1/s), per axis roll, pitch, yaw."""
        self.k_p, self.k_d = tuple(k_p), tuple(k_d)

    def set_rct_bandwidth(self, g_tau: Vec3) -> None:
        for f, g in zip(self.filters, g_tau, strict=True):
            f.set_bandwidth(g)

    def set_rct_enabled(self, enabled: bool) -> None:
        for f in self.filters:
            f.set_enabled(enabled)

    def set_rate_filter(self, w_rad_s: float) -> None:
        """Low-pass (rad/s, 0 = none) on the rate error e_w before the PD law and the RCT filters."""
        self._e_w_lpf = LowPass(w_rad_s, self._rate_hz)

    def set_rate_estimator(self, w_rad_s: float) -> None:
        """Model-based estimate of the rate error e_w (RateEstimator, rad/s, 0 = the measurement)."""
        self._e_w_est = RateEstimator(w_rad_s, self._rate_hz)

    def set_input_model(self, delay_steps: int, lags_s: tuple[float, ...]) -> None:
        """RCTFilter.set_input_model for every axis (add the rate filter's own lag, 1/w, to lags_s)."""
        for f in self.filters:
            f.set_input_model(delay_steps, lags_s)

    def set_gyro_ff(self, enabled: bool) -> None:
        self._gyro_ff = bool(enabled)

    def reset(self) -> None:
        for f in self.filters:
            f.reset()
        self._e_w_lpf.reset()
        self._e_w_est.reset()
        self.e_q: Vec3 = (0.0, 0.0, 0.0)
        self.e_w: Vec3 = (0.0, 0.0, 0.0)
        self.v: Vec3 = (0.0, 0.0, 0.0)
        self._f0: Vec3 = (0.0, 0.0, 0.0)

    # ------------------------------------------------------------------------------------- update
    def update(self, q: Quat, w: Vec3, q_r: Quat, w_r: Vec3, w_r_dot: Vec3) -> tuple[float, float, float]:
        """(u2, u3, u4) for attitude q (body->NED), body rates w (rad/s), desired q^r, w^r, w^r'."""
        ew, ex, ey, ez = qconj_mul(q_r, q)  # q_e = (q^r)^-1 (x) q
        s = 2.0 if ew >= 0.0 else -2.0
        eqx, eqy, eqz = s * ex, s * ey, s * ez
        wx, wy, wz = w
        f0x = f0y = f0z = 0.0
        if w_r[0] or w_r[1] or w_r[2] or w_r_dot[0] or w_r_dot[1] or w_r_dot[2]:
            # R(q_e)^T v for v = w^r and w^r'
            m = _rot_t(ew, ex, ey, ez)
            brx, bry, brz = _mul(m, w_r)
            bdx, bdy, bdz = _mul(m, w_r_dot)
            wx_e, wy_e, wz_e = wx - brx, wy - bry, wz - brz
            f0x = -bdx + (wy * brz - wz * bry)
            f0y = -bdy + (wz * brx - wx * brz)
            f0z = -bdz + (wx * bry - wy * brx)
        else:
            wx_e, wy_e, wz_e = wx, wy, wz
        if self._gyro_ff:
            c = self._c
            f0x += c[0] * wy * wz
            f0y += c[1] * wz * wx
            f0z += c[2] * wx * wy
        if self._e_w_lpf.w_rad_s > 0.0:
            wx_e, wy_e, wz_e = self._e_w_lpf.update(wx_e, wy_e, wz_e)
        if self._e_w_est.w_rad_s > 0.0:
            wx_e, wy_e, wz_e = self._e_w_est.update((wx_e, wy_e, wz_e), _acc_pred(self.filters))
        fx, fy, fz = self.filters
        vx = fx.update(eqx, wx_e)  # eq (31)
        vy = fy.update(eqy, wy_e)
        vz = fz.update(eqz, wz_e)
        kp, kd, ia = self.k_p, self.k_d, self._inv_a
        # eq (29): u = -(A^N)^-1 (K_tau e_A - v_A), plus the known part f0
        u2 = (-kp[0] * eqx - kd[0] * wx_e + vx - f0x) * ia[0]
        u3 = (-kp[1] * eqy - kd[1] * wy_e + vy - f0y) * ia[1]
        u4 = (-kp[2] * eqz - kd[2] * wz_e + vz - f0z) * ia[2]
        self.e_q, self.e_w, self.v = (eqx, eqy, eqz), (wx_e, wy_e, wz_e), (vx, vy, vz)
        self._f0 = (f0x, f0y, f0z)
        return u2, u3, u4

    def set_applied(self, u2: float, u3: float, u4: float) -> None:
        """Torque inputs after rotor clipping: the RCT filters compare e_q'' against A^N u + f0."""
        a, f0 = self._a, self._f0
        fx, fy, fz = self.filters
        fx.set_applied(a[0] * u2 + f0[0])
        fy.set_applied(a[1] * u3 + f0[1])
        fz.set_applied(a[2] * u4 + f0[2])


def _rot_t(w: float, x: float, y: float, z: float) -> tuple[float, ...]:
    """R(q)^T row-major."""
    return (
        1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y),
        2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x),
        2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y),
    )


def _mul(m: tuple[float, ...], v: Vec3) -> Vec3:
    return (
        m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
        m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
        m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
    )


def _acc_pred(filters) -> Vec3:  # noqa: ANN001
    """w - v of the last period per axis: the applied model acceleration plus the RCT's Delta estimate."""
    a, b, c = filters
    return (a.applied_w - a.v, b.applied_w - b.v, c.applied_w - c.v)
