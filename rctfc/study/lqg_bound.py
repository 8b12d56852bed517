"""What any linear controller could do in a gusty scenario: an LQG bound on the horizontal tracking error.

Issue 12 asks gusty for 3D RMS <= 0.03 m with <= 1 % of the control cycles saturated. This study asks
whether that is possible at all, for a controller far better informed than ours: one that knows the true
plant exactly and is the optimal linear controller (LQG) for its gusts and sensor noise. Per horizontal
axis, linearised about hover (NED; the y axis is flown by roll, the x axis by pitch):

    p' = v,   v' = g th + d,   th' = w,   w' = a + d_w,   a' = (u - a) / tau_m
    u: the commanded angular acceleration (rad/s^2), a: the rotors' (first-order motor lag tau_m; a = u when
    the scenario has none); d = the gust force / m: an Ornstein-Uhlenbeck process (std, corr_time_s) through
    (w_s / (s + w_s))^2; d_w = the torque gust / J, taken as white with the OU's low-frequency density (a
    little rougher than the simulated gust: the bound moves by about 3 % without it);
    measured: p, v, th, w with the scenario's white noise per sample at the control rate (density std^2 T).
    Scenarios with anything else (an estimated velocity, biases, random walks, latency, transport delay,
    other disturbance types) are refused: the model would misread them.

sim.disturbance.Gust interpolates its OU grid points (every corr_time_s / 4) with a Catmull-Rom spline:
its spectrum follows the OU's to about 5 rad/s and falls fast above 8 rad/s. w_s = SMOOTH_PER_GRID /
grid_s gives a model no rougher than the spline from 1 to 11.5 rad/s (tests/test_lqg_bound.py), where
the error lives (above, the model keeps < 0.1 % of its low-frequency density); `smooth_rad_s` lets a
caller try others (gusty: w_s 8 rad/s; 12 rad/s is rougher than the spline from 8 rad/s up).

For a penalty lambda the LQG controller minimises E[p^2] + lambda E[u^2]; sweeping lambda traces the least
RMS p for each RMS u (for Gaussian signals no causal controller, linear or not, does better for a given
E[u^2]). The rotors saturate when |u| passes the axis's authority a = 2 l (f_hover - f_min) / J (the
prioritised mixer holds the thrust; f_max - f_hover when that is the smaller room). A linear
controller's u is Gaussian, so an axis saturates a share erfc(a / (sqrt2 sigma_u)) of the cycles; the
bound is the least sqrt(rms_x^2 + rms_y^2) over the two axes' lambdas with the shares' sum within the cap
(saturation judged on the command u, as the simulator counts rotor commands at a limit). Left out, each
of which only makes the real problem harder: the z axis, the mission's own tilt, the thrust the z loop
moves, yaw, the plant's uncertainty (the real controller knows only the nominal vehicle), the take-off.
A nonlinear controller that keeps u bounded is not bounded by this (its u is not Gaussian). A bound
below a target says the target is not excluded, not that any given structure reaches it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from sim.scenario import Scenario

SMOOTH_PER_GRID = 3.0  # w_s * grid_s of the gust model (see the module docstring)


@dataclass(frozen=True)
class AxisModel:
    """One horizontal axis about hover. SI: m, s, rad; gust_std_m_s2 = the force gust's std / mass."""

    g_m_s2: float
    gust_std_m_s2: float
    gust_corr_s: float
    smooth_rad_s: float
    torque_std_rad_s2: float
    torque_corr_s: float
    pos_std_m: float
    vel_std_m_s: float
    att_std_rad: float
    rate_std_rad_s: float
    rate_hz: float
    authority_rad_s2: float
    motor_tau_s: float = 0.0


