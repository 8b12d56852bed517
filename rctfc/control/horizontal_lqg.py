"""Horizontal LQG (RCTConfig.xy_law = 'lqg'): x/y position and roll/pitch together, per axis (issue 12).

The cascade (eqs 12-16 -> q^r -> eqs 28-31) feeds white velocity noise through a fast attitude loop to
the rotors, and its x/y compensator estimates the gust from that noisy velocity. Designed together, the
estimator and the control law do better: per horizontal axis a Kalman filter estimates position and
velocity error, tilt, tilt rate, the rotors' lagging angular acceleration and the gust from the noisy
position, velocity, attitude and rates, and an LQR maps the estimate to the commanded tilt acceleration
(rctfc/control/lqg_model.py: the model, E[p^2] + lambda E[u^2]). It is designed from what a controller
can know: the nominal vehicle, the stated sensor noise (sensor_* options), the stated gust statistics
(wind_* options) and the stated motor lag (vehicle_motor_tau_s).

  (L1) the penalty lambda (lqg_penalty, 0 = chosen): the least whose Gaussian command saturates at most
       SAT_SHARE_PER_AXIS of the cycles on the nominal vehicle's rotor-pair authority;
  (L2) saturation: the linear law on a chain of integrators loses stability when its command is clipped
       for long (gusty's gust peaks). While the mixer clips, the gains blend towards the better damped law
       of FALLBACK_FACTOR x lambda with a weight FALLBACK_Q_V_S2 on E[v^2] (sigma rises over BLEND_UP_S),
       and return over BLEND_DOWN_S;
  (L3) the estimator is fed the applied command (after the mixer's clipping), as the RCT filters are;
  (L4) with lqg_gain_id_s > 0 (default 2 s) the cascade flies the take-off and a short identification of
       the true/nominal roll and pitch input gains (gain_id.py, I1-I2); the design then takes the
       identified authority (rho x the rotor room the true hover leaves, room_schedule.py's estimate; 1
       with room_schedule_rad_s = 0) per axis, and the command is scaled by the identified gain
       (identified_design);
  (L5) that design engages only if the identification is valid (enough dither seen, the gain inside its
       clamps) and its law and fallback are stable for a true gain within x0.8..1.25 (ID_MARGIN) of the
       identified one; else the cascade flies on (RCTController.lqg_engage_issue).
The default where gusts are stated (tuning=auto's R6, xy_law='auto'; docs/rct_controller.md "Round 9"): on
gusty, with L4-L5, 0.029 m against the cascade's 0.052 m on the shipped seed (in-process and, since round 10,
through the real processes), 0.25 % of the cycles saturated, chatter 0.54x RCT off, and 0 of 40 gust and
noise seeds lost (round 9's cascade: 0 of 40 in-process, 1 of the sweep's 40). Round 8's nominal design
(lqg_gain_id_s = 0) lost 3 of those 40, and its loop is stable for a true/nominal roll/pitch gain from
about 0.47 to about 33 only (without delay), so RCTController refuses it at the default +-40 %
(0.26..3.27); the identified design is checked where it flies (L5) instead. The gust model is zero-mean
and the law has no integral action: a steady wind leaves a small steady error (gusty's 0.5 N mean: about
8 mm). It needs stated gusts (wind_force_std_n > 0): without them the penalty search reaches its floor (a
near-deadbeat law).

Geometry (NED): th = the horizontal part of the thrust direction -R e3 (small angles: x by -pitch, y by
roll), th' = -(w_y R e1 - w_x R e2)_xy exactly; the commanded th'' maps back to body angular accelerations
through the same 2x2 matrix. Reference: th_ref = acc_ref / g, th_ref' = jerk / g, th_ref'' = snap / g
(fed forward). Units SI: m, m/s, rad, rad/s, rad/s^2.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache
from typing import Any

import numpy as np

from rctfc.control.lqg_model import (
    AxisModel,
    DiscreteLQG,
    discrete_lqg,
    gust_smoothing_rad_s,
    lqg_gains,
    pair_torque_room_n_m,
    penalty_for_share,
    unstable_gains,
)
from rctfc.vehicle import VehicleParams

SAT_SHARE_PER_AXIS = 0.005  # (L1): the two axes within issue 12's 1 % of saturated cycles
FALLBACK_FACTOR = 10.0  # (L2): the fallback's penalty / lambda
FALLBACK_Q_V_S2 = 1.0  # (L2): and its weight on E[v^2] (better damped)
BLEND_UP_S = 0.05
BLEND_DOWN_S = 1.0


def nominal_models(nominal: VehicleParams, rate_hz: float, *, pos_std_m: float, vel_std_m_s: float,
                   att_std_rad: float, rate_std_rad_s: float, force_std_n: float, force_corr_s: float,
                   torque_std_n_m: float, torque_corr_s: float, motor_tau_s: float) -> tuple[AxisModel, AxisModel]:
    """(x axis, y axis) from the nominal vehicle and the stated specs. Authority: one rotor pair's
    2 l (room) / J with the thrust held at the nominal hover (room: to w_min or to w_max, the smaller)."""
    p = nominal
    room = pair_torque_room_n_m(p)
    out = []
    for inertia in (p.jy_kg_m2, p.jx_kg_m2):  # x by pitch, y by roll
        out.append(AxisModel(
            p.g_m_s2, force_std_n / p.mass_kg, force_corr_s, gust_smoothing_rad_s(force_corr_s),
            torque_std_n_m / inertia, torque_corr_s,
            pos_std_m, vel_std_m_s, att_std_rad, rate_std_rad_s, float(rate_hz),
            room / inertia, motor_tau_s))
    return out[0], out[1]


@lru_cache(maxsize=256)
def design(m: AxisModel, penalty: float,
           fallback_factor: float = FALLBACK_FACTOR) -> tuple[DiscreteLQG, np.ndarray, float]:
    """(the law at its penalty, the fallback's K at fallback_factor x the penalty, the penalty used); penalty
    0 = (L1). Cached: the models are frozen, and a sweep builds one controller per cell."""
    lam = penalty if penalty > 0.0 else penalty_for_share(m, SAT_SHARE_PER_AXIS)
    k_fallback = lqg_gains(m, fallback_factor * lam, FALLBACK_Q_V_S2)[0][0]
    return discrete_lqg(m, lam, 1.0 / m.rate_hz), k_fallback, lam


ID_MARGIN = 1.25  # (L5) an identified design must hold for a true gain within x0.8..1.25 of the identified one
IDENTIFIED_FALLBACK_FACTOR = 30.0  # (L2) for an identified design (gusty, 40 seeds: 0 lost; with 10: 1)


def identified_design(models: tuple[AxisModel, AxisModel], rho_roll_pitch: tuple[float, float], room_ratio: float,
                      penalty: float = 0.0) -> tuple[tuple[AxisModel, AxisModel], list[str], tuple[float, float], list]:
    """(L4) The axis models with the identified authority: rho (true/nominal roll or pitch gain,
    gain_id.py) x room_ratio (the rotor room at the true hover over the nominal's, room_schedule.py) x the
    nominal authority; x is flown by pitch, y by roll. The command is then in true angular acceleration
    (eq 29's model at the identified gain). (L5) Each axis's law and fallback checked over ID_MARGIN.
    Returns (models, the unstable (axis, rho) found, rho, the designs for HorizontalLQG.set_models)."""
    rho_roll, rho_pitch = rho_roll_pitch
    new = (replace(models[0], authority_rad_s2=models[0].authority_rad_s2 * rho_pitch * room_ratio),
           replace(models[1], authority_rad_s2=models[1].authority_rad_s2 * rho_roll * room_ratio))
    rhos = np.geomspace(1.0 / ID_MARGIN, ID_MARGIN, 9)
    issues, designs = [], []
    for axis, m in zip("xy", new, strict=True):
        designs.append(design(m, penalty, IDENTIFIED_FALLBACK_FACTOR))
        _, k_lo, lam = designs[-1]
        bad = sorted(set(unstable_gains(m, lam, rhos)) | set(unstable_gains(m, lam, rhos, k_lo[None, :])))
        issues += [f"axis {axis} at x{r:.2f}" for r in bad]
    return new, issues, (float(rho_roll), float(rho_pitch)), designs


class HorizontalLQG:
    """Both horizontal axes. Per cycle: update(y_x, y_y) -> commanded (th_x'', th_y'') in rad/s^2 (error
    coordinates: the caller adds snap / g), then set_applied(...) with what the mixer let through.
    y_*: (p, v, th, w) errors, shape (4,) or (N, 4) for N vehicles (rctfc/batch/rct.py)."""

    def __init__(self, models: tuple[AxisModel, AxisModel], penalty: float = 0.0) -> None:
        self.set_models(models, penalty)
        self.reset()

    def set_models(self, models: tuple[AxisModel, AxisModel], penalty: float = 0.0,
                   fallback_factor: float = FALLBACK_FACTOR, designs: list | None = None) -> None:
        """The law and the estimator from these models (design cached, or given: identified_design's); the
        caller resets the estimates."""
        self.models, self.penalty_option = models, penalty
        d = designs if designs is not None else [design(m, penalty, fallback_factor) for m in models]
        self.laws = (d[0][0], d[1][0])
        self.fallback_k = (d[0][1], d[1][1])
        self.penalties = (d[0][2], d[1][2])
        rate = models[0].rate_hz
        self._up, self._down = 1.0 / (BLEND_UP_S * rate), 1.0 / (BLEND_DOWN_S * rate)
        self._h = tuple(np.hstack([law.f, law.g_u[:, None], law.g_y]) for law in self.laws)  # [F | G_u | G_y]
        self._z = tuple(np.zeros(h.shape[1]) for h in self._h)  # one vehicle's [x; u; y]

    def reset(self) -> None:
        self.x: list[np.ndarray] | None = None  # estimates per axis, (n,) or (N, n)
        self._one = True
        self.sigma: np.ndarray | float = 0.0  # (L2) blend towards the fallback, 0..1
        self._u: tuple = (0.0, 0.0)  # the applied commands of the last cycle (error coordinates)

    def start(self, y_x: np.ndarray, y_y: np.ndarray, rows: np.ndarray | None = None) -> None:
        """Estimates from a measurement (the measured four states, the rest zero); rows: only these
        vehicles (bool (N,)), the others keep theirs."""
        fresh = []
        for law, y in zip(self.laws, (y_x, y_y), strict=True):
            x = np.zeros((*np.shape(y)[:-1], law.f.shape[0]))
            x[..., :4] = y
            fresh.append(x)
        if rows is None or self.x is None:
            self.x = fresh
            self._one = np.ndim(y_x) == 1  # one vehicle: the update's fast path
            self.sigma = 0.0 if self._one else np.zeros(np.shape(y_x)[:-1])
            self._u = (0.0, 0.0)
            return
        self.x = [np.where(rows[:, None], f, x) for f, x in zip(fresh, self.x, strict=True)]
        self.sigma = np.where(rows, 0.0, self.sigma)
        self._u = tuple(np.where(rows, 0.0, u) for u in self._u)

    def update(self, y_x: np.ndarray, y_y: np.ndarray, fresh: np.ndarray | None = None) -> tuple:
        """fresh: vehicles (bool (N,)) whose estimates start from this measurement (a release)."""
        if self.x is None:
            self.start(y_x, y_y)
        elif self._one:  # (L3) the estimator, fed last cycle's applied command: x_k = [F | G_u | G_y] [x; u; y]
            for i, (x, u, y, h, z) in enumerate(zip(self.x, self._u, (y_x, y_y), self._h, self._z, strict=True)):
                n = x.shape[0]
                z[:n], z[n], z[n + 1:] = x, u, y
                self.x[i] = h @ z
        else:
            self.x = [x @ law.f.T + np.multiply.outer(u, law.g_u) + y @ law.g_y.T
                      for x, u, y, law in zip(self.x, self._u, (y_x, y_y), self.laws, strict=True)]
            if fresh is not None and np.any(fresh):
                self.start(y_x, y_y, rows=fresh)
        s = self.sigma
        if self._one and s == 0.0:
            return tuple(-(x @ law.k) for x, law in zip(self.x, self.laws, strict=True))
        return tuple(-((1.0 - s) * (x @ law.k) + s * (x @ k_lo))
                     for x, law, k_lo in zip(self.x, self.laws, self.fallback_k, strict=True))

    def command(self, q: tuple, omega: tuple, pos: tuple, vel: tuple, ref: Any,
                fresh: np.ndarray | None = None) -> tuple:
        """The body roll and pitch accelerations (w_x', w_y', rad/s^2) for the unfiltered state (floats, or
        (N,) arrays per component) and the reference, its snap / g fed forward; fresh as update()."""
        g = self.models[0].g_m_s2
        y_x, y_y, m = measurements(q, omega, pos, vel, ref, g)
        u_x, u_y = self.update(y_x, y_y, fresh)
        ff_x, ff_y = ref.snap[0] / g, ref.snap[1] / g
        self._geom = (m, ff_x, ff_y)
        return body_from_tilt_acc(m, u_x + ff_x, u_y + ff_y)

    def command_applied(self, wx_dot: Any, wy_dot: Any, saturated: np.ndarray | bool) -> None:
        """(L3) The body accelerations the clipped rotors give, back in error coordinates for set_applied."""
        m, ff_x, ff_y = self._geom
        acc_x, acc_y = tilt_acc(m, wx_dot, wy_dot)
        self.set_applied(acc_x - ff_x, acc_y - ff_y, saturated)

    def set_applied(self, u_x: np.ndarray | float, u_y: np.ndarray | float, saturated: np.ndarray | bool) -> None:
        """The commands the mixer let through (error coordinates) and whether it clipped (L2)."""
        self._u = (u_x, u_y)
        if self._one:
            self.sigma = min(1.0, self.sigma + self._up) if saturated else max(0.0, self.sigma - self._down)
        else:
            self.sigma = np.clip(self.sigma + np.where(saturated, self._up, -self._down), 0.0, 1.0)


def measurements(q: tuple, omega: tuple, pos: tuple, vel: tuple, ref: Any, g_m_s2: float) -> tuple:
    """(y_x, y_y, M): the (p, v, th, th') errors per axis against the reference (th_ref = acc / g,
    th_ref' = jerk / g), and tilt_map(q). Floats give (4,) arrays, (N,) arrays give (N, 4)."""
    m = tilt_map(q)
    th_x, th_y = tilt_ned(q)
    w_x, w_y = tilt_acc(m, omega[0], omega[1])  # th' = M (w_y, w_x), the same map as the accelerations
    ra, rj, rp, rv = ref.acc, ref.jerk, ref.pos, ref.vel
    cols_x = (pos[0] - rp[0], vel[0] - rv[0], th_x - ra[0] / g_m_s2, w_x - rj[0] / g_m_s2)
    cols_y = (pos[1] - rp[1], vel[1] - rv[1], th_y - ra[1] / g_m_s2, w_y - rj[1] / g_m_s2)
    if isinstance(pos[0], np.ndarray):
        return np.stack(cols_x, axis=-1), np.stack(cols_y, axis=-1), m
    return np.array(cols_x), np.array(cols_y), m


def tilt_acc(m: tuple, wx_dot: Any, wy_dot: Any) -> tuple:
    """th'' (NED x, y) from the body roll and pitch accelerations, M (w_y', w_x'); given the rates, th'."""
    return m[0] * wy_dot + m[1] * wx_dot, m[2] * wy_dot + m[3] * wx_dot


def tilt_ned(q: tuple) -> tuple:
    """th (NED x, y): the horizontal part of the thrust direction -R e3 for q = [w, x, y, z] body->NED."""
    w, x, y, z = q
    return -2.0 * (x * z + w * y), -2.0 * (y * z - w * x)


def tilt_map(q: tuple) -> tuple:
    """M with th' = M (w_y, w_x) (and th'' = M (w_y', w_x') at small rates): -R e1 and R e2, xy parts."""
    w, x, y, z = q
    r00, r01 = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z)
    r10, r11 = 2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z)
    return -r00, r01, -r10, r11


def body_from_tilt_acc(m: tuple, acc_x: float, acc_y: float) -> tuple:
    """(w_x', w_y') body angular accelerations (roll, pitch) giving th'' = (acc_x, acc_y): M^-1."""
    a, b, c, d = m
    det = a * d - b * c
    return (a * acc_y - c * acc_x) / det, (d * acc_x - b * acc_y) / det
