"""One horizontal axis of a quadrotor about hover, and its LQG controller (issue 12).

Per horizontal axis (NED; the y axis is flown by roll, the x axis by pitch):

    p' = v,   v' = g th + d,   th' = w,   w' = a + d_w,   a' = (u - a) / tau_m
    u: the commanded angular acceleration (rad/s^2), a: the rotors' (first-order motor lag tau_m; a = u
    without one); d = the gust force / m: an Ornstein-Uhlenbeck process (std, corr_time_s) through
    (w_s / (s + w_s))^2; d_w = the torque gust / J, white with the OU's low-frequency density;
    measured: p, v, th, w with white noise per sample at the control rate (density std^2 T).

For a penalty lambda the LQG controller minimises E[p^2] + lambda E[u^2]: the state feedback K from the
control Riccati equation, the Kalman gain L from the filter's (both by the matrix sign function). The
same model serves the controller (rctfc/control/horizontal_lqg.py, from the nominal vehicle and the
stated specs) and the study of what any linear controller could do (rctfc/study/lqg_bound.py, from the
true plant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

SMOOTH_PER_GRID = 3.0  # w_s * grid_s of the gust model (rctfc/study/lqg_bound.py: no rougher than Gust's spline)
GUST_GRID_PER_CORR = 0.25  # sim.disturbance.Gust's default grid: corr_time_s / 4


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


def lqg_gains(m: AxisModel, lam: float, q_v: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(K, L): the state feedback u = -K x_hat minimising E[p^2] + q_v E[v^2] + lam E[u^2] (q_v in s^2),
    and the Kalman gain."""
    a, b, g, w, c, v = plant(m)
    excite = np.zeros(N_STATES)
    excite[[P, V, TH, W, A, D_1, D]] = 1e-12  # every state driven a little: the filter's CARE stays regular
    p = care(a.T, c.T, g @ w @ g.T + np.diag(excite), v)
    q = np.zeros((N_STATES, N_STATES))
    q[P, P], q[V, V] = 1.0, q_v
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


def unstable_gains(m: AxisModel, lam: float, rhos: np.ndarray, k: np.ndarray | None = None) -> list[float]:
    """The true/model input-gain ratios rho at which the LQG loop is unstable (the estimator keeps the
    model): the closed loop [x; x_hat] of the plant driven by rho u; k: another state feedback (1, n)
    with the same filter (default: the law of penalty lam)."""
    a, b, _, _, c, _ = plant(m)
    k_law, gain_l = lqg_gains(m, lam)
    k = k_law if k is None else k
    est = a - b @ k - gain_l @ c
    return [float(rho) for rho in rhos
            if np.linalg.eigvals(np.block([[a, -rho * b @ k], [gain_l @ c, est]])).real.max() >= 0.0]


def saturated_share(authority: float, rms_u: float) -> float:
    """Share of cycles a Gaussian u of this RMS spends beyond +-authority."""
    return math.erfc(authority / (math.sqrt(2.0) * rms_u)) if rms_u > 0.0 else 0.0


def pair_torque_room_n_m(p: Any) -> float:
    """One rotor pair's torque room (N m) about hover with the thrust held: 2 l (room per rotor), the room
    to w_min or to w_max, the smaller (p: VehicleParams); the axis authority is this / J."""
    f_hover = p.mass_kg * p.g_m_s2 / 4.0
    room = min(f_hover - p.k_fw_n_s2 * p.w_min_rad_s**2, p.k_fw_n_s2 * p.w_max_rad_s**2 - f_hover)
    return 2.0 * p.arm_length_m * max(room, 0.0)


def gust_smoothing_rad_s(corr_time_s: float) -> float:
    """w_s of a gust with correlation time corr_time_s on Gust's default grid (SMOOTH_PER_GRID / grid)."""
    return SMOOTH_PER_GRID / (GUST_GRID_PER_CORR * corr_time_s)


def lqg_share(m: AxisModel, lam: float) -> float:
    """The Gaussian saturated share of the LQG controller's command with penalty lam."""
    return saturated_share(m.authority_rad_s2, lqg_point(m, lam)[1])


def penalty_for_share(m: AxisModel, share_max: float, lam_lo: float = 1e-7, lam_hi: float = 10.0) -> float:
    """The least penalty (within a factor 1.05) whose command saturates at most share_max of the cycles
    (lqg_share falls as lam rises); lam_hi if even that saturates more."""
    if lqg_share(m, lam_hi) > share_max:
        return lam_hi
    if lqg_share(m, lam_lo) <= share_max:
        return lam_lo
    lo, hi = math.log(lam_lo), math.log(lam_hi)
    while hi - lo > math.log(1.05):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if lqg_share(m, math.exp(mid)) <= share_max else (mid, hi)
    return math.exp(hi)


def expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a 20-term Taylor series (small, well-scaled m)."""
    norm = float(np.linalg.norm(m, 1))
    k = max(0, math.ceil(math.log2(norm)) + 1) if norm > 0.0 else 0
    a = m / 2.0**k
    out, term = np.eye(m.shape[0]), np.eye(m.shape[0])
    for i in range(1, 20):
        term = term @ a / i
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


@dataclass(frozen=True)
class DiscreteLQG:
    """The LQG controller of one axis at period T: x_k = F x_{k-1} + G_u u_{k-1} + G_y y_k, u = -K x."""

    f: np.ndarray  # (n, n)
    g_u: np.ndarray  # (n,)
    g_y: np.ndarray  # (n, 4): measurements p, v, th, w
    k: np.ndarray  # (n,)


def discrete_lqg(m: AxisModel, lam: float, period_s: float, q_v: float = 0.0) -> DiscreteLQG:
    """The estimator x' = (A - L C) x + B u + L y over one period with u (last cycle's applied command)
    and y (this cycle's measurement) held constant over it (matrix exponential), and K."""
    a, b, _, _, c, _ = plant(m)
    k, gain_l = lqg_gains(m, lam, q_v)
    n = a.shape[0]
    big = np.zeros((n + 5, n + 5))
    big[:n, :n] = a - gain_l @ c
    big[:n, n:n + 1] = b
    big[:n, n + 1:] = gain_l
    e = expm(big * period_s)
    return DiscreteLQG(e[:n, :n], e[:n, n], e[:n, n + 1:], k[0])