def axis_models(sc: Scenario, smooth_rad_s: float | None = None) -> tuple[AxisModel, AxisModel]:
    """(x axis, y axis) of a scenario whose force disturbances are gusts (or none), torque gusts (or none),
    white sensor noise on a measured velocity and no transport delay; ValueError names anything else."""
    s = sc.sensors
    unsupported = [name for name, bad in (
        ("sensors.vel_source estimated", s.vel_source != "measured"),
        ("sensor biases", bool(s.pos_bias_m or s.att_bias_rad or s.rate_bias_rad_s)),
        ("sensor random walks", bool(s.pos_walk_m_sqrt_s or s.rate_walk_rad_s_sqrt_s)),
        ("sensors.latency_s", s.latency_s > 0.0),
        ("transport delay", sc.sensor_delay_s > 0.0 or sc.actuator_delay_s > 0.0),
        ("motor slew limit", sc.motor_slew_rad_s2 > 0.0),
        ("a disturbance other than gust", any(a.type not in ("gust", "none")
                                              for a in (*sc.disturbance.force, *sc.disturbance.torque))),
    ) if bad]
    if unsupported:
        raise ValueError(f"lqg bound: scenario {sc.name!r} has {', '.join(unsupported)} (allowed: gust or no "
                         "disturbances, white noise on measured position, velocity, attitude and rates)")
    p = sc.true
    f_hover = p.mass_kg * p.g_m_s2 / 4.0
    room_f = min(f_hover - p.k_fw_n_s2 * p.w_min_rad_s**2, p.k_fw_n_s2 * p.w_max_rad_s**2 - f_hover)
    room = 2.0 * p.arm_length_m * max(room_f, 0.0)  # N m, one rotor pair
    out = []
    for force, torque, inertia in ((sc.disturbance.force[0], sc.disturbance.torque[1], p.jy_kg_m2),
                                   (sc.disturbance.force[1], sc.disturbance.torque[0], p.jx_kg_m2)):
        corr = force.corr_time_s if force.type == "gust" else 1.0
        grid = force.grid_s if force.type == "gust" and force.grid_s else corr / 4.0
        t_corr = torque.corr_time_s if torque.type == "gust" else 1.0
        out.append(AxisModel(
            p.g_m_s2, (force.std if force.type == "gust" else 0.0) / p.mass_kg, corr,
            smooth_rad_s if smooth_rad_s is not None else SMOOTH_PER_GRID / grid,
            (torque.std if torque.type == "gust" else 0.0) / inertia, t_corr,
            s.pos_std_m, s.vel_std_m_s, s.att_std_rad, s.rate_std_rad_s, float(sc.control_rate_hz),
            room / inertia, sc.motor_tau_s))
    return out[0], out[1]


