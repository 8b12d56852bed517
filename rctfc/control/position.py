"""Position channels: vertical eqs (12)-(16), longitudinal/lateral eqs (25)-(27). NED, SI.

Each channel: e'' = w + Delta with e = p - p^r, and the law sets the nominal error acceleration
    w_des = -k_p e - k_d e' + v,   v = -Phi Delta (RCT filter, eqs 15-16 and 27),
  x/y optionally minus an internal model's r of a stated sine (internal_model.py, M1-M3).
Vertical (eq 13): w = -a_f3^N (1-2q1^2-2q2^2) u1 + f0_z, so u1 = (f0_z - w_des) / (a_f3^N max(R33, floor)),
  f0_z = g (gravity feed-forward, docs/DESIGN.md#d3-gravity-feed-forward) - p_z^r'' (optional
    reference-acceleration ff).
Longitudinal/lateral (eq 26): w = -a_fi^N u_pi f_T + f0_i, so u_pi = (f0_i - w_des) / (a_fi^N f_T),
  with f_T = k_fw^N u1 from the vertical channel, computed first (docs/DESIGN.md#d5-desired-attitude).
a_f1 = a_f2 = 2/m, a_f3 = k_fw/m (nominal). The RCT filters are fed the model acceleration of the input
actually applied (after the tilt limit and the rotor clipping): see set_applied().
"""

from __future__ import annotations

from rctfc.control.internal_model import SineInternalModel
from rctfc.control.rct_filter import RCTFilter
from rctfc.control.state_filter import LowPass, RateEstimator
from rctfc.control.thrust_ratio import ThrustRatio
from rctfc.quat import Quat, Vec3
from rctfc.types import RefSample
from rctfc.vehicle import VehicleParams


class PositionControl:
    """Outputs per cycle: u1 (rad^2/s^2), f_T (N), u_p1, u_p2 (virtual inputs for the desired attitude)."""

    def __init__(
        self,
        nominal: VehicleParams,
        rate_hz: float,
        k_p: Vec3,
        k_d: Vec3,
        g_p: Vec3,
        *,
        form: str = "rate",
        hold: str = "zoh",
        rct_enabled: bool = True,
        gravity_ff: bool = True,
        acc_ff: bool = False,
        r33_floor: float = 0.5,
        xy_model: str = "measured",
        xy_phi: str = "paper",
    ) -> None:
        m = nominal.mass_kg
        self._a_xy = 2.0 / m  # a_f1 = a_f2
        self._a_z = nominal.k_fw_n_s2 / m  # a_f3
        self._k_fw = nominal.k_fw_n_s2
        self._g = nominal.g_m_s2
        # floor on f_T in eq 26's division: the rotors' minimum thrust, at least 5 % of the weight
        self._f_t_min = max(4.0 * nominal.k_fw_n_s2 * nominal.w2_min, 0.05 * m * nominal.g_m_s2)
        # x/y: Phi as RCTConfig.xy_phi ('type2': rct_filter.py's module docstring); z: the paper's
        phis = (xy_phi, xy_phi, "paper")
        self.filters = tuple(RCTFilter(g, rate_hz, form, rct_enabled, hold, phi)
                             for g, phi in zip(g_p, phis, strict=True))
        self.set_gains(k_p, k_d)
        self.set_feedforward(gravity_ff, acc_ff)
        self.set_r33_floor(r33_floor)
        if xy_model not in ("reference", "measured"):
            raise ValueError(f"xy_model {xy_model!r} unknown (allowed: reference, measured)")
        self._xy_measured = xy_model == "measured"
        self._rate_hz = rate_hz
        self.set_rate_filter(0.0)
        self.set_rate_estimator(0.0)
        self.thrust_ratio = ThrustRatio(0.0, rate_hz, nominal.g_m_s2)
        self.internal_model = SineInternalModel(rate_hz)
        self.reset()

    # ------------------------------------------------------------------------------------ setters
    def set_gains(self, k_p: Vec3, k_d: Vec3) -> None:
        """k_p on the position error (1/s^2), k_d on the velocity error (1/s), per axis x, y, z."""
        self.k_p, self.k_d = tuple(k_p), tuple(k_d)

    def set_rct_bandwidth(self, g_p: Vec3) -> None:
        for f, g in zip(self.filters, g_p, strict=True):
            f.set_bandwidth(g)

    def set_rct_enabled(self, enabled: bool) -> None:
        for f in self.filters:
            f.set_enabled(enabled)

    def set_rate_filter(self, w_rad_s: float) -> None:
        """Low-pass (rad/s, 0 = none) on the velocity error e' before the PD law and the RCT filters."""
        self._e_rate_lpf = LowPass(w_rad_s, self._rate_hz)

    def set_rate_estimator(self, w_rad_s: float) -> None:
        """Model-based estimate of the velocity error e' (RateEstimator, rad/s, 0 = the measurement)."""
        self._e_rate_est = RateEstimator(w_rad_s, self._rate_hz)

    def set_thrust_estimator(self, w_rad_s: float) -> None:
        """Bandwidth (rad/s, 0 = nominal k_fw/m) of the specific-thrust estimate rho the x/y model uses
        (thrust_ratio.py, T1): eqs 25-26 with a_f1 rho f_T."""
        self.thrust_ratio.set_bandwidth(w_rad_s)
        self.thrust_ratio.reset()

    def set_input_model(self, delay_steps: int, lags_s: tuple[float, ...]) -> None:
        """RCTFilter.set_input_model for every channel (add the rate filter's own lag, 1/w, to lags_s)."""
        for f in self.filters:
            f.set_input_model(delay_steps, lags_s)

    def set_internal_model(self, w_rad_s: float, gain: float, phase_rad: float) -> None:
        """x/y internal model of a sine (internal_model.py, M1-M3): frequency (rad/s, 0 = off), gain, phase."""
        self.internal_model.set_model(w_rad_s, gain, phase_rad)

    def set_feedforward(self, gravity: bool, reference_acc: bool) -> None:
        self._gravity_ff, self._acc_ff = bool(gravity), bool(reference_acc)

    def set_r33_floor(self, floor: float) -> None:
        if not 0.0 < floor <= 1.0:
            raise ValueError(f"r33 floor must be in (0, 1], got {floor!r}")
        self._r33_floor = floor

    def reset(self) -> None:
        for f in self.filters:
            f.reset()
        self._e_rate_lpf.reset()
        self._e_rate_est.reset()
        self.thrust_ratio.reset()
        self.internal_model.reset()
        self.e: Vec3 = (0.0, 0.0, 0.0)
        self.v: Vec3 = (0.0, 0.0, 0.0)
        self.u1 = 0.0
        self.f_t = 0.0
        self._f0 = (0.0, 0.0, 0.0)
        self._q: Quat = (1.0, 0.0, 0.0, 0.0)

    # ------------------------------------------------------------------------------------- update
    def update(self, pos: Vec3, vel: Vec3, q: Quat, ref: RefSample) -> tuple[float, float, float, float]:
        """(u1, f_T, u_p1, u_p2) for the measured position, velocity and attitude."""
        rp, rv = ref.pos, ref.vel
        ex, ey, ez = pos[0] - rp[0], pos[1] - rp[1], pos[2] - rp[2]
        edx, edy, edz = vel[0] - rv[0], vel[1] - rv[1], vel[2] - rv[2]
        if self._e_rate_lpf.w_rad_s > 0.0:
            edx, edy, edz = self._e_rate_lpf.update(edx, edy, edz)
        if self._e_rate_est.w_rad_s > 0.0:
            edx, edy, edz = self._e_rate_est.update((edx, edy, edz), _acc_pred(self.filters))
        fx, fy, fz = self.filters
        vx = fx.update(ex, edx)  # eq (27)
        vy = fy.update(ey, edy)
        vz = fz.update(ez, edz)  # eqs (15)-(16)
        kp, kd = self.k_p, self.k_d
        wx = -kp[0] * ex - kd[0] * edx + vx
        wy = -kp[1] * ey - kd[1] * edy + vy
        wz = -kp[2] * ez - kd[2] * edz + vz
        im = self.internal_model
        if im.enabled:
            rx, ry = im.update(ex, ey)
            wx, wy = wx - rx, wy - ry  # (M3)
        f0x = f0y = 0.0
        f0z = self._g if self._gravity_ff else 0.0
        if self._acc_ff:
            ra = ref.acc
            f0x, f0y, f0z = -ra[0], -ra[1], f0z - ra[2]
        # eq (13): a_f3 (1-2q1^2-2q2^2) u1 = f0_z - w_des_z, with a floor on the tilt factor
        _, q1, q2, _ = q
        r33 = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
        u1 = (f0z - wz) / (self._a_z * max(r33, self._r33_floor))
        if u1 < 0.0:
            u1 = 0.0
        f_t = self._k_fw * u1
        # eq (26): a_fi rho f_T u_pi = f0_i - w_des_i (rho: thrust_ratio.py, 1 without the estimate)
        k = 1.0 / (self._a_xy * self.thrust_ratio.rho * max(f_t, self._f_t_min))
        self.e, self.v = (ex, ey, ez), (vx, vy, vz)
        self.u1, self.f_t = u1, f_t
        self._f0 = (f0x, f0y, f0z)
        self._q = q
        return u1, f_t, (f0x - wx) * k, (f0y - wy) * k

    def set_applied(self, u1: float, up1: float, up2: float) -> None:
        """Tell the RCT filters what was applied: u1 after rotor clipping, u_p1, u_p2 after the tilt
        limit (xy_model 'reference') - or the measured attitude's u_p (xy_model 'measured')."""
        qw, qx, qy, qz = self._q
        if self._xy_measured:
            up1 = qx * qz + qw * qy
            up2 = qy * qz - qw * qx
        f0x, f0y, f0z = self._f0
        tr = self.thrust_ratio
        a_f_t = self._a_xy * tr.rho * self._k_fw * u1
        fx, fy, fz = self.filters
        fx.set_applied(f0x - a_f_t * up1)  # eq (25)
        fy.set_applied(f0y - a_f_t * up2)
        s_z = self._a_z * (1.0 - 2.0 * (qx * qx + qy * qy)) * u1
        fz.set_applied(f0z - s_z)  # eq (12)
        if tr.w_rad_s > 0.0:
            tr.update(s_z, fz.v)  # (T1), for the next cycle


def _acc_pred(filters) -> Vec3:  # noqa: ANN001
    """w - v of the last period per axis: the applied model acceleration plus the RCT's Delta estimate."""
    a, b, c = filters
    return (a.applied_w - a.v, b.applied_w - b.v, c.applied_w - c.v)