def care(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Stabilising solution X of A^T X + X A - X B R^-1 B^T X + Q = 0, by the matrix sign function of the
    Hamiltonian (robust to the repeated eigenvalues of the gust model's uncontrollable states)."""
    n = a.shape[0]
    z = np.block([[a, -b @ np.linalg.solve(r, b.T)], [-q, -a.T]])
    for _ in range(100):
        c = math.exp(np.linalg.slogdet(z)[1] / (2 * n))  # determinant scaling
        z_next = 0.5 * (z / c + c * np.linalg.inv(z))
        done = np.linalg.norm(z_next - z, 1) < 1e-12 * np.linalg.norm(z_next, 1)
        z = z_next
        if done:
            break
    else:
        raise ValueError("care: the sign iteration did not converge (eigenvalues near the imaginary axis)")
    w11, w12, w21, w22 = z[:n, :n], z[:n, n:], z[n:, :n], z[n:, n:]
    x = np.linalg.lstsq(np.vstack([w12, w22 + np.eye(n)]), -np.vstack([w11 + np.eye(n), w21]), rcond=None)[0]
    return 0.5 * (x + x.T)


def lyapunov(a: np.ndarray, w: np.ndarray) -> np.ndarray:
    """S with A S + S A^T + W = 0 (A stable)."""
    n = a.shape[0]
    m = np.kron(np.eye(n), a) + np.kron(a, np.eye(n))
    s = np.linalg.solve(m, -w.reshape(-1)).reshape(n, n)
    return 0.5 * (s + s.T)


N_STATES = 8  # p, v, th, w, a, d_ou, d_1, d
P, V, TH, W, A, D_OU, D_1, D = range(N_STATES)


def plant(m: AxisModel) -> tuple[np.ndarray, ...]:
    """(A, B, G, W, C, V): states P..D above; process noise G (W) on d_ou and w; C, V the measurements p, v,
    th, w and their densities (per-sample std^2 x T)."""
    ws = m.smooth_rad_s
    a = np.zeros((N_STATES, N_STATES))
    a[P, V] = 1.0
    a[V, TH], a[V, D] = m.g_m_s2, 1.0
    a[TH, W] = 1.0
    a[W, A] = 1.0
    a[D_OU, D_OU] = -1.0 / m.gust_corr_s
    a[D_1, D_OU], a[D_1, D_1] = ws, -ws
    a[D, D_1], a[D, D] = ws, -ws
    b = np.zeros((N_STATES, 1))
    tau = max(m.motor_tau_s, 1e-4)  # no lag: a follows u within 0.1 ms (the control period is >= 1 ms)
    a[A, A], b[A, 0] = -1.0 / tau, 1.0 / tau
    g = np.zeros((N_STATES, 2))
    g[D_OU, 0] = g[W, 1] = 1.0
    w = np.diag([2.0 * m.gust_std_m_s2**2 / m.gust_corr_s, 2.0 * m.torque_std_rad_s2**2 * m.torque_corr_s])
    c = np.eye(N_STATES)[:4]
    t = 1.0 / m.rate_hz
    floor = 1e-12  # keeps the noise densities invertible with exact sensing
    v = np.diag([max(x * x * t, floor) for x in (m.pos_std_m, m.vel_std_m_s, m.att_std_rad, m.rate_std_rad_s)])
    return a, b, g, w, c, v


def lqg_gains(m: AxisModel, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """(K, L): the state feedback u = -K x_hat minimising E[p^2] + lam E[u^2], and the Kalman gain."""
    a, b, g, w, c, v = plant(m)
    excite = np.zeros(N_STATES)
    excite[[P, V, TH, W, A, D_1, D]] = 1e-12  # every state driven a little: the filter's CARE stays regular
    p = care(a.T, c.T, g @ w @ g.T + np.diag(excite), v)
    q = np.zeros((N_STATES, N_STATES))
    q[P, P] = 1.0
    k = b.T @ care(a, b, q, np.array([[lam]])) / lam
    return k, p @ c.T @ np.linalg.inv(v)


def lqg_point(m: AxisModel, lam: float) -> tuple[float, float]:
    """(RMS p in m, RMS u in rad/s^2) of the closed loop of the LQG controller with penalty lam."""
    a, b, g, w, c, v = plant(m)
    k, gain_l = lqg_gains(m, lam)
    n = N_STATES
    acl = np.block([[a, -b @ k], [gain_l @ c, a - b @ k - gain_l @ c]])
    bw = np.block([[g, np.zeros((n, 4))], [np.zeros((n, 2)), gain_l]])
    wn = np.block([[w, np.zeros((2, 4))], [np.zeros((4, 2)), v]])
    s = lyapunov(acl, bw @ wn @ bw.T)
    ku = np.hstack([np.zeros((1, n)), -k])
    return math.sqrt(s[0, 0]), math.sqrt(float((ku @ s @ ku.T)[0, 0]))


def saturated_share(authority: float, rms_u: float) -> float:
    """Share of cycles a Gaussian u of this RMS spends beyond +-authority."""
    return math.erfc(authority / (math.sqrt(2.0) * rms_u)) if rms_u > 0.0 else 0.0


@dataclass(frozen=True)
class Bound:
    rms_3d_m: float  # sqrt(rms_x^2 + rms_y^2): the horizontal part of the 3D RMS
    rms_x_m: float
    rms_y_m: float
    rms_u_x_rad_s2: float  # RMS commanded angular acceleration
    rms_u_y_rad_s2: float
    saturated_share: float  # of the control cycles, 0..1


def bound(models: tuple[AxisModel, AxisModel], cap: float, lams: np.ndarray | None = None) -> Bound:
    """The least horizontal RMS with the two axes' saturated shares summing to at most cap."""
    lams = np.logspace(-7, 1, 161) if lams is None else lams
    curves = []  # per axis: (rms p, rms u, saturated share) for each penalty
    for m in models:
        points = (lqg_point(m, float(lam)) for lam in lams)
        curves.append([(p, u, saturated_share(m.authority_rad_s2, u)) for p, u in points])
    best: Bound | None = None
    for px, ux, sx in curves[0]:
        if sx > cap:
            continue
        for py, uy, sy in curves[1]:
            r = math.hypot(px, py)
            if sx + sy <= cap and (best is None or r < best.rms_3d_m):
                best = Bound(r, px, py, ux, uy, sx + sy)
    if best is None:
        raise ValueError(f"no penalty keeps the saturated share within {cap}")
    return best
